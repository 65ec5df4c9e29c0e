//! host-sim: the simulator of the flight controller and vehicle, and the judge of flights.
//!
//! - [`zones_report`]: a mission's zones.
//! - [`nominal`]: `host-sim plan`, a flight on the nominal model without IPC.
//! - [`vehicle`], [`controller`], [`disturbance`] (with [`turbulence`]), [`fc`]: the flight
//!   controller and the vehicle; [`fly`]: `host-sim fly`, the flight controller against the
//!   onboard process.
//! - [`judge`], [`trajectory`], [`plots`]: what a flight is judged and drawn from;
//!   [`report`]: the [`report::Report`] every flight is reported with (`report.json`).
//! - [`fleet`]: a fleet's search shared out, its vehicles planned or flown, judged as one.
//! - [`reference`]: `host-sim plan --reference`, Program P2 over the whole horizon, by our
//!   branch-and-bound or by [`scip`].

pub mod controller;
pub mod disturbance;
pub mod fc;
pub mod fleet;
pub mod fly;
pub mod judge;
pub mod nominal;
pub mod plots;
pub mod qgc;
pub mod reference;
pub mod report;
pub mod scip;
pub mod trajectory;
pub mod turbulence;
pub mod vehicle;
pub mod zones_report;
