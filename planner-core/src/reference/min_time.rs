//! The yardstick (see the [module docs](super)): the reference mission time, the smallest
//! horizon whose P2 with the goal reached at its end is feasible, and its plan.

use core::time::Duration;

use crate::bnb::{BnbSettings, Limits, Outcome};
use crate::mission::Mission;

use super::{HorizonStatus, P2Config, P2Solution, ReferenceError, P2};

/// One horizon tried by [`min_mission_time`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HorizonAttempt {
    /// `T'`.
    pub steps: usize,
    /// How it ended.
    pub status: HorizonStatus,
    /// Branch-and-bound nodes.
    pub nodes: u64,
    /// Binaries left free by the root presolve.
    pub free_binaries: usize,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// The budgets of [`min_mission_time`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinTimeSettings {
    /// The largest `T'` tried (usually the mission's `T`).
    pub max_steps: usize,
    /// Nodes per horizon to find a plan or prove there is none.
    pub feasibility_nodes: u64,
    /// Nodes to improve the first plan toward the P2 optimum at the minimal horizon (0: keep
    /// the first plan).
    pub optimality_nodes: u64,
    /// The relative gap of that improvement.
    pub rel_gap: f64,
    /// Wall time per horizon (each of the two searches at the minimal one too).
    pub horizon_budget: Duration,
    /// The branch-and-bound settings.
    pub bnb: BnbSettings,
}

impl MinTimeSettings {
    /// Defaults for a mission: `T' <= T`, 20,000 nodes per horizon, 2,000 to improve.
    pub fn for_mission(mission: &Mission) -> Self {
        Self {
            max_steps: usize::from(mission.horizon_steps),
            feasibility_nodes: 20_000,
            optimality_nodes: 2_000,
            rel_gap: 1e-3,
            horizon_budget: Duration::from_secs(60),
            bnb: BnbSettings::default(),
        }
    }
}

/// The yardstick: the reference mission time and its plan.
#[derive(Debug, Clone)]
pub struct MinTime {
    /// Every horizon tried, in order.
    pub attempts: Vec<HorizonAttempt>,
    /// The smallest `T'` found feasible.
    pub steps: Option<usize>,
    /// Whether every smaller horizon was proven infeasible (so `steps` is the minimum).
    pub proven: bool,
    /// The P2 at `steps` (for its LP text and sizes).
    pub problem: Option<P2>,
    /// Its best solution found.
    pub solution: Option<P2Solution>,
    /// The search's outcome when improving that solution.
    pub outcome: Option<Outcome>,
}

/// Finds the reference mission time (see the [module docs](super)): `T' = 1, 2, ..` up to
/// [`MinTimeSettings::max_steps`], each with P2 at [`P2Config::goal_at`], until one is
/// feasible; then improves its plan.
pub fn min_mission_time(
    mission: &Mission,
    settings: &MinTimeSettings,
) -> Result<MinTime, ReferenceError> {
    min_mission_time_with(mission, settings, |_| {})
}

/// [`min_mission_time`], calling `progress` after each horizon tried.
pub fn min_mission_time_with(
    mission: &Mission,
    settings: &MinTimeSettings,
    mut progress: impl FnMut(&HorizonAttempt),
) -> Result<MinTime, ReferenceError> {
    let mut attempts = Vec::new();
    let mut proven = true;
    // Stop at the first incumbent: a relative gap no objective can leave.
    let first_plan = Limits {
        max_nodes: settings.feasibility_nodes,
        deadline: Some(settings.horizon_budget),
        rel_gap: f64::MAX,
        ..Limits::default()
    };
    for steps in 1..=settings.max_steps {
        let mut p2 = P2::new(mission, P2Config::goal_at(steps))?;
        let found = p2.solve(settings.bnb, &first_plan, None)?;
        let status = found.horizon_status();
        attempts.push(HorizonAttempt {
            steps,
            status,
            nodes: found.outcome.as_ref().map_or(0, |o| o.nodes),
            free_binaries: match status {
                HorizonStatus::InfeasibleByPresolve => 0,
                _ => p2.size().free_binaries,
            },
            seconds: found.elapsed.as_secs_f64(),
        });
        progress(&attempts[attempts.len() - 1]);
        match status {
            HorizonStatus::Feasible => {
                let first = found
                    .outcome
                    .as_ref()
                    .and_then(|o| o.solution())
                    .map(<[f64]>::to_vec);
                let mut solution = found.solution;
                let mut outcome = found.outcome;
                if settings.optimality_nodes > 0 {
                    let limits = Limits {
                        max_nodes: settings.optimality_nodes,
                        deadline: Some(settings.horizon_budget),
                        rel_gap: settings.rel_gap,
                        ..Limits::default()
                    };
                    let better = p2.solve(settings.bnb, &limits, first.as_deref())?;
                    if better.solution.is_some() {
                        solution = better.solution;
                        outcome = better.outcome;
                    }
                }
                return Ok(MinTime {
                    attempts,
                    steps: Some(steps),
                    proven,
                    problem: Some(p2),
                    solution,
                    outcome,
                });
            }
            HorizonStatus::Unsettled => proven = false,
            HorizonStatus::Infeasible | HorizonStatus::InfeasibleByPresolve => {}
        }
    }
    Ok(MinTime {
        attempts,
        steps: None,
        proven,
        problem: None,
        solution: None,
        outcome: None,
    })
}
