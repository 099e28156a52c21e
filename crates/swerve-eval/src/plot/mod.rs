//! Figures (PNG/SVG) with plotters. Text is drawn with the bundled DejaVu Sans, so no system
//! fonts are needed; call [`init_fonts`] (idempotent) before drawing.

pub mod arm;
pub mod chart;
pub mod cloud;
pub mod grid;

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
