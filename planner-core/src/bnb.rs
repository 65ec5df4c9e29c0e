//! Branch-and-bound for [`Miqp`]s, with clarabel solving the QP relaxations.
//!
//! [`BranchAndBound::new`] builds one clarabel [`DefaultSolver`] for the problem's structure
//! and preallocates everything a search needs; a node only rewrites data (`update_b`, and
//! `update_A` when a [`Structure`] presolves nodes), so clarabel's workspace (its KKT
//! factorisation pattern) is made once. After the first [`solve`](BranchAndBound::solve), a
//! solve allocates nothing of its own: clarabel allocates and frees one small block per QP.
//!
//! # Design
//! - **Problem structure.** [`solve`](BranchAndBound::solve) knows only the MIQP;
//!   [`solve_with`](BranchAndBound::solve_with) also takes a [`Structure`]: a presolve run at
//!   every node with the node's fixings (it may fix more binaries and tighten bounds and
//!   big-M coefficients, all data), a rounding heuristic offered every relaxation, group
//!   branching and the preferred child. A rolling-horizon window ([`crate::window::Window`])
//!   is one; with it the anchor window of docs/design.md §9 is proven optimal in 7 to 11 nodes
//!   instead of thousands.
//! - **Node selection.** Depth-first while there is no incumbent, taking first the child the
//!   structure prefers (by default the side the relaxation value rounds to), so a dive finds a
//!   first incumbent within one path; best-bound once there is one (ties: the newest node, so
//!   equal-bound children keep diving). When the node pool has no more free slots than there
//!   are binaries, the search goes back to depth-first, which needs at most one new slot per
//!   level, until the open list has shrunk to half the pool. If a child still finds no slot
//!   it is dropped and its bound kept, so the result is reported as not proven rather than
//!   wrong.
//! - **Branching.** Among the binaries the node leaves free whose relaxation value is more
//!   than [`integrality_tol`](BnbSettings::integrality_tol) from an integer, the one of
//!   highest [priority](BranchAndBound::set_branch_priority) (default 0 for all), then the most
//!   fractional, then the lowest column. Priorities carry what the structure knows about
//!   which decisions settle the others (for a window: the visits, then the faces in time
//!   order). The structure may instead offer a group of binaries at most one of which is 1
//!   and a split ([`Structure::branch_group`]): one child allows only the group's first
//!   part, the other only the rest (for a window: a target's visit steps, halved).
//! - **Incumbents.** The structure's rounding first: a point it makes from the relaxation
//!   that is feasible and costs no more than the relaxation (within the QP accuracy) solves
//!   the node. This matters with an interior-point method, which returns the centre of the
//!   optimal face and so leaves binaries fractional that do not matter. A relaxation that is
//!   integral within the tolerance has its binaries rounded and is checked against the rows
//!   with [`feasibility_tol`](BnbSettings::feasibility_tol); if it passes, it is a candidate
//!   and its node is closed. If rounding breaks a row, the binaries are fixed at the rounded
//!   values and the QP is solved once more ("polish"), and the node is branched on its most
//!   nearly fractional binary. The same polish runs as a rounding heuristic on fractional
//!   nodes every [`rounding_interval`](BnbSettings::rounding_interval) nodes, the root
//!   included. A caller's incumbent is checked the same way and ignored if it fails. An
//!   incumbent's objective is evaluated on the rounded point ([`Miqp::objective`]), and every
//!   candidate is checked against the problem itself, never a node's presolved copy.
//! - **Pruning and stopping.** A node is pruned when its bound is at least the incumbent minus
//!   `max(abs_gap, rel_gap * |incumbent|)` ([`Limits`]), or when the structure's presolve
//!   finds it infeasible; the search ends when the lowest open bound reaches the same cutoff,
//!   the tree is empty, the node limit is hit, or the [`Clock`] passes the deadline. The clock
//!   is read before each node, so a deadline is overrun by at most one node (one or two QP
//!   solves).
//! - **Relaxation failures.** `PrimalInfeasible` and `AlmostPrimalInfeasible` prune the node.
//!   Any other non-solved status (`MaxIterations`, `NumericalError`, `InsufficientProgress`,
//!   `DualInfeasible`, which bounded variables rule out, ...) drops the node but keeps its
//!   inherited bound in the global lower bound, so the outcome says [`Status::Feasible`] with
//!   the gap left open, or [`Status::Unknown`], instead of claiming optimality or
//!   infeasibility. There is no retry: clarabel has no warm start, and changing its settings
//!   per node would allocate. The node bound is `min(primal, dual objective)` of a solved
//!   relaxation, the safer side for pruning (`AlmostSolved` counts as solved).
//! - **Clarabel settings** ([`BnbSettings::clarabel`]): verbose off; presolve off and zero
//!   dropping off, since either forbids the `update_b` calls a node makes; iterative
//!   refinement off, the largest speed-up measured on MPC-sized windows, at a small cost in
//!   accuracy that the default tolerances (1e-8) absorb; equilibration left on (off was
//!   slower: 16 against 14 iterations on the anchor window's root); iteration cap lowered to
//!   [`qp_max_iter`](BnbSettings::qp_max_iter) because an interior-point method that has not
//!   converged in 100 iterations rarely will, and a stalled QP is what overruns a deadline.
//!   Looser tolerances (1e-6) save about one iteration in twelve on the anchor window, not
//!   worth the less accurate incumbents; the regularisation, step fraction and direct solver
//!   choices made no measurable difference. About two thirds of a QP is clarabel's sparse
//!   LDL factorisation and solves, once per iteration.

use crate::miqp::{Miqp, VarId};
use clarabel::solver::{
    DataUpdateError, DefaultSettings, DefaultSolver, IPSolver, SolverError, SolverStatus,
};
use core::cmp::Ordering;
use core::fmt;
use core::time::Duration;
use std::collections::BinaryHeap;
use std::time::Instant;

/// A monotonic clock. Onboard passes its scheduler's time, tests a fake one.
pub trait Clock {
    /// Time since an arbitrary fixed origin; never decreases.
    fn now(&self) -> Duration;
}

/// A [`Clock`] on [`std::time::Instant`], counting from its creation.
#[derive(Clone, Copy, Debug)]
pub struct StdClock {
    origin: Instant,
}

impl StdClock {
    /// A clock reading zero now.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for StdClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for StdClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
}

/// What a problem knows about itself that a generic search cannot see; see
/// [`BranchAndBound::solve_with`]. Every method has a default that does nothing.
pub trait Structure {
    /// Whether [`presolve_node`](Self::presolve_node) does anything. When false, a node
    /// changes only the bounds of the binaries in clarabel's data; when true, it copies the
    /// problem, lets the structure tighten it and loads all of `A` and `b`.
    const PRESOLVES_NODES: bool = false;

    /// Whether the child fixing the branching binary to 1 is explored first (otherwise the
    /// child on the side the relaxation value rounds to). Right for binaries that each make a
    /// choice (a face, a visit step): fixing one on settles a choice, fixing it off rarely
    /// changes the relaxation.
    const UP_FIRST: bool = false;

    /// Tightens a node's problem: `node` is the problem with the node's fixings applied
    /// (`lb == ub` for a fixed binary). It may fix more binaries, tighten continuous bounds,
    /// right-hand sides and coefficients, as long as every feasible point with the node's
    /// fixings stays feasible at the same cost. False if the node has no feasible point.
    fn presolve_node(&mut self, node: &mut Miqp) -> bool {
        let _ = node;
        true
    }

    /// Writes into `candidate` an integral point made from a relaxation's solution
    /// `relaxation` (both of the problem's dimension) at a node whose problem is `node` (its
    /// binaries fixed at the node have `lb == ub`; the candidate should keep them); false if
    /// it finds none. A point is checked like any incumbent; when it is feasible and costs no
    /// more than the relaxation (within the QP accuracy), the node is solved: its subtree
    /// holds nothing better. That closes the many nodes whose fractional binaries do not
    /// matter, which an interior-point method leaves fractional since it returns the centre
    /// of the optimal face. A candidate that is not feasible still gives the polish heuristic
    /// its binaries (instead of the relaxation's, rounded to the nearest).
    fn round(&mut self, node: &Miqp, relaxation: &[f64], candidate: &mut [f64]) -> bool {
        let _ = (node, relaxation, candidate);
        false
    }

    /// Offers to branch on a group of binaries at most one of which is 1 (an SOS1 set, such
    /// as the visits of one target over the steps) instead of on one binary: writes the
    /// group's free binaries into `group` (it has room for every binary) and returns `split`;
    /// the first child fixes `group[split..]` to 0, the second `group[..split]`. `None` (the
    /// default) branches on one binary as usual. `split` must be in `1..group.len()`.
    fn branch_group(
        &mut self,
        node: &Miqp,
        relaxation: &[f64],
        group: &mut Vec<VarId>,
    ) -> Option<usize> {
        let _ = (node, relaxation, group);
        None
    }
}

/// No structure (what [`BranchAndBound::solve`] uses).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoStructure;

impl Structure for NoStructure {}

/// Settings fixed when a [`BranchAndBound`] is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BnbSettings {
    /// Capacity of the node pool (open nodes kept at once). Memory: about
    /// `52 + 16 * ceil(binaries / 64)` bytes per node.
    pub max_open_nodes: usize,
    /// A binary counts as integral within this distance of 0 or 1.
    pub integrality_tol: f64,
    /// Largest absolute row violation of an accepted incumbent.
    pub feasibility_tol: f64,
    /// Run the rounding heuristic on every this many nodes' relaxation (0: never).
    pub rounding_interval: u64,
    /// Iteration cap of one QP relaxation.
    pub qp_max_iter: u32,
    /// Clarabel's gap (absolute and relative) and feasibility tolerance.
    pub qp_tol: f64,
}

impl Default for BnbSettings {
    fn default() -> Self {
        Self {
            max_open_nodes: 1 << 15,
            integrality_tol: 1e-6,
            feasibility_tol: 1e-6,
            rounding_interval: 10,
            qp_max_iter: 100,
            qp_tol: 1e-8,
        }
    }
}

impl BnbSettings {
    /// The clarabel settings of the relaxations; the [module docs](self) say why.
    pub fn clarabel(&self) -> DefaultSettings<f64> {
        DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            iterative_refinement_enable: false,
            max_iter: self.qp_max_iter,
            tol_gap_abs: self.qp_tol,
            tol_gap_rel: self.qp_tol,
            tol_feas: self.qp_tol,
            ..DefaultSettings::default()
        }
    }

    fn validate(&self) -> Result<(), BnbError> {
        let tol = |t: f64| t.is_finite() && t >= 0.0;
        if self.max_open_nodes == 0 || u32::try_from(self.max_open_nodes).is_err() {
            Err(BnbError::InvalidSettings(
                "max_open_nodes must be in 1..=u32::MAX",
            ))
        } else if !tol(self.integrality_tol) || self.integrality_tol >= 0.5 {
            Err(BnbError::InvalidSettings(
                "integrality_tol must be in [0, 0.5)",
            ))
        } else if !tol(self.feasibility_tol) {
            Err(BnbError::InvalidSettings(
                "feasibility_tol must be finite and >= 0",
            ))
        } else if !(self.qp_tol > 0.0 && self.qp_tol.is_finite()) {
            Err(BnbError::InvalidSettings("qp_tol must be finite and > 0"))
        } else {
            Ok(())
        }
    }
}

/// Limits of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Stop once the clock reads this or later.
    pub deadline: Option<Duration>,
    /// Stop after this many nodes.
    pub max_nodes: u64,
    /// Optimal when `incumbent - bound <= max(abs_gap, rel_gap * |incumbent + offset|)`.
    pub rel_gap: f64,
    /// See [`rel_gap`](Self::rel_gap).
    pub abs_gap: f64,
    /// The constant the problem leaves out of its objective (a window's `w1 N |aim|^2`,
    /// say), so that the relative gap is taken of the true objective. Without it a window
    /// 300 m from the origin has an objective near `-1.3e6` and a gap of 1e-3 forgives
    /// 1,300: enough for the shifted plan to put off a climb forever.
    pub objective_offset: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            deadline: None,
            max_nodes: u64::MAX,
            rel_gap: 1e-4,
            abs_gap: 1e-6,
            objective_offset: 0.0,
        }
    }
}

/// Why a search stopped before it finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The clock passed [`Limits::deadline`].
    Deadline,
    /// [`Limits::max_nodes`] nodes were processed.
    NodeLimit,
}

/// The result of a solve. Gaps are `(incumbent - best bound) / |incumbent|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status {
    /// The incumbent is optimal within the gap limits.
    Optimal,
    /// The search finished with an incumbent, but relaxations that failed (or nodes the pool
    /// could not hold) leave this gap open.
    Feasible {
        /// The relative gap left.
        gap: f64,
    },
    /// Proven infeasible: no incumbent, and every leaf of the search tree was closed by
    /// clarabel's `PrimalInfeasible` or `AlmostPrimalInfeasible`.
    Infeasible,
    /// The search finished without an incumbent, but failed relaxations leave feasibility
    /// open.
    Unknown,
    /// Stopped early; the incumbent is the best found.
    StoppedWithIncumbent {
        /// What stopped the search.
        reason: StopReason,
        /// The relative gap left.
        gap: f64,
    },
    /// Stopped early before any incumbent was found.
    StoppedWithoutIncumbent {
        /// What stopped the search.
        reason: StopReason,
    },
}

/// What a solve found; see [`BranchAndBound::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// How the search ended.
    pub status: Status,
    /// Objective of the incumbent (`+inf` without one).
    pub objective: f64,
    /// Lowest bound on the optimum that the search proved (`+inf` when infeasible).
    pub best_bound: f64,
    /// Nodes processed (one relaxation each).
    pub nodes: u64,
    /// QP solves, heuristic ones included.
    pub qp_solves: u64,
    /// QP solves that ended without a solution or an infeasibility certificate.
    pub failed_qp_solves: u64,
    /// Interior-point iterations over all QP solves.
    pub qp_iterations: u64,
    /// Time the solve took, by the caller's clock.
    pub elapsed: Duration,
    x: Vec<f64>,
    has_solution: bool,
}

impl Outcome {
    fn new(n: usize) -> Self {
        Self {
            status: Status::Unknown,
            objective: f64::INFINITY,
            best_bound: f64::NEG_INFINITY,
            nodes: 0,
            qp_solves: 0,
            failed_qp_solves: 0,
            qp_iterations: 0,
            elapsed: Duration::ZERO,
            x: vec![0.0; n],
            has_solution: false,
        }
    }

    /// The incumbent (binaries exactly 0 or 1), if there is one.
    pub fn solution(&self) -> Option<&[f64]> {
        self.has_solution.then_some(self.x.as_slice())
    }

    /// Back to the state of [`new`](Self::new), keeping the solution buffer.
    fn reset(&mut self) {
        let x = core::mem::take(&mut self.x);
        *self = Self { x, ..Self::new(0) };
    }

    /// The relative gap to `lower`, of the true objective (`offset` added back).
    fn gap(&self, lower: f64, offset: f64) -> f64 {
        (self.objective - lower).max(0.0) / (self.objective + offset).abs().max(f64::MIN_POSITIVE)
    }
}

/// Why a [`BranchAndBound`] could not be built or updated.
#[derive(Debug)]
pub enum BnbError {
    /// A setting out of range; the text says which.
    InvalidSettings(&'static str),
    /// Clarabel refused the problem.
    Solver(SolverError),
    /// Clarabel refused a data update.
    Update(DataUpdateError),
    /// [`BranchAndBound::update_data`] got a problem of another structure.
    StructureMismatch,
    /// A branching priority for a variable that is not a binary of the problem.
    NotBinary(VarId),
}

impl fmt::Display for BnbError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BnbError::InvalidSettings(what) => write!(f, "invalid settings: {what}"),
            BnbError::Solver(e) => write!(f, "clarabel: {e}"),
            BnbError::Update(e) => write!(f, "clarabel update: {e}"),
            BnbError::StructureMismatch => write!(f, "the problem's structure differs"),
            BnbError::NotBinary(v) => write!(f, "variable {} is not binary", v.index()),
        }
    }
}

impl std::error::Error for BnbError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BnbError::Solver(e) => Some(e),
            BnbError::Update(e) => Some(e),
            _ => None,
        }
    }
}

/// A binary variable as the search sees it.
#[derive(Clone, Copy, Debug)]
struct Binary {
    /// Its column.
    col: usize,
    /// Branching priority: higher first.
    priority: u32,
    /// Its fixing in the problem at the start of this solve (`None`: free).
    root: Option<bool>,
}

/// The result of one QP relaxation.
#[derive(Clone, Copy, Debug)]
enum Relaxation {
    /// Solved; the lower of its primal and dual objectives.
    Solved(f64),
    /// Certified (or almost certified) infeasible.
    Infeasible,
    /// Anything else.
    Failed,
}

/// What becomes of a node after its relaxation.
#[derive(Clone, Copy, Debug)]
enum Fate {
    /// Nothing better below it: pruned by bound or infeasibility, or solved.
    Closed,
    /// Left unexplored (failed relaxation, or a feasible point refused by the checks); the
    /// bound is kept.
    Unresolved(f64),
    /// Split on this binary; both children inherit the bound.
    Branch(Branch, f64),
    /// Split on the group in `BranchAndBound::group` at this index; both children inherit the
    /// bound.
    Group(usize, f64),
}

/// The binary to branch on at a node.
#[derive(Clone, Copy, Debug)]
struct Branch {
    /// Its position among the binaries.
    k: usize,
    /// Whether its relaxation value is more than the tolerance from an integer.
    fractional: bool,
    /// Whether its relaxation value rounds to 1 (that child is explored first).
    up_first: bool,
}

/// A branch-and-bound solver for one [`Miqp`] structure; see the [module docs](self).
pub struct BranchAndBound {
    problem: Miqp,
    settings: BnbSettings,
    solver: DefaultSolver<f64>,
    binaries: Vec<Binary>,
    /// The bound rows `[ub_row, lb_row]` of each binary, in order.
    bound_rows: Vec<usize>,
    /// The values written to `bound_rows` before a QP solve.
    bound_vals: Vec<f64>,
    /// The node problem a [`Structure`] presolves (when it does).
    node: Miqp,
    /// Per binary, its fixing at the node being evaluated.
    fixed: Vec<Option<bool>>,
    /// The structure's last rounding, for the polish.
    rounding: Vec<f64>,
    /// A group the structure offers to branch on, and its binaries' positions.
    group: Vec<VarId>,
    group_ks: Vec<usize>,
    /// Per column, its position among the binaries (`u32::MAX` for a continuous variable).
    binary_of: Vec<u32>,
    /// Whether clarabel holds a node's presolved data rather than the problem's.
    node_loaded: bool,
    tree: Tree,
    /// A point being checked as an incumbent.
    candidate: Vec<f64>,
    outcome: Outcome,
}

impl BranchAndBound {
    /// Builds the clarabel solver for `miqp` and every buffer of the search.
    pub fn new(miqp: &Miqp, settings: BnbSettings) -> Result<Self, BnbError> {
        settings.validate()?;
        let solver = DefaultSolver::new(
            miqp.p(),
            miqp.q(),
            miqp.a(),
            miqp.b(),
            &miqp.cones(),
            settings.clarabel(),
        )
        .map_err(BnbError::Solver)?;
        let binaries: Vec<Binary> = miqp
            .binaries()
            .map(|col| Binary {
                col,
                priority: 0,
                root: None,
            })
            .collect();
        let bound_rows = binaries
            .iter()
            .flat_map(|b| {
                let (ub_row, lb_row) = miqp.bound_rows(b.col);
                [ub_row, lb_row]
            })
            .collect();
        Ok(Self {
            problem: miqp.clone(),
            settings,
            solver,
            bound_rows,
            bound_vals: vec![0.0; 2 * binaries.len()],
            node: miqp.clone(),
            fixed: vec![None; binaries.len()],
            rounding: vec![0.0; miqp.num_vars()],
            group: Vec::with_capacity(binaries.len()),
            group_ks: Vec::with_capacity(binaries.len()),
            binary_of: {
                let mut of = vec![u32::MAX; miqp.num_vars()];
                for (k, b) in binaries.iter().enumerate() {
                    of[b.col] = k as u32;
                }
                of
            },
            node_loaded: false,
            tree: Tree::new(settings.max_open_nodes, binaries.len()),
            binaries,
            candidate: vec![0.0; miqp.num_vars()],
            outcome: Outcome::new(miqp.num_vars()),
        })
    }

    /// The problem as the solver holds it.
    pub fn problem(&self) -> &Miqp {
        &self.problem
    }

    /// Takes over the data (`q`, `b`: right-hand sides, bounds, fixings; the values of `A`) of
    /// `miqp`, which must have the structure of the problem this solver was built for. No
    /// allocation. Clarabel keeps the equilibration it computed for the first data.
    pub fn update_data(&mut self, miqp: &Miqp) -> Result<(), BnbError> {
        if !self.problem.copy_data_from(miqp) {
            return Err(BnbError::StructureMismatch);
        }
        let solver = &mut self.solver;
        solver.update_q(&self.problem.q).map_err(BnbError::Update)?;
        solver
            .update_A(&self.problem.a().nzval)
            .map_err(BnbError::Update)?;
        solver.update_b(&self.problem.b).map_err(BnbError::Update)?;
        self.node_loaded = false;
        Ok(())
    }

    /// Sets the branching priority of a binary (higher is branched on first; default 0).
    pub fn set_branch_priority(&mut self, var: VarId, priority: u32) -> Result<(), BnbError> {
        let binary = self.binaries.iter_mut().find(|b| b.col == var.index());
        binary
            .map(|b| b.priority = priority)
            .ok_or(BnbError::NotBinary(var))
    }

    /// Searches for an optimal solution.
    ///
    /// `incumbent`, if given, is a point of the problem's dimension; it is used (and prunes
    /// from the first node) if its binaries are integral within the tolerance and, rounded, it
    /// satisfies every row within [`BnbSettings::feasibility_tol`]; otherwise it is ignored.
    /// The result never has a worse objective than an accepted incumbent.
    pub fn solve(
        &mut self,
        incumbent: Option<&[f64]>,
        clock: &impl Clock,
        limits: &Limits,
    ) -> &Outcome {
        self.solve_with(incumbent, clock, limits, &mut NoStructure)
    }

    /// [`solve`](Self::solve) helped by the problem's [`Structure`]: a presolve at every node
    /// and a rounding heuristic on every relaxation.
    pub fn solve_with<S: Structure>(
        &mut self,
        incumbent: Option<&[f64]>,
        clock: &impl Clock,
        limits: &Limits,
        structure: &mut S,
    ) -> &Outcome {
        let start = clock.now();
        self.outcome.reset();
        for b in &mut self.binaries {
            b.root = match self.problem.bounds(VarId(b.col)) {
                Ok((lb, ub)) if lb == ub => Some(ub == 1.0),
                _ => None,
            };
        }
        if let Some(x) = incumbent.filter(|x| x.len() == self.candidate.len()) {
            self.candidate.copy_from_slice(x);
            self.consider_candidate();
        }
        if !S::PRESOLVES_NODES {
            // Nodes change only the binaries' bounds, in clarabel and in the node problem:
            // both start from the problem itself.
            self.node.copy_data_unchecked(&self.problem);
            if core::mem::take(&mut self.node_loaded) && !self.load_problem() {
                self.outcome.status = Status::Unknown;
                return &self.outcome;
            }
        }
        self.tree.reset();

        let (status, lower) = loop {
            self.tree.select_order(self.outcome.has_solution);
            let lower = self.tree.lower_bound();
            let finished = self.tree.is_empty() || lower >= self.cutoff(limits);
            let stop = if finished {
                None
            } else if limits.deadline.is_some_and(|d| clock.now() >= d) {
                Some(StopReason::Deadline)
            } else if self.outcome.nodes >= limits.max_nodes {
                Some(StopReason::NodeLimit)
            } else {
                None
            };
            if finished || stop.is_some() {
                break (self.verdict(lower, limits, stop), lower);
            }
            if let Some(slot) = self.tree.pop() {
                self.process(slot, limits, structure);
            }
        };
        self.outcome.status = status;
        self.outcome.best_bound = lower.min(self.outcome.objective);
        self.outcome.elapsed = clock.now().saturating_sub(start);
        &self.outcome
    }

    /// Solves a node's relaxation and closes, drops or branches the node.
    fn process<S: Structure>(&mut self, slot: usize, limits: &Limits, structure: &mut S) {
        self.outcome.nodes += 1;
        let fate = self.evaluate(slot, limits, structure);
        match fate {
            Fate::Closed => self.tree.release(slot),
            Fate::Unresolved(bound) => self.tree.drop_unresolved(slot, bound),
            Fate::Branch(branch, bound) => self.tree.branch(slot, branch.k, branch.up_first, bound),
            Fate::Group(split, bound) => {
                self.group_ks.clear();
                let ks = self
                    .group
                    .iter()
                    .map(|v| self.binary_of[v.index()] as usize);
                self.group_ks.extend(ks);
                self.tree.branch_group(slot, &self.group_ks, split, bound);
            }
        }
    }

    /// The relaxation of a node, the incumbents it yields, and what becomes of the node.
    fn evaluate<S: Structure>(&mut self, slot: usize, limits: &Limits, structure: &mut S) -> Fate {
        let inherited = self.tree.bound(slot);
        let loaded = if S::PRESOLVES_NODES {
            self.node.copy_data_unchecked(&self.problem);
            for (k, b) in self.binaries.iter().enumerate() {
                if let Some(v) = self.tree.fixing(slot, k) {
                    self.node
                        .write_bounds(b.col, f64::from(u8::from(v)), f64::from(u8::from(v)));
                }
            }
            if !structure.presolve_node(&mut self.node) {
                return Fate::Closed;
            }
            for (k, b) in self.binaries.iter().enumerate() {
                self.fixed[k] = match self.node.bounds(VarId(b.col)) {
                    Ok((lb, ub)) if lb == ub => Some(ub == 1.0),
                    _ => None,
                };
            }
            self.load_node()
        } else {
            for (k, b) in self.binaries.iter().enumerate() {
                let fixing = self.tree.fixing(slot, k).or(b.root);
                self.fixed[k] = fixing;
                set_binary_bounds(&mut self.bound_vals, k, fixing);
                let (lb, ub) = fixing.map_or((0.0, 1.0), |v| {
                    let v = f64::from(u8::from(v));
                    (v, v)
                });
                self.node.write_bounds(b.col, lb, ub);
            }
            self.load_bounds()
        };
        let relaxation = if loaded {
            self.solve_qp()
        } else {
            Relaxation::Failed
        };
        let bound = match relaxation {
            Relaxation::Solved(objective) => objective.max(inherited),
            Relaxation::Infeasible => return Fate::Closed,
            Relaxation::Failed => return Fate::Unresolved(inherited),
        };
        if bound >= self.cutoff(limits) {
            return Fate::Closed;
        }
        let primal = self.solver.solution.obj_val;
        let rounded = structure.round(&self.node, &self.solver.solution.x, &mut self.candidate);
        if rounded {
            let accuracy = self.settings.qp_tol * primal.abs().max(1.0);
            self.rounding.copy_from_slice(&self.candidate);
            if self
                .consider_candidate()
                .is_some_and(|obj| obj <= primal + accuracy)
            {
                return Fate::Closed;
            }
        }
        self.group.clear();
        let group = structure.branch_group(&self.node, &self.solver.solution.x, &mut self.group);
        // A group of free binaries of this problem, split into two non-empty parts.
        let valid = |split: &usize| {
            (1..self.group.len()).contains(split)
                && self.group.iter().all(|v| {
                    let k = self.binary_of.get(v.index()).copied().unwrap_or(u32::MAX);
                    self.fixed.get(k as usize).is_some_and(Option::is_none)
                })
        };
        if let Some(split) = group.filter(valid) {
            if self.polish_due() {
                self.polish(rounded);
            }
            return if bound >= self.cutoff(limits) {
                Fate::Closed
            } else {
                Fate::Group(split, bound)
            };
        }
        let Some(branch) = self.select_branch(S::UP_FIRST) else {
            // Every binary is fixed: the relaxation is this leaf's QP.
            return if self.consider_relaxation() {
                Fate::Closed
            } else {
                Fate::Unresolved(bound)
            };
        };
        if !branch.fractional {
            // Integral within the tolerance: feasible once rounded, it is this subtree's best.
            if self.consider_relaxation() {
                return Fate::Closed;
            }
            self.polish(rounded);
        } else if self.polish_due() {
            self.polish(rounded);
        }
        if bound >= self.cutoff(limits) {
            Fate::Closed
        } else {
            Fate::Branch(branch, bound)
        }
    }

    /// Whether the polish heuristic runs on this node's relaxation (every
    /// [`rounding_interval`](BnbSettings::rounding_interval) nodes, the root included).
    fn polish_due(&self) -> bool {
        let interval = self.settings.rounding_interval;
        interval > 0 && (self.outcome.nodes - 1) % interval == 0
    }

    /// The branching rule of the [module docs](self) on the last relaxation; `None` if every
    /// binary is fixed.
    fn select_branch(&self, up_first: bool) -> Option<Branch> {
        let x = &self.solver.solution.x;
        let mut best: Option<(Branch, u32, f64)> = None;
        for (k, b) in self.binaries.iter().enumerate() {
            if self.fixed[k].is_some() {
                continue;
            }
            let v = x[b.col];
            let frac = (v - v.round()).abs();
            let fractional = frac > self.settings.integrality_tol;
            let better = best.is_none_or(|(c, priority, c_frac)| {
                (fractional, b.priority)
                    .cmp(&(c.fractional, priority))
                    .then(frac.total_cmp(&c_frac))
                    == Ordering::Greater
            });
            if better {
                best = Some((
                    Branch {
                        k,
                        fractional,
                        up_first: up_first || v >= 0.5,
                    },
                    b.priority,
                    frac,
                ));
            }
        }
        best.map(|(branch, ..)| branch)
    }

    /// Fixes the binaries the node leaves free at the structure's rounding (`rounded`) or at
    /// the last relaxation's values rounded to the nearest, and solves the QP once.
    fn polish(&mut self, rounded: bool) {
        let x = if rounded {
            &self.rounding
        } else {
            &self.solver.solution.x
        };
        for (k, b) in self.binaries.iter().enumerate() {
            let fixing = self.fixed[k].unwrap_or(x[b.col] >= 0.5);
            set_binary_bounds(&mut self.bound_vals, k, Some(fixing));
        }
        if !self.load_bounds() {
            return;
        }
        if let Relaxation::Solved(_) = self.solve_qp() {
            self.consider_relaxation();
        }
    }

    /// Offers the last relaxation's solution as an incumbent; see
    /// [`consider_candidate`](Self::consider_candidate).
    fn consider_relaxation(&mut self) -> bool {
        self.candidate.copy_from_slice(&self.solver.solution.x);
        self.consider_candidate().is_some()
    }

    /// Rounds the binaries of `candidate` if they are integral within the tolerance, and keeps
    /// it if it then satisfies the rows and improves the incumbent. Its objective if it is
    /// feasible.
    fn consider_candidate(&mut self) -> Option<f64> {
        let tol = self.settings.integrality_tol;
        for b in &self.binaries {
            let v = &mut self.candidate[b.col];
            if !within((*v - v.round()).abs(), tol) {
                return None;
            }
            *v = v.round();
        }
        if !within(
            self.problem.violation(&self.candidate).rows,
            self.settings.feasibility_tol,
        ) {
            return None;
        }
        let objective = self.problem.objective(&self.candidate);
        if objective < self.outcome.objective {
            self.outcome.objective = objective;
            self.outcome.x.copy_from_slice(&self.candidate);
            self.outcome.has_solution = true;
        }
        Some(objective)
    }

    /// Writes `bound_vals` into clarabel's bound rows of the binaries; false if clarabel
    /// refuses (unreachable with presolve and zero dropping off; counted as a failed QP).
    fn load_bounds(&mut self) -> bool {
        let values = self.bound_rows.iter().zip(self.bound_vals.iter());
        let ok = self.solver.update_b(&values).is_ok();
        self.outcome.failed_qp_solves += u64::from(!ok);
        ok
    }

    /// Writes the node problem's `A` and `b` into clarabel; false as for
    /// [`load_bounds`](Self::load_bounds).
    fn load_node(&mut self) -> bool {
        self.node_loaded = true;
        let ok = self.solver.update_A(&self.node.a().nzval).is_ok()
            && self.solver.update_b(&self.node.b).is_ok();
        self.outcome.failed_qp_solves += u64::from(!ok);
        ok
    }

    /// Writes the problem's `A` and `b` into clarabel (after nodes loaded theirs); false as
    /// for [`load_bounds`](Self::load_bounds).
    fn load_problem(&mut self) -> bool {
        let ok = self.solver.update_A(&self.problem.a().nzval).is_ok()
            && self.solver.update_b(&self.problem.b).is_ok();
        self.outcome.failed_qp_solves += u64::from(!ok);
        ok
    }

    /// Solves the QP clarabel holds.
    fn solve_qp(&mut self) -> Relaxation {
        self.solver.solve();
        self.outcome.qp_solves += 1;
        let solution = &self.solver.solution;
        self.outcome.qp_iterations += u64::from(solution.iterations);
        let objective = solution.obj_val.min(solution.obj_val_dual);
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved if objective.is_finite() => {
                Relaxation::Solved(objective)
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Relaxation::Infeasible
            }
            _ => {
                self.outcome.failed_qp_solves += 1;
                Relaxation::Failed
            }
        }
    }

    /// Nodes with a bound at or above this cannot improve the incumbent enough to matter.
    fn cutoff(&self, limits: &Limits) -> f64 {
        if !self.outcome.has_solution {
            return f64::INFINITY;
        }
        let incumbent = self.outcome.objective;
        let scale = (incumbent + limits.objective_offset).abs();
        incumbent - limits.abs_gap.max(limits.rel_gap * scale)
    }

    fn verdict(&self, lower: f64, limits: &Limits, stop: Option<StopReason>) -> Status {
        let gap = self.outcome.gap(lower, limits.objective_offset);
        match (self.outcome.has_solution, stop) {
            (true, None) if lower >= self.cutoff(limits) => Status::Optimal,
            (true, None) => Status::Feasible { gap },
            (false, None) if lower == f64::INFINITY => Status::Infeasible,
            (false, None) => Status::Unknown,
            (true, Some(reason)) => Status::StoppedWithIncumbent { reason, gap },
            (false, Some(reason)) => Status::StoppedWithoutIncumbent { reason },
        }
    }
}

/// `d <= tol`, false for a NaN.
fn within(d: f64, tol: f64) -> bool {
    d <= tol
}

/// Writes the bounds of binary `k` into `bound_vals`: `fixing..=fixing`, or `0..=1` if free.
fn set_binary_bounds(bound_vals: &mut [f64], k: usize, fixing: Option<bool>) {
    let (lb, ub) = match fixing {
        Some(v) => (f64::from(u8::from(v)), f64::from(u8::from(v))),
        None => (0.0, 1.0),
    };
    bound_vals[2 * k] = ub;
    bound_vals[2 * k + 1] = -lb;
}

/// An open node: the bound it inherited, its depth, and when it was made.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    bound: f64,
    depth: u32,
    seq: u64,
}

/// The open nodes of a search: a fixed pool of slots, each with a node and its fixings as a
/// pair of bitsets (fixed to 0, fixed to 1), and a priority queue over them.
#[derive(Debug)]
struct Tree {
    nodes: Vec<Node>,
    /// Per slot, `words` words of "fixed to 0" bits, then `words` of "fixed to 1" bits.
    masks: Vec<u64>,
    words: usize,
    /// Free slots, as a stack.
    free: Vec<u32>,
    queue: BinaryHeap<Entry>,
    order: Order,
    /// Nodes made so far in this solve.
    seq: u64,
    /// Lowest bound of the nodes dropped unexplored (failed relaxation, no slot).
    unresolved: f64,
    /// Whether the pool is short of slots (see the module docs).
    pressure: bool,
    /// Free slots below which the pool is short: one per level of a dive.
    reserve: usize,
}

/// The order of the open nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    /// Deepest first.
    Depth,
    /// Lowest bound first.
    Bound,
}

/// A queue entry: larger `key` first, then larger (newer) `seq`.
#[derive(Clone, Copy, Debug)]
struct Entry {
    key: f64,
    seq: u64,
    slot: u32,
}

impl Entry {
    fn new(order: Order, node: &Node, slot: u32) -> Self {
        let key = match order {
            Order::Depth => f64::from(node.depth),
            Order::Bound => -node.bound,
        };
        Self {
            key,
            seq: node.seq,
            slot,
        }
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key
            .total_cmp(&other.key)
            .then(self.seq.cmp(&other.seq))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

impl Tree {
    fn new(capacity: usize, binaries: usize) -> Self {
        let words = binaries.div_ceil(64);
        Self {
            nodes: vec![Node::default(); capacity],
            masks: vec![0; capacity * 2 * words],
            words,
            free: Vec::with_capacity(capacity),
            queue: BinaryHeap::with_capacity(capacity),
            order: Order::Depth,
            seq: 0,
            unresolved: f64::INFINITY,
            pressure: false,
            reserve: binaries,
        }
    }

    /// Empties the tree and opens the root (no fixing, bound `-inf`).
    fn reset(&mut self) {
        let capacity = self.nodes.len() as u32;
        self.free.clear();
        self.free.extend((0..capacity).rev());
        self.queue.clear();
        self.order = Order::Depth;
        self.seq = 0;
        self.unresolved = f64::INFINITY;
        self.pressure = false;
        if let Some(root) = self.free.pop() {
            let masks = self.mask_range(root as usize);
            self.masks[masks].fill(0);
            self.open(root as usize, f64::NEG_INFINITY, 0);
        }
    }

    fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Chooses depth-first (no incumbent yet, or the pool is short) or best-bound order.
    fn select_order(&mut self, have_incumbent: bool) {
        if self.free.len() <= self.reserve {
            self.pressure = true;
        } else if 2 * self.queue.len() <= self.nodes.len() {
            self.pressure = false;
        }
        let order = if have_incumbent && !self.pressure {
            Order::Bound
        } else {
            Order::Depth
        };
        if order != self.order {
            self.order = order;
            let mut entries = core::mem::take(&mut self.queue).into_vec();
            for e in &mut entries {
                *e = Entry::new(order, &self.nodes[e.slot as usize], e.slot);
            }
            self.queue = BinaryHeap::from(entries);
        }
    }

    /// The lowest bound over the open and the dropped nodes.
    fn lower_bound(&self) -> f64 {
        let open = match self.order {
            Order::Bound => self.queue.peek().map(|e| self.nodes[e.slot as usize].bound),
            Order::Depth => self
                .queue
                .iter()
                .map(|e| self.nodes[e.slot as usize].bound)
                .reduce(f64::min),
        };
        open.unwrap_or(f64::INFINITY).min(self.unresolved)
    }

    /// Takes the next node off the queue (its slot stays taken until released or branched).
    fn pop(&mut self) -> Option<usize> {
        self.queue.pop().map(|e| e.slot as usize)
    }

    fn bound(&self, slot: usize) -> f64 {
        self.nodes[slot].bound
    }

    /// The fixing of binary `k` at the node in `slot`.
    fn fixing(&self, slot: usize, k: usize) -> Option<bool> {
        let (word, bit) = (self.mask_range(slot).start + k / 64, 1u64 << (k % 64));
        if self.masks[word] & bit != 0 {
            Some(false)
        } else if self.masks[self.words + word] & bit != 0 {
            Some(true)
        } else {
            None
        }
    }

    fn release(&mut self, slot: usize) {
        self.free.push(slot as u32);
    }

    /// Releases a node whose subtree was not explored, keeping its bound.
    fn drop_unresolved(&mut self, slot: usize, bound: f64) {
        self.unresolved = self.unresolved.min(bound);
        self.release(slot);
    }

    /// Replaces the node in `slot` by its two children on binary `k`, both with `bound`; the
    /// child `up_first` says is made last, so it comes first among equals.
    fn branch(&mut self, slot: usize, k: usize, up_first: bool, bound: f64) {
        let depth = self.nodes[slot].depth + 1;
        match self.free.pop() {
            Some(other) => {
                let other = other as usize;
                let from = self.mask_range(slot);
                let to = self.mask_range(other).start;
                self.masks.copy_within(from, to);
                self.fix(other, k, !up_first);
                self.open(other, bound, depth);
            }
            None => self.unresolved = self.unresolved.min(bound),
        }
        self.fix(slot, k, up_first);
        self.open(slot, bound, depth);
    }

    /// Replaces the node in `slot` by two children: the first (explored first among equals)
    /// with the binaries `group[split..]` fixed to 0, the second with `group[..split]`.
    fn branch_group(&mut self, slot: usize, group: &[usize], split: usize, bound: f64) {
        let depth = self.nodes[slot].depth + 1;
        match self.free.pop() {
            Some(other) => {
                let other = other as usize;
                let from = self.mask_range(slot);
                let to = self.mask_range(other).start;
                self.masks.copy_within(from, to);
                for &k in &group[..split] {
                    self.fix(other, k, false);
                }
                self.open(other, bound, depth);
            }
            None => self.unresolved = self.unresolved.min(bound),
        }
        for &k in &group[split..] {
            self.fix(slot, k, false);
        }
        self.open(slot, bound, depth);
    }

    /// Fixes binary `k` to `value` at the node in `slot`.
    fn fix(&mut self, slot: usize, k: usize, value: bool) {
        let half = if value { self.words } else { 0 };
        let word = self.mask_range(slot).start + half + k / 64;
        self.masks[word] |= 1u64 << (k % 64);
    }

    /// Makes the node in `slot` (fixings already written) and queues it.
    fn open(&mut self, slot: usize, bound: f64, depth: u32) {
        self.nodes[slot] = Node {
            bound,
            depth,
            seq: self.seq,
        };
        self.seq += 1;
        self.queue
            .push(Entry::new(self.order, &self.nodes[slot], slot as u32));
    }

    /// The words of `masks` that belong to `slot`.
    fn mask_range(&self, slot: usize) -> core::ops::Range<usize> {
        let base = slot * 2 * self.words;
        base..base + 2 * self.words
    }
}
