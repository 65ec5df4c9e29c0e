//! The reference planner: the paper's Program P2 over the whole horizon, the yardstick of
//! the rolling horizon.
//!
//! [`P2::new`] builds Program `alg:P2` of the paper from a [`Mission`], as written there:
//!
//! - states `x_1..x_T` (position `p_t`, velocity `v_t`) and inputs `u_0..u_{T-1}`, linked by
//!   eq `agent_dynamics` from the mission's start state (one equality row per component and
//!   step, which is the condensed form of P2 with the states kept as variables); input,
//!   velocity and position bounds (the flight envelope);
//! - the 3D search task, eqs S_1..S_6, for every object and *every* zone of it: per zone `i`
//!   a selection binary `zhat_i` (named `zs<o>_<i>`), per interior cube `c` and step `t` the
//!   six face binaries `z_{tlci}` (`zf<o>_<i>_<c>_<t>_<face>`, S_1) and the in-cube binary
//!   `ztilde_{tci}` (`zc<o>_<i>_<c>_<t>`, S_2), each cube visited at least once if its zone
//!   is selected (S_3), all cubes of the selected zone (S_4), the selected zone's detection
//!   probability at least `Q` (S_5), at most one zone (S_6). A zone's probability is the one
//!   it guarantees ([`crate::zones::Zone::p_guaranteed`]); a cube without an interior region
//!   cannot be visited, so its zone gets `zhat_i = 0`;
//! - obstacle avoidance, eqs O_1, O_2, for every obstacle part and object of interest,
//!   inflated by the vehicle radius and safety margin ([`inflated_solids`]), at the steps
//!   `t = 1..T` (the paper's constraints hold at the sample instants only; segments between
//!   them are not constrained, unlike the rolling horizon's windows);
//! - the goal region, eqs G_1..G_3, visited at least once in the window `[tau, T]`;
//! - objective `w1 PEP + w2 IFP` (eqs `PEP`, `IFP`, `SAR_objective`), PEP toward the goal
//!   region's centre, IFP over `t = 1..T-1` (no input before `u_0`).
//!
//! Every big-M is the smallest valid over the world box, per row (docs/design.md §4): in S_1 and
//! G_1 `M = max over the world of alpha' p`, in O_1 `M = max over the world of b - alpha' p`.
//! [`P2::lp`] writes this problem in LP format (with [`ZoneScope::All`], the paper's program
//! exactly).
//!
//! # Semantics of G_3, and the yardstick
//! G_3 only asks the goal to be touched once in `[tau, T]`: with the default `tau = 1` a P2
//! solution may touch the goal early and fly on. The product's semantics is "reach the goal
//! after the last target and hold". For the yardstick, the *reference mission time* is the
//! smallest `T'` for which P2 with horizon `T'` and G_3 window `[T', T']` (the goal reached
//! at step `T'`) is feasible; [`min_mission_time`] finds it by a linear search upward over
//! `T' = 1, 2, ..`, each horizon settled by branch-and-bound within a node and wall-time
//! budget ([`MinTimeSettings`]: 20,000 nodes or 60 s by default). Horizons
//! below the true minimum are proven infeasible (by the presolve, or by a finished search)
//! or reported as not settled; the first feasible one is the answer, its solution then
//! improved toward the P2 optimum at that horizon within a second node budget.
//!
//! # Solving
//! [`ZoneScope::Eligible`] leaves out the zones that S_5 and S_6 force off (probability below
//! `Q`, or a cube without a region): their binaries then appear in no row that binds, so the
//! optimum is the same, with far fewer columns. The search ([`P2::solve`]) is
//! [`BranchAndBound::solve_with`] with P2 as its [`Structure`], on the ideas of the rolling
//! horizon's window ([`crate::window`]):
//!
//! - presolve at every node: every position `p_t` is confined to a box `B_t`, reachable from
//!   `x_0` ([`reachable_boxes`]), from which the goal can be reached in its window and, for
//!   every cube of a selected zone, a visit in the steps its binaries still allow
//!   ([`confine_to_visit`], [`sweep`]); the boxes give position bounds and the smallest
//!   valid `M` of every big-M row; binaries the boxes decide are fixed (a face no point of
//!   `B_t` lies inside or beyond, a visit `B_t` cannot make); binaries that appear only in
//!   rows that hold whichever way they are set are fixed to the value that keeps every plan
//!   (faces of an unvisited cube to 0, an obstacle face every point is beyond to "outside");
//!   a cube with one possible visit step is visited then;
//! - branching: the visit steps of one cube, halved ([`Structure::branch_group`]); the cube
//!   with the earliest possible visit first, the early half first. A cube may be visited
//!   more than once in P2, but any plan visiting it in both halves is also a plan of the
//!   child that keeps one visit (a visit binary appears only in S_2, which it tightens, and
//!   in S_3, S_4, which one visit satisfies), so no plan's trajectory is lost;
//! - rounding: the binaries that the relaxation's positions satisfy.
//!
//! # Measured (paper-face-front, test profile, 2 shared cores)
//! The mission's P2 (`T = 35`, three zones: 9 + 4 + 1 cubes, one inflated building) has
//! 4,203 variables, 3,888 binaries, 210 equality and 3,940 inequality rows. The yardstick's
//! P2 at `T' = 33` with the eligible zone only has 2,806 variables and 2,509 binaries, 1,208
//! left free by the root presolve. `T' <= 25` is proven infeasible by the presolve in
//! milliseconds; above that each horizon gets its 60 s: in one run `T' = 26..32` stayed
//! unsettled (33 to 155 nodes, 0.4 to 2 s per node: the relaxations are large) and `T' = 33`
//! was found feasible after 65 nodes; in another (less load) `T' = 26..28` stayed unsettled
//! (200 to 275 nodes) and `T' = 29` was found feasible after 113 nodes. The budget is wall
//! time, so the result depends on the machine; it is an upper bound on the true minimum,
//! not proven minimal, and the improvement search leaves the optimality gap open.

// Steps, axes and faces index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use core::time::Duration;

use nalgebra::Vector3;

use crate::bnb::{BnbError, BnbSettings, BranchAndBound, Clock, Limits, Outcome, Status};
use crate::bnb::{StdClock, Structure};
use crate::dynamics::{Dynamics, State};
use crate::formulation::faces::{self, FaceRow};
use crate::formulation::{
    add_input_fluctuation, add_path_error, path_and_input_penalties, DynamicsRows, StateVars,
};
use crate::geometry::{Cuboid, FaceDir, Point};
use crate::horizon::inflated_solids;
use crate::lp::Lp;
use crate::miqp::{Miqp, MiqpBuilder, MiqpError, VarId, VarSpec};
use crate::mission::Mission;
use crate::reach::{confine_to_visit, reachable_boxes, step_bounds, sweep};
use crate::zones::ZoneIndex;

/// Which zones P2 is built with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZoneScope {
    /// Every zone of every object: the paper's program.
    All,
    /// Only the zones S_5 and S_6 allow (probability at least `Q`, every cube visitable): the
    /// same optimum, fewer columns (see the [module docs](self)).
    Eligible,
}

/// The horizon and goal window of one P2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct P2Config {
    /// `T`, steps.
    pub horizon_steps: usize,
    /// `[tau, T']` of eq G_3, within `1..=horizon_steps`.
    pub goal_window: (usize, usize),
    /// Which zones are built.
    pub zones: ZoneScope,
}

impl P2Config {
    /// The mission's own P2: its horizon `T` and goal window `[tau, T]`, every zone.
    pub fn of_mission(mission: &Mission) -> Self {
        Self {
            horizon_steps: usize::from(mission.horizon_steps),
            goal_window: (
                usize::from(mission.goal.earliest_step),
                usize::from(mission.goal.latest_step),
            ),
            zones: ZoneScope::All,
        }
    }

    /// The yardstick's P2 at horizon `steps`: the goal reached at step `steps` (G_3 window
    /// `[steps, steps]`), eligible zones only.
    pub fn goal_at(steps: usize) -> Self {
        Self {
            horizon_steps: steps,
            goal_window: (steps, steps),
            zones: ZoneScope::Eligible,
        }
    }
}

/// Why a P2 could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceError {
    /// `T = 0`, or a goal window outside `1..=T`.
    Horizon,
    /// A structural error of the problem (a bug, never bad input).
    Miqp(MiqpError),
    /// The solver refused the problem.
    Bnb(String),
}

impl core::fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ReferenceError::Horizon => f.write_str("horizon 0 or goal window outside 1..=T"),
            ReferenceError::Miqp(e) => write!(f, "P2 structure: {e}"),
            ReferenceError::Bnb(e) => write!(f, "branch-and-bound: {e}"),
        }
    }
}

impl std::error::Error for ReferenceError {}

impl From<MiqpError> for ReferenceError {
    fn from(e: MiqpError) -> Self {
        ReferenceError::Miqp(e)
    }
}

impl From<BnbError> for ReferenceError {
    fn from(e: BnbError) -> Self {
        ReferenceError::Bnb(e.to_string())
    }
}

/// The sizes of a P2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct P2Size {
    /// Variables, binaries included.
    pub vars: usize,
    /// Binary variables.
    pub binaries: usize,
    /// Equality rows (dynamics).
    pub eq_rows: usize,
    /// Inequality rows (bound rows not counted).
    pub le_rows: usize,
    /// Binaries the last presolve left free.
    pub free_binaries: usize,
}

/// One interior cube of a zone in P2.
#[derive(Debug, Clone)]
struct CubeVars {
    face: FaceDir,
    region: Cuboid,
    /// `ztilde_{tci}`, index `t - 1`.
    visit: Vec<VarId>,
    /// `z_{tlci}`, index `t - 1`, faces in [`FaceDir::ALL`] order.
    faces: Vec<[VarId; 6]>,
    /// The S_1 rows, as the face binaries.
    rows: Vec<[FaceRow; 6]>,
}

/// One zone of one object in P2.
#[derive(Debug, Clone)]
struct ZoneVars {
    object: usize,
    zone: ZoneIndex,
    p_detect: f64,
    /// The zone cannot be selected (a cube without a region).
    blocked: bool,
    select: VarId,
    cubes: Vec<CubeVars>,
}

/// An inflated solid in P2: `epsilon_{t psi l}` and the O_1 rows, index `t - 1`.
#[derive(Debug, Clone)]
struct SolidVars {
    solid: Cuboid,
    eps: Vec<[VarId; 6]>,
    rows: Vec<[FaceRow; 6]>,
}

/// A region (a cube's or the goal's) as the presolve and rounding see it.
#[derive(Debug, Clone, Copy)]
struct RegionRef<'a> {
    region: &'a Cuboid,
    visit: &'a [VarId],
    faces: &'a [[VarId; 6]],
    rows: &'a [[FaceRow; 6]],
}

impl CubeVars {
    /// The cube's region with its visit and face binaries and its S_1 rows.
    fn region_ref(&self) -> RegionRef<'_> {
        RegionRef {
            region: &self.region,
            visit: &self.visit,
            faces: &self.faces,
            rows: &self.rows,
        }
    }
}

/// Program P2 of one mission; see the [module docs](self).
#[derive(Debug, Clone)]
pub struct P2 {
    config: P2Config,
    dynamics: Dynamics,
    x0: State,
    goal_region: Cuboid,
    goal_point: Point,
    weights: (f64, f64),
    /// Per object, its `Q`.
    q: Vec<f64>,
    /// `p_t`, `v_t` for `t = 0..=T` (index 0 unused).
    p: Vec<[VarId; 3]>,
    v: Vec<[VarId; 3]>,
    /// `u_t` for `t = 0..T`.
    u: Vec<[VarId; 3]>,
    zones: Vec<ZoneVars>,
    solids: Vec<SolidVars>,
    /// `ytilde_t`, `y_{tl}` and the G_1 rows, index `t - 1`.
    goal_visit: Vec<VarId>,
    goal_faces: Vec<[VarId; 6]>,
    goal_rows: Vec<[FaceRow; 6]>,
    /// The boxes reachable from `x_0`, `B_0..B_T`.
    forward: Vec<Cuboid>,
    miqp: Miqp,
    /// The constant the MIQP's objective leaves out (`w1 T |x_goal|^2`).
    offset: f64,
    free_binaries: usize,
}

impl P2 {
    /// Builds P2 of `mission` for `config` (see the [module docs](self)).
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
        for (s, solid) in inflated_solids(mission).into_iter().enumerate() {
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

    /// The problem (with the data of the last [`presolve`](Self::presolve), if any).
    pub fn miqp(&self) -> &Miqp {
        &self.miqp
    }

    /// The problem's LP text (write it with `{}`).
    pub fn lp(&self) -> Lp<'_> {
        Lp::new(&self.miqp)
    }

    /// The horizon and goal window.
    pub fn config(&self) -> P2Config {
        self.config
    }

    /// The constant the MIQP's objective leaves out: P2's objective is the MIQP's plus this.
    pub fn objective_offset(&self) -> f64 {
        self.offset
    }

    /// Variables, binaries, rows, and the binaries the last presolve left free.
    pub fn size(&self) -> P2Size {
        let m = &self.miqp;
        P2Size {
            vars: m.num_vars(),
            binaries: m.binaries().count(),
            eq_rows: m.num_eq(),
            le_rows: m.num_le(),
            free_binaries: self.free_binaries,
        }
    }

    /// The root presolve (see the [module docs](self)) applied to [`miqp`](Self::miqp):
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

    /// Branch-and-bound on P2 (after [`presolve`](Self::presolve), which it runs if the
    /// problem has not been presolved), from an optional incumbent.
    pub fn solve(
        &mut self,
        settings: BnbSettings,
        limits: &Limits,
        incumbent: Option<&[f64]>,
    ) -> Result<ReferenceOutcome, ReferenceError> {
        let clock = StdClock::new();
        if !self.presolve() {
            return Ok(ReferenceOutcome {
                outcome: None,
                solution: None,
                elapsed: clock.now(),
            });
        }
        let mut bnb = BranchAndBound::new(&self.miqp, settings)?;
        for (var, priority) in self.branch_priorities() {
            bnb.set_branch_priority(var, priority)?;
        }
        let mut search = Search {
            p2: self,
            boxes: self.forward.clone(),
        };
        let outcome = bnb
            .solve_with(incumbent, &clock, limits, &mut search)
            .clone();
        let solution = outcome.solution().map(|x| self.read_solution(x));
        Ok(ReferenceOutcome {
            outcome: Some(outcome),
            solution,
            elapsed: clock.now(),
        })
    }

    /// Branching priorities after the visit groups: zone selection, the goal's visits, then
    /// the obstacle faces in time order.
    fn branch_priorities(&self) -> Vec<(VarId, u32)> {
        let n = self.config.horizon_steps as u32;
        let mut out: Vec<(VarId, u32)> = self.zones.iter().map(|z| (z.select, 3 * n + 3)).collect();
        out.extend(self.goal_visit.iter().map(|&y| (y, 2 * n + 2)));
        for s in &self.solids {
            for (i, e) in s.eps.iter().enumerate() {
                out.extend(e.iter().map(|&x| (x, n - i as u32)));
            }
        }
        out
    }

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

    /// The presolve of `miqp` (this problem's structure with some binaries fixed), using
    /// `boxes` as scratch; false if it proves no feasible point.
    /// The goal region with its visit and face binaries and its G_1 rows.
    fn goal_ref(&self) -> RegionRef<'_> {
        RegionRef {
            region: &self.goal_region,
            visit: &self.goal_visit,
            faces: &self.goal_faces,
            rows: &self.goal_rows,
        }
    }

    fn presolve_into(&self, miqp: &mut Miqp, boxes: &mut [Cuboid]) -> bool {
        self.presolve_checked(miqp, boxes).unwrap_or(false)
    }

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

/// The binary's fixing in `m`, if it is fixed.
fn fixing(m: &Miqp, v: VarId) -> Option<bool> {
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

/// P2 as a [`Structure`] for branch-and-bound.
struct Search<'a> {
    p2: &'a P2,
    boxes: Vec<Cuboid>,
}

impl Structure for Search<'_> {
    const PRESOLVES_NODES: bool = true;
    const UP_FIRST: bool = true;

    fn presolve_node(&mut self, node: &mut Miqp) -> bool {
        self.p2.presolve_into(node, &mut self.boxes)
    }

    fn branch_group(&mut self, node: &Miqp, _x: &[f64], group: &mut Vec<VarId>) -> Option<usize> {
        // The cube of a selected zone with no visit fixed on whose first possible visit is
        // earliest.
        let mut best: Option<(usize, &CubeVars)> = None;
        for z in self
            .p2
            .zones
            .iter()
            .filter(|z| fixing(node, z.select) == Some(true))
        {
            for c in &z.cubes {
                if c.visit.iter().any(|&v| fixing(node, v) == Some(true)) {
                    continue;
                }
                let Some(first) = c.visit.iter().position(|&v| fixing(node, v).is_none()) else {
                    continue;
                };
                if best.is_none_or(|(f, _)| first < f) {
                    best = Some((first, c));
                }
            }
        }
        let (_, cube) = best?;
        group.extend(
            cube.visit
                .iter()
                .copied()
                .filter(|&v| fixing(node, v).is_none()),
        );
        (group.len() >= 2).then_some(group.len() / 2)
    }

    fn round(&mut self, node: &Miqp, x: &[f64], out: &mut [f64]) -> bool {
        out.copy_from_slice(x);
        let p2 = self.p2;
        let n = p2.config.horizon_steps;
        let pos = |t: usize| {
            Vector3::new(
                x[p2.p[t][0].index()],
                x[p2.p[t][1].index()],
                x[p2.p[t][2].index()],
            )
        };
        let tol = 1e-7;
        let mut ok = true;
        // A region's binaries: faces the position is inside, a visit where it is inside all.
        let region = |out: &mut [f64], r: &RegionRef<'_>, allowed: &dyn Fn(usize) -> bool| {
            let hs = r.region.half_spaces();
            let mut any = false;
            for t in 1..=n {
                let pt = pos(t);
                let mut all = true;
                for l in 0..6 {
                    let f = r.faces[t - 1][l];
                    let inside = hs[l].excess(&pt) <= tol;
                    let v = fixing(node, f).unwrap_or(inside);
                    out[f.index()] = f64::from(u8::from(v));
                    all &= v;
                }
                let z = r.visit[t - 1];
                let v = fixing(node, z).unwrap_or(all && allowed(t)) && all;
                out[z.index()] = f64::from(u8::from(v));
                any |= v && allowed(t);
            }
            any
        };
        let (tau, last) = p2.config.goal_window;
        let goal = p2.goal_ref();
        ok &= region(out, &goal, &|t| (tau..=last).contains(&t));
        for (o, &q) in p2.q.iter().enumerate() {
            let mut chosen: Option<VarId> = None;
            for z in p2.zones.iter().filter(|z| z.object == o) {
                let mut complete = true;
                for c in &z.cubes {
                    complete &= region(out, &c.region_ref(), &|_| true);
                }
                let eligible =
                    !z.blocked && z.p_detect >= q && fixing(node, z.select) != Some(false);
                if complete
                    && eligible
                    && (chosen.is_none() || fixing(node, z.select) == Some(true))
                {
                    chosen = Some(z.select);
                }
            }
            for z in p2.zones.iter().filter(|z| z.object == o) {
                let v = fixing(node, z.select).unwrap_or(chosen == Some(z.select));
                out[z.select.index()] = f64::from(u8::from(v));
            }
            ok &= chosen.is_some();
        }
        for s in &p2.solids {
            let hs = s.solid.half_spaces();
            for t in 1..=n {
                let pt = pos(t);
                let mut clear = false;
                for l in 0..6 {
                    let e = s.eps[t - 1][l];
                    let beyond = hs[l].excess(&pt) >= -tol;
                    let v = fixing(node, e).unwrap_or(!beyond);
                    out[e.index()] = f64::from(u8::from(v));
                    clear |= !v;
                }
                ok &= clear;
            }
        }
        ok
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

/// One horizon tried by [`min_mission_time`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HorizonAttempt {
    /// `T'`.
    pub steps: usize,
    /// How it ended.
    pub status: HorizonStatus,
    /// Branch-and-bound nodes.
    pub nodes: u64,
    /// Binaries left free by the root presolve.
    pub free_binaries: usize,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// The budgets of [`min_mission_time`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinTimeSettings {
    /// The largest `T'` tried (usually the mission's `T`).
    pub max_steps: usize,
    /// Nodes per horizon to find a plan or prove there is none.
    pub feasibility_nodes: u64,
    /// Nodes to improve the first plan toward the P2 optimum at the minimal horizon (0: keep
    /// the first plan).
    pub optimality_nodes: u64,
    /// The relative gap of that improvement.
    pub rel_gap: f64,
    /// Wall time per horizon (each of the two searches at the minimal one too).
    pub horizon_budget: Duration,
    /// The branch-and-bound settings.
    pub bnb: BnbSettings,
}

impl MinTimeSettings {
    /// Defaults for a mission: `T' <= T`, 20,000 nodes per horizon, 2,000 to improve.
    pub fn for_mission(mission: &Mission) -> Self {
        Self {
            max_steps: usize::from(mission.horizon_steps),
            feasibility_nodes: 20_000,
            optimality_nodes: 2_000,
            rel_gap: 1e-3,
            horizon_budget: Duration::from_secs(60),
            bnb: BnbSettings::default(),
        }
    }
}

/// The yardstick: the reference mission time and its plan.
#[derive(Debug, Clone)]
pub struct MinTime {
    /// Every horizon tried, in order.
    pub attempts: Vec<HorizonAttempt>,
    /// The smallest `T'` found feasible.
    pub steps: Option<usize>,
    /// Whether every smaller horizon was proven infeasible (so `steps` is the minimum).
    pub proven: bool,
    /// The P2 at `steps` (for its LP text and sizes).
    pub problem: Option<P2>,
    /// Its best solution found.
    pub solution: Option<P2Solution>,
    /// The search's outcome when improving that solution.
    pub outcome: Option<Outcome>,
}

/// Finds the reference mission time (see the [module docs](self)): `T' = 1, 2, ..` up to
/// [`MinTimeSettings::max_steps`], each with P2 at [`P2Config::goal_at`], until one is
/// feasible; then improves its plan.
pub fn min_mission_time(
    mission: &Mission,
    settings: &MinTimeSettings,
) -> Result<MinTime, ReferenceError> {
    min_mission_time_with(mission, settings, |_| {})
}

/// [`min_mission_time`], calling `progress` after each horizon tried.
pub fn min_mission_time_with(
    mission: &Mission,
    settings: &MinTimeSettings,
    mut progress: impl FnMut(&HorizonAttempt),
) -> Result<MinTime, ReferenceError> {
    let mut attempts = Vec::new();
    let mut proven = true;
    // Stop at the first incumbent: a relative gap no objective can leave.
    let first_plan = Limits {
        max_nodes: settings.feasibility_nodes,
        deadline: Some(settings.horizon_budget),
        rel_gap: f64::MAX,
        ..Limits::default()
    };
    for steps in 1..=settings.max_steps {
        let mut p2 = P2::new(mission, P2Config::goal_at(steps))?;
        let found = p2.solve(settings.bnb, &first_plan, None)?;
        let status = found.horizon_status();
        attempts.push(HorizonAttempt {
            steps,
            status,
            nodes: found.outcome.as_ref().map_or(0, |o| o.nodes),
            free_binaries: match status {
                HorizonStatus::InfeasibleByPresolve => 0,
                _ => p2.size().free_binaries,
            },
            seconds: found.elapsed.as_secs_f64(),
        });
        progress(&attempts[attempts.len() - 1]);
        match status {
            HorizonStatus::Feasible => {
                let first = found
                    .outcome
                    .as_ref()
                    .and_then(|o| o.solution())
                    .map(<[f64]>::to_vec);
                let mut solution = found.solution;
                let mut outcome = found.outcome;
                if settings.optimality_nodes > 0 {
                    let limits = Limits {
                        max_nodes: settings.optimality_nodes,
                        deadline: Some(settings.horizon_budget),
                        rel_gap: settings.rel_gap,
                        ..Limits::default()
                    };
                    let better = p2.solve(settings.bnb, &limits, first.as_deref())?;
                    if better.solution.is_some() {
                        solution = better.solution;
                        outcome = better.outcome;
                    }
                }
                return Ok(MinTime {
                    attempts,
                    steps: Some(steps),
                    proven,
                    problem: Some(p2),
                    solution,
                    outcome,
                });
            }
            HorizonStatus::Unsettled => proven = false,
            HorizonStatus::Infeasible | HorizonStatus::InfeasibleByPresolve => {}
        }
    }
    Ok(MinTime {
        attempts,
        steps: None,
        proven,
        problem: None,
        solution: None,
        outcome: None,
    })
}
