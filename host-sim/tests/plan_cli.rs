//! `host-sim plan` on a paper mission, as a user runs it; the written trajectory is judged
//! again from the file, so the report cannot say what the samples do not show.

use std::path::PathBuf;
use std::process::Command;

use host_sim::judge::judge;
use host_sim::trajectory::Trajectory;
use planner_core::mission::Mission;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// Runs `host-sim plan MISSION ARGS --out <tmp>/NAME` from the workspace root; returns the
/// output folder, stdout and the parsed report.json. The run must succeed.
fn plan(mission: &str, args: &[&str], name: &str) -> (PathBuf, String, serde_json::Value) {
    let out = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(["plan", mission])
        .args(args)
        .arg("--out")
        .arg(&out)
        .current_dir(ROOT)
        .output()
        .expect("host-sim runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report = std::fs::read_to_string(out.join("report.json")).unwrap();
    let stdout = String::from_utf8(run.stdout).unwrap();
    (out, stdout, serde_json::from_str(&report).unwrap())
}

#[test]
fn one_face_from_the_side_is_searched_without_collision_and_ends_in_the_goal() {
    // A node limit, not the clock, bounds each window: the same flight on any machine.
    let (out, stdout, report) = plan(
        "missions/paper-face-side.toml",
        &["--max-nodes", "100", "--budget-ms", "60000"],
        "host-sim-plan",
    );
    assert!(stdout.contains("cubes visited 9/9"), "{stdout}");
    let verdict = &report["verdict"];
    assert_eq!(verdict["all_faces_searched"], true, "{verdict}");
    assert_eq!(verdict["collisions"], 0);
    assert!(verdict["min_p_detect"].as_f64().unwrap() >= 0.9);
    assert!(verdict["goal"]["held_from_step"].is_u64(), "{verdict}");
    assert!(report["planning"]["window_ms"]["max"].as_f64().unwrap() > 0.0);
    for figure in [
        "scene-top.svg",
        "scene-side.svg",
        "position.svg",
        "inputs.svg",
    ] {
        assert!(out.join(figure).is_file(), "{figure}");
    }

    // Re-judge from trajectory.csv alone.
    let mission = Mission::load(format!("{ROOT}/missions/paper-face-side.toml")).unwrap();
    let file = std::fs::File::open(out.join("trajectory.csv")).unwrap();
    let again = judge(&mission, &Trajectory::read_csv(file).unwrap());
    std::fs::remove_dir_all(&out).unwrap();
    assert!(again.all_faces_searched);
    assert_eq!(again.collisions, 0);
    assert_eq!(
        serde_json::to_value(again.goal_reached_step).unwrap(),
        verdict["goal_reached_step"]
    );
}

#[test]
fn a_goal_no_path_reaches_in_time_ends_with_a_verdict_not_a_hang() {
    // Two steps of flight: the search cannot finish; the run ends and says so.
    let (out, _, report) = plan(
        "missions/paper-q09.toml",
        &["--max-steps", "2"],
        "host-sim-plan-short",
    );
    std::fs::remove_dir_all(&out).unwrap();
    assert_eq!(report["verdict"]["all_faces_searched"], false);
    assert_eq!(report["verdict"]["passed"], false);
    assert_eq!(
        report["verdict"]["goal_reached_step"],
        serde_json::Value::Null
    );
}
