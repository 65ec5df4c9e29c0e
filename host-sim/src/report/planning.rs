//! The planning figures of `report.json`: per-window solve times and nodes, and the
//! fallbacks taken, whoever planned (the nominal flight's horizon or onboard).

use planner_core::horizon::{PlanSource, StepReport};
use planner_core::progress::Escalation;
use serde::Serialize;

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
    /// The most solids any window held (every one in its reach); for `fly`, over the
    /// periods whose status host-sim received.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub most_solids_in_window: Option<usize>,
    /// Periods whose solve overran the budget by more than one QP solve, as onboard counts
    /// them (`fly` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deadline_misses: Option<u32>,
    /// The half-width of the windows' trust region, metres, when the mission has one
    /// (docs/design.md §15; `plan` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trust_region_m: Option<f64>,
    /// Each level the progress monitor raised, at the first period it was in force (an
    /// abort is the last: the planner held the vehicle from there on).
    pub escalations: Vec<LevelReached>,
}

/// A level of the progress monitor and the first period it was in force.
#[derive(Debug, Clone, Serialize)]
pub struct LevelReached {
    /// [`Escalation::name`].
    pub level: &'static str,
    /// The period, counted from 0.
    pub period: usize,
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
    /// The window was refused before the solve.
    pub window_error: Option<bool>,
    /// Solids in reach left out of the window.
    pub solids_left_out: Option<usize>,
    /// Solids in the window.
    pub solids: Option<usize>,
    /// The progress monitor's level in the period.
    pub escalation: Escalation,
}

impl From<&StepReport> for PeriodFigures {
    fn from(r: &StepReport) -> Self {
        Self {
            source: r.source,
            solve_ms: r.solve_time.as_secs_f64() * 1e3,
            nodes: r.nodes,
            window_error: Some(r.window_error),
            solids_left_out: Some(r.solids_left_out),
            solids: Some(r.solids_in_window),
            escalation: r.escalation,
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
            most_solids_in_window: periods
                .iter()
                .map(|r| r.solids)
                .try_fold(0, |most, n| n.map(|n| most.max(n))),
            deadline_misses,
            trust_region_m: None,
            escalations: periods
                .iter()
                .enumerate()
                .scan(Escalation::None, |level, (period, r)| {
                    let raised = r.escalation != *level && r.escalation != Escalation::None;
                    *level = r.escalation;
                    Some(raised.then_some(LevelReached {
                        level: r.escalation.name(),
                        period,
                    }))
                })
                .flatten()
                .collect(),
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
