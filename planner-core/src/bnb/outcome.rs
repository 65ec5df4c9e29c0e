//! What a search reports: the [`Outcome`] of a solve, its [`Status`], and the [`StopReason`]
//! of a search cut short.

use core::time::Duration;

/// Why a search stopped before it finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The next node would have ended past [`Limits::deadline`](super::Limits::deadline).
    Deadline,
    /// [`Limits::max_nodes`](super::Limits::max_nodes) nodes were processed.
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

/// What a solve found; see [`BranchAndBound::solve`](super::BranchAndBound::solve).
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
    pub(super) x: Vec<f64>,
    pub(super) has_solution: bool,
    /// Whether the search itself improved on the caller's incumbent (or found one).
    pub(super) found: bool,
}

impl Outcome {
    pub(super) fn new(n: usize) -> Self {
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
            found: false,
        }
    }

    /// The incumbent (binaries exactly 0 or 1), if there is one.
    pub fn solution(&self) -> Option<&[f64]> {
        self.has_solution.then_some(self.x.as_slice())
    }

    /// Back to the state of [`new`](Self::new), keeping the solution buffer.
    pub(super) fn reset(&mut self) {
        let x = core::mem::take(&mut self.x);
        *self = Self { x, ..Self::new(0) };
    }

    /// The relative gap to `lower`, of the true objective (`offset` added back).
    pub(super) fn gap(&self, lower: f64, offset: f64) -> f64 {
        (self.objective - lower).max(0.0) / (self.objective + offset).abs().max(f64::MIN_POSITIVE)
    }
}
