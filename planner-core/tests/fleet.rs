//! Fleets (docs/design.md §16): how `[[vehicles]]` is refused, and how the search is shared
//! out, checked against the mission itself and against the exhaustive search.

use std::collections::HashSet;

use planner_core::fleet::{split, split_with, SplitSettings};
use planner_core::mission::Mission;

const TWO: &str = include_str!("../../missions/fleet-two-objects.toml");
const FOUR: &str = include_str!("../../missions/fleet-q09.toml");
const SINGLE: &str = include_str!("../../missions/paper-q09.toml");

/// own-partial-search (docs/design.md §17) flown by two vehicles.
fn partial_fleet() -> String {
    edit(
        include_str!("../../missions/own-partial-search.toml"),
        "[start]\nposition_m = [25.0, 20.0, 2.0]",
        "[[vehicles]]\nname = \"a\"\nposition_m = [25.0, 20.0, 2.0]\n\n\
         [[vehicles]]\nname = \"b\"\nposition_m = [25.0, 40.0, 2.0]",
    )
}

fn refusal(text: &str) -> String {
    match Mission::from_toml_str(text) {
        Ok(_) => panic!("the mission was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn edit(base: &str, from: &str, to: &str) -> String {
    assert!(base.contains(from), "the base file has no `{from}`");
    base.replacen(from, to, 1)
}

#[test]
fn fleets_are_refused_naming_the_field() {
    let uav2 = "name = \"uav2\"\nposition_m = [160.0, 310.0, 10.0]";
    let cases: &[(String, &str)] = &[
        (
            edit(
                TWO,
                "[[vehicles]]",
                "[start]\nposition_m = [100.0, 310.0, 10.0]\n\n[[vehicles]]",
            ),
            "start: give [start] for one vehicle or [[vehicles]] for a fleet, not both",
        ),
        (
            edit(SINGLE, "[start]\nposition_m = [140.0, 310.0, 10.0]", ""),
            "start: missing: give [start]",
        ),
        (
            edit(
                TWO,
                uav2,
                "name = \"uav1\"\nposition_m = [160.0, 310.0, 10.0]",
            ),
            "vehicles[1].name: `uav1` names two vehicles",
        ),
        (
            edit(
                TWO,
                uav2,
                "name = \"uav2\"\nposition_m = [150.0, 310.0, 10.0]",
            ),
            "vehicles[1].position_m: 10 m from `uav1`'s start, closer than separation_m plus \
             the safety margin",
        ),
        (
            edit(
                TWO,
                uav2,
                "name = \"uav2\"\nposition_m = [160.0, 310.0, 200.0]",
            ),
            "vehicles[1].position_m: must lie where the vehicle can be",
        ),
        // The starts 30 m apart, the goal region 20 m wide.
        (
            edit(
                &edit(
                    TWO,
                    uav2,
                    "name = \"uav2\"\nposition_m = [170.0, 310.0, 10.0]",
                ),
                "horizon_steps = 150",
                "horizon_steps = 150\nseparation_m = 15.0",
            ),
            "goal: cannot hold 2 vehicles 20.33 m apart",
        ),
        (
            edit(
                TWO,
                "horizon_steps = 150",
                "horizon_steps = 150\nseparation_m = 0.5",
            ),
            "separation_m: must lie in [1, ",
        ),
    ];
    for (text, expected) in cases {
        let message = refusal(text);
        assert!(message.contains(expected), "`{message}` lacks `{expected}`");
    }
}

#[test]
fn one_vehicle_refuses_a_fleet_and_a_fleet_of_one_is_one_vehicle() {
    let four = Mission::from_toml_str(FOUR).unwrap();
    let e = four.one_vehicle().unwrap_err().to_string();
    assert!(e.starts_with("vehicles: a fleet of 4 vehicles"), "{e}");
    let one = edit(
        TWO,
        "[[vehicles]]\nname = \"uav2\"\nposition_m = [160.0, 310.0, 10.0]",
        "",
    );
    let one = Mission::from_toml_str(&one).unwrap();
    assert!(one.one_vehicle().is_ok());
    assert_eq!(one.fleet[0].name.as_str(), "uav1");
    assert_eq!(one.start, one.fleet[0].start);
}

/// Every face of every object is searched by exactly one vehicle; a share's mission has its
/// vehicle's start, its faces as the only faces searched, every other object as an obstacle,
/// and its own goal cell inside the goal region, the cells the planned separation apart.
#[test]
fn every_face_goes_to_exactly_one_vehicle_and_each_share_is_its_own_mission() {
    let partial = partial_fleet();
    for text in [TWO, FOUR, partial.as_str()] {
        let m = Mission::from_toml_str(text).unwrap();
        assert_eq!(m.unsearchable.is_empty(), text != partial, "{}", m.name());
        let s = split(&m).unwrap();
        assert_eq!(s.shares.len(), m.fleet.len());
        let mut seen = HashSet::new();
        for (share, member) in s.shares.iter().zip(&m.fleet) {
            assert_eq!(share.name, member.name);
            let own = &share.mission;
            assert!(own.one_vehicle().is_ok());
            assert_eq!(own.start, member.start);
            assert!(m.goal.region.encloses(&share.goal) || m.goal.region == share.goal);
            assert_eq!(own.goal.region, share.goal);
            for w in &share.work {
                assert!(seen.insert((w.object, w.face)), "{w:?} shared twice");
            }
            // Its objects are exactly the objects it has work on, with those faces.
            for o in &own.objects {
                let i = m.objects.iter().position(|x| x.name == o.name).unwrap();
                for f in &o.faces {
                    assert!(share.work.iter().any(|w| w.object == i && w.face == *f));
                }
            }
            let searched = own.objects.iter().map(|o| o.faces.len()).sum::<usize>();
            assert_eq!(searched, share.work.len());
            // Every other object is a solid it avoids.
            let others = m
                .objects
                .iter()
                .filter(|o| !own.objects.iter().any(|x| x.name == o.name));
            for o in others {
                assert!(own
                    .obstacles
                    .iter()
                    .any(|x| x.shape.parts.contains(&o.cuboid)));
            }
            // What a partial search left out is neither work nor searched by a share, and an
            // object it left no face of is a solid every share avoids.
            for u in &m.unsearchable {
                assert!(!own
                    .objects
                    .iter()
                    .any(|o| o.name == u.object && o.faces.contains(&u.face)));
                if !m.objects.iter().any(|o| o.name == u.object) {
                    assert!(own.obstacles.iter().any(|x| x.name == u.object));
                }
            }
            assert!(share.estimated_time_s <= s.makespan_s);
        }
        let faces: usize = m.objects.iter().map(|o| o.faces.len()).sum();
        assert_eq!(seen.len(), faces);
        for (i, a) in s.shares.iter().enumerate() {
            for b in &s.shares[i + 1..] {
                // The gap between two boxes along the axis that parts them.
                let gap = (0..3)
                    .map(|k| (b.goal.min[k] - a.goal.max[k]).max(a.goal.min[k] - b.goal.max[k]))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(gap >= m.planned_separation_m() - 1e-9, "{gap}");
            }
        }
    }
}

/// The local search never beats the exhaustive one (which would be no optimum), and comes
/// within 10 % of it on both fleets.
#[test]
fn the_local_search_is_no_better_than_the_exhaustive_and_close_to_it() {
    for text in [TWO, FOUR] {
        let m = Mission::from_toml_str(text).unwrap();
        let all = split(&m).unwrap();
        assert!(all.exhaustive);
        let local = split_with(
            &m,
            &SplitSettings {
                exhaustive_splits: 0,
            },
        )
        .unwrap();
        assert!(!local.exhaustive);
        assert!(
            local.makespan_s >= all.makespan_s - 1e-9,
            "{} < {}",
            local.makespan_s,
            all.makespan_s
        );
        assert!(
            local.makespan_s <= 1.1 * all.makespan_s,
            "{} against {}",
            local.makespan_s,
            all.makespan_s
        );
    }
}

/// A mission of one vehicle is one share: the whole search, the whole goal region.
#[test]
fn one_vehicle_is_one_share_of_everything() {
    let m = Mission::from_toml_str(SINGLE).unwrap();
    let s = split(&m).unwrap();
    assert_eq!(s.shares.len(), 1);
    assert_eq!(s.shares[0].work.len(), 4);
    assert_eq!(
        s.shares[0].goal,
        m.goal.region.intersection(&m.envelope).unwrap()
    );
    assert_eq!(s.shares[0].mission.objects, m.objects);
}
