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

use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend};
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
