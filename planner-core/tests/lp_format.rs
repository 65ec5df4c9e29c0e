//! The CPLEX LP text of MIQPs: exact text of small problems and of a small rolling-horizon
//! window (against the golden file `tests/data/window_n2.lp`), and SCIP's optimum of a
//! written file against our branch-and-bound (SCIP required: `scripts/scip-venv`).

use core::fmt::Write as _;
use nalgebra::Vector3;
use planner_core::bnb::{BnbSettings, BranchAndBound, Limits, Status, StdClock};
use planner_core::dynamics::{Dynamics, State};
use planner_core::geometry::{Cuboid, Point};
use planner_core::lp::{Lp, LINE_WIDTH};
use planner_core::miqp::{Miqp, MiqpBuilder, VarId, VarSpec};
use planner_core::window::{Target, TargetMode, Window, WindowConfig, WindowInputs, WindowWeights};
use std::io::Write as _;
use std::path::PathBuf;
use std::process::Command;

/// min x^2 + x y + 2 y^2 - 3 x + 0.5 z
/// s.t. x + y = 2, x - 3 z <= 1, -y + (0.1 + 0.2) z <= 0.1, 0 <= x <= 4, -1 <= y <= 2.5, z binary
fn tiny() -> (Miqp, VarId) {
    let mut b = MiqpBuilder::new();
    let x = b.add_var(VarSpec::continuous(0.0, 4.0).named("x"));
    let y = b.add_var(VarSpec::continuous(-1.0, 2.5));
    let z = b.add_var(VarSpec::binary().named("z"));
    b.add_quadratic_cost(x, x, 1.0);
    b.add_quadratic_cost(x, y, 1.0);
    b.add_quadratic_cost(y, y, 2.0);
    b.add_linear_cost(x, -3.0);
    b.add_linear_cost(z, 0.5);
    b.add_le(&[(x, 1.0), (z, -3.0)], 1.0);
    b.add_eq(&[(x, 1.0), (y, 1.0)], 2.0);
    b.add_le(&[(y, -1.0), (z, 0.1 + 0.2)], 0.1);
    (b.build().expect("valid"), z)
}

const TINY: &str = "\\ written by planner-core
Minimize
 obj: - 3 x + 0.5 z + [ 2 x ^2 + 2 x * x1 + 4 x1 ^2 ] / 2
Subject To
 r0: 1 x + 1 x1 = 2
 r1: 1 x - 3 z <= 1
 r2: - 1 x1 + 0.30000000000000004 z <= 0.1
Bounds
 0 <= x <= 4
 -1 <= x1 <= 2.5
 0 <= z <= 1
Binaries
 z
End
";

#[test]
fn tiny_problem_text() {
    let (miqp, _) = tiny();
    assert_eq!(Lp::new(&miqp).to_string(), TINY);

    // The same text through std::io::Write.
    let mut bytes = Vec::new();
    write!(bytes, "{}", Lp::new(&miqp)).expect("write to a Vec");
    assert_eq!(String::from_utf8(bytes).expect("utf-8"), TINY);
}

#[test]
fn title_and_objective_offset_are_comment_lines() {
    let (miqp, _) = tiny();
    let text = Lp::new(&miqp)
        .titled("P2 of a test\nsecond line")
        .with_objective_offset(-12.5)
        .to_string();
    let header = "\\ written by planner-core\n\\ P2 of a test second line\n\
                  \\ objective offset: -12.5: the problem's objective is obj + this constant\n";
    assert_eq!(
        text,
        TINY.replacen("\\ written by planner-core\n", header, 1)
    );
}

#[test]
fn data_changes_show_in_the_text() {
    let (mut miqp, z) = tiny();
    miqp.fix_binary(z, true).expect("binary");
    let x = miqp.vars().next().expect("x");
    miqp.set_linear_cost(x, 0.0).expect("var");
    miqp.set_bounds(x, -0.0, 1e-7).expect("continuous");
    let text = Lp::new(&miqp).to_string();
    assert!(text.contains("\n obj: 0.5 z + [ 2 x ^2"), "{text}");
    assert!(text.contains("\n z = 1\n"), "{text}");
    assert!(text.contains("\n 0 <= x <= 0.0000001\n"), "{text}");
}

#[test]
fn degenerate_expressions_and_long_rows() {
    let mut b = MiqpBuilder::new();
    let vars: Vec<VarId> = (0..40)
        .map(|i| b.add_var(VarSpec::continuous(-1.0, 1.0).named(format!("speed_{i}"))))
        .collect();
    b.add_le(&[(vars[3], 0.0)], 5.0); // a slot switched off by data: only a structural zero
    b.add_eq(&vars.iter().map(|&v| (v, -1.25)).collect::<Vec<_>>(), -0.0);
    let text = Lp::new(&b.build().expect("valid")).to_string();

    assert!(text.contains("\n obj: 0 speed_0\n"), "{text}");
    assert!(text.contains("\n r1: 0 speed_0 <= 5\n"), "{text}");
    assert!(
        text.contains("\n r0: - 1.25 speed_0 - 1.25 speed_1"),
        "{text}"
    );
    assert!(text.contains("- 1.25 speed_39 = 0\n"), "{text}");
    assert!(!text.contains("Binaries"), "{text}");
    assert!(text.lines().all(|l| l.len() <= LINE_WIDTH), "{text}");
    let r0_lines = text
        .lines()
        .skip_while(|l| !l.starts_with(" r0:"))
        .take_while(|l| !l.starts_with(" r1:"))
        .count();
    assert!(r0_lines > 5, "{r0_lines} lines for 40 terms");
}

/// A window of two steps after its presolve: moving east at 10 m/s toward a box obstacle, one
/// optional target beside it (a required one would confine step 2 to the target and settle
/// every face). Small enough to read, with free face and visit binaries.
fn window_n2() -> Miqp {
    let dynamics = Dynamics::paper_evaluation();
    let envelope = Cuboid::new(
        Point::new(-100.0, -100.0, 0.0),
        Point::new(100.0, 100.0, 50.0),
    )
    .expect("a box");
    let config = WindowConfig {
        steps: 2,
        obstacles: 1,
        targets: 1,
    };
    let weights = WindowWeights {
        path_error: 1.0,
        input_fluctuation: 0.5,
        time_to_go: 0.0,
    };
    let mut window = Window::new(config, &dynamics, &envelope, weights).expect("window");
    let obstacle =
        [Cuboid::new(Point::new(22.0, -4.0, 0.0), Point::new(30.0, 4.0, 20.0)).expect("a box")];
    let target = [Target {
        region: Cuboid::new(Point::new(18.0, 4.0, 8.0), Point::new(24.0, 8.0, 12.0))
            .expect("a box"),
        mode: TargetMode::Optional {
            skip_cost: 150.0,
            step_cost: 0.0,
        },
    }];
    let inputs = WindowInputs {
        state: State {
            position_m: Point::new(0.0, 0.0, 10.0),
            velocity_mps: Vector3::new(10.0, 0.0, 0.0),
        },
        last_input_n: dynamics.hover_input_n(),
        targets: &target,
        obstacles: &obstacle,
        aims: &[Point::new(21.0, 6.0, 10.0)],
        to_go: Cuboid::new(Point::new(20.0, 5.0, 9.0), Point::new(22.0, 7.0, 11.0)).unwrap(),
    };
    let stats = window.update(&inputs).expect("feasible");
    assert!(stats.free_binaries > 0, "{stats:?}");
    window.miqp().clone()
}

fn golden(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn window_text_matches_the_golden_file() {
    // Regenerate after an intended change of the window's rows or the LP writer with
    // `UPDATE_GOLDEN=1 cargo test -p planner-core --features solver --test lp_format`, and
    // read the diff.
    let text = Lp::new(&window_n2()).to_string();
    let path = golden("window_n2.lp");
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, &text).expect("write the golden file");
    }
    let expected = std::fs::read_to_string(&path).expect("the golden file");
    if text != expected {
        let first = text
            .lines()
            .zip(expected.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(text.lines().count().min(expected.lines().count()));
        panic!(
            "the LP text differs from {} from line {}:\n  got      {:?}\n  expected {:?}",
            path.display(),
            first + 1,
            text.lines().nth(first),
            expected.lines().nth(first)
        );
    }
    assert!(text.lines().all(|l| l.len() <= LINE_WIDTH));
}

/// A small facility-location MIQP: open binary sites, serve demands from open sites only,
/// quadratic congestion cost per site.
fn facilities() -> Miqp {
    let mut b = MiqpBuilder::new();
    let sites = 4;
    let demand = [1.0, 2.0, 1.5];
    let open: Vec<VarId> = (0..sites)
        .map(|s| b.add_var(VarSpec::binary().named(format!("open_{s}"))))
        .collect();
    let mut load = vec![Vec::new(); sites];
    for (d, &amount) in demand.iter().enumerate() {
        let flows: Vec<VarId> = (0..sites)
            .map(|s| b.add_var(VarSpec::continuous(0.0, amount).named(format!("flow_{d}_{s}"))))
            .collect();
        b.add_eq(&flows.iter().map(|&f| (f, 1.0)).collect::<Vec<_>>(), amount);
        for (s, &f) in flows.iter().enumerate() {
            b.add_le(&[(f, 1.0), (open[s], -amount)], 0.0);
            b.add_linear_cost(f, 0.3 * ((d + 2 * s) % 5) as f64);
            load[s].push(f);
        }
    }
    for (s, flows) in load.iter().enumerate() {
        b.add_linear_cost(open[s], 1.0 + 0.4 * s as f64);
        for (i, &fi) in flows.iter().enumerate() {
            for &fj in &flows[i..] {
                b.add_quadratic_cost(fi, fj, if fi == fj { 0.5 } else { 1.0 });
            }
        }
    }
    b.build().expect("valid")
}

/// How SCIP is run here.
enum Scip {
    /// The `scip` binary on PATH.
    Binary,
    /// A python with pyscipopt (SCIP bundled).
    Python(std::path::PathBuf),
}

/// SCIP, looked for in turn: a python named by `SEARCHPLAN_SCIP_PYTHON`, the venv that
/// `scripts/scip-venv` makes (`.venv/scip`), `scip` on PATH, python3 with pyscipopt. The
/// cross-check is one of the suite's independent facts, so a machine without SCIP fails it
/// (with the command that installs it) rather than passing it unchecked.
fn find_scip() -> Scip {
    let works = |cmd: &mut Command| cmd.output().is_ok_and(|o| o.status.success());
    let venv = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/scip/bin/python");
    let pythons = std::env::var_os("SEARCHPLAN_SCIP_PYTHON")
        .map(std::path::PathBuf::from)
        .into_iter()
        .chain([venv]);
    for python in pythons {
        if works(Command::new(&python).args(["-c", "import pyscipopt"])) {
            return Scip::Python(python);
        }
    }
    if works(Command::new("scip").arg("--version")) {
        return Scip::Binary;
    }
    if works(Command::new("python3").args(["-c", "import pyscipopt"])) {
        return Scip::Python("python3".into());
    }
    panic!(
        "SCIP not found (SEARCHPLAN_SCIP_PYTHON, .venv/scip, `scip` on PATH, python3's \
         pyscipopt): run scripts/scip-venv"
    );
}

/// SCIP's optimum of an LP file.
fn scip_optimum(scip: &Scip, path: &std::path::Path) -> f64 {
    let path = path.to_str().expect("utf-8 path");
    let output = match scip {
        Scip::Binary => {
            let script = format!("read {path} optimize display solution quit");
            Command::new("scip").args(["-c", &script]).output()
        }
        Scip::Python(python) => Command::new(python)
            .args([
                "-c",
                "import sys, pyscipopt\nm = pyscipopt.Model()\nm.hideOutput()\nm.readProblem(sys.argv[1])\n\
                 m.optimize()\nassert m.getStatus() == 'optimal', m.getStatus()\n\
                 print('objective value:', repr(m.getObjVal()))",
                path,
            ])
            .output(),
    }
    .expect("SCIP runs");
    assert!(
        output.status.success(),
        "SCIP failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("objective value:"))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no objective in SCIP's output:\n{stdout}"))
}

#[test]
fn scip_agrees_with_branch_and_bound() {
    let scip = find_scip();
    let problems = [
        ("tiny", tiny().0),
        ("facilities", facilities()),
        ("window_n2", window_n2()),
    ];
    for (name, miqp) in problems {
        let path =
            std::env::temp_dir().join(format!("planner-core-{name}-{}.lp", std::process::id()));
        // With the header's comment lines, which SCIP must read past.
        let mut text = String::new();
        let lp = Lp::new(&miqp).titled(name).with_objective_offset(1.5);
        write!(text, "{lp}").expect("format");
        std::fs::write(&path, text).expect("write the LP file");
        let theirs = scip_optimum(&scip, &path);
        std::fs::remove_file(&path).expect("remove the LP file");

        let mut bnb = BranchAndBound::new(&miqp, BnbSettings::default()).expect("solver");
        let limits = Limits {
            rel_gap: 1e-9,
            abs_gap: 1e-9,
            objective_offset: 0.0,
            ..Limits::default()
        };
        let ours = bnb.solve(None, &StdClock::new(), &limits);
        assert_eq!(ours.status, Status::Optimal, "{name}");
        assert!(
            (ours.objective - theirs).abs() <= 1e-6 * theirs.abs().max(1.0),
            "{name}: ours {} vs SCIP {theirs}",
            ours.objective
        );
    }
}
