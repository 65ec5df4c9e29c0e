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
//!
//! # Files
//! The rows a window shares with the reference (the variables, eq `agent_dynamics`, the face
//! big-M rows of O_1, O_2 and S_1, the quadratic objective) are written by
//! [`crate::formulation`]; what is the window's own is here:
//! - this one: the window's public types and the [`Window`] with its accessors;
//! - `build`: the variables and rows of the structure ([`Window::new`]);
//! - `update`: one period's data loaded ([`Window::update`]), `presolve`: the boxes, bounds,
//!   big-M values and fixings derived from them, at the root and at every node;
//! - `search`: the window as branch-and-bound's [`Structure`];
//! - `plan`: plans read from and written into solution vectors ([`WindowPlan`]);
//! - `error`: why a window cannot be built ([`WindowBuildError`]) or loaded
//!   ([`WindowUpdateError`]).

mod build;
mod error;
mod plan;
mod presolve;
mod search;
mod update;

pub use error::{WindowBuildError, WindowUpdateError};
pub use plan::WindowPlan;

use nalgebra::Vector3;

use crate::dynamics::{Bounds3, State};
use crate::geometry::{Cuboid, Point};
use crate::miqp::Miqp;

#[cfg(doc)]
use crate::bnb::Structure;

use build::Layout;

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
    /// The points the path error penalty (eq `PEP`) pulls toward, one per step `t = 1..N`;
    /// a shorter list holds its last point for the steps after it. At least one.
    pub aims: &'a [Point],
    /// The region whose time to go is priced at the window's end (the next target beyond the
    /// window, say), see `ToGo`.
    pub to_go: Cuboid,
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

    /// Keeps every planned position within `half_width_m` of `p_0` along `x` and `y` (the
    /// trust region of docs/design.md §15; infinite: none): it bounds the solids a window can
    /// meet in a city block. Takes effect at the next update.
    pub fn set_trust_region(&mut self, half_width_m: f64) {
        self.layout.trust_m = half_width_m.max(0.0);
    }

    /// The boxes `B_0..B_N` the positions can reach from `state` within the input bounds,
    /// the envelope less its margin and the trust region (the reach tube; `out` holds
    /// `N + 1`). The window's solids are those the tube meets ([`Window::update`] bounds the
    /// positions by these boxes).
    pub fn reach_tube(&self, state: &State, out: &mut [Cuboid]) {
        self.layout.reach_tube(state, out);
    }

    /// Bounds the inputs of the windows from the next [`Window::update`] on: the calm-air
    /// input left in a disturbance ([`crate::dynamics::Dynamics::under`], docs/design.md §10). Only the bounds
    /// of the model change (the rows do not hold them); the reach boxes follow them.
    pub fn set_input_bounds(&mut self, input_n: Bounds3) {
        self.layout.dynamics.input_n = input_n;
    }

    /// Sets the price of each period of the time to go beyond the window (the weight
    /// [`WindowWeights::time_to_go`]); it takes effect at the next [`Window::update`].
    pub fn set_time_to_go_weight(&mut self, weight: f64) {
        self.layout.weights.time_to_go = weight;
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
