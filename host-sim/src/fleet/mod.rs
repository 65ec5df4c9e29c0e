//! A fleet's flights (docs/design.md §16): the search shared out
//! ([`planner_core::fleet::split`]), launches timed so that the vehicles' nominal flights
//! keep their separation ([`separation`]), each share planned (`plan`) or flown against its
//! own onboard process under its own prefix (`fly`, all at once), and the whole judged
//! ([`report`]).
//!
//! The fleet's clock starts at the first launch; a vehicle launched `k` steps later waits at
//! its start until then. In lock-step each vehicle's flight controller keeps its own clock,
//! from its launch: the vehicles do not act on each other, so flying them side by side with
//! their clocks offset by their launches is the same flight as flying them in one clock. In
//! real time (`--speed`) a vehicle's flight starts its wait later in wall time too.
//!
//! `out/report.json` holds the fleet's [`FleetReport`]; each vehicle's own report, trajectory
//! and plots go to `out/<name>/`; the scene plots of `out/` show every vehicle.

mod report;
pub mod separation;

use std::time::{Duration, Instant};

use planner_core::fleet::{split, Share, Split, SplitError};
use planner_core::horizon::PlanError;
use planner_core::mission::{Mission, Name};
use planner_core::route::Route;

use crate::fly::{rehearse_for_onboard, FlyError, FlyOptions};
use crate::nominal::FlightSettings;
use crate::report::{RehearsalFigures, Report};
use crate::trajectory::Trajectory;

pub use report::{Approach, FleetReport, SplitFigures, VehicleEntry};
use separation::{launch_steps, Track};

/// One vehicle's flight of its share.
pub struct Flown {
    /// Its share.
    pub share: Share,
    /// Its report, on its own clock.
    pub report: Report,
    /// Its samples, on its own clock (0 at its launch).
    pub trajectory: Trajectory,
    /// The route it flew.
    pub route: Route,
    /// Its launch, steps after the first.
    pub launch_step: u32,
}

impl Flown {
    /// Its samples on the fleet's clock.
    pub fn track(&self) -> Track<'_> {
        Track {
            samples: &self.trajectory.samples,
            launch_s: f64::from(self.launch_step) * self.share.mission.dynamics.dt_s,
        }
    }
}

/// Why a fleet was not flown to a verdict.
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    /// The search could not be shared out.
    #[error("sharing the search out: {0}")]
    Split(#[source] SplitError),
    /// A vehicle's share could not be planned.
    #[error("`{vehicle}`: {source}")]
    Plan {
        /// The vehicle.
        vehicle: Name,
        /// Why.
        #[source]
        source: Box<PlanError>,
    },
    /// A vehicle's share could not be flown.
    #[error("`{vehicle}`: {source}")]
    Fly {
        /// The vehicle.
        vehicle: Name,
        /// Why.
        #[source]
        source: Box<FlyError>,
    },
    /// No launch delay up to the mission's horizon keeps two nominal flights apart.
    #[error(
        "`{vehicle}` comes within {distance_m:.2} m of `{other}` however long it waits at its \
         start (up to {max_steps} steps; {need_m:.2} m needed: separation_m plus the safety \
         margin)"
    )]
    Separation {
        /// The vehicle that could not be launched.
        vehicle: Name,
        /// The one it meets.
        other: Name,
        /// Their least distance with the longest wait, metres.
        distance_m: f64,
        /// The distance needed, metres.
        need_m: f64,
        /// The longest wait tried, steps.
        max_steps: u32,
    },
    /// A vehicle's thread panicked.
    #[error("`{0}`: its flight's thread panicked")]
    Panicked(Name),
}

/// A share's nominal flight, on the vehicle's own clock, and the rehearsal that chose its
/// flight plan (`fly`).
struct Nominal {
    share: Share,
    flight: crate::nominal::Flight,
    rehearsal: Option<RehearsalFigures>,
}

/// A share to fly, with its launch and its vehicle's options.
struct Launch {
    share: Share,
    launch_step: u32,
    rehearsal: Option<RehearsalFigures>,
    opts: FlyOptions,
}

/// Each vehicle's options for `host-sim fly`: `opts` with the prefix `<prefix><name>_` and
/// the root `<root>/<index>` (a folder of its own for its onboard's mission file and
/// journal), in the fleet's order. Check their links before anything is flown: a name too
/// long for iceoryx2's paths is the mission's or the command line's fault.
pub fn vehicle_options(mission: &Mission, opts: &FlyOptions) -> Vec<FlyOptions> {
    let (link, _) = opts.link();
    let root = link.root.unwrap_or_default();
    mission
        .fleet
        .iter()
        .enumerate()
        .map(|(i, member)| {
            let mut own = opts.clone();
            own.prefix = Some(format!("{}{}_", link.prefix, member.name));
            own.root = Some(root.join(i.to_string()));
            own
        })
        .collect()
}

/// `host-sim plan` of a fleet: the search shared out, every share planned on the nominal
/// model with `settings` (the whole mission's) at once, the launches timed.
pub fn plan(
    mission: &Mission,
    settings: &FlightSettings,
) -> Result<(FleetReport, Vec<Flown>), FleetError> {
    let (split, figures) = share_out(mission)?;
    let nominal = each(split.shares, |share| nominal(share, settings))?;
    let launches = launches(mission, &nominal)?;
    let flown = nominal
        .into_iter()
        .zip(launches)
        .map(|(n, launch_step)| Flown {
            report: n.flight.report(&n.share.mission),
            trajectory: n.flight.trajectory,
            route: n.flight.route,
            share: n.share,
            launch_step,
        })
        .collect::<Vec<_>>();
    Ok((FleetReport::new(mission, figures, &flown), flown))
}

/// `host-sim fly` of a fleet: the search shared out; every share rehearsed as
/// [`rehearse_for_onboard`] does (unless `rehearse` is `None`; else with these node limits)
/// and flown on the nominal model as onboard will fly it, to time the launches; then every
/// share flown at once, against its own onboard child under `<prefix><name>_` with its own
/// root folder.
pub fn fly(
    mission: &Mission,
    opts: &FlyOptions,
    rehearse: Option<Option<u64>>,
) -> Result<(FleetReport, Vec<Flown>), FleetError> {
    let (split, figures) = share_out(mission)?;
    let max_nodes = rehearse.flatten();
    let mut settings = FlightSettings::for_mission(mission);
    settings.rehearse = false;
    if let Some(n) = max_nodes {
        settings.horizon.max_nodes = n;
    }
    let rehearsed = each(split.shares, |mut share| {
        let mut rehearsal = None;
        if rehearse.is_some() {
            let r = rehearse_for_onboard(&share.mission, max_nodes).map_err(|source| {
                FleetError::Fly {
                    vehicle: share.name.clone(),
                    source: Box::new(source),
                }
            })?;
            share.mission = r.mission;
            rehearsal = Some(r.figures);
        }
        let mut n = nominal(share, &settings)?;
        n.rehearsal = rehearsal;
        Ok(n)
    })?;
    let launches = launches(mission, &rehearsed)?;
    let (link, own_root) = opts.link();
    let root = link.root.unwrap_or_default();
    let dt = mission.dynamics.dt_s;
    let launched = rehearsed
        .into_iter()
        .zip(launches)
        .zip(vehicle_options(mission, opts))
        .map(|((n, launch_step), opts)| Launch {
            share: n.share,
            launch_step,
            rehearsal: n.rehearsal,
            opts,
        });
    let flown = each(launched.collect(), |launch: Launch| {
        let Launch {
            share,
            launch_step,
            rehearsal,
            opts: own,
        } = launch;
        if let Some(speed) = opts.speed {
            std::thread::sleep(Duration::from_secs_f64(f64::from(launch_step) * dt / speed));
        }
        let flight = crate::fly::fly(&share.mission, &own).map_err(|source| FleetError::Fly {
            vehicle: share.name.clone(),
            source: Box::new(source),
        })?;
        let mut report = flight.report(&share.mission);
        report.rehearsal = rehearsal;
        Ok(Flown {
            report,
            trajectory: flight.trajectory,
            route: flight.route,
            share,
            launch_step,
        })
    });
    if own_root {
        std::fs::remove_dir_all(&root).ok();
    }
    let flown = flown?;
    Ok((FleetReport::new(mission, figures, &flown), flown))
}

/// `share` flown on the nominal model with `settings`.
fn nominal(share: Share, settings: &FlightSettings) -> Result<Nominal, FleetError> {
    match crate::nominal::fly(&share.mission, settings, |_, _, _| ()) {
        Ok(flight) => Ok(Nominal {
            share,
            flight,
            rehearsal: None,
        }),
        Err(source) => Err(FleetError::Plan {
            vehicle: share.name,
            source: Box::new(source),
        }),
    }
}

/// The launches that keep the nominal flights [`Mission::planned_separation_m`] apart, the
/// longest share first, waits up to the mission's horizon.
fn launches(mission: &Mission, nominal: &[Nominal]) -> Result<Vec<u32>, FleetError> {
    let tracks: Vec<&[crate::trajectory::Sample]> = nominal
        .iter()
        .map(|n| &n.flight.trajectory.samples[..])
        .collect();
    let mut first: Vec<usize> = (0..nominal.len()).collect();
    first.sort_by(|a, b| {
        let t = |i: usize| nominal[i].share.estimated_time_s;
        t(*b).total_cmp(&t(*a))
    });
    let need_m = mission.planned_separation_m();
    let max_steps = u32::from(mission.horizon_steps);
    launch_steps(&tracks, &first, need_m, mission.dynamics.dt_s, max_steps).map_err(|c| {
        FleetError::Separation {
            vehicle: nominal[c.vehicle].share.name.clone(),
            other: nominal[c.other].share.name.clone(),
            distance_m: c.distance_m,
            need_m,
            max_steps,
        }
    })
}

/// `work` on every item, each on a thread of its own, all at once; the results in order, or
/// the first error.
fn each<T: Send + Named, R: Send>(
    items: Vec<T>,
    work: impl Fn(T) -> Result<R, FleetError> + Sync,
) -> Result<Vec<R>, FleetError> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .into_iter()
            .map(|item| (item.name(), scope.spawn(|| work(item))))
            .collect();
        handles
            .into_iter()
            .map(|(name, h)| h.join().unwrap_or(Err(FleetError::Panicked(name))))
            .collect()
    })
}

/// What [`each`] names a thread's work by.
trait Named {
    fn name(&self) -> Name;
}

impl Named for Share {
    fn name(&self) -> Name {
        self.name.clone()
    }
}

impl Named for Launch {
    fn name(&self) -> Name {
        self.share.name.clone()
    }
}

/// Shares `mission`'s search out, timed.
fn share_out(mission: &Mission) -> Result<(Split, SplitFigures), FleetError> {
    let started = Instant::now();
    let s = split(mission).map_err(FleetError::Split)?;
    let figures = SplitFigures {
        makespan_estimate_s: s.makespan_s,
        exhaustive: s.exhaustive,
        priced: s.priced,
        wall_s: started.elapsed().as_secs_f64(),
    };
    Ok((s, figures))
}
