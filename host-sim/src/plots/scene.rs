//! The scene from above (x-y) and from the side (x-z seen from the south over y-z seen from
//! the east): the building, the chosen zones' cuboids and interior regions, obstacles, start,
//! goal and the flown trajectory with its camera triggers, at equal metres per pixel on both
//! axes (in the side view, across both panels).

use planner_core::geometry::{Cuboid, Point};
use planner_core::zones::ZoneIndex;
use plotters::prelude::*;

use super::canvas::{
    area_px, chart_builder, header, legend, plot_px, tick, track_colour, zone_colour, Area,
    DrawResult, Scene, Swatch, GOAL, GRID, HEADER_PX, INTERIOR, LABEL_FONT, LEGEND_PX, OBJECT,
    OBSTACLE, PANEL_FONT, PANEL_HEADER_PX, PATH, SCENE_SIDE_MAX_H_PX, SCENE_SIDE_MAX_W_PX,
    SCENE_TOP_MAX_PX, SHOT, SHOT_RADIUS_PX, START, START_RADIUS_PX, TITLE_FONT, WORLD,
};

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

/// The axis ranges of a view: the world, every start and every sample, padded.
fn scene_extent(scene: &Scene<'_>, view: View) -> [(f64, f64); 2] {
    let [lo, hi] = view.rect(&scene.mission.world);
    let mut ext = [(lo.0, hi.0), (lo.1, hi.1)];
    let points = scene
        .tracks()
        .flatten()
        .map(|s| view.array(&s.position_m))
        .chain(
            scene
                .mission
                .fleet
                .iter()
                .map(|m| view.point(&m.start.position_m)),
        );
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

fn scene_legend(scene: &Scene<'_>) -> Vec<(Swatch, String)> {
    let boxed = |c: RGBColor, fill: f64, stroke: f64| Swatch::Box {
        fill: c.mix(fill),
        stroke: c.mix(stroke),
    };
    let mut entries = vec![(boxed(WORLD, 0.0, 1.0), "world".to_owned())];
    for o in &scene.mission.objects {
        let label = format!("{} (Q = {})", o.label(), o.q);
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
        match scene.others.is_empty() {
            true => "trajectory".to_owned(),
            false => format!("{}", scene.mission.fleet[0].name),
        },
    ));
    for (i, (name, _)) in scene.others.iter().enumerate() {
        let colour = track_colour(i + 1);
        entries.push((
            Swatch::Line {
                colour,
                dashed: false,
            },
            (*name).to_owned(),
        ));
    }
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
    let parts = m.object_shapes.iter().flat_map(|o| o.shape.parts.iter());
    boxes.extend(parts.map(|c| (Solid::Object, c)));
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

    // Camera triggers: a ring, with a short stroke along the optical axis as projected.
    let look_m = 0.04 * span(ext[0]).max(span(ext[1]));
    for (i, samples) in scene.tracks().enumerate() {
        let path = samples.iter().map(|s| view.array(&s.position_m));
        chart.draw_series(LineSeries::new(path, track_colour(i).stroke_width(2)))?;
        for s in samples {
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
    }
    for member in &m.fleet {
        let start = view.point(&member.start.position_m);
        chart.draw_series([Circle::new(start, START_RADIUS_PX, START.filled())])?;
        chart.draw_series([Circle::new(start, START_RADIUS_PX, BLACK.stroke_width(1))])?;
    }
    Ok(())
}

pub(super) fn scene_top(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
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

pub(super) fn scene_side(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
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
