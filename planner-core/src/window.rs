//! One rolling-horizon window as an MIQP (the paper's Program P2 over `N` steps).
//!
//! Variables, for steps `t = 1..N`: position `p_t`, velocity `v_t`; inputs `u_0 .. u_{N-1}`;
//! per obstacle slot and step, six face binaries `a_{t,l}`; per target slot and step, one
//! visit binary `z_{t,k}`. Rows:
//!
//! - dynamics, eq `agent_dynamics`, with `x_0` the measured state (right-hand side data);
//! - input, velocity and position bounds (positions within the boxes of the presolve, below);
//!   terminal `v_N = 0`, so the window ends in a state the vehicle can hold and the shifted
//!   plan stays feasible for the next window (recursive feasibility);
//! - obstacle avoidance, eqs O_1 and O_2 written with `a = 1 - epsilon`:
//!   `alpha_l' p >= b_l - M (1 - a_{t,l})` at *both* `p_{t-1}` and `p_t`, and
//!   `sum_l a_{t,l} = 1`. Both ends of every segment lie beyond the same face, so the segment
//!   does too (the half-space is convex) and no segment cuts a corner (Richards and Turnbull).
//!   Exactly one face rather than the paper's at least one: a plan with two faces on stays
//!   feasible with either alone, so the optimum is the same, the relaxation too (more faces
//!   on only tighten rows), but the search no longer explores the same plan once per extra
//!   face;
//! - target visits, eqs S_1..S_4 for the window's targets: `z_{t,k} = 1` puts `p_t` inside the
//!   target's interior region (its six faces, `alpha_l' p_t <= b_l + M (1 - z_{t,k})`; the
//!   paper's per-face binaries `z_{tlc}` collapse into `z_{t,k}` since S_2 needs all six),
//!   `sum_t z_{t,k} <= 1`, at least one when the target is required, targets in order;
//! - the goal region, eqs G_1..G_3, as a target visited at step `N` (so the window ends in the
//!   goal at rest), or held ([`TargetMode::Hold`]): then `z_{t,k}` means "inside from step `t`
//!   on" (`z_t <= z_{t+1}`), which is how the rolling horizon enters the goal and stays there
//!   rather than passing through it.
//!
//! Objective: `w1 PEP + w2 IFP` (eqs `PEP`, `IFP`, `SAR_objective`), PEP toward the caller's
//! aim point and IFP starting from the last applied input `u_{-1}`, plus the cost-to-go:
//! that of every optional target left unvisited or visited late, and the time to go from the
//! window's last free state to the region beyond it, from where that state's velocity
//! carries the vehicle (`ToGo`: six rows and one variable `tau`, priced per second).
//!
//! The structure is made once for the largest case ([`WindowConfig`]); each period only data
//! change: right-hand sides, bounds, linear costs, binary fixings and big-M coefficients.
//!
//! # Presolve
//! [`Window::update`] is also the presolve. It confines every position `p_t` to a box `B_t`:
//! first the box reachable from `x_0` ([`crate::reach`]); then, since every required target
//! is visited at some step of its *visit window* and positions move at most `v_max dT` per
//! step, the boxes from which that visit is possible; target `k + 1` is visited at least as
//! many steps after target `k` as their regions are apart at full speed, which narrows the
//! windows. The boxes give the position bounds and the smallest valid `M` of every big-M
//! row; faces no point of a step lies beyond, and visits outside their windows, are fixed
//! off; a face every point lies beyond is fixed on, and an obstacle that is such a face at
//! every step is out of reach. On the anchor window (N = 10) this leaves 22 of 80 binaries.
//!
//! # Branch-and-bound
//! A window is a [`Structure`] for [`BranchAndBound::solve_with`]:
//! - the same presolve runs at every node with the node's fixings
//!   ([`Structure::presolve_node`]): a visit fixed to one step, or to a range of steps,
//!   shrinks every box to what that visit allows, which fixes faces and shrinks the big-M
//!   values around it. The relaxation is then nearly the integer optimum: on the anchor window
//!   at N = 20, fixing the first visit raises the bound from 19,480 to the optimum,
//!   23,471.70. Everything it derives holds for every feasible plan with those fixings, so no
//!   optimum changes;
//! - the visits are branched on first, a target's visit steps halved
//!   ([`Structure::branch_group`]), then the faces in time order
//!   ([`Window::branch_priorities`]), the child fixing a binary on first;
//! - every relaxation is rounded geometrically ([`Structure::round`]): per obstacle the face
//!   sequence both ends of every segment lie beyond (of least violation, consecutive faces
//!   never opposite), per target the first step inside it. Where that is feasible it solves
//!   the node; where not, its binaries are the polish heuristic's guess.
//!
//! The anchor window is proven optimal in 11, 7 and 9 nodes at N = 10, 15 and 20 (it took
//! 1,601, 29,051 and 64,025 with the plain search).
//!
//! [`BranchAndBound::solve_with`]: crate::bnb::BranchAndBound::solve_with

use nalgebra::Vector3;

use crate::bnb::Structure;
use crate::dynamics::{Dynamics, State};
use crate::formulation::faces::{self, FaceRow};
use crate::formulation::{add_input_fluctuation, add_path_error, DynamicsRows, StateVars};
use crate::geometry::{Cuboid, FaceDir, HalfSpace, Point};
use crate::miqp::{Miqp, MiqpBuilder, MiqpError, RowId, VarId, VarSpec};
use crate::reach::{confine_to_visit, reachable_boxes, step_bounds, sweep};
use crate::sequence::TravelModel;

/// The largest window a [`Window`] is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowConfig {
    /// Steps `N`.
    pub steps: usize,
    /// Obstacle slots (inflated cuboids in reach).
    pub obstacles: usize,
    /// Target slots (the next targets in visit order, the goal included).
    pub targets: usize,
}

/// The weights of eq `SAR_objective`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowWeights {
    /// `w1` on the path error penalty toward the aim point.
    pub path_error: f64,
    /// `w2` on the input fluctuation penalty.
    pub input_fluctuation: f64,
    /// Cost per second of the time to go from the window's last free state to
    /// [`WindowInputs::to_go`] (`ToGo`): the time part of the cost-to-go beyond the window.
    pub time_to_go: f64,
}

/// How a window treats a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetMode {
    /// Must be visited inside the window.
    Required,
    /// Visited if worth it: leaving it costs `skip_cost` (the cost-to-go of reaching it later),
    /// and each step the visit waits costs `step_cost` (visited at step `t`: `t step_cost`).
    Optional {
        /// The cost of not visiting it in this window.
        skip_cost: f64,
        /// The cost of one step of delay: the time part of the cost-to-go. Without it a
        /// window is indifferent to when it visits, and the shifted plan's visit slides one
        /// step later every period.
        step_cost: f64,
    },
    /// The goal: the window must end in it (at rest, by the terminal constraint).
    Terminal,
    /// The goal, entered if worth it and then held: `z_{t,k}` means "inside from step `t`
    /// to `N`" (`z_t <= z_{t+1}`, the region's rows at every step from the entry on), so a
    /// plan cannot count the goal by passing through it. Leaving it unreached costs
    /// `skip_cost`, and each step before the entry `step_cost` (entered at `t`:
    /// `t step_cost`). Only the last loaded target may be held.
    Hold {
        /// The cost of not reaching it in this window.
        skip_cost: f64,
        /// The cost of one step outside it.
        step_cost: f64,
    },
}

impl TargetMode {
    /// True when the window may leave the target unvisited.
    pub fn is_optional(&self) -> bool {
        matches!(self, TargetMode::Optional { .. } | TargetMode::Hold { .. })
    }

    /// True for [`TargetMode::Hold`]: a visit means inside from then to the window's end.
    pub fn is_held(&self) -> bool {
        matches!(self, TargetMode::Hold { .. })
    }
}

/// A target region the window should visit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The interior region (or the goal region).
    pub region: Cuboid,
    /// Required, optional or terminal.
    pub mode: TargetMode,
}

/// What one window is solved from.
#[derive(Debug, Clone, Copy)]
pub struct WindowInputs<'a> {
    /// The measured state `x_0`.
    pub state: State,
    /// The input applied last, `u_{-1}`.
    pub last_input_n: Vector3<f64>,
    /// The next targets, in visit order (at most [`WindowConfig::targets`]).
    pub targets: &'a [Target],
    /// Obstacles and objects, already inflated by the vehicle radius and margin.
    pub obstacles: &'a [Cuboid],
    /// The point the path error penalty pulls toward.
    pub aim: Point,
    /// The region whose time to go is priced at the window's end (the next target beyond the
    /// window, say), see `ToGo`.
    pub to_go: Cuboid,
}

/// Why a window cannot be set up, or is infeasible before any solve.
#[derive(Debug, Clone, PartialEq)]
pub enum WindowError {
    /// More targets or obstacles than slots, or more steps than the structure has.
    Capacity(&'static str),
    /// A required (or terminal) target lies out of reach of every step that could visit it.
    TargetOutOfReach(usize),
    /// Obstacle `.0` blocks every face at step `.1` for every reachable position.
    Blocked(usize, usize),
    /// The state is NaN or infinite.
    NotFinite,
    /// Target `.0` is held ([`TargetMode::Hold`]) but is not the last one.
    HeldNotLast(usize),
    /// A structural error of the underlying problem (a bug, never bad input).
    Miqp(MiqpError),
}

impl core::fmt::Display for WindowError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WindowError::Capacity(what) => write!(f, "more {what} than the window has slots"),
            WindowError::TargetOutOfReach(k) => write!(f, "target {k} is out of reach"),
            WindowError::Blocked(s, t) => write!(f, "obstacle {s} blocks step {t}"),
            WindowError::NotFinite => f.write_str("the state is not finite"),
            WindowError::HeldNotLast(k) => write!(f, "target {k} is held but not the last"),
            WindowError::Miqp(e) => write!(f, "window structure: {e}"),
        }
    }
}

impl std::error::Error for WindowError {}

impl From<MiqpError> for WindowError {
    fn from(e: MiqpError) -> Self {
        WindowError::Miqp(e)
    }
}

/// What the presolve of one window settled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PresolveStats {
    /// Binaries in the structure.
    pub binaries: usize,
    /// Binaries left free for branching.
    pub free_binaries: usize,
    /// Obstacle slots that constrain some step.
    pub obstacles_in_reach: usize,
}

/// A window's plan: states `x_0..x_N`, inputs `u_0..u_{N-1}`, and the step at which each
/// target slot is visited. Its storage is made once, for the window's steps and slots.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowPlan {
    /// `x_0 .. x_N`.
    pub states: Vec<State>,
    /// `u_0 .. u_{N-1}`, newtons.
    pub inputs_n: Vec<Vector3<f64>>,
    /// Per target slot, the step `t` in `1..=N` at which it is visited.
    pub visits: Vec<Option<usize>>,
}

impl WindowPlan {
    /// Storage for plans of `config`.
    pub fn with_capacity(config: WindowConfig) -> Self {
        Self {
            states: vec![State::at_rest(Vector3::zeros()); config.steps + 1],
            inputs_n: vec![Vector3::zeros(); config.steps],
            visits: vec![None; config.targets],
        }
    }

    /// The plan shifted by one step: `x_1..x_N` then the terminal state held with the hover
    /// input (the window ends at rest, so holding it stays feasible), visits one step earlier
    /// (a visit at step 1 is now behind). This is the incumbent the next window starts from.
    pub fn shift(&mut self, dynamics: &Dynamics) {
        self.states.rotate_left(1);
        self.inputs_n.rotate_left(1);
        let n = self.inputs_n.len();
        self.inputs_n[n - 1] = dynamics.hover_input_n();
        let last = self.states[n - 1];
        self.states[n] = dynamics.step(&last, &self.inputs_n[n - 1]);
        for v in &mut self.visits {
            *v = v.and_then(|t| t.checked_sub(1)).filter(|&t| t >= 1);
        }
    }
}

/// The rows of one obstacle slot at one step.
#[derive(Debug, Clone, Copy)]
struct ObstacleStep {
    faces: [VarId; 6],
    /// `alpha_l' p >= b_l - M (1 - a_l)` at the step's start (`p_{t-1}`) and end (`p_t`).
    at_start: [FaceRow; 6],
    at_end: [FaceRow; 6],
    /// `-sum_l a_l <= -1` (or `<= 0` for a slot switched off).
    at_least_one: RowId,
}

/// The rows of one target slot.
#[derive(Debug, Clone)]
struct TargetSlot {
    /// `z_{t,k}` for `t = 1..N`.
    visits: Vec<VarId>,
    /// Per step, `alpha_l' p_t <= b_l + M (1 - z)`.
    inside: Vec<[FaceRow; 6]>,
    /// `-sum_t z <= -r` (r = 1 when required).
    at_least: RowId,
    /// `sum_t z <= 1` (`<= N` when held: then every step from the entry is on).
    at_most_once: RowId,
    /// `z_t - z_{t+1} <= 0` when held (else `<= 1`, vacuous), `t = 1..N-1`.
    monotone: Vec<RowId>,
    /// With the previous slot: `visited_k <= visited_{k-1}` and the timing row (see
    /// [`Window::new`]); none for the first slot.
    after_previous: Option<(RowId, RowId)>,
}

/// The variables and rows of a window, fixed when it is built.
#[derive(Debug, Clone)]
struct Layout {
    config: WindowConfig,
    dynamics: Dynamics,
    envelope: Cuboid,
    /// [`Window::set_envelope_margin`].
    envelope_margin_m: f64,
    weights: WindowWeights,
    /// `p_t`, `v_t` for `t = 0..=N` (index 0 unused: `x_0` is data).
    p: Vec<[VarId; 3]>,
    v: Vec<[VarId; 3]>,
    /// `u_t` for `t = 0..N`.
    u: Vec<[VarId; 3]>,
    /// The rows of eq `agent_dynamics`, whose `x_0` terms are loaded each period.
    dynamics_rows: DynamicsRows,
    /// `[slot][t - 1]`.
    obstacles: Vec<Vec<ObstacleStep>>,
    targets: Vec<TargetSlot>,
    to_go: ToGo,
}

/// The time to go beyond the window, as rows on its last free state `(p_e, v_e)`,
/// `e = max(N - 1, 1)` (step `N` only brakes to the terminal rest, which the receding horizon
/// never flies): per axis `i` and direction, the sustained-speed time of
/// [`TravelModel`] from the point the velocity carries the vehicle to,
/// `tau >= (lo_i - p_i - lag+_i v_i) / v+_i` and `tau >= (p_i + lag-_i v_i - hi_i) / v-_i`,
/// `tau >= 0`, for the region `[lo, hi]`. The velocity is worth its lag: climbing at
/// 3.19 m/s saves the 5 s a climb from rest loses, and a sink toward a region below is
/// charged the climb it takes to stop (the climb's lag on the sink speed), so the window
/// keeps climbing through a band of cells and stops a sink in time.
#[derive(Debug, Clone, Copy)]
struct ToGo {
    tau: VarId,
    /// `[axis][0]`: toward +, `[axis][1]`: toward -.
    rows: [[RowId; 2]; 3],
    model: TravelModel,
    step: usize,
}

impl ToGo {
    /// The rows' right-hand sides for `region`: `-lo_i / v+_i` and `hi_i / v-_i`.
    fn rhs(&self, region: &Cuboid, axis: usize) -> [f64; 2] {
        let m = &self.model;
        [
            -region.min[axis] / m.speed_pos_mps[axis],
            region.max[axis] / m.speed_neg_mps[axis],
        ]
    }

    /// `tau` of the state `x` for `region`.
    fn of(&self, x: &State, region: &Cuboid) -> f64 {
        let m = &self.model;
        (0..3)
            .flat_map(|i| {
                let (p, v) = (x.position_m[i], x.velocity_mps[i]);
                [
                    (region.min[i] - p - m.lag_pos_s[i] * v) / m.speed_pos_mps[i],
                    (p + m.lag_neg_s[i] * v - region.max[i]) / m.speed_neg_mps[i],
                ]
            })
            .fold(0.0, f64::max)
    }
}

/// The current window's data, as the presolve needs it.
#[derive(Debug, Clone)]
struct Loaded {
    /// The measured position `p_0`.
    p0: Point,
    /// Per slot, the obstacle or the target loaded (`None`: switched off).
    obstacles: Vec<Option<Cuboid>>,
    targets: Vec<Option<Target>>,
    /// The boxes reachable from `x_0`, `B_0..B_N`.
    forward: Vec<Cuboid>,
}

/// What one presolve derives: the boxes holding `p_t` and each target slot's visit window.
#[derive(Debug, Clone)]
struct Derived {
    /// `B_0..B_N`.
    boxes: Vec<Cuboid>,
    /// Per target slot, the steps `first..=last` at which a visit is possible.
    windows: Vec<Option<(usize, usize)>>,
    /// Per target slot, whether it must be visited.
    must: Vec<bool>,
}

/// The MIQP of one window, built once and updated every period.
///
/// Solve it with `BranchAndBound::solve_with(incumbent, clock, limits, &mut window)` after
/// [`update`](Self::update) and `BranchAndBound::update_data(window.miqp())`: the window is
/// the search's [`Structure`] (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct Window {
    layout: Layout,
    loaded: Loaded,
    miqp: Miqp,
    /// The presolve of the window itself, and scratch space for a node's.
    root: Derived,
    node: Derived,
    /// The constant part of the objective for the current data.
    offset: f64,
    stats: PresolveStats,
}

impl Window {
    /// Keeps every planned position `margin_m` inside the flight envelope (ground, ceiling and
    /// world walls), room for the flight controller's tracking error and for the vehicle's
    /// path between two samples, which the bounds at the samples do not hold: a sink braked
    /// to rest dips below its last sample. Where the measured state is already inside that
    /// band (a start on the ground) the band is open down to it, so the window stays
    /// feasible and never plans deeper into the band. Takes effect at the next update.
    pub fn set_envelope_margin(&mut self, margin_m: f64) {
        self.layout.envelope_margin_m = margin_m.max(0.0);
    }

    /// Sets the price of each period of the time to go beyond the window (the weight
    /// [`WindowWeights::time_to_go`]); it takes effect at the next [`Window::update`].
    pub fn set_time_to_go_weight(&mut self, weight: f64) {
        self.layout.weights.time_to_go = weight;
    }

    /// The structure for `config`, with the vehicle model, the flight envelope and weights.
    pub fn new(
        config: WindowConfig,
        dynamics: &Dynamics,
        envelope: &Cuboid,
        weights: WindowWeights,
    ) -> Result<Self, WindowError> {
        let n = config.steps;
        if n == 0 || n > crate::limits::MAX_WINDOW_STEPS {
            return Err(WindowError::Capacity("steps"));
        }
        let mut b = MiqpBuilder::new();
        let d = dynamics;
        // Terminal v_N = 0: the window ends in a state the vehicle can hold.
        let vars = StateVars::add(&mut b, d, envelope, n, true);
        // Dynamics (eq agent_dynamics); the x_0 terms are data, loaded each period.
        let dynamics_rows = DynamicsRows::add(&mut b, d, &vars, &State::at_rest(envelope.center()));
        // Objective structure: w1 sum_t |p_t|^2 + w2 sum_t |u_t - u_{t-1}|^2; the linear parts
        // (aim, u_{-1}) are data.
        add_path_error(&mut b, &vars, weights.path_error);
        add_input_fluctuation(&mut b, &vars, weights.input_fluctuation, true);
        let StateVars { p, v, u } = vars;

        let mut obstacles = Vec::with_capacity(config.obstacles);
        for s in 0..config.obstacles {
            let mut steps = Vec::with_capacity(n);
            for t in 1..=n {
                let faces = faces::face_binaries(&mut b, &format!("a{s}_{t}"));
                // Outside across face l: -(alpha_l' p) + M a <= M - b. p_0 is data: its rows
                // hold the binary alone, with alpha_l' p_0 folded into the right-hand side.
                let at_start = core::array::from_fn(|l| match t {
                    1 => faces::outside_row_of_data(&mut b, faces[l]),
                    _ => faces::outside_row(&mut b, FaceDir::ALL[l], &p[t - 1], faces[l], 0.0, 0.0),
                });
                let at_end = core::array::from_fn(|l| {
                    faces::outside_row(&mut b, FaceDir::ALL[l], &p[t], faces[l], 0.0, 0.0)
                });
                let at_least_one = faces::add_one_face(&mut b, &faces);
                steps.push(ObstacleStep {
                    faces,
                    at_start,
                    at_end,
                    at_least_one,
                });
            }
            obstacles.push(steps);
        }

        let mut targets: Vec<TargetSlot> = Vec::with_capacity(config.targets);
        for k in 0..config.targets {
            let visits: Vec<VarId> = (1..=n)
                .map(|t| b.add_var(VarSpec::binary().named(format!("z{k}_{t}"))))
                .collect();
            let inside = (1..=n)
                .map(|t| {
                    core::array::from_fn(|l| {
                        faces::inside_row(&mut b, FaceDir::ALL[l], &p[t], visits[t - 1], 0.0, 0.0)
                    })
                })
                .collect();
            let ones: Vec<(VarId, f64)> = visits.iter().map(|&z| (z, 1.0)).collect();
            let minus: Vec<(VarId, f64)> = visits.iter().map(|&z| (z, -1.0)).collect();
            let at_most_once = b.add_le(&ones, 1.0);
            let at_least = b.add_le(&minus, 0.0);
            let monotone = visits
                .windows(2)
                .map(|w| b.add_le(&[(w[0], 1.0), (w[1], -1.0)], 1.0))
                .collect();
            // The coefficients on this slot's visits are data: those of a visit at one step
            // are written here, a held slot's in `update`.
            let after_previous = targets.last().map(|prev| {
                // In order: visited_k <= visited_{k-1} ...
                let mut order: Vec<(VarId, f64)> = ones.clone();
                order.extend(prev.visits.iter().map(|&z| (z, -1.0)));
                let order = b.add_le(&order, 0.0);
                // ... and sum_t t z_{t,k-1} <= sum_t t z_{t,k} + N (1 - visited_k).
                let mut timing: Vec<(VarId, f64)> = Vec::with_capacity(2 * n);
                for t in 1..=n {
                    timing.push((prev.visits[t - 1], t as f64));
                    timing.push((visits[t - 1], (n - t) as f64));
                }
                (order, b.add_le(&timing, n as f64))
            });
            targets.push(TargetSlot {
                visits,
                inside,
                at_least,
                at_most_once,
                monotone,
                after_previous,
            });
        }

        // The time to go (see `ToGo`), its right-hand sides data.
        let model = TravelModel::new(d);
        let step = n.saturating_sub(1).max(1);
        let tau = b.add_var(VarSpec::continuous(0.0, 1.0).named("tau"));
        let rows = [0, 1, 2].map(|i| {
            let (pe, ve) = (p[step][i], v[step][i]);
            let (sp, sn) = (model.speed_pos_mps[i], model.speed_neg_mps[i]);
            [
                b.add_le(
                    &[(tau, -1.0), (pe, -1.0 / sp), (ve, -model.lag_pos_s[i] / sp)],
                    0.0,
                ),
                b.add_le(
                    &[(tau, -1.0), (pe, 1.0 / sn), (ve, model.lag_neg_s[i] / sn)],
                    0.0,
                ),
            ]
        });
        let to_go = ToGo {
            tau,
            rows,
            model,
            step,
        };

        let miqp = b.build()?;
        let binaries = config.obstacles * 6 * n + config.targets * n;
        let derived = Derived {
            boxes: vec![*envelope; n + 1],
            windows: vec![None; config.targets],
            must: vec![false; config.targets],
        };
        Ok(Self {
            layout: Layout {
                config,
                dynamics: *dynamics,
                envelope: *envelope,
                envelope_margin_m: 0.0,
                weights,
                p,
                v,
                u,
                dynamics_rows,
                obstacles,
                targets,
                to_go,
            },
            loaded: Loaded {
                p0: Point::zeros(),
                obstacles: vec![None; config.obstacles],
                targets: vec![None; config.targets],
                forward: vec![*envelope; n + 1],
            },
            miqp,
            root: derived.clone(),
            node: derived,
            offset: 0.0,
            stats: PresolveStats {
                binaries,
                ..PresolveStats::default()
            },
        })
    }

    /// Loads one window's data and presolves it: the measured state, the targets, the
    /// obstacles in reach and the aim. Every binary the boxes holding the positions decide is
    /// fixed, every big-M row gets the smallest `M` valid over the boxes, and unused slots
    /// are switched off. The boxes are those reachable from `x_0`, shrunk to what the
    /// required targets' visits allow (see [`reachable`](Self::reachable)).
    pub fn update(&mut self, w: &WindowInputs<'_>) -> Result<PresolveStats, WindowError> {
        let lay = &self.layout;
        let n = lay.config.steps;
        if w.targets.len() > lay.config.targets {
            return Err(WindowError::Capacity("targets"));
        }
        if w.obstacles.len() > lay.config.obstacles {
            return Err(WindowError::Capacity("obstacles"));
        }
        let last = w.targets.len().saturating_sub(1);
        if let Some(k) = (0..last).find(|&k| w.targets[k].mode.is_held()) {
            return Err(WindowError::HeldNotLast(k));
        }
        if !w.state.is_finite()
            || !w
                .last_input_n
                .iter()
                .chain(w.aim.iter())
                .all(|c| c.is_finite())
        {
            return Err(WindowError::NotFinite);
        }
        let d = lay.dynamics;
        let miqp = &mut self.miqp;
        let loaded = &mut self.loaded;
        loaded.p0 = w.state.position_m;
        for (k, slot) in loaded.targets.iter_mut().enumerate() {
            *slot = w.targets.get(k).copied();
        }
        for (s, slot) in loaded.obstacles.iter_mut().enumerate() {
            *slot = w.obstacles.get(s).copied();
        }
        // The envelope less its margin, open down to where the vehicle already is.
        let p0 = &w.state.position_m;
        let inner = lay.envelope.shrunk(lay.envelope_margin_m);
        let clip = Cuboid {
            min: inner.min.inf(&p0.sup(&lay.envelope.min)),
            max: inner.max.sup(&p0.inf(&lay.envelope.max)),
        };
        reachable_boxes(&d, &w.state, &clip, &mut loaded.forward);

        // Dynamics from x_0.
        lay.dynamics_rows.set_start(miqp, &w.state)?;

        // Objective data: PEP toward the aim, IFP from u_{-1}, cost-to-go of skipped targets.
        let wts = lay.weights;
        self.offset = wts.path_error * n as f64 * w.aim.norm_squared()
            + wts.input_fluctuation * w.last_input_n.norm_squared();
        for t in 1..=n {
            for i in 0..3 {
                miqp.set_linear_cost(lay.p[t][i], -2.0 * wts.path_error * w.aim[i])?;
            }
        }
        for i in 0..3 {
            let c = -2.0 * wts.input_fluctuation * w.last_input_n[i];
            miqp.set_linear_cost(lay.u[0][i], c)?;
        }
        let to_go = &lay.to_go;
        miqp.set_linear_cost(to_go.tau, wts.time_to_go)?;
        for (i, rows) in to_go.rows.iter().enumerate() {
            for (&row, rhs) in rows.iter().zip(to_go.rhs(&w.to_go, i)) {
                miqp.set_rhs(row, rhs)?;
            }
        }
        // `tau` is at most its largest row over the envelope and velocity bounds: the rows
        // toward + peak at the low corner, those toward - at the high one.
        let low = State {
            position_m: lay.envelope.min,
            velocity_mps: d.velocity_mps.min,
        };
        let high = State {
            position_m: lay.envelope.max,
            velocity_mps: d.velocity_mps.max,
        };
        let tau_max = to_go.of(&low, &w.to_go).max(to_go.of(&high, &w.to_go));
        miqp.set_bounds(to_go.tau, 0.0, tau_max + 1.0)?;

        // Slots: everything free again, unused slots switched off.
        for (steps, obstacle) in lay.obstacles.iter().zip(&loaded.obstacles) {
            for (i, step) in steps.iter().enumerate() {
                for &a in &step.faces {
                    miqp.unfix_binary(a)?;
                }
                if obstacle.is_some() {
                    miqp.set_rhs(step.at_least_one, 1.0)?;
                    continue;
                }
                // Switched off: every row vacuous, every binary zero, no face required.
                for l in 0..6 {
                    for (row, b) in [
                        (step.at_start[l], loaded.forward[i]),
                        (step.at_end[l], loaded.forward[i + 1]),
                    ] {
                        let h = face_half_space(&lay.envelope, l);
                        // Non-negative too, for the step-1 row that holds no position.
                        row.set(miqp, 0.0, neg(&h).max_over(&b).max(0.0) + 1.0)?;
                    }
                    miqp.fix_binary(step.faces[l], false)?;
                }
                miqp.set_rhs(step.at_least_one, 0.0)?;
            }
        }
        for (slot, target) in lay.targets.iter().zip(&loaded.targets) {
            let mode = target.map(|t| t.mode);
            let held = mode.is_some_and(|m| m.is_held());
            let (required, skip_cost, step_cost) = match mode {
                None => (false, 0.0, 0.0),
                Some(
                    TargetMode::Optional {
                        skip_cost,
                        step_cost,
                    }
                    | TargetMode::Hold {
                        skip_cost,
                        step_cost,
                    },
                ) => (false, skip_cost, step_cost),
                Some(TargetMode::Required | TargetMode::Terminal) => (true, 0.0, 0.0),
            };
            // A visit at t costs t step_cost - skip_cost; so does an entry at t, as minus
            // step_cost for each step held, minus skip_cost for holding at N.
            self.offset += skip_cost
                + if held {
                    (n + 1) as f64 * step_cost
                } else {
                    0.0
                };
            for (t, &z) in slot.visits.iter().enumerate() {
                miqp.unfix_binary(z)?;
                // `visits[t]` is the visit (or, held, inside) at step t + 1.
                let cost = match (held, t + 1 == n) {
                    (true, at_end) => -step_cost - if at_end { skip_cost } else { 0.0 },
                    (false, _) => step_cost * (t + 1) as f64 - skip_cost,
                };
                miqp.set_linear_cost(z, cost)?;
                if target.is_none() {
                    for (l, row) in slot.inside[t].iter().enumerate() {
                        let h = face_half_space(&lay.envelope, l);
                        row.set(miqp, 0.0, h.max_over(&loaded.forward[t + 1]) + 1.0)?;
                    }
                    miqp.fix_binary(z, false)?;
                }
            }
            miqp.set_rhs(slot.at_least, if required { -1.0 } else { 0.0 })?;
            miqp.set_rhs(slot.at_most_once, if held { n as f64 } else { 1.0 })?;
            for &row in &slot.monotone {
                miqp.set_rhs(row, if held { 0.0 } else { 1.0 })?;
            }
            if let Some((order, timing)) = slot.after_previous {
                // Held: visited_k is z_N, and the entry is at N + 1 - sum_t z_t, so the
                // timing row is sum_t t z_{t,k-1} + sum_t z_t <= N + 1.
                for (t, &z) in slot.visits.iter().enumerate() {
                    let (in_order, in_timing) = match held {
                        true => (f64::from(u8::from(t + 1 == n)), 1.0),
                        false => (1.0, (n - t - 1) as f64),
                    };
                    miqp.set_coefficient(order, z, in_order)?;
                    miqp.set_coefficient(timing, z, in_timing)?;
                }
                // An empty slot leaves the row sum_t t z_{t,k-1} <= rhs: vacuous even after a
                // held slot, whose sum is at most N (N + 1) / 2.
                let rhs = match (held, target.is_some()) {
                    (true, _) => n + 1,
                    (false, true) => n,
                    (false, false) => n * (n + 1) / 2,
                };
                miqp.set_rhs(timing, rhs as f64)?;
            }
        }

        let in_reach = lay.presolve(loaded, &mut self.root, miqp)?;
        let binaries = lay.binaries().count();
        let free = lay
            .binaries()
            .filter(|&z| miqp.bounds(z).is_ok_and(|(lo, hi)| lo < hi))
            .count();
        self.stats = PresolveStats {
            binaries,
            free_binaries: free,
            obstacles_in_reach: in_reach,
        };
        Ok(self.stats)
    }

    /// Reads a solution vector of [`miqp`](Self::miqp) into `plan`, with `x_0` the
    /// window's measured state.
    pub fn read_plan(&self, x: &[f64], x0: &State, plan: &mut WindowPlan) {
        let n = self.layout.config.steps;
        let at = |ids: &[VarId; 3]| {
            Vector3::new(x[ids[0].index()], x[ids[1].index()], x[ids[2].index()])
        };
        plan.states[0] = *x0;
        for t in 1..=n {
            plan.states[t] = State {
                position_m: at(&self.layout.p[t]),
                velocity_mps: at(&self.layout.v[t]),
            };
        }
        for t in 0..n {
            plan.inputs_n[t] = at(&self.layout.u[t]);
        }
        for (visit, slot) in plan.visits.iter_mut().zip(&self.layout.targets) {
            *visit = slot
                .visits
                .iter()
                .position(|z| x[z.index()] > 0.5)
                .map(|i| i + 1);
        }
    }

    /// The solution vector of a plan's inputs, with the states they give from the window's
    /// measured state by eq `agent_dynamics` (so the dynamics rows hold exactly) and binaries
    /// chosen to match: for each obstacle and step a face both ends lie beyond (one the
    /// presolve left usable), for each target the first step the path is inside it. `plan`'s
    /// states are overwritten with the rolled-out ones. `None` when no such choice exists (the
    /// path collides or misses a required visit); a vector returned may still break a bound,
    /// which branch-and-bound checks.
    pub fn point_of_plan(
        &self,
        plan: &mut WindowPlan,
        inputs: &WindowInputs<'_>,
        out: &mut [f64],
    ) -> Option<()> {
        let n = self.layout.config.steps;
        out.iter_mut().for_each(|x| *x = 0.0);
        plan.states[0] = inputs.state;
        for t in 0..n {
            plan.states[t + 1] = self
                .layout
                .dynamics
                .step(&plan.states[t], &plan.inputs_n[t]);
            for i in 0..3 {
                out[self.layout.u[t][i].index()] = plan.inputs_n[t][i];
                out[self.layout.p[t + 1][i].index()] = plan.states[t + 1].position_m[i];
                out[self.layout.v[t + 1][i].index()] = plan.states[t + 1].velocity_mps[i];
            }
        }
        for (s, steps) in self.layout.obstacles.iter().enumerate() {
            let Some(obstacle) = inputs.obstacles.get(s) else {
                continue;
            };
            let hs = obstacle.half_spaces();
            for (t, step) in steps.iter().enumerate() {
                let (a, b) = (&plan.states[t].position_m, &plan.states[t + 1].position_m);
                let fixed_on = step
                    .faces
                    .iter()
                    .position(|f| self.miqp.bounds(*f).is_ok_and(|(lo, _)| lo > 0.5));
                let choice = fixed_on.or_else(|| {
                    (0..6).find(|&l| {
                        let free = self
                            .miqp
                            .bounds(step.faces[l])
                            .is_ok_and(|(_, hi)| hi > 0.5);
                        free && hs[l].excess(a) >= 0.0 && hs[l].excess(b) >= 0.0
                    })
                })?;
                out[step.faces[choice].index()] = 1.0;
            }
        }
        out[self.layout.to_go.tau.index()] = self
            .layout
            .to_go
            .of(&plan.states[self.layout.to_go.step], &inputs.to_go);
        // Each target at the first step, no earlier than the previous target's, where the plan
        // is inside it (held: from which it stays inside) and the presolve allows a visit.
        let mut earliest = 1;
        for (slot, target) in self.layout.targets.iter().zip(inputs.targets) {
            let free = |t: usize| {
                self.miqp
                    .bounds(slot.visits[t - 1])
                    .is_ok_and(|(_, hi)| hi > 0.5)
            };
            let inside = |t: usize| target.region.contains_closed(&plan.states[t].position_m);
            let held = target.mode.is_held();
            let visit = (earliest..=n).find(|&t| match held {
                true => (t..=n).all(|s| free(s) && inside(s)),
                false => free(t) && inside(t),
            });
            match visit {
                Some(t) => {
                    for z in &slot.visits[t - 1..if held { n } else { t }] {
                        out[z.index()] = 1.0;
                    }
                    earliest = t;
                }
                None if target.mode.is_optional() => earliest = n + 1,
                None => return None,
            }
        }
        Some(())
    }

    /// Branching priorities: the visits first, target by target in visit order and each in
    /// time order, then the faces in time order (a face of step `t` gets `N + 1 - t`). Fixing
    /// a visit lets the node presolve confine every position to what the visit allows (see
    /// [`Structure`]), which settles most faces; among the faces, the plan's first steps
    /// (where the boxes are small and the relaxation tight) come before its last. Meant for
    /// [`BranchAndBound::solve_with`] with the window; the plain search does better with
    /// earlier steps' visits and faces interleaved.
    ///
    /// [`BranchAndBound::solve_with`]: crate::bnb::BranchAndBound::solve_with
    pub fn branch_priorities(&self) -> impl Iterator<Item = (VarId, u32)> + '_ {
        let n = self.layout.config.steps as u32;
        let faces = self.layout.obstacles.iter().flat_map(move |steps| {
            steps
                .iter()
                .enumerate()
                .flat_map(move |(i, st)| st.faces.iter().map(move |&a| (a, n - i as u32)))
        });
        let slots = self.layout.targets.len() as u32;
        let visits = self
            .layout
            .targets
            .iter()
            .enumerate()
            .flat_map(move |(k, slot)| {
                let base = (slots - k as u32) * (n + 1);
                slot.visits
                    .iter()
                    .enumerate()
                    .map(move |(i, &z)| (z, base + (n - i as u32)))
            });
        faces.chain(visits)
    }

    /// The window's MIQP with the data of the last [`update`](Self::update).
    pub fn miqp(&self) -> &Miqp {
        &self.miqp
    }

    /// The structure's sizes.
    pub fn config(&self) -> WindowConfig {
        self.layout.config
    }

    /// The constant the MIQP's objective leaves out: the window's cost is the MIQP objective
    /// plus this.
    pub fn objective_offset(&self) -> f64 {
        self.offset
    }

    /// What the last presolve settled.
    pub fn presolve_stats(&self) -> PresolveStats {
        self.stats
    }

    /// The boxes `B_0..B_N` holding the positions in the current window: reachable from
    /// `x_0`, and shrunk to what the visits the window must make allow.
    pub fn reachable(&self) -> &[Cuboid] {
        &self.root.boxes
    }
}

impl Layout {
    /// Every face and visit binary.
    fn binaries(&self) -> impl Iterator<Item = VarId> + '_ {
        self.obstacles
            .iter()
            .flat_map(|steps| steps.iter().flat_map(|st| st.faces))
            .chain(self.targets.iter().flat_map(|t| t.visits.iter().copied()))
    }

    /// The presolve, taking the binaries `miqp` has fixed as given (none at the root of a
    /// window, the branching decisions at a node):
    ///
    /// 1. the boxes start as those reachable from `x_0`; a face fixed on confines both ends of
    ///    its step beyond it;
    /// 2. a visit of target `k` is possible at step `t` when its binary is not fixed off and
    ///    `B_t` meets the region (the goal only at step `N`; a visit fixed on is the only
    ///    one); target `k + 1` comes at least `delta_k` steps after target `k`
    ///    ([`steps_between`](Self::steps_between)), and a required `k + 1` leaves room for
    ///    `k` before it;
    /// 3. the boxes shrink to the positions from which every target that must be visited
    ///    (required, fixed on, or before one of those: targets are visited in order) can be
    ///    in its window, and to each other's reach at `v_max dT` per step; steps 2 and 3 run
    ///    twice, since tighter boxes narrow the windows;
    /// 4. the positions get the boxes as bounds, every big-M row the smallest `M` valid over
    ///    them; faces no point of a step's boxes lies beyond are fixed off, a face every point
    ///    lies beyond is fixed on (unless the step has one on already), visits outside their
    ///    window are fixed off.
    ///
    /// Everything derived holds for every feasible point with the given fixings, so the
    /// optimum over them is unchanged. Returns the obstacle slots that constrain some step;
    /// an error when the fixings (or the data) leave no feasible point.
    fn presolve(
        &self,
        loaded: &Loaded,
        derived: &mut Derived,
        miqp: &mut Miqp,
    ) -> Result<usize, WindowError> {
        let n = self.config.steps;
        let boxes = &mut derived.boxes;
        boxes.copy_from_slice(&loaded.forward);
        let bounds = |miqp: &Miqp, v: VarId| miqp.bounds(v).unwrap_or((0.0, 1.0));

        // 1. Faces fixed on.
        for (s, (steps, obstacle)) in self.obstacles.iter().zip(&loaded.obstacles).enumerate() {
            let Some(obstacle) = obstacle else {
                continue;
            };
            let hs = obstacle.half_spaces();
            for (i, step) in steps.iter().enumerate() {
                let on = step.faces.iter().position(|&a| bounds(miqp, a).0 > 0.5);
                let Some(l) = on else {
                    continue;
                };
                let start_ok = if i == 0 {
                    hs[l].excess(&loaded.p0) >= 0.0
                } else {
                    beyond(&mut boxes[i], &hs[l])
                };
                if !start_ok || !beyond(&mut boxes[i + 1], &hs[l]) {
                    return Err(WindowError::Blocked(s, i + 1));
                }
            }
        }

        // 2 and 3. Visit windows and boxes.
        let step = step_bounds(&self.dynamics);
        let targets = &loaded.targets;
        let slots = targets.iter().take_while(|t| t.is_some()).count();
        let target = |k: usize| targets[k].as_ref().expect("a loaded slot");
        let must = &mut derived.must[..slots];
        for k in (0..slots).rev() {
            let fixed_on = self.targets[k]
                .visits
                .iter()
                .any(|&z| bounds(miqp, z).0 > 0.5);
            let later = must.get(k + 1).copied().unwrap_or(false);
            must[k] = later || fixed_on || !target(k).mode.is_optional();
        }
        let windows = &mut derived.windows;
        windows.iter_mut().for_each(|w| *w = None);
        for round in 0..2 {
            for (k, window) in windows.iter_mut().enumerate().take(slots) {
                let region = &target(k).region;
                let terminal = target(k).mode == TargetMode::Terminal;
                let held = target(k).mode.is_held();
                let visits = &self.targets[k].visits;
                let meets = |t: usize| {
                    let b = &boxes[t];
                    let meets =
                        (0..3).all(|i| b.min[i] <= region.max[i] && region.min[i] <= b.max[i]);
                    meets && bounds(miqp, visits[t - 1]).1 > 0.5
                };
                // The steps of a visit; held, of an entry, inside at every step from it on.
                let allowed = |t: &usize| match held {
                    true => (*t..=n).all(meets),
                    false => meets(*t) && (!terminal || *t == n),
                };
                let on = (1..=n).find(|&t| bounds(miqp, visits[t - 1]).0 > 0.5);
                let found = match (on, held) {
                    (Some(t), false) => allowed(&t).then_some((t, t)),
                    // Inside at t: entered by then.
                    (Some(t), true) => (1..=t).find(allowed).map(|e| (e, t)),
                    (None, _) => (1..=n).find(allowed).zip((1..=n).rev().find(allowed)),
                };
                *window = match (round, *window, found) {
                    (0, _, found) => found,
                    (_, Some((e, l)), Some((e2, l2))) => {
                        let (e, l) = (e.max(e2), l.min(l2));
                        (e <= l).then_some((e, l))
                    }
                    _ => None,
                };
            }
            for k in 1..slots {
                let delta = self.steps_between(&target(k - 1).region, &target(k).region);
                windows[k] = match (windows[k - 1], windows[k]) {
                    (Some((e0, _)), Some((e1, l1))) => {
                        let e = e1.max(e0 + delta);
                        (e <= l1).then_some((e, l1))
                    }
                    // Visited only after the previous one, which cannot be.
                    _ => None,
                };
            }
            for k in (0..slots.saturating_sub(1)).rev() {
                if !must[k + 1] {
                    continue;
                }
                let delta = self.steps_between(&target(k).region, &target(k + 1).region);
                windows[k] = match (windows[k], windows[k + 1]) {
                    (Some((e0, l0)), Some((_, l1))) => {
                        let l = l0.min(l1.saturating_sub(delta));
                        (e0 <= l).then_some((e0, l))
                    }
                    _ => None,
                };
            }
            for k in 0..slots {
                if !must[k] {
                    continue;
                }
                let Some((first, last)) = windows[k] else {
                    return Err(WindowError::TargetOutOfReach(k));
                };
                if !confine_to_visit(boxes, &target(k).region, first, last, &step) {
                    return Err(WindowError::TargetOutOfReach(k));
                }
                // Held: entered by `last`, so inside at every step from it on.
                if target(k).mode.is_held() {
                    for t in last..=n {
                        if !confine_to_visit(boxes, &target(k).region, t, t, &step) {
                            return Err(WindowError::TargetOutOfReach(k));
                        }
                    }
                }
            }
            if !sweep(boxes, &step) {
                return Err(WindowError::TargetOutOfReach(0));
            }
        }

        // 4. Bounds, big-M values and fixings.
        for (p, b) in self.p.iter().zip(boxes.iter()).skip(1) {
            for (i, &var) in p.iter().enumerate() {
                miqp.set_bounds(var, b.min[i], b.max[i])?;
            }
        }
        let mut in_reach = 0;
        for (s, (steps, obstacle)) in self.obstacles.iter().zip(&loaded.obstacles).enumerate() {
            let Some(obstacle) = obstacle else {
                continue;
            };
            let hs = obstacle.half_spaces();
            let mut constrains = false;
            for (i, step) in steps.iter().enumerate() {
                let t = i + 1;
                let mut usable = [false; 6];
                let mut free_face = None;
                for (l, h) in hs.iter().enumerate() {
                    // Outside across face l: alpha' p >= b, i.e. -alpha' p + M a <= M - b.
                    let (start_ok, start_always) = if t == 1 {
                        let ok = h.excess(&loaded.p0) >= 0.0;
                        (ok, ok)
                    } else {
                        let b = &boxes[t - 1];
                        (h.max_over(b) >= h.offset, h.min_over(b) >= h.offset)
                    };
                    let end = &boxes[t];
                    let (end_ok, end_always) =
                        (h.max_over(end) >= h.offset, h.min_over(end) >= h.offset);
                    usable[l] = start_ok && end_ok;
                    if start_always && end_always && free_face.is_none() {
                        free_face = Some(l);
                    }
                    if t == 1 {
                        // p_0 is data: the row is 0 a <= 0 (the face is usable or fixed off).
                        step.at_start[l].set(miqp, 0.0, 0.0)?;
                    } else {
                        let m = faces::outside_m(h, &boxes[t - 1]);
                        step.at_start[l].set(miqp, m, m - h.offset)?;
                    }
                    let m = faces::outside_m(h, end);
                    step.at_end[l].set(miqp, m, m - h.offset)?;
                }
                let on = step.faces.iter().position(|&a| bounds(miqp, a).0 > 0.5);
                match (on, free_face) {
                    (Some(l), _) if !usable[l] => return Err(WindowError::Blocked(s, t)),
                    (Some(_), _) => {}
                    (None, Some(f)) => {
                        for (l, &a) in step.faces.iter().enumerate() {
                            miqp.fix_binary(a, l == f)?;
                        }
                    }
                    (None, None) => {
                        let mut any = false;
                        for (&a, &ok) in step.faces.iter().zip(&usable) {
                            if !ok {
                                miqp.fix_binary(a, false)?;
                            }
                            any |= ok && bounds(miqp, a).1 > 0.5;
                        }
                        if !any {
                            return Err(WindowError::Blocked(s, t));
                        }
                        constrains = true;
                    }
                }
            }
            in_reach += usize::from(constrains);
        }
        for (k, slot) in self.targets.iter().enumerate().take(slots) {
            let region = &target(k).region;
            let hs = region.half_spaces();
            for (i, &z) in slot.visits.iter().enumerate() {
                let t = i + 1;
                for (row, h) in slot.inside[i].iter().zip(&hs) {
                    // Inside across face l: alpha' p + M z <= b + M.
                    let m = (h.max_over(&boxes[t]) - h.offset).max(0.0);
                    row.set(miqp, m, h.offset + m)?;
                }
                // Held: z_t = 1 once entered, at any step from the earliest entry on.
                let held = target(k).mode.is_held();
                let inside =
                    windows[k].is_some_and(|(first, last)| t >= first && (held || t <= last));
                if !inside {
                    if bounds(miqp, z).0 > 0.5 {
                        return Err(WindowError::TargetOutOfReach(k));
                    }
                    miqp.fix_binary(z, false)?;
                }
            }
            if must[k] && windows[k].is_none() {
                return Err(WindowError::TargetOutOfReach(k));
            }
        }
        Ok(in_reach)
    }

    /// The fewest steps between a visit of region `a` and one of region `b`: positions move
    /// by at most `v_max dT` per step on each axis.
    fn steps_between(&self, a: &Cuboid, b: &Cuboid) -> usize {
        let v = &self.dynamics.velocity_mps;
        let steps = (0..3)
            .map(|i| {
                let gap = (b.min[i] - a.max[i]).max(a.min[i] - b.max[i]).max(0.0);
                let speed = v.max[i].abs().max(v.min[i].abs()) * self.dynamics.dt_s;
                gap / speed
            })
            .fold(0.0, f64::max);
        // A gap of exactly k steps at full speed is reachable in k steps.
        (steps - 1e-9).ceil().max(0.0) as usize
    }
}

/// Shrinks `b` to the points beyond face `h` (`alpha' p >= b` for an axis normal); false if
/// none is.
fn beyond(b: &mut Cuboid, h: &HalfSpace) -> bool {
    for i in 0..3 {
        if h.normal[i] > 0.5 {
            b.min[i] = b.min[i].max(h.offset);
        } else if h.normal[i] < -0.5 {
            b.max[i] = b.max[i].min(-h.offset);
        }
    }
    (0..3).all(|i| b.min[i] <= b.max[i] + 1e-9)
}

impl Structure for Window {
    const PRESOLVES_NODES: bool = true;
    const UP_FIRST: bool = true;

    /// The window's presolve ([`Window::update`]) again, with the node's fixings taken as
    /// given.
    fn presolve_node(&mut self, node: &mut Miqp) -> bool {
        self.layout
            .presolve(&self.loaded, &mut self.node, node)
            .is_ok()
    }

    /// Keeps the relaxation's states and inputs and chooses binaries to match, within the
    /// node's fixings: per obstacle and step, the face both ends of the segment lie furthest
    /// beyond; per target, in order, the first step at or after the previous target's where
    /// the position is inside it. An optional target the path misses is skipped, and so are
    /// the targets after it; a target that must be visited and is missed gets the step where
    /// the path comes nearest, and so does a segment beyond no face: that candidate is not
    /// feasible, but its binaries are a good guess for the polish.
    /// The visits of the first target the relaxation has not settled (in visit order, as in
    /// [`Window::branch_priorities`]), split in halves over time, the earlier half first:
    /// a child allowing only a range of visit steps lets the node presolve confine the
    /// positions to it, so binary search over the visit step replaces trying one step after
    /// the other (the anchor window at N = 20: 9 nodes instead of 21).
    fn branch_group(&mut self, node: &Miqp, x: &[f64], group: &mut Vec<VarId>) -> Option<usize> {
        self.visit_group(node, x, group)
    }

    fn round(&mut self, node: &Miqp, x: &[f64], out: &mut [f64]) -> bool {
        let n = self.layout.config.steps;
        out.copy_from_slice(x);
        let position = |t: usize| {
            if t == 0 {
                self.loaded.p0
            } else {
                let ids = &self.layout.p[t];
                Point::new(x[ids[0].index()], x[ids[1].index()], x[ids[2].index()])
            }
        };
        let bounds = |v: VarId| node.bounds(v).unwrap_or((0.0, 0.0));
        for (steps, obstacle) in self.layout.obstacles.iter().zip(&self.loaded.obstacles) {
            let Some(obstacle) = obstacle else {
                continue;
            };
            // The face sequence of least violation (metres the segment ends lie on the wrong
            // side) in which consecutive faces are never opposite: p_t ends one segment and
            // starts the next, and cannot be beyond two opposite faces.
            let hs = obstacle.half_spaces();
            let mut cost = [0.0_f64; 6];
            let mut from = [[0u8; 6]; crate::limits::MAX_WINDOW_STEPS];
            for (i, step) in steps.iter().enumerate() {
                let (a, b) = (position(i), position(i + 1));
                let on = step.faces.iter().position(|&f| bounds(f).0 > 0.5);
                let mut next = [f64::INFINITY; 6];
                for (l, &face) in step.faces.iter().enumerate() {
                    if on.is_some_and(|o| o != l) || bounds(face).1 < 0.5 {
                        continue;
                    }
                    let wrong = (-hs[l].excess(&a)).max(0.0) + (-hs[l].excess(&b)).max(0.0);
                    let (best, via) = if i == 0 {
                        (0.0, 0)
                    } else {
                        (0..6)
                            .filter(|&m| m != opposite(l))
                            .map(|m| (cost[m], m))
                            .min_by(|p, q| p.0.total_cmp(&q.0))
                            .expect("five faces")
                    };
                    next[l] = best + wrong;
                    from[i][l] = via as u8;
                }
                cost = next;
            }
            let last = (0..6).min_by(|&l, &m| cost[l].total_cmp(&cost[m]));
            let Some(mut l) = last.filter(|&l| cost[l].is_finite()) else {
                return false;
            };
            for i in (0..steps.len()).rev() {
                for (m, &face) in steps[i].faces.iter().enumerate() {
                    out[face.index()] = f64::from(u8::from(m == l));
                }
                l = usize::from(from[i][l]);
            }
        }
        // Targets up to the last one required (or fixed on) must be visited: in order.
        let slots = &self.layout.targets;
        let last_must = (0..slots.len()).rev().find(|&k| {
            let required = self.loaded.targets[k].is_some_and(|t| !t.mode.is_optional());
            required || slots[k].visits.iter().any(|&z| bounds(z).0 > 0.5)
        });
        let mut earliest = Some(1);
        for (k, (slot, target)) in slots.iter().zip(&self.loaded.targets).enumerate() {
            for z in &slot.visits {
                out[z.index()] = 0.0;
            }
            let Some(target) = target else {
                continue;
            };
            let Some(first) = earliest else {
                continue;
            };
            let allowed = |t: &usize| bounds(slot.visits[*t - 1]).1 > 0.5;
            let region = target.region.inflated(ROUNDING_SLACK_M);
            let fixed_on = (1..=n).find(|&t| bounds(slot.visits[t - 1]).0 > 0.5);
            let held = target.mode.is_held();
            let in_at = |t: usize| allowed(&t) && region.contains_closed(&position(t));
            // Held: the first step from which the relaxation stays inside.
            let inside = (first..=n).find(|&t| match held {
                true => (t..=n).all(in_at),
                false => in_at(t),
            });
            let nearest = || {
                (first..=n).filter(allowed).min_by(|&s, &t| {
                    let (ds, dt) = (region.distance(&position(s)), region.distance(&position(t)));
                    ds.total_cmp(&dt)
                })
            };
            let must = last_must.is_some_and(|last| k <= last);
            let visit = match (fixed_on, inside) {
                (Some(t), _) => Some(t),
                (None, Some(t)) => Some(t),
                (None, None) if must => nearest(),
                (None, None) => None,
            };
            match visit {
                Some(t) => {
                    for z in &slot.visits[t - 1..if held { n } else { t }] {
                        out[z.index()] = 1.0;
                    }
                    earliest = Some(t);
                }
                None if must => return false,
                None => earliest = None,
            }
        }
        true
    }
}

impl Window {
    /// See [`Structure::branch_group`]: the free visits of the first target whose visits the
    /// relaxation leaves fractional, and the split in halves; only up to the first optional
    /// target.
    fn visit_group(&self, node: &Miqp, x: &[f64], group: &mut Vec<VarId>) -> Option<usize> {
        for (slot, target) in self.layout.targets.iter().zip(&self.loaded.targets) {
            let Some(target) = target else {
                break;
            };
            // An optional target may go unvisited in both halves: plain branching is better.
            if target.mode.is_optional() {
                break;
            }
            group.clear();
            let (mut settled, mut fractional) = (false, false);
            for &z in &slot.visits {
                let (lo, hi) = node.bounds(z).unwrap_or((0.0, 0.0));
                if lo == hi {
                    settled |= lo > 0.5;
                    continue;
                }
                let v = x[z.index()];
                fractional |= (v - v.round()).abs() > 1e-6;
                group.push(z);
            }
            if settled || !fractional {
                continue;
            }
            if group.len() < 2 {
                group.clear();
                return None;
            }
            // Halves: the earlier ones first.
            return Some(group.len() / 2);
        }
        group.clear();
        None
    }
}

/// How far a relaxation's position may lie on the wrong side of a target's boundary for
/// [`Window`]'s rounding to count it inside (well within branch-and-bound's feasibility
/// tolerance).
const ROUNDING_SLACK_M: f64 = 1e-7;

/// The face opposite face `l` (in the order of [`FaceDir::ALL`]: west, east, south, north,
/// bottom, top).
fn opposite(l: usize) -> usize {
    l ^ 1
}

fn neg(h: &HalfSpace) -> HalfSpace {
    HalfSpace {
        normal: -h.normal,
        offset: -h.offset,
    }
}

/// Half-space `l` of a cuboid (the normals are all that matter for switched-off rows).
fn face_half_space(c: &Cuboid, l: usize) -> HalfSpace {
    c.half_spaces()[l]
}
