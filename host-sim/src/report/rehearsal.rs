//! The rehearsal's figures of `report.json`: every candidate rehearsed on the nominal model
//! ([`planner_core::rehearsal`]) and the one flown.

use planner_core::rehearsal::Choice;
use serde::Serialize;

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
