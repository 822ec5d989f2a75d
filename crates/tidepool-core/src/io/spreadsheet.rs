//! CSV that a spreadsheet opens without running anything: OWASP's rule against CSV
//! injection. A cell that begins with `=`, `+`, `-`, `@`, tab or carriage return is taken
//! as a formula by Excel, LibreOffice and Google Sheets, so it gets a leading `'`; a cell
//! that is a plain decimal number (`-1.5`, `+3e-2`) stays as it is, so numbers stay numbers.

use std::borrow::Cow;

use serde::Serialize;

/// True for a plain decimal number: optional sign, digits with an optional fraction, an
/// optional exponent. Such a cell is read as a number, never as a formula.
fn is_plain_number(s: &str) -> bool {
    let b = s.as_bytes();
    let mut i = 0;
    let digits = |i: &mut usize| {
        let start = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - start
    };
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let mut n = digits(&mut i);
    if i < b.len() && b[i] == b'.' {
        i += 1;
        n += digits(&mut i);
    }
    if n == 0 {
        return false;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        i += 1;
        if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
            i += 1;
        }
        if digits(&mut i) == 0 {
            return false;
        }
    }
    i == b.len()
}

/// `cell` as a spreadsheet should see it: prefixed with `'` when it would start a formula.
pub fn spreadsheet_cell(cell: &str) -> Cow<'_, str> {
    let risky = matches!(
        cell.as_bytes().first(),
        Some(b'=' | b'+' | b'-' | b'@' | b'\t' | b'\r')
    );
    if risky && !is_plain_number(cell) {
        Cow::Owned(format!("'{cell}"))
    } else {
        Cow::Borrowed(cell)
    }
}

/// `rows` as CSV text with a header from their field names (or `header` when there are no
/// rows; nothing at all when both are empty), every cell passed through [`spreadsheet_cell`].
pub fn spreadsheet_csv<T: Serialize>(rows: &[T], header: &[&str]) -> Result<String, csv::Error> {
    let mut plain = csv::Writer::from_writer(Vec::new());
    if rows.is_empty() && !header.is_empty() {
        plain.write_record(header)?;
    }
    for r in rows {
        plain.serialize(r)?;
    }
    let bytes = plain.into_inner().map_err(|e| e.into_error())?;
    // Read back what serde wrote, cell by cell, so nested and renamed fields are covered too.
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(bytes.as_slice());
    let mut safe = csv::Writer::from_writer(Vec::new());
    for rec in reader.records() {
        let rec = rec?;
        safe.write_record(
            rec.iter()
                .map(spreadsheet_cell)
                .collect::<Vec<_>>()
                .iter()
                .map(|c| c.as_ref()),
        )?;
    }
    let bytes = safe.into_inner().map_err(|e| e.into_error())?;
    String::from_utf8(bytes)
        .map_err(|e| csv::Error::from(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formula_starts_are_neutralised_and_numbers_are_not() {
        for risky in [
            "=HYPERLINK(\"x\")",
            "+SUM(1)",
            "-2+3",
            "@cmd",
            "\tx",
            "\rx",
            "=",
            "-",
            "+-1",
            "-1e",
            "--1",
        ] {
            assert_eq!(spreadsheet_cell(risky), format!("'{risky}"), "{risky:?}");
        }
        for safe in [
            "-1.5", "+3e-2", "-0", "12", "-.5", "1E+9", "text", "", "a=b", "'=x",
        ] {
            assert_eq!(spreadsheet_cell(safe), safe, "{safe:?}");
        }
    }

    #[test]
    fn every_cell_of_a_serialised_row_is_checked_and_the_rest_kept() {
        #[derive(Serialize)]
        struct Row<'a> {
            who: &'a str,
            value: f64,
            note: &'a str,
        }
        let rows = [
            Row {
                who: "=cmd|' /C calc'!A0",
                value: -2.5,
                note: "a, \"b\"",
            },
            Row {
                who: "@x",
                value: 3.0,
                note: "-",
            },
        ];
        let text = spreadsheet_csv(&rows, &[]).unwrap();
        assert_eq!(
            text,
            "who,value,note\n'=cmd|' /C calc'!A0,-2.5,\"a, \"\"b\"\"\"\n'@x,3.0,'-\n"
        );
        let empty: [Row<'_>; 0] = [];
        assert_eq!(
            spreadsheet_csv(&empty, &["who", "value"]).unwrap(),
            "who,value\n"
        );
    }
}
