//! `host-sim plan`: a mission flown on the nominal model, no IPC.
//!
//! Each period the rolling horizon of planner-core plans from the true state and the vehicle
//! moves by eq `agent_dynamics` under the returned input, exactly. What the planner reports
//! is kept for the planning statistics only; the verdict is the judge's, from the samples.

use std::time::Duration;

use planner_core::bnb::StdClock;
use planner_core::horizon::{
    look_direction, Horizon, HorizonSettings, PlanError, PlanSource, StepReport,
};
use planner_core::mission::Mission;
use planner_core::rehearsal::{choose, Choice, AT_REST_MPS};
use planner_core::route::{plan_route, Route};
use serde::Serialize;

use crate::judge::{judge, Verdict};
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
        let route = plan_route(mission).map_err(PlanError::Route)?;
        (route, settings.horizon, None)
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
            .map(|t| CameraShot::facing(t.face));
        // The camera is turned toward the next face to search (a yaw gimbal for side faces).
        let next_face = horizon
            .route()
            .targets
            .get(horizon.visited())
            .map(|t| t.face);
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
    })
}

/// The figures of `report.json`, for `plan` and `fly` alike.
#[derive(Debug, Serialize)]
pub struct Report {
    /// The mission's name.
    pub mission: String,
    /// The judge's verdict on the flown samples.
    pub verdict: Verdict,
    /// The zone flown per object, with what it guarantees.
    pub zones: Vec<ZoneChoice>,
    /// Cubes visited (by the judge's footprints, per the planner's triggers) of total.
    pub cubes_visited: usize,
    /// Cubes on the route.
    pub cubes_total: usize,
    /// The route's estimated time, seconds.
    pub estimated_time_s: f64,
    /// Planning figures.
    pub planning: Planning,
    /// The candidates rehearsed and the one flown (`plan` unless `--no-rehearsal`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rehearsal: Option<RehearsalFigures>,
    /// The link between the flight controller and onboard (`fly` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<crate::fly::LinkFigures>,
}

/// The zone chosen for one object.
#[derive(Debug, Serialize)]
pub struct ZoneChoice {
    /// The object's name.
    pub object: String,
    /// 1-based zone number.
    pub zone: usize,
    /// The detection probability the zone guarantees.
    pub p_detect: f64,
    /// Its cubes.
    pub cubes: usize,
}

/// What the rehearsal flew, per candidate, and what it chose.
#[derive(Debug, Clone, Serialize)]
pub struct RehearsalFigures {
    /// The candidate flown.
    pub chosen: RehearsedCandidate,
    /// Every candidate rehearsed, in the order rehearsed.
    pub candidates: Vec<RehearsedCandidate>,
    /// Wall time of the rehearsal, seconds.
    pub wall_s: Option<f64>,
}

/// One candidate of the rehearsal.
#[derive(Debug, Clone, Serialize)]
pub struct RehearsedCandidate {
    /// How its order was priced (`sustained` or `ending-at-rest`).
    pub order: &'static str,
    /// Targets per window.
    pub look_ahead: usize,
    /// The price of one step of time, in units of the objective.
    pub time_price: f64,
    /// Step from which it held the goal with every target visited, if it did.
    pub goal_step: Option<usize>,
    /// `w1 PEP + w2 IFP` over the horizon.
    pub objective: f64,
}

impl RehearsalFigures {
    /// The figures of `choice`.
    pub fn of(choice: &Choice) -> Self {
        let candidates: Vec<RehearsedCandidate> = choice
            .rehearsals
            .iter()
            .map(|r| RehearsedCandidate {
                order: r.pricing.name(),
                look_ahead: r.look_ahead,
                time_price: r.time_price,
                goal_step: r.rehearsal.goal_step,
                objective: r.rehearsal.objective,
            })
            .collect();
        Self {
            chosen: candidates[choice.chosen_index].clone(),
            candidates,
            wall_s: None,
        }
    }
}

/// Per-window solve figures.
#[derive(Debug, Serialize)]
pub struct Planning {
    /// Windows solved.
    pub windows: usize,
    /// Solve time per window, milliseconds.
    pub window_ms: Quantiles,
    /// Nodes per window.
    pub nodes: Quantiles,
    /// Periods whose input did not come from a window solved to its gap.
    pub fallbacks: Fallbacks,
    /// Periods whose solve overran the budget by more than one QP solve, as onboard counts
    /// them (`fly` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deadline_misses: Option<u32>,
}

/// What one planning period reports, whoever planned it: the nominal flight's
/// [`StepReport`] or onboard's `PlannerStatus`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodFigures {
    /// Where the plan came from.
    pub source: PlanSource,
    /// Solve time, milliseconds.
    pub solve_ms: f64,
    /// Branch-and-bound nodes.
    pub nodes: u64,
    /// The window was refused before the solve (unknown to onboard's status).
    pub window_error: Option<bool>,
    /// Solids in reach left out of the window (unknown to onboard's status).
    pub solids_left_out: Option<usize>,
}

impl From<&StepReport> for PeriodFigures {
    fn from(r: &StepReport) -> Self {
        Self {
            source: r.source,
            solve_ms: r.solve_time.as_secs_f64() * 1e3,
            nodes: r.nodes,
            window_error: Some(r.window_error),
            solids_left_out: Some(r.solids_left_out),
        }
    }
}

impl Planning {
    /// The figures of `periods`, with onboard's deadline-miss count when known.
    pub fn of(periods: &[PeriodFigures], deadline_misses: Option<u32>) -> Self {
        let count = |f: fn(&PlanSource) -> bool| periods.iter().filter(|r| f(&r.source)).count();
        let known = |f: fn(&PeriodFigures) -> Option<bool>| {
            periods
                .iter()
                .map(f)
                .try_fold(0, |n, b| b.map(|b| n + usize::from(b)))
        };
        Self {
            windows: periods.len(),
            window_ms: Quantiles::of(periods.iter().map(|r| r.solve_ms).collect()),
            nodes: Quantiles::of(periods.iter().map(|r| r.nodes as f64).collect()),
            fallbacks: Fallbacks {
                incumbent: count(|s| matches!(s, PlanSource::Incumbent { .. })),
                shifted: count(|s| matches!(s, PlanSource::Shifted)),
                braking: count(|s| matches!(s, PlanSource::Braking)),
                window_errors: known(|r| r.window_error),
                solids_left_out: known(|r| r.solids_left_out.map(|n| n > 0)),
            },
            deadline_misses,
        }
    }
}

/// Median, 99th percentile and maximum.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Quantiles {
    /// Median.
    pub median: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl Quantiles {
    /// The quantiles of `values` (zeros when empty).
    pub fn of(mut values: Vec<f64>) -> Self {
        if values.is_empty() {
            return Self {
                median: 0.0,
                p99: 0.0,
                max: 0.0,
            };
        }
        values.sort_by(f64::total_cmp);
        let rank =
            |q: f64| values[((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
        Self {
            median: rank(0.5),
            p99: rank(0.99),
            max: values[values.len() - 1],
        }
    }
}

/// How often each fallback was taken.
#[derive(Debug, Serialize)]
pub struct Fallbacks {
    /// The budget ran out; an incumbent was used.
    pub incumbent: usize,
    /// The shifted previous plan was used.
    pub shifted: usize,
    /// A braking plan was used.
    pub braking: usize,
    /// Windows refused before the solve (out of reach, blocked); unknown for `fly`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window_errors: Option<usize>,
    /// Periods in which a solid in reach did not fit the window's obstacle slots; unknown
    /// for `fly`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solids_left_out: Option<usize>,
}

impl Report {
    /// The report of a flight of `mission` along `route`: the judge's verdict on
    /// `trajectory` and the planning figures.
    pub fn new(
        mission: &Mission,
        route: &Route,
        trajectory: &Trajectory,
        planning: Planning,
    ) -> Self {
        let verdict = judge(mission, trajectory);
        let zones = mission
            .objects
            .iter()
            .zip(&route.zones)
            .map(|(o, &z)| {
                let zone = mission.zone(o, z);
                ZoneChoice {
                    object: o.name.as_str().to_owned(),
                    zone: usize::from(z.0) + 1,
                    p_detect: zone.as_ref().map_or(0.0, |z| z.p_guaranteed),
                    cubes: zone.map_or(0, |z| z.cubes.len()),
                }
            })
            .collect();
        Self {
            mission: mission.name().to_owned(),
            cubes_visited: trajectory
                .samples
                .iter()
                .filter(|s| s.camera.is_some())
                .count(),
            cubes_total: route.targets.len(),
            estimated_time_s: route.estimated_time_s,
            zones,
            planning,
            rehearsal: None,
            link: None,
            verdict,
        }
    }

    /// The report of a nominal flight.
    pub fn of_flight(mission: &Mission, flight: &Flight) -> Self {
        let periods: Vec<PeriodFigures> = flight.periods.iter().map(PeriodFigures::from).collect();
        Self {
            rehearsal: flight
                .rehearsal
                .as_ref()
                .map(|(choice, wall_s)| RehearsalFigures {
                    wall_s: Some(*wall_s),
                    ..RehearsalFigures::of(choice)
                }),
            ..Self::new(
                mission,
                &flight.route,
                &flight.trajectory,
                Planning::of(&periods, None),
            )
        }
    }

    /// Writes `report.json`, `trajectory.csv` and the plots of the flight into `out`.
    pub fn write(
        &self,
        out: &std::path::Path,
        mission: &Mission,
        route: &Route,
        trajectory: &Trajectory,
    ) -> Result<(), Box<dyn std::error::Error>> {
        std::fs::create_dir_all(out)?;
        std::fs::write(out.join("report.json"), serde_json::to_string_pretty(self)?)?;
        trajectory.write_csv(std::io::BufWriter::new(std::fs::File::create(
            out.join("trajectory.csv"),
        )?))?;
        crate::plots::write_plots(out, mission, &route.zones, trajectory)?;
        Ok(())
    }

    /// A few lines for a person.
    pub fn summary(&self) -> String {
        let v = &self.verdict;
        let zones: Vec<String> = self
            .zones
            .iter()
            .map(|z| {
                format!(
                    "{} zone {} (p_d >= {:.3}, {} cubes)",
                    z.object, z.zone, z.p_detect, z.cubes
                )
            })
            .collect();
        let held = match v.goal.held_from_step {
            None => "never".to_owned(),
            Some(s) if v.goal.held_by_deadline => format!("{s}, by T"),
            Some(s) => format!("{s}, {} after T", s - u32::from(v.goal.latest_step)),
        };
        let mut text = format!(
            "mission {}: {}\n  zones: {}\n  cubes visited {}/{}, all faces searched: {}, min p_d: {}\n  \
             collisions: {}, in the goal from step {} (first entered at {}; window [{}, {}]), \
             mission time {:.0} s, IFP {:.1}\n  \
             planning: {} windows, {:.1} / {:.1} / {:.1} ms (median / p99 / max), fallbacks: \
             {} incumbent, {} shifted, {} braking\n",
            self.mission,
            if v.passed { "PASSED" } else { "FAILED" },
            zones.join("; "),
            self.cubes_visited,
            self.cubes_total,
            v.all_faces_searched,
            v.min_p_detect.map_or("-".to_owned(), |p| format!("{p:.3}")),
            v.collisions,
            held,
            v.goal_reached_step.map_or("never".to_owned(), |s| s.to_string()),
            v.goal.earliest_step,
            v.goal.latest_step,
            v.mission_time_s,
            v.energy_ifp_n2,
            self.planning.windows,
            self.planning.window_ms.median,
            self.planning.window_ms.p99,
            self.planning.window_ms.max,
            self.planning.fallbacks.incumbent,
            self.planning.fallbacks.shifted,
            self.planning.fallbacks.braking,
        );
        if let Some(r) = &self.rehearsal {
            text.push_str(&format!(
                "  rehearsal: flew the {} order with {} targets ahead at {} per step of time, \
                 best of {} candidates ({:.1} s)\n",
                r.chosen.order,
                r.chosen.look_ahead,
                r.chosen.time_price,
                r.candidates.len(),
                r.wall_s.unwrap_or(f64::NAN)
            ));
        }
        if let Some(misses) = self.planning.deadline_misses {
            text.push_str(&format!("  deadline misses: {misses}\n"));
        }
        if let Some(link) = &self.link {
            text.push_str(&link.summary());
        }
        text
    }
}
