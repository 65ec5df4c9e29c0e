//! Point-mass dynamics of the UAV (paper sec 4.1).
//!
//! eq `agent_dynamics`: `x_t = Phi x_{t-1} + Gamma (u_{t-1} - u_g)` with state
//! `x = [position, velocity]` and `u_g = [0, 0, m g]`. The condensed form used by Program P2,
//! `x_t = Phi^t x_0 + sum_{tau=0}^{t-1} Phi^tau Gamma (u_{t-tau-1} - u_g)`, is
//! [`Dynamics::phi_power`] and [`Dynamics::input_gain`].
//!
//! Two discretisations of one vehicle share the velocity row
//! `v_t = (1 - eta) v_{t-1} + dT/m (u_{t-1} - u_g)` and differ in the position row
//! `p_t = p_{t-1} + a v_{t-1} + b (u_{t-1} - u_g)` ([`Dynamics::position_row`]):
//!
//! - [`Discretisation::PaperEuler`], the paper's `Phi = [[I, dT I], [0, (1 - eta) I]]`,
//!   `Gamma = [[0], [dT / m I]]`: `a = dT`, `b = 0` (forward Euler in position);
//! - [`Discretisation::Exact`], the zero-order-hold sampling of the continuous linear-drag
//!   point mass `dv/dt = c (v_inf - v)`, `c = -ln(1 - eta) / dT`,
//!   `v_inf = (dT / eta) (u - u_g) / m`, whose velocity row is the paper's exactly:
//!   `a = eta / c`, `b = (dT - a) dT / (eta m)` (`a = dT`, `b = dT^2 / 2m` without drag).
//!
//! A continuous vehicle under a held force moves as the exact row says, so a plan of the
//! exact model is one the vehicle can fly; under the paper's row it runs ahead of the plan by
//! `(b m / dT) (v_t - v_0)` while it speeds up (0.52 s of the velocity gained for the paper's
//! vehicle) and falls behind as it brakes, and a tracking controller spends its position
//! loop on that disagreement. Missions fly the exact model by default; the paper's is kept for
//! reproducing its figures (`[vehicle] discretisation`, docs/design.md, "Dynamics").

use nalgebra::{Matrix3, Matrix6, Matrix6x3, Vector3, Vector6};

/// Gravitational acceleration, m/s^2 (paper sec 4.1).
pub const GRAVITY_MPS2: f64 = 9.81;

/// Position and velocity of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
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
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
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

/// A force on the vehicle that eq `agent_dynamics` does not model (wind, a mass or thrust
/// error), as onboard estimates it, and the input kept in reserve for what the estimate does
/// not follow (turbulence, gusts): docs/design.md §10.
///
/// The flight controller cancels the force `d` with its integral, so the vehicle in `d`
/// under the applied force `u - d` moves as eq `agent_dynamics` has it under `u`: the plan's
/// inputs stay the calm-air ones, and only the bounds move ([`Dynamics::under`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Disturbance {
    /// The estimated force `d`, newtons.
    pub force_n: Vector3<f64>,
    /// Input kept off each bound, per axis, newtons (non-negative).
    pub reserve_n: Vector3<f64>,
}

/// How eq `agent_dynamics` samples the vehicle (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Discretisation {
    /// The paper's rows as printed: the position moves by `dT v` per step.
    PaperEuler,
    /// The zero-order-hold sampling of the continuous vehicle the velocity row describes.
    #[default]
    Exact,
}

/// The position row of one step, `p' = p + a v + b (u - u_g)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PositionRow {
    /// `a`, seconds: how the velocity at the step's start moves the position.
    pub velocity_s: f64,
    /// `b`, s^2/kg: how the held net force moves the position within the step.
    pub force_s2_per_kg: f64,
}

/// The discrete-time model of eq `agent_dynamics` with its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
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
    /// How the position row samples the vehicle.
    pub discretisation: Discretisation,
}

impl Dynamics {
    /// The vehicle of the paper's evaluation (sec 6.1): `m = 3.35 kg`, `eta = 0.2`,
    /// `dT = 1 s`, `u_x, u_y in [-35, 35] N`, `u_z in [-10, 35] N`, each velocity component in
    /// `[-15, 15] m/s`, with the paper's own rows ([`Discretisation::PaperEuler`]). The anchor
    /// window of the benchmarks uses it, so that its peers' figures stay comparable.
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
            discretisation: Discretisation::PaperEuler,
        }
    }

    /// The drag rate `c = -ln(1 - eta) / dT` of the continuous vehicle, 1/s (0 without drag).
    pub fn drag_rate(&self) -> f64 {
        if self.drag > 0.0 {
            -libm::log(1.0 - self.drag) / self.dt_s
        } else {
            0.0
        }
    }

    /// The coefficients of the position row (see the module docs).
    pub fn position_row(&self) -> PositionRow {
        let dt = self.dt_s;
        match self.discretisation {
            Discretisation::PaperEuler => PositionRow {
                velocity_s: dt,
                force_s2_per_kg: 0.0,
            },
            Discretisation::Exact if self.drag > 0.0 => {
                let a = self.drag / self.drag_rate();
                PositionRow {
                    velocity_s: a,
                    force_s2_per_kg: (dt - a) * dt / (self.drag * self.mass_kg),
                }
            }
            Discretisation::Exact => PositionRow {
                velocity_s: dt,
                force_s2_per_kg: dt * dt / (2.0 * self.mass_kg),
            },
        }
    }

    /// `Phi = [[I, a I], [0, (1 - eta) I]]`.
    pub fn phi(&self) -> Matrix6<f64> {
        let mut phi = Matrix6::identity();
        phi.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(Matrix3::identity() * self.position_row().velocity_s));
        phi.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * (1.0 - self.drag)));
        phi
    }

    /// `Gamma = [[b I], [dT / m I]]`.
    pub fn gamma(&self) -> Matrix6x3<f64> {
        let mut gamma = Matrix6x3::zeros();
        gamma
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.position_row().force_s2_per_kg));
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

    /// The state `s` seconds into a step from `x` under the held input `u_n`, `0 <= s <= dT`:
    /// the vehicle between two samples, [`Dynamics::step`] at `s = dT`. Exact: the
    /// continuous vehicle, `v(s) = v_inf + (v - v_inf) e^{-c s}`. The paper's rows: the
    /// position along `v` and the velocity linear in `s`, through both samples.
    pub fn advance(&self, x: &State, u_n: &Vector3<f64>, s: f64) -> State {
        let net = (u_n - self.gravity_force_n()) / self.mass_kg;
        let (p, v) = (x.position_m, x.velocity_mps);
        match self.discretisation {
            Discretisation::PaperEuler => State {
                position_m: p + v * s,
                velocity_mps: v * (1.0 - self.drag * s / self.dt_s) + net * s,
            },
            Discretisation::Exact if self.drag > 0.0 => {
                let c = self.drag_rate();
                let v_inf = net * (self.dt_s / self.drag);
                let decay = libm::exp(-c * s);
                State {
                    position_m: p + v_inf * s + (v - v_inf) * ((1.0 - decay) / c),
                    velocity_mps: v_inf + (v - v_inf) * decay,
                }
            }
            Discretisation::Exact => State {
                position_m: p + v * s + net * (s * s / 2.0),
                velocity_mps: v + net * s,
            },
        }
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

    /// The velocity's response over `s` seconds in the model's own discretisation, alike on
    /// every axis: `(e, g)` with `v(s) = e v + g a` under a held net acceleration `a`
    /// (`(u - u_g) / m`); for the exact sampling `e = e^{-c s}`, `g = (1 - e) dT / eta`.
    pub fn velocity_response(&self, s: f64) -> (f64, f64) {
        let ug = self.gravity_force_n();
        let unit = State {
            position_m: Vector3::zeros(),
            velocity_mps: Vector3::repeat(1.0),
        };
        let decay = self.advance(&unit, &ug, s).velocity_mps.x;
        let rest = State::at_rest(Vector3::zeros());
        let push = ug + Vector3::repeat(self.mass_kg);
        (decay, self.advance(&rest, &push, s).velocity_mps.x)
    }

    /// The model the windows plan on in `disturbance` (docs/design.md §10): the input
    /// bounds in calm-air force, `[u_min + max(d, 0) + r, u_max + min(d, 0) - r]`, the rest
    /// unchanged. A push takes the input it pushes against and gives none where it pushes
    /// along: a steady wind's help is real, but a gust's is gone by the time a plan leans
    /// on it, and an estimate cannot tell them apart in time (own-three-objects in
    /// turbulence planned its descent's braking on an updraft's help and met the ground
    /// when the updraft passed). The reserve `r` gives way, axis by axis, until the hover
    /// input `u_g` is within the bounds with half of what is left on each side; when `d`
    /// alone leaves `u_g` outside them the vehicle cannot be held ([`Dynamics::room_left`]
    /// is negative) and the bounds are the shifted ones.
    pub fn under(&self, disturbance: &Disturbance) -> Dynamics {
        let (d, ug) = (disturbance.force_n, self.hover_input_n());
        let zero = Vector3::zeros();
        let mut input = Bounds3 {
            min: self.input_n.min + d.sup(&zero),
            max: self.input_n.max + d.inf(&zero),
        };
        for i in 0..3 {
            let room = (ug[i] - input.min[i]).min(input.max[i] - ug[i]).max(0.0);
            let r = disturbance.reserve_n[i].clamp(0.0, 0.5 * room);
            input.min[i] += r;
            input.max[i] -= r;
        }
        Dynamics {
            input_n: input,
            ..*self
        }
    }

    /// How much of `calm`'s input this model leaves on each side of the hover input `u_g`:
    /// the least over the axes and sides of `(u_max - u_g) / (u_max,calm - u_g)` and its
    /// like below, 1 in still air, 0 or less when the vehicle cannot be held still.
    pub fn room_left(&self, calm: &Dynamics) -> f64 {
        let ug = self.hover_input_n();
        (0..3)
            .flat_map(|i| {
                [
                    (self.input_n.max[i] - ug[i]) / (calm.input_n.max[i] - ug[i]),
                    (ug[i] - self.input_n.min[i]) / (ug[i] - calm.input_n.min[i]),
                ]
            })
            .fold(f64::INFINITY, f64::min)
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

    /// The continuous vehicle `dp/dt = v`, `dv/dt = c (v_inf - v)` integrated by RK4.
    fn integrated(d: &Dynamics, x: &State, u: &Vector3<f64>, s: f64) -> State {
        let c = -libm::log(1.0 - d.drag) / d.dt_s;
        let v_inf = (u - d.gravity_force_n()) * (d.dt_s / (d.drag * d.mass_kg));
        let f = |v: &Vector3<f64>| (*v, (v_inf - v) * c);
        let (mut p, mut v) = (x.position_m, x.velocity_mps);
        let n = 4000;
        let h = s / n as f64;
        for _ in 0..n {
            let (p1, v1) = f(&v);
            let (p2, v2) = f(&(v + v1 * (h / 2.0)));
            let (p3, v3) = f(&(v + v2 * (h / 2.0)));
            let (p4, v4) = f(&(v + v3 * h));
            p += (p1 + p2 * 2.0 + p3 * 2.0 + p4) * (h / 6.0);
            v += (v1 + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
        }
        State {
            position_m: p,
            velocity_mps: v,
        }
    }

    fn exact() -> Dynamics {
        Dynamics {
            discretisation: Discretisation::Exact,
            ..Dynamics::paper_evaluation()
        }
    }

    #[test]
    fn the_exact_step_is_the_continuous_vehicle_sampled() {
        let d = exact();
        let x = State {
            position_m: Vector3::new(10.0, 20.0, 30.0),
            velocity_mps: Vector3::new(12.0, -7.0, 2.5),
        };
        for u in [
            Vector3::new(35.0, -35.0, 35.0),
            Vector3::new(-20.0, 5.0, -10.0),
            d.hover_input_n(),
        ] {
            let truth = integrated(&d, &x, &u, d.dt_s);
            let stepped = d.step(&x, &u);
            assert!(
                (stepped.to_vector() - truth.to_vector()).norm() < 1e-9,
                "{u:?}"
            );
            assert!((d.advance(&x, &u, d.dt_s).to_vector() - truth.to_vector()).norm() < 1e-9);
            for s in [0.1, 0.37, 0.8] {
                let part = integrated(&d, &x, &u, s);
                assert!((d.advance(&x, &u, s).to_vector() - part.to_vector()).norm() < 1e-9);
            }
            // The velocity row is the paper's: only the position row differs.
            let paper = Dynamics::paper_evaluation().step(&x, &u);
            assert!((stepped.velocity_mps - paper.velocity_mps).norm() < 1e-12);
        }
    }

    #[test]
    fn without_drag_the_exact_step_is_constant_acceleration() {
        let d = Dynamics {
            drag: 0.0,
            ..exact()
        };
        let x = State {
            position_m: Vector3::new(1.0, 2.0, 3.0),
            velocity_mps: Vector3::new(4.0, 0.0, -1.0),
        };
        let u = Vector3::new(6.7, 0.0, d.hover_input_n().z + 3.35);
        let next = d.step(&x, &u);
        // a = (2, 0, 1) m/s^2 over 1 s.
        assert!((next.position_m - Vector3::new(6.0, 2.0, 2.5)).norm() < 1e-12);
        assert!((next.velocity_mps - Vector3::new(6.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(d.advance(&x, &u, d.dt_s), next);
    }

    #[test]
    fn the_exact_displacement_is_a_convex_mix_of_the_two_velocities() {
        // What `reach::step_bounds` relies on: p' - p = dT (l v + (1 - l) v'), l in [0, 1].
        let d = exact();
        let row = d.position_row();
        let late = row.force_s2_per_kg * d.mass_kg / d.dt_s;
        let early = row.velocity_s / d.dt_s - late * (1.0 - d.drag);
        assert!((early + late - 1.0).abs() < 1e-12);
        assert!((0.0..=1.0).contains(&early) && (0.0..=1.0).contains(&late));
        let x = State {
            position_m: Vector3::zeros(),
            velocity_mps: Vector3::new(3.0, -9.0, 1.0),
        };
        let next = d.step(&x, &Vector3::new(30.0, 12.0, 0.0));
        let mix = (x.velocity_mps * early + next.velocity_mps * late) * d.dt_s;
        assert!((next.position_m - mix).norm() < 1e-12);
    }

    #[test]
    fn the_exact_condensed_form_equals_stepping() {
        let d = exact();
        let x0 = State {
            position_m: Vector3::new(140.0, 310.0, 10.0),
            velocity_mps: Vector3::new(3.0, -1.0, 0.0),
        };
        let inputs: [Vector3<f64>; 5] =
            core::array::from_fn(|k| Vector3::new(5.0 * k as f64 - 10.0, 20.0, 30.0 + k as f64));
        let stepped = inputs.iter().fold(x0, |x, u| d.step(&x, u));
        assert!((stepped.to_vector() - d.predict(&x0, &inputs).to_vector()).norm() < 1e-9);
    }

    #[test]
    fn climb_is_slow_as_design_notes_say() {
        let d = Dynamics::paper_evaluation();
        // Full thrust up leaves 35 - 32.86 = 2.14 N: terminal climb speed 3.2 m/s.
        let net = d.input_n.max.z - d.gravity_force_n().z;
        assert!((d.terminal_speed_mps(net) - 3.19).abs() < 0.01);
    }

    #[test]
    fn a_disturbance_moves_the_bounds_and_the_reserve_gives_way_to_the_hover() {
        let d = Dynamics::paper_evaluation();
        let ug = d.hover_input_n().z;
        // A 9 N push along +x (12 m/s of wind on the paper's vehicle), 1 N kept in reserve
        // (1.5 N vertically): calm-air inputs from -35 + 9 + 1 to 35 - 1 along x (the push
        // takes what it pushes against, gives nothing along).
        let wind = Disturbance {
            force_n: Vector3::new(9.0, 0.0, 0.0),
            reserve_n: Vector3::new(1.0, 1.0, 1.5),
        };
        let under = d.under(&wind);
        assert_eq!(under.input_n.min.x, -25.0);
        assert_eq!(under.input_n.max.x, 34.0);
        // Vertically the hover has 2.14 N above it: the reserve is capped at half of it.
        let room = d.input_n.max.z - ug;
        assert!(room < 2.0 * 1.5);
        assert!((under.input_n.max.z - (ug + 0.5 * room)).abs() < 1e-12);
        assert!((under.room_left(&d) - 0.5).abs() < 1e-12);
        // Nothing else moves, and no disturbance changes nothing.
        assert_eq!(under.velocity_mps, d.velocity_mps);
        assert_eq!(d.under(&Disturbance::default()), d);
        assert_eq!(d.room_left(&d), 1.0);
        // A 3 N downdraft leaves the hover above the thrust: it cannot be held.
        let down = Disturbance {
            force_n: Vector3::new(0.0, 0.0, -3.0),
            reserve_n: Vector3::repeat(1.0),
        };
        let under = d.under(&down);
        assert!(under.room_left(&d) < 0.0);
        assert_eq!(under.input_n.max.z, d.input_n.max.z - 3.0);
    }
}
