//! One palette and one legend for every scene figure (the plan's, the demo's, the reports', the
//! arm's): pre-planned blue and modulated red as in the paper's figures, obstacles pink, the
//! P-plane sections dark red, the table brown, detour points black crosses, start and goal as
//! green and purple marks, the arm blue-grey from light (early) to dark (late), moving obstacles
//! and the robot at a few instants pink from light (early) to dark (late), their tracks plum.
//!
//! The legend is a strip under the figure's title, one entry per kind of thing drawn, so the
//! panels stay clear of boxes and every figure reads the same way.

use plotters::coord::Shift;
use plotters::prelude::*;

/// The pre-planned path.
pub const PREPLANNED: RGBColor = RGBColor(31, 119, 180);
/// The modulated path.
pub const MODULATED: RGBColor = RGBColor(214, 39, 40);
/// A third path (e.g. a second decision).
pub const THIRD: RGBColor = RGBColor(44, 160, 44);
/// Obstacles' fill.
pub const OBSTACLE: RGBColor = RGBColor(240, 160, 185);
/// Obstacles' outline.
pub const OBSTACLE_EDGE: RGBColor = RGBColor(200, 90, 130);
/// The P-plane sections.
pub const SECTION: RGBColor = RGBColor(150, 20, 40);
/// The table.
pub const TABLE: RGBColor = RGBColor(160, 120, 80);
/// Detour points.
pub const DETOUR: RGBColor = RGBColor(0, 0, 0);
/// The start.
pub const START: RGBColor = RGBColor(30, 140, 60);
/// The goal.
pub const GOAL: RGBColor = RGBColor(120, 60, 170);

/// The arm's colour at instant `k` of `n`: blue-grey, light (early) to dark (late).
pub fn arm_color(k: usize, n: usize) -> RGBColor {
    let t = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(mix(170.0, 20.0), mix(190.0, 60.0), mix(220.0, 140.0))
}

/// The tracks of moving obstacles.
pub const TRACK: RGBColor = RGBColor(120, 40, 80);

/// A moving obstacle's (and the robot's) colour at instant `k` of `n`: the obstacles' pink,
/// light (early) to dark (late).
pub fn instant_color(k: usize, n: usize) -> RGBColor {
    let t = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(mix(245.0, 120.0), mix(190.0, 20.0), mix(210.0, 70.0))
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Swatch {
    /// A line of this colour and width.
    Line(RGBColor, u32),
    /// A filled box.
    Fill(RGBColor),
    /// A cross (detour points).
    Cross(RGBColor),
    /// A filled circle (the start).
    Dot(RGBColor),
    /// A filled triangle (the goal).
    Triangle(RGBColor),
}

/// One entry of the legend strip.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// The swatch.
    pub swatch: Swatch,
    /// The text.
    pub label: String,
}

impl LegendEntry {
    /// An entry.
    pub fn new(swatch: Swatch, label: impl Into<String>) -> Self {
        Self {
            swatch,
            label: label.into(),
        }
    }
}

/// Font size of the legend strip (px).
const LEGEND_FONT: u32 = 17;

/// Draws `entries` side by side, centred on `area` (a strip a little taller than the font).
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let font = TextStyle::from(("sans-serif", LEGEND_FONT).into_font());
    let (w, h) = area.dim_in_pixel();
    let (swatch, gap) = (26i32, 22i32);
    let widths: Vec<i32> = entries
        .iter()
        .map(|en| {
            area.estimate_text_size(&en.label, &font)
                .map_or(8 * en.label.len() as i32, |(tw, _)| tw as i32)
        })
        .collect();
    let total: i32 = widths.iter().map(|tw| swatch + 6 + tw + gap).sum::<i32>() - gap;
    let mut x = ((w as i32 - total) / 2).max(4);
    let y = h as i32 / 2;
    for (en, tw) in entries.iter().zip(widths) {
        let (a, b) = ((x, y), (x + swatch, y));
        let mid = (x + swatch / 2, y);
        match en.swatch {
            Swatch::Line(c, width) => area
                .draw(&PathElement::new(vec![a, b], c.stroke_width(width + 1)))
                .map_err(e)?,
            Swatch::Fill(c) => area
                .draw(&Rectangle::new(
                    [(x, y - 7), (x + swatch, y + 7)],
                    c.mix(0.75).filled(),
                ))
                .map_err(e)?,
            Swatch::Cross(c) => area
                .draw(&Cross::new(mid, 6, c.stroke_width(2)))
                .map_err(e)?,
            Swatch::Dot(c) => area.draw(&Circle::new(mid, 6, c.filled())).map_err(e)?,
            Swatch::Triangle(c) => area
                .draw(&TriangleMarker::new(mid, 8, c.filled()))
                .map_err(e)?,
        }
        area.draw(&Text::new(
            en.label.clone(),
            (x + swatch + 6, y - LEGEND_FONT as i32 / 2 - 1),
            font.clone(),
        ))
        .map_err(e)?;
        x += swatch + 6 + tw + gap;
    }
    Ok(())
}
