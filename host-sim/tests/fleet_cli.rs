//! `host-sim plan` of a fleet, as a user runs it: the fleet's report checked against the
//! vehicles' own files, judged again from them.

use host_sim::judge::judge_coverage;
use host_sim::trajectory::{Sample, Trajectory};
use planner_core::mission::Mission;

mod support;

use support::{plan, ROOT};

/// Each vehicle's samples from its folder, with its launch on the fleet's clock.
fn tracks(out: &std::path::Path, report: &serde_json::Value, dt: f64) -> Vec<(f64, Vec<Sample>)> {
    report["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            let dir = out.join(v["name"].as_str().unwrap());
            let file = std::fs::File::open(dir.join("trajectory.csv")).unwrap();
            let launch = v["launch_step"].as_f64().unwrap() * dt;
            (launch, Trajectory::read_csv(file).unwrap().samples)
        })
        .collect()
}

/// Where a vehicle is at fleet time `t`: at its start before its launch, at its end after
/// its last sample, linear between.
fn at(launch: f64, samples: &[Sample], t: f64) -> [f64; 3] {
    let t = t - launch;
    let i = samples.partition_point(|s| s.time_s <= t);
    if i == 0 {
        return samples[0].position_m;
    }
    let Some(b) = samples.get(i) else {
        return samples.last().unwrap().position_m;
    };
    let a = &samples[i - 1];
    let f = (t - a.time_s) / (b.time_s - a.time_s);
    std::array::from_fn(|k| a.position_m[k] + f * (b.position_m[k] - a.position_m[k]))
}

#[test]
fn two_vehicles_share_two_buildings_keep_their_separation_and_end_sooner_than_one() {
    let (out, stdout, report) = plan("missions/fleet-two-objects.toml", &[], "host-sim-fleet");
    assert!(stdout.contains("fleet of 2 PASSED"), "{stdout}");
    let mission = Mission::load(format!("{ROOT}/missions/fleet-two-objects.toml")).unwrap();
    let dt = mission.dynamics.dt_s;
    let tracks = tracks(&out, &report, dt);
    for figure in [
        "scene-top.svg",
        "scene-side.svg",
        "uav1/scene-top.svg",
        "uav2/report.json",
    ] {
        assert!(out.join(figure).is_file(), "{figure}");
    }

    // The union of the pictures searches every face; neither vehicle's alone does.
    let all: Vec<Sample> = tracks.iter().flat_map(|(_, s)| s.iter().copied()).collect();
    assert!(judge_coverage(&mission, &all).iter().all(|o| o.searched));
    for (_, samples) in &tracks {
        assert!(!judge_coverage(&mission, samples).iter().all(|o| o.searched));
    }
    assert_eq!(report["all_faces_searched"], true);

    // The least distance, by brute force over the fleet's clock at 1 ms.
    let end = tracks
        .iter()
        .map(|(l, s)| l + s.last().unwrap().time_s)
        .fold(0.0, f64::max);
    let (a, b) = (&tracks[0], &tracks[1]);
    let brute = (0..=(end * 1e3) as usize)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let (p, q) = (at(a.0, &a.1, t), at(b.0, &b.1, t));
            (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt()
        })
        .fold(f64::INFINITY, f64::min);
    let least = report["least_separation"]["distance_m"].as_f64().unwrap();
    assert!(
        least <= brute + 1e-9 && brute - least < 0.05,
        "{least} against {brute}"
    );
    assert!(least >= mission.separation_m, "{least}");

    // The makespan: the later vehicle's hold of its goal, on the fleet's clock; shorter than
    // one vehicle's plan of the same buildings (57 steps, docs/results.md).
    let makespan = report["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["launch_step"].as_u64().unwrap() + v["held_from_step"].as_u64().unwrap())
        .max()
        .unwrap();
    assert_eq!(report["makespan_step"].as_u64(), Some(makespan));
    let (single, _, one) = plan("missions/paper-two-objects.toml", &[], "host-sim-fleet-one");
    let alone = one["verdict"]["goal"]["held_from_step"].as_u64().unwrap();
    assert!(makespan < alone, "{makespan} against {alone}");
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&single).unwrap();
}

#[test]
fn a_fleet_is_not_exported_to_qgc_nor_planned_as_one_program() {
    for args in [
        &["--export-qgc", "/tmp/never.plan"][..],
        &["--reference"][..],
    ] {
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_host-sim"))
            .args(["plan", "missions/fleet-q09.toml"])
            .args(args)
            .current_dir(ROOT)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{text}");
        assert!(text.contains("not a fleet"), "{text}");
    }
}
