//! Why a mission was refused: the field, and what is wrong with it.

use core::fmt::{self, Write};

use heapless::String;

use crate::geometry::{Axis, FaceDir};
use crate::mission::spec::Name;
use crate::zones::CellIndex;

/// A dotted path to a field of the mission file, such as `obstacles[1].parts[0].min`.
pub type FieldPath = String<64>;

/// A refused mission: which field, and why.
///
/// The message includes the problem's, so the problem is not also its source (it would
/// print twice).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[error("{field}: {problem}")]
pub struct MissionError {
    /// Where in the mission file.
    pub field: FieldPath,
    /// What is wrong there.
    pub problem: Problem,
}

/// What is wrong with a field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Problem {
    /// A list or name that must have entries is empty.
    #[error("must not be empty")]
    Empty,
    /// NaN or infinite.
    #[error("must be a finite number")]
    NotFinite,
    /// Must be greater than zero.
    #[error("must be positive, got {}", Num(*.0))]
    NotPositive(f64),
    /// Must be zero or more.
    #[error("must not be negative, got {}", Num(*.0))]
    Negative(f64),
    /// Must lie in `[min, max]`.
    #[error("must lie in [{}, {}], got {}", Num(*min), Num(*max), Num(*value))]
    OutOfRange {
        /// The value given.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
    /// Must lie in `(min, max]`: above `min`, at most `max`.
    #[error("must lie in ({}, {}], got {}", Num(*min), Num(*max), Num(*value))]
    OutOfRangeAbove {
        /// The value given.
        value: f64,
        /// The bound it must exceed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
    /// `min` is not below `max` on this axis.
    #[error("min must be below max along {0:?}")]
    EmptyBox(Axis),
    /// Not inside the world box.
    #[error("must lie inside the world box")]
    OutsideWorld,
    /// Not where the vehicle's centre may be: inside the world less the vehicle radius and
    /// below the ceiling.
    #[error(
        "must lie where the vehicle can be: inside the world less the vehicle radius, \
         below the ceiling"
    )]
    OutsideEnvelope,
    /// Inside this obstacle or object, inflated by the vehicle radius and margin.
    #[error("lies inside `{0}` (inflated by the vehicle radius and safety margin)")]
    InsideObstacle(Name),
    /// Covered by several obstacles and objects together, each inflated by the vehicle
    /// radius and margin: no point of it is free.
    #[error(
        "lies inside `{first}` and {others} more obstacles or objects together (inflated by \
         the vehicle radius and safety margin): no point of it is free"
    )]
    InsideObstacles {
        /// The first obstacle or object that meets it.
        first: Name,
        /// How many more meet it (a mission has at most `MAX_SOLIDS`, 80).
        others: u8,
    },
    /// The largest upward force does not exceed gravity `m g`.
    #[error(
        "the vehicle cannot hover: largest upward force {max_n} N does not exceed \
         m g = {needed_n:.3} N"
    )]
    CannotHover {
        /// Largest upward force, newtons.
        max_n: f64,
        /// `m g`, newtons.
        needed_n: f64,
    },
    /// The smallest upward force is above `m g`: the vehicle cannot descend.
    #[error(
        "the vehicle cannot descend: smallest upward force {min_n} N is above \
         m g = {needed_n:.3} N"
    )]
    CannotDescend {
        /// Smallest upward force, newtons.
        min_n: f64,
        /// `m g`, newtons.
        needed_n: f64,
    },
    /// A face is named twice.
    #[error("face `{}` is named twice", .0.name())]
    DuplicateFace(FaceDir),
    /// Both `zones` and `zone_count` are given.
    #[error("give either `zones` or `zone_count`, not both")]
    ZonesTwice,
    /// Neither `zones` nor `zone_count` is given.
    #[error("give `zones` (a table) or `zone_count` (quantised p_d)")]
    ZonesMissing,
    /// No zone guarantees the required `Q` from regions inside the flight envelope; `face`
    /// is the searched face that holds the guarantee down most.
    #[error(
        "no zone guarantees Q = {q} from inside the flight envelope (the best guarantees \
         p_d = {best:.3}){}",
        Limiting { face: *face, face_best: *face_best, others_best: *others_best }
    )]
    NoZoneMeetsQ {
        /// The required `Q`.
        q: f64,
        /// The best probability any zone guarantees.
        best: f64,
        /// The searched face whose best zone guarantees least.
        face: FaceDir,
        /// The best that face alone allows.
        face_best: f64,
        /// The best the other searched faces allow together (none if it is the only one).
        others_best: Option<f64>,
    },
    /// Line of sight (docs/design.md §13): a cell of a searched face is hidden by a solid
    /// from every part of its region in the nearest zone that would guarantee `Q` without
    /// solids, and no zone guarantees `Q` with every cell in view. The object is named in
    /// the field (an error must stay small: it is returned by value, also on board).
    #[error(
        "line of sight: cell (u {}, v {}) of the {} face (counted along {} and {} from its \
         lowest corner) is hidden from its region in zone {zone} by `{blocker}`, and no zone \
         guarantees the object's Q with every cell in view",
        cell.u, cell.v, face.name(), Along(face.plane_axes().0), Along(face.plane_axes().1)
    )]
    CellHidden {
        /// The face the cell lies on.
        face: FaceDir,
        /// The cell, column `u` and row `v` on the face (`zones::FaceGrid`).
        cell: CellIndex,
        /// The zone (1 the nearest) whose region the cell is hidden from.
        zone: u8,
        /// The first obstacle or object between the region and the cell.
        blocker: Name,
    },
    /// No path through free space joins it to the start: the obstacles and objects
    /// (inflated by the vehicle radius and margin), the world's sides and the ceiling close
    /// it off (docs/design.md §14).
    #[error(
        "cannot be reached from the start: the obstacles and objects (inflated by the vehicle \
         radius and safety margin), the world's sides and the ceiling close it off"
    )]
    Unreachable,
    /// Reachability (docs/design.md §14): every zone that guarantees the object's `Q` has a
    /// cell whose region the vehicle cannot reach from the start; this is the first such
    /// cell of the nearest such zone.
    #[error(
        "cell (u {}, v {}) of the {} face (counted along {} and {} from its lowest corner) \
         is seen only from places the vehicle cannot reach from the start (zone {zone}, and \
         every other zone that guarantees the object's Q, is closed off by the obstacles \
         and objects, the world's sides or the ceiling)",
        cell.u, cell.v, face.name(), Along(face.plane_axes().0), Along(face.plane_axes().1)
    )]
    CellUnreachable {
        /// The face the cell lies on.
        face: FaceDir,
        /// The cell, column `u` and row `v` on the face (`zones::FaceGrid`).
        cell: CellIndex,
        /// The nearest zone that guarantees `Q` with its regions cut off.
        zone: u8,
    },
    /// Reachability (docs/design.md §14): in the nearest zone that guarantees the object's
    /// `Q`, this cell's region lies wholly inside the obstacles and objects (inflated by the
    /// vehicle radius and margin), `blocker` the first of them, and no zone that guarantees
    /// `Q` has every region free and reachable.
    #[error(
        "cell (u {}, v {}) of the {} face (counted along {} and {} from its lowest corner) \
         has its region in zone {zone} inside `{blocker}` (inflated by the vehicle radius \
         and safety margin), and no zone that guarantees the object's Q has every region \
         free and reachable from the start",
        cell.u, cell.v, face.name(), Along(face.plane_axes().0), Along(face.plane_axes().1)
    )]
    CellRegionFilled {
        /// The face the cell lies on.
        face: FaceDir,
        /// The cell, column `u` and row `v` on the face (`zones::FaceGrid`).
        cell: CellIndex,
        /// The nearest zone that guarantees `Q`.
        zone: u8,
        /// The first obstacle or object that meets the region.
        blocker: Name,
    },
    /// A fixed capacity is exceeded.
    #[error("more than {max} needed: the planner's capacity {limit} is {max}")]
    Capacity {
        /// The constant of [`crate::limits`].
        limit: &'static str,
        /// Its value.
        max: usize,
    },
    /// `[tau, T]` is not a window inside `[1, horizon_steps]`.
    #[error("[{earliest}, {latest}] must satisfy 1 <= tau <= T <= horizon_steps = {horizon}")]
    BadWindow {
        /// `tau`.
        earliest: u16,
        /// `T`.
        latest: u16,
        /// The mission horizon.
        horizon: u16,
    },
    /// An object of interest with neither `min` and `max` nor `parts`.
    #[error("missing: give `min` and `max` for one cuboid, or `parts` for a union of cuboids")]
    NoShape,
    /// An object of interest with `parts` and `min` or `max`, or only one of `min`, `max`.
    #[error("give `min` and `max` for one cuboid, or `parts` for a union of cuboids, not both")]
    ShapeTwice,
    /// No part of any face asked for is exposed: each lies against another part, or is
    /// thinner than the geometry's tolerance (`planner_core::surface`).
    #[error(
        "none of these faces has an exposed area: each lies against another part, or is \
         thinner than 1 nm"
    )]
    NothingExposed,
    /// Neither `[start]` nor `[[vehicles]]`.
    #[error("missing: give [start] for one vehicle or [[vehicles]] for a fleet")]
    NoStart,
    /// Both `[start]` and `[[vehicles]]`.
    #[error("give [start] for one vehicle or [[vehicles]] for a fleet, not both")]
    StartTwice,
    /// A fleet given to one vehicle's planner.
    #[error("a fleet of {0} vehicles: one vehicle flies one share of it, as `host-sim` splits it")]
    Fleet(u8),
    /// A second vehicle of the fleet with this name.
    #[error("`{0}` names two vehicles")]
    DuplicateName(Name),
    /// A start closer to another vehicle's than the separation plus the safety margin.
    #[error(
        "{} m from `{other}`'s start, closer than separation_m plus the safety margin",
        Num(f64::from(*distance_m))
    )]
    TooClose {
        /// The other vehicle.
        other: Name,
        /// The distance between the two starts, metres (to a message's precision: the
        /// error stays small enough to return by value).
        distance_m: f32,
    },
    /// The goal region cannot hold every vehicle of the fleet in its own cell, the cells
    /// the separation plus the safety margin apart, each with a free point reachable from
    /// the starts.
    #[error(
        "cannot hold {vehicles} vehicles {} m apart (separation_m plus the safety margin), \
         each in its own free and reachable part of the region",
        Num(*separation_m)
    )]
    GoalTooSmall {
        /// The fleet's size.
        vehicles: u8,
        /// The separation plus the safety margin, metres.
        separation_m: f64,
    },
    /// Both weights are zero: nothing to optimise.
    #[error("w_time and w_energy are both zero")]
    NoObjective,
}

/// A number as a message prints it: as Rust does (the shortest text that reads back the
/// same) unless that is long, then in scientific notation with four significant digits.
struct Num(f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
            write!(f, "{v:.3e}")
        } else {
            write!(f, "{v}")
        }
    }
}

/// An axis as a message prints it: `x`, `y` or `z`.
struct Along(Axis);

impl fmt::Display for Along {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self.0 {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        })
    }
}

/// The clause of [`Problem::NoZoneMeetsQ`] that names the face holding the guarantee down,
/// when one does (and says why, when no region of it can be flown to).
struct Limiting {
    face: FaceDir,
    face_best: f64,
    others_best: Option<f64>,
}

impl fmt::Display for Limiting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = self.face.name();
        match self.others_best {
            Some(others) if others <= self.face_best => Ok(()),
            _ if self.face_best == 0.0 => write!(
                f,
                ": no zone has a region for every cell of the {name} face (a region must lie \
                 inside the world less the vehicle radius, below the ceiling, with its whole \
                 cell in view)"
            ),
            _ => write!(
                f,
                ": the {name} face allows at most p_d = {:.3}",
                self.face_best
            ),
        }?;
        match self.others_best {
            Some(others) if others > self.face_best => {
                write!(f, "; the other faces together reach {others:.3}")
            }
            _ => Ok(()),
        }
    }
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
