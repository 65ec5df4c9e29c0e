//! `host-sim fly` against a real onboard process, lock-step: every mission in `missions/`
//! passes the judge, flown with the flight plan the ground rehearsed for it, no later than
//! the rehearsal said it would be (docs/design.md §7).

use planner_core::mission::Mission;
use searchplan_tests::{assert_passed, Isolation, ROOT};

/// How much later than its rehearsal on the nominal model a flight may hold the goal: the
/// target of issue "Flown as planned" (fly's goal step at most 1.10 times plan's).
const LATE_FACTOR: f64 = 1.10;

/// One flight at a time: a flight's rehearsal takes both cores, and its windows are bounded
/// by wall time, so two flights at once would fly each other's load.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn flies_as_rehearsed(name: &str) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // A short tag: iceoryx2's socket paths (root and prefix) must stay under 108 bytes.
    let index = FLOWN.iter().position(|f| *f == name).unwrap();
    let iso = Isolation::new(&format!("fly{index}"));
    let (run, report) = iso.fly(&format!("missions/{name}.toml"), &[]);
    assert_passed(&run, &report);
    let link = &report["link"];
    assert_eq!(link["lock_step"], true);
    assert_eq!(link["end"], "done", "{link}");
    let log = String::from_utf8_lossy(&run.stderr);
    assert_eq!(
        link["lock_step_timeouts"], 0,
        "{link}\nonboard's and host-sim's log:\n{}",
        log
    );
    assert!(report["planning"]["windows"].as_u64().unwrap() > 0);
    // onboard's status carries each window's solids (contract v6): never one left out, at
    // least the searched object near it, at most every solid of the mission.
    let planning = &report["planning"];
    assert_eq!(planning["fallbacks"]["solids_left_out"], 0, "{planning}");
    let most = planning["most_solids_in_window"].as_u64().expect("solids");
    let mission = Mission::load(format!("{ROOT}/missions/{name}.toml")).unwrap();
    // Every obstacle part and every part of an object of interest.
    let solids = mission.sight_solids().len();
    assert!(most >= 1 && most as usize <= solids, "{most} of {solids}");
    for figure in ["trajectory.csv", "scene-top.svg", "position.svg"] {
        assert!(iso.out.join(figure).is_file(), "{figure}");
    }
    let goal = &report["verdict"]["goal"];
    let held = goal["held_from_step"].as_u64().expect("held the goal");
    let deadline = goal["latest_step"].as_u64().unwrap();
    let chosen = &report["rehearsal"]["chosen"];
    let rehearsed = chosen["goal_step"]
        .as_u64()
        .expect("the rehearsal held the goal");
    println!(
        "{name}: held from step {held} (rehearsed {rehearsed}, T {deadline}); tracking {}",
        link["tracking"]
    );
    assert!(
        held as f64 <= (LATE_FACTOR * rehearsed as f64).ceil(),
        "{name}: held from {held}, rehearsed {rehearsed}"
    );
    if rehearsed <= deadline {
        assert!(
            held <= deadline,
            "{name}: rehearsed by T = {deadline}, flown {held}"
        );
    }
}

macro_rules! missions {
    ($($test:ident => $file:literal,)*) => {
        $(
            #[test]
            fn $test() {
                flies_as_rehearsed($file);
            }
        )*
        /// The missions flown above.
        const FLOWN: &[&str] = &[$($file),*];
    };
}

missions! {
    paper_face_above => "paper-face-above",
    paper_face_front => "paper-face-front",
    paper_face_side => "paper-face-side",
    paper_obstacle_around => "paper-obstacle-around",
    paper_obstacle_over => "paper-obstacle-over",
    paper_q07 => "paper-q07",
    paper_q09 => "paper-q09",
    paper_two_objects => "paper-two-objects",
    paper_weights_energy => "paper-weights-energy",
    paper_weights_time => "paper-weights-time",
    city_block => "city-block",
    own_compound_obstacle => "own-compound-obstacle",
    own_fenced_yard => "own-fenced-yard",
    own_l_block => "own-l-block",
    own_light_quad => "own-light-quad",
    own_long_block => "own-long-block",
    own_moving_start => "own-moving-start",
    own_partial_search => "own-partial-search",
    own_rooftop => "own-rooftop",
    own_small_house => "own-small-house",
    own_tall_tower => "own-tall-tower",
    own_three_objects => "own-three-objects",
}

/// Mission files flown without the ground's rehearsal, on onboard's defaults: their
/// rehearsal is too slow to fly before a flight (own-dense-block's windows, searched to the
/// node limit, take over 20 minutes: issue 14), so `host-sim fly --no-rehearsal` flies them,
/// and they must pass and hold the goal by T.
const NOT_REHEARSED: &[&str] = &["own-dense-block"];

#[test]
fn a_dense_block_flies_on_onboards_defaults_and_holds_the_goal_by_t() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for (index, name) in NOT_REHEARSED.iter().enumerate() {
        let iso = Isolation::new(&format!("flyd{index}"));
        let (run, report) = iso.fly(&format!("missions/{name}.toml"), &["--no-rehearsal"]);
        assert_passed(&run, &report);
        assert_eq!(report["link"]["end"], "done", "{}", report["link"]);
        assert_eq!(report["planning"]["fallbacks"]["solids_left_out"], 0);
        let goal = &report["verdict"]["goal"];
        let held = goal["held_from_step"].as_u64().expect("held the goal");
        // Before the monitor added up its gains (docs/design.md §6) onboard aborted this one
        // at 23 s, 8 of 28 cubes seen, for no progress while it flew at full speed.
        assert!(
            held <= goal["latest_step"].as_u64().unwrap(),
            "{name}: {goal}"
        );
    }
}

/// Mission files that show a refusal at load (line of sight, docs/design.md §12): not flown;
/// `host-sim/tests/exit_codes.rs` checks that every command refuses them.
const REFUSED_AT_LOAD: &[&str] = &["own-walled-face"];

/// Fleet missions (docs/design.md §16), flown with `host-sim fly` as one run of several
/// onboards, with these arguments: every vehicle passes, every face is searched on the union
/// of the pictures and the vehicles keep their separation (`tests/fleet.rs` checks one fleet
/// from its files). The city block's shares are not rehearsed: one share's rehearsal ran
/// over 10 minutes (issue 14).
const FLEETS: &[(&str, &[&str])] = &[
    ("fleet-q09", &[]),
    ("fleet-two-objects", &["--wind", "8,0,0"]),
    ("own-fleet-city-block", &["--no-rehearsal"]),
    ("own-fleet-three-objects", &[]),
];

#[test]
fn every_fleet_flies_and_passes_as_one() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for (index, (name, args)) in FLEETS.iter().enumerate() {
        let iso = Isolation::new(&format!("fleet{index}"));
        let (run, report) = iso.fly(&format!("missions/{name}.toml"), args);
        assert!(
            run.status.success(),
            "{name}: {:?}\n{}\n{}\n{report}",
            run.status,
            String::from_utf8_lossy(&run.stdout),
            String::from_utf8_lossy(&run.stderr)
                .lines()
                .filter(|l| !l.starts_with("onboard:"))
                .collect::<Vec<_>>()
                .join("\n"),
        );
        assert_eq!(report["passed"], true, "{name}: {report}");
        let least = report["least_separation"]["distance_m"].as_f64().unwrap();
        assert!(
            least >= report["separation_m"].as_f64().unwrap(),
            "{name}: {report}"
        );
        for v in report["vehicles"].as_array().unwrap() {
            assert_eq!(v["passed"], true, "{name}: {v}");
        }
        println!(
            "{name}: makespan step {}, least separation {least:.2} m",
            report["makespan_step"]
        );
    }
}

#[test]
fn every_mission_file_is_flown_here() {
    let mut files: Vec<String> = std::fs::read_dir(format!("{ROOT}/missions"))
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_suffix(".toml").map(str::to_owned)
        })
        .filter(|name| !REFUSED_AT_LOAD.contains(&name.as_str()))
        .collect();
    files.sort();
    let mut flown: Vec<String> = FLOWN
        .iter()
        .chain(NOT_REHEARSED)
        .map(|s| (*s).to_owned())
        .chain(FLEETS.iter().map(|(name, _)| (*name).to_owned()))
        .collect();
    flown.sort();
    assert_eq!(
        files, flown,
        "a mission file without its flight test, or the reverse"
    );
}
