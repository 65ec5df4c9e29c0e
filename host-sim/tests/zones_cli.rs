//! `host-sim zones` on the paper's missions, as a user runs it.

use std::process::Command;

fn host_sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("host-sim runs")
}

#[test]
fn json_reports_the_papers_cube_counts() {
    let out = host_sim(&["zones", "missions/paper-q09.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let zones = report["objects"][0]["zones"].as_array().unwrap();
    let field = |name: &str| zones.iter().map(|z| z[name].clone()).collect::<Vec<_>>();
    assert_eq!(field("cubes"), [36, 16, 4]);
    assert_eq!(field("cell_m"), [20.0, 30.0, 60.0]);
    assert_eq!(field("depth_m"), [10.0, 26.0, 40.0]);
    assert_eq!(field("distance_m"), [17.0, 27.0, 53.0]);
    assert_eq!(field("meets_q"), [true, false, false]);
    assert!(zones[0]["p_detect"].as_f64().unwrap() >= 0.9);
}

#[test]
fn text_table_names_each_zone() {
    let out = host_sim(&["zones", "missions/paper-q07.toml"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("object building (Q = 0.7"), "{text}");
    assert_eq!(
        text.lines()
            .filter(|l| l.trim_end().ends_with("yes"))
            .count(),
        2,
        "{text}"
    );
}

#[test]
fn a_refused_mission_exits_with_the_reason() {
    let dir = std::env::temp_dir().join(format!("host-sim-zones-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../missions/paper-q09.toml"
    ))
    .unwrap()
    .replace("mass_kg = 3.35", "mass_kg = 0.0");
    std::fs::write(&bad, text).unwrap();
    let out = host_sim(&["zones", bad.to_str().unwrap()]);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("vehicle.mass_kg: must be positive, got 0"),
        "{err}"
    );
}
