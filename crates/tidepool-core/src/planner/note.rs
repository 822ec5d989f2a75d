//! Why a waypoint is not the planner's own choice ([`Decision::note`](super::Decision::note),
//! [`StepRecord::note`](crate::record::StepRecord::note)), as data. A record keeps the note
//! as the sentence it prints, so run files read and write as they always did; a sentence of
//! no known form reads back as [`StepNote::Other`].

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::note_text::{holes, kept_as_text};

/// A fallback a planner took, or anything unusual about a step.
///
/// Two notes are equal when they read the same: the record keeps the sentence, whose
/// numbers are rounded, so a note read back equals the one that was written.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(into = "String", from = "String")]
pub enum StepNote {
    /// The GP fit failed: a random waypoint instead.
    FitFailed {
        /// The fit's error, as it said it.
        error: String,
    },
    /// No candidate reveals a new cell with a finite score: a random waypoint.
    NoFiniteCandidate,
    /// No candidate has a finite score (the predictions are NaN): a random waypoint.
    NanPredictions,
    /// `mi`: Sigma_BB + sn2 I over the unrevealed cells is not positive definite even with
    /// the largest jitter: a random waypoint.
    PrecisionFailed {
        /// Unrevealed cells (the order of the matrix).
        cells: usize,
        /// The largest jitter tried.
        jitter: f64,
    },
    /// `mi`: Sigma_BB + sn2 I needed jitter on top of the noise; with the note of the
    /// choice made with it, if any.
    PrecisionJitter {
        /// The jitter added.
        jitter: f64,
        /// The noise variance it was added to.
        sn2: f64,
        /// The choice's own note.
        then: Option<Box<StepNote>>,
    },
    /// A scripted agent's rule gave no move that reveals a cell: a random unrevealed cell.
    NoMove,
    /// A note of no known form (a record written by another version), as written.
    Other(String),
}

const NO_FINITE_CANDIDATE: &str =
    "no candidate reveals a new cell with a finite score; random waypoint";
const NAN_PREDICTIONS: &str =
    "no candidate has a finite score (NaN predictions); random waypoint instead";
const NO_MOVE: &str = "no move by the rule; a random unrevealed cell";

impl StepNote {
    /// The note a sentence of a known form says, or `None`.
    fn read(t: &str) -> Option<StepNote> {
        let num = |s: &str| s.parse::<f64>().ok();
        Some(match t {
            NO_FINITE_CANDIDATE => StepNote::NoFiniteCandidate,
            NAN_PREDICTIONS => StepNote::NanPredictions,
            NO_MOVE => StepNote::NoMove,
            _ => {
                if let Some(h) = holes(t, &["GP fit failed (", "); random waypoint instead"]) {
                    StepNote::FitFailed {
                        error: h[0].to_string(),
                    }
                } else if let Some(h) = holes(
                    t,
                    &[
                        "Sigma_BB + sn2 I over ",
                        " unrevealed cells not positive definite even with jitter ",
                        "; random waypoint",
                    ],
                ) {
                    StepNote::PrecisionFailed {
                        cells: h[0].parse().ok()?,
                        jitter: num(h[1])?,
                    }
                } else {
                    let h = holes(
                        t,
                        &["Sigma_BB + sn2 I needed jitter ", " on top of sn2 ", ""],
                    )?;
                    let (sn2, then) = match h[1].split_once("; ") {
                        Some((sn2, then)) => (sn2, Some(Box::new(then.to_string().into()))),
                        None => (h[1], None),
                    };
                    StepNote::PrecisionJitter {
                        jitter: num(h[0])?,
                        sn2: num(sn2)?,
                        then,
                    }
                }
            }
        })
    }
}

impl fmt::Display for StepNote {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepNote::FitFailed { error } => {
                write!(f, "GP fit failed ({error}); random waypoint instead")
            }
            StepNote::NoFiniteCandidate => f.write_str(NO_FINITE_CANDIDATE),
            StepNote::NanPredictions => f.write_str(NAN_PREDICTIONS),
            StepNote::PrecisionFailed { cells, jitter } => write!(
                f,
                "Sigma_BB + sn2 I over {cells} unrevealed cells not positive definite even \
                 with jitter {jitter:e}; random waypoint"
            ),
            StepNote::PrecisionJitter { jitter, sn2, then } => {
                write!(
                    f,
                    "Sigma_BB + sn2 I needed jitter {jitter:.3e} on top of sn2 {sn2:.3e}"
                )?;
                match then {
                    Some(n) => write!(f, "; {n}"),
                    None => Ok(()),
                }
            }
            StepNote::NoMove => f.write_str(NO_MOVE),
            StepNote::Other(text) => f.write_str(text),
        }
    }
}

kept_as_text!(StepNote);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_note_prints_its_old_sentence_and_reads_back_as_itself() {
        use StepNote as N;
        let forms = [
            (
                N::FitFailed {
                    error: "invalid samples: value 3 is not finite (NaN)".into(),
                },
                "GP fit failed (invalid samples: value 3 is not finite (NaN)); random \
                 waypoint instead",
            ),
            (
                N::NoFiniteCandidate,
                "no candidate reveals a new cell with a finite score; random waypoint",
            ),
            (
                N::NanPredictions,
                "no candidate has a finite score (NaN predictions); random waypoint instead",
            ),
            (
                N::PrecisionFailed {
                    cells: 671,
                    jitter: 1e-4,
                },
                "Sigma_BB + sn2 I over 671 unrevealed cells not positive definite even with \
                 jitter 1e-4; random waypoint",
            ),
            (
                N::PrecisionJitter {
                    jitter: 1.5e-9,
                    sn2: 0.02,
                    then: None,
                },
                "Sigma_BB + sn2 I needed jitter 1.500e-9 on top of sn2 2.000e-2",
            ),
            (
                N::PrecisionJitter {
                    jitter: 1.5e-9,
                    sn2: 0.02,
                    then: Some(Box::new(N::NoFiniteCandidate)),
                },
                "Sigma_BB + sn2 I needed jitter 1.500e-9 on top of sn2 2.000e-2; no candidate \
                 reveals a new cell with a finite score; random waypoint",
            ),
            (N::NoMove, "no move by the rule; a random unrevealed cell"),
        ];
        for (note, text) in forms {
            assert_eq!(note.to_string(), text);
            let back = StepNote::from(text.to_string());
            assert_eq!(
                std::mem::discriminant(&back),
                std::mem::discriminant(&note),
                "{text}"
            );
            assert_eq!(back, note);
            let json = serde_json::to_string(&Some(note.clone())).unwrap();
            assert_eq!(json, serde_json::to_string(text).unwrap());
            assert_eq!(
                serde_json::from_str::<Option<StepNote>>(&json).unwrap(),
                Some(note)
            );
        }
        let joined = "Sigma_BB + sn2 I needed jitter 1.500e-9 on top of sn2 2.000e-2; no \
                      candidate reveals a new cell with a finite score; random waypoint";
        match StepNote::from(joined.to_string()) {
            N::PrecisionJitter { jitter, sn2, then } => {
                assert_eq!((jitter, sn2), (1.5e-9, 0.02));
                assert!(matches!(then.as_deref(), Some(N::NoFiniteCandidate)));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_sentence_of_no_known_form_is_kept_as_written() {
        for text in [
            "a note from another version",
            "GP fit failed (x); a cell at random",
            "Sigma_BB + sn2 I needed jitter 1.5e-9 on top of sn2 2.000e-2",
        ] {
            let n = StepNote::from(text.to_string());
            assert!(matches!(&n, StepNote::Other(t) if t == text), "{n:?}");
            assert_eq!(
                serde_json::to_string(&n).unwrap(),
                serde_json::to_string(text).unwrap()
            );
        }
    }
}
