//! Figures (PNG/SVG) with plotters. Text is drawn with the bundled DejaVu Sans, so no system
//! fonts are needed; call [`init_fonts`] (idempotent) before drawing. Every figure is drawn to
//! a temporary file beside its path and renamed into place ([`draw_atomically`]), as every
//! output of the project is.

pub mod arm;
pub mod chart;
pub mod cloud;
pub mod grid;

use std::path::Path;
use std::sync::Once;

use plotters::style::{FontStyle, register_font};

pub mod scene;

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
