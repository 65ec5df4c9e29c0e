//! Windows solved end to end by branch-and-bound: the anchor window of docs/design.md §9 against
//! the optimum three independent solvers agree on, obstacle avoidance checked between
//! samples, infeasibility reported as such, the shifted plan as incumbent, and the window's
//! node presolve and rounding (`solve_with`) against the plain search on varied windows.

use nalgebra::Vector3;
use planner_core::bnb::{BnbSettings, BranchAndBound, Limits, Outcome, Status, StdClock};
use planner_core::dynamics::{Dynamics, State};
use planner_core::geometry::{Cuboid, Point};
use planner_core::travel::TravelModel;
use planner_core::window::{
    Target, TargetMode, Window, WindowConfig, WindowInputs, WindowPlan, WindowUpdateError,
    WindowWeights,
};

fn cube(c: Point, side: f64) -> Cuboid {
    Cuboid::new(c - Point::repeat(side / 2.0), c + Point::repeat(side / 2.0)).unwrap()
}

fn envelope() -> Cuboid {
    Cuboid::new(
        Point::new(-500.0, -500.0, 0.0),
        Point::new(500.0, 500.0, 100.0),
    )
    .unwrap()
}

const UNIT: WindowWeights = WindowWeights {
    path_error: 1.0,
    input_fluctuation: 1.0,
    time_to_go: 0.0,
};

fn exact() -> Limits {
    Limits {
        deadline: None,
        max_nodes: 200_000,
        rel_gap: 1e-9,
        abs_gap: 1e-6,
        objective_offset: 0.0,
    }
}

struct Anchor {
    building: [Cuboid; 1],
    targets: [Target; 2],
}

/// The anchor window's aim: its second target.
const ANCHOR_AIM: [Point; 1] = [Point::new(43.0, 100.0, 10.0)];

impl Anchor {
    fn new() -> Self {
        let building = Cuboid::new(Point::new(70.0, 70.0, 0.0), Point::new(130.0, 130.0, 60.0))
            .unwrap()
            .inflated(5.0);
        let target = |c| Target {
            region: cube(c, 5.4),
            mode: TargetMode::Required,
        };
        Self {
            building: [building],
            targets: [
                target(Point::new(100.0, 43.0, 10.0)),
                target(Point::new(43.0, 100.0, 10.0)),
            ],
        }
    }

    fn inputs(&self) -> WindowInputs<'_> {
        WindowInputs {
            state: State::at_rest(Point::new(100.0, 40.0, 10.0)),
            last_input_n: Dynamics::paper_evaluation().hover_input_n(),
            targets: &self.targets,
            obstacles: &self.building,
            aims: &ANCHOR_AIM,
            to_go: cube(ANCHOR_AIM[0], 2.0),
        }
    }
}

/// Solves a window with its structure; returns the status, the window's cost (MIQP objective
/// + offset) and plan.
fn solve(
    window: &mut Window,
    inputs: &WindowInputs<'_>,
    incumbent: Option<&[f64]>,
) -> (Status, f64, WindowPlan) {
    let (out, _) = search(window, incumbent, true);
    let mut plan = WindowPlan::with_capacity(window.config());
    if let Some(x) = out.solution() {
        window.read_plan(x, &inputs.state, &mut plan);
    }
    (out.status, out.objective + window.objective_offset(), plan)
}

/// Branch-and-bound on a window, with its structure (`solve_with`) or without (`solve`);
/// the outcome and the nodes it took.
fn search(window: &mut Window, incumbent: Option<&[f64]>, structured: bool) -> (Outcome, u64) {
    let mut bnb = BranchAndBound::new(window.miqp(), BnbSettings::default()).unwrap();
    for (var, priority) in window.branch_priorities() {
        bnb.set_branch_priority(var, priority).unwrap();
    }
    let clock = StdClock::new();
    let out = if structured {
        bnb.solve_with(incumbent, &clock, &exact(), window).clone()
    } else {
        bnb.solve(incumbent, &clock, &exact()).clone()
    };
    let nodes = out.nodes;
    (out, nodes)
}

/// The plan flown by the model between samples, checked at 1000 points per step.
fn assert_clear(plan: &WindowPlan, obstacle: &Cuboid) {
    for w in plan.states.windows(2) {
        for k in 0..=1000 {
            let s = k as f64 / 1000.0;
            let p = w[0].position_m * (1.0 - s) + w[1].position_m * s;
            assert!(
                !obstacle.inflated(-1e-6).contains(&p),
                "{p:?} inside {obstacle:?}"
            );
        }
    }
}

#[test]
fn anchor_window_n10_matches_the_peers_optimum() {
    let anchor = Anchor::new();
    let config = WindowConfig {
        steps: 10,
        obstacles: 1,
        targets: 2,
    };
    let mut window = Window::new(config, &Dynamics::paper_evaluation(), &envelope(), UNIT).unwrap();
    let inputs = anchor.inputs();
    let stats = window.update(&inputs).unwrap();
    assert_eq!(stats.binaries, 80);
    assert!(stats.free_binaries < stats.binaries);
    let (status, cost, plan) = solve(&mut window, &inputs, None);
    assert_eq!(status, Status::Optimal);
    // Gurobi 14, SCIP and DAQP agree on 23459.30 (docs/design.md §9).
    assert!(
        (cost - 23459.30).abs() < 0.01 * 1.0 + 1e-6 * 23459.30,
        "cost {cost}"
    );
    assert_eq!(plan.visits[0], Some(2));
    assert!(
        plan.visits[1].is_some_and(|t| (9..=10).contains(&t)),
        "{:?}",
        plan.visits
    );
    assert_clear(&plan, &anchor.building[0]);
    assert!(plan.states[10].velocity_mps.norm() < 1e-6);
}

#[test]
fn anchor_windows_n15_n20_match_the_peers_optima_in_few_nodes() {
    let anchor = Anchor::new();
    // Gurobi 14, SCIP and DAQP agree on 23471.44 (N = 15) and 23471.70 (N = 20).
    for (steps, optimum) in [(15, 23471.44), (20, 23471.70)] {
        let config = WindowConfig {
            steps,
            obstacles: 1,
            targets: 2,
        };
        let mut window =
            Window::new(config, &Dynamics::paper_evaluation(), &envelope(), UNIT).unwrap();
        let inputs = anchor.inputs();
        window.update(&inputs).unwrap();
        let (out, nodes) = search(&mut window, None, true);
        let cost = out.objective + window.objective_offset();
        assert_eq!(out.status, Status::Optimal, "N = {steps}");
        assert!((cost - optimum).abs() < 0.01, "N = {steps}: cost {cost}");
        // The node presolve settles the window within a few dozen nodes (it took tens of
        // thousands without it).
        assert!(nodes <= 100, "N = {steps}: {nodes} nodes");
        let mut plan = WindowPlan::with_capacity(config);
        window.read_plan(out.solution().unwrap(), &inputs.state, &mut plan);
        assert_clear(&plan, &anchor.building[0]);
        assert_eq!(plan.visits[0], Some(2));
    }
}

/// Windows of every kind: starts at rest and moving, one or two obstacles, required,
/// optional and terminal targets.
fn varied_windows() -> Vec<(State, [Cuboid; 2], Vec<Target>)> {
    let building = Cuboid::new(Point::new(70.0, 70.0, 0.0), Point::new(130.0, 130.0, 60.0))
        .unwrap()
        .inflated(5.0);
    let tower = Cuboid::new(Point::new(20.0, 40.0, 0.0), Point::new(45.0, 60.0, 40.0)).unwrap();
    let required = |c, side| Target {
        region: cube(c, side),
        mode: TargetMode::Required,
    };
    let optional = |c, side, skip_cost| Target {
        region: cube(c, side),
        mode: TargetMode::Optional {
            skip_cost,
            step_cost: 0.0,
        },
    };
    let moving = |p: Point, v: Vector3<f64>| State {
        position_m: p,
        velocity_mps: v,
    };
    vec![
        (
            State::at_rest(Point::new(100.0, 40.0, 10.0)),
            [building, tower],
            vec![required(Point::new(60.0, 55.0, 10.0), 6.0)],
        ),
        (
            moving(Point::new(100.0, 45.0, 20.0), Vector3::new(-8.0, 3.0, 0.0)),
            [building, tower],
            vec![
                optional(Point::new(55.0, 50.0, 20.0), 6.0, 3000.0),
                required(Point::new(50.0, 80.0, 15.0), 6.0),
            ],
        ),
        (
            moving(Point::new(140.0, 60.0, 30.0), Vector3::new(0.0, 10.0, 0.0)),
            [building, tower],
            vec![
                required(Point::new(145.0, 100.0, 30.0), 5.0),
                Target {
                    region: cube(Point::new(140.0, 140.0, 25.0), 10.0),
                    mode: TargetMode::Terminal,
                },
            ],
        ),
        (
            State::at_rest(Point::new(30.0, 20.0, 10.0)),
            [building, tower],
            vec![
                optional(Point::new(15.0, 70.0, 10.0), 5.0, 500.0),
                optional(Point::new(60.0, 75.0, 12.0), 5.0, 20000.0),
            ],
        ),
        (
            moving(Point::new(100.0, 40.0, 10.0), Vector3::new(-12.0, 0.0, 0.0)),
            [building, tower],
            vec![
                optional(Point::new(75.0, 40.0, 10.0), 4.0, 3000.0),
                Target {
                    region: cube(Point::new(55.0, 30.0, 10.0), 8.0),
                    mode: TargetMode::Hold {
                        skip_cost: 5000.0,
                        step_cost: 100.0,
                    },
                },
            ],
        ),
        (
            // A held goal alone, beyond the tower: entered late or not at all.
            moving(Point::new(10.0, 50.0, 20.0), Vector3::new(6.0, 0.0, 2.0)),
            [building, tower],
            vec![Target {
                region: cube(Point::new(62.0, 48.0, 25.0), 10.0),
                mode: TargetMode::Hold {
                    skip_cost: 20000.0,
                    step_cost: 500.0,
                },
            }],
        ),
    ]
}

#[test]
fn node_presolve_and_rounding_keep_the_optimum() {
    let config = WindowConfig {
        steps: 7,
        obstacles: 2,
        targets: 2,
    };
    let d = Dynamics::paper_evaluation();
    let mut window = Window::new(config, &d, &envelope(), UNIT).unwrap();
    for (i, (state, obstacles, targets)) in varied_windows().into_iter().enumerate() {
        let aim = targets.last().unwrap().region.center();
        let inputs = WindowInputs {
            state,
            last_input_n: d.hover_input_n(),
            targets: &targets,
            obstacles: &obstacles,
            aims: &[aim],
            to_go: cube(aim, 2.0),
        };
        window.update(&inputs).unwrap();
        let (plain, plain_nodes) = search(&mut window, None, false);
        let (structured, nodes) = search(&mut window, None, true);
        assert_eq!(plain.status, structured.status, "window {i}");
        if plain.status == Status::Optimal {
            let (a, b) = (plain.objective, structured.objective);
            assert!(
                (a - b).abs() <= 1e-6 * a.abs().max(1.0),
                "window {i}: plain {a} vs structured {b}"
            );
            assert!(
                window.miqp().violation(structured.solution().unwrap()).rows <= 1e-6,
                "window {i}"
            );
        }
        eprintln!(
            "window {i}: {:?}, {plain_nodes} nodes plain, {nodes} with the structure",
            plain.status
        );
    }
}

/// A horizon solves each period in the window whose slots it fills (docs/design.md §4, Sized
/// windows): the empty slots of a larger window change nothing but its size.
#[test]
fn a_window_with_empty_slots_has_the_optimum_of_one_that_fits() {
    let d = Dynamics::paper_evaluation();
    let config = |obstacles, targets| WindowConfig {
        steps: 7,
        obstacles,
        targets,
    };
    let mut spare = Window::new(config(4, 3), &d, &envelope(), UNIT).unwrap();
    for (i, (state, obstacles, targets)) in varied_windows().into_iter().enumerate() {
        for used in 0..=obstacles.len() {
            let aim = targets.last().unwrap().region.center();
            let inputs = WindowInputs {
                state,
                last_input_n: d.hover_input_n(),
                targets: &targets,
                obstacles: &obstacles[..used],
                aims: &[aim],
                to_go: cube(aim, 2.0),
            };
            let mut fits = Window::new(config(used, targets.len()), &d, &envelope(), UNIT).unwrap();
            fits.update(&inputs).unwrap();
            spare.update(&inputs).unwrap();
            let (small, big) = (
                solve(&mut fits, &inputs, None),
                solve(&mut spare, &inputs, None),
            );
            assert_eq!(small.0, big.0, "window {i} with {used} obstacles");
            assert!(
                fits.miqp().num_vars() < spare.miqp().num_vars(),
                "window {i}: the fitting window is smaller"
            );
            if small.0 == Status::Optimal {
                let (a, b) = (small.1, big.1);
                assert!(
                    (a - b).abs() <= 1e-6 * a.abs().max(1.0),
                    "window {i} with {used} obstacles: {a} fitting vs {b} with empty slots"
                );
                assert_eq!(
                    small.2.visits[..targets.len()],
                    big.2.visits[..targets.len()]
                );
            }
        }
    }
}

#[test]
fn a_plain_solve_after_a_structured_one_sees_the_problem_again() {
    // Structured nodes load their own presolved data into clarabel; a plain solve with the
    // same solver must not inherit the last node's.
    let anchor = Anchor::new();
    let config = WindowConfig {
        steps: 10,
        obstacles: 1,
        targets: 2,
    };
    let mut window = Window::new(config, &Dynamics::paper_evaluation(), &envelope(), UNIT).unwrap();
    window.update(&anchor.inputs()).unwrap();
    let mut bnb = BranchAndBound::new(window.miqp(), BnbSettings::default()).unwrap();
    let clock = StdClock::new();
    let structured = bnb
        .solve_with(None, &clock, &exact(), &mut window)
        .objective;
    let plain = bnb.solve(None, &clock, &exact()).clone();
    assert_eq!(plain.status, Status::Optimal);
    assert!(
        (plain.objective - structured).abs() <= 1e-6 * structured.abs(),
        "plain {} vs structured {structured}",
        plain.objective
    );
}

#[test]
fn obstacle_at_full_speed_is_never_cut() {
    // Start at full speed heading east, a wall across the way, the target behind it.
    let wall = [Cuboid::new(Point::new(40.0, -10.0, 0.0), Point::new(50.0, 10.0, 30.0)).unwrap()];
    let targets = [Target {
        region: cube(Point::new(90.0, 0.0, 10.0), 5.0),
        mode: TargetMode::Required,
    }];
    let inputs = WindowInputs {
        state: State {
            position_m: Point::new(0.0, 0.0, 10.0),
            velocity_mps: Vector3::new(15.0, 0.0, 0.0),
        },
        last_input_n: Dynamics::paper_evaluation().hover_input_n(),
        targets: &targets,
        obstacles: &wall,
        aims: &[Point::new(90.0, 0.0, 10.0)],
        to_go: cube(Point::new(90.0, 0.0, 10.0), 2.0),
    };
    let config = WindowConfig {
        steps: 12,
        obstacles: 2,
        targets: 2,
    };
    let mut window = Window::new(config, &Dynamics::paper_evaluation(), &envelope(), UNIT).unwrap();
    window.update(&inputs).unwrap();
    let (status, _, plan) = solve(&mut window, &inputs, None);
    assert_eq!(status, Status::Optimal);
    assert!(plan.visits[0].is_some());
    assert_clear(&plan, &wall[0]);
    // It really went around: some sample is beyond the wall's side or top.
    assert!(plan
        .states
        .iter()
        .any(|s| s.position_m.y.abs() >= 10.0 || s.position_m.z >= 30.0));
}

#[test]
fn a_window_whose_every_path_is_blocked_is_infeasible() {
    // A wall across the whole envelope between the vehicle and a required target.
    let wall = [Cuboid::new(
        Point::new(40.0, -600.0, -10.0),
        Point::new(50.0, 600.0, 200.0),
    )
    .unwrap()];
    let targets = [Target {
        region: cube(Point::new(70.0, 0.0, 10.0), 5.0),
        mode: TargetMode::Required,
    }];
    let inputs = WindowInputs {
        state: State::at_rest(Point::new(30.0, 0.0, 10.0)),
        last_input_n: Dynamics::paper_evaluation().hover_input_n(),
        targets: &targets,
        obstacles: &wall,
        aims: &[Point::new(70.0, 0.0, 10.0)],
        to_go: cube(Point::new(70.0, 0.0, 10.0), 2.0),
    };
    let config = WindowConfig {
        steps: 10,
        obstacles: 1,
        targets: 1,
    };
    let mut window = Window::new(config, &Dynamics::paper_evaluation(), &envelope(), UNIT).unwrap();
    window.update(&inputs).unwrap();
    let (status, _, _) = solve(&mut window, &inputs, None);
    assert_eq!(status, Status::Infeasible);
    // A target out of reach of every step is refused before any solve.
    let far = [Target {
        region: cube(Point::new(400.0, 0.0, 10.0), 5.0),
        mode: TargetMode::Required,
    }];
    let inputs = WindowInputs {
        targets: &far,
        obstacles: &[],
        ..inputs
    };
    assert_eq!(
        window.update(&inputs),
        Err(WindowUpdateError::TargetOutOfReach(0))
    );
}

#[test]
fn the_shifted_plan_is_never_beaten_by_a_worse_one() {
    let anchor = Anchor::new();
    let config = WindowConfig {
        steps: 10,
        obstacles: 1,
        targets: 2,
    };
    let d = Dynamics::paper_evaluation();
    let mut window = Window::new(config, &d, &envelope(), UNIT).unwrap();
    let first = anchor.inputs();
    window.update(&first).unwrap();
    let (_, _, mut plan) = solve(&mut window, &first, None);
    // Fly the first input, then plan again from there with the shifted plan as incumbent.
    let state = d.step(&first.state, &plan.inputs_n[0]);
    let last = plan.inputs_n[0];
    plan.shift(&d);
    assert!((plan.states[0].position_m - state.position_m).norm() < 1e-6);
    let second = WindowInputs {
        state,
        last_input_n: last,
        ..first
    };
    window.update(&second).unwrap();
    let mut x = vec![0.0; window.miqp().num_vars()];
    window
        .point_of_plan(&mut plan, &second, &mut x)
        .expect("the shifted plan fits the window");
    let violation = window.miqp().violation(&x);
    assert!(violation.rows < 1e-5, "{violation:?}");
    let shifted_cost = window.miqp().objective(&x) + window.objective_offset();
    let (status, cost, _) = solve(&mut window, &second, Some(&x));
    assert_eq!(status, Status::Optimal);
    assert!(
        cost <= shifted_cost + 1e-6,
        "{cost} > shifted {shifted_cost}"
    );
}

/// A held goal ([`TargetMode::Hold`]) counts from the step the plan enters it and stays: a
/// vehicle flying through it at speed gets no credit for passing, and the window's cost is
/// the input fluctuation plus `step_cost` per step before the entry, recomputed here from the
/// plan alone.
#[test]
fn a_held_goal_counts_from_the_step_the_plan_stays_inside() {
    let config = WindowConfig {
        steps: 10,
        obstacles: 1,
        targets: 2,
    };
    let d = Dynamics::paper_evaluation();
    let weights = WindowWeights {
        path_error: 0.0,
        input_fluctuation: 1.0,
        time_to_go: 0.0,
    };
    let mut window = Window::new(config, &d, &envelope(), weights).unwrap();
    // At 14 m/s along +x the vehicle is inside the 6 m goal box at step 1 whatever it does
    // (braking from 14 m/s takes two steps), and beyond it at step 2 unless it brakes hard.
    let goal = cube(Point::new(114.0, 0.0, 20.0), 6.0);
    let step_cost = 1000.0;
    for (mode, held) in [
        (
            TargetMode::Optional {
                skip_cost: 1e5,
                step_cost,
            },
            false,
        ),
        (
            TargetMode::Hold {
                skip_cost: 1e5,
                step_cost,
            },
            true,
        ),
    ] {
        let targets = [Target { region: goal, mode }];
        let inputs = WindowInputs {
            state: State {
                position_m: Point::new(100.0, 0.0, 20.0),
                velocity_mps: Vector3::new(14.0, 0.0, 0.0),
            },
            last_input_n: d.hover_input_n(),
            targets: &targets,
            obstacles: &[],
            aims: &[goal.center()],
            to_go: cube(goal.center(), 2.0),
        };
        window.update(&inputs).unwrap();
        let (status, cost, plan) = solve(&mut window, &inputs, None);
        assert_eq!(status, Status::Optimal);
        let entry = plan.visits[0].expect("the goal is reached");
        let inside = |t: usize| {
            goal.inflated(1e-6)
                .contains_closed(&plan.states[t].position_m)
        };
        assert!(inside(entry));
        let mut ifp = 0.0;
        let mut previous = inputs.last_input_n;
        for u in &plan.inputs_n {
            ifp += (u - previous).norm_squared();
            previous = *u;
        }
        let recomputed = ifp + entry as f64 * step_cost;
        assert!(
            (cost - recomputed).abs() <= 1e-4 * recomputed,
            "held {held}: cost {cost} vs recomputed {recomputed}"
        );
        if held {
            assert!(
                (entry..=config.steps).all(inside),
                "left the goal after {entry}"
            );
        } else {
            // Counted on the way through, and not held.
            assert_eq!(entry, 1);
            assert!(!(1..=config.steps).all(inside));
        }
    }
}

/// The time to go beyond the window is priced from its last free state: with time alone
/// priced, a window toward a region far above climbs flat out up to the braking step, and its
/// `tau` is the sustained-speed climb time from where that state's velocity carries it
/// ([`TravelModel::lag_pos_s`]).
#[test]
fn the_time_to_go_is_priced_from_where_the_velocity_carries_the_vehicle() {
    let config = WindowConfig {
        steps: 6,
        obstacles: 1,
        targets: 1,
    };
    let d = Dynamics::paper_evaluation();
    let weights = WindowWeights {
        path_error: 0.0,
        input_fluctuation: 1e-4,
        time_to_go: 1000.0,
    };
    let mut window = Window::new(config, &d, &envelope(), weights).unwrap();
    let region = Cuboid::new(Point::new(-5.0, -5.0, 80.0), Point::new(5.0, 5.0, 90.0)).unwrap();
    let inputs = WindowInputs {
        state: State::at_rest(Point::new(0.0, 0.0, 10.0)),
        last_input_n: d.hover_input_n(),
        targets: &[],
        obstacles: &[],
        aims: &[region.center()],
        to_go: region,
    };
    window.update(&inputs).unwrap();
    let (out, _) = search(&mut window, None, true);
    assert_eq!(out.status, Status::Optimal);
    let x = out.solution().unwrap();
    let mut plan = WindowPlan::with_capacity(config);
    window.read_plan(x, &inputs.state, &mut plan);
    for u in &plan.inputs_n[..config.steps - 1] {
        assert!((u.z - d.input_n.max.z).abs() < 1e-3, "not flat out: {u:?}");
    }
    let miqp = window.miqp();
    let tau = miqp.vars().find(|&v| miqp.name(v) == Ok("tau")).unwrap();
    let m = TravelModel::new(&d);
    let last = plan.states[config.steps - 1];
    let expected =
        (80.0 - last.position_m.z - m.lag_pos_s.z * last.velocity_mps.z) / m.speed_pos_mps.z;
    assert!(
        (x[tau.index()] - expected).abs() < 1e-5,
        "tau {} vs {expected}",
        x[tau.index()]
    );
}
