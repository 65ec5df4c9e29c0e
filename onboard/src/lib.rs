//! The onboard planner process: the rolling horizon of planner-core between the flight
//! controller and the ground, over iceoryx2 shared memory.
//!
//! - [`contract`]: the messages both sides exchange.
//! - [`link`]: the services, opened in one place with one set of QoS settings.

pub mod contract;
pub mod link;
