//! Writing one figure to both SVG and PNG from a single drawing function, and the
//! errors that can come of it.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

/// What can go wrong while drawing or writing a figure; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output directory could not be created.
    #[error("{path}: {source}")]
    Io {
        /// The directory or file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// plotters failed while drawing or encoding (including a missing font).
    #[error("{path}: drawing failed: {source}")]
    Draw {
        /// The figure file being written.
        path: PathBuf,
        /// plotters' error, boxed because each backend has its own error type.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The data cannot be drawn (empty, non-finite, or an empty value range).
    #[error("invalid {what}: {message}")]
    Invalid {
        /// Which input.
        what: String,
        /// Why.
        message: String,
    },
}

impl PlotError {
    /// An invalid-input error for `what`.
    pub fn invalid(what: &str, message: impl Into<String>) -> Self {
        PlotError::Invalid {
            what: what.to_string(),
            message: message.into(),
        }
    }
}

/// The drawing result of a backend `DB`.
pub(crate) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A figure that can draw itself on any plotters backend, so SVG and PNG share code.
pub(crate) trait Figure {
    /// Pixel size of the image.
    fn size(&self) -> (u32, u32);
    /// Draws everything on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// `stem` with `.ext` appended (not replaced: a stem like `fig3.v4` keeps its dot).
pub fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut s = OsString::from(stem.as_os_str());
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// An axis tick label: at most three decimals, trailing zeros dropped ("20", "0.05").
pub(crate) fn tick(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

fn draw_err<E: std::error::Error + Send + Sync + 'static>(path: &Path, e: E) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        source: Box::new(e),
    }
}

fn render<DB: DrawingBackend>(fig: &impl Figure, root: DrawingArea<DB, Shift>) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    fig.draw(&root)?;
    root.present()
}

/// Writes `stem.svg` and `stem.png`, creating the parent directory if needed.
pub(crate) fn write_both(fig: &impl Figure, stem: &Path) -> Result<(), PlotError> {
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let svg = with_suffix(stem, "svg");
    render(fig, SVGBackend::new(&svg, fig.size()).into_drawing_area())
        .map_err(|e| draw_err(&svg, e))?;
    let png = with_suffix(stem, "png");
    render(
        fig,
        BitMapBackend::new(&png, fig.size()).into_drawing_area(),
    )
    .map_err(|e| draw_err(&png, e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_drop_trailing_zeros() {
        let t = |v: f64| tick(&v);
        assert_eq!(
            [t(20.0), t(0.05), t(2.5), t(-0.0001), t(150.0)],
            ["20", "0.05", "2.5", "0", "150"]
        );
    }

    #[test]
    fn suffix_is_appended_not_substituted() {
        assert_eq!(
            with_suffix(Path::new("out/fig3.v4"), "svg"),
            PathBuf::from("out/fig3.v4.svg")
        );
    }

    /// Text in PNGs needs a system font (plotters' `ttf` feature finds it through
    /// fontconfig); without one, drawing text fails or leaves the image blank. This
    /// draws a word into a white buffer and checks that dark pixels appeared.
    #[test]
    fn png_backend_renders_text_with_a_system_font() {
        let (w, h) = (120u32, 40u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.draw_text(
                "Tidepool",
                &("sans-serif", 20).into_font().color(&BLACK),
                (5, 5),
            )
            .expect("a sans-serif system font for PNG text");
            root.present().unwrap();
        }
        let dark = buf.chunks(3).filter(|p| p.iter().all(|&c| c < 100)).count();
        assert!(dark > 50, "only {dark} dark pixels: text did not render");
    }
}
