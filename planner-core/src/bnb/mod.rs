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
//! - **Node selection.** Depth-first until the search has found an incumbent of its own,
//!   taking first the child the structure prefers (by default the side the relaxation value
//!   rounds to), so a dive finds a first incumbent within one path; best-bound from then on
//!   (ties: the newest node, so equal-bound children keep diving). A caller's incumbent prunes
//!   from the start but does not end the dive: a window's is the shifted previous plan, and a
//!   window stopped by its deadline while best-bound had only that to fly (paper-q09 flown:
//!   0-4 windows of 96 flew an incumbent with the dive, 7 of 98 without). When the node pool
//!   has no more free slots than there are binaries, the search goes back to depth-first, which
//!   needs at most one new slot per level, until the open list has shrunk to half the pool. If
//!   a child still finds no slot it is dropped and its bound kept, so the result is reported as
//!   not proven rather than wrong.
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
//!   the tree is empty, the node limit is hit, or the next node would end past the deadline.
//!   The [`Clock`] is read before each node, and a node is not started when one as slow as
//!   the slowest of the search so far would end past the deadline: a deadline is overrun
//!   only by a node slower than every one before it.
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
//!
//! # Files
//! - this one: the solver's public face ([`Clock`], [`Structure`], [`BnbError`]) and the
//!   construction of a [`BranchAndBound`], with the data updates between solves;
//! - `settings`: [`BnbSettings`], fixed at construction, and the [`Limits`] of one solve;
//! - `outcome`: what a solve reports ([`Outcome`], [`Status`], [`StopReason`]);
//! - `search`: the main loop of [`BranchAndBound::solve_with`] and the fate of a node:
//!   pruning, rounding, branching;
//! - `relaxation`: the QP relaxations in clarabel and the incumbents checked from them;
//! - `tree`: the open nodes, a fixed pool of slots with their fixings, and their queue.

mod outcome;
mod relaxation;
mod search;
mod settings;
mod tree;

pub use outcome::{Outcome, Status, StopReason};
pub use settings::{BnbSettings, Limits};

use crate::miqp::{Miqp, VarId};
use clarabel::solver::{DataUpdateError, DefaultSolver, SolverError};
use core::time::Duration;
use std::time::Instant;
use tree::Tree;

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

/// Why a [`BranchAndBound`] could not be built or updated.
#[derive(Debug, thiserror::Error)]
pub enum BnbError {
    /// A setting out of range; the text says which.
    #[error("invalid settings: {0}")]
    InvalidSettings(&'static str),
    /// Clarabel refused the problem.
    #[error("clarabel: {0}")]
    Solver(#[from] SolverError),
    /// Clarabel refused a data update.
    #[error("clarabel update: {0}")]
    Update(#[from] DataUpdateError),
    /// [`BranchAndBound::update_data`] got a problem of another structure.
    #[error("the problem's structure differs")]
    StructureMismatch,
    /// A branching priority for a variable that is not a binary of the problem.
    #[error("variable {} is not binary", .0.index())]
    NotBinary(VarId),
}

/// The open nodes of a search, for searches that take turns with one
/// ([`BranchAndBound::solve_in`]): a rolling horizon's windows of several sizes run one at a
/// time, and the pool (`max_open_nodes` slots, most of a search's memory) is the same for all.
#[derive(Debug)]
pub struct NodePool {
    tree: Tree,
}

impl NodePool {
    /// A pool of `settings.max_open_nodes` slots for searches over at most `binaries`
    /// binaries ([`BranchAndBound::binaries`]).
    pub fn new(settings: &BnbSettings, binaries: usize) -> Self {
        Self {
            tree: Tree::new(settings.max_open_nodes, binaries),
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
        let mut search = Self::without_pool(miqp, settings)?;
        search.tree = Tree::new(settings.max_open_nodes, search.binaries.len());
        Ok(search)
    }

    /// [`new`](Self::new) without a pool of open nodes of its own: it searches in one passed
    /// to [`solve_in`](Self::solve_in).
    pub fn without_pool(miqp: &Miqp, settings: BnbSettings) -> Result<Self, BnbError> {
        settings.validate()?;
        let solver = DefaultSolver::new(
            miqp.p(),
            miqp.q(),
            miqp.a(),
            miqp.b(),
            &miqp.cones(),
            settings.clarabel(),
        )?;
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
            tree: Tree::new(0, 0),
            binaries,
            candidate: vec![0.0; miqp.num_vars()],
            outcome: Outcome::new(miqp.num_vars()),
        })
    }

    /// The problem's binaries.
    pub fn binaries(&self) -> usize {
        self.binaries.len()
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
        solver.update_q(&self.problem.q)?;
        solver.update_A(&self.problem.a().nzval)?;
        solver.update_b(&self.problem.b)?;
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
}
