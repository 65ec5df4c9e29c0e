//! The fleet's report: each vehicle's verdict, the union of their pictures, the least
//! distance between two of them, the makespan (docs/design.md §16).

use std::path::{Path, PathBuf};

use planner_core::mission::Mission;
use serde::Serialize;

use super::separation::closest;
use super::Flown;
use crate::judge::{judge_coverage, ObjectVerdict};
use crate::report::{unsearchable, unsearchable_summary, UnsearchableFace, WriteError};
use crate::trajectory::{Sample, Trajectory};

/// The closest two vehicles came.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Approach {
    /// Distance between their centres, metres.
    pub distance_m: f64,
    /// When, seconds.
    pub time_s: f64,
    /// The two vehicles.
    pub between: [String; 2],
}

/// What one vehicle was given and did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleEntry {
    /// Its name, also its folder.
    pub name: String,
    /// The faces it searched, as `object.face`.
    pub work: Vec<String>,
    /// The route's estimate of its share, seconds.
    pub estimated_time_s: f64,
    /// The steps it waited at its start after the first launch (docs/design.md §16).
    pub launch_step: u32,
    /// Its own verdict.
    pub passed: bool,
    /// The step from which it held its goal cell, on its own clock (from its launch).
    pub held_from_step: Option<u32>,
    /// The step it first entered its goal cell, on its own clock.
    pub goal_reached_step: Option<u32>,
    /// Its smallest clearance to a solid, metres.
    pub min_clearance_m: Option<f64>,
}

/// How the search was shared out.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SplitFigures {
    /// The longest share's estimate, seconds.
    pub makespan_estimate_s: f64,
    /// Every assignment priced.
    pub exhaustive: bool,
    /// Assignments priced.
    pub priced: u64,
    /// Wall time of the split, seconds.
    pub wall_s: f64,
}

/// The fleet's report (`report.json` of the fleet's folder).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetReport {
    /// The mission's name.
    pub mission: String,
    /// Every vehicle passed, every face is searched on the union of the pictures and no two
    /// vehicles came closer than the separation.
    pub passed: bool,
    /// Every face of every object searched, on the union of all pictures.
    pub all_faces_searched: bool,
    /// The faces a partial search left out, with why: not among `objects`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unsearchable: Vec<UnsearchableFace>,
    /// Per object and face, on the union of all pictures.
    pub objects: Vec<ObjectVerdict>,
    /// The mission's separation, metres.
    pub separation_m: f64,
    /// The closest two vehicles came; `None` for one vehicle.
    pub least_separation: Option<Approach>,
    /// The latest step, on the fleet's clock (from the first launch), from which a vehicle
    /// held its goal; `None` if one never held it.
    pub makespan_step: Option<u32>,
    /// How the search was shared out.
    pub split: SplitFigures,
    /// Every vehicle, in the mission's order.
    pub vehicles: Vec<VehicleEntry>,
}

impl FleetReport {
    /// Judges the flights of a fleet on `mission`.
    pub fn new(mission: &Mission, split: SplitFigures, flown: &[Flown]) -> Self {
        let all: Vec<Sample> = flown
            .iter()
            .flat_map(|f| f.trajectory.samples.iter().cloned())
            .collect();
        let objects = judge_coverage(mission, &all);
        let all_faces_searched = objects.iter().all(|o| o.searched);
        let least_separation = least_separation(flown);
        let makespan_step = flown
            .iter()
            .map(|f| {
                f.report
                    .verdict
                    .goal
                    .held_from_step
                    .map(|s| s + f.launch_step)
            })
            .collect::<Option<Vec<u32>>>()
            .and_then(|steps| steps.into_iter().max());
        let vehicles: Vec<VehicleEntry> = flown
            .iter()
            .map(|f| {
                let v = &f.report.verdict;
                VehicleEntry {
                    name: f.share.name.to_string(),
                    work: f
                        .share
                        .work
                        .iter()
                        .map(|w| format!("{}.{}", mission.objects[w.object].label(), w.face.name()))
                        .collect(),
                    estimated_time_s: f.share.estimated_time_s,
                    launch_step: f.launch_step,
                    passed: v.passed,
                    held_from_step: v.goal.held_from_step,
                    goal_reached_step: v.goal_reached_step,
                    min_clearance_m: v.min_clearance_m,
                }
            })
            .collect();
        let separated = least_separation
            .as_ref()
            .is_none_or(|a| a.distance_m >= mission.separation_m);
        Self {
            mission: mission.name().to_owned(),
            passed: all_faces_searched && separated && vehicles.iter().all(|v| v.passed),
            all_faces_searched,
            unsearchable: unsearchable(mission),
            objects,
            separation_m: mission.separation_m,
            least_separation,
            makespan_step,
            split,
            vehicles,
        }
    }

    /// A few lines for the terminal.
    pub fn summary(&self) -> String {
        let mut text = format!(
            "{}: fleet of {} {}: all faces searched {}, makespan step {}, least separation \
             {} (at least {:.2} m); split in {:.2} s ({} assignments{})\n",
            self.mission,
            self.vehicles.len(),
            if self.passed { "PASSED" } else { "FAILED" },
            self.all_faces_searched,
            self.makespan_step
                .map_or("none".to_owned(), |s| s.to_string()),
            self.least_separation
                .as_ref()
                .map_or("none".to_owned(), |a| format!(
                    "{:.2} m at {:.1} s between {} and {}",
                    a.distance_m, a.time_s, a.between[0], a.between[1]
                )),
            self.separation_m,
            self.split.wall_s,
            self.split.priced,
            if self.split.exhaustive { ", all" } else { "" },
        );
        text += &unsearchable_summary(&self.unsearchable);
        for v in &self.vehicles {
            text += &format!(
                "  {}: {} ({}), estimated {:.1} s, launched at step {}, held the goal from \
                 its step {}, clearance {}\n",
                v.name,
                if v.passed { "PASSED" } else { "FAILED" },
                v.work.join(", "),
                v.estimated_time_s,
                v.launch_step,
                v.held_from_step
                    .map_or("none".to_owned(), |s| s.to_string()),
                v.min_clearance_m
                    .map_or("none".to_owned(), |c| format!("{c:.2} m")),
            );
        }
        text
    }

    /// Writes the fleet's `report.json` and scene plots into `out`, and each vehicle's own
    /// report, trajectory and plots into `out/<name>/`.
    pub fn write(&self, out: &Path, mission: &Mission, flown: &[Flown]) -> Result<(), WriteError> {
        std::fs::create_dir_all(out)?;
        for f in flown {
            let dir: PathBuf = out.join(f.share.name.as_str());
            f.report
                .write(&dir, &f.share.mission, &f.route, &f.trajectory)?;
        }
        std::fs::write(out.join("report.json"), serde_json::to_string_pretty(self)?)?;
        let tracks: Vec<(&str, &Trajectory)> = flown
            .iter()
            .map(|f| (f.share.name.as_str(), &f.trajectory))
            .collect();
        crate::plots::write_fleet_scenes(out, mission, &tracks)?;
        Ok(())
    }
}

/// The closest any two vehicles of `flown` came ([`closest`]).
fn least_separation(flown: &[Flown]) -> Option<Approach> {
    let mut best: Option<Approach> = None;
    for (i, a) in flown.iter().enumerate() {
        for b in &flown[i + 1..] {
            if let Some((distance_m, time_s)) = closest(a.track(), b.track()) {
                if best.as_ref().is_none_or(|x| distance_m < x.distance_m) {
                    best = Some(Approach {
                        distance_m,
                        time_s,
                        between: [a.share.name.to_string(), b.share.name.to_string()],
                    });
                }
            }
        }
    }
    best
}
