//! `host-sim fly` outdoors: steady wind from every side, Dryden turbulence and a gust, and a
//! GPS-grade state sensor, each against a real onboard process, lock-step, judged by the
//! simulator (issue "A closed loop that holds up outdoors"; figures for every paper
//! mission in docs/results.md).
//!
//! The flights fly paper-face-side with onboard's defaults (no rehearsal, so that each is a
//! few seconds): what is checked is the loop under disturbance, not the flight plan.

use searchplan_tests::{assert_passed, Isolation};

const SIDE: &str = "missions/paper-face-side.toml";

/// One flight at a time: the windows are bounded by wall time.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Flies face-side with `args`; asserts the judge passed it, every face searched at its `Q`
/// and the vehicle never below the ground nor out of the world; returns the mission time.
fn flies(tag: &str, args: &[&str]) -> f64 {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let iso = Isolation::new(tag);
    let mut all = vec!["--no-rehearsal"];
    all.extend_from_slice(args);
    let (run, report) = iso.fly(SIDE, &all);
    assert_passed(&run, &report);
    let verdict = &report["verdict"];
    assert_eq!(verdict["all_faces_searched"], true, "{tag}: {verdict}");
    let bounds = &verdict["bounds"];
    assert_eq!(bounds["outside_world"], 0, "{tag}: {bounds}");
    assert_eq!(bounds["outside_envelope"], 0, "{tag}: {bounds}");
    assert_eq!(report["link"]["end"], "done", "{tag}: {}", report["link"]);
    let time = verdict["mission_time_s"].as_f64().unwrap();
    println!("{tag} {args:?}: mission time {time} s");
    time
}

#[test]
fn steady_wind_of_12_mps_from_each_of_8_directions_is_flown_through() {
    let d = 12.0 / 2f64.sqrt();
    for (k, (x, y)) in [
        (12.0, 0.0),
        (d, d),
        (0.0, 12.0),
        (-d, d),
        (-12.0, 0.0),
        (-d, -d),
        (0.0, -12.0),
        (d, -d),
    ]
    .into_iter()
    .enumerate()
    {
        let wind = format!("--wind={x:.3},{y:.3},0");
        flies(&format!("wind{k}"), &[&wind]);
    }
}

#[test]
fn a_steady_8_mps_wind_costs_at_most_a_quarter_more_time_than_calm() {
    let calm = flies("calm", &[]);
    for (k, wind) in ["--wind=8,0,0", "--wind=0,-8,0"].into_iter().enumerate() {
        let windy = flies(&format!("w8_{k}"), &[wind]);
        assert!(
            windy <= 1.25 * calm,
            "{wind}: {windy} s against {calm} s calm"
        );
    }
}

#[test]
fn moderate_dryden_turbulence_on_8_mps_and_a_gust_are_flown_through() {
    flies(
        "turb",
        &["--wind=8,0,0", "--turbulence", "moderate", "--seed", "3"],
    );
    flies(
        "gust",
        &["--wind=8,0,0", "--gust=0,10,0", "--gust-at", "10"],
    );
}

#[test]
fn with_gps_grade_noise_the_filtered_states_search_every_cell() {
    // Position sigma 2 m, velocity 0.5 m/s, on every state onboard receives; onboard is told
    // the deviations and filters. Unfiltered, the vehicle went below the ground, and pictures
    // triggered on noisy fixes left parts of faces unsearched.
    for seed in ["1", "2"] {
        flies(&format!("gps{seed}"), &["--noise-m", "2", "--seed", seed]);
    }
}

#[test]
fn a_downdraft_beyond_the_climb_margin_aborts_the_flight_with_its_reason() {
    // The paper's vehicle climbs with 2.1 N to spare: a 3 m/s downdraft takes 2.0 N of it,
    // leaving a climb of 0.2 m/s at most. onboard's estimate of the push says so within
    // seconds (the progress monitor alone aborts after 24 periods, NoProgress), and the
    // flight ends there, not at the time limit.
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let iso = Isolation::new("downdraft");
    let (run, report) = iso.fly(SIDE, &["--no-rehearsal", "--wind=0,0,-3"]);
    assert!(!run.status.success());
    let link = &report["link"];
    assert_eq!(link["end"], "planner_aborted", "{link}");
    let reasons = link["hold_reasons_seen"].as_array().unwrap();
    assert!(reasons.iter().any(|r| r == "Overpowered"), "{link}");
    let end = report["verdict"]["mission_time_s"].as_f64().unwrap();
    assert!(end < 20.0, "ended at {end} s");
    let log = String::from_utf8_lossy(&run.stderr);
    assert!(
        log.contains("of the thrust margin, less than 10%: aborting"),
        "{log}"
    );
}

#[test]
fn a_sensor_margin_deeper_than_the_regions_refuses_the_mission_at_its_start() {
    // GPS-grade noise with a 0.5 m drifting bias: a picture counts only with the estimate
    // 3 sqrt(0.14^2 + 0.5^2) = 1.56 m inside its region, and face-side's regions are 1.2 m
    // half-deep. Flown, no picture could ever count and the flight would end at the
    // progress monitor's abort; onboard refuses it at once, with the figures.
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let iso = Isolation::new("shallow");
    let args = ["--no-rehearsal", "--noise-m", "2", "--noise-bias-m", "0.5"];
    let (run, report) = iso.fly(SIDE, &args);
    assert!(!run.status.success());
    let link = &report["link"];
    assert_eq!(link["end"], "planner_aborted", "{link}");
    let reasons = link["hold_reasons_seen"].as_array().unwrap();
    assert!(reasons.iter().any(|r| r == "Unflyable"), "{link}");
    assert_eq!(report["verdict"]["collisions"], 0);
    let log = String::from_utf8_lossy(&run.stderr);
    assert!(
        log.contains("margin of 1.56 m is not less than the half-depth of 1.20 m"),
        "{log}"
    );
}
