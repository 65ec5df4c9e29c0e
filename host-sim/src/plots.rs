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

use std::io;
use std::path::{Path, PathBuf};

use planner_core::geometry::{Cuboid, Point};
use planner_core::mission::Mission;
use planner_core::zones::{Zone, ZoneIndex};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::judge::POSITION_TOLERANCE_M;
use crate::trajectory::{Sample, Trajectory};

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
        Figure::SceneTop => scene_top(&mut svg, &scene),
        Figure::SceneSide => scene_side(&mut svg, &scene),
        Figure::Position => position(&mut svg, &scene),
        Figure::Inputs => inputs(&mut svg, &scene),
    }
    .map_err(|e| io::Error::other(format!("plotting {}: {e}", figure.file_name())))?;
    Ok(svg)
}

/// The time of the first sample inside the closed goal region (grown by the judge's
/// [`POSITION_TOLERANCE_M`]), if any.
pub fn goal_reached_s(mission: &Mission, trajectory: &Trajectory) -> Option<f64> {
    let region = mission.goal.region.inflated(POSITION_TOLERANCE_M);
    trajectory
        .samples
        .iter()
        .find(|s| region.contains_closed(&s.position()))
        .map(|s| s.time_s)
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

// Layout, pixels.
const HEADER_PX: u32 = 44;
const PANEL_HEADER_PX: u32 = 26;
const MARGIN_PX: u32 = 14;
const X_LABEL_PX: u32 = 46;
const Y_LABEL_PX: u32 = 64;
const LEGEND_PX: u32 = 250;
const SCENE_TOP_MAX_PX: f64 = 720.0;
const SCENE_SIDE_MAX_W_PX: f64 = 900.0;
const SCENE_SIDE_MAX_H_PX: f64 = 380.0;
const MIN_PLOT_PX: f64 = 120.0;
const TIME_PLOT_PX: (u32, u32) = (860, 380);
const TITLE_FONT: u32 = 22;
const PANEL_FONT: u32 = 17;
const LABEL_FONT: u32 = 16;
const LEGEND_FONT: u32 = 15;

// Colours.
const WORLD: RGBColor = RGBColor(0, 0, 0);
const OBJECT: RGBColor = RGBColor(105, 110, 130);
const OBSTACLE: RGBColor = RGBColor(170, 100, 35);
const INTERIOR: RGBColor = RGBColor(70, 70, 70);
const START: RGBColor = RGBColor(0, 170, 0);
const GOAL: RGBColor = RGBColor(210, 0, 0);
const PATH: RGBColor = RGBColor(160, 0, 170);
const SHOT: RGBColor = RGBColor(255, 140, 0);
const GOAL_TIME: RGBColor = RGBColor(40, 40, 40);
const GRID: RGBColor = RGBColor(225, 225, 225);
const SHOT_RADIUS_PX: u32 = 4;
const START_RADIUS_PX: u32 = 6;
const ZONE_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 150, 0),
    RGBColor(30, 90, 220),
    RGBColor(220, 40, 40),
    RGBColor(140, 60, 200),
    RGBColor(0, 160, 170),
    RGBColor(200, 150, 0),
];
const AXIS_COLOURS: [RGBColor; 3] = [
    RGBColor(210, 40, 40),
    RGBColor(20, 150, 40),
    RGBColor(30, 80, 220),
];

fn zone_colour(index: ZoneIndex) -> RGBColor {
    ZONE_COLOURS[usize::from(index.0) % ZONE_COLOURS.len()]
}

/// Everything a figure draws, gathered once.
struct Scene<'a> {
    mission: &'a Mission,
    /// The chosen zone of each object that has one.
    zones: Vec<Zone>,
    /// Samples with finite time and position, in order.
    samples: Vec<&'a Sample>,
    goal_reached_s: Option<f64>,
}

impl<'a> Scene<'a> {
    fn new(mission: &'a Mission, zones: &[ZoneIndex], trajectory: &'a Trajectory) -> Self {
        let zones = mission
            .objects
            .iter()
            .zip(zones)
            .filter_map(|(object, &index)| mission.zone(object, index))
            .collect();
        let samples = trajectory
            .samples
            .iter()
            .filter(|s| s.time_s.is_finite() && s.position_m.iter().all(|v| v.is_finite()))
            .collect();
        Self {
            mission,
            zones,
            samples,
            goal_reached_s: goal_reached_s(mission, trajectory),
        }
    }

    fn title(&self, what: &str) -> String {
        format!("{}: {what}", self.mission.name())
    }
}

/// A plane the scene is projected on: the two world axes shown, right and up.
#[derive(Clone, Copy)]
struct View {
    axes: [usize; 2],
    /// The world axis along the line of sight.
    depth: usize,
    /// +1 when the viewer is on the positive side of `depth`, else -1.
    toward_viewer: f64,
}

impl View {
    /// From above.
    const TOP: View = View {
        axes: [0, 1],
        depth: 2,
        toward_viewer: 1.0,
    };
    /// From the south.
    const FRONT: View = View {
        axes: [0, 2],
        depth: 1,
        toward_viewer: -1.0,
    };
    /// From the east.
    const SIDE: View = View {
        axes: [1, 2],
        depth: 0,
        toward_viewer: 1.0,
    };

    fn point(self, p: &Point) -> (f64, f64) {
        (p[self.axes[0]], p[self.axes[1]])
    }

    fn array(self, p: &[f64; 3]) -> (f64, f64) {
        (p[self.axes[0]], p[self.axes[1]])
    }

    fn rect(self, c: &Cuboid) -> [(f64, f64); 2] {
        [self.point(&c.min), self.point(&c.max)]
    }

    fn label(self, k: usize) -> &'static str {
        ["x [m]", "y [m]", "z [m]"][self.axes[k]]
    }
}

/// The axis ranges of a view: the world, the start and every sample, padded.
fn scene_extent(scene: &Scene<'_>, view: View) -> [(f64, f64); 2] {
    let [lo, hi] = view.rect(&scene.mission.world);
    let mut ext = [(lo.0, hi.0), (lo.1, hi.1)];
    let points = scene
        .samples
        .iter()
        .map(|s| view.array(&s.position_m))
        .chain([view.point(&scene.mission.start.position_m)]);
    for (a, b) in points {
        ext[0] = (ext[0].0.min(a), ext[0].1.max(a));
        ext[1] = (ext[1].0.min(b), ext[1].1.max(b));
    }
    let pad = 0.03 * (ext[0].1 - ext[0].0).max(ext[1].1 - ext[1].0).max(1.0);
    ext.map(|(a, b)| (a - pad, b + pad))
}

fn span(r: (f64, f64)) -> f64 {
    (r.1 - r.0).max(1e-9)
}

/// Grows `ext` about its centre so that both axes have the same metres per pixel on a
/// plotting area of `px` pixels.
fn equal_scale(ext: [(f64, f64); 2], px: (u32, u32)) -> [(f64, f64); 2] {
    let (w, h) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let m_per_px = (span(ext[0]) / w).max(span(ext[1]) / h);
    let grow = |r: (f64, f64), n: f64| {
        let c = 0.5 * (r.0 + r.1);
        (c - 0.5 * m_per_px * n, c + 0.5 * m_per_px * n)
    };
    [grow(ext[0], w), grow(ext[1], h)]
}

/// Pixels the plotting area of a chart on `area` gets (a chart built without a caption draws
/// nothing).
fn plot_px(area: &Area<'_>) -> Result<(u32, u32), Box<dyn std::error::Error>> {
    let probe = chart_builder(area).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    Ok(probe.plotting_area().dim_in_pixel())
}

fn chart_builder<'a, 'b>(area: &'a Area<'b>) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX);
    builder
}

/// Pixels an area needs for a chart whose plotting area is `plot` pixels.
fn area_px(plot: (f64, f64)) -> (u32, u32) {
    let px = |v: f64| v.max(MIN_PLOT_PX).round() as u32;
    (
        px(plot.0) + 2 * MARGIN_PX + Y_LABEL_PX,
        px(plot.1) + 2 * MARGIN_PX + X_LABEL_PX,
    )
}

fn text_style(size: u32, h: HPos, v: VPos) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font()).pos(Pos::new(h, v))
}

/// Writes `text` centred in `area` and returns the area below a header of `height` pixels.
fn header<'a>(
    area: &Area<'a>,
    text: &str,
    height: u32,
    size: u32,
) -> Result<Area<'a>, Box<dyn std::error::Error>> {
    let (top, rest) = area.split_vertically(height);
    let (w, h) = top.dim_in_pixel();
    top.draw(&Text::new(
        text.to_owned(),
        ((w / 2) as i32, (h / 2) as i32),
        text_style(size, HPos::Center, VPos::Center),
    ))?;
    Ok(rest)
}

/// What a legend entry shows.
enum Swatch {
    Box { fill: RGBAColor, stroke: RGBAColor },
    Line { colour: RGBColor, dashed: bool },
    Dot { colour: RGBColor, radius: u32 },
    Ring { colour: RGBColor, radius: u32 },
}

/// Draws a legend of `entries` at the top left of `area`.
fn legend(area: &Area<'_>, entries: &[(Swatch, String)]) -> DrawResult {
    const ROW_PX: i32 = 24;
    const SWATCH_PX: i32 = 26;
    let x0 = 10;
    for (i, (swatch, label)) in entries.iter().enumerate() {
        let y = 30 + ROW_PX * i as i32;
        match swatch {
            Swatch::Box { fill, stroke } => {
                let corners = [(x0, y - 7), (x0 + SWATCH_PX, y + 7)];
                area.draw(&Rectangle::new(corners, fill.filled()))?;
                area.draw(&Rectangle::new(corners, stroke.stroke_width(1)))?;
            }
            Swatch::Line { colour, dashed } => {
                let style = colour.stroke_width(2);
                if *dashed {
                    for k in 0..3 {
                        let a = x0 + 10 * k;
                        area.draw(&PathElement::new([(a, y), (a + 6, y)], style))?;
                    }
                } else {
                    area.draw(&PathElement::new([(x0, y), (x0 + SWATCH_PX, y)], style))?;
                }
            }
            Swatch::Dot { colour, radius } => {
                let centre = (x0 + SWATCH_PX / 2, y);
                area.draw(&Circle::new(centre, *radius, colour.filled()))?;
                area.draw(&Circle::new(centre, *radius, BLACK.stroke_width(1)))?;
            }
            Swatch::Ring { colour, radius } => {
                let centre = (x0 + SWATCH_PX / 2, y);
                area.draw(&Circle::new(centre, *radius, colour.stroke_width(2)))?;
            }
        }
        area.draw(&Text::new(
            label.clone(),
            (x0 + SWATCH_PX + 10, y),
            text_style(LEGEND_FONT, HPos::Left, VPos::Center),
        ))?;
    }
    Ok(())
}

fn scene_legend(scene: &Scene<'_>) -> Vec<(Swatch, String)> {
    let boxed = |c: RGBColor, fill: f64, stroke: f64| Swatch::Box {
        fill: c.mix(fill),
        stroke: c.mix(stroke),
    };
    let mut entries = vec![(boxed(WORLD, 0.0, 1.0), "world".to_owned())];
    for o in &scene.mission.objects {
        let label = format!("{} (Q = {})", o.name.as_str(), o.q);
        entries.push((boxed(OBJECT, 0.85, 1.0), label));
    }
    if !scene.mission.obstacles.is_empty() {
        entries.push((boxed(OBSTACLE, 0.7, 1.0), "obstacles".to_owned()));
    }
    let mut shown: Vec<ZoneIndex> = Vec::new();
    for z in &scene.zones {
        if !shown.contains(&z.index) {
            shown.push(z.index);
            let label = format!("zone {} cuboids", u32::from(z.index.0) + 1);
            entries.push((boxed(zone_colour(z.index), 0.15, 0.8), label));
        }
    }
    if scene
        .zones
        .iter()
        .any(|z| z.cubes.iter().any(|c| c.interior.is_some()))
    {
        entries.push((boxed(INTERIOR, 0.55, 0.9), "interior regions".to_owned()));
    }
    entries.push((boxed(GOAL, 0.15, 1.0), "goal region".to_owned()));
    let start = Swatch::Dot {
        colour: START,
        radius: START_RADIUS_PX,
    };
    entries.push((start, "start".to_owned()));
    entries.push((
        Swatch::Line {
            colour: PATH,
            dashed: false,
        },
        "trajectory".to_owned(),
    ));
    let shot = Swatch::Ring {
        colour: SHOT,
        radius: SHOT_RADIUS_PX,
    };
    entries.push((shot, "camera trigger".to_owned()));
    entries
}

/// What a box in a scene view is; the order is the drawing order among boxes at one depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Solid {
    Zone(u8),
    Object,
    Obstacle,
    Interior,
}

impl Solid {
    /// Fill (if any) and outline.
    fn style(self) -> (Option<ShapeStyle>, ShapeStyle) {
        let filled = |c: RGBColor, a: f64| Some(ShapeStyle::from(c.mix(a)).filled());
        let outline = |c: RGBColor, a: f64| ShapeStyle::from(c.mix(a)).stroke_width(1);
        match self {
            Solid::Zone(i) => {
                let c = zone_colour(ZoneIndex(i));
                (filled(c, 0.10), outline(c, 0.7))
            }
            Solid::Object => (filled(OBJECT, 0.85), outline(BLACK, 1.0)),
            Solid::Obstacle => (filled(OBSTACLE, 0.7), outline(BLACK, 1.0)),
            Solid::Interior => (filled(INTERIOR, 0.55), outline(INTERIOR, 0.9)),
        }
    }
}

/// The boxes of a view in painter's order (farthest from the viewer first), each projected
/// rectangle of a kind once (cuboids stacked along the line of sight project onto one).
fn painted_boxes(scene: &Scene<'_>, view: View) -> Vec<(Solid, [(f64, f64); 2])> {
    let m = scene.mission;
    let mut boxes: Vec<(Solid, &Cuboid)> = Vec::new();
    for z in &scene.zones {
        boxes.extend(z.cubes.iter().map(|c| (Solid::Zone(z.index.0), &c.cuboid)));
        let interiors = z.cubes.iter().filter_map(|c| c.interior.as_ref());
        boxes.extend(interiors.map(|c| (Solid::Interior, c)));
    }
    boxes.extend(m.objects.iter().map(|o| (Solid::Object, &o.cuboid)));
    let parts = m.obstacles.iter().flat_map(|o| o.shape.parts.iter());
    boxes.extend(parts.map(|c| (Solid::Obstacle, c)));
    let nearness = |c: &Cuboid| view.toward_viewer * c.center()[view.depth];
    boxes.sort_by(|a, b| nearness(a.1).total_cmp(&nearness(b.1)).then(a.0.cmp(&b.0)));
    let key = |kind: Solid, r: &[(f64, f64); 2]| {
        (
            kind,
            r.map(|(a, b)| ((a * 1e3).round() as i64, (b * 1e3).round() as i64)),
        )
    };
    let mut seen = std::collections::HashSet::new();
    let mut painted: Vec<_> = boxes
        .iter()
        .rev()
        .map(|(kind, c)| (*kind, view.rect(c)))
        .filter(|(kind, r)| seen.insert(key(*kind, r)))
        .collect();
    painted.reverse();
    painted
}

/// A rectangle's outline as a closed path (the SVG backend draws rectangles' outlines one
/// pixel wide whatever the style says).
fn ring([(a0, b0), (a1, b1)]: [(f64, f64); 2]) -> [(f64, f64); 5] {
    [(a0, b0), (a1, b0), (a1, b1), (a0, b1), (a0, b0)]
}

/// Tick labels without needless decimals.
fn tick(v: &f64) -> String {
    if v.abs() < 1e-9 {
        "0".to_owned()
    } else if (v - v.round()).abs() < 1e-6 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// Draws one projection of the scene on `area`, with its extent stretched to equal scale.
fn scene_panel(area: &Area<'_>, scene: &Scene<'_>, view: View) -> DrawResult {
    let ext = equal_scale(scene_extent(scene, view), plot_px(area)?);
    let mut chart =
        chart_builder(area).build_cartesian_2d(ext[0].0..ext[0].1, ext[1].0..ext[1].1)?;
    let (w, h) = chart.plotting_area().dim_in_pixel();
    chart
        .configure_mesh()
        .x_desc(view.label(0))
        .y_desc(view.label(1))
        .x_labels((w / 70).max(2) as usize)
        .y_labels((h / 50).max(2) as usize)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .max_light_lines(0)
        .bold_line_style(GRID)
        .label_style(("sans-serif", LABEL_FONT))
        .axis_desc_style(("sans-serif", LABEL_FONT))
        .draw()?;

    let m = scene.mission;
    let world = view.rect(&m.world);
    chart.draw_series([PathElement::new(ring(world), WORLD.stroke_width(2))])?;
    for (kind, r) in painted_boxes(scene, view) {
        let (fill, stroke) = kind.style();
        if let Some(f) = fill {
            chart.draw_series([Rectangle::new(r, f)])?;
        }
        chart.draw_series([Rectangle::new(r, stroke)])?;
    }
    let goal = view.rect(&m.goal.region);
    chart.draw_series([Rectangle::new(goal, GOAL.mix(0.15).filled())])?;
    chart.draw_series([PathElement::new(ring(goal), GOAL.stroke_width(2))])?;

    let path = scene.samples.iter().map(|s| view.array(&s.position_m));
    chart.draw_series(LineSeries::new(path, PATH.stroke_width(2)))?;

    // Camera triggers: a ring, with a short stroke along the optical axis as projected.
    let look_m = 0.04 * span(ext[0]).max(span(ext[1]));
    for s in &scene.samples {
        let Some(shot) = s.camera else { continue };
        let p = view.array(&s.position_m);
        let (da, db) = view.array(&shot.optical_axis);
        let norm = shot.axis().norm();
        if norm > 0.0 && da.hypot(db) > 0.2 * norm {
            let tip = (p.0 + look_m * da / norm, p.1 + look_m * db / norm);
            chart.draw_series([PathElement::new([p, tip], SHOT.stroke_width(2))])?;
        }
        chart.draw_series([Circle::new(p, SHOT_RADIUS_PX, SHOT.stroke_width(2))])?;
    }
    let start = view.point(&m.start.position_m);
    chart.draw_series([Circle::new(start, START_RADIUS_PX, START.filled())])?;
    chart.draw_series([Circle::new(start, START_RADIUS_PX, BLACK.stroke_width(1))])?;
    Ok(())
}

fn scene_top(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
    let ext = scene_extent(scene, View::TOP);
    let s = (SCENE_TOP_MAX_PX / span(ext[0])).min(SCENE_TOP_MAX_PX / span(ext[1]));
    let (w, h) = area_px((span(ext[0]) * s, span(ext[1]) * s));
    let legend_rows = scene_legend(scene).len() as u32;
    let h = h.max(60 + 24 * legend_rows);
    {
        let root = SVGBackend::with_string(svg, (w + LEGEND_PX, h + HEADER_PX)).into_drawing_area();
        root.fill(&WHITE)?;
        let body = header(
            &root,
            &scene.title("the scene from above (x-y)"),
            HEADER_PX,
            TITLE_FONT,
        )?;
        let (plot, side) = body.split_horizontally(w);
        scene_panel(&plot, scene, View::TOP)?;
        legend(&side, &scene_legend(scene))?;
        root.present()?;
    }
    Ok(())
}

fn scene_side(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
    let front = scene_extent(scene, View::FRONT);
    let side = scene_extent(scene, View::SIDE);
    let wide = span(front[0]).max(span(side[0]));
    let tall = span(front[1]).max(span(side[1]));
    let s = (SCENE_SIDE_MAX_W_PX / wide).min(SCENE_SIDE_MAX_H_PX / tall);
    let (w, h) = area_px((wide * s, tall * s));
    let panel_h = h + PANEL_HEADER_PX;
    let legend_rows = scene_legend(scene).len() as u32;
    let body_h = (2 * panel_h).max(60 + 24 * legend_rows);
    {
        let size = (w + LEGEND_PX, body_h + HEADER_PX);
        let root = SVGBackend::with_string(svg, size).into_drawing_area();
        root.fill(&WHITE)?;
        let body = header(
            &root,
            &scene.title("the scene from the side"),
            HEADER_PX,
            TITLE_FONT,
        )?;
        let (plots, legend_area) = body.split_horizontally(w);
        let (upper, lower) = plots.split_vertically(panel_h);
        let lower = lower.shrink((0, 0), (w, panel_h));
        for (area, view, what) in [
            (upper, View::FRONT, "x-z, seen from the south"),
            (lower, View::SIDE, "y-z, seen from the east"),
        ] {
            let panel = header(&area, what, PANEL_HEADER_PX, PANEL_FONT)?;
            scene_panel(&panel, scene, view)?;
        }
        legend(&legend_area, &scene_legend(scene))?;
        root.present()?;
    }
    Ok(())
}

/// A time series: its label, colour and points.
struct Series {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
}

/// A dashed marker line: vertical at a time, or horizontal at values.
struct Marker {
    label: String,
    colour: RGBColor,
    line: MarkerLine,
}

enum MarkerLine {
    /// At time `t`, seconds.
    Vertical(f64),
    /// At each value; dashes shifted by `phase` thirds of a period, so that up to three
    /// coinciding lines all show.
    Horizontal { values: Vec<f64>, phase: u8 },
}

fn time_plot(
    svg: &mut String,
    title: &str,
    y_desc: &str,
    series: &[Series],
    markers: &[Marker],
) -> DrawResult {
    let finite = |v: &f64| v.is_finite();
    let times = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .filter(finite);
    let (t0, t1) = bounds(times).unwrap_or((0.0, 1.0));
    let values = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(markers.iter().flat_map(|m| match &m.line {
            MarkerLine::Horizontal { values, .. } => values.clone(),
            MarkerLine::Vertical(_) => Vec::new(),
        }))
        .filter(finite);
    let (v0, v1) = bounds(values).unwrap_or((0.0, 1.0));
    let pad = 0.05 * (v1 - v0).max(1.0);
    let (w, h) = TIME_PLOT_PX;
    {
        let root = SVGBackend::with_string(svg, (w + LEGEND_PX, h + HEADER_PX)).into_drawing_area();
        root.fill(&WHITE)?;
        let body = header(&root, title, HEADER_PX, TITLE_FONT)?;
        let (plot, legend_area) = body.split_horizontally(w);
        let mut chart = chart_builder(&plot).build_cartesian_2d(t0..t1, (v0 - pad)..(v1 + pad))?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(y_desc)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .max_light_lines(0)
            .bold_line_style(GRID)
            .label_style(("sans-serif", LABEL_FONT))
            .axis_desc_style(("sans-serif", LABEL_FONT))
            .draw()?;
        let mut entries = Vec::new();
        for s in series {
            let points = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite());
            chart.draw_series(LineSeries::new(points, s.colour.stroke_width(2)))?;
            let line = Swatch::Line {
                colour: s.colour,
                dashed: false,
            };
            entries.push((line, s.label.clone()));
        }
        let s_per_px = (t1 - t0) / f64::from(chart.plotting_area().dim_in_pixel().0.max(1));
        for m in markers {
            let style = m.colour.mix(0.8).stroke_width(1);
            match &m.line {
                MarkerLine::Vertical(t) => {
                    let line = [(*t, v0 - pad), (*t, v1 + pad)];
                    chart.draw_series(DashedLineSeries::new(line, 6, 4, style))?;
                }
                MarkerLine::Horizontal { values, phase } => {
                    let from = t0 + f64::from(5 * u32::from(*phase % 3)) * s_per_px;
                    for &v in values {
                        let line = [(from, v), (t1, v)];
                        chart.draw_series(DashedLineSeries::new(line, 5, 10, style))?;
                    }
                }
            }
            let dashed = Swatch::Line {
                colour: m.colour,
                dashed: true,
            };
            entries.push((dashed, m.label.clone()));
        }
        legend(&legend_area, &entries)?;
        root.present()?;
    }
    Ok(())
}

fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo > hi {
        None
    } else if hi - lo < 1e-9 {
        Some((lo - 0.5, hi + 0.5))
    } else {
        Some((lo, hi))
    }
}

fn goal_marker(scene: &Scene<'_>) -> Option<Marker> {
    scene.goal_reached_s.map(|t| Marker {
        label: format!("goal reached, t = {t:.1} s"),
        colour: GOAL_TIME,
        line: MarkerLine::Vertical(t),
    })
}

fn position(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
    let series: Vec<Series> = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(k, name)| Series {
            label: format!("{name} [m]"),
            colour: AXIS_COLOURS[k],
            points: scene
                .samples
                .iter()
                .map(|s| (s.time_s, s.position_m[k]))
                .collect(),
        })
        .collect();
    let markers: Vec<Marker> = goal_marker(scene).into_iter().collect();
    let title = scene.title("position against time");
    time_plot(svg, &title, "position [m]", &series, &markers)
}

const INPUTS: [&str; 3] = ["u_x", "u_y", "u_z"];

fn inputs(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
    // The input is held from its sample to the next: drawn as steps.
    let series: Vec<Series> = INPUTS
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let mut points = Vec::new();
            for (i, s) in scene.samples.iter().enumerate() {
                let u = s.input_n[k];
                points.push((s.time_s, u));
                if let Some(next) = scene.samples.get(i + 1) {
                    points.push((next.time_s, u));
                }
            }
            Series {
                label: format!("{name} [N]"),
                colour: AXIS_COLOURS[k],
                points,
            }
        })
        .collect();
    let b = &scene.mission.dynamics.input_n;
    let mut markers: Vec<Marker> = (0..3)
        .map(|k| {
            let (lo, hi) = (b.min[k], b.max[k]);
            Marker {
                label: format!("{} bounds [{}, {}]", INPUTS[k], tick(&lo), tick(&hi)),
                colour: AXIS_COLOURS[k],
                line: MarkerLine::Horizontal {
                    values: [lo, hi].into_iter().filter(|v| v.is_finite()).collect(),
                    phase: k as u8,
                },
            }
        })
        .collect();
    markers.extend(goal_marker(scene));
    let title = scene.title("inputs against time");
    time_plot(svg, &title, "force [N]", &series, &markers)
}
