//! End to end: the example files under tests/data/io (made by tests/data/io/make_files.py),
//! round trips through real files, and properties over random grids, values and text.

use std::path::PathBuf;

use proptest::prelude::*;
use rand::Rng as _;
use tidepool_core::io::{
    duplicate_cells, field_csv, field_json, parse_field_csv, parse_field_json, parse_samples_csv,
    parse_samples_json, read_field_csv, read_field_json, read_samples_csv, read_samples_json,
    samples_csv, samples_json, write_field_csv, write_field_json, write_samples_csv,
};
use tidepool_core::rng::stream;
use tidepool_core::{Cell, Error, Field, Grid, Sample};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/io")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("io_files-{name}"))
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

fn sample(col: usize, row: usize, value: f64) -> Sample {
    Sample {
        cell: Cell::new(col, row),
        value,
    }
}

#[test]
fn paper_field_and_samples_round_trip_bit_exactly_through_files() {
    let g = Grid::paper();
    let mut rng = stream(11, "io_files", 0);
    let values: Vec<f64> = (0..g.len()).map(|_| rng.random_range(0.0..20.0)).collect();
    let field = Field::new(g, values).unwrap();
    let path = scratch("paper_field.csv");
    write_field_csv(&path, &field).unwrap();
    let back = read_field_csv(&path).unwrap();
    assert_eq!(*back.grid(), g);
    assert_eq!(bits(back.values()), bits(field.values()));

    let samples: Vec<Sample> = (0..190)
        .map(|_| {
            let cell = g.cell(rng.random_range(0..g.len()));
            Sample {
                cell,
                value: rng.random_range(0.0..20.0),
            }
        })
        .collect();
    let path = scratch("paper_samples.csv");
    write_samples_csv(&path, &g, &samples).unwrap();
    let back = read_samples_csv(&path, &g).unwrap();
    assert_eq!(
        back.iter().map(|s| s.cell).collect::<Vec<_>>(),
        samples.iter().map(|s| s.cell).collect::<Vec<_>>()
    );
    assert_eq!(
        bits(&back.iter().map(|s| s.value).collect::<Vec<_>>()),
        bits(&samples.iter().map(|s| s.value).collect::<Vec<_>>())
    );

    let path = scratch("paper_field.json");
    write_field_json(&path, &field).unwrap();
    assert_eq!(read_field_json(&path).unwrap(), field);
}

#[test]
fn the_example_files_read_and_agree_with_each_other() {
    let field = read_field_csv(&data("field_4x3.csv")).unwrap();
    let g = field.grid();
    assert_eq!(
        (g.cols(), g.rows(), g.lon0(), g.lat0()),
        (4, 3, -118.5, 34.086)
    );
    // Four 10-decimal longitudes pin the spacing to about a micrometre.
    assert!((g.dx_m() - 10.0).abs() <= 2e-6, "{}", g.dx_m());
    let expected: Vec<f64> = (0..12).map(|i| 1.5 * i as f64 + 0.25).collect();
    assert_eq!(field.values(), expected);

    let json = read_field_json(&data("field_4x3.json")).unwrap();
    assert_eq!(json.values(), field.values());
    assert_eq!(*json.grid(), Grid::new(4, 3, 10.0, -118.5, 34.086).unwrap());

    let samples = read_samples_csv(&data("samples_4x3.csv"), g).unwrap();
    let want = vec![
        sample(0, 2, 3.5),
        sample(1, 2, 4.0),
        sample(1, 1, 2.5),
        sample(1, 2, 4.5),
        sample(3, 0, 0.0),
    ];
    assert_eq!(samples, want);
    assert_eq!(duplicate_cells(&samples), vec![Cell::new(1, 2)]);
    assert_eq!(
        read_samples_json(&data("samples_4x3.json"), g).unwrap(),
        want
    );
}

/// Each malformed example file, the line its error must name, and what it must say.
const BAD_FIELDS: &[(&str, usize, &str)] = &[
    ("field_missing_rows.csv", 9, "expected cell (col 1, row 1)"),
    (
        "field_non_number.csv",
        7,
        "column 3 (value): expected a number, found \"n/a\"",
    ),
    (
        "field_nan.csv",
        10,
        "column 3 (value): expected a finite number, found NaN",
    ),
    ("field_off_grid.csv", 12, "found a point off the grid"),
    (
        "field_two_line_header.csv",
        3,
        "expected 3 header lines, but line 3 is a data row",
    ),
    (
        "field_numeric_header.csv",
        2,
        "expected 3 header lines, but line 2 is a data row",
    ),
    (
        "field_extra_column.csv",
        8,
        "expected 3 columns (longitude,latitude,value), found 4",
    ),
    ("field_empty.csv", 1, "empty file"),
    (
        "field_truncated.csv",
        12,
        "line 2 says rows=3, found 2 latitude rows of 4 cells",
    ),
];

#[test]
fn each_bad_field_file_names_itself_and_the_line() {
    for &(name, line, says) in BAD_FIELDS {
        let e = read_field_csv(&data(name)).unwrap_err();
        let shown = e.to_string();
        assert!(
            matches!(e, Error::Parse { line: l, .. } if l == line),
            "{name}: {shown}"
        );
        assert!(
            shown.contains(&format!("{name}:{line}: ")),
            "{name}: {shown}"
        );
        assert!(shown.contains(says), "{name}: {shown}");
    }
}

#[test]
fn each_bad_sample_file_names_itself_and_the_line() {
    let g = *read_field_csv(&data("field_4x3.csv")).unwrap().grid();
    let cases = [
        (
            "samples_wrong_header.csv",
            1,
            "expected the header line Longitude,Latitude,Total Water Column (m), found \"Longitude,Latitude,Value\"",
        ),
        (
            "samples_non_number.csv",
            3,
            "column 3 (value): expected a number, found \"abc\"",
        ),
        (
            "samples_off_grid.csv",
            4,
            "is not a cell centre of the 4 x 3 grid",
        ),
        ("samples_empty.csv", 1, "empty file"),
    ];
    for (name, line, says) in cases {
        let shown = read_samples_csv(&data(name), &g).unwrap_err().to_string();
        assert!(
            shown.contains(&format!("{name}:{line}: ")),
            "{name}: {shown}"
        );
        assert!(shown.contains(says), "{name}: {shown}");
    }
}

#[test]
fn a_bad_json_value_names_its_line_and_a_missing_file_its_path() {
    let shown = read_field_json(&data("field_bad_value.json"))
        .unwrap_err()
        .to_string();
    assert!(
        shown.contains("field_bad_value.json:15: column "),
        "{shown}"
    );
    assert!(
        shown.contains("invalid type: string \"7.75\", expected f64"),
        "{shown}"
    );

    let missing = data("no_such_file.csv");
    match read_field_csv(&missing) {
        Err(Error::Io { path, source }) => {
            assert_eq!(path, missing);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

/// Grids that round-trip exactly: the spacing is a whole number of millimetres, because the
/// reader rounds the inferred spacing to 1e-6 m.
fn grids() -> impl Strategy<Value = Grid> {
    (
        1usize..8,
        1usize..8,
        1u32..10_000_000,
        -179.0f64..179.0,
        -80.0f64..80.0,
    )
        .prop_map(|(cols, rows, mm, lon0, lat0)| {
            Grid::new(cols, rows, f64::from(mm) / 1000.0, lon0, lat0).unwrap()
        })
}

fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn fields() -> impl Strategy<Value = Field> {
    grids().prop_flat_map(|g| {
        prop::collection::vec(finite(), g.len())
            .prop_map(move |values| Field::new(g, values).unwrap())
    })
}

fn grid_and_samples() -> impl Strategy<Value = (Grid, Vec<Sample>)> {
    grids().prop_flat_map(|g| {
        let one = (0..g.len(), finite()).prop_map(move |(i, value)| Sample {
            cell: g.cell(i),
            value,
        });
        (Just(g), prop::collection::vec(one, 0..20))
    })
}

proptest! {
    #[test]
    fn any_finite_field_round_trips_through_csv_and_json(field in fields()) {
        let back = parse_field_csv(&field_csv(&field), "p.csv").unwrap();
        prop_assert_eq!(back.grid(), field.grid());
        prop_assert_eq!(bits(back.values()), bits(field.values()));
        let back = parse_field_json(&field_json(&field), "p.json").unwrap();
        prop_assert_eq!(back.grid(), field.grid());
        prop_assert_eq!(bits(back.values()), bits(field.values()));
    }

    #[test]
    fn any_finite_samples_round_trip_through_csv_and_json((g, samples) in grid_and_samples()) {
        let back = parse_samples_csv(&samples_csv(&g, &samples), &g, "p.csv").unwrap();
        prop_assert_eq!(back.len(), samples.len());
        for (a, b) in back.iter().zip(&samples) {
            prop_assert_eq!(a.cell, b.cell);
            prop_assert_eq!(a.value.to_bits(), b.value.to_bits());
        }
        let back = parse_samples_json(&samples_json(&samples), &g, "p.json").unwrap();
        prop_assert_eq!(back.len(), samples.len());
        for (a, b) in back.iter().zip(&samples) {
            prop_assert_eq!(a.cell, b.cell);
            prop_assert_eq!(a.value.to_bits(), b.value.to_bits());
        }
    }

    #[test]
    fn random_text_never_panics(text in any::<String>(), numeric in "[-0-9.,eEnaNif \r\n]{0,300}") {
        let g = Grid::paper();
        for t in [&text, &numeric, &format!("a\nb\nc\n{numeric}")] {
            let _ = parse_field_csv(t, "r");
            let _ = parse_samples_csv(t, &g, "r");
            let _ = parse_samples_csv(&format!("Longitude,Latitude,Total Water Column (m)\n{t}"), &g, "r");
            let _ = parse_field_json(t, "r");
            let _ = parse_samples_json(t, &g, "r");
        }
    }

    #[test]
    fn edited_files_never_panic(field in fields(), at in any::<prop::sample::Index>(), cut in 0usize..40, insert in "[-0-9.,e\n ]{0,10}") {
        // The written files are ASCII, so every byte offset is a char boundary.
        for text in [field_csv(&field), field_json(&field)] {
            let start = at.index(text.len() + 1);
            let end = (start + cut).min(text.len());
            let edited = format!("{}{insert}{}", &text[..start], &text[end..]);
            let _ = parse_field_csv(&edited, "e");
            let _ = parse_field_json(&edited, "e");
            let _ = parse_samples_csv(&edited, field.grid(), "e");
        }
    }
}
