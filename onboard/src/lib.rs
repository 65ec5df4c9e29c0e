//! The onboard planner process: the rolling horizon of planner-core between the flight
//! controller and the ground, over iceoryx2 shared memory (docs/protocol.md). The messages
//! and the services that carry them are the [`searchplan_link`] crate's, shared with the
//! flight controller.
//!
//! - [`config`]: the command line and the settings it gives.
//! - [`safety`]: which states the planner may trust, and why it holds otherwise.
//! - [`estimate`]: the states filtered when the sensor is noisy.
//! - [`observer`]: the unmodelled force (wind) estimated, which the windows plan with.
//! - [`push`]: a vehicle pushed off its plans beyond what the flight controller holds.
//! - [`setpoint`]: setpoints interpolated from the plan of the last period.
//! - [`streaming`]: the solver's clock that keeps the setpoints going during a solve.
//! - [`flight`]: one mission being flown (route, horizon, periods, heading).
//! - [`shutter`]: the pictures owed, carried on the setpoints until acknowledged.
//! - [`journal`]: the record of the pictures taken, which a restarted onboard resumes from.
//! - [`pilot`]: what onboard does with each message: modes, holds, status, uploads.
//! - [`runner`]: the iceoryx2 `WaitSet` loop around the pilot.

pub mod config;
pub mod estimate;
pub mod flight;
pub mod journal;
mod log;
pub mod observer;
pub mod pilot;
pub mod push;
pub mod runner;
pub mod safety;
pub mod setpoint;
pub mod shutter;
pub mod streaming;
