//! Every way a mission file is refused, each reached from a file and its message checked.

use planner_core::mission::{LoadError, Mission};

const PAPER: &str = include_str!("../../missions/paper-q09.toml");
const OBSTACLE: &str = include_str!("../../missions/paper-obstacle-around.toml");

/// `base` with `from` replaced by `to`; the edit must change the file.
fn edit(base: &str, from: &str, to: &str) -> String {
    assert!(base.contains(from), "the base file has no `{from}`");
    base.replacen(from, to, 1)
}

fn refusal(text: &str) -> String {
    match Mission::from_toml_str(text) {
        Ok(_) => panic!("the mission was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_refused(text: &str, expected: &[&str]) {
    let message = refusal(text);
    for part in expected {
        assert!(
            message.contains(part),
            "`{message}` does not contain `{part}`"
        );
    }
}

#[test]
fn the_paper_missions_are_accepted() {
    for (name, text) in [
        ("paper-q09", PAPER),
        ("paper-obstacle-around", OBSTACLE),
        (
            "paper-obstacle-over",
            include_str!("../../missions/paper-obstacle-over.toml"),
        ),
        ("paper-q07", include_str!("../../missions/paper-q07.toml")),
        (
            "paper-weights-time",
            include_str!("../../missions/paper-weights-time.toml"),
        ),
        (
            "paper-weights-energy",
            include_str!("../../missions/paper-weights-energy.toml"),
        ),
        (
            "paper-face-front",
            include_str!("../../missions/paper-face-front.toml"),
        ),
        (
            "paper-face-above",
            include_str!("../../missions/paper-face-above.toml"),
        ),
        (
            "paper-face-side",
            include_str!("../../missions/paper-face-side.toml"),
        ),
        (
            "paper-two-objects",
            include_str!("../../missions/paper-two-objects.toml"),
        ),
    ] {
        let m = Mission::from_toml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(m.name(), name);
    }
}

#[test]
fn top_level_fields() {
    assert_refused(
        &edit(PAPER, r#"name = "paper-q09""#, r#"name = """#),
        &["name: must not be empty"],
    );
    assert_refused(
        &edit(
            PAPER,
            r#"name = "paper-q09""#,
            r#"name = "a-name-that-is-much-too-long-for-the-planner""#,
        ),
        &["name", "at most 32 bytes"],
    );
    assert_refused(
        &edit(PAPER, "horizon_steps = 90", "horizon_steps = 0"),
        &["horizon_steps: must lie in [1, 1000], got 0"],
    );
    assert_refused(
        &edit(PAPER, "horizon_steps = 90", "horizon_step = 90"),
        &["unknown field `horizon_step`"],
    );
    assert_refused(
        &edit(
            PAPER,
            "max = [400.0, 400.0, 100.0]",
            "max = [-400.0, 400.0, 100.0]",
        ),
        &["world: min must be below max along X"],
    );
}

#[test]
fn vehicle_fields() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "mass_kg = 3.35",
            "mass_kg = -1.0",
            &["vehicle.mass_kg: must be positive, got -1"],
        ),
        (
            "drag = 0.2",
            "drag = 1.5",
            &["vehicle.drag: must lie in [0, 0.99], got 1.5"],
        ),
        (
            "drag = 0.2",
            "drag = 1e300",
            // Readable, not 301 digits.
            &["vehicle.drag: must lie in [0, 0.99], got 1.000e300"],
        ),
        (
            "dt_s = 1.0",
            "dt_s = 0.0",
            &["vehicle.dt_s: must be positive, got 0"],
        ),
        (
            "speed_max_mps = 15.0",
            "speed_max_mps = nan",
            &["vehicle.speed_max_mps: must be a finite number"],
        ),
        (
            "radius_m = 0.5",
            "radius_m = -0.5",
            &["vehicle.radius_m: must not be negative, got -0.5"],
        ),
        (
            "radius_m = 0.5",
            "radius_m = 250.0",
            &["vehicle.radius_m: must lie inside the world box"],
        ),
        (
            "safety_margin_m = 5.33",
            "safety_margin_m = -1.0",
            &["vehicle.safety_margin_m: must not be negative"],
        ),
        (
            "ceiling_m = 100.0",
            "ceiling_m = 150.0",
            &["vehicle.ceiling_m: must lie in [0, 100], got 150"],
        ),
        (
            "input_min_n = [-35.0, -35.0, -10.0]",
            "input_min_n = [40.0, -35.0, -10.0]",
            &["vehicle.input_min_n: min must be below max along X"],
        ),
        (
            "input_max_n = [35.0, 35.0, 35.0]",
            "input_max_n = [35.0, 35.0, 30.0]",
            &["vehicle.input_max_n: the vehicle cannot hover", "32.864 N"],
        ),
        (
            "input_min_n = [-35.0, -35.0, -10.0]",
            "input_min_n = [-35.0, -35.0, 33.0]",
            &["vehicle.input_min_n: the vehicle cannot descend"],
        ),
    ];
    for (from, to, expected) in cases {
        assert_refused(&edit(PAPER, from, to), expected);
    }
}

#[test]
fn camera_and_zone_fields() {
    let table = "zones = [
  { distance_m = 17.0, depth_m = 10.0, p = 0.95 },";
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "fov_deg = 60.0",
            "fov_deg = 0.0",
            &["camera.fov_deg: must lie in [1, 170], got 0"],
        ),
        (
            "d_min_m = 17.0",
            "d_min_m = -17.0",
            &["camera.d_min_m: must not be negative"],
        ),
        (
            "d_max_m = 92.0",
            "d_max_m = 10.0",
            &["camera.d_max_m: must lie in [17, inf], got 10"],
        ),
        (
            "fov_deg = 60.0",
            "fov_deg = 60.0\nzone_count = 3",
            &["camera: give either `zones` or `zone_count`"],
        ),
        (
            "zones = [",
            "zones_table = [",
            &["unknown field `zones_table`"],
        ),
        (
            "{ distance_m = 17.0, depth_m = 10.0, p = 0.95 },",
            "{ distance_m = 0.0, depth_m = 10.0, p = 0.95 },",
            &["camera.zones[0].distance_m: must be positive, got 0"],
        ),
        (
            "{ distance_m = 27.0, depth_m = 26.0, p = 0.75 },",
            "{ distance_m = 27.0, depth_m = -26.0, p = 0.75 },",
            &["camera.zones[1].depth_m: must be positive, got -26"],
        ),
        (
            "{ distance_m = 53.0, depth_m = 40.0, p = 0.25 },",
            "{ distance_m = 53.0, depth_m = 40.0, p = 1.25 },",
            &["camera.zones[2].p: must lie in [0, 1], got 1.25"],
        ),
        (
            table,
            "zones = [
  { distance_m = 17.0, depth_m = 10.0 }, { distance_m = 17.0, depth_m = 10.0 },
  { distance_m = 17.0, depth_m = 10.0 }, { distance_m = 17.0, depth_m = 10.0 },
  { distance_m = 17.0, depth_m = 10.0, p = 0.95 },",
            &["more than 5 entries: the planner's capacity MAX_ZONES is 5"],
        ),
    ];
    for (from, to, expected) in cases {
        assert_refused(&edit(PAPER, from, to), expected);
    }
    let start = PAPER.find("zones = [").unwrap();
    let end = start + PAPER[start..].find("]\n").unwrap() + 2;
    let without = format!("{}{}", &PAPER[..start], &PAPER[end..]);
    assert_refused(
        &without,
        &["camera: give `zones` (a table) or `zone_count`"],
    );
    let count = |n: u32| format!("{}zone_count = {n}\n{}", &PAPER[..start], &PAPER[end..]);
    assert_refused(&count(9), &["camera.zone_count: must lie in [1, 5], got 9"]);
    // Three equal zones over [17, 92] m are too coarse for Q = 0.9 (zone 1's 30 m cells need
    // 26 m of distance, where p_d is 0.88); five are fine enough.
    assert_refused(&count(3), &["objects[0].q: no zone guarantees Q = 0.9"]);
    assert!(Mission::from_toml_str(&count(5)).is_ok());
    assert_refused(
        &format!("{}zones = []\n{}", &PAPER[..start], &PAPER[end..]),
        &["camera.zones: must not be empty"],
    );
}

#[test]
fn object_fields() {
    let faces = r#"faces = ["west", "east", "south", "north"]"#;
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "max = [285.0, 240.0, 60.0]",
            "max = [285.0, 240.0, 160.0]",
            &["objects[0]: must lie inside the world box"],
        ),
        (
            "max = [285.0, 240.0, 60.0]",
            "max = [285.0, 140.0, 60.0]",
            &["objects[0]: min must be below max along Y"],
        ),
        (
            faces,
            "faces = []",
            &["objects[0].faces: must not be empty"],
        ),
        (
            faces,
            r#"faces = ["west", "west"]"#,
            &["objects[0].faces: face `west` is named twice"],
        ),
        (
            faces,
            r#"faces = ["front"]"#,
            &["unknown variant `front`", "north"],
        ),
        (
            faces,
            r#"faces = ["west", "east", "south", "north", "top", "bottom", "top"]"#,
            &["more than 6 entries: the planner's capacity MAX_FACES is 6"],
        ),
        (
            "q = 0.9",
            "q = 0.0",
            &["objects[0].q: must lie in (0, 1], got 0"],
        ),
        (
            "q = 0.9",
            "q = 1.5",
            &["objects[0].q: must lie in (0, 1], got 1.5"],
        ),
        (
            "q = 0.9",
            "q = 0.99",
            &["objects[0].q: no zone guarantees Q = 0.99", "0.867"],
        ),
    ];
    for (from, to, expected) in cases {
        assert_refused(&edit(PAPER, from, to), expected);
    }
    // A building so long that zone 1 needs more cuboids than a zone holds.
    let long = edit(
        &edit(
            PAPER,
            "min = [225.0, 180.0, 0.0]",
            "min = [20.0, 20.0, 0.0]",
        ),
        "max = [285.0, 240.0, 60.0]",
        "max = [330.0, 330.0, 60.0]",
    );
    let long = edit(
        &long,
        "position_m = [140.0, 310.0, 10.0]",
        "position_m = [390.0, 390.0, 10.0]",
    );
    assert_refused(
        &long,
        &["objects[0]: more than 96 needed: the planner's capacity MAX_CUBES_PER_ZONE is 96"],
    );
    let object = &PAPER[PAPER.find("[[objects]]").unwrap()..PAPER.find("[start]").unwrap()];
    let seventeen = edit(PAPER, "[start]", &format!("{}[start]", object.repeat(16)));
    assert_refused(
        &seventeen,
        &["more than 16 entries: the planner's capacity MAX_OBJECTS is 16"],
    );
}

#[test]
fn obstacle_fields() {
    let part = "parts = [{ min = [215.0, 55.0, 0.0], max = [295.0, 75.0, 60.0] }]";
    assert_refused(
        &edit(OBSTACLE, part, "parts = []"),
        &["obstacles[0].parts: must not be empty"],
    );
    assert_refused(
        &edit(
            OBSTACLE,
            part,
            "parts = [{ min = [215.0, 55.0, 0.0], max = [295.0, 75.0, -60.0] }]",
        ),
        &["obstacles[0].parts[0]: min must be below max along Z"],
    );
    let five = "parts = [{ min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }, { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }, { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }, { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }, { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }]";
    assert_refused(&edit(OBSTACLE, part, five), &["MAX_OBSTACLE_PARTS is 4"]);
    let obstacle =
        &OBSTACLE[OBSTACLE.find("[[obstacles]]").unwrap()..OBSTACLE.find("[start]").unwrap()];
    let sixty_five = edit(
        OBSTACLE,
        "[start]",
        &format!("{}[start]", obstacle.repeat(64)),
    );
    assert_refused(&sixty_five, &["MAX_OBSTACLES is 64"]);
    // 17 obstacles of 4 parts: 68 boxes, more than the mission's 64 in all; the 17th is named.
    let four = &five[..five.rfind(", {").unwrap()];
    let four_parts = edit(obstacle, part, &format!("{four}]"));
    let seventeen = edit(
        OBSTACLE,
        "[start]",
        &format!("{}[start]", four_parts.repeat(16)),
    );
    assert_refused(
        &seventeen,
        &["obstacles[16].parts", "MAX_OBSTACLE_BOXES is 64"],
    );
}

#[test]
fn start_goal_and_objective_fields() {
    let start = "position_m = [140.0, 310.0, 10.0]";
    let cases: &[(&str, &str, &[&str])] = &[
        (
            start,
            "position_m = [140.0, 310.0, 150.0]",
            &["start.position_m: must lie where the vehicle can be"],
        ),
        (
            start,
            "position_m = [140.0, 310.0, 0.1]",
            &["start.position_m: must lie where the vehicle can be"],
        ),
        (
            start,
            "position_m = [140.0, nan, 10.0]",
            &["start.position_m: must be a finite number"],
        ),
        // 3 m west of the building: inside it once inflated by radius and margin.
        (
            start,
            "position_m = [222.0, 200.0, 10.0]",
            &["start.position_m: lies inside `building`"],
        ),
        (
            start,
            "position_m = [140.0, 310.0, 10.0]\nvelocity_mps = [0.0, 20.0, 0.0]",
            &["start.velocity_mps: must lie in [-15, 15], got 20"],
        ),
        (
            "min = [250.0, 100.0, 0.0]",
            "min = [250.0, 100.0, 150.0]",
            &["goal: min must be below max along Z"],
        ),
        (
            "min = [250.0, 100.0, 0.0]\nmax = [270.0, 120.0, 20.0]",
            "min = [450.0, 100.0, 0.0]\nmax = [470.0, 120.0, 20.0]",
            &["goal: must lie where the vehicle can be"],
        ),
        (
            "max = [270.0, 120.0, 20.0]",
            "max = [270.0, 120.0, 20.0]\nwindow_steps = [0, 90]",
            &["goal.window_steps: [0, 90] must satisfy 1 <= tau <= T <= horizon_steps = 90"],
        ),
        (
            "max = [270.0, 120.0, 20.0]",
            "max = [270.0, 120.0, 20.0]\nwindow_steps = [50, 40]",
            &["goal.window_steps: [50, 40]"],
        ),
        (
            "max = [270.0, 120.0, 20.0]",
            "max = [270.0, 120.0, 20.0]\nwindow_steps = [1, 91]",
            &["goal.window_steps: [1, 91]"],
        ),
        (
            "w_time = 1.0\nw_energy = 1.0",
            "w_time = 0.0\nw_energy = 0.0",
            &["objective: w_time and w_energy are both zero"],
        ),
        (
            "w_time = 1.0",
            "w_time = -1.0",
            &["objective.w_time: must not be negative, got -1"],
        ),
    ];
    for (from, to, expected) in cases {
        assert_refused(&edit(PAPER, from, to), expected);
    }
    let wall = edit(OBSTACLE, start, "position_m = [255.0, 65.0, 30.0]");
    assert_refused(&wall, &["start.position_m: lies inside `wall`"]);

    // A building 90 m tall under a 100 m ceiling: its top cannot be searched from below
    // the ceiling, its sides can. The refusal names the top, not only the best p_d.
    let tall = edit(
        &edit(
            PAPER,
            "max = [285.0, 240.0, 60.0]",
            "max = [285.0, 240.0, 90.0]",
        ),
        r#"faces = ["west", "east", "south", "north"]"#,
        r#"faces = ["west", "east", "south", "north", "top"]"#,
    );
    assert_refused(
        &tall,
        &[
            "objects[0].q: no zone guarantees Q = 0.9",
            "no zone has a region for every cell of the top face",
            "the other faces together reach 0.900",
        ],
    );

    // A goal with no free point: inside the building, or covered by two blocks together.
    // The paper's vehicle keeps 0.5 + 5.33 m from every solid.
    let goal = "min = [250.0, 100.0, 0.0]\nmax = [270.0, 120.0, 20.0]";
    let inside = edit(
        PAPER,
        goal,
        "min = [240.0, 190.0, 0.0]\nmax = [260.0, 210.0, 20.0]",
    );
    assert_refused(&inside, &["goal: lies inside `building`"]);
    let blocks = |west_max_x: f64| {
        edit(
            PAPER,
            "[start]",
            &format!(
                "[[obstacles]]\nname = \"west block\"\n\
                 parts = [{{ min = [245.0, 95.0, 0.0], max = [{west_max_x}, 125.0, 30.0] }}]\n\
                 [[obstacles]]\nname = \"east block\"\n\
                 parts = [{{ min = [260.0, 95.0, 0.0], max = [275.0, 125.0, 30.0] }}]\n[start]"
            ),
        )
    };
    assert_refused(
        &blocks(260.0),
        &["goal: lies inside `west block` and 1 more obstacles or objects together"],
    );
    // A gap of 12 m between the blocks, wider than the 11.66 m they grow by: the goal has
    // free room between them and is accepted.
    if let Err(e) = Mission::from_toml_str(&blocks(248.0)) {
        panic!("a goal with room between two blocks was refused: {e}");
    }
    assert!(matches!(
        Mission::from_toml_str("not toml ="),
        Err(LoadError::Parse(_))
    ));
    assert!(matches!(
        Mission::load("/nonexistent/mission.toml"),
        Err(LoadError::Io(_))
    ));
}

/// `PAPER` with an obstacle `name` of one part `[min, max]` before `[start]`.
fn with_obstacle(name: &str, min: [f64; 3], max: [f64; 3]) -> String {
    edit(
        PAPER,
        "[start]",
        &format!(
            "[[obstacles]]\nname = \"{name}\"\nparts = [{{ min = {min:?}, max = {max:?} }}]\n\n[start]"
        ),
    )
}

#[test]
fn a_face_hidden_by_a_wall_is_refused_naming_object_face_and_cell() {
    // Q = 0.9 asks for p_d >= 0.9, so a distance of at most 24.5 m (eq `pd`), and the nearest
    // zone starts at 17 m: a wall 8 to 10 m south of the south face (y = 180), wider and
    // taller than the building, stands between the face and every region that could serve.
    let walled = with_obstacle("screen", [215.0, 170.0, 0.0], [295.0, 172.0, 80.0]);
    assert_refused(
        &walled,
        &[
            // Zone 1's cells: the footprint at its mid depth (22 m) is 2 * 22 * tan(30 deg)
            // = 25.4 m, so the 60 m face is cut in 3 x 3 cells of 20 m; cell (0, 0) is the
            // one at the face's lowest corner (x = 225, z = 0), the first searched.
            "objects[0] `building` faces[2]: line of sight: cell (u 0, v 0) of the south face \
             (counted along x and z from its lowest corner) is hidden from its region in zone 1 \
             by `screen`, and no zone guarantees the object's Q with every cell in view",
        ],
    );
    // The same wall 40 m out, behind every region of zone 1 (17 to 24.5 m): nothing between.
    Mission::from_toml_str(&with_obstacle(
        "screen",
        [215.0, 138.0, 0.0],
        [295.0, 140.0, 80.0],
    ))
    .expect("a wall behind the regions hides nothing");
    // A wall along the south face but beyond its east end (x > 285 + 24.5): the east face's
    // regions (x in [302, 309.5]) see past it, so it hides nothing either.
    Mission::from_toml_str(&with_obstacle(
        "shed",
        [312.0, 150.0, 0.0],
        [320.0, 172.0, 80.0],
    ))
    .expect("a shed off to the side hides nothing");
}

/// `PAPER` with obstacles of one part each, `(name, min, max)`, before `[start]`.
fn with_obstacles(parts: &[(&str, [f64; 3], [f64; 3])]) -> String {
    let tables: String = parts
        .iter()
        .map(|(name, min, max)| {
            format!("[[obstacles]]\nname = \"{name}\"\nparts = [{{ min = {min:?}, max = {max:?} }}]\n\n")
        })
        .collect();
    edit(PAPER, "[start]", &format!("{tables}[start]"))
}

/// Four walls 2 m thick, from the ground to `heights` (west, east, south, north), around
/// `[x0, x1] x [y0, y1]`.
fn pen(x: [f64; 2], y: [f64; 2], heights: [f64; 4]) -> [(&'static str, [f64; 3], [f64; 3]); 4] {
    let [w, e, s, n] = heights;
    [
        (
            "west wall",
            [x[0] - 2.0, y[0] - 2.0, 0.0],
            [x[0], y[1] + 2.0, w],
        ),
        (
            "east wall",
            [x[1], y[0] - 2.0, 0.0],
            [x[1] + 2.0, y[1] + 2.0, e],
        ),
        ("south wall", [x[0], y[0] - 2.0, 0.0], [x[1], y[0], s]),
        ("north wall", [x[0], y[1], 0.0], [x[1], y[1] + 2.0, n]),
    ]
}

#[test]
fn a_goal_walled_off_from_the_start_is_refused_and_one_with_a_way_in_is_not() {
    // The goal [250, 270] x [100, 120] in a pen whose walls reach the ceiling (100 m): free
    // inside (the inflated walls stop 2 m short of it), and no way in.
    let closed = with_obstacles(&pen([242.0, 278.0], [92.0, 128.0], [100.0; 4]));
    assert_refused(
        &closed,
        &["goal: cannot be reached from the start: the obstacles and objects"],
    );
    // The east wall 80 m high: over it (inflated, 85.8 m) and under the ceiling less the
    // vehicle's radius (99.5 m) is a way in.
    Mission::from_toml_str(&with_obstacles(&pen(
        [242.0, 278.0],
        [92.0, 128.0],
        [100.0, 80.0, 100.0, 100.0],
    )))
    .expect("the goal can be reached over the east wall");
}

#[test]
fn a_building_fenced_off_from_the_start_is_refused_naming_a_cell_and_one_with_a_way_in_is_not() {
    // A fence 35 m out from every face of the building, up to the ceiling: the regions that
    // guarantee Q = 0.9 (zone 1, 17 to 24.5 m out) lie inside it, in full view of the faces,
    // and the start (140, 310) and the goal outside.
    let fence = |heights| pen([190.0, 320.0], [145.0, 275.0], heights);
    assert_refused(
        &with_obstacles(&fence([100.0; 4])),
        &[
            "objects[0] `building` faces[0]: cell (u 0, v 0) of the west face (counted along y \
             and z from its lowest corner) is seen only from places the vehicle cannot reach \
             from the start (zone 1,",
        ],
    );
    // The north fence 70 m high: the vehicle flies over it.
    Mission::from_toml_str(&with_obstacles(&fence([100.0, 100.0, 100.0, 70.0])))
        .expect("the building can be reached over the north fence");
}

#[test]
fn a_region_filled_by_an_inflated_post_is_refused_naming_the_post() {
    // Found in a random scene and reduced to its one part: a post south of the south face
    // (y = 180) that hides no cell, but that, inflated by the vehicle's radius and margin
    // (5.83 m, to y = 160.0), fills the region in line of sight of cell (u 2, v 0) that
    // zone 1 keeps for it.
    let post = with_obstacle("post", [259.2, 139.3, 0.0], [272.3, 154.2, 63.7]);
    assert_refused(
        &post,
        &[
            "objects[0] `building` faces[2]: cell (u 2, v 0) of the south face (counted along x \
             and z from its lowest corner) has its region in zone 1 inside `post` (inflated by \
             the vehicle radius and safety margin)",
        ],
    );
}
