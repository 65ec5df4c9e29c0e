//! host-sim: the simulator of the flight controller and vehicle, and the judge of flights.
//!
//! For now it reports a mission's zones ([`zones_report`]); the simulator and the judge come
//! with the mission-planner and iceoryx2 issues.

pub mod judge;
pub mod nominal;
pub mod plots;
pub mod trajectory;
pub mod zones_report;
