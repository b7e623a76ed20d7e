//! Figures: x-z heat maps of grid fields (seed Figs. 4-7; [`field`]), line plots, stability
//! maps and work-precision diagrams (particle temperature profile vs Schumann, bubble diameter
//! vs t, ...; [`lines`]), and animated GIFs of porosity and gas temperature ([`animation`]).
//! Every item is re-exported here: `crate::plot::line_plot_png` and so on.
//!
//! Text needs a font: plotters is built with its `ab_glyph` feature and a subset of DejaVu Sans
//! shipped in `assets/fonts/` (licence beside it) is registered on first use, so plots render
//! the same everywhere, with no system fonts.

use crate::analysis::AnalysisError;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::OnceLock;
use thiserror::Error;

/// Font shipped with the crate (DejaVu Sans, Basic Latin + Latin-1 + Greek subset).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");
const FAMILY: &str = "sans-serif";

#[derive(Debug, Error)]
pub enum PlotError {
    #[error(transparent)]
    Field(#[from] AnalysisError),
    #[error("drawing `{path}` failed: {msg}")]
    Draw { path: String, msg: String },
    #[error("the embedded font could not be loaded")]
    Font,
    #[error("nothing to plot: {0}")]
    Empty(&'static str),
}

fn ensure_font() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

fn draw_err(path: &Path) -> impl Fn(Box<dyn std::error::Error + '_>) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

/// Map a plotters result into [`PlotError::Draw`] naming the file.
macro_rules! tryd {
    ($path:expr, $e:expr) => {
        $e.map_err(|e| $crate::plot::draw_err($path)(Box::new(e)))?
    };
}

/// A picture (PNG or GIF) drawn into a temporary file beside its path and renamed into place by
/// [`commit`] once complete, so a full disk or an error never leaves a half or empty picture; the
/// temporary file is removed on drop unless committed. Declare it before the drawing area:
/// locals drop in reverse order, so the backend's own write on drop lands in the temporary
/// file, which is then removed.
///
/// [`commit`]: TmpImage::commit
struct TmpImage<'a> {
    path: &'a Path,
    tmp: std::path::PathBuf,
    done: bool,
}

impl<'a> TmpImage<'a> {
    /// A temporary PNG beside `path`.
    fn png(path: &'a Path) -> TmpImage<'a> {
        // The image encoder picks the format by the extension: keep `.png` last.
        TmpImage::with_ext(path, "tmp.png")
    }

    fn with_ext(path: &'a Path, ext: &str) -> TmpImage<'a> {
        let tmp = crate::atomic::temp_beside(path, ext);
        TmpImage {
            path,
            tmp,
            done: false,
        }
    }

    fn commit(mut self) -> Result<(), PlotError> {
        std::fs::rename(&self.tmp, self.path).map_err(|e| PlotError::Draw {
            path: self.path.display().to_string(),
            msg: e.to_string(),
        })?;
        self.done = true;
        Ok(())
    }
}

impl Drop for TmpImage<'_> {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

mod animation;
mod field;
mod lines;

pub use animation::{animate_gif, AnimFrame, ANIMATION_FRAME_MS, MAX_ANIMATION_FRAMES};
pub use field::{
    field_snapshot_png, multi_snapshot_png, snapshot_panels_png, viridis, xz_plane, DepthSlice,
};
pub use lines::{
    category_map_png, line_plot_png, work_precision_png, CategoryMap, CategoryPanel, Series,
    SeriesStyle, WorkPrecisionPanel, LINE_PLOT_SIZE,
};
