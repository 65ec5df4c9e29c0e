//! What onboard does with each message, without the transport: the modes, the holds, the
//! planning periods, the setpoints and the status (docs/protocol.md). The
//! [`Runner`](crate::runner::Runner) feeds it from iceoryx2 and publishes what it returns,
//! and what it streams during a solve through the callback it is given (real time only).

use core::time::Duration;

use nalgebra::Vector3;
use planner_core::bnb::{Clock, StdClock};
use planner_core::dynamics::State;
use planner_core::horizon::{HorizonSettings, PlanSource};
use planner_core::mission::Mission;
use planner_core::progress::Escalation;
use planner_core::window::WindowPlan;
use searchplan_link::contract::{
    check_version, HoldReason, PlanSourceCode, PlannerMode, PlannerStatus, Setpoint, SetpointMode,
    StateFlags, UploadFrame, UploadReply, VehicleState, CONTRACT_VERSION, UPLOAD_ID_BYTES,
};

use crate::config::Settings;
use crate::estimate::Estimator;
use crate::flight::{Flight, Period, StartError, TrackingBound};
use crate::journal::Journal;
use crate::log::log;
use crate::observer::DisturbanceObserver;
use crate::push::{PushMonitor, MIN_ROOM_LEFT, PUSHED_S};
use crate::safety::check_state;
use crate::setpoint::{holding, setpoint};
use crate::shutter::{ShotNumber, Shutter};
use crate::streaming::{Frozen, StreamState, StreamingClock};

mod lines;
mod run;

use lines::{gap, mode_name, FlownWith, Pushed, Resumed, Streamed};

/// The newest state received, good or not.
#[derive(Debug, Clone, Copy)]
struct Seen {
    sequence: u64,
    /// FC time, seconds (the newest trusted one).
    time_s: f64,
    /// Wall time it arrived.
    wall: Duration,
}

/// The onboard state machine.
pub struct Pilot {
    horizon_settings: HorizonSettings,
    tracking_bound: TrackingBound,
    budget_share: f64,
    state_timeout: Duration,
    clock: StdClock,
    setpoint_interval: Duration,
    /// Wall time of the last setpoint made.
    last_setpoint_wall: Duration,
    /// The plan before a period's solve, which setpoints are streamed from during the
    /// solve (storage allocated once, here).
    frozen_plan: WindowPlan,
    /// Wall time onboard was last ready for a state: when the newest one was handled.
    ready_since: Duration,
    /// A mission accepted but not flown yet: its route is planned from the first good state.
    pending: Option<Mission>,
    flight: Option<Flight>,
    /// The flight's mission as received (the flight's own starts where it began), for a new
    /// flight of it at a new vehicle start ([`Pilot::new_run`]).
    received: Option<Mission>,
    /// The flight controller's run: that of the newest state of this contract version.
    run_id: Option<u64>,
    /// The pictures owed; kept across missions, since the flight controller's count is.
    shutter: Shutter,
    /// The record of the pictures taken, for a restarted onboard.
    journal: Journal,
    /// The number of the flight's first picture: those before it are an earlier mission's.
    first_shot: ShotNumber,
    /// The flight controller's count of pictures taken, as last heard.
    fc_shots_taken: u32,
    /// The state filter (off for exact states).
    estimator: Estimator,
    /// The unmodelled force, which the windows plan with.
    observer: DisturbanceObserver,
    /// Whether the vehicle is pushed off its plans beyond what the flight controller holds.
    push: PushMonitor,
    seen: Option<Seen>,
    /// The newest state the planner could trust.
    last_good: Option<State>,
    lock_step: bool,
    hold: Option<HoldReason>,
    /// Where the vehicle was when the flight was aborted (it holds there).
    aborted_at: Option<Vector3<f64>>,
    /// Where the vehicle holds once the mission is done ([`Flight::landing_point`]).
    landed_at: Option<Vector3<f64>>,
    last_period: Option<Period>,
    last_overrun: bool,
    periods: u64,
    deadline_misses: u32,
    fallbacks: u32,
    setpoints_sent: u64,
    statuses_sent: u64,
    status_due: bool,
    announced: (PlannerMode, HoldReason),
}

impl Pilot {
    /// A pilot with `mission` (flown from the first good state) or none (waiting for an
    /// upload).
    pub fn new(settings: &Settings, mission: Option<Mission>) -> Self {
        let mut pilot = Self {
            horizon_settings: settings.horizon,
            tracking_bound: settings.tracking_bound,
            budget_share: settings.budget_share,
            state_timeout: settings.state_timeout,
            clock: StdClock::new(),
            setpoint_interval: settings.setpoint_interval,
            last_setpoint_wall: Duration::ZERO,
            frozen_plan: WindowPlan::with_capacity(settings.horizon.window_capacity()),
            ready_since: Duration::ZERO,
            pending: mission,
            flight: None,
            received: None,
            run_id: None,
            shutter: Shutter::new(),
            journal: Journal::new(settings.progress.clone()),
            first_shot: ShotNumber(1),
            fc_shots_taken: 0,
            estimator: Estimator::new(settings.sensor),
            observer: DisturbanceObserver::new(settings.sensor.velocity_mps),
            push: PushMonitor::new(),
            seen: None,
            last_good: None,
            lock_step: false,
            hold: None,
            aborted_at: None,
            landed_at: None,
            last_period: None,
            last_overrun: false,
            periods: 0,
            deadline_misses: 0,
            fallbacks: 0,
            setpoints_sent: 0,
            statuses_sent: 0,
            status_due: true,
            announced: (PlannerMode::WaitingForMission, HoldReason::None),
        };
        pilot.announced = (pilot.mode(), pilot.hold_reason());
        pilot
    }

    /// The mission flown, or accepted and waiting for a state.
    pub fn mission(&self) -> Option<&Mission> {
        self.flight
            .as_ref()
            .map(Flight::mission)
            .or(self.pending.as_ref())
    }

    /// What onboard is doing.
    pub fn mode(&self) -> PlannerMode {
        match (self.mission(), &self.flight) {
            (None, _) => PlannerMode::WaitingForMission,
            _ if self.hold.is_some() => PlannerMode::SafeHold,
            (_, None) => PlannerMode::WaitingForState,
            _ if self.landed_at.is_some() => PlannerMode::Done,
            (_, Some(f)) if f.is_searched() => PlannerMode::ToGoal,
            _ => PlannerMode::Searching,
        }
    }

    /// Why onboard holds; else [`HoldReason::SolverOverrun`] when the last period overran.
    pub fn hold_reason(&self) -> HoldReason {
        match self.hold {
            Some(reason) => reason,
            None if self.last_overrun => HoldReason::SolverOverrun,
            None => HoldReason::None,
        }
    }

    /// A state from the flight controller. Returns the setpoint answering it in lock-step
    /// mode (after planning when a period was due). In real-time mode the setpoints due
    /// while a period's window is solved go to `stream` as they fall due (see
    /// [`crate::streaming`]); in lock-step `stream` is not called.
    pub fn on_state(
        &mut self,
        message: &VehicleState,
        stream: &mut dyn FnMut(Setpoint),
    ) -> Option<Setpoint> {
        let wall = self.clock.now();
        let known_version = check_version(message.version).is_ok();
        if known_version {
            // Before anything of the state is taken: a new vehicle start ends the flight.
            match self.run_id {
                Some(run) if run != message.run_id => self.new_run(run, message.run_id),
                _ => {}
            }
            self.run_id = Some(message.run_id);
            self.lock_step = message.flags.has(StateFlags::LOCK_STEP);
            self.fc_shots_taken = message.shots_taken;
            let (journal, first) = (&mut self.journal, self.first_shot);
            self.shutter.acknowledge(message.shots_taken, |shot| {
                if shot.number >= first {
                    journal.record(&shot.cube, shot.number.0);
                }
            });
        }
        // The FC time of a message is trusted only when its version is this one's and it is
        // finite; else the newest trusted time stands (a lock-step answer still echoes the
        // message's sequence).
        let time_s = if known_version && message.time_s.is_finite() {
            message.time_s
        } else {
            self.seen.map_or(0.0, |s| s.time_s)
        };
        self.seen = Some(Seen {
            sequence: message.sequence,
            time_s,
            wall,
        });
        match self.estimated(message, time_s) {
            None => {}
            Some(Err(reason)) => self.enter_hold(reason),
            Some(Ok(state)) => self.on_good_state(time_s, &state, stream),
        }
        self.note_mode();
        self.ready_since = self.clock.now();
        if self.lock_step {
            self.setpoint_at(time_s)
        } else {
            None
        }
    }

    /// The state the planner trusts of `message` at FC time `time_s`, filtered when the
    /// sensor is noisy ([`crate::estimate`]) under the force applied and the push estimated
    /// ([`crate::observer`]), or why onboard must hold; `None` without a mission. A noisy fix is refused as out of the world only beyond five sensor
    /// deviations of it (a GPS fix 2 m off below a vehicle 1 m up is noise, not a fault),
    /// and its estimate is projected into the flight envelope.
    fn estimated(
        &mut self,
        message: &VehicleState,
        time_s: f64,
    ) -> Option<Result<State, HoldReason>> {
        let mission = self.mission()?;
        let (world, mission_envelope, dynamics) =
            (mission.world, mission.envelope, mission.dynamics);
        let noise = self.estimator.noise();
        let tolerance = 5.0 * noise.position_m.hypot(noise.bias_m);
        let measured = match check_state(message, &world.inflated(tolerance)) {
            Ok(state) => state,
            Err(reason) => return Some(Err(reason)),
        };
        // The model's force since the last state: the applied one and the push it met.
        let applied = Vector3::from(message.applied_force_n);
        self.observer
            .update(time_s, &measured.velocity_mps, &applied, &dynamics);
        let input = applied + self.observer.force_n(dynamics.mass_kg);
        let mut state = self.estimator.update(time_s, &measured, &input, &dynamics);
        if noise.is_exact() {
            if !world.contains_closed(&state.position_m) {
                return Some(Err(HoldReason::OutOfWorld));
            }
        } else {
            // The vehicle's centre cannot be outside the envelope it flies in (below the
            // ground less its radius): an estimate there is the noise's, and is projected
            // back (a constrained filter's estimate projection). A window planned from it
            // would otherwise start below the ground a vehicle on it stands on.
            state.position_m = mission_envelope.nearest_point(&state.position_m);
        }
        Some(Ok(state))
    }

    fn on_good_state(&mut self, time_s: f64, state: &State, stream: &mut dyn FnMut(Setpoint)) {
        self.last_good = Some(*state);
        if self.flight.is_none() {
            // A mission refused as unflyable stays, held, until a new upload.
            if self.hold.is_some_and(HoldReason::is_final) {
                return;
            }
            let Some(mission) = self.pending.take() else {
                return;
            };
            // Not from a noisy sensor's first fixes: the vehicle holds at the estimate
            // meanwhile (`setpoint_at`).
            if !self.estimator.is_settled(&mission.dynamics) {
                self.pending = Some(mission);
                return;
            }
            match self.start(&mission, state) {
                Ok(flight) => {
                    log!(
                        "t={time_s:.1}s mission {}: route of {} targets from ({:.1}, {:.1}, {:.1}){}",
                        mission.name(),
                        flight.total(),
                        state.position_m.x,
                        state.position_m.y,
                        state.position_m.z,
                        Resumed(flight)
                    );
                    log!("mission {}: {}", mission.name(), FlownWith(flight));
                    for u in &mission.unsearchable {
                        log!(
                            "mission {}: not searched (partial search): {} {} face: {}",
                            mission.name(),
                            u.object,
                            u.face.name(),
                            u.reason
                        );
                    }
                }
                Err(e) => {
                    log!("mission {} cannot be flown: {e}", mission.name());
                    self.aborted_at = Some(state.position_m);
                    self.enter_hold(HoldReason::Unflyable);
                    self.pending = Some(mission);
                    return;
                }
            }
        }
        let Some(flight) = self.flight.as_mut() else {
            return;
        };
        // An abort is final for the mission (a new upload ends it); other holds end with a
        // good state.
        if let Some(reason) = self.hold.filter(|r| !r.is_final()) {
            self.hold = None;
            log!("t={time_s:.1}s good state again after {reason:?}: resuming from here");
            flight.replan_now();
        }
        if self.landed_at.is_some() || self.aborted_at.is_some() {
            return;
        }
        for trigger in flight.observe(state, self.estimator.margin_m()) {
            if self.shutter.trigger(trigger.cube).is_none() {
                log!(
                    "t={time_s:.1}s picture of target {} refused: {} pictures unacknowledged",
                    trigger.target,
                    self.shutter.queued()
                );
            }
        }
        if flight.is_due(time_s) {
            self.period(time_s, state, stream);
        }
        if let Some(flight) = &self.flight {
            if flight.is_done(state) {
                log!(
                    "t={time_s:.1}s done: {}/{} targets, in the goal",
                    flight.visited(),
                    flight.total()
                );
                self.landed_at = Some(flight.landing_point(&state.position_m));
            }
        }
    }

    fn period(&mut self, time_s: f64, state: &State, stream: &mut dyn FnMut(Setpoint)) {
        let Some(flight) = self.flight.as_mut() else {
            return;
        };
        let dynamics = flight.mission().dynamics;
        let budget = Duration::from_secs_f64(self.budget_share * dynamics.dt_s);
        // The plan as it is before the solve (the horizon shifts its own first), for the
        // setpoints due during the solve: none in lock-step, none before the first plan.
        let plan_time_s = flight.copy_plan(&mut self.frozen_plan);
        let owed = self.shutter.owed();
        let frozen = match (self.lock_step, plan_time_s, self.seen) {
            (false, Some(plan_time_s), Some(seen)) => Some(Frozen {
                plan: &self.frozen_plan,
                plan_time_s,
                dynamics,
                heading_rad: flight.heading(owed.map(|s| s.face())),
                shot: owed,
                state_time_s: seen.time_s,
                state_wall: seen.wall,
                state_sequence: seen.sequence,
            }),
            _ => None,
        };
        let clock = StreamingClock::new(
            self.clock,
            self.setpoint_interval,
            StreamState {
                last_sent: self.last_setpoint_wall,
                sequence: self.setpoints_sent,
            },
            frozen,
            stream,
        );
        let escalation_before = flight.escalation();
        let disturbance = self.observer.disturbance(&dynamics);
        let room_left = flight.set_disturbance(&disturbance);
        let period = flight.period(time_s, state, &clock, budget);
        // A vehicle that drifts but progresses is slow, not overpowered.
        let drift = period.drift_m().filter(|_| flight.stalled_periods() > 0);
        let report = period.report;
        let streamed = clock.streamed();
        let after = clock.state();
        self.last_setpoint_wall = after.last_sent;
        self.setpoints_sent = after.sequence;
        // Over the budget by more than one QP solve: the solver could not stop in time.
        let per_qp = if report.qp_solves > 0 {
            report.solve_time.div_f64(report.qp_solves as f64)
        } else {
            Duration::ZERO
        };
        let overrun = report.solve_time > budget + per_qp;
        self.periods += 1;
        self.deadline_misses += u32::from(overrun);
        self.fallbacks += u32::from(report.source != PlanSource::Optimal);
        self.last_overrun = overrun;
        self.last_period = Some(period);
        self.status_due = true;
        let source = match report.source {
            PlanSource::Optimal => "optimal",
            PlanSource::Incumbent { .. } => "incumbent",
            PlanSource::Shifted => "shifted",
            PlanSource::Braking => "braking",
        };
        let (visited, total) = (flight.visited(), flight.total());
        let patience = flight.settings().progress.patience_periods;
        log!(
            "t={time_s:.1}s period {} {} {visited}/{total} solve {:.1}ms {source} nodes {} gap {:.3} from {} (off {:.2} m) to go {:.1}s{}{}{}",
            self.periods,
            mode_name(self.mode()),
            report.solve_time.as_secs_f64() * 1e3,
            report.nodes,
            gap(&report.source),
            if period.from_plan { "plan" } else { "state" },
            period.tracking_error_m(),
            report.time_to_go_s,
            if overrun { " OVERRUN" } else { "" },
            Streamed(streamed),
            Pushed(disturbance)
        );
        if report.escalation != escalation_before {
            log!(
                "t={time_s:.1}s no progress for {patience} periods at {visited}/{total}, {:.1}s to go: escalation {}",
                report.time_to_go_s,
                report.escalation.name()
            );
        }
        if report.escalation == Escalation::Aborted {
            self.aborted_at = Some(state.position_m);
            self.enter_hold(HoldReason::NoProgress);
        } else if self.push.observe_hold(room_left, dynamics.dt_s) {
            let d = disturbance.force_n;
            log!(
                "t={time_s:.1}s a push of ({:.1}, {:.1}, {:.1}) N for {PUSHED_S} s leaves {:.0}% of the thrust margin, less than {:.0}%: aborting",
                d.x,
                d.y,
                d.z,
                100.0 * room_left.max(0.0),
                100.0 * MIN_ROOM_LEFT
            );
            self.aborted_at = Some(state.position_m);
            self.enter_hold(HoldReason::Overpowered);
        } else if let Some(push) = self.push.observe(drift, dynamics.dt_s) {
            log!(
                "t={time_s:.1}s pushed off its plans by ({:.2}, {:.2}, {:.2}) m/s² for {PUSHED_S} s, more than the flight controller holds: aborting",
                push.x,
                push.y,
                push.z
            );
            self.aborted_at = Some(state.position_m);
            self.enter_hold(HoldReason::Overpowered);
        }
    }

    /// Starts flying `mission` (as received) from `state`, after what the journal says was
    /// searched of it on this run of the flight controller, and begins the journal's record
    /// of this flight. The plan copied
    /// during solves gets the flight's capacity (allocated here, once per mission).
    /// With a noisy sensor the windows plan their visits deeper into each region, and from
    /// the plan's state within a wider bound, by the margin of the filter's steady
    /// deviation: a picture counts only that far inside ([`Flight::observe`]).
    fn start(&mut self, mission: &Mission, state: &State) -> Result<&Flight, StartError> {
        let run_id = self.run_id.unwrap_or(0);
        let searched = self.journal.resume(mission, run_id, self.fc_shots_taken);
        let margin = self.estimator.steady_margin_m(&mission.dynamics);
        let mut settings = self.horizon_settings;
        settings.visit_margin_m += margin;
        let mut bound = self.tracking_bound;
        bound.position_m += margin;
        let flight = Flight::start(mission, state, settings, bound, &searched, margin)?;
        self.journal.begin(mission, flight.route(), run_id);
        self.received = Some(mission.clone());
        self.first_shot = self.shutter.next_number();
        self.push = PushMonitor::new();
        self.frozen_plan = WindowPlan::with_capacity(flight.settings().window_capacity());
        Ok(self.flight.insert(flight))
    }

    fn enter_hold(&mut self, reason: HoldReason) {
        if self.hold != Some(reason) {
            match self.last_good {
                Some(p) => log!(
                    "hold ({reason:?}) at ({:.1}, {:.1}, {:.1})",
                    p.position_m.x,
                    p.position_m.y,
                    p.position_m.z
                ),
                None => log!("hold ({reason:?}): no good state yet, nothing to hold at"),
            }
        }
        self.hold = Some(reason);
    }

    /// The state deadline passed: the flight controller is silent when no state came for the
    /// state timeout since onboard was ready for one (a long solve is not the FC's silence:
    /// in lock-step it waits for the answer).
    pub fn on_silence(&mut self) {
        let waited = self.clock.now().saturating_sub(self.ready_since);
        if waited < self.state_timeout {
            return;
        }
        if self.mission().is_some() && (self.last_good.is_some() || self.hold.is_some()) {
            self.enter_hold(HoldReason::StaleState);
            self.note_mode();
        }
    }

    /// The setpoint interval: a setpoint in real-time mode, and while the flight controller
    /// is silent (a hold, in either mode).
    pub fn on_tick(&mut self) -> Option<Setpoint> {
        let silent = self.hold == Some(HoldReason::StaleState);
        if self.lock_step && !silent {
            return None;
        }
        let seen = self.seen?;
        let since = self.clock.now().saturating_sub(seen.wall);
        self.setpoint_at(seen.time_s + since.as_secs_f64())
    }

    /// The setpoint for FC time `time_s`: hold, land, or track the plan.
    fn setpoint_at(&mut self, time_s: f64) -> Option<Setpoint> {
        let dynamics = self.mission()?.dynamics;
        let (mode, point) = match (self.hold, self.landed_at, self.last_good, &self.flight) {
            (Some(_), _, Some(good), _) => {
                let at = self.aborted_at.unwrap_or(good.position_m);
                (SetpointMode::Hold, holding(at, &dynamics))
            }
            (Some(_), _, None, _) => return None,
            (None, Some(at), _, _) => (SetpointMode::Land, holding(at, &dynamics)),
            (None, None, _, Some(flight)) => (SetpointMode::Track, flight.plan_point(time_s)?),
            // A mission waiting for a noisy sensor's estimate to settle: hold at it, as far
            // inside the envelope as windows plan (a vehicle on the ground lifts off).
            (None, None, Some(good), None) => {
                let inside = self
                    .mission()?
                    .envelope
                    .shrunk(self.horizon_settings.envelope_margin_m);
                let at = inside.nearest_point(&good.position_m);
                (SetpointMode::Hold, holding(at, &dynamics))
            }
            (None, None, None, None) => return None,
        };
        let owed = self.shutter.owed();
        let heading = self
            .flight
            .as_mut()
            .map_or(0.0, |f| f.aim(owed.map(|s| s.face())));
        let mut out = setpoint(mode, time_s, &point, heading);
        if let Some(shot) = owed {
            shot.stamp(&mut out);
        }
        self.setpoints_sent += 1;
        self.last_setpoint_wall = self.clock.now();
        out.sequence = self.setpoints_sent;
        out.state_sequence = self.seen.map_or(0, |s| s.sequence);
        Some(out)
    }

    /// A mission upload: the reply, and on accept the new mission flown from the vehicle's
    /// current state. A refused upload leaves the mission flown as it was.
    pub fn on_upload(&mut self, payload: &[u8]) -> UploadReply {
        let Some(frame) = UploadFrame::parse(payload) else {
            let text = format!(
                "upload of {} bytes is shorter than its {UPLOAD_ID_BYTES}-byte id",
                payload.len()
            );
            log!("{text}");
            return UploadReply::reject(0, &text);
        };
        let refuse = |text: String| {
            log!("upload {} refused: {text}", frame.id);
            UploadReply::reject(frame.id, &text)
        };
        let mission = match Mission::decode(frame.mission) {
            Ok(m) => m,
            Err(e) => return refuse(e.to_string()),
        };
        if let Err(e) = mission.one_vehicle() {
            return refuse(e.to_string());
        }
        let reply = UploadReply::accept(frame.id, mission.name());
        match self.last_good {
            Some(state) => match self.start(&mission, &state) {
                Ok(flight) => {
                    log!(
                        "upload {}: {}{}",
                        frame.id,
                        FlownWith(flight),
                        Resumed(flight)
                    );
                    self.pending = None;
                }
                Err(e) => return refuse(e.to_string()),
            },
            None => {
                self.flight = None;
                self.pending = Some(mission);
            }
        }
        self.landed_at = None;
        self.aborted_at = None;
        if self.hold.is_some_and(HoldReason::is_final) {
            self.hold = None;
        }
        self.last_overrun = false;
        log!("upload {} accepted: mission {}", frame.id, reply.text());
        self.note_mode();
        reply
    }

    fn note_mode(&mut self) {
        let now = (self.mode(), self.hold_reason());
        if now != self.announced {
            if now.0 != self.announced.0 {
                log!("mode {}", mode_name(now.0));
            }
            self.announced = now;
            self.status_due = true;
        }
    }

    /// The status, when one is due (a period ran or the mode changed since the last one).
    pub fn take_status(&mut self) -> Option<PlannerStatus> {
        if !core::mem::take(&mut self.status_due) {
            return None;
        }
        self.statuses_sent += 1;
        Some(self.status())
    }

    /// The status now (its sequence is that of the last status taken).
    pub fn status(&self) -> PlannerStatus {
        let period = self.last_period.as_ref();
        let report = period.map(|p| &p.report);
        let (visited, total) = self
            .flight
            .as_ref()
            .map_or((0, 0), |f| (f.visited(), f.total()));
        PlannerStatus {
            version: CONTRACT_VERSION,
            mode: self.mode().into(),
            hold_reason: self.hold_reason().into(),
            plan_source: report
                .map_or(PlanSourceCode::None, |r| match r.source {
                    PlanSource::Optimal => PlanSourceCode::Optimal,
                    PlanSource::Incumbent { .. } => PlanSourceCode::Incumbent,
                    PlanSource::Shifted => PlanSourceCode::Shifted,
                    PlanSource::Braking => PlanSourceCode::Braking,
                })
                .into(),
            sequence: self.statuses_sent,
            time_s: self.seen.map_or(0.0, |s| s.time_s),
            periods: self.periods,
            targets_visited: visited as u32,
            targets_total: total as u32,
            last_solve_ms: report.map_or(0.0, |r| r.solve_time.as_secs_f64() * 1e3),
            nodes: report.map_or(0, |r| r.nodes),
            gap: report.map_or(f64::INFINITY, |r| gap(&r.source)),
            deadline_misses: self.deadline_misses,
            fallbacks: self.fallbacks,
            pictures_owed: self.shutter.queued() as u32,
            pictures_refused: self.shutter.refused(),
            escalation: report.map_or(Escalation::None, |r| r.escalation).code(),
            planned_from_plan: u8::from(period.is_some_and(|p| p.from_plan)),
            window_error: u8::from(report.is_some_and(|r| r.window_error)),
            solids_in_window: report
                .map_or(0, |r| u16::try_from(r.solids_in_window).unwrap_or(u16::MAX)),
            solids_left_out: report
                .map_or(0, |r| u16::try_from(r.solids_left_out).unwrap_or(u16::MAX)),
            time_to_go_s: report.map_or(f64::INFINITY, |r| r.time_to_go_s),
            tracking_error_m: period.map_or(0.0, Period::tracking_error_m),
        }
    }

    /// Logs the final line: why onboard stops and what it did.
    pub fn log_stop(&self, why: &str) {
        let s = self.status();
        log!(
            "stopped ({why}): mode {}, {} periods, {}/{} targets, {} deadline misses, {} fallbacks, {} setpoints, {} pictures owed, {} refused",
            mode_name(self.mode()),
            s.periods,
            s.targets_visited,
            s.targets_total,
            s.deadline_misses,
            s.fallbacks,
            self.setpoints_sent,
            s.pictures_owed,
            s.pictures_refused
        );
    }
}
