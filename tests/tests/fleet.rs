//! A fleet flown end to end (docs/design.md §16): one `host-sim fly` run, every vehicle
//! against its own onboard process under its own iceoryx2 prefix, the whole judged again
//! from the vehicles' files.

use std::process::Stdio;
use std::time::Duration;

use host_sim::fleet::separation::{closest, Track};
use host_sim::judge::judge_coverage;
use host_sim::trajectory::{Sample, Trajectory};
use planner_core::mission::Mission;
use searchplan_tests::{shared_memory_of, Isolation, ROOT};

const TWO: &str = "missions/fleet-two-objects.toml";

#[test]
fn a_fleet_of_two_flies_over_iceoryx2_each_under_its_own_prefix_and_passes_as_one() {
    let iso = Isolation::new("fleet");
    let mut child = iso
        .fly_command(TWO, &[])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Each vehicle's onboard and flight controller meet under `<prefix><name>_`.
    let mut seen = [false; 2];
    while child.try_wait().unwrap().is_none() {
        for (i, name) in ["uav1", "uav2"].iter().enumerate() {
            seen[i] |= !shared_memory_of(&format!("{}{name}_", iso.prefix)).is_empty();
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let run = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}");
    assert_eq!(seen, [true, true], "the vehicles' prefixes in /dev/shm");
    assert!(shared_memory_of(&iso.prefix).is_empty(), "left behind");

    let text = std::fs::read_to_string(iso.out.join("report.json")).unwrap();
    let report: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(report["passed"], true, "{report}");
    let mission = Mission::load(format!("{ROOT}/{TWO}")).unwrap();
    let dt = mission.dynamics.dt_s;
    let mut flown: Vec<(f64, Vec<Sample>)> = Vec::new();
    for v in report["vehicles"].as_array().unwrap() {
        let dir = iso.out.join(v["name"].as_str().unwrap());
        let own: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
                .unwrap();
        assert_eq!(own["verdict"]["passed"], true, "{}", own["verdict"]);
        assert_eq!(own["link"]["lock_step_timeouts"], 0, "{}", own["link"]);
        let file = std::fs::File::open(dir.join("trajectory.csv")).unwrap();
        let samples = Trajectory::read_csv(file).unwrap().samples;
        flown.push((v["launch_step"].as_f64().unwrap() * dt, samples));
    }
    // Every face on the union of the pictures, and on neither vehicle's alone.
    let all: Vec<Sample> = flown.iter().flat_map(|(_, s)| s.iter().copied()).collect();
    assert!(judge_coverage(&mission, &all).iter().all(|o| o.searched));
    for (_, samples) in &flown {
        assert!(!judge_coverage(&mission, samples).iter().all(|o| o.searched));
    }
    // The least distance between the flown vehicles, at every FC tick of the fleet's clock
    // (50 Hz), bounds the report's exact one from above, and keeps the separation.
    fn track((launch_s, samples): &(f64, Vec<Sample>)) -> Track<'_> {
        Track {
            samples,
            launch_s: *launch_s,
        }
    }
    let (a, b) = (track(&flown[0]), track(&flown[1]));
    let end = flown
        .iter()
        .map(|(l, s)| l + s.last().unwrap().time_s)
        .fold(0.0, f64::max);
    let ticks = (0..=(end * 50.0) as usize)
        .map(|k| {
            let t = k as f64 / 50.0;
            (a.position_at(t).unwrap() - b.position_at(t).unwrap()).norm()
        })
        .fold(f64::INFINITY, f64::min);
    let least = report["least_separation"]["distance_m"].as_f64().unwrap();
    assert!((least - closest(a, b).unwrap().0).abs() < 1e-9);
    assert!(
        least <= ticks + 1e-9 && ticks - least < 0.5,
        "{least} against {ticks}"
    );
    assert!(least >= mission.separation_m, "{least}");
}

/// Runs `bin ARGS --root ROOT` from the workspace and returns its stderr; it must exit 2.
fn refused(bin: &str, args: &[&str], root: &std::path::Path) -> String {
    let run = std::process::Command::new(searchplan_tests::bin(bin))
        .args(args)
        .arg("--root")
        .arg(root)
        .current_dir(ROOT)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&run.stderr).into_owned();
    assert_eq!(run.status.code(), Some(2), "{text}");
    text
}

#[test]
fn a_fleet_is_refused_by_onboard_and_by_a_single_link() {
    let iso = Isolation::new("fleet-refused");
    let mission = "missions/fleet-q09.toml";
    let text = refused(
        "onboard",
        &["--mission", mission, "--prefix", &iso.prefix],
        &iso.root,
    );
    assert!(text.contains("vehicles: a fleet of 4 vehicles"), "{text}");
    // A prefix the flight controller could use alone, too long once a vehicle's name is in
    // it: refused before anything is rehearsed or flown.
    let long = format!(
        "sp_{}_",
        "p".repeat(69 - 4 - iso.root.to_string_lossy().len())
    );
    let text = refused("host-sim", &["fly", mission, "--prefix", &long], &iso.root);
    assert!(text.contains(&format!("{long}uav1_")), "{text}");
    assert!(
        text.contains("iceoryx2's Unix socket paths allow at most 71"),
        "{text}"
    );
    for args in [&["--connect"][..], &["--link", "mavlink"][..]] {
        let (run, _) = iso.fly(mission, args);
        let text = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{text}");
        assert!(text.contains("a fleet flies child onboards"), "{text}");
    }
}
