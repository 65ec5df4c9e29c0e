//! Partial search (docs/design.md §17): each face a full search refuses is left out with
//! the full search's reason, an object with no face left stays as an obstacle, the rest is
//! the mission a person would write without those faces, and an upload is reduced the same
//! way on board.

use planner_core::geometry::FaceDir;
use planner_core::mission::{Mission, MissionSpec};

const PARTIAL: &str = include_str!("../../missions/own-partial-search.toml");

fn mission() -> Mission {
    Mission::from_toml_str(PARTIAL).expect("a partial search is accepted")
}

/// `spec` as a full search of `object`'s `faces` alone (the other objects taken out).
fn full_search_of(spec: &MissionSpec, object: &str, faces: &[FaceDir]) -> MissionSpec {
    let mut spec = spec.clone();
    spec.partial_search = false;
    spec.objects.retain(|o| o.name.as_str() == object);
    spec.objects[0].faces = faces.iter().copied().collect();
    spec
}

#[test]
fn each_face_a_full_search_refuses_is_left_out_with_its_reason() {
    let mission = mission();
    let left_out: Vec<(&str, FaceDir)> = mission
        .unsearchable
        .iter()
        .map(|u| (u.object.as_str(), u.face))
        .collect();
    use FaceDir::*;
    assert_eq!(
        left_out,
        [
            ("warehouse", East),
            ("kiosk", North),
            ("kiosk", South),
            ("kiosk", East),
            ("kiosk", West)
        ]
    );
    // The whole mission searched in full is refused with the first of them, as it is.
    let mut full = mission.spec().clone();
    full.partial_search = false;
    assert_eq!(
        Mission::new(full).unwrap_err(),
        mission.unsearchable[0].reason
    );
    // Each face on its own, in a full search of its object alone, is refused for the same
    // reason, and its field names it as the file does.
    for u in &mission.unsearchable {
        let alone = full_search_of(mission.spec(), &u.object, &[u.face]);
        let refused = Mission::new(alone).expect_err("a face that cannot be searched");
        assert_eq!(
            refused.problem, u.reason.problem,
            "{} {:?}",
            u.object, u.face
        );
        let i = mission
            .spec()
            .objects
            .iter()
            .position(|o| o.name == u.object)
            .unwrap();
        let k = mission.spec().objects[i]
            .faces
            .iter()
            .position(|&f| f == u.face)
            .unwrap();
        let field = format!("objects[{i}] `{}` faces[{k}]", u.object);
        assert_eq!(u.reason.field.as_str(), field);
    }
}

#[test]
fn what_is_left_is_the_mission_written_without_those_faces() {
    let mission = mission();
    // Written by hand: the warehouse's three walls in view, the kiosk an obstacle.
    let by_hand = PARTIAL
        .replacen("partial_search = true\n", "", 1)
        .replacen(
            "faces = [\"north\", \"south\", \"east\", \"west\"]\nq = 0.8",
            "faces = [\"north\", \"south\", \"west\"]\nq = 0.8",
            1,
        )
        .replacen(
            "[[objects]]\nname = \"kiosk\"\nmin = [160.0, 150.0, 0.0]\nmax = [166.0, 156.0, 4.0]\n\
             faces = [\"north\", \"south\", \"east\", \"west\"]\nq = 0.7\n",
            "",
            1,
        )
        + "\n[[obstacles]]\nname = \"kiosk\"\nparts = [{ min = [160.0, 150.0, 0.0], max = [166.0, 156.0, 4.0] }]\n";
    let by_hand = Mission::from_toml_str(&by_hand).expect("the reduced mission is accepted");
    assert!(by_hand.unsearchable.is_empty());
    assert_eq!(mission.objects, by_hand.objects);
    assert_eq!(mission.obstacles, by_hand.obstacles);
    assert_eq!(mission.goal, by_hand.goal);
    assert_eq!(mission.goal_cells, by_hand.goal_cells);
}

#[test]
fn an_upload_of_a_partial_search_is_reduced_the_same_way_on_board() {
    let mission = mission();
    let mut buf = vec![0u8; planner_core::limits::MAX_MISSION_BYTES];
    let bytes = mission.encode(&mut buf).unwrap();
    let on_board = Mission::decode(bytes).unwrap();
    assert_eq!(on_board, mission);
    assert_eq!(on_board.unsearchable.len(), 5);
}

#[test]
fn a_partial_search_with_nothing_left_to_search_is_refused_with_the_reason() {
    let mut spec = mission().spec().clone();
    spec.objects.retain(|o| o.name.as_str() == "kiosk");
    let refused = Mission::new(spec.clone()).expect_err("nothing can be searched");
    // The last face tried is the one that left nothing: the kiosk's west face, named as
    // the file counts it.
    assert_eq!(refused.field.as_str(), "objects[0] `kiosk` faces[3]");
    assert!(refused.to_string().contains("west face"), "{refused}");
    // A full search of it is refused too, at its first face.
    spec.partial_search = false;
    assert!(Mission::new(spec)
        .unwrap_err()
        .to_string()
        .contains("north face"));
}
