//! The mission planner's decisions, checked against facts computed here: zone choice against
//! each candidate zone's own sequence time, and the fallbacks on bad input.

use core::time::Duration;

use nalgebra::Vector3;
use planner_core::bnb::StdClock;
use planner_core::dynamics::{Disturbance, State};
use planner_core::horizon::{Horizon, HorizonSettings, PlanSource};
use planner_core::mission::Mission;
use planner_core::route::plan_route;
use planner_core::sequence::SequenceProblem;
use planner_core::travel::{Airspace, TravelModel};
use planner_core::zones::ZoneIndex;

fn mission(name: &str) -> Mission {
    Mission::load(format!(
        "{}/../missions/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The estimated time of visiting zone `z` of the first object alone, from the start to the goal.
fn zone_time(m: &Mission, z: usize) -> Option<f64> {
    let zone = m.zone(&m.objects[0], ZoneIndex(z as u8))?;
    if !zone.meets_q {
        return None;
    }
    let regions: Vec<_> = zone.cubes.iter().map(|c| c.interior.unwrap()).collect();
    let solids = m.inflated_solids();
    let problem = SequenceProblem::new(
        TravelModel::new(&m.dynamics),
        Airspace::new(&solids, m.envelope),
        m.start.position_m,
        &regions,
        m.goal.region,
    )
    .unwrap();
    let mut cache = vec![0.0; problem.cache_len()];
    Some(problem.solve_with_cache(&mut cache).total_s)
}

#[test]
fn the_cheapest_zone_that_guarantees_q_is_chosen() {
    for (name, expected_zone, cubes) in [
        ("paper-q09", 0, 36),
        ("paper-q07", 1, 16),
        ("paper-weights-time", 2, 4),
    ] {
        let m = mission(name);
        let route = plan_route(&m).unwrap();
        assert_eq!(route.zones, [ZoneIndex(expected_zone)], "{name}");
        assert_eq!(route.targets.len(), cubes, "{name}");
        let times: Vec<Option<f64>> = (0..3).map(|z| zone_time(&m, z)).collect();
        let best = times
            .iter()
            .flatten()
            .copied()
            .fold(f64::INFINITY, f64::min);
        assert_eq!(
            times[expected_zone as usize],
            Some(best),
            "{name}: {times:?}"
        );
        // Every region of the chosen zone is on the route once.
        let zone = m.zone(&m.objects[0], ZoneIndex(expected_zone)).unwrap();
        for c in &zone.cubes {
            let n = route
                .targets
                .iter()
                .filter(|t| Some(t.region) == c.interior)
                .count();
            assert_eq!(n, 1, "{name}");
        }
    }
}

#[test]
fn bad_state_and_no_time_give_a_safe_input_not_a_panic() {
    let m = mission("paper-face-side");
    let route = plan_route(&m).unwrap();
    let mut h = Horizon::new(&m, route, HorizonSettings::default()).unwrap();
    let clock = StdClock::new();
    let within =
        |u: &Vector3<f64>| m.dynamics.input_n.contains(u) && u.iter().all(|c| c.is_finite());

    // A NaN state: refused by the window, braking (no plan yet) with a finite input.
    let nan = State::at_rest(Vector3::new(f64::NAN, 158.0, 10.0));
    let (u, report) = h.step(&nan, &clock, Duration::from_millis(200));
    assert!(report.window_error);
    assert_eq!(report.source, PlanSource::Braking);
    assert!(u.iter().all(|c| c.is_finite()));

    // A normal period plans; then a period with no time at all falls back to the shifted plan.
    let (u, report) = h.step(&m.start, &clock, Duration::from_secs(5));
    assert!(matches!(
        report.source,
        PlanSource::Optimal | PlanSource::Incumbent { .. }
    ));
    assert!(within(&u));
    let next = m.dynamics.step(&m.start, &u);
    let (u2, report) = h.step(&next, &clock, Duration::ZERO);
    assert!(within(&u2));
    assert!(
        matches!(
            report.source,
            PlanSource::Incumbent { .. } | PlanSource::Shifted
        ),
        "{report:?}"
    );
    // No plan yet and no time: braking, from a moving state.
    let moving = State {
        velocity_mps: Vector3::new(5.0, 0.0, 0.0),
        ..m.start
    };
    let mut fresh = Horizon::new(&m, plan_route(&m).unwrap(), HorizonSettings::default()).unwrap();
    let (u, report) = fresh.step(&moving, &clock, Duration::ZERO);
    assert_eq!(report.source, PlanSource::Braking);
    assert!(within(&u));
    // Braking decelerates.
    let after = m.dynamics.step(&moving, &u);
    assert!(after.velocity_mps.norm() < moving.velocity_mps.norm());
}

#[test]
fn a_disturbance_moves_the_input_bounds_the_window_plans_within() {
    // Moving at 10 m/s along -x, away from the face its targets are on, the window turns
    // back. A push of 20 N along -x (a strong wind the flight controller cancels) leaves
    // calm-air inputs of 35 - 20 = 15 N at most: the plan must turn within that, while the
    // calm plan pushes harder.
    let m = mission("paper-face-side");
    let moving = State {
        velocity_mps: Vector3::new(-10.0, 0.0, 0.0),
        ..m.start
    };
    let clock = StdClock::new();
    let budget = Duration::from_secs(5);
    let most_x = |h: &Horizon| {
        h.plan()
            .inputs_n
            .iter()
            .map(|u| u.x)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let mut calm = Horizon::new(&m, plan_route(&m).unwrap(), HorizonSettings::default()).unwrap();
    calm.step(&moving, &clock, budget);
    assert!(most_x(&calm) > 20.0, "calm turns with {} N", most_x(&calm));

    let mut windy = Horizon::new(&m, plan_route(&m).unwrap(), HorizonSettings::default()).unwrap();
    let push = Disturbance {
        force_n: Vector3::new(-20.0, 0.0, 0.0),
        reserve_n: Vector3::zeros(),
    };
    let room = windy.set_disturbance(&push);
    assert!((room - 15.0 / 35.0).abs() < 1e-12, "room left {room}");
    let (u, report) = windy.step(&moving, &clock, budget);
    assert!(matches!(
        report.source,
        PlanSource::Optimal | PlanSource::Incumbent { .. }
    ));
    let most = most_x(&windy);
    assert!(most <= 15.0 + 1e-6, "turns with {most} N");
    assert!(most > 14.9, "the bound binds: {most} N");
    assert!(u.x <= 15.0 + 1e-6);
    // The braking fallback keeps to the same bounds.
    let mut fresh = Horizon::new(&m, plan_route(&m).unwrap(), HorizonSettings::default()).unwrap();
    fresh.set_disturbance(&push);
    let (u, report) = fresh.step(&moving, &clock, Duration::ZERO);
    assert_eq!(report.source, PlanSource::Braking);
    assert!((u.x - 15.0).abs() < 1e-9, "braking with {} N", u.x);
}

/// No plan crosses a solid of its mission: each step's segment of every plan flown is
/// checked here against every inflated solid (not only the window's), none in reach is left
/// out, and where more solids than `window_solids` lie in a window's reach (the city block),
/// the trust region keeps every window to that many and every plan inside the region.
#[test]
fn no_plan_crosses_a_solid_and_the_trust_region_bounds_the_windows_of_a_city_block() {
    let settings = HorizonSettings::default();
    let clock = StdClock::new();
    for (name, periods) in [("own-compound-obstacle", usize::MAX), ("city-block", 40)] {
        let m = mission(name);
        let mut h = Horizon::new(&m, plan_route(&m).unwrap(), settings).unwrap();
        // A hair inside, for the solver's tolerance on the face rows.
        let solids: Vec<_> = m.inflated_solids().iter().map(|s| s.shrunk(1e-4)).collect();
        let trust_m = h.trust_region_m();
        let d = &m.dynamics;
        let (mut state, mut most) = (m.start, 0);
        for _ in 0..usize::from(m.horizon_steps).min(periods) {
            let (u, report) = h.step(&state, &clock, Duration::from_secs(1));
            assert_eq!(report.solids_left_out, 0, "{name}: {report:?}");
            most = most.max(report.solids_in_window);
            let plan = &h.plan().states;
            for w in plan.windows(2) {
                let (a, b) = (&w[0].position_m, &w[1].position_m);
                if let Some(s) = solids.iter().find(|s| s.segment_intersects(a, b)) {
                    panic!("{name}: the plan from {a} to {b} crosses {s:?} ({report:?})");
                }
            }
            let farthest = plan
                .iter()
                .map(|x| (x.position_m - state.position_m).xy().amax())
                .fold(0.0, f64::max);
            // A window's own plan (not a fallback shifted from the one before).
            if matches!(
                report.source,
                PlanSource::Optimal | PlanSource::Incumbent { .. }
            ) {
                assert!(farthest <= trust_m + 1e-6, "{name}: {farthest} m out");
            }
            state = d.step(&state, &u);
            if h.is_searched() && h.holds_goal(&state) {
                break;
            }
        }
        if name == "city-block" {
            assert!(trust_m.is_finite(), "no trust region in the city block");
            assert!(most <= settings.window_solids, "{most} solids in a window");
        } else {
            assert!(trust_m.is_infinite(), "a trust region for {name}");
        }
        assert!(most >= 2, "{name}: at most {most} solids at once");
    }
}
