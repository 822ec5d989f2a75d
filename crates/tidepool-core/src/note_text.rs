//! Notes that records keep as text ([`crate::gp::FitNote`], [`crate::planner::StepNote`]):
//! reading a text back into the note that printed it.

/// The pieces of `text` between the literal `parts`: `parts[0]` a prefix, the last one a
/// suffix, those between separators found from the left. `None` when `text` has another
/// form. A reader checks what it made by printing it again (see [`read_back`]).
pub(crate) fn holes<'t>(text: &'t str, parts: &[&str]) -> Option<Vec<&'t str>> {
    let (first, rest) = parts.split_first()?;
    let mut t = text.strip_prefix(first)?;
    let mut out = Vec::with_capacity(rest.len());
    for (i, p) in rest.iter().enumerate() {
        if i + 1 == rest.len() {
            out.push(t.strip_suffix(p)?);
        } else {
            let k = t.find(p)?;
            out.push(&t[..k]);
            t = &t[k + p.len()..];
        }
    }
    Some(out)
}

/// The note `read` makes of `text` when it prints as `text` again, else `other(text)`: a
/// record's note reads back as what it says, and is written back byte for byte.
pub(crate) fn read_back<N: std::fmt::Display>(
    text: String,
    read: impl FnOnce(&str) -> Option<N>,
    other: impl FnOnce(String) -> N,
) -> N {
    match read(&text) {
        Some(n) if n.to_string() == text => n,
        _ => other(text),
    }
}

/// A note type kept as its text: serialised as the sentence it prints (its `Display`),
/// read back by its `read` (else as its `Other`), equal to another note when they read the
/// same (the sentence's numbers are rounded, so a note read back equals the one written).
macro_rules! kept_as_text {
    ($note:ident) => {
        impl PartialEq for $note {
            fn eq(&self, other: &Self) -> bool {
                self.to_string() == other.to_string()
            }
        }

        impl From<$note> for String {
            fn from(n: $note) -> String {
                n.to_string()
            }
        }

        impl From<String> for $note {
            fn from(text: String) -> $note {
                $crate::note_text::read_back(text, $note::read, $note::Other)
            }
        }
    };
}
pub(crate) use kept_as_text;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_are_the_text_between_the_parts() {
        assert_eq!(
            holes("start: failed (a (b)) now", &["", ": failed (", ") now"]),
            Some(vec!["start", "a (b)"])
        );
        assert_eq!(holes("x = 1", &["x = ", ""]), Some(vec!["1"]));
        assert_eq!(holes("y = 1", &["x = ", ""]), None);
        assert_eq!(holes("x = 1", &["x = ", ";"]), None);
    }
}
