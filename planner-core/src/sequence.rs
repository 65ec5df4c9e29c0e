//! Visit order of the zone cubes: an open path from the start through every target to the
//! goal, priced in travel time under the vehicle's limits (docs/design.md §3, §4).
//!
//! The paper never computes a visiting order: in Program P2 the binaries `z_tci` of the 3D
//! search constraints S_1..S_4 say *when* the vehicle is inside cuboid `c` of zone `i`, so
//! the order is chosen implicitly, together with the trajectory, by the MIQP. That is what
//! makes the full problem grow as `T |Z| (L + 1)` binaries. Here the order is split out: a
//! travelling-salesman path over the targets (the interior regions of the chosen zones),
//! priced by the same travel-time model the zone choice and the rolling-horizon cost-to-go
//! use ([`TravelModel`], [`SequenceProblem::path_time_s`]), so a short window only has to
//! reach the next targets of the sequence while the remainder is priced by this module.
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
//! The max-metric has plateaus: many orders take the same time. The search breaks the ties
//! by length ([`SequenceProblem::leg_cost`], [`TIE_BREAK_S_PER_M`]); reported times are
//! times.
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
//!
//! # Sequencing
//! [`SequenceProblem::solve`] builds a path from several constructions (nearest neighbour
//! from the start, nearest neighbour backwards from the goal, and cheapest insertion for up
//! to [`CHEAPEST_INSERTION_MAX_TARGETS`] targets) and improves each by first-improvement
//! local search with the start and the goal fixed: 2-opt (segment reversal), Or-opt (moving a
//! chain of 1 to 3 targets elsewhere, forwards or reversed) and swaps of two targets, until no
//! move improves or [`MAX_IMPROVEMENTS`] moves were made. The best path is then kicked
//! ([`Effort::kicks`] double-bridge kicks from a fixed pseudo-random sequence, each followed
//! by the local search again; iterated local search). Up to [`Effort::exact_max_targets`]
//! targets (default [`DEFAULT_EXACT_MAX_TARGETS`]) a depth-first branch and bound, seeded with
//! the heuristic's path, proves it optimal or replaces it by the optimum. The metric is
//! asymmetric (climbing is slower than sinking), so reversals are priced leg by leg. Scans run
//! in a fixed order and only strict improvements replace the best: the result is
//! deterministic.
//!
//! Leg times are computed on the fly, or, with [`SequenceProblem::solve_with_cache`], once
//! into a caller-provided matrix of [`SequenceProblem::cache_len`] `f64`s (`(n + 1)^2`: 11 kB
//! for the paper's 36 targets, 1.2 MB for [`MAX_TARGETS`], hence the caller's buffer). Both
//! give the same result; the cache saves the time of re-pricing blocked legs (the local
//! search evaluates millions of legs; with the cache the paper's 36 targets take a few
//! milliseconds in a release build, on the fly several hundred times longer). The working
//! memory on the stack is a few kilobytes (paths of [`MAX_TARGETS`] `u16`s and one flag per
//! target).
//!
//! For the rolling horizon, [`SequenceProblem::cost_to_go_s`] prices the remainder of a
//! sequence from the vehicle's position with one fresh leg.
//!
//! # Targets and the goal
//! A target is visited at the centre of its region. The goal is entered at the point of the
//! goal region (within the envelope) nearest to the last target, per axis, which minimises the
//! straight time to it; if that point lies in an obstacle the goal region's centre is used.

use heapless::Vec;
use nalgebra::Vector3;

use crate::dynamics::Dynamics;
use crate::geometry::{Cuboid, Point};
use crate::limits::{MAX_CUBES_PER_ZONE, MAX_OBJECTS};

/// Targets one sequence can hold: every cuboid of one zone of every object.
pub const MAX_TARGETS: usize = MAX_OBJECTS * MAX_CUBES_PER_ZONE;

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

/// Cheapest insertion (`O(n^3)` leg evaluations) is one of the constructions up to this many
/// targets.
pub const CHEAPEST_INSERTION_MAX_TARGETS: usize = 64;

/// Improving moves the local search makes from one construction before it stops.
pub const MAX_IMPROVEMENTS: usize = 4 * MAX_TARGETS;

/// Kicks of the iterated local search in the default [`Effort`].
pub const DEFAULT_KICKS: usize = 32;

/// Targets up to which the default [`Effort`] proves the path optimal.
pub const DEFAULT_EXACT_MAX_TARGETS: usize = 8;

/// Targets up to which branch and bound may be asked for (its time grows as `n!` at worst:
/// 3.6 million leaves at 10).
pub const EXACT_LIMIT_TARGETS: usize = 10;

/// Seed of the kicks' pseudo-random sequence (fixed: the result is deterministic).
const KICK_SEED: u64 = 0x2545_F491_4F6C_DD1D;

/// Seconds the search adds per metre of a leg's straight length (not part of any reported
/// time): a tie-break. The max-metric has plateaus, and among orders equally fast it picks
/// the shortest (the paper's one-face missions: rows flown as a snake, not each in the same
/// direction). 1 km adds 0.1 s, below the model's resolution.
pub const TIE_BREAK_S_PER_M: f64 = 1e-4;

/// The smallest move along an axis that a leg ending at rest stops from, metres: below it,
/// a difference of coordinates is rounding.
pub const MIN_MOVE_M: f64 = 1e-6;

/// Detour candidates around one obstacle: over, under, 4 edges, 8 sides.
const MAX_CANDIDATES: usize = 14;

/// Detour waypoints of one candidate.
type Waypoints = Vec<Point, 2>;

/// Nodes of a path: the targets, the start and the goal.
type NodePath = Vec<u16, { MAX_TARGETS + 2 }>;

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

    /// The horizontal part of [`TravelModel::travel_time_s`] between two `(x, y)`.
    fn horizontal_time_s(&self, a: (f64, f64), b: (f64, f64)) -> f64 {
        self.axis_time_s(0, b.0 - a.0)
            .max(self.axis_time_s(1, b.1 - a.1))
    }

    /// Time of the leg from `a` to `b` around the obstacles of `airspace`, seconds (see the
    /// module documentation). Never infinite for finite input; at least
    /// [`BLOCKED_LEG_PENALTY_S`] when no clear detour was found.
    pub fn leg_time_s(&self, a: &Point, b: &Point, airspace: &Airspace<'_>) -> f64 {
        self.leg_time_rec(a, b, airspace, MAX_DETOUR_DEPTH)
    }

    /// The polyline that [`TravelModel::leg_time_s`] prices, with its time.
    pub fn leg_path(&self, a: &Point, b: &Point, airspace: &Airspace<'_>) -> LegPath {
        let mut points = Vec::new();
        let _ = points.push(*a);
        self.leg_path_rec(a, b, airspace, MAX_DETOUR_DEPTH, &mut points);
        LegPath {
            points,
            time_s: self.leg_time_s(a, b, airspace),
        }
    }

    fn leg_time_rec(&self, a: &Point, b: &Point, air: &Airspace<'_>, depth: usize) -> f64 {
        let straight = self.travel_time_s(a, b);
        let Some(blocker) = air.first_blocking(a, b) else {
            return straight;
        };
        let blocked = BLOCKED_LEG_PENALTY_S + straight;
        if depth == 0 {
            return blocked;
        }
        self.best_detour(a, b, blocker, air, depth)
            .map_or(blocked, |(t, _)| t.min(blocked))
    }

    fn leg_path_rec(
        &self,
        a: &Point,
        b: &Point,
        air: &Airspace<'_>,
        depth: usize,
        out: &mut Vec<Point, MAX_LEG_POINTS>,
    ) {
        let detour = match air.first_blocking(a, b) {
            Some(blocker) if depth > 0 => {
                let blocked = BLOCKED_LEG_PENALTY_S + self.travel_time_s(a, b);
                self.best_detour(a, b, blocker, air, depth)
                    .filter(|(t, _)| *t < blocked)
            }
            _ => None,
        };
        match detour {
            None => {
                // A zero-length leg (a detour through its own start) adds no point. The push
                // cannot fail: each level replaces a leg by at most three.
                if out.last() != Some(b) {
                    let _ = out.push(*b);
                }
            }
            Some((_, waypoints)) => {
                let mut prev = *a;
                for w in &waypoints {
                    self.leg_path_rec(&prev, w, air, depth - 1, out);
                    prev = *w;
                }
                self.leg_path_rec(&prev, b, air, depth - 1, out);
            }
        }
    }

    /// Straight time of the polyline `a -> waypoints -> b`: a lower bound on its priced time.
    fn polyline_straight_s(&self, a: &Point, waypoints: &[Point], b: &Point) -> f64 {
        let mut prev = *a;
        let mut t = 0.0;
        for w in waypoints {
            t += self.travel_time_s(&prev, w);
            prev = *w;
        }
        t + self.travel_time_s(&prev, b)
    }

    fn polyline_time_s(
        &self,
        a: &Point,
        waypoints: &[Point],
        b: &Point,
        air: &Airspace<'_>,
        depth: usize,
    ) -> f64 {
        let mut prev = *a;
        let mut t = 0.0;
        for w in waypoints {
            t += self.leg_time_rec(&prev, w, air, depth);
            prev = *w;
        }
        t + self.leg_time_rec(&prev, b, air, depth)
    }

    /// The cheapest detour around `blocker` for the leg `a -> b`, with its priced time.
    fn best_detour(
        &self,
        a: &Point,
        b: &Point,
        blocker: &Cuboid,
        air: &Airspace<'_>,
        depth: usize,
    ) -> Option<(f64, Waypoints)> {
        let candidates = self.detour_candidates(a, b, blocker, air);
        let mut ranked: Vec<(f64, usize), MAX_CANDIDATES> = candidates
            .iter()
            .enumerate()
            .filter(|(_, w)| w.iter().all(|p| air.is_free(p)))
            .map(|(i, w)| (self.polyline_straight_s(a, w, b), i))
            .collect();
        ranked.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut best: Option<(f64, usize)> = None;
        for &(bound, i) in &ranked {
            if let Some((t_best, _)) = best {
                if bound >= t_best {
                    break;
                }
            }
            let t = self.polyline_time_s(a, &candidates[i], b, air, depth - 1);
            match best {
                Some((t_best, _)) if t >= t_best => {}
                _ => best = Some((t, i)),
            }
        }
        best.map(|(t, i)| (t, candidates[i].clone()))
    }

    /// Waypoint sets that pass `c`: over its top, under its bottom, around each vertical
    /// edge, along each side in both directions.
    fn detour_candidates(
        &self,
        a: &Point,
        b: &Point,
        c: &Cuboid,
        air: &Airspace<'_>,
    ) -> Vec<Waypoints, MAX_CANDIDATES> {
        let eps = DETOUR_CLEARANCE_M;
        let mut out: Vec<Waypoints, MAX_CANDIDATES> = Vec::new();
        let over = c.max.z + eps;
        let under = c.min.z - eps;
        let levels = [
            (over, over <= air.envelope.max.z),
            (under, under >= air.envelope.min.z),
        ];
        let (t0, t1) = footprint_interval(c, eps, a, b);
        let d = b - a;
        for (level, allowed) in levels {
            if !allowed {
                continue;
            }
            let mut w1 = a + d * t0;
            let mut w2 = a + d * t1;
            w1.z = level;
            w2.z = level;
            let mut w = Waypoints::new();
            let _ = w.push(w1);
            if (w2 - w1).norm() > 1e-9 {
                let _ = w.push(w2);
            }
            let _ = out.push(w);
        }
        let xs = [c.min.x - eps, c.max.x + eps];
        let ys = [c.min.y - eps, c.max.y + eps];
        let corners = [
            (xs[0], ys[0]),
            (xs[1], ys[0]),
            (xs[1], ys[1]),
            (xs[0], ys[1]),
        ];
        for corner in corners {
            let _ = out.push(self.around(a, b, &[corner], &air.envelope));
        }
        for k in 0..4 {
            let (p, q) = (corners[k], corners[(k + 1) % 4]);
            let _ = out.push(self.around(a, b, &[p, q], &air.envelope));
            let _ = out.push(self.around(a, b, &[q, p], &air.envelope));
        }
        out
    }

    /// Waypoints at the horizontal positions `xy`, their heights spread from `a.z` to `b.z`
    /// in proportion to the horizontal time flown: this never makes the polyline slower than
    /// its horizontal time or its total climb time, whichever is larger.
    fn around(&self, a: &Point, b: &Point, xy: &[(f64, f64)], envelope: &Cuboid) -> Waypoints {
        let mut h = [0.0; 3];
        let mut prev = (a.x, a.y);
        for (j, &p) in xy.iter().enumerate() {
            h[j] = self.horizontal_time_s(prev, p);
            prev = p;
        }
        h[xy.len()] = self.horizontal_time_s(prev, (b.x, b.y));
        let total: f64 = h.iter().sum();
        let mut w = Waypoints::new();
        let mut flown = 0.0;
        for (j, &(x, y)) in xy.iter().enumerate() {
            flown += h[j];
            let f = if total > 0.0 { flown / total } else { 0.0 };
            let z = (a.z + (b.z - a.z) * f).clamp(envelope.min.z, envelope.max.z);
            let _ = w.push(Point::new(x, y, z));
        }
        w
    }
}

/// The parameters `[t0, t1]` of the segment `a -> b` whose horizontal projection lies in the
/// footprint of `c` grown by `eps`; `[0, 1]` if the projection misses it.
fn footprint_interval(c: &Cuboid, eps: f64, a: &Point, b: &Point) -> (f64, f64) {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for i in 0..2 {
        let (lo, hi) = (c.min[i] - eps, c.max[i] + eps);
        if d[i] == 0.0 {
            if a[i] < lo || a[i] > hi {
                return (0.0, 1.0);
            }
            continue;
        }
        let (s0, s1) = ((lo - a[i]) / d[i], (hi - a[i]) / d[i]);
        t0 = t0.max(s0.min(s1));
        t1 = t1.min(s0.max(s1));
    }
    if t0 > t1 {
        (0.0, 1.0)
    } else {
        (t0, t1)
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

/// A target: an index into the problem's target slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TargetId(pub u16);

impl TargetId {
    /// The index into the target slice.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// A stop on the open path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Stop {
    /// The start position.
    Start,
    /// A target's region.
    Target(TargetId),
    /// The goal region.
    Goal,
}

/// Why a sequencing problem was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SequenceError {
    /// More targets than [`MAX_TARGETS`].
    TooManyTargets {
        /// How many were given.
        count: usize,
        /// [`MAX_TARGETS`].
        max: usize,
    },
    /// A coordinate of the start, a target, the goal, an obstacle or the envelope is NaN or
    /// infinite.
    NotFinite,
}

impl core::fmt::Display for SequenceError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SequenceError::TooManyTargets { count, max } => {
                write!(f, "{count} targets, more than {max} allowed (MAX_TARGETS)")
            }
            SequenceError::NotFinite => write!(f, "a coordinate is NaN or infinite"),
        }
    }
}

/// A visit order with its times.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// The targets in visiting order, each exactly once.
    pub order: Vec<TargetId, MAX_TARGETS>,
    /// Leg times, seconds: `leg_times_s[k]` ends at `order[k]`, the last one at the goal.
    pub leg_times_s: Vec<f64, { MAX_TARGETS + 1 }>,
    /// Estimated time from the start through every target to the goal, seconds.
    pub total_s: f64,
    /// Where the goal region is entered.
    pub goal_point: Point,
}

impl Sequence {
    /// True unless some leg fell back to [`BLOCKED_LEG_PENALTY_S`].
    pub fn is_clear(&self) -> bool {
        self.leg_times_s.iter().all(|t| *t < BLOCKED_LEG_PENALTY_S)
    }

    /// Time still to fly once the first `visited` targets of the order are reached (the
    /// vehicle at `order[visited - 1]`, or at the start for 0), seconds.
    pub fn remaining_s(&self, visited: usize) -> f64 {
        self.leg_times_s.iter().skip(visited).sum()
    }
}

/// One sequencing problem: start, targets, goal, airspace and travel model.
#[derive(Debug, Clone, Copy)]
pub struct SequenceProblem<'a> {
    model: TravelModel,
    airspace: Airspace<'a>,
    start: Point,
    targets: &'a [Cuboid],
    goal: Cuboid,
}

impl<'a> SequenceProblem<'a> {
    /// The problem of flying from `start` through the regions `targets` (visited at their
    /// centres) to `goal`, in `airspace`, priced by `model`.
    pub fn new(
        model: TravelModel,
        airspace: Airspace<'a>,
        start: Point,
        targets: &'a [Cuboid],
        goal: Cuboid,
    ) -> Result<Self, SequenceError> {
        if targets.len() > MAX_TARGETS {
            return Err(SequenceError::TooManyTargets {
                count: targets.len(),
                max: MAX_TARGETS,
            });
        }
        let finite_box = |c: &Cuboid| c.min.iter().chain(c.max.iter()).all(|v| v.is_finite());
        let finite = start.iter().all(|v| v.is_finite())
            && targets.iter().all(finite_box)
            && airspace.obstacles.iter().all(finite_box)
            && finite_box(&goal)
            && finite_box(&airspace.envelope);
        if !finite {
            return Err(SequenceError::NotFinite);
        }
        Ok(Self {
            model,
            airspace,
            start,
            targets,
            goal: goal.intersection(&airspace.envelope).unwrap_or(goal),
        })
    }

    /// The travel model.
    pub fn model(&self) -> &TravelModel {
        &self.model
    }

    /// The airspace.
    pub fn airspace(&self) -> &Airspace<'a> {
        &self.airspace
    }

    /// Number of targets.
    pub fn target_count(&self) -> usize {
        self.targets.len()
    }

    /// Where target `id` is visited (its region's centre), if it exists.
    pub fn target_point(&self, id: TargetId) -> Option<Point> {
        self.targets.get(id.index()).map(Cuboid::center)
    }

    /// Where the goal region is entered when coming from `from`: its point nearest `from`
    /// per axis (within the envelope), or its centre if that point lies in an obstacle.
    pub fn goal_point_from(&self, from: &Point) -> Point {
        let p = from.sup(&self.goal.min).inf(&self.goal.max);
        if self.airspace.obstacles.iter().any(|o| o.contains(&p)) {
            self.goal.center()
        } else {
            p
        }
    }

    /// Time of the leg between two stops, seconds ([`TravelModel::leg_time_s`]); infinite
    /// for a leg into the start, out of the goal, or with an unknown target.
    pub fn leg_time_s(&self, from: Stop, to: Stop) -> f64 {
        match self.ends(from, to) {
            Some((a, b)) => self.model.leg_time_s(&a, &b, &self.airspace),
            None => f64::INFINITY,
        }
    }

    /// Where a leg between two stops starts and ends; `None` out of the goal, into the start
    /// or with an unknown target.
    fn ends(&self, from: Stop, to: Stop) -> Option<(Point, Point)> {
        let a = match from {
            Stop::Start => self.start,
            Stop::Target(id) => self.target_point(id)?,
            Stop::Goal => return None,
        };
        Some((a, self.point_from(&a, to)?))
    }

    fn time_from_s(&self, a: &Point, to: Stop) -> f64 {
        match self.point_from(a, to) {
            Some(b) => self.model.leg_time_s(a, &b, &self.airspace),
            None => f64::INFINITY,
        }
    }

    /// Where the leg from `a` to `to` ends; `None` into the start or an unknown target.
    fn point_from(&self, a: &Point, to: Stop) -> Option<Point> {
        match to {
            Stop::Start => None,
            Stop::Target(id) => self.target_point(id),
            Stop::Goal => Some(self.goal_point_from(a)),
        }
    }

    /// The price of a leg in the search: its time plus [`TIE_BREAK_S_PER_M`] per metre of
    /// its straight length, so that of two orders equally fast the shorter wins; infinite
    /// where [`SequenceProblem::leg_time_s`] is.
    pub fn leg_cost(&self, from: Stop, to: Stop) -> f64 {
        match self.ends(from, to) {
            Some((a, b)) => {
                self.model.leg_time_s(&a, &b, &self.airspace) + TIE_BREAK_S_PER_M * (b - a).norm()
            }
            None => f64::INFINITY,
        }
    }

    /// Time from `from` through `order` to the goal, seconds: the cost-to-go of a vehicle at
    /// `from` with `order` still to visit. Infinite if an id is unknown.
    pub fn path_time_s(&self, from: &Point, order: &[TargetId]) -> f64 {
        let mut t = 0.0;
        let mut at = *from;
        for &id in order {
            t += self.time_from_s(&at, Stop::Target(id));
            match self.target_point(id) {
                Some(p) => at = p,
                None => return f64::INFINITY,
            }
        }
        t + self.time_from_s(&at, Stop::Goal)
    }

    /// The cost-to-go of a vehicle at `position` that has visited the first `visited`
    /// targets of `sequence`: one leg priced now to the next target (or the goal), the rest
    /// from `sequence.leg_times_s`, seconds.
    pub fn cost_to_go_s(&self, sequence: &Sequence, position: &Point, visited: usize) -> f64 {
        let next = match sequence.order.get(visited) {
            Some(id) => Stop::Target(*id),
            None => Stop::Goal,
        };
        let rest: f64 = sequence.leg_times_s.iter().skip(visited + 1).sum();
        self.time_from_s(position, next) + rest
    }

    /// Time from the start through `order` to the goal, seconds.
    pub fn order_time_s(&self, order: &[TargetId]) -> f64 {
        self.path_time_s(&self.start, order)
    }

    /// Length of the leg-time cache [`SequenceProblem::solve_with_cache`] uses:
    /// `(n + 1)^2` for `n` targets.
    pub fn cache_len(&self) -> usize {
        let m = self.targets.len() + 1;
        m * m
    }

    /// The visit order with the default [`Effort`], leg times computed on the fly.
    pub fn solve(&self) -> Sequence {
        self.solve_with_effort(&Effort::default(), &mut [])
    }

    /// The visit order with the default [`Effort`], leg times computed once into `cache` if
    /// it holds at least [`SequenceProblem::cache_len`] values (on the fly otherwise). The
    /// result is the same as [`SequenceProblem::solve`]'s.
    pub fn solve_with_cache(&self, cache: &mut [f64]) -> Sequence {
        self.solve_with_effort(&Effort::default(), cache)
    }

    /// The visit order with `effort`, leg times cached in `cache` as for
    /// [`SequenceProblem::solve_with_cache`].
    pub fn solve_with_effort(&self, effort: &Effort, cache: &mut [f64]) -> Sequence {
        let len = self.cache_len();
        if cache.len() < len {
            return self.solve_legs(
                effort,
                &Legs {
                    problem: self,
                    cache: None,
                },
            );
        }
        let cache = &mut cache[..len];
        let n = self.targets.len();
        let direct = Legs {
            problem: self,
            cache: None,
        };
        for row in 0..=n {
            for col in 0..=n {
                let to = if col == n { n + 1 } else { col };
                cache[row * (n + 1) + col] = if row == col && row < n {
                    0.0
                } else {
                    direct.cost(row as u16, to as u16)
                };
            }
        }
        self.solve_legs(
            effort,
            &Legs {
                problem: self,
                cache: Some(cache),
            },
        )
    }

    fn solve_legs(&self, effort: &Effort, legs: &Legs<'_, '_>) -> Sequence {
        let n = self.targets.len();
        let (mut best_cost, mut path) = heuristic(legs, effort.kicks);
        if n <= effort.exact_max_targets.min(EXACT_LIMIT_TARGETS) {
            branch_and_bound(legs, &mut path, &mut best_cost);
        }
        let mut order = Vec::new();
        let mut leg_times_s = Vec::new();
        for w in path.windows(2) {
            let _ = leg_times_s.push(legs.time_s(w[0], w[1]));
            if usize::from(w[1]) < n {
                let _ = order.push(TargetId(w[1]));
            }
        }
        let last = order
            .last()
            .and_then(|id| self.target_point(*id))
            .unwrap_or(self.start);
        Sequence {
            total_s: leg_times_s.iter().sum(),
            goal_point: self.goal_point_from(&last),
            order,
            leg_times_s,
        }
    }
}

/// How hard [`SequenceProblem::solve_with_effort`] tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Effort {
    /// Up to this many targets (capped at [`EXACT_LIMIT_TARGETS`]) the heuristic's path is
    /// then proven optimal, or replaced by the optimum, by depth-first branch and bound.
    pub exact_max_targets: usize,
    /// Kicks of the iterated local search after the constructions (0: local search only).
    pub kicks: usize,
}

impl Default for Effort {
    /// Exact up to [`DEFAULT_EXACT_MAX_TARGETS`] targets, [`DEFAULT_KICKS`] kicks.
    fn default() -> Self {
        Self {
            exact_max_targets: DEFAULT_EXACT_MAX_TARGETS,
            kicks: DEFAULT_KICKS,
        }
    }
}

/// The constructions, each improved by local search, then `kicks` kicks of iterated local
/// search from the best; returns the best path and its time.
fn heuristic(legs: &Legs<'_, '_>, kicks: usize) -> (f64, NodePath) {
    let n = legs.n();
    let mut best: Option<(f64, NodePath)> = None;
    let constructions: [fn(&Legs<'_, '_>) -> NodePath; 3] =
        [nearest_forward, nearest_backward, cheapest_insertion];
    for (k, construct) in constructions.iter().enumerate() {
        if k == 2 && n > CHEAPEST_INSERTION_MAX_TARGETS {
            continue;
        }
        let mut path = construct(legs);
        local_search(legs, &mut path);
        let cost = legs.path_cost(&path);
        match &best {
            Some((c, _)) if !improves(cost, *c) => {}
            _ => best = Some((cost, path)),
        }
    }
    // Cannot be None: there is always at least one construction.
    let (mut best_cost, mut path) = best.unwrap_or_default();
    if n < 3 {
        return (best_cost, path);
    }
    // Iterated local search: kick the current path, descend again, move on unless worse.
    let mut rng = KICK_SEED;
    let (mut current, mut current_cost) = (path.clone(), best_cost);
    for _ in 0..kicks {
        let mut kicked = current.clone();
        double_bridge(&mut kicked, &mut rng);
        local_search(legs, &mut kicked);
        let cost = legs.path_cost(&kicked);
        // Sideways steps are taken: the max-metric has plateaus.
        if !improves(current_cost, cost) {
            if improves(cost, best_cost) {
                best_cost = cost;
                path = kicked.clone();
            }
            current_cost = cost;
            current = kicked;
        }
    }
    (best_cost, path)
}

/// Replaces `path` (of time `cost`) by an optimal one, if it is not: depth-first search over
/// the targets in index order, pruned by the time so far plus the cheapest way into every
/// target left and into the goal. Only a strictly shorter path replaces the incumbent, so the
/// result is deterministic. For at most [`EXACT_LIMIT_TARGETS`] targets.
fn branch_and_bound(legs: &Legs<'_, '_>, path: &mut NodePath, cost: &mut f64) {
    let n = legs.n();
    if !(2..=EXACT_LIMIT_TARGETS).contains(&n) {
        return;
    }
    let (start, goal) = (n as u16, (n + 1) as u16);
    let mut min_in = [0.0; EXACT_LIMIT_TARGETS];
    for (t, m) in min_in[..n].iter_mut().enumerate() {
        let t = t as u16;
        *m = (0..=n as u16)
            .filter(|&u| u != t)
            .map(|u| legs.cost(u, t))
            .fold(f64::INFINITY, f64::min);
    }
    let min_goal = (0..n as u16)
        .map(|t| legs.cost(t, goal))
        .fold(f64::INFINITY, f64::min);
    let mut search = Search {
        legs,
        min_in,
        min_goal,
        used: [false; EXACT_LIMIT_TARGETS],
        stack: NodePath::new(),
        best: path,
        best_cost: cost,
    };
    let _ = search.stack.push(start);
    let rest: f64 = min_in[..n].iter().sum();
    search.descend(0.0, rest);
}

/// The state of [`branch_and_bound`].
struct Search<'s, 'l, 'p, 'c> {
    legs: &'l Legs<'p, 'c>,
    min_in: [f64; EXACT_LIMIT_TARGETS],
    min_goal: f64,
    used: [bool; EXACT_LIMIT_TARGETS],
    stack: NodePath,
    best: &'s mut NodePath,
    best_cost: &'s mut f64,
}

impl Search<'_, '_, '_, '_> {
    fn descend(&mut self, so_far: f64, rest: f64) {
        let n = self.legs.n();
        let at = self.stack[self.stack.len() - 1];
        if self.stack.len() == n + 1 {
            let goal = (n + 1) as u16;
            let total = so_far + self.legs.cost(at, goal);
            if total < *self.best_cost {
                *self.best_cost = total;
                self.best.clone_from(&self.stack);
                let _ = self.best.push(goal);
            }
            return;
        }
        for t in 0..n {
            if self.used[t] {
                continue;
            }
            let next = so_far + self.legs.cost(at, t as u16);
            let left = rest - self.min_in[t];
            if next + left + self.min_goal >= *self.best_cost {
                continue;
            }
            self.used[t] = true;
            let _ = self.stack.push(t as u16);
            self.descend(next, left);
            self.stack.pop();
            self.used[t] = false;
        }
    }
}

/// Leg times between path nodes: targets `0..n`, the start `n`, the goal `n + 1`.
struct Legs<'p, 'c> {
    problem: &'p SequenceProblem<'p>,
    cache: Option<&'c [f64]>,
}

impl Legs<'_, '_> {
    fn n(&self) -> usize {
        self.problem.targets.len()
    }

    fn cost(&self, from: u16, to: u16) -> f64 {
        let n = self.n();
        let (u, v) = (usize::from(from), usize::from(to));
        if let Some(m) = self.cache {
            let col = if v == n + 1 { n } else { v };
            return m[u * (n + 1) + col];
        }
        self.problem.leg_cost(self.stop(from), self.stop(to))
    }

    /// The time of a leg, without the tie-break of [`Legs::cost`], seconds.
    fn time_s(&self, from: u16, to: u16) -> f64 {
        self.problem.leg_time_s(self.stop(from), self.stop(to))
    }

    fn stop(&self, node: u16) -> Stop {
        let n = self.n();
        match usize::from(node) {
            i if i == n => Stop::Start,
            i if i == n + 1 => Stop::Goal,
            _ => Stop::Target(TargetId(node)),
        }
    }

    fn path_cost(&self, path: &[u16]) -> f64 {
        path.windows(2).map(|w| self.cost(w[0], w[1])).sum()
    }
}

/// True when `new` is smaller than `old` by more than rounding.
fn improves(new: f64, old: f64) -> bool {
    new < old - (1e-9 + 1e-12 * old.abs())
}

/// Nearest neighbour from the start: always fly to the quickest unvisited target.
fn nearest_forward(legs: &Legs<'_, '_>) -> NodePath {
    let n = legs.n();
    let mut visited = [false; MAX_TARGETS];
    let mut path = NodePath::new();
    let _ = path.push(n as u16);
    let mut at = n as u16;
    for _ in 0..n {
        let mut best: Option<(f64, usize)> = None;
        for (t, _) in visited[..n].iter().enumerate().filter(|(_, v)| !**v) {
            let c = legs.cost(at, t as u16);
            match best {
                Some((b, _)) if c >= b => {}
                _ => best = Some((c, t)),
            }
        }
        let Some((_, t)) = best else { break };
        visited[t] = true;
        let _ = path.push(t as u16);
        at = t as u16;
    }
    let _ = path.push((n + 1) as u16);
    path
}

/// Nearest neighbour backwards from the goal: always come from the quickest unvisited target.
fn nearest_backward(legs: &Legs<'_, '_>) -> NodePath {
    let n = legs.n();
    let mut visited = [false; MAX_TARGETS];
    let mut path = NodePath::new();
    let _ = path.push((n + 1) as u16);
    let mut at = (n + 1) as u16;
    for _ in 0..n {
        let mut best: Option<(f64, usize)> = None;
        for (t, _) in visited[..n].iter().enumerate().filter(|(_, v)| !**v) {
            let c = legs.cost(t as u16, at);
            match best {
                Some((b, _)) if c >= b => {}
                _ => best = Some((c, t)),
            }
        }
        let Some((_, t)) = best else { break };
        visited[t] = true;
        let _ = path.push(t as u16);
        at = t as u16;
    }
    let _ = path.push(n as u16);
    path.reverse();
    path
}

/// Cheapest insertion: repeatedly insert the target, at the place, that lengthens the path
/// least.
fn cheapest_insertion(legs: &Legs<'_, '_>) -> NodePath {
    let n = legs.n();
    let mut visited = [false; MAX_TARGETS];
    let mut path = NodePath::new();
    let _ = path.push(n as u16);
    let _ = path.push((n + 1) as u16);
    for _ in 0..n {
        let mut best: Option<(f64, usize, usize)> = None;
        for (t, _) in visited[..n].iter().enumerate().filter(|(_, v)| !**v) {
            for k in 0..path.len() - 1 {
                let (x, y) = (path[k], path[k + 1]);
                let delta = legs.cost(x, t as u16) + legs.cost(t as u16, y) - legs.cost(x, y);
                match best {
                    Some((b, _, _)) if delta >= b => {}
                    _ => best = Some((delta, t, k)),
                }
            }
        }
        let Some((_, t, k)) = best else { break };
        visited[t] = true;
        let _ = path.insert(k + 1, t as u16);
    }
    path
}

/// 2-opt and Or-opt, first improvement, until neither improves or the cap is hit.
fn local_search(legs: &Legs<'_, '_>, path: &mut [u16]) {
    for _ in 0..MAX_IMPROVEMENTS {
        if two_opt(legs, path) || or_opt(legs, path) || swap(legs, path) {
            continue;
        }
        break;
    }
}

/// Reverses the first segment `path[i..=j]` whose reversal shortens the path; true if one
/// did. The start (`path[0]`) and the goal (last) stay put.
fn two_opt(legs: &Legs<'_, '_>, path: &mut [u16]) -> bool {
    let m = path.len();
    if m < 4 {
        return false;
    }
    for i in 1..m - 2 {
        let (p, first) = (path[i - 1], path[i]);
        let out = legs.cost(p, first);
        let (mut fwd, mut rev) = (0.0, 0.0);
        for j in i + 1..m - 1 {
            fwd += legs.cost(path[j - 1], path[j]);
            rev += legs.cost(path[j], path[j - 1]);
            let q = path[j + 1];
            let old = out + fwd + legs.cost(path[j], q);
            let new = legs.cost(p, path[j]) + rev + legs.cost(first, q);
            if improves(new, old) {
                path[i..=j].reverse();
                return true;
            }
        }
    }
    false
}

/// Moves the first chain of 1 to 3 targets, forwards or reversed, whose move elsewhere
/// shortens the path; true if one did.
fn or_opt(legs: &Legs<'_, '_>, path: &mut [u16]) -> bool {
    let m = path.len();
    let n = m - 2;
    for len in 1..=3usize {
        if len >= n {
            break;
        }
        for i in 1..=n + 1 - len {
            let (p, q) = (path[i - 1], path[i + len]);
            let (first, last) = (path[i], path[i + len - 1]);
            let (mut fwd_in, mut rev_in) = (0.0, 0.0);
            for k in i..i + len - 1 {
                fwd_in += legs.cost(path[k], path[k + 1]);
                rev_in += legs.cost(path[k + 1], path[k]);
            }
            let removed = legs.cost(p, first) + legs.cost(last, q);
            let joined = legs.cost(p, q);
            for k in (0..=n).filter(|&k| k + 2 <= i || k >= i + len) {
                let (x, y) = (path[k], path[k + 1]);
                let old = removed + legs.cost(x, y) + fwd_in;
                let forward = joined + legs.cost(x, first) + legs.cost(last, y) + fwd_in;
                let reversed = joined + legs.cost(x, last) + legs.cost(first, y) + rev_in;
                let reverse = if improves(forward, old) {
                    false
                } else if len > 1 && improves(reversed, old) {
                    true
                } else {
                    continue;
                };
                move_chain(path, i, len, k, reverse);
                return true;
            }
        }
    }
    false
}

/// The next number of a xorshift generator (the kicks' fixed pseudo-random sequence).
fn next_random(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

/// The double-bridge kick: cuts the targets `A B C D` at three pseudo-random places and
/// reconnects them as `A C B D` (needs at least 3 targets).
fn double_bridge(path: &mut [u16], rng: &mut u64) {
    let n = path.len() - 2;
    // Three distinct cut positions in 1..=n (a cut at p falls before path[p]); D may be empty.
    let mut cuts = [0usize; 3];
    let mut k = 0;
    while k < 3 {
        let c = 1 + (next_random(rng) % (n as u64 + 1)) as usize;
        if !cuts[..k].contains(&c) {
            cuts[k] = c;
            k += 1;
        }
    }
    cuts.sort_unstable();
    let [a, b, c] = cuts;
    path[a..c].rotate_left(b - a);
}

/// Exchanges the first two targets whose exchange shortens the path; true if one did.
fn swap(legs: &Legs<'_, '_>, path: &mut [u16]) -> bool {
    let n = path.len() - 2;
    for i in 1..n {
        let (p, a, x) = (path[i - 1], path[i], path[i + 1]);
        for j in i + 1..=n {
            let (y, b, q) = (path[j - 1], path[j], path[j + 1]);
            let (old, new) = if j == i + 1 {
                (
                    legs.cost(p, a) + legs.cost(a, b) + legs.cost(b, q),
                    legs.cost(p, b) + legs.cost(b, a) + legs.cost(a, q),
                )
            } else {
                (
                    legs.cost(p, a) + legs.cost(a, x) + legs.cost(y, b) + legs.cost(b, q),
                    legs.cost(p, b) + legs.cost(b, x) + legs.cost(y, a) + legs.cost(a, q),
                )
            };
            if improves(new, old) {
                path.swap(i, j);
                return true;
            }
        }
    }
    false
}

/// Moves `path[i..i + len]` to between `path[k]` and `path[k + 1]` (`k <= i - 2` or
/// `k >= i + len`), reversing it if asked.
fn move_chain(path: &mut [u16], i: usize, len: usize, k: usize, reverse: bool) {
    let at = if k >= i + len {
        path[i..=k].rotate_left(len);
        k + 1 - len
    } else {
        path[k + 1..i + len].rotate_right(len);
        k + 1
    };
    if reverse {
        path[at..at + len].reverse();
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

    #[test]
    fn move_chain_keeps_a_permutation() {
        let base = [9u16, 0, 1, 2, 3, 4, 5, 10];
        for len in 1..=3 {
            for i in 1..=7 - len {
                for k in (0..=6).filter(|&k| k + 2 <= i || k >= i + len) {
                    for reverse in [false, true] {
                        let mut p = base;
                        move_chain(&mut p, i, len, k, reverse);
                        let mut sorted = p;
                        sorted.sort_unstable();
                        let mut want = base;
                        want.sort_unstable();
                        assert_eq!(sorted, want);
                        assert_eq!((p[0], p[7]), (9, 10));
                        // The chain sits right after the old path[k], in the asked direction.
                        let chain = &base[i..i + len];
                        let x = base[k];
                        let pos = p.iter().position(|&e| e == x).unwrap();
                        let moved = &p[pos + 1..pos + 1 + len];
                        if reverse {
                            assert!(moved.iter().eq(chain.iter().rev()), "{i} {len} {k}");
                        } else {
                            assert_eq!(moved, chain, "{i} {len} {k}");
                        }
                    }
                }
            }
        }
    }

    /// Every move of the neighbourhoods, applied explicitly.
    fn neighbours(path: &[u16]) -> impl Iterator<Item = NodePath> + '_ {
        let n = path.len() - 2;
        let with = |f: &dyn Fn(&mut [u16])| {
            let mut p = NodePath::from_slice(path).unwrap();
            f(&mut p);
            p
        };
        let mut out: std::vec::Vec<NodePath> = std::vec::Vec::new();
        for i in 1..=n {
            for j in i + 1..=n {
                out.push(with(&|p| p[i..=j].reverse()));
                out.push(with(&|p| p.swap(i, j)));
            }
        }
        for len in 1..=3usize.min(n.saturating_sub(1)) {
            for i in 1..=n + 1 - len {
                for k in (0..=n).filter(|&k| k + 2 <= i || k >= i + len) {
                    for reverse in [false, true] {
                        out.push(with(&|p| move_chain(p, i, len, k, reverse)));
                    }
                }
            }
        }
        out.into_iter()
    }

    #[test]
    fn local_search_ends_in_a_local_optimum() {
        let mut seed = 0x1234_5678_9abc_def1u64;
        let obstacles =
            [Cuboid::new(Point::new(40.0, 40.0, 0.0), Point::new(60.0, 60.0, 50.0)).unwrap()];
        let env = Cuboid::new(Point::zeros(), Point::new(100.0, 100.0, 100.0)).unwrap();
        for round in 0..40 {
            let n = 2 + round % 9;
            let mut coord = |hi: f64| (next_random(&mut seed) % 1000) as f64 / 1000.0 * hi;
            let mut targets: Vec<Cuboid, 16> = Vec::new();
            while targets.len() < n {
                let c = Point::new(coord(100.0), coord(100.0), coord(80.0));
                if obstacles[0].inflated(1.0).distance(&c) > 0.0 {
                    let _ =
                        targets.push(Cuboid::new(c.add_scalar(-1.0), c.add_scalar(1.0)).unwrap());
                }
            }
            let goal =
                Cuboid::new(Point::new(0.0, 90.0, 0.0), Point::new(10.0, 100.0, 10.0)).unwrap();
            let problem = SequenceProblem::new(
                TravelModel::new(&Dynamics::paper_evaluation()),
                Airspace::new(&obstacles, env),
                Point::new(90.0, 5.0, 5.0),
                &targets,
                goal,
            )
            .unwrap();
            let legs = Legs {
                problem: &problem,
                cache: None,
            };
            let mut path = nearest_forward(&legs);
            local_search(&legs, &mut path);
            let cost = legs.path_cost(&path);
            for p in neighbours(&path) {
                let c = legs.path_cost(&p);
                assert!(
                    !improves(c, cost),
                    "round {round}: {p:?} {c} < {path:?} {cost}"
                );
            }
        }
    }

    #[test]
    fn footprint_interval_of_a_crossing_segment() {
        let c = Cuboid::new(Point::new(10.0, 0.0, 0.0), Point::new(20.0, 10.0, 10.0)).unwrap();
        let a = Point::new(0.0, 5.0, 5.0);
        let b = Point::new(30.0, 5.0, 5.0);
        let (t0, t1) = footprint_interval(&c, 0.0, &a, &b);
        assert!((t0 - 1.0 / 3.0).abs() < 1e-12 && (t1 - 2.0 / 3.0).abs() < 1e-12);
        assert!((c.segment_entry(&a, &b) - 1.0 / 3.0).abs() < 1e-12);
    }
}
