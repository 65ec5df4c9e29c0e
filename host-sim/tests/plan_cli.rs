//! `host-sim plan` on a paper mission, as a user runs it; the written trajectory is judged
//! again from the file, so the report cannot say what the samples do not show.

use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use host_sim::judge::judge;
use host_sim::trajectory::Trajectory;
use planner_core::mission::Mission;

mod support;

use support::{plan, plan_exiting, ROOT};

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
    // Two steps of flight: the search cannot finish; the run ends and says so (exit 1).
    let (out, _, report) = plan_exiting(
        "missions/paper-q09.toml",
        &["--max-steps", "2"],
        "host-sim-plan-short",
        1,
    );
    std::fs::remove_dir_all(&out).unwrap();
    assert_eq!(report["verdict"]["all_faces_searched"], false);
    assert_eq!(report["verdict"]["passed"], false);
    assert_eq!(
        report["verdict"]["goal_reached_step"],
        serde_json::Value::Null
    );
}

// The paper's experiments (sec 6.2), each flown by `host-sim plan` and asserted on the
// judge's verdict, the goal by the paper's `T` included. A node limit, not the clock, bounds
// each window, so a flight is the same on any machine (docs/results.md has the figures).
const DETERMINISTIC: &[&str] = &["--max-nodes", "2000", "--budget-ms", "60000"];

/// Flies a paper mission; returns the report and the judged trajectory.
fn experiment(name: &str) -> (serde_json::Value, Trajectory) {
    let (out, _, report) = plan(&format!("missions/{name}.toml"), DETERMINISTIC, name);
    let file = std::fs::File::open(out.join("trajectory.csv")).unwrap();
    let trajectory = Trajectory::read_csv(file).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
    (report, trajectory)
}

/// Every face searched at `p_d >= q`, no collision, in the goal by the mission's `T` and to
/// the end.
fn assert_searched_safely_and_home(report: &serde_json::Value, q: f64) {
    let v = &report["verdict"];
    assert_eq!(v["all_faces_searched"], true, "{v}");
    assert!(v["min_p_detect"].as_f64().unwrap() >= q, "{v}");
    assert_eq!(v["collisions"], 0, "{v}");
    assert_eq!(v["bounds"]["input_violations"], 0, "{v}");
    assert_eq!(v["bounds"]["velocity_violations"], 0, "{v}");
    assert!(v["goal"]["held_from_step"].is_u64(), "{v}");
    assert_eq!(v["goal"]["held_by_deadline"], true, "{v}");
    assert_eq!(report["cubes_visited"], report["cubes_total"]);
}

fn zone(report: &serde_json::Value) -> (u64, u64, f64) {
    let z = &report["zones"][0];
    (
        z["zone"].as_u64().unwrap(),
        z["cubes"].as_u64().unwrap(),
        z["p_detect"].as_f64().unwrap(),
    )
}

#[test]
fn q09_on_four_faces_flies_zone_1_and_searches_all_36_cells_within_90_steps() {
    let (report, _) = experiment("paper-q09");
    assert_eq!(report["verdict"]["goal"]["latest_step"], 90);
    assert_eq!(zone(&report).0, 1);
    assert_eq!(zone(&report).1, 36);
    assert_searched_safely_and_home(&report, 0.9);
}

#[test]
fn q07_flies_a_zone_with_fewer_cells_that_still_guarantees_0_7() {
    let (report, _) = experiment("paper-q07");
    let (_, cubes, p) = zone(&report);
    assert!(cubes < 36, "{cubes}");
    assert!(p >= 0.7, "{p}");
    assert_searched_safely_and_home(&report, 0.7);
}

#[test]
fn time_weight_reaches_the_goal_earlier_and_energy_weight_flies_smoother() {
    let (time, _) = experiment("paper-weights-time");
    let (energy, _) = experiment("paper-weights-energy");
    assert_searched_safely_and_home(&time, 0.25);
    assert_searched_safely_and_home(&energy, 0.25);
    let held = |r: &serde_json::Value| r["verdict"]["goal"]["held_from_step"].as_u64().unwrap();
    let ifp = |r: &serde_json::Value| r["verdict"]["energy_ifp_n2"].as_f64().unwrap();
    assert!(
        held(&time) < held(&energy),
        "{} {}",
        held(&time),
        held(&energy)
    );
    assert!(ifp(&energy) < ifp(&time), "{} {}", ifp(&energy), ifp(&time));
}

#[test]
fn one_face_is_searched_from_the_front_from_above_and_from_the_side_within_35_steps() {
    for name in ["paper-face-front", "paper-face-above", "paper-face-side"] {
        let (report, _) = experiment(name);
        assert_searched_safely_and_home(&report, 0.9);
        let goal = &report["verdict"]["goal"];
        assert_eq!(goal["latest_step"], 35, "{name}: {goal}");
        // The rehearsal kept the flight it flew: on the nominal model, with the windows
        // bounded by nodes, the judge sees the goal held from the step it rehearsed.
        let rehearsal = &report["rehearsal"];
        assert!(
            rehearsal["candidates"].as_array().unwrap().len() >= 2,
            "{rehearsal}"
        );
        assert_eq!(
            rehearsal["chosen"]["goal_step"], goal["held_from_step"],
            "{name}: {rehearsal}"
        );
    }
}

/// The wall's box (the missions' only obstacle).
fn wall(name: &str) -> planner_core::geometry::Cuboid {
    let mission = Mission::load(format!("{ROOT}/missions/{name}.toml")).unwrap();
    mission.obstacles[0].shape.parts[0]
}

#[test]
fn a_wall_across_the_world_is_flown_over() {
    let (report, trajectory) = experiment("paper-obstacle-over");
    assert_searched_safely_and_home(&report, 0.25);
    let wall = wall("paper-obstacle-over");
    let over_it = trajectory.samples.iter().any(|s| {
        let p = s.position();
        wall.min.y <= p.y && p.y <= wall.max.y && p.z > wall.max.z
    });
    assert!(over_it, "never above the wall");
}

#[test]
fn with_the_ceiling_at_the_walls_top_it_is_flown_around() {
    let (report, trajectory) = experiment("paper-obstacle-around");
    assert_searched_safely_and_home(&report, 0.25);
    let wall = wall("paper-obstacle-around");
    let beside = trajectory.samples.iter().any(|s| {
        let p = s.position();
        wall.min.y <= p.y && p.y <= wall.max.y && (p.x < wall.min.x || p.x > wall.max.x)
    });
    assert!(beside, "never passed beside the wall");
    assert!(trajectory.samples.iter().all(|s| s.position().z <= 60.0));
}

#[test]
fn two_objects_are_both_searched() {
    let (report, _) = experiment("paper-two-objects");
    assert_eq!(report["zones"].as_array().unwrap().len(), 2);
    let v = &report["verdict"];
    assert_eq!(v["objects"].as_array().unwrap().len(), 2);
    assert_searched_safely_and_home(&report, 0.25);
}

#[test]
fn a_long_plan_stops_at_once_on_sigterm() {
    // paper-q09's rehearsal runs for minutes; asked to stop a second in, `plan` must end
    // within seconds, by the signal (it holds no shared resource to clean up). SIGTERM
    // only: `plan` keeps SIGINT's inherited disposition, as any command does, and a shell
    // that starts a job in the background (CI under `nohup`, say) has it ignored.
    for signal in [libc::SIGTERM] {
        let out = std::env::temp_dir().join(format!("host-sim-stop-{}", std::process::id()));
        let mut child = Command::new(env!("CARGO_BIN_EXE_host-sim"))
            .args(["plan", "missions/paper-q09.toml", "--out"])
            .arg(&out)
            .current_dir(ROOT)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("host-sim runs");
        std::thread::sleep(Duration::from_secs(1));
        assert!(
            child.try_wait().unwrap().is_none(),
            "the plan ended by itself"
        );
        // SAFETY: kill(2) on the pid of a child we have not reaped.
        unsafe { libc::kill(child.id() as libc::pid_t, signal) };
        let deadline = Instant::now() + Duration::from_secs(10);
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if Instant::now() > deadline {
                child.kill().ok();
                panic!("plan ran on for 10 s after signal {signal}");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        assert_eq!(status.signal(), Some(signal), "{status:?}");
        std::fs::remove_dir_all(&out).ok();
    }
}

#[test]
fn a_partial_search_passes_on_what_it_searched_and_reports_each_face_left_out() {
    let (out, stdout, report) = plan(
        "missions/own-partial-search.toml",
        &[
            "--no-rehearsal",
            "--max-nodes",
            "100",
            "--budget-ms",
            "60000",
        ],
        "host-sim-partial",
    );
    assert!(
        stdout.contains("PASSED (partial search: 5 face(s) left out)"),
        "{stdout}"
    );
    let mission = Mission::load(format!("{ROOT}/missions/own-partial-search.toml")).unwrap();
    let left_out = report["unsearchable"]
        .as_array()
        .expect("the faces left out");
    assert_eq!(left_out.len(), mission.unsearchable.len());
    for (entry, u) in left_out.iter().zip(&mission.unsearchable) {
        assert_eq!(entry["object"], u.object.as_str());
        assert_eq!(entry["face"], u.face.name());
        assert_eq!(entry["searchable"], false);
        assert_eq!(entry["reason"], u.reason.to_string());
        assert!(stdout.contains(&format!(
            "not searched (partial search): {} {} face: {}",
            u.object,
            u.face.name(),
            u.reason
        )));
    }
    // The faces searched are judged again from the file: every one of them searched.
    let file = std::fs::File::open(out.join("trajectory.csv")).unwrap();
    let again = judge(&mission, &Trajectory::read_csv(file).unwrap());
    assert!(again.passed && again.all_faces_searched, "{again:?}");
    std::fs::remove_dir_all(&out).unwrap();
}
