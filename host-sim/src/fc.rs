//! The flight controller's logic, without IPC: which setpoint is flown, the failsafe, one
//! tick of control and integration, and the sample it records. [`crate::fly`] runs it
//! against onboard over iceoryx2.
//!
//! - A setpoint is **valid** when its version is this build's, its mode code is known and
//!   every number is finite. Invalid ones are counted and ignored (treated as missing).
//! - Received setpoints are applied after the latency ([`crate::disturbance`]); the newest
//!   released one is flown. A Track setpoint is extrapolated by its velocity from its
//!   `time_s` to the tick's time (at most [`EXTRAPOLATE_MAX_S`]); Hold and Land hold their
//!   position (landing itself is not simulated: the flight ends there).
//! - **Failsafe**: with no valid setpoint released for [`FAILSAFE_AFTER_S`] of FC time, the
//!   FC holds the position it is at (brake and hover) and sets `FAILSAFE_HOLD` until a valid
//!   setpoint arrives. Before the first setpoint the vehicle hovers where it is.
//! - **Camera**: a setpoint whose `camera_shot` number is above the pictures taken so far
//!   takes that picture along its `camera_axis`, at the vehicle's true position at the tick
//!   it is released, even when a newer setpoint released at the same tick is the one flown;
//!   the state acknowledges it (`shots_taken`). Onboard repeats a number until then, and
//!   sends the next only after it, so one tick never releases two new numbers.
//! - **Controller state**: the controller's integral ([`Controller::reset`]) is cleared when
//!   the target position moves by more than [`TARGET_JUMP_RESET_M`] from one tick to the
//!   next (the first setpoint far from where the vehicle hovered, a replan that moved the
//!   setpoint, a failsafe engaging far from the setpoint), and kept otherwise. It is not
//!   cleared when the failsafe engages as such: the hold is where the vehicle is, and the
//!   integral holds what the controller learnt of the wind, which the hold needs as much as
//!   the tracking did (PX4 likewise keeps it while its position control stays enabled).
//! - **Tracking error**: every tick that flies a Track setpoint (not the failsafe, not a
//!   hold) records the distance between the target position the controller was given and
//!   the vehicle's true position ([`FlightController::tracking`]).

use std::collections::VecDeque;

use nalgebra::Vector3;
use planner_core::dynamics::{Dynamics, State};
use searchplan_link::contract::{check_version, Setpoint, SetpointMode, StateFlags};

use crate::controller::{Controller, Target};
use crate::report::TrackingFigures;
use crate::trajectory::{CameraShot, Sample};
use crate::vehicle::Vehicle;

/// Time without a valid setpoint after which the FC holds on its own, seconds of FC time.
pub const FAILSAFE_AFTER_S: f64 = 0.5;
/// Longest extrapolation of a Track setpoint along its velocity, seconds.
pub const EXTRAPOLATE_MAX_S: f64 = 0.5;
/// A move of the target position from one tick to the next beyond which the controller's
/// integral is cleared, metres (a Track setpoint moves at most 0.3 m per 20 ms tick at
/// 15 m/s).
pub const TARGET_JUMP_RESET_M: f64 = 5.0;

/// Why a setpoint was not flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// Another contract version.
    Version,
    /// Unknown mode code.
    Mode,
    /// NaN or infinite values.
    NotFinite,
}

/// The flight controller: the vehicle, its controller and the setpoint in force.
#[derive(Debug, Clone)]
pub struct FlightController {
    /// The vehicle (true state).
    pub vehicle: Vehicle,
    /// The tracking controller.
    pub controller: Controller,
    latency_s: f64,
    pending: VecDeque<(f64, Setpoint)>,
    active: Option<Setpoint>,
    shots_taken: u32,
    last_valid_s: f64,
    failsafe_at: Option<Vector3<f64>>,
    /// Where the vehicle holds before the first setpoint.
    idle_at: Option<Vector3<f64>>,
    last_target_m: Option<Vector3<f64>>,
    resets: u32,
    tracking_m: Vec<f64>,
    applied_force_n: Vector3<f64>,
}

impl FlightController {
    /// A flight controller of a vehicle with `dynamics` at `start`, in `wind_mps`, applying
    /// setpoints `latency_s` after receipt. The wind is the vehicle's alone (the controller
    /// learns it through its integral); an owner may change `vehicle.wind_mps` before any
    /// tick, as [`crate::fly`] does each tick with the turbulence and gust.
    pub fn new(dynamics: Dynamics, start: State, wind_mps: Vector3<f64>, latency_s: f64) -> Self {
        let applied_force_n = dynamics.hover_input_n();
        let vehicle = Vehicle::new(dynamics, start, wind_mps);
        Self {
            controller: Controller::new(vehicle.model),
            vehicle,
            latency_s,
            pending: VecDeque::new(),
            active: None,
            shots_taken: 0,
            last_valid_s: 0.0,
            failsafe_at: None,
            idle_at: None,
            last_target_m: None,
            resets: 0,
            tracking_m: Vec::new(),
            applied_force_n,
        }
    }

    /// Takes a setpoint received at FC time `now_s`; it is flown from `now_s + latency`.
    pub fn receive(&mut self, setpoint: Setpoint, now_s: f64) -> Result<(), Refused> {
        check_version(setpoint.version).map_err(|_| Refused::Version)?;
        setpoint.mode().map_err(|_| Refused::Mode)?;
        let finite = [
            setpoint.position_m,
            setpoint.velocity_mps,
            setpoint.force_n,
            setpoint.camera_axis,
        ]
        .iter()
        .flatten()
        .chain([setpoint.time_s, setpoint.heading_rad].iter())
        .all(|v| v.is_finite());
        if !finite {
            return Err(Refused::NotFinite);
        }
        self.pending.push_back((now_s + self.latency_s, setpoint));
        Ok(())
    }

    /// True while the failsafe holds.
    pub fn in_failsafe(&self) -> bool {
        self.failsafe_at.is_some()
    }

    /// Where the failsafe holds, if it does.
    pub fn failsafe_position(&self) -> Option<Vector3<f64>> {
        self.failsafe_at
    }

    /// The flags of a state published now.
    pub fn flags(&self, lock_step: bool) -> StateFlags {
        let mut bits = 0;
        if self.in_failsafe() {
            bits |= StateFlags::FAILSAFE_HOLD;
        }
        if lock_step {
            bits |= StateFlags::LOCK_STEP;
        }
        StateFlags(bits)
    }

    /// The number of the newest picture taken (0 before the first), for the state.
    pub fn shots_taken(&self) -> u32 {
        self.shots_taken
    }

    /// The force applied over the last tick, newtons (the hover force before the first).
    pub fn applied_force_n(&self) -> Vector3<f64> {
        self.applied_force_n
    }

    /// The setpoint in force, if any.
    pub fn active(&self) -> Option<&Setpoint> {
        self.active.as_ref()
    }

    /// The tracking error so far (see the module documentation).
    pub fn tracking(&self) -> TrackingFigures {
        TrackingFigures::of(self.tracking_m.clone())
    }

    /// Times the controller's integral was cleared on a target jump.
    pub fn controller_resets(&self) -> u32 {
        self.resets
    }

    /// One tick at FC time `t_s`: releases due setpoints, decides the failsafe, computes the
    /// force, records the sample (the state at `t_s`) and moves the vehicle on by `h_s`.
    pub fn tick(&mut self, t_s: f64, h_s: f64) -> Sample {
        let mut camera = None;
        while let Some(&(release, sp)) = self.pending.front() {
            if release > t_s + 1e-12 {
                break;
            }
            self.pending.pop_front();
            if sp.camera_shot > self.shots_taken {
                self.shots_taken = sp.camera_shot;
                camera = Some(CameraShot {
                    optical_axis: sp.camera_axis,
                });
            }
            self.active = Some(sp);
            self.last_valid_s = release;
            self.failsafe_at = None;
        }
        let x = self.vehicle.state;
        if self.failsafe_at.is_none() && t_s - self.last_valid_s >= FAILSAFE_AFTER_S - 1e-9 {
            self.failsafe_at = Some(x.position_m);
        }
        let model = &self.controller.model;
        let (target, heading, tracking) = match (self.failsafe_at, self.active) {
            (Some(hold), _) => (Target::hold(model, hold), self.vehicle.heading_rad, false),
            // Before the first setpoint: where the vehicle was at the first tick (holding
            // wherever it is now would let it creep, a millimetre a second on the ground).
            (None, None) => (
                Target::hold(model, *self.idle_at.get_or_insert(x.position_m)),
                self.vehicle.heading_rad,
                false,
            ),
            (None, Some(sp)) => match sp.mode() {
                Ok(SetpointMode::Track) => {
                    let ahead = (t_s - sp.time_s).clamp(0.0, EXTRAPOLATE_MAX_S);
                    let v = Vector3::from(sp.velocity_mps);
                    let target = Target {
                        position_m: Vector3::from(sp.position_m) + v * ahead,
                        velocity_mps: v,
                        force_n: Vector3::from(sp.force_n),
                    };
                    (target, sp.heading_rad, true)
                }
                _ => (
                    Target::hold(model, Vector3::from(sp.position_m)),
                    sp.heading_rad,
                    false,
                ),
            },
        };
        if self
            .last_target_m
            .is_some_and(|last| (target.position_m - last).norm() > TARGET_JUMP_RESET_M)
        {
            self.controller.reset();
            self.resets += 1;
        }
        self.last_target_m = Some(target.position_m);
        if tracking {
            self.tracking_m
                .push((target.position_m - x.position_m).norm());
        }
        let u = self.controller.force(&target, &x, h_s);
        let sample = Sample {
            time_s: t_s,
            position_m: x.position_m.into(),
            velocity_mps: x.velocity_mps.into(),
            input_n: u.into(),
            heading_rad: self.vehicle.heading_rad,
            camera,
        };
        self.vehicle.advance(&u, heading, h_s);
        self.applied_force_n = u;
        sample
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use searchplan_link::contract::CONTRACT_VERSION;

    fn track(sequence: u64, t: f64, p: [f64; 3], v: [f64; 3], u: [f64; 3]) -> Setpoint {
        Setpoint {
            version: CONTRACT_VERSION,
            mode: SetpointMode::Track.into(),
            camera_shot: 0,
            sequence,
            state_sequence: sequence,
            time_s: t,
            position_m: p,
            velocity_mps: v,
            force_n: u,
            heading_rad: 0.0,
            camera_axis: [0.0, 1.0, 0.0],
            run_id: 1,
        }
    }

    #[test]
    fn setpoints_that_stop_bring_a_hold_within_the_failsafe_time_and_braking() {
        let d = Dynamics::paper_evaluation();
        let start = State {
            position_m: Vector3::new(100.0, 100.0, 30.0),
            velocity_mps: Vector3::new(10.0, 0.0, 0.0),
        };
        let mut fc = FlightController::new(d, start, Vector3::zeros(), 0.0);
        let h = 0.02;
        let hover = d.hover_input_n();
        // Setpoints along the flight at 10 m/s (drag compensated) for 2 s, then silence.
        let mut last_sp_tick = 0;
        let mut engaged_at = None;
        let mut hold_pos = None;
        for k in 0..(30 * 50) {
            let t = k as f64 / 50.0;
            if t < 2.0 {
                let p = [100.0 + 10.0 * t, 100.0, 30.0];
                let net = 10.0 * d.mass_kg * d.drag / d.dt_s;
                fc.receive(track(k, t, p, [10.0, 0.0, 0.0], [net, 0.0, hover.z]), t)
                    .unwrap();
                last_sp_tick = k;
            }
            let sample = fc.tick(t, h);
            if fc.in_failsafe() && engaged_at.is_none() {
                engaged_at = Some(t);
                hold_pos = fc.failsafe_position();
                assert!(fc.flags(true).has(StateFlags::FAILSAFE_HOLD));
            }
            if let Some(t0) = engaged_at {
                // Never further from the hold point than the braking distance allows.
                let off = (Vector3::from(sample.position_m) - hold_pos.unwrap()).norm();
                assert!(off < 6.0, "{off} m at {t}");
                if t > t0 + 10.0 {
                    assert!(off < 0.2, "{off} m at {t}");
                }
            }
        }
        let t_last = last_sp_tick as f64 / 50.0;
        let t0 = engaged_at.expect("failsafe engaged");
        assert!(
            t0 - t_last <= FAILSAFE_AFTER_S + 1e-9,
            "{t0} after {t_last}"
        );
        assert!(t0 - t_last >= FAILSAFE_AFTER_S - 0.02 - 1e-9);
        assert!(fc.vehicle.state.velocity_mps.norm() < 0.05);
        // A setpoint again ends the hold.
        fc.receive(track(9999, 30.0, [0.0; 3], [0.0; 3], hover.into()), 30.0)
            .unwrap();
        fc.tick(30.0, h);
        assert!(!fc.in_failsafe());
    }

    #[test]
    fn tracking_counts_track_ticks_only_and_a_jump_clears_the_integral() {
        let d = Dynamics::paper_evaluation();
        let hover: [f64; 3] = d.hover_input_n().into();
        let at = [10.0, 20.0, 30.0];
        let mut fc = FlightController::new(
            d,
            State::at_rest(Vector3::from(at)),
            Vector3::new(4.0, 0.0, 0.0),
            0.0,
        );
        let h = 0.02;
        // 10 s of Track on the spot in 4 m/s of wind: counted, and the integral learns.
        for k in 0..500 {
            let t = k as f64 * h;
            fc.receive(track(k, t, at, [0.0; 3], hover), t).unwrap();
            fc.tick(t, h);
        }
        let tracked = fc.tracking();
        assert_eq!(tracked.ticks, 500);
        assert!(
            tracked.max_m < 0.5 && tracked.median_m < tracked.max_m,
            "{tracked:?}"
        );
        assert!(fc.controller.integral_mps2().x < -0.5);
        // Hold setpoints are not counted.
        for k in 500..550 {
            let t = k as f64 * h;
            let mut hold = track(k, t, at, [0.0; 3], hover);
            hold.mode = SetpointMode::Hold.into();
            fc.receive(hold, t).unwrap();
            fc.tick(t, h);
        }
        assert_eq!(fc.tracking().ticks, 500);
        assert_eq!(fc.controller_resets(), 0);
        // A setpoint 20 m away clears the integral (and the anti-windup keeps it at zero
        // while the force toward it is at its bound).
        let t = 550.0 * h;
        fc.receive(track(550, t, [30.0, 20.0, 30.0], [0.0; 3], hover), t)
            .unwrap();
        fc.tick(t, h);
        assert_eq!(fc.controller_resets(), 1);
        assert_eq!(fc.controller.integral_mps2(), Vector3::zeros());
        assert_eq!(fc.tracking().ticks, 501);
        assert!((fc.tracking().max_m - 20.0).abs() < 0.5);
        // Silence: the failsafe holds, and its ticks are not counted.
        for k in 551..700 {
            fc.tick(k as f64 * h, h);
        }
        assert!(fc.in_failsafe());
        assert_eq!(fc.tracking().ticks, 501 + 24);
    }

    #[test]
    fn bad_setpoints_are_refused() {
        let d = Dynamics::paper_evaluation();
        let mut fc = FlightController::new(
            d,
            State::at_rest(Vector3::new(1.0, 2.0, 3.0)),
            Vector3::zeros(),
            0.1,
        );
        let mut bad = track(1, 0.0, [f64::NAN, 0.0, 0.0], [0.0; 3], [0.0; 3]);
        assert_eq!(fc.receive(bad, 0.0), Err(Refused::NotFinite));
        bad.position_m = [0.0; 3];
        bad.mode = 9;
        assert_eq!(fc.receive(bad, 0.0), Err(Refused::Mode));
        bad.mode = 0;
        bad.version = CONTRACT_VERSION + 1;
        assert_eq!(fc.receive(bad, 0.0), Err(Refused::Version));
        assert!(fc.tick(0.2, 0.02).camera.is_none());
        assert!(fc.active().is_none());
    }

    /// Ticks from `from` for `n` ticks of 20 ms; the pictures taken, with their ticks.
    fn pictures(fc: &mut FlightController, from: usize, n: usize) -> Vec<(usize, [f64; 3])> {
        (from..from + n)
            .filter_map(|k| {
                let s = fc.tick(k as f64 * 0.02, 0.02);
                s.camera.map(|c| (k, c.optical_axis))
            })
            .collect()
    }

    #[test]
    fn each_picture_number_is_taken_once_at_its_release_even_when_superseded() {
        let d = Dynamics::paper_evaluation();
        let hover: [f64; 3] = d.hover_input_n().into();
        let mut fc = FlightController::new(
            d,
            State::at_rest(Vector3::new(1.0, 2.0, 3.0)),
            Vector3::zeros(),
            0.1,
        );
        let with_shot = |sequence, number, axis| {
            let mut sp = track(sequence, 0.0, [1.0, 2.0, 3.0], [0.0; 3], hover);
            sp.camera_shot = number;
            sp.camera_axis = axis;
            sp
        };
        // Picture 1 rides on two setpoints (a repeat), and a plain setpoint comes right
        // after them: all three are released at the same tick, 0.1 s later.
        fc.receive(with_shot(1, 1, [0.0, 1.0, 0.0]), 0.0).unwrap();
        fc.receive(with_shot(2, 1, [0.0, 1.0, 0.0]), 0.0).unwrap();
        fc.receive(track(3, 0.0, [1.0, 2.0, 3.0], [0.0; 3], hover), 0.0)
            .unwrap();
        assert_eq!(fc.shots_taken(), 0);
        assert_eq!(pictures(&mut fc, 0, 20), [(5, [0.0, 1.0, 0.0])]);
        assert_eq!(fc.active().unwrap().sequence, 3, "the newest is flown");
        assert_eq!(fc.shots_taken(), 1);
        // A repeat after the acknowledgement takes nothing; the next number does.
        fc.receive(with_shot(4, 1, [0.0, 1.0, 0.0]), 0.4).unwrap();
        fc.receive(with_shot(5, 2, [-1.0, 0.0, 0.0]), 0.5).unwrap();
        assert_eq!(pictures(&mut fc, 20, 20), [(30, [-1.0, 0.0, 0.0])]);
        assert_eq!(fc.shots_taken(), 2);
    }
}
