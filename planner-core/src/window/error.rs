//! Why a window cannot be built, or cannot take one period's data.

use crate::miqp::MiqpError;

/// Why [`Window::new`](super::Window::new) cannot build a window.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindowBuildError {
    /// No steps, or more than [`MAX_WINDOW_STEPS`](crate::limits::MAX_WINDOW_STEPS).
    #[error("more steps than the window has slots")]
    Steps,
    /// A structural error of the underlying problem (a bug, never bad input).
    #[error("window structure: {0}")]
    Miqp(#[from] MiqpError),
}

/// Why [`Window::update`](super::Window::update) refuses one period's data, or finds the
/// window infeasible before any solve (the presolve at a node, too).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindowUpdateError {
    /// More targets or obstacles than slots.
    #[error("more {0} than the window has slots")]
    Capacity(&'static str),
    /// A required (or terminal) target lies out of reach of every step that could visit it.
    #[error("target {0} is out of reach")]
    TargetOutOfReach(usize),
    /// Obstacle `.0` blocks every face at step `.1` for every reachable position.
    #[error("obstacle {0} blocks step {1}")]
    Blocked(usize, usize),
    /// The state, the last input or an aim is NaN or infinite.
    #[error("the state, the last input or an aim is not finite")]
    NotFinite,
    /// No aim was given (`WindowInputs::aims` is empty).
    #[error("no aim for the path error")]
    NoAim,
    /// Target `.0` is held ([`TargetMode::Hold`](super::TargetMode::Hold)) but is not the
    /// last one.
    #[error("target {0} is held but not the last")]
    HeldNotLast(usize),
    /// A structural error of the underlying problem (a bug, never bad input).
    #[error("window structure: {0}")]
    Miqp(#[from] MiqpError),
}
