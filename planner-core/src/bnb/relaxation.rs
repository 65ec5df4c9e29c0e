//! The QP relaxations: loading a node's data into clarabel, solving, and checking the
//! points they give as incumbents (the "Incumbents" of the [module docs](super)).

use super::BranchAndBound;
use clarabel::solver::{IPSolver, SolverStatus};

/// The result of one QP relaxation.
#[derive(Clone, Copy, Debug)]
pub(super) enum Relaxation {
    /// Solved; the lower of its primal and dual objectives.
    Solved(f64),
    /// Certified (or almost certified) infeasible.
    Infeasible,
    /// Anything else.
    Failed,
}

impl BranchAndBound {
    /// Fixes the binaries the node leaves free at the structure's rounding (`rounded`) or at
    /// the last relaxation's values rounded to the nearest, and solves the QP once.
    pub(super) fn polish(&mut self, rounded: bool) {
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
    pub(super) fn consider_relaxation(&mut self) -> bool {
        self.candidate.copy_from_slice(&self.solver.solution.x);
        self.consider_candidate().is_some()
    }

    /// Rounds the binaries of `candidate` if they are integral within the tolerance, and keeps
    /// it if it then satisfies the rows and improves the incumbent. Its objective if it is
    /// feasible.
    pub(super) fn consider_candidate(&mut self) -> Option<f64> {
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
            self.outcome.found = true;
        }
        Some(objective)
    }

    /// Writes `bound_vals` into clarabel's bound rows of the binaries; false if clarabel
    /// refuses (unreachable with presolve and zero dropping off; counted as a failed QP).
    pub(super) fn load_bounds(&mut self) -> bool {
        let values = self.bound_rows.iter().zip(self.bound_vals.iter());
        let ok = self.solver.update_b(&values).is_ok();
        self.outcome.failed_qp_solves += u64::from(!ok);
        ok
    }

    /// Writes the node problem's `A` and `b` into clarabel; false as for
    /// [`load_bounds`](Self::load_bounds).
    pub(super) fn load_node(&mut self) -> bool {
        self.node_loaded = true;
        let ok = self.solver.update_A(&self.node.a().nzval).is_ok()
            && self.solver.update_b(&self.node.b).is_ok();
        self.outcome.failed_qp_solves += u64::from(!ok);
        ok
    }

    /// Writes the problem's `A` and `b` into clarabel (after nodes loaded theirs); false as
    /// for [`load_bounds`](Self::load_bounds).
    pub(super) fn load_problem(&mut self) -> bool {
        let ok = self.solver.update_A(&self.problem.a().nzval).is_ok()
            && self.solver.update_b(&self.problem.b).is_ok();
        self.outcome.failed_qp_solves += u64::from(!ok);
        ok
    }

    /// Solves the QP clarabel holds.
    pub(super) fn solve_qp(&mut self) -> Relaxation {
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
}

/// `d <= tol`, false for a NaN.
fn within(d: f64, tol: f64) -> bool {
    d <= tol
}

/// Writes the bounds of binary `k` into `bound_vals`: `fixing..=fixing`, or `0..=1` if free.
pub(super) fn set_binary_bounds(bound_vals: &mut [f64], k: usize, fixing: Option<bool>) {
    let (lb, ub) = match fixing {
        Some(v) => (f64::from(u8::from(v)), f64::from(u8::from(v))),
        None => (0.0, 1.0),
    };
    bound_vals[2 * k] = ub;
    bound_vals[2 * k + 1] = -lb;
}
