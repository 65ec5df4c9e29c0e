//! SCIP as a peer solver of Program P2 (`host-sim plan --reference --solver scip`).
//!
//! SCIP runs in a Python with pyscipopt (SCIP bundled; `scripts/scip-venv` makes one at
//! `.venv/scip`). It reads the LP file of a problem ([`planner_core::lp`]) and returns its
//! status, bounds and the values of the problem's own variables by name, which
//! [`Scip::solve`] puts back in the order of the [`Miqp`]'s variables.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use planner_core::miqp::{Miqp, VarId};

/// Prints `status primal dual seconds nodes`, then `name value` per variable of the best
/// solution (none without one).
const SCRIPT: &str = "import sys, pyscipopt
m = pyscipopt.Model()
m.hideOutput()
m.setParam('limits/time', float(sys.argv[1]))
m.setParam('parallel/maxnthreads', 1)
m.readProblem(sys.argv[2])
m.optimize()
sol = m.getBestSol() if m.getNSols() > 0 else None
primal = m.getSolObjVal(sol) if sol is not None else float('nan')
print(m.getStatus(), repr(primal), repr(m.getDualbound()), repr(m.getSolvingTime()), m.getNNodes())
if sol is not None:
    for v in m.getVars():
        print(v.name, repr(m.getSolVal(sol, v)))
";

/// Why SCIP could not be asked.
#[derive(Debug, thiserror::Error)]
pub enum ScipError {
    /// No python with pyscipopt was found.
    #[error("SCIP not found (SEARCHPLAN_SCIP_PYTHON, .venv/scip, python3's pyscipopt): run scripts/scip-venv")]
    NotFound,
    /// The python process could not be started.
    #[error("starting SCIP ({python})")]
    Start {
        /// The python run.
        python: String,
        /// Why it did not start.
        #[source]
        source: std::io::Error,
    },
    /// SCIP ended with an error.
    #[error("SCIP failed on {lp}: {stderr}")]
    Failed {
        /// The problem's file.
        lp: String,
        /// What it wrote to stderr.
        stderr: String,
    },
    /// Its output was not what the script prints.
    #[error("SCIP's output on {lp} could not be read: {line:?}")]
    Output {
        /// The problem's file.
        lp: String,
        /// The line not understood.
        line: String,
    },
    /// Its solution lacks a variable of the problem.
    #[error("SCIP's solution of {lp} has no value for {var}")]
    MissingVar {
        /// The problem's file.
        lp: String,
        /// The variable's name.
        var: String,
    },
}

/// What SCIP found for one problem.
#[derive(Debug, Clone, PartialEq)]
pub struct ScipOutcome {
    /// SCIP's status word (`optimal`, `infeasible`, `timelimit`, ...).
    pub status: String,
    /// The best solution's objective (of the LP file: without its offset).
    pub primal: Option<f64>,
    /// SCIP's dual bound (of the LP file).
    pub dual_bound: f64,
    /// Its solving time, seconds (without Python's start and the file's reading).
    pub seconds: f64,
    /// Its branch-and-bound nodes.
    pub nodes: u64,
    /// The best solution, in the order of the problem's variables.
    pub solution: Option<Vec<f64>>,
}

impl ScipOutcome {
    /// True when SCIP proved the problem infeasible.
    pub fn is_infeasible(&self) -> bool {
        self.status == "infeasible"
    }
}

/// A python with pyscipopt.
#[derive(Debug, Clone)]
pub struct Scip {
    python: PathBuf,
}

impl Scip {
    /// Looks for one in turn: `SEARCHPLAN_SCIP_PYTHON`, `.venv/scip` of the working
    /// directory and of the repository this binary was built in, python3.
    pub fn find() -> Result<Self, ScipError> {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/scip/bin/python");
        std::env::var_os("SEARCHPLAN_SCIP_PYTHON")
            .map(PathBuf::from)
            .into_iter()
            .chain([
                PathBuf::from(".venv/scip/bin/python"),
                repo,
                "python3".into(),
            ])
            .find(|python| {
                Command::new(python)
                    .args(["-c", "import pyscipopt"])
                    .output()
                    .is_ok_and(|o| o.status.success())
            })
            .map(|python| Self { python })
            .ok_or(ScipError::NotFound)
    }

    /// Solves the LP file `lp`, written from `miqp`, within `time_limit_s` of SCIP's time.
    pub fn solve(
        &self,
        miqp: &Miqp,
        lp: &Path,
        time_limit_s: f64,
    ) -> Result<ScipOutcome, ScipError> {
        let lp_name = lp.display().to_string();
        let output = Command::new(&self.python)
            .args(["-c", SCRIPT, &time_limit_s.to_string()])
            .arg(lp)
            .output()
            .map_err(|source| ScipError::Start {
                python: self.python.display().to_string(),
                source,
            })?;
        if !output.status.success() {
            return Err(ScipError::Failed {
                lp: lp_name,
                stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
            });
        }
        let stdout = String::from_utf8_lossy(&output.stdout);
        let mut lines = stdout.lines();
        let head = lines.next().unwrap_or_default();
        let bad = |line: &str| ScipError::Output {
            lp: lp_name.clone(),
            line: line.to_string(),
        };
        let f: Vec<&str> = head.split_whitespace().collect();
        let [status, primal, dual, seconds, nodes] = f[..] else {
            return Err(bad(head));
        };
        let number = |s: &str| s.parse::<f64>().map_err(|_| bad(head));
        let values: HashMap<&str, f64> = lines
            .map(|l| {
                l.rsplit_once(' ')
                    .and_then(|(n, v)| Some((n, v.parse().ok()?)))
                    .ok_or_else(|| bad(l))
            })
            .collect::<Result<_, _>>()?;
        let solution = if values.is_empty() {
            None
        } else {
            let x = miqp
                .vars()
                .map(|v: VarId| {
                    let name = miqp.name(v).unwrap_or_default();
                    values
                        .get(name)
                        .copied()
                        .ok_or_else(|| ScipError::MissingVar {
                            lp: lp_name.clone(),
                            var: name.to_string(),
                        })
                })
                .collect::<Result<Vec<f64>, _>>()?;
            Some(x)
        };
        let primal = number(primal)?;
        Ok(ScipOutcome {
            status: status.to_string(),
            primal: solution.as_ref().map(|_| primal),
            dual_bound: number(dual)?,
            seconds: number(seconds)?,
            nodes: nodes.parse().map_err(|_| bad(head))?,
            solution,
        })
    }
}
