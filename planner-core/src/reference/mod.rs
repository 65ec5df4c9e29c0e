//! The reference planner: the paper's Program P2 over the whole horizon, the yardstick of
//! the rolling horizon.
//!
//! [`P2::new`] builds Program `alg:P2` of the paper from a [`Mission`], as written there:
//!
//! - states `x_1..x_T` (position `p_t`, velocity `v_t`) and inputs `u_0..u_{T-1}`, linked by
//!   eq `agent_dynamics` from the mission's start state (one equality row per component and
//!   step, which is the condensed form of P2 with the states kept as variables); input,
//!   velocity and position bounds (the flight envelope);
//! - the 3D search task, eqs S_1..S_6, for every object and *every* zone of it: per zone `i`
//!   a selection binary `zhat_i` (named `zs<o>_<i>`), per interior cube `c` and step `t` the
//!   six face binaries `z_{tlci}` (`zf<o>_<i>_<c>_<t>_<face>`, S_1) and the in-cube binary
//!   `ztilde_{tci}` (`zc<o>_<i>_<c>_<t>`, S_2), each cube visited at least once if its zone
//!   is selected (S_3), all cubes of the selected zone (S_4), the selected zone's detection
//!   probability at least `Q` (S_5), at most one zone (S_6). A zone's probability is the one
//!   it guarantees ([`crate::zones::Zone::p_guaranteed`]); a cube without an interior region
//!   cannot be visited, so its zone gets `zhat_i = 0`;
//! - obstacle avoidance, eqs O_1, O_2, for every obstacle part and object of interest,
//!   inflated by the vehicle radius and safety margin ([`Mission::inflated_solids`]), at the steps
//!   `t = 1..T` (the paper's constraints hold at the sample instants only; segments between
//!   them are not constrained, unlike the rolling horizon's windows);
//! - the goal region, eqs G_1..G_3, visited at least once in the window `[tau, T]`;
//! - objective `w1 PEP + w2 IFP` (eqs `PEP`, `IFP`, `SAR_objective`), PEP toward the goal
//!   region's centre, IFP over `t = 1..T-1` (no input before `u_0`).
//!
//! Every big-M is the smallest valid over the world box, per row (docs/design.md §4): in S_1 and
//! G_1 `M = max over the world of alpha' p`, in O_1 `M = max over the world of b - alpha' p`.
//! [`P2::lp`] writes this problem in LP format (with [`ZoneScope::All`], the paper's program
//! exactly).
//!
//! # Semantics of G_3, and the yardstick
//! G_3 only asks the goal to be touched once in `[tau, T]`: with the default `tau = 1` a P2
//! solution may touch the goal early and fly on. The product's semantics is "reach the goal
//! after the last target and hold". For the yardstick, the *reference mission time* is the
//! smallest `T'` for which P2 with horizon `T'` and G_3 window `[T', T']` (the goal reached
//! at step `T'`) is feasible; [`min_mission_time`] finds it by a linear search upward over
//! `T' = 1, 2, ..`, each horizon settled by branch-and-bound within a node and wall-time
//! budget ([`MinTimeSettings`]: 20,000 nodes or 60 s by default). Horizons
//! below the true minimum are proven infeasible (by the presolve, or by a finished search)
//! or reported as not settled; the first feasible one is the answer, its solution then
//! improved toward the P2 optimum at that horizon within a second node budget.
//!
//! # Solving
//! [`ZoneScope::Eligible`] leaves out the zones that S_5 and S_6 force off (probability below
//! `Q`, or a cube without a region): their binaries then appear in no row that binds, so the
//! optimum is the same, with far fewer columns. The search ([`P2::solve`]) is
//! [`BranchAndBound::solve_with`] with P2 as its [`Structure`], on the ideas of the rolling
//! horizon's window ([`crate::window`]):
//!
//! - presolve at every node: every position `p_t` is confined to a box `B_t`, reachable from
//!   `x_0` ([`reachable_boxes`]), from which the goal can be reached in its window and, for
//!   every cube of a selected zone, a visit in the steps its binaries still allow
//!   ([`confine_to_visit`], [`sweep`]); the boxes give position bounds and the smallest
//!   valid `M` of every big-M row; binaries the boxes decide are fixed (a face no point of
//!   `B_t` lies inside or beyond, a visit `B_t` cannot make); binaries that appear only in
//!   rows that hold whichever way they are set are fixed to the value that keeps every plan
//!   (faces of an unvisited cube to 0, an obstacle face every point is beyond to "outside");
//!   a cube with one possible visit step is visited then;
//! - branching: the visit steps of one cube, halved ([`Structure::branch_group`]); the cube
//!   with the earliest possible visit first, the early half first. A cube may be visited
//!   more than once in P2, but any plan visiting it in both halves is also a plan of the
//!   child that keeps one visit (a visit binary appears only in S_2, which it tightens, and
//!   in S_3, S_4, which one visit satisfies), so no plan's trajectory is lost;
//! - rounding: the binaries that the relaxation's positions satisfy.
//!
//! # Measured (paper-face-front, test profile, 2 shared cores)
//! The mission's P2 (`T = 35`, three zones: 9 + 4 + 1 cubes, one inflated building) has
//! 4,203 variables, 3,888 binaries, 210 equality and 3,940 inequality rows. The yardstick's
//! P2 at `T' = 33` with the eligible zone only has 2,806 variables and 2,509 binaries, 1,208
//! left free by the root presolve. `T' <= 25` is proven infeasible by the presolve in
//! milliseconds; above that each horizon gets its 60 s: in one run `T' = 26..32` stayed
//! unsettled (33 to 155 nodes, 0.4 to 2 s per node: the relaxations are large) and `T' = 33`
//! was found feasible after 65 nodes; in another (less load) `T' = 26..28` stayed unsettled
//! (200 to 275 nodes) and `T' = 29` was found feasible after 113 nodes. The budget is wall
//! time, so the result depends on the machine; it is an upper bound on the true minimum,
//! not proven minimal, and the improvement search leaves the optimality gap open.
//!
//! # Files
//! The rows P2 shares with the rolling horizon's window (the variables, eq `agent_dynamics`,
//! the face big-M rows of S_1, S_2, G_1, G_2, O_1, O_2, the objective) are written by
//! [`crate::formulation`]; what is the reference's own is here:
//! - this one: the configuration, sizes and errors, and [`P2`] with its accessors;
//! - `build`: the variables and rows of P2 ([`P2::new`]);
//! - `presolve`: the boxes, bounds, big-M values and fixings ([`P2::presolve`]);
//! - `search`: branch-and-bound on P2 ([`P2::solve`]), P2 as its [`Structure`];
//! - `solution`: solutions read from and written into solution vectors ([`P2Solution`]);
//! - `min_time`: the yardstick, the reference mission time ([`min_mission_time`]).

// Steps, axes and faces index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

mod build;
mod min_time;
mod presolve;
mod search;
mod solution;

pub use min_time::{
    min_mission_time, min_mission_time_with, HorizonAttempt, MinTime, MinTimeSettings,
};
pub use solution::{HorizonStatus, P2Solution, ReferenceOutcome, Visit};

use crate::bnb::BnbError;
use crate::dynamics::{Dynamics, State};
use crate::formulation::faces::FaceRow;
use crate::geometry::{Cuboid, FaceDir, Point};
use crate::lp::Lp;
use crate::miqp::{Miqp, MiqpError, VarId};
use crate::mission::Mission;
use crate::zones::ZoneIndex;

#[cfg(doc)]
use crate::{
    bnb::{BranchAndBound, Structure},
    reach::{confine_to_visit, reachable_boxes, sweep},
};

/// Which zones P2 is built with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZoneScope {
    /// Every zone of every object: the paper's program.
    All,
    /// Only the zones S_5 and S_6 allow (probability at least `Q`, every cube visitable): the
    /// same optimum, fewer columns (see the [module docs](self)).
    Eligible,
}

/// The horizon and goal window of one P2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct P2Config {
    /// `T`, steps.
    pub horizon_steps: usize,
    /// `[tau, T']` of eq G_3, within `1..=horizon_steps`.
    pub goal_window: (usize, usize),
    /// Which zones are built.
    pub zones: ZoneScope,
}

impl P2Config {
    /// The mission's own P2: its horizon `T` and goal window `[tau, T]`, every zone.
    pub fn of_mission(mission: &Mission) -> Self {
        Self {
            horizon_steps: usize::from(mission.horizon_steps),
            goal_window: (
                usize::from(mission.goal.earliest_step),
                usize::from(mission.goal.latest_step),
            ),
            zones: ZoneScope::All,
        }
    }

    /// The yardstick's P2 at horizon `steps`: the goal reached at step `steps` (G_3 window
    /// `[steps, steps]`), eligible zones only.
    pub fn goal_at(steps: usize) -> Self {
        Self {
            horizon_steps: steps,
            goal_window: (steps, steps),
            zones: ZoneScope::Eligible,
        }
    }
}

/// Why a P2 could not be built, or solved.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// `T = 0`, or a goal window outside `1..=T`.
    #[error("horizon 0 or goal window outside 1..=T")]
    Horizon,
    /// A structural error of the problem (a bug, never bad input).
    #[error("P2 structure: {0}")]
    Miqp(#[from] MiqpError),
    /// The solver refused the problem.
    #[error("branch-and-bound: {0}")]
    Bnb(#[from] BnbError),
}

/// The sizes of a P2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct P2Size {
    /// Variables, binaries included.
    pub vars: usize,
    /// Binary variables.
    pub binaries: usize,
    /// Equality rows (dynamics).
    pub eq_rows: usize,
    /// Inequality rows (bound rows not counted).
    pub le_rows: usize,
    /// Binaries the last presolve left free.
    pub free_binaries: usize,
}

/// One interior cube of a zone in P2.
#[derive(Debug, Clone)]
struct CubeVars {
    face: FaceDir,
    region: Cuboid,
    /// `ztilde_{tci}`, index `t - 1`.
    visit: Vec<VarId>,
    /// `z_{tlci}`, index `t - 1`, faces in [`FaceDir::ALL`] order.
    faces: Vec<[VarId; 6]>,
    /// The S_1 rows, as the face binaries.
    rows: Vec<[FaceRow; 6]>,
}

/// One zone of one object in P2.
#[derive(Debug, Clone)]
struct ZoneVars {
    object: usize,
    zone: ZoneIndex,
    p_detect: f64,
    /// The zone cannot be selected (a cube without a region).
    blocked: bool,
    select: VarId,
    cubes: Vec<CubeVars>,
}

/// An inflated solid in P2: `epsilon_{t psi l}` and the O_1 rows, index `t - 1`.
#[derive(Debug, Clone)]
struct SolidVars {
    solid: Cuboid,
    eps: Vec<[VarId; 6]>,
    rows: Vec<[FaceRow; 6]>,
}

/// A region (a cube's or the goal's) as the presolve and rounding see it.
#[derive(Debug, Clone, Copy)]
struct RegionRef<'a> {
    region: &'a Cuboid,
    visit: &'a [VarId],
    faces: &'a [[VarId; 6]],
    rows: &'a [[FaceRow; 6]],
}

impl CubeVars {
    /// The cube's region with its visit and face binaries and its S_1 rows.
    fn region_ref(&self) -> RegionRef<'_> {
        RegionRef {
            region: &self.region,
            visit: &self.visit,
            faces: &self.faces,
            rows: &self.rows,
        }
    }
}

/// Program P2 of one mission; see the [module docs](self).
#[derive(Debug, Clone)]
pub struct P2 {
    config: P2Config,
    dynamics: Dynamics,
    x0: State,
    goal_region: Cuboid,
    goal_point: Point,
    weights: (f64, f64),
    /// Per object, its `Q`.
    q: Vec<f64>,
    /// `p_t`, `v_t` for `t = 0..=T` (index 0 unused).
    p: Vec<[VarId; 3]>,
    v: Vec<[VarId; 3]>,
    /// `u_t` for `t = 0..T`.
    u: Vec<[VarId; 3]>,
    zones: Vec<ZoneVars>,
    solids: Vec<SolidVars>,
    /// `ytilde_t`, `y_{tl}` and the G_1 rows, index `t - 1`.
    goal_visit: Vec<VarId>,
    goal_faces: Vec<[VarId; 6]>,
    goal_rows: Vec<[FaceRow; 6]>,
    /// The boxes reachable from `x_0`, `B_0..B_T`.
    forward: Vec<Cuboid>,
    miqp: Miqp,
    /// The constant the MIQP's objective leaves out (`w1 T |x_goal|^2`).
    offset: f64,
    free_binaries: usize,
}

impl P2 {
    /// The problem (with the data of the last [`presolve`](Self::presolve), if any).
    pub fn miqp(&self) -> &Miqp {
        &self.miqp
    }

    /// The problem's LP text (write it with `{}`).
    pub fn lp(&self) -> Lp<'_> {
        Lp::new(&self.miqp)
    }

    /// The horizon and goal window.
    pub fn config(&self) -> P2Config {
        self.config
    }

    /// The constant the MIQP's objective leaves out: P2's objective is the MIQP's plus this.
    pub fn objective_offset(&self) -> f64 {
        self.offset
    }

    /// Variables, binaries, rows, and the binaries the last presolve left free.
    pub fn size(&self) -> P2Size {
        let m = &self.miqp;
        P2Size {
            vars: m.num_vars(),
            binaries: m.binaries().count(),
            eq_rows: m.num_eq(),
            le_rows: m.num_le(),
            free_binaries: self.free_binaries,
        }
    }

    /// The goal region with its visit and face binaries and its G_1 rows.
    fn goal_ref(&self) -> RegionRef<'_> {
        RegionRef {
            region: &self.goal_region,
            visit: &self.goal_visit,
            faces: &self.goal_faces,
            rows: &self.goal_rows,
        }
    }
}
