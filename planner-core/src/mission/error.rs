//! Why a mission was refused: the field, and what is wrong with it.

use core::fmt::{self, Write};

use heapless::String;

use crate::geometry::{Axis, FaceDir};
use crate::mission::spec::Name;

/// A dotted path to a field of the mission file, such as `obstacles[1].parts[0].min`.
pub type FieldPath = String<64>;

/// A refused mission: which field, and why.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MissionError {
    /// Where in the mission file.
    pub field: FieldPath,
    /// What is wrong there.
    pub problem: Problem,
}

/// What is wrong with a field.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Problem {
    /// A list or name that must have entries is empty.
    Empty,
    /// NaN or infinite.
    NotFinite,
    /// Must be greater than zero.
    NotPositive(f64),
    /// Must be zero or more.
    Negative(f64),
    /// Must lie in `[min, max]`.
    OutOfRange {
        /// The value given.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
    /// `min` is not below `max` on this axis.
    EmptyBox(Axis),
    /// Not inside the world box.
    OutsideWorld,
    /// Not where the vehicle's centre may be: inside the world less the vehicle radius and
    /// below the ceiling.
    OutsideEnvelope,
    /// Inside this obstacle or object, inflated by the vehicle radius and margin.
    InsideObstacle(Name),
    /// The largest upward force does not exceed gravity `m g`.
    CannotHover {
        /// Largest upward force, newtons.
        max_n: f64,
        /// `m g`, newtons.
        needed_n: f64,
    },
    /// The smallest upward force is above `m g`: the vehicle cannot descend.
    CannotDescend {
        /// Smallest upward force, newtons.
        min_n: f64,
        /// `m g`, newtons.
        needed_n: f64,
    },
    /// A face is named twice.
    DuplicateFace(FaceDir),
    /// Both `zones` and `zone_count` are given.
    ZonesTwice,
    /// Neither `zones` nor `zone_count` is given.
    ZonesMissing,
    /// No zone guarantees the required `Q` from regions inside the flight envelope.
    NoZoneMeetsQ {
        /// The required `Q`.
        q: f64,
        /// The best probability any zone guarantees.
        best: f64,
    },
    /// A fixed capacity is exceeded.
    Capacity {
        /// The constant of [`crate::limits`].
        limit: &'static str,
        /// Its value.
        max: usize,
    },
    /// `[tau, T]` is not a window inside `[1, horizon_steps]`.
    BadWindow {
        /// `tau`.
        earliest: u16,
        /// `T`.
        latest: u16,
        /// The mission horizon.
        horizon: u16,
    },
    /// Both weights are zero: nothing to optimise.
    NoObjective,
}

impl MissionError {
    /// The error `problem` at `field`.
    pub fn at(field: impl fmt::Display, problem: Problem) -> Self {
        let mut path = FieldPath::new();
        // A path longer than the buffer is cut; the message stays readable.
        let _ = write!(path, "{field}");
        Self {
            field: path,
            problem,
        }
    }
}

impl fmt::Display for MissionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.problem)
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::Empty => f.write_str("must not be empty"),
            Problem::NotFinite => f.write_str("must be a finite number"),
            Problem::NotPositive(v) => write!(f, "must be positive, got {v}"),
            Problem::Negative(v) => write!(f, "must not be negative, got {v}"),
            Problem::OutOfRange { value, min, max } => {
                write!(f, "must lie in [{min}, {max}], got {value}")
            }
            Problem::EmptyBox(axis) => write!(f, "min must be below max along {axis:?}"),
            Problem::OutsideWorld => f.write_str("must lie inside the world box"),
            Problem::OutsideEnvelope => f.write_str(
                "must lie where the vehicle can be: inside the world less the vehicle radius, \
                 below the ceiling",
            ),
            Problem::InsideObstacle(name) => write!(
                f,
                "lies inside `{name}` (inflated by the vehicle radius and safety margin)"
            ),
            Problem::CannotHover { max_n, needed_n } => write!(
                f,
                "the vehicle cannot hover: largest upward force {max_n} N does not exceed \
                 m g = {needed_n:.3} N"
            ),
            Problem::CannotDescend { min_n, needed_n } => write!(
                f,
                "the vehicle cannot descend: smallest upward force {min_n} N is above \
                 m g = {needed_n:.3} N"
            ),
            Problem::DuplicateFace(face) => write!(f, "face `{}` is named twice", face.name()),
            Problem::ZonesTwice => f.write_str("give either `zones` or `zone_count`, not both"),
            Problem::ZonesMissing => {
                f.write_str("give `zones` (a table) or `zone_count` (quantised p_d)")
            }
            Problem::NoZoneMeetsQ { q, best } => write!(
                f,
                "no zone guarantees Q = {q} from inside the flight envelope (the best \
                 guarantees p_d = {best:.3})"
            ),
            Problem::Capacity { limit, max } => {
                write!(
                    f,
                    "more than {max} needed: the planner's capacity {limit} is {max}"
                )
            }
            Problem::BadWindow {
                earliest,
                latest,
                horizon,
            } => write!(
                f,
                "[{earliest}, {latest}] must satisfy 1 <= tau <= T <= horizon_steps = {horizon}"
            ),
            Problem::NoObjective => f.write_str("w_time and w_energy are both zero"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for MissionError {}
