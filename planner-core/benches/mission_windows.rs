//! Every window of whole missions, as onboard plans them: each mission flown once on the
//! nominal model ([`rehearse_observed`]) with onboard's default settings and the mission's
//! flight plan (its rehearsed route and look-ahead when the file carries one, as `host-sim
//! fly` writes it to `rehearsed.toml`; the sustained order otherwise), each window searched
//! to its gap or node limit with no deadline. Prints, per mission and over all windows, the
//! wall time per window (median, p99, max), nodes and QP solves (p99, max), and how many
//! windows took longer than 50 and 100 ms (the targets of docs/results.md), how many were
//! not solved to their gap, and the most solids a window held.
//!
//! ```text
//! cargo bench -p planner-core --features solver --bench mission_windows                 # missions/paper-*.toml
//! cargo bench -p planner-core --features solver --bench mission_windows -- out/outdoors/*/rehearsed.toml
//! cargo bench -p planner-core --features solver --bench mission_windows -- quick         # paper-face-side only
//! ```
//!
//! Relative paths are taken from the workspace's root. Times are wall-clock on one thread, on whatever else the machine runs: give the load
//! beside the figures. Nodes and QP solves do not depend on the load.

use std::path::PathBuf;
use std::time::Instant;

use planner_core::horizon::{plan_flight, HorizonSettings, PlanSource, StepReport};
use planner_core::mission::Mission;
use planner_core::rehearsal::{rehearse_observed, Candidate};
use planner_core::route::Searched;
use planner_core::travel::Pricing;

/// One window's figures.
#[derive(Clone, Copy)]
struct Window {
    ms: f64,
    nodes: u64,
    qps: u64,
    solved: bool,
    solids: usize,
}

/// The `q`-quantile (nearest rank) of `values`, sorted here.
fn quantile(values: &mut [f64], q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    let rank = ((q * values.len() as f64).ceil() as usize).clamp(1, values.len());
    values[rank - 1]
}

fn row(name: &str, windows: &[Window]) {
    let mut ms: Vec<f64> = windows.iter().map(|w| w.ms).collect();
    let mut nodes: Vec<f64> = windows.iter().map(|w| w.nodes as f64).collect();
    let mut qps: Vec<f64> = windows.iter().map(|w| w.qps as f64).collect();
    let over = |limit: f64| windows.iter().filter(|w| w.ms > limit).count();
    let unsolved = windows.iter().filter(|w| !w.solved).count();
    let solids = windows.iter().map(|w| w.solids).max().unwrap_or(0);
    println!(
        "{name:<24} {:>5} {:>7.1} {:>7.1} {:>7.1} {:>6} {:>6} {:>6} {:>6} {:>5} {:>5} {:>5} {:>6}",
        windows.len(),
        quantile(&mut ms, 0.5),
        quantile(&mut ms, 0.99),
        quantile(&mut ms, 1.0),
        quantile(&mut nodes, 0.99),
        quantile(&mut nodes, 1.0),
        quantile(&mut qps, 0.99),
        quantile(&mut qps, 1.0),
        over(50.0),
        over(100.0),
        unsolved,
        solids,
    );
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../missions");
    let paths: Vec<PathBuf> = if args.iter().any(|a| a == "quick") {
        vec![root.join("paper-face-side.toml")]
    } else if args.is_empty() {
        let mut all: Vec<PathBuf> = std::fs::read_dir(&root)
            .expect("the missions folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("paper-") && n.ends_with(".toml"))
            })
            .collect();
        all.sort();
        all
    } else {
        // Cargo runs a bench in its package's folder; paths are given from the workspace's.
        let workspace = root.join("..");
        args.iter().map(|a| workspace.join(a)).collect()
    };
    println!("windows searched to their gap (no deadline), one thread; times in ms\n");
    println!(
        "{:<24} {:>5} {:>7} {:>7} {:>7} {:>6} {:>6} {:>6} {:>6} {:>5} {:>5} {:>5} {:>6}",
        "mission",
        "wins",
        "median",
        "p99",
        "max",
        "nd99",
        "ndmax",
        "qp99",
        "qpmax",
        ">50",
        ">100",
        "unslv",
        "solids"
    );
    let mut all = Vec::new();
    let mut failed = Vec::new();
    for path in &paths {
        let mission = Mission::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (route, settings) =
            plan_flight(&mission, &HorizonSettings::default(), &Searched::default())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let pricing = mission
            .flight_plan()
            .map_or(Pricing::Sustained, |p| p.route_pricing);
        let candidate = Candidate {
            pricing,
            route,
            settings,
        };
        let mut windows = Vec::new();
        let mut last = Instant::now();
        let steps = 2 * usize::from(mission.horizon_steps);
        let flown = rehearse_observed(&mission, &candidate, steps, |r: &StepReport| {
            let now = Instant::now();
            windows.push(Window {
                ms: (now - last).as_secs_f64() * 1e3,
                nodes: r.nodes,
                qps: r.qp_solves,
                solved: r.source == PlanSource::Optimal,
                solids: r.solids_in_window,
            });
            last = now;
        })
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        // A flight that failed flew windows the mission does not need: the bench fails, after
        // printing every row.
        if flown.goal_step.is_none() {
            failed.push(format!("{}: {flown:?}", path.display()));
        }
        let name = path
            .parent()
            .filter(|_| path.ends_with("rehearsed.toml"))
            .unwrap_or(path)
            .file_stem()
            .and_then(|n| n.to_str())
            .unwrap_or("?")
            .to_owned();
        row(&name, &windows);
        all.extend(windows);
    }
    if paths.len() > 1 {
        row("all", &all);
    }
    assert!(
        failed.is_empty(),
        "nominal flights that did not hold the goal: {failed:#?}"
    );
}
