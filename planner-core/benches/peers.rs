//! Our branch-and-bound and SCIP on the same window problems, in one run: the anchor window
//! of docs/design.md §9 at N = 10, 15, 20 and the windows of the paper's missions in
//! `cases` (each as updated once, its presolve's bounds included), timed to proven
//! optimality, with the optimum of each and the ratio of the times.
//!
//! ```text
//! scripts/scip-venv                                                   # once: SCIP 10
//! cargo bench -p planner-core --features solver --bench peers         # 5 solves each
//! cargo bench -p planner-core --features solver --bench peers -- 1 quick   # q09-start-0obs only
//! ```
//!
//! SCIP (pyscipopt, one thread, default settings, a time limit of [`SCIP_LIMIT_S`]) reads
//! the window's LP file ([`planner_core::lp`]); its time is its own solving time, without
//! Python's start or the file's reading. Ours is the median of the solves from scratch
//! (no incumbent) with the window's structure and the default limits (relative gap 1e-4;
//! SCIP's default gap is 0). The two optima must agree to 1e-4 relative, else the bench
//! fails. A python with pyscipopt is looked for as the SCIP test does:
//! `SEARCHPLAN_SCIP_PYTHON`, then `.venv/scip`; without one the bench fails.

mod cases;

use core::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use planner_core::bnb::{Limits, Status, StdClock};
use planner_core::lp::Lp;

/// SCIP's time limit per problem, seconds.
const SCIP_LIMIT_S: f64 = 120.0;

/// Reads each LP file named on the command line and prints `status objective seconds`.
const SCIP_SCRIPT: &str = "import sys, pyscipopt
for path in sys.argv[2:]:
    m = pyscipopt.Model()
    m.hideOutput()
    m.setParam('limits/time', float(sys.argv[1]))
    m.setParam('parallel/maxnthreads', 1)
    m.readProblem(path)
    m.optimize()
    obj = m.getObjVal() if m.getNSols() > 0 else float('nan')
    print(m.getStatus(), repr(obj), repr(m.getSolvingTime()), flush=True)
";

fn python() -> PathBuf {
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/scip/bin/python");
    let python = std::env::var_os("SEARCHPLAN_SCIP_PYTHON").map_or(venv, PathBuf::from);
    let ok = Command::new(&python)
        .args(["-c", "import pyscipopt"])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "no python with pyscipopt at {}: run scripts/scip-venv",
        python.display()
    );
    python
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = args.iter().find_map(|a| a.parse().ok()).unwrap_or(5);
    let quick = args.iter().any(|a| a == "quick");
    let python = python();
    let clock = StdClock::new();
    let limits = Limits::default();
    let dir = std::env::temp_dir().join(format!("planner-core-peers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");

    let mut cases = cases::all();
    if quick {
        cases.retain(|c| c.name == "q09-start-0obs");
    }
    let mut ours = Vec::new();
    let mut files = Vec::new();
    for case in &mut cases {
        let name = case.name;
        let mut times: Vec<Duration> = (0..runs)
            .map(|_| {
                let out = case.solve(&clock, &limits);
                assert_eq!(out.status, Status::Optimal, "{name}");
                out.elapsed
            })
            .collect();
        times.sort();
        let objective = case.solve(&clock, &limits).objective;
        ours.push((times[times.len() / 2], objective));
        let path = dir.join(format!("{}.lp", case.name));
        let mut text = String::new();
        let lp = Lp::new(case.window.miqp())
            .titled(case.what)
            .with_objective_offset(case.window.objective_offset());
        write!(text, "{lp}").expect("format");
        std::fs::write(&path, text).expect("write the LP file");
        files.push(path);
    }
    let output = Command::new(&python)
        .args(["-c", SCIP_SCRIPT, &SCIP_LIMIT_S.to_string()])
        .args(&files)
        .output()
        .expect("SCIP runs");
    assert!(
        output.status.success(),
        "SCIP failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    std::fs::remove_dir_all(&dir).expect("remove the LP files");
    let stdout = String::from_utf8_lossy(&output.stdout);

    println!("ours: median of {runs} solves, rel gap 1e-4; SCIP: one thread, its solving time\n");
    println!(
        "{:<16} {:>14} {:>14} {:>10} {:>10} {:>8} {:>9}",
        "case", "ours obj", "SCIP obj", "ours ms", "SCIP ms", "SCIP", "SCIP/ours"
    );
    let mut ratios = Vec::new();
    for ((case, (time, objective)), line) in cases.iter().zip(&ours).zip(stdout.lines()) {
        let mut f = line.split_whitespace();
        let (status, theirs, seconds) = (
            f.next().unwrap_or("?"),
            f.next()
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN),
            f.next()
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN),
        );
        let ratio = seconds / time.as_secs_f64();
        if status == "optimal" {
            assert!(
                (objective - theirs).abs() <= 1e-4 * theirs.abs().max(1.0),
                "{}: ours {objective} vs SCIP {theirs}",
                case.name
            );
            ratios.push(ratio);
        }
        println!(
            "{:<16} {:>14.4} {:>14.4} {:>10.1} {:>10.1} {:>8} {:>9.1}",
            case.name,
            objective,
            theirs,
            time.as_secs_f64() * 1e3,
            seconds * 1e3,
            status,
            ratio
        );
    }
    assert_eq!(ratios.len(), cases.len(), "SCIP proved every case optimal");
    let geomean = (ratios.iter().map(|r| r.ln()).sum::<f64>() / ratios.len() as f64).exp();
    println!("\nSCIP time / ours, geometric mean over the cases: {geomean:.1}");
}
