//! Random scenes (issue "What the camera really sees", docs/design.md §13, §14, §18): a
//! building (a box, or an L of two), walls beside it, posts, a start and a goal anywhere.
//! A mission accepted at load must be flown to a pass on the nominal model under the
//! line-of-sight judge; a refusal must give a reason that a check of this test confirms
//! another way:
//!
//! - a goal inside the solids: a grid of its points all lie in the solids inflated here;
//! - a goal cut off from the start: a flood over 1 m voxels of the free space built here
//!   does not reach it;
//! - a cell hidden by, or a region filled by, a named solid: without that solid the same
//!   refusal is gone; by the building itself, only when it is an L;
//! - a cell cut off: without the walls and posts that refusal is gone (unless the building
//!   is an L, whose inner corner can cut a region off);
//! - no zone meets `Q`, the best guaranteeing `p`: with `Q` just below `p` that refusal is
//!   gone;
//! - a start inside the solids: it lies in the solids inflated here.
//!
//! Any other refusal fails. Cases: `PROPTEST_CASES` (12 unless set; each accepted scene is a
//! flight of up to a few seconds), from the seed `PROPTEST_RNG_SEED` (1 unless set, so that
//! CI flies the same scenes each run); a failing scene is printed. docs/results.md has the
//! long run's figures: one scene of 300 fails, kept in `tests/data/` (the last test here).

use std::collections::VecDeque;
use std::fmt::Write;

use host_sim::judge::judge;
use host_sim::nominal::{fly, FlightSettings};
use planner_core::geometry::FaceDir;
use planner_core::mission::{Mission, MissionSpec, Problem};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The vehicle's clearance: its radius and safety margin, as the file below gives them.
const CLEARANCE_M: f64 = 0.5 + 3.0;
const WORLD: [f64; 3] = [200.0, 200.0, 60.0];
const CEILING_M: f64 = 45.0;

#[derive(Debug, Clone)]
struct Scene {
    /// The building's parts: a box, and a wing on its north side for an L.
    parts: Vec<[[f64; 3]; 2]>,
    faces: Vec<FaceDir>,
    q: f64,
    obstacles: Vec<[[f64; 3]; 2]>,
    start: [f64; 3],
    goal: [[f64; 3]; 2],
}

/// A box of whole metres from its corner and size.
fn block(x: i32, y: i32, z: i32, w: i32, d: i32, h: i32) -> [[f64; 3]; 2] {
    let c = |v: i32| f64::from(v);
    [[c(x), c(y), c(z)], [c(x + w), c(y + d), c(z + h)]]
}

fn scene() -> impl Strategy<Value = Scene> {
    let building = (60..110i32, 60..110i32, 10..35i32, 10..35i32, 6..25i32);
    let wing = prop::option::weighted(0.3, (6..20i32, 8..30i32, 6..25i32));
    let faces = prop::sample::subsequence(
        vec![
            FaceDir::North,
            FaceDir::South,
            FaceDir::East,
            FaceDir::West,
            FaceDir::Top,
        ],
        1..=4,
    );
    // A wall: which side of the building, how far off it, its length and height.
    let wall = (0..4usize, 1..20i32, 10..50i32, 5..55i32);
    let post = (20..180i32, 20..180i32, 5..60i32);
    let corner = 0..4usize;
    let goal = (10..178i32, 10..178i32);
    let q = prop::sample::select(vec![0.6, 0.7, 0.8]);
    (
        building,
        wing,
        faces,
        prop::collection::vec(wall, 0..=2),
        prop::collection::vec(post, 0..=3),
        corner,
        goal,
        q,
    )
        .prop_map(
            |((x, y, w, d, h), wing, faces, walls, posts, corner, goal, q)| {
                let mut parts = vec![block(x, y, 0, w, d, h)];
                if let Some((ww, wd, wh)) = wing {
                    parts.push(block(x, y + d, 0, ww.min(w), wd, wh));
                }
                let (x1, y1) = (x + w, y + d);
                let obstacles = walls
                    .iter()
                    .map(|&(side, off, len, wh)| match side {
                        0 => block(x, y1 + off, 0, len, 1, wh),
                        1 => block(x, y - off - 1, 0, len, 1, wh),
                        2 => block(x1 + off, y, 0, 1, len, wh),
                        _ => block(x - off - 1, y, 0, 1, len, wh),
                    })
                    .chain(posts.iter().map(|&(px, py, ph)| block(px, py, 0, 2, 2, ph)))
                    .collect();
                let start = [[20.0, 20.0], [180.0, 20.0], [20.0, 180.0], [180.0, 180.0]][corner];
                Scene {
                    parts,
                    faces,
                    q,
                    obstacles,
                    start: [start[0], start[1], 2.0],
                    goal: block(goal.0, goal.1, 0, 12, 12, 8),
                }
            },
        )
}

fn boxed(b: &[[f64; 3]; 2]) -> String {
    format!("{{ min = {:?}, max = {:?} }}", b[0], b[1])
}

impl Scene {
    fn toml(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            r#"name = "random-scene"
horizon_steps = 250

[world]
min = [0.0, 0.0, 0.0]
max = {WORLD:?}

[vehicle]
mass_kg = 3.35
drag = 0.2
dt_s = 1.0
input_min_n = [-35.0, -35.0, -10.0]
input_max_n = [35.0, 35.0, 35.0]
speed_max_mps = 15.0
ceiling_m = {CEILING_M:?}
radius_m = 0.5
safety_margin_m = 3.0

[camera]
fov_deg = 75.0
d_min_m = 4.0
d_max_m = 45.0
zone_count = 4

[[objects]]
name = "building"
parts = [{}]
faces = [{}]
q = {}
"#,
            self.parts.iter().map(boxed).collect::<Vec<_>>().join(", "),
            self.faces
                .iter()
                .map(|f| format!("{:?}", f.name()))
                .collect::<Vec<_>>()
                .join(", "),
            self.q,
        );
        for (k, o) in self.obstacles.iter().enumerate() {
            let _ = write!(
                s,
                "\n[[obstacles]]\nname = \"o{k}\"\nparts = [{}]\n",
                boxed(o)
            );
        }
        let _ = write!(
            s,
            "\n[start]\nposition_m = {:?}\n\n[goal]\nmin = {:?}\nmax = {:?}\n\n\
             [objective]\nw_time = 1.0\nw_energy = 1.0\n",
            self.start, self.goal[0], self.goal[1]
        );
        s
    }

    /// Every solid of the scene, inflated by the clearance, as written here.
    fn inflated(&self) -> Vec<[[f64; 3]; 2]> {
        self.parts
            .iter()
            .chain(&self.obstacles)
            .map(|b| [b[0].map(|c| c - CLEARANCE_M), b[1].map(|c| c + CLEARANCE_M)])
            .collect()
    }
}

/// Strictly inside one of `solids`.
fn in_solids(p: [f64; 3], solids: &[[[f64; 3]; 2]]) -> bool {
    solids
        .iter()
        .any(|b| (0..3).all(|i| b[0][i] < p[i] && p[i] < b[1][i]))
}

/// The free space the vehicle's centre may be in: the world less the radius, below the
/// ceiling, outside the inflated solids, on voxels of 1 m whose centres sit on half metres
/// (the inflated faces, at whole metres plus 0.5, fall between voxel centres).
struct Voxels {
    n: [usize; 3],
    free: Vec<bool>,
}

impl Voxels {
    fn new(scene: &Scene) -> Self {
        let solids = scene.inflated();
        let n = [WORLD[0] as usize, WORLD[1] as usize, CEILING_M as usize];
        let mut free = vec![false; n[0] * n[1] * n[2]];
        for z in 0..n[2] {
            for y in 0..n[1] {
                for x in 0..n[0] {
                    let p = [x, y, z].map(|c| c as f64 + 0.5);
                    let inside_envelope = p[0] > 0.5
                        && p[1] > 0.5
                        && p[2] > 0.5
                        && p[0] < WORLD[0] - 0.5
                        && p[1] < WORLD[1] - 0.5
                        && p[2] < CEILING_M - 0.5;
                    free[(z * n[1] + y) * n[0] + x] = inside_envelope && !in_solids(p, &solids);
                }
            }
        }
        Self { n, free }
    }

    fn index(&self, p: [f64; 3]) -> usize {
        let c = [0, 1, 2].map(|i| (p[i].max(0.0) as usize).min(self.n[i] - 1));
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// Voxels reached from the start's voxel through face neighbours.
    fn reached_from(&self, start: [f64; 3]) -> Vec<bool> {
        let mut seen = vec![false; self.free.len()];
        let s = self.index(start);
        let mut queue = VecDeque::new();
        if self.free[s] {
            seen[s] = true;
            queue.push_back(s);
        }
        let [nx, ny, _] = self.n;
        while let Some(i) = queue.pop_front() {
            let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
            let mut next = Vec::with_capacity(6);
            if x > 0 {
                next.push(i - 1);
            }
            if x + 1 < nx {
                next.push(i + 1);
            }
            if y > 0 {
                next.push(i - nx);
            }
            if y + 1 < ny {
                next.push(i + nx);
            }
            if z > 0 {
                next.push(i - nx * ny);
            }
            if z + 1 < self.n[2] {
                next.push(i + nx * ny);
            }
            for j in next {
                if self.free[j] && !seen[j] {
                    seen[j] = true;
                    queue.push_back(j);
                }
            }
        }
        seen
    }
}

/// The mission of `text`, or its refusal.
fn load(text: &str) -> Result<Mission, planner_core::mission::MissionError> {
    Mission::from_toml_str(text).map_err(|e| match e {
        planner_core::mission::LoadError::Invalid(e) => e,
        other => panic!("the generated file does not parse: {other}\n{text}"),
    })
}

/// `spec`'s refusal, or `None`.
fn refusal_of(spec: MissionSpec) -> Option<planner_core::mission::MissionError> {
    Mission::new(spec).err()
}

fn confirm(scene: &Scene, text: &str, e: &planner_core::mission::MissionError) {
    let spec: MissionSpec = toml::from_str(text).unwrap();
    let same = |other: Option<planner_core::mission::MissionError>| other.as_ref() == Some(e);
    match &e.problem {
        Problem::InsideObstacle(_) if e.field.as_str() == "start" => {
            assert!(in_solids(scene.start, &scene.inflated()), "{e}\n{text}");
        }
        Problem::InsideObstacle(_) | Problem::InsideObstacles { .. } => {
            assert_eq!(e.field.as_str(), "goal", "{e}\n{text}");
            let solids = scene.inflated();
            let [lo, hi] = scene.goal;
            let top = hi[2].min(CEILING_M - 0.5);
            for i in 0..=8 {
                for j in 0..=8 {
                    for k in 0..=4 {
                        let t = |a: f64, b: f64, s: usize, n: usize| {
                            a + (b - a) * (0.05 + 0.9 * s as f64 / n as f64)
                        };
                        let p = [
                            t(lo[0], hi[0], i, 8),
                            t(lo[1], hi[1], j, 8),
                            t(lo[2].max(0.5), top, k, 4),
                        ];
                        assert!(
                            in_solids(p, &solids),
                            "{e}, but {p:?} of the goal is free\n{text}"
                        );
                    }
                }
            }
        }
        Problem::Unreachable => {
            assert_eq!(e.field.as_str(), "goal", "{e}\n{text}");
            let voxels = Voxels::new(scene);
            let reached = voxels.reached_from(scene.start);
            let [lo, hi] = scene.goal;
            for x in lo[0] as usize..hi[0] as usize {
                for y in lo[1] as usize..hi[1] as usize {
                    for z in 0..(hi[2] as usize).min(CEILING_M as usize) {
                        let i = voxels.index([x, y, z].map(|c| c as f64 + 0.5));
                        assert!(
                            !reached[i],
                            "{e}, but the voxel at ({x}, {y}, {z}) is reached\n{text}"
                        );
                    }
                }
            }
        }
        Problem::CellHidden { blocker, .. } | Problem::CellRegionFilled { blocker, .. } => {
            let mut without = spec.clone();
            let before = without.obstacles.len();
            without.obstacles.retain(|o| o.name != *blocker);
            if without.obstacles.len() < before {
                assert!(
                    !same(refusal_of(without)),
                    "{e}: the same without {blocker}\n{text}"
                );
            } else {
                // The building itself: only an L can, one part hiding or filling the regions
                // of the other's faces (a box's own regions start d_min = 4 m out, beyond
                // its inflation of 3.5 m). Such as the strip of a bar's wall above a lower
                // wing, whose regions lie on the wing's inflated roof.
                assert_eq!(blocker.as_str(), "building", "{e}\n{text}");
                assert!(scene.parts.len() > 1, "{e}: by a box itself\n{text}");
            }
        }
        Problem::CellUnreachable { .. } => {
            // Cut off by the walls and posts, or by the ceiling and the building: without the
            // walls and posts, only an L's inner corner can still cut a region off.
            let mut open = spec.clone();
            open.obstacles.clear();
            assert!(
                scene.parts.len() > 1 || !same(refusal_of(open)),
                "{e}: the same with nothing but the building\n{text}"
            );
        }
        Problem::NoZoneMeetsQ { best, .. } => {
            assert!(*best < scene.q, "{e}\n{text}");
            if *best > 0.0 {
                let mut lower = spec.clone();
                lower.objects[0].q = best - 1e-6;
                let again = refusal_of(lower);
                assert!(
                    !matches!(again.map(|e| e.problem), Some(Problem::NoZoneMeetsQ { .. })),
                    "{e}: still no zone meets Q = {}\n{text}",
                    best - 1e-6
                );
            }
        }
        _ => panic!("a refusal this test cannot confirm: {e}\n{text}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(12),
        rng_seed: std::env::var("PROPTEST_RNG_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(RngSeed::Fixed(1)),
        max_shrink_iters: 20,
        ..ProptestConfig::default()
    })]

    #[test]
    fn an_accepted_scene_flies_to_a_pass_and_a_refused_one_is_refused_for_a_true_reason(
        scene in scene()
    ) {
        let text = scene.toml();
        match load(&text) {
            Err(e) => {
                println!("refused: {e}");
                confirm(&scene, &text, &e);
            }
            Ok(mission) => {
                println!("accepted");
                let settings = FlightSettings {
                    rehearse: false,
                    ..FlightSettings::for_mission(&mission)
                };
                let flight = fly(&mission, &settings, |_, _, _| {})
                    .unwrap_or_else(|e| panic!("accepted, then not flown: {e}\n{text}"));
                let verdict = judge(&mission, &flight.trajectory);
                prop_assert!(
                    verdict.passed,
                    "accepted, then failed: {}\n{text}",
                    serde_json::to_string(&verdict).unwrap()
                );
            }
        }
    }
}

/// The scene of `tests/data/scene-l-walled-two-sides.toml`, which the long run found: an L
/// walled on its west and south sides, accepted, but no window from the start finds a first
/// incumbent within its budget (issue 14). Until that is mended the flight fails; it must
/// never fail silently: the planner escalates and aborts, with a reason, long before the
/// flight's time is out.
#[test]
fn a_scene_the_windows_cannot_fly_ends_in_a_reasoned_abort_not_at_the_time_limit() {
    let mission = Mission::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/scene-l-walled-two-sides.toml"
    ))
    .expect("accepted at load");
    let settings = FlightSettings {
        rehearse: false,
        ..FlightSettings::for_mission(&mission)
    };
    let flight = fly(&mission, &settings, |_, _, _| {}).expect("flown");
    let report = flight.report(&mission);
    if report.verdict.passed {
        println!("the scene passes now: issue 14's first incumbent is mended");
        return;
    }
    let levels: Vec<(&str, usize)> = report
        .planning
        .escalations
        .iter()
        .map(|l| (l.level, l.period))
        .collect();
    println!("{levels:?}");
    let aborted = levels
        .iter()
        .find(|(level, _)| *level == planner_core::progress::Escalation::Aborted.name());
    let Some(&(_, period)) = aborted else {
        panic!("failed without an abort: {levels:?}");
    };
    assert!(
        period < usize::from(mission.horizon_steps) / 4,
        "aborted only at period {period}"
    );
}
