//! Which states the planner may trust (docs/protocol.md, "Safety").

use nalgebra::Vector3;
use planner_core::dynamics::State;
use planner_core::geometry::Cuboid;
use searchplan_link::contract::{check_version, HoldReason, VehicleState};

/// The largest flight controller clock trusted, seconds (31 years): a later time is no
/// clock's, and the plans built at it lose every digit of their steps.
pub const MAX_TIME_S: f64 = 1e9;
/// The largest speed trusted in any component, m/s: far beyond any multicopter, far below
/// the magnitudes whose products overflow in the windows' dynamics.
pub const MAX_SPEED_MPS: f64 = 1e3;
/// The largest applied force trusted in any component, newtons.
pub const MAX_FORCE_N: f64 = 1e5;

/// The planner's state of a received message, or why onboard must hold instead: another
/// contract version ([`HoldReason::VersionMismatch`], checked before anything else is read),
/// a NaN or infinite field or one no vehicle has (a clock beyond [`MAX_TIME_S`], a speed
/// beyond [`MAX_SPEED_MPS`], a force beyond [`MAX_FORCE_N`]: [`HoldReason::InvalidState`];
/// the fuzzing of `tests/fuzz_states.rs` found that a finite but huge velocity or clock gave
/// setpoints of NaN), or a position outside the mission's world box
/// ([`HoldReason::OutOfWorld`]).
pub fn check_state(message: &VehicleState, world: &Cuboid) -> Result<State, HoldReason> {
    check_version(message.version).map_err(|_| HoldReason::VersionMismatch)?;
    let finite = [message.time_s, message.heading_rad]
        .iter()
        .chain(&message.position_m)
        .chain(&message.velocity_mps)
        .chain(&message.applied_force_n)
        .all(|v| v.is_finite());
    let plausible = message.time_s.abs() <= MAX_TIME_S
        && message
            .velocity_mps
            .iter()
            .all(|v| v.abs() <= MAX_SPEED_MPS)
        && message
            .applied_force_n
            .iter()
            .all(|f| f.abs() <= MAX_FORCE_N);
    if !(finite && plausible) {
        return Err(HoldReason::InvalidState);
    }
    let state = State {
        position_m: Vector3::from(message.position_m),
        velocity_mps: Vector3::from(message.velocity_mps),
    };
    if !world.contains_closed(&state.position_m) {
        return Err(HoldReason::OutOfWorld);
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use searchplan_link::contract::{StateFlags, CONTRACT_VERSION};

    fn message() -> VehicleState {
        VehicleState {
            version: CONTRACT_VERSION,
            sequence: 1,
            time_s: 2.0,
            position_m: [10.0, 20.0, 5.0],
            velocity_mps: [1.0, 0.0, 0.0],
            heading_rad: 0.0,
            flags: StateFlags::default(),
            shots_taken: 0,
            applied_force_n: [0.0, 0.0, 32.9],
            run_id: 1,
        }
    }

    /// A change to a good message, and the reason it must give.
    type Fault = (fn(&mut VehicleState), HoldReason);

    #[test]
    fn each_fault_has_its_reason() {
        let world = Cuboid::new(Vector3::zeros(), Vector3::new(100.0, 100.0, 50.0)).unwrap();
        assert!(check_state(&message(), &world).is_ok());
        let faults: [Fault; 9] = [
            (|m| m.version += 1, HoldReason::VersionMismatch),
            (|m| m.position_m[1] = f64::NAN, HoldReason::InvalidState),
            (
                |m| m.velocity_mps[2] = f64::INFINITY,
                HoldReason::InvalidState,
            ),
            (|m| m.time_s = f64::NAN, HoldReason::InvalidState),
            (
                |m| m.applied_force_n[0] = f64::NAN,
                HoldReason::InvalidState,
            ),
            (|m| m.position_m[2] = 50.5, HoldReason::OutOfWorld),
            (|m| m.time_s = 2e9, HoldReason::InvalidState),
            (|m| m.velocity_mps[1] = -1e4, HoldReason::InvalidState),
            (|m| m.applied_force_n[2] = 1e6, HoldReason::InvalidState),
        ];
        for (fault, reason) in faults {
            let mut m = message();
            fault(&mut m);
            assert_eq!(check_state(&m, &world), Err(reason));
        }
    }
}
