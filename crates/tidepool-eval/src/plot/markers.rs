//! Marker shapes that stay distinct in grey print, as one plotters element type so a
//! series (and its legend entry) can use any of them.

use plotters::element::ComposedElement;
use plotters::prelude::*;

/// A marker shape; methods cycle through them in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled upward triangle.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// Downward triangle.
    TriangleDown,
    /// Diagonal cross.
    Cross,
}

/// The shapes in the order methods receive them.
pub const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::Square,
    Shape::Triangle,
    Shape::Diamond,
    Shape::TriangleDown,
    Shape::Cross,
];

/// The marker of the `i`-th method (cycles after six).
pub fn method_shape(i: usize) -> Shape {
    SHAPES[i % SHAPES.len()]
}

/// A marker element: a filled polygon and its outline, in pixels around a point.
/// Every shape is a polygon (the circle has 20 sides) so that all markers share one
/// concrete type and one series can draw any of them.
pub type Mark<C, DB> = ComposedElement<C, DB, Polygon<(i32, i32)>, PathElement<(i32, i32)>>;

/// Corners of `shape` around the origin, `s` pixels from centre to edge.
fn outline(shape: Shape, s: i32) -> Vec<(i32, i32)> {
    let sf = s as f64;
    match shape {
        Shape::Circle => (0..20)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 20.0;
                ((sf * a.cos()).round() as i32, (sf * a.sin()).round() as i32)
            })
            .collect(),
        Shape::Square => {
            let r = s * 9 / 10;
            vec![(-r, -r), (r, -r), (r, r), (-r, r)]
        }
        Shape::Triangle => vec![(0, -s - 1), (s + 1, s), (-s - 1, s)],
        Shape::TriangleDown => vec![(0, s + 1), (s + 1, -s), (-s - 1, -s)],
        Shape::Diamond => vec![(0, -s - 1), (s + 1, 0), (0, s + 1), (-s - 1, 0)],
        Shape::Cross => {
            // An X of bars about a third of the size wide.
            let w = (s / 3).max(1);
            vec![
                (0, -w),
                (s - w, -s),
                (s, -s + w),
                (w, 0),
                (s, s - w),
                (s - w, s),
                (0, w),
                (-s + w, s),
                (-s, s - w),
                (-w, 0),
                (-s, -s + w),
                (-s + w, -s),
            ]
        }
    }
}

/// A marker of `shape` at `at`, `size` pixels from centre to edge, filled with `color`
/// and outlined in black so that light colours stay visible on white. Works in data
/// coordinates (series) and in pixels (legend entries) alike.
pub fn mark<C, DB: DrawingBackend>(at: C, shape: Shape, size: i32, color: RGBColor) -> Mark<C, DB> {
    let pts = outline(shape, size);
    let mut ring = pts.clone();
    ring.push(pts[0]);
    EmptyElement::at(at)
        + Polygon::new(pts, color.filled())
        + PathElement::new(ring, BLACK.stroke_width(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shape_draws_pixels_at_its_place() {
        for shape in SHAPES {
            let (w, h) = (21u32, 21u32);
            let mut buf = vec![255u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                root.draw(&mark((10, 10), shape, 5, RGBColor(0, 114, 178)))
                    .unwrap();
                root.present().unwrap();
            }
            let centre = &buf[((10 * w + 10) * 3) as usize..][..3];
            assert_ne!(centre, [255, 255, 255], "{shape:?} left its centre blank");
            let corner = &buf[..3];
            assert_eq!(corner, [255, 255, 255], "{shape:?} spilled to the corner");
        }
    }
}
