//! The loop: one iceoryx2 `WaitSet` wakes onboard for a state (with a deadline for a silent
//! flight controller), for the setpoint interval and for a mission upload, and the
//! [`Pilot`] decides what to send.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{
    WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError, WaitSetRunResult,
};
use planner_core::mission::Mission;
use searchplan_link::cleanup::{CleanupError, DeadNodes};
use searchplan_link::contract::{
    check_version, PlannerStatus, Setpoint, UploadReply, VehicleState,
};
use searchplan_link::services::{
    open_services, Channel, NodeError, Outlet, PortError, ServiceError, Services,
};
use searchplan_link::signals;

use crate::config::Settings;
use crate::log::log;
use crate::pilot::Pilot;

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// SIGINT or SIGTERM, at any time since `searchplan_link::signals::install` (iceoryx2
    /// reports a signal that interrupts its wait as an interrupt, whichever it was).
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

/// The node, a service or a port of [`Runner::new`] could not be opened, or the dead nodes
/// of the domain could not be cleaned.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StartError {
    /// The dead nodes.
    #[error(transparent)]
    Cleanup(#[from] CleanupError),
    /// The node.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// A service.
    #[error(transparent)]
    Service(#[from] ServiceError),
    /// A port on one of the services: [`PortError::Taken`] when another onboard runs on the
    /// same prefix and root.
    #[error(transparent)]
    Port(#[from] PortError),
}

/// The loop of [`Runner::run`] could not be set up, or its wait failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunError {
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
struct Sender<T: core::fmt::Debug + ZeroCopySend + 'static> {
    outlet: Outlet<T>,
    failures: u64,
}

impl<T: core::fmt::Debug + ZeroCopySend + Copy + 'static> Sender<T> {
    /// The single writer of `channel` ([`PortError::Taken`] when another onboard is).
    fn new(channel: &Channel<T>, port: &'static str) -> Result<Self, PortError> {
        Ok(Self {
            outlet: channel.outlet(port)?,
            failures: 0,
        })
    }

    /// Publishes `value` and notifies; a failure is counted and logged the first time.
    fn send(&mut self, value: T, what: &str) {
        let sent =
            self.outlet.publisher.send_copy(value).is_ok() && self.outlet.notifier.notify().is_ok();
        if !sent {
            if self.failures == 0 {
                log!("cannot publish the {what} (further failures are counted, not logged)");
            }
            self.failures += 1;
        }
    }
}

/// The setpoints, each stamped with the run id of the newest state of a known version
/// (docs/protocol.md, "Run id"): the flight controller flies only those of its own run.
struct Answers {
    sender: Sender<Setpoint>,
    run_id: u64,
}

impl Answers {
    /// Takes the run id of `state` unless its version is another's (then nothing in it is
    /// trusted, and the newest trusted run id stands).
    fn observe(&mut self, state: &VehicleState) {
        if check_version(state.version).is_ok() {
            self.run_id = state.run_id;
        }
    }

    fn send(&mut self, mut setpoint: Setpoint) {
        setpoint.run_id = self.run_id;
        self.sender.send(setpoint, "setpoint");
    }
}

/// Onboard's ports: made at start, so that a second onboard on the same prefix and root is
/// refused before it sends anything.
struct Ports {
    states: Subscriber<ipc::Service, VehicleState, ()>,
    state_events: Listener<ipc::Service>,
    uploads: Subscriber<ipc::Service, [u8], ()>,
    upload_events: Listener<ipc::Service>,
    setpoints: Answers,
    statuses: Sender<PlannerStatus>,
    replies: Sender<UploadReply>,
}

impl Ports {
    fn open(s: &Services) -> Result<Self, PortError> {
        // The writers first: a second onboard is refused before it reads anything.
        let setpoints = Answers {
            sender: Sender::new(&s.setpoint, "setpoint publisher")?,
            run_id: 0,
        };
        let statuses = Sender::new(&s.status, "status publisher")?;
        let replies = Sender::new(&s.reply, "reply publisher")?;
        let subscriber = |port: &'static str| move |source| PortError::Subscriber { port, source };
        let listener = |port: &'static str| move |source| PortError::Listener { port, source };
        Ok(Self {
            states: s
                .state
                .data
                .subscriber_builder()
                .create()
                .map_err(subscriber("state subscriber"))?,
            state_events: s
                .state
                .event
                .listener_builder()
                .create()
                .map_err(listener("state listener"))?,
            uploads: s
                .upload
                .data
                .subscriber_builder()
                .create()
                .map_err(subscriber("upload subscriber"))?,
            upload_events: s
                .upload
                .event
                .listener_builder()
                .create()
                .map_err(listener("upload listener"))?,
            setpoints,
            statuses,
            replies,
        })
    }
}

/// The onboard process: its node, its services and its [`Pilot`].
pub struct Runner {
    settings: Settings,
    /// Dropped before the services and the node (fields drop in order).
    ports: Ports,
    _services: Services,
    /// The node the services live on.
    node: Node<ipc::Service>,
    pilot: Pilot,
    stop: Arc<AtomicBool>,
}

impl Runner {
    /// Removes the domain's dead nodes (an onboard killed before this one), opens the
    /// services of `settings.link` and onboard's ports on them; `mission` is flown from the
    /// first good state (none: wait for an upload).
    pub fn new(settings: Settings, mission: Option<Mission>) -> Result<Self, StartError> {
        let dead = settings.link.remove_dead_nodes()?;
        if dead != DeadNodes::default() {
            log!("{dead}");
        }
        let node = settings.link.node("onboard")?;
        let services = open_services(&node)?;
        let ports = Ports::open(&services)?;
        let pilot = Pilot::new(&settings, mission);
        Ok(Self {
            settings,
            ports,
            _services: services,
            node,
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
        let Ports {
            states,
            state_events,
            uploads,
            upload_events,
            setpoints,
            statuses,
            replies,
        } = &mut self.ports;
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|source| RunError::WaitSet { source })?;
        let state_guard = waitset
            .attach_deadline(&*state_events, self.settings.state_timeout)
            .map_err(attach_error("state deadline"))?;
        let upload_guard = waitset
            .attach_notification(&*upload_events)
            .map_err(attach_error("upload notification"))?;
        let tick_guard = waitset
            .attach_interval(self.settings.setpoint_interval)
            .map_err(attach_error("setpoint interval"))?;

        // A signal since start (while the ports were made, say) is kept by `signals`; one
        // from here on also ends the WaitSet's wait.
        if signals::wait(&self.node, Duration::ZERO).is_err() {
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
            if stop.load(Ordering::Relaxed) || signals::termination_requested() {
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
                while let Ok(Some(sample)) = states.receive() {
                    setpoints.observe(sample.payload());
                    let mut send = |setpoint: Setpoint| setpoints.send(setpoint);
                    if let Some(setpoint) = pilot.on_state(sample.payload(), &mut send) {
                        send(setpoint);
                    }
                    status_after(pilot);
                }
            } else if id.has_missed_deadline(&state_guard) {
                pilot.on_silence();
            } else if id.has_event_from(&tick_guard) {
                if let Some(setpoint) = pilot.on_tick() {
                    setpoints.send(setpoint);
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
            _ if signals::termination_requested() => Stop::Signal,
            WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => Stop::Requested,
        })
    }
}
