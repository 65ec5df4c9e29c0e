//! Missions are uploaded as postcard bytes: the round trip is exact and bad bytes are refused.

use planner_core::limits::MAX_MISSION_BYTES;
use planner_core::mission::{Mission, Problem, UploadError};

/// Mission files that show a refusal at load: each must be refused, and is not uploaded.
const REFUSED_AT_LOAD: &[&str] = &["own-walled-face.toml"];

fn all_missions() -> Vec<Mission> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../missions");
    let mut out: Vec<Mission> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|path| {
            let name = path.file_name().unwrap().to_str().unwrap().to_owned();
            let loaded = Mission::load(&path);
            if REFUSED_AT_LOAD.contains(&name.as_str()) {
                assert!(loaded.is_err(), "{name} is accepted");
                None
            } else {
                Some(loaded.unwrap_or_else(|e| panic!("{name}: {e}")))
            }
        })
        .collect();
    assert!(out.len() >= 10);
    out.sort_by(|a, b| a.name().cmp(b.name()));
    out
}

#[test]
fn postcard_round_trip_equals_the_original() {
    for mission in all_missions() {
        let mut buf = [0u8; MAX_MISSION_BYTES];
        let bytes = mission.encode(&mut buf).unwrap();
        let back = Mission::decode(bytes).unwrap();
        assert_eq!(back, mission, "{}", mission.name());
    }
}

#[test]
fn malformed_uploads_are_refused_with_a_reason() {
    let mission = &all_missions()[0];
    let mut buf = [0u8; MAX_MISSION_BYTES];
    let bytes = mission.encode(&mut buf).unwrap().to_vec();
    // Cut short: a decode error, not a panic.
    assert!(matches!(
        Mission::decode(&bytes[..bytes.len() / 2]),
        Err(UploadError::Decode(_))
    ));
    assert!(matches!(Mission::decode(&[]), Err(UploadError::Decode(_))));
    // A well-formed upload of an invalid mission is refused by the same validation as a file.
    let mut spec = mission.spec().clone();
    spec.vehicle.mass_kg = -3.0;
    let mut buf2 = [0u8; MAX_MISSION_BYTES];
    let invalid = postcard::to_slice(&spec, &mut buf2).unwrap();
    match Mission::decode(invalid) {
        Err(UploadError::Invalid(e)) => {
            assert_eq!(e.field.as_str(), "vehicle.mass_kg");
            assert_eq!(e.problem, Problem::NotPositive(-3.0));
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    // Too small a buffer is an error too.
    let mut tiny = [0u8; 8];
    assert!(mission.encode(&mut tiny).is_err());
}

#[test]
fn a_mission_at_every_capacity_fits_an_upload() {
    use planner_core::geometry::FaceDir;
    use planner_core::limits::{
        MAX_FACES, MAX_NAME_BYTES, MAX_OBJECTS, MAX_OBSTACLES, MAX_OBSTACLE_BOXES,
        MAX_OBSTACLE_PARTS, MAX_ZONES,
    };
    use planner_core::mission::{BoxSpec, Name, ObstacleSpec};
    // A mission with a table of zones, to fill to MAX_ZONES.
    let missions = all_missions();
    let mission = missions
        .iter()
        .find(|m| m.spec().camera.zones.is_some())
        .unwrap();
    let mut spec = mission.spec().clone();
    let long = |c: char| {
        let mut n = Name::new();
        (0..MAX_NAME_BYTES).for_each(|_| n.push(c).unwrap());
        n
    };
    spec.name = long('m');
    let mut object = mission.spec().objects[0].clone();
    object.name = long('o');
    object.faces.clear();
    for face in [
        FaceDir::North,
        FaceDir::South,
        FaceDir::East,
        FaceDir::West,
        FaceDir::Top,
        FaceDir::Bottom,
    ] {
        object.faces.push(face).unwrap();
    }
    assert_eq!(object.faces.len(), MAX_FACES);
    // Written as parts, every one of its MAX_OBSTACLE_PARTS: the most bytes an object can
    // spend (validation would refuse more than MAX_OBJECT_BOXES in all; the wire does not).
    let (min, max) = (object.min.take().unwrap(), object.max.take().unwrap());
    (0..MAX_OBSTACLE_PARTS).for_each(|_| object.parts.push(BoxSpec { min, max }).unwrap());
    spec.objects.clear();
    (0..MAX_OBJECTS).for_each(|_| spec.objects.push(object.clone()).unwrap());
    let zones = spec.camera.zones.as_mut().unwrap();
    let zone = zones[0];
    zones.clear();
    (0..MAX_ZONES).for_each(|_| zones.push(zone).unwrap());
    // One part per obstacle spends the most bytes on names: the boxes are the same either way.
    spec.obstacles.clear();
    let part = BoxSpec {
        min: [0.1; 3],
        max: [0.2; 3],
    };
    for _ in 0..MAX_OBSTACLES.min(MAX_OBSTACLE_BOXES) {
        let mut parts = heapless::Vec::new();
        parts.push(part).unwrap();
        spec.obstacles
            .push(ObstacleSpec {
                name: long('x'),
                parts,
            })
            .unwrap();
    }
    let mut buf = [0u8; MAX_MISSION_BYTES];
    let bytes = postcard::to_slice(&spec, &mut buf).expect("the largest mission fits an upload");
    // The capacities are filled: well over the old limit of 4 kB.
    assert!(bytes.len() > 6000, "{} bytes", bytes.len());
    println!("the largest mission: {} bytes", bytes.len());
}
