//! The link across the processes (docs/protocol.md): one writer per service, the flight
//! controller's run id, dead nodes cleaned at start and nothing left after a clean exit.

use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::prelude::PortFactory;
use searchplan_link::services::open_services;
use searchplan_tests::{
    assert_passed, bin, searching, shared_memory_of, stop, wait_for_status, Isolation, ROOT,
};

const SIDE: &str = "missions/paper-face-side.toml";

#[test]
fn a_second_flight_controller_or_onboard_on_the_same_prefix_and_root_is_refused_naming_them() {
    let iso = Isolation::new("twice");
    // The first vehicle flies in real time (about 35 s), long enough for both refusals.
    let mut first = iso
        .fly_command(SIDE, &["--no-rehearsal", "--speed", "1"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let node = iso.link().node("monitor").unwrap();
    let services = open_services(&node).unwrap();
    let statuses = services.status.data.subscriber_builder().create().unwrap();
    wait_for_status(&statuses, searching, "searching");
    let domain = format!(
        "under prefix {:?} and root {:?}",
        iso.prefix,
        iso.root.display().to_string()
    );

    let second = iso.fly_command(SIDE, &["--no-rehearsal"]).output().unwrap();
    let text = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(3), "{text}");
    let refusal =
        format!("searchplan/vehicle/state already has its one flight controller {domain}");
    assert!(text.contains(&refusal), "no '{refusal}' in:\n{text}");

    let onboard = Command::new(bin("onboard"))
        .args(["--prefix", &iso.prefix])
        .arg("--root")
        .arg(&iso.root)
        .current_dir(ROOT)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&onboard.stderr);
    assert!(!onboard.status.success(), "{text}");
    let refusal = format!("searchplan/onboard/setpoint already has its one onboard {domain}");
    assert!(text.contains(&refusal), "no '{refusal}' in:\n{text}");

    // The first vehicle heard neither: it still searches after both were refused.
    while statuses.receive().unwrap().is_some() {}
    let after = wait_for_status(&statuses, |_| true, "after the refusals");
    assert!(searching(&after), "{after:?}");
    drop((statuses, services, node));
    stop(&mut first, libc::SIGINT);
}

#[test]
fn a_flight_controller_flies_only_the_setpoints_of_its_own_run_and_counts_the_others() {
    let iso = Isolation::new("runs");
    let mut onboard = iso.onboard(&[]);
    let (run, report) = iso.fly(SIDE, &["--connect", "--no-rehearsal"]);
    assert_passed(&run, &report);
    assert_eq!(
        report["link"]["setpoints_other_run"], 0,
        "{}",
        report["link"]
    );

    // Silent for over its state timeout, the same onboard streams holds answering the first
    // run's states; the second run's flight controller must not fly them.
    std::thread::sleep(Duration::from_secs(1));
    let (run, report) = iso.fly(SIDE, &["--connect", "--no-rehearsal"]);
    stop(&mut onboard, libc::SIGTERM);
    let link = &report["link"];
    assert!(run.status.code().is_some_and(|c| c <= 1), "{link}");
    assert!(
        link["setpoints_other_run"].as_u64().unwrap() > 0,
        "no setpoint of the first run reached the second: {link}"
    );
    // Its own run was answered: onboard echoed the new run id.
    assert!(link["setpoints_received"].as_u64().unwrap() > 100, "{link}");
    assert_eq!(link["lock_step_timeouts"], 0, "{link}");
}

#[test]
fn a_killed_onboard_is_cleaned_up_at_the_next_start_and_a_clean_flight_leaves_nothing() {
    let iso = Isolation::new("leftovers");
    assert_eq!(shared_memory_of(&iso.prefix), Vec::<String>::new());
    let mut onboard = iso.onboard(&[]);
    {
        // Up once its last port, the upload listener, is (a node killed while it makes its
        // ports is not removed whole: docs/protocol.md); the monitor is gone before the
        // kill, so that its own exit cleans nothing of onboard's.
        let node = iso.link().node("monitor").unwrap();
        let services = open_services(&node).unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        while services.upload.event.dynamic_config().number_of_listeners() == 0 {
            assert!(Instant::now() < deadline, "onboard did not come up");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    stop(&mut onboard, libc::SIGKILL);
    // The killed onboard's segments stay (and prove the listing sees iceoryx2's files).
    let stale = shared_memory_of(&iso.prefix);
    assert!(stale.len() > 1, "{stale:?}");

    let (run, report) = iso.fly(SIDE, &["--no-rehearsal"]);
    assert_passed(&run, &report);
    let log = String::from_utf8_lossy(&run.stderr);
    let cleaned = "host-sim: removed the stale resources of 1 dead node(s)";
    assert!(log.contains(cleaned), "no '{cleaned}' in:\n{log}");

    assert_eq!(shared_memory_of(&iso.prefix), Vec::<String>::new());
    let mut left: Vec<_> = std::fs::read_dir(&iso.root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["out"], "only the report's folder stays in the root");
}

#[test]
fn an_onboard_killed_while_it_starts_leaves_no_service_stuck_in_creation() {
    let iso = Isolation::new("startkill");
    let services = iso.root.join("services");
    // Onboards killed the moment one of their services is seen being set up (a window of
    // well under a millisecond at each service, so a kill at a fixed delay mostly misses
    // it): each leaves that service stuck in creation, and every later open of it would
    // fail with `HangsInCreation` (docs/protocol.md). Each start must remove what the one
    // before left, come up, and the flight below must start and pass.
    let mut stuck = 0;
    for _ in 0..5 {
        let mut onboard = iso.onboard(&[]);
        let deadline = Instant::now() + Duration::from_secs(30);
        // First it removes what the one before left, then it makes its services.
        for made in [false, true] {
            while (in_creation(&services) > 0) != made {
                assert!(Instant::now() < deadline, "onboard did not start in 30 s");
                assert!(
                    onboard.try_wait().unwrap().is_none(),
                    "onboard exited at start"
                );
            }
        }
        stop(&mut onboard, libc::SIGKILL);
        stuck += in_creation(&services);
    }
    // A kill can land just after the service was finished; most do not.
    assert!(stuck > 0, "no kill left a service in creation");
    let (run, report) = iso.fly(SIDE, &["--no-rehearsal"]);
    assert_passed(&run, &report);
    assert_eq!(in_creation(&services), 0);
}

#[test]
fn onboards_killed_before_their_node_is_monitored_leave_nothing_after_the_next_clean_flight() {
    // Killed in its first milliseconds, an onboard leaves its node's folder in `nodes/`
    // without the monitor by which iceoryx2 lists nodes (docs/protocol.md): iceoryx2 never
    // cleans it, and the domain's counter could not be removed after it. The next start
    // must remove each (their processes are gone) and the clean flight leave nothing.
    let iso = Isolation::new("earlykill");
    let nodes = iso.root.join("nodes");
    // Each onboard is killed the moment its node's folder is seen without a monitor (a
    // window of a few milliseconds at its start); one that is seen with its monitor already
    // is killed too, and the next tried. Each start removes what the one before left.
    let mut unmonitored = 0;
    for _ in 0..20 {
        let mut onboard = iso.onboard(&[]);
        let deadline = Instant::now() + Duration::from_secs(30);
        let pid = onboard.id();
        let caught = loop {
            let state = node_of(&nodes, pid);
            if state.is_some() || Instant::now() > deadline {
                break state == Some(false);
            }
        };
        stop(&mut onboard, libc::SIGKILL);
        unmonitored = unmonitored_folders(&nodes);
        if caught && unmonitored > 0 {
            break;
        }
    }
    assert!(unmonitored > 0, "no kill left an unmonitored node");
    let (run, report) = iso.fly(SIDE, &["--no-rehearsal"]);
    assert_passed(&run, &report);
    let log = String::from_utf8_lossy(&run.stderr);
    let cleaned = format!("and the files of {unmonitored} node(s) that iceoryx2 does not remove");
    assert!(log.contains(&cleaned), "no '{cleaned}' in:\n{log}");
    assert!(!nodes.exists(), "nodes/ is left");
    assert_eq!(shared_memory_of(&iso.prefix), Vec::<String>::new());
}

/// The node folders in `nodes` (named by a number) with no monitor file beside them.
fn unmonitored_folders(nodes: &std::path::Path) -> usize {
    let names = names_in(nodes);
    names
        .iter()
        .filter(|id| id.parse::<u128>().is_ok())
        .filter(|id| !monitored(&names, id))
        .count()
}

/// Whether the node of the process `pid` has a folder in `nodes` (its id holds the pid in
/// bits 64 to 95: iceoryx2's `UniqueSystemId`) and if so, whether it has its monitor.
fn node_of(nodes: &std::path::Path, pid: u32) -> Option<bool> {
    let names = names_in(nodes);
    let id = names
        .iter()
        .find(|n| n.parse::<u128>().is_ok_and(|id| (id >> 64) as u32 == pid))?;
    Some(monitored(&names, id))
}

fn names_in(folder: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(folder).map_or(Vec::new(), |entries| {
        entries
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .collect()
    })
}

fn monitored(names: &[String], id: &str) -> bool {
    names
        .iter()
        .any(|n| n.ends_with(&format!("{id}.node_monitor")))
}

#[test]
fn an_onboard_sent_sigint_or_sigterm_while_it_makes_its_ports_stops_cleanly() {
    // iceoryx2 clears its record of a signal before each segment it makes, so a signal that
    // came while the ports were made was lost and onboard ran on (docs/protocol.md,
    // "Stopping"). Sent the moment its first service appears, each must end it, cleanly.
    let iso = Isolation::new("startsignal");
    let services = iso.root.join("services");
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGINT, libc::SIGTERM] {
        let mut onboard = iso.onboard(&[]);
        let deadline = Instant::now() + Duration::from_secs(30);
        while std::fs::read_dir(&services).map_or(true, |mut d| d.next().is_none()) {
            assert!(Instant::now() < deadline, "onboard made no service in 30 s");
        }
        let status = stopped(&mut onboard, signal);
        assert!(status.success(), "signal {signal}: {status:?}");
    }
    assert_eq!(shared_memory_of(&iso.prefix), Vec::<String>::new());
}

#[test]
fn a_flight_asked_to_stop_stops_at_once_in_its_rehearsal_and_cleanly_in_flight() {
    let iso = Isolation::new("flystop");
    // In the rehearsal (paper-q09's takes minutes) nothing is shared yet: the signal ends
    // host-sim at once, by its default.
    let mut fly = iso
        .fly_command("missions/paper-q09.toml", &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let status = stopped(&mut fly, libc::SIGTERM);
    assert_eq!(status.signal(), Some(libc::SIGTERM), "{status:?}");
    assert_eq!(shared_memory_of(&iso.prefix), Vec::<String>::new());
    // In flight (real time, so that it lasts) the flight ends cleanly: its onboard child
    // stopped, nothing left in the shared-memory folder.
    let mut fly = iso
        .fly_command(SIDE, &["--no-rehearsal", "--speed", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    while shared_memory_of(&iso.prefix).len() < 2 {
        assert!(Instant::now() < deadline, "the flight did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_secs(2));
    let status = stopped(&mut fly, libc::SIGINT);
    assert_eq!(status.signal(), None, "ended by its handler: {status:?}");
    let deadline = Instant::now() + Duration::from_secs(10);
    while !shared_memory_of(&iso.prefix).is_empty() {
        assert!(
            Instant::now() < deadline,
            "left: {:?}",
            shared_memory_of(&iso.prefix)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends `signal` to `child` and waits for it, at most 10 s.
fn stopped(child: &mut std::process::Child, signal: i32) -> std::process::ExitStatus {
    // SAFETY: kill(2) on the pid of a child we have not reaped.
    unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            stop(child, libc::SIGKILL);
            panic!("ran on for 10 s after signal {signal}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The static configs in `services` of services being set up (iceoryx2 0.10 gives them the
/// owner-read-write mode until they are finished, owner-read after).
fn in_creation(services: &std::path::Path) -> usize {
    use std::os::unix::fs::PermissionsExt;
    std::fs::read_dir(services).map_or(0, |entries| {
        entries
            .filter_map(|e| e.ok()?.metadata().ok())
            .filter(|m| m.is_file() && m.permissions().mode() & 0o7777 == 0o600)
            .count()
    })
}
