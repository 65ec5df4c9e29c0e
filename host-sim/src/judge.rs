//! The judge of a flight (docs/design.md §8): from the flown samples and the mission alone, was
//! every face searched, was anything hit, were the bounds kept, was the goal reached, and at
//! what cost in time and energy.
//!
//! The judge is independent of the planner's bookkeeping: it never looks at zones, cubes or
//! plans, only at [`Trajectory`] samples and the [`Mission`] geometry and models.
//!
//! # Coverage (paper sec 4.2, eqs `camera_model`, `pd`)
//! A camera shot counts for a face when
//! - its optical axis is within [`CAMERA_AXIS_TOLERANCE_DEG`] of the face's inward normal,
//! - the position is in front of the face, at distance `d > 0` from its plane, and
//! - `p_d(d) >= Q - `[`P_DETECT_TOLERANCE`] for the object's `Q`.
//!
//! Its footprint is the square of side `r(d) = 2 d tan(phi / 2)` centred on the projection of
//! the position onto the face plane ([`planner_core::zones::footprint_on`]); a shot is *used*
//! when some of that square on the face, of positive area, is in view (below). The covered
//! fraction of the face is computed **exactly** from the pieces in view: their union, clipped
//! to the face, is swept in strips between
//! consecutive footprint edges, merging the covered intervals of each strip. A face is
//! searched when the fraction is at least `1 - `[`COVERAGE_EPSILON`].
//!
//! # Line of sight (docs/design.md §13)
//! A footprint counts only where the face is in view from the camera past every obstacle part
//! and object of interest ([`Mission::sight_solids`], raw). Each footprint is cut, as a
//! quadtree in face coordinates, into pieces each wholly in view (the hull of the camera
//! position and the piece meets no solid's interior, an exact test,
//! [`planner_core::visibility::hull_meets_interior`]) or wholly hidden by one solid
//! ([`planner_core::visibility::hidden_by`]); only the pieces in view enter the union. A
//! piece still undecided at [`SIGHT_DEPTH`] halvings (a sliver along a shadow's edge,
//! 1/256 of the footprint's side) counts as hidden: the judge never counts more than the
//! camera saw, and may count a little less along the edge of a shadow.
//!
//! # Safety
//! The path is the straight line between consecutive samples (the samples are the flown
//! states; a simulator that wants the curve between steps judged samples it finer). It is cut
//! into pieces of at most [`PATH_STEP_S`] and every piece is tested with
//! [`Cuboid::segment_intersects`] against every obstacle part and every object of interest,
//! each inflated by the vehicle radius (not the safety margin, which is the planner's own
//! buffer). A collision is one run of consecutive pieces meeting the same solid; the first
//! one's entry time is exact (slab method on the piece). The clearance (distance to the
//! nearest raw solid less the radius) is minimised exactly along each segment.
//!
//! Input, velocity and position bounds are checked at every sample, with
//! [`INPUT_TOLERANCE_N`], [`VELOCITY_TOLERANCE_MPS`] and [`POSITION_TOLERANCE_M`].
//!
//! # Mission
//! The goal step is the time of the first sample inside the closed goal region (grown by
//! [`POSITION_TOLERANCE_M`]) divided by `dT`, rounded. The energy is eq `IFP`,
//! `sum_t ||u_t - u_{t-1}||^2`, over the samples at step instants only (time a multiple of
//! `dT` within [`STEP_INSTANT_TOLERANCE_S`]): the input is held between steps, and the paper's
//! sum is over steps, so samples between steps would add nothing but could only add noise.

use planner_core::camera::Camera;
use planner_core::dynamics::Bounds3;
use planner_core::geometry::{Cuboid, FaceDir, Point};
use planner_core::mission::{Mission, ObjectOfInterest};
use serde::Serialize;

use crate::trajectory::{Sample, Trajectory};

mod coverage;
use coverage::judge_face;

/// Largest angle between a shot's optical axis and a face's inward normal for the shot to
/// count for that face, degrees. Also the largest yaw error reported as a heading mismatch.
pub const CAMERA_AXIS_TOLERANCE_DEG: f64 = 3.0;
/// Slack on `p_d >= Q`, so that a shot placed exactly where `p_d = Q` counts despite rounding.
pub const P_DETECT_TOLERANCE: f64 = 1e-9;
/// A face is searched when its covered fraction is at least `1 - COVERAGE_EPSILON`.
pub const COVERAGE_EPSILON: f64 = 1e-9;
/// Longest piece of path tested for collision at once, seconds.
pub const PATH_STEP_S: f64 = 0.1;
/// Input bound excess tolerated before a sample counts as violating, newtons.
pub const INPUT_TOLERANCE_N: f64 = 1e-6;
/// Velocity bound excess tolerated before a sample counts as violating, m/s.
pub const VELOCITY_TOLERANCE_MPS: f64 = 1e-6;
/// Slack on position tests: the world, the envelope and the goal region, metres.
pub const POSITION_TOLERANCE_M: f64 = 1e-6;
/// How close to a multiple of `dT` a sample time must be to be a step instant, seconds.
pub const STEP_INSTANT_TOLERANCE_S: f64 = 1e-9;

/// Halvings of a footprint, per side, before a piece that is neither wholly in view nor
/// wholly hidden is counted as hidden.
pub const SIGHT_DEPTH: u32 = 8;

/// Most pieces one segment between samples is cut into (a guard against absurd time gaps).
const MAX_PIECES_PER_SEGMENT: usize = 1_000_000;

/// The judge's findings on one flight. Scripts read `all_faces_searched`, `min_p_detect`,
/// `collisions` and `goal_reached_step` from `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// The mission's name.
    pub mission: String,
    /// True when the mission succeeded: all faces searched, no collision, no bound violated,
    /// never outside the world or the envelope, and in the goal at the end. Whether it was
    /// there by `T` is [`GoalVerdict::held_by_deadline`], reported beside it: the rolling
    /// horizon does not promise the paper's `T`, and a late but complete and safe search is
    /// a success to the crew that flies it.
    pub passed: bool,
    /// True when every searched face of every object is searched (vacuously true without
    /// objects).
    pub all_faces_searched: bool,
    /// The lowest `p_d` among the footprints used for coverage, over all faces.
    pub min_p_detect: Option<f64>,
    /// Number of collisions (runs of path inside one inflated solid).
    pub collisions: u32,
    /// The step of the first sample inside the goal region.
    pub goal_reached_step: Option<u32>,
    /// Per object and face: the coverage.
    pub objects: Vec<ObjectVerdict>,
    /// The first collision, if any.
    pub first_collision: Option<Collision>,
    /// The smallest clearance along the path: distance to the nearest obstacle or object less
    /// the vehicle radius, metres (`-radius` when inside one). `None` without solids or
    /// samples.
    pub min_clearance_m: Option<f64>,
    /// When the smallest clearance was reached, seconds.
    pub min_clearance_time_s: Option<f64>,
    /// The mission's safety margin, the clearance the planner keeps, metres.
    pub safety_margin_m: f64,
    /// Time the vehicle spent closer to a solid than the safety margin, seconds (whole
    /// sample intervals whose closest approach is inside it).
    pub inside_margin_s: f64,
    /// Input, velocity and position bounds.
    pub bounds: BoundsVerdict,
    /// The goal region.
    pub goal: GoalVerdict,
    /// Time of the last sample, seconds.
    pub mission_time_s: f64,
    /// Time of the last sample in steps of `dT`, rounded.
    pub mission_steps: u32,
    /// Eq `IFP`: sum of `||u_t - u_{t-1}||^2` over consecutive step instants, N^2.
    pub energy_ifp_n2: f64,
    /// Number of samples.
    pub samples: usize,
    /// Number of samples at which the camera fired.
    pub camera_shots: usize,
    /// Shots whose optical axis, when more than a few degrees from vertical, points more than
    /// [`CAMERA_AXIS_TOLERANCE_DEG`] away from the vehicle's heading (a body-fixed camera
    /// cannot do that). Reported, not used for coverage.
    pub camera_heading_mismatches: u32,
    /// Consecutive samples whose time does not increase.
    pub time_not_increasing: u32,
}

/// The coverage of one object's faces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectVerdict {
    /// The object's name.
    pub name: String,
    /// Its required detection probability `Q`.
    pub q: f64,
    /// True when all its searched faces are searched.
    pub searched: bool,
    /// One entry per searched face, in the mission's order.
    pub faces: Vec<FaceVerdict>,
}

/// The coverage of one face.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaceVerdict {
    /// Which face.
    pub face: FaceDir,
    /// Fraction of the face area inside the union of the counted footprints, exact.
    pub covered_fraction: f64,
    /// Face area outside every counted footprint, square metres.
    pub uncovered_area_m2: f64,
    /// True when `covered_fraction >= 1 - COVERAGE_EPSILON`.
    pub searched: bool,
    /// Shots that count for this face and see some of it (line of sight).
    pub shots_used: u32,
    /// The lowest `p_d` among the used shots.
    pub min_p_detect: Option<f64>,
    /// The centre of the largest uncovered strip piece, a point on the face (world frame).
    pub largest_gap_m: Option<[f64; 3]>,
}

/// What a collision hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SolidKind {
    /// An obstacle of the mission.
    Obstacle,
    /// An object of interest.
    Object,
}

/// A collision: the path entered an obstacle or object inflated by the vehicle radius.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Collision {
    /// When the path entered, seconds (linear interpolation between samples).
    pub time_s: f64,
    /// Where, metres.
    pub position_m: [f64; 3],
    /// Obstacle or object.
    pub kind: SolidKind,
    /// Its name in the mission.
    pub name: String,
    /// The part of the obstacle (0 for an object).
    pub part: usize,
}

/// Input, velocity and position bounds over all samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundsVerdict {
    /// Largest excess of an input component over its bounds, newtons (0 when within).
    pub max_input_excess_n: f64,
    /// Samples whose input exceeds the bounds by more than [`INPUT_TOLERANCE_N`].
    pub input_violations: u32,
    /// Largest excess of a velocity component over its bounds, m/s (0 when within).
    pub max_velocity_excess_mps: f64,
    /// Samples whose velocity exceeds the bounds by more than [`VELOCITY_TOLERANCE_MPS`].
    pub velocity_violations: u32,
    /// Samples outside the world box.
    pub outside_world: u32,
    /// Samples outside the envelope (the world less the vehicle radius, below the ceiling).
    pub outside_envelope: u32,
    /// Samples with a NaN or infinite time, position, velocity or input.
    pub non_finite: u32,
}

impl BoundsVerdict {
    /// True when no bound is violated.
    pub fn ok(&self) -> bool {
        self.input_violations == 0
            && self.velocity_violations == 0
            && self.outside_world == 0
            && self.outside_envelope == 0
            && self.non_finite == 0
    }
}

/// The goal region (eqs G_1..G_3).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoalVerdict {
    /// Time of the first sample inside the region, seconds.
    pub reached_time_s: Option<f64>,
    /// That time in steps, rounded.
    pub reached_step: Option<u32>,
    /// True when some sample inside the region lies at a step in `[tau, T]` (eq G_3).
    pub in_window: bool,
    /// `tau`, the first step the goal may be reached at.
    pub earliest_step: u16,
    /// `T`, the last.
    pub latest_step: u16,
    /// True when the last sample is inside the region.
    pub inside_at_end: bool,
    /// The step from which every later sample is inside the region.
    pub held_from_step: Option<u32>,
    /// True when the vehicle is in the region from a step no later than `T` to the end:
    /// the product's reading of eq G_3 (reach the goal after the search and hold there;
    /// G_3 alone would let a flight touch the goal early and leave, docs/design.md §3).
    pub held_by_deadline: bool,
}

/// The coverage of every face of `mission`'s objects by the camera shots among `samples`,
/// in any order and from any number of vehicles (a fleet's union of pictures).
pub fn judge_coverage(mission: &Mission, samples: &[Sample]) -> Vec<ObjectVerdict> {
    mission
        .objects
        .iter()
        .map(|o| judge_object(&mission.camera, o, samples, mission.sight_solids()))
        .collect()
}

/// Judges `trajectory` flown on `mission`.
pub fn judge(mission: &Mission, trajectory: &Trajectory) -> Verdict {
    let samples = &trajectory.samples;
    let dt = mission.dynamics.dt_s;
    let step_of = |t: f64| (t / dt).round().max(0.0) as u32;

    let objects = judge_coverage(mission, samples);
    let all_faces_searched = objects.iter().all(|o| o.searched);
    let min_p_detect = objects
        .iter()
        .flat_map(|o| o.faces.iter().filter_map(|f| f.min_p_detect))
        .reduce(f64::min);

    let path = judge_path(mission, samples);
    let bounds = judge_bounds(mission, samples);
    let goal = judge_goal(mission, samples);

    let energy_ifp_n2 = samples
        .iter()
        .filter(|s| {
            let k = (s.time_s / dt).round();
            (s.time_s - k * dt).abs() <= STEP_INSTANT_TOLERANCE_S
        })
        .fold((None::<(u32, Point)>, 0.0), |(prev, sum), s| {
            let step = step_of(s.time_s);
            match prev {
                Some((k, _)) if k == step => (prev, sum),
                Some((_, u)) => (
                    Some((step, s.input())),
                    sum + (s.input() - u).norm_squared(),
                ),
                None => (Some((step, s.input())), sum),
            }
        })
        .1;

    let tolerance = CAMERA_AXIS_TOLERANCE_DEG.to_radians();
    let camera_heading_mismatches = samples
        .iter()
        .filter_map(|s| s.camera.map(|c| (s.heading_rad, c)))
        .filter(|(heading, shot)| {
            let axis = shot.axis();
            let norm = axis.norm();
            let tilted = axis.xy().norm() > norm * tolerance.sin();
            tilted
                && shot
                    .yaw_rad()
                    .is_some_and(|yaw| angle_between(yaw, *heading) > tolerance)
        })
        .count() as u32;

    let time_not_increasing = samples
        .windows(2)
        .filter(|w| w[1].time_s.partial_cmp(&w[0].time_s) != Some(std::cmp::Ordering::Greater))
        .count() as u32;

    let mission_time_s = samples.last().map_or(0.0, |s| s.time_s);
    let passed = all_faces_searched
        && path.collisions == 0
        && bounds.ok()
        && goal.inside_at_end
        && time_not_increasing == 0;

    Verdict {
        mission: mission.name().to_owned(),
        passed,
        all_faces_searched,
        min_p_detect,
        collisions: path.collisions,
        goal_reached_step: goal.reached_step,
        objects,
        first_collision: path.first,
        min_clearance_m: path.min_clearance.map(|(c, _)| c),
        min_clearance_time_s: path.min_clearance.map(|(_, t)| t),
        safety_margin_m: mission.safety_margin_m,
        inside_margin_s: path.inside_margin_s,
        bounds,
        goal,
        mission_time_s,
        mission_steps: step_of(mission_time_s),
        energy_ifp_n2,
        samples: samples.len(),
        camera_shots: samples.iter().filter(|s| s.camera.is_some()).count(),
        camera_heading_mismatches,
        time_not_increasing,
    }
}

/// The absolute difference of two angles, in `[0, pi]`.
fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

fn judge_object(
    camera: &Camera,
    object: &ObjectOfInterest,
    samples: &[Sample],
    solids: &[Cuboid],
) -> ObjectVerdict {
    let faces: Vec<FaceVerdict> = object
        .faces
        .iter()
        .map(|&dir| judge_face(camera, &object.cuboid.face(dir), object.q, samples, solids))
        .collect();
    ObjectVerdict {
        name: object.label().to_string(),
        q: object.q,
        searched: faces.iter().all(|f| f.searched),
        faces,
    }
}

/// An obstacle part or an object, raw and inflated by the vehicle radius.
struct Solid<'a> {
    kind: SolidKind,
    name: &'a str,
    part: usize,
    raw: Cuboid,
    inflated: Cuboid,
}

struct PathVerdict {
    collisions: u32,
    first: Option<Collision>,
    min_clearance: Option<(f64, f64)>,
    inside_margin_s: f64,
}

fn solids(mission: &Mission) -> Vec<Solid<'_>> {
    let radius = mission.radius_m;
    let obstacles = mission.obstacles.iter().map(|o| (SolidKind::Obstacle, o));
    let objects = mission.object_shapes.iter().map(|o| (SolidKind::Object, o));
    obstacles
        .chain(objects)
        .flat_map(|(kind, o)| {
            o.shape
                .parts
                .iter()
                .enumerate()
                .map(move |(part, c)| Solid {
                    kind,
                    name: o.name.as_str(),
                    part,
                    raw: *c,
                    inflated: c.inflated(radius),
                })
        })
        .collect()
}

fn judge_path(mission: &Mission, samples: &[Sample]) -> PathVerdict {
    let solids = solids(mission);
    let mut verdict = PathVerdict {
        collisions: 0,
        first: None,
        min_clearance: None,
        inside_margin_s: 0.0,
    };
    let mut in_contact = vec![false; solids.len()];
    // Consecutive pairs; a single sample is judged as a segment of zero length.
    let segments: Vec<(&Sample, &Sample)> = match samples {
        [] => Vec::new(),
        [only] => vec![(only, only)],
        _ => samples.windows(2).map(|w| (&w[0], &w[1])).collect(),
    };
    for (s0, s1) in segments {
        let (a, b) = (s0.position(), s1.position());
        let (t0, t1) = (s0.time_s, s1.time_s);
        let span = t1 - t0;
        let pieces = if span > PATH_STEP_S {
            ((span / PATH_STEP_S - 1e-9).ceil() as usize).clamp(1, MAX_PIECES_PER_SEGMENT)
        } else {
            1
        };
        let at = |f: f64| (a + (b - a) * f, t0 + span * f);
        for k in 0..pieces {
            let (pa, ta) = at(k as f64 / pieces as f64);
            let (pb, tb) = at((k + 1) as f64 / pieces as f64);
            for (solid, contact) in solids.iter().zip(in_contact.iter_mut()) {
                let hit = solid.inflated.segment_intersects(&pa, &pb);
                if hit && !*contact {
                    verdict.collisions += 1;
                    if verdict.first.is_none() {
                        let f = solid.inflated.segment_entry(&pa, &pb);
                        let p = pa + (pb - pa) * f;
                        verdict.first = Some(Collision {
                            time_s: ta + (tb - ta) * f,
                            position_m: [p.x, p.y, p.z],
                            kind: solid.kind,
                            name: solid.name.to_owned(),
                            part: solid.part,
                        });
                    }
                }
                *contact = hit;
            }
        }
        let mut inside_margin = false;
        for solid in &solids {
            let (f, distance) = closest_approach(&solid.raw, &a, &b);
            let clearance = distance - mission.radius_m;
            if verdict.min_clearance.is_none_or(|(c, _)| clearance < c) {
                verdict.min_clearance = Some((clearance, t0 + span * f));
            }
            inside_margin |= clearance < mission.safety_margin_m;
        }
        if inside_margin {
            verdict.inside_margin_s += span;
        }
    }
    verdict
}

/// The fraction along `a -> b` closest to the cuboid, and the distance there. The distance
/// to a convex set is convex along a line, so a golden-section search finds the minimum.
fn closest_approach(c: &Cuboid, a: &Point, b: &Point) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let dist = |f: f64| c.distance(&(a + (b - a) * f));
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    if a != b {
        let mut x1 = hi - INV_PHI * (hi - lo);
        let mut x2 = lo + INV_PHI * (hi - lo);
        let (mut f1, mut f2) = (dist(x1), dist(x2));
        for _ in 0..60 {
            if f1 <= f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - INV_PHI * (hi - lo);
                f1 = dist(x1);
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + INV_PHI * (hi - lo);
                f2 = dist(x2);
            }
        }
    }
    let mid = (lo + hi) / 2.0;
    [(0.0, dist(0.0)), (1.0, dist(1.0)), (mid, dist(mid))]
        .into_iter()
        .fold(
            (0.0, f64::INFINITY),
            |best, x| if x.1 < best.1 { x } else { best },
        )
}

/// The largest excess of `v` over `bounds` (0 when within; infinite when not finite).
fn excess(bounds: &Bounds3, v: &Point) -> f64 {
    if !v.iter().all(|c| c.is_finite()) {
        return f64::INFINITY;
    }
    (0..3)
        .map(|i| (v[i] - bounds.max[i]).max(bounds.min[i] - v[i]))
        .fold(0.0, f64::max)
}

fn judge_bounds(mission: &Mission, samples: &[Sample]) -> BoundsVerdict {
    let world = mission.world.inflated(POSITION_TOLERANCE_M);
    let envelope = mission.envelope.inflated(POSITION_TOLERANCE_M);
    let mut v = BoundsVerdict {
        max_input_excess_n: 0.0,
        input_violations: 0,
        max_velocity_excess_mps: 0.0,
        velocity_violations: 0,
        outside_world: 0,
        outside_envelope: 0,
        non_finite: 0,
    };
    for s in samples {
        let finite = s.time_s.is_finite()
            && [s.position(), s.velocity(), s.input()]
                .iter()
                .all(|x| x.iter().all(|c| c.is_finite()));
        v.non_finite += u32::from(!finite);
        let input = excess(&mission.dynamics.input_n, &s.input());
        v.max_input_excess_n = v.max_input_excess_n.max(input);
        v.input_violations += u32::from(input > INPUT_TOLERANCE_N);
        let velocity = excess(&mission.dynamics.velocity_mps, &s.velocity());
        v.max_velocity_excess_mps = v.max_velocity_excess_mps.max(velocity);
        v.velocity_violations += u32::from(velocity > VELOCITY_TOLERANCE_MPS);
        let p = s.position();
        v.outside_world += u32::from(!world.contains_closed(&p));
        v.outside_envelope += u32::from(!envelope.contains_closed(&p));
    }
    v
}

fn judge_goal(mission: &Mission, samples: &[Sample]) -> GoalVerdict {
    let goal = &mission.goal;
    let region = goal.region.inflated(POSITION_TOLERANCE_M);
    let dt = mission.dynamics.dt_s;
    let step_of = |t: f64| (t / dt).round().max(0.0) as u32;
    let inside = |s: &Sample| region.contains_closed(&s.position());
    let first = samples.iter().find(|s| inside(s));
    let window = u32::from(goal.earliest_step)..=u32::from(goal.latest_step);
    let in_window = samples
        .iter()
        .any(|s| inside(s) && window.contains(&step_of(s.time_s)));
    let inside_at_end = samples.last().is_some_and(inside);
    let held_from_step = inside_at_end.then(|| {
        let outside_after = samples.iter().rposition(|s| !inside(s));
        let from = outside_after.map_or(0, |i| i + 1);
        step_of(samples[from].time_s)
    });
    GoalVerdict {
        reached_time_s: first.map(|s| s.time_s),
        reached_step: first.map(|s| step_of(s.time_s)),
        in_window,
        earliest_step: goal.earliest_step,
        latest_step: goal.latest_step,
        inside_at_end,
        held_from_step,
        held_by_deadline: held_from_step.is_some_and(|s| s <= u32::from(goal.latest_step)),
    }
}
