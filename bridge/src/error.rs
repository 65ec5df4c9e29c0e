//! Why the bridge stops (one error per failure, each with its cause as `source()`), and
//! the count of what it refused without stopping.

use iceoryx2::port::SendError;
use searchplan_link::cleanup::CleanupError;
use searchplan_link::contract::VersionMismatch;
use searchplan_link::services::{NodeError, PortError, ServiceError};

use crate::mapping::{InputError, OutputError};
use crate::udp::{IoError, OpenError};

/// Why the bridge could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The dead nodes of the domain could not be removed.
    #[error(transparent)]
    Cleanup(#[from] CleanupError),
    /// The node could not be created.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// onboard's services could not be opened.
    #[error(transparent)]
    Services(#[from] ServiceError),
    /// A port could not be created (another flight controller holds the state, say).
    #[error(transparent)]
    Port(#[from] PortError),
    /// The MAVLink socket could not be opened.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// The MAVLink socket failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// A state could not be published.
    #[error("state send: {0:?}")]
    StateSend(#[source] SendError),
}

/// Input refused and dropped, counted; the first of each kind is logged.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Refusals {
    /// MAVLink messages from the autopilot with a bad field.
    pub input: u64,
    /// Setpoints that could not be encoded.
    pub output: u64,
    /// Setpoints of another contract version.
    pub version: u64,
}

impl Refusals {
    /// A refused MAVLink message.
    pub fn input(&mut self, e: &InputError) {
        Self::count(&mut self.input, e);
    }

    /// A refused setpoint.
    pub fn output(&mut self, e: &OutputError) {
        Self::count(&mut self.output, e);
    }

    /// A setpoint of another contract version.
    pub fn version(&mut self, e: &VersionMismatch) {
        Self::count(&mut self.version, e);
    }

    fn count(n: &mut u64, e: &dyn std::fmt::Display) {
        *n += 1;
        if n.is_power_of_two() {
            eprintln!("searchplan-bridge: dropped ({n} so far of this kind): {e}");
        }
    }
}
