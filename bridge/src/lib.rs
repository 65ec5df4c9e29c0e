//! The bridge between onboard's iceoryx2 services (`searchplan_link`, docs/protocol.md) and
//! an autopilot speaking MAVLink v2 over UDP (PX4, ArduPilot, or host-sim's simulated one):
//! `LOCAL_POSITION_NED` in as `VehicleState`, `Setpoint` out as
//! `SET_POSITION_TARGET_LOCAL_NED`, pictures as camera commands and their acknowledgement.
//!
//! - [`frame`]: ENU <-> NED for vectors, yaws and quaternions.
//! - [`mapping`]: each message of the mapping, checked, without I/O.
//! - [`mode`]: when to ask PX4 for offboard or ArduPilot for GUIDED.
//! - [`udp`]: the MAVLink socket, and the count of garbage.
//! - [`bridge`]: the loop.
//! - [`error`]: why the bridge stops, and what it refused without stopping.

pub use mavlink;

pub mod bridge;
pub mod error;
pub mod frame;
pub mod mapping;
pub mod mode;
pub mod udp;
