//! # planner-core
//!
//! The fixed-memory core of searchplan: the model of Papaioannou et al., "Towards Automated
//! 3D Search Planning for Emergency Response Missions" (2021), and the pieces that make it
//! solvable on a companion computer.
//!
//! Where each part of the paper lives:
//!
//! | paper | module |
//! |---|---|
//! | eq `cuboid_def`, compound objects (sec 4.3) | [`geometry`] |
//! | eq `agent_dynamics`, condensed dynamics of Program P2 | [`dynamics`] |
//! | eqs `camera_model`, `pd`, `conf` (sec 4.2) | [`camera`] |
//! | 3D zone construction (sec 5.2.1) | [`zones`] |
//! | the searchable surface of a compound object of interest (sec 3) | [`surface`] |
//! | line of sight from a zone region to its cell (not in the paper) | [`visibility`] |
//! | where the vehicle can go: free space reachable from the start (not in the paper) | [`free_space`] |
//! | mission specification (sec 5, 6.1) | [`mission`] |
//! | reachable sets for presolve and big-M | [`reach`] |
//! | watching the rolling horizon's progress, escalating, aborting | [`progress`] |
//! | travel time under the bounds of eq `agent_dynamics`, around obstacles (O_1, O_2) | [`travel`] |
//! | visit order of the zone cubes (open path, travel-time metric) | [`sequence`] |
//! | zone choice (S_5, S_6) and the route through the chosen zones' cubes (feature `std`) | `route` |
//! | fixed capacities | [`limits`] |
//! | the rows of Program P2 that window and reference share: variables, eq `agent_dynamics`, face big-M rows (S_1, S_2, G_1, G_2, O_1, O_2), eqs `PEP`, `IFP` (feature `solver`) | `formulation` |
//! | one rolling-horizon window of Program P2 (feature `solver`) | `window` |
//! | sparse MIQP, LP files, branch-and-bound (feature `solver`) | `miqp`, `lp`, `bnb` |
//! | the rolling horizon that flies the route, window by window (feature `solver`) | `horizon` |
//! | the route order and look-ahead chosen by flying them on the nominal model | `rehearsal` |
//!
//! The crate is `#![no_std]` unless the `std` feature is on. The model modules allocate
//! nothing: every collection is a `heapless` one whose capacity is a constant of [`limits`].
//! The solver modules (feature `solver`, which needs std for clarabel) allocate their storage
//! once, when a window is built, and never after. The route (`route`, feature `std`) needs
//! no solver, but allocates.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod camera;
pub mod dynamics;
pub mod free_space;
pub mod geometry;
pub mod limits;
pub mod mission;
pub mod progress;
pub mod reach;
pub mod sequence;
pub mod surface;
pub mod travel;
pub mod visibility;
pub mod zones;

#[cfg(feature = "std")]
pub mod fleet;
#[cfg(feature = "std")]
pub mod route;

#[cfg(feature = "solver")]
pub mod bnb;
#[cfg(feature = "solver")]
pub mod formulation;
#[cfg(feature = "solver")]
pub mod horizon;
#[cfg(feature = "solver")]
pub mod lp;
#[cfg(feature = "solver")]
pub mod miqp;
#[cfg(feature = "solver")]
pub mod reference;
#[cfg(feature = "solver")]
pub mod rehearsal;
#[cfg(feature = "solver")]
pub mod window;
