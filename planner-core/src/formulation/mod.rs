//! The rows of Program P2 that a rolling-horizon window and the whole-horizon reference
//! share, written once:
//!
//! - here, the state and input variables and the dynamics of eq `agent_dynamics`;
//! - [`faces`], the big-M rows over the faces of a cuboid: inside a region (eqs S_1, S_2 and
//!   G_1, G_2) and outside an obstacle (eqs O_1, O_2);
//! - [`objective`], the objective `w1 PEP + w2 IFP` (eqs `PEP`, `IFP`, `SAR_objective`): its
//!   quadratic rows, and its value recomputed from a plan.
//!
//! [`crate::window`] and [`crate::reference`] each add what is theirs (the window's targets,
//! time to go and data that change every period; the reference's zone choice and goal window)
//! on top of these.

pub mod faces;
pub mod objective;

pub use objective::{add_input_fluctuation, add_path_error, path_and_input_penalties};

use nalgebra::Vector3;

use crate::dynamics::{Dynamics, State};
use crate::miqp::{Miqp, MiqpBuilder, MiqpError, RowId, VarId, VarSpec};

/// Three continuous variables `{name}x_t`, `{name}y_t`, `{name}z_t` within `[lo, hi]`.
pub fn vec3(
    b: &mut MiqpBuilder,
    name: &str,
    t: usize,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
) -> [VarId; 3] {
    [0, 1, 2].map(|i| {
        b.add_var(
            VarSpec::continuous(lo[i], hi[i]).named(format!("{name}{}_{t}", ["x", "y", "z"][i])),
        )
    })
}

/// The variables of a horizon of `n` steps: `u_0 .. u_{n-1}` within the input bounds,
/// `p_1 .. p_n` within `envelope`, `v_1 .. v_n` within the velocity bounds (`x_0` is data:
/// index 0 of `p` and `v` is unused).
#[derive(Debug, Clone)]
pub struct StateVars {
    /// `p_t`, `t = 0..=n`.
    pub p: Vec<[VarId; 3]>,
    /// `v_t`, `t = 0..=n`.
    pub v: Vec<[VarId; 3]>,
    /// `u_t`, `t = 0..n`.
    pub u: Vec<[VarId; 3]>,
}

impl StateVars {
    /// Adds the variables of `n` steps of `d` in `envelope` (the inputs first, then each
    /// step's position and velocity). `terminal_rest` bounds `v_n` to zero.
    pub fn add(
        b: &mut MiqpBuilder,
        d: &Dynamics,
        envelope: &crate::geometry::Cuboid,
        n: usize,
        terminal_rest: bool,
    ) -> Self {
        let zero = [VarId(0); 3];
        let u = (0..n)
            .map(|t| vec3(b, "u", t, d.input_n.min, d.input_n.max))
            .collect();
        let (mut p, mut v) = (vec![zero; n + 1], vec![zero; n + 1]);
        for t in 1..=n {
            p[t] = vec3(b, "p", t, envelope.min, envelope.max);
            let (lo, hi) = if terminal_rest && t == n {
                (Vector3::zeros(), Vector3::zeros())
            } else {
                (d.velocity_mps.min, d.velocity_mps.max)
            };
            v[t] = vec3(b, "v", t, lo, hi);
        }
        Self { p, v, u }
    }

    /// Steps `n`.
    pub fn steps(&self) -> usize {
        self.u.len()
    }
}

/// The rows of eq `agent_dynamics` over a horizon, per axis:
/// `p_t - p_{t-1} - a v_{t-1} - b u_{t-1} = -b u_g` and
/// `v_t - (1 - eta) v_{t-1} - dT/m u_{t-1} = -dT/m u_g` ([`Dynamics::position_row`]). At
/// `t = 1` the `x_0` terms are data on the right-hand side ([`DynamicsRows::set_start`]).
#[derive(Debug, Clone, Copy)]
pub struct DynamicsRows {
    dynamics: Dynamics,
    /// The rows of `x_1`: position, then velocity, per axis.
    first_pos: [RowId; 3],
    first_vel: [RowId; 3],
}

impl DynamicsRows {
    /// Adds the rows of `vars` for `d`, starting from `x0`.
    pub fn add(b: &mut MiqpBuilder, d: &Dynamics, vars: &StateVars, x0: &State) -> Self {
        let row = d.position_row();
        let (a, bf) = (row.velocity_s, row.force_s2_per_kg);
        let gain = d.dt_s / d.mass_kg;
        let ug = d.gravity_force_n();
        let (pos0, vel0) = first_rhs(d, x0);
        let (p, v, u) = (&vars.p, &vars.v, &vars.u);
        // The paper's rows have no input term in position (b = 0): none is written.
        let force_term = |t: usize, i: usize| (bf != 0.0).then_some((u[t][i], -bf));
        let first_pos = [0, 1, 2].map(|i| {
            let terms: heapless::Vec<(VarId, f64), 2> = [Some((p[1][i], 1.0)), force_term(0, i)]
                .into_iter()
                .flatten()
                .collect();
            b.add_eq(&terms, pos0[i])
        });
        let first_vel = [0, 1, 2].map(|i| b.add_eq(&[(v[1][i], 1.0), (u[0][i], -gain)], vel0[i]));
        for t in 2..=vars.steps() {
            for i in 0..3 {
                let terms: heapless::Vec<(VarId, f64), 4> = [
                    Some((p[t][i], 1.0)),
                    Some((p[t - 1][i], -1.0)),
                    Some((v[t - 1][i], -a)),
                    force_term(t - 1, i),
                ]
                .into_iter()
                .flatten()
                .collect();
                b.add_eq(&terms, -bf * ug[i]);
                b.add_eq(
                    &[
                        (v[t][i], 1.0),
                        (v[t - 1][i], -(1.0 - d.drag)),
                        (u[t - 1][i], -gain),
                    ],
                    -gain * ug[i],
                );
            }
        }
        Self {
            dynamics: *d,
            first_pos,
            first_vel,
        }
    }

    /// Moves the start of the horizon to `x0` (right-hand sides only: no allocation).
    pub fn set_start(&self, miqp: &mut Miqp, x0: &State) -> Result<(), MiqpError> {
        let (pos, vel) = first_rhs(&self.dynamics, x0);
        for i in 0..3 {
            miqp.set_rhs(self.first_pos[i], pos[i])?;
            miqp.set_rhs(self.first_vel[i], vel[i])?;
        }
        Ok(())
    }
}

/// The right-hand sides of the `x_1` rows from `x0`: `p_0 + a v_0 - b u_g` and
/// `(1 - eta) v_0 - dT/m u_g`.
fn first_rhs(d: &Dynamics, x0: &State) -> (Vector3<f64>, Vector3<f64>) {
    let row = d.position_row();
    let ug = d.gravity_force_n();
    let gain = d.dt_s / d.mass_kg;
    (
        x0.position_m + x0.velocity_mps * row.velocity_s - ug * row.force_s2_per_kg,
        x0.velocity_mps * (1.0 - d.drag) - ug * gain,
    )
}
