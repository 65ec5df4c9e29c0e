//! Solutions of P2: read from a solution vector ([`P2Solution`]), written into one from a
//! trajectory ([`P2::point_of_inputs`]), and what a search found ([`ReferenceOutcome`]).

use core::time::Duration;

use nalgebra::Vector3;

use crate::bnb::{Outcome, Status};
use crate::dynamics::State;
use crate::formulation::path_and_input_penalties;
use crate::geometry::{Cuboid, FaceDir, Point};
use crate::miqp::VarId;
use crate::zones::ZoneIndex;

use super::P2;

impl P2 {
    /// Reads a solution vector of [`miqp`](Self::miqp).
    pub fn read_solution(&self, x: &[f64]) -> P2Solution {
        let n = self.config.horizon_steps;
        let at = |ids: &[VarId; 3]| {
            Vector3::new(x[ids[0].index()], x[ids[1].index()], x[ids[2].index()])
        };
        let mut states = vec![self.x0];
        for t in 1..=n {
            states.push(State {
                position_m: at(&self.p[t]),
                velocity_mps: at(&self.v[t]),
            });
        }
        let inputs_n: Vec<Vector3<f64>> = self.u.iter().map(at).collect();
        let on = |v: &VarId| x[v.index()] > 0.5;
        let mut zones = Vec::new();
        let mut visits = Vec::new();
        for z in self.zones.iter().filter(|z| on(&z.select)) {
            zones.push((z.object, z.zone));
            for (c, cube) in z.cubes.iter().enumerate() {
                for (i, v) in cube.visit.iter().enumerate() {
                    if on(v) {
                        visits.push(Visit {
                            object: z.object,
                            zone: z.zone,
                            cube: c,
                            face: cube.face,
                            region: cube.region,
                            step: i + 1,
                        });
                    }
                }
            }
        }
        visits.sort_by_key(|v| (v.step, v.cube));
        let goal_steps = (1..=n).filter(|&t| on(&self.goal_visit[t - 1])).collect();
        let (pep, ifp) = path_and_input_penalties(&states, &inputs_n, &self.goal_point);
        P2Solution {
            states,
            inputs_n,
            zones,
            visits,
            goal_steps,
            path_error: pep,
            input_fluctuation: ifp,
            objective: self.weights.0 * pep + self.weights.1 * ifp,
        }
    }

    /// The variables of a solution to P2 from a trajectory: the states the inputs give from
    /// `x_0` by eq `agent_dynamics` and the binaries they satisfy (every cube of zone
    /// `zones[o]` per object visited at the first step inside it, the goal at the first step
    /// of the window inside it, per solid and step the faces beyond which it lies). A point
    /// for [`solve`](Self::solve)'s incumbent; branch-and-bound checks it.
    pub fn point_of_inputs(&self, inputs_n: &[Vector3<f64>], zones: &[ZoneIndex]) -> Vec<f64> {
        let mut x = vec![0.0; self.miqp.num_vars()];
        let mut s = self.x0;
        let mut states = vec![s];
        for (t, ut) in self.u.iter().enumerate() {
            let u = inputs_n
                .get(t)
                .copied()
                .unwrap_or_else(|| self.dynamics.hover_input_n());
            s = self.dynamics.step(&s, &u);
            states.push(s);
            for i in 0..3 {
                x[ut[i].index()] = u[i];
                x[self.p[t + 1][i].index()] = s.position_m[i];
                x[self.v[t + 1][i].index()] = s.velocity_mps[i];
            }
        }
        let inside = |r: &Cuboid, p: &Point| r.inflated(1e-9).contains_closed(p);
        for z in &self.zones {
            let chosen = zones.get(z.object) == Some(&z.zone);
            x[z.select.index()] = f64::from(u8::from(chosen));
            for c in &z.cubes {
                for (i, hs) in c.faces.iter().enumerate() {
                    let pt = &states[i + 1].position_m;
                    for (l, h) in c.region.half_spaces().iter().enumerate() {
                        x[hs[l].index()] = f64::from(u8::from(h.excess(pt) <= 0.0));
                    }
                }
                if chosen {
                    if let Some(i) =
                        (0..c.visit.len()).find(|&i| inside(&c.region, &states[i + 1].position_m))
                    {
                        x[c.visit[i].index()] = 1.0;
                    }
                }
            }
        }
        let (tau, last) = self.config.goal_window;
        for t in 1..=self.config.horizon_steps {
            let pt = &states[t].position_m;
            for (l, h) in self.goal_region.half_spaces().iter().enumerate() {
                x[self.goal_faces[t - 1][l].index()] = f64::from(u8::from(h.excess(pt) <= 0.0));
            }
        }
        if let Some(t) = (tau..=last).find(|&t| inside(&self.goal_region, &states[t].position_m)) {
            x[self.goal_visit[t - 1].index()] = 1.0;
        }
        for so in &self.solids {
            for (i, e) in so.eps.iter().enumerate() {
                for (l, h) in so.solid.half_spaces().iter().enumerate() {
                    let beyond = h.excess(&states[i + 1].position_m) >= 0.0;
                    x[e[l].index()] = f64::from(u8::from(!beyond));
                }
            }
        }
        x
    }
}

/// A visit of an interior cube in a P2 solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Visit {
    /// The object of interest.
    pub object: usize,
    /// The zone.
    pub zone: ZoneIndex,
    /// The cube's position among the zone's visitable cubes.
    pub cube: usize,
    /// The face the cube searches.
    pub face: FaceDir,
    /// The interior region.
    pub region: Cuboid,
    /// The step `t` at which `ztilde_{tci} = 1`.
    pub step: usize,
}

/// A solution of P2, read from its variables.
#[derive(Debug, Clone, PartialEq)]
pub struct P2Solution {
    /// `x_0..x_T`.
    pub states: Vec<State>,
    /// `u_0..u_{T-1}`, newtons.
    pub inputs_n: Vec<Vector3<f64>>,
    /// The selected zone per object: `(object, zone)`.
    pub zones: Vec<(usize, ZoneIndex)>,
    /// Every cube visit (`ztilde = 1`), by step.
    pub visits: Vec<Visit>,
    /// The steps with `ytilde_t = 1`.
    pub goal_steps: Vec<usize>,
    /// PEP recomputed from the states.
    pub path_error: f64,
    /// IFP recomputed from the inputs.
    pub input_fluctuation: f64,
    /// `w1 PEP + w2 IFP`.
    pub objective: f64,
}

/// What one [`P2::solve`] found.
#[derive(Debug, Clone)]
pub struct ReferenceOutcome {
    /// The search's outcome; `None` when the root presolve proved P2 infeasible.
    pub outcome: Option<Outcome>,
    /// The best solution found.
    pub solution: Option<P2Solution>,
    /// Wall time, presolve included.
    pub elapsed: Duration,
}

impl ReferenceOutcome {
    /// The horizon's status.
    pub fn horizon_status(&self) -> HorizonStatus {
        match &self.outcome {
            None => HorizonStatus::InfeasibleByPresolve,
            Some(o) => match o.status {
                Status::Infeasible => HorizonStatus::Infeasible,
                _ if o.solution().is_some() => HorizonStatus::Feasible,
                _ => HorizonStatus::Unsettled,
            },
        }
    }
}

/// How one horizon of the yardstick's search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum HorizonStatus {
    /// The root presolve (reachable boxes) proved it infeasible.
    InfeasibleByPresolve,
    /// Branch-and-bound proved it infeasible.
    Infeasible,
    /// A feasible plan was found.
    Feasible,
    /// Neither within the node budget.
    Unsettled,
}
