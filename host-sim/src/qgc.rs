//! A planned flight as a QGroundControl plan file (`host-sim plan MISSION --export-qgc
//! FILE`), for vehicles without a companion computer: the autopilot flies the planned
//! path as a waypoint mission and takes the pictures itself (docs/protocol.md, "Ground
//! stations").
//!
//! QGroundControl's `.plan` JSON: `fileType` "Plan", `version` 1, a `mission` (version 2)
//! whose `items` are `SimpleItem`s, a `plannedHomePosition` `[lat, lon, alt AMSL]`, an empty
//! `geoFence` and `rallyPoints`. Each sample of the plan after the start (one per period
//! `dT`) is a `MAV_CMD_NAV_WAYPOINT` (16) in `MAV_FRAME_GLOBAL_RELATIVE_ALT` (3), its yaw the
//! planned heading; a sample at which the camera fires is followed by
//! `MAV_CMD_IMAGE_START_CAPTURE` (2000: one image, its picture number as the sequence). The
//! last waypoint is the goal. Waypoints carry no times: the autopilot flies them at its own
//! speed (`hoverSpeed` is the plan's fastest), so the path and the places of the pictures
//! are kept, the timing of the plan is not.
//!
//! The world frame (x east, y north, z up, metres) is put on the earth at an [`Origin`]: the
//! world's `(0, 0, 0)` is the origin's latitude, longitude and altitude (AMSL), which is the
//! home position. Positions are converted on a sphere of WGS84's equatorial radius tangent
//! there (an error below 1 cm over the paper's 200 m worlds).

use serde_json::{json, Value};

use crate::trajectory::{Sample, Trajectory};

/// Earth's radius, metres (WGS84's semi-major axis).
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// Where the world's origin is on the earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Origin {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
}

impl Default for Origin {
    /// PX4 SITL's default home (Zurich: 47.397742 N, 8.545594 E, 488 m), so that a plan
    /// loads straight into a simulated vehicle.
    fn default() -> Self {
        Self {
            lat_deg: 47.397_742,
            lon_deg: 8.545_594,
            alt_m: 488.0,
        }
    }
}

impl Origin {
    /// Latitude and longitude, degrees, of world position `(x east, y north)`, metres.
    pub fn lat_lon(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let lat = self.lat_deg + (y_m / EARTH_RADIUS_M).to_degrees();
        let lon =
            self.lon_deg + (x_m / (EARTH_RADIUS_M * self.lat_deg.to_radians().cos())).to_degrees();
        (lat, lon)
    }

    /// The world position `(x east, y north)`, metres, of a latitude and longitude.
    pub fn local(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let y = (lat_deg - self.lat_deg).to_radians() * EARTH_RADIUS_M;
        let x = (lon_deg - self.lon_deg).to_radians()
            * EARTH_RADIUS_M
            * self.lat_deg.to_radians().cos();
        (x, y)
    }
}

/// An origin that is not `LAT,LON,ALT`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OriginError {
    /// Not three numbers.
    #[error("{0:?}: expected LAT,LON,ALT (degrees, degrees, metres above sea level)")]
    Form(String),
    /// Out of range.
    #[error("{field} {value} is out of range ({range})")]
    Range {
        /// Which.
        field: &'static str,
        /// The value.
        value: f64,
        /// The range.
        range: &'static str,
    },
}

impl std::str::FromStr for Origin {
    type Err = OriginError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let parts: Vec<f64> = text
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| OriginError::Form(text.to_owned()))?;
        let [lat, lon, alt] =
            <[f64; 3]>::try_from(parts).map_err(|_| OriginError::Form(text.to_owned()))?;
        let check = |field, value: f64, ok: bool, range| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(OriginError::Range {
                    field,
                    value,
                    range,
                })
            }
        };
        // Beyond 85 degrees the tangent-plane conversion is no use.
        check("latitude", lat, lat.abs() <= 85.0, "-85..85")?;
        check("longitude", lon, lon.abs() <= 180.0, "-180..180")?;
        check("altitude", alt, alt.abs() <= 1e4, "-10000..10000")?;
        Ok(Self {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt,
        })
    }
}

/// The waypoint of `sample`.
fn waypoint(sample: &Sample, origin: &Origin, id: usize) -> Value {
    let [x, y, z] = sample.position_m;
    let (lat, lon) = origin.lat_lon(x, y);
    // Heading 0 = east, counter-clockwise; QGC's yaw: degrees from north, clockwise.
    let yaw = (90.0 - sample.heading_rad.to_degrees()).rem_euclid(360.0);
    json!({
        "type": "SimpleItem",
        "command": 16,
        "frame": 3,
        "autoContinue": true,
        "doJumpId": id,
        "params": [0, 0, 0, yaw, lat, lon, z],
        "Altitude": z,
        "AltitudeMode": 1,
        "AMSLAltAboveTerrain": null,
    })
}

/// The capture of picture `number`.
fn capture(number: u32, id: usize) -> Value {
    json!({
        "type": "SimpleItem",
        "command": 2000,
        "frame": 2,
        "autoContinue": true,
        "doJumpId": id,
        "params": [0, 0, 1, number, 0, 0, 0],
    })
}

/// The plan file of `trajectory` (one sample per period, the start first) at `origin`.
pub fn plan_file(trajectory: &Trajectory, origin: &Origin) -> Value {
    let samples = &trajectory.samples;
    let mut items = Vec::new();
    let mut pictures = 0;
    for sample in samples.iter().skip(1) {
        items.push(waypoint(sample, origin, items.len() + 1));
        if sample.camera.is_some() {
            pictures += 1;
            items.push(capture(pictures, items.len() + 1));
        }
    }
    let fastest = samples
        .iter()
        .map(|s| s.velocity().norm())
        .fold(0.0, f64::max);
    json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "searchplan host-sim",
        "geoFence": { "circles": [], "polygons": [], "version": 2 },
        "rallyPoints": { "points": [], "version": 2 },
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "globalPlanAltitudeMode": 1,
            "cruiseSpeed": fastest,
            "hoverSpeed": fastest,
            "plannedHomePosition": [origin.lat_deg, origin.lon_deg, origin.alt_m],
            "items": items,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_offset_and_the_round_trip() {
        let o = Origin::default();
        // One degree of latitude is R * pi / 180 = 111 319.49 m everywhere on the sphere.
        let (lat, lon) = o.lat_lon(0.0, 111_319.490_793);
        assert!((lat - (o.lat_deg + 1.0)).abs() < 1e-9 && (lon - o.lon_deg).abs() < 1e-12);
        for (x, y) in [(0.0, 0.0), (150.0, -80.0), (-200.0, 200.0)] {
            let (lat, lon) = o.lat_lon(x, y);
            let (bx, by) = o.local(lat, lon);
            assert!((bx - x).abs() < 1e-6 && (by - y).abs() < 1e-6);
        }
    }

    #[test]
    fn origins_parse_and_bad_ones_say_why() {
        let o: Origin = "10.5, -20.25, 100".parse().unwrap();
        assert_eq!((o.lat_deg, o.lon_deg, o.alt_m), (10.5, -20.25, 100.0));
        assert!(matches!("1,2".parse::<Origin>(), Err(OriginError::Form(_))));
        assert!(matches!(
            "89,0,0".parse::<Origin>(),
            Err(OriginError::Range {
                field: "latitude",
                ..
            })
        ));
        assert!("NaN,0,0".parse::<Origin>().is_err());
    }
}
