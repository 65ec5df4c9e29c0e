//! Per-window figures criterion does not give: time to proven optimality (median, p99,
//! max over many solves), nodes, QP solves, binaries before and after the presolve, and the
//! anytime plan's cost gap to the optimum under a deadline.
//!
//! ```text
//! cargo bench -p planner-core --features solver --bench window_table            # 40 solves
//! cargo bench -p planner-core --features solver --bench window_table -- 200     # per case
//! ```
//!
//! Every solve starts from scratch (no incumbent) on the window as updated once, with the
//! window's structure (`solve_with`) and the default [`Limits`] (relative gap 1e-4). The
//! optimum the gaps refer to is that of one solve with a relative gap of 1e-9. The anytime
//! columns give the worst gap over the solves with a deadline 10 ms and 50 ms after the start
//! (`-` when some solve had no incumbent by then, with their count); `opt` when every such
//! solve finished proven optimal. Times are wall-clock on whatever else the machine runs:
//! run it on a quiet machine.

mod cases;

use core::time::Duration;
use planner_core::bnb::{Clock, Limits, Status, StdClock};

/// The `q`-quantile of sorted durations (nearest rank).
fn quantile(sorted: &[Duration], q: f64) -> Duration {
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() {
    // `cargo bench` passes `--bench`; a bare number is the solve count.
    let runs: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(40);
    let clock = StdClock::new();
    println!("solves per case: {runs}; times in ms; default limits (rel gap 1e-4)\n");
    println!(
        "{:<16} {:>4} {:>4} {:>6} {:>5} {:>5} {:>8} {:>8} {:>8} {:>10} {:>10}",
        "case",
        "bin",
        "free",
        "nodes",
        "QPs",
        "it/QP",
        "median",
        "p99",
        "max",
        "gap@10ms",
        "gap@50ms"
    );
    for mut case in cases::all() {
        let name = case.name;
        let exact = Limits {
            rel_gap: 1e-9,
            ..Limits::default()
        };
        let out = case.solve(&clock, &exact).clone();
        assert_eq!(out.status, Status::Optimal, "{name}");
        let optimum = case.cost(&out);

        let limits = Limits::default();
        let mut times = Vec::with_capacity(runs);
        let (mut nodes, mut qps, mut iterations) = (0, 0, 0);
        for _ in 0..runs {
            let out = case.solve(&clock, &limits);
            assert_eq!(out.status, Status::Optimal, "{name}");
            times.push(out.elapsed);
            (nodes, qps, iterations) = (out.nodes, out.qp_solves, out.qp_iterations);
        }
        times.sort();

        let mut anytime = |budget: Duration| {
            let (mut worst, mut missing, mut all_optimal) = (0.0_f64, 0, true);
            for _ in 0..runs {
                let limits = Limits {
                    deadline: Some(clock.now() + budget),
                    ..Limits::default()
                };
                let out = case.solve(&clock, &limits).clone();
                match out.status {
                    Status::Optimal => {}
                    Status::StoppedWithIncumbent { .. } => all_optimal = false,
                    _ => {
                        missing += 1;
                        continue;
                    }
                }
                worst = worst.max((case.cost(&out) - optimum) / optimum.abs());
            }
            match (missing, all_optimal) {
                (0, true) => "opt".to_string(),
                (0, false) => format!("{:.3}%", 100.0 * worst),
                (m, _) => format!("- ({m})"),
            }
        };
        let (gap10, gap50) = (
            anytime(Duration::from_millis(10)),
            anytime(Duration::from_millis(50)),
        );
        println!(
            "{:<16} {:>4} {:>4} {:>6} {:>5} {:>5.1} {:>8.1} {:>8.1} {:>8.1} {:>10} {:>10}",
            name,
            case.stats.binaries,
            case.stats.free_binaries,
            nodes,
            qps,
            iterations as f64 / qps.max(1) as f64,
            ms(quantile(&times, 0.5)),
            ms(quantile(&times, 0.99)),
            ms(*times.last().expect("a solve")),
            gap10,
            gap50,
        );
    }
    println!();
    for case in cases::all() {
        println!("{:<16} {}", case.name, case.what);
    }
}
