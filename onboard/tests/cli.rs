//! The `onboard` executable: a clean stop on SIGINT and SIGTERM (exit 0, a final log
//! line), a refused mission file, and a restart after `kill -9` in flight that goes on from
//! where the vehicle is.

mod support;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::time::Duration;

use searchplan_link::contract::SetpointMode;
use support::{mission, FakeFc, Isolated};

/// An onboard child process and its stderr, line by line.
struct Process {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Process {
    fn start(iso: &Isolated, args: &[&str]) -> Self {
        let root = iso.link.root.as_ref().expect("a root");
        let mut child = Command::new(env!("CARGO_BIN_EXE_onboard"))
            .args(["--prefix", &iso.link.prefix, "--root"])
            .arg(root)
            .args(args)
            .stderr(Stdio::piped())
            .spawn()
            .expect("onboard starts");
        let stderr = child.stderr.take().expect("piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// Waits for a line containing `text`.
    fn line_with(&mut self, text: &str) -> String {
        if let Some(line) = self.seen.iter().find(|l| l.contains(text)) {
            return line.clone();
        }
        loop {
            let line = self
                .lines
                .recv_timeout(Duration::from_secs(30))
                .unwrap_or_else(|_| panic!("no line with {text:?}; got {:#?}", self.seen));
            self.seen.push(line.clone());
            if line.contains(text) {
                return line;
            }
        }
    }

    fn signal(&self, signal: libc::c_int) {
        // SAFETY: kill(2) on our own child's pid.
        let done = unsafe { libc::kill(self.child.id() as libc::pid_t, signal) };
        assert_eq!(done, 0);
    }
}

fn mission_file(name: &str) -> String {
    format!("{}/../missions/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn sigint_and_sigterm_stop_cleanly_with_a_final_line() {
    for (signal, name) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM")] {
        let iso = Isolated::new(&format!("sig{signal}"));
        let mut onboard = Process::start(&iso, &["--mission", &mission_file("paper-face-front")]);
        onboard.line_with("prefix");
        onboard.signal(signal);
        let status = onboard.child.wait().unwrap();
        assert!(status.success(), "{name}: {status:?}");
        let last = onboard.line_with("stopped");
        assert!(
            last.contains("stopped (SIGINT or SIGTERM)"),
            "{name}: {last}"
        );
    }
}

#[test]
fn a_bad_mission_file_or_option_is_refused_with_exit_code_2() {
    let iso = Isolated::new("badfile");
    for args in [
        &["--mission", "/nonexistent/mission.toml"][..],
        &["--budget-share", "2"],
    ] {
        let mut onboard = Process::start(&iso, args);
        let status = onboard.child.wait().unwrap();
        assert_eq!(status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn a_restart_after_kill_9_goes_on_from_where_the_vehicle_is() {
    let iso = Isolated::new("restart");
    let m = mission("paper-face-front");
    let d = m.dynamics;
    let file = mission_file("paper-face-front");
    let mut first = Process::start(&iso, &["--mission", &file]);
    first.line_with("prefix");
    let mut fc = FakeFc::new(&iso.link, m.start);
    for _ in 0..250 {
        assert_eq!(fc.fly(&d).mode(), Ok(SetpointMode::Track));
    }
    first.signal(libc::SIGKILL);
    first.child.wait().unwrap();
    let moved_to = fc.state.position_m;
    assert!(
        (moved_to - m.start.position_m).norm() > 1.0,
        "the vehicle moved"
    );

    let mut second = Process::start(&iso, &["--mission", &file]);
    second.line_with("prefix");
    let answer = fc.fly(&d);
    assert_eq!(answer.mode(), Ok(SetpointMode::Track));
    // The route is planned from the first state the new process received (the newest one,
    // or the FC's last state before the kill when iceoryx2 delivers it as history first):
    // within one state period of flight, a fraction of a metre, of where the vehicle is.
    let route = second.line_with("route of");
    let numbers: Vec<f64> = route
        .rsplit_once("from (")
        .map(|(_, tail)| tail.trim_end_matches(')'))
        .expect("a start in the route line")
        .split(", ")
        .map(|v| v.parse().expect("a coordinate"))
        .collect();
    let from = nalgebra::Vector3::from_column_slice(&numbers);
    assert!(
        (from - moved_to).norm() < 1.0,
        "{route}: vehicle at {moved_to:?}"
    );
    // Tracking on from there: the plan starts at the vehicle, not at the file's start.
    let gap = nalgebra::Vector3::from(answer.position_m) - moved_to;
    assert!(
        gap.norm() < 1.0,
        "the plan starts where the vehicle is: {gap:?}"
    );
    second.signal(libc::SIGTERM);
    assert!(second.child.wait().unwrap().success());
}
