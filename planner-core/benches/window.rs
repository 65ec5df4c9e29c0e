//! Criterion medians of one window solve, proven optimal from scratch (no incumbent) with the
//! window's structure and the default limits: the anchor window of docs/design.md §9 at
//! N = 10, 15, 20 and windows from the paper's missions (see `cases`).
//!
//! ```text
//! cargo bench -p planner-core --features solver --bench window
//! ```
//!
//! `window_table` gives p99 and max, nodes, QP solves, presolve and anytime figures.

mod cases;

use core::time::Duration;
use criterion::{criterion_group, criterion_main, Criterion};
use planner_core::bnb::{Limits, Status, StdClock};
use std::hint::black_box;

fn windows(c: &mut Criterion) {
    let clock = StdClock::new();
    let limits = Limits::default();
    let mut group = c.benchmark_group("window");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for mut case in cases::all() {
        // A bench of a wrong answer measures nothing: each case must solve to optimality.
        let status = case.solve(&clock, &limits).status;
        assert_eq!(status, Status::Optimal, "{}", case.name);
        group.bench_function(case.name, |b| {
            b.iter(|| black_box(case.solve(&clock, &limits).objective))
        });
    }
    group.finish();
}

criterion_group!(benches, windows);
criterion_main!(benches);
