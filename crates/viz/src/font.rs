//! The bundled font: plots must not depend on what fonts a machine has installed.

use std::sync::OnceLock;

use plotters::style::{FontStyle, register_font};

use crate::PlotError;

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans-LICENSE.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Register the bundled font as plotters' "sans-serif" (once per process).
pub(crate) fn register() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        [FontStyle::Normal, FontStyle::Bold]
            .into_iter()
            .all(|style| register_font("sans-serif", style, DEJAVU_SANS).is_ok())
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// The bundled font as a face for drawing text on images.
pub(crate) fn face() -> Result<ab_glyph::FontRef<'static>, PlotError> {
    ab_glyph::FontRef::try_from_slice(DEJAVU_SANS).map_err(|_| PlotError::Font)
}
