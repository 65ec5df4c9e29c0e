//! A flown `fly` and its report: the judge on the samples, the planning figures from
//! onboard's statuses.

use planner_core::horizon::PlanSource;
use planner_core::mission::Mission;
use planner_core::progress::Escalation;
use planner_core::route::Route;
use searchplan_link::contract::{PlanSourceCode, PlannerStatus};

use crate::disturbance::Disturbances;
use crate::report::{LinkFigures, PeriodFigures, Planning, Report};
use crate::trajectory::Trajectory;

/// A flown `fly`: samples, every status and the link's figures.
pub struct FlownFlight {
    /// One sample per FC tick.
    pub trajectory: Trajectory,
    /// Every status received.
    pub statuses: Vec<PlannerStatus>,
    /// The route (the same onboard computes from the mission).
    pub route: Route,
    /// The link.
    pub link: LinkFigures,
    /// What it was flown in.
    pub disturbances: Disturbances,
}

impl FlownFlight {
    /// The report: the judge on the samples, planning figures from onboard's statuses (one
    /// per period: the last status of each period count), the link and the disturbances.
    pub fn report(&self, mission: &Mission) -> Report {
        let mut periods: Vec<PeriodFigures> = Vec::new();
        let mut last_period = 0;
        for s in &self.statuses {
            if s.periods == 0 || s.periods == last_period {
                continue;
            }
            last_period = s.periods;
            let source = match s.plan_source() {
                Ok(PlanSourceCode::Optimal) => PlanSource::Optimal,
                Ok(PlanSourceCode::Incumbent) => PlanSource::Incumbent { gap: s.gap },
                Ok(PlanSourceCode::Shifted) => PlanSource::Shifted,
                Ok(PlanSourceCode::Braking) => PlanSource::Braking,
                _ => continue,
            };
            periods.push(PeriodFigures {
                source,
                solve_ms: s.last_solve_ms,
                nodes: s.nodes,
                window_error: Some(s.window_error == 1),
                solids_left_out: Some(usize::from(s.solids_left_out)),
                solids: Some(usize::from(s.solids_in_window)),
                // An unknown code is counted as the highest level.
                escalation: Escalation::from_code(s.escalation).unwrap_or(Escalation::Aborted),
            });
        }
        let misses = self.statuses.iter().map(|s| s.deadline_misses).max();
        let mut report = Report::new(
            mission,
            &self.route,
            &self.trajectory,
            Planning::of(&periods, Some(misses.unwrap_or(0))),
        );
        report.link = Some(self.link.clone());
        report.disturbances = Some(self.disturbances);
        report
    }
}
