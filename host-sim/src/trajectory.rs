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

use std::fmt;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};

use planner_core::geometry::{FaceDir, Point};
use serde::{Deserialize, Serialize};

/// The CSV header line [`Trajectory::write_csv`] writes and [`Trajectory::read_csv`] expects.
pub const CSV_HEADER: &str = "time_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,ux_n,uy_n,uz_n,\
heading_rad,camera_trigger,look_x,look_y,look_z";

const CSV_COLUMNS: usize = 15;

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
#[derive(Debug)]
pub enum CsvError {
    /// Reading failed.
    Io(io::Error),
    /// The first line is not [`CSV_HEADER`].
    Header {
        /// What the first line held.
        found: String,
    },
    /// A row has the wrong number of columns.
    Columns {
        /// 1-based line number.
        line: usize,
        /// How many columns it has.
        found: usize,
    },
    /// A field is not a valid value for its column.
    Field {
        /// 1-based line number.
        line: usize,
        /// The column's name.
        column: &'static str,
        /// The field's text.
        text: String,
    },
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CsvError::Io(e) => write!(f, "cannot read the trajectory: {e}"),
            CsvError::Header { found } => {
                write!(
                    f,
                    "not a trajectory CSV: header is {found:?}, expected {CSV_HEADER:?}"
                )
            }
            CsvError::Columns { line, found } => {
                write!(f, "line {line}: {found} columns, expected {CSV_COLUMNS}")
            }
            CsvError::Field { line, column, text } => {
                write!(f, "line {line}: column {column}: invalid value {text:?}")
            }
        }
    }
}

impl std::error::Error for CsvError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CsvError::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl From<io::Error> for CsvError {
    fn from(e: io::Error) -> Self {
        CsvError::Io(e)
    }
}

impl Trajectory {
    /// A trajectory of `samples`.
    pub fn new(samples: Vec<Sample>) -> Self {
        Self { samples }
    }

    /// Writes every sample as CSV (see the module documentation for the columns).
    pub fn write_csv(&self, w: impl Write) -> io::Result<()> {
        let mut w = BufWriter::new(w);
        writeln!(w, "{CSV_HEADER}")?;
        for s in &self.samples {
            let [x, y, z] = s.position_m;
            let [vx, vy, vz] = s.velocity_mps;
            let [ux, uy, uz] = s.input_n;
            write!(
                w,
                "{},{x},{y},{z},{vx},{vy},{vz},{ux},{uy},{uz},{}",
                s.time_s, s.heading_rad
            )?;
            match s.camera {
                Some(shot) => {
                    let [lx, ly, lz] = shot.optical_axis;
                    writeln!(w, ",1,{lx},{ly},{lz}")?;
                }
                None => writeln!(w, ",0,,,")?,
            }
        }
        w.flush()
    }

    /// Reads a trajectory written by [`Trajectory::write_csv`]. Blank lines are skipped;
    /// `\r\n` line ends are accepted.
    pub fn read_csv(r: impl Read) -> Result<Trajectory, CsvError> {
        let mut lines = BufReader::new(r).lines();
        let header = lines.next().transpose()?.unwrap_or_default();
        if header.trim_end() != CSV_HEADER {
            return Err(CsvError::Header { found: header });
        }
        let mut samples = Vec::new();
        for (i, line) in lines.enumerate() {
            let line = line?;
            let line_no = i + 2;
            let text = line.trim_end();
            if text.is_empty() {
                continue;
            }
            samples.push(parse_row(text, line_no)?);
        }
        Ok(Trajectory { samples })
    }
}

const COLUMN_NAMES: [&str; CSV_COLUMNS] = [
    "time_s",
    "x_m",
    "y_m",
    "z_m",
    "vx_mps",
    "vy_mps",
    "vz_mps",
    "ux_n",
    "uy_n",
    "uz_n",
    "heading_rad",
    "camera_trigger",
    "look_x",
    "look_y",
    "look_z",
];

fn parse_row(text: &str, line: usize) -> Result<Sample, CsvError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() != CSV_COLUMNS {
        return Err(CsvError::Columns {
            line,
            found: fields.len(),
        });
    }
    let bad = |k: usize| CsvError::Field {
        line,
        column: COLUMN_NAMES[k],
        text: fields[k].to_owned(),
    };
    let num = |k: usize| fields[k].parse::<f64>().map_err(|_| bad(k));
    let vec3 = |k: usize| -> Result<[f64; 3], CsvError> { Ok([num(k)?, num(k + 1)?, num(k + 2)?]) };
    let camera = match fields[11] {
        "1" | "true" => Some(CameraShot {
            optical_axis: vec3(12)?,
        }),
        "0" | "false" => {
            if let Some(k) = (12..15).find(|&k| !fields[k].is_empty()) {
                return Err(bad(k));
            }
            None
        }
        _ => return Err(bad(11)),
    };
    Ok(Sample {
        time_s: num(0)?,
        position_m: vec3(1)?,
        velocity_mps: vec3(4)?,
        input_n: vec3(7)?,
        heading_rad: num(10)?,
        camera,
    })
}
