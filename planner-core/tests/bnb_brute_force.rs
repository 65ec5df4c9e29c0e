//! Branch-and-bound against exhaustive enumeration on random small MIQPs.
//!
//! Each instance is kept as dense data owned by this test. The enumeration substitutes every
//! binary assignment into that data and solves the remaining QP in the continuous variables
//! with clarabel directly, so it shares neither the `Miqp` layout nor the search with the code
//! under test.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use core::cell::Cell;
use core::time::Duration;
use planner_core::bnb::{
    BnbError, BnbSettings, BranchAndBound, Clock, Limits, NoStructure, NodePool, Outcome, Status,
    StopReason,
};
use planner_core::miqp::{Miqp, MiqpBuilder, RowId, VarId, VarSpec};

/// Seeds of the main comparison (fewer in debug builds, to stay within a minute on 2 cores).
const SEEDS: u64 = if cfg!(debug_assertions) { 200 } else { 1000 };

/// The gap asked of the search; far below the 1e-6 the comparison allows.
const LIMITS: Limits = Limits {
    deadline: None,
    max_nodes: u64::MAX,
    rel_gap: 1e-9,
    abs_gap: 1e-9,
    objective_offset: 0.0,
};

/// splitmix64: a small seeded generator, so instances are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }
}

/// A dense row `a'x (= or <=) rhs`.
#[derive(Clone, Debug)]
struct Row {
    /// `(column, coefficient)`, coefficients possibly exactly zero.
    terms: Vec<(usize, f64)>,
    rhs: f64,
}

/// minimise 1/2 x'Px + q'x over the rows and bounds, `binary[j]` marking x_j in {0, 1}.
#[derive(Clone, Debug)]
struct Instance {
    binary: Vec<bool>,
    lb: Vec<f64>,
    ub: Vec<f64>,
    /// Full symmetric `P`.
    p: Vec<Vec<f64>>,
    q: Vec<f64>,
    eq: Vec<Row>,
    le: Vec<Row>,
}

impl Instance {
    /// 2..=12 binaries and 1..=3 continuous variables in random columns; `P = G'G + 0.1 I`;
    /// inequality rows coupling everything, a cardinality row on the binaries, and sometimes
    /// an equality tying a continuous variable to binaries, so that some instances are
    /// infeasible.
    fn random(rng: &mut Rng) -> Self {
        let nb = 2 + rng.below(11);
        let nc = 1 + rng.below(3);
        let n = nb + nc;
        let mut binary: Vec<bool> = (0..n).map(|j| j < nb).collect();
        for j in (1..n).rev() {
            binary.swap(j, rng.below(j + 1));
        }
        let (mut lb, mut ub) = (vec![0.0; n], vec![1.0; n]);
        for j in (0..n).filter(|&j| !binary[j]) {
            lb[j] = rng.uniform(-3.0, 0.0);
            ub[j] = lb[j] + rng.uniform(0.5, 4.0);
        }
        let g: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect())
            .collect();
        let p = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        (0..n).map(|k| g[k][i] * g[k][j]).sum::<f64>()
                            + if i == j { 0.1 } else { 0.0 }
                    })
                    .collect()
            })
            .collect();
        let q = (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect();

        let mut le = Vec::new();
        for _ in 0..1 + rng.below(4) {
            let terms = (0..n)
                .filter_map(|j| {
                    let a = if rng.chance(0.1) {
                        0.0
                    } else {
                        rng.uniform(-2.0, 2.0)
                    };
                    rng.chance(0.6).then_some((j, a))
                })
                .collect();
            le.push(Row {
                terms,
                rhs: rng.uniform(-2.0, 2.0),
            });
        }
        let at_least = rng.below(nb / 2 + 2) as f64;
        le.push(Row {
            terms: (0..n).filter(|&j| binary[j]).map(|j| (j, -1.0)).collect(),
            rhs: -at_least,
        });
        let mut eq = Vec::new();
        if rng.chance(0.3) {
            let c = (0..n).find(|&j| !binary[j]).unwrap_or(0);
            let mut terms = vec![(c, 1.0)];
            for j in (0..n).filter(|&j| binary[j]) {
                let a = rng.uniform(-1.0, 1.0);
                if rng.chance(0.5) {
                    terms.push((j, a));
                }
            }
            eq.push(Row {
                terms,
                rhs: rng.uniform(-1.0, 1.0),
            });
        }
        Self {
            binary,
            lb,
            ub,
            p,
            q,
            eq,
            le,
        }
    }

    fn n(&self) -> usize {
        self.q.len()
    }

    fn objective(&self, x: &[f64]) -> f64 {
        let n = self.n();
        let quad: f64 = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| self.p[i][j] * x[i] * x[j])
            .sum();
        0.5 * quad + self.q.iter().zip(x).map(|(q, x)| q * x).sum::<f64>()
    }

    fn max_violation(&self, x: &[f64]) -> f64 {
        let activity = |r: &Row| r.terms.iter().map(|&(j, a)| a * x[j]).sum::<f64>() - r.rhs;
        let rows = self
            .eq
            .iter()
            .map(|r| activity(r).abs())
            .chain(self.le.iter().map(activity));
        let bounds = (0..self.n()).map(|j| (self.lb[j] - x[j]).max(x[j] - self.ub[j]));
        let integrality = (0..self.n())
            .filter(|&j| self.binary[j])
            .map(|j| (x[j] - x[j].round()).abs());
        rows.chain(bounds).chain(integrality).fold(0.0, f64::max)
    }

    /// The same problem through the builder, in the same columns.
    fn to_miqp(&self) -> (Miqp, Vec<VarId>, Vec<RowId>) {
        let mut b = MiqpBuilder::new();
        let vars: Vec<VarId> = (0..self.n())
            .map(|j| {
                let spec = if self.binary[j] {
                    VarSpec::binary()
                } else {
                    VarSpec::continuous(self.lb[j], self.ub[j])
                };
                b.add_var(spec)
            })
            .collect();
        for (j, &v) in vars.iter().enumerate() {
            b.add_linear_cost(v, self.q[j]);
            b.add_quadratic_cost(v, v, 0.5 * self.p[j][j]);
            for (i, &u) in vars.iter().enumerate().take(j) {
                b.add_quadratic_cost(u, v, self.p[i][j]);
            }
        }
        let terms = |r: &Row| {
            r.terms
                .iter()
                .map(|&(j, a)| (vars[j], a))
                .collect::<Vec<_>>()
        };
        let mut rows: Vec<RowId> = self.eq.iter().map(|r| b.add_eq(&terms(r), r.rhs)).collect();
        rows.extend(self.le.iter().map(|r| b.add_le(&terms(r), r.rhs)));
        let mut miqp = b.build().expect("valid instance");
        for (j, &v) in vars.iter().enumerate() {
            if self.binary[j] && self.lb[j] == self.ub[j] {
                miqp.fix_binary(v, self.ub[j] == 1.0).expect("binary");
            }
        }
        (miqp, vars, rows)
    }
}

/// Every feasible binary assignment's optimum, as `(objective, x)`.
fn enumerate(inst: &Instance) -> Vec<(f64, Vec<f64>)> {
    let n = inst.n();
    let bins: Vec<usize> = (0..n).filter(|&j| inst.binary[j]).collect();
    let cont: Vec<usize> = (0..n).filter(|&j| !inst.binary[j]).collect();
    let mut found = Vec::new();
    'assignments: for mask in 0u32..1 << bins.len() {
        let mut x = vec![0.0; n];
        for (k, &j) in bins.iter().enumerate() {
            x[j] = f64::from((mask >> k) & 1);
            if x[j] < inst.lb[j] || x[j] > inst.ub[j] {
                continue 'assignments;
            }
        }
        // Rows of the QP in the continuous variables y = x[cont]: a_y y (= or <=) rhs - a_z z.
        let mut rows = Vec::new();
        for (rows_of_sense, is_eq) in [(&inst.eq, true), (&inst.le, false)] {
            for r in rows_of_sense {
                let rest = r.rhs
                    - r.terms
                        .iter()
                        .filter(|t| inst.binary[t.0])
                        .map(|&(j, a)| a * x[j])
                        .sum::<f64>();
                let ay: Vec<(usize, f64)> = cont
                    .iter()
                    .enumerate()
                    .map(|(c, &j)| {
                        (
                            c,
                            r.terms
                                .iter()
                                .filter(|t| t.0 == j)
                                .map(|t| t.1)
                                .sum::<f64>(),
                        )
                    })
                    .filter(|&(_, a)| a != 0.0)
                    .collect();
                if ay.is_empty() {
                    // A row on binaries only is checked here, not handed to clarabel.
                    let holds = if is_eq {
                        rest.abs() <= 1e-12
                    } else {
                        rest >= 0.0
                    };
                    if !holds {
                        continue 'assignments;
                    }
                } else {
                    rows.push((ay, rest, is_eq));
                }
            }
        }
        rows.sort_by_key(|r| !r.2); // equalities first
        let n_eq = rows.iter().filter(|r| r.2).count();
        let nc = cont.len();
        for (c, &j) in cont.iter().enumerate() {
            rows.push((vec![(c, 1.0)], inst.ub[j], false));
            rows.push((vec![(c, -1.0)], -inst.lb[j], false));
        }
        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        for (i, (terms, _, _)) in rows.iter().enumerate() {
            for &(c, a) in terms {
                ai.push(i);
                aj.push(c);
                av.push(a);
            }
        }
        let a = CscMatrix::new_from_triplets(rows.len(), nc, ai, aj, av);
        let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        for (ci, &i) in cont.iter().enumerate() {
            for (cj, &j) in cont.iter().enumerate().skip(ci) {
                pi.push(ci);
                pj.push(cj);
                pv.push(inst.p[i][j]);
            }
        }
        let p = CscMatrix::new_from_triplets(nc, nc, pi, pj, pv);
        let q: Vec<f64> = cont
            .iter()
            .map(|&i| inst.q[i] + bins.iter().map(|&j| inst.p[i][j] * x[j]).sum::<f64>())
            .collect();
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if n_eq > 0 {
            cones.push(ZeroConeT(n_eq));
        }
        cones.push(NonnegativeConeT(rows.len() - n_eq));
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).expect("valid QP");
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved => {
                for (c, &j) in cont.iter().enumerate() {
                    x[j] = solver.solution.x[c];
                }
                found.push((inst.objective(&x), x));
            }
            SolverStatus::PrimalInfeasible => {}
            other => panic!("enumeration QP ended {other:?}"),
        }
    }
    found
}

fn best(found: &[(f64, Vec<f64>)]) -> Option<&(f64, Vec<f64>)> {
    found.iter().min_by(|a, b| a.0.total_cmp(&b.0))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * b.abs().max(1.0)
}

/// A clock that never moves.
struct FixedClock(Duration);

impl Clock for FixedClock {
    fn now(&self) -> Duration {
        self.0
    }
}

/// A clock that advances a millisecond each time it is read.
struct TickingClock(Cell<Duration>);

impl Clock for TickingClock {
    fn now(&self) -> Duration {
        let t = self.0.get();
        self.0.set(t + Duration::from_millis(1));
        t
    }
}

/// A clock whose k-th read is k(k+1)/2 milliseconds: every node takes a millisecond longer
/// than the one before.
struct SlowingClock(Cell<u64>);

impl Clock for SlowingClock {
    fn now(&self) -> Duration {
        let k = self.0.get();
        self.0.set(k + 1);
        Duration::from_millis(k * (k + 1) / 2)
    }
}

const CLOCK: FixedClock = FixedClock(Duration::ZERO);

/// Checks an outcome against the enumeration of the same instance.
fn check(inst: &Instance, found: &[(f64, Vec<f64>)], out: &Outcome, what: &str) {
    match best(found) {
        None => assert_eq!(
            out.status,
            Status::Infeasible,
            "{what}: enumeration found no point"
        ),
        Some((optimum, _)) => {
            assert_eq!(out.status, Status::Optimal, "{what}");
            assert!(
                close(out.objective, *optimum),
                "{what}: {} vs enumeration {optimum}",
                out.objective
            );
            let x = out.solution().expect("optimal has a solution");
            assert!(
                inst.max_violation(x) <= 1e-6,
                "{what}: solution violates by {}",
                inst.max_violation(x)
            );
            assert!(
                (inst.objective(x) - out.objective).abs() <= 1e-9 * out.objective.abs().max(1.0),
                "{what}"
            );
            assert!(out.best_bound <= out.objective, "{what}");
            assert_eq!(out.failed_qp_solves, 0, "{what}");
        }
    }
}

/// Settings varied by seed: heuristic interval, a pool just deep enough for a dive, priorities.
fn settings_for(seed: u64, binaries: usize) -> BnbSettings {
    BnbSettings {
        rounding_interval: seed % 4,
        max_open_nodes: if seed % 5 == 0 {
            binaries + 1
        } else {
            BnbSettings::default().max_open_nodes
        },
        ..BnbSettings::default()
    }
}

#[test]
fn matches_exhaustive_enumeration() {
    let mut infeasible = 0;
    for seed in 0..SEEDS {
        let mut rng = Rng(seed);
        let mut inst = Instance::random(&mut rng);
        let (mut miqp, vars, rows) = inst.to_miqp();
        let binaries = inst.binary.iter().filter(|&&b| b).count();
        let mut bnb = BranchAndBound::new(&miqp, settings_for(seed, binaries)).expect("solver");
        if seed % 3 == 0 {
            for (j, &v) in vars.iter().enumerate().filter(|(j, _)| inst.binary[*j]) {
                bnb.set_branch_priority(v, (rng.below(3) + j % 2) as u32)
                    .expect("binary");
            }
        }
        let found = enumerate(&inst);
        infeasible += usize::from(found.is_empty());
        check(
            &inst,
            &found,
            bnb.solve(None, &CLOCK, &LIMITS),
            &format!("seed {seed}"),
        );

        // New data on the same structure: costs, a coefficient, a right-hand side, a fixing.
        if seed % 4 == 1 {
            for (j, &v) in vars.iter().enumerate() {
                inst.q[j] = rng.uniform(-3.0, 3.0);
                miqp.set_linear_cost(v, inst.q[j]).expect("var");
            }
            if let Some(term) = inst.le[0].terms.first_mut() {
                term.1 = rng.uniform(-2.0, 2.0);
                let row = rows[inst.eq.len()];
                miqp.set_coefficient(row, vars[term.0], term.1)
                    .expect("structural");
            }
            let last = inst.le.len() - 1;
            inst.le[last].rhs -= 1.0;
            miqp.set_rhs(rows[inst.eq.len() + last], inst.le[last].rhs)
                .expect("row");
            let j = (0..inst.n()).find(|&j| inst.binary[j]).expect("a binary");
            let value = rng.chance(0.5);
            (inst.lb[j], inst.ub[j]) = (f64::from(u8::from(value)), f64::from(u8::from(value)));
            miqp.fix_binary(vars[j], value).expect("binary");
            bnb.update_data(&miqp).expect("same structure");
            check(
                &inst,
                &enumerate(&inst),
                bnb.solve(None, &CLOCK, &LIMITS),
                &format!("seed {seed}, updated"),
            );
        }
    }
    // The generator must exercise both verdicts.
    eprintln!("{infeasible} of {SEEDS} instances infeasible");
    assert!(
        infeasible > SEEDS as usize / 10 && infeasible < SEEDS as usize / 2,
        "{infeasible} infeasible"
    );
}

/// Searches of different problems taking turns in one pool of open nodes (as a horizon's
/// windows of several sizes do) find what the enumeration finds; a search without a pool of
/// its own finds nothing through `solve` and says so.
#[test]
fn searches_taking_turns_in_one_pool_match_exhaustive_enumeration() {
    let instances: Vec<Instance> = (0..60)
        .map(|seed| Instance::random(&mut Rng(seed)))
        .collect();
    let problems: Vec<_> = instances.iter().map(|inst| inst.to_miqp().0).collect();
    let settings = BnbSettings::default();
    let mut searches: Vec<BranchAndBound> = problems
        .iter()
        .map(|m| BranchAndBound::without_pool(m, settings).expect("solver"))
        .collect();
    let most = searches.iter().map(BranchAndBound::binaries).max().unwrap();
    let mut pool = NodePool::new(&settings, most);
    // Twice round, so that every search finds the pool as the others left it.
    for round in 0..2 {
        for (i, (inst, search)) in instances.iter().zip(&mut searches).enumerate() {
            let out = search.solve_in(&mut pool, None, &CLOCK, &LIMITS, &mut NoStructure);
            check(
                inst,
                &enumerate(inst),
                out,
                &format!("instance {i}, round {round}"),
            );
        }
    }
    let alone = searches[0].solve(None, &CLOCK, &LIMITS);
    assert_eq!(alone.status, Status::Unknown);
    assert_eq!(alone.nodes, 0);
    // A pool without room for the fixings of a problem's binaries is refused the same way.
    let mut none = NodePool::new(&settings, 0);
    let i = (0..60)
        .find(|&i| searches[i].binaries() > 0)
        .expect("a problem with binaries");
    let out = searches[i].solve_in(&mut none, None, &CLOCK, &LIMITS, &mut NoStructure);
    assert_eq!(out.status, Status::Unknown);
}

/// Feasible instances with their enumeration, for the incumbent tests.
fn feasible_instances(count: usize) -> impl Iterator<Item = (Instance, Vec<(f64, Vec<f64>)>)> {
    (1000..)
        .map(|seed| Instance::random(&mut Rng(seed)))
        .filter(|inst| inst.binary.iter().filter(|&&b| b).count() <= 8)
        .map(|inst| {
            let found = enumerate(&inst);
            (inst, found)
        })
        .filter(|(_, found)| found.len() >= 2)
        .take(count)
}

#[test]
fn a_feasible_incumbent_is_used_and_never_made_worse() {
    for (inst, found) in feasible_instances(20) {
        let (miqp, _, _) = inst.to_miqp();
        let (optimum, _) = best(&found).expect("feasible");
        let (_, start) = found
            .iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .expect("feasible");
        let worst = miqp.objective(start);
        let mut bnb = BranchAndBound::new(&miqp, BnbSettings::default()).expect("solver");

        let none = Limits {
            max_nodes: 0,
            ..LIMITS
        };
        let out = bnb.solve(Some(start), &CLOCK, &none);
        assert!(matches!(
            out.status,
            Status::StoppedWithIncumbent {
                reason: StopReason::NodeLimit,
                ..
            }
        ));
        assert_eq!(out.solution(), Some(start.as_slice()));
        assert_eq!(out.objective, worst);

        for max_nodes in [1, 2, 5] {
            let out = bnb.solve(
                Some(start),
                &CLOCK,
                &Limits {
                    max_nodes,
                    ..LIMITS
                },
            );
            assert!(out.objective <= worst, "{} > {worst}", out.objective);
            assert!(inst.max_violation(out.solution().expect("incumbent")) <= 1e-6);
        }
        let out = bnb.solve(Some(start), &CLOCK, &LIMITS);
        assert_eq!(out.status, Status::Optimal);
        assert!(close(out.objective, *optimum));
    }
}

#[test]
fn an_infeasible_incumbent_is_ignored() {
    for (inst, found) in feasible_instances(10) {
        let (miqp, _, _) = inst.to_miqp();
        let (optimum, x) = best(&found).expect("feasible");
        let mut bnb = BranchAndBound::new(&miqp, BnbSettings::default()).expect("solver");
        let c = (0..inst.n())
            .find(|&j| !inst.binary[j])
            .expect("a continuous variable");
        let b = (0..inst.n()).find(|&j| inst.binary[j]).expect("a binary");
        let mut out_of_bounds = x.clone();
        out_of_bounds[c] = inst.ub[c] + 1.0;
        let mut fractional = x.clone();
        fractional[b] = 0.5;
        let short = &x[..x.len() - 1];
        for bad in [&out_of_bounds[..], &fractional[..], short] {
            let stopped = bnb.solve(
                Some(bad),
                &CLOCK,
                &Limits {
                    max_nodes: 0,
                    ..LIMITS
                },
            );
            assert_eq!(
                stopped.status,
                Status::StoppedWithoutIncumbent {
                    reason: StopReason::NodeLimit
                }
            );
            assert_eq!(stopped.solution(), None);
            let out = bnb.solve(Some(bad), &CLOCK, &LIMITS);
            assert_eq!(out.status, Status::Optimal);
            assert!(close(out.objective, *optimum));
        }
    }
    // On an infeasible instance a made-up incumbent changes nothing either.
    let inst = (0..)
        .map(|seed| Instance::random(&mut Rng(seed)))
        .find(|i| enumerate(i).is_empty())
        .expect("some");
    let (miqp, _, _) = inst.to_miqp();
    let mut bnb = BranchAndBound::new(&miqp, BnbSettings::default()).expect("solver");
    let made_up = vec![0.0; inst.n()];
    assert_eq!(
        bnb.solve(Some(&made_up), &CLOCK, &LIMITS).status,
        Status::Infeasible
    );
}

#[test]
fn a_past_deadline_stops_before_the_first_relaxation() {
    let (inst, found) = feasible_instances(1).next().expect("one");
    let (miqp, _, _) = inst.to_miqp();
    let (_, x) = &found[0];
    let mut bnb = BranchAndBound::new(&miqp, BnbSettings::default()).expect("solver");
    let clock = FixedClock(Duration::from_secs(10));
    let limits = Limits {
        deadline: Some(Duration::from_secs(5)),
        ..LIMITS
    };

    let out = bnb.solve(Some(x), &clock, &limits);
    assert!(matches!(
        out.status,
        Status::StoppedWithIncumbent {
            reason: StopReason::Deadline,
            ..
        }
    ));
    assert_eq!(out.solution(), Some(x.as_slice()));
    assert_eq!((out.nodes, out.qp_solves), (0, 0));

    let out = bnb.solve(None, &clock, &limits);
    assert_eq!(
        out.status,
        Status::StoppedWithoutIncumbent {
            reason: StopReason::Deadline
        }
    );
    assert_eq!(out.solution(), None);
}

/// The search of the largest instance of the first seeds (more than four nodes to finish)
/// on `clock` with a deadline of `deadline_ms`: it must stop for the deadline. Its nodes and
/// elapsed time.
fn stopped_by_deadline(clock: &impl Clock, deadline_ms: u64) -> (u64, Duration) {
    let inst = (0..40)
        .map(|seed| Instance::random(&mut Rng(seed)))
        .max_by_key(|i| i.binary.iter().filter(|&&b| b).count())
        .expect("some");
    let (miqp, _, _) = inst.to_miqp();
    let settings = BnbSettings {
        rounding_interval: 0,
        ..BnbSettings::default()
    };
    let mut bnb = BranchAndBound::new(&miqp, settings).expect("solver");
    let full = bnb.solve(None, &CLOCK, &LIMITS).nodes;
    assert!(full > 4, "the instance is too easy: {full} nodes");
    let limits = Limits {
        deadline: Some(Duration::from_millis(deadline_ms)),
        ..LIMITS
    };
    let out = bnb.solve(None, clock, &limits);
    assert!(matches!(
        out.status,
        Status::StoppedWithIncumbent {
            reason: StopReason::Deadline,
            ..
        } | Status::StoppedWithoutIncumbent {
            reason: StopReason::Deadline
        }
    ));
    (out.nodes, out.elapsed)
}

#[test]
fn a_deadline_during_the_search_stops_it() {
    // Read once at the start, then before each node: the deadline passes before node four.
    let clock = TickingClock(Cell::new(Duration::ZERO));
    assert_eq!(
        stopped_by_deadline(&clock, 4),
        (3, Duration::from_millis(5))
    );
}

#[test]
fn a_node_that_would_end_past_the_deadline_is_not_started() {
    // Reads at 0 (the start), 1, 3, 6, 10 ms. Before the node that would start at 6 the
    // slowest took 3 ms, so it would end by 9 <= 11 and is started; before the one at 10
    // the slowest took 4 ms, 14 > 11, so the search stops there. A read against the deadline
    // alone would have started that fourth node (10 < 11) and ended it at 15. The last read,
    // after the stop, is the sixth: 15 ms.
    let clock = SlowingClock(Cell::new(0));
    assert_eq!(
        stopped_by_deadline(&clock, 11),
        (3, Duration::from_millis(15))
    );
}

#[test]
fn failed_relaxations_are_not_taken_for_proofs() {
    let (inst, found) = feasible_instances(1).next().expect("one");
    let (miqp, _, _) = inst.to_miqp();
    // One interior-point iteration solves nothing: every relaxation ends MaxIterations.
    let settings = BnbSettings {
        qp_max_iter: 1,
        ..BnbSettings::default()
    };
    let mut bnb = BranchAndBound::new(&miqp, settings).expect("solver");

    let out = bnb.solve(None, &CLOCK, &LIMITS);
    assert_eq!(out.status, Status::Unknown);
    assert_eq!((out.nodes, out.qp_solves, out.failed_qp_solves), (1, 1, 1));
    assert_eq!(out.best_bound, f64::NEG_INFINITY);

    let (_, x) = &found[0];
    let out = bnb.solve(Some(x), &CLOCK, &LIMITS);
    assert_eq!(out.status, Status::Feasible { gap: f64::INFINITY });
    assert_eq!(out.solution(), Some(x.as_slice()));
}

#[test]
fn misuse_is_reported() {
    let inst = Instance::random(&mut Rng(7));
    let (miqp, vars, _) = inst.to_miqp();
    let mut bnb = BranchAndBound::new(&miqp, BnbSettings::default()).expect("solver");

    let mut other = inst.clone();
    other.le.pop();
    let (other, _, _) = other.to_miqp();
    assert!(matches!(
        bnb.update_data(&other),
        Err(BnbError::StructureMismatch)
    ));

    let continuous = vars[(0..inst.n()).find(|&j| !inst.binary[j]).expect("one")];
    assert!(
        matches!(bnb.set_branch_priority(continuous, 1), Err(BnbError::NotBinary(v)) if v == continuous)
    );

    for bad in [
        BnbSettings {
            max_open_nodes: 0,
            ..BnbSettings::default()
        },
        BnbSettings {
            integrality_tol: 0.5,
            ..BnbSettings::default()
        },
        BnbSettings {
            feasibility_tol: f64::NAN,
            ..BnbSettings::default()
        },
        BnbSettings {
            qp_tol: 0.0,
            ..BnbSettings::default()
        },
    ] {
        assert!(
            matches!(
                BranchAndBound::new(&miqp, bad),
                Err(BnbError::InvalidSettings(_))
            ),
            "{bad:?}"
        );
    }
}
