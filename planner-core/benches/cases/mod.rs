//! The windows the benchmarks solve: the anchor window of docs/design.md §9 at N = 10, 15, 20, and
//! windows from the paper's missions (`missions/paper-q09.toml`, zone 1, and
//! `missions/paper-obstacle-over.toml`, zone 3) with no, one and two obstacles.

// Each bench target uses its own part of this module.
#![allow(dead_code)]

use planner_core::bnb::{BnbSettings, BranchAndBound, Clock, Limits, Outcome};
use planner_core::dynamics::{Dynamics, State};
use planner_core::geometry::{Cuboid, Point};
use planner_core::horizon::HorizonSettings;
use planner_core::mission::Mission;
use planner_core::window::{
    PresolveStats, Target, TargetMode, Window, WindowConfig, WindowInputs, WindowWeights,
};
use planner_core::zones::ZoneIndex;

/// One window, updated once and ready to be solved again and again.
pub struct Case {
    /// A short name for the tables.
    pub name: &'static str,
    /// What the window is, in words.
    pub what: &'static str,
    pub window: Window,
    pub bnb: BranchAndBound,
    /// The presolve of the window.
    pub stats: PresolveStats,
}

impl Case {
    fn new(
        name: &'static str,
        what: &'static str,
        setup: Setup,
        state: State,
        targets: &[Target],
        obstacles: &[Cuboid],
    ) -> Self {
        let config = WindowConfig {
            steps: setup.steps,
            obstacles: obstacles.len().max(1),
            targets: targets.len(),
        };
        let mut window = Window::new(config, &setup.dynamics, &setup.envelope, setup.weights)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let inputs = WindowInputs {
            state,
            last_input_n: setup.dynamics.hover_input_n(),
            targets,
            obstacles,
            aims: &[targets.last().expect("a target").region.center()],
            to_go: targets.last().expect("a target").region,
        };
        let stats = window
            .update(&inputs)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut bnb = BranchAndBound::new(window.miqp(), BnbSettings::default()).expect("solver");
        for (var, priority) in window.branch_priorities() {
            bnb.set_branch_priority(var, priority).expect("a binary");
        }
        Self {
            name,
            what,
            window,
            bnb,
            stats,
        }
    }

    /// One solve from scratch (no incumbent), with the window's structure.
    pub fn solve(&mut self, clock: &impl Clock, limits: &Limits) -> &Outcome {
        self.bnb.solve_with(None, clock, limits, &mut self.window)
    }

    /// The window's cost of a solve's incumbent (`+inf` without one).
    pub fn cost(&self, out: &Outcome) -> f64 {
        out.objective + self.window.objective_offset()
    }
}

/// The model a case's window is built with.
struct Setup {
    steps: usize,
    dynamics: Dynamics,
    envelope: Cuboid,
    weights: WindowWeights,
}

impl Setup {
    fn anchor(steps: usize) -> Self {
        Self {
            steps,
            dynamics: Dynamics::paper_evaluation(),
            envelope: Cuboid::new(
                Point::new(-500.0, -500.0, 0.0),
                Point::new(500.0, 500.0, 100.0),
            )
            .expect("a box"),
            weights: WindowWeights {
                path_error: 1.0,
                input_fluctuation: 1.0,
                time_to_go: 0.0,
            },
        }
    }

    fn mission(mission: &Mission, steps: usize) -> Self {
        Self {
            steps,
            dynamics: mission.dynamics,
            envelope: mission.envelope,
            weights: WindowWeights {
                path_error: mission.weights.path_error,
                input_fluctuation: mission.weights.input_fluctuation,
                time_to_go: 0.0,
            },
        }
    }
}

fn load(file: &str) -> Mission {
    let path = format!("{}/../missions/{file}.toml", env!("CARGO_MANIFEST_DIR"));
    Mission::load(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn required(region: Cuboid) -> Target {
    Target {
        region,
        mode: TargetMode::Required,
    }
}

fn cube(c: Point, side: f64) -> Cuboid {
    Cuboid::new(c - Point::repeat(side / 2.0), c + Point::repeat(side / 2.0)).expect("a box")
}

/// The interior region of the zone's cube on `face` whose centre is nearest `near`.
fn region(mission: &Mission, zone: u8, near: Point) -> Cuboid {
    let zone = mission
        .zone(&mission.objects[0], ZoneIndex(zone))
        .expect("the zone");
    zone.cubes
        .iter()
        .filter_map(|c| c.interior)
        .min_by(|a, b| {
            let (da, db) = ((a.center() - near).norm(), (b.center() - near).norm());
            da.total_cmp(&db)
        })
        .expect("an interior region")
}

/// Every case, anchor windows first.
pub fn all() -> Vec<Case> {
    let mut cases = Vec::new();
    let building = Cuboid::new(Point::new(70.0, 70.0, 0.0), Point::new(130.0, 130.0, 60.0))
        .expect("a box")
        .inflated(5.0);
    let anchor_targets = [
        required(cube(Point::new(100.0, 43.0, 10.0), 5.4)),
        required(cube(Point::new(43.0, 100.0, 10.0), 5.4)),
    ];
    for (name, steps) in [("anchor-N10", 10), ("anchor-N15", 15), ("anchor-N20", 20)] {
        cases.push(Case::new(
            name,
            "docs/design.md §9: round the building's south-west corner, 2 targets",
            Setup::anchor(steps),
            State::at_rest(Point::new(100.0, 40.0, 10.0)),
            &anchor_targets,
            &[building],
        ));
    }

    // paper-q09 (Q = 0.9: zone 1, 36 interior regions about 2.4 x 5.5 x 5.5 m).
    let q09 = load("paper-q09");
    let margin = q09.radius_m + q09.safety_margin_m;
    let building = q09.objects[0].cuboid.inflated(margin);
    let start = q09.start;
    // From the mission start to the two nearest west-face regions (y 230 then 210, z 10).
    let west_far = region(&q09, 0, Point::new(201.0, 230.0, 10.0));
    let west_mid = region(&q09, 0, Point::new(201.0, 210.0, 10.0));
    let south_mid = region(&q09, 0, Point::new(255.0, 156.0, 10.0));
    let first_legs = [required(west_far), required(west_mid)];
    cases.push(Case::new(
        "q09-start-0obs",
        "paper-q09 zone 1: mission start to two west-face regions, no obstacle",
        Setup::mission(&q09, 10),
        start,
        &first_legs,
        &[],
    ));
    // A tower in the straight way from the start, and the building.
    let tower = Cuboid::new(
        Point::new(160.0, 272.0, 0.0),
        Point::new(172.0, 284.0, 50.0),
    )
    .expect("a box")
    .inflated(margin);
    cases.push(Case::new(
        "q09-start-2obs",
        "paper-q09 zone 1: as q09-start-0obs, the building and a tower in the way",
        Setup::mission(&q09, 10),
        start,
        &first_legs,
        &[building, tower],
    ));
    // Round the south-west corner: a west-face region, then a south-face one.
    let corner = [required(west_mid), required(south_mid)];
    for (name, steps) in [("q09-corner-N10", 10), ("q09-corner-N15", 15)] {
        cases.push(Case::new(
            name,
            "paper-q09 zone 1: west face to south face round the building's corner",
            Setup::mission(&q09, steps),
            State::at_rest(Point::new(195.0, 215.0, 10.0)),
            &corner,
            &[building],
        ));
    }

    // paper-obstacle-over (Q = 0.25: zone 3, 4 regions of about 7 x 16 x 16 m), the wall
    // between the building and the goal.
    let over = load("paper-obstacle-over");
    let margin = over.radius_m + over.safety_margin_m;
    let building = over.objects[0].cuboid.inflated(margin);
    let wall = over.obstacles[0].shape.parts[0].inflated(margin);
    let south = region(&over, 2, Point::new(255.0, 110.0, 30.0));
    // The goal as the rolling horizon loads it: entered if worth it, then held, at onboard's
    // default prices. (As a terminal constraint it is out of reach: climbing the 36 m to the
    // wall's top from rest takes more than the window at the 0.6 m/s^2 the thrust leaves.)
    let settings = HorizonSettings::default();
    let to_goal = [
        required(south),
        Target {
            region: over.goal.region,
            mode: TargetMode::Hold {
                skip_cost: settings.skip_cost,
                step_cost: settings.visit_step_cost,
            },
        },
    ];
    cases.push(Case::new(
        "over-wall-2obs",
        "paper-obstacle-over zone 3: south region, then toward the goal behind the wall",
        Setup::mission(&over, 15),
        State::at_rest(Point::new(255.0, 125.0, 30.0)),
        &to_goal,
        &[building, wall],
    ));
    cases
}
