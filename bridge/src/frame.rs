//! Frames: the mission's world frame is ENU (x east, y north, z up; docs/protocol.md
//! "MAVLink"), MAVLink's local frame is NED (x north, y east, z down).
//!
//! A vector converts by swapping x and y and negating z, both ways (the conversion is its
//! own inverse). A yaw converts between "radians from +x toward +y" in ENU (from east,
//! counter-clockwise) and MAVLink's "radians from north, clockwise": `yaw_ned = pi/2 -
//! yaw_enu`, wrapped to `(-pi, pi]`.

use core::f64::consts::{FRAC_PI_2, PI, TAU};

/// An ENU vector in NED (and an NED vector in ENU: the map is an involution).
pub fn enu_to_ned(v: [f64; 3]) -> [f64; 3] {
    [v[1], v[0], -v[2]]
}

/// An NED vector in ENU.
pub fn ned_to_enu(v: [f64; 3]) -> [f64; 3] {
    enu_to_ned(v)
}

/// `angle` wrapped to `(-pi, pi]`.
pub fn wrap_pi(angle: f64) -> f64 {
    let wrapped = (angle + PI).rem_euclid(TAU) - PI;
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

/// An ENU yaw (from east toward north) as an NED yaw (from north toward east).
pub fn yaw_enu_to_ned(yaw_enu: f64) -> f64 {
    wrap_pi(FRAC_PI_2 - yaw_enu)
}

/// An NED yaw as an ENU yaw.
pub fn yaw_ned_to_enu(yaw_ned: f64) -> f64 {
    wrap_pi(FRAC_PI_2 - yaw_ned)
}

/// `v` rotated by the unit quaternion `q = [w, x, y, z]` (MAVLink's order): from the body
/// frame the quaternion describes into the frame it is relative to. A quaternion that is
/// not finite or far from unit length (more than 1 % off) is refused with `None`.
pub fn rotate(q: [f32; 4], v: [f64; 3]) -> Option<[f64; 3]> {
    let [w, x, y, z] = q.map(f64::from);
    let norm = (w * w + x * x + y * y + z * z).sqrt();
    if !norm.is_finite() || (norm - 1.0).abs() > 0.01 {
        return None;
    }
    let (w, x, y, z) = (w / norm, x / norm, y / norm, z / norm);
    // The rotation matrix of a unit quaternion.
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    Some(r.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_vector_10_m_north_5_m_east_20_m_up() {
        // ENU (east 5, north 10, up 20) is NED (north 10, east 5, down -20).
        assert_eq!(enu_to_ned([5.0, 10.0, 20.0]), [10.0, 5.0, -20.0]);
        assert_eq!(ned_to_enu([10.0, 5.0, -20.0]), [5.0, 10.0, 20.0]);
    }

    #[test]
    fn vectors_and_yaws_round_trip() {
        for v in [[1.5, -2.25, 3.0], [0.0, 0.0, -9.81], [-100.0, 1e-3, 7.0]] {
            assert_eq!(ned_to_enu(enu_to_ned(v)), v);
        }
        for k in -20..=20 {
            let yaw = f64::from(k) * 0.3;
            let back = yaw_ned_to_enu(yaw_enu_to_ned(yaw));
            assert!((wrap_pi(back - yaw)).abs() < 1e-12, "{yaw} -> {back}");
        }
    }

    #[test]
    fn known_yaws_facing_east_north_west() {
        // Facing east: ENU yaw 0, NED yaw +90 degrees.
        assert!((yaw_enu_to_ned(0.0) - FRAC_PI_2).abs() < 1e-12);
        // Facing north: ENU yaw 90 degrees, NED yaw 0.
        assert!(yaw_enu_to_ned(FRAC_PI_2).abs() < 1e-12);
        // Facing west: ENU yaw 180 degrees, NED yaw -90 degrees.
        assert!((yaw_enu_to_ned(PI) + FRAC_PI_2).abs() < 1e-12);
        assert_eq!(wrap_pi(-PI), PI);
        assert_eq!(wrap_pi(PI), PI);
    }

    #[test]
    fn rotation_by_a_yaw_of_90_degrees_and_bad_quaternions() {
        // 90 degrees about NED's z (down): body forward (x) points east (NED y).
        let h = core::f32::consts::FRAC_1_SQRT_2;
        let east = rotate([h, 0.0, 0.0, h], [1.0, 0.0, 0.0]).unwrap();
        assert!((east[0]).abs() < 1e-6 && (east[1] - 1.0).abs() < 1e-6 && east[2].abs() < 1e-6);
        assert_eq!(
            rotate([1.0, 0.0, 0.0, 0.0], [1.0, 2.0, 3.0]),
            Some([1.0, 2.0, 3.0])
        );
        assert_eq!(rotate([f32::NAN, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0]), None);
        assert_eq!(rotate([0.0; 4], [1.0, 0.0, 0.0]), None);
        assert_eq!(rotate([2.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0]), None);
    }
}
