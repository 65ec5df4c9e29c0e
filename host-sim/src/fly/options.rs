//! How `host-sim fly` runs: its options and the constants of the flight controller's loop.

use std::path::PathBuf;
use std::time::Duration;

use searchplan_link::services::LinkConfig;

use crate::disturbance::Disturbances;

/// States per second of FC time.
pub const STATE_RATE_HZ: f64 = 50.0;
/// How long the FC waits, in lock-step, for the setpoint answering a state (wall time).
/// Three seconds, raised from one when lock-step timeouts in `tests/tests/fly.rs` were taken
/// for slow answers (a journal sync was suspected). The cause was a first state sent before
/// onboard's state listener existed, whose answer came only with the next state
/// (`Ports::await_onboard` in `ports.rs` now waits for the listener);
/// answers came within 240 ms in the flights measured since (docs/results.md, stop 17).
pub const LOCK_STEP_WAIT: Duration = Duration::from_secs(3);
/// How long the failsafe holds after the child died before the flight ends, FC seconds.
pub const DEAD_PLANNER_HOLD_S: f64 = 2.0;
/// Speed below which the vehicle rests, m/s.
pub const REST_SPEED_MPS: f64 = 0.2;
/// How long an aborted flight waits for the vehicle to rest before it ends anyway, FC
/// seconds (an overpowered vehicle never does).
pub const ABORT_SETTLE_S: f64 = 10.0;
/// How far below the world's floor the vehicle has crashed, metres (the judge's position
/// tolerance is far below it).
pub const CRASH_DEPTH_M: f64 = 0.1;
/// How long the FC waits for onboard to come up, wall time.
pub const STARTUP_WAIT: Duration = Duration::from_secs(30);

/// The normalised thrust that hovers, of the simulated autopilot (`--link mavlink`): PX4's
/// default `MPC_THR_HOVER`. It scales the thrust of `ATTITUDE_TARGET`; the bridge is told it.
pub const HOVER_THRUST: f64 = 0.5;

/// How the flight controller talks to onboard.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LinkKind {
    /// Over iceoryx2, as onboard's peer (docs/protocol.md).
    #[default]
    Iceoryx2,
    /// As an autopilot over MAVLink v2 on UDP loopback, with `searchplan-bridge` between it
    /// and onboard (docs/protocol.md, "MAVLink").
    Mavlink,
}

/// How `host-sim fly` runs.
#[derive(Debug, Clone)]
pub struct FlyOptions {
    /// `Some(X)`: real time times X; `None`: lock-step.
    pub speed: Option<f64>,
    /// The onboard executable (default: beside this one).
    pub onboard: Option<PathBuf>,
    /// iceoryx2 prefix (default: unique per run).
    pub prefix: Option<String>,
    /// iceoryx2 root (default: a fresh temporary folder, removed after).
    pub root: Option<PathBuf>,
    /// Use an onboard already running under the prefix.
    pub connect: bool,
    /// iceoryx2 to onboard, or MAVLink to the bridge.
    pub link_kind: LinkKind,
    /// The bridge executable (default: `searchplan-bridge` beside this one).
    pub bridge: Option<PathBuf>,
    /// Wind, noise, latency, drops.
    pub disturbances: Disturbances,
    /// Extra arguments for a child onboard (`--max-nodes`, `--budget-share`...).
    pub onboard_args: Vec<String>,
    /// End of the flight, FC seconds (default `4 T dT`: a flight that overruns `T`, or
    /// restarts its planner, still ends in a verdict on the whole search).
    pub time_limit_s: Option<f64>,
    /// SIGKILL the child at this FC time.
    pub kill_onboard_at_s: Option<f64>,
    /// Start a new child this long after the kill, FC seconds.
    pub restart_onboard_after_s: Option<f64>,
    /// Stop publishing states at this FC time...
    pub pause_at_s: Option<f64>,
    /// ...for this long, FC seconds.
    pub pause_for_s: f64,
}

impl FlyOptions {
    /// The link of this flight: the given prefix and root, or defaults unique to this
    /// process (prefix `sp_fly_<pid>_`, root `<temp>/searchplan-fly-<pid>`); and whether the
    /// root is the flight's own, to be removed after it.
    pub fn link(&self) -> (LinkConfig, bool) {
        let pid = std::process::id();
        let prefix = self
            .prefix
            .clone()
            .unwrap_or_else(|| format!("sp_fly_{pid}_"));
        let (root, own_root) = match &self.root {
            Some(r) => (r.clone(), false),
            None => (
                std::env::temp_dir().join(format!("searchplan-fly-{pid}")),
                true,
            ),
        };
        let link = LinkConfig {
            prefix,
            root: Some(root),
        };
        (link, own_root)
    }
}
