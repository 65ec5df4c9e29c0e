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
//!   (speed < 0.2 m/s), at the time limit (`2 T dT` by default), or when the child died
//!   and the failsafe has held [`DEAD_PLANNER_HOLD_S`].
//! - Fault injection for tests: `--kill-onboard-at S` sends SIGKILL to the child at FC time
//!   S, `--restart-onboard-after S` starts a new one S later; `--pause-at S --pause-for S`
//!   stops publishing states for a while.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use nalgebra::Vector3;
use planner_core::horizon::{plan_flight, HorizonSettings, PlanSource, Route};
use planner_core::limits::MAX_MISSION_BYTES;
use planner_core::mission::Mission;
use searchplan_link::contract::{
    HoldReason, PlanSourceCode, PlannerMode, PlannerStatus, UploadFrame, VehicleState,
    CONTRACT_VERSION,
};
use searchplan_link::services::{open_services, upload_publisher, LinkConfig};
use serde::Serialize;

use crate::disturbance::{Disturbances, SplitMix64};
use crate::fc::{FlightController, TrackingFigures};
use crate::nominal::{PeriodFigures, Planning, Quantiles, RehearsalFigures, Report};
use crate::trajectory::{Sample, Trajectory};
use planner_core::rehearsal::choose;

/// States per second of FC time.
pub const STATE_RATE_HZ: f64 = 50.0;
/// How long the FC waits, in lock-step, for the setpoint answering a state (wall time).
pub const LOCK_STEP_WAIT: Duration = Duration::from_secs(1);
/// How long the failsafe holds after the child died before the flight ends, FC seconds.
pub const DEAD_PLANNER_HOLD_S: f64 = 2.0;
/// Speed below which the vehicle rests, m/s.
pub const REST_SPEED_MPS: f64 = 0.2;
/// How long the FC waits for onboard to come up, wall time.
pub const STARTUP_WAIT: Duration = Duration::from_secs(30);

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

/// Why a flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The planner said Done and the vehicle rests in the goal.
    Done,
    /// The time limit.
    TimeLimit,
    /// The child onboard died; the failsafe held.
    OnboardDied,
    /// SIGINT or SIGTERM.
    Interrupted,
    /// onboard aborted the flight: no progress at its highest escalation.
    PlannerAborted,
}

/// Figures of the link, for `report.json` under `link`.
#[derive(Debug, Clone, Serialize)]
pub struct LinkFigures {
    /// Lock-step or real time.
    pub lock_step: bool,
    /// Why the flight ended.
    pub end: EndReason,
    /// Wall time from a state's publish to the setpoint answering it (lock-step), ms.
    pub round_trip_ms: Quantiles,
    /// Wall time between consecutive setpoints received, ms.
    pub setpoint_gap_ms: Quantiles,
    /// Longest FC time without a setpoint received, seconds.
    pub setpoint_gap_fc_max_s: f64,
    /// States published.
    pub states_published: u64,
    /// States lost on purpose (`--drop-rate`).
    pub states_dropped: u64,
    /// Setpoints received.
    pub setpoints_received: u64,
    /// Setpoints lost on purpose (`--drop-rate`).
    pub setpoints_dropped: u64,
    /// Setpoints refused (version, mode, non-finite).
    pub setpoints_refused: u64,
    /// States whose answer did not come within the lock-step wait.
    pub lock_step_timeouts: u64,
    /// Statuses received.
    pub statuses: u64,
    /// Hold reasons seen in statuses (names), in order of first appearance.
    pub hold_reasons_seen: Vec<String>,
    /// Planner modes seen in statuses (names), in order of first appearance.
    pub modes_seen: Vec<String>,
    /// Failsafe holds of the FC.
    pub failsafe: FailsafeFigures,
    /// The camera's pictures, as the FC and onboard count them.
    pub pictures: PictureFigures,
    /// The FC's tracking error over the ticks that flew a Track setpoint.
    pub tracking: TrackingFigures,
    /// FC time of the end, seconds.
    pub end_time_s: f64,
    /// Wall time of the flight, seconds.
    pub wall_s: f64,
}

/// The FC's failsafe holds.
#[derive(Debug, Clone, Serialize)]
pub struct FailsafeFigures {
    /// Times it engaged.
    pub engaged: u32,
    /// FC time of the first engagement, seconds.
    pub first_engaged_s: Option<f64>,
    /// FC time spent in it, seconds.
    pub held_s: f64,
    /// Largest distance from the hold point while holding, metres (braking included).
    pub max_excursion_m: f64,
    /// Largest distance from the hold point from 5 s after engaging, metres.
    pub max_drift_after_5s_m: f64,
}

/// The pictures: taken by the FC, and onboard's account in its last status.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PictureFigures {
    /// Pictures the FC took (its `shots_taken` at the end).
    pub taken: u32,
    /// Pictures onboard still owed in its last status (triggered, not acknowledged).
    pub owed_at_end: u32,
    /// Pictures onboard refused (too many unacknowledged), by its last status.
    pub refused: u32,
}

impl LinkFigures {
    /// A line for a person.
    pub fn summary(&self) -> String {
        format!(
            "  link: {}, end {:?} at {:.2} s; round trip {:.2} / {:.2} ms (median / p99), \
             setpoint gaps max {:.0} ms wall, {:.2} s FC; {} lock-step timeouts; failsafe \
             engaged {} times ({:.1} s); pictures {} taken, {} owed at the end, {} refused; \
             tracking error {:.2} / {:.2} / {:.2} m (median / p99 / max)\n",
            if self.lock_step {
                "lock-step"
            } else {
                "real time"
            },
            self.end,
            self.end_time_s,
            self.round_trip_ms.median,
            self.round_trip_ms.p99,
            self.setpoint_gap_ms.max,
            self.setpoint_gap_fc_max_s,
            self.lock_step_timeouts,
            self.failsafe.engaged,
            self.failsafe.held_s,
            self.pictures.taken,
            self.pictures.owed_at_end,
            self.pictures.refused,
            self.tracking.median_m,
            self.tracking.p99_m,
            self.tracking.max_m,
        )
    }
}

/// A flown `fly`: samples, every status and the link's figures.
pub struct FlownFlight {
    /// One sample per FC tick.
    pub trajectory: Trajectory,
    /// Every status received.
    pub statuses: Vec<PlannerStatus>,
    /// The route (the same onboard computes from the mission).
    pub route: Route,
    /// The link.
    pub link: LinkFigures,
}

impl FlownFlight {
    /// The report: the judge on the samples, planning figures from onboard's statuses (one
    /// per period: the last status of each period count).
    pub fn report(&self, mission: &Mission) -> Report {
        let mut periods: Vec<PeriodFigures> = Vec::new();
        let mut last_period = 0;
        for s in &self.statuses {
            if s.periods == 0 || s.periods == last_period {
                continue;
            }
            last_period = s.periods;
            let source = match s.plan_source() {
                Ok(PlanSourceCode::Optimal) => PlanSource::Optimal,
                Ok(PlanSourceCode::Incumbent) => PlanSource::Incumbent { gap: s.gap },
                Ok(PlanSourceCode::Shifted) => PlanSource::Shifted,
                Ok(PlanSourceCode::Braking) => PlanSource::Braking,
                _ => continue,
            };
            periods.push(PeriodFigures {
                source,
                solve_ms: s.last_solve_ms,
                nodes: s.nodes,
                window_error: None,
                solids_left_out: None,
            });
        }
        let misses = self.statuses.iter().map(|s| s.deadline_misses).max();
        let mut report = Report::new(
            mission,
            &self.route,
            &self.trajectory,
            Planning::of(&periods, Some(misses.unwrap_or(0))),
        );
        report.link = Some(self.link.clone());
        report
    }
}

/// Why `fly` could not fly.
#[derive(Debug)]
pub struct FlyError(pub String);

impl std::fmt::Display for FlyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for FlyError {}

fn err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> FlyError + '_ {
    move |e| FlyError(format!("{what}: {e:?}"))
}

/// The onboard child and how to start it again.
struct Onboard {
    command: Option<(PathBuf, Vec<String>)>,
    child: Option<Child>,
}

impl Onboard {
    fn start(&mut self) -> Result<(), FlyError> {
        if let Some((path, args)) = &self.command {
            let child = Command::new(path)
                .args(args)
                .stdin(Stdio::null())
                .stdout(std::io::stderr())
                .spawn()
                .map_err(|e| FlyError(format!("cannot start {}: {e}", path.display())))?;
            self.child = Some(child);
        }
        Ok(())
    }

    fn signal(&mut self, signal: i32) {
        if let Some(child) = &self.child {
            // SAFETY: kill(2) on the pid of our own child, which we have not reaped yet.
            unsafe {
                libc::kill(child.id() as libc::pid_t, signal);
            }
        }
    }

    /// True when a child was started and has exited.
    fn died(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(Some(_))))
    }

    /// SIGTERM, then up to 5 s for it to exit, then SIGKILL; reaps it.
    fn stop(&mut self) {
        if self.child.is_none() {
            return;
        }
        self.signal(libc::SIGTERM);
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline && !self.died() {
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Some(mut child) = self.child.take() {
            if !matches!(child.try_wait(), Ok(Some(_))) {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }

    fn kill(&mut self) {
        self.signal(libc::SIGKILL);
        if let Some(mut child) = self.child.take() {
            let _ = child.wait();
        }
    }
}

impl Drop for Onboard {
    fn drop(&mut self) {
        self.stop();
    }
}

fn names<T: std::fmt::Debug>(seen: &mut Vec<String>, value: T) {
    let name = format!("{value:?}");
    if !seen.contains(&name) {
        seen.push(name);
    }
}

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
    let choice =
        choose(mission, &settings, max_steps).map_err(|e| FlyError(format!("rehearsal: {e}")))?;
    let mission = mission
        .with_flight_plan(Some(choice.chosen.flight_plan()))
        .map_err(|e| FlyError(format!("flight plan refused: {e}")))?;
    let mut figures = RehearsalFigures::of(&choice);
    figures.wall_s = Some(started.elapsed().as_secs_f64());
    Ok(Rehearsed { mission, figures })
}

/// Flies `mission` against onboard: a child onboard reads it, flight plan included, from
/// `mission.toml` in the root folder; a connected one has it uploaded.
pub fn fly(mission: &Mission, opts: &FlyOptions) -> Result<FlownFlight, FlyError> {
    // The route onboard flies: its own defaults, as the mission's flight plan amends them.
    let (route, _) = plan_flight(mission, &HorizonSettings::default())
        .map_err(|e| FlyError(format!("no route: {e}")))?;
    let pid = std::process::id();
    let prefix = opts
        .prefix
        .clone()
        .unwrap_or_else(|| format!("sp_fly_{pid}_"));
    let (root, own_root) = match &opts.root {
        Some(r) => (r.clone(), false),
        None => (
            std::env::temp_dir().join(format!("searchplan-fly-{pid}")),
            true,
        ),
    };
    std::fs::create_dir_all(&root)
        .map_err(|e| FlyError(format!("root {}: {e}", root.display())))?;
    let result = fly_in(mission, opts, route, &prefix, &root);
    if own_root {
        std::fs::remove_dir_all(&root).ok();
    }
    result
}

fn onboard_path(opts: &FlyOptions) -> Result<PathBuf, FlyError> {
    match &opts.onboard {
        Some(p) => Ok(p.clone()),
        None => std::env::current_exe()
            .map(|p| p.with_file_name("onboard"))
            .map_err(|e| FlyError(format!("cannot find onboard: {e}"))),
    }
}

fn fly_in(
    mission: &Mission,
    opts: &FlyOptions,
    route: Route,
    prefix: &str,
    root: &Path,
) -> Result<FlownFlight, FlyError> {
    let config = LinkConfig {
        prefix: prefix.to_owned(),
        root: Some(root.to_path_buf()),
    };
    let node = config
        .node("host-sim-fc")
        .map_err(|e| FlyError(e.to_string()))?;
    let services = open_services(&node).map_err(|e| FlyError(e.to_string()))?;
    let state_pub = services
        .state
        .data
        .publisher_builder()
        .create()
        .map_err(err("state publisher"))?;
    let state_note = services
        .state
        .event
        .notifier_builder()
        .create()
        .map_err(err("state notifier"))?;
    let sp_sub = services
        .setpoint
        .data
        .subscriber_builder()
        .create()
        .map_err(err("setpoint subscriber"))?;
    let sp_listen = services
        .setpoint
        .event
        .listener_builder()
        .create()
        .map_err(err("setpoint listener"))?;
    let status_sub = services
        .status
        .data
        .subscriber_builder()
        .create()
        .map_err(err("status subscriber"))?;
    let reply_sub = services
        .reply
        .data
        .subscriber_builder()
        .create()
        .map_err(err("reply subscriber"))?;

    let mut onboard = Onboard {
        command: None,
        child: None,
    };
    if !opts.connect {
        let mission_file = root.join("mission.toml");
        let text = mission
            .to_toml_string()
            .map_err(|e| FlyError(format!("cannot write the mission: {e}")))?;
        std::fs::write(&mission_file, text)
            .map_err(|e| FlyError(format!("{}: {e}", mission_file.display())))?;
        let mut args: Vec<String> = vec![
            "--mission".into(),
            mission_file.to_string_lossy().into_owned(),
            "--prefix".into(),
            prefix.to_owned(),
            "--root".into(),
            root.to_string_lossy().into_owned(),
        ];
        args.extend(opts.onboard_args.iter().cloned());
        onboard.command = Some((onboard_path(opts)?, args));
        onboard.start()?;
    }

    // Wait for onboard to come up: its state subscriber and setpoint publisher.
    let started = Instant::now();
    loop {
        let up = services.state.data.dynamic_config().number_of_subscribers() > 0
            && services
                .setpoint
                .data
                .dynamic_config()
                .number_of_publishers()
                > 0;
        if up {
            break;
        }
        if onboard.died() {
            return Err(FlyError("onboard exited before it came up".into()));
        }
        if started.elapsed() > STARTUP_WAIT || node.wait(Duration::from_millis(10)).is_err() {
            return Err(FlyError("onboard did not come up".into()));
        }
    }
    if opts.connect {
        upload(mission, &services, &node, &reply_sub)?;
    }

    let d = &opts.disturbances;
    let mut rng = SplitMix64::new(d.seed);
    let mut fc = FlightController::new(mission.dynamics, mission.start, d.wind_mps, d.latency_s);
    let lock_step = opts.speed.is_none();
    let h = 1.0 / STATE_RATE_HZ;
    let limit = opts
        .time_limit_s
        .unwrap_or(4.0 * f64::from(mission.horizon_steps) * mission.dynamics.dt_s);
    let mut samples: Vec<Sample> = Vec::new();
    let mut statuses: Vec<PlannerStatus> = Vec::new();
    let mut round_trips = Vec::new();
    let mut intake = Intake {
        drops: SplitMix64::new(d.seed ^ 0x5E7_9017),
        drop_rate: d.drop_rate,
        gaps: Vec::new(),
        last_wall: None,
        last_fc_s: 0.0,
        gap_fc_max_s: 0.0,
    };
    let mut link = LinkFigures {
        lock_step,
        end: EndReason::TimeLimit,
        round_trip_ms: Quantiles::of(Vec::new()),
        setpoint_gap_ms: Quantiles::of(Vec::new()),
        setpoint_gap_fc_max_s: 0.0,
        states_published: 0,
        states_dropped: 0,
        setpoints_received: 0,
        setpoints_dropped: 0,
        setpoints_refused: 0,
        lock_step_timeouts: 0,
        statuses: 0,
        hold_reasons_seen: Vec::new(),
        modes_seen: Vec::new(),
        failsafe: FailsafeFigures {
            engaged: 0,
            first_engaged_s: None,
            held_s: 0.0,
            max_excursion_m: 0.0,
            max_drift_after_5s_m: 0.0,
        },
        pictures: PictureFigures::default(),
        tracking: TrackingFigures::of(Vec::new()),
        end_time_s: 0.0,
        wall_s: 0.0,
    };
    let mut silent = false;
    let mut sequence: u64 = 0;
    let mut killed_at: Option<f64> = None;
    let mut restarted = false;
    let mut died_hold_since: Option<f64> = None;
    let mut failsafe_since: Option<f64> = None;
    let wall0 = Instant::now();
    let pace = |k: u64, speed: f64| {
        let due = wall0 + Duration::from_secs_f64(k as f64 * h / speed);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    };
    let mut k: u64 = 0;
    loop {
        let t = k as f64 / STATE_RATE_HZ;

        // Faults of the planner process.
        if let Some(at) = opts.kill_onboard_at_s {
            if killed_at.is_none() && t >= at {
                onboard.kill();
                killed_at = Some(t);
            }
        }
        if let (Some(at), Some(after)) = (killed_at, opts.restart_onboard_after_s) {
            if !restarted && t >= at + after {
                node.try_cleanup_dead_nodes();
                onboard.start()?;
                restarted = true;
            }
        }

        // Statuses.
        while let Ok(Some(s)) = status_sub.receive() {
            let s = *s.payload();
            if s.version != CONTRACT_VERSION {
                continue;
            }
            link.statuses += 1;
            if let Ok(m) = s.mode() {
                names(&mut link.modes_seen, m);
            }
            if let Ok(r) = s.hold_reason() {
                if r != HoldReason::None {
                    names(&mut link.hold_reasons_seen, r);
                }
            }
            statuses.push(s);
        }
        while let Ok(Some(_)) = reply_sub.receive() {}

        // Setpoints that came in since the last tick.
        let mut answered = false;
        if intake.drain(&sp_sub, &mut fc, &mut link, t, sequence, &mut answered) {
            silent = false;
        }

        // The state.
        let paused = opts
            .pause_at_s
            .is_some_and(|at| t >= at && t < at + opts.pause_for_s);
        let mut published = None;
        if !paused {
            if rng.chance(d.drop_rate) {
                link.states_dropped += 1;
                sequence += 1;
            } else {
                let x = fc.vehicle.state;
                let (dp, dv) = if d.noise_m > 0.0 {
                    (rng.normal3(d.noise_m), rng.normal3(d.noise_m / 4.0))
                } else {
                    (Vector3::zeros(), Vector3::zeros())
                };
                let state = VehicleState {
                    version: CONTRACT_VERSION,
                    sequence,
                    time_s: t,
                    position_m: (x.position_m + dp).into(),
                    velocity_mps: (x.velocity_mps + dv).into(),
                    heading_rad: fc.vehicle.heading_rad,
                    flags: fc.flags(lock_step),
                    shots_taken: fc.shots_taken(),
                };
                sequence += 1;
                state_pub.send_copy(state).map_err(err("state send"))?;
                let _ = state_note.notify();
                link.states_published += 1;
                published = Some(Instant::now());
            }
        }

        // Lock-step: wait for the answer; real time: keep the pace.
        answered = false;
        match (opts.speed, published) {
            (None, Some(sent)) if !silent => {
                let deadline = sent + LOCK_STEP_WAIT;
                while !answered {
                    let left = deadline.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        break;
                    }
                    let _ = sp_listen.timed_wait(|_| {}, left.min(Duration::from_millis(50)));
                    intake.drain(&sp_sub, &mut fc, &mut link, t, sequence, &mut answered);
                }
                if answered {
                    round_trips.push(sent.elapsed().as_secs_f64() * 1e3);
                } else {
                    link.lock_step_timeouts += 1;
                    silent = true;
                }
            }
            (None, _) => std::thread::sleep(Duration::from_secs_f64(h)),
            (Some(speed), _) => pace(k + 1, speed),
        }

        // Control and integration.
        let sample = fc.tick(t, h);
        if let Some(hold) = fc.failsafe_position() {
            let since = *failsafe_since.get_or_insert_with(|| {
                link.failsafe.engaged += 1;
                link.failsafe.first_engaged_s.get_or_insert(t);
                t
            });
            link.failsafe.held_s += h;
            let off = (Vector3::from(sample.position_m) - hold).norm();
            link.failsafe.max_excursion_m = link.failsafe.max_excursion_m.max(off);
            if t - since >= 5.0 {
                link.failsafe.max_drift_after_5s_m = link.failsafe.max_drift_after_5s_m.max(off);
            }
        } else {
            failsafe_since = None;
        }
        samples.push(sample);

        // The end.
        let done = statuses
            .last()
            .is_some_and(|s| s.mode() == Ok(PlannerMode::Done))
            && mission
                .goal
                .region
                .contains_closed(&Vector3::from(sample.position_m))
            && Vector3::from(sample.velocity_mps).norm() < REST_SPEED_MPS;
        let dead = onboard.command.is_some() && (onboard.child.is_none() || onboard.died());
        let restart_due =
            killed_at.is_some() && opts.restart_onboard_after_s.is_some() && !restarted;
        if dead && !restart_due && fc.in_failsafe() {
            let since = *died_hold_since.get_or_insert(t);
            if t - since >= DEAD_PLANNER_HOLD_S {
                link.end = EndReason::OnboardDied;
                break;
            }
        }
        if done {
            link.end = EndReason::Done;
            break;
        }
        let aborted = statuses
            .last()
            .is_some_and(|s| s.hold_reason() == Ok(HoldReason::NoProgress));
        if aborted && fc.vehicle.state.velocity_mps.norm() < REST_SPEED_MPS {
            link.end = EndReason::PlannerAborted;
            break;
        }
        if t >= limit {
            link.end = EndReason::TimeLimit;
            break;
        }
        if node.wait(Duration::ZERO).is_err() {
            link.end = EndReason::Interrupted;
            break;
        }
        k += 1;
    }
    onboard.stop();
    link.end_time_s = k as f64 / STATE_RATE_HZ;
    link.wall_s = wall0.elapsed().as_secs_f64();
    link.round_trip_ms = Quantiles::of(round_trips);
    link.setpoint_gap_ms = Quantiles::of(intake.gaps);
    link.setpoint_gap_fc_max_s = intake.gap_fc_max_s;
    link.pictures = PictureFigures {
        taken: fc.shots_taken(),
        owed_at_end: statuses.last().map_or(0, |s| s.pictures_owed),
        refused: statuses.last().map_or(0, |s| s.pictures_refused),
    };
    link.tracking = fc.tracking();
    Ok(FlownFlight {
        trajectory: Trajectory::new(samples),
        statuses,
        route,
        link,
    })
}

/// The setpoints coming in: drops, gaps.
struct Intake {
    drops: SplitMix64,
    drop_rate: f64,
    gaps: Vec<f64>,
    last_wall: Option<Instant>,
    last_fc_s: f64,
    gap_fc_max_s: f64,
}

impl Intake {
    /// Takes every setpoint waiting at FC time `t`; `answered` when one answers state
    /// `next_sequence - 1`. True when any came.
    fn drain(
        &mut self,
        sub: &iceoryx2::port::subscriber::Subscriber<
            ipc::Service,
            searchplan_link::contract::Setpoint,
            (),
        >,
        fc: &mut FlightController,
        link: &mut LinkFigures,
        t: f64,
        next_sequence: u64,
        answered: &mut bool,
    ) -> bool {
        let mut any = false;
        while let Ok(Some(sample)) = sub.receive() {
            let sp = *sample.payload();
            drop(sample);
            any = true;
            let now = Instant::now();
            if let Some(prev) = self.last_wall {
                self.gaps.push((now - prev).as_secs_f64() * 1e3);
            }
            self.last_wall = Some(now);
            self.gap_fc_max_s = self.gap_fc_max_s.max(t - self.last_fc_s);
            self.last_fc_s = t;
            link.setpoints_received += 1;
            if sp.state_sequence + 1 == next_sequence {
                *answered = true;
            }
            if self.drops.chance(self.drop_rate) {
                link.setpoints_dropped += 1;
                continue;
            }
            if fc.receive(sp, t).is_err() {
                link.setpoints_refused += 1;
            }
        }
        any
    }
}

/// Uploads `mission` until onboard answers; an accept goes on, a reject is an error.
fn upload(
    mission: &Mission,
    services: &searchplan_link::services::Services,
    node: &Node<ipc::Service>,
    replies: &iceoryx2::port::subscriber::Subscriber<
        ipc::Service,
        searchplan_link::contract::UploadReply,
        (),
    >,
) -> Result<(), FlyError> {
    let publisher = upload_publisher(services).map_err(|e| FlyError(e.to_string()))?;
    let notifier = services
        .upload
        .event
        .notifier_builder()
        .create()
        .map_err(err("upload notifier"))?;
    let mut buf = vec![0u8; MAX_MISSION_BYTES];
    let bytes = mission
        .encode(&mut buf)
        .map_err(|e| FlyError(format!("cannot encode the mission: {e}")))?;
    let id = u64::from(std::process::id()) << 16 | 1;
    let frame = UploadFrame { id, mission: bytes };
    let started = Instant::now();
    while started.elapsed() < STARTUP_WAIT {
        let mut loan = publisher
            .loan_slice_uninit(frame.len())
            .map_err(err("upload loan"))?
            .write_from_fn(|_| 0);
        frame.write(loan.payload_mut());
        loan.send().map_err(err("upload send"))?;
        let _ = notifier.notify();
        let resend = Instant::now() + Duration::from_millis(500);
        while Instant::now() < resend {
            while let Ok(Some(reply)) = replies.receive() {
                let r = *reply.payload();
                if r.upload_id != id {
                    continue;
                }
                return if r.accepted == 1 {
                    Ok(())
                } else {
                    Err(FlyError(format!("mission rejected: {}", r.text())))
                };
            }
            if node.wait(Duration::from_millis(10)).is_err() {
                return Err(FlyError("interrupted".into()));
            }
        }
    }
    Err(FlyError("no answer to the mission upload".into()))
}
