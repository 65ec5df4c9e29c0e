//! Reachable position boxes of the point-mass model (eq `agent_dynamics`).
//!
//! Each axis evolves on its own, so interval arithmetic on `(p, v)` per axis gives a box that
//! contains every position reachable after `k` steps under the input and velocity bounds.
//! The window presolve uses these boxes to fix binaries the bounds already decide and to give
//! every big-M row the smallest `M` that keeps it valid.

use crate::dynamics::{Dynamics, State};
use crate::geometry::Cuboid;
use nalgebra::Vector3;

/// Boxes `B_0 .. B_n` with `p_k` in `B_k` for every admissible input sequence, clipped to
/// `envelope`; `B_0` is the point `x0`. Writes `out.len()` boxes.
pub fn reachable_boxes(dynamics: &Dynamics, x0: &State, envelope: &Cuboid, out: &mut [Cuboid]) {
    let mut p_lo = x0.position_m;
    let mut p_hi = x0.position_m;
    let mut v_lo = x0.velocity_mps;
    let mut v_hi = x0.velocity_mps;
    let gain = dynamics.dt_s / dynamics.mass_kg;
    let ug = dynamics.gravity_force_n();
    let decay = 1.0 - dynamics.drag;
    // p' = p + a v + b (u - u_g), with a, b >= 0: monotone in v and u.
    let row = dynamics.position_row();
    let (a, bf) = (row.velocity_s, row.force_s2_per_kg);
    for (k, b) in out.iter_mut().enumerate() {
        if k > 0 {
            p_lo += v_lo * a + (dynamics.input_n.min - ug) * bf;
            p_hi += v_hi * a + (dynamics.input_n.max - ug) * bf;
            p_lo = p_lo.sup(&envelope.min);
            p_hi = p_hi.inf(&envelope.max);
            let lo = v_lo * decay + (dynamics.input_n.min - ug) * gain;
            let hi = v_hi * decay + (dynamics.input_n.max - ug) * gain;
            v_lo = dynamics.velocity_mps.clamp(&lo);
            v_hi = dynamics.velocity_mps.clamp(&hi);
        }
        *b = Cuboid {
            min: p_lo,
            max: p_hi.sup(&p_lo),
        };
    }
}

/// Per-step displacement bounds `p_{t+1} - p_t in [lo, hi]` for `t >= 1`: `dT` times the
/// velocity bounds. Under either position row the displacement is `dT` times a convex
/// combination of `v_t` and `v_{t+1}` (the paper's: `v_t` alone; the exact one:
/// `(a - b m (1 - eta) / dT) v_t + (b m / dT) v_{t+1}`, weights that sum to 1), both within
/// the bounds for `t >= 1` (`v_0` is data, so `B_0` and `B_1` are never shrunk).
pub fn step_bounds(dynamics: &Dynamics) -> (Vector3<f64>, Vector3<f64>) {
    (
        dynamics.velocity_mps.min * dynamics.dt_s,
        dynamics.velocity_mps.max * dynamics.dt_s,
    )
}

/// Shrinks `boxes[1..]` to the positions from which a visit of `region` at some step `s` in
/// `first..=last` is possible (and that a visit at such a step makes possible), moving by at
/// most `step` per step. False if some box becomes empty: no such visit exists.
pub fn confine_to_visit(
    boxes: &mut [Cuboid],
    region: &Cuboid,
    first: usize,
    last: usize,
    step: &(Vector3<f64>, Vector3<f64>),
) -> bool {
    let (lo, hi) = step;
    for (t, b) in boxes.iter_mut().enumerate().skip(1) {
        // The hull over s of region + (t - s) [lo, hi] (t > s) or region - (s - t) [lo, hi].
        let mut min = Vector3::repeat(f64::INFINITY);
        let mut max = Vector3::repeat(f64::NEG_INFINITY);
        for s in first..=last {
            let (a, c) = if t >= s {
                let k = (t - s) as f64;
                (region.min + lo * k, region.max + hi * k)
            } else {
                let k = (s - t) as f64;
                (region.min - hi * k, region.max - lo * k)
            };
            min = min.inf(&a);
            max = max.sup(&c);
        }
        if !shrink(b, &min, &max) {
            return false;
        }
    }
    true
}

/// Makes consecutive boxes `B_1..B_n` consistent with the displacement bounds, forward then
/// backward. False if some box becomes empty.
pub fn sweep(boxes: &mut [Cuboid], step: &(Vector3<f64>, Vector3<f64>)) -> bool {
    let (lo, hi) = step;
    for t in 1..boxes.len().saturating_sub(1) {
        let (min, max) = (boxes[t].min + lo, boxes[t].max + hi);
        if !shrink(&mut boxes[t + 1], &min, &max) {
            return false;
        }
    }
    for t in (1..boxes.len().saturating_sub(1)).rev() {
        let (min, max) = (boxes[t + 1].min - hi, boxes[t + 1].max - lo);
        if !shrink(&mut boxes[t], &min, &max) {
            return false;
        }
    }
    true
}

/// `b` intersected with `[min, max]`; false (leaving `b` unchanged) when that is empty beyond
/// rounding.
fn shrink(b: &mut Cuboid, min: &Vector3<f64>, max: &Vector3<f64>) -> bool {
    let (new_min, new_max) = (b.min.sup(min), b.max.inf(max));
    if (0..3).any(|i| new_min[i] > new_max[i] + 1e-9) {
        return false;
    }
    b.min = new_min;
    b.max = new_max.sup(&new_min);
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Discretisation;

    #[test]
    fn random_input_sequences_stay_inside_the_boxes() {
        for discretisation in [Discretisation::PaperEuler, Discretisation::Exact] {
            stay_inside(&Dynamics {
                discretisation,
                ..Dynamics::paper_evaluation()
            });
        }
    }

    fn stay_inside(d: &Dynamics) {
        let d = *d;
        let world = Cuboid::new(Vector3::repeat(-1e4), Vector3::repeat(1e4)).unwrap();
        let x0 = State {
            position_m: Vector3::new(10.0, 20.0, 30.0),
            velocity_mps: Vector3::new(3.0, -2.0, 1.0),
        };
        let mut boxes = [world; 16];
        reachable_boxes(&d, &x0, &world, &mut boxes);
        // A deterministic spread of extreme and interior input sequences.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % 1000) as f64 / 999.0
        };
        for _ in 0..500 {
            let mut x = x0;
            for b in boxes.iter().skip(1) {
                let f = Vector3::new(next(), next(), next());
                let u = d.input_n.min + (d.input_n.max - d.input_n.min).component_mul(&f);
                x = d.step(&x, &u);
                x.velocity_mps = d.velocity_mps.clamp(&x.velocity_mps);
                assert!(
                    b.inflated(1e-9).contains_closed(&x.position_m),
                    "{x:?} {b:?}"
                );
            }
        }
        // Full thrust reaches the box's edge: the box is not needlessly loose.
        let mut x = x0;
        for _ in 1..16 {
            x = d.step(&x, &d.input_n.max);
            x.velocity_mps = d.velocity_mps.clamp(&x.velocity_mps);
        }
        assert!((x.position_m - boxes[15].max).norm() < 1e-9);
    }
}
