//! What the command-line tests share: running `host-sim plan` as a user does.

use std::path::PathBuf;
use std::process::Command;

/// The workspace root.
pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// Runs `host-sim plan MISSION ARGS --out <tmp>/NAME` from the workspace root; returns the
/// output folder, stdout and the parsed report.json. The run must pass (exit code 0).
pub fn plan(mission: &str, args: &[&str], name: &str) -> (PathBuf, String, serde_json::Value) {
    plan_exiting(mission, args, name, 0)
}

/// [`plan`], with the exit code the run must end with (1: the verdict failed).
pub fn plan_exiting(
    mission: &str,
    args: &[&str],
    name: &str,
    code: i32,
) -> (PathBuf, String, serde_json::Value) {
    let out = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(["plan", mission])
        .args(args)
        .arg("--out")
        .arg(&out)
        .current_dir(ROOT)
        .output()
        .expect("host-sim runs");
    assert_eq!(
        run.status.code(),
        Some(code),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report = std::fs::read_to_string(out.join("report.json")).unwrap();
    let stdout = String::from_utf8(run.stdout).unwrap();
    (out, stdout, serde_json::from_str(&report).unwrap())
}
