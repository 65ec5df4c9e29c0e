//! `host-sim fly` against a real onboard process, lock-step: the paper's missions pass the
//! judge.

use searchplan_tests::{assert_passed, Isolation};

fn flies(mission: &str, tag: &str) -> serde_json::Value {
    let iso = Isolation::new(tag);
    let (run, report) = iso.fly(mission, &[]);
    assert_passed(&run, &report);
    let link = &report["link"];
    assert_eq!(link["lock_step"], true);
    assert_eq!(link["end"], "done", "{link}");
    assert_eq!(link["lock_step_timeouts"], 0, "{link}");
    assert!(report["planning"]["windows"].as_u64().unwrap() > 0);
    for figure in ["trajectory.csv", "scene-top.svg", "position.svg"] {
        assert!(iso.out.join(figure).is_file(), "{figure}");
    }
    println!(
        "{tag}: round trip {} ms, gaps {} ms",
        link["round_trip_ms"], link["setpoint_gap_ms"]
    );
    report
}

#[test]
fn one_face_from_the_side() {
    flies("missions/paper-face-side.toml", "side");
}

#[test]
fn the_paper_q09_mission() {
    flies("missions/paper-q09.toml", "q09");
}

#[test]
fn around_an_obstacle() {
    flies("missions/paper-obstacle-around.toml", "around");
}
