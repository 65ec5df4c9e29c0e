//! The mission as a person writes it: plain numbers and names, units in the field names.
//!
//! This is what a TOML mission file and a postcard upload hold. Nothing here is trusted:
//! [`crate::mission::Mission::new`] validates all of it in one place.

use heapless::{String, Vec};

use crate::dynamics::Discretisation;
use crate::geometry::FaceDir;
use crate::limits::{
    MAX_FACES, MAX_NAME_BYTES, MAX_OBJECTS, MAX_OBSTACLES, MAX_OBSTACLE_PARTS, MAX_VEHICLES,
    MAX_ZONES,
};
use crate::travel::Pricing;
use crate::zones::ZoneSpec;

/// A name in a mission file.
pub type Name = String<MAX_NAME_BYTES>;

#[cfg(feature = "serde")]
mod de {
    //! Per-field deserialisers that name the capacity they enforce.
    use super::*;
    use crate::mission::bounded;
    use serde::Deserializer;

    pub fn name<'de, D: Deserializer<'de>>(d: D) -> Result<Name, D::Error> {
        bounded::string(d)
    }
    pub fn objects<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<ObjectSpec, MAX_OBJECTS>, D::Error> {
        bounded::vec(d, "MAX_OBJECTS")
    }
    pub fn obstacles<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<ObstacleSpec, MAX_OBSTACLES>, D::Error> {
        bounded::vec(d, "MAX_OBSTACLES")
    }
    pub fn vehicles<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<MemberSpec, MAX_VEHICLES>, D::Error> {
        bounded::vec(d, "MAX_VEHICLES")
    }
    pub fn parts<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<BoxSpec, MAX_OBSTACLE_PARTS>, D::Error> {
        bounded::vec(d, "MAX_OBSTACLE_PARTS")
    }
    pub fn faces<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<FaceDir, MAX_FACES>, D::Error> {
        bounded::vec(d, "MAX_FACES")
    }
    pub fn zones<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<Vec<ZoneSpec, MAX_ZONES>>, D::Error> {
        fn table<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<ZoneSpec, MAX_ZONES>, D::Error> {
            bounded::vec(d, "MAX_ZONES")
        }
        #[derive(serde::Deserialize)]
        #[serde(transparent)]
        struct Table(#[serde(deserialize_with = "table")] Vec<ZoneSpec, MAX_ZONES>);
        <Option<Table> as serde::Deserialize>::deserialize(d).map(|t| t.map(|t| t.0))
    }
}

/// A whole mission (paper sec 5: start, goal region, horizon `T`, required `Q`, objects and
/// obstacles; sec 6.1: the vehicle and camera).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MissionSpec {
    /// A short name, used for output folders.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "de::name"))]
    pub name: Name,
    /// Mission horizon `T`, steps of `dT`.
    pub horizon_steps: u16,
    /// The least distance between the centres of two vehicles of a fleet, metres, that the
    /// judge accepts; two vehicle radii and the safety margin when left out. Plans keep the
    /// safety margin more (docs/design.md §16).
    #[cfg_attr(feature = "serde", serde(default))]
    pub separation_m: Option<f64>,
    /// Search what can be searched: a face that cannot be (hidden from every zone, no zone
    /// meeting `Q`, a cell cut off) is left out and reported, instead of the mission being
    /// refused (docs/design.md §17).
    #[cfg_attr(feature = "serde", serde(default))]
    pub partial_search: bool,
    /// The world box every position must stay in.
    pub world: BoxSpec,
    /// The vehicle model (eq `agent_dynamics` and its bounds).
    pub vehicle: VehicleSpec,
    /// The camera (eqs `camera_model`, `pd`) and its zones.
    pub camera: CameraSpec,
    /// Objects of interest to search.
    #[cfg_attr(feature = "serde", serde(default, deserialize_with = "de::objects"))]
    pub objects: Vec<ObjectSpec, MAX_OBJECTS>,
    /// Obstacles to avoid.
    #[cfg_attr(feature = "serde", serde(default, deserialize_with = "de::obstacles"))]
    pub obstacles: Vec<ObstacleSpec, MAX_OBSTACLES>,
    /// The initial state `x_0` of a mission flown by one vehicle.
    #[cfg_attr(feature = "serde", serde(default))]
    pub start: Option<StartSpec>,
    /// A fleet, in place of [`MissionSpec::start`]: every vehicle with its name and start
    /// (docs/design.md §16).
    #[cfg_attr(feature = "serde", serde(default, deserialize_with = "de::vehicles"))]
    pub vehicles: Vec<MemberSpec, MAX_VEHICLES>,
    /// The goal region `G` (eqs G_1..G_3).
    pub goal: GoalSpec,
    /// The weights of eq `SAR_objective`.
    pub objective: ObjectiveSpec,
    /// How to fly it, as the ground rehearsed it before upload (`host-sim fly` writes it);
    /// without one, the planner's defaults.
    #[cfg_attr(feature = "serde", serde(default))]
    pub flight_plan: Option<FlightPlanSpec>,
}

/// The version of [`FlightPlanSpec`] this build reads.
pub const FLIGHT_PLAN_VERSION: u16 = 1;

/// The decisions made on the ground before a flight, by rehearsing it on the nominal model
/// (`planner_core::rehearsal`), for the vehicle to fly with: the route's pricing, the
/// look-ahead and the price of time.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct FlightPlanSpec {
    /// [`FLIGHT_PLAN_VERSION`].
    pub version: u16,
    /// How the visit order is priced.
    pub route_pricing: Pricing,
    /// Targets each window looks ahead to.
    pub window_targets: u8,
    /// The price of each period of time, in units of the objective.
    pub time_price: f64,
}

/// An axis-aligned box by its corners, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct BoxSpec {
    /// Corner with the smallest coordinates `[x, y, z]`.
    pub min: [f64; 3],
    /// Corner with the largest coordinates `[x, y, z]`.
    pub max: [f64; 3],
}

/// The vehicle: eq `agent_dynamics` and its bounds (paper sec 6.1).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct VehicleSpec {
    /// Mass `m`, kilograms.
    pub mass_kg: f64,
    /// Air-resistance coefficient `eta`, in `[0, 1)`.
    pub drag: f64,
    /// Sampling interval `dT`, seconds.
    pub dt_s: f64,
    /// Lower bound of the applied force per axis, newtons.
    pub input_min_n: [f64; 3],
    /// Upper bound of the applied force per axis, newtons.
    pub input_max_n: [f64; 3],
    /// Bound on each velocity component, metres per second.
    pub speed_max_mps: f64,
    /// Highest altitude the vehicle may fly at, metres.
    pub ceiling_m: f64,
    /// Radius of the vehicle, metres: obstacles and objects are inflated by it.
    pub radius_m: f64,
    /// Extra clearance kept from obstacles and objects beyond the radius, metres.
    pub safety_margin_m: f64,
    /// How eq `agent_dynamics` samples the vehicle: `"exact"` (the default: the
    /// zero-order-hold sampling of the continuous vehicle, which a flown vehicle follows) or
    /// `"paper-euler"` (the paper's rows as printed, for reproducing its figures).
    #[cfg_attr(feature = "serde", serde(default))]
    pub discretisation: Discretisation,
}

/// The camera: eq `camera_model` and eq `pd`, and how its zones are made (sec 5.2.1).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct CameraSpec {
    /// Field-of-view angle `phi`, degrees.
    pub fov_deg: f64,
    /// Distance at and below which nothing is detected, metres.
    pub d_min_m: f64,
    /// Distance at and beyond which nothing is detected, metres.
    pub d_max_m: f64,
    /// An explicit zone table, as in the paper's evaluation (Fig. `res1_0`).
    #[cfg_attr(feature = "serde", serde(default, deserialize_with = "de::zones"))]
    pub zones: Option<Vec<ZoneSpec, MAX_ZONES>>,
    /// Or: this many zones quantising eq `pd` between `d_min` and `d_max`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub zone_count: Option<u8>,
}

/// An object of interest: a cuboid (`min`, `max`) or a union of cuboids (`parts`, paper
/// sec 3, compound objects), the faces to search and the required `Q`. Of a compound one,
/// the exposed part of each face facing one of `faces` is searched (docs/design.md §18).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ObjectSpec {
    /// Its name.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "de::name"))]
    pub name: Name,
    /// Corner with the smallest coordinates, metres (with `max`, in place of `parts`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub min: Option<[f64; 3]>,
    /// Corner with the largest coordinates, metres.
    #[cfg_attr(feature = "serde", serde(default))]
    pub max: Option<[f64; 3]>,
    /// The cuboids whose union it is (in place of `min` and `max`).
    #[cfg_attr(feature = "serde", serde(default, deserialize_with = "de::parts"))]
    pub parts: Vec<BoxSpec, MAX_OBSTACLE_PARTS>,
    /// The faces to search (`north`, `south`, `east`, `west`, `top`, `bottom`).
    #[cfg_attr(feature = "serde", serde(deserialize_with = "de::faces"))]
    pub faces: Vec<FaceDir, MAX_FACES>,
    /// Required detection probability `Q` (eq S_5).
    pub q: f64,
}

impl ObjectSpec {
    /// Its cuboids as written: `parts`, or the one of `min` and `max` when both are given
    /// (validation refuses any other form).
    pub fn boxes(&self) -> Vec<BoxSpec, MAX_OBSTACLE_PARTS> {
        match (self.min, self.max) {
            (Some(min), Some(max)) if self.parts.is_empty() => {
                let mut one = Vec::new();
                // Cannot fail: one part.
                let _ = one.push(BoxSpec { min, max });
                one
            }
            _ => self.parts.clone(),
        }
    }

    /// The object as an obstacle of its cuboids, named as it is: what it is to a vehicle
    /// that does not search it (a fleet's other vehicles, a partial search that left all of
    /// its faces out).
    pub fn as_obstacle(&self) -> ObstacleSpec {
        ObstacleSpec {
            name: self.name.clone(),
            parts: self.boxes(),
        }
    }
}

/// An obstacle: a compound of cuboids (sec 4.3).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ObstacleSpec {
    /// Its name.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "de::name"))]
    pub name: Name,
    /// The cuboids whose union it is.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "de::parts"))]
    pub parts: Vec<BoxSpec, MAX_OBSTACLE_PARTS>,
}

/// The initial state `x_0`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct StartSpec {
    /// Position, metres.
    pub position_m: [f64; 3],
    /// Velocity, metres per second (at rest when left out).
    #[cfg_attr(feature = "serde", serde(default))]
    pub velocity_mps: [f64; 3],
}

/// One vehicle of a fleet: its name and its initial state `x_0`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MemberSpec {
    /// Its name, used for its onboard's prefix and output folder.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "de::name"))]
    pub name: Name,
    /// Position, metres.
    pub position_m: [f64; 3],
    /// Velocity, metres per second (at rest when left out).
    #[cfg_attr(feature = "serde", serde(default))]
    pub velocity_mps: [f64; 3],
}

impl MemberSpec {
    /// Its start, as [`MissionSpec::start`] would give it.
    pub fn start(&self) -> StartSpec {
        StartSpec {
            position_m: self.position_m,
            velocity_mps: self.velocity_mps,
        }
    }
}

/// The goal region `G` and the window `[tau, T]` it must be reached in (eqs G_1..G_3).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GoalSpec {
    /// Corner with the smallest coordinates, metres.
    pub min: [f64; 3],
    /// Corner with the largest coordinates, metres.
    pub max: [f64; 3],
    /// `[tau, T]`, steps; the whole horizon `[1, horizon_steps]` when left out.
    #[cfg_attr(feature = "serde", serde(default))]
    pub window_steps: Option<[u16; 2]>,
}

/// The weights of eq `SAR_objective`: `w1 PEP + w2 IFP`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ObjectiveSpec {
    /// `w1`, on the path error penalty (eq `PEP`): mission time.
    pub w_time: f64,
    /// `w2`, on the input fluctuation penalty (eq `IFP`): energy.
    pub w_energy: f64,
}
