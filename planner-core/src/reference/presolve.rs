//! The presolve of P2, at the root ([`P2::presolve`]) and at every node of the search: the
//! boxes holding the positions, the bounds, big-M values and fixings they give (see the
//! [module docs](super)).

use nalgebra::Vector3;

use crate::formulation::faces;
use crate::geometry::Cuboid;
use crate::miqp::{Miqp, MiqpError, VarId};
use crate::reach::{confine_to_visit, step_bounds, sweep};

use super::{CubeVars, RegionRef, P2};

impl P2 {
    /// The root presolve (see the [module docs](super)) applied to [`miqp`](Self::miqp):
    /// bounds, binaries and big-M values tightened. False when it proves P2 infeasible (the
    /// problem is then left partly tightened).
    pub fn presolve(&mut self) -> bool {
        let mut boxes = self.forward.clone();
        let mut miqp = self.miqp.clone();
        let ok = self.presolve_into(&mut miqp, &mut boxes);
        self.miqp = miqp;
        self.free_binaries = self
            .miqp
            .binaries()
            .filter(|&j| self.miqp.bounds(VarId(j)).is_ok_and(|(lo, hi)| lo < hi))
            .count();
        ok
    }

    /// The presolve of `miqp` (this problem's structure with some binaries fixed), using
    /// `boxes` as scratch; false if it proves no feasible point.
    pub(super) fn presolve_into(&self, miqp: &mut Miqp, boxes: &mut [Cuboid]) -> bool {
        self.presolve_checked(miqp, boxes).unwrap_or(false)
    }

    /// [`presolve_into`](Self::presolve_into), with the problem's structural errors.
    fn presolve_checked(&self, m: &mut Miqp, boxes: &mut [Cuboid]) -> Result<bool, MiqpError> {
        let n = self.config.horizon_steps;
        let (tau, last) = self.config.goal_window;
        let step = step_bounds(&self.dynamics);
        boxes.copy_from_slice(&self.forward);

        // Zone selection, S_5 and S_6: exactly one zone of probability >= Q per object.
        for (o, &q) in self.q.iter().enumerate() {
            let mut open = Vec::new();
            let mut chosen = None;
            for z in self.zones.iter().filter(|z| z.object == o) {
                if z.blocked || z.p_detect < q {
                    if !force(m, z.select, false)? {
                        return Ok(false);
                    }
                } else {
                    match fixing(m, z.select) {
                        Some(true) => chosen = Some(z.select),
                        Some(false) => {}
                        None => open.push(z.select),
                    }
                }
            }
            if let Some(c) = chosen {
                for z in self.zones.iter().filter(|z| z.object == o && z.select != c) {
                    if !force(m, z.select, false)? {
                        return Ok(false);
                    }
                }
            } else if open.is_empty() || (open.len() == 1 && !force(m, open[0], true)?) {
                return Ok(false);
            }
        }

        // The boxes: the goal in its window, every cube of a selected zone in its steps.
        let goal = self.goal_ref();
        let must: Vec<RegionRef<'_>> = self
            .zones
            .iter()
            .filter(|z| fixing(m, z.select) == Some(true))
            .flat_map(|z| z.cubes.iter())
            .map(CubeVars::region_ref)
            .collect();
        for _ in 0..3 {
            if !confine(m, boxes, &goal, tau, last, &step) {
                return Ok(false);
            }
            for r in &must {
                if !confine(m, boxes, r, 1, n, &step) {
                    return Ok(false);
                }
            }
            if !sweep(boxes, &step) {
                return Ok(false);
            }
        }

        for t in 1..=n {
            for i in 0..3 {
                m.set_bounds(self.p[t][i], boxes[t].min[i], boxes[t].max[i])?;
            }
        }
        // Cubes: unselected zones off; what the boxes decide; the smallest M.
        for z in &self.zones {
            let off = fixing(m, z.select) == Some(false);
            for c in &z.cubes {
                if !settle_region(m, boxes, &c.region_ref(), 1, if off { 0 } else { n })? {
                    return Ok(false);
                }
            }
        }
        for r in &must {
            // A cube with one possible visit step is visited then.
            let possible: Vec<VarId> = r
                .visit
                .iter()
                .copied()
                .filter(|&v| fixing(m, v) != Some(false))
                .collect();
            if possible.is_empty() {
                return Ok(false);
            }
            if possible.len() == 1 && !force_visit(m, r, possible[0])? {
                return Ok(false);
            }
        }
        if !settle_region(m, boxes, &goal, tau, last)? {
            return Ok(false);
        }
        if let [only] = goal
            .visit
            .iter()
            .copied()
            .filter(|&v| fixing(m, v) != Some(false))
            .collect::<Vec<_>>()[..]
        {
            if !force_visit(m, &goal, only)? {
                return Ok(false);
            }
        }

        // Obstacles.
        for s in &self.solids {
            let hs = s.solid.half_spaces();
            for t in 1..=n {
                let bx = &boxes[t];
                let e = &s.eps[t - 1];
                let mut clear = None;
                for l in 0..6 {
                    let h = &hs[l];
                    s.rows[t - 1][l].set_m(m, -faces::outside_m(h, bx))?;
                    if h.max_over(bx) < h.offset - 1e-9 && !force(m, e[l], true)? {
                        return Ok(false);
                    }
                    if h.min_over(bx) >= h.offset && fixing(m, e[l]).is_none() {
                        clear = Some(l);
                    }
                }
                if let Some(l) = clear {
                    m.fix_binary(e[l], false)?;
                }
                if e.iter().all(|&x| fixing(m, x) == Some(true)) {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }
}

/// The binary's fixing in `m`, if it is fixed.
pub(super) fn fixing(m: &Miqp, v: VarId) -> Option<bool> {
    match m.bounds(v) {
        Ok((lo, hi)) if lo == hi => Some(hi > 0.5),
        _ => None,
    }
}

/// Fixes `v` to `value`; false if it is fixed the other way.
fn force(m: &mut Miqp, v: VarId, value: bool) -> Result<bool, MiqpError> {
    match fixing(m, v) {
        Some(f) => Ok(f == value),
        None => m.fix_binary(v, value).map(|()| true),
    }
}

/// A visit fixed on, with its six face binaries.
fn force_visit(m: &mut Miqp, r: &RegionRef<'_>, v: VarId) -> Result<bool, MiqpError> {
    let Some(i) = r.visit.iter().position(|&x| x == v) else {
        return Ok(false);
    };
    if !force(m, v, true)? {
        return Ok(false);
    }
    for &f in &r.faces[i] {
        if !force(m, f, true)? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Whether box `b` meets region `r` (closed, within rounding).
fn meets(b: &Cuboid, r: &Cuboid) -> bool {
    (0..3).all(|i| b.min[i] <= r.max[i] + 1e-9 && b.max[i] >= r.min[i] - 1e-9)
}

/// Shrinks the boxes to a visit of `r` at a step of `first..=last` its binaries and the boxes
/// allow (to each visit fixed on, if there is one); false if none is possible.
fn confine(
    m: &Miqp,
    boxes: &mut [Cuboid],
    r: &RegionRef<'_>,
    first: usize,
    last: usize,
    step: &(Vector3<f64>, Vector3<f64>),
) -> bool {
    let fixed_on: Vec<usize> = (first..=last)
        .filter(|&t| fixing(m, r.visit[t - 1]) == Some(true))
        .collect();
    if !fixed_on.is_empty() {
        return fixed_on
            .iter()
            .all(|&t| confine_to_visit(boxes, r.region, t, t, step));
    }
    let possible =
        |t: &usize| fixing(m, r.visit[*t - 1]) != Some(false) && meets(&boxes[*t], r.region);
    let lo = (first..=last).find(possible);
    let hi = (first..=last).rev().find(possible);
    match (lo, hi) {
        (Some(lo), Some(hi)) => confine_to_visit(boxes, r.region, lo, hi, step),
        _ => false,
    }
}

/// Per step: visits outside `first..=last` or out of the box fixed off (they appear in no
/// binding row), faces the box lies wholly beyond fixed off, a visit's faces fixed with it,
/// and the smallest `M` of each S_1 / G_1 row. False on a contradiction.
fn settle_region(
    m: &mut Miqp,
    boxes: &[Cuboid],
    r: &RegionRef<'_>,
    first: usize,
    last: usize,
) -> Result<bool, MiqpError> {
    let hs = r.region.half_spaces();
    for (i, bx) in boxes.iter().enumerate().skip(1) {
        let t = i;
        let (z, faces, rows) = (r.visit[t - 1], &r.faces[t - 1], &r.rows[t - 1]);
        for l in 0..6 {
            let h = &hs[l];
            let big_m = h.max_over(bx).max(h.offset);
            rows[l].set(m, big_m - h.offset, big_m)?;
            if h.min_over(bx) > h.offset + 1e-9 && !force(m, faces[l], false)? {
                return Ok(false);
            }
        }
        let allowed = (first..=last).contains(&t) && meets(bx, r.region);
        if !allowed && !force(m, z, false)? {
            return Ok(false);
        }
        if faces.iter().any(|&f| fixing(m, f) == Some(false)) && !force(m, z, false)? {
            return Ok(false);
        }
        match fixing(m, z) {
            Some(true) => {
                for &f in faces {
                    if !force(m, f, true)? {
                        return Ok(false);
                    }
                }
            }
            Some(false) => {
                for &f in faces {
                    if fixing(m, f).is_none() {
                        m.fix_binary(f, false)?;
                    }
                }
            }
            None => {}
        }
    }
    Ok(true)
}
