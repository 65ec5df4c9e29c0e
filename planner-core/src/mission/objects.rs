//! The checks of each object of interest at load: its fields, that a zone meets its `Q` with
//! every cell in view (docs/design.md §13), and that the regions of that zone are reachable
//! from the start (§14). A refusal here names one face, which a partial search leaves out
//! (§17).

use core::fmt::Write;

use heapless::Vec;

use super::checks::{cuboid, finite};
use super::spec::{Name, ObjectSpec};
use super::{FieldPath, MissionError, ObjectOfInterest, Obstacle, Problem};
use crate::free_space::Reach;
use crate::geometry::{Compound, Cuboid, FaceDir};
use crate::limits::{MAX_FACES, MAX_OBJECTS, MAX_OBSTACLE_PARTS};
use crate::surface;
use crate::zones::{ZoneBuilder, ZoneError, ZoneIndex, ZoneSpec};

/// Object `i` as written: its shape, solid as an obstacle is, and the pieces of its
/// searched surface ([`crate::surface`], docs/design.md §18).
pub(super) fn validate_object(
    i: usize,
    o: &ObjectSpec,
    world: &Cuboid,
) -> Result<(Obstacle, Vec<ObjectOfInterest, MAX_OBJECTS>), MissionError> {
    let single = o.parts.is_empty();
    let problem = match (o.min.is_some(), o.max.is_some()) {
        (true, true) if single => None,
        (false, false) if !single => None,
        _ if single => Some(Problem::NoShape),
        _ => Some(Problem::ShapeTwice),
    };
    if let Some(problem) = problem {
        return Err(MissionError::at(format_args!("objects[{i}]"), problem));
    }
    let mut parts: Vec<Cuboid, MAX_OBSTACLE_PARTS> = Vec::new();
    for (j, part) in o.boxes().iter().enumerate() {
        let mut field = FieldPath::new();
        // A path longer than the buffer is cut, as `MissionError::at` cuts it.
        let _ = if single {
            write!(field, "objects[{i}]")
        } else {
            write!(field, "objects[{i}].parts[{j}]")
        };
        let c = cuboid(&field, part)?;
        if !world.encloses(&c) {
            return Err(MissionError::at(&field, Problem::OutsideWorld));
        }
        // Cannot fail: `parts` has the capacity of `o.boxes()`.
        let _ = parts.push(c);
    }
    if o.faces.is_empty() {
        return Err(MissionError::at(
            format_args!("objects[{i}].faces"),
            Problem::Empty,
        ));
    }
    for (k, face) in o.faces.iter().enumerate() {
        if o.faces[..k].contains(face) {
            return Err(MissionError::at(
                format_args!("objects[{i}].faces"),
                Problem::DuplicateFace(*face),
            ));
        }
    }
    let q = finite(format_args!("objects[{i}].q"), o.q)?;
    if !(q > 0.0 && q <= 1.0) {
        return Err(MissionError::at(
            format_args!("objects[{i}].q"),
            Problem::OutOfRangeAbove {
                value: q,
                min: 0.0,
                max: 1.0,
            },
        ));
    }
    let pieces = surface::pieces(&parts, &o.faces).map_err(|full| {
        MissionError::at(
            format_args!("objects[{i}].parts"),
            Problem::Capacity {
                limit: full.limit,
                max: full.max,
            },
        )
    })?;
    if pieces.is_empty() {
        return Err(MissionError::at(
            format_args!("objects[{i}].faces"),
            Problem::NothingExposed,
        ));
    }
    let numbered = pieces.len() > 1;
    let objects = pieces
        .into_iter()
        .zip(1u8..)
        .map(|(p, k)| ObjectOfInterest {
            name: o.name.clone(),
            piece: if numbered { k } else { 0 },
            cuboid: p.cuboid,
            faces: p.faces,
            q,
        })
        .collect();
    let shape = Obstacle {
        name: o.name.clone(),
        shape: Compound { parts },
    };
    Ok((shape, objects))
}

/// Refuses object `i` unless one of its zones that guarantees its `Q` (with every cell in
/// view) has every cell's region within `reach` of the start; names the first cell whose
/// region is not, in the nearest such zone, and the solid that fills its region if one does
/// (`inflated`: the inflated solids and their names).
pub(super) fn check_reach(
    i: usize,
    o: &ObjectOfInterest,
    in_file: &[FaceDir],
    builder: &ZoneBuilder<'_>,
    zone_specs: &[ZoneSpec],
    reach: &Reach,
    inflated: (&[Cuboid], &[Name]),
) -> Result<(), MissionError> {
    let mut first_cut_off = None;
    for (k, spec) in zone_specs.iter().enumerate() {
        let zone = builder
            .zone(ZoneIndex(k as u8), spec)
            .map_err(|e| zone_error(format_args!("objects[{i}]"), e))?;
        if !zone.meets_q {
            continue;
        }
        let cut_off = zone
            .cubes
            .iter()
            .find(|c| !c.interior.is_some_and(|r| reach.reaches(&r)));
        match cut_off {
            None => return Ok(()),
            Some(c) => {
                first_cut_off.get_or_insert((k, *c));
            }
        }
    }
    // `check_zones` ran first: some zone meets Q, so one was cut off.
    let Some((k, c)) = first_cut_off else {
        return Ok(());
    };
    let zone = u8::try_from(k + 1).unwrap_or(u8::MAX);
    // A region with no free point is filled by solids; name the one that meets it first.
    let (solids, names) = inflated;
    let filled_by = c
        .interior
        .filter(|r| r.free_point(solids).is_none())
        .and_then(|r| solids.iter().position(|s| s.intersection(&r).is_some()));
    let problem = match filled_by {
        Some(b) => Problem::CellRegionFilled {
            face: c.face,
            cell: c.cell,
            zone,
            blocker: names.get(b).cloned().unwrap_or_default(),
        },
        None => Problem::CellUnreachable {
            face: c.face,
            cell: c.cell,
            zone,
        },
    };
    Err(face_error(i, o.label(), in_file, c.face, problem))
}

/// Refuses object `i` unless one of its zones guarantees its `Q` over all its faces with
/// every cell in view; `names` are those of `builder.solids`.
pub(super) fn check_zones(
    i: usize,
    o: &ObjectOfInterest,
    in_file: &[FaceDir],
    builder: &ZoneBuilder<'_>,
    zone_specs: &[ZoneSpec],
    names: &[Name],
) -> Result<(), MissionError> {
    // The best guarantee of any zone over `faces`, one zone at a time: a zone is large, and
    // only its guarantee is kept.
    let best_over = |faces: &[FaceDir], solids: &[Cuboid]| -> Result<(f64, bool), MissionError> {
        let builder = ZoneBuilder {
            faces,
            solids,
            ..*builder
        };
        let (mut best, mut met) = (0.0_f64, false);
        for (k, spec) in zone_specs.iter().enumerate() {
            let zone = builder
                .zone(ZoneIndex(k as u8), spec)
                .map_err(|e| zone_error(format_args!("objects[{i}]"), e))?;
            met |= zone.meets_q;
            best = best.max(zone.p_guaranteed);
        }
        Ok((best, met))
    };
    let solids = builder.solids;
    let (best, met) = best_over(&o.faces, solids)?;
    if met {
        return Ok(());
    }
    // A zone that would meet Q but for line of sight: name the first cell it hides.
    let (_, met_in_the_open) = best_over(&o.faces, &[])?;
    if met_in_the_open {
        let open = ZoneBuilder {
            solids: &[],
            ..*builder
        };
        let hidden = zone_specs.iter().enumerate().find_map(|(k, spec)| {
            let meets = open.zone(ZoneIndex(k as u8), spec).is_ok_and(|z| z.meets_q);
            meets
                .then(|| builder.hidden_cell(spec).map(|h| (k, h)))
                .flatten()
        });
        if let Some((k, h)) = hidden {
            return Err(face_error(
                i,
                o.label(),
                in_file,
                h.face,
                Problem::CellHidden {
                    face: h.face,
                    cell: h.cell,
                    zone: u8::try_from(k + 1).unwrap_or(u8::MAX),
                    blocker: names.get(h.blocker).cloned().unwrap_or_default(),
                },
            ));
        }
    }
    // Name the face that holds the guarantee down, and what the others reach without it.
    let mut face = (FaceDir::Top, f64::INFINITY);
    for &f in &o.faces {
        let (p, _) = best_over(&[f], solids)?;
        if p < face.1 {
            face = (f, p);
        }
    }
    let others: Vec<FaceDir, MAX_FACES> =
        o.faces.iter().copied().filter(|&f| f != face.0).collect();
    let others_best = if others.is_empty() {
        None
    } else {
        Some(best_over(&others, solids)?.0)
    };
    Err(MissionError::at(
        format_args!("objects[{i}].q"),
        Problem::NoZoneMeetsQ {
            q: o.q,
            best,
            face: face.0,
            face_best: face.1,
            others_best,
        },
    ))
}

pub(super) fn zone_error(field: impl core::fmt::Display, e: ZoneError) -> MissionError {
    match e {
        ZoneError::Capacity { limit, max } => {
            MissionError::at(field, Problem::Capacity { limit, max })
        }
    }
}

/// `problem` of `face` of object `i` of the file, `label` (its name, or the label of one
/// piece of it), which lists the faces `in_file`: the field names the face by its index in
/// that list, as the file counts it.
pub(super) fn face_error(
    i: usize,
    label: impl core::fmt::Display,
    in_file: &[FaceDir],
    face: FaceDir,
    problem: Problem,
) -> MissionError {
    let k = in_file.iter().position(|&f| f == face).unwrap_or(0);
    MissionError::at(format_args!("objects[{i}] `{label}` faces[{k}]"), problem)
}
