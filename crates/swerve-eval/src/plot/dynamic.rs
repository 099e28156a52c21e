//! Example scenes of the dynamic experiment (obstacles that appear and move, Sec. I's
//! motivating example), seen from above: the pre-planned and the executed path, each
//! obstacle's track, and the obstacles with the system's position at a few instants (the same
//! shade for the same instant), one panel per scene on equal-scale axes.

use std::path::Path;

use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::Result;
use crate::plot::palette::{MODULATED, PREPLANNED};
use crate::plot::{Chart2d, Figure, draw_closed_outline, drawing_error, render, xy};

/// The obstacles and the system at one instant.
#[derive(Debug, Clone)]
pub struct Instant {
    /// When (s).
    pub time: f64,
    /// The system's position (world x, y).
    pub system: Vector2<f64>,
    /// The outline of each obstacle there then.
    pub obstacles: Vec<Vec<Vector2<f64>>>,
}

/// One scene.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Its title.
    pub title: String,
    /// The pre-planned path (world x, y).
    pub preplanned: Vec<Vector2<f64>>,
    /// The executed path.
    pub executed: Vec<Vector2<f64>>,
    /// Each obstacle's track (its centre while it is there).
    pub tracks: Vec<Vec<Vector2<f64>>>,
    /// A few instants, in time order.
    pub instants: Vec<Instant>,
}

/// The figure: panels in [`COLUMNS`] columns.
#[derive(Debug, Clone)]
pub struct DynamicFigure {
    /// The panels.
    pub panels: Vec<Panel>,
}

/// Columns of the grid.
pub const COLUMNS: usize = 2;
/// Pixels per panel.
const PANEL: (u32, u32) = (560, 420);
/// The executed path's colour: the modulated path's of every figure.
const EXECUTED: RGBColor = MODULATED;

impl DynamicFigure {
    /// Draws the figure at `path` (PNG, or SVG by extension), written atomically.
    pub fn draw(&self, path: &Path) -> Result<()> {
        let rows = self.panels.len().div_ceil(COLUMNS).max(1);
        let size = (PANEL.0 * COLUMNS as u32, PANEL.1 * rows as u32 + 40);
        render(self, path, size)
    }
}

impl Figure for DynamicFigure {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                "Top view, world x-y [m] (detours above or below do not show): pre-planned (blue), executed online (red), tracks (dashed), obstacles and system at 20/40/60/80 % of the motion (light to dark)",
                ("sans-serif", 16),
            )
            .map_err(e)?;
        let rows = self.panels.len().div_ceil(COLUMNS).max(1);
        for (panel, area) in self.panels.iter().zip(root.split_evenly((rows, COLUMNS))) {
            draw_panel(&area, panel)?;
        }
        root.present().map_err(e)
    }
}

/// The square bounds (equal scale in pixels) of everything in `panel`, with a margin.
fn bounds(panel: &Panel, aspect: f64) -> ((f64, f64), (f64, f64)) {
    let all = panel
        .preplanned
        .iter()
        .chain(&panel.executed)
        .chain(panel.tracks.iter().flatten())
        .chain(
            panel
                .instants
                .iter()
                .flat_map(|i| i.obstacles.iter().flatten()),
        );
    let (mut lo, mut hi) = (
        Vector2::repeat(f64::INFINITY),
        Vector2::repeat(f64::NEG_INFINITY),
    );
    for p in all.filter(|p| p.iter().all(|v| v.is_finite())) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if lo.x > hi.x {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let centre = (lo + hi) / 2.0;
    let half_y = (0.55 * (hi.y - lo.y))
        .max(0.55 * (hi.x - lo.x) / aspect)
        .max(1e-3);
    let half_x = half_y * aspect;
    (
        (centre.x - half_x, centre.x + half_x),
        (centre.y - half_y, centre.y + half_y),
    )
}

/// The shade of instant `k` of `n` (light to dark grey).
fn shade(k: usize, n: usize) -> RGBColor {
    let f = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let v = (200.0 - 160.0 * f) as u8;
    RGBColor(v, v, v)
}

/// One scene's panel on `area`: the obstacles at each instant, the tracks and paths, the
/// system at each instant.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> std::result::Result<(), String> {
    let mut chart = panel_chart(area, panel)?;
    let n = panel.instants.len();
    for (k, instant) in panel.instants.iter().enumerate() {
        let colour = shade(k, n);
        for outline in &instant.obstacles {
            draw_closed_outline(
                &mut chart,
                outline,
                colour.mix(0.35).into(),
                colour.stroke_width(1),
            )?;
        }
    }
    draw_paths(&mut chart, panel)?;
    for (k, instant) in panel.instants.iter().enumerate() {
        let colour = shade(k, n);
        let at = (instant.system.x, instant.system.y);
        chart
            .draw_series(std::iter::once(Circle::new(at, 5, colour.filled())))
            .map_err(drawing_error)?;
        chart
            .draw_series(std::iter::once(Circle::new(
                at,
                5,
                EXECUTED.stroke_width(1),
            )))
            .map_err(drawing_error)?;
    }
    Ok(())
}

/// The chart of `panel` on `area`, on equal-scale axes round everything in it.
fn panel_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    panel: &Panel,
) -> std::result::Result<Chart2d<'a, DB>, String> {
    let (w, h) = area.dim_in_pixel();
    // The plotting area is the panel less the labels and the caption.
    let aspect = (w as f64 - 50.0).max(1.0) / (h as f64 - 60.0).max(1.0);
    let ((x0, x1), (y0, y1)) = bounds(panel, aspect);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(22)
        .y_label_area_size(36)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(drawing_error)?;
    chart
        .configure_mesh()
        .x_labels(5)
        .y_labels(5)
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(drawing_error)?;
    Ok(chart)
}

/// The obstacles' tracks (dashed), then the pre-planned and the executed path.
fn draw_paths<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    panel: &Panel,
) -> std::result::Result<(), String> {
    for track in &panel.tracks {
        chart
            .draw_series(DashedLineSeries::new(
                xy(track),
                6,
                4,
                BLACK.mix(0.7).stroke_width(1),
            ))
            .map_err(drawing_error)?;
    }
    chart
        .draw_series(LineSeries::new(
            xy(&panel.preplanned),
            PREPLANNED.stroke_width(2),
        ))
        .map_err(drawing_error)?;
    chart
        .draw_series(LineSeries::new(
            xy(&panel.executed),
            EXECUTED.stroke_width(2),
        ))
        .map_err(drawing_error)?;
    Ok(())
}
