//! `host-sim plan --reference` on the paper's one-face mission, and the rolling horizon
//! measured against it: its mission time (the step from which the judge sees the vehicle
//! hold the goal) must be within 15% of the reference P2 optimum's (the smallest horizon at
//! which our branch-and-bound finds P2 feasible with the goal reached at its last step).
//!
//! The reference is solved once (a minute per unsettled horizon) and shared by both tests.

use std::sync::OnceLock;

use host_sim::judge::judge;
use host_sim::nominal::{fly, FlightSettings};
use host_sim::trajectory::Trajectory;
use planner_core::mission::Mission;

mod support;

use support::{plan, ROOT};

fn mission(name: &str) -> Mission {
    Mission::load(format!("{ROOT}/missions/{name}.toml")).unwrap()
}

/// The reference flight of paper-face-front, checked as any flight is (once, for both
/// tests); returns its mission time in steps and whether the search proved it minimal.
fn reference_face_front() -> (f64, bool) {
    static REFERENCE: OnceLock<(f64, bool)> = OnceLock::new();
    *REFERENCE.get_or_init(solve_reference_face_front)
}

fn solve_reference_face_front() -> (f64, bool) {
    let (out, stdout, report) = plan(
        "missions/paper-face-front.toml",
        &["--reference"],
        "host-sim-reference",
    );
    eprintln!("{stdout}");
    let reference = &report["reference"];
    eprintln!(
        "reference attempts: {}",
        serde_json::to_string(&reference["attempts"]).unwrap()
    );
    let steps = reference["mission_steps"]
        .as_u64()
        .expect("a reference mission time");
    // The mission's own P2 at T, and the one solved at T', each with the constant its
    // objective adds to the file's stated in the header, as report.json states it.
    let binaries = |lp: &str| {
        lp.split("Binaries\n")
            .nth(1)
            .unwrap()
            .split_whitespace()
            .filter(|w| *w != "End")
            .count()
    };
    let offset = |lp: &str| -> f64 {
        let line = lp
            .lines()
            .find_map(|l| l.strip_prefix("\\ objective offset: "));
        line.and_then(|l| l.split(':').next()?.parse().ok())
            .expect("an objective offset line")
    };
    for (file, size, offset_key, what) in [
        (
            "p2-mission.lp",
            "p2_size",
            "p2_objective_offset",
            format!(
                "as specified: T = {},",
                mission("paper-face-front").horizon_steps
            ),
        ),
        (
            "p2.lp",
            "solved_size",
            "solved_objective_offset",
            format!("as solved by host-sim plan --reference: T' = {steps},"),
        ),
    ] {
        let lp = std::fs::read_to_string(out.join(file)).unwrap();
        // Every zone's selector in the mission's P2; the eligible ones only in the solved.
        assert_eq!(lp.contains("zs0_2"), file == "p2-mission.lp", "{file}");
        assert!(lp.starts_with("\\ written by planner-core"), "{file}");
        assert!(
            lp.lines().nth(1).unwrap().contains(&what),
            "{file}: {}",
            lp.lines().nth(1).unwrap()
        );
        assert_eq!(
            reference[size]["binaries"].as_u64().unwrap() as usize,
            binaries(&lp),
            "{file}"
        );
        assert_eq!(
            reference[offset_key].as_f64().unwrap(),
            offset(&lp),
            "{file}"
        );
    }

    // The reference flight is judged like any flight: searched, no collision, in the goal.
    let m = mission("paper-face-front");
    let csv = std::fs::File::open(out.join("trajectory.csv")).unwrap();
    let flown = Trajectory::read_csv(csv).unwrap();
    let verdict = judge(&m, &flown);
    assert!(verdict.all_faces_searched, "{verdict:?}");
    assert_eq!(verdict.collisions, 0, "{verdict:?}");
    assert_eq!(
        verdict.goal.held_from_step,
        Some(steps as u32),
        "{:?}",
        verdict.goal
    );
    for figure in ["scene-top.svg", "position.svg"] {
        assert!(out.join(figure).is_file(), "{figure}");
    }
    std::fs::remove_dir_all(&out).unwrap();
    (steps as f64, reference["proven_minimal"] == true)
}

#[test]
fn the_reference_p2_flight_of_one_face_is_written_and_passes_the_judge() {
    let (steps, _) = reference_face_front();
    // P2 is feasible within the paper's horizon.
    assert!(steps <= f64::from(mission("paper-face-front").horizon_steps));
}

#[test]
fn rolling_horizon_mission_time_is_within_15_percent_of_the_reference_p2() {
    let (steps, proven_minimal) = reference_face_front();
    let m = mission("paper-face-front");
    // The rolling horizon as `host-sim plan` flies it.
    let settings = FlightSettings::for_mission(&m);
    let flight = fly(&m, &settings, |_, _, _| {}).unwrap();
    let rh = judge(&m, &flight.trajectory);
    let rh_steps = rh
        .goal
        .held_from_step
        .expect("the rolling horizon ends in the goal") as f64;
    eprintln!(
        "paper-face-front: rolling horizon {rh_steps} steps, reference P2 {steps} steps \
         (proven minimal: {proven_minimal}), ratio {:.3}",
        rh_steps / steps
    );
    assert!(rh.all_faces_searched && rh.collisions == 0, "{rh:?}");
    assert!(
        rh_steps <= 1.15 * steps,
        "rolling horizon {rh_steps} steps > 1.15 x reference {steps} steps"
    );
}
