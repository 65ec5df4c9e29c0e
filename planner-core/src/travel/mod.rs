//! The travel-time model: how long the vehicle takes from one point to another under the
//! limits of eq `agent_dynamics`, straight or around the obstacles of an [`Airspace`]
//! (docs/design.md §3, §4). The zone choice, the visit order of [`crate::sequence`] and the
//! rolling horizon's cost-to-go all price time with it.
//!
//! # Travel-time model
//! The dynamics of eq `agent_dynamics` are decoupled per axis and the input and velocity
//! bounds are boxes, so every axis moves on its own: along axis `i` in direction `+` the
//! vehicle can sustain `min(v_max_i, dT f / (m eta))` with `f = u_max_i - u_g,i` (the
//! terminal speed of [`Dynamics::terminal_speed_mps`]), in direction `-` the same with
//! `f = u_g,i - u_min,i`. A straight leg takes the time of its slowest axis,
//! `max_i |delta_i| / speed_i` ([`TravelModel::travel_time_s`]): a horizontal diagonal is as
//! fast as an axis-aligned move of the same per-axis extent (the bound is per component), and
//! climbing is slow (the paper's vehicle climbs at 3.19 m/s, sinks and flies level at
//! 15 m/s). No acceleration lag is added: with drag the speed approaches its terminal value
//! as `1 - (1 - eta)^k`, so from rest a climb loses about `dT / eta = 5 s` against this
//! estimate and a level dash from rest about 1.3 s (the paper's vehicle reaches 15 m/s in two
//! steps; [`TravelModel::lag_pos_s`] holds these lags, which the rolling horizon's time to go
//! uses to price a velocity). For a straight leg the estimate is therefore a lower bound on
//! the flight time between its ends for any admissible input sequence (from a velocity within
//! the sustained speeds). Visiting each target at its centre, rather than anywhere in its region, errs the
//! other way, by up to a region's half-width over the speed per target.
//!
//! The estimate prices each leg alone, as if the vehicle flew on through its end at the
//! sustained speed. What it cannot see is the cost of stopping: a sink at 15 m/s takes the
//! paper's vehicle 8 steps and 50 m to stop, a climb one step. A second model,
//! [`TravelModel::ending_at_rest`], charges every leg the stop of each axis it moves on
//! ([`stop_lag_s`], exact for eq `agent_dynamics`). Neither is right for every mission: the
//! rehearsal of the horizon module flies the order of each and keeps the faster.
//!
//! # Obstacles
//! [`TravelModel::leg_time_s`] prices a leg around the (already inflated) obstacles of an
//! [`Airspace`]: if the straight segment is clear it is the straight time; otherwise the
//! first obstacle the segment enters is passed over its top (below the envelope's ceiling),
//! under its bottom (above the envelope's floor), around one of its vertical edges, or
//! along one of its sides (two vertical edges), and each detour leg is priced again the same
//! way, at most [`MAX_DETOUR_DEPTH`] levels deep. Detours are tried cheapest-bound first and
//! pruned by the straight time of their polyline (the metric obeys the triangle inequality,
//! so a detour never costs less than its polyline). A leg with no clear detour within that
//! depth costs [`BLOCKED_LEG_PENALTY_S`] plus its straight time: large, finite, and still
//! ordered by length.

use heapless::Vec;
use nalgebra::Vector3;

use crate::dynamics::Dynamics;
use crate::geometry::{Cuboid, Point};

mod detour;

/// Levels of detours tried around obstacles before a leg counts as blocked.
pub const MAX_DETOUR_DEPTH: usize = 3;

/// Points of one priced leg, ends included: each detour level replaces a leg by at most
/// three.
pub const MAX_LEG_POINTS: usize = 3usize.pow(MAX_DETOUR_DEPTH as u32) + 1;

/// Time charged, on top of its straight time, for a leg with no clear detour, seconds.
pub const BLOCKED_LEG_PENALTY_S: f64 = 1.0e6;

/// How far outside an obstacle's faces detour waypoints are placed, metres (the obstacles
/// are already inflated by the vehicle radius and the safety margin; this only keeps the
/// detour legs off the faces in floating point).
pub const DETOUR_CLEARANCE_M: f64 = 0.05;

/// The slowest speed the model assumes along any axis and direction, metres per second: a
/// direction the inputs cannot drive at all is priced as very slow, never as impossible.
pub const MIN_SPEED_MPS: f64 = 1e-3;

/// The smallest move along an axis that a leg ending at rest stops from, metres: below it,
/// a difference of coordinates is rounding.
pub const MIN_MOVE_M: f64 = 1e-6;

/// How the sequencer prices the legs of a route's order: which [`TravelModel`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Pricing {
    /// [`TravelModel::new`]: sinks at the sustained descent speed.
    #[default]
    Sustained,
    /// [`TravelModel::ending_at_rest`]: every leg brakes to rest.
    EndingAtRest,
}

impl Pricing {
    /// The travel model of `dynamics` this pricing orders by.
    pub fn model(self, dynamics: &Dynamics) -> TravelModel {
        let model = TravelModel::new(dynamics);
        match self {
            Pricing::Sustained => model,
            Pricing::EndingAtRest => model.ending_at_rest(),
        }
    }

    /// A short name, for reports (the mission file's spelling).
    pub fn name(self) -> &'static str {
        match self {
            Pricing::Sustained => "sustained",
            Pricing::EndingAtRest => "ending-at-rest",
        }
    }
}

/// How fast the vehicle can travel along each axis, from the bounds of eq `agent_dynamics`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TravelModel {
    /// Sustained speed along +x, +y, +z (up), metres per second.
    pub speed_pos_mps: Vector3<f64>,
    /// Sustained speed along -x, -y, -z (down), metres per second.
    pub speed_neg_mps: Vector3<f64>,
    /// Along +x, +y, +z: the time lost against the sustained speed `v_s` accelerating from
    /// rest, `v_s / a` with `a = f / m` the acceleration from rest, seconds (the climb's
    /// `dT / eta = 5 s`, a level dash's 1.4 s). From a velocity `v` along the direction, the
    /// time to cover `h` is then about `(h - lag v) / v_s + lag`: exact for large `h` on an
    /// axis the velocity bound does not clamp, where `v` approaches `v_s` as
    /// `v_s - (v_s - v_0) (1 - eta)^k`. A velocity away from the direction counts against.
    pub lag_pos_s: Vector3<f64>,
    /// The same along -x, -y, -z.
    pub lag_neg_s: Vector3<f64>,
    /// Along +x, +y, +z: the time lost against the sustained speed bringing a motion at that
    /// speed to rest with the opposite extreme input, seconds ([`stop_lag_s`]: the paper's
    /// vehicle stops a climb within its next step, helped by gravity, so it loses nothing;
    /// a level dash loses 0.9 s).
    pub stop_lag_pos_s: Vector3<f64>,
    /// The same along -x, -y, -z (a sink, stopped by the climb's thrust margin: 4.7 s).
    pub stop_lag_neg_s: Vector3<f64>,
    /// Whether a leg is priced as ending at rest: along each axis it moves on, its time
    /// includes that direction's stop lag. False in [`TravelModel::new`]; see
    /// [`TravelModel::ending_at_rest`].
    pub legs_end_at_rest: bool,
}

/// The time a motion at `speed` along an axis loses against that speed when it is brought
/// to rest by the deceleration `brake_mps2` under the drag `eta` of eq `agent_dynamics`,
/// seconds. Per step the velocity goes `v_{j+1} = (1 - eta) v_j - a dT` (the last step
/// brakes less, to land on rest), so `v_j + c = (v_0 + c) (1 - eta)^j` with `c = a dT / eta`:
/// rest takes `n` steps, the least with `v_n <= 0`, and covers `dT sum_{j<n} v_j`, which at
/// `v_0` would take that over `v_0` (without drag `v_j = v_0 - j a dT`). Zero when the inputs
/// cannot brake (a vehicle that cannot hover is refused by the mission's validation).
pub fn stop_lag_s(speed: f64, brake_mps2: f64, drag: f64, dt_s: f64) -> f64 {
    let dv = brake_mps2 * dt_s;
    if !(dv > 0.0 && dv.is_finite() && speed > 0.0 && speed.is_finite() && dt_s > 0.0) {
        return 0.0;
    }
    // The steps to rest, as a real number, then whole (less rounding).
    let whole = |k: f64| libm::ceil(k - 1e-9).max(1.0);
    let (steps, sum_v) = if drag > 0.0 {
        let c = dv / drag;
        let n = whole(libm::log(c / (speed + c)) / libm::log(1.0 - drag));
        let left = libm::pow(1.0 - drag, n); // (1 - eta)^n
        (n, (speed + c) * (1.0 - left) / drag - c * n)
    } else {
        let n = whole(speed / dv);
        (n, n * speed - dv * n * (n - 1.0) / 2.0)
    };
    steps * dt_s - dt_s * sum_v / speed
}

impl TravelModel {
    /// The model of `dynamics`: per axis and direction, the terminal speed under the extreme
    /// input net of gravity, clamped by the velocity bound and floored at [`MIN_SPEED_MPS`].
    pub fn new(dynamics: &Dynamics) -> Self {
        let g = dynamics.gravity_force_n();
        let sustained = |net_n: f64, bound: f64| {
            let s = if net_n > 0.0 {
                dynamics.terminal_speed_mps(net_n).min(bound)
            } else {
                0.0
            };
            // NaN (a degenerate model) fails the comparison and is floored too.
            if s >= MIN_SPEED_MPS {
                s
            } else {
                MIN_SPEED_MPS
            }
        };
        // A direction the inputs cannot drive has no lag to speak of: it is priced slow.
        let lag = |speed: f64, net_n: f64| {
            let accel = net_n / dynamics.mass_kg;
            if accel > 0.0 && accel.is_finite() {
                speed / accel
            } else {
                0.0
            }
        };
        let mut pos = Vector3::zeros();
        let mut neg = Vector3::zeros();
        let mut lag_pos = Vector3::zeros();
        let mut lag_neg = Vector3::zeros();
        let mut stop_pos = Vector3::zeros();
        let mut stop_neg = Vector3::zeros();
        let (m, eta, dt) = (dynamics.mass_kg, dynamics.drag, dynamics.dt_s);
        for i in 0..3 {
            let (up_n, down_n) = (
                dynamics.input_n.max[i] - g[i],
                g[i] - dynamics.input_n.min[i],
            );
            pos[i] = sustained(up_n, dynamics.velocity_mps.max[i]);
            neg[i] = sustained(down_n, -dynamics.velocity_mps.min[i]);
            lag_pos[i] = lag(pos[i], up_n);
            lag_neg[i] = lag(neg[i], down_n);
            // A motion along + is braked by the force that drives one along -, and back.
            stop_pos[i] = stop_lag_s(pos[i], down_n / m, eta, dt);
            stop_neg[i] = stop_lag_s(neg[i], up_n / m, eta, dt);
        }
        Self {
            speed_pos_mps: pos,
            speed_neg_mps: neg,
            lag_pos_s: lag_pos,
            lag_neg_s: lag_neg,
            stop_lag_pos_s: stop_pos,
            stop_lag_neg_s: stop_neg,
            legs_end_at_rest: false,
        }
    }

    /// This model with every leg priced as ending at rest ([`TravelModel::legs_end_at_rest`]).
    ///
    /// The sustained model prices a leg as if the vehicle flew on through its end at full
    /// speed, and so a sink as fast as level flight. But a sink at 15 m/s is stopped only by
    /// the climb's thrust margin `u_max - u_g`: it takes the paper's vehicle 8 steps and
    /// 50 m, 4.7 s more than those metres take at speed, while a climb stops in one. This
    /// model charges each leg the stop of every axis it moves on; a leg started at speed is
    /// not credited. It is the second opinion on the visit order: it climbs the rows of a
    /// face as a snake and sinks once, which the sustained model cannot see. The rehearsal
    /// ([`crate::rehearsal`]) flies the order of each and keeps the faster.
    pub fn ending_at_rest(self) -> Self {
        Self {
            legs_end_at_rest: true,
            ..self
        }
    }

    /// Sustained climb speed, metres per second.
    pub fn climb_speed_mps(&self) -> f64 {
        self.speed_pos_mps.z
    }

    /// Sustained descent speed, metres per second.
    pub fn descent_speed_mps(&self) -> f64 {
        self.speed_neg_mps.z
    }

    /// The slowest sustained horizontal speed along one axis, over x and y and both
    /// directions, metres per second. A diagonal move is faster: each axis has its own.
    pub fn horizontal_speed_mps(&self) -> f64 {
        self.speed_pos_mps
            .x
            .min(self.speed_pos_mps.y)
            .min(self.speed_neg_mps.x)
            .min(self.speed_neg_mps.y)
    }

    /// Time to cover `delta` metres along `axis` (and, for a leg that ends at rest, to stop),
    /// seconds.
    fn axis_time_s(&self, axis: usize, delta: f64) -> f64 {
        let (speed, stop) = if delta >= 0.0 {
            (self.speed_pos_mps[axis], self.stop_lag_pos_s[axis])
        } else {
            (self.speed_neg_mps[axis], self.stop_lag_neg_s[axis])
        };
        let stop = if self.legs_end_at_rest && delta.abs() > MIN_MOVE_M {
            stop
        } else {
            0.0
        };
        delta.abs() / speed + stop
    }

    /// Straight-leg time from `a` to `b` ignoring obstacles: the slowest axis dominates,
    /// `max_i |b_i - a_i| / speed_i` with the climb or descent speed for z, seconds.
    pub fn travel_time_s(&self, a: &Point, b: &Point) -> f64 {
        let d = b - a;
        self.axis_time_s(0, d.x)
            .max(self.axis_time_s(1, d.y))
            .max(self.axis_time_s(2, d.z))
    }
}

/// Where the vehicle may fly: inside the envelope, outside the obstacles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Airspace<'a> {
    /// Obstacles and objects of interest, already inflated by the vehicle radius and the
    /// safety margin; only their open interiors are forbidden.
    pub obstacles: &'a [Cuboid],
    /// The flight envelope (world less the vehicle radius, below the ceiling).
    pub envelope: Cuboid,
}

impl<'a> Airspace<'a> {
    /// The airspace of `envelope` less `obstacles`.
    pub fn new(obstacles: &'a [Cuboid], envelope: Cuboid) -> Self {
        Self {
            obstacles,
            envelope,
        }
    }

    /// True when the segment `a -> b` meets no obstacle's interior
    /// ([`Cuboid::segment_intersects`]).
    pub fn is_clear(&self, a: &Point, b: &Point) -> bool {
        !self.obstacles.iter().any(|o| o.segment_intersects(a, b))
    }

    /// True when `p` is in the closed envelope and in no obstacle's interior.
    pub fn is_free(&self, p: &Point) -> bool {
        self.envelope.contains_closed(p) && !self.obstacles.iter().any(|o| o.contains(p))
    }

    /// The obstacle the segment `a -> b` enters first (lowest index on ties).
    fn first_blocking(&self, a: &Point, b: &Point) -> Option<&'a Cuboid> {
        let mut first: Option<(f64, &'a Cuboid)> = None;
        for c in self.obstacles {
            if c.segment_intersects(a, b) {
                let t = c.segment_entry(a, b);
                match first {
                    Some((t_first, _)) if t >= t_first => {}
                    _ => first = Some((t, c)),
                }
            }
        }
        first.map(|(_, c)| c)
    }
}

/// A priced leg: the polyline [`TravelModel::leg_time_s`] flies, ends included.
#[derive(Debug, Clone, PartialEq)]
pub struct LegPath {
    /// The points from the leg's start to its end.
    pub points: Vec<Point, MAX_LEG_POINTS>,
    /// The leg's time, seconds ([`TravelModel::leg_time_s`]).
    pub time_s: f64,
}

impl LegPath {
    /// True unless the leg fell back to [`BLOCKED_LEG_PENALTY_S`].
    pub fn is_clear(&self) -> bool {
        self.time_s < BLOCKED_LEG_PENALTY_S
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_vehicle_speeds() {
        let m = TravelModel::new(&Dynamics::paper_evaluation());
        assert_eq!(m.horizontal_speed_mps(), 15.0);
        assert_eq!(m.descent_speed_mps(), 15.0);
        // (35 - 3.35 * 9.81) / (3.35 * 0.2).
        assert!((m.climb_speed_mps() - 2.1365 / 0.67).abs() < 1e-9);
    }

    #[test]
    fn degenerate_directions_are_slow_not_impossible() {
        let mut d = Dynamics::paper_evaluation();
        d.input_n.max.z = 20.0; // cannot even hover
        let m = TravelModel::new(&d);
        assert_eq!(m.climb_speed_mps(), MIN_SPEED_MPS);
        let t = m.travel_time_s(&Point::zeros(), &Point::new(0.0, 0.0, 1.0));
        assert!(t.is_finite() && t >= 999.0);
    }
}
