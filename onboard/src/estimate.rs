//! The vehicle's state filtered from noisy measurements: a Kalman filter on the mission's
//! point-mass model (docs/design.md §10).
//!
//! A GPS-grade position is metres off, each fix independently; planned and judged on such
//! fixes, a vehicle triggers pictures from outside their regions and holds on every fix
//! outside the world. With the sensor's standard deviations given (`--position-sd-m`,
//! `--velocity-sd-mps`) onboard filters each state before it is trusted, and knows how far
//! its estimate may be off.
//!
//! # The filter
//! The axes are independent (the model's and the noise's), so each is a filter of its own on
//! `x = [p, v]`:
//!
//! - **Predict** over the time `h` since the last state under the force the flight
//!   controller applied and the push the observer estimates ([`crate::observer`]): the
//!   mission's dynamics,
//!   [`Dynamics::advance`], with `F = [[1, (1 - e^{-c h}) / c], [0, e^{-c h}]]` (`c` the drag
//!   rate; `[[1, h], [0, 1]]` without drag) and `Q = q^2 [[h^3/3, h^2/2], [h^2/2, h]]`, white
//!   acceleration of deviation `q` ([`ACCELERATION_SD_MPS2`]) for what that force does not
//!   say: turbulence, and the push the observer has not learnt yet.
//! - **Update** with the measured position and velocity, `H = I`,
//!   `R = diag(sigma_p^2, sigma_v^2)`.
//!
//! With `sigma_p = 2 m`, `sigma_v = 0.5 m/s` at the protocol's 50 Hz the steady position
//! deviation is 0.14 m and the velocity's 0.25 m/s ([`steady_position_sd_m`]): the velocity
//! fixes, integrated, pin the position far below one fix's error. The first state, and one
//! after a gap of more than [`MAX_GAP_S`], starts the filter again from the measurement; a
//! flight starts only once the estimate has settled to [`SETTLED_FACTOR`] times its steady
//! deviation (about 2 s for GPS-grade noise): planned from the first fix, paper-face-front
//! took the vehicle 0.05 m below its envelope in its first second.
//!
//! With no sensor deviations (the default) the filter is off: the states are trusted as they
//! come, as before.

use nalgebra::{Matrix2, Vector2, Vector3};
use planner_core::dynamics::{Dynamics, State};

/// Deviation of the acceleration the applied force and the estimated push do not explain,
/// m/s² (turbulence, a push not learnt yet; generous, the position estimate hardly depends
/// on it, see the module docs).
pub const ACCELERATION_SD_MPS2: f64 = 1.0;

/// A gap between states longer than this restarts the filter from the measurement, seconds.
pub const MAX_GAP_S: f64 = 1.0;

/// Deviations of the estimate at which its margin is taken ([`Estimator::margin_m`]).
pub const MARGIN_DEVIATIONS: f64 = 3.0;

/// How close to its steady deviation the estimate must have come for a flight to start from it.
pub const SETTLED_FACTOR: f64 = 1.5;

/// The state rate the steady deviation is worked out at (docs/protocol.md, "Clocks"), Hz.
pub const STATE_RATE_HZ: f64 = 50.0;

/// The standard deviations of the vehicle's state sensor.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorNoise {
    /// Of each position component, metres.
    pub position_m: f64,
    /// Of each velocity component, metres per second.
    pub velocity_mps: f64,
    /// Of a slowly drifting bias of each position component (a GPS's), metres: the filter
    /// cannot tell it from the position, so it only widens the margins.
    pub bias_m: f64,
}

impl SensorNoise {
    /// True when the states carry no noise (no filter; a bias alone only widens margins).
    pub fn is_exact(&self) -> bool {
        self.position_m == 0.0 && self.velocity_mps == 0.0
    }
}

/// One axis: estimate and covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    p: Matrix2<f64>,
}

/// The filter of one vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimator {
    noise: SensorNoise,
    estimate: Option<(f64, State)>,
    axes: [Axis; 3],
    /// [`steady_position_sd_m`] for a drag rate, as last worked out.
    steady: Option<(f64, f64)>,
}

/// The transition and process noise of one axis over `h` seconds at drag rate `c`.
fn transition(c: f64, h: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let (gain, decay) = if c > 0.0 {
        ((1.0 - (-c * h).exp()) / c, (-c * h).exp())
    } else {
        (h, 1.0)
    };
    let f = Matrix2::new(1.0, gain, 0.0, decay);
    let q2 = ACCELERATION_SD_MPS2 * ACCELERATION_SD_MPS2;
    let q = Matrix2::new(h * h * h / 3.0, h * h / 2.0, h * h / 2.0, h) * q2;
    (f, q)
}

/// One predict-and-update of a covariance; returns the gain.
fn riccati(
    p: &mut Matrix2<f64>,
    f: &Matrix2<f64>,
    q: &Matrix2<f64>,
    r: &Matrix2<f64>,
) -> Matrix2<f64> {
    let predicted = f * *p * f.transpose() + q;
    let gain = (predicted + r)
        .try_inverse()
        .map_or(Matrix2::zeros(), |s| predicted * s);
    *p = (Matrix2::identity() - gain) * predicted;
    *p = (*p + p.transpose()) * 0.5;
    gain
}

/// The steady position deviation of the filter for `noise` on `dynamics` at
/// [`STATE_RATE_HZ`], metres (0 for exact states).
pub fn steady_position_sd_m(dynamics: &Dynamics, noise: SensorNoise) -> f64 {
    if noise.is_exact() {
        return 0.0;
    }
    let (f, q) = transition(dynamics.drag_rate(), 1.0 / STATE_RATE_HZ);
    let r = Matrix2::new(
        noise.position_m.powi(2),
        0.0,
        0.0,
        noise.velocity_mps.powi(2),
    );
    let mut p = r;
    for _ in 0..20_000 {
        riccati(&mut p, &f, &q, &r);
    }
    p[(0, 0)].sqrt()
}

impl Estimator {
    /// A filter for a sensor of `noise`, with no estimate yet.
    pub fn new(noise: SensorNoise) -> Self {
        Self {
            noise,
            estimate: None,
            axes: [Axis {
                p: Matrix2::zeros(),
            }; 3],
            steady: None,
        }
    }

    /// The sensor's noise.
    pub fn noise(&self) -> SensorNoise {
        self.noise
    }

    fn r(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.noise.position_m.powi(2),
            0.0,
            0.0,
            self.noise.velocity_mps.powi(2),
        )
    }

    /// The estimate after `measured` at FC time `time_s`, the vehicle having been given
    /// `input_n` since the last state (the plan's feed-forward force), by `dynamics`.
    pub fn update(
        &mut self,
        time_s: f64,
        measured: &State,
        input_n: &Vector3<f64>,
        dynamics: &Dynamics,
    ) -> State {
        if self.noise.is_exact() {
            return *measured;
        }
        let r = self.r();
        let h = match self.estimate {
            Some((t, _)) if time_s - t > 0.0 && time_s - t <= MAX_GAP_S => time_s - t,
            Some((t, x)) if time_s == t => return x,
            _ => {
                self.estimate = Some((time_s, *measured));
                self.axes = [Axis { p: r }; 3];
                return *measured;
            }
        };
        let Some((_, previous)) = self.estimate else {
            return *measured;
        };
        let predicted = dynamics.advance(&previous, input_n, h);
        let (f, q) = transition(dynamics.drag_rate(), h);
        let mut next = predicted;
        for (i, axis) in self.axes.iter_mut().enumerate() {
            let gain = riccati(&mut axis.p, &f, &q, &r);
            let x = Vector2::new(predicted.position_m[i], predicted.velocity_mps[i]);
            let z = Vector2::new(measured.position_m[i], measured.velocity_mps[i]);
            let x = x + gain * (z - x);
            next.position_m[i] = x[0];
            next.velocity_mps[i] = x[1];
        }
        self.estimate = Some((time_s, next));
        next
    }

    /// The position deviation of the estimate now, the largest over the axes, metres (0
    /// for exact states or before the first).
    pub fn position_sd_m(&self) -> f64 {
        if self.noise.is_exact() || self.estimate.is_none() {
            return 0.0;
        }
        self.axes
            .iter()
            .map(|a| a.p[(0, 0)].max(0.0).sqrt())
            .fold(0.0, f64::max)
    }

    /// The steady position deviation on `dynamics` ([`steady_position_sd_m`], worked out
    /// once per drag rate), metres.
    pub fn steady_position_sd_m(&mut self, dynamics: &Dynamics) -> f64 {
        let c = dynamics.drag_rate();
        match self.steady {
            Some((drag, sd)) if drag == c => sd,
            _ => {
                let sd = steady_position_sd_m(dynamics, self.noise);
                self.steady = Some((c, sd));
                sd
            }
        }
    }

    /// True when a flight on `dynamics` may start from the estimate: the states are exact,
    /// or the estimate's deviation is within [`SETTLED_FACTOR`] of its steady one.
    pub fn is_settled(&mut self, dynamics: &Dynamics) -> bool {
        if self.noise.is_exact() {
            return true;
        }
        let steady = self.steady_position_sd_m(dynamics);
        self.estimate.is_some() && self.position_sd_m() <= SETTLED_FACTOR * steady
    }

    /// How far inside a region the estimate must be for the vehicle to be in it:
    /// [`MARGIN_DEVIATIONS`] deviations of its error, the bias's included, metres.
    pub fn margin_m(&self) -> f64 {
        MARGIN_DEVIATIONS * self.position_sd_m().hypot(self.noise.bias_m)
    }

    /// [`Estimator::margin_m`] once the filter has settled on `dynamics`, metres: how much
    /// deeper the windows plan their visits.
    pub fn steady_margin_m(&mut self, dynamics: &Dynamics) -> f64 {
        MARGIN_DEVIATIONS * self.steady_position_sd_m(dynamics).hypot(self.noise.bias_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 and Box-Muller, for reproducible noise.
    struct Noise(u64);

    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }

        fn normal(&mut self) -> f64 {
            let u1 = 1.0 - self.uniform();
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
    }

    const GPS: SensorNoise = SensorNoise {
        position_m: 2.0,
        velocity_mps: 0.5,
        bias_m: 0.0,
    };

    #[test]
    fn exact_states_pass_through() {
        let d = Dynamics::paper_evaluation();
        let mut e = Estimator::new(SensorNoise::default());
        let x = State::at_rest(Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(e.update(0.0, &x, &d.hover_input_n(), &d), x);
        assert_eq!(e.margin_m(), 0.0);
        assert_eq!(steady_position_sd_m(&d, SensorNoise::default()), 0.0);
    }

    /// The filter on a vehicle flying its model under a changing input, measured at 50 Hz
    /// with GPS-grade noise: the errors' deviations over a long run match what the filter
    /// says of itself, and are far below the sensor's.
    #[test]
    fn on_the_model_the_error_is_what_the_covariance_says() {
        let d = Dynamics {
            discretisation: planner_core::dynamics::Discretisation::Exact,
            ..Dynamics::paper_evaluation()
        };
        let mut e = Estimator::new(GPS);
        let mut noise = Noise(7);
        let mut truth = State::at_rest(Vector3::new(100.0, 100.0, 20.0));
        let h = 1.0 / STATE_RATE_HZ;
        let (mut sum_p, mut sum_v, mut n) = (0.0, 0.0, 0);
        for k in 0..60_000 {
            let t = k as f64 * h;
            let u = d.hover_input_n() + Vector3::new(5.0 * (0.1 * t).sin(), -3.0, 0.0);
            let measured = State {
                position_m: truth.position_m
                    + Vector3::from_fn(|_, _| GPS.position_m * noise.normal()),
                velocity_mps: truth.velocity_mps
                    + Vector3::from_fn(|_, _| GPS.velocity_mps * noise.normal()),
            };
            let x = e.update(t, &measured, &u, &d);
            if k > 1000 {
                sum_p += (x.position_m - truth.position_m).norm_squared() / 3.0;
                sum_v += (x.velocity_mps - truth.velocity_mps).norm_squared() / 3.0;
                n += 1;
            }
            truth = d.advance(&truth, &u, h);
        }
        let sd_p = (sum_p / n as f64).sqrt();
        let sd_v = (sum_v / n as f64).sqrt();
        let steady = steady_position_sd_m(&d, GPS);
        // On the model with no acceleration left out the filter is better than it assumes
        // (q covers what the model does not say), never worse.
        assert!(sd_p <= steady * 1.05, "{sd_p} m against {steady} m");
        assert!(sd_p < 0.1 * GPS.position_m, "{sd_p} m");
        assert!(sd_v < 0.5 * GPS.velocity_mps, "{sd_v} m/s");
        assert!((e.position_sd_m() - steady).abs() < 1e-6 * steady);
        assert!((e.margin_m() - MARGIN_DEVIATIONS * steady).abs() < 1e-6);
    }

    #[test]
    fn the_steady_deviation_of_a_gps_at_50_hz_is_about_a_seventh_of_a_metre() {
        // By hand for the drag-free case: the steady Riccati of [[1, h], [0, 1]] with
        // R = diag(4, 0.25), q = 1, h = 0.02 converges to sqrt(P_pp) = 0.1411 m (iterated
        // independently of this code in a script: 0.141).
        let d = Dynamics {
            drag: 0.0,
            ..Dynamics::paper_evaluation()
        };
        let sd = steady_position_sd_m(&d, GPS);
        assert!((sd - 0.141).abs() < 0.002, "{sd}");
    }

    #[test]
    fn a_flight_may_start_once_the_estimate_has_settled() {
        let d = Dynamics::paper_evaluation();
        let mut e = Estimator::new(GPS);
        assert!(!e.is_settled(&d));
        let x = State::at_rest(Vector3::new(0.0, 0.0, 10.0));
        let mut settled_at = None;
        for k in 0..500 {
            e.update(k as f64 / STATE_RATE_HZ, &x, &d.hover_input_n(), &d);
            if settled_at.is_none() && e.is_settled(&d) {
                settled_at = Some(k);
            }
        }
        // The covariance alone decides (the measurements do not enter it): about 2 s at
        // 50 Hz, worked out independently in a script (0.207 m at 100 states).
        let k = settled_at.expect("settles");
        assert!((80..=130).contains(&k), "settled after {k} states");
        assert!(Estimator::new(SensorNoise::default()).is_settled(&d));
    }

    #[test]
    fn a_bias_widens_the_margins_by_its_deviation() {
        let d = Dynamics::paper_evaluation();
        let biased = SensorNoise { bias_m: 0.5, ..GPS };
        let mut plain = Estimator::new(GPS);
        let mut e = Estimator::new(biased);
        let steady = plain.steady_position_sd_m(&d);
        let expected = MARGIN_DEVIATIONS * (steady * steady + 0.25).sqrt();
        assert!((e.steady_margin_m(&d) - expected).abs() < 1e-12);
        assert!((plain.steady_margin_m(&d) - MARGIN_DEVIATIONS * steady).abs() < 1e-12);
        // Before any state the filter's part is nothing, the bias's stays.
        assert!((e.margin_m() - MARGIN_DEVIATIONS * 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_gap_restarts_from_the_measurement() {
        let d = Dynamics::paper_evaluation();
        let mut e = Estimator::new(GPS);
        let a = State::at_rest(Vector3::new(0.0, 0.0, 10.0));
        let b = State::at_rest(Vector3::new(30.0, 0.0, 10.0));
        e.update(0.0, &a, &d.hover_input_n(), &d);
        e.update(0.02, &a, &d.hover_input_n(), &d);
        assert_eq!(
            e.update(0.02 + 2.0 * MAX_GAP_S, &b, &d.hover_input_n(), &d),
            b
        );
        assert!((e.position_sd_m() - GPS.position_m).abs() < 1e-12);
    }
}
