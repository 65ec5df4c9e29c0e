//! The position and the inputs against time, with the time the goal was reached and the
//! input bounds as dashed markers.

use plotters::prelude::*;

use super::canvas::{
    chart_builder, header, legend, tick, DrawResult, Scene, Swatch, AXIS_COLOURS, GOAL_TIME, GRID,
    HEADER_PX, LABEL_FONT, LEGEND_PX, TIME_PLOT_PX, TITLE_FONT,
};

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

pub(super) fn position(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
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

pub(super) fn inputs(svg: &mut String, scene: &Scene<'_>) -> DrawResult {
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
