//! A [`Miqp`] in CPLEX LP format, for other solvers (SCIP, Gurobi, CPLEX, HiGHS) and for
//! reading by eye.
//!
//! [`Lp`] implements [`Display`](fmt::Display), so the text goes to any [`fmt::Write`]
//! (`write!(s, "{}", Lp::new(&miqp))`, `to_string()`) or [`std::io::Write`]
//! (`write!(file, "{}", Lp::new(&miqp))`).
//!
//! Layout, all of it deterministic:
//! - comment lines (`\`): the writer, the problem's title if given, and the objective offset
//!   if given (a constant the problem's objective has and the file's cannot state);
//! - `Minimize`, `obj:` with the linear terms, then the quadratic part as
//!   `[ 2 x ^2 + 2 x * y ] / 2` (the bracket holds `x'Px`: `P_jj x_j ^2` and `2 P_ij x_i * x_j`);
//! - `Subject To`, one constraint per user row of `A`, named `r<row of A>`;
//! - `Bounds` from the bound rows: `lb <= x <= ub`, or `x = v` when fixed;
//! - `Binaries` (when there are any), then `End`.
//!
//! Numbers are printed with `{}`, the shortest text that reads back to the same `f64` (never
//! an exponent, so no clash with LP's `e`); `-0` prints as `0`. Exact zeros are left out of the
//! objective and the rows (an expression with nothing left reads `0 <first variable>`). Lines
//! are broken between terms so as to stay within [`LINE_WIDTH`] characters where a term allows.

use crate::miqp::{column, Miqp, VarId, VarKind};
use core::fmt::{self, Write};

/// Lines are broken before a term that would take them past this many characters.
pub const LINE_WIDTH: usize = 80;

/// The LP text of a problem; see the [module docs](self).
#[derive(Clone, Copy, Debug)]
pub struct Lp<'a> {
    miqp: &'a Miqp,
    title: Option<&'a str>,
    objective_offset: Option<f64>,
}

impl<'a> Lp<'a> {
    /// The LP text of `miqp`.
    pub fn new(miqp: &'a Miqp) -> Self {
        Self {
            miqp,
            title: None,
            objective_offset: None,
        }
    }

    /// With a comment line saying what the problem is (one line: a line break in `title`
    /// is written as a space).
    pub fn titled(self, title: &'a str) -> Self {
        Self {
            title: Some(title),
            ..self
        }
    }

    /// With a comment line stating the constant that the problem's objective adds to the
    /// file's (the `objective_offset` of a window or of P2: the constant part of the
    /// path error, which an LP objective cannot hold).
    pub fn with_objective_offset(self, offset: f64) -> Self {
        Self {
            objective_offset: Some(offset),
            ..self
        }
    }

    fn name(&self, j: usize) -> &'a str {
        self.miqp.name(VarId(j)).unwrap_or_default()
    }

    /// Writes the nonzero `c x_j` of `terms`, the first without a `+`; true if it wrote any.
    fn linear(
        &self,
        out: &mut Lines<'_, '_>,
        terms: impl Iterator<Item = (usize, f64)>,
    ) -> Result<bool, fmt::Error> {
        let mut any = false;
        for (j, c) in terms.filter(|&(_, c)| c != 0.0) {
            out.term(format_args!("{} {}", Coef(c, any), self.name(j)))?;
            any = true;
        }
        Ok(any)
    }

    /// Writes `[ x'Px ] / 2`; true if `P` has a nonzero.
    fn quadratic(&self, out: &mut Lines<'_, '_>, after_linear: bool) -> Result<bool, fmt::Error> {
        let p = self.miqp.p();
        let mut first = true;
        for j in 0..p.n {
            for (i, pij) in column(p, j).filter(|&(_, v)| v != 0.0) {
                if first {
                    out.term(format_args!("{}", if after_linear { "+ [" } else { "[" }))?;
                }
                if i == j {
                    out.term(format_args!("{} {} ^2", Coef(pij, !first), self.name(j)))?;
                } else {
                    let (xi, xj) = (self.name(i), self.name(j));
                    out.term(format_args!("{} {xi} * {xj}", Coef(2.0 * pij, !first)))?;
                }
                first = false;
            }
        }
        if !first {
            out.term(format_args!("] / 2"))?;
        }
        Ok(!first)
    }

    /// The placeholder for an expression with no nonzero term.
    fn nothing(&self, out: &mut Lines<'_, '_>) -> fmt::Result {
        out.term(format_args!("0 {}", self.name(0)))
    }
}

impl fmt::Display for Lp<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.miqp;
        writeln!(f, "\\ written by planner-core")?;
        if let Some(title) = self.title {
            write!(f, "\\ ")?;
            for c in title.chars() {
                f.write_char(if c == '\n' || c == '\r' { ' ' } else { c })?;
            }
            writeln!(f)?;
        }
        if let Some(offset) = self.objective_offset {
            writeln!(
                f,
                "\\ objective offset: {}: the problem's objective is obj + this constant",
                Num(offset)
            )?;
        }
        writeln!(f, "Minimize")?;
        let mut out = Lines::start(f, format_args!(" obj:"))?;
        let linear = self.linear(&mut out, m.q().iter().copied().enumerate())?;
        if !self.quadratic(&mut out, linear)? && !linear {
            self.nothing(&mut out)?;
        }
        out.end()?;

        writeln!(f, "Subject To")?;
        for i in 0..m.num_eq() + m.num_le() {
            let mut out = Lines::start(f, format_args!(" r{i}:"))?;
            if !self.linear(&mut out, m.row(i))? {
                self.nothing(&mut out)?;
            }
            let sense = if i < m.num_eq() { "=" } else { "<=" };
            out.term(format_args!("{sense} {}", Num(m.b()[i])))?;
            out.end()?;
        }

        writeln!(f, "Bounds")?;
        for v in m.vars() {
            let (lb, ub) = m.bounds(v).map_err(|_| fmt::Error)?;
            let name = self.name(v.index());
            if lb == ub {
                writeln!(f, " {name} = {}", Num(lb))?;
            } else {
                writeln!(f, " {} <= {name} <= {}", Num(lb), Num(ub))?;
            }
        }

        let mut binaries = m
            .vars()
            .filter(|&v| m.kind(v) == Ok(VarKind::Binary))
            .peekable();
        if binaries.peek().is_some() {
            writeln!(f, "Binaries")?;
            let mut out = Lines::start(f, format_args!(""))?;
            for v in binaries {
                out.term(format_args!("{}", self.name(v.index())))?;
            }
            out.end()?;
        }
        writeln!(f, "End")
    }
}

/// A number as LP text: `{}` of `f64`, with `-0` as `0`.
struct Num(f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0 + 0.0)
    }
}

/// A coefficient and its sign: `- 3` or `+ 3`, or plain `3` when it opens an expression.
struct Coef(f64, bool);

impl fmt::Display for Coef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Coef(c, signed) = *self;
        match (c < 0.0, signed) {
            (true, _) => write!(f, "- {}", Num(-c)),
            (false, true) => write!(f, "+ {}", Num(c)),
            (false, false) => write!(f, "{}", Num(c)),
        }
    }
}

/// Writes a line of space-separated terms after a head, breaking it before [`LINE_WIDTH`].
struct Lines<'f, 'g> {
    f: &'f mut fmt::Formatter<'g>,
    /// Characters on the current line.
    len: usize,
    /// Whether the current line holds anything yet (head or term).
    used: bool,
    /// The term being written, measured before it is placed.
    term: String,
}

impl<'f, 'g> Lines<'f, 'g> {
    fn start(f: &'f mut fmt::Formatter<'g>, head: fmt::Arguments<'_>) -> Result<Self, fmt::Error> {
        let mut lines = Self {
            f,
            len: 0,
            used: false,
            term: String::new(),
        };
        lines.term.write_fmt(head)?;
        lines.f.write_str(&lines.term)?;
        lines.len = lines.term.len();
        lines.used = lines.len > 0;
        Ok(lines)
    }

    fn term(&mut self, text: fmt::Arguments<'_>) -> fmt::Result {
        self.term.clear();
        self.term.write_fmt(text)?;
        if self.used && self.len + 1 + self.term.len() > LINE_WIDTH {
            self.f.write_str("\n  ")?;
            self.len = 2;
        }
        write!(self.f, " {}", self.term)?;
        self.len += 1 + self.term.len();
        self.used = true;
        Ok(())
    }

    fn end(self) -> fmt::Result {
        self.f.write_char('\n')
    }
}
