//! What a search is given: the [`BnbSettings`] fixed when a
//! [`BranchAndBound`](super::BranchAndBound) is built, and the [`Limits`] of one solve.

use super::BnbError;
use clarabel::solver::DefaultSettings;
use core::time::Duration;

/// Settings fixed when a [`BranchAndBound`](super::BranchAndBound) is built.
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
    /// The clarabel settings of the relaxations; the [module docs](super) say why.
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

    pub(super) fn validate(&self) -> Result<(), BnbError> {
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
    /// Stop before a node that, as slow as the slowest of the search so far, would end
    /// after the clock reads this.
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
