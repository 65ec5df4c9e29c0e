//! One exit-code table for every command (`host-sim --help`): 0 passed, 1 verdict failed,
//! 2 refused, 3 cannot fly. Each code is reached here from a mission a user could write; 0
//! and 1 of `plan` are in plan_cli.rs, of `fly` in the workspace's tests/.

use std::path::PathBuf;
use std::process::{Command, Output};

fn host_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("host-sim runs")
}

/// paper-q09 with `from` replaced by `to`, written to a fresh file.
fn mission(tag: &str, from: &str, to: &str) -> PathBuf {
    let text = include_str!("../../missions/paper-q09.toml");
    assert!(text.contains(from), "no `{from}` in paper-q09");
    let dir = std::env::temp_dir().join(format!("host-sim-exit-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mission.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

fn assert_exit(out: &Output, code: i32, message: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{err}");
    assert!(err.contains(message), "`{err}` does not name `{message}`");
}

#[test]
fn a_goal_inside_the_building_is_refused_by_every_command() {
    let path = mission(
        "goal",
        "min = [250.0, 100.0, 0.0]\nmax = [270.0, 120.0, 20.0]",
        "min = [240.0, 190.0, 0.0]\nmax = [260.0, 210.0, 20.0]",
    );
    let file = path.to_str().unwrap();
    let out = std::env::temp_dir().join(format!("host-sim-exit-out-{}", std::process::id()));
    let out = out.to_str().unwrap();
    for command in ["zones", "plan", "fly"] {
        let args: &[&str] = match command {
            "zones" => &["zones", file],
            _ => &[command, file, "--out", out],
        };
        assert_exit(&host_sim(args), 2, "goal: lies inside `building`");
    }
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn an_object_whose_zones_are_walled_in_is_refused_by_every_command() {
    // A safety margin of 25 m: the building inflated by it (25.5 m with the radius) holds
    // every region of zone 1 (at most 24.5 m from the faces, the only zone with p_d >= 0.9),
    // in view of its cells but where the vehicle may not be; the start and the goal are
    // outside. Refused at load (docs/design.md §14); it used to be accepted and then end
    // `plan` and `fly` with "no route" (exit 3).
    let path = mission("walled", "safety_margin_m = 5.33", "safety_margin_m = 25.0");
    let file = path.to_str().unwrap();
    let out = std::env::temp_dir().join(format!("host-sim-exit-out2-{}", std::process::id()));
    let out = out.to_str().unwrap();
    for command in ["zones", "plan", "fly"] {
        let args: &[&str] = match command {
            "zones" => &["zones", file],
            _ => &[command, file, "--out", out],
        };
        assert_exit(
            &host_sim(args),
            2,
            "objects[0] `building` faces[0]: cell (u 0, v 0) of the west face (counted along y \
             and z from its lowest corner) has its region in zone 1 inside `building`",
        );
    }
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn a_face_hidden_by_a_wall_is_refused_by_every_command() {
    let out = std::env::temp_dir().join(format!("host-sim-exit-out3-{}", std::process::id()));
    let out = out.to_str().unwrap();
    let file = "missions/own-walled-face.toml";
    for command in ["zones", "plan", "fly"] {
        let args: &[&str] = match command {
            "zones" => &["zones", file],
            _ => &[command, file, "--out", out],
        };
        assert_exit(
            &host_sim(args),
            2,
            "objects[0] `warehouse` faces[2]: line of sight: cell (u 0, v 0) of the east face \
             (counted along y and z from its lowest corner) is hidden from its region in zone 1 \
             by `boundary-wall`",
        );
    }
}

#[test]
fn a_refused_command_line_exits_2_and_help_gives_the_table() {
    assert_exit(&host_sim(&["plan"]), 2, "<MISSION>");
    // A root and prefix too long for iceoryx2's socket paths, refused before the rehearsal.
    let prefix = "p".repeat(80);
    assert_exit(
        &host_sim(&["fly", "missions/paper-face-side.toml", "--prefix", &prefix]),
        2,
        "iceoryx2's Unix socket paths allow at most 71",
    );
    for args in [&["--help"][..], &["plan", "--help"], &["fly", "--help"]] {
        let help = host_sim(args);
        assert!(help.status.success());
        let text = String::from_utf8(help.stdout).unwrap();
        for line in ["0  passed", "1  failed", "2  refused", "3  cannot fly"] {
            assert!(text.contains(line), "{args:?}: no `{line}` in\n{text}");
        }
    }
}
