//! Sparse mixed-integer quadratic programs in clarabel's standard form.
//!
//! A [`Miqp`] is
//!
//! ```text
//! minimise    1/2 x'Px + q'x
//! subject to  Ax + s = b,   s in {0}^n_eq x R+^(m - n_eq),
//!             x_j in {0, 1} for the binary variables j
//! ```
//!
//! with `P` (upper triangle) and `A` as clarabel [`CscMatrix`]es. The rows of `A` are, in
//! order: the equality rows, the inequality rows (`a'x <= b`), and two bound rows per
//! variable (`x_j <= ub_j`, then `-x_j <= -lb_j`). Every bound is finite and lives in `b`, so
//! branch-and-bound, fixing a binary, or switching an unused slot off all change data only:
//! the sparsity pattern is settled by [`MiqpBuilder::build`] and never changes afterwards.
//!
//! Variables and rows are addressed by [`VarId`] and [`RowId`], which only a builder hands
//! out. Structural entries are kept even when their value is zero, so a caller can reserve a
//! coefficient's place with `0.0` and fill it later with [`Miqp::set_coefficient`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT::{self, NonnegativeConeT, ZeroConeT};
use core::fmt;

/// A variable of a [`Miqp`] (its column in `P` and `A`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarId(pub(crate) usize);

impl VarId {
    /// The variable's column: its position in `q`, in the columns of `P` and `A`, and in a
    /// solution vector.
    pub fn index(self) -> usize {
        self.0
    }
}

/// A user row (an equality or an inequality) of a [`Miqp`]; bound rows are addressed through
/// their variable instead.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RowId {
    sense: Sense,
    /// Position among the rows of the same sense, in the order they were added.
    k: usize,
}

/// The sense of a user row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Sense {
    /// `a'x = b`
    Eq,
    /// `a'x <= b`
    Le,
}

/// The domain of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarKind {
    /// A real variable between finite bounds.
    Continuous,
    /// A variable in {0, 1}; its relaxation is the interval [0, 1].
    Binary,
}

/// Why a problem could not be built or changed.
#[derive(Clone, Debug, PartialEq)]
pub enum MiqpError {
    /// The problem has no variable.
    NoVariables,
    /// A [`VarId`] that does not belong to this problem (it came from another builder).
    UnknownVar(VarId),
    /// A [`RowId`] that does not belong to this problem.
    UnknownRow(RowId),
    /// A coefficient, right-hand side, cost or bound is NaN or infinite; the text names which.
    NotFinite(&'static str),
    /// A continuous variable with `lb > ub`.
    InvalidBounds(VarId),
    /// A binary operation on a continuous variable.
    NotBinary(VarId),
    /// A continuous-bound operation on a binary variable (use `fix_binary`).
    NotContinuous(VarId),
    /// A name that is not `[A-Za-z_][A-Za-z0-9_]*`, or is an LP keyword (`end`, `free`, `inf`,
    /// ...) or `e<digits>`: kept that strict so that every LP reader accepts it.
    InvalidName(VarId),
    /// Two variables with the same name (a default name `x<j>` counts too).
    DuplicateName(VarId),
    /// The variable has no structural entry in the row (it was not among the row's terms).
    NoEntry(RowId, VarId),
}

impl fmt::Display for MiqpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MiqpError::NoVariables => write!(f, "the problem has no variable"),
            MiqpError::UnknownVar(v) => write!(f, "variable {} is not in this problem", v.0),
            MiqpError::UnknownRow(r) => write!(f, "row {r:?} is not in this problem"),
            MiqpError::NotFinite(what) => write!(f, "{what} is not finite"),
            MiqpError::InvalidBounds(v) => write!(f, "variable {} has lb > ub", v.0),
            MiqpError::NotBinary(v) => write!(f, "variable {} is not binary", v.0),
            MiqpError::NotContinuous(v) => write!(f, "variable {} is not continuous", v.0),
            MiqpError::InvalidName(v) => write!(f, "variable {} has an invalid name", v.0),
            MiqpError::DuplicateName(v) => write!(f, "variable {} repeats a name", v.0),
            MiqpError::NoEntry(r, v) => write!(f, "row {r:?} has no entry for variable {}", v.0),
        }
    }
}

impl std::error::Error for MiqpError {}

/// How to declare a variable: its kind, bounds and optional name.
#[derive(Clone, Debug, PartialEq)]
pub struct VarSpec {
    kind: VarKind,
    lb: f64,
    ub: f64,
    name: Option<String>,
}

impl VarSpec {
    /// A continuous variable in `[lb, ub]` (both finite, checked by [`MiqpBuilder::build`]).
    pub fn continuous(lb: f64, ub: f64) -> Self {
        Self {
            kind: VarKind::Continuous,
            lb,
            ub,
            name: None,
        }
    }

    /// A binary variable.
    pub fn binary() -> Self {
        Self {
            kind: VarKind::Binary,
            lb: 0.0,
            ub: 1.0,
            name: None,
        }
    }

    /// Names the variable (used by the LP writer); the default is `x<index>`.
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = Some(name.into());
        self
    }
}

/// Collects variables, rows and costs, then lays them out as a [`Miqp`].
///
/// Repeated entries (the same variable twice in a row, or the same product twice in the
/// objective) are added up. Every entry mentioned is a structural entry of the result, even
/// if its value is zero.
#[derive(Clone, Debug, Default)]
pub struct MiqpBuilder {
    vars: Vec<VarSpec>,
    eq: RowSet,
    le: RowSet,
    linear: Vec<(VarId, f64)>,
    quadratic: Vec<(VarId, VarId, f64)>,
}

/// The rows of one sense: triplets (position among these rows, variable, value) and
/// right-hand sides.
#[derive(Clone, Debug, Default)]
struct RowSet {
    entries: Vec<(usize, VarId, f64)>,
    rhs: Vec<f64>,
}

impl RowSet {
    fn add(&mut self, terms: &[(VarId, f64)], rhs: f64) -> usize {
        let k = self.rhs.len();
        self.entries.extend(terms.iter().map(|&(v, a)| (k, v, a)));
        self.rhs.push(rhs);
        k
    }
}

impl MiqpBuilder {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a variable.
    pub fn add_var(&mut self, spec: VarSpec) -> VarId {
        self.vars.push(spec);
        VarId(self.vars.len() - 1)
    }

    /// Adds the row `sum a_j x_j = rhs` from `(variable, a_j)` pairs.
    pub fn add_eq(&mut self, terms: &[(VarId, f64)], rhs: f64) -> RowId {
        RowId {
            sense: Sense::Eq,
            k: self.eq.add(terms, rhs),
        }
    }

    /// Adds the row `sum a_j x_j <= rhs` from `(variable, a_j)` pairs.
    pub fn add_le(&mut self, terms: &[(VarId, f64)], rhs: f64) -> RowId {
        RowId {
            sense: Sense::Le,
            k: self.le.add(terms, rhs),
        }
    }

    /// Adds `coef * x_var` to the objective.
    pub fn add_linear_cost(&mut self, var: VarId, coef: f64) {
        self.linear.push((var, coef));
    }

    /// Adds `coef * x_i * x_j` to the objective (`coef * x_i^2` when `i == j`).
    ///
    /// The problem must stay convex: clarabel's relaxations fail on an indefinite `P`.
    pub fn add_quadratic_cost(&mut self, i: VarId, j: VarId, coef: f64) {
        self.quadratic.push((i, j, coef));
    }

    /// Checks everything and lays the problem out in standard form.
    pub fn build(self) -> Result<Miqp, MiqpError> {
        let n = self.vars.len();
        if n == 0 {
            return Err(MiqpError::NoVariables);
        }
        let known = |v: VarId| {
            if v.0 < n {
                Ok(v.0)
            } else {
                Err(MiqpError::UnknownVar(v))
            }
        };
        let finite = |x: f64, what| {
            if x.is_finite() {
                Ok(x)
            } else {
                Err(MiqpError::NotFinite(what))
            }
        };

        let names = self.names()?;
        let mut kinds = Vec::with_capacity(n);
        for (j, spec) in self.vars.iter().enumerate() {
            finite(spec.lb, "a lower bound")?;
            finite(spec.ub, "an upper bound")?;
            if spec.lb > spec.ub {
                return Err(MiqpError::InvalidBounds(VarId(j)));
            }
            kinds.push(spec.kind);
        }

        let mut q = vec![0.0; n];
        for &(v, c) in &self.linear {
            q[known(v)?] += finite(c, "a linear cost")?;
        }

        // P: coef x_i x_j with i != j is P_ij = P_ji = coef; coef x_i^2 is P_ii = 2 coef.
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        for &(vi, vj, c) in &self.quadratic {
            let (i, j) = (known(vi)?, known(vj)?);
            let c = finite(c, "a quadratic cost")?;
            pi.push(i.min(j));
            pj.push(i.max(j));
            pv.push(if i == j { 2.0 * c } else { c });
        }
        let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);

        let (n_eq, n_le) = (self.eq.rhs.len(), self.le.rhs.len());
        let m = n_eq + n_le + 2 * n;
        let mut b = Vec::with_capacity(m);
        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        for (offset, rows) in [(0, &self.eq), (n_eq, &self.le)] {
            for &(k, v, a) in &rows.entries {
                ai.push(offset + k);
                aj.push(known(v)?);
                av.push(finite(a, "a row coefficient")?);
            }
            for &r in &rows.rhs {
                b.push(finite(r, "a right-hand side")?);
            }
        }
        for (j, spec) in self.vars.iter().enumerate() {
            let ub_row = n_eq + n_le + 2 * j;
            ai.extend([ub_row, ub_row + 1]);
            aj.extend([j, j]);
            av.extend([1.0, -1.0]);
            b.extend([spec.ub, -spec.lb]);
        }
        let a_rows = CscMatrix::new_from_triplets(n, m, aj.clone(), ai.clone(), av.clone());
        let a = CscMatrix::new_from_triplets(m, n, ai, aj, av);

        Ok(Miqp {
            p,
            q,
            a,
            a_rows,
            b,
            n_eq,
            n_le,
            kinds,
            names,
        })
    }

    /// The final names: given ones, or `x<j>`; all valid and distinct.
    fn names(&self) -> Result<Vec<String>, MiqpError> {
        let names: Vec<String> = self
            .vars
            .iter()
            .enumerate()
            .map(|(j, s)| s.name.clone().unwrap_or_else(|| format!("x{j}")))
            .collect();
        let mut sorted: Vec<(&str, usize)> = names
            .iter()
            .enumerate()
            .map(|(j, s)| (s.as_str(), j))
            .collect();
        sorted.sort_unstable();
        for (name, j) in &sorted {
            if !is_valid_name(name) {
                return Err(MiqpError::InvalidName(VarId(*j)));
            }
        }
        if let Some(w) = sorted.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(MiqpError::DuplicateName(VarId(w[0].1.max(w[1].1))));
        }
        Ok(names)
    }
}

/// Words an LP reader may take for a keyword (section heads, `free`, infinity), compared
/// without case.
const LP_KEYWORDS: [&str; 26] = [
    "minimize", "minimise", "minimum", "min", "maximize", "maximise", "maximum", "max", "subject",
    "such", "st", "bounds", "bound", "binaries", "binary", "bin", "generals", "general", "gen",
    "semis", "semi", "sos", "end", "free", "inf", "infinity",
];

/// `[A-Za-z_][A-Za-z0-9_]*`, and neither an LP keyword nor `e` followed by digits only (read
/// as an exponent).
fn is_valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    let well_formed = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    let bytes = name.as_bytes();
    let exponent = bytes.first().is_some_and(|c| c.eq_ignore_ascii_case(&b'e'))
        && bytes[1..].iter().all(u8::is_ascii_digit);
    well_formed && !exponent && !LP_KEYWORDS.iter().any(|k| k.eq_ignore_ascii_case(name))
}

/// How far a point is from satisfying a [`Miqp`]; see [`Miqp::violation`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// The largest absolute violation over all rows, bound rows included: `|a'x - b|` for an
    /// equality, `max(0, a'x - b)` for an inequality.
    pub rows: f64,
    /// The largest distance of a binary variable from {0, 1}.
    pub integrality: f64,
}

/// A sparse MIQP in clarabel's standard form; see the [module docs](self).
///
/// Made by [`MiqpBuilder::build`]. After that only data changes: right-hand sides, row
/// coefficients already in the pattern, linear costs, continuous bounds, binary fixings.
#[derive(Clone, Debug, PartialEq)]
pub struct Miqp {
    p: CscMatrix<f64>,
    pub(crate) q: Vec<f64>,
    a: CscMatrix<f64>,
    /// `A'` in CSC, that is `A` by rows, for row activities without a work vector.
    a_rows: CscMatrix<f64>,
    pub(crate) b: Vec<f64>,
    n_eq: usize,
    n_le: usize,
    kinds: Vec<VarKind>,
    names: Vec<String>,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// min x^2 + 2 x y - y + 3 z, x + y = 1, x - 2 z <= 0 (x twice: 0.5 + 0.5), y in [-1, 2]
    fn small() -> (Miqp, [VarId; 3], [RowId; 2]) {
        let mut b = MiqpBuilder::new();
        let x = b.add_var(VarSpec::continuous(0.0, 1.0));
        let y = b.add_var(VarSpec::continuous(-1.0, 2.0).named("y"));
        let z = b.add_var(VarSpec::binary());
        b.add_quadratic_cost(x, x, 1.0);
        b.add_quadratic_cost(y, x, 2.0);
        b.add_linear_cost(y, -1.0);
        b.add_linear_cost(z, 3.0);
        let le = b.add_le(&[(x, 0.5), (z, -2.0), (x, 0.5), (y, 0.0)], 0.0);
        let eq = b.add_eq(&[(x, 1.0), (y, 1.0)], 1.0);
        (b.build().expect("valid"), [x, y, z], [eq, le])
    }

    #[test]
    fn layout_objective_and_violation() {
        let (m, [x, y, z], [eq, le]) = small();
        assert_eq!(
            (m.num_vars(), m.num_eq(), m.num_le(), m.b().len()),
            (3, 1, 1, 8)
        );
        // The repeated x is summed, the zero for y kept: row 1 reads 1 x + 0 y - 2 z.
        assert_eq!(
            m.row(1).collect::<Vec<_>>(),
            [(0, 1.0), (1, 0.0), (2, -2.0)]
        );
        assert_eq!(m.b(), [1.0, 0.0, 1.0, 0.0, 2.0, 1.0, 1.0, 0.0]);
        assert_eq!((m.rhs(eq), m.rhs(le)), (Ok(1.0), Ok(0.0)));
        assert_eq!(
            (m.name(x), m.name(y), m.name(z)),
            (Ok("x0"), Ok("y"), Ok("x2"))
        );

        // x = 0.5, y = 0.5, z = 1: 0.25 + 0.5 - 0.5 + 3
        assert_eq!(m.objective(&[0.5, 0.5, 1.0]), 3.25);
        let ok = m.violation(&[0.5, 0.5, 1.0]);
        assert_eq!((ok.rows, ok.integrality), (0.0, 0.0));
        // x = 1.5 breaks its bound by 0.5 and the equality by 0.5+0.5; z = 0.25 is 0.25 off.
        let bad = m.violation(&[1.5, 0.5, 0.25]);
        assert_eq!((bad.rows, bad.integrality), (1.0, 0.25));
    }

    #[test]
    fn data_changes_keep_the_structure() {
        let (mut m, [x, y, z], [eq, _]) = small();
        let (p, a) = (m.p().clone(), m.a().clone());
        m.set_rhs(eq, 0.5).expect("row");
        m.set_linear_cost(x, 4.0).expect("var");
        m.set_bounds(y, -0.5, 0.5).expect("continuous");
        m.fix_binary(z, true).expect("binary");
        assert_eq!((m.rhs(eq), m.linear_cost(x)), (Ok(0.5), Ok(4.0)));
        assert_eq!(
            (m.bounds(y), m.bounds(z)),
            (Ok((-0.5, 0.5)), Ok((1.0, 1.0)))
        );
        m.unfix_binary(z).expect("binary");
        assert_eq!(m.bounds(z), Ok((0.0, 1.0)));
        assert_eq!(
            (m.p(), m.a().colptr.clone(), m.a().rowval.clone()),
            (&p, a.colptr, a.rowval)
        );
        m.set_coefficient(eq, y, -2.0).expect("structural");
        assert_eq!(m.coefficient(eq, y), Ok(-2.0));
        // x - 2 y = 0.5 at x = 0.5, y = 0 (and x - 2 z <= 0 at z = 1): the row copy used by
        // the checks follows.
        assert_eq!(m.violation(&[0.5, 0.0, 1.0]).rows, 0.0);
        assert_eq!(
            m.set_coefficient(eq, z, 1.0),
            Err(MiqpError::NoEntry(eq, z))
        );

        assert_eq!(m.set_bounds(z, 0.0, 1.0), Err(MiqpError::NotContinuous(z)));
        assert_eq!(m.fix_binary(x, true), Err(MiqpError::NotBinary(x)));
        assert_eq!(m.set_bounds(y, 1.0, 0.0), Err(MiqpError::InvalidBounds(y)));
        assert_eq!(
            m.set_rhs(eq, f64::INFINITY),
            Err(MiqpError::NotFinite("a right-hand side"))
        );
        let stranger = RowId {
            sense: Sense::Le,
            k: 5,
        };
        assert_eq!(
            m.set_rhs(stranger, 0.0),
            Err(MiqpError::UnknownRow(stranger))
        );
        assert_eq!(m.kind(VarId(3)), Err(MiqpError::UnknownVar(VarId(3))));
    }

    #[test]
    fn build_rejects_bad_input() {
        let one = |spec: VarSpec| {
            let mut b = MiqpBuilder::new();
            b.add_var(spec);
            b
        };
        assert_eq!(MiqpBuilder::new().build(), Err(MiqpError::NoVariables));
        assert_eq!(
            one(VarSpec::continuous(0.0, f64::INFINITY)).build(),
            Err(MiqpError::NotFinite("an upper bound"))
        );
        assert_eq!(
            one(VarSpec::continuous(1.0, 0.0)).build(),
            Err(MiqpError::InvalidBounds(VarId(0)))
        );
        for name in [
            "", "2x", "a b", "x-y", "é", "End", "free", "INF", "e", "E12",
        ] {
            assert_eq!(
                one(VarSpec::binary().named(name)).build(),
                Err(MiqpError::InvalidName(VarId(0))),
                "{name:?}"
            );
        }
        let mut b = one(VarSpec::binary().named("x1"));
        b.add_var(VarSpec::binary());
        assert_eq!(b.build(), Err(MiqpError::DuplicateName(VarId(1))));

        let mut b = one(VarSpec::binary());
        b.add_le(&[(VarId(1), 1.0)], 0.0);
        assert_eq!(b.build(), Err(MiqpError::UnknownVar(VarId(1))));
        let mut b = one(VarSpec::binary());
        b.add_eq(&[(VarId(0), f64::NAN)], 0.0);
        assert_eq!(b.build(), Err(MiqpError::NotFinite("a row coefficient")));
    }
}
