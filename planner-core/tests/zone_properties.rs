//! Properties of the zone construction (sec 5.2.1), checked with geometry computed here from
//! first principles rather than with the zone module's own helpers.

use planner_core::camera::Camera;
use planner_core::geometry::{Cuboid, FaceDir, Point};
use planner_core::limits::MAX_CUBES_PER_ZONE;
use planner_core::zones::{Zone, ZoneBuilder, ZoneIndex, ZoneSpec};
use proptest::prelude::*;

#[derive(Debug, Clone)]
struct Case {
    object: Cuboid,
    faces: Vec<FaceDir>,
    camera: Camera,
    spec: ZoneSpec,
    q: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::array::uniform3(10.0..80.0f64),
        prop::sample::subsequence(FaceDir::ALL.to_vec(), 1..=6),
        30.0..90.0f64,
        5.0..20.0f64,
        30.0..100.0f64,
        0.0..1.0f64,
        5.0..40.0f64,
        0.05..0.95f64,
    )
        .prop_map(|(size, faces, fov, d_min, span, at, depth, q)| {
            let min = Point::new(300.0, 300.0, 300.0);
            Case {
                object: Cuboid::new(min, min + Point::from(size)).unwrap(),
                faces,
                camera: Camera {
                    fov_rad: fov.to_radians(),
                    d_min_m: d_min,
                    d_max_m: d_min + span,
                },
                spec: ZoneSpec {
                    distance_m: d_min + at * span,
                    depth_m: depth,
                    p_nominal: None,
                },
                q,
            }
        })
}

/// The zone of a case; `None` only when its cells exceed the capacity, which is checked by
/// counting them here.
fn zone(c: &Case) -> Option<Zone> {
    let world = Cuboid::new(Point::zeros(), Point::repeat(800.0)).unwrap();
    let built = ZoneBuilder {
        object: &c.object,
        faces: &c.faces,
        camera: &c.camera,
        q: c.q,
        envelope: &world,
        solids: &[],
    }
    .zone(ZoneIndex(0), &c.spec);
    let r = 2.0 * c.spec.mid_distance_m() * (c.camera.fov_rad / 2.0).tan();
    let size = c.object.size();
    let cells: f64 = c
        .faces
        .iter()
        .map(|&f| {
            let (u, v, _) = axes(f);
            (size[u] / r - 1e-9).ceil() * (size[v] / r - 1e-9).ceil()
        })
        .sum();
    assert_eq!(
        built.is_err(),
        cells > MAX_CUBES_PER_ZONE as f64,
        "{cells} cells"
    );
    built.ok()
}

/// The two in-plane axes and the normal axis of a face.
fn axes(face: FaceDir) -> (usize, usize, usize) {
    match face {
        FaceDir::West | FaceDir::East => (1, 2, 0),
        FaceDir::South | FaceDir::North => (0, 2, 1),
        FaceDir::Bottom | FaceDir::Top => (0, 1, 2),
    }
}

/// Distance of `p` in front of `face` of `object`.
fn distance_in_front(object: &Cuboid, face: FaceDir, p: &Point) -> f64 {
    let (_, _, n) = axes(face);
    match face {
        FaceDir::West | FaceDir::South | FaceDir::Bottom => object.min[n] - p[n],
        FaceDir::East | FaceDir::North | FaceDir::Top => p[n] - object.max[n],
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// From any point of any interior region the footprint contains the whole cell, and p_d
    /// there is at least the zone's guaranteed value (and Q when the zone meets Q).
    #[test]
    fn regions_guarantee_coverage_and_detection(c in case(), fr in prop::array::uniform3(0.0..=1.0f64)) {
        let Some(z) = zone(&c) else { return Ok(()) };
        let half_slope = (c.camera.fov_rad / 2.0).tan();
        for cube in &z.cubes {
            let Some(region) = cube.interior else { continue };
            let (u, v, _) = axes(cube.face);
            let p = region.min + (region.max - region.min).component_mul(&Point::from(fr));
            let d = distance_in_front(&c.object, cube.face, &p);
            let half = d * half_slope;
            // The cell is the zone cuboid's extent along the face.
            for a in [u, v] {
                prop_assert!(p[a] - half <= cube.cuboid.min[a] + 1e-9, "{cube:?} {p:?}");
                prop_assert!(p[a] + half >= cube.cuboid.max[a] - 1e-9, "{cube:?} {p:?}");
            }
            let pd = if d <= c.camera.d_min_m { 0.0 } else {
                (1.0 - (d - c.camera.d_min_m) / (c.camera.d_max_m - c.camera.d_min_m)).max(0.0)
            };
            prop_assert!(pd >= z.p_guaranteed - 1e-9, "p_d {pd} < {}", z.p_guaranteed);
            if z.meets_q {
                prop_assert!(pd >= c.q - 1e-9, "p_d {pd} < Q {}", c.q);
            }
            // The region lies inside the zone cuboid.
            prop_assert!(cube.cuboid.inflated(1e-9).encloses(&region));
        }
        // A zone that meets Q has a region for every cell.
        prop_assert!(!z.meets_q || z.is_visitable());
    }

    /// The cells of a face cover it exactly once.
    #[test]
    fn cells_cover_each_face_exactly_once(c in case(), samples in prop::collection::vec((0.001..0.999f64, 0.001..0.999f64), 40)) {
        let Some(z) = zone(&c) else { return Ok(()) };
        for &face in &c.faces {
            let (u, v, _) = axes(face);
            let cells: Vec<_> = z.cubes.iter().filter(|k| k.face == face).collect();
            let area: f64 = cells.iter().map(|k| {
                let s = k.cuboid.size();
                s[u] * s[v]
            }).sum();
            let size = c.object.size();
            prop_assert!((area - size[u] * size[v]).abs() < 1e-6 * size[u] * size[v]);
            for &(a, b) in &samples {
                let (pu, pv) = (c.object.min[u] + a * size[u], c.object.min[v] + b * size[v]);
                let inside = cells.iter().filter(|k| {
                    k.cuboid.min[u] <= pu && pu < k.cuboid.max[u] && k.cuboid.min[v] <= pv && pv < k.cuboid.max[v]
                }).count();
                prop_assert_eq!(inside, 1);
            }
            // And every cell fits in the footprint at the zone's mid depth.
            let r = 2.0 * c.spec.mid_distance_m() * (c.camera.fov_rad / 2.0).tan();
            for k in &cells {
                let s = k.cuboid.size();
                prop_assert!(s[u] <= r + 1e-6 && s[v] <= r + 1e-6);
            }
        }
    }
}
