//! Compound objects of interest (docs/design.md §18): what of a union of boxes is searched,
//! checked against the walls of `missions/own-l-block.toml` computed by hand and on voxels,
//! against the same building written another way, and the refusals.

use std::collections::HashSet;

use planner_core::geometry::{Cuboid, FaceDir};
use planner_core::mission::{BoxSpec, Mission, MissionSpec, ObjectOfInterest};

const L_BLOCK: &str = include_str!("../../missions/own-l-block.toml");

fn spec() -> MissionSpec {
    Mission::from_toml_str(L_BLOCK)
        .expect("the L block is accepted")
        .spec()
        .clone()
}

/// Each searched face of `objects` as `(side, [u0, u1, v0, v1])`, the rectangle along the
/// face's plane axes.
fn searched(objects: &[ObjectOfInterest]) -> Vec<(FaceDir, [f64; 4])> {
    let mut out = Vec::new();
    for o in objects {
        for &dir in &o.faces {
            let f = o.cuboid.face(dir);
            let (u, v) = dir.plane_axes();
            let (u0, v0) = (f.origin[u.index()], f.origin[v.index()]);
            out.push((dir, [u0, u0 + f.size_u, v0, v0 + f.size_v]));
        }
    }
    out
}

/// The area searched facing each side.
fn area_by_side(objects: &[ObjectOfInterest]) -> [f64; 6] {
    let mut area = [0.0; 6];
    for (dir, r) in searched(objects) {
        let k = FaceDir::ALL.iter().position(|&d| d == dir).unwrap();
        area[k] += (r[1] - r[0]) * (r[3] - r[2]);
    }
    area
}

/// The exposed area facing each side of the union of `parts`, counted on voxels of `cell`
/// metres (every coordinate a multiple of it): a voxel's face is exposed when the voxel is
/// in the union and its neighbour that way is not.
fn voxel_area_by_side(parts: &[Cuboid], cell: f64) -> [f64; 6] {
    let inside = |p: [i64; 3]| {
        let c = p.map(|x| (x as f64 + 0.5) * cell);
        parts
            .iter()
            .any(|b| b.contains(&nalgebra::Vector3::from(c)))
    };
    let n = (200.0 / cell) as i64;
    let mut area = [0.0; 6];
    for x in 0..n {
        for y in 0..n {
            for z in 0..n / 3 {
                if !inside([x, y, z]) {
                    continue;
                }
                for (k, dir) in FaceDir::ALL.iter().enumerate() {
                    let mut q = [x, y, z];
                    q[dir.axis().index()] += dir.sign() as i64;
                    if !inside(q) {
                        area[k] += cell * cell;
                    }
                }
            }
        }
    }
    area
}

fn cuboid(b: &BoxSpec) -> Cuboid {
    Cuboid::new(b.min.into(), b.max.into()).unwrap()
}

#[test]
fn the_l_block_searches_its_outer_walls_and_nothing_inside() {
    let mission = Mission::from_toml_str(L_BLOCK).unwrap();
    let labels: Vec<String> = mission
        .objects
        .iter()
        .map(|o| o.label().to_string())
        .collect();
    assert_eq!(labels, ["school#1", "school#2", "school#3"]);
    use FaceDir::*;
    // By hand: the bar (x 80..120, y 80..92) and the wing (x 80..92, y 92..120), 12 m high.
    let mut expected = vec![
        (South, [80.0, 120.0, 0.0, 12.0]),
        (East, [80.0, 92.0, 0.0, 12.0]),
        (West, [80.0, 92.0, 0.0, 12.0]),
        // The bar's north wall east of the wing only.
        (North, [92.0, 120.0, 0.0, 12.0]),
        (North, [80.0, 92.0, 0.0, 12.0]),
        (East, [92.0, 120.0, 0.0, 12.0]),
        (West, [92.0, 120.0, 0.0, 12.0]),
    ];
    let mut got = searched(&mission.objects);
    let key = |(d, r): &(FaceDir, [f64; 4])| (format!("{d:?}"), r.map(f64::to_bits));
    expected.sort_by_key(key);
    got.sort_by_key(key);
    assert_eq!(got, expected);
    // On voxels: the walls' area by side, the top and bottom not asked for.
    let parts: Vec<Cuboid> = spec().objects[0].parts.iter().map(cuboid).collect();
    let voxels = voxel_area_by_side(&parts, 4.0);
    let area = area_by_side(&mission.objects);
    for (k, dir) in FaceDir::ALL.iter().enumerate() {
        let asked = !matches!(dir, Top | Bottom);
        assert_eq!(area[k], if asked { voxels[k] } else { 0.0 }, "{dir:?}");
    }
    // The solids are the two parts, whatever of them is searched.
    assert_eq!(mission.object_shapes.len(), 1);
    assert_eq!(mission.object_shapes[0].shape.parts.as_slice(), parts);
    let sight: HashSet<_> = mission
        .sight_solids()
        .iter()
        .map(|c| format!("{c:?}"))
        .collect();
    assert!(parts.iter().all(|p| sight.contains(&format!("{p:?}"))));
}

#[test]
fn the_l_written_as_three_boxes_has_the_same_searched_surface() {
    let two = Mission::from_toml_str(L_BLOCK).unwrap();
    let mut spec = spec();
    // The wing cut in two along y = 106, the cut face against itself.
    let wing = spec.objects[0].parts[1];
    let mut low = wing;
    let mut high = wing;
    low.max[1] = 106.0;
    high.min[1] = 106.0;
    spec.objects[0].parts[1] = low;
    spec.objects[0].parts.push(high).unwrap();
    let three = Mission::new(spec).expect("three boxes are accepted");
    assert_eq!(area_by_side(&three.objects), area_by_side(&two.objects));
    // The cut is inside: no searched rectangle lies in the plane y = 106.
    let on_cut = searched(&three.objects)
        .into_iter()
        .filter(|(d, r)| matches!(d, FaceDir::North | FaceDir::South) && r[2] == 0.0)
        .filter(|(d, _)| {
            three.objects.iter().any(|o| {
                o.faces.contains(d) && o.cuboid.plane(*d) == 106.0 && o.cuboid.min.x >= 80.0
            })
        })
        .count();
    assert_eq!(on_cut, 0);
}

#[test]
fn one_box_written_as_parts_is_the_box() {
    let house = Mission::from_toml_str(include_str!("../../missions/own-small-house.toml"))
        .expect("the house is accepted");
    let mut spec = house.spec().clone();
    let o = &mut spec.objects[0];
    let (min, max) = (o.min.take().unwrap(), o.max.take().unwrap());
    o.parts.push(BoxSpec { min, max }).unwrap();
    let parts = Mission::new(spec).expect("one part is accepted");
    assert_eq!(parts.objects, house.objects);
    assert_eq!(parts.objects[0].label().to_string(), "house");
}

fn refusal(spec: MissionSpec) -> String {
    Mission::new(spec).expect_err("refused").to_string()
}

#[test]
fn a_shape_given_twice_or_not_at_all_or_outside_the_world_is_refused_by_name() {
    let mut both = spec();
    both.objects[0].min = Some([80.0, 80.0, 0.0]);
    both.objects[0].max = Some([120.0, 92.0, 12.0]);
    assert_eq!(
        refusal(both),
        "objects[0]: give `min` and `max` for one cuboid, or `parts` for a union of cuboids, \
         not both"
    );
    let mut neither = spec();
    neither.objects[0].parts.clear();
    assert!(refusal(neither).starts_with("objects[0]: missing: give `min` and `max`"));
    let mut half = spec();
    half.objects[0].parts.clear();
    half.objects[0].min = Some([80.0, 80.0, 0.0]);
    assert!(refusal(half).starts_with("objects[0]: missing"));
    let mut outside = spec();
    outside.objects[0].parts[1].max[1] = 250.0;
    assert!(
        refusal(outside).starts_with("objects[0].parts[1]: "),
        "a part outside the world"
    );
    let mut empty = spec();
    empty.objects[0].parts[0].max[2] = 0.0;
    assert!(refusal(empty).starts_with("objects[0].parts[0]"));
}

#[test]
fn a_surface_thinner_than_the_geometry_tolerance_is_refused_not_skipped() {
    let mut thin = spec();
    thin.objects[0].parts.truncate(1);
    thin.objects[0].parts[0].max[0] = 80.0 + 1e-10;
    thin.objects[0].faces = [FaceDir::North].into_iter().collect();
    assert_eq!(
        refusal(thin),
        "objects[0].faces: none of these faces has an exposed area: each lies against another \
         part, or is thinner than 1 nm"
    );
}

#[test]
fn more_pieces_or_parts_than_the_mission_holds_are_refused_by_the_capacity() {
    // Copies of the L, 3 pieces each, stacked above one another: the sixth is one too many.
    let mut many = spec();
    let object = many.objects[0].clone();
    for k in 1..=5 {
        let mut o = object.clone();
        o.name = format!("school{k}").as_str().try_into().unwrap();
        for p in &mut o.parts {
            p.min[2] = 12.0 + 2.0 * f64::from(k);
            p.max[2] = 13.0 + 2.0 * f64::from(k);
        }
        many.objects.push(o).unwrap();
    }
    let message = refusal(many);
    assert!(
        message.starts_with("objects[5]: ") && message.contains("MAX_OBJECTS is 16"),
        "{message}"
    );
    // Columns of four stacked boxes searched on top, one piece each: the fifth column's
    // parts are more than all objects hold.
    let mut columns = spec();
    columns.objects.clear();
    for k in 0..5 {
        let mut o = object.clone();
        o.name = format!("column{k}").as_str().try_into().unwrap();
        o.faces = [FaceDir::Top].into_iter().collect();
        o.parts.clear();
        for z in 0..4 {
            let x = 20.0 + 30.0 * f64::from(k);
            o.parts
                .push(BoxSpec {
                    min: [x, 150.0, 3.0 * f64::from(z)],
                    max: [x + 5.0, 155.0, 3.0 * f64::from(z + 1)],
                })
                .unwrap();
        }
        columns.objects.push(o).unwrap();
    }
    let message = refusal(columns);
    assert!(
        message.starts_with("objects[4].parts: ") && message.contains("MAX_OBJECT_BOXES is 16"),
        "{message}"
    );
}

#[test]
fn a_refused_piece_names_the_file_s_object_and_face_and_the_piece() {
    let mut spec = spec();
    // A wall along the bar's outer north half, 2 m off it: that piece is hidden.
    let mut wall =
        spec.obstacles
            .first()
            .cloned()
            .unwrap_or_else(|| planner_core::mission::ObstacleSpec {
                name: "hoarding".try_into().unwrap(),
                parts: heapless::Vec::new(),
            });
    wall.name = "hoarding".try_into().unwrap();
    wall.parts.clear();
    wall.parts
        .push(BoxSpec {
            min: [93.0, 93.0, 0.0],
            max: [122.0, 94.0, 40.0],
        })
        .unwrap();
    spec.obstacles.push(wall).unwrap();
    let message = refusal(spec);
    assert!(
        message.starts_with("objects[0] `school#2` faces[0]: "),
        "{message}"
    );
}

#[test]
fn a_fleet_shares_the_l_by_side_and_misses_no_piece() {
    let text = L_BLOCK.replacen(
        "[start]\nposition_m = [30.0, 30.0, 2.0]",
        "[[vehicles]]\nname = \"a\"\nposition_m = [30.0, 30.0, 2.0]\n\n\
         [[vehicles]]\nname = \"b\"\nposition_m = [30.0, 50.0, 2.0]",
        1,
    );
    assert_ne!(text, L_BLOCK);
    let mission = Mission::from_toml_str(&text).expect("the fleet is accepted");
    let split = planner_core::fleet::split(&mission).expect("split");
    let whole = searched(&mission.objects);
    let key = |(d, r): &(FaceDir, [f64; 4])| (format!("{d:?}"), r.map(f64::to_bits));
    let mut flown = HashSet::new();
    for share in &split.shares {
        flown.extend(searched(&share.mission.objects).iter().map(key));
        // The school is solid to every share, searched by it or not.
        let solids: HashSet<String> = share
            .mission
            .sight_solids()
            .iter()
            .map(|c| format!("{c:?}"))
            .collect();
        for p in &spec().objects[0].parts {
            assert!(
                solids.contains(&format!("{:?}", cuboid(p))),
                "{}",
                share.name
            );
        }
    }
    for rect in &whole {
        assert!(flown.contains(&key(rect)), "{rect:?} is in no share");
    }
}
