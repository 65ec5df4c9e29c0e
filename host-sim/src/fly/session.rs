//! One flight of the flight controller against onboard, tick by tick: the faults of the
//! planner process, the statuses and setpoints that came in, the state published, the wait
//! for its answer (lock-step) or the pace (real time), one tick of control and integration,
//! and the end (see [`super`] for the rules).

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use planner_core::mission::Mission;
use planner_core::route::Route;
use searchplan_link::contract::{
    new_run_id, HoldReason, PlannerMode, PlannerStatus, Setpoint, VehicleState, CONTRACT_VERSION,
};
use searchplan_link::signals;

use super::autopilot::Autopilot;
use super::child::Onboard;
use super::error::FlyError;
use super::flown::FlownFlight;
use super::options::{
    FlyOptions, ABORT_SETTLE_S, CRASH_DEPTH_M, DEAD_PLANNER_HOLD_S, LOCK_STEP_WAIT, REST_SPEED_MPS,
    STATE_RATE_HZ,
};
use super::ports::Ports;
use crate::disturbance::{Air, PositionBias, SplitMix64, BIAS_STREAM};
use crate::fc::FlightController;
use crate::report::{
    EndReason, FailsafeFigures, LinkFigures, PictureFigures, Quantiles, TrackingFigures,
};
use crate::trajectory::{Sample, Trajectory};

/// A flight in progress: the FC and its vehicle, the onboard child, and what the link has
/// seen so far.
pub(super) struct Session<'a> {
    mission: &'a Mission,
    opts: &'a FlyOptions,
    ports: &'a Ports,
    onboard: Onboard,
    /// The MAVLink side (`--link mavlink`): states go out and setpoints come in through it,
    /// not through `ports`.
    mavlink: Option<Autopilot>,
    fc: FlightController,
    /// The disturbances' draws: state drops and noise.
    rng: SplitMix64,
    /// The air the vehicle flies in: mean wind, turbulence, gust.
    air: Air,
    /// The slowly drifting position bias of the published states.
    bias: PositionBias,
    intake: Intake,
    link: LinkFigures,
    samples: Vec<Sample>,
    statuses: Vec<PlannerStatus>,
    round_trips: Vec<f64>,
    /// FC seconds after which the flight ends.
    limit: f64,
    /// Lock-step answers stopped coming: go on at real-time pace until setpoints come again.
    silent: bool,
    /// The sequence number of the next state.
    sequence: u64,
    killed_at: Option<f64>,
    restarted: bool,
    died_hold_since: Option<f64>,
    aborted_since: Option<f64>,
    failsafe_since: Option<f64>,
    wall0: Instant,
}

/// One FC tick, seconds.
const H: f64 = 1.0 / STATE_RATE_HZ;

impl<'a> Session<'a> {
    /// A flight of `mission` on `ports` (or on `mavlink`, with the bridge up), with onboard
    /// up.
    pub(super) fn new(
        mission: &'a Mission,
        opts: &'a FlyOptions,
        ports: &'a Ports,
        onboard: Onboard,
        mavlink: Option<Autopilot>,
    ) -> Self {
        let d = &opts.disturbances;
        let run_id = new_run_id();
        let mavlink = mavlink.map(|mut a| {
            a.set_run_id(run_id);
            a
        });
        Self {
            mission,
            opts,
            ports,
            onboard,
            mavlink,
            fc: FlightController::new(mission.dynamics, mission.start, d.wind_mps, d.latency_s),
            rng: SplitMix64::new(d.seed),
            air: Air::new(d),
            bias: PositionBias::new(d.noise_bias_m, SplitMix64::new(d.seed ^ BIAS_STREAM)),
            intake: Intake {
                run_id,
                drops: SplitMix64::new(d.seed ^ 0x5E7_9017),
                drop_rate: d.drop_rate,
                gaps: Vec::new(),
                last_wall: None,
                last_fc_s: 0.0,
                gap_fc_max_s: 0.0,
            },
            link: LinkFigures {
                lock_step: opts.speed.is_none(),
                end: EndReason::TimeLimit,
                round_trip_ms: Quantiles::of(Vec::new()),
                setpoint_gap_ms: Quantiles::of(Vec::new()),
                setpoint_gap_fc_max_s: 0.0,
                states_published: 0,
                states_dropped: 0,
                setpoints_received: 0,
                setpoints_dropped: 0,
                setpoints_refused: 0,
                setpoints_other_run: 0,
                lock_step_timeouts: 0,
                lock_step_timeouts_at_s: Vec::new(),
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
                mavlink: None,
            },
            samples: Vec::new(),
            statuses: Vec::new(),
            round_trips: Vec::new(),
            limit: opts
                .time_limit_s
                .unwrap_or(4.0 * f64::from(mission.horizon_steps) * mission.dynamics.dt_s),
            silent: false,
            sequence: 0,
            killed_at: None,
            restarted: false,
            died_hold_since: None,
            aborted_since: None,
            failsafe_since: None,
            wall0: Instant::now(),
        }
    }

    /// Flies tick by tick to the end, then stops onboard and sums up the link.
    pub(super) fn run(mut self, route: Route) -> Result<FlownFlight, FlyError> {
        let mut k: u64 = 0;
        let end = loop {
            let t = k as f64 / STATE_RATE_HZ;
            self.inject_faults(t)?;
            self.take_statuses();
            self.take_setpoints(t);
            let published = self.publish_state(t)?;
            self.await_answer(k, t, published);
            self.tick(t);
            if let Some(end) = self.end(t) {
                break end;
            }
            k += 1;
        };
        Ok(self.finish(k, end, route))
    }

    /// Kills the child at `--kill-onboard-at`, starts a new one `--restart-onboard-after`.
    fn inject_faults(&mut self, t: f64) -> Result<(), FlyError> {
        if let Some(at) = self.opts.kill_onboard_at_s {
            if self.killed_at.is_none() && t >= at {
                self.onboard.kill();
                self.killed_at = Some(t);
            }
        }
        if let (Some(at), Some(after)) = (self.killed_at, self.opts.restart_onboard_after_s) {
            if !self.restarted && t >= at + after {
                self.ports.node.try_cleanup_dead_nodes();
                self.onboard.start()?;
                self.restarted = true;
            }
        }
        Ok(())
    }

    /// Takes every status waiting (and discards upload replies).
    fn take_statuses(&mut self) {
        while let Ok(Some(s)) = self.ports.status_sub.receive() {
            let s = *s.payload();
            if s.version != CONTRACT_VERSION {
                continue;
            }
            self.link.statuses += 1;
            if let Ok(m) = s.mode() {
                names(&mut self.link.modes_seen, m);
            }
            if let Ok(r) = s.hold_reason() {
                if r != HoldReason::None {
                    names(&mut self.link.hold_reasons_seen, r);
                }
            }
            self.statuses.push(s);
        }
        while let Ok(Some(_)) = self.ports.reply_sub.receive() {}
    }

    /// Takes the setpoints that came in since the last tick; any ends a silence.
    fn take_setpoints(&mut self, t: f64) {
        let mut answered = false;
        if self.drain(t, &mut answered) {
            self.silent = false;
        }
    }

    /// Publishes the (noisy) state unless paused or dropped; the wall time it was sent.
    fn publish_state(&mut self, t: f64) -> Result<Option<Instant>, FlyError> {
        // The bias drifts every tick, published or not.
        let bias = self.bias.step(1.0 / STATE_RATE_HZ);
        let opts = self.opts;
        let d = &opts.disturbances;
        let paused = opts
            .pause_at_s
            .is_some_and(|at| t >= at && t < at + opts.pause_for_s);
        if paused {
            return Ok(None);
        }
        if self.rng.chance(d.drop_rate) {
            self.link.states_dropped += 1;
            self.sequence += 1;
            return Ok(None);
        }
        let x = self.fc.vehicle.state;
        let (dp, dv) = if d.noise_m > 0.0 {
            (
                self.rng.normal3(d.noise_m),
                self.rng.normal3(d.noise_m / 4.0),
            )
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let state = VehicleState {
            version: CONTRACT_VERSION,
            sequence: self.sequence,
            time_s: t,
            position_m: (x.position_m + dp + bias).into(),
            velocity_mps: (x.velocity_mps + dv).into(),
            heading_rad: self.fc.vehicle.heading_rad,
            flags: self.fc.flags(self.link.lock_step),
            shots_taken: self.fc.shots_taken(),
            applied_force_n: self.fc.applied_force_n().into(),
            run_id: self.intake.run_id,
        };
        self.sequence += 1;
        match (&mut self.mavlink, &self.ports.fc) {
            (Some(autopilot), _) => autopilot.send_state(&state)?,
            (None, Some(fc)) => {
                fc.state_pub.send_copy(state).map_err(FlyError::StateSend)?;
                let _ = fc.state_note.notify();
            }
            (None, None) => unreachable!("Ports::open makes the FC's ports without MAVLink"),
        }
        self.link.states_published += 1;
        Ok(Some(Instant::now()))
    }

    /// Lock-step: waits up to [`LOCK_STEP_WAIT`] for the answer to the state `published`
    /// (none: falls silent); real time: keeps the pace of tick `k + 1`.
    fn await_answer(&mut self, k: u64, t: f64, published: Option<Instant>) {
        let mut answered = false;
        match (self.opts.speed, published) {
            (None, Some(sent)) if !self.silent => {
                let deadline = sent + LOCK_STEP_WAIT;
                while !answered {
                    let left = deadline.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        break;
                    }
                    self.wait_for_setpoints(left.min(Duration::from_millis(50)));
                    self.drain(t, &mut answered);
                }
                if answered {
                    self.round_trips.push(sent.elapsed().as_secs_f64() * 1e3);
                } else {
                    self.link.lock_step_timeouts += 1;
                    if self.link.lock_step_timeouts_at_s.len() < 8 {
                        self.link.lock_step_timeouts_at_s.push(t);
                    }
                    self.silent = true;
                }
            }
            (None, _) => std::thread::sleep(Duration::from_secs_f64(H)),
            (Some(speed), _) => {
                let due = self.wall0 + Duration::from_secs_f64((k + 1) as f64 * H / speed);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
        }
    }

    /// One tick of control and integration in the air of this tick (the vehicle's, not told
    /// to the controller), and the failsafe's figures.
    fn tick(&mut self, t: f64) {
        let altitude_m = self.fc.vehicle.state.position_m.z;
        self.fc.vehicle.wind_mps = self.air.velocity_mps(t, altitude_m, H);
        let sample = self.fc.tick(t, H);
        let failsafe = &mut self.link.failsafe;
        if let Some(hold) = self.fc.failsafe_position() {
            let since = *self.failsafe_since.get_or_insert_with(|| {
                failsafe.engaged += 1;
                failsafe.first_engaged_s.get_or_insert(t);
                t
            });
            failsafe.held_s += H;
            let off = (Vector3::from(sample.position_m) - hold).norm();
            failsafe.max_excursion_m = failsafe.max_excursion_m.max(off);
            if t - since >= 5.0 {
                failsafe.max_drift_after_5s_m = failsafe.max_drift_after_5s_m.max(off);
            }
        } else {
            self.failsafe_since = None;
        }
        self.samples.push(sample);
    }

    /// Why the flight ends after the tick at `t`, if it does.
    fn end(&mut self, t: f64) -> Option<EndReason> {
        let sample = self.samples.last()?;
        let last = self.statuses.last();
        let done = last.is_some_and(|s| s.mode() == Ok(PlannerMode::Done))
            && self
                .mission
                .goal
                .region
                .contains_closed(&Vector3::from(sample.position_m))
            && Vector3::from(sample.velocity_mps).norm() < REST_SPEED_MPS;
        let aborted = last.is_some_and(|s| s.hold_reason().is_ok_and(HoldReason::is_final));
        let dead = self.onboard.dead();
        let restart_due = self.killed_at.is_some()
            && self.opts.restart_onboard_after_s.is_some()
            && !self.restarted;
        if dead && !restart_due && self.fc.in_failsafe() {
            let since = *self.died_hold_since.get_or_insert(t);
            if t - since >= DEAD_PLANNER_HOLD_S {
                return Some(EndReason::OnboardDied);
            }
        }
        if done {
            return Some(EndReason::Done);
        }
        // An aborted flight ends once the vehicle holds still, or after ABORT_SETTLE_S of a
        // vehicle that cannot (an overpowered one).
        if aborted {
            let since = *self.aborted_since.get_or_insert(t);
            let still = self.fc.vehicle.state.velocity_mps.norm() < REST_SPEED_MPS;
            if still || t - since >= ABORT_SETTLE_S {
                return Some(EndReason::PlannerAborted);
            }
        }
        // Below the ground the vehicle has crashed: nothing is left to fly.
        if sample.position_m[2] < self.mission.world.min.z - CRASH_DEPTH_M {
            return Some(EndReason::Crashed);
        }
        if t >= self.limit {
            return Some(EndReason::TimeLimit);
        }
        if signals::wait(&self.ports.node, Duration::ZERO).is_err() {
            return Some(EndReason::Interrupted);
        }
        None
    }

    /// Stops onboard and sums up the link of a flight that ended at tick `k` for `end`.
    fn finish(mut self, k: u64, end: EndReason, route: Route) -> FlownFlight {
        self.onboard.stop();
        let mut link = self.link;
        link.end = end;
        link.end_time_s = k as f64 / STATE_RATE_HZ;
        link.wall_s = self.wall0.elapsed().as_secs_f64();
        link.round_trip_ms = Quantiles::of(self.round_trips);
        link.setpoint_gap_ms = Quantiles::of(self.intake.gaps);
        link.setpoint_gap_fc_max_s = self.intake.gap_fc_max_s;
        link.pictures = PictureFigures {
            taken: self.fc.shots_taken(),
            owed_at_end: self.statuses.last().map_or(0, |s| s.pictures_owed),
            refused: self.statuses.last().map_or(0, |s| s.pictures_refused),
        };
        link.tracking = self.fc.tracking();
        link.mavlink = self.mavlink.as_ref().map(|a| a.figures.clone());
        FlownFlight {
            trajectory: Trajectory::new(self.samples),
            statuses: self.statuses,
            route,
            link,
            disturbances: self.opts.disturbances,
        }
    }

    /// Waits up to `wait` for setpoints to come in.
    fn wait_for_setpoints(&mut self, wait: Duration) {
        match (&mut self.mavlink, &self.ports.fc) {
            (Some(autopilot), _) => {
                if let Err(e) = autopilot.wait(wait) {
                    eprintln!("host-sim: {e}");
                }
            }
            (None, Some(fc)) => {
                let _ = fc.sp_listen.timed_wait(|_| {}, wait);
            }
            (None, None) => {}
        }
    }

    /// Takes every setpoint waiting at FC time `t`; `answered` when one answers the last
    /// state published. True when any came.
    fn drain(&mut self, t: f64, answered: &mut bool) -> bool {
        let mut any = false;
        let next = self.sequence;
        match (&mut self.mavlink, &self.ports.fc) {
            (Some(autopilot), _) => {
                if let Err(e) = autopilot.wait(Duration::ZERO) {
                    eprintln!("host-sim: {e}");
                }
                for sp in autopilot.take() {
                    any |= self
                        .intake
                        .take(sp, &mut self.fc, &mut self.link, t, next, answered);
                }
            }
            (None, Some(fc)) => {
                while let Ok(Some(sample)) = fc.sp_sub.receive() {
                    let sp = *sample.payload();
                    drop(sample);
                    any |= self
                        .intake
                        .take(sp, &mut self.fc, &mut self.link, t, next, answered);
                }
            }
            (None, None) => {}
        }
        any
    }
}

/// The setpoints coming in: this run's only, drops, gaps.
struct Intake {
    /// This flight controller's run ([`VehicleState::run_id`]): a setpoint carrying another
    /// is an answer to another run's states, not flown.
    run_id: u64,
    drops: SplitMix64,
    drop_rate: f64,
    gaps: Vec<f64>,
    last_wall: Option<Instant>,
    last_fc_s: f64,
    gap_fc_max_s: f64,
}

impl Intake {
    /// Takes setpoint `sp`, received at FC time `t`: one of another run is counted, not
    /// flown; `answered` when it answers state `next_sequence - 1`. True when of this run.
    fn take(
        &mut self,
        sp: Setpoint,
        fc: &mut FlightController,
        link: &mut LinkFigures,
        t: f64,
        next_sequence: u64,
        answered: &mut bool,
    ) -> bool {
        if sp.run_id != self.run_id {
            link.setpoints_other_run += 1;
            return false;
        }
        let now = Instant::now();
        if let Some(prev) = self.last_wall {
            self.gaps.push((now - prev).as_secs_f64() * 1e3);
        }
        self.last_wall = Some(now);
        self.gap_fc_max_s = self.gap_fc_max_s.max(t - self.last_fc_s);
        self.last_fc_s = t;
        link.setpoints_received += 1;
        // An answer to no state (the simulated autopilot's u64::MAX) wraps to 0.
        if sp.state_sequence.wrapping_add(1) == next_sequence {
            *answered = true;
        }
        if self.drops.chance(self.drop_rate) {
            link.setpoints_dropped += 1;
            return true;
        }
        if fc.receive(sp, t).is_err() {
            link.setpoints_refused += 1;
        }
        true
    }
}

/// Adds the name of `value` to `seen` unless it is there.
fn names<T: std::fmt::Debug>(seen: &mut Vec<String>, value: T) {
    let name = format!("{value:?}");
    if !seen.contains(&name) {
        seen.push(name);
    }
}
