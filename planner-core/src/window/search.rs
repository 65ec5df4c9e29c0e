//! A window as branch-and-bound's [`Structure`]: the node presolve, the branching (visits
//! halved over time, then faces in time order) and the geometric rounding (see the
//! [module docs](super)).

use crate::bnb::Structure;
use crate::geometry::Point;
use crate::miqp::{Miqp, VarId};

use super::Window;

impl Window {
    /// Branching priorities: the visits first, target by target in visit order and each in
    /// time order, then the faces in time order (a face of step `t` gets `N + 1 - t`). Fixing
    /// a visit lets the node presolve confine every position to what the visit allows (see
    /// [`Structure`]), which settles most faces; among the faces, the plan's first steps
    /// (where the boxes are small and the relaxation tight) come before its last. Meant for
    /// [`BranchAndBound::solve_with`] with the window; the plain search does better with
    /// earlier steps' visits and faces interleaved.
    ///
    /// [`BranchAndBound::solve_with`]: crate::bnb::BranchAndBound::solve_with
    pub fn branch_priorities(&self) -> impl Iterator<Item = (VarId, u32)> + '_ {
        let n = self.layout.config.steps as u32;
        let faces = self.layout.obstacles.iter().flat_map(move |steps| {
            steps
                .iter()
                .enumerate()
                .flat_map(move |(i, st)| st.faces.iter().map(move |&a| (a, n - i as u32)))
        });
        let slots = self.layout.targets.len() as u32;
        let visits = self
            .layout
            .targets
            .iter()
            .enumerate()
            .flat_map(move |(k, slot)| {
                let base = (slots - k as u32) * (n + 1);
                slot.visits
                    .iter()
                    .enumerate()
                    .map(move |(i, &z)| (z, base + (n - i as u32)))
            });
        faces.chain(visits)
    }
}

impl Structure for Window {
    const PRESOLVES_NODES: bool = true;
    const UP_FIRST: bool = true;

    /// The window's presolve ([`Window::update`]) again, with the node's fixings taken as
    /// given.
    fn presolve_node(&mut self, node: &mut Miqp) -> bool {
        self.layout
            .presolve(&self.loaded, &mut self.node, node)
            .is_ok()
    }

    /// The visits of the first target the relaxation has not settled (in visit order, as in
    /// [`Window::branch_priorities`]), split in halves over time, the earlier half first:
    /// a child allowing only a range of visit steps lets the node presolve confine the
    /// positions to it, so binary search over the visit step replaces trying one step after
    /// the other (the anchor window at N = 20: 9 nodes instead of 21).
    fn branch_group(&mut self, node: &Miqp, x: &[f64], group: &mut Vec<VarId>) -> Option<usize> {
        self.visit_group(node, x, group)
    }

    /// Keeps the relaxation's states and inputs and chooses binaries to match, within the
    /// node's fixings: per obstacle and step, the face both ends of the segment lie furthest
    /// beyond; per target, in order, the first step at or after the previous target's where
    /// the position is inside it. An optional target the path misses is skipped, and so are
    /// the targets after it; a target that must be visited and is missed gets the step where
    /// the path comes nearest, and so does a segment beyond no face: that candidate is not
    /// feasible, but its binaries are a good guess for the polish.
    fn round(&mut self, node: &Miqp, x: &[f64], out: &mut [f64]) -> bool {
        let n = self.layout.config.steps;
        out.copy_from_slice(x);
        let position = |t: usize| {
            if t == 0 {
                self.loaded.p0
            } else {
                let ids = &self.layout.p[t];
                Point::new(x[ids[0].index()], x[ids[1].index()], x[ids[2].index()])
            }
        };
        let bounds = |v: VarId| node.bounds(v).unwrap_or((0.0, 0.0));
        for (steps, obstacle) in self.layout.obstacles.iter().zip(&self.loaded.obstacles) {
            let Some(obstacle) = obstacle else {
                continue;
            };
            // The face sequence of least violation (metres the segment ends lie on the wrong
            // side) in which consecutive faces are never opposite: p_t ends one segment and
            // starts the next, and cannot be beyond two opposite faces.
            let hs = obstacle.half_spaces();
            let mut cost = [0.0_f64; 6];
            let mut from = [[0u8; 6]; crate::limits::MAX_WINDOW_STEPS];
            for (i, step) in steps.iter().enumerate() {
                let (a, b) = (position(i), position(i + 1));
                let on = step.faces.iter().position(|&f| bounds(f).0 > 0.5);
                let mut next = [f64::INFINITY; 6];
                for (l, &face) in step.faces.iter().enumerate() {
                    if on.is_some_and(|o| o != l) || bounds(face).1 < 0.5 {
                        continue;
                    }
                    let wrong = (-hs[l].excess(&a)).max(0.0) + (-hs[l].excess(&b)).max(0.0);
                    let (best, via) = if i == 0 {
                        (0.0, 0)
                    } else {
                        (0..6)
                            .filter(|&m| m != opposite(l))
                            .map(|m| (cost[m], m))
                            .min_by(|p, q| p.0.total_cmp(&q.0))
                            .expect("five faces")
                    };
                    next[l] = best + wrong;
                    from[i][l] = via as u8;
                }
                cost = next;
            }
            let last = (0..6).min_by(|&l, &m| cost[l].total_cmp(&cost[m]));
            let Some(mut l) = last.filter(|&l| cost[l].is_finite()) else {
                return false;
            };
            for i in (0..steps.len()).rev() {
                for (m, &face) in steps[i].faces.iter().enumerate() {
                    out[face.index()] = f64::from(u8::from(m == l));
                }
                l = usize::from(from[i][l]);
            }
        }
        // Targets up to the last one required (or fixed on) must be visited: in order.
        let slots = &self.layout.targets;
        let last_must = (0..slots.len()).rev().find(|&k| {
            let required = self.loaded.targets[k].is_some_and(|t| !t.mode.is_optional());
            required || slots[k].visits.iter().any(|&z| bounds(z).0 > 0.5)
        });
        let mut earliest = Some(1);
        for (k, (slot, target)) in slots.iter().zip(&self.loaded.targets).enumerate() {
            for z in &slot.visits {
                out[z.index()] = 0.0;
            }
            let Some(target) = target else {
                continue;
            };
            let Some(first) = earliest else {
                continue;
            };
            let allowed = |t: &usize| bounds(slot.visits[*t - 1]).1 > 0.5;
            let region = target.region.inflated(ROUNDING_SLACK_M);
            let fixed_on = (1..=n).find(|&t| bounds(slot.visits[t - 1]).0 > 0.5);
            let held = target.mode.is_held();
            let in_at = |t: usize| allowed(&t) && region.contains_closed(&position(t));
            // Held: the first step from which the relaxation stays inside.
            let inside = (first..=n).find(|&t| match held {
                true => (t..=n).all(in_at),
                false => in_at(t),
            });
            let nearest = || {
                (first..=n).filter(allowed).min_by(|&s, &t| {
                    let (ds, dt) = (region.distance(&position(s)), region.distance(&position(t)));
                    ds.total_cmp(&dt)
                })
            };
            let must = last_must.is_some_and(|last| k <= last);
            let visit = match (fixed_on, inside) {
                (Some(t), _) => Some(t),
                (None, Some(t)) => Some(t),
                (None, None) if must => nearest(),
                (None, None) => None,
            };
            match visit {
                Some(t) => {
                    for z in &slot.visits[t - 1..if held { n } else { t }] {
                        out[z.index()] = 1.0;
                    }
                    earliest = Some(t);
                }
                None if must => return false,
                None => earliest = None,
            }
        }
        true
    }
}

impl Window {
    /// See [`Structure::branch_group`]: the free visits of the first target whose visits the
    /// relaxation leaves fractional, and the split in halves; only up to the first optional
    /// target.
    fn visit_group(&self, node: &Miqp, x: &[f64], group: &mut Vec<VarId>) -> Option<usize> {
        for (slot, target) in self.layout.targets.iter().zip(&self.loaded.targets) {
            let Some(target) = target else {
                break;
            };
            // An optional target may go unvisited in both halves: plain branching is better.
            if target.mode.is_optional() {
                break;
            }
            group.clear();
            let (mut settled, mut fractional) = (false, false);
            for &z in &slot.visits {
                let (lo, hi) = node.bounds(z).unwrap_or((0.0, 0.0));
                if lo == hi {
                    settled |= lo > 0.5;
                    continue;
                }
                let v = x[z.index()];
                fractional |= (v - v.round()).abs() > 1e-6;
                group.push(z);
            }
            if settled || !fractional {
                continue;
            }
            if group.len() < 2 {
                group.clear();
                return None;
            }
            // Halves: the earlier ones first.
            return Some(group.len() / 2);
        }
        group.clear();
        None
    }
}

/// How far a relaxation's position may lie on the wrong side of a target's boundary for
/// [`Window`]'s rounding to count it inside (well within branch-and-bound's feasibility
/// tolerance).
const ROUNDING_SLACK_M: f64 = 1e-7;

/// The face opposite face `l` (in the order of [`FaceDir::ALL`](crate::geometry::FaceDir::ALL): west, east, south, north,
/// bottom, top).
fn opposite(l: usize) -> usize {
    l ^ 1
}
