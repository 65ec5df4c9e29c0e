//! Setpoints interpolated from a plan, checked against the plan computed other ways: whole
//! steps of `Dynamics::step` at the step instants, and between them, under the paper's rows,
//! the straight segment and linear velocity they give in closed form, and under the exact
//! discretisation the continuous vehicle integrated numerically (RK4).

use std::time::Duration;

use nalgebra::Vector3;
use planner_core::bnb::StdClock;
use planner_core::dynamics::{Discretisation, Dynamics, State};
use planner_core::horizon::{Horizon, HorizonSettings};
use planner_core::mission::Mission;
use planner_core::route::{plan_route, Searched};
use planner_core::window::{WindowConfig, WindowPlan};

use onboard::flight::{Flight, TrackingBound};
use onboard::setpoint::plan_at;

fn close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
    (a - b).norm() <= tol * (1.0 + a.norm().max(b.norm()))
}

/// The continuous vehicle `dp/dt = v`, `dv/dt = c (v_inf - v)` (`c = -ln(1 - eta) / dT`,
/// `v_inf = (dT / eta) (u - u_g) / m`) integrated by RK4 for `s` seconds from `x`.
fn continuous(d: &Dynamics, x: &State, u: &Vector3<f64>, s: f64) -> State {
    let c = -(1.0 - d.drag).ln() / d.dt_s;
    let v_inf = (u - d.gravity_force_n()) * (d.dt_s / (d.drag * d.mass_kg));
    let f = |v: &Vector3<f64>| (*v, (v_inf - v) * c);
    let (mut p, mut v) = (x.position_m, x.velocity_mps);
    let n = 2000;
    let h = s / n as f64;
    for _ in 0..n {
        let (p1, v1) = f(&v);
        let (p2, v2) = f(&(v + v1 * (h / 2.0)));
        let (p3, v3) = f(&(v + v2 * (h / 2.0)));
        let (p4, v4) = f(&(v + v3 * h));
        p += (p1 + p2 * 2.0 + p3 * 2.0 + p4) * (h / 6.0);
        v += (v1 + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
    }
    State {
        position_m: p,
        velocity_mps: v,
    }
}

/// Checks `plan_at` on `plan`: at `k dT` the plan's states, which whole steps of
/// `Dynamics::step` reproduce; at fractions of a step the held input `u_k` and, under the
/// paper's rows, the closed form `p_k + s (p_{k+1} - p_k)`, `v_k + s (v_{k+1} - v_k)`, under
/// the exact discretisation the continuous vehicle from `x_k` ([`continuous`]); to a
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
            let (p, v) = match d.discretisation {
                Discretisation::PaperEuler => (
                    a.position_m + (b.position_m - a.position_m) * s,
                    a.velocity_mps + (b.velocity_mps - a.velocity_mps) * s,
                ),
                Discretisation::Exact => {
                    let x = continuous(d, &a, u, s * d.dt_s);
                    (x.position_m, x.velocity_mps)
                }
            };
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
    for (discretisation, tol) in [
        (Discretisation::PaperEuler, 1e-12),
        (Discretisation::Exact, 1e-9),
    ] {
        hand_made_plan(
            &Dynamics {
                dt_s: 0.5,
                discretisation,
                ..Dynamics::paper_evaluation()
            },
            tol,
        );
    }
}

fn hand_made_plan(d: &Dynamics, tol: f64) {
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
    check(&plan, d, tol);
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
    let mut flight = Flight::start(
        &mission,
        &mission.start,
        settings,
        TrackingBound::default(),
        &Searched::default(),
        0.0,
    )
    .unwrap();
    let mut copy = WindowPlan::with_capacity(settings.window_capacity());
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
