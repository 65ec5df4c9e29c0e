//! The paper's zone construction (sec 6.2.1, Fig. res1_0) reproduced from its own zone table.

use planner_core::geometry::FaceDir;
use planner_core::mission::Mission;

#[test]
fn sixty_metre_building_four_faces() {
    let m = Mission::from_toml_str(include_str!("../../missions/paper-q09.toml")).unwrap();
    let zones = &m.zones(&m.objects[0]);
    let cubes: Vec<usize> = zones.iter().map(|z| z.cubes.len()).collect();
    let cells: Vec<f64> = zones.iter().map(|z| z.cell_m).collect();
    let depths: Vec<f64> = zones.iter().map(|z| z.spec.depth_m).collect();
    assert_eq!(cubes, [36, 16, 4]);
    for (got, want) in cells.iter().zip([20.0, 30.0, 60.0]) {
        assert!((got - want).abs() < 1e-9, "cell {got} != {want}");
    }
    assert_eq!(depths, [10.0, 26.0, 40.0]);
    // Each zone cuboid is [r, r, D]: r along the face, D along the normal.
    for z in zones {
        for c in &z.cubes {
            let s = c.cuboid.size();
            let depth = s[c.face.axis().index()];
            assert!((depth - z.spec.depth_m).abs() < 1e-9);
            assert!((s.x * s.y * s.z / depth - z.cell_m * z.cell_m).abs() < 1e-6);
        }
        // Every searched face has the same number of cells.
        for f in [FaceDir::West, FaceDir::East, FaceDir::South, FaceDir::North] {
            assert_eq!(
                z.cubes.iter().filter(|c| c.face == f).count(),
                z.cubes.len() / 4
            );
        }
    }
    // Q = 0.9 is met by zone 1 only, and guaranteed there.
    assert_eq!(
        zones.iter().map(|z| z.meets_q).collect::<Vec<_>>(),
        [true, false, false]
    );
    assert!(zones[0].p_guaranteed >= 0.9);
}
