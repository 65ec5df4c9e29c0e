//! One rolling-horizon window as an MIQP (the paper's Program P2 over `N` steps).
//!
//! Variables, for steps `t = 1..N`: position `p_t`, velocity `v_t`; inputs `u_0 .. u_{N-1}`;
//! per obstacle slot and step, six face binaries `a_{t,l}`; per target slot and step, one
//! visit binary `z_{t,k}`. Rows:
//!
//! - dynamics, eq `agent_dynamics`, with `x_0` the measured state (right-hand side data);
//! - input, velocity and position bounds (positions within the reachable boxes of
//!   [`crate::reach`]); terminal `v_N = 0`, so the window ends in a state the vehicle can hold
//!   and the shifted plan stays feasible for the next window (recursive feasibility);
//! - obstacle avoidance, eqs O_1 and O_2 written with `a = 1 - epsilon`:
//!   `alpha_l' p >= b_l - M (1 - a_{t,l})` at *both* `p_{t-1}` and `p_t`, and
//!   `sum_l a_{t,l} >= 1`. Both ends of every segment lie beyond the same face, so the segment
//!   does too (the half-space is convex) and no segment cuts a corner (Richards and Turnbull);
//! - target visits, eqs S_1..S_4 for the window's targets: `z_{t,k} = 1` puts `p_t` inside the
//!   target's interior region (its six faces, `alpha_l' p_t <= b_l + M (1 - z_{t,k})`; the
//!   paper's per-face binaries `z_{tlc}` collapse into `z_{t,k}` since S_2 needs all six),
//!   `sum_t z_{t,k} <= 1`, at least one when the target is required, targets in order;
//! - the goal region, eqs G_1..G_3, as a target visited at step `N` (so the window ends in the
//!   goal at rest, which is how the product holds there).
//!
//! Objective: `w1 PEP + w2 IFP` (eqs `PEP`, `IFP`, `SAR_objective`), PEP toward the caller's
//! aim point and IFP starting from the last applied input `u_{-1}`, plus the cost-to-go of
//! every optional target left unvisited.
//!
//! The structure is made once for the largest case ([`WindowConfig`]); each period only data
//! change: right-hand sides, bounds, linear costs, binary fixings and big-M coefficients.
//! [`Window::update`] is also the presolve: it fixes every binary that the reachable boxes
//! decide and drops obstacles out of reach.

use nalgebra::Vector3;

use crate::dynamics::{Dynamics, State};
use crate::geometry::{Cuboid, FaceDir, HalfSpace, Point};
use crate::miqp::{Miqp, MiqpBuilder, MiqpError, RowId, VarId, VarSpec};
use crate::reach::reachable_boxes;

/// The largest window a [`Window`] is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowConfig {
    /// Steps `N`.
    pub steps: usize,
    /// Obstacle slots (inflated cuboids in reach).
    pub obstacles: usize,
    /// Target slots (the next targets in visit order, the goal included).
    pub targets: usize,
}

/// The weights of eq `SAR_objective`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowWeights {
    /// `w1` on the path error penalty toward the aim point.
    pub path_error: f64,
    /// `w2` on the input fluctuation penalty.
    pub input_fluctuation: f64,
}

/// How a window treats a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetMode {
    /// Must be visited inside the window.
    Required,
    /// Visited if worth it: leaving it costs `skip_cost` (the cost-to-go of reaching it later).
    Optional {
        /// The cost of not visiting it in this window.
        skip_cost: f64,
    },
    /// The goal: the window must end in it (at rest, by the terminal constraint).
    Terminal,
}

/// A target region the window should visit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The interior region (or the goal region).
    pub region: Cuboid,
    /// Required, optional or terminal.
    pub mode: TargetMode,
}

/// What one window is solved from.
#[derive(Debug, Clone, Copy)]
pub struct WindowInputs<'a> {
    /// The measured state `x_0`.
    pub state: State,
    /// The input applied last, `u_{-1}`.
    pub last_input_n: Vector3<f64>,
    /// The next targets, in visit order (at most [`WindowConfig::targets`]).
    pub targets: &'a [Target],
    /// Obstacles and objects, already inflated by the vehicle radius and margin.
    pub obstacles: &'a [Cuboid],
    /// The point the path error penalty pulls toward.
    pub aim: Point,
}

/// Why a window cannot be set up, or is infeasible before any solve.
#[derive(Debug, Clone, PartialEq)]
pub enum WindowError {
    /// More targets or obstacles than slots, or more steps than the structure has.
    Capacity(&'static str),
    /// A required (or terminal) target lies out of reach of every step that could visit it.
    TargetOutOfReach(usize),
    /// Obstacle `.0` blocks every face at step `.1` for every reachable position.
    Blocked(usize, usize),
    /// The state is NaN or infinite.
    NotFinite,
    /// A structural error of the underlying problem (a bug, never bad input).
    Miqp(MiqpError),
}

impl core::fmt::Display for WindowError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WindowError::Capacity(what) => write!(f, "more {what} than the window has slots"),
            WindowError::TargetOutOfReach(k) => write!(f, "target {k} is out of reach"),
            WindowError::Blocked(s, t) => write!(f, "obstacle {s} blocks step {t}"),
            WindowError::NotFinite => f.write_str("the state is not finite"),
            WindowError::Miqp(e) => write!(f, "window structure: {e}"),
        }
    }
}

impl std::error::Error for WindowError {}

impl From<MiqpError> for WindowError {
    fn from(e: MiqpError) -> Self {
        WindowError::Miqp(e)
    }
}

/// What the presolve of one window settled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PresolveStats {
    /// Binaries in the structure.
    pub binaries: usize,
    /// Binaries left free for branching.
    pub free_binaries: usize,
    /// Obstacle slots that constrain some step.
    pub obstacles_in_reach: usize,
}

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

/// A big-M row `sign * alpha' p + M x <= rhs`, whose `M` is set per window.
#[derive(Debug, Clone, Copy)]
struct BigMRow {
    row: RowId,
    binary: VarId,
}

/// The rows of one obstacle slot at one step.
#[derive(Debug, Clone, Copy)]
struct ObstacleStep {
    faces: [VarId; 6],
    /// `alpha_l' p >= b_l - M (1 - a_l)` at the step's start (`p_{t-1}`) and end (`p_t`).
    at_start: [BigMRow; 6],
    at_end: [BigMRow; 6],
    /// `-sum_l a_l <= -1` (or `<= 0` for a slot switched off).
    at_least_one: RowId,
}

/// The rows of one target slot.
#[derive(Debug, Clone)]
struct TargetSlot {
    /// `z_{t,k}` for `t = 1..N`.
    visits: Vec<VarId>,
    /// Per step, `alpha_l' p_t <= b_l + M (1 - z)`.
    inside: Vec<[BigMRow; 6]>,
    /// `-sum_t z <= -r` (r = 1 when required).
    at_least: RowId,
}

/// The MIQP of one window, built once and updated every period.
#[derive(Debug, Clone)]
pub struct Window {
    config: WindowConfig,
    dynamics: Dynamics,
    envelope: Cuboid,
    weights: WindowWeights,
    miqp: Miqp,
    /// `p_t`, `v_t` for `t = 0..=N` (index 0 unused: `x_0` is data).
    p: Vec<[VarId; 3]>,
    v: Vec<[VarId; 3]>,
    /// `u_t` for `t = 0..N`.
    u: Vec<[VarId; 3]>,
    /// The rows of `x_1 = Phi x_0 + Gamma (u_0 - u_g)`: position, then velocity, per axis.
    first_pos: [RowId; 3],
    first_vel: [RowId; 3],
    /// `[slot][t - 1]`.
    obstacles: Vec<Vec<ObstacleStep>>,
    targets: Vec<TargetSlot>,
    /// Reachable boxes `B_0..B_N` of the current window.
    reach: Vec<Cuboid>,
    /// The constant part of the objective for the current data.
    offset: f64,
    stats: PresolveStats,
}

impl Window {
    /// The structure for `config`, with the vehicle model, the flight envelope and weights.
    pub fn new(
        config: WindowConfig,
        dynamics: &Dynamics,
        envelope: &Cuboid,
        weights: WindowWeights,
    ) -> Result<Self, WindowError> {
        let n = config.steps;
        if n == 0 || n > crate::limits::MAX_WINDOW_STEPS {
            return Err(WindowError::Capacity("steps"));
        }
        let mut b = MiqpBuilder::new();
        let d = dynamics;
        let vec3 =
            |b: &mut MiqpBuilder, name: &str, t: usize, lo: Vector3<f64>, hi: Vector3<f64>| {
                [0, 1, 2].map(|i| {
                    b.add_var(
                        VarSpec::continuous(lo[i], hi[i])
                            .named(format!("{name}{}_{t}", ["x", "y", "z"][i])),
                    )
                })
            };
        let mut p = vec![[VarId(0); 3]; n + 1];
        let mut v = vec![[VarId(0); 3]; n + 1];
        let mut u = Vec::with_capacity(n);
        for t in 0..n {
            u.push(vec3(&mut b, "u", t, d.input_n.min, d.input_n.max));
        }
        for t in 1..=n {
            p[t] = vec3(&mut b, "p", t, envelope.min, envelope.max);
            // Terminal v_N = 0: the window ends in a state the vehicle can hold.
            let (lo, hi) = if t == n {
                (Vector3::zeros(), Vector3::zeros())
            } else {
                (d.velocity_mps.min, d.velocity_mps.max)
            };
            v[t] = vec3(&mut b, "v", t, lo, hi);
        }

        // Dynamics (eq agent_dynamics): p_t = p_{t-1} + dT v_{t-1},
        // v_t = (1 - eta) v_{t-1} + dT/m (u_{t-1} - u_g). At t = 1 the x_0 terms are data.
        let gain = d.dt_s / d.mass_kg;
        let first_pos = [0, 1, 2].map(|i| b.add_eq(&[(p[1][i], 1.0)], 0.0));
        let first_vel = [0, 1, 2].map(|i| b.add_eq(&[(v[1][i], 1.0), (u[0][i], -gain)], 0.0));
        for t in 2..=n {
            for i in 0..3 {
                b.add_eq(
                    &[(p[t][i], 1.0), (p[t - 1][i], -1.0), (v[t - 1][i], -d.dt_s)],
                    0.0,
                );
                b.add_eq(
                    &[
                        (v[t][i], 1.0),
                        (v[t - 1][i], -(1.0 - d.drag)),
                        (u[t - 1][i], -gain),
                    ],
                    -gain * d.gravity_force_n()[i],
                );
            }
        }

        // Objective structure: w1 sum_t |p_t|^2 + w2 sum_t |u_t - u_{t-1}|^2; the linear parts
        // (aim, u_{-1}) are data.
        for pt in &p[1..] {
            for &x in pt {
                b.add_quadratic_cost(x, x, weights.path_error);
            }
        }
        for (t, ut) in u.iter().enumerate() {
            for (i, &x) in ut.iter().enumerate() {
                b.add_quadratic_cost(x, x, weights.input_fluctuation);
                if t > 0 {
                    let prev = u[t - 1][i];
                    b.add_quadratic_cost(prev, prev, weights.input_fluctuation);
                    b.add_quadratic_cost(x, prev, -2.0 * weights.input_fluctuation);
                }
            }
        }

        let big_m_row =
            |b: &mut MiqpBuilder, sign: f64, axis: usize, pv: &[VarId; 3], bin: VarId| {
                let row = b.add_le(&[(pv[axis], sign), (bin, 0.0)], 0.0);
                BigMRow { row, binary: bin }
            };
        let mut obstacles = Vec::with_capacity(config.obstacles);
        for s in 0..config.obstacles {
            let mut steps = Vec::with_capacity(n);
            for t in 1..=n {
                let faces = FaceDir::ALL
                    .map(|f| b.add_var(VarSpec::binary().named(format!("a{s}_{t}_{}", f.name()))));
                // Outside across face l: -(alpha_l' p) + M a <= M - b. p_0 is data: its rows
                // hold the binary alone, with alpha_l' p_0 folded into the right-hand side.
                let at_start = core::array::from_fn(|l| {
                    let f = FaceDir::ALL[l];
                    if t == 1 {
                        let row = b.add_le(&[(faces[l], 0.0)], 0.0);
                        BigMRow {
                            row,
                            binary: faces[l],
                        }
                    } else {
                        big_m_row(&mut b, -f.sign(), f.axis().index(), &p[t - 1], faces[l])
                    }
                });
                let at_end = core::array::from_fn(|l| {
                    let f = FaceDir::ALL[l];
                    big_m_row(&mut b, -f.sign(), f.axis().index(), &p[t], faces[l])
                });
                let terms = faces.map(|a| (a, -1.0));
                let at_least_one = b.add_le(&terms, -1.0);
                steps.push(ObstacleStep {
                    faces,
                    at_start,
                    at_end,
                    at_least_one,
                });
            }
            obstacles.push(steps);
        }

        let mut targets: Vec<TargetSlot> = Vec::with_capacity(config.targets);
        for k in 0..config.targets {
            let visits: Vec<VarId> = (1..=n)
                .map(|t| b.add_var(VarSpec::binary().named(format!("z{k}_{t}"))))
                .collect();
            let inside = (1..=n)
                .map(|t| {
                    core::array::from_fn(|l| {
                        let f = FaceDir::ALL[l];
                        big_m_row(&mut b, f.sign(), f.axis().index(), &p[t], visits[t - 1])
                    })
                })
                .collect();
            let ones: Vec<(VarId, f64)> = visits.iter().map(|&z| (z, 1.0)).collect();
            let minus: Vec<(VarId, f64)> = visits.iter().map(|&z| (z, -1.0)).collect();
            b.add_le(&ones, 1.0);
            let at_least = b.add_le(&minus, 0.0);
            if let Some(prev) = targets.last() {
                // In order: visited_k <= visited_{k-1} ...
                let mut order: Vec<(VarId, f64)> = ones.clone();
                order.extend(prev.visits.iter().map(|&z| (z, -1.0)));
                b.add_le(&order, 0.0);
                // sum_t t z_{t,k-1} <= sum_t t z_{t,k} + N (1 - visited_k).
                let mut timing: Vec<(VarId, f64)> = Vec::with_capacity(2 * n);
                for t in 1..=n {
                    timing.push((prev.visits[t - 1], t as f64));
                    timing.push((visits[t - 1], (n - t) as f64));
                }
                b.add_le(&timing, n as f64);
            }
            targets.push(TargetSlot {
                visits,
                inside,
                at_least,
            });
        }

        let miqp = b.build()?;
        let binaries = config.obstacles * 6 * n + config.targets * n;
        Ok(Self {
            config,
            dynamics: *dynamics,
            envelope: *envelope,
            weights,
            miqp,
            p,
            v,
            u,
            first_pos,
            first_vel,
            obstacles,
            targets,
            reach: vec![*envelope; n + 1],
            offset: 0.0,
            stats: PresolveStats {
                binaries,
                ..PresolveStats::default()
            },
        })
    }

    /// Loads one window's data and presolves it: the measured state, the targets, the
    /// obstacles in reach and the aim. Every binary the reachable boxes decide is fixed, every
    /// big-M row gets the smallest `M` valid over the boxes, and unused slots are switched off.
    pub fn update(&mut self, w: &WindowInputs<'_>) -> Result<PresolveStats, WindowError> {
        let n = self.config.steps;
        if w.targets.len() > self.config.targets {
            return Err(WindowError::Capacity("targets"));
        }
        if w.obstacles.len() > self.config.obstacles {
            return Err(WindowError::Capacity("obstacles"));
        }
        if !w.state.is_finite()
            || !w
                .last_input_n
                .iter()
                .chain(w.aim.iter())
                .all(|c| c.is_finite())
        {
            return Err(WindowError::NotFinite);
        }
        let d = self.dynamics;
        reachable_boxes(&d, &w.state, &self.envelope, &mut self.reach);

        // Dynamics from x_0, position bounds from reachability.
        let gain = d.dt_s / d.mass_kg;
        let (p0, v0) = (w.state.position_m, w.state.velocity_mps);
        for i in 0..3 {
            self.miqp
                .set_rhs(self.first_pos[i], p0[i] + d.dt_s * v0[i])?;
            let rhs = (1.0 - d.drag) * v0[i] - gain * d.gravity_force_n()[i];
            self.miqp.set_rhs(self.first_vel[i], rhs)?;
        }
        for t in 1..=n {
            for i in 0..3 {
                let b = self.reach[t];
                self.miqp.set_bounds(self.p[t][i], b.min[i], b.max[i])?;
            }
        }

        // Objective data: PEP toward the aim, IFP from u_{-1}, cost-to-go of skipped targets.
        let wts = self.weights;
        self.offset = wts.path_error * n as f64 * w.aim.norm_squared()
            + wts.input_fluctuation * w.last_input_n.norm_squared();
        for t in 1..=n {
            for i in 0..3 {
                self.miqp
                    .set_linear_cost(self.p[t][i], -2.0 * wts.path_error * w.aim[i])?;
            }
        }
        for i in 0..3 {
            let c = -2.0 * wts.input_fluctuation * w.last_input_n[i];
            self.miqp.set_linear_cost(self.u[0][i], c)?;
        }

        let mut stats = PresolveStats {
            binaries: self.stats.binaries,
            ..PresolveStats::default()
        };
        for s in 0..self.config.obstacles {
            let in_reach = self.load_obstacle(s, w.obstacles.get(s), &p0)?;
            stats.obstacles_in_reach += usize::from(in_reach);
        }
        for k in 0..self.config.targets {
            let skip = self.load_target(k, w.targets.get(k))?;
            self.offset += skip;
        }
        stats.free_binaries = self
            .obstacles
            .iter()
            .flat_map(|steps| steps.iter().flat_map(|st| st.faces))
            .chain(self.targets.iter().flat_map(|t| t.visits.iter().copied()))
            .filter(|&z| self.miqp.bounds(z).is_ok_and(|(lo, hi)| lo < hi))
            .count();
        self.stats = stats;
        Ok(stats)
    }

    /// Loads obstacle slot `s` (or switches it off); true when it constrains some step.
    fn load_obstacle(
        &mut self,
        s: usize,
        obstacle: Option<&Cuboid>,
        p0: &Point,
    ) -> Result<bool, WindowError> {
        let n = self.config.steps;
        let mut in_reach = false;
        for t in 1..=n {
            let step = self.obstacles[s][t - 1];
            for &a in &step.faces {
                self.miqp.unfix_binary(a)?;
            }
            let Some(obstacle) = obstacle else {
                // Switched off: every row vacuous, every binary zero, no face required.
                for l in 0..6 {
                    for (row, b) in [
                        (step.at_start[l], self.reach[t - 1]),
                        (step.at_end[l], self.reach[t]),
                    ] {
                        let h = face_half_space(&self.envelope, l);
                        // Non-negative too, for the step-1 row that holds no position.
                        self.set_big_m(row, 0.0, max_over(&b, &neg(&h)).max(0.0) + 1.0)?;
                    }
                    self.miqp.fix_binary(step.faces[l], false)?;
                }
                self.miqp.set_rhs(step.at_least_one, 0.0)?;
                continue;
            };
            let hs = obstacle.half_spaces();
            let mut usable = [false; 6];
            let mut free_face = None;
            for (l, h) in hs.iter().enumerate() {
                // Outside across face l: alpha' p >= b, i.e. -alpha' p + M a <= M - b.
                let (start_ok, start_always) = if t == 1 {
                    let ok = h.normal.dot(p0) >= h.offset;
                    (ok, ok)
                } else {
                    let b = &self.reach[t - 1];
                    (max_over(b, h) >= h.offset, min_over(b, h) >= h.offset)
                };
                let end = self.reach[t];
                let (end_ok, end_always) =
                    (max_over(&end, h) >= h.offset, min_over(&end, h) >= h.offset);
                usable[l] = start_ok && end_ok;
                if start_always && end_always {
                    free_face = Some(l);
                }
                if t == 1 {
                    // p_0 is data: the row is 0 a <= 0 (the face is usable or fixed off).
                    self.set_big_m(step.at_start[l], 0.0, 0.0)?;
                } else {
                    let m = (h.offset - min_over(&self.reach[t - 1], h)).max(0.0);
                    self.set_big_m(step.at_start[l], m, m - h.offset)?;
                }
                let m = (h.offset - min_over(&end, h)).max(0.0);
                self.set_big_m(step.at_end[l], m, m - h.offset)?;
            }
            self.miqp.set_rhs(step.at_least_one, -1.0)?;
            if let Some(f) = free_face {
                for l in 0..6 {
                    self.miqp.fix_binary(step.faces[l], l == f)?;
                }
                continue;
            }
            if !usable.iter().any(|&u| u) {
                return Err(WindowError::Blocked(s, t));
            }
            in_reach = true;
            for (&face, &ok) in step.faces.iter().zip(&usable) {
                if !ok {
                    self.miqp.fix_binary(face, false)?;
                }
            }
        }
        Ok(in_reach)
    }

    /// Loads target slot `k` (or switches it off); returns the constant its skip cost adds.
    fn load_target(&mut self, k: usize, target: Option<&Target>) -> Result<f64, WindowError> {
        let n = self.config.steps;
        let slot = self.targets[k].clone();
        let mut reachable = false;
        for t in 1..=n {
            let z = slot.visits[t - 1];
            self.miqp.unfix_binary(z)?;
            let b = self.reach[t];
            let Some(target) = target else {
                for (l, row) in slot.inside[t - 1].iter().enumerate() {
                    let h = face_half_space(&self.envelope, l);
                    self.set_big_m(*row, 0.0, max_over(&b, &h) + 1.0)?;
                }
                self.miqp.fix_binary(z, false)?;
                self.miqp.set_linear_cost(z, 0.0)?;
                continue;
            };
            let hs = target.region.half_spaces();
            for (row, h) in slot.inside[t - 1].iter().zip(&hs) {
                // Inside across face l: alpha' p + M z <= b + M.
                let m = (max_over(&b, h) - h.offset).max(0.0);
                self.set_big_m(*row, m, h.offset + m)?;
            }
            let here = (0..3)
                .all(|i| b.min[i] <= target.region.max[i] && target.region.min[i] <= b.max[i]);
            let allowed = here && (target.mode != TargetMode::Terminal || t == n);
            reachable |= allowed;
            if !allowed {
                self.miqp.fix_binary(z, false)?;
            }
            let cost = match target.mode {
                TargetMode::Optional { skip_cost } => -skip_cost,
                TargetMode::Required | TargetMode::Terminal => 0.0,
            };
            self.miqp.set_linear_cost(z, cost)?;
        }
        let (required, skip) = match target.map(|t| t.mode) {
            None => (false, 0.0),
            Some(TargetMode::Optional { skip_cost }) => (false, skip_cost),
            Some(TargetMode::Required | TargetMode::Terminal) => (true, 0.0),
        };
        if required && !reachable {
            return Err(WindowError::TargetOutOfReach(k));
        }
        self.miqp
            .set_rhs(slot.at_least, if required { -1.0 } else { 0.0 })?;
        Ok(skip)
    }

    /// Sets a big-M row to `sign alpha' p + m x <= rhs`.
    fn set_big_m(&mut self, row: BigMRow, m: f64, rhs: f64) -> Result<(), WindowError> {
        self.miqp.set_coefficient(row.row, row.binary, m)?;
        self.miqp.set_rhs(row.row, rhs)?;
        Ok(())
    }

    /// Reads a solution vector of [`miqp`](Self::miqp) into `plan`, with `x_0` the
    /// window's measured state.
    pub fn read_plan(&self, x: &[f64], x0: &State, plan: &mut WindowPlan) {
        let n = self.config.steps;
        let at = |ids: &[VarId; 3]| {
            Vector3::new(x[ids[0].index()], x[ids[1].index()], x[ids[2].index()])
        };
        plan.states[0] = *x0;
        for t in 1..=n {
            plan.states[t] = State {
                position_m: at(&self.p[t]),
                velocity_mps: at(&self.v[t]),
            };
        }
        for t in 0..n {
            plan.inputs_n[t] = at(&self.u[t]);
        }
        for (visit, slot) in plan.visits.iter_mut().zip(&self.targets) {
            *visit = slot
                .visits
                .iter()
                .position(|z| x[z.index()] > 0.5)
                .map(|i| i + 1);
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
        let n = self.config.steps;
        out.iter_mut().for_each(|x| *x = 0.0);
        plan.states[0] = inputs.state;
        for t in 0..n {
            plan.states[t + 1] = self.dynamics.step(&plan.states[t], &plan.inputs_n[t]);
            for i in 0..3 {
                out[self.u[t][i].index()] = plan.inputs_n[t][i];
                out[self.p[t + 1][i].index()] = plan.states[t + 1].position_m[i];
                out[self.v[t + 1][i].index()] = plan.states[t + 1].velocity_mps[i];
            }
        }
        for (s, steps) in self.obstacles.iter().enumerate() {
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
        // Each target at the first step, no earlier than the previous target's, where the plan
        // is inside it and the presolve allows a visit.
        let mut earliest = 1;
        for (slot, target) in self.targets.iter().zip(inputs.targets) {
            let visit = (earliest..=n).find(|&t| {
                let free = self
                    .miqp
                    .bounds(slot.visits[t - 1])
                    .is_ok_and(|(_, hi)| hi > 0.5);
                free && target.region.contains_closed(&plan.states[t].position_m)
            });
            match (visit, target.mode) {
                (Some(t), _) => {
                    out[slot.visits[t - 1].index()] = 1.0;
                    earliest = t;
                }
                (None, TargetMode::Optional { .. }) => earliest = n + 1,
                (None, _) => return None,
            }
        }
        Some(())
    }

    /// Branching priorities that follow time: a binary of step `t` gets `N + 1 - t`, so the
    /// search settles the plan's first steps (where the reachable boxes are small and the
    /// relaxation tight) before its last; at one step, target visits before obstacle faces.
    pub fn branch_priorities(&self) -> impl Iterator<Item = (VarId, u32)> + '_ {
        let n = self.config.steps as u32;
        let faces = self.obstacles.iter().flat_map(move |steps| {
            steps
                .iter()
                .enumerate()
                .flat_map(move |(i, st)| st.faces.iter().map(move |&a| (a, 2 * (n - i as u32))))
        });
        let visits = self.targets.iter().flat_map(move |slot| {
            slot.visits
                .iter()
                .enumerate()
                .map(move |(i, &z)| (z, 2 * (n - i as u32) + 1))
        });
        faces.chain(visits)
    }

    /// The window's MIQP with the data of the last [`update`](Self::update).
    pub fn miqp(&self) -> &Miqp {
        &self.miqp
    }

    /// The structure's sizes.
    pub fn config(&self) -> WindowConfig {
        self.config
    }

    /// The constant the MIQP's objective leaves out: the window's cost is the MIQP objective
    /// plus this.
    pub fn objective_offset(&self) -> f64 {
        self.offset
    }

    /// What the last presolve settled.
    pub fn presolve_stats(&self) -> PresolveStats {
        self.stats
    }

    /// The reachable boxes `B_0..B_N` of the current window.
    pub fn reachable(&self) -> &[Cuboid] {
        &self.reach
    }
}

/// `alpha' p` at its largest over box `b`.
fn max_over(b: &Cuboid, h: &HalfSpace) -> f64 {
    (0..3)
        .map(|i| {
            h.normal[i]
                * if h.normal[i] > 0.0 {
                    b.max[i]
                } else {
                    b.min[i]
                }
        })
        .sum()
}

/// `alpha' p` at its smallest over box `b`.
fn min_over(b: &Cuboid, h: &HalfSpace) -> f64 {
    (0..3)
        .map(|i| {
            h.normal[i]
                * if h.normal[i] > 0.0 {
                    b.min[i]
                } else {
                    b.max[i]
                }
        })
        .sum()
}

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
