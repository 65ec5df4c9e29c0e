//! Declaring a problem: [`VarSpec`]s, rows and costs collected by a [`MiqpBuilder`], checked
//! and laid out in standard form by [`MiqpBuilder::build`].

use super::{Miqp, MiqpError, RowId, Sense, VarId, VarKind};
use clarabel::algebra::CscMatrix;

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
