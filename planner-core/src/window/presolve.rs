//! The presolve of a window, at the root ([`Window::update`]) and at every node of the search
//! ([`Structure::presolve_node`]): the boxes holding the positions, from what is reachable and
//! what the visits allow, and the bounds, big-M values and fixings they give (see the
//! [module docs](super)).
//!
//! [`Window::update`]: super::Window::update
//! [`Structure::presolve_node`]: crate::bnb::Structure::presolve_node

use crate::formulation::faces;
use crate::geometry::{Cuboid, HalfSpace};
use crate::miqp::{Miqp, VarId};
use crate::reach::{confine_to_visit, step_bounds, sweep};

use super::build::Layout;
use super::{Derived, Loaded, TargetMode, WindowUpdateError};

impl Layout {
    /// The presolve, taking the binaries `miqp` has fixed as given (none at the root of a
    /// window, the branching decisions at a node):
    ///
    /// 1. the boxes start as those reachable from `x_0`; a face fixed on confines both ends of
    ///    its step beyond it;
    /// 2. a visit of target `k` is possible at step `t` when its binary is not fixed off and
    ///    `B_t` meets the region (the goal only at step `N`; a visit fixed on is the only
    ///    one); target `k + 1` comes at least `delta_k` steps after target `k`
    ///    ([`steps_between`](Self::steps_between)), and a required `k + 1` leaves room for
    ///    `k` before it;
    /// 3. the boxes shrink to the positions from which every target that must be visited
    ///    (required, fixed on, or before one of those: targets are visited in order) can be
    ///    in its window, and to each other's reach at `v_max dT` per step; steps 2 and 3 run
    ///    twice, since tighter boxes narrow the windows;
    /// 4. the positions get the boxes as bounds, every big-M row the smallest `M` valid over
    ///    them; faces no point of a step's boxes lies beyond are fixed off, a face every point
    ///    lies beyond is fixed on (unless the step has one on already), visits outside their
    ///    window are fixed off.
    ///
    /// Everything derived holds for every feasible point with the given fixings, so the
    /// optimum over them is unchanged. Returns the obstacle slots that constrain some step;
    /// an error when the fixings (or the data) leave no feasible point.
    pub(super) fn presolve(
        &self,
        loaded: &Loaded,
        derived: &mut Derived,
        miqp: &mut Miqp,
    ) -> Result<usize, WindowUpdateError> {
        let n = self.config.steps;
        let boxes = &mut derived.boxes;
        boxes.copy_from_slice(&loaded.forward);
        let bounds = |miqp: &Miqp, v: VarId| miqp.bounds(v).unwrap_or((0.0, 1.0));

        // 1. Faces fixed on.
        for (s, (steps, obstacle)) in self.obstacles.iter().zip(&loaded.obstacles).enumerate() {
            let Some(obstacle) = obstacle else {
                continue;
            };
            let hs = obstacle.half_spaces();
            for (i, step) in steps.iter().enumerate() {
                let on = step.faces.iter().position(|&a| bounds(miqp, a).0 > 0.5);
                let Some(l) = on else {
                    continue;
                };
                let start_ok = if i == 0 {
                    hs[l].excess(&loaded.p0) >= 0.0
                } else {
                    beyond(&mut boxes[i], &hs[l])
                };
                if !start_ok || !beyond(&mut boxes[i + 1], &hs[l]) {
                    return Err(WindowUpdateError::Blocked(s, i + 1));
                }
            }
        }

        // 2 and 3. Visit windows and boxes.
        let step = step_bounds(&self.dynamics);
        let targets = &loaded.targets;
        let slots = targets.iter().take_while(|t| t.is_some()).count();
        let target = |k: usize| targets[k].as_ref().expect("a loaded slot");
        let must = &mut derived.must[..slots];
        for k in (0..slots).rev() {
            let fixed_on = self.targets[k]
                .visits
                .iter()
                .any(|&z| bounds(miqp, z).0 > 0.5);
            let later = must.get(k + 1).copied().unwrap_or(false);
            must[k] = later || fixed_on || !target(k).mode.is_optional();
        }
        let windows = &mut derived.windows;
        windows.iter_mut().for_each(|w| *w = None);
        for round in 0..2 {
            for (k, window) in windows.iter_mut().enumerate().take(slots) {
                let region = &target(k).region;
                let terminal = target(k).mode == TargetMode::Terminal;
                let held = target(k).mode.is_held();
                let visits = &self.targets[k].visits;
                let meets = |t: usize| {
                    let b = &boxes[t];
                    b.meets(region) && bounds(miqp, visits[t - 1]).1 > 0.5
                };
                // The steps of a visit; held, of an entry, inside at every step from it on.
                let allowed = |t: &usize| match held {
                    true => (*t..=n).all(meets),
                    false => meets(*t) && (!terminal || *t == n),
                };
                let on = (1..=n).find(|&t| bounds(miqp, visits[t - 1]).0 > 0.5);
                let found = match (on, held) {
                    (Some(t), false) => allowed(&t).then_some((t, t)),
                    // Inside at t: entered by then.
                    (Some(t), true) => (1..=t).find(allowed).map(|e| (e, t)),
                    (None, _) => (1..=n).find(allowed).zip((1..=n).rev().find(allowed)),
                };
                *window = match (round, *window, found) {
                    (0, _, found) => found,
                    (_, Some((e, l)), Some((e2, l2))) => {
                        let (e, l) = (e.max(e2), l.min(l2));
                        (e <= l).then_some((e, l))
                    }
                    _ => None,
                };
            }
            for k in 1..slots {
                let delta = self.steps_between(&target(k - 1).region, &target(k).region);
                windows[k] = match (windows[k - 1], windows[k]) {
                    (Some((e0, _)), Some((e1, l1))) => {
                        let e = e1.max(e0 + delta);
                        (e <= l1).then_some((e, l1))
                    }
                    // Visited only after the previous one, which cannot be.
                    _ => None,
                };
            }
            for k in (0..slots.saturating_sub(1)).rev() {
                if !must[k + 1] {
                    continue;
                }
                let delta = self.steps_between(&target(k).region, &target(k + 1).region);
                windows[k] = match (windows[k], windows[k + 1]) {
                    (Some((e0, l0)), Some((_, l1))) => {
                        let l = l0.min(l1.saturating_sub(delta));
                        (e0 <= l).then_some((e0, l))
                    }
                    _ => None,
                };
            }
            for k in 0..slots {
                if !must[k] {
                    continue;
                }
                let Some((first, last)) = windows[k] else {
                    return Err(WindowUpdateError::TargetOutOfReach(k));
                };
                if !confine_to_visit(boxes, &target(k).region, first, last, &step) {
                    return Err(WindowUpdateError::TargetOutOfReach(k));
                }
                // Held: entered by `last`, so inside at every step from it on.
                if target(k).mode.is_held() {
                    for t in last..=n {
                        if !confine_to_visit(boxes, &target(k).region, t, t, &step) {
                            return Err(WindowUpdateError::TargetOutOfReach(k));
                        }
                    }
                }
            }
            if !sweep(boxes, &step) {
                return Err(WindowUpdateError::TargetOutOfReach(0));
            }
        }

        // 4. Bounds, big-M values and fixings.
        for (p, b) in self.p.iter().zip(boxes.iter()).skip(1) {
            for (i, &var) in p.iter().enumerate() {
                miqp.set_bounds(var, b.min[i], b.max[i])?;
            }
        }
        let mut in_reach = 0;
        for (s, (steps, obstacle)) in self.obstacles.iter().zip(&loaded.obstacles).enumerate() {
            let Some(obstacle) = obstacle else {
                continue;
            };
            let hs = obstacle.half_spaces();
            let mut constrains = false;
            for (i, step) in steps.iter().enumerate() {
                let t = i + 1;
                let mut usable = [false; 6];
                let mut free_face = None;
                for (l, h) in hs.iter().enumerate() {
                    // Outside across face l: alpha' p >= b, i.e. -alpha' p + M a <= M - b.
                    let (start_ok, start_always) = if t == 1 {
                        let ok = h.excess(&loaded.p0) >= 0.0;
                        (ok, ok)
                    } else {
                        let b = &boxes[t - 1];
                        (h.max_over(b) >= h.offset, h.min_over(b) >= h.offset)
                    };
                    let end = &boxes[t];
                    let (end_ok, end_always) =
                        (h.max_over(end) >= h.offset, h.min_over(end) >= h.offset);
                    usable[l] = start_ok && end_ok;
                    if start_always && end_always && free_face.is_none() {
                        free_face = Some(l);
                    }
                    if t == 1 {
                        // p_0 is data: the row is 0 a <= 0 (the face is usable or fixed off).
                        step.at_start[l].set(miqp, 0.0, 0.0)?;
                    } else {
                        let m = faces::outside_m(h, &boxes[t - 1]);
                        step.at_start[l].set(miqp, m, m - h.offset)?;
                    }
                    let m = faces::outside_m(h, end);
                    step.at_end[l].set(miqp, m, m - h.offset)?;
                }
                let on = step.faces.iter().position(|&a| bounds(miqp, a).0 > 0.5);
                match (on, free_face) {
                    (Some(l), _) if !usable[l] => return Err(WindowUpdateError::Blocked(s, t)),
                    (Some(_), _) => {}
                    (None, Some(f)) => {
                        for (l, &a) in step.faces.iter().enumerate() {
                            miqp.fix_binary(a, l == f)?;
                        }
                    }
                    (None, None) => {
                        let mut any = false;
                        for (&a, &ok) in step.faces.iter().zip(&usable) {
                            if !ok {
                                miqp.fix_binary(a, false)?;
                            }
                            any |= ok && bounds(miqp, a).1 > 0.5;
                        }
                        if !any {
                            return Err(WindowUpdateError::Blocked(s, t));
                        }
                        constrains = true;
                    }
                }
            }
            in_reach += usize::from(constrains);
        }
        for (k, slot) in self.targets.iter().enumerate().take(slots) {
            let region = &target(k).region;
            let hs = region.half_spaces();
            for (i, &z) in slot.visits.iter().enumerate() {
                let t = i + 1;
                for (row, h) in slot.inside[i].iter().zip(&hs) {
                    // Inside across face l: alpha' p + M z <= b + M.
                    let m = (h.max_over(&boxes[t]) - h.offset).max(0.0);
                    row.set(miqp, m, h.offset + m)?;
                }
                // Held: z_t = 1 once entered, at any step from the earliest entry on.
                let held = target(k).mode.is_held();
                let inside =
                    windows[k].is_some_and(|(first, last)| t >= first && (held || t <= last));
                if !inside {
                    if bounds(miqp, z).0 > 0.5 {
                        return Err(WindowUpdateError::TargetOutOfReach(k));
                    }
                    miqp.fix_binary(z, false)?;
                }
            }
            if must[k] && windows[k].is_none() {
                return Err(WindowUpdateError::TargetOutOfReach(k));
            }
        }
        Ok(in_reach)
    }

    /// The fewest steps between a visit of region `a` and one of region `b`: positions move
    /// by at most `v_max dT` per step on each axis.
    fn steps_between(&self, a: &Cuboid, b: &Cuboid) -> usize {
        let v = &self.dynamics.velocity_mps;
        let steps = (0..3)
            .map(|i| {
                let gap = (b.min[i] - a.max[i]).max(a.min[i] - b.max[i]).max(0.0);
                let speed = v.max[i].abs().max(v.min[i].abs()) * self.dynamics.dt_s;
                gap / speed
            })
            .fold(0.0, f64::max);
        // A gap of exactly k steps at full speed is reachable in k steps.
        (steps - 1e-9).ceil().max(0.0) as usize
    }
}

/// Shrinks `b` to the points beyond face `h` (`alpha' p >= b` for an axis normal); false if
/// none is.
fn beyond(b: &mut Cuboid, h: &HalfSpace) -> bool {
    for i in 0..3 {
        if h.normal[i] > 0.5 {
            b.min[i] = b.min[i].max(h.offset);
        } else if h.normal[i] < -0.5 {
            b.max[i] = b.max[i].min(-h.offset);
        }
    }
    (0..3).all(|i| b.min[i] <= b.max[i] + 1e-9)
}
