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
//!
//! # Files
//! - this one: the handles ([`VarId`], [`RowId`], [`VarKind`]) and [`MiqpError`];
//! - `builder`: [`VarSpec`] and [`MiqpBuilder`], which checks a problem and lays it out;
//! - `problem`: the laid-out [`Miqp`], its data changes and the checks of a point
//!   ([`Miqp::objective`], [`Miqp::violation`]).
//!
//! [`CscMatrix`]: clarabel::algebra::CscMatrix

mod builder;
mod problem;

pub use builder::{MiqpBuilder, VarSpec};
pub(crate) use problem::column;
pub use problem::{Miqp, Violation};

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
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MiqpError {
    /// The problem has no variable.
    #[error("the problem has no variable")]
    NoVariables,
    /// A [`VarId`] that does not belong to this problem (it came from another builder).
    #[error("variable {} is not in this problem", .0.index())]
    UnknownVar(VarId),
    /// A [`RowId`] that does not belong to this problem.
    #[error("row {0:?} is not in this problem")]
    UnknownRow(RowId),
    /// A coefficient, right-hand side, cost or bound is NaN or infinite; the text names which.
    #[error("{0} is not finite")]
    NotFinite(&'static str),
    /// A continuous variable with `lb > ub`.
    #[error("variable {} has lb > ub", .0.index())]
    InvalidBounds(VarId),
    /// A binary operation on a continuous variable.
    #[error("variable {} is not binary", .0.index())]
    NotBinary(VarId),
    /// A continuous-bound operation on a binary variable (use `fix_binary`).
    #[error("variable {} is not continuous", .0.index())]
    NotContinuous(VarId),
    /// A name that is not `[A-Za-z_][A-Za-z0-9_]*`, or is an LP keyword (`end`, `free`, `inf`,
    /// ...) or `e<digits>`: kept that strict so that every LP reader accepts it.
    #[error("variable {} has an invalid name", .0.index())]
    InvalidName(VarId),
    /// Two variables with the same name (a default name `x<j>` counts too).
    #[error("variable {} repeats a name", .0.index())]
    DuplicateName(VarId),
    /// The variable has no structural entry in the row (it was not among the row's terms).
    #[error("row {:?} has no entry for variable {}", .0, .1.index())]
    NoEntry(RowId, VarId),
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
