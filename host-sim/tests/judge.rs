//! The judge on trajectories built by hand, with expected values worked out by hand.

use std::f64::consts::FRAC_PI_2;

use host_sim::judge::{judge, SolidKind, Verdict};
use host_sim::trajectory::{CameraShot, CsvError, Sample, Trajectory, CSV_HEADER};
use planner_core::geometry::FaceDir;
use planner_core::mission::Mission;

/// The paper's layout: 400 x 400 x 100 m world, the 60 x 60 x 60 m building with its south
/// face searched at Q = 0.9, the goal box, and a pillar [100, 110]^2 x [0, 30] far from both.
const MISSION: &str = r#"
name = "judge-test"
horizon_steps = 40

[world]
min = [0.0, 0.0, 0.0]
max = [400.0, 400.0, 100.0]

[vehicle]
mass_kg = 3.35
drag = 0.2
dt_s = 1.0
input_min_n = [-35.0, -35.0, -10.0]
input_max_n = [35.0, 35.0, 35.0]
speed_max_mps = 15.0
ceiling_m = 100.0
radius_m = 0.5
safety_margin_m = 5.33

[camera]
fov_deg = 60.0
d_min_m = 17.0
d_max_m = 92.0
zones = [
  { distance_m = 17.0, depth_m = 10.0, p = 0.95 },
  { distance_m = 27.0, depth_m = 26.0, p = 0.75 },
  { distance_m = 53.0, depth_m = 40.0, p = 0.25 },
]

[[objects]]
name = "building"
min = [225.0, 180.0, 0.0]
max = [285.0, 240.0, 60.0]
faces = ["south"]
q = 0.9

[[obstacles]]
name = "pillar"
parts = [{ min = [100.0, 100.0, 0.0], max = [110.0, 110.0, 30.0] }]

[start]
position_m = [140.0, 310.0, 10.0]

[goal]
min = [250.0, 100.0, 0.0]
max = [270.0, 120.0, 20.0]

[objective]
w_time = 1.0
w_energy = 1.0
"#;

/// Hover force m g for the paper's vehicle, N.
const HOVER_N: f64 = 3.35 * 9.81;

fn mission() -> Mission {
    Mission::from_toml_str(MISSION).expect("test mission is valid")
}

/// A sample at rest, hovering, facing east, no shot.
fn at(t: f64, p: [f64; 3]) -> Sample {
    Sample {
        time_s: t,
        position_m: p,
        velocity_mps: [0.0; 3],
        input_n: [0.0, 0.0, HOVER_N],
        heading_rad: 0.0,
        camera: None,
    }
}

/// A shot at `t` from `p` looking along `look`, the vehicle yawed to `heading`.
fn shot(t: f64, p: [f64; 3], look: [f64; 3], heading: f64) -> Sample {
    Sample {
        heading_rad: heading,
        camera: Some(CameraShot { optical_axis: look }),
        ..at(t, p)
    }
}

/// Footprint side at 22 m for a 60 degree FoV: 2 * 22 * tan(30 deg) = 44 / sqrt(3) = 25.40 m.
fn r22() -> f64 {
    44.0 / 3f64.sqrt()
}

/// The south face is the plane y = 180, x in [225, 285], z in [0, 60]; it is searched from
/// y = 180 - d looking north (+y), with heading pi/2.
const NORTH: [f64; 3] = [0.0, 1.0, 0.0];

/// Shots from distance `d` in front of the south face at the centres of its 20 m cells
/// (x = 235, 255, 275; z = 10, 30, 50), skipping cells `(i, j)` in `skip`.
fn grid(d: f64, skip: &[(usize, usize)]) -> Vec<Sample> {
    let mut out = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            if skip.contains(&(i, j)) {
                continue;
            }
            let t = out.len() as f64;
            let p = [235.0 + 20.0 * i as f64, 180.0 - d, 10.0 + 20.0 * j as f64];
            out.push(shot(t, p, NORTH, FRAC_PI_2));
        }
    }
    out
}

fn judged(samples: Vec<Sample>) -> Verdict {
    judge(&mission(), &Trajectory::new(samples))
}

fn south(v: &Verdict) -> &host_sim::judge::FaceVerdict {
    let face = &v.objects[0].faces[0];
    assert_eq!(face.face, FaceDir::South);
    face
}

#[test]
fn full_grid_at_22_m_searches_the_face() {
    assert!(r22() > 20.0);
    let v = judged(grid(22.0, &[]));
    let f = south(&v);
    assert!(f.searched, "{f:?}");
    assert!(v.all_faces_searched && v.objects[0].searched);
    assert!((f.covered_fraction - 1.0).abs() < 1e-12);
    assert!(f.uncovered_area_m2 < 1e-9);
    assert_eq!(f.largest_gap_m, None);
    assert_eq!(f.shots_used, 9);
    let p22 = 1.0 - (22.0 - 17.0) / 75.0;
    assert!((v.min_p_detect.unwrap() - p22).abs() < 1e-12);
    assert!((f.min_p_detect.unwrap() - p22).abs() < 1e-12);
    assert_eq!(v.camera_shots, 9);
    assert_eq!(v.camera_heading_mismatches, 0);
}

#[test]
fn missing_corner_shot_leaves_a_hole() {
    // Without the shot at x = 235, z = 10, its neighbours at x = 255 (footprint from
    // 255 - r/2) and z = 30 (from 30 - r/2) leave the corner [0, 30 - r/2]^2 uncovered.
    let v = judged(grid(22.0, &[(0, 0)]));
    let f = south(&v);
    let hole = (30.0 - r22() / 2.0).powi(2);
    assert!(!f.searched && !v.all_faces_searched);
    assert!((f.uncovered_area_m2 - hole).abs() < 1e-9, "{f:?}");
    assert!((f.covered_fraction - (1.0 - hole / 3600.0)).abs() < 1e-12);
    // About 8/9 (0.889): the overlaps of the neighbours shrink the hole to 0.083.
    assert!((f.covered_fraction - 0.917).abs() < 1e-3);
    assert_eq!(f.shots_used, 8);
    let gap = f.largest_gap_m.unwrap();
    assert!(gap[0] < 225.0 + 30.0 - r22() / 2.0 && gap[2] < 30.0 - r22() / 2.0);
    assert_eq!(gap[1], 180.0);
}

#[test]
fn missing_centre_shot_leaves_a_hole() {
    // Without the centre shot, the four edge neighbours reach to 30 -+ (20 - r/2): a hole
    // of side 40 - r around the face centre.
    let v = judged(grid(22.0, &[(1, 1)]));
    let f = south(&v);
    let hole = (40.0 - r22()).powi(2);
    assert!(!f.searched);
    assert!(
        (f.covered_fraction - (1.0 - hole / 3600.0)).abs() < 1e-12,
        "{f:?}"
    );
    let gap = f.largest_gap_m.unwrap();
    assert!((gap[0] - 255.0).abs() < (40.0 - r22()) / 2.0);
    assert!((gap[2] - 30.0).abs() < (40.0 - r22()) / 2.0);
}

#[test]
fn shots_beyond_the_q_distance_do_not_count() {
    // p_d(30) = 1 - 13/75 = 0.83 < 0.9: nothing counts, though r(30) = 34.6 m covers more.
    let v = judged(grid(30.0, &[]));
    let f = south(&v);
    assert_eq!(f.shots_used, 0);
    assert_eq!(f.covered_fraction, 0.0);
    assert_eq!(f.min_p_detect, None);
    assert_eq!(v.min_p_detect, None);
    assert!(!v.all_faces_searched);

    // One of the nine taken too far: its cell has a hole.
    let mut samples = grid(22.0, &[(2, 2)]);
    samples.push(shot(9.0, [275.0, 150.0, 50.0], NORTH, FRAC_PI_2));
    let f = south(&judged(samples)).clone();
    assert_eq!(f.shots_used, 8);
    assert!(!f.searched);

    // At exactly the Q distance, p_d(24.5) = 0.9 = Q: counts.
    let f = south(&judged(grid(24.5, &[]))).clone();
    assert!(f.searched && f.shots_used == 9);
    assert!((f.min_p_detect.unwrap() - 0.9).abs() < 1e-12);
}

#[test]
fn shots_looking_the_wrong_way_do_not_count() {
    let with_look = |look: [f64; 3]| {
        let samples = grid(22.0, &[])
            .into_iter()
            .map(|mut s| {
                s.camera = Some(CameraShot { optical_axis: look });
                s
            })
            .collect();
        south(&judged(samples)).clone()
    };
    // Away from the face (its outward normal), sideways, down.
    for look in [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]] {
        let f = with_look(look);
        assert_eq!(f.shots_used, 0, "{look:?}");
        assert!(!f.searched);
    }
    // Ten degrees off the normal is beyond the 3 degree tolerance; two degrees is within.
    let tilted = |deg: f64| {
        let a = deg.to_radians();
        [a.sin(), a.cos(), 0.0]
    };
    assert_eq!(with_look(tilted(10.0)).shots_used, 0);
    assert!(with_look(tilted(2.0)).searched);
    // CameraShot::facing gives the inward normal.
    assert_eq!(CameraShot::facing(FaceDir::South).optical_axis, NORTH);
    assert!(with_look(CameraShot::facing(FaceDir::South).optical_axis).searched);

    // From behind the face (inside the building, 22 m past the plane), looking north: d < 0.
    let behind = grid(-22.0, &[]);
    assert_eq!(south(&judged(behind)).shots_used, 0);
}

#[test]
fn shots_without_trigger_do_not_count_and_heading_is_checked() {
    let mut samples = grid(22.0, &[]);
    samples[4].camera = None;
    assert!(!south(&judged(samples)).searched);

    // Yawed east while the camera looks north: a body-fixed camera cannot; reported.
    let mut samples = grid(22.0, &[]);
    samples[0].heading_rad = 0.0;
    let v = judged(samples);
    assert_eq!(v.camera_heading_mismatches, 1);
    assert!(v.all_faces_searched);
}

#[test]
fn corner_cut_between_samples_is_a_collision() {
    // Pillar [100, 110]^2, inflated by the 0.5 m radius to [99.5, 110.5]^2. From (95, 105) to
    // (105, 95) in 1 s: both ends outside, the segment cuts the corner at (100, 100), inside
    // from t = 0.45 (x = 99.5) to t = 0.55 (y = 99.5).
    let a = at(0.0, [95.0, 105.0, 10.0]);
    let b = at(1.0, [105.0, 95.0, 10.0]);
    let v = judged(vec![a, b]);
    assert_eq!(v.collisions, 1);
    let c = v.first_collision.as_ref().unwrap();
    assert_eq!(c.kind, SolidKind::Obstacle);
    assert_eq!(c.name, "pillar");
    assert_eq!(c.part, 0);
    assert!((c.time_s - 0.45).abs() < 1e-9, "{c:?}");
    assert!((c.position_m[0] - 99.5).abs() < 1e-9);
    assert!(v.min_clearance_m.unwrap() < 0.0);
    assert!(!v.passed);

    // Back again later: a second collision.
    let v = judged(vec![
        a,
        b,
        at(2.0, [105.0, 95.0, 10.0]),
        at(3.0, [95.0, 105.0, 10.0]),
    ]);
    assert_eq!(v.collisions, 2);
}

#[test]
fn the_time_spent_inside_the_safety_margin_is_the_paths_geometry() {
    // Along x = 99 at 10 m/s, 1 m beside the pillar's face: the clearance (distance less
    // the 0.5 m radius) is below the 5.33 m margin while |dy| < sqrt(5.83^2 - 1) = 5.7436 m
    // beyond the pillar's ends, so for (10 + 2 x 5.7436) m / 10 m/s = 2.1487 s.
    let samples = (0..=250)
        .map(|k| {
            let t = k as f64 * 0.02;
            at(t, [99.0, 80.0 + 10.0 * t, 10.0])
        })
        .collect();
    let v = judged(samples);
    assert_eq!(v.collisions, 0);
    assert_eq!(v.safety_margin_m, 5.33);
    let expected = (10.0 + 2.0 * (5.83f64.powi(2) - 1.0).sqrt()) / 10.0;
    // Whole 0.02 s intervals count: one more at each end at most.
    assert!(
        (v.inside_margin_s - expected).abs() <= 0.04 + 1e-9,
        "{} s against {expected} s",
        v.inside_margin_s
    );
    assert!((v.min_clearance_m.unwrap() - 0.5).abs() < 1e-9);
}

#[test]
fn path_beside_the_obstacle_is_not_a_collision() {
    // Along x = 99: 0.5 m outside the inflated pillar, 1 m from the pillar itself.
    let v = judged(vec![
        at(0.0, [99.0, 90.0, 10.0]),
        at(2.0, [99.0, 120.0, 10.0]),
    ]);
    assert_eq!(v.collisions, 0);
    assert_eq!(v.first_collision, None);
    assert!((v.min_clearance_m.unwrap() - 0.5).abs() < 1e-9);
    // Closest (1 m) all along y in [100, 110], i.e. t in [2/3, 4/3].
    let t = v.min_clearance_time_s.unwrap();
    assert!((2.0 / 3.0 - 1e-6..=4.0 / 3.0 + 1e-6).contains(&t), "{t}");

    // Along x = 99.8: outside the pillar but within the vehicle radius of it.
    let v = judged(vec![
        at(0.0, [99.8, 90.0, 10.0]),
        at(2.0, [99.8, 120.0, 10.0]),
    ]);
    assert_eq!(v.collisions, 1);
    // Over it: clear.
    let v = judged(vec![
        at(0.0, [95.0, 105.0, 31.0]),
        at(1.0, [115.0, 105.0, 31.0]),
    ]);
    assert_eq!(v.collisions, 0);
}

#[test]
fn flying_through_the_object_is_a_collision() {
    let v = judged(vec![
        at(0.0, [255.0, 170.0, 30.0]),
        at(1.0, [255.0, 185.0, 30.0]),
    ]);
    assert_eq!(v.collisions, 1);
    let c = v.first_collision.unwrap();
    assert_eq!((c.kind, c.name.as_str()), (SolidKind::Object, "building"));
    assert!((c.position_m[1] - 179.5).abs() < 1e-9);
}

#[test]
fn goal_entered_at_12_s() {
    // Goal y in [100, 120]; y(t) = 88 + t reaches its (closed) boundary at t = 12.
    let samples = (0..=20)
        .map(|t| {
            let mut s = at(t as f64, [260.0, 88.0 + t as f64, 10.0]);
            s.velocity_mps = [0.0, 1.0, 0.0];
            s
        })
        .collect();
    let v = judged(samples);
    assert_eq!(v.goal_reached_step, Some(12));
    assert_eq!(v.goal.reached_time_s, Some(12.0));
    assert!(v.goal.inside_at_end && v.goal.in_window);
    assert_eq!(v.goal.held_from_step, Some(12));
    assert!(v.goal.held_by_deadline, "held from 12 <= T = 40");
    assert_eq!(v.mission_time_s, 20.0);
    assert_eq!(v.mission_steps, 20);

    // Entered at 12, out between 30 and 44, back from 45 on: held only after T = 40.
    let samples = (0..=50)
        .map(|t| {
            let y = if (30..45).contains(&t) {
                130.0
            } else {
                88.0 + t.min(20) as f64
            };
            at(t as f64, [260.0, y, 10.0])
        })
        .collect();
    let v = judged(samples);
    assert!(v.goal.in_window && v.goal.inside_at_end);
    assert_eq!(v.goal.held_from_step, Some(45));
    assert!(!v.goal.held_by_deadline);

    // Passing through and leaving: reached, not held.
    let samples = (0..=40)
        .map(|t| at(t as f64, [260.0, 88.0 + t as f64, 10.0]))
        .collect();
    let v = judged(samples);
    assert_eq!(v.goal_reached_step, Some(12));
    assert!(!v.goal.inside_at_end);
    assert_eq!(v.goal.held_from_step, None);

    // Never there.
    assert_eq!(
        judged(vec![at(0.0, [140.0, 310.0, 10.0])]).goal_reached_step,
        None
    );
}

#[test]
fn input_and_speed_violations_are_counted() {
    let mut samples: Vec<Sample> = (0..6).map(|t| at(t as f64, [140.0, 310.0, 10.0])).collect();
    samples[1].input_n = [35.0, -35.0, 35.0]; // on the bounds: fine
    samples[2].input_n = [36.0, 0.0, HOVER_N]; // 1 N over
    samples[3].input_n = [0.0, 0.0, -12.5]; // 2.5 N under u_z >= -10
    samples[4].velocity_mps = [0.0, -15.5, 0.0]; // 0.5 m/s over
    samples[5].velocity_mps = [15.0, 15.0, -15.0]; // on the bounds: fine
    let v = judged(samples.clone());
    assert_eq!(v.bounds.input_violations, 2);
    assert!((v.bounds.max_input_excess_n - 2.5).abs() < 1e-12);
    assert_eq!(v.bounds.velocity_violations, 1);
    assert!((v.bounds.max_velocity_excess_mps - 0.5).abs() < 1e-12);
    assert_eq!(v.bounds.outside_world, 0);
    assert!(!v.bounds.ok());

    samples.truncate(2);
    let v = judged(samples);
    assert!(v.bounds.ok(), "{:?}", v.bounds);

    // Outside the world (above 100 m) and outside the envelope (within the radius of the
    // ground).
    let v = judged(vec![
        at(0.0, [140.0, 310.0, 101.0]),
        at(1.0, [140.0, 310.0, 0.2]),
    ]);
    assert_eq!(v.bounds.outside_world, 1);
    assert_eq!(v.bounds.outside_envelope, 2);
}

#[test]
fn energy_sums_input_changes_at_step_instants() {
    let mut samples = vec![
        at(0.0, [140.0, 310.0, 10.0]),
        at(0.5, [140.0, 310.0, 10.0]),
        at(1.0, [140.0, 310.0, 10.0]),
        at(2.0, [140.0, 310.0, 10.0]),
    ];
    samples[1].input_n = [100.0, 0.0, 0.0]; // between steps: not a step input
    samples[2].input_n = [1.0, 0.0, HOVER_N];
    samples[3].input_n = [1.0, 2.0, HOVER_N];
    // ||u1 - u0||^2 + ||u2 - u1||^2 = 1 + 4.
    assert!((judged(samples).energy_ifp_n2 - 5.0).abs() < 1e-12);
}

#[test]
fn verdict_json_has_the_fields_scripts_read() {
    let v = judged(grid(22.0, &[]));
    let json = serde_json::to_value(&v).unwrap();
    assert_eq!(json["all_faces_searched"], true);
    assert_eq!(json["collisions"], 0);
    assert!(json["min_p_detect"].as_f64().is_some());
    assert!(json["goal_reached_step"].is_null());
    assert_eq!(json["objects"][0]["faces"][0]["face"], "south");
    assert_eq!(json["objects"][0]["faces"][0]["searched"], true);
}

#[test]
fn csv_round_trip_is_exact() {
    let mut samples = grid(22.0, &[]);
    samples.push(Sample {
        time_s: 0.1 + 0.2,
        position_m: [1e-300, -0.0, std::f64::consts::PI],
        velocity_mps: [-14.999_999_999_999, 1.0 / 3.0, 2.5e-7],
        input_n: [-35.0, 1e21, HOVER_N],
        heading_rad: -FRAC_PI_2,
        camera: None,
    });
    samples.push(shot(
        10.0,
        [10.0, 20.0, 30.0],
        [0.0, 0.0, -1.0],
        1.234_567_890_123_456_7,
    ));
    let traj = Trajectory::new(samples);
    let mut bytes = Vec::new();
    traj.write_csv(&mut bytes).unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    assert_eq!(
        CSV_HEADER,
        "time_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,ux_n,uy_n,uz_n,heading_rad,camera_trigger,\
         look_x,look_y,look_z"
    );
    assert_eq!(lines.count(), traj.samples.len());
    assert!(text.contains(",0,,,\n"));
    let back = Trajectory::read_csv(bytes.as_slice()).unwrap();
    assert_eq!(back, traj);
    // Bit for bit, -0.0 included.
    assert!(back.samples[9].position_m[1].is_sign_negative());
}

#[test]
fn csv_errors_name_the_line_and_column() {
    assert!(matches!(
        Trajectory::read_csv("time,x\n".as_bytes()),
        Err(CsvError::Header { .. })
    ));
    let row = "0,1,2,3,0,0,0,0,0,32.8,0,0,,,";
    let ok = format!("{CSV_HEADER}\n{row}\n\n");
    assert_eq!(
        Trajectory::read_csv(ok.as_bytes()).unwrap().samples.len(),
        1
    );
    let bad = format!("{CSV_HEADER}\n{row}\n0,1,2,x,0,0,0,0,0,32.8,0,0,,,\n");
    match Trajectory::read_csv(bad.as_bytes()) {
        Err(CsvError::Field { line, column, .. }) => assert_eq!((line, column), (3, "z_m")),
        other => panic!("{other:?}"),
    }
    let short = format!("{CSV_HEADER}\n0,1,2\n");
    assert!(matches!(
        Trajectory::read_csv(short.as_bytes()),
        Err(CsvError::Columns { line: 2, found: 3 })
    ));
    let no_look = format!("{CSV_HEADER}\n0,1,2,3,0,0,0,0,0,32.8,0,1,,,\n");
    assert!(matches!(
        Trajectory::read_csv(no_look.as_bytes()),
        Err(CsvError::Field {
            column: "look_x",
            ..
        })
    ));
}

#[test]
fn exact_coverage_agrees_with_a_fine_raster() {
    // Shots at pseudo-random places 18..24.5 m in front of the south face; the exact union
    // area is checked against a 600 x 600 raster of cell centres (0.1 m cells) computed here.
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..5 {
        let shots: Vec<Sample> = (0..7)
            .map(|k| {
                let d = 18.0 + 6.5 * next();
                let p = [215.0 + 80.0 * next(), 180.0 - d, -10.0 + 80.0 * next()];
                shot(k as f64, p, NORTH, FRAC_PI_2)
            })
            .collect();
        let half = |s: &Sample| (180.0 - s.position_m[1]) / 3f64.sqrt();
        let n = 600;
        let covered = (0..n * n)
            .filter(|k| {
                let x = 225.0 + (f64::from(k % n) + 0.5) * 0.1;
                let z = (f64::from(k / n) + 0.5) * 0.1;
                shots.iter().any(|s| {
                    (x - s.position_m[0]).abs() < half(s) && (z - s.position_m[2]).abs() < half(s)
                })
            })
            .count();
        let raster = covered as f64 / f64::from(n * n);
        let f = south(&judged(shots)).covered_fraction;
        // A footprint edge misclassifies at most a 0.05 m wide band along the 60 m face:
        // 3 m^2 each, 28 edges, 84 m^2 of 3600; in practice the errors are far smaller.
        assert!((f - raster).abs() < 84.0 / 3600.0, "{f} vs {raster}");
        // With this seed the differences are about 1e-3.
        assert!((f - raster).abs() < 5e-3, "{f} vs {raster}");
        assert!(f > 0.2 && f < 1.0);
    }
}

/// `MISSION` at Q = 0.5 (p_d >= 0.5 up to 54.5 m, eq `pd`) with the obstacle `wall` of one
/// part `[min, max]`. A wall at y in [140, 142] (38 to 40 m from the south face) hides the face
/// from zone 2 but not from zone 1's regions (y in [153, 163]), and inflated by the vehicle's
/// radius and margin (to y = 147.8) it leaves them free, so the mission loads. (At 28 to 30 m
/// out, inflated, it would fill the part of zone 1's regions that serves, and the mission is
/// refused: docs/design.md §14.)
fn walled(min: [f64; 3], max: [f64; 3]) -> Mission {
    let text = MISSION.replacen("q = 0.9", "q = 0.5", 1).replacen(
        "[start]",
        &format!("[[obstacles]]\nname = \"wall\"\nparts = [{{ min = {min:?}, max = {max:?} }}]\n\n[start]"),
        1,
    );
    Mission::from_toml_str(&text).expect("zone 1 sees the face past the wall")
}

/// The fraction of the south face seen, by ray casting from first principles: the centres of
/// a 0.25 m grid on the face, each seen when some shot's footprint (side `r(d)` around the
/// shot's projection) holds it and the segment to it misses every obstacle part.
fn seen_by_rays(mission: &Mission, samples: &[Sample]) -> f64 {
    let walls: Vec<_> = mission
        .obstacles
        .iter()
        .flat_map(|o| o.shape.parts.iter().copied())
        .collect();
    let n = 240;
    let mut seen = 0;
    for i in 0..n {
        for j in 0..n {
            let (x, z) = (
                225.0 + 60.0 * (i as f64 + 0.5) / n as f64,
                60.0 * (j as f64 + 0.5) / n as f64,
            );
            let q = nalgebra::Vector3::new(x, 180.0, z);
            seen += usize::from(samples.iter().any(|s| {
                let p = s.position();
                let half = (180.0 - p.y) * (30f64.to_radians()).tan();
                (x - p.x).abs() <= half
                    && (z - p.z).abs() <= half
                    && walls.iter().all(|w| !w.segment_intersects(&p, &q))
            }));
        }
    }
    seen as f64 / (n * n) as f64
}

#[test]
fn pictures_taken_through_a_wall_count_nothing() {
    // Nine shots from 45 m (behind the wall): p_d(45) = 1 - 28/75 = 0.63 >= 0.5 and
    // r(45) = 52 m, so in the open they search the whole face.
    let shots = grid(45.0, &[]);
    let open = walled([100.0, 140.0, 0.0], [101.0, 142.0, 1.0]);
    let f = judge(&open, &Trajectory::new(shots.clone())).objects[0].faces[0].clone();
    assert!(f.searched && f.shots_used == 9, "{f:?}");
    // A wall wider and taller than the face between them: nothing is seen.
    let wall = walled([200.0, 140.0, 0.0], [310.0, 142.0, 100.0]);
    let f = judge(&wall, &Trajectory::new(shots.clone())).objects[0].faces[0].clone();
    assert_eq!(f.covered_fraction, 0.0, "{f:?}");
    assert_eq!(f.shots_used, 0);
    assert_eq!(f.min_p_detect, None);
    assert_eq!(seen_by_rays(&wall, &shots), 0.0);
    // The same shots from 22 m, in front of the wall, see it all.
    let f = judge(&wall, &Trajectory::new(grid(22.0, &[]))).objects[0].faces[0].clone();
    assert!(f.searched, "{f:?}");
}

#[test]
fn a_wall_hiding_part_of_the_face_hides_what_rays_say() {
    // A wall before the west half of the face (x <= 255) and below z = 40: from 45 m, the
    // face is seen where rays pass beside or above it.
    let wall = walled([200.0, 140.0, 0.0], [255.0, 142.0, 40.0]);
    let shots = grid(45.0, &[]);
    let f = judge(&wall, &Trajectory::new(shots.clone())).objects[0].faces[0].clone();
    let rays = seen_by_rays(&wall, &shots);
    assert!(rays > 0.3 && rays < 0.95, "{rays}");
    assert!(!f.searched);
    // The judge's exact pieces against the grid's: the grid's cells straddling a shadow's
    // edge (0.25 m) and the judge's undecided slivers (52 / 256 = 0.2 m) are the difference.
    assert!(
        (f.covered_fraction - rays).abs() < 0.01,
        "{} vs {rays}",
        f.covered_fraction
    );
}
