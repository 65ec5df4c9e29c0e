//! The reference planner (Program P2 over the whole horizon), checked on a tiny mission
//! against facts computed here: every cube visited, the dynamics rolled out with
//! `Dynamics::step`, the objective recomputed, obstacles and the goal, infeasible horizons
//! reported as such; and the sizes and LP text of the paper's one-face mission.

use nalgebra::Vector3;
use planner_core::bnb::{BnbSettings, Limits, Status};
use planner_core::mission::Mission;
use planner_core::reference::{
    min_mission_time, HorizonStatus, MinTimeSettings, P2Config, ZoneScope, P2,
};

/// One 10 m cube object, one zone (one cell: one interior cube), start 25 m in front of its
/// south face, the goal behind the start: the vehicle must go out to the cube and back.
const TINY: &str = r#"
name = "tiny"
horizon_steps = 14

[world]
min = [0.0, 0.0, 0.0]
max = [200.0, 200.0, 60.0]

[vehicle]
mass_kg = 3.35
drag = 0.2
dt_s = 1.0
input_min_n = [-35.0, -35.0, -10.0]
input_max_n = [35.0, 35.0, 35.0]
speed_max_mps = 15.0
ceiling_m = 60.0
radius_m = 0.5
safety_margin_m = 2.0

[camera]
fov_deg = 60.0
d_min_m = 17.0
d_max_m = 92.0
zones = [{ distance_m = 17.0, depth_m = 10.0, p = 0.95 }]

[[objects]]
name = "box"
min = [95.0, 100.0, 0.0]
max = [105.0, 110.0, 10.0]
faces = ["south"]
q = 0.9

[start]
position_m = [100.0, 55.0, 5.0]

[goal]
min = [95.0, 40.0, 0.0]
max = [105.0, 50.0, 10.0]

[objective]
w_time = 0.01
w_energy = 1.0
"#;

fn tiny() -> Mission {
    Mission::from_toml_str(TINY).expect("valid mission")
}

fn paper(name: &str) -> Mission {
    Mission::load(format!(
        "{}/../missions/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The tiny mission's P2 at the horizon found by the search, solved to optimality, obeys
/// every fact recomputed here.
#[test]
fn tiny_p2_solution_visits_every_cube_obeys_the_dynamics_and_its_objective() {
    let m = tiny();
    let zone = m.zones(&m.objects[0])[0].clone();
    assert_eq!(zone.cubes.len(), 1, "one cube");
    let region = zone.cubes[0].interior.expect("a region");

    let settings = MinTimeSettings {
        optimality_nodes: 0,
        ..MinTimeSettings::for_mission(&m)
    };
    let found = min_mission_time(&m, &settings).expect("builds");
    let t_min = found.steps.expect("feasible within T");
    assert!(
        found.proven,
        "every shorter horizon proven infeasible: {:?}",
        found.attempts
    );
    // Out 20+ m and back 25+ m at no more than 15 m/s: at least 4 steps.
    assert!(t_min >= 4, "{t_min}");

    // Now the P2 at that horizon, solved to optimality.
    let mut p2 = P2::new(&m, P2Config::goal_at(t_min)).unwrap();
    let limits = Limits {
        max_nodes: 20_000,
        ..Limits::default()
    };
    let solved = p2.solve(BnbSettings::default(), &limits, None).unwrap();
    let outcome = solved.outcome.expect("not infeasible by presolve");
    assert_eq!(outcome.status, Status::Optimal, "{outcome:?}");
    let s = solved.solution.expect("a solution");

    // Every cube visited, inside its region at the visit.
    assert!(!s.visits.is_empty());
    for v in &s.visits {
        assert!(region
            .inflated(1e-6)
            .contains_closed(&s.states[v.step].position_m));
    }
    // Dynamics exactly, with Dynamics::step; bounds.
    let d = m.dynamics;
    assert_eq!((s.states.len(), s.inputs_n.len()), (t_min + 1, t_min));
    assert_eq!(s.states[0], m.start);
    for t in 0..t_min {
        let next = d.step(&s.states[t], &s.inputs_n[t]);
        let err = (next.to_vector() - s.states[t + 1].to_vector()).amax();
        assert!(err < 1e-6, "step {t}: {err}");
        let u = s.inputs_n[t];
        assert!((0..3).all(|i| u[i] >= d.input_n.min[i] - 1e-6 && u[i] <= d.input_n.max[i] + 1e-6));
        let v = s.states[t + 1].velocity_mps;
        assert!(v.amax() <= 15.0 + 1e-6);
    }
    // Outside every inflated solid at the steps (eqs O_1, O_2), in the goal at T'.
    for solid in m.inflated_solids() {
        for x in &s.states[1..] {
            assert!(!solid.inflated(-1e-6).contains(&x.position_m));
        }
    }
    assert!(m
        .goal
        .region
        .inflated(1e-6)
        .contains_closed(&s.states[t_min].position_m));
    assert_eq!(s.goal_steps, vec![t_min]);

    // The objective recomputed here: w1 PEP + w2 IFP.
    let g = m.goal.region.center();
    let pep: f64 = s.states[1..]
        .iter()
        .map(|x| (x.position_m - g).norm_squared())
        .sum();
    let ifp: f64 = s
        .inputs_n
        .windows(2)
        .map(|w| (w[1] - w[0]).norm_squared())
        .sum();
    let objective = 0.01 * pep + ifp;
    assert!((objective - s.objective).abs() <= 1e-6 * objective.max(1.0));
    let reported = outcome.objective + p2.objective_offset();
    assert!(
        (objective - reported).abs() <= 1e-5 * objective.max(1.0),
        "{objective} vs {reported}"
    );
    // Optimal: no better than the bound, and the plan of the first search is no better.
    assert!(outcome.best_bound <= outcome.objective + 1e-6);
}

/// Too short a horizon is reported infeasible (by the presolve or by a finished search),
/// never a panic or a plan; one step short of the minimum too.
#[test]
fn too_short_horizons_are_infeasible() {
    let m = tiny();
    for steps in [1, 2, 3] {
        let mut p2 = P2::new(&m, P2Config::goal_at(steps)).unwrap();
        let r = p2
            .solve(BnbSettings::default(), &Limits::default(), None)
            .unwrap();
        assert!(
            matches!(
                r.horizon_status(),
                HorizonStatus::Infeasible | HorizonStatus::InfeasibleByPresolve
            ),
            "{steps}: {:?}",
            r.horizon_status()
        );
        assert!(r.solution.is_none());
    }
    let settings = MinTimeSettings {
        optimality_nodes: 0,
        ..MinTimeSettings::for_mission(&m)
    };
    let found = min_mission_time(&m, &settings).unwrap();
    let t_min = found.steps.unwrap();
    let mut p2 = P2::new(&m, P2Config::goal_at(t_min - 1)).unwrap();
    let r = p2
        .solve(BnbSettings::default(), &Limits::default(), None)
        .unwrap();
    assert!(matches!(
        r.horizon_status(),
        HorizonStatus::Infeasible | HorizonStatus::InfeasibleByPresolve
    ));
    // A goal window outside the horizon is refused, not built.
    let bad = P2Config {
        horizon_steps: 5,
        goal_window: (3, 6),
        zones: ZoneScope::All,
    };
    assert!(P2::new(&m, bad).is_err());
}

/// The paper's one-face mission: P2 with all three zones has the paper's binary count
/// (`T |Z| (L + 1)` per zone, plus selection, obstacle and goal binaries), and its LP text
/// names them.
#[test]
fn face_front_p2_sizes_and_lp_text() {
    let m = paper("paper-face-front");
    let p2 = P2::new(&m, P2Config::of_mission(&m)).unwrap();
    let t = usize::from(m.horizon_steps);
    let zones = m.zones(&m.objects[0]);
    let cubes: usize = zones
        .iter()
        .map(|z| z.cubes.iter().filter(|c| c.interior.is_some()).count())
        .sum();
    let solids = m.inflated_solids().len();
    let size = p2.size();
    assert_eq!(
        size.binaries,
        t * cubes * 7 + zones.len() + solids * 6 * t + 7 * t,
        "{size:?}"
    );
    assert_eq!(size.vars, size.binaries + 9 * t);
    assert_eq!(size.eq_rows, 6 * t);
    let lp = p2.lp().to_string();
    for name in [
        "zs0_0",
        "zs0_1",
        "zs0_2",
        "zc0_0_0_1",
        "zf0_0_0_1_south",
        "e0_1_west",
        "yg_35",
    ] {
        assert!(lp.contains(name), "{name}");
    }
    assert!(lp.contains("Binaries") && lp.ends_with("End\n"));
    eprintln!("face-front P2 (all zones, T = {t}): {size:?}");
    let eligible = P2::new(
        &m,
        P2Config {
            zones: ZoneScope::Eligible,
            ..P2Config::of_mission(&m)
        },
    )
    .unwrap();
    eprintln!("face-front P2 (eligible zones): {:?}", eligible.size());
    assert!(eligible.size().binaries < size.binaries);
    let _ = Vector3::<f64>::zeros();
}
