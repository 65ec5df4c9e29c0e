//! Branch-and-bound on P2 ([`P2::solve`]), with P2 as the search's [`Structure`]: the node
//! presolve, the visit steps of one cube halved, and the rounding (see the
//! [module docs](super)).

use nalgebra::Vector3;

use crate::bnb::{BnbSettings, BranchAndBound, Clock, Limits, StdClock, Structure};
use crate::geometry::Cuboid;
use crate::miqp::{Miqp, VarId};

use super::presolve::fixing;
use super::{CubeVars, ReferenceError, ReferenceOutcome, RegionRef, P2};

impl P2 {
    /// Branch-and-bound on P2 (after [`presolve`](Self::presolve), which it runs if the
    /// problem has not been presolved), from an optional incumbent.
    pub fn solve(
        &mut self,
        settings: BnbSettings,
        limits: &Limits,
        incumbent: Option<&[f64]>,
    ) -> Result<ReferenceOutcome, ReferenceError> {
        let clock = StdClock::new();
        if !self.presolve() {
            return Ok(ReferenceOutcome {
                outcome: None,
                solution: None,
                elapsed: clock.now(),
            });
        }
        let mut bnb = BranchAndBound::new(&self.miqp, settings)?;
        for (var, priority) in self.branch_priorities() {
            bnb.set_branch_priority(var, priority)?;
        }
        let mut search = Search {
            p2: self,
            boxes: self.forward.clone(),
        };
        let outcome = bnb
            .solve_with(incumbent, &clock, limits, &mut search)
            .clone();
        let solution = outcome.solution().map(|x| self.read_solution(x));
        Ok(ReferenceOutcome {
            outcome: Some(outcome),
            solution,
            elapsed: clock.now(),
        })
    }

    /// Branching priorities after the visit groups: zone selection, the goal's visits, then
    /// the obstacle faces in time order.
    fn branch_priorities(&self) -> Vec<(VarId, u32)> {
        let n = self.config.horizon_steps as u32;
        let mut out: Vec<(VarId, u32)> = self.zones.iter().map(|z| (z.select, 3 * n + 3)).collect();
        out.extend(self.goal_visit.iter().map(|&y| (y, 2 * n + 2)));
        for s in &self.solids {
            for (i, e) in s.eps.iter().enumerate() {
                out.extend(e.iter().map(|&x| (x, n - i as u32)));
            }
        }
        out
    }
}

/// P2 as a [`Structure`] for branch-and-bound.
struct Search<'a> {
    p2: &'a P2,
    boxes: Vec<Cuboid>,
}

impl Structure for Search<'_> {
    const PRESOLVES_NODES: bool = true;
    const UP_FIRST: bool = true;

    fn presolve_node(&mut self, node: &mut Miqp) -> bool {
        self.p2.presolve_into(node, &mut self.boxes)
    }

    fn branch_group(&mut self, node: &Miqp, _x: &[f64], group: &mut Vec<VarId>) -> Option<usize> {
        // The cube of a selected zone with no visit fixed on whose first possible visit is
        // earliest.
        let mut best: Option<(usize, &CubeVars)> = None;
        for z in self
            .p2
            .zones
            .iter()
            .filter(|z| fixing(node, z.select) == Some(true))
        {
            for c in &z.cubes {
                if c.visit.iter().any(|&v| fixing(node, v) == Some(true)) {
                    continue;
                }
                let Some(first) = c.visit.iter().position(|&v| fixing(node, v).is_none()) else {
                    continue;
                };
                if best.is_none_or(|(f, _)| first < f) {
                    best = Some((first, c));
                }
            }
        }
        let (_, cube) = best?;
        group.extend(
            cube.visit
                .iter()
                .copied()
                .filter(|&v| fixing(node, v).is_none()),
        );
        (group.len() >= 2).then_some(group.len() / 2)
    }

    fn round(&mut self, node: &Miqp, x: &[f64], out: &mut [f64]) -> bool {
        out.copy_from_slice(x);
        let p2 = self.p2;
        let n = p2.config.horizon_steps;
        let pos = |t: usize| {
            Vector3::new(
                x[p2.p[t][0].index()],
                x[p2.p[t][1].index()],
                x[p2.p[t][2].index()],
            )
        };
        let tol = 1e-7;
        let mut ok = true;
        // A region's binaries: faces the position is inside, a visit where it is inside all.
        let region = |out: &mut [f64], r: &RegionRef<'_>, allowed: &dyn Fn(usize) -> bool| {
            let hs = r.region.half_spaces();
            let mut any = false;
            for t in 1..=n {
                let pt = pos(t);
                let mut all = true;
                for l in 0..6 {
                    let f = r.faces[t - 1][l];
                    let inside = hs[l].excess(&pt) <= tol;
                    let v = fixing(node, f).unwrap_or(inside);
                    out[f.index()] = f64::from(u8::from(v));
                    all &= v;
                }
                let z = r.visit[t - 1];
                let v = fixing(node, z).unwrap_or(all && allowed(t)) && all;
                out[z.index()] = f64::from(u8::from(v));
                any |= v && allowed(t);
            }
            any
        };
        let (tau, last) = p2.config.goal_window;
        let goal = p2.goal_ref();
        ok &= region(out, &goal, &|t| (tau..=last).contains(&t));
        for (o, &q) in p2.q.iter().enumerate() {
            let mut chosen: Option<VarId> = None;
            for z in p2.zones.iter().filter(|z| z.object == o) {
                let mut complete = true;
                for c in &z.cubes {
                    complete &= region(out, &c.region_ref(), &|_| true);
                }
                let eligible =
                    !z.blocked && z.p_detect >= q && fixing(node, z.select) != Some(false);
                if complete
                    && eligible
                    && (chosen.is_none() || fixing(node, z.select) == Some(true))
                {
                    chosen = Some(z.select);
                }
            }
            for z in p2.zones.iter().filter(|z| z.object == o) {
                let v = fixing(node, z.select).unwrap_or(chosen == Some(z.select));
                out[z.select.index()] = f64::from(u8::from(v));
            }
            ok &= chosen.is_some();
        }
        for s in &p2.solids {
            let hs = s.solid.half_spaces();
            for t in 1..=n {
                let pt = pos(t);
                let mut clear = false;
                for l in 0..6 {
                    let e = s.eps[t - 1][l];
                    let beyond = hs[l].excess(&pt) >= -tol;
                    let v = fixing(node, e).unwrap_or(!beyond);
                    out[e.index()] = f64::from(u8::from(v));
                    clear |= !v;
                }
                ok &= clear;
            }
        }
        ok
    }
}
