//! The mission: parsed, validated once, then trusted by everything downstream.
//!
//! [`MissionSpec`] is what a person writes (TOML) or what is uploaded (postcard);
//! [`Mission::new`] is the one place it is checked. Every refusal is a [`MissionError`] that
//! names the field and why. The validated [`Mission`] holds the model the planner works on:
//! dynamics (eq `agent_dynamics`), camera (eqs `camera_model`, `pd`), objects with their zones
//! (sec 5.2.1), obstacles (sec 5.3), the start `x_0`, the goal region (sec 5.4) and the
//! weights of eq `SAR_objective`.

#[cfg(feature = "serde")]
mod bounded;
mod checks;
mod error;
#[cfg(feature = "std")]
mod file;
mod fleet;
mod objects;
mod partial;
pub mod spec;
#[cfg(feature = "serde")]
mod upload;

use heapless::Vec;

use checks::{cuboid, in_range, non_negative, positive};
pub use error::{FieldPath, MissionError, Problem};
#[cfg(feature = "std")]
pub use file::LoadError;
pub use fleet::Member;
use objects::{check_reach, check_zones, validate_object, zone_error};
pub use partial::Unsearchable;
pub use spec::{
    BoxSpec, CameraSpec, FlightPlanSpec, GoalSpec, MemberSpec, MissionSpec, Name, ObjectSpec,
    ObjectiveSpec, ObstacleSpec, StartSpec, VehicleSpec, FLIGHT_PLAN_VERSION,
};
#[cfg(feature = "serde")]
pub use upload::UploadError;

use crate::camera::Camera;
use crate::dynamics::{Bounds3, Dynamics, State};
use crate::free_space::Reach;
use crate::geometry::{Compound, Cuboid, FaceDir};
use crate::limits::{
    MAX_FACES, MAX_GOAL_CELLS, MAX_HORIZON_STEPS, MAX_OBJECTS, MAX_OBJECT_BOXES,
    MAX_OBSTACLE_BOXES, MAX_OBSTACLE_PARTS, MAX_SOLIDS, MAX_VEHICLES, MAX_ZONES,
};
use crate::zones::{quantised_specs, Zone, ZoneBuilder, ZoneIndex, ZoneSpec};

/// An object of interest, or one piece of the searched surface of a compound one
/// ([`crate::surface`], docs/design.md §18): at least one of its zones guarantees its `Q`.
///
/// Its zones are not stored here (a zone of [`crate::limits::MAX_CUBES_PER_ZONE`] cuboids is
/// large): [`Mission::zones`] and [`Mission::zone`] build them, the same every time.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectOfInterest {
    /// The name of the object in the mission file.
    pub name: Name,
    /// Which piece of that object's surface this is, from 1; 0 when the surface is one piece
    /// (every single cuboid). [`ObjectOfInterest::label`] tells pieces apart.
    pub piece: u8,
    /// Its cuboid: the object's, or the part cut to the piece's faces.
    pub cuboid: Cuboid,
    /// The faces to search.
    pub faces: Vec<FaceDir, MAX_FACES>,
    /// Required detection probability `Q`.
    pub q: f64,
}

impl ObjectOfInterest {
    /// Its name in reports: the object's, with `#k` for piece `k` of a compound one.
    pub fn label(&self) -> Label<'_> {
        Label(self)
    }
}

/// [`ObjectOfInterest::label`]: `name`, or `name#k`.
pub struct Label<'a>(&'a ObjectOfInterest);

impl core::fmt::Display for Label<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.0.piece {
            0 => f.write_str(&self.0.name),
            k => write!(f, "{}#{k}", self.0.name),
        }
    }
}

/// An obstacle: a compound of cuboids.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Its name.
    pub name: Name,
    /// Its shape.
    pub shape: Compound<MAX_OBSTACLE_PARTS>,
}

/// The goal region and the steps `[tau, T]` it must be reached in (eqs G_1..G_3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The region `G`.
    pub region: Cuboid,
    /// `tau`.
    pub earliest_step: u16,
    /// `T`.
    pub latest_step: u16,
}

/// The weights of eq `SAR_objective`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// `w1` on the path error penalty (eq `PEP`).
    pub path_error: f64,
    /// `w2` on the input fluctuation penalty (eq `IFP`).
    pub input_fluctuation: f64,
}

/// A validated mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    spec: MissionSpec,
    /// Every obstacle part and object, raw: what can hide a cell from a region.
    sight: Vec<Cuboid, MAX_SOLIDS>,
    /// The world box.
    pub world: Cuboid,
    /// Where the vehicle's centre may be: the world less the vehicle radius, below the
    /// ceiling.
    pub envelope: Cuboid,
    /// The vehicle model and bounds.
    pub dynamics: Dynamics,
    /// The vehicle radius, metres.
    pub radius_m: f64,
    /// Clearance kept beyond the radius, metres.
    pub safety_margin_m: f64,
    /// The camera.
    pub camera: Camera,
    /// Where the zones lie (sec 5.2.1), zone 1 (nearest) first.
    pub zone_specs: Vec<ZoneSpec, MAX_ZONES>,
    /// Objects of interest: one per piece of each object's searched surface, in the file's
    /// order (docs/design.md §18).
    pub objects: Vec<ObjectOfInterest, { crate::limits::MAX_OBJECTS }>,
    /// The shape of each object of interest, by name, as the file gives it: solid as an
    /// obstacle is, whatever of it is searched.
    pub object_shapes: Vec<Obstacle, { crate::limits::MAX_OBJECTS }>,
    /// Obstacles.
    pub obstacles: Vec<Obstacle, { crate::limits::MAX_OBSTACLES }>,
    /// The initial state `x_0`: the first vehicle's, in a fleet.
    pub start: State,
    /// The vehicles, with their starts (one for a `[start]` mission, docs/design.md §16).
    pub fleet: Vec<Member, MAX_VEHICLES>,
    /// The least distance between two vehicles' centres, metres.
    pub separation_m: f64,
    /// A fleet's goal region cut into cells [`Mission::planned_separation_m`] apart, each
    /// free and reachable, at least one per vehicle; only the region itself for one
    /// vehicle.
    pub goal_cells: Vec<Cuboid, MAX_GOAL_CELLS>,
    /// The goal.
    pub goal: Goal,
    /// Objective weights.
    pub weights: Weights,
    /// Mission horizon `T`, steps.
    pub horizon_steps: u16,
    /// The faces a partial search left out, each with why it cannot be searched (empty
    /// unless the spec asks for a partial search; docs/design.md §17).
    pub unsearchable: Vec<Unsearchable, { crate::limits::MAX_LEFT_OUT }>,
}

impl Mission {
    /// Validates `spec` as it is (the one place a mission is checked; [`Mission::new`] calls
    /// it). A refusal by one object's face check sets `refused` to that object's index.
    fn validated(spec: MissionSpec, refused: &mut Option<usize>) -> Result<Self, MissionError> {
        let s = &spec;
        if s.name.is_empty() {
            return Err(MissionError::at("name", Problem::Empty));
        }
        in_range(
            "horizon_steps",
            f64::from(s.horizon_steps),
            1.0,
            MAX_HORIZON_STEPS as f64,
        )?;
        let world = cuboid("world", &s.world)?;
        let v = &s.vehicle;
        positive("vehicle.mass_kg", v.mass_kg)?;
        in_range("vehicle.drag", v.drag, 0.0, 0.99)?;
        positive("vehicle.dt_s", v.dt_s)?;
        positive("vehicle.speed_max_mps", v.speed_max_mps)?;
        non_negative("vehicle.radius_m", v.radius_m)?;
        non_negative("vehicle.safety_margin_m", v.safety_margin_m)?;
        in_range("vehicle.ceiling_m", v.ceiling_m, world.min.z, world.max.z)?;
        let input = cuboid(
            "vehicle.input_min_n",
            &BoxSpec {
                min: v.input_min_n,
                max: v.input_max_n,
            },
        )?;
        let dynamics = Dynamics {
            mass_kg: v.mass_kg,
            drag: v.drag,
            dt_s: v.dt_s,
            input_n: Bounds3 {
                min: input.min,
                max: input.max,
            },
            velocity_mps: Bounds3::symmetric(v.speed_max_mps),
            discretisation: v.discretisation,
        };
        let needed_n = dynamics.hover_input_n().z;
        if input.max.z <= needed_n {
            let max_n = input.max.z;
            return Err(MissionError::at(
                "vehicle.input_max_n",
                Problem::CannotHover { max_n, needed_n },
            ));
        }
        if input.min.z >= needed_n {
            let min_n = input.min.z;
            return Err(MissionError::at(
                "vehicle.input_min_n",
                Problem::CannotDescend { min_n, needed_n },
            ));
        }
        let mut top = world.max;
        top.z = v.ceiling_m;
        let envelope = Cuboid::new(world.min, top)
            .ok()
            .and_then(|c| c.inflated(-v.radius_m).intersection(&c))
            .ok_or_else(|| MissionError::at("vehicle.radius_m", Problem::OutsideWorld))?;

        let camera = validate_camera(&s.camera)?;
        let zone_specs = zone_specs(&s.camera, &camera)?;

        let mut obstacles = Vec::new();
        let mut boxes = 0;
        for (i, o) in s.obstacles.iter().enumerate() {
            boxes += o.parts.len();
            if boxes > MAX_OBSTACLE_BOXES {
                return Err(MissionError::at(
                    format_args!("obstacles[{i}].parts"),
                    Problem::Capacity {
                        limit: "MAX_OBSTACLE_BOXES",
                        max: MAX_OBSTACLE_BOXES,
                    },
                ));
            }
            if o.parts.is_empty() {
                return Err(MissionError::at(
                    format_args!("obstacles[{i}].parts"),
                    Problem::Empty,
                ));
            }
            let mut parts = Vec::new();
            for (j, part) in o.parts.iter().enumerate() {
                let c = cuboid(format_args!("obstacles[{i}].parts[{j}]"), part)?;
                // Cannot fail: `parts` has the capacity of `o.parts`.
                let _ = parts.push(c);
            }
            let _ = obstacles.push(Obstacle {
                name: o.name.clone(),
                shape: Compound { parts },
            });
        }

        // The pieces of each object's searched surface, with the index of the object in the
        // file, and each object's shape (docs/design.md §18).
        let mut objects: Vec<ObjectOfInterest, MAX_OBJECTS> = Vec::new();
        let mut in_file: Vec<usize, MAX_OBJECTS> = Vec::new();
        let mut object_shapes = Vec::new();
        let mut object_boxes = 0;
        for (i, o) in s.objects.iter().enumerate() {
            let (shape, pieces) = validate_object(i, o, &world)?;
            object_boxes += shape.shape.parts.len();
            if object_boxes > MAX_OBJECT_BOXES {
                return Err(MissionError::at(
                    format_args!("objects[{i}].parts"),
                    Problem::Capacity {
                        limit: "MAX_OBJECT_BOXES",
                        max: MAX_OBJECT_BOXES,
                    },
                ));
            }
            let _ = object_shapes.push(shape);
            for piece in pieces {
                objects.push(piece).map_err(|_| {
                    MissionError::at(
                        format_args!("objects[{i}]"),
                        Problem::Capacity {
                            limit: "MAX_OBJECTS",
                            max: MAX_OBJECTS,
                        },
                    )
                })?;
                let _ = in_file.push(i);
            }
        }
        // What can hide a face from the camera: every solid, raw (docs/design.md §13).
        let mut sight: Vec<Cuboid, MAX_SOLIDS> = Vec::new();
        let mut sight_names: Vec<Name, MAX_SOLIDS> = Vec::new();
        for (name, c) in named_solids(&obstacles, &object_shapes) {
            // Cannot fail: the obstacles' parts and the objects' are within MAX_SOLIDS.
            let _ = sight.push(c);
            let _ = sight_names.push(name.clone());
        }
        for (object, &i) in objects.iter().zip(&in_file) {
            let builder = zone_builder(object, &camera, &envelope, &sight);
            check_zones(
                i,
                object,
                &s.objects[i].faces,
                &builder,
                &zone_specs,
                &sight_names,
            )
            .inspect_err(|_| *refused = Some(i))?;
        }

        // What the vehicle's centre must stay out of (O_1, O_2), with the solids' names.
        let clearance = v.radius_m + v.safety_margin_m;
        let mut solids: Vec<Cuboid, MAX_SOLIDS> = Vec::new();
        let mut names: Vec<Name, MAX_SOLIDS> = Vec::new();
        for (name, c) in named_solids(&obstacles, &object_shapes) {
            // Cannot fail: the obstacles' parts and the objects' are within MAX_SOLIDS.
            let _ = solids.push(c.inflated(clearance));
            let _ = names.push(name.clone());
        }
        let separation_m = fleet::separation(s, &world, v.radius_m, v.safety_margin_m)?;
        let keep_m = fleet::planned_separation(separation_m, v.safety_margin_m);
        let fleet = fleet::members(s, &envelope, &dynamics, (&solids, &names), keep_m)?;
        let start = fleet[0].start;

        let region = cuboid(
            "goal",
            &BoxSpec {
                min: s.goal.min,
                max: s.goal.max,
            },
        )?;
        let Some(reachable) = region.intersection(&envelope) else {
            return Err(MissionError::at("goal", Problem::OutsideEnvelope));
        };
        if reachable.free_point(&solids).is_none() {
            // Covered: by one solid alone, or by several together.
            let covering = || {
                solids
                    .iter()
                    .zip(&names)
                    .filter(|(c, _)| reachable.intersection(c).is_some())
            };
            let problem = match covering().find(|(c, _)| c.encloses(&reachable)) {
                Some((_, name)) => Problem::InsideObstacle(name.clone()),
                None => Problem::InsideObstacles {
                    first: covering()
                        .next()
                        .map(|(_, n)| n.clone())
                        .unwrap_or_default(),
                    others: u8::try_from(covering().count().saturating_sub(1)).unwrap_or(u8::MAX),
                },
            };
            return Err(MissionError::at("goal", problem));
        }
        // Free, and reachable from the start through free space (docs/design.md §14).
        let mut goal_cells = fleet::goal_cells(&reachable, fleet.len(), keep_m);
        Reach::with(&start.position_m, &envelope, &solids, |reach| {
            if !reach.reaches(&reachable) {
                return Err(MissionError::at("goal", Problem::Unreachable));
            }
            fleet::check_reach(&fleet, reach)?;
            goal_cells.retain(|c| c.free_point(&solids).is_some() && reach.reaches(c));
            if goal_cells.len() < fleet.len() {
                return Err(MissionError::at(
                    "goal",
                    Problem::GoalTooSmall {
                        vehicles: fleet.len() as u8,
                        separation_m: keep_m,
                    },
                ));
            }
            for (object, &i) in objects.iter().zip(&in_file) {
                let builder = zone_builder(object, &camera, &envelope, &sight);
                let faces = &s.objects[i].faces;
                check_reach(
                    i,
                    object,
                    faces,
                    &builder,
                    &zone_specs,
                    reach,
                    (&solids, &names),
                )
                .inspect_err(|_| *refused = Some(i))?;
            }
            Ok(())
        })
        .map_err(|e| {
            // Only without `std`, whose flood runs on the stack.
            MissionError::at(
                "obstacles",
                Problem::Capacity {
                    limit: "free_space::STACK_CELLS",
                    max: e.max,
                },
            )
        })??;
        let [earliest, latest] = s.goal.window_steps.unwrap_or([1, s.horizon_steps]);
        if earliest < 1 || earliest > latest || latest > s.horizon_steps {
            return Err(MissionError::at(
                "goal.window_steps",
                Problem::BadWindow {
                    earliest,
                    latest,
                    horizon: s.horizon_steps,
                },
            ));
        }

        if let Some(plan) = &s.flight_plan {
            validate_flight_plan(plan)?;
        }
        non_negative("objective.w_time", s.objective.w_time)?;
        non_negative("objective.w_energy", s.objective.w_energy)?;
        if s.objective.w_time == 0.0 && s.objective.w_energy == 0.0 {
            return Err(MissionError::at("objective", Problem::NoObjective));
        }

        Ok(Self {
            world,
            envelope,
            sight,
            dynamics,
            radius_m: v.radius_m,
            safety_margin_m: v.safety_margin_m,
            camera,
            zone_specs,
            objects,
            object_shapes,
            obstacles,
            start,
            fleet,
            separation_m,
            goal_cells,
            goal: Goal {
                region,
                earliest_step: earliest,
                latest_step: latest,
            },
            weights: Weights {
                path_error: s.objective.w_time,
                input_fluctuation: s.objective.w_energy,
            },
            horizon_steps: s.horizon_steps,
            unsearchable: Vec::new(),
            spec,
        })
    }

    /// The specification this mission was validated from.
    pub fn spec(&self) -> &MissionSpec {
        &self.spec
    }

    /// The flight plan the ground rehearsed, if the mission carries one.
    pub fn flight_plan(&self) -> Option<&FlightPlanSpec> {
        self.spec.flight_plan.as_ref()
    }

    /// This mission carrying `plan` (or none).
    pub fn with_flight_plan(&self, plan: Option<FlightPlanSpec>) -> Result<Self, MissionError> {
        let mut spec = self.spec.clone();
        spec.flight_plan = plan;
        Mission::new(spec)
    }

    /// Why one vehicle cannot fly this mission as it is: it lists a fleet, whose work
    /// `fleet::split` shares out first (docs/design.md §16).
    pub fn one_vehicle(&self) -> Result<&Self, MissionError> {
        if self.fleet.len() > 1 {
            return Err(MissionError::at(
                "vehicles",
                Problem::Fleet(self.fleet.len() as u8),
            ));
        }
        Ok(self)
    }

    /// The distance a fleet's plans keep between two vehicles: [`Mission::separation_m`],
    /// which the judge holds them to, and the safety margin the planner keeps from solids
    /// beyond what the judge holds it to, for the tracking error (docs/design.md §16).
    pub fn planned_separation_m(&self) -> f64 {
        fleet::planned_separation(self.separation_m, self.safety_margin_m)
    }

    /// The mission's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// What the zones around `object` are built from.
    pub fn zone_builder<'a>(&'a self, object: &'a ObjectOfInterest) -> ZoneBuilder<'a> {
        zone_builder(object, &self.camera, &self.envelope, &self.sight)
    }

    /// Every obstacle part, then every part of each object of interest, not inflated: what
    /// can hide a face cell from the camera (docs/design.md §13).
    pub fn sight_solids(&self) -> &[Cuboid] {
        &self.sight
    }

    /// Every zone around `object`, zone 1 first.
    pub fn zones(&self, object: &ObjectOfInterest) -> Vec<Zone, MAX_ZONES> {
        // Cannot fail: validation built these zones once already.
        self.zone_builder(object)
            .zones(&self.zone_specs)
            .unwrap_or_default()
    }

    /// Zone `index` around `object`, if there is one.
    pub fn zone(&self, object: &ObjectOfInterest, index: ZoneIndex) -> Option<Zone> {
        let spec = self.zone_specs.get(usize::from(index.0))?;
        self.zone_builder(object).zone(index, spec).ok()
    }

    /// Obstacles and objects, inflated by the vehicle radius and safety margin: what the
    /// vehicle's centre must stay out of (O_1, O_2).
    #[cfg(feature = "std")]
    pub fn inflated_solids(&self) -> std::vec::Vec<Cuboid> {
        let clearance = self.radius_m + self.safety_margin_m;
        named_solids(&self.obstacles, &self.object_shapes)
            .map(|(_, c)| c.inflated(clearance))
            .collect()
    }
}

/// What the zones around `object` are built from: the camera, the envelope and what can
/// hide a cell (`sight`, every solid raw).
fn zone_builder<'a>(
    object: &'a ObjectOfInterest,
    camera: &'a Camera,
    envelope: &'a Cuboid,
    sight: &'a [Cuboid],
) -> ZoneBuilder<'a> {
    ZoneBuilder {
        object: &object.cuboid,
        faces: &object.faces,
        camera,
        q: object.q,
        envelope,
        solids: sight,
    }
}

/// Every obstacle part, then every part of each object of interest, with the name of what it
/// belongs to:
/// the solids of O_1 and O_2 before their inflation.
fn named_solids<'a>(
    obstacles: &'a [Obstacle],
    objects: &'a [Obstacle],
) -> impl Iterator<Item = (&'a Name, Cuboid)> {
    obstacles
        .iter()
        .chain(objects)
        .flat_map(|o| o.shape.parts.iter().map(move |c| (&o.name, *c)))
}

fn validate_flight_plan(plan: &FlightPlanSpec) -> Result<(), MissionError> {
    if plan.version != FLIGHT_PLAN_VERSION {
        let v = f64::from(plan.version);
        let known = f64::from(FLIGHT_PLAN_VERSION);
        return Err(MissionError::at(
            "flight_plan.version",
            Problem::OutOfRange {
                value: v,
                min: known,
                max: known,
            },
        ));
    }
    in_range(
        "flight_plan.window_targets",
        f64::from(plan.window_targets),
        1.0,
        crate::limits::MAX_WINDOW_TARGETS as f64,
    )?;
    non_negative("flight_plan.time_price", plan.time_price).map(|_| ())
}

fn validate_camera(c: &CameraSpec) -> Result<Camera, MissionError> {
    in_range("camera.fov_deg", c.fov_deg, 1.0, 170.0)?;
    non_negative("camera.d_min_m", c.d_min_m)?;
    positive("camera.d_max_m", c.d_max_m)?;
    if c.d_max_m <= c.d_min_m {
        return Err(MissionError::at(
            "camera.d_max_m",
            Problem::OutOfRange {
                value: c.d_max_m,
                min: c.d_min_m,
                max: f64::INFINITY,
            },
        ));
    }
    Ok(Camera {
        fov_rad: c.fov_deg.to_radians(),
        d_min_m: c.d_min_m,
        d_max_m: c.d_max_m,
    })
}

fn zone_specs(c: &CameraSpec, camera: &Camera) -> Result<Vec<ZoneSpec, MAX_ZONES>, MissionError> {
    match (&c.zones, c.zone_count) {
        (Some(_), Some(_)) => Err(MissionError::at("camera", Problem::ZonesTwice)),
        (None, None) => Err(MissionError::at("camera", Problem::ZonesMissing)),
        (None, Some(n)) => {
            in_range("camera.zone_count", f64::from(n), 1.0, MAX_ZONES as f64)?;
            quantised_specs(camera, usize::from(n)).map_err(|e| zone_error("camera.zone_count", e))
        }
        (Some(table), None) => {
            if table.is_empty() {
                return Err(MissionError::at("camera.zones", Problem::Empty));
            }
            for (i, z) in table.iter().enumerate() {
                positive(format_args!("camera.zones[{i}].distance_m"), z.distance_m)?;
                positive(format_args!("camera.zones[{i}].depth_m"), z.depth_m)?;
                if let Some(p) = z.p_nominal {
                    in_range(format_args!("camera.zones[{i}].p"), p, 0.0, 1.0)?;
                }
            }
            Ok(table.clone())
        }
    }
}
