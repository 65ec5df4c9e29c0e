//! The rehearsal: the candidate it keeps against the others' figures, its flight flown again
//! by a loop written here, and the orders its two travel models give on one face.

use core::time::Duration;

use planner_core::bnb::StdClock;
use planner_core::horizon::{plan_route_priced, Horizon, HorizonSettings};
use planner_core::mission::Mission;
use planner_core::rehearsal::{choose, rehearse, Pricing};

fn mission(name: &str) -> Mission {
    Mission::load(format!(
        "{}/../missions/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The nominal model's settings (`host-sim plan`'s), bounded by nodes.
fn settings() -> HorizonSettings {
    HorizonSettings {
        visit_margin_m: 0.0,
        max_nodes: 2000,
        ..HorizonSettings::default()
    }
}

#[test]
fn the_candidate_kept_is_the_best_rehearsed_and_flies_as_rehearsed() {
    let m = mission("paper-face-front");
    let max_steps = 2 * usize::from(m.horizon_steps);
    let choice = choose(&m, &settings(), max_steps).unwrap();
    // Two orders (the models disagree on this face), each at two look-aheads.
    assert_eq!(choice.rehearsals.len(), 4);
    let key =
        |r: &planner_core::rehearsal::Rehearsal| (r.goal_step.unwrap_or(usize::MAX), r.objective);
    let (pricing, look_ahead, kept) = choice.rehearsals[choice.chosen_index];
    assert_eq!(pricing, choice.chosen.pricing);
    assert_eq!(look_ahead, choice.chosen.settings.window.targets);
    for (_, _, other) in &choice.rehearsals {
        assert!(key(&kept) <= key(other), "{kept:?} kept over {other:?}");
    }
    assert_eq!(kept.visited, choice.chosen.route.targets.len());
    // Deterministic: rehearsed again, the same flight.
    assert_eq!(rehearse(&m, &choice.chosen, max_steps).unwrap(), kept);

    // Flown again here on a real clock whose budget never binds: the same goal step.
    let mut horizon =
        Horizon::new(&m, choice.chosen.route.clone(), choice.chosen.settings).unwrap();
    let clock = StdClock::new();
    let mut state = m.start;
    let mut inside = Vec::new();
    for _ in 0..=max_steps {
        let (u, _) = horizon.step(&state, &clock, Duration::from_secs(600));
        inside.push(horizon.is_searched() && m.goal.region.contains_closed(&state.position_m));
        state = m.dynamics.step(&state, &u);
    }
    let held_from = inside.iter().rposition(|i| !i).map_or(0, |k| k + 1);
    assert!(held_from < inside.len(), "never held the goal");
    assert_eq!(kept.goal_step, Some(held_from));
}

#[test]
fn on_one_face_the_model_ending_at_rest_climbs_the_rows_as_a_snake() {
    for name in ["paper-face-front", "paper-face-above"] {
        let m = mission(name);
        let route = plan_route_priced(&m, Pricing::EndingAtRest.model(&m)).unwrap();
        let centres: Vec<_> = route.targets.iter().map(|t| t.region.center()).collect();
        // Each leg moves one cell along a row or one row up or down, never diagonally: a
        // snake, which changes its vertical direction at most once.
        for w in centres.windows(2) {
            let d = w[1] - w[0];
            let along_row = d.z.abs() < 1e-9 && d.x.abs() > 1.0;
            let up_or_down = d.x.abs() < 1e-9 && d.z.abs() > 1.0;
            assert!(along_row ^ up_or_down, "{name}: {:?} -> {:?}", w[0], w[1]);
        }
        let dz: Vec<f64> = centres
            .windows(2)
            .map(|w| w[1].z - w[0].z)
            .filter(|d| d.abs() > 1.0)
            .collect();
        assert!(
            dz.windows(2).all(|p| p[0].signum() == p[1].signum()),
            "{name}: {dz:?}"
        );
        // From the ground in front (face-front) it climbs; from above it sinks.
        let climbs = dz[0] > 0.0;
        assert_eq!(climbs, m.start.position_m.z < 30.0, "{name}: {dz:?}");
    }
}

#[test]
fn a_flight_too_short_for_the_search_is_rehearsed_without_a_goal_step() {
    let m = mission("paper-face-front");
    let choice = choose(&m, &settings(), 3).unwrap();
    assert!(choice
        .rehearsals
        .iter()
        .all(|(_, _, r)| r.goal_step.is_none()));
    assert!(choice
        .rehearsals
        .iter()
        .all(|(_, _, r)| r.objective.is_finite()));
}
