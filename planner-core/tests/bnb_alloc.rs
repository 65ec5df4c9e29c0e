//! After its first solve, branch-and-bound allocates nothing of its own: the only heap traffic
//! is clarabel's small allocate-and-free per QP solve.
//!
//! A counting global allocator sees every allocation of the process, so this file holds a
//! single test, and the allocator counts only on the test's own thread (the harness's main
//! thread allocates now and then while a test runs).

use core::sync::atomic::Ordering::Relaxed;
use planner_core::bnb::{BnbSettings, BranchAndBound, Limits, Status, StdClock};
use planner_core::miqp::{Miqp, MiqpBuilder, RowId, VarSpec};

#[path = "support/counting.rs"]
mod counting;

use counting::{checkpoint, ALLOCATIONS, COUNTED, LIVE, PEAK};

/// A problem with a real tree: y_i in [-2, 2] switched on by z_i (upwards) or z_{i+5}
/// (downwards), at most four switches, sum y = 1.5, and a quadratic pull towards targets.
fn problem() -> (Miqp, RowId) {
    let mut b = MiqpBuilder::new();
    let y: Vec<_> = (0..5)
        .map(|_| b.add_var(VarSpec::continuous(-2.0, 2.0)))
        .collect();
    let z: Vec<_> = (0..10).map(|_| b.add_var(VarSpec::binary())).collect();
    for (i, &yi) in y.iter().enumerate() {
        let target = [1.3, -0.7, 0.4, 1.9, -1.2][i];
        b.add_quadratic_cost(yi, yi, 1.0 + i as f64 * 0.3);
        b.add_linear_cost(yi, -2.0 * target);
        b.add_le(&[(yi, 1.0), (z[i], -2.0)], 0.0);
        b.add_le(&[(yi, -1.0), (z[i + 5], -2.0)], 0.0);
        b.add_linear_cost(z[i], 0.15 * (i + 1) as f64);
        b.add_linear_cost(z[i + 5], 0.1 * (5 - i) as f64);
    }
    b.add_quadratic_cost(y[0], y[1], 0.4);
    b.add_le(&z.iter().map(|&v| (v, 1.0)).collect::<Vec<_>>(), 4.0);
    let sum_y = b.add_eq(&y.iter().map(|&v| (v, 1.0)).collect::<Vec<_>>(), 1.5);
    (b.build().expect("valid problem"), sum_y)
}

/// The heap traffic of one solve.
#[derive(Debug)]
struct Measured {
    allocations: usize,
    live_before: usize,
    live_after: usize,
    /// Highest live bytes during the solve, above `live_before`.
    peak_above: usize,
    qp_solves: u64,
}

fn measure(bnb: &mut BranchAndBound, incumbent: Option<&[f64]>, limits: &Limits) -> Measured {
    let clock = StdClock::new();
    let (allocations_before, live_before) = checkpoint();
    let qp_solves = bnb.solve(incumbent, &clock, limits).qp_solves;
    let (allocations_after, live_after) = (ALLOCATIONS.load(Relaxed), LIVE.load(Relaxed));
    Measured {
        allocations: allocations_after - allocations_before,
        live_before,
        live_after,
        peak_above: PEAK.load(Relaxed) - live_before,
        qp_solves,
    }
}

#[test]
fn solves_after_the_first_allocate_only_inside_clarabel() {
    COUNTED.set(true);
    let (mut miqp, sum_y) = problem();
    let exact = Limits {
        rel_gap: 0.0,
        abs_gap: 0.0,
        ..Limits::default()
    };
    let few_nodes = Limits {
        max_nodes: 7,
        ..exact
    };
    // The default pool, and one just deep enough for a dive (the search then stays depth-first).
    for max_open_nodes in [BnbSettings::default().max_open_nodes, 11] {
        let settings = BnbSettings {
            rounding_interval: 3,
            max_open_nodes,
            ..BnbSettings::default()
        };
        let mut bnb = BranchAndBound::new(&miqp, settings).expect("solver");
        let first = bnb.solve(None, &StdClock::new(), &exact);
        assert_eq!(first.status, Status::Optimal);
        let incumbent = first.solution().expect("optimal").to_vec();
        let runs: [(Option<&[f64]>, &Limits); 6] = [
            (None, &exact),
            (Some(&incumbent), &exact),
            (None, &few_nodes),
            (None, &exact),
            (Some(&incumbent), &few_nodes),
            (None, &exact),
        ];
        let mut measured = Vec::with_capacity(runs.len());
        for (incumbent, limits) in runs {
            measured.push(measure(&mut bnb, incumbent, limits));
        }
        eprintln!("pool {max_open_nodes}: {measured:#?}");
        let first_peak = measured[0].peak_above;
        for m in &measured {
            assert!(m.qp_solves >= 7, "too small a search to measure: {m:?}");
            assert_eq!(m.live_after, m.live_before, "a solve kept memory: {m:?}");
            // Clarabel's own: one block per QP solve (its timers), freed by the next.
            assert!(
                m.allocations as u64 <= m.qp_solves,
                "more than clarabel's: {m:?}"
            );
            assert!(m.peak_above <= first_peak, "the peak grew: {m:?}");
            assert!(m.peak_above <= 4096, "{m:?}");
        }

        // Data updates are copies too.
        let y0 = miqp.vars().next().expect("a var");
        miqp.set_linear_cost(y0, -1.0).expect("var");
        miqp.set_coefficient(sum_y, y0, 1.5).expect("structural");
        let (allocations_before, live_before) = checkpoint();
        bnb.update_data(&miqp).expect("same structure");
        let traffic = (
            ALLOCATIONS.load(Relaxed) - allocations_before,
            LIVE.load(Relaxed),
        );
        assert_eq!(traffic, (0, live_before), "update_data allocated");
    }
}
