//! P2 built from a mission (see the [module docs](super)): the variables and dynamics of
//! [`crate::formulation`], the 3D search task (eqs S_1..S_6), obstacle avoidance (eqs O_1,
//! O_2), the goal region (eqs G_1..G_3) and the objective, every big-M over the world box.

use crate::formulation::faces::{self, FaceRow};
use crate::formulation::{add_input_fluctuation, add_path_error, DynamicsRows, StateVars};
use crate::geometry::FaceDir;
use crate::miqp::{MiqpBuilder, VarId, VarSpec};
use crate::mission::Mission;
use crate::reach::reachable_boxes;

use super::{CubeVars, P2Config, ReferenceError, SolidVars, ZoneScope, ZoneVars, P2};

impl P2 {
    /// Builds P2 of `mission` for `config` (see the [module docs](super)).
    pub fn new(mission: &Mission, config: P2Config) -> Result<Self, ReferenceError> {
        let n = config.horizon_steps;
        let (tau, last) = config.goal_window;
        if n == 0 || tau == 0 || tau > last || last > n {
            return Err(ReferenceError::Horizon);
        }
        let d = mission.dynamics;
        let env = mission.envelope;
        let world = mission.world;
        let mut b = MiqpBuilder::new();
        let vars = StateVars::add(&mut b, &d, &env, n, false);
        // Dynamics, eq agent_dynamics, from x_0.
        let x0 = mission.start;
        DynamicsRows::add(&mut b, &d, &vars, &x0);

        // Objective: w1 sum_{t=1}^T |p_t - x_goal|^2 + w2 sum_{t=1}^{T-1} |u_t - u_{t-1}|^2.
        let (w1, w2) = (
            mission.weights.path_error,
            mission.weights.input_fluctuation,
        );
        let goal_point = mission.goal.region.center();
        add_path_error(&mut b, &vars, w1);
        for pt in &vars.p[1..] {
            for (i, &x) in pt.iter().enumerate() {
                b.add_linear_cost(x, -2.0 * w1 * goal_point[i]);
            }
        }
        add_input_fluctuation(&mut b, &vars, w2, false);
        let StateVars { p, v, u } = vars;
        let offset = w1 * n as f64 * goal_point.norm_squared();

        // The 3D search task, eqs S_1..S_6.
        let mut zones = Vec::new();
        let mut q = Vec::new();
        for (o, object) in mission.objects.iter().enumerate() {
            q.push(object.q);
            let mut selects = Vec::new();
            for zone in mission.zones(object).iter() {
                let blocked = !zone.is_visitable();
                let eligible = !blocked && zone.p_guaranteed >= object.q;
                if config.zones == ZoneScope::Eligible && !eligible {
                    continue;
                }
                let i = usize::from(zone.index.0);
                let select = b.add_var(VarSpec::binary().named(format!("zs{o}_{i}")));
                selects.push((select, zone.p_guaranteed));
                if blocked {
                    b.add_le(&[(select, 1.0)], 0.0);
                }
                let mut cubes = Vec::new();
                for (c, cube) in zone.cubes.iter().enumerate() {
                    let Some(region) = cube.interior else {
                        continue;
                    };
                    let mut visit = Vec::with_capacity(n);
                    let mut faces = Vec::with_capacity(n);
                    let mut rows = Vec::with_capacity(n);
                    for t in 1..=n {
                        let (zc, zf, inside) = faces::add_visit(
                            &mut b,
                            &region,
                            &world,
                            &p[t],
                            &format!("zf{o}_{i}_{c}_{t}"),
                            format!("zc{o}_{i}_{c}_{t}"),
                        );
                        rows.push(inside);
                        visit.push(zc);
                        faces.push(zf);
                    }
                    // S_3: -sum_t ztilde + zhat <= 0.
                    let mut s3: Vec<(VarId, f64)> = visit.iter().map(|&z| (z, -1.0)).collect();
                    s3.push((select, 1.0));
                    b.add_le(&s3, 0.0);
                    cubes.push(CubeVars {
                        face: cube.face,
                        region,
                        visit,
                        faces,
                        rows,
                    });
                }
                // S_4: -sum_t sum_c ztilde + |Z| zhat <= 0.
                let mut s4: Vec<(VarId, f64)> = cubes
                    .iter()
                    .flat_map(|c| c.visit.iter().map(|&z| (z, -1.0)))
                    .collect();
                s4.push((select, cubes.len() as f64));
                b.add_le(&s4, 0.0);
                zones.push(ZoneVars {
                    object: o,
                    zone: zone.index,
                    p_detect: zone.p_guaranteed,
                    blocked,
                    select,
                    cubes,
                });
            }
            // S_5: -sum_i zhat_i p_i <= -Q; S_6: sum_i zhat_i <= 1.
            let s5: Vec<(VarId, f64)> = selects.iter().map(|&(s, pd)| (s, -pd)).collect();
            let s6: Vec<(VarId, f64)> = selects.iter().map(|&(s, _)| (s, 1.0)).collect();
            if s5.is_empty() {
                // No zone at all: S_5 reads 0 <= -Q, infeasible; kept as a row on u_0.
                b.add_le(&[(u[0][0], 0.0)], -object.q);
            } else {
                b.add_le(&s5, -object.q);
                b.add_le(&s6, 1.0);
            }
        }

        // Obstacle avoidance, eqs O_1, O_2: -alpha' p - M eps <= -b, sum_l eps <= L - 1.
        let mut solids = Vec::new();
        for (s, solid) in mission.inflated_solids().into_iter().enumerate() {
            let hs = solid.half_spaces();
            let mut eps = Vec::with_capacity(n);
            let mut rows = Vec::with_capacity(n);
            for t in 1..=n {
                let e = faces::face_binaries(&mut b, &format!("e{s}_{t}"));
                let r: [FaceRow; 6] = core::array::from_fn(|l| {
                    let h = &hs[l];
                    let m = faces::outside_m(h, &world);
                    faces::outside_row(&mut b, FaceDir::ALL[l], &p[t], e[l], -m, -h.offset)
                });
                faces::add_any_face(&mut b, &e);
                eps.push(e);
                rows.push(r);
            }
            solids.push(SolidVars { solid, eps, rows });
        }

        // The goal region, eqs G_1..G_3.
        let goal = mission.goal.region;
        let mut goal_visit = Vec::with_capacity(n);
        let mut goal_faces = Vec::with_capacity(n);
        let mut goal_rows = Vec::with_capacity(n);
        for t in 1..=n {
            let (yt, y, inside) = faces::add_visit(
                &mut b,
                &goal,
                &world,
                &p[t],
                &format!("yf_{t}"),
                format!("yg_{t}"),
            );
            goal_rows.push(inside);
            goal_visit.push(yt);
            goal_faces.push(y);
        }
        let g3: Vec<(VarId, f64)> = (tau..=last).map(|t| (goal_visit[t - 1], -1.0)).collect();
        b.add_le(&g3, -1.0);

        let miqp = b.build()?;
        let mut forward = vec![env; n + 1];
        reachable_boxes(&d, &x0, &env, &mut forward);
        let free_binaries = miqp.binaries().count();
        Ok(Self {
            config,
            dynamics: d,
            x0,
            goal_region: goal,
            goal_point,
            weights: (w1, w2),
            q,
            p,
            v,
            u,
            zones,
            solids,
            goal_visit,
            goal_faces,
            goal_rows,
            forward,
            miqp,
            offset,
            free_binaries,
        })
    }
}
