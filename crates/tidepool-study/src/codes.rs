//! Who may join, and what text is accepted: participant codes are normalised (trim, Unicode
//! NFC, lower case) and limited to letters, digits, `.`, `_` and `-`, so `Case` and `case` are
//! one participant and a code is also a safe, unique folder name; an optional roster lists
//! the only codes that may join; names and survey answers must be printable text.

use std::collections::HashMap;
use std::path::Path;

use unicode_normalization::UnicodeNormalization as _;

use crate::error::{Result, StudyError, bad};

/// Longest participant code, in characters.
pub const MAX_CODE_CHARS: usize = 64;
/// Longest name, in characters.
pub const MAX_NAME_CHARS: usize = 200;
/// Longest free-text survey answer, in characters (the page's limit too: served by `/api/study`).
pub const MAX_TEXT_CHARS: usize = 4000;

/// The normal form of a participant code, or why it is not one: trimmed, NFC, lower-cased
/// (Unicode lowercase, which equals case folding but for a few letters such as `ß`), then
/// 1..=64 letters, digits, `.`, `_` or `-`, beginning with a letter or digit (so no code is
/// `.`, `..` or a spreadsheet formula). Zero-width, bidi and control characters are refused.
pub fn normalise_code(raw: &str) -> Result<String> {
    let trimmed = raw.trim();
    if trimmed.is_empty() {
        return Err(bad("the participant code is empty"));
    }
    let folded: String = trimmed.nfc().flat_map(char::to_lowercase).collect();
    let code: String = folded.nfc().collect();
    let n = code.chars().count();
    if n > MAX_CODE_CHARS {
        return Err(bad(format!(
            "the participant code is {n} characters long; at most {MAX_CODE_CHARS} are allowed"
        )));
    }
    if let Some(c) = code
        .chars()
        .find(|&c| !(c.is_alphanumeric() || matches!(c, '.' | '_' | '-')))
    {
        let what = if c.is_control() {
            "a control character".to_string()
        } else if is_format(c) {
            format!("an invisible character (U+{:04X})", c as u32)
        } else {
            format!("{c:?}")
        };
        return Err(bad(format!(
            "the participant code contains {what}; use letters, digits, '.', '_' and '-' only"
        )));
    }
    if !code.chars().next().is_some_and(char::is_alphanumeric) {
        return Err(bad(
            "the participant code must begin with a letter or a digit",
        ));
    }
    Ok(code)
}

/// Unicode format characters (category Cf: zero-width, bidi controls, soft hyphen, BOM, tags)
/// and the line and paragraph separators: invisible in a table, able to reorder or hide text.
fn is_format(c: char) -> bool {
    matches!(c as u32,
        0x00AD | 0x0600..=0x0605 | 0x061C | 0x06DD | 0x070F | 0x0890..=0x0891 | 0x08E2
        | 0x180E | 0x200B..=0x200F | 0x2028..=0x202E | 0x2060..=0x2064 | 0x2066..=0x206F
        | 0xFEFF | 0xFFF9..=0xFFFB | 0x110BD | 0x110CD | 0x13430..=0x1343F
        | 0x1BCA0..=0x1BCA3 | 0x1D173..=0x1D17A | 0xE0001 | 0xE0020..=0xE007F)
}

/// Checks that `text` is printable and at most `max` characters: no control characters (but
/// newline and tab when `multiline`), no format characters (but the joiners U+200C and U+200D,
/// which emoji and some scripts need, in multi-line answers).
pub fn check_printable(what: &str, text: &str, max: usize, multiline: bool) -> Result<()> {
    let n = text.chars().count();
    if n > max {
        return Err(bad(format!(
            "{what} is {n} characters long; at most {max} are allowed"
        )));
    }
    for c in text.chars() {
        let allowed_control = multiline && matches!(c, '\n' | '\t');
        let allowed_format = multiline && matches!(c, '\u{200C}' | '\u{200D}');
        if c.is_control() && !allowed_control {
            return Err(bad(format!(
                "{what} contains a control character (U+{:04X})",
                c as u32
            )));
        }
        if is_format(c) && !allowed_format {
            return Err(bad(format!(
                "{what} contains an invisible formatting character (U+{:04X})",
                c as u32
            )));
        }
    }
    Ok(())
}

/// A name as stored: trimmed and NFC, printable, at most [`MAX_NAME_CHARS`]; `None` when blank.
pub fn normalise_name(raw: Option<&str>) -> Result<Option<String>> {
    let Some(name) = raw.map(str::trim).filter(|n| !n.is_empty()) else {
        return Ok(None);
    };
    let name: String = name.nfc().collect();
    check_printable("the name", &name, MAX_NAME_CHARS, false)?;
    Ok(Some(name))
}

/// A free-text survey answer as stored: NFC, CR LF as LF, printable, at most [`MAX_TEXT_CHARS`].
pub fn normalise_answer(what: &str, raw: &str) -> Result<String> {
    let text: String = raw.replace("\r\n", "\n").nfc().collect();
    check_printable(what, &text, MAX_TEXT_CHARS, true)?;
    Ok(text)
}

/// The codes allowed to join, each in normal form.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Roster {
    codes: std::collections::HashSet<String>,
}

impl Roster {
    /// Parses a roster: one code a line; blank lines and lines starting with `#` are skipped.
    /// A bad or repeated code (after normalisation) is an error naming `source` and the line.
    pub fn parse(source: &str, text: &str) -> Result<Roster> {
        let mut seen: HashMap<String, usize> = HashMap::new();
        for (i, line) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let code = normalise_code(line)
                .map_err(|e| StudyError::Config(format!("{source}, line {line_no}: {e}")))?;
            if let Some(first) = seen.insert(code.clone(), line_no) {
                return Err(StudyError::Config(format!(
                    "{source}, line {line_no}: the code {code:?} is already on line {first}"
                )));
            }
        }
        if seen.is_empty() {
            return Err(StudyError::Config(format!(
                "{source}: the roster lists no codes"
            )));
        }
        Ok(Roster {
            codes: seen.into_keys().collect(),
        })
    }

    /// Reads and parses the roster file at `path`.
    pub fn read(path: &Path) -> Result<Roster> {
        let text = std::fs::read_to_string(path).map_err(|source| StudyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Roster::parse(&path.display().to_string(), &text)
    }

    /// True when the code (in normal form) is listed.
    pub fn contains(&self, code: &str) -> bool {
        self.codes.contains(code)
    }

    /// Number of codes.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// True for a roster without codes (never the case for a parsed one).
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_trimmed_composed_and_lower_cased() {
        assert_eq!(normalise_code("  Case ").unwrap(), "case");
        assert_eq!(normalise_code("CASE-P3").unwrap(), "case-p3");
        // "é" decomposed (e + combining acute) and composed are one code.
        assert_eq!(
            normalise_code("Re\u{301}my").unwrap(),
            normalise_code("Rémy").unwrap()
        );
        assert_eq!(normalise_code("P01.a_b").unwrap(), "p01.a_b");
    }

    #[test]
    fn codes_with_invisible_or_unsafe_characters_are_refused() {
        for (raw, says) in [
            ("", "empty"),
            ("   ", "empty"),
            ("a\u{200B}b", "invisible"),
            ("a\u{202E}b", "invisible"),
            ("\u{FEFF}abc", "invisible"),
            ("a\u{0}b", "control"),
            ("a\u{7}b", "control"),
            ("a b", "' '"),
            ("../x", "'/'"),
            ("..", "begin with a letter"),
            ("-SUM(1)", "'('"),
            ("-x", "begin with a letter"),
            ("=1", "'='"),
        ] {
            let e = normalise_code(raw).unwrap_err().to_string();
            assert!(e.contains(says), "{raw:?}: {e}");
        }
        let long = "x".repeat(65);
        assert!(
            normalise_code(&long)
                .unwrap_err()
                .to_string()
                .contains("at most 64")
        );
        assert!(normalise_code(&"x".repeat(64)).is_ok());
    }

    #[test]
    fn names_and_answers_must_be_printable() {
        assert_eq!(
            normalise_name(Some("  Ann ")).unwrap().as_deref(),
            Some("Ann")
        );
        assert_eq!(normalise_name(Some("   ")).unwrap(), None);
        assert!(normalise_name(Some("A\u{0}nn")).is_err());
        assert!(normalise_name(Some("A\u{7}nn")).is_err());
        assert!(normalise_name(Some("A\u{202E}nn")).is_err());
        assert!(normalise_name(Some(&"n".repeat(201))).is_err());
        assert_eq!(
            normalise_answer("a", "one\r\ntwo\tthree").unwrap(),
            "one\ntwo\tthree"
        );
        assert!(normalise_answer("a", "x\u{1b}[31m").is_err());
        assert!(normalise_answer("a", "family \u{1F468}\u{200D}\u{1F469}").is_ok());
        assert!(normalise_answer("a", &"x".repeat(4001)).is_err());
    }

    #[test]
    fn roster_errors_name_the_line() {
        let r = Roster::parse("r.txt", "# codes\nP01\n\n p02 \n").unwrap();
        assert!(r.contains("p01") && r.contains("p02") && r.len() == 2);
        let e = Roster::parse("r.txt", "P01\nbad code\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.txt, line 2"), "{e}");
        let e = Roster::parse("r.txt", "P01\np01\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2") && e.contains("already on line 1"),
            "{e}"
        );
        assert!(Roster::parse("r.txt", "# none\n").is_err());
    }
}
