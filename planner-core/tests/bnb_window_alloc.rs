//! A rolling-horizon window allocates nothing after its first solve: updating it with a new
//! state, loading the data into branch-and-bound and searching with the window's node
//! presolve and rounding leave only clarabel's small allocate-and-free per QP solve.
//!
//! A counting global allocator sees every allocation of the process, so this file holds a
//! single test, and the allocator counts only on the test's own thread.

use core::sync::atomic::Ordering::Relaxed;
use nalgebra::Vector3;
use planner_core::bnb::{BnbSettings, BranchAndBound, Limits, Status, StdClock};
use planner_core::dynamics::{Dynamics, State};
use planner_core::geometry::{Cuboid, Point};
use planner_core::window::{
    Target, TargetMode, Window, WindowConfig, WindowInputs, WindowPlan, WindowWeights,
};

#[path = "support/counting.rs"]
mod counting;

use counting::{checkpoint, ALLOCATIONS, COUNTED, LIVE, PEAK};

fn cube(c: Point, side: f64) -> Cuboid {
    Cuboid::new(c - Point::repeat(side / 2.0), c + Point::repeat(side / 2.0)).unwrap()
}

#[test]
fn window_updates_and_solves_allocate_only_inside_clarabel() {
    COUNTED.set(true);
    let d = Dynamics::paper_evaluation();
    let envelope = Cuboid::new(
        Point::new(-500.0, -500.0, 0.0),
        Point::new(500.0, 500.0, 100.0),
    )
    .unwrap();
    let config = WindowConfig {
        steps: 10,
        obstacles: 2,
        targets: 3,
    };
    let weights = WindowWeights {
        path_error: 1.0,
        input_fluctuation: 1.0,
        time_to_go: 0.0,
    };
    // The anchor window of docs/design.md §9, then windows along its plan and others with fewer
    // slots used (switched-off slots are data too).
    let building = Cuboid::new(Point::new(70.0, 70.0, 0.0), Point::new(130.0, 130.0, 60.0))
        .unwrap()
        .inflated(5.0);
    let obstacles = [building];
    let targets = [
        Target {
            region: cube(Point::new(100.0, 43.0, 10.0), 5.4),
            mode: TargetMode::Required,
        },
        Target {
            region: cube(Point::new(43.0, 100.0, 10.0), 5.4),
            mode: TargetMode::Required,
        },
    ];
    let optional = [Target {
        region: cube(Point::new(43.0, 100.0, 10.0), 5.4),
        mode: TargetMode::Optional {
            skip_cost: 2000.0,
            step_cost: 0.0,
        },
    }];
    let aims = [Point::new(43.0, 100.0, 10.0)];
    let inputs = |state, targets, obstacles| WindowInputs {
        state,
        last_input_n: d.hover_input_n(),
        targets,
        obstacles,
        aims: &aims,
        to_go: Cuboid::new(Point::new(40.0, 97.0, 7.0), Point::new(46.0, 103.0, 13.0)).unwrap(),
    };
    let start = State::at_rest(Point::new(100.0, 40.0, 10.0));
    let first = inputs(start, &targets, &obstacles);
    let mut window = Window::new(config, &d, &envelope, weights).expect("window");
    window.update(&first).expect("feasible");
    let mut bnb = BranchAndBound::new(window.miqp(), BnbSettings::default()).expect("solver");
    for (var, priority) in window.branch_priorities() {
        bnb.set_branch_priority(var, priority).expect("a binary");
    }
    let limits = Limits::default();
    let clock = StdClock::new();
    let out = bnb.solve_with(None, &clock, &limits, &mut window);
    assert_eq!(out.status, Status::Optimal);
    let mut plan = WindowPlan::with_capacity(config);
    window.read_plan(out.solution().expect("optimal"), &first.state, &mut plan);
    let mut incumbent = vec![0.0; window.miqp().num_vars()];

    let moving = State {
        position_m: Point::new(90.0, 45.0, 12.0),
        velocity_mps: Vector3::new(-6.0, 4.0, 0.5),
    };
    let runs = [
        inputs(plan.states[1], &targets, &obstacles),
        inputs(moving, &targets, &obstacles),
        inputs(moving, &optional, &[]),
        inputs(start, &targets, &obstacles),
    ];
    let mut first_peak = None;
    for (i, w) in runs.iter().enumerate() {
        // The previous plan, shifted, is this window's incumbent where it fits.
        plan.shift(&d);
        let (allocations_before, live_before) = checkpoint();
        window.update(w).expect("feasible");
        bnb.update_data(window.miqp()).expect("same structure");
        let fits = window.point_of_plan(&mut plan, w, &mut incumbent).is_some();
        let out = bnb.solve_with(fits.then_some(&incumbent[..]), &clock, &limits, &mut window);
        let (status, qp_solves) = (out.status, out.qp_solves);
        window.read_plan(out.solution().expect("solved"), &w.state, &mut plan);
        let allocations = ALLOCATIONS.load(Relaxed) - allocations_before;
        let (live_after, peak_above) = (LIVE.load(Relaxed), PEAK.load(Relaxed) - live_before);
        eprintln!(
            "run {i}: {status:?}, {qp_solves} QPs, {allocations} allocations, peak +{peak_above} B"
        );
        assert_eq!(status, Status::Optimal, "run {i}");
        assert_eq!(live_after, live_before, "run {i} kept memory");
        // Clarabel's own: one block per QP solve (its timers), freed by the next.
        assert!(
            allocations as u64 <= qp_solves,
            "run {i}: more than clarabel's"
        );
        assert!(peak_above <= 4096, "run {i}: peak {peak_above} B");
        let peak = *first_peak.get_or_insert(peak_above);
        assert!(peak_above <= peak.max(1024), "run {i}: the peak grew");
    }
}
