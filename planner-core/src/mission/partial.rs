//! Partial search (docs/design.md §17): a mission whose spec sets `partial_search` leaves
//! out each face that cannot be searched, and keeps why, instead of being refused whole.

use heapless::Vec;

use super::objects::face_error;
use super::spec::{MissionSpec, Name};
use super::{Mission, MissionError, Problem};
use crate::geometry::FaceDir;

/// A face a partial search left out, and why it cannot be searched.
#[derive(Debug, Clone, PartialEq)]
pub struct Unsearchable {
    /// The object of interest.
    pub object: Name,
    /// Its face.
    pub face: FaceDir,
    /// What refused it: the error a mission that is not a partial search gets.
    pub reason: MissionError,
}

impl Mission {
    /// Validates `spec`: the one place a mission is checked.
    ///
    /// With `partial_search`, a refusal of one face by the object checks (the face is
    /// hidden from every zone, no zone meets `Q` with it, or one of its cells cannot be
    /// reached) leaves that face out and the mission is checked again, until it passes.
    /// An object with no face left stays as an obstacle. Refused still: a mission with no
    /// face left to search, or more than [`crate::limits::MAX_LEFT_OUT`] left out. The
    /// mission keeps `spec` whole, so an upload of it is reduced the same way on board.
    pub fn new(spec: MissionSpec) -> Result<Self, MissionError> {
        if !spec.partial_search {
            return Self::validated(spec, &mut None);
        }
        let mut reduced = spec.clone();
        let mut left_out = Vec::new();
        loop {
            let mut refused = None;
            let error = match Self::validated(reduced.clone(), &mut refused) {
                Ok(mut mission) => {
                    mission.spec = spec;
                    mission.unsearchable = left_out;
                    return Ok(mission);
                }
                Err(error) => error,
            };
            let (Some(i), Some(face)) = (refused, face_of(&error.problem)) else {
                return Err(error);
            };
            let object = reduced.objects[i].name.clone();
            let reason = in_the_file(&spec, &object, face, &error);
            if left_out.is_full() || !leave_out(&mut reduced, i, face) {
                return Err(reason);
            }
            let _ = left_out.push(Unsearchable {
                object,
                face,
                reason,
            });
        }
    }
}

/// `error` of the face `face` of `object`, its field counted in `spec` as written: the
/// checks ran on a spec with faces, and maybe objects, already left out.
fn in_the_file(
    spec: &MissionSpec,
    object: &Name,
    face: FaceDir,
    error: &MissionError,
) -> MissionError {
    let Some(i) = spec.objects.iter().position(|o| &o.name == object) else {
        return error.clone();
    };
    let problem = error.problem.clone();
    match problem {
        Problem::NoZoneMeetsQ { .. } => MissionError::at(format_args!("objects[{i}].q"), problem),
        _ => face_error(i, object, &spec.objects[i].faces, face, problem),
    }
}

/// The face a refusal of an object's face check names.
fn face_of(problem: &Problem) -> Option<FaceDir> {
    match problem {
        Problem::CellHidden { face, .. }
        | Problem::CellUnreachable { face, .. }
        | Problem::CellRegionFilled { face, .. }
        | Problem::NoZoneMeetsQ { face, .. } => Some(*face),
        _ => None,
    }
}

/// Takes `face` off object `i` of `spec`; an object with no face left becomes an obstacle
/// of one part. False when nothing would be left to search, or the obstacles are full.
fn leave_out(spec: &mut MissionSpec, i: usize, face: FaceDir) -> bool {
    let object = &mut spec.objects[i];
    object.faces.retain(|&f| f != face);
    if !object.faces.is_empty() {
        return true;
    }
    let object = spec.objects.remove(i);
    !spec.objects.is_empty() && spec.obstacles.push(object.as_obstacle()).is_ok()
}
