//! Coverage of one face by the counted footprints, exact, with line of sight (the module
//! documentation of [`crate::judge`], docs/design.md §8 and §13).

use planner_core::camera::Camera;
use planner_core::geometry::{Cuboid, Face, Point};
use planner_core::visibility::{hidden_by, hull_meets_interior, point_box};
use planner_core::zones::footprint_on;

use super::{
    FaceVerdict, CAMERA_AXIS_TOLERANCE_DEG, COVERAGE_EPSILON, P_DETECT_TOLERANCE, SIGHT_DEPTH,
};
use crate::trajectory::Sample;

/// A footprint clipped to the face: `[u0, u1] x [v0, v1]` in face coordinates.
#[derive(Debug, Clone, Copy)]
struct Rect {
    u0: f64,
    u1: f64,
    v0: f64,
    v1: f64,
}

pub(super) fn judge_face(
    camera: &Camera,
    face: &Face,
    q: f64,
    samples: &[Sample],
    solids: &[Cuboid],
) -> FaceVerdict {
    let normal = face.dir.normal();
    let inward = -normal;
    let cos_tolerance = CAMERA_AXIS_TOLERANCE_DEG.to_radians().cos();
    let mut rects = Vec::new();
    let mut min_p: Option<f64> = None;
    let mut shots_used = 0;
    for s in samples {
        let Some(shot) = s.camera else { continue };
        let axis = shot.axis();
        let norm = axis.norm();
        if !(norm.is_finite() && norm > 0.0) || axis.dot(&inward) / norm < cos_tolerance {
            continue;
        }
        let p = s.position();
        let d = (p - face.origin).dot(&normal);
        if d.is_nan() || d <= 0.0 {
            continue;
        }
        let p_d = camera.p_detect(d);
        if p_d < q - P_DETECT_TOLERANCE {
            continue;
        }
        let (u, v, r) = footprint_on(face, camera, &p);
        let rect = Rect {
            u0: (u - r / 2.0).max(0.0),
            u1: (u + r / 2.0).min(face.size_u),
            v0: (v - r / 2.0).max(0.0),
            v1: (v + r / 2.0).min(face.size_v),
        };
        if rect.u1 > rect.u0 && rect.v1 > rect.v0 {
            let before = rects.len();
            in_view_pieces(face, &p, rect, solids, SIGHT_DEPTH, &mut rects);
            if rects.len() > before {
                min_p = Some(min_p.map_or(p_d, |m| m.min(p_d)));
                shots_used += 1;
            }
        }
    }
    let (covered, gap) = union_area(&rects, face.size_u, face.size_v);
    let area = face.area();
    let covered_fraction = (covered / area).clamp(0.0, 1.0);
    FaceVerdict {
        face: face.dir,
        covered_fraction,
        uncovered_area_m2: (area - covered).max(0.0),
        searched: covered_fraction >= 1.0 - COVERAGE_EPSILON,
        shots_used,
        min_p_detect: min_p,
        largest_gap_m: gap.map(|(u, v)| {
            let p = face.point(u, v, 0.0);
            [p.x, p.y, p.z]
        }),
    }
}

impl Rect {
    /// The rectangle as a flat box in the world frame, on `face`'s plane.
    fn on(&self, face: &Face) -> Cuboid {
        let (a, b) = (
            face.point(self.u0, self.v0, 0.0),
            face.point(self.u1, self.v1, 0.0),
        );
        Cuboid {
            min: a.inf(&b),
            max: a.sup(&b),
        }
    }
}

/// Pushes onto `out` the pieces of `rect` wholly in view from `p` past `solids` (those that
/// may hide some of it), halving it at most `depth` more times; pieces wholly hidden by one
/// solid, and those undecided at the last halving, are left out (module documentation).
fn in_view_pieces(
    face: &Face,
    p: &Point,
    rect: Rect,
    solids: &[Cuboid],
    depth: u32,
    out: &mut Vec<Rect>,
) {
    let piece = rect.on(face);
    let eye = point_box(p);
    let near: Vec<Cuboid> = solids
        .iter()
        .filter(|s| hull_meets_interior(&eye, &piece, s))
        .copied()
        .collect();
    if near.is_empty() {
        out.push(rect);
        return;
    }
    if depth == 0 || near.iter().any(|s| hidden_by(p, &piece, s)) {
        return;
    }
    let (um, vm) = ((rect.u0 + rect.u1) / 2.0, (rect.v0 + rect.v1) / 2.0);
    for (u0, u1) in [(rect.u0, um), (um, rect.u1)] {
        for (v0, v1) in [(rect.v0, vm), (vm, rect.v1)] {
            let quarter = Rect { u0, u1, v0, v1 };
            in_view_pieces(face, p, quarter, &near, depth - 1, out);
        }
    }
}

/// The area of the union of `rects` (all within `[0, size_u] x [0, size_v]`), exact up to
/// rounding, and the centre `(u, v)` of the largest uncovered piece of a strip.
fn union_area(rects: &[Rect], size_u: f64, size_v: f64) -> (f64, Option<(f64, f64)>) {
    let mut edges: Vec<f64> = rects
        .iter()
        .flat_map(|r| [r.u0, r.u1])
        .chain([0.0, size_u])
        .collect();
    edges.sort_by(f64::total_cmp);
    edges.dedup();
    let mut area = 0.0;
    let mut gap: Option<(f64, (f64, f64))> = None;
    let mut intervals: Vec<(f64, f64)> = Vec::new();
    for strip in edges.windows(2) {
        let (a, b) = (strip[0], strip[1]);
        let width = b - a;
        if width <= 0.0 {
            continue;
        }
        intervals.clear();
        intervals.extend(
            rects
                .iter()
                .filter(|r| r.u0 <= a && r.u1 >= b)
                .map(|r| (r.v0, r.v1)),
        );
        intervals.sort_by(|x, y| x.0.total_cmp(&y.0));
        // Walk the merged intervals, noting the uncovered pieces between them.
        let mut reach = 0.0_f64;
        let mut length = 0.0;
        let mut note_gap = |lo: f64, hi: f64| {
            let size = (hi - lo) * width;
            if hi > lo && gap.is_none_or(|(best, _)| size > best) {
                gap = Some((size, ((a + b) / 2.0, (lo + hi) / 2.0)));
            }
        };
        for &(v0, v1) in &intervals {
            if v0 > reach {
                note_gap(reach, v0);
            }
            if v1 > reach {
                length += v1 - v0.max(reach);
                reach = v1;
            }
        }
        note_gap(reach, size_v);
        area += width * length;
    }
    (area, gap.map(|(_, centre)| centre))
}
