//! Point-mass dynamics of the UAV (paper sec 4.1).
//!
//! eq `agent_dynamics`: `x_t = Phi x_{t-1} + Gamma (u_{t-1} - u_g)` with state
//! `x = [position, velocity]`, `Phi = [[I, dT I], [0, (1 - eta) I]]`,
//! `Gamma = [[0], [dT / m I]]` and `u_g = [0, 0, m g]`. The condensed form used by Program P2,
//! `x_t = Phi^t x_0 + sum_{tau=0}^{t-1} Phi^tau Gamma (u_{t-tau-1} - u_g)`, is
//! [`Dynamics::phi_power`] and [`Dynamics::input_gain`].

use nalgebra::{Matrix3, Matrix6, Matrix6x3, Vector3, Vector6};

/// Gravitational acceleration, m/s^2 (paper sec 4.1).
pub const GRAVITY_MPS2: f64 = 9.81;

/// Position and velocity of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct State {
    /// Position, metres.
    pub position_m: Vector3<f64>,
    /// Velocity, metres per second.
    pub velocity_mps: Vector3<f64>,
}

impl State {
    /// At rest at `position_m`.
    pub fn at_rest(position_m: Vector3<f64>) -> Self {
        Self {
            position_m,
            velocity_mps: Vector3::zeros(),
        }
    }

    /// The state vector `x = [position, velocity]`.
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.position_m.x,
            self.position_m.y,
            self.position_m.z,
            self.velocity_mps.x,
            self.velocity_mps.y,
            self.velocity_mps.z,
        )
    }

    /// The state of a vector `x = [position, velocity]`.
    pub fn from_vector(x: &Vector6<f64>) -> Self {
        Self {
            position_m: x.fixed_rows::<3>(0).into(),
            velocity_mps: x.fixed_rows::<3>(3).into(),
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position_m
            .iter()
            .chain(self.velocity_mps.iter())
            .all(|c| c.is_finite())
    }
}

/// Box bounds on a 3-vector, per component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds3 {
    /// Lower bound per component.
    pub min: Vector3<f64>,
    /// Upper bound per component.
    pub max: Vector3<f64>,
}

impl Bounds3 {
    /// Symmetric bounds `[-limit, limit]` on every component.
    pub fn symmetric(limit: f64) -> Self {
        Self {
            min: Vector3::repeat(-limit),
            max: Vector3::repeat(limit),
        }
    }

    /// True when every component of `v` is within its bounds.
    pub fn contains(&self, v: &Vector3<f64>) -> bool {
        (0..3).all(|i| v[i] >= self.min[i] && v[i] <= self.max[i])
    }

    /// `v` with each component clamped into its bounds.
    pub fn clamp(&self, v: &Vector3<f64>) -> Vector3<f64> {
        v.sup(&self.min).inf(&self.max)
    }
}

/// The discrete-time model of eq `agent_dynamics` with its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    /// Mass `m`, kilograms.
    pub mass_kg: f64,
    /// Air-resistance coefficient `eta` (dimensionless, per step).
    pub drag: f64,
    /// Sampling interval `dT`, seconds.
    pub dt_s: f64,
    /// Bounds on the applied force `u`, newtons.
    pub input_n: Bounds3,
    /// Bounds on the velocity, metres per second.
    pub velocity_mps: Bounds3,
}

impl Dynamics {
    /// The vehicle of the paper's evaluation (sec 6.1): `m = 3.35 kg`, `eta = 0.2`,
    /// `dT = 1 s`, `u_x, u_y in [-35, 35] N`, `u_z in [-10, 35] N`, each velocity component in
    /// `[-15, 15] m/s`. The anchor window of the benchmarks and the paper's missions use it.
    pub fn paper_evaluation() -> Self {
        Self {
            mass_kg: 3.35,
            drag: 0.2,
            dt_s: 1.0,
            input_n: Bounds3 {
                min: Vector3::new(-35.0, -35.0, -10.0),
                max: Vector3::new(35.0, 35.0, 35.0),
            },
            velocity_mps: Bounds3::symmetric(15.0),
        }
    }

    /// `Phi = [[I, dT I], [0, (1 - eta) I]]`.
    pub fn phi(&self) -> Matrix6<f64> {
        let mut phi = Matrix6::identity();
        phi.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(Matrix3::identity() * self.dt_s));
        phi.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * (1.0 - self.drag)));
        phi
    }

    /// `Gamma = [[0], [dT / m I]]`.
    pub fn gamma(&self) -> Matrix6x3<f64> {
        let mut gamma = Matrix6x3::zeros();
        gamma
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(Matrix3::identity() * (self.dt_s / self.mass_kg)));
        gamma
    }

    /// The force of gravity `u_g = [0, 0, m g]`, newtons.
    pub fn gravity_force_n(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.mass_kg * GRAVITY_MPS2)
    }

    /// The input that holds the vehicle still: `u = u_g`.
    pub fn hover_input_n(&self) -> Vector3<f64> {
        self.gravity_force_n()
    }

    /// One step of eq `agent_dynamics`.
    pub fn step(&self, x: &State, u_n: &Vector3<f64>) -> State {
        let next = self.phi() * x.to_vector() + self.gamma() * (u_n - self.gravity_force_n());
        State::from_vector(&next)
    }

    /// `Phi^k`, the free response over `k` steps in the condensed form of Program P2.
    pub fn phi_power(&self, k: usize) -> Matrix6<f64> {
        self.phi().pow(k as u32)
    }

    /// `Phi^(t-1-j) Gamma`: how the input `u_j` enters `x_t` in the condensed form of
    /// Program P2 (zero for `j >= t`).
    pub fn input_gain(&self, t: usize, j: usize) -> Matrix6x3<f64> {
        if j >= t {
            Matrix6x3::zeros()
        } else {
            self.phi_power(t - 1 - j) * self.gamma()
        }
    }

    /// `x_t` from `x_0` and inputs `u_0 .. u_{t-1}` by the condensed form of Program P2.
    pub fn predict(&self, x0: &State, inputs_n: &[Vector3<f64>]) -> State {
        let t = inputs_n.len();
        let ug = self.gravity_force_n();
        let x = inputs_n
            .iter()
            .enumerate()
            .fold(self.phi_power(t) * x0.to_vector(), |acc, (j, u)| {
                acc + self.input_gain(t, j) * (u - ug)
            });
        State::from_vector(&x)
    }

    /// The input that brakes `x` toward rest as hard as the bounds allow: the one that would
    /// zero the velocity in one step of eq `agent_dynamics`,
    /// `(1 - eta) v + dT/m (u - u_g) = 0`, clamped to the input bounds.
    pub fn braking_input_n(&self, x: &State) -> Vector3<f64> {
        let wanted = self.gravity_force_n()
            - x.velocity_mps * (self.mass_kg * (1.0 - self.drag) / self.dt_s);
        self.input_n.clamp(&wanted)
    }

    /// Steps of [`Dynamics::braking_input_n`] until every velocity component of `x` is below
    /// `tolerance_mps`, at most `max_steps` (returned when the vehicle cannot stop in time).
    /// Sinking brakes slowest: only the hover margin of the thrust pushes up.
    pub fn braking_steps(&self, x: &State, tolerance_mps: f64, max_steps: usize) -> usize {
        let mut x = *x;
        for k in 0..max_steps {
            if x.velocity_mps.amax() < tolerance_mps {
                return k;
            }
            x = self.step(&x, &self.braking_input_n(&x));
        }
        max_steps
    }

    /// The speed the vehicle settles at under a constant net force `f` per axis:
    /// `v = (1 - eta) v + dT f / m` gives `v = dT f / (m eta)`, metres per second.
    pub fn terminal_speed_mps(&self, net_force_n: f64) -> f64 {
        self.dt_s * net_force_n / (self.mass_kg * self.drag)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn braking_stops_level_flight_in_one_step_and_a_sink_in_eight() {
        let d = Dynamics::paper_evaluation();
        let moving = |v: Vector3<f64>| State {
            position_m: Vector3::new(0.0, 0.0, 50.0),
            velocity_mps: v,
        };
        assert_eq!(d.braking_steps(&moving(Vector3::zeros()), 0.5, 20), 0);
        // 10 m/s level: u_x = -m (1 - eta) v / dT = -26.8 N, inside the bounds.
        assert_eq!(
            d.braking_steps(&moving(Vector3::new(10.0, 0.0, 0.0)), 1e-9, 20),
            1
        );
        // Sinking at 15 m/s only the hover margin a = dT (35 - m g) / m pushes up:
        // v_k = a / eta + (v_0 - a / eta) (1 - eta)^k until one step can stop it
        // (|v| <= a / (1 - eta)); closed form gives v_7 = -0.63 m/s, stopped at step 8.
        let sink = moving(Vector3::new(0.0, 0.0, -15.0));
        let a = d.dt_s * (d.input_n.max.z - d.hover_input_n().z) / d.mass_kg;
        let v7 = a / d.drag + (-15.0 - a / d.drag) * (1.0 - d.drag).powi(7);
        assert!(v7.abs() <= a / (1.0 - d.drag) && v7.abs() > 0.5);
        assert_eq!(d.braking_steps(&sink, 1e-9, 20), 8);
        assert_eq!(d.braking_steps(&sink, 1e-9, 5), 5, "capped");
    }

    #[test]
    fn one_step_matches_hand_integration() {
        let d = Dynamics::paper_evaluation();
        let x = State {
            position_m: Vector3::new(10.0, 20.0, 30.0),
            velocity_mps: Vector3::new(1.0, -2.0, 0.5),
        };
        let u = Vector3::new(6.7, -3.35, 40.0);
        let next = d.step(&x, &u);
        // p' = p + dT v; v' = (1 - eta) v + dT / m (u - u_g).
        let expected_p = Vector3::new(11.0, 18.0, 30.5);
        let expected_v = Vector3::new(
            0.8 * 1.0 + 6.7 / 3.35,
            0.8 * -2.0 - 3.35 / 3.35,
            0.8 * 0.5 + (40.0 - 3.35 * 9.81) / 3.35,
        );
        assert!((next.position_m - expected_p).norm() < 1e-12);
        assert!((next.velocity_mps - expected_v).norm() < 1e-12);
    }

    #[test]
    fn hover_holds_still_and_is_within_bounds() {
        let d = Dynamics::paper_evaluation();
        let u = d.hover_input_n();
        assert!((u.z - 32.8635).abs() < 1e-9);
        assert!(d.input_n.contains(&u));
        let x = State::at_rest(Vector3::new(1.0, 2.0, 3.0));
        let mut y = x;
        for _ in 0..50 {
            y = d.step(&y, &u);
        }
        assert!((y.position_m - x.position_m).norm() < 1e-9);
    }

    #[test]
    fn condensed_form_equals_stepping() {
        let d = Dynamics::paper_evaluation();
        let x0 = State {
            position_m: Vector3::new(140.0, 310.0, 10.0),
            velocity_mps: Vector3::new(3.0, -1.0, 0.0),
        };
        let inputs: [Vector3<f64>; 7] = core::array::from_fn(|k| {
            Vector3::new(
                5.0 * k as f64 - 10.0,
                20.0 - 3.0 * k as f64,
                30.0 + k as f64,
            )
        });
        let stepped = inputs.iter().fold(x0, |x, u| d.step(&x, u));
        let condensed = d.predict(&x0, &inputs);
        assert!((stepped.to_vector() - condensed.to_vector()).norm() < 1e-9);
    }

    #[test]
    fn climb_is_slow_as_design_notes_say() {
        let d = Dynamics::paper_evaluation();
        // Full thrust up leaves 35 - 32.86 = 2.14 N: terminal climb speed 3.2 m/s.
        let net = d.input_n.max.z - d.gravity_force_n().z;
        assert!((d.terminal_speed_mps(net) - 3.19).abs() < 0.01);
    }
}
