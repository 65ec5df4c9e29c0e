//! The flight controller's ports on onboard's services ([`searchplan_link::services`], docs/protocol.md):
//! opened once, then used to wait for onboard, to upload the mission and, every tick, to
//! publish the state and take setpoints and statuses.

use std::path::Path;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use planner_core::limits::MAX_MISSION_BYTES;
use planner_core::mission::Mission;
use searchplan_link::cleanup::DeadNodes;
use searchplan_link::contract::{PlannerStatus, Setpoint, UploadFrame, UploadReply, VehicleState};
use searchplan_link::services::{
    open_services, upload_publisher, LinkConfig, Outlet, PortError, Services,
};
use searchplan_link::signals;

use super::child::Onboard;
use super::error::FlyError;
use super::options::STARTUP_WAIT;

/// The FC's node and ports.
pub(super) struct Ports {
    pub(super) node: Node<ipc::Service>,
    services: Services,
    /// The flight controller's own ports; `None` when the bridge holds them (`--link
    /// mavlink`: host-sim then reads only onboard's statuses and replies here).
    pub(super) fc: Option<FcPorts>,
    pub(super) status_sub: Subscriber<ipc::Service, PlannerStatus, ()>,
    pub(super) reply_sub: Subscriber<ipc::Service, UploadReply, ()>,
}

/// The flight controller's ports: the state's one writer, the setpoints read.
pub(super) struct FcPorts {
    pub(super) state_pub: Publisher<ipc::Service, VehicleState, ()>,
    pub(super) state_note: Notifier<ipc::Service>,
    pub(super) sp_sub: Subscriber<ipc::Service, Setpoint, ()>,
    pub(super) sp_listen: Listener<ipc::Service>,
}

impl Ports {
    /// The node `host-sim-fc` under `prefix` and `root`, after the dead nodes of that
    /// domain are removed (an onboard killed in an earlier flight), every service of the
    /// contract and the FC's ports on them (with `fc_ports`; without, the bridge's).
    pub(super) fn open(prefix: &str, root: &Path, fc_ports: bool) -> Result<Self, FlyError> {
        let config = LinkConfig {
            prefix: prefix.to_owned(),
            root: Some(root.to_path_buf()),
        };
        let dead = config.remove_dead_nodes()?;
        if dead != DeadNodes::default() {
            eprintln!("host-sim: {dead}");
        }
        let node = config.node("host-sim-fc")?;
        let services = open_services(&node)?;
        let subscriber = |port: &'static str| {
            move |source| FlyError::Port(PortError::Subscriber { port, source })
        };
        let fc = if fc_ports {
            Some(FcPorts::open(&services)?)
        } else {
            None
        };
        let status_sub = services
            .status
            .data
            .subscriber_builder()
            .create()
            .map_err(subscriber("status subscriber"))?;
        let reply_sub = services
            .reply
            .data
            .subscriber_builder()
            .create()
            .map_err(subscriber("reply subscriber"))?;
        Ok(Self {
            node,
            services,
            fc,
            status_sub,
            reply_sub,
        })
    }

    /// True once a flight controller (the bridge) publishes states.
    pub(super) fn state_published(&self) -> bool {
        self.services
            .state
            .data
            .dynamic_config()
            .number_of_publishers()
            > 0
    }

    /// Waits up to [`STARTUP_WAIT`] for onboard to come up: its state subscriber and
    /// listener, and its setpoint publisher. The listener is made after the subscriber, and
    /// a state sent in between was received but its notification lost: nothing woke onboard
    /// for it, and in lock-step the flight controller waited
    /// [`LOCK_STEP_WAIT`](super::LOCK_STEP_WAIT) for an answer that came only with the next
    /// state (one lock-step timeout, at t = 0, in about one flight in seven on a loaded
    /// machine). A notification sent once the listener exists waits in it until onboard's
    /// loop runs.
    pub(super) fn await_onboard(&self, onboard: &mut Onboard) -> Result<(), FlyError> {
        let started = Instant::now();
        loop {
            let up = self
                .services
                .state
                .data
                .dynamic_config()
                .number_of_subscribers()
                > 0
                && self
                    .services
                    .setpoint
                    .data
                    .dynamic_config()
                    .number_of_publishers()
                    > 0
                && self
                    .services
                    .state
                    .event
                    .dynamic_config()
                    .number_of_listeners()
                    > 0;
            if up {
                return Ok(());
            }
            if onboard.died() {
                return Err(FlyError::ExitedBeforeUp);
            }
            if started.elapsed() > STARTUP_WAIT
                || signals::wait(&self.node, Duration::from_millis(10)).is_err()
            {
                return Err(FlyError::NotUp);
            }
        }
    }

    /// Uploads `mission` until onboard answers (resent every 0.5 s, for up to
    /// [`STARTUP_WAIT`]); an accept goes on, a reject is an error.
    pub(super) fn upload(&self, mission: &Mission) -> Result<(), FlyError> {
        let publisher = upload_publisher(&self.services)?;
        let notifier = self
            .services
            .upload
            .event
            .notifier_builder()
            .create()
            .map_err(|source| PortError::Notifier {
                port: "upload notifier",
                source,
            })?;
        let mut buf = vec![0u8; MAX_MISSION_BYTES];
        let bytes = mission.encode(&mut buf).map_err(FlyError::Encode)?;
        let id = u64::from(std::process::id()) << 16 | 1;
        let frame = UploadFrame { id, mission: bytes };
        let started = Instant::now();
        while started.elapsed() < STARTUP_WAIT {
            let mut loan = publisher
                .loan_slice_uninit(frame.len())
                .map_err(FlyError::UploadLoan)?
                .write_from_fn(|_| 0);
            frame.write(loan.payload_mut());
            loan.send().map_err(FlyError::UploadSend)?;
            let _ = notifier.notify();
            let resend = Instant::now() + Duration::from_millis(500);
            while Instant::now() < resend {
                while let Ok(Some(reply)) = self.reply_sub.receive() {
                    let r = *reply.payload();
                    if r.upload_id != id {
                        continue;
                    }
                    return if r.accepted == 1 {
                        Ok(())
                    } else {
                        Err(FlyError::Rejected(r.text().to_string()))
                    };
                }
                if signals::wait(&self.node, Duration::from_millis(10)).is_err() {
                    return Err(FlyError::Interrupted);
                }
            }
        }
        Err(FlyError::NoUploadAnswer)
    }
}

impl FcPorts {
    /// The FC's ports on `services`.
    fn open(services: &Services) -> Result<Self, FlyError> {
        let subscriber = |port: &'static str| {
            move |source| FlyError::Port(PortError::Subscriber { port, source })
        };
        // The state's single writer first: a second flight controller on this prefix and
        // root is refused here, naming them, before it reads anything.
        let Outlet {
            publisher: state_pub,
            notifier: state_note,
        } = services.state.outlet("state publisher")?;
        let sp_sub = services
            .setpoint
            .data
            .subscriber_builder()
            .create()
            .map_err(subscriber("setpoint subscriber"))?;
        let sp_listen = services
            .setpoint
            .event
            .listener_builder()
            .create()
            .map_err(|source| PortError::Listener {
                port: "setpoint listener",
                source,
            })?;
        Ok(Self {
            state_pub,
            state_note,
            sp_sub,
            sp_listen,
        })
    }
}
