//! Shared pieces of the text formats: numbered lines, numeric rows, whole-file read and write.

use std::path::Path;

use crate::{Error, Result};

/// Longest piece of offending input quoted in a message, so random text cannot blow it up.
const QUOTE_MAX: usize = 40;

/// The lines of `text` numbered from 1, without a leading byte-order mark or trailing blank
/// lines (files often end with one or more newlines, and spreadsheets add the mark).
pub(super) fn numbered_lines(text: &str) -> Vec<(usize, &str)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
    while lines.last().is_some_and(|(_, l)| l.trim().is_empty()) {
        lines.pop();
    }
    lines
}

/// `s` in quotes, shortened when long.
pub(super) fn quote(s: &str) -> String {
    let short: String = s.chars().take(QUOTE_MAX).collect();
    if short.len() < s.len() {
        format!("{short:?}...")
    } else {
        format!("{short:?}")
    }
}

/// True when every comma-separated field of `line` is a number and there are at least two:
/// such a line is a data row, so a header line that looks like this means a header is missing.
pub(super) fn looks_like_data(line: &str) -> bool {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    fields.len() >= 2 && fields.iter().all(|f| f.parse::<f64>().is_ok())
}

/// The `N` finite numbers of a data row whose columns are called `names`, or a parse error
/// naming the line, the column and what was expected.
pub(super) fn parse_row<const N: usize>(
    source_name: &str,
    line_no: usize,
    line: &str,
    names: [&str; N],
) -> Result<[f64; N]> {
    let layout = names.join(",");
    if line.trim().is_empty() {
        return Err(Error::parse(
            source_name,
            line_no,
            format!("empty line; expected a data row {layout}"),
        ));
    }
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != N {
        return Err(Error::parse(
            source_name,
            line_no,
            format!("expected {N} columns ({layout}), found {}", fields.len()),
        ));
    }
    let mut row = [0.0; N];
    for (j, (field, name)) in fields.iter().zip(names).enumerate() {
        let v: f64 = field.parse().map_err(|_| {
            Error::parse(
                source_name,
                line_no,
                format!(
                    "column {} ({name}): expected a number, found {}",
                    j + 1,
                    quote(field)
                ),
            )
        })?;
        if !v.is_finite() {
            return Err(Error::parse(
                source_name,
                line_no,
                format!(
                    "column {} ({name}): expected a finite number, found {v}",
                    j + 1
                ),
            ));
        }
        row[j] = v;
    }
    Ok(row)
}

/// The core error of an I/O failure on `path`, for `map_err`.
pub(super) fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The whole of the file at `path` as text.
pub(super) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(io_error(path))
}

/// Writes `text` to the file at `path`, replacing it.
pub(super) fn write_text(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(io_error(path))
}

/// The name used for `path` in messages.
pub(super) fn source_name(path: &Path) -> String {
    path.display().to_string()
}

/// The 1-based line of byte `offset` in `text` (clamped to its end): how a parser's span is
/// named in an error.
pub fn line_at(text: &str, offset: usize) -> usize {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    text[..end].matches('\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_numbered_from_one_and_trailing_blanks_dropped() {
        let text = "\u{feff}a\r\nb\n\n  \n";
        assert_eq!(numbered_lines(text), vec![(1, "a"), (2, "b")]);
        assert_eq!(numbered_lines("a\n\nb"), vec![(1, "a"), (2, ""), (3, "b")]);
        assert!(numbered_lines("").is_empty());
    }

    #[test]
    fn data_rows_are_recognised() {
        assert!(looks_like_data("1,2,3"));
        assert!(looks_like_data(" -118.5 , 34.086 ,NaN"));
        assert!(!looks_like_data("Longitude,Latitude,Value"));
        assert!(!looks_like_data("cols=41,rows=21"));
        assert!(!looks_like_data("42"));
        assert!(!looks_like_data(""));
    }

    #[test]
    fn rows_parse_with_whitespace_and_reject_bad_fields() {
        let names = ["a", "b"];
        assert_eq!(
            parse_row("f", 3, " 1.5 ,\t-2 ", names).unwrap(),
            [1.5, -2.0]
        );
        let e = parse_row("f", 3, "1,x", names).unwrap_err().to_string();
        assert_eq!(e, "f:3: column 2 (b): expected a number, found \"x\"");
        let e = parse_row("f", 4, "1,inf", names).unwrap_err().to_string();
        assert_eq!(e, "f:4: column 2 (b): expected a finite number, found inf");
        let e = parse_row("f", 5, "1,2,3", names).unwrap_err().to_string();
        assert_eq!(e, "f:5: expected 2 columns (a,b), found 3");
        let e = parse_row("f", 6, " ", names).unwrap_err().to_string();
        assert_eq!(e, "f:6: empty line; expected a data row a,b");
    }

    #[test]
    fn long_quotes_are_shortened() {
        let long = "y".repeat(100);
        assert_eq!(quote(&long), format!("{:?}...", "y".repeat(40)));
        assert_eq!(quote("ab"), "\"ab\"");
    }

    #[test]
    fn line_at_counts_lines_from_one_and_clamps() {
        let t = "a\nbé\nc";
        assert_eq!(
            (line_at(t, 0), line_at(t, 2), line_at(t, 4), line_at(t, 99)),
            (1, 2, 2, 3)
        );
    }
}
