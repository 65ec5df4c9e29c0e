//! The windows a [`Horizon`](super::Horizon) plans with: one [`Window`] and its
//! [`BranchAndBound`] for each of a few numbers of obstacle slots, up to the most solids any
//! window of the mission can reach, and for every number of target slots up to the settings'
//! capacity, all built at the start, so that each period is solved in the smallest window
//! that holds its solids and targets (docs/design.md §4, Sized windows).
//!
//! A slot left empty costs the search as much as a full one: its binaries are fixed and its
//! rows slack, but they stay in clarabel's KKT system, which is factorised at every
//! interior-point iteration of every node (about 60% of a window's time). At `N = 10` with
//! three obstacle slots a window has 1,275 rows; with the one obstacle a building alone is,
//! 775. The optimum is the same in either (the empty slots' rows hold at every point).

use crate::bnb::{BnbSettings, BranchAndBound, Limits, NodePool};
use crate::rehearsal::FrozenClock;
use crate::window::{Window, WindowConfig, WindowInputs, WindowWeights};

use super::HorizonError;
use crate::dynamics::{Dynamics, State};
use crate::geometry::Cuboid;
use nalgebra::Vector3;

/// A window and the search built for its structure.
pub(super) struct SizedWindow {
    pub window: Window,
    pub bnb: BranchAndBound,
}

/// One [`SizedWindow`] per `(obstacle slots, target slots)`: obstacle slots in
/// [`obstacle_sizes`], target slots in `0..=capacity.targets`.
pub(super) struct Windows {
    /// Indexed by `size * (capacity.targets + 1) + targets`, `size` the position of the
    /// obstacle slots in [`obstacle_sizes`].
    sized: Vec<SizedWindow>,
    /// The open nodes of whichever window is searched: one at a time, so one pool (most of
    /// a search's memory) serves them all.
    pool: NodePool,
    capacity: WindowConfig,
    /// How many obstacle slot counts [`obstacle_sizes`] gives for the capacity.
    sizes: usize,
    /// The window of the last [`fit`](Self::fit).
    current: usize,
}

/// The numbers of obstacle slots windows are built with, up to `most`: every one to 4 (a
/// building and the obstacles beside it), then doubling (8, 16, 32), then `most`. A period
/// with `k` solids in reach is solved in the first size at least `k`: at most twice the slots
/// it needs, for a handful of windows instead of one per count.
pub(super) fn obstacle_sizes(most: usize) -> impl Iterator<Item = usize> {
    let small = 0..=most.min(4);
    let doubling = (3..).map(|p| 1usize << p).take_while(move |&s| s < most);
    let last = (most > 4).then_some(most);
    small.chain(doubling).chain(last)
}

/// How far a window's positions can get from its first along each axis, metres: at most
/// `v_max dT` a step ([`crate::reach`]), over one step more than the window's for a measured
/// velocity above the bound (a gust).
pub(super) fn reach_m(dynamics: &Dynamics, steps: usize) -> Vector3<f64> {
    let v = &dynamics.velocity_mps;
    v.max.abs().sup(&v.min.abs()) * ((steps + 1) as f64 * dynamics.dt_s)
}

/// The most of `solids` a box of half-widths `reach_m` around one point anywhere meets: the
/// obstacle slots a mission's windows need so that none ever leaves a solid in reach out
/// (docs/design.md §4, Sized windows). Counted over the solids grown by `reach_m`, whose
/// deepest overlap holds a point whose every coordinate is some grown solid's lower end:
/// each axis in turn narrows the candidates to the solids that hold the coordinate so far.
pub(super) fn most_in_reach(solids: &[Cuboid], reach_m: &Vector3<f64>) -> usize {
    let grown: Vec<Cuboid> = solids
        .iter()
        .map(|s| Cuboid {
            min: s.min - reach_m,
            max: s.max + reach_m,
        })
        .collect();
    let holds = |g: &Cuboid, axis: usize, c: f64| g.min[axis] <= c && c <= g.max[axis];
    let (mut on_x, mut on_y) = (Vec::new(), Vec::new());
    let mut most = 0;
    for a in &grown {
        on_x.clear();
        on_x.extend(grown.iter().filter(|g| holds(g, 0, a.min.x)));
        // Fewer candidates than the deepest overlap found cannot beat it.
        if on_x.len() <= most {
            continue;
        }
        for b in &on_x {
            on_y.clear();
            on_y.extend(on_x.iter().copied().filter(|g| holds(g, 1, b.min.y)));
            if on_y.len() <= most {
                continue;
            }
            for c in &on_y {
                most = most.max(on_y.iter().filter(|g| holds(g, 2, c.min.z)).count());
            }
        }
    }
    most
}

/// The narrowest trust region, metres: room along `x` and `y` to brake from top speed, and
/// two steps at that speed (the period flown before the next window, and one between samples).
pub(super) fn least_trust_m(d: &Dynamics) -> f64 {
    let v = d.velocity_mps.max;
    let start = State {
        position_m: Vector3::zeros(),
        velocity_mps: Vector3::new(v.x, v.y, 0.0),
    };
    let steps = d.braking_steps(&start, super::BRAKED_MPS, crate::limits::MAX_HORIZON_STEPS);
    let end = (0..steps).fold(start, |x, _| d.step(&x, &d.braking_input_n(&x)));
    end.position_m.xy().amax() + 2.0 * v.x.max(v.y) * d.dt_s
}

/// The half-width of the trust region (docs/design.md §15, infinite: none) and the obstacle
/// slots a window then needs. None when no point has more than `most` of `solids` within
/// `reach_m`; else the widest region, down to `least_m`, that keeps them to `most`; at
/// `least_m`, as many slots as solids lie within it.
pub(super) fn trust_region(
    solids: &[Cuboid],
    reach_m: &Vector3<f64>,
    least_m: f64,
    most: usize,
) -> (f64, usize) {
    let within = |r: f64| {
        most_in_reach(
            solids,
            &Vector3::new(reach_m.x.min(r), reach_m.y.min(r), reach_m.z),
        )
    };
    let all = within(f64::INFINITY);
    if all <= most {
        return (f64::INFINITY, all);
    }
    let (mut lo, mut hi) = (least_m, reach_m.x.max(reach_m.y));
    if within(lo) > most {
        return (lo, within(lo));
    }
    // The count only grows with the region: bisect to a decimetre.
    while hi - lo > 0.1 {
        let mid = 0.5 * (lo + hi);
        if within(mid) <= most {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo, within(lo))
}

impl Windows {
    /// Builds every window up to `capacity`, each with its solver on the data of `hold`
    /// (any data fits a structure) and the window's branching priorities.
    pub fn new(
        capacity: WindowConfig,
        dynamics: &Dynamics,
        envelope: &Cuboid,
        weights: WindowWeights,
        bnb: BnbSettings,
        envelope_margin_m: f64,
        hold: &WindowInputs<'_>,
    ) -> Result<Self, HorizonError> {
        let sizes = obstacle_sizes(capacity.obstacles).count();
        let mut sized = Vec::with_capacity(sizes * (capacity.targets + 1));
        for obstacles in obstacle_sizes(capacity.obstacles) {
            for targets in 0..=capacity.targets {
                let config = WindowConfig {
                    obstacles,
                    targets,
                    ..capacity
                };
                let mut window = Window::new(config, dynamics, envelope, weights)
                    .map_err(HorizonError::WindowBuild)?;
                window.update(hold).map_err(HorizonError::Window)?;
                window.set_envelope_margin(envelope_margin_m);
                let mut search = BranchAndBound::without_pool(window.miqp(), bnb)
                    .map_err(HorizonError::Solver)?;
                for (var, priority) in window.branch_priorities() {
                    search
                        .set_branch_priority(var, priority)
                        .map_err(HorizonError::Solver)?;
                }
                sized.push(SizedWindow {
                    window,
                    bnb: search,
                });
            }
        }
        let binaries = sized.iter().map(|s| s.bnb.binaries()).max().unwrap_or(0);
        let mut pool = NodePool::new(&bnb, binaries);
        // One search of each window now: clarabel makes some of its storage at its first
        // solve (its timers), which must not happen in the loop, whenever a window is first
        // used (onboard/tests/alloc.rs).
        let first = Limits {
            max_nodes: 1,
            ..Limits::default()
        };
        // Each search holds its window's data already: it was built on it.
        for s in &mut sized {
            s.bnb
                .solve_in(&mut pool, None, &FrozenClock, &first, &mut s.window);
        }
        Ok(Self {
            current: sized.len() - 1,
            sized,
            pool,
            capacity,
            sizes,
        })
    }

    /// The most variables of any window (the size of an incumbent buffer).
    pub fn max_vars(&self) -> usize {
        self.sized
            .iter()
            .map(|s| s.window.miqp().num_vars())
            .max()
            .unwrap_or(0)
    }

    /// Applies a setting to every window.
    pub fn set_all(&mut self, mut set: impl FnMut(&mut Window)) {
        self.sized.iter_mut().for_each(|s| set(&mut s.window));
    }

    /// The smallest window with room for `obstacles` and `targets` (at most the capacity's;
    /// more are the window's to refuse), made the current one.
    pub fn fit(&mut self, obstacles: usize, targets: usize) -> &mut SizedWindow {
        let size = obstacle_sizes(self.capacity.obstacles)
            .position(|s| s >= obstacles)
            .unwrap_or(self.sizes - 1);
        let t = targets.min(self.capacity.targets);
        self.current = size * (self.capacity.targets + 1) + t;
        &mut self.sized[self.current]
    }

    /// The obstacle slots of the largest window.
    pub fn obstacle_slots(&self) -> usize {
        self.capacity.obstacles
    }

    /// The window of the last [`fit`](Self::fit) (every window has the same model, envelope
    /// and trust region: [`Window::reach_tube`] is alike in all).
    pub fn last(&self) -> &Window {
        &self.sized[self.current].window
    }

    /// The window of the last [`fit`](Self::fit), and the pool to search it in
    /// ([`BranchAndBound::solve_in`]).
    pub fn current(&mut self) -> (&mut SizedWindow, &mut NodePool) {
        (&mut self.sized[self.current], &mut self.pool)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;
    use proptest::prelude::*;

    /// Boxes with integer corners in `[0, 10]`, 1 to 4 m on a side.
    fn boxes() -> impl Strategy<Value = Vec<Cuboid>> {
        let one = (
            (0..=6i32, 0..=6i32, 0..=6i32),
            (1..=4i32, 1..=4i32, 1..=4i32),
        )
            .prop_map(|(lo, side)| {
                let lo = Point::new(lo.0.into(), lo.1.into(), lo.2.into());
                let side = Point::new(side.0.into(), side.1.into(), side.2.into());
                Cuboid::new(lo, lo + side).expect("a box of positive sides")
            });
        proptest::collection::vec(one, 0..7)
    }

    proptest! {
        /// Against a lattice: grown by a whole metre the boxes still have integer corners, so
        /// their deepest overlap (a box with integer corners) holds a lattice point.
        #[test]
        fn the_most_in_reach_is_the_deepest_overlap_on_a_lattice(solids in boxes()) {
            let reach = 1.0;
            let mut deepest = 0;
            for x in -1..=11 {
                for y in -1..=11 {
                    for z in -1..=11 {
                        let p = Point::new(x.into(), y.into(), z.into());
                        let n = solids.iter().filter(|s| s.inflated(reach).contains_closed(&p)).count();
                        deepest = deepest.max(n);
                    }
                }
            }
            prop_assert_eq!(most_in_reach(&solids, &Vector3::repeat(reach)), deepest);
        }

        /// Every solid that a box of the reach's half-widths around a point meets is counted.
        #[test]
        fn a_solid_within_reach_of_a_point_is_counted(solids in boxes(), p in (-3.0..13.0f64, -3.0..13.0f64, -3.0..13.0f64)) {
            let (p, reach) = (Point::new(p.0, p.1, p.2), Vector3::new(2.5, 1.5, 3.0));
            let around = Cuboid { min: p - reach, max: p + reach };
            let near = solids.iter().filter(|s| s.meets(&around)).count();
            prop_assert!(near <= most_in_reach(&solids, &reach));
        }

        /// The trust region keeps the solids in reach to the most asked for, and is the widest
        /// that does (a decimetre wider meets more), unless the least region meets more.
        #[test]
        fn the_trust_region_is_the_widest_that_keeps_the_solids_to_the_most(solids in boxes(), most in 0..4usize) {
            let reach = Vector3::new(6.0, 6.0, 4.0);
            let (least, r) = (1.0, 6.0);
            let (trust, slots) = trust_region(&solids, &reach, least, most);
            let at = |w: f64| most_in_reach(&solids, &Vector3::new(reach.x.min(w), reach.y.min(w), reach.z));
            prop_assert_eq!(slots, at(trust));
            if trust.is_infinite() {
                prop_assert!(at(r) <= most);
            } else if trust > least {
                prop_assert!(slots <= most);
                prop_assert!(at(trust + 0.2) > most);
            } else {
                prop_assert!(slots > most || at(least + 0.2) > most);
            }
        }
    }

    #[test]
    fn the_sizes_cover_every_count_at_most_twice_over() {
        for most in 0..=40 {
            let sizes: Vec<usize> = obstacle_sizes(most).collect();
            assert_eq!(sizes.last(), Some(&most), "{sizes:?}");
            assert!(sizes.windows(2).all(|w| w[0] < w[1]), "{sizes:?}");
            for k in 1..=most {
                let fit = sizes.iter().find(|&&s| s >= k).expect("a size");
                assert!(*fit < 2 * k.max(2), "{k} in {fit} of {sizes:?}");
            }
        }
    }
}
