//! The laid-out problem: a [`Miqp`] in clarabel's standard form, the data a caller may change
//! after [`MiqpBuilder::build`](super::MiqpBuilder::build), and the checks of a point.

use super::{MiqpError, RowId, Sense, VarId, VarKind};
use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT::{self, NonnegativeConeT, ZeroConeT};

/// How far a point is from satisfying a [`Miqp`]; see [`Miqp::violation`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// The largest absolute violation over all rows, bound rows included: `|a'x - b|` for an
    /// equality, `max(0, a'x - b)` for an inequality.
    pub rows: f64,
    /// The largest distance of a binary variable from {0, 1}.
    pub integrality: f64,
}

/// A sparse MIQP in clarabel's standard form; see the [module docs](super).
///
/// Made by [`MiqpBuilder::build`](super::MiqpBuilder::build). After that only data changes:
/// right-hand sides, row coefficients already in the pattern, linear costs, continuous bounds,
/// binary fixings.
#[derive(Clone, Debug, PartialEq)]
pub struct Miqp {
    pub(super) p: CscMatrix<f64>,
    pub(crate) q: Vec<f64>,
    pub(super) a: CscMatrix<f64>,
    /// `A'` in CSC, that is `A` by rows, for row activities without a work vector.
    pub(super) a_rows: CscMatrix<f64>,
    pub(crate) b: Vec<f64>,
    pub(super) n_eq: usize,
    pub(super) n_le: usize,
    pub(super) kinds: Vec<VarKind>,
    pub(super) names: Vec<String>,
}

impl Miqp {
    /// Number of variables.
    pub fn num_vars(&self) -> usize {
        self.q.len()
    }

    /// Number of equality rows (the zero cone at the top of `A`).
    pub fn num_eq(&self) -> usize {
        self.n_eq
    }

    /// Number of user inequality rows (bound rows not counted).
    pub fn num_le(&self) -> usize {
        self.n_le
    }

    /// The variables, in column order.
    pub fn vars(&self) -> impl Iterator<Item = VarId> {
        (0..self.num_vars()).map(VarId)
    }

    /// The upper triangle of `P`.
    pub fn p(&self) -> &CscMatrix<f64> {
        &self.p
    }

    /// The linear cost `q`.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// The constraint matrix `A`, bound rows included.
    pub fn a(&self) -> &CscMatrix<f64> {
        &self.a
    }

    /// The right-hand side `b`, bound rows included.
    pub fn b(&self) -> &[f64] {
        &self.b
    }

    /// The cones of the rows of `A`: zero cone for the equalities (if any), nonnegative for
    /// the rest (never empty: every variable has two bound rows).
    pub fn cones(&self) -> Vec<SupportedConeT<f64>> {
        let n_nonneg = self.b.len() - self.n_eq;
        let mut cones = Vec::with_capacity(2);
        if self.n_eq > 0 {
            cones.push(ZeroConeT(self.n_eq));
        }
        cones.push(NonnegativeConeT(n_nonneg));
        cones
    }

    /// The kind of a variable.
    pub fn kind(&self, var: VarId) -> Result<VarKind, MiqpError> {
        self.check_var(var).map(|j| self.kinds[j])
    }

    /// The name of a variable.
    pub fn name(&self, var: VarId) -> Result<&str, MiqpError> {
        self.check_var(var).map(|j| self.names[j].as_str())
    }

    /// The bounds `(lb, ub)` of a variable (for a binary, its current fixing or `(0, 1)`).
    pub fn bounds(&self, var: VarId) -> Result<(f64, f64), MiqpError> {
        let (ub_row, lb_row) = self.bound_rows(self.check_var(var)?);
        Ok((-self.b[lb_row], self.b[ub_row]))
    }

    /// Sets the bounds of a continuous variable (finite, `lb <= ub`).
    pub fn set_bounds(&mut self, var: VarId, lb: f64, ub: f64) -> Result<(), MiqpError> {
        let j = self.check_var(var)?;
        if self.kinds[j] != VarKind::Continuous {
            return Err(MiqpError::NotContinuous(var));
        }
        if !lb.is_finite() || !ub.is_finite() {
            return Err(MiqpError::NotFinite("a bound"));
        }
        if lb > ub {
            return Err(MiqpError::InvalidBounds(var));
        }
        self.write_bounds(j, lb, ub);
        Ok(())
    }

    /// Fixes a binary variable to `value` (its bound rows become `value <= x <= value`).
    pub fn fix_binary(&mut self, var: VarId, value: bool) -> Result<(), MiqpError> {
        let j = self.check_binary(var)?;
        let v = f64::from(u8::from(value));
        self.write_bounds(j, v, v);
        Ok(())
    }

    /// Releases a binary variable fixed by [`fix_binary`](Self::fix_binary).
    pub fn unfix_binary(&mut self, var: VarId) -> Result<(), MiqpError> {
        let j = self.check_binary(var)?;
        self.write_bounds(j, 0.0, 1.0);
        Ok(())
    }

    /// The right-hand side of a user row.
    pub fn rhs(&self, row: RowId) -> Result<f64, MiqpError> {
        self.check_row(row).map(|i| self.b[i])
    }

    /// Sets the right-hand side of a user row.
    pub fn set_rhs(&mut self, row: RowId, rhs: f64) -> Result<(), MiqpError> {
        let i = self.check_row(row)?;
        if !rhs.is_finite() {
            return Err(MiqpError::NotFinite("a right-hand side"));
        }
        self.b[i] = rhs;
        Ok(())
    }

    /// The coefficient of `var` in a user row.
    pub fn coefficient(&self, row: RowId, var: VarId) -> Result<f64, MiqpError> {
        let (i, j) = (self.check_row(row)?, self.check_var(var)?);
        let at = entry(&self.a, i, j).ok_or(MiqpError::NoEntry(row, var))?;
        Ok(self.a.nzval[at])
    }

    /// Sets the coefficient of `var` in a user row. The entry must be structural: `var` was
    /// among the row's terms when it was added (with `0.0` if it was to be filled later).
    pub fn set_coefficient(&mut self, row: RowId, var: VarId, value: f64) -> Result<(), MiqpError> {
        let (i, j) = (self.check_row(row)?, self.check_var(var)?);
        if !value.is_finite() {
            return Err(MiqpError::NotFinite("a row coefficient"));
        }
        let at = entry(&self.a, i, j).ok_or(MiqpError::NoEntry(row, var))?;
        let at_t = entry(&self.a_rows, j, i).ok_or(MiqpError::NoEntry(row, var))?;
        self.a.nzval[at] = value;
        self.a_rows.nzval[at_t] = value;
        Ok(())
    }

    /// The linear cost of a variable.
    pub fn linear_cost(&self, var: VarId) -> Result<f64, MiqpError> {
        self.check_var(var).map(|j| self.q[j])
    }

    /// Sets the linear cost of a variable (replacing, not adding).
    pub fn set_linear_cost(&mut self, var: VarId, coef: f64) -> Result<(), MiqpError> {
        let j = self.check_var(var)?;
        if !coef.is_finite() {
            return Err(MiqpError::NotFinite("a linear cost"));
        }
        self.q[j] = coef;
        Ok(())
    }

    /// `1/2 x'Px + q'x`.
    ///
    /// # Panics
    /// If `x.len() != self.num_vars()`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        assert_eq!(x.len(), self.num_vars(), "point of the wrong dimension");
        let mut value: f64 = self.q.iter().zip(x).map(|(qj, xj)| qj * xj).sum();
        for (j, &xj) in x.iter().enumerate() {
            for (i, pij) in column(&self.p, j) {
                let weight = if i == j { 0.5 } else { 1.0 };
                value += weight * pij * x[i] * xj;
            }
        }
        value
    }

    /// How far `x` is from feasibility, in absolute terms.
    ///
    /// # Panics
    /// If `x.len() != self.num_vars()`.
    pub fn violation(&self, x: &[f64]) -> Violation {
        assert_eq!(x.len(), self.num_vars(), "point of the wrong dimension");
        let mut rows = 0.0_f64;
        for (i, &bi) in self.b.iter().enumerate() {
            let activity: f64 = self.row(i).map(|(j, aij)| aij * x[j]).sum();
            let excess = activity - bi;
            rows = rows.max(if i < self.n_eq { excess.abs() } else { excess });
        }
        let integrality = self
            .binaries()
            .map(|j| (x[j] - x[j].round()).abs())
            .fold(0.0, f64::max);
        Violation { rows, integrality }
    }

    /// The columns of the binary variables, in order.
    pub(crate) fn binaries(&self) -> impl Iterator<Item = usize> + '_ {
        self.kinds
            .iter()
            .enumerate()
            .filter(|(_, k)| **k == VarKind::Binary)
            .map(|(j, _)| j)
    }

    /// The rows `(x_j <= ub, -x_j <= -lb)` of variable `j`.
    pub(crate) fn bound_rows(&self, j: usize) -> (usize, usize) {
        let ub_row = self.n_eq + self.n_le + 2 * j;
        (ub_row, ub_row + 1)
    }

    /// Copies the data (`q`, `b`, the values of `A`) from a problem of the same structure
    /// (dimensions, kinds, `P`, the pattern of `A`); returns false, changing nothing, if the
    /// structure differs.
    pub(crate) fn copy_data_from(&mut self, other: &Miqp) -> bool {
        let same = self.n_eq == other.n_eq
            && self.n_le == other.n_le
            && self.kinds == other.kinds
            && self.p == other.p
            && self.a.is_equal_sparsity(&other.a);
        if same {
            self.q.copy_from_slice(&other.q);
            self.b.copy_from_slice(&other.b);
            self.a.nzval.copy_from_slice(&other.a.nzval);
            self.a_rows.nzval.copy_from_slice(&other.a_rows.nzval);
        }
        same
    }

    /// Copies the data of a problem known to have this structure (a clone of it, changed by
    /// data only since).
    pub(crate) fn copy_data_unchecked(&mut self, other: &Miqp) {
        self.q.copy_from_slice(&other.q);
        self.b.copy_from_slice(&other.b);
        self.a.nzval.copy_from_slice(&other.a.nzval);
        self.a_rows.nzval.copy_from_slice(&other.a_rows.nzval);
    }

    pub(crate) fn write_bounds(&mut self, j: usize, lb: f64, ub: f64) {
        let (ub_row, lb_row) = self.bound_rows(j);
        self.b[ub_row] = ub;
        self.b[lb_row] = -lb;
    }

    fn check_var(&self, var: VarId) -> Result<usize, MiqpError> {
        if var.0 < self.num_vars() {
            Ok(var.0)
        } else {
            Err(MiqpError::UnknownVar(var))
        }
    }

    fn check_binary(&self, var: VarId) -> Result<usize, MiqpError> {
        let j = self.check_var(var)?;
        match self.kinds[j] {
            VarKind::Binary => Ok(j),
            VarKind::Continuous => Err(MiqpError::NotBinary(var)),
        }
    }

    fn check_row(&self, row: RowId) -> Result<usize, MiqpError> {
        match row.sense {
            Sense::Eq if row.k < self.n_eq => Ok(row.k),
            Sense::Le if row.k < self.n_le => Ok(self.n_eq + row.k),
            _ => Err(MiqpError::UnknownRow(row)),
        }
    }

    /// The stored entries `(column, value)` of row `i` of `A`.
    pub(crate) fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        column(&self.a_rows, i)
    }
}

/// The position in `m.nzval` of the structural entry `(i, j)`, if there is one.
fn entry(m: &CscMatrix<f64>, i: usize, j: usize) -> Option<usize> {
    let start = m.colptr[j];
    m.rowval[start..m.colptr[j + 1]]
        .binary_search(&i)
        .ok()
        .map(|k| start + k)
}

/// The stored entries `(row, value)` of column `j`.
pub(crate) fn column(m: &CscMatrix<f64>, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
    let range = m.colptr[j]..m.colptr[j + 1];
    m.rowval[range.clone()]
        .iter()
        .copied()
        .zip(m.nzval[range].iter().copied())
}
