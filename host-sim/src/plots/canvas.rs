//! What every figure draws from and how: the [`Scene`] gathered once, the layout in pixels,
//! the colours, headers, legends and tick labels.

use planner_core::mission::Mission;
use planner_core::zones::{Zone, ZoneIndex};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::judge::POSITION_TOLERANCE_M;
use crate::trajectory::{Sample, Trajectory};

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

pub(super) type DrawResult = Result<(), Box<dyn std::error::Error>>;
pub(super) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

// Layout, pixels.
pub(super) const HEADER_PX: u32 = 44;
pub(super) const PANEL_HEADER_PX: u32 = 26;
pub(super) const MARGIN_PX: u32 = 14;
pub(super) const X_LABEL_PX: u32 = 46;
pub(super) const Y_LABEL_PX: u32 = 64;
pub(super) const LEGEND_PX: u32 = 250;
pub(super) const SCENE_TOP_MAX_PX: f64 = 720.0;
pub(super) const SCENE_SIDE_MAX_W_PX: f64 = 900.0;
pub(super) const SCENE_SIDE_MAX_H_PX: f64 = 380.0;
pub(super) const MIN_PLOT_PX: f64 = 120.0;
pub(super) const TIME_PLOT_PX: (u32, u32) = (860, 380);
pub(super) const TITLE_FONT: u32 = 22;
pub(super) const PANEL_FONT: u32 = 17;
pub(super) const LABEL_FONT: u32 = 16;
pub(super) const LEGEND_FONT: u32 = 15;

// Colours.
pub(super) const WORLD: RGBColor = RGBColor(0, 0, 0);
pub(super) const OBJECT: RGBColor = RGBColor(105, 110, 130);
pub(super) const OBSTACLE: RGBColor = RGBColor(170, 100, 35);
pub(super) const INTERIOR: RGBColor = RGBColor(70, 70, 70);
pub(super) const START: RGBColor = RGBColor(0, 170, 0);
pub(super) const GOAL: RGBColor = RGBColor(210, 0, 0);
pub(super) const PATH: RGBColor = RGBColor(160, 0, 170);
pub(super) const SHOT: RGBColor = RGBColor(255, 140, 0);
pub(super) const GOAL_TIME: RGBColor = RGBColor(40, 40, 40);
pub(super) const GRID: RGBColor = RGBColor(225, 225, 225);
pub(super) const SHOT_RADIUS_PX: u32 = 4;
pub(super) const START_RADIUS_PX: u32 = 6;
pub(super) const ZONE_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 150, 0),
    RGBColor(30, 90, 220),
    RGBColor(220, 40, 40),
    RGBColor(140, 60, 200),
    RGBColor(0, 160, 170),
    RGBColor(200, 150, 0),
];
pub(super) const AXIS_COLOURS: [RGBColor; 3] = [
    RGBColor(210, 40, 40),
    RGBColor(20, 150, 40),
    RGBColor(30, 80, 220),
];

pub(super) fn zone_colour(index: ZoneIndex) -> RGBColor {
    ZONE_COLOURS[usize::from(index.0) % ZONE_COLOURS.len()]
}

/// Everything a figure draws, gathered once.
pub(super) struct Scene<'a> {
    pub(super) mission: &'a Mission,
    /// The chosen zone of each object that has one.
    pub(super) zones: Vec<Zone>,
    /// Samples with finite time and position, in order.
    pub(super) samples: Vec<&'a Sample>,
    pub(super) goal_reached_s: Option<f64>,
    /// The other vehicles of a fleet, by name, drawn in the scene views beside `samples`.
    pub(super) others: Vec<(&'a str, Vec<&'a Sample>)>,
}

/// The samples with finite time and position, in order.
fn drawable(trajectory: &Trajectory) -> Vec<&Sample> {
    trajectory
        .samples
        .iter()
        .filter(|s| s.time_s.is_finite() && s.position_m.iter().all(|v| v.is_finite()))
        .collect()
}

/// The colour of the `i`-th vehicle's path in a scene (the first one's is [`PATH`]).
pub(super) fn track_colour(i: usize) -> RGBColor {
    const OTHERS: [RGBColor; 4] = [
        RGBColor(0, 110, 220),
        RGBColor(0, 150, 90),
        RGBColor(200, 120, 0),
        RGBColor(90, 90, 90),
    ];
    if i == 0 {
        PATH
    } else {
        OTHERS[(i - 1) % OTHERS.len()]
    }
}

impl<'a> Scene<'a> {
    pub(super) fn new(
        mission: &'a Mission,
        zones: &[ZoneIndex],
        trajectory: &'a Trajectory,
    ) -> Self {
        let zones = mission
            .objects
            .iter()
            .zip(zones)
            .filter_map(|(object, &index)| mission.zone(object, index))
            .collect();
        Self {
            mission,
            zones,
            samples: drawable(trajectory),
            goal_reached_s: goal_reached_s(mission, trajectory),
            others: Vec::new(),
        }
    }

    /// The scene of a fleet: `tracks[0]` as the one vehicle's, the others beside it.
    pub(super) fn fleet(mission: &'a Mission, tracks: &[(&'a str, &'a Trajectory)]) -> Self {
        let mut drawn = tracks.iter().map(|(name, t)| (*name, drawable(t)));
        Self {
            mission,
            zones: Vec::new(),
            samples: drawn.next().map(|(_, s)| s).unwrap_or_default(),
            goal_reached_s: None,
            others: drawn.collect(),
        }
    }

    /// Every vehicle's samples, the first one's first.
    pub(super) fn tracks(&self) -> impl Iterator<Item = &[&'a Sample]> {
        std::iter::once(&self.samples[..]).chain(self.others.iter().map(|(_, s)| &s[..]))
    }

    pub(super) fn title(&self, what: &str) -> String {
        format!("{}: {what}", self.mission.name())
    }
}

/// Pixels the plotting area of a chart on `area` gets (a chart built without a caption draws
/// nothing).
pub(super) fn plot_px(area: &Area<'_>) -> Result<(u32, u32), Box<dyn std::error::Error>> {
    let probe = chart_builder(area).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    Ok(probe.plotting_area().dim_in_pixel())
}

pub(super) fn chart_builder<'a, 'b>(area: &'a Area<'b>) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX);
    builder
}

/// Pixels an area needs for a chart whose plotting area is `plot` pixels.
pub(super) fn area_px(plot: (f64, f64)) -> (u32, u32) {
    let px = |v: f64| v.max(MIN_PLOT_PX).round() as u32;
    (
        px(plot.0) + 2 * MARGIN_PX + Y_LABEL_PX,
        px(plot.1) + 2 * MARGIN_PX + X_LABEL_PX,
    )
}

pub(super) fn text_style(size: u32, h: HPos, v: VPos) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font()).pos(Pos::new(h, v))
}

/// Writes `text` centred in `area` and returns the area below a header of `height` pixels.
pub(super) fn header<'a>(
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
pub(super) enum Swatch {
    Box { fill: RGBAColor, stroke: RGBAColor },
    Line { colour: RGBColor, dashed: bool },
    Dot { colour: RGBColor, radius: u32 },
    Ring { colour: RGBColor, radius: u32 },
}

/// Draws a legend of `entries` at the top left of `area`.
pub(super) fn legend(area: &Area<'_>, entries: &[(Swatch, String)]) -> DrawResult {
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

/// Tick labels without needless decimals.
pub(super) fn tick(v: &f64) -> String {
    if v.abs() < 1e-9 {
        "0".to_owned()
    } else if (v - v.round()).abs() < 1e-6 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}
