//! Honest limits: a vehicle pushed off its plans by more than the flight controller holds
//! (a wind beyond the thrust margin, a downdraft, a failing motor) is told apart from one
//! that lags a little, and the flight is aborted with the reason (docs/design.md §10).
//!
//! The flight controller holds a steady wind by its integral, so a vehicle it can hold
//! follows its plans within the tracking bound once the integral has learnt the wind. One
//! it cannot hold drifts off every plan the same way: planned from the measured state each
//! period (it is out of the bound), it is found one period later `e` off the plan's state,
//! the drift under a constant unheld push `a = 2 e / dT^2`. The vehicle is overpowered when,
//! for [`PUSHED_S`] of periods in a row (longer than the integral takes to learn a wind,
//! about 6 s), each period
//!
//! - drifted by a push of at least [`MIN_PUSH_MPS2`],
//! - within [`MAX_ANGLE_COS`] of the pushes' mean direction,
//! - made no progress (the progress monitor's, docs/design.md §6: a vehicle in a 25 m/s
//!   wind lags its plans the same way period after period, but searches on and ends the
//!   mission, slower),
//!
//! and the push did not fall by more than [`MAX_EASING`] from the first of those periods to
//! the last: a wind the integral is still learning eases off, period after period (own-light-
//! quad starting into 12 m/s: 1.2 to 0.4 m/s² over 10 s), one it cannot hold does not.
//! Noise and turbulence drift in no steady direction.

use heapless::Deque;
use nalgebra::Vector3;

/// How long a vehicle must be pushed the same way to be overpowered, seconds of periods.
pub const PUSHED_S: f64 = 6.0;

/// The most periods [`PUSHED_S`] may take (a mission with `dT` below 0.375 s looks at
/// 16 periods, less than [`PUSHED_S`]).
pub const MAX_PUSHED_PERIODS: usize = 16;

/// The smallest push that counts, m/s² (2 e / dT^2: 0.25 m of drift in a 1 s period).
pub const MIN_PUSH_MPS2: f64 = 0.5;

/// How far a period's drift may turn from the mean direction and still be the same push:
/// the cosine of the angle (45 degrees).
pub const MAX_ANGLE_COS: f64 = core::f64::consts::FRAC_1_SQRT_2;

/// How much the push may ease off over [`PUSHED_S`] and still be one the flight controller
/// cannot hold: a tenth.
pub const MAX_EASING: f64 = 0.1;

/// The least share of the still-air input a push may leave on any side of the hover and the
/// vehicle still fly its mission: a tenth (on the paper's vehicle 0.2 N to climb with,
/// 0.3 m/s at most, which a 2.9 m/s downdraft leaves; horizontally, 47 m/s of wind). A
/// quarter aborted 8 of 18 missions in moderate turbulence, whose downdrafts take 1.6 N of
/// the 2.1 N for seconds at a time and pass.
pub const MIN_ROOM_LEFT: f64 = 0.1;

/// The periods a mission of period `dt_s` must be pushed for: [`PUSHED_S`] of them, at
/// least 2, at most [`MAX_PUSHED_PERIODS`].
pub fn pushed_periods(dt_s: f64) -> usize {
    ((PUSHED_S / dt_s).ceil() as usize).clamp(2, MAX_PUSHED_PERIODS)
}

/// The last periods' pushes.
#[derive(Debug, Clone, Default)]
pub struct PushMonitor {
    pushes: Deque<Vector3<f64>, MAX_PUSHED_PERIODS>,
    /// Periods in a row whose estimated disturbance left less than [`MIN_ROOM_LEFT`].
    unheld: usize,
}

impl PushMonitor {
    /// A monitor that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// One period `dt_s` after the last: `drift_m`, where the vehicle is less where the last
    /// plan has it (`None` when the window was planned from the plan, the vehicle being
    /// within the tracking bound, when there was no plan, or when the period progressed).
    /// Returns the mean push, m/s², when the vehicle is overpowered.
    pub fn observe(&mut self, drift_m: Option<Vector3<f64>>, dt_s: f64) -> Option<Vector3<f64>> {
        let push = drift_m
            .map(|e| e * (2.0 / (dt_s * dt_s)))
            .filter(|a| a.norm() >= MIN_PUSH_MPS2 && a.iter().all(|c| c.is_finite()));
        let Some(push) = push else {
            self.pushes.clear();
            return None;
        };
        let needed = pushed_periods(dt_s);
        while self.pushes.len() >= needed {
            self.pushes.pop_front();
        }
        let _ = self.pushes.push_back(push);
        if self.pushes.len() < needed {
            return None;
        }
        let mean = self.pushes.iter().sum::<Vector3<f64>>() / needed as f64;
        let direction = mean.try_normalize(1e-12)?;
        let same_way = self
            .pushes
            .iter()
            .all(|a| a.dot(&direction) >= MAX_ANGLE_COS * a.norm());
        let along = |a: Option<&Vector3<f64>>| a.map_or(0.0, |a| a.dot(&direction));
        let eased = along(self.pushes.back()) < (1.0 - MAX_EASING) * along(self.pushes.front());
        (same_way && !eased).then_some(mean)
    }

    /// One period `dt_s` after the last, whose model in the estimated disturbance left
    /// `room_left` of the still-air input around the hover
    /// ([`planner_core::horizon::Horizon::set_disturbance`]). True once it left less than
    /// [`MIN_ROOM_LEFT`] for [`pushed_periods`] in a row: a push measured beyond what the
    /// thrust holds with room to fly (a gust for less than that is ridden out).
    pub fn observe_hold(&mut self, room_left: f64, dt_s: f64) -> bool {
        self.unheld = if room_left >= MIN_ROOM_LEFT {
            0
        } else {
            self.unheld + 1
        };
        self.unheld >= pushed_periods(dt_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_push_is_reported_after_its_periods_and_a_lag_is_not() {
        let mut m = PushMonitor::new();
        let down = Vector3::new(0.1, 0.0, -0.5);
        for _ in 1..pushed_periods(1.0) {
            assert_eq!(m.observe(Some(down), 1.0), None);
        }
        let push = m.observe(Some(down), 1.0).expect("overpowered");
        assert!((push - down * 2.0).norm() < 1e-12);
        // A period within the bound starts the count again.
        assert_eq!(m.observe(None, 1.0), None);
        assert_eq!(m.observe(Some(down), 1.0), None);
        // A lag below the smallest push never counts.
        let mut lag = PushMonitor::new();
        for _ in 0..3 * MAX_PUSHED_PERIODS {
            assert_eq!(lag.observe(Some(Vector3::new(0.2, 0.0, 0.0)), 1.0), None);
        }
    }

    #[test]
    fn drifts_in_changing_directions_are_no_push() {
        // Noise or turbulence: large drifts, turning round the compass.
        let mut m = PushMonitor::new();
        for k in 0..4 * MAX_PUSHED_PERIODS {
            let angle = k as f64 * 2.0;
            let drift = Vector3::new(angle.cos(), angle.sin(), 0.0);
            assert_eq!(m.observe(Some(drift), 1.0), None, "period {k}");
        }
        // A non-finite drift counts as none.
        assert_eq!(m.observe(Some(Vector3::new(f64::NAN, 0.0, 0.0)), 1.0), None);
    }

    #[test]
    fn a_push_the_integral_is_learning_eases_off_and_is_no_abort() {
        // own-light-quad (dT = 0.5 s) starting into 12 m/s: drifts 0.31 m, then down by
        // about 5% a period as the flight controller's integral learns the wind.
        let mut m = PushMonitor::new();
        let mut drift = 0.31;
        for _ in 0..40 {
            assert_eq!(m.observe(Some(Vector3::new(-drift, 0.0, 0.0)), 0.5), None);
            drift *= 0.95;
        }
        // The same push held: after 6 s of 0.5 s periods.
        let mut held = PushMonitor::new();
        for k in 1..=pushed_periods(0.5) {
            let out = held.observe(Some(Vector3::new(-0.2, 0.0, 0.0)), 0.5);
            assert_eq!(out.is_some(), k == 12, "period {k}");
        }
    }

    #[test]
    fn a_disturbance_beyond_the_thrust_aborts_after_its_periods_and_a_gust_does_not() {
        let mut m = PushMonitor::new();
        for _ in 1..pushed_periods(1.0) {
            assert!(!m.observe_hold(0.05, 1.0));
        }
        // Room again (the gust is over): the count starts over.
        assert!(!m.observe_hold(MIN_ROOM_LEFT, 1.0));
        for _ in 1..pushed_periods(1.0) {
            assert!(!m.observe_hold(-0.2, 1.0));
        }
        assert!(m.observe_hold(0.09, 1.0));
    }

    #[test]
    fn the_periods_span_six_seconds_within_the_capacity() {
        assert_eq!(pushed_periods(1.0), 6);
        assert_eq!(pushed_periods(0.5), 12);
        assert_eq!(pushed_periods(0.1), MAX_PUSHED_PERIODS);
        assert_eq!(pushed_periods(10.0), 2);
    }
}
