//! Colour-blind-safe colours: viridis for values, Okabe-Ito for categories (methods).

use plotters::style::RGBColor;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};

/// Colour of a value that is not a finite number (mid grey: outside viridis).
pub const NAN_COLOR: RGBColor = RGBColor(128, 128, 128);

/// Viridis colour of `v` on the fixed scale `vmin..vmax` (clamped at both ends), so
/// the same value has the same colour in every figure. Needs `vmin < vmax`.
pub fn viridis(v: f64, vmin: f64, vmax: f64) -> RGBColor {
    if !v.is_finite() || !vmin.is_finite() || !vmax.is_finite() || vmin >= vmax {
        return NAN_COLOR;
    }
    ViridisRGB.get_color_normalized(v.clamp(vmin, vmax), vmin, vmax)
}

/// The Okabe-Ito palette (Okabe & Ito 2008), ordered for white backgrounds: yellow,
/// the faintest on white, comes last.
pub const OKABE_ITO: [RGBColor; 8] = [
    RGBColor(230, 159, 0),   // orange
    RGBColor(0, 114, 178),   // blue
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
    RGBColor(240, 228, 66),  // yellow
];

/// The colour of the `i`-th method (cycles after eight).
pub fn method_color(i: usize) -> RGBColor {
    OKABE_ITO[i % OKABE_ITO.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_runs_dark_purple_to_yellow_and_clamps() {
        assert_eq!(viridis(0.0, 0.0, 20.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(20.0, 0.0, 20.0), RGBColor(254, 232, 37));
        assert_eq!(viridis(-5.0, 0.0, 20.0), viridis(0.0, 0.0, 20.0));
        assert_eq!(viridis(25.0, 0.0, 20.0), viridis(20.0, 0.0, 20.0));
        assert_eq!(viridis(f64::NAN, 0.0, 20.0), NAN_COLOR);
        assert_eq!(viridis(1.0, 2.0, 2.0), NAN_COLOR);
        // Lightness rises monotonically: the property that keeps it readable in grey.
        let luma = |c: RGBColor| 0.299 * c.0 as f64 + 0.587 * c.1 as f64 + 0.114 * c.2 as f64;
        let l: Vec<f64> = (0..=20)
            .map(|v| luma(viridis(v as f64, 0.0, 20.0)))
            .collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "{l:?}");
    }

    #[test]
    fn methods_get_distinct_colours() {
        let c: std::collections::HashSet<_> = (0..8)
            .map(|i| {
                let RGBColor(r, g, b) = method_color(i);
                (r, g, b)
            })
            .collect();
        assert_eq!(c.len(), 8);
        assert_eq!(method_color(8), method_color(0));
    }
}
