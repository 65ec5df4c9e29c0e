//! A flown trajectory: what the vehicle did, sample by sample, and where the camera looked.
//!
//! The judge ([`crate::judge`]) sees only this and the mission. [`Trajectory::write_csv`]
//! writes every sample, so a flight can be re-judged with other tools; [`Trajectory::read_csv`]
//! reads it back exactly (floats are written in Rust's shortest round-trip form).
//!
//! CSV columns, one row per sample:
//! `time_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,ux_n,uy_n,uz_n,heading_rad,camera_trigger,look_x,look_y,look_z`.
//! `camera_trigger` is `1` when the camera fired at that sample, else `0`; the `look_*`
//! columns hold the optical axis (a unit vector, world frame) when it fired and are empty
//! otherwise.

use std::io::{Read, Write};

use planner_core::geometry::{FaceDir, Point};
use serde::{Deserialize, Serialize};

/// The CSV header line [`Trajectory::write_csv`] writes (the csv crate writes it from the
/// field names of the row, so the two agree by construction; the tests check it) and
/// [`Trajectory::read_csv`] expects.
pub const CSV_HEADER: &str = "time_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,ux_n,uy_n,uz_n,\
heading_rad,camera_trigger,look_x,look_y,look_z";

/// A camera trigger: the camera took a picture at this sample, looking along `optical_axis`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraShot {
    /// The optical axis (viewing direction), a unit vector in the world frame (x east,
    /// y north, z up). The planner aims it along a face's inward normal: horizontal, with the
    /// vehicle's yaw toward the face, for a side face; straight down for a top face.
    pub optical_axis: [f64; 3],
}

impl CameraShot {
    /// A shot looking along the inward normal of face `dir` (at the face from outside).
    pub fn facing(dir: FaceDir) -> Self {
        let n = -dir.normal();
        Self {
            optical_axis: [n.x, n.y, n.z],
        }
    }

    /// The optical axis as a vector.
    pub fn axis(&self) -> Point {
        Point::from(self.optical_axis)
    }

    /// The yaw the axis points at (0 = +x east, counter-clockwise), when it is not vertical.
    pub fn yaw_rad(&self) -> Option<f64> {
        let [x, y, _] = self.optical_axis;
        let horizontal = x.hypot(y);
        (horizontal > 1e-9 * self.axis().norm()).then(|| y.atan2(x))
    }
}

/// One sample of the flown trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time since the start of the mission, seconds.
    pub time_s: f64,
    /// Position, metres (x east, y north, z up).
    pub position_m: [f64; 3],
    /// Velocity, metres per second.
    pub velocity_mps: [f64; 3],
    /// The applied force `u` held from this sample on, newtons.
    pub input_n: [f64; 3],
    /// Yaw, radians: 0 = +x (east), counter-clockwise.
    pub heading_rad: f64,
    /// The camera shot taken at this sample, if the camera fired.
    pub camera: Option<CameraShot>,
}

impl Sample {
    /// The position as a vector.
    pub fn position(&self) -> Point {
        Point::from(self.position_m)
    }

    /// The velocity as a vector.
    pub fn velocity(&self) -> Point {
        Point::from(self.velocity_mps)
    }

    /// The input as a vector.
    pub fn input(&self) -> Point {
        Point::from(self.input_n)
    }
}

/// A flown trajectory: its samples in time order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// The samples, in increasing time.
    pub samples: Vec<Sample>,
}

/// Why a trajectory CSV could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// Reading failed.
    #[error("cannot read the trajectory: {0}")]
    Read(#[source] csv::Error),
    /// The first line is not [`CSV_HEADER`].
    #[error("not a trajectory CSV: header is {found:?}, expected {CSV_HEADER:?}")]
    Header {
        /// What the first line held.
        found: String,
    },
    /// A row has the wrong number of columns.
    #[error("line {line}: {found} columns, expected {}", CSV_HEADER.split(',').count())]
    Columns {
        /// 1-based line number.
        line: usize,
        /// How many columns it has.
        found: usize,
    },
    /// A field is not a valid value for its column.
    #[error("line {line}: column {column}: invalid value {text:?}")]
    Field {
        /// 1-based line number.
        line: usize,
        /// The column's name.
        column: &'static str,
        /// The field's text.
        text: String,
        /// The parser's error, when the text is no value of the column's type (none when
        /// the look columns disagree with `camera_trigger`).
        #[source]
        source: Option<csv::Error>,
    },
}

impl Trajectory {
    /// A trajectory of `samples`.
    pub fn new(samples: Vec<Sample>) -> Self {
        Self { samples }
    }

    /// Writes every sample as CSV (see the module documentation for the columns).
    pub fn write_csv(&self, w: impl Write) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(w);
        if self.samples.is_empty() {
            // The header is written with the first row; without one, by itself.
            w.write_record(CSV_HEADER.split(','))?;
        }
        for s in &self.samples {
            w.serialize(Row::from(s))?;
        }
        w.flush()?;
        Ok(())
    }

    /// Reads a trajectory written by [`Trajectory::write_csv`]. Blank lines are skipped,
    /// fields trimmed; `\r\n` line ends are accepted.
    pub fn read_csv(r: impl Read) -> Result<Trajectory, CsvError> {
        let mut rows = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(r);
        let header = rows.headers().map_err(CsvError::Read)?.clone();
        if !header.iter().eq(CSV_HEADER.split(',')) {
            let found = header.iter().collect::<Vec<_>>().join(",");
            return Err(CsvError::Header { found });
        }
        let mut samples = Vec::new();
        for record in rows.records() {
            let record = record.map_err(|e| match e.kind() {
                csv::ErrorKind::UnequalLengths { pos, len, .. } => CsvError::Columns {
                    line: pos.as_ref().map_or(0, |p| p.line() as usize),
                    found: *len as usize,
                },
                _ => CsvError::Read(e),
            })?;
            let line = record.position().map_or(0, |p| p.line() as usize);
            let bad = |k: usize, source: Option<csv::Error>| CsvError::Field {
                line,
                column: CSV_HEADER.split(',').nth(k).unwrap_or_default(),
                text: record.get(k).unwrap_or_default().to_owned(),
                source,
            };
            let row: Row = record.deserialize(Some(&header)).map_err(|e| {
                let field = match e.kind() {
                    csv::ErrorKind::Deserialize { err, .. } => err.field(),
                    _ => None,
                };
                bad(field.map_or(0, |k| k as usize), Some(e))
            })?;
            samples.push(row.sample(|k| bad(k, None))?);
        }
        Ok(Trajectory { samples })
    }
}

/// One row of the CSV, one field per column: the field names are the column names.
#[derive(Serialize, Deserialize)]
struct Row {
    time_s: Real,
    x_m: Real,
    y_m: Real,
    z_m: Real,
    vx_mps: Real,
    vy_mps: Real,
    vz_mps: Real,
    ux_n: Real,
    uy_n: Real,
    uz_n: Real,
    heading_rad: Real,
    camera_trigger: Trigger,
    look_x: Option<Real>,
    look_y: Option<Real>,
    look_z: Option<Real>,
}

/// The column of `look_x`; `look_y` and `look_z` follow.
const LOOK_COLUMN: usize = 12;

/// A number, written in Rust's shortest round-trip form (its `Display`: `0`, `32.8`, never
/// an exponent) and read by `str::parse`, so a CSV gives back every sample bit for bit.
#[derive(Clone, Copy, Deserialize)]
#[serde(transparent)]
struct Real(f64);

impl Serialize for Real {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&self.0)
    }
}

/// `camera_trigger`: `1` when the camera fired (`true` is read too), else `0` (or `false`).
#[derive(Clone, Copy, Serialize, Deserialize)]
enum Trigger {
    #[serde(rename = "0", alias = "false")]
    Off,
    #[serde(rename = "1", alias = "true")]
    Fired,
}

impl From<&Sample> for Row {
    fn from(s: &Sample) -> Self {
        let [x_m, y_m, z_m] = s.position_m.map(Real);
        let [vx_mps, vy_mps, vz_mps] = s.velocity_mps.map(Real);
        let [ux_n, uy_n, uz_n] = s.input_n.map(Real);
        let look = s.camera.map(|shot| shot.optical_axis.map(Real));
        let [look_x, look_y, look_z] = [0, 1, 2].map(|k| look.map(|l| l[k]));
        Self {
            time_s: Real(s.time_s),
            x_m,
            y_m,
            z_m,
            vx_mps,
            vy_mps,
            vz_mps,
            ux_n,
            uy_n,
            uz_n,
            heading_rad: Real(s.heading_rad),
            camera_trigger: if s.camera.is_some() {
                Trigger::Fired
            } else {
                Trigger::Off
            },
            look_x,
            look_y,
            look_z,
        }
    }
}

impl Row {
    /// The sample; the look columns must be given when the camera fired and empty
    /// otherwise (else `bad` of the first column that is not).
    fn sample(self, bad: impl Fn(usize) -> CsvError) -> Result<Sample, CsvError> {
        let look = [self.look_x, self.look_y, self.look_z];
        let camera = match self.camera_trigger {
            Trigger::Fired => {
                let mut axis = [0.0; 3];
                for (k, v) in look.iter().enumerate() {
                    axis[k] = v.ok_or_else(|| bad(LOOK_COLUMN + k))?.0;
                }
                Some(CameraShot { optical_axis: axis })
            }
            Trigger::Off => {
                if let Some(k) = look.iter().position(Option::is_some) {
                    return Err(bad(LOOK_COLUMN + k));
                }
                None
            }
        };
        let real3 = |v: [Real; 3]| v.map(|r| r.0);
        Ok(Sample {
            time_s: self.time_s.0,
            position_m: real3([self.x_m, self.y_m, self.z_m]),
            velocity_mps: real3([self.vx_mps, self.vy_mps, self.vz_mps]),
            input_n: real3([self.ux_n, self.uy_n, self.uz_n]),
            heading_rad: self.heading_rad.0,
            camera,
        })
    }
}
