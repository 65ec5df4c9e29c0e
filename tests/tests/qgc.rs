//! `host-sim plan MISSION --export-qgc FILE`: the planned flight as a QGroundControl plan
//! (docs/protocol.md, "Ground stations"). The plan file is read back with serde_json and
//! checked against the plan's own `trajectory.csv`: one waypoint per sample after the start,
//! at its position (lat/lon converted back at the origin), a capture after each sample where
//! the camera fired, numbered 1, 2, ..., and the goal last.

use std::process::Command;

use searchplan_tests::{bin, Isolation, ROOT};

/// Metres per degree of latitude on WGS84's equatorial sphere: R * pi / 180.
const M_PER_DEG: f64 = 6_378_137.0 * std::f64::consts::PI / 180.0;

#[test]
fn the_plan_file_has_a_waypoint_per_period_and_a_capture_per_picture() {
    let iso = Isolation::new("qgc");
    let file = iso.root.join("face-side.plan");
    let (lat0, lon0, alt0) = (10.0, 20.0, 100.0);
    let run = Command::new(bin("host-sim"))
        .args(["plan", "missions/paper-face-side.toml", "--no-rehearsal"])
        .arg("--out")
        .arg(&iso.out)
        .arg("--export-qgc")
        .arg(&file)
        .args(["--origin", &format!("{lat0},{lon0},{alt0}")])
        .current_dir(ROOT)
        .output()
        .expect("host-sim runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).expect("the plan file")).unwrap();
    assert_eq!(plan["fileType"], "Plan");
    assert_eq!(plan["version"], 1);
    let mission = &plan["mission"];
    assert_eq!(mission["version"], 2);
    assert_eq!(
        mission["plannedHomePosition"],
        serde_json::json!([lat0, lon0, alt0])
    );
    let items = mission["items"].as_array().unwrap();

    // The plan's samples, from its CSV: x, y, z and whether the camera fired.
    let csv = std::fs::read_to_string(iso.out.join("trajectory.csv")).unwrap();
    let rows: Vec<(f64, f64, f64, bool)> = csv
        .lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            let n = |i: usize| f[i].parse::<f64>().unwrap();
            (n(1), n(2), n(3), f[11] == "1")
        })
        .collect();
    let pictures = rows.iter().skip(1).filter(|r| r.3).count();
    assert!(pictures > 0);
    let waypoints: Vec<&serde_json::Value> = items.iter().filter(|i| i["command"] == 16).collect();
    let captures: Vec<&serde_json::Value> = items.iter().filter(|i| i["command"] == 2000).collect();
    assert_eq!(waypoints.len(), rows.len() - 1);
    assert_eq!(captures.len(), pictures);
    assert_eq!(items.len(), waypoints.len() + captures.len());

    // In order: each sample's waypoint, then its capture if the camera fired there.
    let mut next = items.iter();
    let mut number = 0;
    for (x, y, z, fired) in rows.iter().skip(1) {
        let wp = next.next().unwrap();
        assert_eq!(wp["type"], "SimpleItem");
        assert_eq!(wp["command"], 16);
        assert_eq!(wp["frame"], 3, "relative altitude");
        let p = wp["params"].as_array().unwrap();
        let (lat, lon, alt) = (
            p[4].as_f64().unwrap(),
            p[5].as_f64().unwrap(),
            p[6].as_f64().unwrap(),
        );
        let north = (lat - lat0) * M_PER_DEG;
        let east = (lon - lon0) * M_PER_DEG * lat0.to_radians().cos();
        assert!((north - y).abs() < 0.01 && (east - x).abs() < 0.01, "{wp}");
        assert!((alt - z).abs() < 1e-9);
        if *fired {
            number += 1;
            let c = next.next().unwrap();
            assert_eq!(c["command"], 2000);
            assert_eq!(c["params"][2], 1, "one image");
            assert_eq!(c["params"][3], number, "its number");
        }
    }
    // The goal last: the last waypoint, converted back, lies in the mission's goal region.
    let mission =
        planner_core::mission::Mission::load(format!("{ROOT}/missions/paper-face-side.toml"))
            .unwrap();
    let last = waypoints.last().unwrap()["params"].as_array().unwrap();
    let (lat, lon, alt) = (
        last[4].as_f64().unwrap(),
        last[5].as_f64().unwrap(),
        last[6].as_f64().unwrap(),
    );
    let goal = planner_core::geometry::Point::new(
        (lon - lon0) * M_PER_DEG * lat0.to_radians().cos(),
        (lat - lat0) * M_PER_DEG,
        alt,
    );
    assert!(mission.goal.region.contains_closed(&goal), "{goal:?}");
}
