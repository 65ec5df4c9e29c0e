//! Helpers of the end-to-end tests in `tests/`: real `host-sim` and `onboard` processes,
//! each run under its own iceoryx2 prefix and root.
//!
//! The binaries are not this package's, so `CARGO_BIN_EXE_*` does not name them. The tests
//! build them once per test binary with `cargo build --release -p host-sim -p onboard -p
//! searchplan-bridge` into
//! the target folder this test binary runs from (release: the planner's timing is part of
//! what is tested, and an unoptimised planner overruns its budget), and run them from there.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use searchplan_link::contract::{PlannerMode, PlannerStatus};

/// The workspace root.
pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// The target folder this test binary lives in (`<target>/<profile>/deps/<test>`).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.parent()
        .and_then(Path::parent)
        .and_then(Path::parent)
        .expect("target folder")
        .to_path_buf()
}

/// The path of a release binary of the workspace, built on first use.
pub fn bin(name: &str) -> PathBuf {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    let dir = BUILT.get_or_init(|| {
        let target = target_dir();
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
        let status = Command::new(cargo)
            .args([
                "build",
                "--release",
                "-p",
                "host-sim",
                "-p",
                "onboard",
                "-p",
                "searchplan-bridge",
            ])
            .env("CARGO_TARGET_DIR", &target)
            .current_dir(ROOT)
            .status()
            .expect("cargo runs");
        assert!(
            status.success(),
            "cargo build of host-sim, onboard and the bridge failed"
        );
        target.join("release")
    });
    dir.join(name)
}

/// The longest a test's flight may take, in wall time (the longest, a real-time flight on a
/// loaded machine, takes a few minutes): a hang fails its test with what the process printed,
/// rather than stalling the whole run.
pub const FLIGHT_LIMIT: Duration = Duration::from_secs(900);

/// Runs `command` to its end, as `Command::output`, for up to `limit`; past it, SIGTERM (so
/// that host-sim stops its onboard), 10 s later SIGKILL, and a panic with what it printed.
pub fn output_within(command: &mut Command, limit: Duration) -> Output {
    use std::io::Read;
    use std::sync::{Arc, Mutex};
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the command starts");
    // Read as it comes, so that a hung command's last lines can be shown.
    let read = |pipe: Option<Box<dyn Read + Send>>| {
        let bytes = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&bytes);
        let reader = std::thread::spawn(move || {
            let Some(mut pipe) = pipe else { return };
            let mut chunk = [0u8; 4096];
            while let Ok(n @ 1..) = pipe.read(&mut chunk) {
                sink.lock().unwrap().extend_from_slice(&chunk[..n]);
            }
        });
        (bytes, reader)
    };
    let (stdout, stdout_reader) = read(child.stdout.take().map(|p| Box::new(p) as _));
    let (stderr, stderr_reader) = read(child.stderr.take().map(|p| Box::new(p) as _));
    let deadline = Instant::now() + limit;
    let status = loop {
        if let Some(status) = child.try_wait().expect("the command is waited for") {
            break status;
        }
        if Instant::now() > deadline {
            end(&mut child);
            let text = String::from_utf8_lossy(&stderr.lock().unwrap()).into_owned();
            let tail: Vec<&str> = text.lines().rev().take(60).collect();
            panic!(
                "{command:?} ran past {limit:?}; the last lines it printed:\n{}",
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let _ = (stdout_reader.join(), stderr_reader.join());
    let take = |bytes: Arc<Mutex<Vec<u8>>>| std::mem::take(&mut *bytes.lock().unwrap());
    Output {
        status,
        stdout: take(stdout),
        stderr: take(stderr),
    }
}

/// SIGTERM, then up to 10 s for `child` to end, then SIGKILL; reaps it.
fn end(child: &mut Child) {
    // SAFETY: kill(2) on the pid of a child we have not reaped.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    stop(child, libc::SIGKILL);
}

/// An isolated iceoryx2 prefix and root for one test; the root is removed on drop.
pub struct Isolation {
    /// The prefix.
    pub prefix: String,
    /// The root folder.
    pub root: PathBuf,
    /// An output folder.
    pub out: PathBuf,
}

impl Isolation {
    /// A fresh prefix, root and output folder for the test `tag`.
    pub fn new(tag: &str) -> Self {
        let pid = std::process::id();
        let root = std::env::temp_dir().join(format!("searchplan-e2e-{tag}-{pid}"));
        std::fs::create_dir_all(&root).unwrap();
        Self {
            prefix: format!("sp_e2e_{tag}_{pid}_"),
            out: root.join("out"),
            root,
        }
    }

    /// The link configuration of this isolation.
    pub fn link(&self) -> searchplan_link::services::LinkConfig {
        searchplan_link::services::LinkConfig {
            prefix: self.prefix.clone(),
            root: Some(self.root.clone()),
        }
    }

    /// Runs `host-sim fly MISSION ARGS` under this isolation; returns the output and the
    /// parsed report.json (`Null` when none was written).
    pub fn fly(&self, mission: &str, args: &[&str]) -> (Output, serde_json::Value) {
        let run = output_within(&mut self.fly_command(mission, args), FLIGHT_LIMIT);
        let report = std::fs::read_to_string(self.out.join("report.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(serde_json::Value::Null);
        (run, report)
    }

    /// The `host-sim fly` command of [`Isolation::fly`].
    pub fn fly_command(&self, mission: &str, args: &[&str]) -> Command {
        let mut command = Command::new(bin("host-sim"));
        command
            .args(["fly", mission, "--prefix", &self.prefix])
            .arg("--root")
            .arg(&self.root)
            .arg("--out")
            .arg(&self.out)
            .arg("--onboard")
            .arg(bin("onboard"))
            .args(args)
            .current_dir(ROOT);
        command
    }

    /// Starts `onboard ARGS` under this isolation.
    pub fn onboard(&self, args: &[&str]) -> Child {
        Command::new(bin("onboard"))
            .args(["--prefix", &self.prefix])
            .arg("--root")
            .arg(&self.root)
            .args(args)
            .current_dir(ROOT)
            .stdin(Stdio::null())
            .spawn()
            .expect("onboard starts")
    }
}

impl Drop for Isolation {
    /// What iceoryx2 keeps in the shared-memory folder goes once the test's own nodes (a
    /// ground station, a monitor) are gone, as after a flight; then the root.
    fn drop(&mut self) {
        self.link().remove_leftovers().ok();
        std::fs::remove_dir_all(&self.root).ok();
    }
}

/// The first status with `still(status)` true, within 120 s.
pub fn wait_for_status(
    statuses: &Subscriber<ipc::Service, PlannerStatus, ()>,
    still: impl Fn(&PlannerStatus) -> bool,
    what: &str,
) -> PlannerStatus {
    let deadline = Instant::now() + Duration::from_secs(120);
    while Instant::now() < deadline {
        while let Some(sample) = statuses.receive().unwrap() {
            if still(sample.payload()) {
                return *sample.payload();
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("no status {what} within 120 s");
}

/// Searching with targets left: the mission is flying.
pub fn searching(s: &PlannerStatus) -> bool {
    s.mode() == Ok(PlannerMode::Searching) && s.targets_visited < s.targets_total
}

/// The entries of the system's shared-memory folder (where iceoryx2 keeps its segments on
/// Linux) whose names start with `prefix`.
pub fn shared_memory_of(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .expect("the shared-memory folder")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|name| name.starts_with(prefix))
        .collect()
}

/// Sends `signal` to `child` and waits for it.
pub fn stop(child: &mut Child, signal: i32) {
    // SAFETY: kill(2) on the pid of a child we have not reaped.
    unsafe {
        libc::kill(child.id() as libc::pid_t, signal);
    }
    let _ = child.wait();
}

/// Asserts a flight's `link` (report.json) shows onboard's hold for a stale state, and the
/// safe hold it flew then (the flight controller fell silent, over any link).
pub fn assert_held_for_a_stale_state(link: &serde_json::Value) {
    let reasons = link["hold_reasons_seen"].as_array().unwrap();
    assert!(reasons.iter().any(|r| r == "StaleState"), "{link}");
    let modes = link["modes_seen"].as_array().unwrap();
    assert!(modes.iter().any(|m| m == "SafeHold"), "{link}");
}

/// Asserts the judge passed the flight and the paper's figures hold.
pub fn assert_passed(run: &Output, report: &serde_json::Value) {
    let verdict = &report["verdict"];
    assert!(
        run.status.success(),
        "host-sim fly failed: {}\n{}\n{verdict}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
            .lines()
            .rev()
            .take(30)
            .collect::<Vec<_>>()
            .join("\n"),
    );
    assert_eq!(verdict["passed"], true, "{verdict}");
    assert_eq!(verdict["all_faces_searched"], true, "{verdict}");
    // Every face at its object's Q, as the judge read it from the mission.
    for object in verdict["objects"].as_array().unwrap() {
        let q = object["q"].as_f64().unwrap();
        for face in object["faces"].as_array().unwrap() {
            assert!(face["min_p_detect"].as_f64().unwrap() >= q, "{object}");
        }
    }
    assert_eq!(verdict["collisions"], 0, "{verdict}");
    assert!(verdict["goal_reached_step"].is_u64(), "{verdict}");
}
