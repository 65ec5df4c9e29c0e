//! The objective of Program P2, `w1 PEP + w2 IFP` (eqs `PEP`, `IFP`, `SAR_objective`): its
//! quadratic rows, written once for the window and the reference, and its value recomputed
//! from a plan's states and inputs (what the rehearsal and the reference report).

use nalgebra::Vector3;

use crate::dynamics::State;
use crate::geometry::Point;
use crate::miqp::MiqpBuilder;

use super::StateVars;

/// The quadratic part of the path error of eq `PEP`, `w1 sum_{t=1}^{n} |p_t|^2` (the linear
/// part toward the aim point, `-2 w1 c' p_t`, and the constant `w1 n |c|^2` are the caller's:
/// data in a window, fixed in the reference).
pub fn add_path_error(b: &mut MiqpBuilder, vars: &StateVars, w1: f64) {
    for pt in &vars.p[1..] {
        for &x in pt {
            b.add_quadratic_cost(x, x, w1);
        }
    }
}

/// The input fluctuation of eq `IFP`, `w2 sum_t |u_t - u_{t-1}|^2` over `t = 1..n-1`, and
/// with `from_previous` over `t = 0` too (the quadratic `w2 |u_0|^2` of `|u_0 - u_{-1}|^2`; its
/// linear part `-2 w2 u_{-1}' u_0` is the caller's data).
pub fn add_input_fluctuation(b: &mut MiqpBuilder, vars: &StateVars, w2: f64, from_previous: bool) {
    let u = &vars.u;
    if from_previous {
        for &x in &u[0] {
            b.add_quadratic_cost(x, x, w2);
        }
    }
    for pair in u.windows(2) {
        for (&c, &a) in pair[0].iter().zip(&pair[1]) {
            b.add_quadratic_cost(a, a, w2);
            b.add_quadratic_cost(c, c, w2);
            b.add_quadratic_cost(a, c, -2.0 * w2);
        }
    }
}

/// PEP (eq `PEP`, `t = 1..T`) and IFP (eq `IFP`, `t = 1..T-1`) of a plan, recomputed from its
/// states `x_0..x_T` and inputs `u_0..u_{T-1}`.
pub fn path_and_input_penalties(
    states: &[State],
    inputs_n: &[Vector3<f64>],
    goal: &Point,
) -> (f64, f64) {
    let pep = states
        .iter()
        .skip(1)
        .map(|s| (s.position_m - goal).norm_squared())
        .sum();
    let ifp = inputs_n
        .windows(2)
        .map(|w| (w[1] - w[0]).norm_squared())
        .sum();
    (pep, ifp)
}
