//! The message mapping between the contract (`searchplan_link::contract`) and MAVLink's
//! common dialect, without I/O (docs/protocol.md, "MAVLink"). Every function checks what it
//! reads: a message with a NaN, an impossible time or a quaternion that is no rotation is
//! refused with an [`InputError`] naming the message and field, never flown or forwarded.

use mavlink::dialects::common::{
    MavAutopilot, MavBool, MavCmd, MavFrame, MavModeFlag, MavState, MavType,
    PositionTargetTypemask, ATTITUDE_DATA, ATTITUDE_TARGET_DATA, CAMERA_IMAGE_CAPTURED_DATA,
    COMMAND_LONG_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, ODOMETRY_DATA,
    SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use planner_core::dynamics::GRAVITY_MPS2;
use searchplan_link::contract::{Setpoint, SetpointMode};

use crate::frame::{enu_to_ned, ned_to_enu, rotate, yaw_enu_to_ned, yaw_ned_to_enu};

/// What the bridge knows of the vehicle: its mass (for the acceleration feed-forward and
/// the thrust) and its hover thrust (PX4's `MPC_THR_HOVER`: the normalised thrust that
/// holds the vehicle's weight).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Airframe {
    /// Mass, kilograms.
    pub mass_kg: f64,
    /// Normalised thrust (0..1) that hovers.
    pub hover_thrust: f64,
}

impl Airframe {
    /// The hover force in the world frame (ENU), newtons: `[0, 0, m g]`.
    pub fn hover_force_n(&self) -> [f64; 3] {
        [0.0, 0.0, self.mass_kg * GRAVITY_MPS2]
    }
}

/// A MAVLink message the bridge refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A field is NaN or infinite.
    #[error("{message}.{field} is not finite")]
    NotFinite {
        /// The message.
        message: &'static str,
        /// The field.
        field: &'static str,
    },
    /// The attitude quaternion is not a unit quaternion.
    #[error("{message}.q is no rotation (not a unit quaternion)")]
    Quaternion {
        /// The message.
        message: &'static str,
    },
    /// A frame the bridge does not convert.
    #[error("{message}.{field} is frame {frame:?}, which the bridge does not convert")]
    Frame {
        /// The message.
        message: &'static str,
        /// The field.
        field: &'static str,
        /// The frame found.
        frame: MavFrame,
    },
}

/// A setpoint the bridge cannot put into `SET_POSITION_TARGET_LOCAL_NED`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutputError {
    /// A field is NaN or infinite.
    #[error("setpoint {field} is not finite")]
    NotFinite {
        /// The field.
        field: &'static str,
    },
    /// The mode code is unknown.
    #[error("setpoint mode code {0} is unknown")]
    Mode(u8),
    /// The time does not fit `time_boot_ms` (negative, or beyond 49 days).
    #[error("setpoint time {0} s does not fit time_boot_ms")]
    Time(f64),
}

/// A position and velocity fix in the world frame (ENU), on the autopilot's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Seconds since the autopilot booted.
    pub time_s: f64,
    /// Metres, ENU.
    pub position_m: [f64; 3],
    /// Metres per second, ENU.
    pub velocity_mps: [f64; 3],
}

fn finite(message: &'static str, fields: &[(&'static str, f64)]) -> Result<(), InputError> {
    match fields.iter().find(|(_, v)| !v.is_finite()) {
        Some(&(field, _)) => Err(InputError::NotFinite { message, field }),
        None => Ok(()),
    }
}

/// A message's `x, y, z, vx, vy, vz`, checked finite.
fn position_velocity(message: &'static str, values: [f32; 6]) -> Result<[f64; 6], InputError> {
    let names = ["x", "y", "z", "vx", "vy", "vz"];
    let fields: [(&'static str, f64); 6] =
        core::array::from_fn(|i| (names[i], f64::from(values[i])));
    finite(message, &fields)?;
    Ok(fields.map(|(_, v)| v))
}

/// `LOCAL_POSITION_NED` as a fix in ENU.
pub fn fix_from_local_position(m: &LOCAL_POSITION_NED_DATA) -> Result<Fix, InputError> {
    let v = position_velocity("LOCAL_POSITION_NED", [m.x, m.y, m.z, m.vx, m.vy, m.vz])?;
    Ok(Fix {
        time_s: f64::from(m.time_boot_ms) / 1e3,
        position_m: ned_to_enu([v[0], v[1], v[2]]),
        velocity_mps: ned_to_enu([v[3], v[4], v[5]]),
    })
}

/// `ODOMETRY` as a fix in ENU and a yaw (ENU). The pose must be in `MAV_FRAME_LOCAL_NED`
/// (or `LOCAL_FRD`, which PX4 uses for the same frame when its heading has no north
/// reference); the velocity in that frame or in the body frame (`BODY_FRD`, PX4's choice),
/// which is rotated by the attitude.
pub fn fix_from_odometry(m: &ODOMETRY_DATA) -> Result<(Fix, f64), InputError> {
    const MESSAGE: &str = "ODOMETRY";
    let v = position_velocity(MESSAGE, [m.x, m.y, m.z, m.vx, m.vy, m.vz])?;
    if !matches!(
        m.frame_id,
        MavFrame::MAV_FRAME_LOCAL_NED | MavFrame::MAV_FRAME_LOCAL_FRD
    ) {
        return Err(InputError::Frame {
            message: MESSAGE,
            field: "frame_id",
            frame: m.frame_id,
        });
    }
    let body_velocity = [v[3], v[4], v[5]];
    let velocity_ned = match m.child_frame_id {
        MavFrame::MAV_FRAME_LOCAL_NED | MavFrame::MAV_FRAME_LOCAL_FRD => body_velocity,
        MavFrame::MAV_FRAME_BODY_FRD => {
            rotate(m.q, body_velocity).ok_or(InputError::Quaternion { message: MESSAGE })?
        }
        frame => {
            return Err(InputError::Frame {
                message: MESSAGE,
                field: "child_frame_id",
                frame,
            })
        }
    };
    let forward =
        rotate(m.q, [1.0, 0.0, 0.0]).ok_or(InputError::Quaternion { message: MESSAGE })?;
    let yaw_ned = forward[1].atan2(forward[0]);
    let fix = Fix {
        time_s: m.time_usec as f64 / 1e6,
        position_m: ned_to_enu([v[0], v[1], v[2]]),
        velocity_mps: ned_to_enu(velocity_ned),
    };
    Ok((fix, yaw_ned_to_enu(yaw_ned)))
}

/// `ATTITUDE`'s yaw as an ENU heading.
pub fn heading_from_attitude(m: &ATTITUDE_DATA) -> Result<f64, InputError> {
    let yaw = f64::from(m.yaw);
    finite("ATTITUDE", &[("yaw", yaw)])?;
    Ok(yaw_ned_to_enu(yaw))
}

/// The force the autopilot applies, ENU newtons, from `ATTITUDE_TARGET`: its thrust
/// setpoint along the body's up axis (`-z` of FRD) rotated by the target attitude,
/// `thrust / hover_thrust * m g` in size (PX4's linear thrust model, docs/protocol.md
/// "MAVLink").
pub fn force_from_attitude_target(
    m: &ATTITUDE_TARGET_DATA,
    airframe: &Airframe,
) -> Result<[f64; 3], InputError> {
    const MESSAGE: &str = "ATTITUDE_TARGET";
    let thrust = f64::from(m.thrust);
    finite(MESSAGE, &[("thrust", thrust)])?;
    let up_ned =
        rotate(m.q, [0.0, 0.0, -1.0]).ok_or(InputError::Quaternion { message: MESSAGE })?;
    let size = thrust / airframe.hover_thrust * airframe.mass_kg * GRAVITY_MPS2;
    Ok(ned_to_enu(up_ned.map(|c| c * size)))
}

/// The pictures taken that `CAMERA_IMAGE_CAPTURED` acknowledges: its zero-based
/// `image_index` plus one, the contract's `shots_taken`; `None` for a failed capture
/// (`capture_result` not 1) or a negative index.
pub fn shots_from_capture(m: &CAMERA_IMAGE_CAPTURED_DATA) -> Option<u32> {
    if m.capture_result != MavBool::MAV_BOOL_TRUE {
        return None;
    }
    u32::try_from(m.image_index)
        .ok()
        .map(|i| i.saturating_add(1))
}

/// Bits of `type_mask` for a setpoint of `mode`. Track flies position, velocity,
/// acceleration (feed-forward) and yaw; Hold and Land fly position and yaw (velocity and
/// acceleration ignored). The yaw rate is always ignored; bit 9 (force) stays clear: the
/// acceleration fields are accelerations.
pub fn type_mask(mode: SetpointMode) -> PositionTargetTypemask {
    let rate = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
    match mode {
        SetpointMode::Track => rate,
        SetpointMode::Hold | SetpointMode::Land => {
            rate | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VY_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VZ_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
        }
    }
}

/// Longest time `time_boot_ms` holds, seconds.
const MAX_BOOT_S: f64 = u32::MAX as f64 / 1e3;

/// A setpoint as `SET_POSITION_TARGET_LOCAL_NED` for `target` (system, component), in
/// `MAV_FRAME_LOCAL_NED`: `time_boot_ms` its time, position and velocity in NED, the
/// acceleration `force_n / m - g` (the planned input less gravity: what PX4 adds as thrust
/// feed-forward), yaw in NED.
pub fn position_target(
    sp: &Setpoint,
    airframe: &Airframe,
    target: (u8, u8),
) -> Result<SET_POSITION_TARGET_LOCAL_NED_DATA, OutputError> {
    let mode = sp.mode().map_err(|_| OutputError::Mode(sp.mode))?;
    let named = [
        ("time_s", [sp.time_s; 3]),
        ("position_m", sp.position_m),
        ("velocity_mps", sp.velocity_mps),
        ("force_n", sp.force_n),
        ("heading_rad", [sp.heading_rad; 3]),
    ];
    if let Some((field, _)) = named.iter().find(|(_, v)| v.iter().any(|c| !c.is_finite())) {
        return Err(OutputError::NotFinite { field });
    }
    if !(0.0..=MAX_BOOT_S).contains(&sp.time_s) {
        return Err(OutputError::Time(sp.time_s));
    }
    let p = enu_to_ned(sp.position_m);
    let v = enu_to_ned(sp.velocity_mps);
    let mut a_enu = sp.force_n.map(|f| f / airframe.mass_kg);
    a_enu[2] -= GRAVITY_MPS2;
    let a = enu_to_ned(a_enu);
    Ok(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: (sp.time_s * 1e3).round() as u32,
        target_system: target.0,
        target_component: target.1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        type_mask: type_mask(mode),
        x: p[0] as f32,
        y: p[1] as f32,
        z: p[2] as f32,
        vx: v[0] as f32,
        vy: v[1] as f32,
        vz: v[2] as f32,
        afx: a[0] as f32,
        afy: a[1] as f32,
        afz: a[2] as f32,
        yaw: yaw_enu_to_ned(sp.heading_rad) as f32,
        yaw_rate: 0.0,
    })
}

/// A `COMMAND_LONG` for `target` with `command` and its seven parameters.
pub fn command(
    command: MavCmd,
    target: (u8, u8),
    confirmation: u8,
    params: [f32; 7],
) -> COMMAND_LONG_DATA {
    COMMAND_LONG_DATA {
        target_system: target.0,
        target_component: target.1,
        command,
        confirmation,
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: params[3],
        param5: params[4],
        param6: params[5],
        param7: params[6],
    }
}

/// `MAV_CMD_IMAGE_START_CAPTURE` of picture `shot`: one image (param3 = 1, param2 interval
/// 0), param4 the capture sequence number, which the camera uses to ignore a resent
/// command it already carried out.
pub fn capture_command(shot: u32, target: (u8, u8), confirmation: u8) -> COMMAND_LONG_DATA {
    command(
        MavCmd::MAV_CMD_IMAGE_START_CAPTURE,
        target,
        confirmation,
        [0.0, 0.0, 1.0, shot as f32, 0.0, 0.0, 0.0],
    )
}

/// `MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW` pointing the camera along `axis` (ENU unit vector):
/// pitch up from the horizon and yaw from north, degrees, the yaw locked to north (flag
/// `GIMBAL_MANAGER_FLAGS_YAW_LOCK`, 16). `None` when the axis is no direction.
pub fn gimbal_command(axis: [f64; 3], target: (u8, u8)) -> Option<COMMAND_LONG_DATA> {
    let norm = axis.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !norm.is_finite() || norm < 1e-6 {
        return None;
    }
    let [e, n, u] = axis.map(|c| c / norm);
    let pitch = u.clamp(-1.0, 1.0).asin().to_degrees();
    let yaw = e.atan2(n).to_degrees();
    Some(command(
        MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        target,
        0,
        [pitch as f32, yaw as f32, f32::NAN, f32::NAN, 16.0, 0.0, 0.0],
    ))
}

/// The companion computer's `HEARTBEAT` (`MAV_TYPE_ONBOARD_CONTROLLER`, no autopilot).
pub fn heartbeat() -> HEARTBEAT_DATA {
    HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use searchplan_link::contract::CONTRACT_VERSION;

    const AIRFRAME: Airframe = Airframe {
        mass_kg: 2.0,
        hover_thrust: 0.5,
    };

    fn setpoint(mode: SetpointMode) -> Setpoint {
        Setpoint {
            version: CONTRACT_VERSION,
            mode: mode.into(),
            camera_shot: 0,
            sequence: 1,
            state_sequence: 1,
            time_s: 12.34,
            // 5 m east, 10 m north, 20 m up; flying 3 m/s north, climbing 1 m/s.
            position_m: [5.0, 10.0, 20.0],
            velocity_mps: [0.0, 3.0, 1.0],
            // The hover force plus 2 N east.
            force_n: [2.0, 0.0, 2.0 * GRAVITY_MPS2],
            heading_rad: core::f64::consts::FRAC_PI_2,
            camera_axis: [1.0, 0.0, 0.0],
            run_id: 7,
        }
    }

    #[test]
    fn a_track_setpoint_becomes_a_ned_target_with_feed_forward() {
        let t = position_target(&setpoint(SetpointMode::Track), &AIRFRAME, (1, 1)).unwrap();
        assert_eq!(t.time_boot_ms, 12_340);
        assert_eq!((t.x, t.y, t.z), (10.0, 5.0, -20.0));
        assert_eq!((t.vx, t.vy, t.vz), (3.0, 0.0, -1.0));
        // 2 N east on 2 kg: 1 m/s^2 east (NED y); the hover force is no acceleration.
        assert_eq!((t.afx, t.afy), (0.0, 1.0));
        assert!(t.afz.abs() < 1e-6, "{}", t.afz);
        // Facing north: NED yaw 0.
        assert!(t.yaw.abs() < 1e-6);
        assert_eq!(t.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
        assert_eq!(t.type_mask.bits(), 2048);
    }

    #[test]
    fn type_masks_of_track_and_hold_by_their_bits() {
        // MAVLink's POSITION_TARGET_TYPEMASK: 1 2 4 position, 8 16 32 velocity, 64 128 256
        // acceleration, 512 force, 1024 yaw, 2048 yaw rate.
        assert_eq!(type_mask(SetpointMode::Track).bits(), 2048);
        assert_eq!(
            type_mask(SetpointMode::Hold).bits(),
            8 + 16 + 32 + 64 + 128 + 256 + 2048
        );
        assert_eq!(type_mask(SetpointMode::Land), type_mask(SetpointMode::Hold));
    }

    #[test]
    fn bad_setpoints_are_refused_naming_the_field() {
        let mut sp = setpoint(SetpointMode::Track);
        sp.velocity_mps[1] = f64::NAN;
        let e = position_target(&sp, &AIRFRAME, (1, 1)).unwrap_err();
        assert_eq!(e.to_string(), "setpoint velocity_mps is not finite");
        let mut sp = setpoint(SetpointMode::Track);
        sp.mode = 9;
        assert_eq!(
            position_target(&sp, &AIRFRAME, (1, 1)),
            Err(OutputError::Mode(9))
        );
        let mut sp = setpoint(SetpointMode::Track);
        sp.time_s = -1.0;
        assert!(matches!(
            position_target(&sp, &AIRFRAME, (1, 1)),
            Err(OutputError::Time(_))
        ));
        sp.time_s = 5e6;
        assert!(position_target(&sp, &AIRFRAME, (1, 1)).is_err());
    }

    #[test]
    fn local_position_ned_becomes_an_enu_fix_and_nan_is_refused() {
        let m = LOCAL_POSITION_NED_DATA {
            time_boot_ms: 1_500,
            x: 10.0,
            y: 5.0,
            z: -20.0,
            vx: 3.0,
            vy: 0.0,
            vz: -1.0,
        };
        let fix = fix_from_local_position(&m).unwrap();
        assert_eq!(fix.time_s, 1.5);
        assert_eq!(fix.position_m, [5.0, 10.0, 20.0]);
        assert_eq!(fix.velocity_mps, [0.0, 3.0, 1.0]);
        let bad = LOCAL_POSITION_NED_DATA { vz: f32::NAN, ..m };
        assert_eq!(
            fix_from_local_position(&bad).unwrap_err().to_string(),
            "LOCAL_POSITION_NED.vz is not finite"
        );
    }

    #[test]
    fn odometry_in_the_body_frame_is_rotated_and_other_frames_refused() {
        // Yawed 90 degrees (facing east), flying forward at 4 m/s: 4 m/s east.
        let h = core::f32::consts::FRAC_1_SQRT_2;
        let m = ODOMETRY_DATA {
            time_usec: 2_000_000,
            x: 1.0,
            y: 2.0,
            z: -3.0,
            q: [h, 0.0, 0.0, h],
            vx: 4.0,
            frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
            ..ODOMETRY_DATA::default()
        };
        let (fix, heading) = fix_from_odometry(&m).unwrap();
        assert_eq!(fix.time_s, 2.0);
        assert_eq!(fix.position_m, [2.0, 1.0, 3.0]);
        assert!(
            (fix.velocity_mps[0] - 4.0).abs() < 1e-6,
            "{:?}",
            fix.velocity_mps
        );
        assert!(fix.velocity_mps[1].abs() < 1e-6);
        // Facing east: ENU heading 0.
        assert!(heading.abs() < 1e-6, "{heading}");
        let global = ODOMETRY_DATA {
            frame_id: MavFrame::MAV_FRAME_GLOBAL,
            ..m
        };
        assert!(matches!(
            fix_from_odometry(&global),
            Err(InputError::Frame {
                field: "frame_id",
                ..
            })
        ));
        let no_rotation = ODOMETRY_DATA { q: [0.0; 4], ..m };
        assert!(matches!(
            fix_from_odometry(&no_rotation),
            Err(InputError::Quaternion { .. })
        ));
    }

    #[test]
    fn attitude_target_thrust_becomes_the_applied_force() {
        // Level at hover thrust: the hover force, straight up.
        let level = ATTITUDE_TARGET_DATA {
            q: [1.0, 0.0, 0.0, 0.0],
            thrust: 0.5,
            ..ATTITUDE_TARGET_DATA::default()
        };
        let f = force_from_attitude_target(&level, &AIRFRAME).unwrap();
        assert!(f[0].abs() < 1e-9 && f[1].abs() < 1e-9);
        assert!((f[2] - 2.0 * GRAVITY_MPS2).abs() < 1e-6);
        // Facing north, rolled 90 degrees right (right side down, about the forward axis):
        // the thrust, along the body's up axis, points east; twice the hover thrust.
        let h = core::f32::consts::FRAC_1_SQRT_2;
        let rolled = ATTITUDE_TARGET_DATA {
            q: [h, h, 0.0, 0.0],
            thrust: 1.0,
            ..ATTITUDE_TARGET_DATA::default()
        };
        let f = force_from_attitude_target(&rolled, &AIRFRAME).unwrap();
        assert!((f[0] - 4.0 * GRAVITY_MPS2).abs() < 1e-5, "{f:?}");
        assert!(f[1].abs() < 1e-5 && f[2].abs() < 1e-5, "{f:?}");
        let nan = ATTITUDE_TARGET_DATA {
            thrust: f32::NAN,
            ..level
        };
        assert!(force_from_attitude_target(&nan, &AIRFRAME).is_err());
    }

    #[test]
    fn captures_acknowledge_one_based_numbers_and_failures_nothing() {
        let ok = CAMERA_IMAGE_CAPTURED_DATA {
            image_index: 0,
            capture_result: MavBool::MAV_BOOL_TRUE,
            ..CAMERA_IMAGE_CAPTURED_DATA::default()
        };
        assert_eq!(shots_from_capture(&ok), Some(1));
        let fourth = CAMERA_IMAGE_CAPTURED_DATA {
            image_index: 3,
            ..ok.clone()
        };
        assert_eq!(shots_from_capture(&fourth), Some(4));
        let failed = CAMERA_IMAGE_CAPTURED_DATA {
            capture_result: MavBool::MAV_BOOL_FALSE,
            ..ok.clone()
        };
        assert_eq!(shots_from_capture(&failed), None);
        let negative = CAMERA_IMAGE_CAPTURED_DATA {
            image_index: -1,
            ..ok
        };
        assert_eq!(shots_from_capture(&negative), None);
    }

    #[test]
    fn camera_commands_carry_the_number_and_the_axis() {
        let c = capture_command(5, (1, 100), 2);
        assert_eq!(c.command, MavCmd::MAV_CMD_IMAGE_START_CAPTURE);
        assert_eq!((c.param3, c.param4, c.confirmation), (1.0, 5.0, 2));
        assert_eq!((c.target_system, c.target_component), (1, 100));
        // Looking east and 30 degrees down: yaw 90 from north, pitch -30.
        let down = -(30f64.to_radians());
        let g = gimbal_command([down.cos(), 0.0, down.sin()], (1, 1)).unwrap();
        assert_eq!(g.command, MavCmd::MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW);
        assert!((g.param1 + 30.0).abs() < 1e-4 && (g.param2 - 90.0).abs() < 1e-4);
        assert_eq!(g.param5, 16.0);
        assert!(gimbal_command([0.0; 3], (1, 1)).is_none());
        assert!(gimbal_command([f64::NAN, 0.0, 0.0], (1, 1)).is_none());
    }
}
