//! The bridge's loop: MAVLink from the autopilot becomes `VehicleState` on iceoryx2, onboard's
//! `Setpoint`s become MAVLink (docs/protocol.md, "MAVLink"; docs/design.md, "The MAVLink
//! bridge").
//!
//! One thread: it reads what the UDP socket holds, handles it, drains onboard's setpoints,
//! runs its timers (heartbeat, re-sent setpoint, camera retry, mode request), and sleeps
//! [`POLL`] when nothing came (a socket timeout would wait in whole kernel ticks, 4 ms and
//! more: measured 7.9 ms median round trip in lock-step against 0.06 ms over iceoryx2).
//!
//! - A state is published for every `LOCAL_POSITION_NED` (or, from an autopilot that sends
//!   no `LOCAL_POSITION_NED` for [`ODOMETRY_ONLY_AFTER`], every `ODOMETRY`), with the newest
//!   heading (`ATTITUDE`), applied force (`ATTITUDE_TARGET`) and pictures taken
//!   (`CAMERA_IMAGE_CAPTURED`). Nothing else publishes one: when the MAVLink link falls
//!   silent, so do the states, and onboard holds as for a silent flight controller.
//! - Every setpoint of this bridge's run is sent as `SET_POSITION_TARGET_LOCAL_NED` at once,
//!   and the newest is re-sent whenever [`RESEND_AFTER`] passed without one, for up to
//!   [`RESEND_FOR`] after onboard's last; then the autopilot's own setpoint-loss failsafe
//!   applies (PX4's `COM_OF_LOSS_T`, ArduPilot's guided timeout).
//! - A new picture number: `MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW` along its axis, then
//!   `MAV_CMD_IMAGE_START_CAPTURE` with the number as its sequence, retried every
//!   [`CAPTURE_RETRY`] until `CAMERA_IMAGE_CAPTURED` acknowledges it.
//! - Bad input never stops the bridge: a datagram of garbage, a message with a NaN or a
//!   bad quaternion, a setpoint that cannot be encoded are counted (the first of each kind
//!   logged) and dropped.

use std::time::{Duration, Instant};

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use mavlink::dialects::common::{MavAutopilot, MavCmd, MavMessage, MavResult, MavType};
use mavlink::MavHeader;
use searchplan_link::cleanup::DeadNodes;
use searchplan_link::contract::{
    check_version, new_run_id, Setpoint, StateFlags, VehicleState, CONTRACT_VERSION,
};
use searchplan_link::services::{open_services, LinkConfig, Outlet, PortError, Services};
use searchplan_link::signals;

use crate::error::{BridgeError, Refusals};
use crate::mapping::{self, Airframe, Fix};
use crate::mode::{Autopilot, ModeEntry};
use crate::udp::{Address, Endpoint};

/// The sleep of a loop in which nothing came, wall time.
pub const POLL: Duration = Duration::from_micros(200);
/// The newest setpoint is re-sent when none was sent for this long (25 Hz at least).
pub const RESEND_AFTER: Duration = Duration::from_millis(40);
/// Re-sending stops this long after onboard's newest setpoint.
pub const RESEND_FOR: Duration = Duration::from_millis(500);
/// The companion heartbeat's period.
pub const HEARTBEAT_EVERY: Duration = Duration::from_secs(1);
/// A capture not acknowledged within this is commanded again.
pub const CAPTURE_RETRY: Duration = Duration::from_secs(1);
/// The autopilot is logged silent after this without a message.
pub const SILENT_AFTER: Duration = Duration::from_secs(1);
/// ODOMETRY makes the states when no LOCAL_POSITION_NED came for this long.
pub const ODOMETRY_ONLY_AFTER: Duration = Duration::from_secs(1);

/// How the bridge runs.
#[derive(Debug, Clone)]
pub struct Options {
    /// The iceoryx2 domain of onboard.
    pub link: LinkConfig,
    /// The autopilot's MAVLink address.
    pub mavlink: Address,
    /// The vehicle's mass and hover thrust.
    pub airframe: Airframe,
    /// Whose mode rules apply.
    pub autopilot: Autopilot,
    /// Flag the states lock-step (a simulated autopilot that waits for each answer).
    pub lock_step: bool,
    /// This bridge's MAVLink system and component ids.
    pub system_id: u8,
    /// See `system_id`.
    pub component_id: u8,
}

/// What the bridge did, for its log at the end.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Figures {
    /// States published.
    pub states: u64,
    /// Setpoints of this run sent (first time).
    pub setpoints: u64,
    /// Setpoints re-sent.
    pub resent: u64,
    /// Setpoints of another run (not sent).
    pub other_run: u64,
    /// Capture commands sent (retries included).
    pub captures: u64,
    /// Mode requests sent.
    pub mode_requests: u32,
}

/// The bridge: its iceoryx2 ports, its MAVLink endpoint and what it knows of the vehicle.
pub struct Bridge {
    options: Options,
    node: Node<ipc::Service>,
    _services: Services,
    state: Outlet<VehicleState>,
    setpoints: Subscriber<ipc::Service, Setpoint, ()>,
    endpoint: Endpoint,
    run_id: u64,
    sequence: u64,
    /// The autopilot's (system, component), from its heartbeat; (1, 1) before.
    target: (u8, u8),
    heading_rad: f64,
    force_n: Option<[f64; 3]>,
    shots_taken: u32,
    last_local_position: Option<Instant>,
    last_heard: Option<Instant>,
    silent: bool,
    newest: Option<(MavMessage, Instant)>,
    last_sent: Option<Instant>,
    last_heartbeat: Option<Instant>,
    capture: Option<Capture>,
    mode: ModeEntry,
    /// Refused input, counted.
    pub refusals: Refusals,
    /// What was done.
    pub figures: Figures,
}

/// The picture commanded and not yet acknowledged.
#[derive(Debug, Clone, Copy)]
struct Capture {
    shot: u32,
    axis: [f64; 3],
    sent_at: Instant,
    confirmation: u8,
}

impl Bridge {
    /// Opens the iceoryx2 ports (the state's one writer: the bridge is onboard's flight
    /// controller) and the MAVLink socket.
    pub fn open(options: Options) -> Result<Self, BridgeError> {
        let dead = options.link.remove_dead_nodes()?;
        if dead != DeadNodes::default() {
            eprintln!("searchplan-bridge: {dead}");
        }
        let node = options.link.node("searchplan-bridge")?;
        let services = open_services(&node)?;
        let state = services.state.outlet("state publisher")?;
        let setpoints = services
            .setpoint
            .data
            .subscriber_builder()
            .create()
            .map_err(|source| PortError::Subscriber {
                port: "setpoint subscriber",
                source,
            })?;
        let endpoint = Endpoint::open(options.mavlink, options.system_id, options.component_id)?;
        Ok(Self {
            mode: ModeEntry::new(options.autopilot),
            options,
            node,
            _services: services,
            state,
            setpoints,
            endpoint,
            run_id: new_run_id(),
            sequence: 0,
            target: (1, 1),
            heading_rad: 0.0,
            force_n: None,
            shots_taken: 0,
            last_local_position: None,
            last_heard: None,
            silent: false,
            newest: None,
            last_sent: None,
            last_heartbeat: None,
            capture: None,
            refusals: Refusals::default(),
            figures: Figures::default(),
        })
    }

    /// The MAVLink socket's address (its port, when 0 was asked).
    pub fn local_addr(&self) -> std::io::Result<std::net::SocketAddr> {
        self.endpoint.local_addr()
    }

    /// What the MAVLink socket received and sent.
    pub fn counts(&self) -> crate::udp::Counts {
        self.endpoint.counts()
    }

    /// Runs until SIGINT or SIGTERM.
    pub fn run(&mut self) -> Result<(), BridgeError> {
        while signals::wait(&self.node, Duration::ZERO).is_ok() {
            let messages = self.endpoint.receive(Duration::ZERO)?;
            let now = Instant::now();
            let idle = messages.is_empty();
            if !messages.is_empty() {
                self.last_heard = Some(now);
                if self.silent {
                    eprintln!("searchplan-bridge: the autopilot speaks again");
                    self.silent = false;
                }
            }
            for (header, message) in messages {
                self.on_message(header, message, now)?;
            }
            let sent = self.figures.setpoints;
            self.take_setpoints(now)?;
            self.timers(Instant::now())?;
            if idle && sent == self.figures.setpoints {
                std::thread::sleep(POLL);
            }
        }
        self.figures.mode_requests = self.mode.requests;
        Ok(())
    }

    /// One message from the autopilot.
    fn on_message(
        &mut self,
        header: MavHeader,
        message: MavMessage,
        now: Instant,
    ) -> Result<(), BridgeError> {
        match message {
            MavMessage::HEARTBEAT(hb) => {
                let autopilot = !matches!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_INVALID)
                    && !matches!(
                        hb.mavtype,
                        MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER
                    );
                if autopilot {
                    self.target = (header.system_id, header.component_id);
                    self.mode.heartbeat(hb.custom_mode);
                }
            }
            MavMessage::LOCAL_POSITION_NED(m) => match mapping::fix_from_local_position(&m) {
                Ok(fix) => {
                    self.last_local_position = Some(now);
                    self.publish(fix)?;
                }
                Err(e) => self.refusals.input(&e),
            },
            MavMessage::ODOMETRY(m) => match mapping::fix_from_odometry(&m) {
                Ok((fix, heading)) => {
                    self.heading_rad = heading;
                    let only = self
                        .last_local_position
                        .is_none_or(|at| now.duration_since(at) >= ODOMETRY_ONLY_AFTER);
                    if only {
                        self.publish(fix)?;
                    }
                }
                Err(e) => self.refusals.input(&e),
            },
            MavMessage::ATTITUDE(m) => match mapping::heading_from_attitude(&m) {
                Ok(h) => self.heading_rad = h,
                Err(e) => self.refusals.input(&e),
            },
            MavMessage::ATTITUDE_TARGET(m) => {
                match mapping::force_from_attitude_target(&m, &self.options.airframe) {
                    Ok(f) => self.force_n = Some(f),
                    Err(e) => self.refusals.input(&e),
                }
            }
            MavMessage::CAMERA_IMAGE_CAPTURED(m) => {
                if let Some(n) = mapping::shots_from_capture(&m) {
                    self.shots_taken = self.shots_taken.max(n);
                    if self.capture.is_some_and(|c| c.shot <= self.shots_taken) {
                        self.capture = None;
                    }
                }
            }
            MavMessage::COMMAND_ACK(ack)
                if !matches!(
                    ack.result,
                    MavResult::MAV_RESULT_ACCEPTED | MavResult::MAV_RESULT_IN_PROGRESS
                ) =>
            {
                eprintln!(
                    "searchplan-bridge: the autopilot answered {:?} with {:?}",
                    ack.command, ack.result
                );
            }
            _ => {}
        }
        Ok(())
    }

    /// Publishes the state of `fix` with what is known besides.
    fn publish(&mut self, fix: Fix) -> Result<(), BridgeError> {
        let flags = if self.options.lock_step {
            StateFlags(StateFlags::LOCK_STEP)
        } else {
            StateFlags(0)
        };
        let state = VehicleState {
            version: CONTRACT_VERSION,
            sequence: self.sequence,
            time_s: fix.time_s,
            position_m: fix.position_m,
            velocity_mps: fix.velocity_mps,
            heading_rad: self.heading_rad,
            flags,
            shots_taken: self.shots_taken,
            applied_force_n: self
                .force_n
                .unwrap_or_else(|| self.options.airframe.hover_force_n()),
            run_id: self.run_id,
        };
        self.sequence += 1;
        self.state
            .publisher
            .send_copy(state)
            .map_err(BridgeError::StateSend)?;
        let _ = self.state.notifier.notify();
        self.figures.states += 1;
        Ok(())
    }

    /// Sends every setpoint of this run that came from onboard.
    fn take_setpoints(&mut self, now: Instant) -> Result<(), BridgeError> {
        while let Ok(Some(sample)) = self.setpoints.receive() {
            let sp = *sample.payload();
            drop(sample);
            if sp.run_id != self.run_id {
                self.figures.other_run += 1;
                continue;
            }
            if let Err(e) = check_version(sp.version) {
                self.refusals.version(&e);
                continue;
            }
            let target = match mapping::position_target(&sp, &self.options.airframe, self.target) {
                Ok(t) => t,
                Err(e) => {
                    self.refusals.output(&e);
                    continue;
                }
            };
            let owed = sp.camera_shot > self.shots_taken
                && self.capture.is_none_or(|c| c.shot < sp.camera_shot);
            if owed {
                self.capture = Some(Capture {
                    shot: sp.camera_shot,
                    axis: sp.camera_axis,
                    sent_at: now,
                    confirmation: 0,
                });
                self.command_capture()?;
            }
            let message = MavMessage::SET_POSITION_TARGET_LOCAL_NED(target);
            self.endpoint.send(&message)?;
            self.figures.setpoints += 1;
            self.mode.streamed(now);
            self.newest = Some((message, now));
            self.last_sent = Some(now);
        }
        Ok(())
    }

    /// Points the gimbal and triggers the capture owed.
    fn command_capture(&mut self) -> Result<(), BridgeError> {
        let Some(c) = self.capture else {
            return Ok(());
        };
        if let Some(gimbal) = mapping::gimbal_command(c.axis, self.target) {
            self.endpoint.send(&MavMessage::COMMAND_LONG(gimbal))?;
        }
        let capture = mapping::capture_command(c.shot, self.target, c.confirmation);
        self.endpoint.send(&MavMessage::COMMAND_LONG(capture))?;
        self.figures.captures += 1;
        Ok(())
    }

    /// Heartbeat, re-sent setpoint, capture retry, mode request, silence.
    fn timers(&mut self, now: Instant) -> Result<(), BridgeError> {
        if self
            .last_heartbeat
            .is_none_or(|at| now.duration_since(at) >= HEARTBEAT_EVERY)
        {
            self.endpoint
                .send(&MavMessage::HEARTBEAT(mapping::heartbeat()))?;
            self.last_heartbeat = Some(now);
        }
        if let Some((message, received)) = &self.newest {
            let fresh = now.duration_since(*received) < RESEND_FOR;
            let due = self
                .last_sent
                .is_none_or(|at| now.duration_since(at) >= RESEND_AFTER);
            if fresh && due {
                let message = message.clone();
                self.endpoint.send(&message)?;
                self.figures.resent += 1;
                self.mode.streamed(now);
                self.last_sent = Some(now);
            } else if !fresh {
                self.mode.stream_stopped();
            }
        }
        if let Some(c) = &mut self.capture {
            if now.duration_since(c.sent_at) >= CAPTURE_RETRY {
                c.sent_at = now;
                c.confirmation = c.confirmation.saturating_add(1);
                self.command_capture()?;
            }
        }
        if let Some((base, custom)) = self.mode.due(now) {
            let request = mapping::command(
                MavCmd::MAV_CMD_DO_SET_MODE,
                self.target,
                0,
                [base, custom, 0.0, 0.0, 0.0, 0.0, 0.0],
            );
            self.endpoint.send(&MavMessage::COMMAND_LONG(request))?;
        }
        if !self.silent
            && self
                .last_heard
                .is_some_and(|at| now.duration_since(at) >= SILENT_AFTER)
        {
            eprintln!(
                "searchplan-bridge: the autopilot is silent: no states for onboard until it \
                 speaks again"
            );
            self.silent = true;
        }
        Ok(())
    }
}
