//! SCIP as a peer ([`host_sim::scip`]): its solution read back in the order of our
//! variables, against our branch-and-bound on the same small MIQP (the optimum found by
//! both, the solution satisfying the rows). Needs SCIP: `scripts/scip-venv`.

use planner_core::bnb::{BnbSettings, BranchAndBound, Limits, Status, StdClock};
use planner_core::lp::Lp;
use planner_core::miqp::{Miqp, MiqpBuilder, VarSpec};

use host_sim::scip::Scip;

/// Three facilities, four demands: open a facility (binary) to serve from it; quadratic
/// congestion costs. Some variables are left unnamed (`x<j>` in the file).
fn facilities() -> Miqp {
    let mut b = MiqpBuilder::new();
    let open: Vec<_> = (0..3)
        .map(|s| b.add_var(VarSpec::binary().named(format!("open{s}"))))
        .collect();
    for d in 0..4 {
        let flows: Vec<_> = (0..3)
            .map(|_| b.add_var(VarSpec::continuous(0.0, 1.0)))
            .collect();
        let row: Vec<_> = flows.iter().map(|&f| (f, 1.0)).collect();
        b.add_eq(&row, 1.0);
        for (s, &f) in flows.iter().enumerate() {
            b.add_le(&[(f, 1.0), (open[s], -1.0)], 0.0);
            b.add_linear_cost(f, 0.3 * ((d + 2 * s) % 5) as f64);
            b.add_quadratic_cost(f, f, 0.5 + 0.25 * s as f64);
        }
    }
    for (s, &o) in open.iter().enumerate() {
        b.add_linear_cost(o, 1.0 + 0.4 * s as f64);
    }
    b.build().expect("valid")
}

#[test]
fn scip_solves_an_lp_file_and_its_solution_reads_back_in_our_order() {
    let scip = Scip::find().expect("SCIP (run scripts/scip-venv)");
    let miqp = facilities();
    let path = std::env::temp_dir().join(format!("host-sim-scip-{}.lp", std::process::id()));
    std::fs::write(&path, Lp::new(&miqp).to_string()).expect("write the LP file");
    let theirs = scip.solve(&miqp, &path, 60.0).expect("SCIP runs");
    std::fs::remove_file(&path).expect("remove the LP file");
    assert_eq!(theirs.status, "optimal");
    let x = theirs.solution.as_deref().expect("a solution");
    assert_eq!(x.len(), miqp.vars().count());

    let mut bnb = BranchAndBound::new(&miqp, BnbSettings::default()).expect("solver");
    let limits = Limits {
        rel_gap: 1e-9,
        abs_gap: 1e-9,
        ..Limits::default()
    };
    let ours = bnb.solve(None, &StdClock::new(), &limits);
    assert_eq!(ours.status, Status::Optimal);
    let primal = theirs.primal.expect("a primal value");
    assert!((ours.objective - primal).abs() <= 1e-6 * primal.abs().max(1.0));
    // SCIP's values, in our order, give SCIP's objective and meet our rows.
    assert!((miqp.objective(x) - primal).abs() <= 1e-6 * primal.abs().max(1.0));
    let violation = miqp.violation(x);
    assert!(
        violation.rows <= 1e-6 && violation.integrality <= 1e-6,
        "{violation:?}"
    );
}
