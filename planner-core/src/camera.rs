//! The camera and detection model (paper sec 4.2).
//!
//! - eq `camera_model`: the square footprint side `r(d) = 2 d tan(phi / 2)`;
//! - eq `pd`: `p_d(d) = 0` for `d <= d_min`, else `max(0, 1 - (d - d_min) / (d_max - d_min))`;
//! - eq `conf`: the search confidence `q(d) ~ p_d(d) r(d)^2`.

/// A camera looking along a face's inward normal, with the paper's detection model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Camera {
    /// Field-of-view angle `phi`, radians (equal horizontally and vertically).
    pub fov_rad: f64,
    /// Distance at and below which nothing is detected, metres.
    pub d_min_m: f64,
    /// Distance at and beyond which nothing is detected, metres.
    pub d_max_m: f64,
}

impl Camera {
    /// `tan(phi / 2)`, the footprint's half side per metre of distance.
    pub fn half_slope(&self) -> f64 {
        libm::tan(self.fov_rad / 2.0)
    }

    /// Footprint side at distance `d` (eq `camera_model`), metres.
    pub fn footprint_side_m(&self, d_m: f64) -> f64 {
        2.0 * d_m * self.half_slope()
    }

    /// The distance at which the footprint side is `r` metres (inverse of eq `camera_model`).
    pub fn distance_for_footprint_m(&self, r_m: f64) -> f64 {
        r_m / (2.0 * self.half_slope())
    }

    /// Probability of detection at distance `d` (eq `pd`).
    pub fn p_detect(&self, d_m: f64) -> f64 {
        if d_m <= self.d_min_m {
            0.0
        } else {
            (1.0 - (d_m - self.d_min_m) / (self.d_max_m - self.d_min_m)).max(0.0)
        }
    }

    /// The farthest distance at which `p_d >= p` (inverse of the falling piece of eq `pd`),
    /// for `0 < p <= 1`.
    pub fn max_distance_for_p_m(&self, p: f64) -> f64 {
        self.d_min_m + (1.0 - p) * (self.d_max_m - self.d_min_m)
    }

    /// Search confidence at distance `d` (eq `conf`): `p_d(d) r(d)^2`, square metres.
    pub fn confidence(&self, d_m: f64) -> f64 {
        let r = self.footprint_side_m(d_m);
        self.p_detect(d_m) * r * r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's camera: 60 degree FoV, d_min = 17 m, d_max = 92 m.
    fn paper() -> Camera {
        Camera {
            fov_rad: 60f64.to_radians(),
            d_min_m: 17.0,
            d_max_m: 92.0,
        }
    }

    #[test]
    fn footprint_at_hand_computed_points() {
        let c = paper();
        // 2 * 30 * tan(30 deg) = 60 / sqrt(3) = 34.641016...
        assert!((c.footprint_side_m(30.0) - 34.641_016_151_377_55).abs() < 1e-9);
        // r(d) = d * 2 / sqrt(3): at d = sqrt(3) * 10 the side is 20.
        assert!((c.footprint_side_m(3f64.sqrt() * 10.0) - 20.0).abs() < 1e-9);
        assert!((c.distance_for_footprint_m(20.0) - 17.320_508_075_688_77).abs() < 1e-9);
    }

    #[test]
    fn detection_at_hand_computed_points() {
        let c = paper();
        assert_eq!(c.p_detect(0.0), 0.0);
        assert_eq!(c.p_detect(17.0), 0.0);
        // Just past d_min the probability is (almost) one.
        assert!((c.p_detect(17.0 + 1e-9) - 1.0).abs() < 1e-9);
        // 1 - (24.5 - 17) / 75 = 0.9.
        assert!((c.p_detect(24.5) - 0.9).abs() < 1e-12);
        // 1 - (54.5 - 17) / 75 = 0.5.
        assert!((c.p_detect(54.5) - 0.5).abs() < 1e-12);
        assert_eq!(c.p_detect(92.0), 0.0);
        assert_eq!(c.p_detect(150.0), 0.0);
        assert!((c.max_distance_for_p_m(0.9) - 24.5).abs() < 1e-12);
    }

    #[test]
    fn confidence_is_pd_times_area() {
        let c = paper();
        let d = 40.0;
        let r = c.footprint_side_m(d);
        assert!((c.confidence(d) - c.p_detect(d) * r * r).abs() < 1e-9);
        assert_eq!(c.confidence(10.0), 0.0);
    }
}
