//! Why `host-sim fly` could not fly: one variant per failure, each keeping what failed
//! as its [`source`](core::error::Error::source).

use std::io;
use std::path::PathBuf;

use iceoryx2::port::{LoanError, SendError};
use planner_core::horizon::PlanError;
use planner_core::mission::{MissionError, UploadError};
use planner_core::route::RouteError;
use searchplan_link::cleanup::CleanupError;
use searchplan_link::services::{NodeError, PortError, ServiceError};

use crate::report::WriteError;

/// Why `fly` could not fly.
#[derive(Debug, thiserror::Error)]
pub enum FlyError {
    /// The SIGINT and SIGTERM handlers a flight needs could not be installed.
    #[error(transparent)]
    Signals(#[from] searchplan_link::signals::InstallError),
    /// The ground rehearsal of the candidates failed.
    #[error("rehearsal: {0}")]
    Rehearsal(#[source] PlanError),
    /// The mission refused the flight plan the rehearsal chose (boxed: a [`MissionError`]
    /// carries its field path inline).
    #[error("flight plan refused: {0}")]
    FlightPlan(#[source] Box<MissionError>),
    /// No route for onboard's settings.
    #[error("no route: {0}")]
    Route(#[source] RouteError),
    /// The iceoryx2 root folder could not be made.
    #[error("root {}: {source}", path.display())]
    Root {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// The mission could not be written as TOML for the child onboard.
    #[error("cannot write the mission: {0}")]
    MissionText(#[source] toml::ser::Error),
    /// The mission file for the child onboard could not be written.
    #[error("{}: {source}", path.display())]
    MissionFile {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// The onboard executable beside this one could not be found.
    #[error("cannot find onboard: {0}")]
    OnboardPath(#[source] io::Error),
    /// The bridge executable beside this one could not be found.
    #[error("cannot find searchplan-bridge: {0}")]
    BridgePath(#[source] io::Error),
    /// The onboard child could not be started.
    #[error("cannot start {}: {source}", path.display())]
    Start {
        /// The executable.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// The dead nodes of the domain could not be removed.
    #[error(transparent)]
    Cleanup(#[from] CleanupError),
    /// The FC's node could not be created.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// onboard's services could not be opened.
    #[error(transparent)]
    Services(#[from] ServiceError),
    /// A port on onboard's services could not be created.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The simulated autopilot's MAVLink socket could not be opened.
    #[error("autopilot: {0}")]
    MavlinkOpen(#[from] searchplan_bridge::udp::OpenError),
    /// The simulated autopilot's MAVLink socket failed.
    #[error("autopilot: {0}")]
    Mavlink(#[from] searchplan_bridge::udp::IoError),
    /// The bridge did not come up within [`STARTUP_WAIT`](super::STARTUP_WAIT), or exited.
    #[error("the bridge did not come up (no heartbeat, or no state publisher)")]
    BridgeNotUp,
    /// The onboard child exited before it came up.
    #[error("onboard exited before it came up")]
    ExitedBeforeUp,
    /// onboard did not come up within [`STARTUP_WAIT`](super::STARTUP_WAIT), or the wait
    /// was interrupted.
    #[error("onboard did not come up")]
    NotUp,
    /// A state could not be sent.
    #[error("state send: {0:?}")]
    StateSend(#[source] SendError),
    /// The mission could not be encoded for the upload.
    #[error("cannot encode the mission: {0}")]
    Encode(#[source] UploadError),
    /// No room for the mission upload.
    #[error("upload loan: {0:?}")]
    UploadLoan(#[source] LoanError),
    /// The mission upload could not be sent.
    #[error("upload send: {0:?}")]
    UploadSend(#[source] SendError),
    /// onboard rejected the mission; its reason.
    #[error("mission rejected: {0}")]
    Rejected(String),
    /// SIGINT or SIGTERM during the upload.
    #[error("interrupted")]
    Interrupted,
    /// onboard did not answer the upload within [`STARTUP_WAIT`](super::STARTUP_WAIT).
    #[error("no answer to the mission upload")]
    NoUploadAnswer,
    /// The report, the trajectory or the plots could not be written.
    #[error("{0}")]
    Write(#[from] WriteError),
}
