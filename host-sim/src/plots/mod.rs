//! Figures of a flight, after the paper's sec 6: the scene from above and from the side (the
//! building, the chosen zones' cuboids and interior regions, obstacles, start, goal and the
//! flown trajectory with its camera triggers), the position against time and the inputs
//! against time.
//!
//! [`write_plots`] writes the four [`Figure`]s as SVG into a folder; [`render_svg`] returns
//! one as text. Text is written as SVG `<text>` elements (no font files are read), so label
//! widths are plotters' estimate; the legends sit in a column of their own so that nothing is
//! drawn over the data.
//!
//! The scene views keep equal metres per pixel on both axes (in the side view, across both
//! panels). Colours follow the paper: zone 1 green, zone 2 blue, zone 3 red, interior regions
//! grey; the goal region is red.
//!
//! - `canvas`: what every figure draws from (the scene gathered once), the layout, the
//!   colours, headers, legends and tick labels.
//! - `scene`: the scene from above and from the side.
//! - `time`: the position and the inputs against time.

mod canvas;
mod scene;
mod time;

use std::io;
use std::path::{Path, PathBuf};

use planner_core::mission::Mission;
use planner_core::zones::ZoneIndex;

use crate::trajectory::Trajectory;

pub use canvas::goal_reached_s;
use canvas::Scene;

/// One figure [`write_plots`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// The scene from above (x-y).
    SceneTop,
    /// The scene from the side: x-z (seen from the south) over y-z (seen from the east).
    SceneSide,
    /// x, y and z against time, with the time the goal was reached.
    Position,
    /// The inputs u_x, u_y and u_z against time, with their bounds.
    Inputs,
}

impl Figure {
    /// Every figure, in the order [`write_plots`] writes them.
    pub const ALL: [Figure; 4] = [
        Figure::SceneTop,
        Figure::SceneSide,
        Figure::Position,
        Figure::Inputs,
    ];

    /// The file the figure is written to.
    pub fn file_name(self) -> &'static str {
        match self {
            Figure::SceneTop => "scene-top.svg",
            Figure::SceneSide => "scene-side.svg",
            Figure::Position => "position.svg",
            Figure::Inputs => "inputs.svg",
        }
    }
}

/// Writes every [`Figure`] of `trajectory` flown on `mission` into `dir` (created if missing)
/// and returns the paths written. `zones` holds the zone chosen for each object, in mission
/// order; an object without an entry, or whose zone does not exist, has no zone drawn.
pub fn write_plots(
    dir: &Path,
    mission: &Mission,
    zones: &[ZoneIndex],
    trajectory: &Trajectory,
) -> io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for figure in Figure::ALL {
        let svg = render_svg(figure, mission, zones, trajectory)?;
        let path = dir.join(figure.file_name());
        std::fs::write(&path, svg)?;
        written.push(path);
    }
    Ok(written)
}

/// Writes the scene from above and from the side of a fleet's flights on `mission` into
/// `dir`, every vehicle's path in its own colour (`tracks`: name and samples, in the fleet's
/// order), and returns the paths written.
pub fn write_fleet_scenes(
    dir: &Path,
    mission: &Mission,
    tracks: &[(&str, &Trajectory)],
) -> io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let scene = Scene::fleet(mission, tracks);
    let mut written = Vec::new();
    for figure in [Figure::SceneTop, Figure::SceneSide] {
        let mut svg = String::new();
        match figure {
            Figure::SceneTop => scene::scene_top(&mut svg, &scene),
            _ => scene::scene_side(&mut svg, &scene),
        }
        .map_err(|e| io::Error::other(format!("plotting {}: {e}", figure.file_name())))?;
        let path = dir.join(figure.file_name());
        std::fs::write(&path, svg)?;
        written.push(path);
    }
    Ok(written)
}

/// One figure as SVG text; see [`write_plots`] for `zones`.
pub fn render_svg(
    figure: Figure,
    mission: &Mission,
    zones: &[ZoneIndex],
    trajectory: &Trajectory,
) -> io::Result<String> {
    let scene = Scene::new(mission, zones, trajectory);
    let mut svg = String::new();
    match figure {
        Figure::SceneTop => scene::scene_top(&mut svg, &scene),
        Figure::SceneSide => scene::scene_side(&mut svg, &scene),
        Figure::Position => time::position(&mut svg, &scene),
        Figure::Inputs => time::inputs(&mut svg, &scene),
    }
    .map_err(|e| io::Error::other(format!("plotting {}: {e}", figure.file_name())))?;
    Ok(svg)
}
