//! The search for a visit order: constructions (nearest neighbour forwards and backwards,
//! cheapest insertion), first-improvement local search (2-opt, Or-opt, swaps), the kicks of
//! the iterated local search, and the exact depth-first branch and bound (see the module
//! documentation of [`crate::sequence`]).

use heapless::Vec;

use super::{SequenceProblem, Stop, TargetId, CHEAPEST_INSERTION_MAX_TARGETS};
use super::{EXACT_LIMIT_TARGETS, MAX_IMPROVEMENTS, MAX_TARGETS};

/// Seed of the kicks' pseudo-random sequence (fixed: the result is deterministic).
const KICK_SEED: u64 = 0x2545_F491_4F6C_DD1D;

/// Nodes of a path: the targets, the start and the goal.
pub(super) type NodePath = Vec<u16, { MAX_TARGETS + 2 }>;

/// The constructions, each improved by local search, then `kicks` kicks of iterated local
/// search from the best; returns the best path and its time.
pub(super) fn heuristic(legs: &Legs<'_, '_>, kicks: usize) -> (f64, NodePath) {
    let n = legs.n();
    let mut best: Option<(f64, NodePath)> = None;
    let constructions: [fn(&Legs<'_, '_>) -> NodePath; 3] =
        [nearest_forward, nearest_backward, cheapest_insertion];
    for (k, construct) in constructions.iter().enumerate() {
        if k == 2 && n > CHEAPEST_INSERTION_MAX_TARGETS {
            continue;
        }
        let mut path = construct(legs);
        local_search(legs, &mut path);
        let cost = legs.path_cost(&path);
        match &best {
            Some((c, _)) if !improves(cost, *c) => {}
            _ => best = Some((cost, path)),
        }
    }
    // Cannot be None: there is always at least one construction.
    let (mut best_cost, mut path) = best.unwrap_or_default();
    if n < 3 {
        return (best_cost, path);
    }
    // Iterated local search: kick the current path, descend again, move on unless worse.
    let mut rng = KICK_SEED;
    let (mut current, mut current_cost) = (path.clone(), best_cost);
    for _ in 0..kicks {
        let mut kicked = current.clone();
        double_bridge(&mut kicked, &mut rng);
        local_search(legs, &mut kicked);
        let cost = legs.path_cost(&kicked);
        // Sideways steps are taken: the max-metric has plateaus.
        if !improves(current_cost, cost) {
            if improves(cost, best_cost) {
                best_cost = cost;
                path = kicked.clone();
            }
            current_cost = cost;
            current = kicked;
        }
    }
    (best_cost, path)
}

/// Replaces `path` (of time `cost`) by an optimal one, if it is not: depth-first search over
/// the targets in index order, pruned by the time so far plus the cheapest way into every
/// target left and into the goal. Only a strictly shorter path replaces the incumbent, so the
/// result is deterministic. For at most [`EXACT_LIMIT_TARGETS`] targets.
pub(super) fn branch_and_bound(legs: &Legs<'_, '_>, path: &mut NodePath, cost: &mut f64) {
    let n = legs.n();
    if !(2..=EXACT_LIMIT_TARGETS).contains(&n) {
        return;
    }
    let (start, goal) = (n as u16, (n + 1) as u16);
    let mut min_in = [0.0; EXACT_LIMIT_TARGETS];
    for (t, m) in min_in[..n].iter_mut().enumerate() {
        let t = t as u16;
        *m = (0..=n as u16)
            .filter(|&u| u != t)
            .map(|u| legs.cost(u, t))
            .fold(f64::INFINITY, f64::min);
    }
    let min_goal = (0..n as u16)
        .map(|t| legs.cost(t, goal))
        .fold(f64::INFINITY, f64::min);
    let mut search = Search {
        legs,
        min_in,
        min_goal,
        used: [false; EXACT_LIMIT_TARGETS],
        stack: NodePath::new(),
        best: path,
        best_cost: cost,
    };
    let _ = search.stack.push(start);
    let rest: f64 = min_in[..n].iter().sum();
    search.descend(0.0, rest);
}

/// The state of [`branch_and_bound`].
struct Search<'s, 'l, 'p, 'c> {
    legs: &'l Legs<'p, 'c>,
    min_in: [f64; EXACT_LIMIT_TARGETS],
    min_goal: f64,
    used: [bool; EXACT_LIMIT_TARGETS],
    stack: NodePath,
    best: &'s mut NodePath,
    best_cost: &'s mut f64,
}

impl Search<'_, '_, '_, '_> {
    fn descend(&mut self, so_far: f64, rest: f64) {
        let n = self.legs.n();
        let at = self.stack[self.stack.len() - 1];
        if self.stack.len() == n + 1 {
            let goal = (n + 1) as u16;
            let total = so_far + self.legs.cost(at, goal);
            if total < *self.best_cost {
                *self.best_cost = total;
                self.best.clone_from(&self.stack);
                let _ = self.best.push(goal);
            }
            return;
        }
        for t in 0..n {
            if self.used[t] {
                continue;
            }
            let next = so_far + self.legs.cost(at, t as u16);
            let left = rest - self.min_in[t];
            if next + left + self.min_goal >= *self.best_cost {
                continue;
            }
            self.used[t] = true;
            let _ = self.stack.push(t as u16);
            self.descend(next, left);
            self.stack.pop();
            self.used[t] = false;
        }
    }
}

/// Leg times between path nodes: targets `0..n`, the start `n`, the goal `n + 1`.
pub(super) struct Legs<'p, 'c> {
    pub(super) problem: &'p SequenceProblem<'p>,
    pub(super) cache: Option<&'c [f64]>,
}

impl Legs<'_, '_> {
    fn n(&self) -> usize {
        self.problem.targets.len()
    }

    pub(super) fn cost(&self, from: u16, to: u16) -> f64 {
        let n = self.n();
        let (u, v) = (usize::from(from), usize::from(to));
        if let Some(m) = self.cache {
            let col = if v == n + 1 { n } else { v };
            return m[u * (n + 1) + col];
        }
        self.problem.leg_cost(self.stop(from), self.stop(to))
    }

    /// The time of a leg, without the tie-break of [`Legs::cost`], seconds.
    pub(super) fn time_s(&self, from: u16, to: u16) -> f64 {
        self.problem.leg_time_s(self.stop(from), self.stop(to))
    }

    fn stop(&self, node: u16) -> Stop {
        let n = self.n();
        match usize::from(node) {
            i if i == n => Stop::Start,
            i if i == n + 1 => Stop::Goal,
            _ => Stop::Target(TargetId(node)),
        }
    }

    fn path_cost(&self, path: &[u16]) -> f64 {
        path.windows(2).map(|w| self.cost(w[0], w[1])).sum()
    }
}

/// True when `new` is smaller than `old` by more than rounding.
fn improves(new: f64, old: f64) -> bool {
    new < old - (1e-9 + 1e-12 * old.abs())
}

/// Nearest neighbour from the start: always fly to the quickest unvisited target.
fn nearest_forward(legs: &Legs<'_, '_>) -> NodePath {
    nearest(legs, false)
}

/// Nearest neighbour backwards from the goal: always come from the quickest unvisited target.
fn nearest_backward(legs: &Legs<'_, '_>) -> NodePath {
    nearest(legs, true)
}

/// Nearest neighbour from the start (`backward` false) or from the goal: the quickest
/// unvisited target next, each leg priced in its flying direction; the path start to goal.
fn nearest(legs: &Legs<'_, '_>, backward: bool) -> NodePath {
    let n = legs.n();
    let (start, goal) = (n as u16, (n + 1) as u16);
    let (first, last) = if backward {
        (goal, start)
    } else {
        (start, goal)
    };
    let mut visited = [false; MAX_TARGETS];
    let mut path = NodePath::new();
    let _ = path.push(first);
    let mut at = first;
    for _ in 0..n {
        let mut best: Option<(f64, usize)> = None;
        for (t, _) in visited[..n].iter().enumerate().filter(|(_, v)| !**v) {
            let c = if backward {
                legs.cost(t as u16, at)
            } else {
                legs.cost(at, t as u16)
            };
            match best {
                Some((b, _)) if c >= b => {}
                _ => best = Some((c, t)),
            }
        }
        let Some((_, t)) = best else { break };
        visited[t] = true;
        let _ = path.push(t as u16);
        at = t as u16;
    }
    let _ = path.push(last);
    if backward {
        path.reverse();
    }
    path
}

/// Cheapest insertion: repeatedly insert the target, at the place, that lengthens the path
/// least.
fn cheapest_insertion(legs: &Legs<'_, '_>) -> NodePath {
    let n = legs.n();
    let mut visited = [false; MAX_TARGETS];
    let mut path = NodePath::new();
    let _ = path.push(n as u16);
    let _ = path.push((n + 1) as u16);
    for _ in 0..n {
        let mut best: Option<(f64, usize, usize)> = None;
        for (t, _) in visited[..n].iter().enumerate().filter(|(_, v)| !**v) {
            for k in 0..path.len() - 1 {
                let (x, y) = (path[k], path[k + 1]);
                let delta = legs.cost(x, t as u16) + legs.cost(t as u16, y) - legs.cost(x, y);
                match best {
                    Some((b, _, _)) if delta >= b => {}
                    _ => best = Some((delta, t, k)),
                }
            }
        }
        let Some((_, t, k)) = best else { break };
        visited[t] = true;
        let _ = path.insert(k + 1, t as u16);
    }
    path
}

/// 2-opt and Or-opt, first improvement, until neither improves or the cap is hit.
fn local_search(legs: &Legs<'_, '_>, path: &mut [u16]) {
    for _ in 0..MAX_IMPROVEMENTS {
        if two_opt(legs, path) || or_opt(legs, path) || swap(legs, path) {
            continue;
        }
        break;
    }
}

/// Reverses the first segment `path[i..=j]` whose reversal shortens the path; true if one
/// did. The start (`path[0]`) and the goal (last) stay put.
fn two_opt(legs: &Legs<'_, '_>, path: &mut [u16]) -> bool {
    let m = path.len();
    if m < 4 {
        return false;
    }
    for i in 1..m - 2 {
        let (p, first) = (path[i - 1], path[i]);
        let out = legs.cost(p, first);
        let (mut fwd, mut rev) = (0.0, 0.0);
        for j in i + 1..m - 1 {
            fwd += legs.cost(path[j - 1], path[j]);
            rev += legs.cost(path[j], path[j - 1]);
            let q = path[j + 1];
            let old = out + fwd + legs.cost(path[j], q);
            let new = legs.cost(p, path[j]) + rev + legs.cost(first, q);
            if improves(new, old) {
                path[i..=j].reverse();
                return true;
            }
        }
    }
    false
}

/// Moves the first chain of 1 to 3 targets, forwards or reversed, whose move elsewhere
/// shortens the path; true if one did.
fn or_opt(legs: &Legs<'_, '_>, path: &mut [u16]) -> bool {
    let m = path.len();
    let n = m - 2;
    for len in 1..=3usize {
        if len >= n {
            break;
        }
        for i in 1..=n + 1 - len {
            let (p, q) = (path[i - 1], path[i + len]);
            let (first, last) = (path[i], path[i + len - 1]);
            let (mut fwd_in, mut rev_in) = (0.0, 0.0);
            for k in i..i + len - 1 {
                fwd_in += legs.cost(path[k], path[k + 1]);
                rev_in += legs.cost(path[k + 1], path[k]);
            }
            let removed = legs.cost(p, first) + legs.cost(last, q);
            let joined = legs.cost(p, q);
            for k in (0..=n).filter(|&k| k + 2 <= i || k >= i + len) {
                let (x, y) = (path[k], path[k + 1]);
                let old = removed + legs.cost(x, y) + fwd_in;
                let forward = joined + legs.cost(x, first) + legs.cost(last, y) + fwd_in;
                let reversed = joined + legs.cost(x, last) + legs.cost(first, y) + rev_in;
                let reverse = if improves(forward, old) {
                    false
                } else if len > 1 && improves(reversed, old) {
                    true
                } else {
                    continue;
                };
                move_chain(path, i, len, k, reverse);
                return true;
            }
        }
    }
    false
}

/// The next number of a xorshift generator (the kicks' fixed pseudo-random sequence).
fn next_random(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

/// The double-bridge kick: cuts the targets `A B C D` at three pseudo-random places and
/// reconnects them as `A C B D` (needs at least 3 targets).
fn double_bridge(path: &mut [u16], rng: &mut u64) {
    let n = path.len() - 2;
    // Three distinct cut positions in 1..=n (a cut at p falls before path[p]); D may be empty.
    let mut cuts = [0usize; 3];
    let mut k = 0;
    while k < 3 {
        let c = 1 + (next_random(rng) % (n as u64 + 1)) as usize;
        if !cuts[..k].contains(&c) {
            cuts[k] = c;
            k += 1;
        }
    }
    cuts.sort_unstable();
    let [a, b, c] = cuts;
    path[a..c].rotate_left(b - a);
}

/// Exchanges the first two targets whose exchange shortens the path; true if one did.
fn swap(legs: &Legs<'_, '_>, path: &mut [u16]) -> bool {
    let n = path.len() - 2;
    for i in 1..n {
        let (p, a, x) = (path[i - 1], path[i], path[i + 1]);
        for j in i + 1..=n {
            let (y, b, q) = (path[j - 1], path[j], path[j + 1]);
            let (old, new) = if j == i + 1 {
                (
                    legs.cost(p, a) + legs.cost(a, b) + legs.cost(b, q),
                    legs.cost(p, b) + legs.cost(b, a) + legs.cost(a, q),
                )
            } else {
                (
                    legs.cost(p, a) + legs.cost(a, x) + legs.cost(y, b) + legs.cost(b, q),
                    legs.cost(p, b) + legs.cost(b, x) + legs.cost(y, a) + legs.cost(a, q),
                )
            };
            if improves(new, old) {
                path.swap(i, j);
                return true;
            }
        }
    }
    false
}

/// Moves `path[i..i + len]` to between `path[k]` and `path[k + 1]` (`k <= i - 2` or
/// `k >= i + len`), reversing it if asked.
fn move_chain(path: &mut [u16], i: usize, len: usize, k: usize, reverse: bool) {
    let at = if k >= i + len {
        path[i..=k].rotate_left(len);
        k + 1 - len
    } else {
        path[k + 1..i + len].rotate_right(len);
        k + 1
    };
    if reverse {
        path[at..at + len].reverse();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::geometry::{Cuboid, Point};
    use crate::travel::{Airspace, TravelModel};

    #[test]
    fn move_chain_keeps_a_permutation() {
        let base = [9u16, 0, 1, 2, 3, 4, 5, 10];
        for len in 1..=3 {
            for i in 1..=7 - len {
                for k in (0..=6).filter(|&k| k + 2 <= i || k >= i + len) {
                    for reverse in [false, true] {
                        let mut p = base;
                        move_chain(&mut p, i, len, k, reverse);
                        let mut sorted = p;
                        sorted.sort_unstable();
                        let mut want = base;
                        want.sort_unstable();
                        assert_eq!(sorted, want);
                        assert_eq!((p[0], p[7]), (9, 10));
                        // The chain sits right after the old path[k], in the asked direction.
                        let chain = &base[i..i + len];
                        let x = base[k];
                        let pos = p.iter().position(|&e| e == x).unwrap();
                        let moved = &p[pos + 1..pos + 1 + len];
                        if reverse {
                            assert!(moved.iter().eq(chain.iter().rev()), "{i} {len} {k}");
                        } else {
                            assert_eq!(moved, chain, "{i} {len} {k}");
                        }
                    }
                }
            }
        }
    }

    /// Every move of the neighbourhoods, applied explicitly.
    fn neighbours(path: &[u16]) -> impl Iterator<Item = NodePath> + '_ {
        let n = path.len() - 2;
        let with = |f: &dyn Fn(&mut [u16])| {
            let mut p = NodePath::from_slice(path).unwrap();
            f(&mut p);
            p
        };
        let mut out: std::vec::Vec<NodePath> = std::vec::Vec::new();
        for i in 1..=n {
            for j in i + 1..=n {
                out.push(with(&|p| p[i..=j].reverse()));
                out.push(with(&|p| p.swap(i, j)));
            }
        }
        for len in 1..=3usize.min(n.saturating_sub(1)) {
            for i in 1..=n + 1 - len {
                for k in (0..=n).filter(|&k| k + 2 <= i || k >= i + len) {
                    for reverse in [false, true] {
                        out.push(with(&|p| move_chain(p, i, len, k, reverse)));
                    }
                }
            }
        }
        out.into_iter()
    }

    #[test]
    fn local_search_ends_in_a_local_optimum() {
        let mut seed = 0x1234_5678_9abc_def1u64;
        let obstacles =
            [Cuboid::new(Point::new(40.0, 40.0, 0.0), Point::new(60.0, 60.0, 50.0)).unwrap()];
        let env = Cuboid::new(Point::zeros(), Point::new(100.0, 100.0, 100.0)).unwrap();
        for round in 0..40 {
            let n = 2 + round % 9;
            let mut coord = |hi: f64| (next_random(&mut seed) % 1000) as f64 / 1000.0 * hi;
            let mut targets: Vec<Cuboid, 16> = Vec::new();
            while targets.len() < n {
                let c = Point::new(coord(100.0), coord(100.0), coord(80.0));
                if obstacles[0].inflated(1.0).distance(&c) > 0.0 {
                    let _ =
                        targets.push(Cuboid::new(c.add_scalar(-1.0), c.add_scalar(1.0)).unwrap());
                }
            }
            let goal =
                Cuboid::new(Point::new(0.0, 90.0, 0.0), Point::new(10.0, 100.0, 10.0)).unwrap();
            let problem = SequenceProblem::new(
                TravelModel::new(&Dynamics::paper_evaluation()),
                Airspace::new(&obstacles, env),
                Point::new(90.0, 5.0, 5.0),
                &targets,
                goal,
            )
            .unwrap();
            let legs = Legs {
                problem: &problem,
                cache: None,
            };
            let mut path = nearest_forward(&legs);
            local_search(&legs, &mut path);
            let cost = legs.path_cost(&path);
            for p in neighbours(&path) {
                let c = legs.path_cost(&p);
                assert!(
                    !improves(c, cost),
                    "round {round}: {p:?} {c} < {path:?} {cost}"
                );
            }
        }
    }
}
