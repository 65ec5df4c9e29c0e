//! The search: the main loop of [`BranchAndBound::solve_with`] and what becomes of each node
//! (node selection, pruning, rounding and branching as the [module docs](super) describe).

use super::relaxation::{set_binary_bounds, Relaxation};
use super::{
    BranchAndBound, Clock, Limits, NoStructure, NodePool, Outcome, Status, StopReason, Structure,
};
use crate::miqp::VarId;
use core::cmp::Ordering;
use core::time::Duration;

/// What becomes of a node after its relaxation.
#[derive(Clone, Copy, Debug)]
enum Fate {
    /// Nothing better below it: pruned by bound or infeasibility, or solved.
    Closed,
    /// Left unexplored (failed relaxation, or a feasible point refused by the checks); the
    /// bound is kept.
    Unresolved(f64),
    /// Split on this binary; both children inherit the bound.
    Branch(Branch, f64),
    /// Split on the group in `BranchAndBound::group` at this index; both children inherit the
    /// bound.
    Group(usize, f64),
}

/// The binary to branch on at a node.
#[derive(Clone, Copy, Debug)]
struct Branch {
    /// Its position among the binaries.
    k: usize,
    /// Whether its relaxation value is more than the tolerance from an integer.
    fractional: bool,
    /// Whether its relaxation value rounds to 1 (that child is explored first).
    up_first: bool,
}

/// The slowest step of the main loop so far (one node, one or two QP solves), from the clock
/// read before each: a search with a deadline does not start a node that would end past it
/// at this pace (docs/design.md §4, Deadline).
#[derive(Clone, Copy, Debug, Default)]
struct Pace {
    /// When the clock was last read.
    last: Option<Duration>,
    /// The longest time between two reads.
    slowest: Duration,
}

impl Pace {
    /// Takes the clock's reading `now` and returns when the next node would end at the
    /// slowest pace so far.
    fn next_ends(&mut self, now: Duration) -> Duration {
        if let Some(last) = self.last {
            self.slowest = self.slowest.max(now.saturating_sub(last));
        }
        self.last = Some(now);
        now + self.slowest
    }
}

impl BranchAndBound {
    /// Searches for an optimal solution.
    ///
    /// `incumbent`, if given, is a point of the problem's dimension; it is used (and prunes
    /// from the first node) if its binaries are integral within the tolerance and, rounded, it
    /// satisfies every row within [`BnbSettings::feasibility_tol`]; otherwise it is ignored.
    /// The result never has a worse objective than an accepted incumbent.
    ///
    /// [`BnbSettings::feasibility_tol`]: super::BnbSettings::feasibility_tol
    pub fn solve(
        &mut self,
        incumbent: Option<&[f64]>,
        clock: &impl Clock,
        limits: &Limits,
    ) -> &Outcome {
        self.solve_with(incumbent, clock, limits, &mut NoStructure)
    }

    /// [`solve`](Self::solve) helped by the problem's [`Structure`]: a presolve at every node
    /// and a rounding heuristic on every relaxation.
    pub fn solve_with<S: Structure>(
        &mut self,
        incumbent: Option<&[f64]>,
        clock: &impl Clock,
        limits: &Limits,
        structure: &mut S,
    ) -> &Outcome {
        let start = clock.now();
        self.start_search(incumbent);
        // Without a pool of open nodes (see `solve_in`), nothing can be searched.
        if !self.tree.fits(self.binaries.len()) || !self.load_root::<S>() {
            self.outcome.status = Status::Unknown;
            return &self.outcome;
        }
        self.tree.reset(self.binaries.len());

        let mut pace = Pace::default();
        let (status, lower) = loop {
            // Depth-first until the search has found an incumbent of its own (or while the
            // pool is short), then best-bound.
            self.tree.select_order(self.outcome.found);
            let lower = self.tree.lower_bound();
            if let Some(status) = self.check_termination(lower, clock, limits, &mut pace) {
                break (status, lower);
            }
            if let Some(slot) = self.tree.pop() {
                self.process(slot, limits, structure);
            }
        };
        self.outcome.status = status;
        self.outcome.best_bound = lower.min(self.outcome.objective);
        self.outcome.elapsed = clock.now().saturating_sub(start);
        &self.outcome
    }

    /// [`solve_with`](Self::solve_with) in a pool of open nodes that several searches take
    /// turns with (one runs at a time), for a search built by
    /// [`without_pool`](Self::without_pool). The pool must have room for this problem's
    /// binaries ([`NodePool::new`]); in one that has not, the search ends at once with
    /// [`Status::Unknown`]. Nothing is allocated: the pool is swapped in and out.
    ///
    /// [`NodePool::new`]: super::NodePool::new
    pub fn solve_in<S: Structure>(
        &mut self,
        pool: &mut NodePool,
        incumbent: Option<&[f64]>,
        clock: &impl Clock,
        limits: &Limits,
        structure: &mut S,
    ) -> &Outcome {
        core::mem::swap(&mut self.tree, &mut pool.tree);
        self.solve_with(incumbent, clock, limits, structure);
        core::mem::swap(&mut self.tree, &mut pool.tree);
        &self.outcome
    }

    /// Clears the last outcome, reads which binaries the problem itself fixes, and takes the
    /// caller's incumbent if it passes the checks.
    fn start_search(&mut self, incumbent: Option<&[f64]>) {
        self.outcome.reset();
        for b in &mut self.binaries {
            b.root = match self.problem.bounds(VarId(b.col)) {
                Ok((lb, ub)) if lb == ub => Some(ub == 1.0),
                _ => None,
            };
        }
        if let Some(x) = incumbent.filter(|x| x.len() == self.candidate.len()) {
            self.candidate.copy_from_slice(x);
            self.consider_candidate();
            self.outcome.found = false;
        }
    }

    /// Without a node presolve, nodes change only the binaries' bounds, in clarabel and in the
    /// node problem: both start from the problem itself. False if clarabel refuses its data.
    fn load_root<S: Structure>(&mut self) -> bool {
        if S::PRESOLVES_NODES {
            return true;
        }
        self.node.copy_data_unchecked(&self.problem);
        !core::mem::take(&mut self.node_loaded) || self.load_problem()
    }

    /// The status to end with, if the search is over: proven (no open node, or none below
    /// the cutoff), or stopped by the deadline or the node limit. The clock is read only when
    /// the search is not yet proven and has a deadline; the deadline stops the search when
    /// the next node, at the `pace` of the slowest so far, would end past it.
    fn check_termination(
        &self,
        lower: f64,
        clock: &impl Clock,
        limits: &Limits,
        pace: &mut Pace,
    ) -> Option<Status> {
        let finished = self.tree.is_empty() || lower >= self.cutoff(limits);
        let stop = if finished {
            None
        } else if limits
            .deadline
            .is_some_and(|d| pace.next_ends(clock.now()) > d)
        {
            Some(StopReason::Deadline)
        } else if self.outcome.nodes >= limits.max_nodes {
            Some(StopReason::NodeLimit)
        } else {
            None
        };
        (finished || stop.is_some()).then(|| self.verdict(lower, limits, stop))
    }

    /// Solves a node's relaxation and closes, drops or branches the node.
    fn process<S: Structure>(&mut self, slot: usize, limits: &Limits, structure: &mut S) {
        self.outcome.nodes += 1;
        let fate = self.evaluate(slot, limits, structure);
        match fate {
            Fate::Closed => self.tree.release(slot),
            Fate::Unresolved(bound) => self.tree.drop_unresolved(slot, bound),
            Fate::Branch(branch, bound) => self.tree.branch(slot, branch.k, branch.up_first, bound),
            Fate::Group(split, bound) => {
                self.group_ks.clear();
                let ks = self
                    .group
                    .iter()
                    .map(|v| self.binary_of[v.index()] as usize);
                self.group_ks.extend(ks);
                self.tree.branch_group(slot, &self.group_ks, split, bound);
            }
        }
    }

    /// The relaxation of a node, the incumbents it yields, and what becomes of the node.
    fn evaluate<S: Structure>(&mut self, slot: usize, limits: &Limits, structure: &mut S) -> Fate {
        let inherited = self.tree.bound(slot);
        let Some(loaded) = self.prepare_node(slot, structure) else {
            // The structure's presolve found no feasible point.
            return Fate::Closed;
        };
        let relaxation = if loaded {
            self.solve_qp()
        } else {
            Relaxation::Failed
        };
        let bound = match relaxation {
            Relaxation::Solved(objective) => objective.max(inherited),
            Relaxation::Infeasible => return Fate::Closed,
            Relaxation::Failed => return Fate::Unresolved(inherited),
        };
        if bound >= self.cutoff(limits) {
            return Fate::Closed;
        }
        let (rounded, solved) = self.round_relaxation(structure);
        if solved {
            return Fate::Closed;
        }
        if let Some(split) = self.offered_group(structure) {
            if self.polish_due() {
                self.polish(rounded);
            }
            return if bound >= self.cutoff(limits) {
                Fate::Closed
            } else {
                Fate::Group(split, bound)
            };
        }
        let Some(branch) = self.select_branch(S::UP_FIRST) else {
            // Every binary is fixed: the relaxation is this leaf's QP.
            return if self.consider_relaxation() {
                Fate::Closed
            } else {
                Fate::Unresolved(bound)
            };
        };
        if !branch.fractional {
            // Integral within the tolerance: feasible once rounded, it is this subtree's best.
            if self.consider_relaxation() {
                return Fate::Closed;
            }
            self.polish(rounded);
        } else if self.polish_due() {
            self.polish(rounded);
        }
        if bound >= self.cutoff(limits) {
            Fate::Closed
        } else {
            Fate::Branch(branch, bound)
        }
    }

    /// Loads the node in `slot` into clarabel and the node problem: its fixings, tightened by
    /// the structure's presolve when it has one. `None` if the presolve finds the node
    /// infeasible, else whether clarabel took the data.
    fn prepare_node<S: Structure>(&mut self, slot: usize, structure: &mut S) -> Option<bool> {
        if S::PRESOLVES_NODES {
            self.node.copy_data_unchecked(&self.problem);
            for (k, b) in self.binaries.iter().enumerate() {
                if let Some(v) = self.tree.fixing(slot, k) {
                    self.node
                        .write_bounds(b.col, f64::from(u8::from(v)), f64::from(u8::from(v)));
                }
            }
            if !structure.presolve_node(&mut self.node) {
                return None;
            }
            for (k, b) in self.binaries.iter().enumerate() {
                self.fixed[k] = match self.node.bounds(VarId(b.col)) {
                    Ok((lb, ub)) if lb == ub => Some(ub == 1.0),
                    _ => None,
                };
            }
            Some(self.load_node())
        } else {
            for (k, b) in self.binaries.iter().enumerate() {
                let fixing = self.tree.fixing(slot, k).or(b.root);
                self.fixed[k] = fixing;
                set_binary_bounds(&mut self.bound_vals, k, fixing);
                let (lb, ub) = fixing.map_or((0.0, 1.0), |v| {
                    let v = f64::from(u8::from(v));
                    (v, v)
                });
                self.node.write_bounds(b.col, lb, ub);
            }
            Some(self.load_bounds())
        }
    }

    /// Offers the last relaxation to the structure's rounding: whether it made a point (kept
    /// for the polish), and whether that point solves the node, being feasible and no
    /// costlier than the relaxation within the QP accuracy.
    fn round_relaxation<S: Structure>(&mut self, structure: &mut S) -> (bool, bool) {
        let primal = self.solver.solution.obj_val;
        let rounded = structure.round(&self.node, &self.solver.solution.x, &mut self.candidate);
        if !rounded {
            return (false, false);
        }
        let accuracy = self.settings.qp_tol * primal.abs().max(1.0);
        self.rounding.copy_from_slice(&self.candidate);
        let solved = self
            .consider_candidate()
            .is_some_and(|obj| obj <= primal + accuracy);
        (true, solved)
    }

    /// The group the structure offers to branch on, with its split, if it is a group of free
    /// binaries of this problem split into two non-empty parts.
    fn offered_group<S: Structure>(&mut self, structure: &mut S) -> Option<usize> {
        self.group.clear();
        let group = structure.branch_group(&self.node, &self.solver.solution.x, &mut self.group);
        let valid = |split: &usize| {
            (1..self.group.len()).contains(split)
                && self.group.iter().all(|v| {
                    let k = self.binary_of.get(v.index()).copied().unwrap_or(u32::MAX);
                    self.fixed.get(k as usize).is_some_and(Option::is_none)
                })
        };
        group.filter(valid)
    }

    /// Whether the polish heuristic runs on this node's relaxation (every
    /// [`rounding_interval`](BnbSettings::rounding_interval) nodes, the root included).
    fn polish_due(&self) -> bool {
        let interval = self.settings.rounding_interval;
        interval > 0 && (self.outcome.nodes - 1) % interval == 0
    }

    /// The branching rule of the [module docs](super) on the last relaxation; `None` if every
    /// binary is fixed.
    fn select_branch(&self, up_first: bool) -> Option<Branch> {
        let x = &self.solver.solution.x;
        let mut best: Option<(Branch, u32, f64)> = None;
        for (k, b) in self.binaries.iter().enumerate() {
            if self.fixed[k].is_some() {
                continue;
            }
            let v = x[b.col];
            let frac = (v - v.round()).abs();
            let fractional = frac > self.settings.integrality_tol;
            let better = best.is_none_or(|(c, priority, c_frac)| {
                (fractional, b.priority)
                    .cmp(&(c.fractional, priority))
                    .then(frac.total_cmp(&c_frac))
                    == Ordering::Greater
            });
            if better {
                best = Some((
                    Branch {
                        k,
                        fractional,
                        up_first: up_first || v >= 0.5,
                    },
                    b.priority,
                    frac,
                ));
            }
        }
        best.map(|(branch, ..)| branch)
    }

    /// Nodes with a bound at or above this cannot improve the incumbent enough to matter.
    fn cutoff(&self, limits: &Limits) -> f64 {
        if !self.outcome.has_solution {
            return f64::INFINITY;
        }
        let incumbent = self.outcome.objective;
        let scale = (incumbent + limits.objective_offset).abs();
        incumbent - limits.abs_gap.max(limits.rel_gap * scale)
    }

    fn verdict(&self, lower: f64, limits: &Limits, stop: Option<StopReason>) -> Status {
        let gap = self.outcome.gap(lower, limits.objective_offset);
        match (self.outcome.has_solution, stop) {
            (true, None) if lower >= self.cutoff(limits) => Status::Optimal,
            (true, None) => Status::Feasible { gap },
            (false, None) if lower == f64::INFINITY => Status::Infeasible,
            (false, None) => Status::Unknown,
            (true, Some(reason)) => Status::StoppedWithIncumbent { reason, gap },
            (false, Some(reason)) => Status::StoppedWithoutIncumbent { reason },
        }
    }
}
