//! Setpoints interpolated from a plan, checked against the plan computed other ways: whole
//! steps of `Dynamics::step` at the step instants, and between them the straight segment
//! and linear velocity that eq `agent_dynamics` gives in closed form.

use std::time::Duration;

use nalgebra::Vector3;
use planner_core::bnb::StdClock;
use planner_core::dynamics::{Dynamics, State};
use planner_core::horizon::{plan_route, Horizon, HorizonSettings};
use planner_core::mission::Mission;
use planner_core::window::{WindowConfig, WindowPlan};

use onboard::flight::Flight;
use onboard::setpoint::plan_at;

fn close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
    (a - b).norm() <= tol * (1.0 + a.norm().max(b.norm()))
}

/// Checks `plan_at` on `plan`: at `k dT` the plan's states, which whole steps of
/// `Dynamics::step` reproduce; at fractions of a step the closed form
/// `p_k + s (p_{k+1} - p_k)`, `v_k + s (v_{k+1} - v_k)` and the held input `u_k`; to a
/// relative `tol` (a solver's plan meets its dynamics rows to its own tolerance only).
fn check(plan: &WindowPlan, d: &Dynamics, tol: f64) {
    let close = |a: &Vector3<f64>, b: &Vector3<f64>| close(a, b, tol);
    let mut stepped = plan.states[0];
    for (k, u) in plan.inputs_n.iter().enumerate() {
        let at = plan_at(plan, d, k as f64 * d.dt_s);
        assert!(close(&at.state.position_m, &stepped.position_m), "step {k}");
        assert!(
            close(&at.state.velocity_mps, &stepped.velocity_mps),
            "step {k}"
        );
        assert_eq!(at.input_n, *u, "step {k}");
        let (a, b) = (plan.states[k], plan.states[k + 1]);
        for s in [0.1, 0.25, 0.5, 0.9, 0.999] {
            let mid = plan_at(plan, d, (k as f64 + s) * d.dt_s);
            let p = a.position_m + (b.position_m - a.position_m) * s;
            let v = a.velocity_mps + (b.velocity_mps - a.velocity_mps) * s;
            assert!(close(&mid.state.position_m, &p), "step {k} + {s}");
            assert!(close(&mid.state.velocity_mps, &v), "step {k} + {s}");
            assert_eq!(mid.input_n, *u, "step {k} + {s}");
        }
        stepped = d.step(&stepped, u);
    }
    let end = plan_at(plan, d, plan.inputs_n.len() as f64 * d.dt_s);
    assert!(close(&end.state.position_m, &stepped.position_m), "the end");
}

#[test]
fn a_hand_made_plan_is_interpolated_exactly() {
    let d = Dynamics {
        dt_s: 0.5,
        ..Dynamics::paper_evaluation()
    };
    let config = WindowConfig {
        steps: 6,
        obstacles: 0,
        targets: 0,
    };
    let mut plan = WindowPlan::with_capacity(config);
    plan.states[0] = State {
        position_m: Vector3::new(10.0, 20.0, 5.0),
        velocity_mps: Vector3::new(2.0, -1.0, 0.5),
    };
    for k in 0..config.steps {
        let t = k as f64;
        plan.inputs_n[k] = Vector3::new(10.0 - 4.0 * t, 3.0 * t - 5.0, 30.0 + t);
        plan.states[k + 1] = d.step(&plan.states[k], &plan.inputs_n[k]);
    }
    check(&plan, &d, 1e-12);
}

#[test]
fn a_solved_window_is_interpolated_exactly() {
    let mission = Mission::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../missions/paper-face-front.toml"
    ))
    .unwrap();
    let route = plan_route(&mission).unwrap();
    let mut horizon = Horizon::new(&mission, route, HorizonSettings::default()).unwrap();
    let moving = State {
        position_m: mission.start.position_m + Vector3::new(0.0, 0.0, 5.0),
        velocity_mps: Vector3::new(1.0, 2.0, 0.5),
    };
    horizon.step(&moving, &StdClock::new(), Duration::from_secs(2));
    let plan = horizon.plan();
    assert_eq!(plan.states[0], moving);
    check(plan, &mission.dynamics, 1e-6);
}

#[test]
fn the_plan_copied_before_a_solve_reuses_its_storage_and_is_the_plan() {
    let mission = Mission::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../missions/paper-face-front.toml"
    ))
    .unwrap();
    let settings = HorizonSettings::default();
    let mut flight = Flight::start(&mission, &mission.start, settings).unwrap();
    let mut copy = WindowPlan::with_capacity(settings.window);
    let storage = (
        copy.states.as_ptr(),
        copy.inputs_n.as_ptr(),
        copy.visits.as_ptr(),
    );
    assert_eq!(
        flight.copy_plan(&mut copy),
        None,
        "no plan before the first period"
    );
    for period in 0..3 {
        let t = f64::from(period) * mission.dynamics.dt_s;
        flight.period(t, &mission.start, &StdClock::new(), Duration::from_secs(2));
        assert_eq!(flight.copy_plan(&mut copy), Some(t));
        assert_eq!(
            (
                copy.states.as_ptr(),
                copy.inputs_n.as_ptr(),
                copy.visits.as_ptr()
            ),
            storage,
            "the copy reallocated"
        );
        for dt in [0.0, 0.3, 1.7, 4.2] {
            assert_eq!(
                plan_at(&copy, &mission.dynamics, (t + dt) - t),
                flight.plan_point(t + dt).unwrap()
            );
        }
    }
}
