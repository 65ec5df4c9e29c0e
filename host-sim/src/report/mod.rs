//! `report.json`, for `plan` and `fly` alike: the judge's verdict on the flown samples, the
//! zones flown, the planning figures, the rehearsal and (`fly` only) the link and the
//! disturbances flown in; and the few lines printed for a person.
//!
//! - [`planning`]: per-window solve figures and fallbacks ([`Planning`], [`Quantiles`]).
//! - [`rehearsal`]: the candidates rehearsed and the one flown ([`RehearsalFigures`]).
//! - [`link`]: the link between the flight controller and onboard ([`LinkFigures`]).

pub mod link;
pub mod planning;
pub mod rehearsal;

use std::io;
use std::path::Path;

use planner_core::mission::Mission;
use planner_core::route::Route;
use serde::Serialize;

use crate::disturbance::Disturbances;
use crate::judge::{judge, Verdict};
use crate::trajectory::Trajectory;

pub use link::{
    EndReason, FailsafeFigures, LinkFigures, MavlinkFigures, PictureFigures, TrackingFigures,
};
pub use planning::{Fallbacks, PeriodFigures, Planning, Quantiles};
pub use rehearsal::{RehearsalFigures, RehearsedCandidate};

/// The figures of `report.json`, for `plan` and `fly` alike.
#[derive(Debug, Serialize)]
pub struct Report {
    /// The mission's name.
    pub mission: String,
    /// The faces a partial search left out, with why (none unless the mission asks for a
    /// partial search): the verdict judges the other faces only.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unsearchable: Vec<UnsearchableFace>,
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
    pub link: Option<LinkFigures>,
    /// What the flight was flown in (`fly` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disturbances: Option<Disturbances>,
}

/// A face left out of a partial search (docs/design.md §17): it is not searched, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnsearchableFace {
    /// The object of interest.
    pub object: String,
    /// The face.
    pub face: &'static str,
    /// Always false: the face was not searched.
    pub searchable: bool,
    /// Why it cannot be searched: the refusal a full search gets.
    pub reason: String,
}

/// The faces `mission`'s partial search left out.
pub fn unsearchable(mission: &Mission) -> Vec<UnsearchableFace> {
    mission
        .unsearchable
        .iter()
        .map(|u| UnsearchableFace {
            object: u.object.as_str().to_owned(),
            face: u.face.name(),
            searchable: false,
            reason: u.reason.to_string(),
        })
        .collect()
}

/// The line a person reads for `left_out` (none when it is empty).
pub fn unsearchable_summary(left_out: &[UnsearchableFace]) -> String {
    left_out
        .iter()
        .map(|u| {
            format!(
                "  not searched (partial search): {} {} face: {}\n",
                u.object, u.face, u.reason
            )
        })
        .collect()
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

/// Why the outputs of a flight could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// A file or folder could not be written.
    #[error(transparent)]
    Io(#[from] io::Error),
    /// `report.json` could not be serialized.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// `trajectory.csv` could not be written.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// `mission.toml` could not be serialized.
    #[error("mission.toml: {0}")]
    Mission(#[from] toml::ser::Error),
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
                    object: o.label().to_string(),
                    zone: usize::from(z.0) + 1,
                    p_detect: zone.as_ref().map_or(0.0, |z| z.p_guaranteed),
                    cubes: zone.map_or(0, |z| z.cubes.len()),
                }
            })
            .collect();
        Self {
            mission: mission.name().to_owned(),
            unsearchable: unsearchable(mission),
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
            disturbances: None,
            verdict,
        }
    }

    /// Writes `report.json`, `trajectory.csv`, the plots of the flight and `mission.toml`, the
    /// mission flown (for `fly`, with the flight plan its rehearsal chose: `host-sim fly
    /// OUT/mission.toml --no-rehearsal` flies the same plan again), into `out`.
    pub fn write(
        &self,
        out: &Path,
        mission: &Mission,
        route: &Route,
        trajectory: &Trajectory,
    ) -> Result<(), WriteError> {
        std::fs::create_dir_all(out)?;
        std::fs::write(out.join("report.json"), serde_json::to_string_pretty(self)?)?;
        trajectory.write_csv(std::io::BufWriter::new(std::fs::File::create(
            out.join("trajectory.csv"),
        )?))?;
        crate::plots::write_plots(out, mission, &route.zones, trajectory)?;
        std::fs::write(out.join("mission.toml"), mission.to_toml_string()?)?;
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
        let partial = match self.unsearchable.len() {
            0 => String::new(),
            n => format!(" (partial search: {n} face(s) left out)"),
        };
        let mut text = format!(
            "mission {}: {}{partial}\n  zones: {}\n  cubes visited {}/{}, all faces searched: {}, min p_d: {}\n  \
             collisions: {}{}, in the goal from step {} (first entered at {}; window [{}, \
             {}]), mission time {:.0} s, IFP {:.1}\n  \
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
            v.min_clearance_m.map_or(String::new(), |c| format!(
                " (least clearance {c:.2} m against a margin of {:.2} m, {:.1} s inside it)",
                v.safety_margin_m, v.inside_margin_s
            )),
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
        text.push_str(&unsearchable_summary(&self.unsearchable));
        if let Some(most) = self.planning.most_solids_in_window {
            let left_out = self.planning.fallbacks.solids_left_out.unwrap_or(0);
            let trust = self.planning.trust_region_m.map_or(String::new(), |r| {
                format!(" (windows within a trust region of {r:.1} m)")
            });
            text.push_str(&format!(
                "  solids: at most {most} in a window{trust}; {left_out} windows left one in \
                 reach out\n"
            ));
        }
        if !self.planning.escalations.is_empty() {
            let levels: Vec<String> = self
                .planning
                .escalations
                .iter()
                .map(|l| format!("{} at period {}", l.level, l.period))
                .collect();
            text.push_str(&format!(
                "  progress: {}
",
                levels.join(", ")
            ));
        }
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
        if let Some(d) = &self.disturbances {
            text.push_str(&d.summary());
        }
        text
    }
}
