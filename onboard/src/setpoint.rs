//! Setpoints from the plan of the last period.
//!
//! A [`WindowPlan`] holds the states `x_0 .. x_N` at `dT` spacing from the period's instant
//! and the inputs `u_0 .. u_{N-1}` held between them. Between two plan states the vehicle
//! moves as the model says it does over the part `s` of the step flown so far,
//! [`Dynamics::advance`]: under the exact discretisation the continuous vehicle itself (so
//! a vehicle given the plan's force as feed-forward follows the setpoints with no error
//! but the disturbances'), under the paper's rows the straight segment `p_j + s v_j` with a
//! linear velocity. At `s = dT` either is [`Dynamics::step`], so the interpolant passes
//! through every plan state.

use nalgebra::Vector3;
use planner_core::dynamics::{Dynamics, State};
use planner_core::window::WindowPlan;
use searchplan_link::contract::{Setpoint, SetpointMode, CONTRACT_VERSION};

/// Where the plan has the vehicle at one instant, and the input it applies there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanPoint {
    /// Position and velocity.
    pub state: State,
    /// The input held over the step, newtons (the feed-forward force).
    pub input_n: Vector3<f64>,
}

/// The plan at `elapsed_s` after its first state. Before the first state it is the first
/// state; after the last one it is the last position held at rest with the hover input.
pub fn plan_at(plan: &WindowPlan, dynamics: &Dynamics, elapsed_s: f64) -> PlanPoint {
    let steps = plan.inputs_n.len();
    let dt = dynamics.dt_s;
    let t = if elapsed_s.is_nan() {
        0.0
    } else {
        elapsed_s.max(0.0)
    };
    // The step the instant falls in; `steps` when past the end.
    let j = ((t / dt).floor() as usize).min(steps);
    if j == steps || plan.states.len() <= steps {
        let last = plan
            .states
            .last()
            .map_or(Vector3::zeros(), |x| x.position_m);
        return PlanPoint {
            state: State::at_rest(last),
            input_n: dynamics.hover_input_n(),
        };
    }
    let part = (t - j as f64 * dt).clamp(0.0, dt);
    let u = plan.inputs_n[j];
    PlanPoint {
        state: dynamics.advance(&plan.states[j], &u, part),
        input_n: u,
    }
}

/// A setpoint of `mode` for FC time `time_s`, with no sequence numbers, no picture and no run
/// id yet (the callers stamp those).
pub fn setpoint(mode: SetpointMode, time_s: f64, point: &PlanPoint, heading_rad: f64) -> Setpoint {
    Setpoint {
        version: CONTRACT_VERSION,
        mode: mode.into(),
        camera_shot: 0,
        sequence: 0,
        state_sequence: 0,
        time_s,
        position_m: point.state.position_m.into(),
        velocity_mps: point.state.velocity_mps.into(),
        force_n: point.input_n.into(),
        heading_rad,
        camera_axis: [0.0; 3],
        run_id: 0,
    }
}

/// Holding still at `position_m`: zero velocity, the hover input.
pub fn holding(position_m: Vector3<f64>, dynamics: &Dynamics) -> PlanPoint {
    PlanPoint {
        state: State::at_rest(position_m),
        input_n: dynamics.hover_input_n(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner_core::window::WindowConfig;

    #[test]
    fn past_the_end_holds_the_last_position_at_rest() {
        let d = Dynamics::paper_evaluation();
        let mut plan = WindowPlan::with_capacity(WindowConfig {
            steps: 2,
            obstacles: 0,
            targets: 0,
        });
        plan.states[2].position_m = Vector3::new(1.0, 2.0, 3.0);
        plan.states[2].velocity_mps = Vector3::new(0.1, 0.0, 0.0);
        for t in [2.0, 5.0, f64::INFINITY] {
            let p = plan_at(&plan, &d, t);
            assert_eq!(p.state, State::at_rest(Vector3::new(1.0, 2.0, 3.0)));
            assert_eq!(p.input_n, d.hover_input_n());
        }
        assert_eq!(plan_at(&plan, &d, -1.0).state, plan.states[0]);
        assert_eq!(plan_at(&plan, &d, f64::NAN).state, plan.states[0]);
    }
}
