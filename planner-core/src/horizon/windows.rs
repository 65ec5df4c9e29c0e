//! The windows a [`Horizon`](super::Horizon) plans with: one [`Window`] and its
//! [`BranchAndBound`] for every number of obstacle and target slots up to the settings'
//! capacity, all built at the start, so that each period is solved in the window whose slots
//! it fills (docs/design.md §4, Sized windows).
//!
//! A slot left empty costs the search as much as a full one: its binaries are fixed and its
//! rows slack, but they stay in clarabel's KKT system, which is factorised at every
//! interior-point iteration of every node (about 60% of a window's time). At `N = 10` with
//! three obstacle slots a window has 1,275 rows; with the one obstacle a building alone is,
//! 775. The optimum is the same in either (the empty slots' rows hold at every point).

use crate::bnb::{BnbSettings, BranchAndBound};
use crate::window::{Window, WindowConfig, WindowInputs, WindowWeights};

use super::HorizonError;
use crate::dynamics::Dynamics;
use crate::geometry::Cuboid;

/// A window and the search built for its structure.
pub(super) struct SizedWindow {
    pub window: Window,
    pub bnb: BranchAndBound,
}

/// One [`SizedWindow`] per `(obstacle slots, target slots)` in `0..=capacity`.
pub(super) struct Windows {
    /// Indexed by `obstacles * (targets + 1) + targets` of the capacity.
    sized: Vec<SizedWindow>,
    capacity: WindowConfig,
    /// The window of the last [`fit`](Self::fit).
    current: usize,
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
        let mut sized = Vec::with_capacity((capacity.obstacles + 1) * (capacity.targets + 1));
        for obstacles in 0..=capacity.obstacles {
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
                let mut search =
                    BranchAndBound::new(window.miqp(), bnb).map_err(HorizonError::Solver)?;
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
        Ok(Self {
            current: sized.len() - 1,
            sized,
            capacity,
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
        let o = obstacles.min(self.capacity.obstacles);
        let t = targets.min(self.capacity.targets);
        self.current = o * (self.capacity.targets + 1) + t;
        &mut self.sized[self.current]
    }

    /// The window of the last [`fit`](Self::fit).
    pub fn current(&mut self) -> &mut SizedWindow {
        &mut self.sized[self.current]
    }
}
