//! Faults across the processes: a planner killed and restarted, a silent flight controller,
//! lost messages, malformed uploads, and a loaded machine.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use planner_core::mission::Mission;
use searchplan_link::contract::{UploadFrame, UploadReply};
use searchplan_link::services::{open_services, upload_publisher};
use searchplan_tests::{
    assert_held_for_a_stale_state, assert_passed, searching, stop, wait_for_status, Isolation, ROOT,
};

const SIDE: &str = "missions/paper-face-side.toml";

#[test]
fn a_planner_killed_mid_flight_leaves_the_vehicle_holding_and_a_restarted_one_resumes() {
    // Killed at 12 s, after the first picture (at about 10 s), and at 24 s, after five.
    for (kill, before) in [("12", 1), ("24", 5)] {
        let iso = Isolation::new(&format!("kill{kill}"));
        let (run, report) = iso.fly(
            SIDE,
            &["--kill-onboard-at", kill, "--restart-onboard-after", "3"],
        );
        let failsafe = &report["link"]["failsafe"];
        assert!(failsafe["engaged"].as_u64().unwrap() >= 1, "{failsafe}");
        // Held within the failsafe time (0.5 s) of the kill, one tick of slack.
        let first = failsafe["first_engaged_s"].as_f64().unwrap();
        let kill_s: f64 = kill.parse().unwrap();
        assert!(
            (kill_s..=kill_s + 0.5 + 0.021).contains(&first),
            "{failsafe}"
        );
        // Braking from flight speed, then holding: no farther from the hold point than
        // braking from top speed at full thrust takes, drag left out (10.8 m here; 9.6 m was
        // measured at 24 s once the planner flew the face faster, stop 18).
        let m = Mission::load(format!("{ROOT}/{SIDE}")).unwrap();
        let d = &m.dynamics;
        let v = d.velocity_mps.max.x;
        let braking_m = v * v / (2.0 * d.input_n.max.x.min(-d.input_n.min.x) / d.mass_kg);
        assert!(
            failsafe["max_excursion_m"].as_f64().unwrap() < braking_m,
            "{failsafe}: braking from top speed takes {braking_m:.1} m"
        );
        assert_passed(&run, &report);
        // The restarted planner resumes from the journal of the pictures the flight
        // controller took: it says how many, and photographs again at most the cube it was on
        // (a picture triggered and not yet acknowledged at the kill).
        let log = String::from_utf8_lossy(&run.stderr);
        let resumed = format!("resumed with {before} searched");
        assert!(log.contains(&resumed), "no '{resumed}' in:\n{log}");
        let shots = report["verdict"]["camera_shots"].as_u64().unwrap();
        let cubes = report["cubes_total"].as_u64().unwrap();
        assert!(
            (cubes..=cubes + 1).contains(&shots),
            "{shots} pictures for {cubes} cubes: {}",
            report["verdict"]
        );
    }
}

#[test]
fn a_planner_killed_for_good_ends_the_flight_in_a_hold() {
    let iso = Isolation::new("dead");
    let (run, report) = iso.fly(SIDE, &["--kill-onboard-at", "3"]);
    assert!(!run.status.success());
    let link = &report["link"];
    assert_eq!(link["end"], "onboard_died", "{link}");
    assert!(
        link["failsafe"]["max_excursion_m"].as_f64().unwrap() < 8.0,
        "{link}"
    );
}

#[test]
fn a_silent_flight_controller_gets_a_stale_state_hold_and_the_flight_resumes() {
    let iso = Isolation::new("pause");
    let (run, report) = iso.fly(SIDE, &["--pause-at", "5", "--pause-for", "1.5"]);
    let link = &report["link"];
    assert_held_for_a_stale_state(link);
    // After the pause the planner searched again.
    assert_passed(&run, &report);
}

/// One picture per cube, no more and no fewer, as the judge counts the shots; the FC
/// took as many, and onboard owes none at the end.
fn assert_one_picture_per_cube(report: &serde_json::Value) {
    assert_eq!(
        report["verdict"]["camera_shots"], report["cubes_total"],
        "{}",
        report["verdict"]
    );
    let pictures = &report["link"]["pictures"];
    assert_eq!(pictures["taken"], report["cubes_total"], "{pictures}");
    assert_eq!(pictures["owed_at_end"], 0, "{pictures}");
    assert_eq!(pictures["refused"], 0, "{pictures}");
}

#[test]
fn lost_setpoints_and_states_lose_no_picture() {
    let iso = Isolation::new("drops");
    // Three messages in ten lost, each way.
    let (run, report) = iso.fly(SIDE, &["--drop-rate", "0.3", "--seed", "2"]);
    let link = &report["link"];
    assert!(link["setpoints_dropped"].as_u64().unwrap() > 100, "{link}");
    assert!(link["states_dropped"].as_u64().unwrap() > 100, "{link}");
    assert_passed(&run, &report);
    assert_one_picture_per_cube(&report);
}

fn reply_to(
    publisher: &iceoryx2::port::publisher::Publisher<iceoryx2::prelude::ipc::Service, [u8], ()>,
    notifier: &iceoryx2::port::notifier::Notifier<iceoryx2::prelude::ipc::Service>,
    replies: &iceoryx2::port::subscriber::Subscriber<
        iceoryx2::prelude::ipc::Service,
        UploadReply,
        (),
    >,
    id: u64,
    bytes: &[u8],
) -> UploadReply {
    let frame = UploadFrame { id, mission: bytes };
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        let mut loan = publisher
            .loan_slice_uninit(frame.len())
            .unwrap()
            .write_from_fn(|_| 0);
        frame.write(loan.payload_mut());
        loan.send().unwrap();
        notifier.notify().unwrap();
        let resend = Instant::now() + Duration::from_millis(300);
        while Instant::now() < resend {
            while let Some(sample) = replies.receive().unwrap() {
                if sample.payload().upload_id == id {
                    return *sample.payload();
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    panic!("no reply to upload {id}");
}

#[test]
fn malformed_uploads_are_rejected_by_name_and_the_running_mission_flies_on() {
    let iso = Isolation::new("upload");
    // onboard waits for an upload; host-sim rehearses, connects and uploads the mission,
    // then flies it in real time (lock-step is over in about 2.5 s, before any upload).
    let mut onboard = iso.onboard(&[]);
    let fly = iso
        .fly_command(SIDE, &["--connect", "--speed", "1"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();

    let node = iso.link().node("ground").unwrap();
    let services = open_services(&node).unwrap();
    let publisher = upload_publisher(&services).unwrap();
    let notifier = services.upload.event.notifier_builder().create().unwrap();
    let replies = services.reply.data.subscriber_builder().create().unwrap();
    let statuses = services.status.data.subscriber_builder().create().unwrap();
    let before = wait_for_status(&statuses, searching, "searching");

    let garbage = [0xFFu8; 37];
    let reject = reply_to(&publisher, &notifier, &replies, 9001, &garbage);
    assert_eq!(reject.accepted, 0);
    assert!(
        reject.text().contains("not a mission upload"),
        "{}",
        reject.text()
    );

    let mission = Mission::load(format!("{ROOT}/{SIDE}")).unwrap();
    let mut spec = mission.spec().clone();
    spec.vehicle.dt_s = -1.0;
    let bytes = postcard::to_allocvec(&spec).unwrap();
    let reject = reply_to(&publisher, &notifier, &replies, 9002, &bytes);
    assert_eq!(reject.accepted, 0);
    assert!(
        reject.text().contains("mission refused"),
        "{}",
        reject.text()
    );
    assert!(
        reject.text().contains("dt_s"),
        "names the field: {}",
        reject.text()
    );

    // A status published after both refusals (those queued before are drained first) still
    // searches the same mission: the uploads reached a planner in flight, and did not
    // replace or restart its mission.
    while statuses.receive().unwrap().is_some() {}
    let after = wait_for_status(&statuses, |_| true, "after the uploads");
    assert!(
        searching(&after),
        "no longer searching after the uploads: {after:?}"
    );
    assert_eq!(after.targets_total, before.targets_total);
    assert!(
        after.targets_visited >= before.targets_visited,
        "{before:?} then {after:?}"
    );

    let out = fly.wait_with_output().unwrap();
    stop(&mut onboard, libc::SIGTERM);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(iso.out.join("report.json")).unwrap())
            .unwrap();
    assert_passed(&out, &report);
}

#[test]
fn on_a_loaded_machine_the_setpoints_keep_coming_and_the_budget_holds() {
    let iso = Isolation::new("load");
    // Two busy loops on both cores, for the length of the flight.
    let mut loads: Vec<_> = (0..2)
        .map(|_| {
            Command::new("taskset")
                .args(["-c", "0,1", "sh", "-c", "while :; do :; done"])
                .spawn()
                .expect("taskset runs")
        })
        .collect();
    let (run, report) = iso.fly(SIDE, &["--speed", "1"]);
    for load in &mut loads {
        stop(load, libc::SIGKILL);
    }
    let link = &report["link"];
    assert_eq!(link["lock_step"], false);
    assert!(
        link["setpoint_gap_ms"]["max"].as_f64().unwrap() < 500.0,
        "{link}"
    );
    assert_eq!(
        report["planning"]["deadline_misses"], 0,
        "{}",
        report["planning"]
    );
    assert_passed(&run, &report);
    assert_one_picture_per_cube(&report);
}
