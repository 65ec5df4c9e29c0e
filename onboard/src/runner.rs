//! The loop: one iceoryx2 `WaitSet` wakes onboard for a state (with a deadline for a silent
//! flight controller), for the setpoint interval and for a mission upload, and the
//! [`Pilot`] decides what to send.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{
    WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError, WaitSetRunResult,
};
use planner_core::mission::Mission;
use searchplan_link::contract::{PlannerStatus, Setpoint, UploadReply};
use searchplan_link::services::{
    open_services, Channel, NodeError, PortError, ServiceError, Services,
};

use crate::config::Settings;
use crate::log::log;
use crate::pilot::Pilot;

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// SIGINT or SIGTERM (iceoryx2 reports a signal that interrupts its wait as an
    /// interrupt, whichever it was).
    Signal,
    /// [`Runner::stop_flag`] was set.
    Requested,
}

impl Stop {
    /// What the final log line says.
    pub fn as_str(self) -> &'static str {
        match self {
            Stop::Signal => "SIGINT or SIGTERM",
            Stop::Requested => "stop requested",
        }
    }
}

/// The node or a service of [`Runner::new`] could not be opened.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StartError {
    /// The node.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// A service.
    #[error(transparent)]
    Service(#[from] ServiceError),
}

/// The loop of [`Runner::run`] could not be set up, or its wait failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunError {
    /// A port on one of the services.
    #[error(transparent)]
    Port(#[from] PortError),
    /// iceoryx2 could not create the `WaitSet`.
    #[error("waitset: {source:?}")]
    WaitSet {
        /// iceoryx2's error.
        #[source]
        source: WaitSetCreateError,
    },
    /// The `WaitSet` refused an attachment (`attachment` names it).
    #[error("{attachment}: {source:?}")]
    Attach {
        /// The attachment.
        attachment: &'static str,
        /// iceoryx2's error.
        #[source]
        source: WaitSetAttachmentError,
    },
    /// The `WaitSet`'s wait failed.
    #[error("waitset: {source:?}")]
    Wait {
        /// iceoryx2's error.
        #[source]
        source: WaitSetRunError,
    },
}

fn attach_error(attachment: &'static str) -> impl FnOnce(WaitSetAttachmentError) -> RunError {
    move |source| RunError::Attach { attachment, source }
}

/// A publisher and the notifier that announces its samples.
struct Outlet<T: core::fmt::Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    failures: u64,
}

impl<T: core::fmt::Debug + ZeroCopySend + Copy + 'static> Outlet<T> {
    fn new(channel: &Channel<T>, port: &'static str) -> Result<Self, PortError> {
        Ok(Self {
            publisher: channel
                .data
                .publisher_builder()
                .create()
                .map_err(|source| PortError::Publisher { port, source })?,
            notifier: channel
                .event
                .notifier_builder()
                .create()
                .map_err(|source| PortError::Notifier { port, source })?,
            failures: 0,
        })
    }

    /// Publishes `value` and notifies; a failure is counted and logged the first time.
    fn send(&mut self, value: T, what: &str) {
        let sent = self.publisher.send_copy(value).is_ok() && self.notifier.notify().is_ok();
        if !sent {
            if self.failures == 0 {
                log!("cannot publish the {what} (further failures are counted, not logged)");
            }
            self.failures += 1;
        }
    }
}

/// The onboard process: its node, its services and its [`Pilot`].
pub struct Runner {
    settings: Settings,
    /// The node the services live on.
    node: Node<ipc::Service>,
    services: Services,
    pilot: Pilot,
    stop: Arc<AtomicBool>,
}

impl Runner {
    /// Opens the services of `settings.link`; `mission` is flown from the first good state
    /// (none: wait for an upload).
    pub fn new(settings: Settings, mission: Option<Mission>) -> Result<Self, StartError> {
        let node = settings.link.node("onboard")?;
        let services = open_services(&node)?;
        let pilot = Pilot::new(&settings, mission);
        Ok(Self {
            settings,
            node,
            services,
            pilot,
            stop: Arc::new(AtomicBool::new(false)),
        })
    }

    /// Setting this flag ends [`Runner::run`] at its next wake-up (at the latest one setpoint
    /// interval later).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.stop)
    }

    /// The state machine (its status, its mode).
    pub fn pilot(&self) -> &Pilot {
        &self.pilot
    }

    /// Runs until SIGINT, SIGTERM or the stop flag.
    pub fn run(&mut self) -> Result<Stop, RunError> {
        let s = &self.services;
        let states = s
            .state
            .data
            .subscriber_builder()
            .create()
            .map_err(|source| PortError::Subscriber {
                port: "state subscriber",
                source,
            })?;
        let state_events = s
            .state
            .event
            .listener_builder()
            .create()
            .map_err(|source| PortError::Listener {
                port: "state listener",
                source,
            })?;
        let uploads = s
            .upload
            .data
            .subscriber_builder()
            .create()
            .map_err(|source| PortError::Subscriber {
                port: "upload subscriber",
                source,
            })?;
        let upload_events = s
            .upload
            .event
            .listener_builder()
            .create()
            .map_err(|source| PortError::Listener {
                port: "upload listener",
                source,
            })?;
        let mut setpoints = Outlet::<Setpoint>::new(&s.setpoint, "setpoint publisher")?;
        let mut statuses = Outlet::<PlannerStatus>::new(&s.status, "status publisher")?;
        let mut replies = Outlet::<UploadReply>::new(&s.reply, "reply publisher")?;

        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|source| RunError::WaitSet { source })?;
        let state_guard = waitset
            .attach_deadline(&state_events, self.settings.state_timeout)
            .map_err(attach_error("state deadline"))?;
        let upload_guard = waitset
            .attach_notification(&upload_events)
            .map_err(attach_error("upload notification"))?;
        let tick_guard = waitset
            .attach_interval(self.settings.setpoint_interval)
            .map_err(attach_error("setpoint interval"))?;

        // iceoryx2 installs its SIGINT/SIGTERM handlers when it first asks for a signal:
        // ask now, so that from the line below on a signal stops the loop cleanly.
        if self.node.wait(Duration::ZERO).is_err() {
            return Ok(Stop::Signal);
        }
        let pilot = &mut self.pilot;
        let stop = &self.stop;
        log!(
            "prefix {:?}: {}",
            self.settings.link.prefix,
            pilot
                .mission()
                .map_or("waiting for a mission upload", |m| m.name())
        );
        if let Some(status) = pilot.take_status() {
            statuses.send(status, "status");
        }
        let on_wake = |id: WaitSetAttachmentId<ipc::Service>| {
            if stop.load(Ordering::Relaxed) {
                return CallbackProgression::Stop;
            }
            // The status goes out after each event's setpoint or reply: a flight controller in
            // lock-step can keep the state queue from ever running empty.
            let mut status_after = |pilot: &mut Pilot| {
                if let Some(status) = pilot.take_status() {
                    statuses.send(status, "status");
                }
            };
            if id.has_event_from(&state_guard) {
                // Drained so the listener does not wake the WaitSet again for these.
                let _ = state_events.try_wait(|_| {});
                // States that arrive during a period's solve wait in the subscriber's
                // buffer and are handled after it, here; the setpoints due during the
                // solve are sent from inside it.
                let mut send = |setpoint: Setpoint| setpoints.send(setpoint, "setpoint");
                while let Ok(Some(sample)) = states.receive() {
                    if let Some(setpoint) = pilot.on_state(sample.payload(), &mut send) {
                        send(setpoint);
                    }
                    status_after(pilot);
                }
            } else if id.has_missed_deadline(&state_guard) {
                pilot.on_silence();
            } else if id.has_event_from(&tick_guard) {
                if let Some(setpoint) = pilot.on_tick() {
                    setpoints.send(setpoint, "setpoint");
                }
            } else if id.has_event_from(&upload_guard) {
                let _ = upload_events.try_wait(|_| {});
                while let Ok(Some(sample)) = uploads.receive() {
                    let reply = pilot.on_upload(sample.payload());
                    replies.send(reply, "upload reply");
                    status_after(pilot);
                }
            }
            status_after(pilot);
            CallbackProgression::Continue
        };
        let result = waitset
            .wait_and_process(on_wake)
            .map_err(|source| RunError::Wait { source })?;
        Ok(match result {
            WaitSetRunResult::Interrupt | WaitSetRunResult::TerminationRequest => Stop::Signal,
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => Stop::Requested,
        })
    }
}
