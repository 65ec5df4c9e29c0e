//! One mission being flown: its rolling horizon, the plan's instant on the flight
//! controller's clock, when the next period is due, and where the vehicle looks.

use core::time::Duration;

use nalgebra::Vector3;
use planner_core::bnb::Clock;
use planner_core::dynamics::{Disturbance, State};
use planner_core::geometry::FaceDir;
use planner_core::horizon::{
    look_direction, plan_flight, Horizon, HorizonSettings, PlanError, PlanSource, StepReport,
    Trigger,
};
use planner_core::limits::MAX_NAME_BYTES;
use planner_core::mission::{Mission, ObjectOfInterest, StartSpec};
use planner_core::route::{Route, Searched};
use planner_core::window::WindowPlan;

use crate::setpoint::{plan_at, PlanPoint};

/// Speed below which a vehicle in the goal counts as arrived, metres per second.
pub const ARRIVED_SPEED_MPS: f64 = 0.2;

/// Slack on "the first state with `time_s >= k dT`": FC times are sums of float ticks.
const PERIOD_SLACK: f64 = 1e-6;

/// How far the vehicle may be from the plan for the next window to be planned from the
/// plan's own state instead of the measured one (docs/design.md, "Planning where the vehicle
/// will be").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingBound {
    /// Position error, metres. Inside the visit margin, so a vehicle within it of a plan
    /// that visits a region is in the region.
    pub position_m: f64,
    /// Velocity error, metres per second.
    pub velocity_mps: f64,
}

impl Default for TrackingBound {
    /// Half the default visit margin of 1 m, and 1 m/s.
    fn default() -> Self {
        Self {
            position_m: 0.1,
            velocity_mps: 1.0,
        }
    }
}

/// What one planning period did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Period {
    /// The horizon's report.
    pub report: StepReport,
    /// True when the window was planned from the plan's own state.
    pub from_plan: bool,
    /// The measured position less the plan's, metres; `None` before the first plan.
    pub offset_m: Option<Vector3<f64>>,
}

impl Period {
    /// Distance from the measured position to the plan's, metres (0 before the first plan).
    pub fn tracking_error_m(&self) -> f64 {
        self.offset_m.map_or(0.0, |e| e.norm())
    }

    /// How far the vehicle drifted off the plan it was outside the tracking bound of:
    /// the offset when the window was planned from the measured state ([`crate::push`]).
    pub fn drift_m(&self) -> Option<Vector3<f64>> {
        self.offset_m.filter(|_| !self.from_plan)
    }
}

/// An object's label in a message, without the heap: its name and `#k` for a piece.
pub type Label = heapless::String<{ MAX_NAME_BYTES + 4 }>;

/// The label of `object` ([`ObjectOfInterest::label`]).
fn label(object: &ObjectOfInterest) -> Label {
    use core::fmt::Write;
    let mut out = Label::new();
    // Cannot fail: a name and `#` and a piece number of up to three digits.
    let _ = write!(out, "{}", object.label());
    out
}

/// Why a flight cannot start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// No route, or no horizon for it.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A region on the route is no deeper than the state estimate's margin on some side.
    #[error(
        "the state estimate's margin of {margin_m:.2} m is not less than the half-depth of \
         {half_depth_m:.2} m of a region of object `{object}` ({face:?} face): no picture of \
         it could be counted (a smaller sensor deviation or bias would fly it)"
    )]
    RegionTooShallow {
        /// The estimate's margin ([`crate::estimate::Estimator::steady_margin_m`]), metres.
        margin_m: f64,
        /// Half the smallest extent of the shallowest region, metres.
        half_depth_m: f64,
        /// The object's label ([`planner_core::mission::ObjectOfInterest::label`]).
        object: Label,
        /// The face its cell lies on.
        face: FaceDir,
    },
}

/// A mission with its route planned and its horizon built.
pub struct Flight {
    mission: Mission,
    horizon: Horizon,
    settings: HorizonSettings,
    bound: TrackingBound,
    /// FC time of the plan's first state; `None` before the first period.
    plan_time_s: Option<f64>,
    /// FC time from which the next period is due.
    next_period_s: f64,
    heading_rad: f64,
}

/// The yaw that looks at `face`, when the look direction is not vertical.
fn yaw_toward(face: FaceDir) -> Option<f64> {
    let l = look_direction(face);
    (l.x != 0.0 || l.y != 0.0).then(|| l.y.atan2(l.x))
}

/// `mission` with its start moved to `state` (into the envelope and the speed bounds, where
/// the measured state is just outside them); `None` when that is still refused (inside an
/// inflated solid).
fn starting_at(mission: &Mission, state: &State) -> Option<Mission> {
    let e = &mission.envelope;
    let bounds = &mission.dynamics.velocity_mps;
    let position = e.nearest_point(&state.position_m);
    let mut spec = mission.spec().clone();
    spec.start = Some(StartSpec {
        position_m: position.into(),
        velocity_mps: bounds.clamp(&state.velocity_mps).into(),
    });
    Mission::new(spec).ok()
}

impl Flight {
    /// Plans the route of `mission` from `state` (the vehicle's, not the file's start: an
    /// onboard restarted in flight goes on from where the vehicle is) after the search
    /// already done, `searched` ([`crate::journal`]), as its flight plan says
    /// ([`plan_flight`]; `settings` where it has none) and builds its horizon. The first
    /// period is due at once.
    ///
    /// A picture counts only when the state estimate is `picture_margin_m` inside a region
    /// ([`Flight::observe`]): a route with a region not deeper than that on each side is
    /// refused, since that region's picture could never be counted.
    pub fn start(
        mission: &Mission,
        state: &State,
        settings: HorizonSettings,
        bound: TrackingBound,
        searched: &Searched,
        picture_margin_m: f64,
    ) -> Result<Self, StartError> {
        let mission = starting_at(mission, state).unwrap_or_else(|| mission.clone());
        let (route, settings) =
            plan_flight(&mission, &settings, searched).map_err(PlanError::Route)?;
        let left = &route.targets[route.searched..];
        let shallowest = left.iter().map(|t| (t, t.region.size().min() / 2.0));
        if let Some((t, half_depth_m)) = shallowest.min_by(|a, b| a.1.total_cmp(&b.1)) {
            if half_depth_m <= picture_margin_m {
                return Err(StartError::RegionTooShallow {
                    margin_m: picture_margin_m,
                    half_depth_m,
                    object: label(&mission.objects[t.object]),
                    face: t.face,
                });
            }
        }
        let horizon = Horizon::new(&mission, route, settings).map_err(PlanError::Horizon)?;
        Ok(Self {
            mission,
            horizon,
            settings,
            bound,
            plan_time_s: None,
            next_period_s: f64::NEG_INFINITY,
            heading_rad: 0.0,
        })
    }

    /// The mission (its start is where the flight began).
    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    /// True when a period is due at FC time `time_s`.
    pub fn is_due(&self, time_s: f64) -> bool {
        time_s >= self.next_period_s
    }

    /// Makes the next period due at once (after a hold: plan from where the vehicle is).
    pub fn replan_now(&mut self) {
        self.next_period_s = f64::NEG_INFINITY;
    }

    /// The half-width of the windows' trust region, metres (infinite: none; docs/design.md
    /// §15).
    pub fn trust_region_m(&self) -> f64 {
        self.horizon.trust_region_m()
    }

    /// The settings flown with (the flight plan's where the mission carries one).
    pub fn settings(&self) -> &HorizonSettings {
        &self.settings
    }

    /// Plans from now on in `disturbance` ([`Horizon::set_disturbance`]); the share of the
    /// still-air input it leaves around the hover.
    pub fn set_disturbance(&mut self, disturbance: &Disturbance) -> f64 {
        self.horizon.set_disturbance(disturbance)
    }

    /// One planning period from `state` measured at FC time `time_s` (observed already:
    /// [`Flight::observe`]). The window starts from the plan's own state at `time_s` while
    /// the vehicle is within the tracking bound of it, so that a vehicle that lags its
    /// setpoints a little is not replanned from behind every period; else from `state`.
    pub fn period(
        &mut self,
        time_s: f64,
        state: &State,
        clock: &impl Clock,
        budget: Duration,
    ) -> Period {
        let reference = self.plan_point(time_s).map(|p| p.state);
        let offset_m = reference.map(|r| state.position_m - r.position_m);
        let tracking_error_m = offset_m.map_or(0.0, |e| e.norm());
        let from_plan = reference.filter(|r| {
            tracking_error_m <= self.bound.position_m
                && (r.velocity_mps - state.velocity_mps).norm() <= self.bound.velocity_mps
        });
        let origin = from_plan.unwrap_or(*state);
        let (_, report) = self.horizon.plan_from(&origin, clock, budget);
        let dt = self.mission.dynamics.dt_s;
        // A shifted plan starts one step after the previous one; any other from `state`.
        self.plan_time_s = match (report.source, self.plan_time_s) {
            (PlanSource::Shifted, Some(t)) => Some(t + dt),
            _ => Some(time_s),
        };
        self.next_period_s = ((time_s / dt + PERIOD_SLACK).floor() + 1.0) * dt;
        Period {
            report,
            from_plan: from_plan.is_some(),
            offset_m,
        }
    }

    /// A state: marks the targets it is in as visited and returns their triggers. Onboard
    /// observes every state, the period's too, before it plans: the picture is owed from
    /// the state that reached the target, and [`Flight::period`] then finds nothing new.
    /// An estimated state counts `margin_m` inside a region ([`crate::estimate`]).
    pub fn observe(&mut self, state: &State, margin_m: f64) -> &[Trigger] {
        self.horizon.observe(state, margin_m)
    }

    /// The plan at FC time `time_s`; `None` before the first period.
    pub fn plan_point(&self, time_s: f64) -> Option<PlanPoint> {
        let start = self.plan_time_s?;
        Some(plan_at(
            self.horizon.plan(),
            &self.mission.dynamics,
            time_s - start,
        ))
    }

    /// Copies the plan into `into` (reusing its storage: no allocation once it has the
    /// window's size) and returns the FC time of its first state; `None` before the first
    /// period.
    pub fn copy_plan(&self, into: &mut WindowPlan) -> Option<f64> {
        let plan = self.horizon.plan();
        into.states.clone_from(&plan.states);
        into.inputs_n.clone_from(&plan.inputs_n);
        into.visits.clone_from(&plan.visits);
        self.plan_time_s
    }

    /// The yaw toward `shooting` (the face of the picture owed), else toward the face of
    /// the next target; `None` when that face is horizontal or none is left.
    fn yaw_for(&self, shooting: Option<FaceDir>) -> Option<f64> {
        let next = self.horizon.next_target().map(|t| t.face);
        shooting.or(next).and_then(yaw_toward)
    }

    /// The heading [`Flight::aim`] would give now, without keeping it.
    pub fn heading(&self, shooting: Option<FaceDir>) -> f64 {
        self.yaw_for(shooting).unwrap_or(self.heading_rad)
    }

    /// The heading of the next setpoint, kept: the yaw toward `shooting`, the face of the
    /// picture owed, else toward the face of the next target (unchanged when that face is
    /// horizontal or none is left).
    pub fn aim(&mut self, shooting: Option<FaceDir>) -> f64 {
        self.heading_rad = self.heading(shooting);
        self.heading_rad
    }

    /// The route flown (the targets searched before a restart first).
    pub fn route(&self) -> &Route {
        self.horizon.route()
    }

    /// Targets visited.
    pub fn visited(&self) -> usize {
        self.horizon.visited()
    }

    /// Targets on the route.
    pub fn total(&self) -> usize {
        self.horizon.route().targets.len()
    }

    /// True when every target is visited.
    pub fn is_searched(&self) -> bool {
        self.horizon.is_searched()
    }

    /// How far the progress monitor has escalated.
    pub fn escalation(&self) -> planner_core::progress::Escalation {
        self.horizon.escalation()
    }

    /// Periods since the last progress.
    pub fn stalled_periods(&self) -> u32 {
        self.horizon.stalled_periods()
    }

    /// True when the mission is done at `state`: every target visited, in the goal, slow.
    pub fn is_done(&self, state: &State) -> bool {
        self.horizon.holds_goal(state) && state.velocity_mps.norm() < ARRIVED_SPEED_MPS
    }

    /// Where a vehicle done at `position_m` holds until the mission is closed: the nearest
    /// point of the goal the visit margin inside it, so that a vehicle that arrived at the
    /// goal's edge is not left there for a disturbance to push out.
    pub fn landing_point(&self, position_m: &Vector3<f64>) -> Vector3<f64> {
        let inside = self
            .mission
            .goal
            .region
            .shrunk(self.settings.visit_margin_m);
        inside.nearest_point(position_m)
    }
}
