//! Reachable position boxes of the point-mass model (eq `agent_dynamics`).
//!
//! Each axis evolves on its own, so interval arithmetic on `(p, v)` per axis gives a box that
//! contains every position reachable after `k` steps under the input and velocity bounds.
//! The window presolve uses these boxes to fix binaries the bounds already decide and to give
//! every big-M row the smallest `M` that keeps it valid.

use crate::dynamics::{Dynamics, State};
use crate::geometry::Cuboid;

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
    for (k, b) in out.iter_mut().enumerate() {
        if k > 0 {
            p_lo += v_lo * dynamics.dt_s;
            p_hi += v_hi * dynamics.dt_s;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Bounds3;
    use nalgebra::Vector3;

    fn paper() -> Dynamics {
        Dynamics {
            mass_kg: 3.35,
            drag: 0.2,
            dt_s: 1.0,
            input_n: Bounds3 {
                min: Vector3::new(-35.0, -35.0, -10.0),
                max: Vector3::new(35.0, 35.0, 35.0),
            },
            velocity_mps: Bounds3::symmetric(15.0),
        }
    }

    #[test]
    fn random_input_sequences_stay_inside_the_boxes() {
        let d = paper();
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
