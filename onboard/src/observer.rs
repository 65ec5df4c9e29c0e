//! The force on the vehicle that the model does not know (wind, a mass or thrust error),
//! estimated from the force the flight controller applied and the motion it gave
//! (docs/design.md §10).
//!
//! The flight controller cancels a steady push with its integral, so the plan's feed-forward
//! is flown even in a wind; what the push takes is thrust. Planned on the calm-air bounds, a
//! window in a 12 m/s wind commands inputs the flight controller can only give by cutting
//! them, and a descent in a downdraft plans with thrust that is not there. With the push `d`
//! known the windows plan on the calm-air input it leaves ([`Dynamics::under`]).
//!
//! # The observer
//! Per axis a Kalman filter on `x = [v, delta]`, `delta = d / m` the unmodelled acceleration:
//!
//! - **Predict** over the time `h` since the last state under the applied force `F` of that
//!   state ([`VehicleState::applied_force_n`](searchplan_link::contract::VehicleState)):
//!   `v' = e v + g (a + delta)`, `a = (F - u_g) / m`, `delta' = delta`, with the decay `e`
//!   and gain `g` of the mission's model over `h` ([`Dynamics::velocity_response`]). Process noise: white acceleration of
//!   [`FAST_SD_MPS2`] on `v` (what changes faster than the estimate should follow: turbulence,
//!   the flight controller's own tick) and a random walk of [`DRIFT_SD`] on `delta`.
//! - **Update** with the measured velocity, of the sensor's deviation or at least
//!   [`MIN_VELOCITY_SD_MPS`].
//!
//! With these the estimate follows a step of the push with a time constant of about 3 s,
//! half the flight controller's integral's, and is hardly moved by a GPS's velocity noise
//! (worked out in the tests). The reserve kept off each bound is [`RESERVE_DEVIATIONS`]
//! deviations of the estimate's own swing over [`SWING_TIME_S`], once it has settled from its
//! prior ([`SETTLE_S`]): none in steady air, some in turbulence and after a gust.

use nalgebra::{Matrix2, Vector2, Vector3};
use planner_core::dynamics::{Disturbance, Dynamics, State};

/// Deviation of the acceleration the estimate is not to follow, m/s² (white, on `v`).
pub const FAST_SD_MPS2: f64 = 0.3;

/// Deviation of the random walk of the unmodelled acceleration, m/s² per √s.
pub const DRIFT_SD: f64 = 0.1;

/// Least velocity deviation assumed of a measurement, m/s: exact states still carry the
/// flight controller's tick and the sampling of a push that changes within it.
pub const MIN_VELOCITY_SD_MPS: f64 = 0.05;

/// Deviation of the unmodelled acceleration before any state, m/s².
pub const PRIOR_SD_MPS2: f64 = 1.0;

/// A gap between states longer than this starts the velocity again from the measurement
/// (the push estimate is kept), seconds.
pub const MAX_GAP_S: f64 = 1.0;

/// The time over which the estimate's swing is averaged for the reserve, seconds.
pub const SWING_TIME_S: f64 = 5.0;

/// The time the estimate takes to settle from its prior, seconds (about twice its time
/// constant): its swing meanwhile is the estimate learning, not the air, and is not kept.
pub const SETTLE_S: f64 = 6.0;

/// Deviations of the swing kept in reserve off each input bound.
pub const RESERVE_DEVIATIONS: f64 = 2.0;

/// One axis: `[v, delta]`, its covariance, and the swing of `delta` (mean and variance).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    x: Vector2<f64>,
    p: Matrix2<f64>,
    mean: f64,
    variance: f64,
}

/// The disturbance observer of one vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceObserver {
    velocity_sd_mps: f64,
    axes: [Axis; 3],
    last_s: Option<f64>,
    first_s: Option<f64>,
}

impl DisturbanceObserver {
    /// An observer of a velocity sensor of deviation `velocity_sd_mps` (0 for exact states),
    /// knowing no push yet.
    pub fn new(velocity_sd_mps: f64) -> Self {
        let prior = Axis {
            x: Vector2::zeros(),
            p: Matrix2::new(0.0, 0.0, 0.0, PRIOR_SD_MPS2 * PRIOR_SD_MPS2),
            mean: 0.0,
            variance: 0.0,
        };
        Self {
            velocity_sd_mps: velocity_sd_mps.max(MIN_VELOCITY_SD_MPS),
            axes: [prior; 3],
            last_s: None,
            first_s: None,
        }
    }

    /// Takes the state of FC time `time_s`: its measured velocity, and the force the flight
    /// controller applied since the last state, on `dynamics`.
    pub fn update(
        &mut self,
        time_s: f64,
        velocity_mps: &Vector3<f64>,
        applied_force_n: &Vector3<f64>,
        dynamics: &Dynamics,
    ) {
        let r = self.velocity_sd_mps * self.velocity_sd_mps;
        let h = match self.last_s {
            Some(t) if time_s > t && time_s - t <= MAX_GAP_S => time_s - t,
            Some(t) if time_s == t => return,
            _ => {
                self.last_s = Some(time_s);
                self.first_s.get_or_insert(time_s);
                for (axis, v) in self.axes.iter_mut().zip(velocity_mps.iter()) {
                    axis.x[0] = *v;
                    axis.p[(0, 0)] = r;
                    axis.p[(0, 1)] = 0.0;
                    axis.p[(1, 0)] = 0.0;
                }
                return;
            }
        };
        self.last_s = Some(time_s);
        let (e, g) = dynamics.velocity_response(h);
        let estimate = State {
            position_m: Vector3::zeros(),
            velocity_mps: Vector3::from_fn(|i, _| self.axes[i].x[0]),
        };
        let free = dynamics.advance(&estimate, applied_force_n, h).velocity_mps;
        let f = Matrix2::new(e, g, 0.0, 1.0);
        let (fast, drift) = (FAST_SD_MPS2 * FAST_SD_MPS2, DRIFT_SD * DRIFT_SD);
        let q = Matrix2::new(
            fast * h + drift * h * h * h / 3.0,
            drift * h * h / 2.0,
            drift * h * h / 2.0,
            drift * h,
        );
        let settling = self.first_s.is_some_and(|t0| time_s - t0 < SETTLE_S);
        let weight = (h / SWING_TIME_S).min(1.0);
        for (i, axis) in self.axes.iter_mut().enumerate() {
            let predicted_x = Vector2::new(free[i] + g * axis.x[1], axis.x[1]);
            let predicted_p = f * axis.p * f.transpose() + q;
            let s = predicted_p[(0, 0)] + r;
            let gain = predicted_p.column(0) / s;
            let innovation = velocity_mps[i] - predicted_x[0];
            axis.x = predicted_x + gain * innovation;
            axis.p = predicted_p - gain * predicted_p.row(0);
            axis.p = (axis.p + axis.p.transpose()) * 0.5;
            let delta = axis.x[1];
            if settling {
                axis.mean = delta;
                continue;
            }
            let off = delta - axis.mean;
            axis.mean += weight * off;
            axis.variance = (1.0 - weight) * (axis.variance + weight * off * off);
        }
    }

    /// The estimated push, newtons, on a vehicle of `mass_kg`.
    pub fn force_n(&self, mass_kg: f64) -> Vector3<f64> {
        Vector3::from_fn(|i, _| self.axes[i].x[1] * mass_kg)
    }

    /// The push and the reserve to plan with, on `dynamics` (nothing before any state).
    pub fn disturbance(&self, dynamics: &Dynamics) -> Disturbance {
        if self.last_s.is_none() {
            return Disturbance::default();
        }
        let m = dynamics.mass_kg;
        Disturbance {
            force_n: self.force_n(m),
            reserve_n: Vector3::from_fn(|i, _| {
                RESERVE_DEVIATIONS * self.axes[i].variance.max(0.0).sqrt() * m
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 0.02;

    /// SplitMix64 and Box-Muller, for reproducible noise.
    struct Noise(u64);

    impl Noise {
        fn normal(&mut self) -> f64 {
            let mut uniform = || {
                self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = self.0;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
            };
            let (u1, u2) = (1.0 - uniform(), uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
    }

    /// A vehicle on its model with an extra push `d` (the flight controller applying `F`),
    /// observed at 50 Hz with velocity noise `sd`; the estimates over `seconds`.
    fn observe(
        d: &Dynamics,
        push_n: impl Fn(f64) -> Vector3<f64>,
        sd: f64,
        seconds: f64,
    ) -> Vec<Disturbance> {
        let mut o = DisturbanceObserver::new(sd);
        let mut noise = Noise(11);
        let mut truth = State::at_rest(Vector3::new(50.0, 50.0, 20.0));
        let mut out = Vec::new();
        let mut applied = d.hover_input_n();
        for k in 0..(seconds / H) as usize {
            let t = k as f64 * H;
            let measured = truth.velocity_mps + Vector3::from_fn(|_, _| sd * noise.normal());
            o.update(t, &measured, &applied, d);
            out.push(o.disturbance(d));
            // The controller's force: the hover, a manoeuvre, less what it learnt of the
            // push (none here: the observer must see the push whatever the controller does).
            applied = d.hover_input_n() + Vector3::new(4.0 * (0.3 * t).sin(), 0.0, 0.0);
            truth = d.advance(&truth, &(applied + push_n(t)), H);
        }
        out
    }

    #[test]
    fn a_steady_push_is_found_within_a_few_seconds_and_leaves_no_reserve() {
        let d = Dynamics::paper_evaluation();
        // 12 m/s of wind along -y on the paper's vehicle (m c w = 9 N) rising at 20 s, once
        // the observer has settled in still air.
        let push = Vector3::new(0.0, -9.0, 0.0);
        let estimates = observe(
            &d,
            |t| if t >= 20.0 { push } else { Vector3::zeros() },
            0.0,
            100.0,
        );
        let after = &estimates[(20.0 / H) as usize..];
        // A time constant of about 3 s: 63% at 2-4 s, within 5% by 12 s.
        let reached = |fraction: f64| {
            after
                .iter()
                .position(|e| e.force_n.y <= fraction * push.y)
                .map(|k| k as f64 * H)
        };
        let t63 = reached(0.63).expect("reaches 63%");
        assert!((2.0..=4.0).contains(&t63), "63% after {t63} s");
        assert!(reached(0.95).expect("reaches 95%") <= 12.0);
        let last = estimates.last().unwrap();
        assert!((last.force_n - push).norm() < 0.05, "{:?}", last.force_n);
        // Steady air for 80 s: the swing of the step dies away over a few swing times (the
        // reserve remembers it, as it should a gust), and with it the reserve.
        assert!(last.reserve_n.amax() < 0.5, "{:?}", last.reserve_n);
        let at_step = after[(10.0 / H) as usize].reserve_n.y;
        assert!(
            at_step > 4.0 * last.reserve_n.y,
            "{at_step} N 10 s after the step"
        );
    }

    #[test]
    fn gps_velocity_noise_hardly_moves_the_estimate() {
        let d = Dynamics::paper_evaluation();
        let estimates = observe(&d, |_| Vector3::zeros(), 0.5, 120.0);
        let late = &estimates[estimates.len() / 2..];
        let rms =
            (late.iter().map(|e| e.force_n.norm_squared()).sum::<f64>() / late.len() as f64).sqrt();
        // 0.5 m/s of noise on each fix: the estimate stays within a few tenths of a newton
        // (against 35 N of authority) and so does the reserve.
        assert!(rms < 0.4, "rms {rms} N");
        let reserve = late.iter().map(|e| e.reserve_n.amax()).fold(0.0, f64::max);
        assert!(reserve < 0.8, "reserve {reserve} N");
    }

    #[test]
    fn a_swinging_push_is_followed_in_part_and_kept_in_reserve() {
        let d = Dynamics::paper_evaluation();
        // A vertical push swinging by 1.5 N over 8 s (turbulence, slowly).
        let estimates = observe(
            &d,
            |t| Vector3::new(0.0, 0.0, 1.5 * (std::f64::consts::TAU * t / 8.0).sin()),
            0.0,
            60.0,
        );
        let late = &estimates[estimates.len() / 2..];
        let swing = late.iter().map(|e| e.force_n.z.abs()).fold(0.0, f64::max);
        assert!((0.5..1.5).contains(&swing), "followed up to {swing} N");
        let reserve = late.iter().map(|e| e.reserve_n.z).fold(f64::MAX, f64::min);
        assert!(reserve > 0.5, "reserve at least {reserve} N");
    }

    #[test]
    fn nothing_is_known_before_a_state_and_a_gap_keeps_the_push() {
        let d = Dynamics::paper_evaluation();
        let mut o = DisturbanceObserver::new(0.0);
        assert_eq!(o.disturbance(&d), Disturbance::default());
        let push = Vector3::new(3.0, 0.0, 0.0);
        let mut truth = State::at_rest(Vector3::zeros());
        for k in 0..1000 {
            o.update(k as f64 * H, &truth.velocity_mps, &d.hover_input_n(), &d);
            truth = d.advance(&truth, &(d.hover_input_n() + push), H);
        }
        let before = o.force_n(d.mass_kg);
        assert!((before - push).norm() < 0.1, "{before:?}");
        o.update(1000.0, &Vector3::new(7.0, 0.0, 0.0), &d.hover_input_n(), &d);
        assert_eq!(o.force_n(d.mass_kg), before);
    }
}
