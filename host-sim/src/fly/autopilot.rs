//! The simulated autopilot's MAVLink side (`host-sim fly --link mavlink`): the flight
//! controller's states go out as PX4 streams them, the bridge's setpoints and commands come
//! in and become the contract's `Setpoint`s that [`crate::fc::FlightController`] flies
//! (docs/protocol.md, "MAVLink"; the bridge is `searchplan-bridge`).
//!
//! The frame conversions here are written from MAVLink's definitions, not taken from the
//! bridge, so that a convention wrong on one side shows in the flight: NED is x north, y
//! east, z down; our world is x east, y north, z up.
//!
//! Per state, in this order: `CAMERA_IMAGE_CAPTURED` (when a picture was newly taken),
//! `ATTITUDE` (the yaw), `ATTITUDE_TARGET` (the applied force as PX4's thrust: direction
//! by quaternion, size `|F| / (m g) * hover_thrust`), then `LOCAL_POSITION_NED`, which the
//! bridge turns into the state. A `HEARTBEAT` (a PX4 quadrotor) goes out once a second.
//!
//! In: `SET_POSITION_TARGET_LOCAL_NED` (Track, or Hold when velocity and acceleration are
//! ignored); one older than the newest received (a re-send that crossed a newer one) is not
//! flown. The answer to a state in lock-step is the setpoint stamped with its
//! `time_boot_ms`. `MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW` sets the camera axis,
//! `MAV_CMD_IMAGE_START_CAPTURE` (param4 its sequence number) owes a picture, put on the
//! setpoints flown until it is taken; a sequence number already taken is acknowledged
//! again. `MAV_CMD_DO_SET_MODE` sets the mode the heartbeat reports.

use std::time::{Duration, Instant};

use planner_core::dynamics::GRAVITY_MPS2;
use searchplan_bridge::mavlink::dialects::common::{
    AttitudeTargetTypemask, MavAutopilot, MavBool, MavCmd, MavFrame, MavMessage, MavModeFlag,
    MavResult, MavState, MavType, PositionTargetTypemask, ATTITUDE_DATA, ATTITUDE_TARGET_DATA,
    CAMERA_IMAGE_CAPTURED_DATA, COMMAND_ACK_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA,
    LOCAL_POSITION_NED_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use searchplan_bridge::udp::{Address, Endpoint, IoError, OpenError};
use searchplan_link::contract::{Setpoint, SetpointMode, VehicleState, CONTRACT_VERSION};

use crate::report::MavlinkFigures;

/// The autopilot's MAVLink system and component.
const SYSTEM: (u8, u8) = (1, 1);

/// The simulated autopilot's MAVLink endpoint and what it has heard.
pub(super) struct Autopilot {
    endpoint: Endpoint,
    mass_kg: f64,
    hover_thrust: f64,
    run_id: u64,
    newest_ms: Option<u32>,
    last_state: Option<(u32, u64)>,
    axis: [f64; 3],
    owed: Option<(u32, [f64; 3])>,
    reported: u32,
    custom_mode: u32,
    last_heartbeat: Option<Instant>,
    setpoints: u64,
    inbox: Vec<Setpoint>,
    bridge_heard: bool,
    pub(super) figures: MavlinkFigures,
}

impl Autopilot {
    /// An autopilot on a fresh loopback port, of a vehicle of `mass_kg` hovering at
    /// `hover_thrust`; its setpoints carry `run_id` (the bridge flies only its own run's).
    pub(super) fn open(mass_kg: f64, hover_thrust: f64, run_id: u64) -> Result<Self, OpenError> {
        let any: std::net::SocketAddr = ([127, 0, 0, 1], 0).into();
        Ok(Self {
            endpoint: Endpoint::open(Address::In(any), SYSTEM.0, SYSTEM.1)?,
            mass_kg,
            hover_thrust,
            run_id,
            newest_ms: None,
            last_state: None,
            axis: [0.0, 1.0, 0.0],
            owed: None,
            reported: 0,
            custom_mode: 0,
            last_heartbeat: None,
            setpoints: 0,
            inbox: Vec::new(),
            bridge_heard: false,
            figures: MavlinkFigures::default(),
        })
    }

    /// Stamps the setpoints with the flight's run (the bridge has already dropped those of
    /// other runs: MAVLink carries none).
    pub(super) fn set_run_id(&mut self, run_id: u64) {
        self.run_id = run_id;
    }

    /// The port the bridge is to send to.
    pub(super) fn port(&self) -> u16 {
        self.endpoint.local_addr().map_or(0, |a| a.port())
    }

    /// True once the bridge's heartbeat came.
    pub(super) fn bridge_heard(&self) -> bool {
        self.bridge_heard
    }

    /// Sends the messages of `state` (see the module documentation).
    pub(super) fn send_state(&mut self, state: &VehicleState) -> Result<(), IoError> {
        let now = Instant::now();
        if self
            .last_heartbeat
            .is_none_or(|at| now.duration_since(at) >= Duration::from_secs(1))
        {
            self.last_heartbeat = Some(now);
            self.send(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: self.custom_mode,
                mavtype: MavType::MAV_TYPE_QUADROTOR,
                autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
                base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            }))?;
        }
        let ms = (state.time_s * 1e3).round() as u32;
        if state.shots_taken > self.reported {
            self.reported = state.shots_taken;
            if self.owed.is_some_and(|(n, _)| n <= self.reported) {
                self.owed = None;
            }
            self.send_captured(ms)?;
        }
        // ENU yaw from east toward north; NED yaw from north toward east.
        let yaw = core::f64::consts::FRAC_PI_2 - state.heading_rad;
        self.send(MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            yaw: yaw.sin().atan2(yaw.cos()) as f32,
            ..ATTITUDE_DATA::default()
        }))?;
        self.send(MavMessage::ATTITUDE_TARGET(
            self.thrust(ms, state.applied_force_n),
        ))?;
        let [e, n, u] = state.position_m;
        let [ve, vn, vu] = state.velocity_mps;
        self.send(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms,
            x: n as f32,
            y: e as f32,
            z: -u as f32,
            vx: vn as f32,
            vy: ve as f32,
            vz: -vu as f32,
        }))?;
        self.last_state = Some((ms, state.sequence));
        Ok(())
    }

    /// `ATTITUDE_TARGET` of the force `f` (ENU newtons): the body's up axis (FRD's `-z`)
    /// along it, by the shortest rotation from level.
    fn thrust(&self, ms: u32, f: [f64; 3]) -> ATTITUDE_TARGET_DATA {
        let size = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        // The direction in NED; level (straight up, NED -z) for no force.
        let b = if size > 1e-9 {
            [f[1] / size, f[0] / size, -f[2] / size]
        } else {
            [0.0, 0.0, -1.0]
        };
        // Rotation taking a = (0, 0, -1) to b: axis a x b = (b_y, -b_x, 0), w = 1 + a.b.
        let (w, x, y) = (1.0 - b[2], b[1], -b[0]);
        let norm = (w * w + x * x + y * y).sqrt();
        let q = if norm > 1e-9 {
            [w / norm, x / norm, y / norm, 0.0]
        } else {
            [0.0, 1.0, 0.0, 0.0]
        };
        ATTITUDE_TARGET_DATA {
            time_boot_ms: ms,
            q: q.map(|c| c as f32),
            thrust: (size / (self.mass_kg * GRAVITY_MPS2) * self.hover_thrust) as f32,
            type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
            ..ATTITUDE_TARGET_DATA::default()
        }
    }

    fn send_captured(&mut self, ms: u32) -> Result<(), IoError> {
        let index = i32::try_from(self.reported).unwrap_or(i32::MAX) - 1;
        self.send(MavMessage::CAMERA_IMAGE_CAPTURED(
            CAMERA_IMAGE_CAPTURED_DATA {
                time_boot_ms: ms,
                image_index: index,
                capture_result: MavBool::MAV_BOOL_TRUE,
                camera_id: 0,
                ..CAMERA_IMAGE_CAPTURED_DATA::default()
            },
        ))
    }

    fn send(&mut self, message: MavMessage) -> Result<(), IoError> {
        self.endpoint.send(&message).map(|_| ())
    }

    /// Waits up to `timeout` for messages and handles them; true when any came.
    pub(super) fn wait(&mut self, timeout: Duration) -> Result<bool, IoError> {
        let messages = self.endpoint.receive(timeout)?;
        let any = !messages.is_empty();
        for (_, message) in messages {
            self.figures.messages_received += 1;
            self.handle(message)?;
        }
        let counts = self.endpoint.counts();
        self.figures.garbage_datagrams = counts.garbage;
        Ok(any)
    }

    /// The setpoints that came since the last call.
    pub(super) fn take(&mut self) -> Vec<Setpoint> {
        std::mem::take(&mut self.inbox)
    }

    fn handle(&mut self, message: MavMessage) -> Result<(), IoError> {
        match message {
            MavMessage::HEARTBEAT(hb) => {
                if matches!(hb.mavtype, MavType::MAV_TYPE_ONBOARD_CONTROLLER) {
                    self.bridge_heard = true;
                }
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => self.setpoint(&m),
            MavMessage::COMMAND_LONG(c) => self.command(&c)?,
            _ => {}
        }
        Ok(())
    }

    fn setpoint(&mut self, m: &SET_POSITION_TARGET_LOCAL_NED_DATA) {
        if !matches!(m.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED) {
            self.figures.setpoints_refused += 1;
            return;
        }
        if self.newest_ms.is_some_and(|newest| m.time_boot_ms < newest) {
            self.figures.setpoints_stale += 1;
            return;
        }
        self.newest_ms = Some(m.time_boot_ms);
        self.setpoints += 1;
        let hold = m
            .type_mask
            .contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE);
        let f = |v: f32| f64::from(v);
        // NED acceleration, gravity excluded, back to the ENU force with gravity.
        let force_n = [
            self.mass_kg * f(m.afy),
            self.mass_kg * f(m.afx),
            self.mass_kg * (GRAVITY_MPS2 - f(m.afz)),
        ];
        let yaw = core::f64::consts::FRAC_PI_2 - f(m.yaw);
        let answers = self
            .last_state
            .filter(|(ms, _)| *ms == m.time_boot_ms)
            .map_or(u64::MAX, |(_, sequence)| sequence);
        let (shot, axis) = self.owed.unwrap_or((0, self.axis));
        self.inbox.push(Setpoint {
            version: CONTRACT_VERSION,
            mode: if hold {
                SetpointMode::Hold
            } else {
                SetpointMode::Track
            }
            .into(),
            camera_shot: shot,
            sequence: self.setpoints,
            state_sequence: answers,
            time_s: f64::from(m.time_boot_ms) / 1e3,
            position_m: [f(m.y), f(m.x), -f(m.z)],
            velocity_mps: if hold {
                [0.0; 3]
            } else {
                [f(m.vy), f(m.vx), -f(m.vz)]
            },
            force_n: if hold {
                [0.0, 0.0, self.mass_kg * GRAVITY_MPS2]
            } else {
                force_n
            },
            heading_rad: yaw.sin().atan2(yaw.cos()),
            camera_axis: axis,
            run_id: self.run_id,
        });
    }

    fn command(&mut self, c: &COMMAND_LONG_DATA) -> Result<(), IoError> {
        let result = match c.command {
            MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW => {
                let (pitch, yaw) = (f64::from(c.param1).to_radians(), f64::from(c.param2));
                let yaw = yaw.to_radians();
                if pitch.is_finite() && yaw.is_finite() {
                    // Pitch up from the horizon, yaw from north toward east: ENU.
                    self.axis = [
                        pitch.cos() * yaw.sin(),
                        pitch.cos() * yaw.cos(),
                        pitch.sin(),
                    ];
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    MavResult::MAV_RESULT_DENIED
                }
            }
            MavCmd::MAV_CMD_IMAGE_START_CAPTURE => {
                self.figures.capture_commands += 1;
                let sequence = c.param4;
                if !(sequence.is_finite() && sequence >= 1.0 && c.param3 == 1.0) {
                    MavResult::MAV_RESULT_DENIED
                } else {
                    let n = sequence as u32;
                    if n <= self.reported {
                        // Taken already: the acknowledgement was lost.
                        let ms = self.last_state.map_or(0, |(ms, _)| ms);
                        self.send_captured(ms)?;
                    } else if self.owed.is_none_or(|(owed, _)| owed < n) {
                        self.owed = Some((n, self.axis));
                    }
                    MavResult::MAV_RESULT_ACCEPTED
                }
            }
            MavCmd::MAV_CMD_DO_SET_MODE => {
                self.figures.mode_requests += 1;
                self.figures
                    .setpoints_before_mode_request
                    .get_or_insert(self.setpoints);
                // PX4's custom main mode in bits 16..24.
                self.custom_mode = (c.param2 as u32) << 16;
                MavResult::MAV_RESULT_ACCEPTED
            }
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        };
        self.send(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: c.command,
            result,
        }))
    }
}
