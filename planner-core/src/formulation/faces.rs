//! The big-M rows of Program P2 over the six faces of a cuboid, written once for the window
//! and the reference:
//!
//! - inside a region across face `l` (eqs S_1 and G_1): `alpha_l' p_t + m x <= rhs`, which
//!   with `m = M - b_l`, `rhs = M` reads `alpha_l' p_t <= b_l + (M - b_l)(1 - x)`, and the
//!   visit binary on only when all six hold (eqs S_2 and G_2, [`add_visit`]);
//! - outside an obstacle across face `l` (eq O_1): `-alpha_l' p_t + m x <= rhs`, and at least
//!   one face per step (eq O_2, [`add_any_face`], or the window's exactly one,
//!   [`add_one_face`]).
//!
//! Faces are in [`FaceDir::ALL`] order; `alpha_l' p` is one axis of `p` with the face's sign.
//! The `M` of a row is its caller's: fixed over the world box (the reference at build), or
//! the smallest valid over a presolve's box, set per problem with [`FaceRow::set`].

use crate::geometry::{Cuboid, FaceDir, HalfSpace};
use crate::miqp::{Miqp, MiqpBuilder, MiqpError, RowId, VarId, VarSpec};

/// A big-M row over one face and the binary it holds: `± alpha_l' p + m x <= rhs`, whose `m`
/// and right-hand side may be set per problem.
#[derive(Debug, Clone, Copy)]
pub struct FaceRow {
    /// The row.
    pub row: RowId,
    /// The binary `x` whose coefficient is `m`.
    pub binary: VarId,
}

impl FaceRow {
    /// Sets the row to `± alpha' p + m x <= rhs`.
    pub fn set(&self, miqp: &mut Miqp, m: f64, rhs: f64) -> Result<(), MiqpError> {
        self.set_m(miqp, m)?;
        miqp.set_rhs(self.row, rhs)
    }

    /// Sets the binary's coefficient `m` alone.
    pub fn set_m(&self, miqp: &mut Miqp, m: f64) -> Result<(), MiqpError> {
        miqp.set_coefficient(self.row, self.binary, m)
    }
}

/// The six face binaries of one step, named `{prefix}_{face}`.
pub fn face_binaries(b: &mut MiqpBuilder, prefix: &str) -> [VarId; 6] {
    FaceDir::ALL.map(|f| b.add_var(VarSpec::binary().named(format!("{prefix}_{}", f.name()))))
}

/// The row of eq S_1 (G_1) for face `f` at the position `pt`: `alpha_f' p + m x <= rhs`.
pub fn inside_row(
    b: &mut MiqpBuilder,
    f: FaceDir,
    pt: &[VarId; 3],
    x: VarId,
    m: f64,
    rhs: f64,
) -> FaceRow {
    face_row(b, f.sign(), f, pt, x, m, rhs)
}

/// The row of eq O_1 for face `f` at the position `pt`: `-alpha_f' p + m x <= rhs`.
pub fn outside_row(
    b: &mut MiqpBuilder,
    f: FaceDir,
    pt: &[VarId; 3],
    x: VarId,
    m: f64,
    rhs: f64,
) -> FaceRow {
    face_row(b, -f.sign(), f, pt, x, m, rhs)
}

/// `side p_axis(f) + m x <= rhs`: the half-space row of face `f`, relaxed by `x`.
fn face_row(
    b: &mut MiqpBuilder,
    side: f64,
    f: FaceDir,
    pt: &[VarId; 3],
    x: VarId,
    m: f64,
    rhs: f64,
) -> FaceRow {
    let row = b.add_le(&[(pt[f.axis().index()], side), (x, m)], rhs);
    FaceRow { row, binary: x }
}

/// The row of eq O_1 at a position that is data (the window's `p_0`): the binary alone,
/// `0 x <= 0`, with `alpha' p_0` folded into the right-hand side when it is set.
pub fn outside_row_of_data(b: &mut MiqpBuilder, x: VarId) -> FaceRow {
    let row = b.add_le(&[(x, 0.0)], 0.0);
    FaceRow { row, binary: x }
}

/// The smallest valid `M` of an O_1 row over the box `bx`: the most any point of it lies short
/// of face `h`, `max (b - alpha' p)`, at least zero.
pub fn outside_m(h: &HalfSpace, bx: &Cuboid) -> f64 {
    (h.offset - h.min_over(bx)).max(0.0)
}

/// Eq O_2 with `epsilon_l = 1` relaxing face `l`: `sum_l epsilon_l <= L - 1`, outside across
/// at least one face.
pub fn add_any_face(b: &mut MiqpBuilder, eps: &[VarId; 6]) -> RowId {
    let terms: Vec<(VarId, f64)> = eps.iter().map(|&x| (x, 1.0)).collect();
    b.add_le(&terms, 5.0)
}

/// Eq O_2 written with `a_l = 1 - epsilon_l`, exactly one face on: `sum_l a_l = 1` (the
/// window's form, see [`crate::window`]; its right-hand side `0` switches a slot off).
pub fn add_one_face(b: &mut MiqpBuilder, a: &[VarId; 6]) -> RowId {
    let terms = a.map(|x| (x, 1.0));
    b.add_eq(&terms, 1.0)
}

/// The binaries and rows of a visit of `region` at one step, at the position `pt`: the face
/// binaries `z_l` (named `{faces}_{face}`), the visit binary `ztilde` (named `visit`);
/// eq S_1 (G_1) per face, `alpha_l' p + (M - b_l) z_l <= M` with `M` the largest `alpha_l' p`
/// over `world` (at least `b_l`); eq S_2 (G_2), `L ztilde - sum_l z_l <= 0`.
pub fn add_visit(
    b: &mut MiqpBuilder,
    region: &Cuboid,
    world: &Cuboid,
    pt: &[VarId; 3],
    faces: &str,
    visit: String,
) -> (VarId, [VarId; 6], [FaceRow; 6]) {
    let z = face_binaries(b, faces);
    let zt = b.add_var(VarSpec::binary().named(visit));
    let hs = region.half_spaces();
    let rows = core::array::from_fn(|l| {
        let h = &hs[l];
        let m = h.max_over(world).max(h.offset);
        inside_row(b, FaceDir::ALL[l], pt, z[l], m - h.offset, m)
    });
    let mut all_faces = vec![(zt, 6.0)];
    all_faces.extend(z.iter().map(|&x| (x, -1.0)));
    b.add_le(&all_faces, 0.0);
    (zt, z, rows)
}
