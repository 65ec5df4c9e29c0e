//! `host-sim plan`: a mission flown on the nominal model, no IPC.
//!
//! Each period the rolling horizon of planner-core plans from the true state and the vehicle
//! moves by eq `agent_dynamics` under the returned input, exactly. What the planner reports
//! is kept for the planning statistics only; the verdict is the judge's, from the samples
//! ([`crate::report`]).

use std::time::Duration;

use planner_core::bnb::StdClock;
use planner_core::horizon::{
    look_direction, plan_flight, Horizon, HorizonSettings, PlanError, StepReport,
};
use planner_core::mission::Mission;
use planner_core::rehearsal::{choose, Choice, AT_REST_MPS};
use planner_core::route::{Route, Searched};

use crate::report::{PeriodFigures, Planning, RehearsalFigures, Report};
use crate::trajectory::{CameraShot, Sample, Trajectory};

/// How a nominal flight is run.
#[derive(Debug, Clone, Copy)]
pub struct FlightSettings {
    /// The rolling horizon's settings.
    pub horizon: HorizonSettings,
    /// Solve budget per period.
    pub budget: Duration,
    /// Steps flown at most.
    pub max_steps: usize,
    /// Choose the route's order and the look-ahead by rehearsing the candidates
    /// ([`planner_core::rehearsal`]); otherwise fly the sustained order with
    /// `horizon.window.targets`.
    pub rehearse: bool,
}

impl FlightSettings {
    /// The defaults for `mission`: a budget of one period; at most twice the mission horizon,
    /// so a mission that overruns `T` is still flown to its end and the verdict says by how
    /// much; rehearsed; onboard's own horizon settings (its visit margin too: `plan` is the
    /// rehearsal of `fly`, and promises only what the vehicle flies).
    pub fn for_mission(mission: &Mission) -> Self {
        Self {
            horizon: HorizonSettings::default(),
            budget: Duration::from_secs_f64(mission.dynamics.dt_s),
            max_steps: 2 * usize::from(mission.horizon_steps),
            rehearse: true,
        }
    }
}

/// A flown mission: the samples, the planner's per-period reports and the route.
pub struct Flight {
    /// Every sample, one per period.
    pub trajectory: Trajectory,
    /// The planner's report of each period.
    pub periods: Vec<StepReport>,
    /// The route flown.
    pub route: Route,
    /// The rehearsal that chose the route and the look-ahead, if one ran, and its wall time
    /// in seconds.
    pub rehearsal: Option<(Choice, f64)>,
    /// The windows' trust region, metres (infinite: none).
    pub trust_region_m: f64,
}

/// Flies `mission`, calling `progress` after each period with (steps flown, visited, total).
pub fn fly(
    mission: &Mission,
    settings: &FlightSettings,
    mut progress: impl FnMut(usize, usize, usize),
) -> Result<Flight, PlanError> {
    let (route, horizon_settings, rehearsal) = if settings.rehearse {
        let started = std::time::Instant::now();
        let choice = choose(mission, &settings.horizon, settings.max_steps)?;
        let wall_s = started.elapsed().as_secs_f64();
        let chosen = &choice.chosen;
        (
            chosen.route.clone(),
            chosen.settings,
            Some((choice, wall_s)),
        )
    } else {
        // As onboard flies it: the flight plan the mission carries, if any.
        let (route, horizon_settings) =
            plan_flight(mission, &settings.horizon, &Searched::default())
                .map_err(PlanError::Route)?;
        (route, horizon_settings, None)
    };
    let mut horizon =
        Horizon::new(mission, route.clone(), horizon_settings).map_err(PlanError::Horizon)?;
    let d = mission.dynamics;
    let clock = StdClock::new();
    let mut state = mission.start;
    let mut samples = Vec::with_capacity(settings.max_steps + 1);
    let mut periods = Vec::with_capacity(settings.max_steps);
    let mut heading = 0.0;
    for k in 0..=settings.max_steps {
        let (u, report) = horizon.step(&state, &clock, settings.budget);
        let shot = horizon
            .triggers()
            .first()
            .map(|t| CameraShot::facing(t.cube.face));
        // The camera is turned toward the next face to search (a yaw gimbal for side faces).
        let next_face = horizon.next_target().map(|t| t.face);
        if let Some(yaw) = shot.and_then(|s| s.yaw_rad()).or_else(|| {
            next_face.and_then(|f| {
                let l = look_direction(f);
                (l.x != 0.0 || l.y != 0.0).then(|| l.y.atan2(l.x))
            })
        }) {
            heading = yaw;
        }
        samples.push(Sample {
            time_s: k as f64 * d.dt_s,
            position_m: state.position_m.into(),
            velocity_mps: state.velocity_mps.into(),
            input_n: u.into(),
            heading_rad: heading,
            camera: shot,
        });
        periods.push(report);
        progress(k, horizon.visited(), horizon.route().targets.len());
        let done = horizon.holds_goal(&state) && state.velocity_mps.norm() < AT_REST_MPS;
        if done || k == settings.max_steps {
            break;
        }
        state = d.step(&state, &u);
    }
    Ok(Flight {
        trajectory: Trajectory::new(samples),
        periods,
        route,
        rehearsal,
        trust_region_m: horizon.trust_region_m(),
    })
}

impl Flight {
    /// The report of the flight: the judge on the samples, the planning figures of the
    /// horizon's reports and the rehearsal's.
    pub fn report(&self, mission: &Mission) -> Report {
        let periods: Vec<PeriodFigures> = self.periods.iter().map(PeriodFigures::from).collect();
        Report {
            rehearsal: self
                .rehearsal
                .as_ref()
                .map(|(choice, wall_s)| RehearsalFigures {
                    wall_s: Some(*wall_s),
                    ..RehearsalFigures::of(choice)
                }),
            ..Report::new(
                mission,
                &self.route,
                &self.trajectory,
                Planning {
                    trust_region_m: Some(self.trust_region_m).filter(|r| r.is_finite()),
                    ..Planning::of(&periods, None)
                },
            )
        }
    }
}
