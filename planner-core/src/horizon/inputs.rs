//! What a window is given each period (docs/design.md §4, §15): the next targets in route
//! order and how it treats them, the solids its reach tube meets, and the aim of each step.

use crate::dynamics::State;
use crate::geometry::{Cuboid, Point};
use crate::travel::Airspace;
use crate::window::{Target, TargetMode};
use nalgebra::Vector3;

use super::{Horizon, BRAKED_MPS, CORNER_REACHED_M};

impl Horizon {
    /// Where the window's cost-to-go pulls toward `region` (docs/design.md §4): the region itself,
    /// or, when the way there is blocked, a box of [`CORNER_REACHED_M`] around the first
    /// corner of the obstacle-aware detour the route's travel model flies (a pull straight at
    /// a target behind a wall would leave the vehicle hovering at the wall). The time to go
    /// is priced to it from the first target beyond the window.
    pub(super) fn toward(&self, state: &State, region: &Cuboid) -> Cuboid {
        let target = region.center();
        let airspace = Airspace::new(&self.solids, self.envelope);
        let path = self.model.leg_path(&state.position_m, &target, &airspace);
        // A corner the vehicle already holds (above a wall's near edge, say) pulls nowhere:
        // the next one does.
        let corners = &path.points[1..path.points.len().saturating_sub(1).max(1)];
        corners
            .iter()
            .find(|c| (*c - state.position_m).norm() > CORNER_REACHED_M)
            .and_then(|c| {
                let half = Vector3::repeat(CORNER_REACHED_M);
                Cuboid::new(c - half, c + half).ok()
            })
            .unwrap_or(*region)
    }

    /// The next unvisited targets in route order (the goal once all are visited) that the
    /// travel model says the window can reach with time to spare: a target beyond the window
    /// only multiplies the search, so it is left to the cost-to-go. Returns the first region
    /// not loaded (the goal when it is loaded), as planned (shrunk by the visit margin).
    pub(super) fn load_targets(&mut self, state: &State) -> Cuboid {
        self.targets.clear();
        // The window must end at rest: take off the time braking from the present velocity
        // takes. (Targets are optional, so one that proves out of reach costs search, not
        // feasibility; the velocity's time constant dT / eta, 5 s, was too cautious: the
        // paper's missions flew 2-6% longer with it.)
        let d = &self.dynamics;
        let steps = self.settings.window.steps;
        let braking = d.braking_steps(state, BRAKED_MPS, steps);
        let horizon_s = (steps - braking) as f64 * d.dt_s;
        let airspace = Airspace::new(&self.solids, self.envelope);
        let optional = self.optional();
        let unvisited = self
            .route
            .targets
            .iter()
            .zip(&self.visited)
            .filter(|(_, &v)| !v)
            .map(|(t, _)| t.region);
        // The goal after the last target, held once entered (a plan passing through it would
        // count it and overshoot). Optional, not terminal: a goal box in reach but behind an
        // obstacle would make the window infeasible.
        let (mut from, mut elapsed_s) = (state.position_m, 0.0);
        for region in unvisited.chain(core::iter::once(self.goal)) {
            let planned = region.shrunk(self.settings.visit_margin_m);
            let to = region.center();
            elapsed_s += self.model.leg_time_s(&from, &to, &airspace);
            if elapsed_s > horizon_s || self.targets.len() == self.look_ahead {
                return planned;
            }
            let is_goal = region == self.goal;
            self.targets.push(Target {
                region: planned,
                mode: if is_goal { self.held() } else { optional },
            });
            from = to;
        }
        // The goal is in the window: nothing lies beyond it.
        self.goal.shrunk(self.settings.visit_margin_m)
    }

    /// The inflated solids the window's reach tube meets, nearest first, as many as it has
    /// slots; returns how many it meets were left out (none: the slots are sized for the
    /// most any period can meet, docs/design.md §4 and §15).
    pub(super) fn load_obstacles(&mut self, state: &State) -> usize {
        self.windows.last().reach_tube(state, &mut self.tube);
        // A step's segment lies in the hull of its two boxes, and the rows of S_1..S_4 hold
        // along it: a solid that meets the hull is in reach.
        let tube = &self.tube;
        let meets = |s: &Cuboid| {
            tube.windows(2).any(|b| {
                let hull = Cuboid {
                    min: b[0].min.inf(&b[1].min),
                    max: b[0].max.sup(&b[1].max),
                };
                hull.meets(s)
            })
        };
        let p = state.position_m;
        let solids = &self.solids;
        // Sorting indices in place allocates nothing (unlike a stable sort).
        self.by_distance
            .sort_unstable_by(|&a, &b| solids[a].distance(&p).total_cmp(&solids[b].distance(&p)));
        self.obstacles.clear();
        let slots = self.windows.obstacle_slots();
        let mut left_out = 0;
        for s in self
            .by_distance
            .iter()
            .map(|&i| solids[i])
            .filter(|s| meets(s))
        {
            if self.obstacles.len() < slots {
                self.obstacles.push(s);
            } else {
                left_out += 1;
            }
        }
        left_out
    }

    /// The aim of each step (eq `PEP`): where the travel model would be `t dT` from now,
    /// flying the window's targets in route order and on toward `beyond`, so that the pull
    /// passes each target when it is due. One aim at the last target drew plans away from
    /// the first when it was a detour (a roof 30 m above the cell after it: the window put
    /// the roof's visit at its last step every period, and the flight aborted, docs/design.md
    /// §15). In the goal it holds: where braking brings the vehicle to rest.
    pub(super) fn load_aims(&mut self, state: &State, beyond: &Cuboid) {
        self.aims.clear();
        if let Some(t) = self.targets.last() {
            if t.mode.is_held() && t.region.contains_closed(&state.position_m) {
                let rest = t.region.nearest_point(&self.stopping_point(state));
                self.aims.push(rest);
                return;
            }
        }
        let airspace = Airspace::new(&self.solids, self.envelope);
        let (dt, steps) = (self.dynamics.dt_s, self.settings.window.steps);
        let stops = self.targets.iter().map(|t| t.region.center());
        let (mut from, mut elapsed_s, mut t) = (state.position_m, 0.0, 1);
        for to in stops.chain(core::iter::once(beyond.center())) {
            let path = self.model.leg_path(&from, &to, &airspace);
            for leg in path.points.windows(2) {
                let (a, b) = (leg[0], leg[1]);
                let leg_s = self.model.travel_time_s(&a, &b);
                while t <= steps && t as f64 * dt <= elapsed_s + leg_s {
                    let f = (t as f64 * dt - elapsed_s) / leg_s;
                    self.aims.push(a + (b - a) * f);
                    t += 1;
                }
                elapsed_s += leg_s;
            }
            from = to;
        }
        // Beyond the last stop the window holds it.
        if t <= steps {
            self.aims.push(from);
        }
    }

    /// Skipping a target costs twice what skipping the one after it does: a window that
    /// cannot visit all it is given visits the earliest in route order. At one price the pull
    /// toward the aim (the last target) chose: in a city block the vehicle left a roof it was
    /// climbing to for the cell after it, and skipped the roof again every period, hovering
    /// between the two until the flight was aborted (docs/design.md §4).
    pub(super) fn rank_skips(&mut self) {
        let n = self.targets.len();
        for (k, t) in self.targets.iter_mut().enumerate() {
            let factor = f64::from(1u32 << (n - 1 - k).min(16));
            if let TargetMode::Optional { skip_cost, .. } | TargetMode::Hold { skip_cost, .. } =
                &mut t.mode
            {
                *skip_cost = self.settings.skip_cost * factor;
            }
        }
    }

    /// How the window treats the targets (and the goal) it is given.
    pub(super) fn optional(&self) -> TargetMode {
        TargetMode::Optional {
            skip_cost: self.settings.skip_cost,
            step_cost: self.time_price,
        }
    }

    /// How the window treats the goal: entered, then held.
    pub(super) fn held(&self) -> TargetMode {
        TargetMode::Hold {
            skip_cost: self.settings.skip_cost,
            step_cost: self.time_price,
        }
    }

    /// Where braking as hard as the bounds allow brings `state` to rest (within the window's
    /// steps).
    pub(super) fn stopping_point(&self, state: &State) -> Point {
        let d = &self.dynamics;
        let x =
            (0..self.settings.window.steps).fold(*state, |x, _| d.step(&x, &d.braking_input_n(&x)));
        x.position_m
    }
}
