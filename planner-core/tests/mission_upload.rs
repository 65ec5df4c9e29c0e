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
