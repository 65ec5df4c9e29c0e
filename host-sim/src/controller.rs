//! The flight controller's tracking law: feed-forward force plus PD on position and
//! velocity, clamped to the mission's input bounds and limited so that no velocity component
//! leaves its bounds.
//!
//! `u = u_ff + (k_p (p_sp - p) + k_d (v_sp - v)) / a_F`, where `a_F` is the vehicle's
//! acceleration per newton ([`VehicleModel::accel_per_newton`]) and the gains put the error
//! dynamics `e'' + (c + k_d) e' + k_p e = 0` at natural frequency [`Gains::omega_rad_s`] and
//! damping [`Gains::zeta`] (the vehicle's own drag rate `c` counts toward the damping). The
//! feed-forward is the planner's input, which by construction of the vehicle model
//! ([`crate::vehicle`]) gives the planned velocity at the step instants.
//!
//! Then, per axis: the force is clamped into the input bounds, and if the velocity after one
//! tick under it (exact, no wind) would pass its bound less [`SPEED_MARGIN_MPS`], the force
//! that lands exactly there is taken instead (clamped again). The margin leaves room for
//! wind the controller does not know: with wind `w` the limiter's steady overshoot is
//! `(1 - e^{-c h}) |w|`, below 0.01 m/s for 2 m/s of wind at a 50 Hz tick.

use nalgebra::Vector3;
use planner_core::dynamics::State;

use crate::vehicle::VehicleModel;

/// Room kept below each velocity bound, m/s.
pub const SPEED_MARGIN_MPS: f64 = 0.05;

/// Closed-loop error dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Natural frequency, rad/s.
    pub omega_rad_s: f64,
    /// Damping ratio.
    pub zeta: f64,
}

impl Default for Gains {
    /// 1.5 rad/s, critically damped.
    fn default() -> Self {
        Self {
            omega_rad_s: 1.5,
            zeta: 1.0,
        }
    }
}

/// What the controller is asked to follow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Position, metres.
    pub position_m: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Feed-forward force (gravity compensation included), newtons.
    pub force_n: Vector3<f64>,
}

impl Target {
    /// Hold still at `position_m`: zero velocity, the hover force.
    pub fn hold(model: &VehicleModel, position_m: Vector3<f64>) -> Self {
        Self {
            position_m,
            velocity_mps: Vector3::zeros(),
            force_n: model.dynamics.hover_input_n(),
        }
    }
}

/// The tracking controller of one vehicle model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    /// The vehicle it flies.
    pub model: VehicleModel,
    /// Its gains.
    pub gains: Gains,
}

impl Controller {
    /// A controller with the default gains.
    pub fn new(model: VehicleModel) -> Self {
        Self {
            model,
            gains: Gains::default(),
        }
    }

    /// The force to apply for the next `h` seconds from `x` toward `target`, within the
    /// input bounds and keeping the velocity within its bounds.
    pub fn force(&self, target: &Target, x: &State, h: f64) -> Vector3<f64> {
        let w = self.gains.omega_rad_s;
        let kp = w * w;
        let kd = (2.0 * self.gains.zeta * w - self.model.drag_rate).max(0.0);
        let accel =
            (target.position_m - x.position_m) * kp + (target.velocity_mps - x.velocity_mps) * kd;
        let d = &self.model.dynamics;
        let mut u = d
            .input_n
            .clamp(&(target.force_n + accel / self.model.accel_per_newton()));
        let after = self.model.velocity_after(&x.velocity_mps, &u, h);
        let ug = d.gravity_force_n();
        for i in 0..3 {
            let hi = d.velocity_mps.max[i] - SPEED_MARGIN_MPS;
            let lo = d.velocity_mps.min[i] + SPEED_MARGIN_MPS;
            let limit = if after[i] > hi {
                hi
            } else if after[i] < lo {
                lo
            } else {
                continue;
            };
            u[i] = ug[i] + self.net_force_reaching(x.velocity_mps[i], limit, h);
        }
        d.input_n.clamp(&u)
    }

    /// The net force (per axis) under which velocity `v` becomes `target` after `h`.
    fn net_force_reaching(&self, v: f64, target: f64, h: f64) -> f64 {
        let m = self.model.dynamics.mass_kg;
        let c = self.model.drag_rate;
        if c == 0.0 {
            return (target - v) * m / h;
        }
        let decay = (-c * h).exp();
        let v_inf = (target - v * decay) / (1.0 - decay);
        v_inf * m / self.model.force_gain_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner_core::dynamics::Dynamics;

    fn controller() -> Controller {
        Controller::new(VehicleModel::new(Dynamics::paper_evaluation()))
    }

    /// A tiny deterministic generator for the property test.
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn never_leaves_the_input_or_velocity_bounds() {
        let c = controller();
        let d = c.model.dynamics;
        let mut seed = 7;
        let mut r = |scale: f64| (lcg(&mut seed) * 2.0 - 1.0) * scale;
        for _ in 0..2000 {
            let mut x = State {
                position_m: Vector3::new(r(200.0), r(200.0), r(50.0)),
                velocity_mps: Vector3::new(r(14.9), r(14.9), r(14.9)),
            };
            let target = Target {
                position_m: Vector3::new(r(300.0), r(300.0), r(80.0)),
                velocity_mps: Vector3::new(r(30.0), r(30.0), r(30.0)),
                force_n: Vector3::new(r(100.0), r(100.0), r(100.0)),
            };
            for _ in 0..100 {
                let u = c.force(&target, &x, 0.02);
                assert!(d.input_n.contains(&u), "{u:?}");
                x = c.model.advance(&x, &u, &Vector3::zeros(), 0.02);
                for i in 0..3 {
                    assert!(x.velocity_mps[i].abs() <= 15.0 + 1e-9, "{x:?}");
                }
            }
        }
    }

    #[test]
    fn converges_to_a_held_setpoint() {
        let c = controller();
        let mut x = State {
            position_m: Vector3::new(100.0, 100.0, 30.0),
            velocity_mps: Vector3::new(8.0, -5.0, 1.0),
        };
        let target = Target::hold(&c.model, Vector3::new(130.0, 90.0, 25.0));
        for _ in 0..(60 * 50) {
            let u = c.force(&target, &x, 0.02);
            x = c.model.advance(&x, &u, &Vector3::zeros(), 0.02);
        }
        assert!((x.position_m - target.position_m).norm() < 1e-3, "{x:?}");
        assert!(x.velocity_mps.norm() < 1e-3);
    }

    #[test]
    fn follows_a_planned_trajectory_with_its_feed_forward() {
        // The plan of eq agent_dynamics under a held input: the vehicle with the planner's
        // feed-forward and tracking stays close to it.
        let c = controller();
        let d = c.model.dynamics;
        let u = Vector3::new(8.0, -5.0, d.hover_input_n().z + 1.0);
        let mut plan = State::at_rest(Vector3::new(0.0, 0.0, 10.0));
        let mut x = plan;
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let next = d.step(&plan, &u);
            for j in 0..50 {
                // Setpoint between steps: linear in position, as a simple interpolation.
                let f = j as f64 / 50.0;
                let target = Target {
                    position_m: plan.position_m + (next.position_m - plan.position_m) * f,
                    velocity_mps: plan.velocity_mps + (next.velocity_mps - plan.velocity_mps) * f,
                    force_n: u,
                };
                let f_applied = c.force(&target, &x, 0.02);
                x = c.model.advance(&x, &f_applied, &Vector3::zeros(), 0.02);
            }
            plan = next;
            worst = worst.max((x.position_m - plan.position_m).norm());
        }
        assert!(worst < 2.0, "worst tracking error {worst} m");
    }
}
