//! `host-sim plan --reference`: the flight of a solution of the paper's Program P2 (the
//! reference planner, [`planner_core::reference`]).
//!
//! The plan is the yardstick's: P2 at the smallest horizon `T'` at which the goal can be
//! reached at step `T'` ([`min_mission_time`]). Its states at the step instants are the
//! samples (the plan obeys eq `agent_dynamics` exactly, so flying its inputs on the nominal
//! model gives the same states); the camera fires at the steps where the plan visits a cube
//! (`ztilde = 1`), looking at the cube's face. The flight ends at `T'`, in the goal; P2 does
//! not ask the vehicle to be at rest there. The samples are judged like any flight.

use std::path::Path;
use std::time::Instant;

use planner_core::bnb::{BranchAndBound, Limits, StdClock};
use planner_core::lp::Lp;
use planner_core::miqp::{VarId, VarKind};
use planner_core::mission::Mission;
use planner_core::reference::{
    min_mission_time_with, HorizonAttempt, HorizonStatus, MinTime, MinTimeSettings, P2Config,
    P2Size, P2Solution, ReferenceError, P2,
};
use planner_core::zones::ZoneIndex;
use serde::Serialize;

use crate::judge::{judge, Verdict};
use crate::scip::{Scip, ScipError, ScipOutcome};
use crate::trajectory::{CameraShot, Sample, Trajectory};

/// The samples of a P2 solution: one per step `t = 0..=T`, with the input `u_t` held from it
/// (hover at `T`) and a camera shot at every step that visits a cube.
pub fn trajectory_of(mission: &Mission, solution: &P2Solution) -> Trajectory {
    let d = mission.dynamics;
    let mut heading = 0.0;
    let samples = solution
        .states
        .iter()
        .enumerate()
        .map(|(t, x)| {
            let visit = solution.visits.iter().find(|v| v.step == t);
            let shot = visit.map(|v| CameraShot::facing(v.face));
            // The camera turns toward the face of the next visit (and is at it on a shot).
            let next = solution.visits.iter().find(|v| v.step >= t).map(|v| v.face);
            if let Some(yaw) = next.and_then(|f| CameraShot::facing(f).yaw_rad()) {
                heading = yaw;
            }
            let u = solution
                .inputs_n
                .get(t)
                .copied()
                .unwrap_or_else(|| d.hover_input_n());
            Sample {
                time_s: t as f64 * d.dt_s,
                position_m: x.position_m.into(),
                velocity_mps: x.velocity_mps.into(),
                input_n: u.into(),
                heading_rad: heading,
                camera: shot,
            }
        })
        .collect();
    Trajectory::new(samples)
}

/// Which solver searches the reference mission time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceSolver {
    /// Our branch-and-bound over clarabel ([`min_mission_time_with`]).
    #[default]
    BranchAndBound,
    /// SCIP, handed each horizon's P2 as an LP file ([`crate::scip`]).
    Scip,
}

/// Why the reference could not be searched.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceRunError {
    /// P2 could not be built or searched.
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    /// SCIP could not be asked.
    #[error(transparent)]
    Scip(#[from] ScipError),
    /// A file could not be written.
    #[error("writing {path}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// The sizes and search figures of the reference in `report.json`.
#[derive(Debug, Serialize)]
pub struct ReferenceSummary {
    /// The solver that searched.
    pub solver: ReferenceSolver,
    /// The reference mission time `T'`, steps (`None` if no horizon up to `T` was found
    /// feasible).
    pub mission_steps: Option<usize>,
    /// Whether every shorter horizon was proven infeasible.
    pub proven_minimal: bool,
    /// The mission's horizon `T`, steps.
    pub horizon_steps: usize,
    /// Every horizon tried.
    pub attempts: Vec<HorizonAttempt>,
    /// P2's objective `w1 PEP + w2 IFP` of the plan flown.
    pub objective: Option<f64>,
    /// Its PEP and IFP.
    pub path_error: Option<f64>,
    /// See `path_error`.
    pub input_fluctuation: Option<f64>,
    /// The lowest bound the last search proved on the optimum at `T'`, and its nodes.
    pub best_bound: Option<f64>,
    /// See `best_bound`.
    pub nodes: Option<u64>,
    /// Sizes of the mission's own P2 (every zone, horizon `T`, goal window `[tau, T]`), as
    /// written to `p2-mission.lp`.
    pub p2_size: SizeJson,
    /// The constant P2's objective adds to `p2-mission.lp`'s (also in the file's header).
    pub p2_objective_offset: f64,
    /// Sizes of the P2 solved at `T'` (goal at `T'`, eligible zones), as written to `p2.lp`.
    pub solved_size: Option<SizeJson>,
    /// The constant its objective adds to `p2.lp`'s: `objective` is the LP's optimum plus
    /// this.
    pub solved_objective_offset: Option<f64>,
}

/// [`P2Size`] for JSON.
#[derive(Debug, Serialize)]
pub struct SizeJson {
    /// Variables.
    pub vars: usize,
    /// Binaries.
    pub binaries: usize,
    /// Equality rows.
    pub eq_rows: usize,
    /// Inequality rows.
    pub le_rows: usize,
    /// Binaries left free by the presolve.
    pub free_binaries: usize,
}

impl From<P2Size> for SizeJson {
    fn from(s: P2Size) -> Self {
        Self {
            vars: s.vars,
            binaries: s.binaries,
            eq_rows: s.eq_rows,
            le_rows: s.le_rows,
            free_binaries: s.free_binaries,
        }
    }
}

/// `report.json` of `host-sim plan --reference`.
#[derive(Debug, Serialize)]
pub struct ReferenceReport {
    /// The mission's name.
    pub mission: String,
    /// The judge's verdict on the reference flight (absent if no plan was found).
    pub verdict: Option<Verdict>,
    /// The reference planner's figures.
    pub reference: ReferenceSummary,
}

impl ReferenceReport {
    /// A few lines for the terminal.
    pub fn summary(&self) -> String {
        let r = &self.reference;
        let mut s = format!(
            "{}: reference P2 (T = {} with every zone: {} variables, {} binaries, {} rows)\n",
            self.mission,
            r.horizon_steps,
            r.p2_size.vars,
            r.p2_size.binaries,
            r.p2_size.eq_rows + r.p2_size.le_rows
        );
        match r.mission_steps {
            Some(t) => {
                s += &format!(
                    "  reference mission time {t} steps ({}), objective {:.3}\n",
                    if r.proven_minimal {
                        "minimal: every shorter horizon infeasible"
                    } else {
                        "not proven minimal"
                    },
                    r.objective.unwrap_or(f64::NAN)
                )
            }
            None => s += "  no feasible horizon found\n",
        }
        if let Some(v) = &self.verdict {
            s += &format!(
                "  judge: passed {}, faces searched {}, collisions {}, goal held from step {:?}\n",
                v.passed, v.all_faces_searched, v.collisions, v.goal.held_from_step
            );
        }
        s
    }
}

/// The reference planner's result for `mission`: the search, the flight and its verdict.
pub struct ReferenceFlight {
    /// The yardstick's search.
    pub min_time: MinTime,
    /// The lowest bound the last search proved on the optimum at `T'` (P2's objective).
    pub best_bound: Option<f64>,
    /// The flight of its plan.
    pub trajectory: Option<Trajectory>,
    /// The mission's own P2 (for `p2-mission.lp`).
    pub p2: P2,
}

/// Builds the mission's P2, searches the reference mission time with `solver` and flies its
/// plan. SCIP's LP files go to `out`.
pub fn fly_reference(
    mission: &Mission,
    settings: &MinTimeSettings,
    solver: ReferenceSolver,
    out: &Path,
) -> Result<ReferenceFlight, ReferenceRunError> {
    let p2 = P2::new(mission, P2Config::of_mission(mission))?;
    let progress = |a: &HorizonAttempt| {
        eprintln!(
            "  reference: T' = {:>3}: {:?} ({} nodes, {} free binaries, {:.1} s)",
            a.steps, a.status, a.nodes, a.free_binaries, a.seconds
        );
    };
    let (min_time, best_bound) = match solver {
        ReferenceSolver::BranchAndBound => {
            let mt = min_mission_time_with(mission, settings, progress)?;
            let bound = mt
                .outcome
                .as_ref()
                .zip(mt.problem.as_ref())
                .map(|(o, p)| o.best_bound + p.objective_offset());
            (mt, bound)
        }
        ReferenceSolver::Scip => min_mission_time_scip(mission, settings, out, progress)?,
    };
    let trajectory = min_time
        .solution
        .as_ref()
        .map(|s| trajectory_of(mission, s));
    Ok(ReferenceFlight {
        min_time,
        best_bound,
        trajectory,
        p2,
    })
}

/// The reference mission time searched by SCIP: `T' = 1, 2, ..` as
/// [`min_mission_time_with`] does, each P2 at [`P2Config::goal_at`] after our root presolve,
/// handed to SCIP with [`MinTimeSettings::horizon_budget`] of its time; the first horizon
/// with a solution is kept, with SCIP's best solution and dual bound there.
fn min_mission_time_scip(
    mission: &Mission,
    settings: &MinTimeSettings,
    out: &Path,
    mut progress: impl FnMut(&HorizonAttempt),
) -> Result<(MinTime, Option<f64>), ReferenceRunError> {
    let scip = Scip::find()?;
    let lp_path = out.join("p2-scip.lp");
    let mut mt = MinTime {
        attempts: Vec::new(),
        steps: None,
        proven: true,
        problem: None,
        solution: None,
        outcome: None,
    };
    for steps in 1..=settings.max_steps {
        let started = Instant::now();
        let mut p2 = P2::new(mission, P2Config::goal_at(steps))?;
        let (status, nodes, found) = if p2.presolve() {
            write_lp(&lp_path, &p2, &format!("P2 at T' = {steps} for SCIP"))?;
            let budget = settings.horizon_budget.as_secs_f64();
            let r = scip.solve(p2.miqp(), &lp_path, budget)?;
            let status = match (&r.solution, r.is_infeasible()) {
                (Some(_), _) => HorizonStatus::Feasible,
                (None, true) => HorizonStatus::Infeasible,
                (None, false) => HorizonStatus::Unsettled,
            };
            (status, r.nodes, Some(r))
        } else {
            (HorizonStatus::InfeasibleByPresolve, 0, None)
        };
        mt.attempts.push(HorizonAttempt {
            steps,
            status,
            nodes,
            free_binaries: match status {
                HorizonStatus::InfeasibleByPresolve => 0,
                _ => p2.size().free_binaries,
            },
            seconds: started.elapsed().as_secs_f64(),
        });
        progress(&mt.attempts[mt.attempts.len() - 1]);
        match (status, found) {
            // Feasible means SCIP returned a solution.
            (
                HorizonStatus::Feasible,
                Some(ScipOutcome {
                    solution: Some(x),
                    dual_bound,
                    ..
                }),
            ) => {
                mt.steps = Some(steps);
                mt.solution = polish(&p2, &x, settings)?.map(|x| p2.read_solution(&x));
                let best_bound = dual_bound + p2.objective_offset();
                mt.problem = Some(p2);
                return Ok((mt, Some(best_bound)));
            }
            (HorizonStatus::Unsettled, _) => mt.proven = false,
            _ => {}
        }
    }
    Ok((mt, None))
}

/// SCIP's solution `x` of `p2` with its binaries fixed and the continuous part solved again
/// by our QP solver, so the plan meets our tolerances: SCIP's are 1e-6, and a position that
/// close outside a region's side counts for nothing to the judge. `None` when that QP has
/// no solution.
fn polish(
    p2: &P2,
    x: &[f64],
    settings: &MinTimeSettings,
) -> Result<Option<Vec<f64>>, ReferenceError> {
    let mut miqp = p2.miqp().clone();
    let binaries: Vec<VarId> = miqp
        .vars()
        .filter(|&v| miqp.kind(v) == Ok(VarKind::Binary))
        .collect();
    for v in binaries {
        miqp.fix_binary(v, x[v.index()] > 0.5)?;
    }
    let mut bnb = BranchAndBound::new(&miqp, settings.bnb)?;
    let out = bnb.solve(None, &StdClock::new(), &Limits::default());
    Ok(out.solution().map(<[f64]>::to_vec))
}

/// `p2` in LP format at `path`, with `title` and its objective offset in the header.
fn write_lp(path: &Path, p2: &P2, title: &str) -> Result<(), ReferenceRunError> {
    let lp = Lp::new(p2.miqp())
        .titled(title)
        .with_objective_offset(p2.objective_offset());
    std::fs::write(path, lp.to_string()).map_err(|source| ReferenceRunError::Write {
        path: path.display().to_string(),
        source,
    })
}

/// `host-sim plan --reference`: writes into `out` `p2.lp` (the P2 solved, at `T'`),
/// `p2-mission.lp` (the mission's P2 at `T`), `report.json`, `trajectory.csv` and the plots.
pub fn run(
    mission: &Mission,
    settings: &MinTimeSettings,
    solver: ReferenceSolver,
    out: &Path,
) -> Result<ReferenceReport, Box<dyn std::error::Error>> {
    std::fs::create_dir_all(out)?;
    let flight = fly_reference(mission, settings, solver, out)?;
    let mt = &flight.min_time;
    // The mission's P2 as specified, and the one solved (absent when no horizon was).
    let name = mission.name();
    let title = format!(
        "Program P2 of {name} as specified: T = {}, goal window [tau, T], every zone",
        mission.horizon_steps
    );
    write_lp(&out.join("p2-mission.lp"), &flight.p2, &title)?;
    let solved_lp = out.join("p2.lp");
    match (&mt.problem, mt.steps) {
        (Some(p2), Some(t)) => {
            let title = format!(
                "Program P2 of {name} as solved by host-sim plan --reference: T' = {t}, \
                 goal at step T', eligible zones"
            );
            write_lp(&solved_lp, p2, &title)?;
        }
        // A stale file from an earlier run must not pass for this one's.
        _ => match std::fs::remove_file(&solved_lp) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e.into()),
            _ => {}
        },
    }
    let verdict = flight.trajectory.as_ref().map(|t| judge(mission, t));
    let solution = mt.solution.as_ref();
    let report = ReferenceReport {
        mission: mission.name().to_string(),
        verdict,
        reference: ReferenceSummary {
            solver,
            mission_steps: mt.steps,
            proven_minimal: mt.proven,
            horizon_steps: usize::from(mission.horizon_steps),
            attempts: mt.attempts.clone(),
            objective: solution.map(|s| s.objective),
            path_error: solution.map(|s| s.path_error),
            input_fluctuation: solution.map(|s| s.input_fluctuation),
            best_bound: flight.best_bound,
            nodes: mt.outcome.as_ref().map(|o| o.nodes),
            p2_size: flight.p2.size().into(),
            p2_objective_offset: flight.p2.objective_offset(),
            solved_size: mt.problem.as_ref().map(|p| p.size().into()),
            solved_objective_offset: mt.problem.as_ref().map(P2::objective_offset),
        },
    };
    std::fs::write(
        out.join("report.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    if let Some(trajectory) = &flight.trajectory {
        trajectory.write_csv(std::io::BufWriter::new(std::fs::File::create(
            out.join("trajectory.csv"),
        )?))?;
        let zones: Vec<ZoneIndex> = mission
            .objects
            .iter()
            .enumerate()
            .map(|(o, _)| {
                solution
                    .and_then(|s| s.zones.iter().find(|(obj, _)| *obj == o))
                    .map_or(ZoneIndex(0), |(_, z)| *z)
            })
            .collect();
        crate::plots::write_plots(out, mission, &zones, trajectory)?;
    }
    Ok(report)
}
