//! `host-sim fly --link mavlink`: the simulated autopilot talks MAVLink v2 over UDP loopback
//! to `searchplan-bridge`, which talks iceoryx2 to onboard (docs/protocol.md, "MAVLink").
//! The same mission flown over iceoryx2 alone is the reference: the verdict and the step the
//! goal is held from must agree (within 2 steps, the target of issue 18), and so must the
//! pictures. In real time, the autopilot must hear setpoints at 20 Hz or more.

use searchplan_tests::{assert_held_for_a_stale_state, assert_passed, Isolation};

/// One flight at a time, as in `fly.rs`: a flight's rehearsal takes both cores.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Steps the goal may be held from later or earlier through the bridge (issue 18).
const GOAL_STEPS_APART: u64 = 2;

/// The step the flight held the goal from.
fn held_from(report: &serde_json::Value) -> u64 {
    report["verdict"]["goal"]["held_from_step"]
        .as_u64()
        .expect("held the goal")
}

fn flies_the_same_through_the_bridge(name: &str, tag: &str) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mission = format!("missions/{name}.toml");
    let direct = Isolation::new(&format!("{tag}i"));
    let (run, reference) = direct.fly(&mission, &[]);
    assert_passed(&run, &reference);
    assert!(reference["link"].get("mavlink").is_none());

    let bridged = Isolation::new(&format!("{tag}m"));
    let (run, report) = bridged.fly(&mission, &["--link", "mavlink"]);
    assert_passed(&run, &report);
    let link = &report["link"];
    assert_eq!(link["lock_step"], true);
    assert_eq!(link["end"], "done", "{link}");
    assert_eq!(link["lock_step_timeouts"], 0, "{link}");
    let (held, reference_held) = (held_from(&report), held_from(&reference));
    println!("{name}: goal held from step {held} through the bridge, {reference_held} direct");
    assert!(
        held.abs_diff(reference_held) <= GOAL_STEPS_APART,
        "{name}: held from {held} through the bridge, {reference_held} over iceoryx2"
    );
    assert_eq!(
        link["pictures"]["taken"], reference["link"]["pictures"]["taken"],
        "{link}"
    );
    assert_eq!(link["pictures"]["owed_at_end"], 0, "{link}");
    let mavlink = &link["mavlink"];
    assert_eq!(mavlink["garbage_datagrams"], 0, "{mavlink}");
    assert_eq!(mavlink["setpoints_refused"], 0, "{mavlink}");
    // A capture command per picture at least (retries are allowed).
    assert!(
        mavlink["capture_commands"].as_u64().unwrap()
            >= link["pictures"]["taken"].as_u64().unwrap(),
        "{mavlink}"
    );
    // PX4's rule: setpoints stream before offboard is requested.
    assert!(mavlink["mode_requests"].as_u64().unwrap() >= 1, "{mavlink}");
    assert!(
        mavlink["setpoints_before_mode_request"].as_u64().unwrap() > 0,
        "{mavlink}"
    );
}

#[test]
fn paper_face_side_flies_the_same_through_the_bridge() {
    flies_the_same_through_the_bridge("paper-face-side", "mvs");
}

#[test]
fn paper_q09_flies_the_same_through_the_bridge() {
    flies_the_same_through_the_bridge("paper-q09", "mvq");
}

/// In real time onboard streams at 20 Hz; the bridge re-sends the newest setpoint whenever
/// 40 ms pass without one, so the autopilot hears at least 20 Hz (docs/protocol.md).
#[test]
fn the_autopilot_hears_setpoints_at_20_hz_or_more_in_real_time() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let iso = Isolation::new("mvr");
    let (run, report) = iso.fly(
        "missions/paper-face-side.toml",
        &[
            "--link",
            "mavlink",
            "--speed",
            "1",
            "--no-rehearsal",
            "--time-limit-s",
            "10",
        ],
    );
    let link = &report["link"];
    assert!(
        link.is_object(),
        "no report: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(link["lock_step"], false);
    let received = link["setpoints_received"].as_f64().unwrap();
    let wall = link["wall_s"].as_f64().unwrap();
    let rate = received / wall;
    let gaps = &link["setpoint_gap_ms"];
    println!("setpoints at the autopilot: {rate:.1} Hz over {wall:.1} s; gaps {gaps}");
    assert!(rate >= 20.0, "{rate} Hz: {link}");
    assert!(gaps["median"].as_f64().unwrap() <= 50.0, "{gaps}");
    assert_eq!(link["failsafe"]["engaged"], 0, "{link}");
}

/// The MAVLink link falls silent (no state messages for 1.5 s of FC time): the bridge
/// publishes no states, so onboard holds as for a silent flight controller (StaleState),
/// then resumes when the link does, and the flight still passes (docs/protocol.md,
/// "MAVLink", link loss).
#[test]
fn a_silent_mavlink_link_gets_a_stale_state_hold_and_the_flight_resumes() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let iso = Isolation::new("mvp");
    let (run, report) = iso.fly(
        "missions/paper-face-side.toml",
        &["--link", "mavlink", "--pause-at", "5", "--pause-for", "1.5"],
    );
    let link = &report["link"];
    assert_held_for_a_stale_state(link);
    assert_passed(&run, &report);
    assert_eq!(link["end"], "done", "{link}");
}
