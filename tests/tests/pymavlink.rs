//! The independent check of the bridge's bytes (issue 18): pymavlink, the MAVLink project's
//! Python implementation, plays the autopilot (`scripts/pymavlink-check.py`, in the venv of
//! `scripts/pymavlink-venv`); this test plays onboard on iceoryx2. pymavlink must decode
//! every datagram the bridge sends with its strict parser, and the bridge must take
//! pymavlink's HEARTBEAT, ATTITUDE, ATTITUDE_TARGET, LOCAL_POSITION_NED and
//! CAMERA_IMAGE_CAPTURED into the states onboard reads, and survive its garbage and NaN.
//! Without pymavlink (no Python, no PyPI) the test fails: it never skips.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use searchplan_link::contract::{Setpoint, SetpointMode, VehicleState, CONTRACT_VERSION};
use searchplan_link::services::open_services;
use searchplan_tests::{bin, stop, Isolation, ROOT};

/// The venv's python, set up by `scripts/pymavlink-venv`.
fn venv_python() -> PathBuf {
    let out = Command::new(format!("{ROOT}/scripts/pymavlink-venv"))
        .stderr(Stdio::inherit())
        .output()
        .expect("scripts/pymavlink-venv runs");
    assert!(
        out.status.success(),
        "scripts/pymavlink-venv failed: without pymavlink there is no independent check"
    );
    PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
}

/// The vehicle's mass the bridge is told, kilograms.
const MASS_KG: f64 = 1.5;

#[test]
fn pymavlink_decodes_every_message_the_bridge_sends_and_the_bridge_takes_pymavlinks() {
    let python = venv_python();
    // Built (on first use) before the check starts: it waits only 30 s for the bridge.
    let bridge_bin = bin("searchplan-bridge");
    let iso = Isolation::new("pym");
    let mut script = Command::new(&python)
        .arg(format!("{ROOT}/scripts/pymavlink-check.py"))
        .args(["--seconds", "4"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("the check starts");
    let mut lines = BufReader::new(script.stdout.take().unwrap()).lines();
    let port: u16 = lines
        .next()
        .expect("the check's port")
        .unwrap()
        .trim()
        .parse()
        .expect("a port number");

    // onboard's side: the setpoint's one writer, a state reader.
    let node = iso.link().node("pymavlink-onboard").unwrap();
    let services = open_services(&node).unwrap();
    let outlet = services.setpoint.outlet("setpoint publisher").unwrap();
    let states = services.state.data.subscriber_builder().create().unwrap();
    let mut bridge = Command::new(&bridge_bin)
        .args(["--mavlink", &format!("udpout:127.0.0.1:{port}")])
        .args(["--mass-kg", &MASS_KG.to_string(), "--autopilot", "px4"])
        .args(["--prefix", &iso.prefix])
        .arg("--root")
        .arg(&iso.root)
        .stdin(Stdio::null())
        .spawn()
        .expect("the bridge starts");

    // Answer every state with a Track setpoint: 5 m east, 10 m north, 20 m up, 3 m/s north,
    // climbing 1 m/s, facing east, hovering; picture 1 owed until acknowledged.
    let mut seen: Vec<VehicleState> = Vec::new();
    let started = Instant::now();
    let mut sequence = 0;
    while script.try_wait().unwrap().is_none() && started.elapsed() < Duration::from_secs(60) {
        while let Some(sample) = states.receive().unwrap() {
            let s = *sample.payload();
            seen.push(s);
            let sp = Setpoint {
                version: CONTRACT_VERSION,
                mode: SetpointMode::Track.into(),
                camera_shot: u32::from(s.shots_taken < 1),
                sequence,
                state_sequence: s.sequence,
                time_s: s.time_s,
                position_m: [5.0, 10.0, 20.0],
                velocity_mps: [0.0, 3.0, 1.0],
                force_n: [0.0, 0.0, MASS_KG * 9.81],
                heading_rad: 0.0,
                camera_axis: [0.0, 1.0, 0.0],
                run_id: s.run_id,
            };
            outlet.publisher.send_copy(sp).unwrap();
            let _ = outlet.notifier.notify();
            sequence += 1;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = script.wait().unwrap();
    let summary = lines.last().expect("the check's summary").unwrap();
    let alive = bridge.try_wait().unwrap().is_none();
    stop(&mut bridge, libc::SIGTERM);
    let summary: serde_json::Value = serde_json::from_str(&summary).expect("JSON");
    println!("pymavlink's summary: {summary}");
    assert!(alive, "the bridge died (garbage, NaN?)");
    assert!(status.success(), "pymavlink: {}", summary["errors"]);
    assert_eq!(summary["errors"], serde_json::json!([]));

    // Every kind of message the bridge sends, decoded.
    let received = &summary["received"];
    for kind in ["HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG"] {
        assert!(
            received[kind].as_u64().unwrap_or(0) > 0,
            "no {kind}: {received}"
        );
    }
    // At 50 states a second for 4 s, setpoints at least 20 a second.
    assert!(received["SET_POSITION_TARGET_LOCAL_NED"].as_u64().unwrap() >= 80);
    let commands = summary["commands"].as_array().unwrap();
    let command = |id: u64| {
        commands
            .iter()
            .find(|c| c[0] == id)
            .unwrap_or_else(|| panic!("no command {id}: {commands:?}"))
    };
    // MAV_CMD_IMAGE_START_CAPTURE: one image (param3), sequence number 1 (param4).
    let capture = command(2000);
    assert_eq!(
        (capture[3].as_f64(), capture[4].as_f64()),
        (Some(1.0), Some(1.0))
    );
    // MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: the axis north, level: pitch 0, yaw 0.
    let gimbal = command(1000);
    assert!(gimbal[1].as_f64().unwrap().abs() < 1e-4, "{gimbal}");
    assert!(gimbal[2].as_f64().unwrap().abs() < 1e-4, "{gimbal}");
    // MAV_CMD_DO_SET_MODE: PX4 offboard (custom main mode 6), after streaming.
    let mode = command(176);
    assert_eq!((mode[1].as_f64(), mode[2].as_f64()), (Some(1.0), Some(6.0)));
    assert_eq!(summary["captures"][0], 1);

    // The setpoint as pymavlink read it: NED, MAV_FRAME_LOCAL_NED, type_mask 2048 (yaw rate
    // ignored), hover force = no acceleration, facing east = NED yaw +90 degrees.
    let sp = &summary["setpoints"][0];
    let field = |name: &str| sp[name].as_f64().unwrap();
    assert_eq!(
        [field("x"), field("y"), field("z")],
        [10.0, 5.0, -20.0],
        "{sp}"
    );
    assert_eq!([field("vx"), field("vy"), field("vz")], [3.0, 0.0, -1.0]);
    for a in ["afx", "afy", "afz"] {
        assert!(field(a).abs() < 1e-5, "{sp}");
    }
    assert!(
        (field("yaw") - std::f64::consts::FRAC_PI_2).abs() < 1e-6,
        "{sp}"
    );
    assert_eq!(sp["type_mask"], 2048);
    assert_eq!(sp["coordinate_frame"], 1);

    // The states onboard read, from pymavlink's messages; the NaN one dropped.
    assert!(seen.len() >= 100, "{} states", seen.len());
    for s in &seen {
        assert_eq!(s.position_m, [5.0, 10.0, 20.0], "{s:?}");
        assert_eq!(s.velocity_mps, [0.0, 3.0, 1.0], "{s:?}");
        // ATTITUDE's yaw +90 degrees from north: facing east, ENU heading 0.
        assert!(s.heading_rad.abs() < 1e-6, "{s:?}");
        // Level at the hover thrust: the hover force.
        let f = s.applied_force_n;
        assert!(f[0].abs() < 1e-9 && f[1].abs() < 1e-9, "{s:?}");
        assert!((f[2] - MASS_KG * 9.81).abs() < 1e-4, "{s:?}");
    }
    assert!(seen.windows(2).all(|w| w[1].time_s > w[0].time_s));
    assert_eq!(
        seen.last().unwrap().shots_taken,
        1,
        "CAMERA_IMAGE_CAPTURED taken"
    );
}
