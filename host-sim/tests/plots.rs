//! The figures of a hand-made flight on the paper's Q = 0.9 mission.

use std::path::PathBuf;

use host_sim::plots::{goal_reached_s, render_svg, write_plots, Figure};
use host_sim::trajectory::{CameraShot, Sample, Trajectory};
use planner_core::geometry::FaceDir;
use planner_core::mission::Mission;
use planner_core::zones::ZoneIndex;

const MISSION: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../missions/paper-q09.toml");

fn mission() -> Mission {
    Mission::load(MISSION).expect("paper-q09 loads")
}

fn sample(time_s: f64, position_m: [f64; 3], input_n: [f64; 3]) -> Sample {
    Sample {
        time_s,
        position_m,
        velocity_mps: [0.0; 3],
        input_n,
        heading_rad: 0.0,
        camera: None,
    }
}

/// Start, west of the building (a shot at its west face), south of it, into the goal box.
fn trajectory() -> Trajectory {
    let mut shot = sample(10.0, [200.0, 210.0, 30.0], [5.0, -3.0, 33.0]);
    shot.camera = Some(CameraShot::facing(FaceDir::West));
    Trajectory::new(vec![
        sample(0.0, [140.0, 310.0, 10.0], [20.0, -20.0, 34.0]),
        sample(5.0, [170.0, 260.0, 20.0], [10.0, -10.0, 33.0]),
        shot,
        sample(20.0, [210.0, 150.0, 25.0], [-5.0, 0.0, 30.0]),
        sample(30.0, [260.0, 110.0, 10.0], [0.0, 0.0, 32.9]),
        sample(31.0, [260.0, 110.0, 10.0], [0.0, 0.0, 32.9]),
    ])
}

/// A fresh folder under the system's temporary one, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let name = format!("host-sim-plots-{tag}-{}-{nanos}", std::process::id());
        Self(std::env::temp_dir().join(name))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn writes_four_svg_figures_with_the_mission_name_and_the_path() {
    let mission = mission();
    let dir = TempDir::new("four");
    let written = write_plots(&dir.0, &mission, &[ZoneIndex(0)], &trajectory()).unwrap();
    let names: Vec<_> = written
        .iter()
        .map(|p| p.file_name().unwrap().to_str().unwrap().to_owned())
        .collect();
    assert_eq!(
        names,
        [
            "scene-top.svg",
            "scene-side.svg",
            "position.svg",
            "inputs.svg"
        ]
    );
    for path in &written {
        assert!(path.starts_with(&dir.0), "{}", path.display());
        let text = std::fs::read_to_string(path).unwrap();
        let head = text.trim_start();
        assert!(
            head.starts_with("<svg") || head.starts_with("<?xml"),
            "{}: {}",
            path.display(),
            &head[..head.len().min(80)]
        );
        assert!(text.trim_end().ends_with("</svg>"), "{}", path.display());
        assert!(
            text.len() > 2_000,
            "{}: {} bytes",
            path.display(),
            text.len()
        );
        assert!(text.contains("paper-q09"), "{}", path.display());
        assert!(text.contains("<polyline"), "{}", path.display());
    }
    for figure in [Figure::SceneTop, Figure::SceneSide] {
        let text = std::fs::read_to_string(dir.0.join(figure.file_name())).unwrap();
        // The trajectory's polyline passes through the shot's position, and the legend names
        // the zone, the interior regions, the start, the goal and the trigger.
        assert!(text.contains("<polyline"));
        for label in [
            "zone 1 cuboids",
            "interior regions",
            "start",
            "goal region",
            "camera trigger",
            "building",
        ] {
            assert!(text.contains(label), "{figure:?} lacks {label:?}");
        }
    }
    let side = std::fs::read_to_string(dir.0.join("scene-side.svg")).unwrap();
    assert!(side.contains("x-z") && side.contains("y-z"));
}

#[test]
fn position_plot_marks_when_the_goal_was_reached() {
    let mission = mission();
    let trajectory = trajectory();
    assert_eq!(goal_reached_s(&mission, &trajectory), Some(30.0));
    let svg = render_svg(Figure::Position, &mission, &[ZoneIndex(0)], &trajectory).unwrap();
    assert!(svg.contains("goal reached, t = 30.0 s"));
    for label in ["x [m]", "y [m]", "z [m]"] {
        assert!(svg.contains(label), "{label}");
    }
    let inputs = render_svg(Figure::Inputs, &mission, &[ZoneIndex(0)], &trajectory).unwrap();
    for label in ["u_x [N]", "u_y [N]", "u_z [N]", "u_z bounds [-10, 35]"] {
        assert!(inputs.contains(label), "{label}");
    }
}

/// Every `<polyline>` of `svg`: its attributes before `points`, and its points.
fn polylines(svg: &str) -> Vec<(&str, Vec<(i64, i64)>)> {
    svg.split("<polyline")
        .skip(1)
        .map(|rest| {
            let (attrs, rest) = rest.split_once("points=\"").unwrap();
            let points = rest.split('"').next().unwrap();
            let points = points
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            (attrs, points)
        })
        .collect()
}

/// Width and height in pixels of the world's outline in each panel.
fn world_outlines(svg: &str) -> Vec<(i64, i64)> {
    polylines(svg)
        .into_iter()
        .filter(|(attrs, points)| {
            attrs.contains("stroke=\"#000000\" stroke-width=\"2\"") && points.len() == 5
        })
        .map(|(_, p)| {
            let xs = p.iter().map(|q| q.0);
            let ys = p.iter().map(|q| q.1);
            (
                xs.clone().max().unwrap() - xs.min().unwrap(),
                ys.clone().max().unwrap() - ys.min().unwrap(),
            )
        })
        .collect()
}

#[test]
fn scene_views_keep_equal_scales_and_draw_the_trajectory() {
    let (mission, trajectory) = (mission(), trajectory());
    let n = trajectory.samples.len();
    let svg = |f| render_svg(f, &mission, &[ZoneIndex(0)], &trajectory).unwrap();

    // From above, the 400 x 400 m world is a square; its trajectory is one polyline of one
    // point per sample, starting at the start (the world's outline gives the scale).
    let top = svg(Figure::SceneTop);
    let outlines = world_outlines(&top);
    assert_eq!(outlines.len(), 1);
    let (w, h) = outlines[0];
    assert!(w > 300 && (w - h).abs() <= 1, "{w} x {h}");
    let paths: Vec<_> = polylines(&top)
        .into_iter()
        .filter(|(_, p)| p.len() == n)
        .collect();
    assert_eq!(paths.len(), 1);
    let world_px = polylines(&top)
        .into_iter()
        .find(|(_, p)| p.len() == 5)
        .unwrap()
        .1;
    let (left, bottom) = (world_px[0].0 as f64, world_px[0].1 as f64);
    let px_per_m = w as f64 / 400.0;
    let first = paths[0].1[0];
    let expected = (left + 140.0 * px_per_m, bottom - 310.0 * px_per_m);
    assert!(
        (first.0 as f64 - expected.0).abs() <= 1.5 && (first.1 as f64 - expected.1).abs() <= 1.5,
        "{first:?} vs {expected:?}"
    );

    // From the side, both panels show the 400 x 100 m faces of the world at one scale.
    let side = svg(Figure::SceneSide);
    let outlines = world_outlines(&side);
    assert_eq!(outlines.len(), 2);
    assert_eq!(outlines[0], outlines[1]);
    let (w, h) = outlines[0];
    assert!((w as f64 / h as f64 - 4.0).abs() < 0.05, "{w} x {h}");
    let paths = polylines(&side).into_iter().filter(|(_, p)| p.len() == n);
    assert_eq!(paths.count(), 2);
}

#[test]
fn empty_trajectory_and_missing_zones_still_plot() {
    let mission = mission();
    let dir = TempDir::new("empty");
    let written = write_plots(&dir.0, &mission, &[], &Trajectory::default()).unwrap();
    assert_eq!(written.len(), 4);
    let top = std::fs::read_to_string(&written[0]).unwrap();
    assert!(top.contains("paper-q09"));
    assert!(!top.contains("zone 1 cuboids"));
    // No goal reached: no marker.
    let position = std::fs::read_to_string(&written[2]).unwrap();
    assert!(!position.contains("goal reached"));
    // A zone index past the table draws no zone either.
    let svg = render_svg(Figure::SceneTop, &mission, &[ZoneIndex(9)], &trajectory()).unwrap();
    assert!(!svg.contains("zone 10 cuboids"));
}
