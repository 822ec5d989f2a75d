//! Each figure function writes a non-empty SVG and PNG whose SVG carries its texts.
//! Set `TIDEPOOL_KEEP_PLOTS=1` to keep the files (their directory is printed).

use std::path::{Path, PathBuf};

use tidepool_core::{Cell, Field, Grid};

use super::*;

struct OutDir(PathBuf);

impl OutDir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("tidepool-plot-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        OutDir(dir)
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if std::env::var_os("TIDEPOOL_KEEP_PLOTS").is_some() {
            eprintln!("plots kept in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Reads `stem.svg` and `stem.png`, checks both are real images, returns the SVG text.
fn read_both(stem: &Path) -> String {
    let png = std::fs::read(with_suffix(stem, "png")).unwrap();
    assert!(png.len() > 1000, "PNG of {} bytes", png.len());
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(with_suffix(stem, "svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    svg
}

/// The trimmed contents of every `<text>` element of an SVG written by plotters.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

fn assert_has_texts(svg: &str, wanted: &[&str]) {
    let texts = svg_texts(svg);
    for w in wanted {
        assert!(
            texts.iter().any(|t| t == w),
            "SVG lacks text {w:?}; has {texts:?}"
        );
    }
}

fn example_field() -> Field {
    let g = Grid::paper();
    let values = g
        .cells()
        .map(|c| {
            let [x, y] = g.xy_m(c);
            10.0 + 10.0 * ((x / 70.0).sin() * (y / 50.0).cos())
        })
        .collect();
    Field::new(g, values).unwrap()
}

#[test]
fn field_figure_writes_both_formats_with_its_texts() {
    let dir = OutDir::new("field");
    let field = example_field();
    let path = vec![
        Cell::new(0, 20),
        Cell::new(12, 3),
        Cell::new(30, 17),
        Cell::new(40, 0),
    ];
    let samples: Vec<Cell> = (0..=12).map(|i| Cell::new(i, 20 - (17 * i) / 12)).collect();
    let fig = FieldFigure {
        path,
        samples,
        ..FieldFigure::new("Field 3: GP draw, entropy planner")
    };
    let stem = dir.0.join("field3");
    field_figure(&field, &fig, &stem).unwrap();
    let svg = read_both(&stem);
    assert_has_texts(
        &svg,
        &[
            "Field 3: GP draw, entropy planner",
            "east (m)",
            "north (m)",
            "algae content (chlorophyll, ug/L)",
            "0",
            "20",
        ],
    );
    // The map is one embedded bitmap (not a rectangle per cell); the colour bar's steps.
    assert_eq!(svg.matches("<image").count(), 1);
    assert!(svg.matches("<rect").count() >= 200);
}

/// Every cell's colour covers the pixels of its own square of the map, north up, at any
/// bitmap size (including sizes that do not divide evenly).
#[test]
fn the_field_bitmap_puts_each_cell_in_its_own_square() {
    let field = example_field();
    let g = field.grid();
    for (w, h) in [(41, 21), (410, 210), (300, 154), (97, 53)] {
        let buf = crate::plot::heatmap::field_bitmap(&field, 0.0, 20.0, w, h);
        assert_eq!(buf.len(), (w * h * 3) as usize);
        for c in g.cells() {
            // The pixel under the centre of cell c.
            let px = ((c.col as f64 + 0.5) / g.cols() as f64 * w as f64) as u32;
            let py = ((g.rows() - 1 - c.row) as f64 + 0.5) / g.rows() as f64 * h as f64;
            let at = ((py as u32 * w + px) * 3) as usize;
            let want = crate::plot::colormap::viridis(field.at(c), 0.0, 20.0);
            assert_eq!(
                &buf[at..at + 3],
                &[want.0, want.1, want.2],
                "{c} at {w}x{h}"
            );
        }
    }
}

#[test]
fn field_figure_rejects_bad_scales_and_cells() {
    let dir = OutDir::new("field-bad");
    let field = example_field();
    let stem = dir.0.join("bad");
    let flat = FieldFigure {
        vmin: 5.0,
        vmax: 5.0,
        ..FieldFigure::new("x")
    };
    let err = field_figure(&field, &flat, &stem).unwrap_err();
    assert!(err.to_string().contains("colour scale"), "{err}");
    let off = FieldFigure {
        samples: vec![Cell::new(41, 0)],
        ..FieldFigure::new("x")
    };
    let err = field_figure(&field, &off, &stem).unwrap_err();
    assert!(err.to_string().contains("off the 41x21 grid"), "{err}");
    assert!(!with_suffix(&stem, "svg").exists());
}

fn labels(title: &str, x: &str) -> ChartLabels {
    ChartLabels {
        title: title.to_string(),
        x_label: x.to_string(),
        y_label: "RMSE".to_string(),
    }
}

#[test]
fn points_by_field_writes_both_formats_with_its_texts() {
    let dir = OutDir::new("points");
    let methods: Vec<FieldPoints> = ["Human (mean)", "GP+entropy", "GP+entropy+mean", "Random"]
        .iter()
        .enumerate()
        .map(|(m, name)| FieldPoints {
            method: name.to_string(),
            points: (1..=12)
                .map(|f| (f, 0.5 + 0.1 * m as f64 + 0.05 * ((f * 7 + m) % 5) as f64))
                .collect(),
        })
        .collect();
    let stem = dir.0.join("fig3");
    let l = labels("RMSE per field (V4 reconstruction)", "field");
    points_by_field(&methods, &l, &stem).unwrap();
    let svg = read_both(&stem);
    let mut wanted = vec![
        "RMSE per field (V4 reconstruction)",
        "field",
        "RMSE",
        "Human (mean)",
        "GP+entropy",
        "GP+entropy+mean",
        "Random",
    ];
    let ticks: Vec<String> = (1..=12).map(|f| f.to_string()).collect();
    wanted.extend(ticks.iter().map(String::as_str));
    assert_has_texts(&svg, &wanted);
    let err = points_by_field(&[], &l, &stem).unwrap_err();
    assert!(err.to_string().contains("no points"), "{err}");
    let nan = [FieldPoints {
        method: "x".into(),
        points: vec![(1, f64::NAN)],
    }];
    assert!(points_by_field(&nan, &l, &stem).is_err());
}

#[test]
fn series_over_time_writes_both_formats_with_its_texts() {
    let dir = OutDir::new("series");
    let counts: Vec<usize> = (1..=9).map(|k| 20 * k).chain([190]).collect();
    let series: Vec<MethodSeries> = ["GP+entropy", "Random"]
        .iter()
        .enumerate()
        .map(|(m, name)| MethodSeries {
            method: name.to_string(),
            steps: counts
                .iter()
                .map(|&n| {
                    let base = (1.0 + m as f64) * 30.0 / (n as f64).sqrt();
                    StepStats::from_values(n, &[base * 0.8, base, base * 1.3]).unwrap()
                })
                .collect(),
        })
        .collect();
    let stem = dir.0.join("fig5");
    let l = labels("RMSE over time, fields 1-6 (GP model)", "number of samples");
    series_over_time(&series, &l, &stem).unwrap();
    let svg = read_both(&stem);
    assert_has_texts(
        &svg,
        &[
            "RMSE over time, fields 1-6 (GP model)",
            "number of samples",
            "RMSE",
            "GP+entropy",
            "Random",
        ],
    );
    let mut backwards = series.clone();
    backwards[0].steps.swap(0, 1);
    let err = series_over_time(&backwards, &l, &stem).unwrap_err();
    assert!(err.to_string().contains("must increase"), "{err}");
}

#[test]
fn step_stats_summarise_values() {
    let s = StepStats::from_values(40, &[1.0, 4.0, 2.5]).unwrap();
    assert_eq!((s.samples, s.mean, s.min, s.max), (40, 2.5, 1.0, 4.0));
    assert!(StepStats::from_values(40, &[]).is_none());
}

#[test]
fn an_unwritable_path_is_reported_with_the_file() {
    let dir = OutDir::new("unwritable");
    // A regular file where the output directory should be.
    let blocker = dir.0.join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let stem = blocker.join("fig");
    let err = field_figure(&example_field(), &FieldFigure::new("t"), &stem).unwrap_err();
    assert!(err.to_string().contains("file"), "{err}");
    assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
}

/// A grouped boxplot explains boxes in its legend only when it draws some: a chart of
/// markers alone (the acceptance figures) says nothing about quartiles.
#[test]
fn the_box_key_appears_only_beside_boxes() {
    let dir = OutDir::new("boxkey");
    let l = labels("Key", "bin");
    let cats: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
    let points = BoxSeries {
        name: "share".into(),
        style: 0,
        entries: vec![(0, Entry::Point(0.4)), (1, Entry::Point(0.6))],
    };
    let stem = dir.0.join("points");
    grouped_boxplot(&cats, std::slice::from_ref(&points), &l, &stem).unwrap();
    let texts = svg_texts(&read_both(&stem));
    assert!(texts.iter().any(|t| t == "share"), "{texts:?}");
    assert!(!texts.iter().any(|t| t.contains("quartiles")), "{texts:?}");
    let boxes = BoxSeries {
        name: "runs".into(),
        style: 1,
        entries: vec![(
            0,
            Entry::Box(crate::stats::box_stats(&[1.0, 2.0, 3.0, 4.0, 9.0]).unwrap()),
        )],
    };
    let stem = dir.0.join("boxes");
    grouped_boxplot(&cats, &[boxes, points], &l, &stem).unwrap();
    assert_has_texts(
        &read_both(&stem),
        &["box: quartiles, median", "o: outliers"],
    );
}
