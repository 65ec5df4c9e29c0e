//! The mission planner: zone choice, the route through the zone cubes, and the rolling
//! horizon that flies it.
//!
//! The paper solves the whole mission as one MIQP (Program P2): zone selection (eqs S_5,
//! S_6), visiting every cube of the zone (S_1..S_4), obstacles (O_1, O_2) and the goal
//! (G_1..G_3) over the horizon `T`. Here the discrete decisions the rolling horizon cannot see
//! far enough to make are taken first, and the rest is P2 over short windows:
//!
//! 1. [`crate::route::plan_route`]: per object, among the zones that guarantee its `Q` (S_5)
//!    and whose regions can be reached, the one whose visit sequence is cheapest (S_6,
//!    priced, not assumed); then one open path through every chosen region to the goal
//!    ([`crate::sequence`]), with the travel-time model the cost-to-go uses too
//!    ([`crate::travel`]). [`crate::rehearsal`] can choose between the orders of two travel
//!    models and two look-aheads by flying each on the nominal model first; [`plan_flight`]
//!    takes the choice a mission's flight plan carries.
//! 2. [`Horizon::step`], every period: mark the targets whose region holds the vehicle as
//!    visited (a camera trigger toward the face), load the next targets, the solids its reach
//!    tube meets, an aim per step (`inputs.rs`) and the measured state into the window
//!    ([`crate::window`]), solve it within a time
//!    budget ([`crate::bnb`]) starting from the shifted previous plan, and return the first
//!    input. On a time-out it keeps the best incumbent, else the shifted previous plan, else
//!    a braking plan; it says which. After the last target it flies to the goal and holds.
//!
//! No clock and no I/O: the caller passes its [`Clock`] and budget.

use core::time::Duration;

use nalgebra::Vector3;

use crate::bnb::{BnbError, Clock, Limits, Status};
use crate::dynamics::{Disturbance, Dynamics, State};
use crate::geometry::{Cuboid, FaceDir, Point};
use crate::mission::Mission;
use crate::progress::{Escalation, ProgressMonitor};
use crate::route::{CubeId, Route, RouteError, RouteTarget};
use crate::travel::{Airspace, TravelModel};
use crate::window::{
    Target, WindowBuildError, WindowConfig, WindowInputs, WindowPlan, WindowUpdateError,
    WindowWeights,
};

mod inputs;
mod settings;
mod windows;

pub use settings::{plan_flight, HorizonSettings};

use windows::{least_trust_m, reach_m, trust_region, Windows};

/// Where the input of a period came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanSource {
    /// The window was solved within its gap.
    Optimal,
    /// The budget ran out; the best incumbent found (gap left open).
    Incumbent {
        /// Relative gap to the best bound.
        gap: f64,
    },
    /// No incumbent: the previous window's plan, shifted by one step.
    Shifted,
    /// No plan at all: braking to a hold.
    Braking,
}

/// A camera trigger: the vehicle is inside a target's region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trigger {
    /// Index of the target on the route.
    pub target: usize,
    /// The cube searched: look along its face's inward normal.
    pub cube: CubeId,
}

/// What one period did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Where the input came from.
    pub source: PlanSource,
    /// Branch-and-bound nodes.
    pub nodes: u64,
    /// QP solves.
    pub qp_solves: u64,
    /// Solve time by the caller's clock.
    pub solve_time: Duration,
    /// Binaries left after presolve.
    pub free_binaries: usize,
    /// True when the window was refused before the solve (out of reach, blocked, NaN).
    pub window_error: bool,
    /// Solids in reach that did not fit the window's obstacle slots (the farthest are
    /// left out; a mission should never see this above zero).
    pub solids_left_out: usize,
    /// Solids in the window: every one in reach (docs/design.md §4, Sized windows).
    pub solids_in_window: usize,
    /// The route's estimate of the time still needed from the planning state, seconds
    /// ([`Horizon::time_to_go_s`]).
    pub time_to_go_s: f64,
    /// How far the progress monitor has escalated; at [`Escalation::Aborted`] the input
    /// brakes to a hold and the flight is over.
    pub escalation: Escalation,
}

/// Why the horizon could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum HorizonError {
    /// The window structure could not be built.
    #[error("window: {0}")]
    WindowBuild(#[source] WindowBuildError),
    /// The window structure.
    #[error("window: {0}")]
    Window(#[source] WindowUpdateError),
    /// The solver.
    #[error("solver: {0}")]
    Solver(#[source] BnbError),
}

/// Why a mission cannot be flown: no route, or no rolling horizon for it.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// No route.
    #[error("no route: {0}")]
    Route(#[source] RouteError),
    /// The rolling horizon could not be built.
    #[error("planner: {0}")]
    Horizon(#[source] HorizonError),
}

/// Distance within which the aim counts a detour corner as reached, metres.
const CORNER_REACHED_M: f64 = 1.0;

/// Speed below which the vehicle counts as braked, m/s.
const BRAKED_MPS: f64 = 0.5;

/// The rolling-horizon controller of one mission. All storage is made by [`Horizon::new`].
pub struct Horizon {
    settings: HorizonSettings,
    /// The mission's model, in still air.
    calm: Dynamics,
    /// The model planned on: `calm` in the disturbance set last ([`Horizon::set_disturbance`]).
    dynamics: Dynamics,
    route: Route,
    goal: Cuboid,
    envelope: Cuboid,
    model: TravelModel,
    solids: Vec<Cuboid>,
    /// The windows and their searches, one per number of slots filled.
    windows: Windows,
    visited: Vec<bool>,
    /// The plan being flown (after a step: the one whose first input was returned).
    plan: WindowPlan,
    has_plan: bool,
    /// Work buffers: the window's targets and obstacles, the incumbent vector, triggers.
    targets: Vec<Target>,
    obstacles: Vec<Cuboid>,
    incumbent: Vec<f64>,
    triggers: Vec<Trigger>,
    /// Indices into `solids`, sorted by distance each period.
    by_distance: Vec<usize>,
    /// The window's reach tube this period ([`Window::reach_tube`]).
    tube: Vec<Cuboid>,
    /// The aim of each step this period ([`Horizon::load_aims`]).
    aims: Vec<Point>,
    /// The trust region's half-width, metres (infinite: none).
    trust_m: f64,
    last_input_n: Vector3<f64>,
    /// The time from each target through the rest of the route to the goal, seconds.
    tail_s: Vec<f64>,
    monitor: ProgressMonitor,
    /// Targets a window looks ahead to now (the settings', or one more when escalated).
    look_ahead: usize,
    /// The price of time now (the settings', or raised when escalated).
    time_price: f64,
}

impl Horizon {
    /// Builds the window and its solver for `mission` along `route`.
    pub fn new(
        mission: &Mission,
        route: Route,
        settings: HorizonSettings,
    ) -> Result<Self, HorizonError> {
        let weights = WindowWeights {
            path_error: mission.weights.path_error.max(settings.min_path_weight),
            input_fluctuation: mission.weights.input_fluctuation,
            time_to_go: settings.visit_step_cost / mission.dynamics.dt_s,
        };
        // Any data fits the structure: load a hold at the start to build the solvers on.
        let hold = WindowInputs {
            state: State::at_rest(mission.start.position_m),
            last_input_n: mission.dynamics.hover_input_n(),
            targets: &[],
            obstacles: &[],
            aims: &[mission.start.position_m],
            to_go: mission.goal.region,
        };
        let solids = mission.inflated_solids();
        // Room for every solid a window can reach (docs/design.md §4, Sized windows), within
        // a trust region where more than `window_solids` would be (§15).
        let (trust_m, in_reach) = trust_region(
            &solids,
            &reach_m(&mission.dynamics, settings.window.steps),
            least_trust_m(&mission.dynamics),
            settings.window_solids,
        );
        let capacity = WindowConfig {
            obstacles: settings.window.obstacles.max(in_reach),
            ..settings.window_capacity()
        };
        let mut windows = Windows::new(
            capacity,
            &mission.dynamics,
            &mission.envelope,
            weights,
            settings.bnb,
            settings.envelope_margin_m,
            &hold,
        )?;
        windows.set_all(|w| w.set_trust_region(trust_m));
        let n_targets = route.targets.len();
        let model = TravelModel::new(&mission.dynamics);
        let tail_s = route.tail_s(&mission.goal.region, &model, &solids, mission.envelope);
        Ok(Self {
            tail_s,
            monitor: ProgressMonitor::new(settings.progress),
            look_ahead: settings.window.targets,
            time_price: settings.visit_step_cost,
            by_distance: (0..solids.len()).collect(),
            tube: vec![mission.envelope; settings.window.steps + 1],
            aims: Vec::with_capacity(settings.window.steps + 1),
            trust_m,
            settings,
            calm: mission.dynamics,
            dynamics: mission.dynamics,
            goal: mission.goal.region,
            envelope: mission.envelope,
            model,
            solids,
            incumbent: vec![0.0; windows.max_vars()],
            plan: WindowPlan::with_capacity(settings.window_capacity()),
            has_plan: false,
            windows,
            visited: (0..n_targets).map(|i| i < route.searched).collect(),
            targets: Vec::with_capacity(settings.window_capacity().targets),
            obstacles: Vec::with_capacity(capacity.obstacles),
            triggers: Vec::with_capacity(n_targets),
            last_input_n: mission.dynamics.hover_input_n(),
            route,
        })
    }

    /// The route being flown.
    pub fn route(&self) -> &Route {
        &self.route
    }

    /// How many targets have been visited.
    pub fn visited(&self) -> usize {
        self.visited.iter().filter(|&&v| v).count()
    }

    /// The first target in route order not visited yet; `None` once all are.
    pub fn next_target(&self) -> Option<&RouteTarget> {
        self.route.targets.get(self.next_index()?)
    }

    /// The index on the route of [`Horizon::next_target`].
    fn next_index(&self) -> Option<usize> {
        self.visited.iter().position(|&v| !v)
    }

    /// True when every target has been visited.
    pub fn is_searched(&self) -> bool {
        self.visited.iter().all(|&v| v)
    }

    /// True when every target has been visited and `state` is in the goal region: the
    /// mission is over once the vehicle comes to rest there.
    pub fn holds_goal(&self, state: &State) -> bool {
        self.is_searched() && self.goal.contains_closed(&state.position_m)
    }

    /// The plan of the last period (states from the measured one).
    pub fn plan(&self) -> &WindowPlan {
        &self.plan
    }

    /// The camera triggers of the last observation (or period).
    pub fn triggers(&self) -> &[Trigger] {
        &self.triggers
    }

    /// One period: from the measured `state`, the input to apply now. The solve stops at
    /// `clock.now() + budget`. [`Horizon::observe`] of `state`, then [`Horizon::plan_from`] it.
    pub fn step(
        &mut self,
        state: &State,
        clock: &impl Clock,
        budget: Duration,
    ) -> (Vector3<f64>, StepReport) {
        self.observe(state, 0.0);
        self.plan_from(state, clock, budget)
    }

    /// The route's estimate of the time still needed from `state`, seconds: the travel
    /// model's time to the first unvisited target, then along the route to the goal (to the
    /// goal itself once every target is visited).
    pub fn time_to_go_s(&self, state: &State) -> f64 {
        let airspace = Airspace::new(&self.solids, self.envelope);
        let p = state.position_m;
        match self.next_index() {
            Some(j) => {
                let first = self.route.targets[j].region.center();
                self.model.leg_time_s(&p, &first, &airspace) + self.tail_s[j]
            }
            None => self.model.leg_time_s(&p, &self.goal.center(), &airspace),
        }
    }

    /// Plans from now on in `disturbance` (docs/design.md §10): the windows' input bounds and
    /// the braking fallback's are the calm-air input it leaves ([`Dynamics::under`]), and so
    /// are the speeds of the travel model the time to go is priced with. Returns
    /// the share of the still-air input the push alone leaves around the hover
    /// ([`Dynamics::room_left`]; the reserve is the windows' caution, not the vehicle's limit).
    pub fn set_disturbance(&mut self, disturbance: &Disturbance) -> f64 {
        self.dynamics = self.calm.under(disturbance);
        let input_n = self.dynamics.input_n;
        self.windows.set_all(|w| w.set_input_bounds(input_n));
        // The time to go and the targets in reach at the speeds the push leaves (a climb
        // into a downdraft is slow, and not a stall).
        self.model = TravelModel::new(&self.dynamics);
        let push = Disturbance {
            reserve_n: Vector3::zeros(),
            ..*disturbance
        };
        self.calm.under(&push).room_left(&self.calm)
    }

    /// How far the progress monitor has escalated.
    pub fn escalation(&self) -> Escalation {
        self.monitor.level()
    }

    /// Periods since the last progress ([`ProgressMonitor::stalled_periods`]).
    pub fn stalled_periods(&self) -> u32 {
        self.monitor.stalled_periods()
    }

    /// One period planned from `origin`, without observing it: the measured state, or the
    /// plan's own state at this instant while the vehicle tracks it (the caller observes the
    /// measured states for visits). The progress monitor sees the period first
    /// ([`crate::progress`]) and its level sets the price of time and the look-ahead; once it
    /// aborts, every period brakes to a hold.
    pub fn plan_from(
        &mut self,
        origin: &State,
        clock: &impl Clock,
        budget: Duration,
    ) -> (Vector3<f64>, StepReport) {
        let start = clock.now();
        let state = origin;
        let time_to_go_s = self.time_to_go_s(state);
        let escalation = self.escalate(time_to_go_s, state);
        if escalation == Escalation::Aborted {
            self.brake(state);
            let u = self.plan.inputs_n[0];
            self.last_input_n = u;
            let report = StepReport {
                source: PlanSource::Braking,
                nodes: 0,
                qp_solves: 0,
                solve_time: clock.now().saturating_sub(start),
                free_binaries: 0,
                window_error: false,
                solids_left_out: 0,
                solids_in_window: 0,
                time_to_go_s,
                escalation,
            };
            return (u, report);
        }
        let beyond = self.load_targets(state);
        self.rank_skips();
        let solids_left_out = self.load_obstacles(state);
        let to_go = self.toward(state, &beyond);
        // In the goal it holds, the vehicle comes to rest where braking takes it (within the
        // goal): pulled to the centre it crossed the goal and crept back for seconds.
        self.load_aims(state, &beyond);
        // Moved out for the period (no allocation) so the solve can borrow `self`.
        let targets = core::mem::take(&mut self.targets);
        let obstacles = core::mem::take(&mut self.obstacles);
        let aims = core::mem::take(&mut self.aims);
        // Every target is optional (and the goal held), so no target makes a window
        // infeasible: a window is refused only for a blocked obstacle or a bad state.
        let inputs = WindowInputs {
            state: *state,
            last_input_n: self.last_input_n,
            targets: &targets,
            obstacles: &obstacles,
            aims: &aims,
            to_go,
        };
        let updated = self
            .windows
            .fit(obstacles.len(), targets.len())
            .window
            .update(&inputs);
        let mut report = StepReport {
            source: PlanSource::Braking,
            nodes: 0,
            qp_solves: 0,
            solve_time: Duration::ZERO,
            free_binaries: 0,
            window_error: updated.is_err(),
            solids_left_out,
            solids_in_window: obstacles.len(),
            time_to_go_s,
            escalation,
        };
        // The previous plan moved on by one step: the incumbent, and the fallback.
        if self.has_plan {
            self.plan.shift(&self.dynamics);
        }
        let solved = match updated {
            Ok(stats) => {
                report.free_binaries = stats.free_binaries;
                self.solve(&inputs, clock, start + budget, &mut report)
            }
            Err(_) => false,
        };
        if !solved {
            if self.has_plan {
                report.source = PlanSource::Shifted;
            } else {
                self.brake(state);
            }
        }
        self.targets = targets;
        self.obstacles = obstacles;
        self.aims = aims;
        report.solve_time = clock.now().saturating_sub(start);
        let u = self.plan.inputs_n[0];
        self.last_input_n = u;
        (u, report)
    }

    /// Feeds the period to the progress monitor and applies its level: the price of time
    /// raised, one more target looked ahead to. Returns the level.
    fn escalate(&mut self, time_to_go_s: f64, state: &State) -> Escalation {
        let holding = self.holds_goal(state);
        let level = self.monitor.observe(self.visited(), time_to_go_s, holding);
        let s = &self.settings;
        self.time_price = if level >= Escalation::TimePriceRaised {
            s.visit_step_cost * s.progress.time_price_factor
        } else {
            s.visit_step_cost
        };
        self.look_ahead = s.window.targets + usize::from(level >= Escalation::LookAheadRaised);
        let weight = self.time_price / self.dynamics.dt_s;
        self.windows.set_all(|w| w.set_time_to_go_weight(weight));
        level
    }

    /// Solves the loaded window from the shifted previous plan; on success `plan` holds the
    /// window's plan.
    fn solve(
        &mut self,
        inputs: &WindowInputs<'_>,
        clock: &impl Clock,
        deadline: Duration,
        report: &mut StepReport,
    ) -> bool {
        let (sized, pool) = self.windows.current();
        let (window, bnb) = (&mut sized.window, &mut sized.bnb);
        if bnb.update_data(window.miqp()).is_err() {
            return false;
        }
        let incumbent = &mut self.incumbent[..window.miqp().num_vars()];
        let incumbent = if self.has_plan {
            window
                .point_of_plan(&mut self.plan, inputs, incumbent)
                .map(|()| &*incumbent)
        } else {
            None
        };
        let limits = Limits {
            deadline: Some(deadline),
            max_nodes: self.settings.max_nodes,
            rel_gap: self.settings.rel_gap,
            abs_gap: 1e-6,
            objective_offset: window.objective_offset(),
        };
        // The window's own presolve runs at every node (`Structure`), with its rounding.
        let out = bnb.solve_in(pool, incumbent, clock, &limits, window);
        report.nodes = out.nodes;
        report.qp_solves = out.qp_solves;
        report.source = match out.status {
            Status::Optimal => PlanSource::Optimal,
            Status::Feasible { gap } | Status::StoppedWithIncumbent { gap, .. } => {
                PlanSource::Incumbent { gap }
            }
            Status::Infeasible | Status::Unknown | Status::StoppedWithoutIncumbent { .. } => {
                return false;
            }
        };
        let Some(x) = out.solution() else {
            return false;
        };
        window.read_plan(x, &inputs.state, &mut self.plan);
        self.has_plan = true;
        true
    }

    /// Marks the targets whose interior region holds `state` as visited and returns their
    /// camera triggers (empty when none is new). [`Horizon::step`] observes its state
    /// first; a caller with states between periods (onboard at the flight controller's
    /// rate) observes each of them, so a region passed through between periods still counts.
    /// A state that is an estimate counts only `margin_m` inside a region (its uncertainty,
    /// docs/design.md §10; 0 for an exact state).
    pub fn observe(&mut self, state: &State, margin_m: f64) -> &[Trigger] {
        self.triggers.clear();
        let p = state.position_m;
        for (i, t) in self.route.targets.iter().enumerate() {
            // A small tolerance: the solver puts the plan on the region's boundary.
            let region = if margin_m > 0.0 {
                t.region.shrunk(margin_m)
            } else {
                t.region.inflated(1e-6)
            };
            if !self.visited[i] && region.contains_closed(&p) {
                self.visited[i] = true;
                self.triggers.push(Trigger {
                    target: i,
                    cube: t.cube(),
                });
            }
        }
        &self.triggers
    }

    /// The trust region's half-width along `x` and `y`, metres: infinite unless the mission
    /// has more solids in a window's reach than [`HorizonSettings::window_solids`]
    /// (docs/design.md §15).
    pub fn trust_region_m(&self) -> f64 {
        self.trust_m
    }

    /// A plan that brakes to rest as hard as the bounds allow, then holds.
    fn brake(&mut self, state: &State) {
        let d = self.dynamics;
        let mut x = *state;
        self.plan.states[0] = x;
        for t in 0..self.plan.inputs_n.len() {
            let u = d.braking_input_n(&x);
            self.plan.inputs_n[t] = u;
            x = d.step(&x, &u);
            self.plan.states[t + 1] = x;
        }
        self.plan.visits.iter_mut().for_each(|v| *v = None);
        self.has_plan = false;
    }
}

/// The look direction for a face: along its inward normal.
pub fn look_direction(face: FaceDir) -> Point {
    -face.normal()
}
