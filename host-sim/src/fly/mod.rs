//! `host-sim fly`: the flight controller and vehicle against the onboard process, over
//! iceoryx2 (docs/protocol.md).
//!
//! - The FC ticks at [`STATE_RATE_HZ`]; tick `k` is at FC time `k / 50` s exactly (no
//!   accumulation, so step instants are exact multiples of `dT`). Each tick it drains
//!   statuses and setpoints, publishes the state (noisy, see [`crate::disturbance`]), and in
//!   lock-step waits up to [`LOCK_STEP_WAIT`] of wall time for the setpoint answering it.
//!   When an answer does not come, the FC goes on at real-time pace (no more waiting) until
//!   setpoints come again, so a dead planner costs wall time once, not per tick, and the
//!   failsafe holds after 0.5 s as on a real vehicle. With `--speed X` it runs X times real
//!   time and never waits.
//! - onboard is started as a child (`--mission`, `--prefix`, `--root`, passthroughs), or with
//!   `--connect` an onboard already running under the prefix is used and the mission is
//!   uploaded (resent every 0.5 s until answered; a reject ends the run).
//! - The flight ends when the planner says Done and the vehicle rests in the goal
//!   (speed < 0.2 m/s), when it aborted the flight and the vehicle rests (or
//!   [`ABORT_SETTLE_S`] after the abort, for a vehicle that cannot), when the vehicle went
//!   [`CRASH_DEPTH_M`] below the ground, at the time limit (`4 T dT` by default), or when the
//!   child died and the failsafe has held [`DEAD_PLANNER_HOLD_S`].
//! - Fault injection for tests: `--kill-onboard-at S` sends SIGKILL to the child at FC time
//!   S, `--restart-onboard-after S` starts a new one S later; `--pause-at S --pause-for S`
//!   stops publishing states for a while.
//!
//! - `options`: [`FlyOptions`] and the loop's constants; `flown`: [`FlownFlight`], what a
//!   flight gives back, and its report.
//! - `ports`: the FC's ports on onboard's services, the wait for onboard, the upload.
//! - `child`: the onboard child.
//! - `session`: the flight, tick by tick.
//! - `error`: why `fly` could not fly.

mod autopilot;
mod child;
mod error;
mod flown;
mod options;
mod ports;
mod session;

use std::path::Path;
use std::time::{Duration, Instant};

use planner_core::horizon::{plan_flight, HorizonSettings};
use planner_core::mission::Mission;
use planner_core::rehearsal::choose;
use planner_core::route::{Route, Searched};
use searchplan_link::services::LinkConfig;

use crate::report::RehearsalFigures;

use autopilot::Autopilot;
use child::{Onboard, MISSION_FILE};
pub use error::FlyError;
pub use flown::FlownFlight;
pub use options::{
    FlyOptions, LinkKind, ABORT_SETTLE_S, CRASH_DEPTH_M, DEAD_PLANNER_HOLD_S, HOVER_THRUST,
    LOCK_STEP_WAIT, REST_SPEED_MPS, STARTUP_WAIT, STATE_RATE_HZ,
};
use ports::Ports;
use session::Session;

/// A mission rehearsed on the ground for onboard, as `plan` rehearses it.
pub struct Rehearsed {
    /// The mission, carrying the chosen flight plan.
    pub mission: Mission,
    /// What was rehearsed and chosen.
    pub figures: RehearsalFigures,
}

/// Rehearses the candidates of `mission` with onboard's default settings (`max_nodes`
/// as passed to it) on the nominal model ([`planner_core::rehearsal::choose`]) and returns
/// the mission carrying the chosen flight plan, for upload.
pub fn rehearse_for_onboard(
    mission: &Mission,
    max_nodes: Option<u64>,
) -> Result<Rehearsed, FlyError> {
    let mut settings = HorizonSettings::default();
    if let Some(n) = max_nodes {
        settings.max_nodes = n;
    }
    let started = Instant::now();
    let max_steps = 2 * usize::from(mission.horizon_steps);
    let choice = choose(mission, &settings, max_steps).map_err(FlyError::Rehearsal)?;
    let mission = mission
        .with_flight_plan(Some(choice.chosen.flight_plan()))
        .map_err(|e| FlyError::FlightPlan(Box::new(e)))?;
    let mut figures = RehearsalFigures::of(&choice);
    figures.wall_s = Some(started.elapsed().as_secs_f64());
    Ok(Rehearsed { mission, figures })
}

/// Flies `mission` against onboard: a child onboard reads it, flight plan included, from
/// `mission.toml` in the root folder; a connected one has it uploaded.
pub fn fly(mission: &Mission, opts: &FlyOptions) -> Result<FlownFlight, FlyError> {
    // From here on SIGINT and SIGTERM end the flight cleanly, never lost (before, nothing is
    // shared and they end the process at once).
    searchplan_link::signals::install()?;
    // The route onboard flies: its own defaults, as the mission's flight plan amends them.
    let (route, _) = plan_flight(mission, &HorizonSettings::default(), &Searched::default())
        .map_err(FlyError::Route)?;
    let (link, own_root) = opts.link();
    let (prefix, root) = (link.prefix, link.root.unwrap_or_default());
    std::fs::create_dir_all(&root).map_err(|source| FlyError::Root {
        path: root.clone(),
        source,
    })?;
    let result = fly_in(mission, opts, route, &prefix, &root);
    if !opts.connect {
        // The child's mission file and its journal of pictures (the default one) are this
        // flight's: a later flight resumes nothing from them.
        for file in [
            root.join(MISSION_FILE),
            root.join(format!("{prefix}progress")),
        ] {
            std::fs::remove_file(file).ok();
        }
    }
    // The FC's node is gone with `fly_in`'s ports, the child onboard has exited: what
    // iceoryx2 keeps after them goes too, unless a connected onboard still runs there.
    // A leftover is logged: it does not take the flight's verdict away.
    let link = LinkConfig {
        prefix,
        root: Some(root.clone()),
    };
    if let Err(e) = link.remove_leftovers() {
        eprintln!("host-sim: {e}");
    }
    if own_root {
        std::fs::remove_dir_all(&root).ok();
    }
    result
}

/// Flies `mission` with the link under `prefix` and `root`: opens the ports, starts (or
/// connects to and uploads to) onboard, and flies the session.
fn fly_in(
    mission: &Mission,
    opts: &FlyOptions,
    route: Route,
    prefix: &str,
    root: &Path,
) -> Result<FlownFlight, FlyError> {
    let mavlink = opts.link_kind == LinkKind::Mavlink;
    let ports = Ports::open(prefix, root, !mavlink)?;
    let mut onboard = if opts.connect {
        Onboard::connected()
    } else {
        Onboard::spawn(mission, opts, prefix, root)?
    };
    let mut autopilot = None;
    let mut bridge = None;
    if mavlink {
        let a = Autopilot::open(mission.dynamics.mass_kg, HOVER_THRUST, 0)?;
        bridge = Some(Onboard::bridge(
            opts,
            bridge_args(mission, opts, &a, prefix, root),
        )?);
        autopilot = Some(a);
    }
    ports.await_onboard(&mut onboard)?;
    if let (Some(a), Some(b)) = (&mut autopilot, &mut bridge) {
        await_bridge(&ports, a, b)?;
    }
    if opts.connect {
        ports.upload(mission)?;
    }
    let flown = Session::new(mission, opts, &ports, onboard, autopilot).run(route);
    drop(bridge);
    flown
}

/// The bridge's command line: MAVLink to `autopilot`'s port, PX4's rules, onboard's domain,
/// the vehicle's mass and hover thrust, lock-step unless `--speed`.
fn bridge_args(
    mission: &Mission,
    opts: &FlyOptions,
    autopilot: &Autopilot,
    prefix: &str,
    root: &Path,
) -> Vec<String> {
    let mut args: Vec<String> = vec![
        "--mavlink".into(),
        format!("udpout:127.0.0.1:{}", autopilot.port()),
        "--mass-kg".into(),
        mission.dynamics.mass_kg.to_string(),
        "--hover-thrust".into(),
        HOVER_THRUST.to_string(),
        "--autopilot".into(),
        "px4".into(),
        "--prefix".into(),
        prefix.to_owned(),
        "--root".into(),
        root.to_string_lossy().into_owned(),
    ];
    if opts.speed.is_none() {
        args.push("--lock-step".into());
    }
    args
}

/// Waits up to [`STARTUP_WAIT`] for the bridge: its heartbeat over MAVLink and its state
/// publisher on iceoryx2.
fn await_bridge(
    ports: &Ports,
    autopilot: &mut Autopilot,
    bridge: &mut Onboard,
) -> Result<(), FlyError> {
    let started = Instant::now();
    while !(autopilot.bridge_heard() && ports.state_published()) {
        if bridge.died() || started.elapsed() > STARTUP_WAIT {
            return Err(FlyError::BridgeNotUp);
        }
        autopilot.wait(Duration::from_millis(10))?;
    }
    Ok(())
}
