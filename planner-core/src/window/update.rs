//! One period's data loaded into a window ([`Window::update`]): the measured state, the
//! objective's data, the targets and obstacles in their slots, unused slots switched off;
//! then the presolve.

use crate::dynamics::State;
use crate::geometry::{Cuboid, HalfSpace};
use crate::reach::reachable_boxes;
use nalgebra::Vector3;

use super::build::Layout;
use super::{PresolveStats, TargetMode, Window, WindowInputs, WindowUpdateError};

impl Layout {
    /// [`Window::reach_tube`].
    pub(super) fn reach_tube(&self, state: &State, out: &mut [Cuboid]) {
        // The envelope less its margin, open down to where the vehicle already is, within the
        // trust region around it.
        let p0 = &state.position_m;
        let inner = self.envelope.shrunk(self.envelope_margin_m);
        let trust = Vector3::new(self.trust_m, self.trust_m, f64::INFINITY);
        let clip = Cuboid {
            min: inner
                .min
                .inf(&p0.sup(&self.envelope.min))
                .sup(&(p0 - trust)),
            max: inner
                .max
                .sup(&p0.inf(&self.envelope.max))
                .inf(&(p0 + trust)),
        };
        reachable_boxes(&self.dynamics, state, &clip, out);
    }
}

impl Window {
    /// Loads one window's data and presolves it: the measured state, the targets, the
    /// obstacles in reach and the aim. Every binary the boxes holding the positions decide is
    /// fixed, every big-M row gets the smallest `M` valid over the boxes, and unused slots
    /// are switched off. The boxes are those reachable from `x_0`, shrunk to what the
    /// required targets' visits allow (see [`reachable`](Self::reachable)).
    pub fn update(&mut self, w: &WindowInputs<'_>) -> Result<PresolveStats, WindowUpdateError> {
        let lay = &self.layout;
        let n = lay.config.steps;
        if w.targets.len() > lay.config.targets {
            return Err(WindowUpdateError::Capacity("targets"));
        }
        if w.obstacles.len() > lay.config.obstacles {
            return Err(WindowUpdateError::Capacity("obstacles"));
        }
        let last = w.targets.len().saturating_sub(1);
        if let Some(k) = (0..last).find(|&k| w.targets[k].mode.is_held()) {
            return Err(WindowUpdateError::HeldNotLast(k));
        }
        if w.aims.is_empty() {
            return Err(WindowUpdateError::NoAim);
        }
        if !w.state.is_finite()
            || !w
                .last_input_n
                .iter()
                .chain(w.aims.iter().flat_map(|a| a.iter()))
                .all(|c| c.is_finite())
        {
            return Err(WindowUpdateError::NotFinite);
        }
        let d = lay.dynamics;
        let miqp = &mut self.miqp;
        let loaded = &mut self.loaded;
        loaded.p0 = w.state.position_m;
        for (k, slot) in loaded.targets.iter_mut().enumerate() {
            *slot = w.targets.get(k).copied();
        }
        for (s, slot) in loaded.obstacles.iter_mut().enumerate() {
            *slot = w.obstacles.get(s).copied();
        }
        lay.reach_tube(&w.state, &mut loaded.forward);

        // Dynamics from x_0, within the input bounds of the period.
        lay.dynamics_rows.set_start(miqp, &w.state)?;
        for u in &lay.u {
            for (i, &var) in u.iter().enumerate() {
                miqp.set_bounds(var, d.input_n.min[i], d.input_n.max[i])?;
            }
        }

        // Objective data: PEP toward the aim, IFP from u_{-1}, cost-to-go of skipped targets.
        let wts = lay.weights;
        let aim = |t: usize| w.aims[(t - 1).min(w.aims.len() - 1)];
        self.offset = wts.path_error * (1..=n).map(|t| aim(t).norm_squared()).sum::<f64>()
            + wts.input_fluctuation * w.last_input_n.norm_squared();
        for t in 1..=n {
            for i in 0..3 {
                miqp.set_linear_cost(lay.p[t][i], -2.0 * wts.path_error * aim(t)[i])?;
            }
        }
        for i in 0..3 {
            let c = -2.0 * wts.input_fluctuation * w.last_input_n[i];
            miqp.set_linear_cost(lay.u[0][i], c)?;
        }
        let to_go = &lay.to_go;
        miqp.set_linear_cost(to_go.tau, wts.time_to_go)?;
        for (i, rows) in to_go.rows.iter().enumerate() {
            for (&row, rhs) in rows.iter().zip(to_go.rhs(&w.to_go, i)) {
                miqp.set_rhs(row, rhs)?;
            }
        }
        // `tau` is at most its largest row over the envelope and velocity bounds: the rows
        // toward + peak at the low corner, those toward - at the high one.
        let low = State {
            position_m: lay.envelope.min,
            velocity_mps: d.velocity_mps.min,
        };
        let high = State {
            position_m: lay.envelope.max,
            velocity_mps: d.velocity_mps.max,
        };
        let tau_max = to_go.of(&low, &w.to_go).max(to_go.of(&high, &w.to_go));
        miqp.set_bounds(to_go.tau, 0.0, tau_max + 1.0)?;

        // Slots: everything free again, unused slots switched off.
        for (steps, obstacle) in lay.obstacles.iter().zip(&loaded.obstacles) {
            for (i, step) in steps.iter().enumerate() {
                for &a in &step.faces {
                    miqp.unfix_binary(a)?;
                }
                if obstacle.is_some() {
                    miqp.set_rhs(step.at_least_one, 1.0)?;
                    continue;
                }
                // Switched off: every row vacuous, every binary zero, no face required.
                for l in 0..6 {
                    for (row, b) in [
                        (step.at_start[l], loaded.forward[i]),
                        (step.at_end[l], loaded.forward[i + 1]),
                    ] {
                        let h = face_half_space(&lay.envelope, l);
                        // Non-negative too, for the step-1 row that holds no position.
                        row.set(miqp, 0.0, neg(&h).max_over(&b).max(0.0) + 1.0)?;
                    }
                    miqp.fix_binary(step.faces[l], false)?;
                }
                miqp.set_rhs(step.at_least_one, 0.0)?;
            }
        }
        for (slot, target) in lay.targets.iter().zip(&loaded.targets) {
            let mode = target.map(|t| t.mode);
            let held = mode.is_some_and(|m| m.is_held());
            let (required, skip_cost, step_cost) = match mode {
                None => (false, 0.0, 0.0),
                Some(
                    TargetMode::Optional {
                        skip_cost,
                        step_cost,
                    }
                    | TargetMode::Hold {
                        skip_cost,
                        step_cost,
                    },
                ) => (false, skip_cost, step_cost),
                Some(TargetMode::Required | TargetMode::Terminal) => (true, 0.0, 0.0),
            };
            // A visit at t costs t step_cost - skip_cost; so does an entry at t, as minus
            // step_cost for each step held, minus skip_cost for holding at N.
            self.offset += skip_cost
                + if held {
                    (n + 1) as f64 * step_cost
                } else {
                    0.0
                };
            for (t, &z) in slot.visits.iter().enumerate() {
                miqp.unfix_binary(z)?;
                // `visits[t]` is the visit (or, held, inside) at step t + 1.
                let cost = match (held, t + 1 == n) {
                    (true, at_end) => -step_cost - if at_end { skip_cost } else { 0.0 },
                    (false, _) => step_cost * (t + 1) as f64 - skip_cost,
                };
                miqp.set_linear_cost(z, cost)?;
                if target.is_none() {
                    for (l, row) in slot.inside[t].iter().enumerate() {
                        let h = face_half_space(&lay.envelope, l);
                        row.set(miqp, 0.0, h.max_over(&loaded.forward[t + 1]) + 1.0)?;
                    }
                    miqp.fix_binary(z, false)?;
                }
            }
            miqp.set_rhs(slot.at_least, if required { -1.0 } else { 0.0 })?;
            miqp.set_rhs(slot.at_most_once, if held { n as f64 } else { 1.0 })?;
            for &row in &slot.monotone {
                miqp.set_rhs(row, if held { 0.0 } else { 1.0 })?;
            }
            if let Some((order, timing)) = slot.after_previous {
                // Held: visited_k is z_N, and the entry is at N + 1 - sum_t z_t, so the
                // timing row is sum_t t z_{t,k-1} + sum_t z_t <= N + 1.
                for (t, &z) in slot.visits.iter().enumerate() {
                    let (in_order, in_timing) = match held {
                        true => (f64::from(u8::from(t + 1 == n)), 1.0),
                        false => (1.0, (n - t - 1) as f64),
                    };
                    miqp.set_coefficient(order, z, in_order)?;
                    miqp.set_coefficient(timing, z, in_timing)?;
                }
                // An empty slot leaves the row sum_t t z_{t,k-1} <= rhs: vacuous even after a
                // held slot, whose sum is at most N (N + 1) / 2.
                let rhs = match (held, target.is_some()) {
                    (true, _) => n + 1,
                    (false, true) => n,
                    (false, false) => n * (n + 1) / 2,
                };
                miqp.set_rhs(timing, rhs as f64)?;
            }
        }

        let in_reach = lay.presolve(loaded, &mut self.root, miqp)?;
        let binaries = lay.binaries().count();
        let free = lay
            .binaries()
            .filter(|&z| miqp.bounds(z).is_ok_and(|(lo, hi)| lo < hi))
            .count();
        self.stats = PresolveStats {
            binaries,
            free_binaries: free,
            obstacles_in_reach: in_reach,
        };
        Ok(self.stats)
    }
}

/// The half-space `-alpha' p >= -b` of the other side of `h`.
fn neg(h: &HalfSpace) -> HalfSpace {
    HalfSpace {
        normal: -h.normal,
        offset: -h.offset,
    }
}

/// Half-space `l` of a cuboid (the normals are all that matter for switched-off rows).
fn face_half_space(c: &Cuboid, l: usize) -> HalfSpace {
    c.half_spaces()[l]
}
