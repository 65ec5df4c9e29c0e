//! The link between onboard and the flight controller (host-sim in tests): the messages and
//! the iceoryx2 services that carry them (docs/protocol.md). Both sides build on this crate
//! alone, so neither sees the other's code, only what crosses shared memory.
//!
//! - [`contract`]: the messages both sides exchange, and the checks of their version and codes.
//! - [`services`]: the services, opened in one place with one set of QoS settings, and the
//!   errors of opening them (one per operation, each carrying iceoryx2's own error).
//! - [`cleanup`]: dead nodes removed at start, and nothing left behind after a clean exit.
//! - [`signals`]: SIGINT and SIGTERM kept even when they come while the ports are made.

pub mod cleanup;
pub mod contract;
pub mod services;
pub mod signals;
