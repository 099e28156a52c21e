//! Figures (PNG/SVG) with plotters. Text is drawn with the bundled DejaVu Sans, so no system
//! fonts are needed; call [`init_fonts`] (idempotent) before drawing. Every figure is drawn to
//! a temporary file beside its path and renamed into place ([`draw_atomically`]), as every
//! output of the project is.

pub mod arm;
pub mod chart;
pub mod cloud;
pub mod dynamic;
pub mod grid;
pub mod moving;
pub mod palette;
pub mod projection;
pub mod scene;
pub mod view3d;
pub mod views;

use std::path::Path;
use std::sync::Once;

use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::{
    BitMapBackend, Cartesian2d, ChartContext, DrawingArea, DrawingAreaErrorKind, DrawingBackend,
    IntoDrawingArea, IntoDynElement, PathElement, Polygon, SVGBackend, ShapeStyle,
};
use plotters::style::{FontStyle, register_font};

use crate::error::{Error, Result};

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static INIT: Once = Once::new();

/// Registers the bundled font as `sans-serif` (once per process).
pub fn init_fonts() {
    INIT.call_once(|| {
        // The bundled font is valid, so registration cannot fail; a failure would only cost
        // the text of the figures, never the run.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Runs `draw` on a temporary path beside `path` (same extension, so the backend picks the
/// same format) and renames the finished file over `path` (see `swerve::io::atomic`): a
/// figure appears whole or not at all. Creates `path`'s missing folders.
pub fn draw_atomically<E: From<swerve::Error>>(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let temp = swerve::io::TempPath::new(path)?;
    draw(temp.path())?;
    temp.commit()?;
    Ok(())
}

/// A figure that draws itself on any plotters backend, for [`render`].
pub trait Figure {
    /// Draws on `root`; errors as text.
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), String>;
}

/// A 2-D chart over real axes, as the figures' panels draw on.
pub type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A drawing error of a backend as the text [`Figure::draw_on`] returns.
pub fn drawing_error<E: std::error::Error + Send + Sync>(x: DrawingAreaErrorKind<E>) -> String {
    x.to_string()
}

/// Draws the polygon `outline` filled with `fill` (drawn whatever its `filled` flag), then
/// its outline as a path in `edge` (closed if `outline` is).
pub fn draw_filled_outline<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    outline: Vec<(f64, f64)>,
    fill: ShapeStyle,
    edge: ShapeStyle,
) -> std::result::Result<(), String> {
    chart
        .draw_series([
            Polygon::new(outline.clone(), fill).into_dyn(),
            PathElement::new(outline, edge).into_dyn(),
        ])
        .map_err(drawing_error)?;
    Ok(())
}

/// Points of the plane as plotters coordinates.
pub fn xy(points: &[Vector2<f64>]) -> Vec<(f64, f64)> {
    points.iter().map(|p| (p.x, p.y)).collect()
}

/// Draws the polygon `outline` (first point repeated at the end) filled with `fill`, then
/// its closed outline in `edge`.
pub fn draw_closed_outline<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    outline: &[Vector2<f64>],
    fill: ShapeStyle,
    edge: ShapeStyle,
) -> std::result::Result<(), String> {
    let mut closed = xy(outline);
    closed.extend(closed.first().copied());
    draw_filled_outline(chart, closed, fill, edge)
}

/// Draws `figure` at `path`, `size` pixels, as SVG if the path ends in `.svg` and PNG
/// otherwise: the fonts registered, the missing folders created, the file written
/// atomically ([`draw_atomically`]).
pub fn render(figure: &impl Figure, path: &Path, size: (u32, u32)) -> Result<()> {
    init_fonts();
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|source| Error::Io {
            path: parent.display().to_string(),
            source,
        })?;
    }
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    draw_atomically(path, |temp| {
        let drawn = if svg {
            figure.draw_on(SVGBackend::new(temp, size).into_drawing_area())
        } else {
            figure.draw_on(BitMapBackend::new(temp, size).into_drawing_area())
        };
        drawn.map_err(|why| Error::Plot {
            path: path.display().to_string(),
            why,
        })
    })
}
