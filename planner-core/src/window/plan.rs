//! A window's plan ([`WindowPlan`]): read from a solution vector, and written into one as the
//! search's incumbent.

use nalgebra::Vector3;

use crate::dynamics::{Dynamics, State};
use crate::miqp::VarId;

use super::{Window, WindowConfig, WindowInputs};

/// A window's plan: states `x_0..x_N`, inputs `u_0..u_{N-1}`, and the step at which each
/// target slot is visited. Its storage is made once, for the window's steps and slots.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowPlan {
    /// `x_0 .. x_N`.
    pub states: Vec<State>,
    /// `u_0 .. u_{N-1}`, newtons.
    pub inputs_n: Vec<Vector3<f64>>,
    /// Per target slot, the step `t` in `1..=N` at which it is visited.
    pub visits: Vec<Option<usize>>,
}

impl WindowPlan {
    /// Storage for plans of `config`.
    pub fn with_capacity(config: WindowConfig) -> Self {
        Self {
            states: vec![State::at_rest(Vector3::zeros()); config.steps + 1],
            inputs_n: vec![Vector3::zeros(); config.steps],
            visits: vec![None; config.targets],
        }
    }

    /// The plan shifted by one step: `x_1..x_N` then the terminal state held with the hover
    /// input (the window ends at rest, so holding it stays feasible), visits one step earlier
    /// (a visit at step 1 is now behind). This is the incumbent the next window starts from.
    pub fn shift(&mut self, dynamics: &Dynamics) {
        self.states.rotate_left(1);
        self.inputs_n.rotate_left(1);
        let n = self.inputs_n.len();
        self.inputs_n[n - 1] = dynamics.hover_input_n();
        let last = self.states[n - 1];
        self.states[n] = dynamics.step(&last, &self.inputs_n[n - 1]);
        for v in &mut self.visits {
            *v = v.and_then(|t| t.checked_sub(1)).filter(|&t| t >= 1);
        }
    }
}

impl Window {
    /// Reads a solution vector of [`miqp`](Self::miqp) into `plan`, with `x_0` the
    /// window's measured state.
    pub fn read_plan(&self, x: &[f64], x0: &State, plan: &mut WindowPlan) {
        let n = self.layout.config.steps;
        let at = |ids: &[VarId; 3]| {
            Vector3::new(x[ids[0].index()], x[ids[1].index()], x[ids[2].index()])
        };
        plan.states[0] = *x0;
        for t in 1..=n {
            plan.states[t] = State {
                position_m: at(&self.layout.p[t]),
                velocity_mps: at(&self.layout.v[t]),
            };
        }
        for t in 0..n {
            plan.inputs_n[t] = at(&self.layout.u[t]);
        }
        // A plan may have more slots than this window (a horizon's windows differ in their
        // slots): those are empty.
        let mut slots = self.layout.targets.iter();
        for visit in &mut plan.visits {
            *visit = slots.next().and_then(|slot| {
                let step = slot.visits.iter().position(|z| x[z.index()] > 0.5);
                step.map(|i| i + 1)
            });
        }
    }

    /// The solution vector of a plan's inputs, with the states they give from the window's
    /// measured state by eq `agent_dynamics` (so the dynamics rows hold exactly) and binaries
    /// chosen to match: for each obstacle and step a face both ends lie beyond (one the
    /// presolve left usable), for each target the first step the path is inside it. `plan`'s
    /// states are overwritten with the rolled-out ones. `None` when no such choice exists (the
    /// path collides or misses a required visit); a vector returned may still break a bound,
    /// which branch-and-bound checks.
    pub fn point_of_plan(
        &self,
        plan: &mut WindowPlan,
        inputs: &WindowInputs<'_>,
        out: &mut [f64],
    ) -> Option<()> {
        let n = self.layout.config.steps;
        out.iter_mut().for_each(|x| *x = 0.0);
        plan.states[0] = inputs.state;
        for t in 0..n {
            plan.states[t + 1] = self
                .layout
                .dynamics
                .step(&plan.states[t], &plan.inputs_n[t]);
            for i in 0..3 {
                out[self.layout.u[t][i].index()] = plan.inputs_n[t][i];
                out[self.layout.p[t + 1][i].index()] = plan.states[t + 1].position_m[i];
                out[self.layout.v[t + 1][i].index()] = plan.states[t + 1].velocity_mps[i];
            }
        }
        for (s, steps) in self.layout.obstacles.iter().enumerate() {
            let Some(obstacle) = inputs.obstacles.get(s) else {
                continue;
            };
            let hs = obstacle.half_spaces();
            for (t, step) in steps.iter().enumerate() {
                let (a, b) = (&plan.states[t].position_m, &plan.states[t + 1].position_m);
                let fixed_on = step
                    .faces
                    .iter()
                    .position(|f| self.miqp.bounds(*f).is_ok_and(|(lo, _)| lo > 0.5));
                let choice = fixed_on.or_else(|| {
                    (0..6).find(|&l| {
                        let free = self
                            .miqp
                            .bounds(step.faces[l])
                            .is_ok_and(|(_, hi)| hi > 0.5);
                        free && hs[l].excess(a) >= 0.0 && hs[l].excess(b) >= 0.0
                    })
                })?;
                out[step.faces[choice].index()] = 1.0;
            }
        }
        out[self.layout.to_go.tau.index()] = self
            .layout
            .to_go
            .of(&plan.states[self.layout.to_go.step], &inputs.to_go);
        // Each target at the first step, no earlier than the previous target's, where the plan
        // is inside it (held: from which it stays inside) and the presolve allows a visit.
        let mut earliest = 1;
        for (slot, target) in self.layout.targets.iter().zip(inputs.targets) {
            let free = |t: usize| {
                self.miqp
                    .bounds(slot.visits[t - 1])
                    .is_ok_and(|(_, hi)| hi > 0.5)
            };
            let inside = |t: usize| target.region.contains_closed(&plan.states[t].position_m);
            let held = target.mode.is_held();
            let visit = (earliest..=n).find(|&t| match held {
                true => (t..=n).all(|s| free(s) && inside(s)),
                false => free(t) && inside(t),
            });
            match visit {
                Some(t) => {
                    for z in &slot.visits[t - 1..if held { n } else { t }] {
                        out[z.index()] = 1.0;
                    }
                    earliest = t;
                }
                None if target.mode.is_optional() => earliest = n + 1,
                None => return None,
            }
        }
        Some(())
    }
}
