//! A grid of small top views, one per demonstrated shape (the LASA experiment): the
//! pre-planned and the modulated path and the obstacles' outlines, each panel on its own
//! equal-scale axes.

use std::path::Path;

use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::Result;
use crate::plot::palette::{MODULATED, PREPLANNED};
use crate::plot::{Figure, draw_closed_outline, render, xy};

/// One panel.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Its title (the shape's name).
    pub title: String,
    /// The pre-planned path (world x, y).
    pub preplanned: Vec<Vector2<f64>>,
    /// The modulated path.
    pub modulated: Vec<Vector2<f64>>,
    /// Each obstacle's outline.
    pub obstacles: Vec<Vec<Vector2<f64>>>,
}

/// Columns of the grid.
const COLUMNS: usize = 6;
/// Pixels per panel.
const PANEL: (u32, u32) = (300, 300);

/// Draws `panels` into a PNG (or SVG, by extension) at `path`, written atomically.
pub fn draw_shapes(path: &Path, panels: &[Panel]) -> Result<()> {
    let rows = panels.len().div_ceil(COLUMNS).max(1);
    let size = (PANEL.0 * COLUMNS as u32, PANEL.1 * rows as u32 + 40);
    render(&Grid { panels, rows }, path, size)
}

/// The panels, `rows` of [`COLUMNS`].
struct Grid<'a> {
    panels: &'a [Panel],
    rows: usize,
}

impl Figure for Grid<'_> {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                "LASA shapes, world x-y [m]: pre-planned (blue), swerve (red), obstacle (grey), Delta = 0.05 m",
                ("sans-serif", 22),
            )
            .map_err(e)?;
        for (panel, area) in self
            .panels
            .iter()
            .zip(root.split_evenly((self.rows, COLUMNS)))
        {
            draw_panel(&area, panel)?;
        }
        root.present().map_err(e)
    }
}

/// The square bounds (equal scale) of everything in `panel`, with a margin.
fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let all = panel
        .preplanned
        .iter()
        .chain(&panel.modulated)
        .chain(panel.obstacles.iter().flatten());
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
    let half = 0.55 * (hi - lo).max().max(1e-3);
    (
        (centre.x - half, centre.x + half),
        (centre.y - half, centre.y + half),
    )
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = bounds(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(6)
        .x_label_area_size(18)
        .y_label_area_size(30)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| x.to_string())?;
    chart
        .configure_mesh()
        .x_labels(3)
        .y_labels(3)
        .label_style(("sans-serif", 10))
        .draw()
        .map_err(|x| x.to_string())?;
    for outline in &panel.obstacles {
        draw_closed_outline(
            &mut chart,
            outline,
            BLACK.mix(0.2).into(),
            BLACK.mix(0.6).stroke_width(1),
        )?;
    }
    chart
        .draw_series(LineSeries::new(
            xy(&panel.preplanned),
            PREPLANNED.stroke_width(2),
        ))
        .map_err(|x| x.to_string())?;
    chart
        .draw_series(LineSeries::new(
            xy(&panel.modulated),
            MODULATED.stroke_width(2),
        ))
        .map_err(|x| x.to_string())?;
    Ok(())
}
