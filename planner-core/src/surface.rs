//! The searchable surface of a compound object of interest (paper sec 3, compound objects:
//! a union of cuboids; docs/design.md §18).
//!
//! A point of face `d` of one part is *exposed* when the points just outside it along the
//! face's outward normal lie in no part: a face, or the part of a face, against another part
//! is inside the object and is not searched. Two parts whose faces lie flush in one plane
//! share that surface, which is counted once, on the earlier part.
//!
//! The exposed surface of face `d` of part `j` is its rectangle less the rectangles where
//! another part covers it (or an earlier part's flush face already counts it). It is cut
//! along the edges of those rectangles into a grid, and the exposed cells are merged back
//! into rectangles: strips along `u` in each row of the grid, then equal strips of
//! consecutive rows. Each rectangle is given as a box of part `j` (the part cut to the
//! rectangle across the face, its whole depth along it) whose face `d` is that rectangle:
//! zones, routes and the judge then see it as the face of a cuboid (a [`Piece`]).

use heapless::Vec;

use crate::geometry::{Cuboid, FaceDir};
use crate::limits::{MAX_FACES, MAX_FACE_RECTS, MAX_OBJECTS, MAX_OBSTACLE_PARTS};

/// Closer than this, metres, two coordinates are one: parts written to touch touch.
const EPS_M: f64 = 1e-9;

/// Edges of the grid along one in-plane axis: the face's two and two per other part.
const MAX_EDGES: usize = 2 + 2 * MAX_OBSTACLE_PARTS;

/// A rectangle across a face: `[u0, u1] x [v0, v1]` along the face's plane axes.
type Rect = [f64; 4];

/// One piece of an object's searchable surface: a box of one part whose faces `faces` are
/// exposed whole (docs/design.md §18).
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// The index of the part the piece lies on.
    pub part: usize,
    /// The part, cut across each face in `faces` to its exposed rectangle.
    pub cuboid: Cuboid,
    /// The faces of `cuboid` searched: exposed, and asked for.
    pub faces: Vec<FaceDir, MAX_FACES>,
}

/// A capacity the surface does not fit: its name and value, as [`crate::limits`] has it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Full {
    /// The constant's name.
    pub limit: &'static str,
    /// Its value.
    pub max: usize,
}

/// The pieces of the surface of the union of `parts` that face one of `faces`, part by part:
/// first a piece of each part's faces exposed whole (the part itself), then one per exposed
/// rectangle of each face exposed in part. A face covered whole gives nothing. One part
/// alone gives one piece, itself with every face of `faces`.
pub fn pieces(parts: &[Cuboid], faces: &[FaceDir]) -> Result<Vec<Piece, MAX_OBJECTS>, Full> {
    let full = Full {
        limit: "MAX_OBJECTS",
        max: MAX_OBJECTS,
    };
    let mut out = Vec::new();
    for (j, part) in parts.iter().enumerate() {
        let mut whole: Vec<FaceDir, MAX_FACES> = Vec::new();
        let mut cut: Vec<Piece, MAX_OBJECTS> = Vec::new();
        for &dir in faces {
            let rects = exposed(parts, j, dir)?;
            if rects.len() == 1 && rects[0] == *part {
                // Cannot fail: no more faces than `faces`.
                let _ = whole.push(dir);
                continue;
            }
            for cuboid in rects {
                let mut one = Vec::new();
                let _ = one.push(dir);
                cut.push(Piece {
                    part: j,
                    cuboid,
                    faces: one,
                })
                .map_err(|_| full)?;
            }
        }
        if !whole.is_empty() {
            out.push(Piece {
                part: j,
                cuboid: *part,
                faces: whole,
            })
            .map_err(|_| full)?;
        }
        for piece in cut {
            out.push(piece).map_err(|_| full)?;
        }
    }
    Ok(out)
}

/// The exposed rectangles of face `dir` of part `j` of `parts`, each as part `j` cut to it.
pub fn exposed(
    parts: &[Cuboid],
    j: usize,
    dir: FaceDir,
) -> Result<Vec<Cuboid, MAX_FACE_RECTS>, Full> {
    let part = parts[j];
    let a = dir.axis().index();
    let (u, v) = dir.plane_axes();
    let (u, v) = (u.index(), v.index());
    let plane = part.plane(dir);
    let face: Rect = [part.min[u], part.max[u], part.min[v], part.max[v]];
    let mut covers: Vec<Rect, MAX_OBSTACLE_PARTS> = Vec::new();
    for (k, other) in parts.iter().enumerate().filter(|&(k, _)| k != j) {
        // `other` holds the points just outside the face, or its flush face counts them.
        let outside = if dir.sign() > 0.0 {
            other.min[a] <= plane + EPS_M && other.max[a] > plane + EPS_M
        } else {
            other.max[a] >= plane - EPS_M && other.min[a] < plane - EPS_M
        };
        let flush = k < j && (other.plane(dir) - plane).abs() <= EPS_M;
        if !(outside || flush) {
            continue;
        }
        let r = [
            other.min[u].max(face[0]),
            other.max[u].min(face[1]),
            other.min[v].max(face[2]),
            other.max[v].min(face[3]),
        ];
        if r[1] - r[0] > EPS_M && r[3] - r[2] > EPS_M {
            // Cannot fail: at most one per other part.
            let _ = covers.push(r);
        }
    }
    let us = edges(face[0], face[1], covers.iter().map(|r| [r[0], r[1]]));
    let vs = edges(face[2], face[3], covers.iter().map(|r| [r[2], r[3]]));
    let hidden = |iu: usize, iv: usize| {
        let (cu, cv) = ((us[iu] + us[iu + 1]) / 2.0, (vs[iv] + vs[iv + 1]) / 2.0);
        covers
            .iter()
            .any(|r| r[0] < cu && cu < r[1] && r[2] < cv && cv < r[3])
    };
    // Strips of exposed cells along u in each row, merged with the open rectangle of the
    // same strip one row down.
    let full = Full {
        limit: "MAX_FACE_RECTS",
        max: MAX_FACE_RECTS,
    };
    let mut done: Vec<Rect, MAX_FACE_RECTS> = Vec::new();
    let mut open: Vec<Rect, MAX_FACE_RECTS> = Vec::new();
    for iv in 0..vs.len() - 1 {
        let mut row: Vec<Rect, MAX_FACE_RECTS> = Vec::new();
        let mut iu = 0;
        while iu < us.len() - 1 {
            if hidden(iu, iv) {
                iu += 1;
                continue;
            }
            let from = iu;
            while iu < us.len() - 1 && !hidden(iu, iv) {
                iu += 1;
            }
            let (u0, u1) = (us[from], us[iu]);
            let r = match open.iter().position(|o| o[0] == u0 && o[1] == u1) {
                Some(k) => [u0, u1, open.swap_remove(k)[2], vs[iv + 1]],
                None => [u0, u1, vs[iv], vs[iv + 1]],
            };
            row.push(r).map_err(|_| full)?;
        }
        for r in open {
            done.push(r).map_err(|_| full)?;
        }
        open = row;
    }
    for r in open {
        done.push(r).map_err(|_| full)?;
    }
    Ok(done
        .iter()
        .map(|r| {
            let mut c = part;
            (c.min[u], c.max[u], c.min[v], c.max[v]) = (r[0], r[1], r[2], r[3]);
            c
        })
        .collect())
}

/// The grid's edges on `[lo, hi]`: its ends and every cover's, sorted, one of each.
fn edges(lo: f64, hi: f64, covers: impl Iterator<Item = [f64; 2]>) -> Vec<f64, MAX_EDGES> {
    let mut e: Vec<f64, MAX_EDGES> = Vec::new();
    let _ = e.push(lo);
    let _ = e.push(hi);
    for [a, b] in covers {
        // Cannot fail: two per cover, within MAX_EDGES.
        let _ = e.push(a);
        let _ = e.push(b);
    }
    e.sort_unstable_by(f64::total_cmp);
    let mut out: Vec<f64, MAX_EDGES> = Vec::new();
    for x in e {
        if out.last().is_none_or(|&l| x - l > EPS_M) {
            let _ = out.push(x);
        }
    }
    // The far end is `hi` itself, not a cover edge within EPS_M of it.
    if let Some(last) = out.last_mut() {
        *last = hi;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use proptest::prelude::*;

    fn cube(min: [f64; 3], max: [f64; 3]) -> Cuboid {
        Cuboid::new(Vector3::from(min), Vector3::from(max)).unwrap()
    }

    #[test]
    fn one_part_is_one_piece_with_every_face_asked_for() {
        let c = cube([0.0, 0.0, 0.0], [10.0, 20.0, 30.0]);
        let p = pieces(&[c], &[FaceDir::West, FaceDir::Top]).unwrap();
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].cuboid, c);
        assert_eq!(p[0].faces.as_slice(), [FaceDir::West, FaceDir::Top]);
    }

    /// An L of two boxes: the long bar's north face is half against the short one.
    #[test]
    fn an_l_of_two_boxes_searches_the_outer_half_of_the_face_it_shares() {
        let bar = cube([0.0, 0.0, 0.0], [30.0, 10.0, 20.0]);
        let wing = cube([0.0, 10.0, 0.0], [10.0, 30.0, 20.0]);
        let north = exposed(&[bar, wing], 0, FaceDir::North).unwrap();
        assert_eq!(
            north.as_slice(),
            [cube([10.0, 0.0, 0.0], [30.0, 10.0, 20.0])]
        );
        // The wing's south face lies on the bar whole.
        assert!(exposed(&[bar, wing], 1, FaceDir::South).unwrap().is_empty());
        let p = pieces(&[bar, wing], &[FaceDir::North, FaceDir::South]).unwrap();
        let faces: std::vec::Vec<_> = p.iter().map(|p| (p.part, p.faces.to_vec())).collect();
        assert_eq!(
            faces,
            [
                (0, vec![FaceDir::South]),
                (0, vec![FaceDir::North]),
                (1, vec![FaceDir::North])
            ]
        );
    }

    /// A box with integer corners in `[0, 6)`, at least one wide.
    fn integer_box() -> impl Strategy<Value = Cuboid> {
        ([0..5i32, 0..5, 0..5], [1..6i32, 1..6, 1..6]).prop_filter_map("empty", |(lo, w)| {
            let max = [lo[0] + w[0], lo[1] + w[1], lo[2] + w[2]];
            (max.iter().all(|&m| m <= 6))
                .then(|| cube(lo.map(f64::from), [max[0], max[1], max[2]].map(f64::from)))
        })
    }

    proptest! {
        /// Against a brute force on unit voxels: the rectangles of each direction cover each
        /// exposed unit face of the union once and nothing else.
        #[test]
        fn the_rectangles_are_the_exposed_unit_faces_of_the_voxels(
            parts in proptest::collection::vec(integer_box(), 1..=MAX_OBSTACLE_PARTS)
        ) {
            let inside = |p: [i32; 3]| {
                let c = p.map(|x| f64::from(x) + 0.5);
                parts.iter().any(|b| b.contains(&Vector3::from(c)))
            };
            for dir in FaceDir::ALL {
                let a = dir.axis().index();
                let step = dir.sign() as i32;
                let mut rects = std::vec::Vec::new();
                for j in 0..parts.len() {
                    rects.extend(exposed(&parts, j, dir).unwrap().iter().map(|c| c.face(dir)));
                }
                let mut area = 0.0;
                for x in -1..7 {
                    for y in -1..7 {
                        for z in -1..7 {
                            let p = [x, y, z];
                            let mut q = p;
                            q[a] += step;
                            let face_exposed = inside(p) && !inside(q);
                            // The centre of that unit face.
                            let mut centre = p.map(|c| f64::from(c) + 0.5);
                            centre[a] += 0.5 * dir.sign();
                            let covering = rects.iter().filter(|f| {
                                let (u, v) = dir.plane_axes();
                                let (u, v) = (u.index(), v.index());
                                (f.origin[a] - centre[a]).abs() < 1e-9
                                    && f.origin[u] < centre[u]
                                    && centre[u] < f.origin[u] + f.size_u
                                    && f.origin[v] < centre[v]
                                    && centre[v] < f.origin[v] + f.size_v
                            });
                            prop_assert_eq!(
                                covering.count(),
                                usize::from(face_exposed),
                                "{:?} at {:?}", dir, p
                            );
                            area += f64::from(u8::from(face_exposed));
                        }
                    }
                }
                let total: f64 = rects.iter().map(|f| f.area()).sum();
                prop_assert!((total - area).abs() < 1e-9, "{dir:?}: {total} against {area}");
            }
        }
    }
}
