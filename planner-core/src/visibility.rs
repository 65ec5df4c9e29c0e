//! Line of sight between a zone region and a face cell (docs/design.md §13).
//!
//! A cell is in view from a region when every segment from a point of the region to a point
//! of the cell misses the open interior of every solid. The union of those segments is the
//! convex hull of the two boxes, and for convex sets `A`, `B`
//!
//! ```text
//! conv(A u B) = { (1 - t) a + t b : a in A, b in B, t in [0, 1] }
//!             = union over t in [0, 1] of the box (1 - t) A + t B.
//! ```
//!
//! For axis-aligned boxes `(1 - t) A + t B` is again an axis-aligned box, whose corners move
//! linearly with `t`. So the hull meets the open interior of a solid `S` exactly when some
//! `t` in `[0, 1]` satisfies six strict linear inequalities in `t` (the moving box overlaps
//! `S` on each axis): a one-variable feasibility problem, solved exactly by intersecting
//! intervals ([`hull_meets_interior`]). No sampling, no tolerance; a segment that only
//! grazes a solid's face does not enter its interior and does not block the view.
//!
//! The cell's own object needs no exception: the cell lies in the plane of its face and the
//! region in the open half-space outside it, so their hull lies in the closed outer
//! half-space and touches the object's solid at most on that face. The test finds that
//! exactly (the face's coordinate enters the inequalities unchanged), so the object is
//! passed to it like any other solid.

use crate::geometry::{Cuboid, Point};

/// True when the convex hull of the closed boxes `a` and `b` meets the open interior of
/// `solid`. Either box may be flat (a rectangle, `min == max` on an axis) or a point; the
/// solid must have volume to have an interior (a flat solid is met by nothing).
///
/// Exact (see the module documentation): every segment from a point of `a` to a point of `b`
/// misses the open interior of `solid` exactly when this is false.
pub fn hull_meets_interior(a: &Cuboid, b: &Cuboid, solid: &Cuboid) -> bool {
    // An open interval (min, max) with min >= max is empty (the per-axis tests below would
    // take the moving box straddling a flat solid for an overlap).
    if (0..3).any(|i| solid.max[i] <= solid.min[i]) {
        return false;
    }
    // The feasible t so far: [lo, hi], each end open when `*_open`.
    let (mut lo, mut lo_open) = (0.0_f64, false);
    let (mut hi, mut hi_open) = (1.0_f64, false);
    // Requires `base + slope t < limit`.
    let mut below = |base: f64, slope: f64, limit: f64| -> bool {
        let room = limit - base;
        if slope == 0.0 {
            return room > 0.0;
        }
        let at = room / slope;
        if slope > 0.0 {
            // t < at
            if at < hi || (at == hi && !hi_open) {
                hi = at;
                hi_open = true;
            }
        } else if at > lo || (at == lo && !lo_open) {
            // t > at
            lo = at;
            lo_open = true;
        }
        true
    };
    for i in 0..3 {
        // The moving box's low side below the solid's high side ...
        let low_ok = below(a.min[i], b.min[i] - a.min[i], solid.max[i]);
        // ... and its high side above the solid's low side: -high < -solid.min.
        let high_ok = below(-a.max[i], a.max[i] - b.max[i], -solid.min[i]);
        if !(low_ok && high_ok) {
            return false;
        }
    }
    lo < hi || (lo == hi && !lo_open && !hi_open)
}

/// The first of `solids` whose open interior the hull of `a` and `b` meets, by index: the
/// solid that hides part of `b` from some point of `a`. `None` when every point of `a` sees
/// all of `b`.
pub fn first_blocker(a: &Cuboid, b: &Cuboid, solids: &[Cuboid]) -> Option<usize> {
    solids.iter().position(|s| hull_meets_interior(a, b, s))
}

/// True when every point of `a` sees every point of `b` past `solids`.
pub fn in_view(a: &Cuboid, b: &Cuboid, solids: &[Cuboid]) -> bool {
    first_blocker(a, b, solids).is_none()
}

/// Cuts per axis [`clear_part`] tries.
const PART_CUTS: usize = 3;

/// The largest part of `region` from which every point sees all of `cell` past `solids`:
/// `region` itself when it is clear, else the largest-volume box of the `3 x 3 x 3` grid
/// of thirds of `region` (any run of whole thirds on each axis, 216 boxes) that is clear
/// and at least `min_side_m` on every axis. `None` when none is.
///
/// Any part of a region is a region (the footprint from each of its points still covers the
/// cell, docs/design.md §3), so the answer is correct whatever it is; the grid only decides
/// how much of a partly hidden region is kept. Only the solids that meet the hull of the
/// whole region can hide the cell from a part of it, so only those are tested.
pub fn clear_part(
    region: &Cuboid,
    cell: &Cuboid,
    solids: &[Cuboid],
    min_side_m: f64,
) -> Option<Cuboid> {
    let meets = |s: &&Cuboid| hull_meets_interior(region, cell, s);
    let count = solids.iter().filter(meets).count();
    if count == 0 {
        return Some(*region);
    }
    let blockers: heapless::Vec<Cuboid, { crate::limits::MAX_SOLIDS }> = solids
        .iter()
        .filter(meets)
        .take(crate::limits::MAX_SOLIDS)
        .copied()
        .collect();
    // More than a mission holds: test every solid rather than a cut list.
    let blockers: &[Cuboid] = if count > blockers.len() {
        solids
    } else {
        &blockers
    };
    let cut = |i: usize, k: usize| {
        if k == PART_CUTS {
            region.max[i]
        } else {
            region.min[i] + (region.max[i] - region.min[i]) * k as f64 / PART_CUTS as f64
        }
    };
    // Every run [k0, k1) of whole thirds on one axis.
    let runs = || (0..PART_CUTS).flat_map(|k0| (k0 + 1..=PART_CUTS).map(move |k1| (k0, k1)));
    let mut best: Option<(f64, Cuboid)> = None;
    for (x0, x1) in runs() {
        for (y0, y1) in runs() {
            for (z0, z1) in runs() {
                let part = Cuboid {
                    min: Point::new(cut(0, x0), cut(1, y0), cut(2, z0)),
                    max: Point::new(cut(0, x1), cut(1, y1), cut(2, z1)),
                };
                let size = part.size();
                let volume = size.x * size.y * size.z;
                if size.min() < min_side_m || best.is_some_and(|(v, _)| v >= volume) {
                    continue;
                }
                if in_view(&part, cell, blockers) {
                    best = Some((volume, part));
                }
            }
        }
    }
    best.map(|(_, part)| part)
}

/// The degenerate box holding the single point `p`.
pub fn point_box(p: &Point) -> Cuboid {
    Cuboid { min: *p, max: *p }
}

/// True when the whole of `b` is hidden from the point `p` by the single solid `solid`:
/// every segment from `p` to a corner of `b` enters its interior. The set of points hidden
/// from `p` by one convex solid is convex (if `x = p + l (s - p)` and `y = p + m (s' - p)`
/// with `s`, `s'` in the solid and `l, m >= 1`, every point between them has that form), so
/// the corners hidden means the whole box is. A sufficient test, not a necessary one: a box
/// hidden by two solids together passes it by.
pub fn hidden_by(p: &Point, b: &Cuboid, solid: &Cuboid) -> bool {
    (0..8).all(|k| {
        let corner = Point::new(
            if k & 1 == 0 { b.min.x } else { b.max.x },
            if k & 2 == 0 { b.min.y } else { b.max.y },
            if k & 4 == 0 { b.min.z } else { b.max.z },
        );
        solid.segment_intersects(p, &corner)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn boxed(min: [f64; 3], max: [f64; 3]) -> Cuboid {
        Cuboid {
            min: Point::from(min),
            max: Point::from(max),
        }
    }

    /// A closed box in `[0, 10]^3` with integer-ish corners, flat on `flat` axes.
    fn scene_box(flat: Option<usize>) -> impl Strategy<Value = Cuboid> {
        let side = || (0.0..9.0f64).prop_flat_map(|lo| (Just(lo), lo + 0.5..=10.0));
        (side(), side(), side()).prop_map(move |((x0, x1), (y0, y1), (z0, z1))| {
            let mut b = boxed([x0, y0, z0], [x1, y1, z1]);
            if let Some(i) = flat {
                b.max[i] = b.min[i];
            }
            b
        })
    }

    /// Points spaced at most `h` apart on every axis of `b`, its boundary included.
    fn grid(b: &Cuboid, h: f64) -> std::vec::Vec<Point> {
        let steps = |i: usize| {
            let n = ((b.max[i] - b.min[i]) / h).ceil().max(1.0) as usize;
            (0..=n)
                .map(move |k| b.min[i] + (b.max[i] - b.min[i]) * k as f64 / n as f64)
                .collect::<std::vec::Vec<_>>()
        };
        let (xs, ys, zs) = (steps(0), steps(1), steps(2));
        let mut points = std::vec::Vec::new();
        for &x in &xs {
            for &y in &ys {
                for &z in &zs {
                    points.push(Point::new(x, y, z));
                }
            }
        }
        points
    }

    /// Brute force: some segment between grid points of `a` and `b` enters `solid`.
    fn some_sampled_segment_blocked(a: &Cuboid, b: &Cuboid, solid: &Cuboid, h: f64) -> bool {
        let (pa, pb) = (grid(a, h), grid(b, h));
        pa.iter()
            .any(|p| pb.iter().any(|q| solid.segment_intersects(p, q)))
    }

    /// Margin by which a solid is shrunk to tell a clear overlap from a marginal one; the
    /// brute force samples at twice this spacing.
    const DELTA: f64 = 0.5;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        /// Against dense segment sampling on random scenes.
        ///
        /// - Clear means clear: no sampled segment enters the solid.
        /// - Blocked even with the solid shrunk by `DELTA` means some sampled segment (grid
        ///   spacing `2 DELTA`) enters the solid: a point of the hull at least `DELTA` inside
        ///   it is within `DELTA` (max norm) of a sampled segment's point, so that one is
        ///   inside too. Between the two (an overlap thinner than `DELTA`) sampling proves
        ///   nothing either way, and nothing is asserted.
        #[test]
        fn the_hull_test_agrees_with_sampled_segments(
            a in scene_box(None),
            b in prop_oneof![scene_box(None), scene_box(Some(0)), scene_box(Some(2))],
            solid in scene_box(None),
        ) {
            let blocked = hull_meets_interior(&a, &b, &solid);
            if !blocked {
                prop_assert!(!some_sampled_segment_blocked(&a, &b, &solid, 2.0 * DELTA));
                // Finer sampling, still nothing.
                prop_assert!(!some_sampled_segment_blocked(&a, &b, &solid, 0.5));
            }
            let shrunk = solid.inflated(-DELTA);
            let deep = shrunk.intersection(&solid).is_some()
                && hull_meets_interior(&a, &b, &shrunk);
            if deep {
                prop_assert!(blocked, "a solid's shrunk copy cannot block more");
                prop_assert!(some_sampled_segment_blocked(&a, &b, &solid, 2.0 * DELTA));
            }
            // The hull of a and b is the hull of b and a.
            prop_assert_eq!(blocked, hull_meets_interior(&b, &a, &solid));
        }

        /// A box hidden by one solid (by the corner test) has every sampled segment from the
        /// point blocked.
        #[test]
        fn a_hidden_box_is_hidden_at_every_sample(
            p in prop::array::uniform3(0.0..10.0f64),
            b in scene_box(Some(1)),
            solid in scene_box(None),
        ) {
            let p = Point::from(p);
            if hidden_by(&p, &b, &solid) {
                prop_assert!(grid(&b, 0.5).iter().all(|q| solid.segment_intersects(&p, q)));
                prop_assert!(hull_meets_interior(&point_box(&p), &b, &solid));
            }
        }
    }

    proptest! {
        /// The part kept is inside the region, of the least side asked, and in view of the
        /// whole cell at every sampled segment; a region in view is kept whole.
        #[test]
        fn a_clear_part_is_a_clear_sub_box(
            region in scene_box(None),
            cell in scene_box(Some(2)),
            solids in proptest::collection::vec(scene_box(None), 0..3),
        ) {
            let part = clear_part(&region, &cell, &solids, 0.4);
            if in_view(&region, &cell, &solids) {
                prop_assert_eq!(part, Some(region));
            }
            if let Some(p) = part {
                prop_assert!(region.encloses(&p));
                prop_assert!(p.size().min() >= 0.4 || p == region);
                for s in &solids {
                    prop_assert!(!some_sampled_segment_blocked(&p, &cell, s, 0.5));
                }
            }
        }
    }

    #[test]
    fn a_region_half_behind_a_post_keeps_its_clear_side() {
        let (_, cell, region) = face_scene();
        // A low wall just in front of the region (y in [162.5, 163], up to z = 13). A
        // segment from region point `(y_r, z_r)` to the cell's lowest edge `(180, 0)` crosses
        // y = 163 at `z_r (1 - f)`, `f = (163 - y_r) / (180 - y_r)`: 12.3 from the region's
        // lowest nearest corner (13, 162), so the whole region is not clear; from its top
        // and nearest thirds (z >= 15.67, y >= 159.67) at least 13.098, so they are.
        let post = boxed([200.0, 162.5, 0.0], [300.0, 163.0, 13.0]);
        assert!(!in_view(&region, &cell, &[post]));
        let part = clear_part(&region, &cell, &[post], 0.5).expect("the east side is clear");
        assert!(in_view(&part, &cell, &[post]));
        assert!(region.encloses(&part) && part != region);
        // A wall across the whole view leaves nothing.
        let wall = boxed([200.0, 172.0, 0.0], [300.0, 174.0, 60.0]);
        assert_eq!(clear_part(&region, &cell, &[wall], 0.5), None);
    }

    /// A building's south face (y = 180), one cell of it, and a region 20 m to the south.
    fn face_scene() -> (Cuboid, Cuboid, Cuboid) {
        let building = boxed([225.0, 180.0, 0.0], [285.0, 240.0, 60.0]);
        let cell = boxed([225.0, 180.0, 0.0], [255.0, 180.0, 30.0]);
        let region = boxed([238.0, 155.0, 13.0], [242.0, 162.0, 17.0]);
        (building, cell, region)
    }

    #[test]
    fn the_cells_own_object_does_not_hide_it() {
        let (building, cell, region) = face_scene();
        assert!(!hull_meets_interior(&region, &cell, &building));
        // A region that reaches behind the face plane does see into the object.
        let mut behind = region;
        behind.max.y = 181.0;
        assert!(hull_meets_interior(&behind, &cell, &building));
        // Every cell of every face, from a region just off it, misses the object.
        for dir in crate::geometry::FaceDir::ALL {
            let f = building.face(dir);
            let lo = f.point(0.0, 0.0, 0.0);
            let hi = f.point(f.size_u / 2.0, f.size_v / 2.0, 0.0);
            let cell = Cuboid {
                min: lo.inf(&hi),
                max: lo.sup(&hi),
            };
            let (a, b) = (f.point(1.0, 1.0, 0.01), f.point(20.0, 20.0, 30.0));
            let region = Cuboid {
                min: a.inf(&b),
                max: a.sup(&b),
            };
            assert!(!hull_meets_interior(&region, &cell, &building), "{dir:?}");
        }
    }

    #[test]
    fn a_wall_between_hides_a_post_beside_does_not() {
        let (_, cell, region) = face_scene();
        // A wall 5 m in front of the face, across it.
        let wall = boxed([220.0, 172.0, 0.0], [290.0, 174.0, 40.0]);
        assert!(hull_meets_interior(&region, &cell, &wall));
        // The same wall lower than the hull there. A segment from region point `(y_r, z_r)`
        // to the cell's lowest edge `(180, 0)` is at height `z_r (180 - y) / (180 - y_r)` at
        // `y`; over the wall (`y <= 174`) and the region (`z_r >= 13`, `y_r >= 155`) the
        // lowest is `13 * 6 / 25 = 3.12`.
        let low = boxed([220.0, 172.0, 0.0], [290.0, 174.0, 3.1]);
        assert!(!hull_meets_interior(&region, &cell, &low));
        let higher = boxed([220.0, 172.0, 0.0], [290.0, 174.0, 3.15]);
        assert!(hull_meets_interior(&region, &cell, &higher));
        // A post to the east of the whole view.
        let post = boxed([260.0, 165.0, 0.0], [262.0, 167.0, 50.0]);
        assert!(!hull_meets_interior(&region, &cell, &post));
        // Grazing: the cell and the region both end at or before x = 255, so the hull does;
        // a post whose west side is that plane only touches the hull's boundary.
        let grazing = boxed([255.0, 178.0, 0.0], [257.0, 179.0, 50.0]);
        assert!(!hull_meets_interior(&region, &cell, &grazing));
        assert_eq!(
            first_blocker(&region, &cell, &[post, grazing, wall, low]),
            Some(2)
        );
        assert!(in_view(&region, &cell, &[post, grazing, low]));
    }

    #[test]
    fn a_flat_solid_has_no_interior() {
        let (_, cell, region) = face_scene();
        let sheet = boxed([220.0, 172.0, 0.0], [290.0, 172.0, 40.0]);
        assert!(!hull_meets_interior(&region, &cell, &sheet));
    }
}
