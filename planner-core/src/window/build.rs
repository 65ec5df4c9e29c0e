//! The structure of a window, made once for the largest case: the variables and rows of
//! Program P2 over `N` steps (see the [module docs](super)) and where each lies ([`Layout`]).

use crate::dynamics::{Dynamics, State};
use crate::formulation::faces::{self, FaceRow};
use crate::formulation::{add_input_fluctuation, add_path_error, DynamicsRows, StateVars};
use crate::geometry::{Cuboid, FaceDir, Point};
use crate::miqp::{MiqpBuilder, RowId, VarId, VarSpec};
use crate::travel::TravelModel;

use super::{
    Derived, Loaded, PresolveStats, Window, WindowBuildError, WindowConfig, WindowWeights,
};

/// The rows of one obstacle slot at one step.
#[derive(Debug, Clone, Copy)]
pub(super) struct ObstacleStep {
    pub(super) faces: [VarId; 6],
    /// `alpha_l' p >= b_l - M (1 - a_l)` at the step's start (`p_{t-1}`) and end (`p_t`).
    pub(super) at_start: [FaceRow; 6],
    pub(super) at_end: [FaceRow; 6],
    /// `-sum_l a_l <= -1` (or `<= 0` for a slot switched off).
    pub(super) at_least_one: RowId,
}

/// The rows of one target slot.
#[derive(Debug, Clone)]
pub(super) struct TargetSlot {
    /// `z_{t,k}` for `t = 1..N`.
    pub(super) visits: Vec<VarId>,
    /// Per step, `alpha_l' p_t <= b_l + M (1 - z)`.
    pub(super) inside: Vec<[FaceRow; 6]>,
    /// `-sum_t z <= -r` (r = 1 when required).
    pub(super) at_least: RowId,
    /// `sum_t z <= 1` (`<= N` when held: then every step from the entry is on).
    pub(super) at_most_once: RowId,
    /// `z_t - z_{t+1} <= 0` when held (else `<= 1`, vacuous), `t = 1..N-1`.
    pub(super) monotone: Vec<RowId>,
    /// With the previous slot: `visited_k <= visited_{k-1}` and the timing row (see
    /// [`Window::new`]); none for the first slot.
    pub(super) after_previous: Option<(RowId, RowId)>,
}

/// The variables and rows of a window, fixed when it is built.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    pub(super) config: WindowConfig,
    pub(super) dynamics: Dynamics,
    pub(super) envelope: Cuboid,
    /// [`Window::set_envelope_margin`].
    pub(super) envelope_margin_m: f64,
    /// [`Window::set_trust_region`] (infinite: none).
    pub(super) trust_m: f64,
    pub(super) weights: WindowWeights,
    /// `p_t`, `v_t` for `t = 0..=N` (index 0 unused: `x_0` is data).
    pub(super) p: Vec<[VarId; 3]>,
    pub(super) v: Vec<[VarId; 3]>,
    /// `u_t` for `t = 0..N`.
    pub(super) u: Vec<[VarId; 3]>,
    /// The rows of eq `agent_dynamics`, whose `x_0` terms are loaded each period.
    pub(super) dynamics_rows: DynamicsRows,
    /// `[slot][t - 1]`.
    pub(super) obstacles: Vec<Vec<ObstacleStep>>,
    pub(super) targets: Vec<TargetSlot>,
    pub(super) to_go: ToGo,
}

/// The time to go beyond the window, as rows on its last free state `(p_e, v_e)`,
/// `e = max(N - 1, 1)` (step `N` only brakes to the terminal rest, which the receding horizon
/// never flies): per axis `i` and direction, the sustained-speed time of
/// [`TravelModel`] from the point the velocity carries the vehicle to,
/// `tau >= (lo_i - p_i - lag+_i v_i) / v+_i` and `tau >= (p_i + lag-_i v_i - hi_i) / v-_i`,
/// `tau >= 0`, for the region `[lo, hi]`. The velocity is worth its lag: climbing at
/// 3.19 m/s saves the 5 s a climb from rest loses, and a sink toward a region below is
/// charged the climb it takes to stop (the climb's lag on the sink speed), so the window
/// keeps climbing through a band of cells and stops a sink in time.
#[derive(Debug, Clone, Copy)]
pub(super) struct ToGo {
    pub(super) tau: VarId,
    /// `[axis][0]`: toward +, `[axis][1]`: toward -.
    pub(super) rows: [[RowId; 2]; 3],
    pub(super) model: TravelModel,
    pub(super) step: usize,
}

impl ToGo {
    /// The rows' right-hand sides for `region`: `-lo_i / v+_i` and `hi_i / v-_i`.
    pub(super) fn rhs(&self, region: &Cuboid, axis: usize) -> [f64; 2] {
        let m = &self.model;
        [
            -region.min[axis] / m.speed_pos_mps[axis],
            region.max[axis] / m.speed_neg_mps[axis],
        ]
    }

    /// `tau` of the state `x` for `region`.
    pub(super) fn of(&self, x: &State, region: &Cuboid) -> f64 {
        let m = &self.model;
        (0..3)
            .flat_map(|i| {
                let (p, v) = (x.position_m[i], x.velocity_mps[i]);
                [
                    (region.min[i] - p - m.lag_pos_s[i] * v) / m.speed_pos_mps[i],
                    (p + m.lag_neg_s[i] * v - region.max[i]) / m.speed_neg_mps[i],
                ]
            })
            .fold(0.0, f64::max)
    }
}

impl Window {
    /// The structure for `config`, with the vehicle model, the flight envelope and weights.
    pub fn new(
        config: WindowConfig,
        dynamics: &Dynamics,
        envelope: &Cuboid,
        weights: WindowWeights,
    ) -> Result<Self, WindowBuildError> {
        let n = config.steps;
        if n == 0 || n > crate::limits::MAX_WINDOW_STEPS {
            return Err(WindowBuildError::Steps);
        }
        let mut b = MiqpBuilder::new();
        let d = dynamics;
        // Terminal v_N = 0: the window ends in a state the vehicle can hold.
        let vars = StateVars::add(&mut b, d, envelope, n, true);
        // Dynamics (eq agent_dynamics); the x_0 terms are data, loaded each period.
        let dynamics_rows = DynamicsRows::add(&mut b, d, &vars, &State::at_rest(envelope.center()));
        // Objective structure: w1 sum_t |p_t|^2 + w2 sum_t |u_t - u_{t-1}|^2; the linear parts
        // (aim, u_{-1}) are data.
        add_path_error(&mut b, &vars, weights.path_error);
        add_input_fluctuation(&mut b, &vars, weights.input_fluctuation, true);
        let StateVars { p, v, u } = vars;

        let mut obstacles = Vec::with_capacity(config.obstacles);
        for s in 0..config.obstacles {
            let mut steps = Vec::with_capacity(n);
            for t in 1..=n {
                let faces = faces::face_binaries(&mut b, &format!("a{s}_{t}"));
                // Outside across face l: -(alpha_l' p) + M a <= M - b. p_0 is data: its rows
                // hold the binary alone, with alpha_l' p_0 folded into the right-hand side.
                let at_start = core::array::from_fn(|l| match t {
                    1 => faces::outside_row_of_data(&mut b, faces[l]),
                    _ => faces::outside_row(&mut b, FaceDir::ALL[l], &p[t - 1], faces[l], 0.0, 0.0),
                });
                let at_end = core::array::from_fn(|l| {
                    faces::outside_row(&mut b, FaceDir::ALL[l], &p[t], faces[l], 0.0, 0.0)
                });
                let at_least_one = faces::add_one_face(&mut b, &faces);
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
                        faces::inside_row(&mut b, FaceDir::ALL[l], &p[t], visits[t - 1], 0.0, 0.0)
                    })
                })
                .collect();
            let ones: Vec<(VarId, f64)> = visits.iter().map(|&z| (z, 1.0)).collect();
            let minus: Vec<(VarId, f64)> = visits.iter().map(|&z| (z, -1.0)).collect();
            let at_most_once = b.add_le(&ones, 1.0);
            let at_least = b.add_le(&minus, 0.0);
            let monotone = visits
                .windows(2)
                .map(|w| b.add_le(&[(w[0], 1.0), (w[1], -1.0)], 1.0))
                .collect();
            // The coefficients on this slot's visits are data: those of a visit at one step
            // are written here, a held slot's in `update`.
            let after_previous = targets.last().map(|prev| {
                // In order: visited_k <= visited_{k-1} ...
                let mut order: Vec<(VarId, f64)> = ones.clone();
                order.extend(prev.visits.iter().map(|&z| (z, -1.0)));
                let order = b.add_le(&order, 0.0);
                // ... and sum_t t z_{t,k-1} <= sum_t t z_{t,k} + N (1 - visited_k).
                let mut timing: Vec<(VarId, f64)> = Vec::with_capacity(2 * n);
                for t in 1..=n {
                    timing.push((prev.visits[t - 1], t as f64));
                    timing.push((visits[t - 1], (n - t) as f64));
                }
                (order, b.add_le(&timing, n as f64))
            });
            targets.push(TargetSlot {
                visits,
                inside,
                at_least,
                at_most_once,
                monotone,
                after_previous,
            });
        }

        // The time to go (see `ToGo`), its right-hand sides data.
        let model = TravelModel::new(d);
        let step = n.saturating_sub(1).max(1);
        let tau = b.add_var(VarSpec::continuous(0.0, 1.0).named("tau"));
        let rows = [0, 1, 2].map(|i| {
            let (pe, ve) = (p[step][i], v[step][i]);
            let (sp, sn) = (model.speed_pos_mps[i], model.speed_neg_mps[i]);
            [
                b.add_le(
                    &[(tau, -1.0), (pe, -1.0 / sp), (ve, -model.lag_pos_s[i] / sp)],
                    0.0,
                ),
                b.add_le(
                    &[(tau, -1.0), (pe, 1.0 / sn), (ve, model.lag_neg_s[i] / sn)],
                    0.0,
                ),
            ]
        });
        let to_go = ToGo {
            tau,
            rows,
            model,
            step,
        };

        let miqp = b.build()?;
        let binaries = config.obstacles * 6 * n + config.targets * n;
        let derived = Derived {
            boxes: vec![*envelope; n + 1],
            windows: vec![None; config.targets],
            must: vec![false; config.targets],
        };
        Ok(Self {
            layout: Layout {
                config,
                dynamics: *dynamics,
                envelope: *envelope,
                envelope_margin_m: 0.0,
                trust_m: f64::INFINITY,
                weights,
                p,
                v,
                u,
                dynamics_rows,
                obstacles,
                targets,
                to_go,
            },
            loaded: Loaded {
                p0: Point::zeros(),
                obstacles: vec![None; config.obstacles],
                targets: vec![None; config.targets],
                forward: vec![*envelope; n + 1],
            },
            miqp,
            root: derived.clone(),
            node: derived,
            offset: 0.0,
            stats: PresolveStats {
                binaries,
                ..PresolveStats::default()
            },
        })
    }
}

impl Layout {
    /// Every face and visit binary.
    pub(super) fn binaries(&self) -> impl Iterator<Item = VarId> + '_ {
        self.obstacles
            .iter()
            .flat_map(|steps| steps.iter().flat_map(|st| st.faces))
            .chain(self.targets.iter().flat_map(|t| t.visits.iter().copied()))
    }
}
