//! What a fit had to do or noticed ([`FitReport::notes`](super::FitReport::notes)), as
//! data. A record keeps each note as the sentence it prints, so files read and write as
//! they always did; a sentence of no known form reads back as [`FitNote::Other`].

use std::fmt;

use serde::{Deserialize, Serialize};

use super::lml::GP_MATRIX;
use crate::Error;
use crate::note_text::{holes, kept_as_text};

/// Why a start of the optimiser stopped short of its tests for a stationary point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// It spent its likelihood evaluations.
    Budget,
    /// The line search found no decrease along the Newton direction.
    NoDecrease,
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            StopReason::Budget => "evaluation budget exhausted",
            StopReason::NoDecrease => "no decrease along the Newton direction",
        })
    }
}

/// One fallback taken or condition met by a fit. Starts of the optimiser are numbered 0
/// (the start from the configured hyperparameters, `start`) and k (`restart k`).
///
/// Two notes are equal when they read the same: the record keeps the sentence, whose
/// numbers are rounded, so a note read back equals the one that was written.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(into = "String", from = "String")]
pub enum FitNote {
    /// Every target is 0: the optimiser did not run, hyperparameters left at init.
    AllTargetsZero,
    /// No start had one successful evaluation: hyperparameters left at init.
    OptimisationFailed,
    /// The configured noise ratio was at or below the floor; the optimiser started at
    /// twice the floor instead.
    InitialRatioAtFloor {
        /// The configured sn2 / sf2.
        ratio: f64,
        /// The noise floor.
        floor: f64,
    },
    /// A start's first evaluation failed.
    StartFailed {
        /// The start (0: the first).
        start: usize,
        /// Why, as the evaluation said it.
        error: String,
    },
    /// A start stopped early at a point accepted as converged (small gradient).
    Stopped {
        /// The start (0: the first).
        start: usize,
        /// Why it stopped.
        reason: StopReason,
        /// The gradient norm where it stopped.
        gradient_norm: f64,
    },
    /// A start ended without converging.
    NotConverged {
        /// The start (0: the first).
        start: usize,
        /// Why it stopped.
        reason: StopReason,
        /// The gradient norm where it stopped.
        gradient_norm: f64,
        /// Likelihood evaluations it spent.
        evaluations: usize,
    },
    /// The gradient failed at a point the line search had accepted; the start ended there.
    GradientFailed {
        /// The start (0: the first).
        start: usize,
        /// Why, as the evaluation said it.
        error: String,
    },
    /// A restart found a higher likelihood than every start before it.
    Improved {
        /// The restart.
        start: usize,
        /// The best log marginal likelihood before it.
        from: f64,
        /// Its own.
        to: f64,
    },
    /// The fit ended within twice the noise floor: the floor, not the data, set the noise.
    NoiseFloor {
        /// The fitted sn2 / sf2.
        ratio: f64,
        /// The noise floor.
        floor: f64,
    },
    /// The GP correlation matrix R + r I was not positive definite at one jitter (the
    /// next one was tried).
    NotPositiveDefinite {
        /// Its order.
        size: usize,
        /// 0-based index of the first non-positive pivot, when known.
        pivot: Option<usize>,
        /// The jitter tried, relative to the signal variance.
        jitter: f64,
    },
    /// Jitter was added to the diagonal of K to factor it.
    Jitter {
        /// The variance added.
        jitter: f64,
    },
    /// The hyperparameters were not optimised but held from the fit `after` waypoints
    /// before (a planner refitting every `every` waypoints, not the paper's protocol).
    Held {
        /// Waypoints since the fit that chose them.
        after: usize,
        /// The planner's refit interval.
        every: usize,
    },
    /// A note of no known form (a record written by another version), as written.
    Other(String),
}

const ALL_TARGETS_ZERO: &str = "all targets are zero: hyperparameters left at init";
const OPTIMISATION_FAILED: &str =
    "optimisation failed from every start: hyperparameters left at init";

/// A start's name in a note: `start` (0) or `restart k`.
struct StartName(usize);

impl fmt::Display for StartName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            0 => f.write_str("start"),
            k => write!(f, "restart {k}"),
        }
    }
}

impl FitNote {
    /// The note of a failed factorisation `e` at relative jitter `jitter`: its data when
    /// it is the GP matrix's failure at that jitter, else its message.
    pub(crate) fn factor_failed(e: &Error, jitter: f64) -> FitNote {
        match e {
            Error::NotPositiveDefinite {
                matrix,
                size,
                jitter_tried,
                pivot,
            } if *matrix == GP_MATRIX && jitter_tried[..] == [jitter] => {
                FitNote::NotPositiveDefinite {
                    size: *size,
                    pivot: *pivot,
                    jitter,
                }
            }
            other => FitNote::Other(other.to_string()),
        }
    }

    /// The note a sentence of a known form says, or `None`.
    fn read(t: &str) -> Option<FitNote> {
        let num = |s: &str| s.parse::<f64>().ok();
        let int = |s: &str| s.parse::<usize>().ok();
        let start = |s: &str| match s {
            "start" => Some(0),
            _ => int(s.strip_prefix("restart ")?),
        };
        let reason = |s: &str| {
            [StopReason::Budget, StopReason::NoDecrease]
                .into_iter()
                .find(|r| r.to_string() == s)
        };
        let of = |parts: &[&str]| holes(t, parts);
        Some(if t == ALL_TARGETS_ZERO {
            FitNote::AllTargetsZero
        } else if t == OPTIMISATION_FAILED {
            FitNote::OptimisationFailed
        } else if let Some(h) = of(&[
            "initial noise ratio ",
            " at or below the floor ",
            "; started at twice the floor",
        ]) {
            FitNote::InitialRatioAtFloor {
                ratio: num(h[0])?,
                floor: num(h[1])?,
            }
        } else if let Some(h) = of(&["noise floor active: sn2/sf2 = ", " (floor ", ")"]) {
            FitNote::NoiseFloor {
                ratio: num(h[0])?,
                floor: num(h[1])?,
            }
        } else if let Some(h) = of(&["used jitter ", " on the diagonal of K"]) {
            FitNote::Jitter { jitter: num(h[0])? }
        } else if let Some(h) = of(&[
            "hyperparameters held from the fit ",
            " waypoints before (refit every ",
            " waypoints)",
        ]) {
            FitNote::Held {
                after: int(h[0])?,
                every: int(h[1])?,
            }
        } else if let Some(h) = of(&["", " is not positive definite: ", ""]) {
            let size = gp_matrix_size(h[0])?;
            let (pivot, jitter) = match holes(h[1], &["Cholesky pivot ", " not positive ", ""]) {
                Some(p) => (Some(int(p[0])?), p[1]),
                None => (None, h[1]),
            };
            FitNote::NotPositiveDefinite {
                size,
                pivot,
                jitter: num(jitter.strip_prefix("with relative jitter ")?)?,
            }
        } else if let Some(h) = of(&["", " improved the LML from ", " to ", ""]) {
            FitNote::Improved {
                start: start(h[0])?,
                from: num(h[1])?,
                to: num(h[2])?,
            }
        } else if let Some(h) = of(&["", ": no successful evaluation (", ")"]) {
            FitNote::StartFailed {
                start: start(h[0])?,
                error: h[1].to_string(),
            }
        } else if let Some(h) = of(&["", ": gradient failed at an accepted point (", ")"]) {
            FitNote::GradientFailed {
                start: start(h[0])?,
                error: h[1].to_string(),
            }
        } else if let Some(h) = of(&["", ": stopped (", "); accepted, gradient norm ", ""]) {
            FitNote::Stopped {
                start: start(h[0])?,
                reason: reason(h[1])?,
                gradient_norm: num(h[2])?,
            }
        } else {
            let h = of(&[
                "",
                ": not converged (",
                "); gradient norm ",
                " after ",
                " evaluations",
            ])?;
            FitNote::NotConverged {
                start: start(h[0])?,
                reason: reason(h[1])?,
                gradient_norm: num(h[2])?,
                evaluations: int(h[3])?,
            }
        })
    }
}

/// The order n of `GP correlation matrix R + r I (nxn)`.
fn gp_matrix_size(s: &str) -> Option<usize> {
    let h = holes(s, &[GP_MATRIX, " (", "x", ")"])?;
    let n = h[1].parse().ok()?;
    (h[0].is_empty() && h[2].parse() == Ok(n)).then_some(n)
}

impl fmt::Display for FitNote {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitNote::AllTargetsZero => f.write_str(ALL_TARGETS_ZERO),
            FitNote::OptimisationFailed => f.write_str(OPTIMISATION_FAILED),
            FitNote::InitialRatioAtFloor { ratio, floor } => write!(
                f,
                "initial noise ratio {ratio:.3e} at or below the floor {floor:.1e}; started at \
                 twice the floor"
            ),
            FitNote::StartFailed { start, error } => {
                write!(
                    f,
                    "{}: no successful evaluation ({error})",
                    StartName(*start)
                )
            }
            FitNote::Stopped {
                start,
                reason,
                gradient_norm,
            } => write!(
                f,
                "{}: stopped ({reason}); accepted, gradient norm {gradient_norm:.2e}",
                StartName(*start)
            ),
            FitNote::NotConverged {
                start,
                reason,
                gradient_norm,
                evaluations,
            } => write!(
                f,
                "{}: not converged ({reason}); gradient norm {gradient_norm:.2e} after \
                 {evaluations} evaluations",
                StartName(*start)
            ),
            FitNote::GradientFailed { start, error } => write!(
                f,
                "{}: gradient failed at an accepted point ({error})",
                StartName(*start)
            ),
            FitNote::Improved { start, from, to } => write!(
                f,
                "{} improved the LML from {from:.6} to {to:.6}",
                StartName(*start)
            ),
            FitNote::NoiseFloor { ratio, floor } => write!(
                f,
                "noise floor active: sn2/sf2 = {ratio:.3e} (floor {floor:.1e})"
            ),
            FitNote::NotPositiveDefinite {
                size,
                pivot,
                jitter,
            } => Error::NotPositiveDefinite {
                matrix: GP_MATRIX,
                size: *size,
                jitter_tried: vec![*jitter],
                pivot: *pivot,
            }
            .fmt(f),
            FitNote::Jitter { jitter } => {
                write!(f, "used jitter {jitter:.3e} on the diagonal of K")
            }
            FitNote::Held { after, every } => write!(
                f,
                "hyperparameters held from the fit {after} waypoints before (refit every \
                 {every} waypoints)"
            ),
            FitNote::Other(text) => f.write_str(text),
        }
    }
}

kept_as_text!(FitNote);

#[cfg(test)]
mod tests {
    use super::*;

    /// Every form, with the sentence the fit wrote before notes were data.
    fn forms() -> Vec<(FitNote, &'static str)> {
        use FitNote as N;
        vec![
            (
                N::AllTargetsZero,
                "all targets are zero: hyperparameters left at init",
            ),
            (
                N::OptimisationFailed,
                "optimisation failed from every start: hyperparameters left at init",
            ),
            (
                N::InitialRatioAtFloor {
                    ratio: 1e-9,
                    floor: 1e-6,
                },
                "initial noise ratio 1.000e-9 at or below the floor 1.0e-6; started at twice \
                 the floor",
            ),
            (
                N::StartFailed {
                    start: 0,
                    error: "y^T K^-1 y = NaN".into(),
                },
                "start: no successful evaluation (y^T K^-1 y = NaN)",
            ),
            (
                N::Stopped {
                    start: 2,
                    reason: StopReason::NoDecrease,
                    gradient_norm: 3.25e-5,
                },
                "restart 2: stopped (no decrease along the Newton direction); accepted, \
                 gradient norm 3.25e-5",
            ),
            (
                N::NotConverged {
                    start: 0,
                    reason: StopReason::Budget,
                    gradient_norm: 0.0123,
                    evaluations: 12,
                },
                "start: not converged (evaluation budget exhausted); gradient norm 1.23e-2 \
                 after 12 evaluations",
            ),
            (
                N::GradientFailed {
                    start: 1,
                    error: "non-finite gradient".into(),
                },
                "restart 1: gradient failed at an accepted point (non-finite gradient)",
            ),
            (
                N::Improved {
                    start: 3,
                    from: -120.5,
                    to: -118.25,
                },
                "restart 3 improved the LML from -120.500000 to -118.250000",
            ),
            (
                N::NoiseFloor {
                    ratio: 2e-6,
                    floor: 1e-6,
                },
                "noise floor active: sn2/sf2 = 2.000e-6 (floor 1.0e-6)",
            ),
            (
                N::NotPositiveDefinite {
                    size: 3,
                    pivot: Some(2),
                    jitter: 0.0,
                },
                "GP correlation matrix R + r I (3x3) is not positive definite: Cholesky pivot \
                 2 not positive with relative jitter 0e0",
            ),
            (
                N::NotPositiveDefinite {
                    size: 40,
                    pivot: None,
                    jitter: 1e-8,
                },
                "GP correlation matrix R + r I (40x40) is not positive definite: with \
                 relative jitter 1e-8",
            ),
            (
                N::Jitter { jitter: 2e-10 },
                "used jitter 2.000e-10 on the diagonal of K",
            ),
            (
                N::Held { after: 3, every: 5 },
                "hyperparameters held from the fit 3 waypoints before (refit every 5 \
                 waypoints)",
            ),
        ]
    }

    #[test]
    fn every_note_prints_its_old_sentence_and_reads_back_as_itself() {
        for (note, text) in forms() {
            assert_eq!(note.to_string(), text);
            let back = FitNote::from(text.to_string());
            assert!(!matches!(back, FitNote::Other(_)), "{text}");
            assert_eq!(
                std::mem::discriminant(&back),
                std::mem::discriminant(&note),
                "{text}"
            );
            assert_eq!(back, note);
            let json = serde_json::to_string(&note).unwrap();
            assert_eq!(json, serde_json::to_string(text).unwrap());
            assert_eq!(serde_json::from_str::<FitNote>(&json).unwrap(), note);
        }
        // The data comes back, not only the sentence.
        match FitNote::from(
            "restart 3 improved the LML from -120.500000 to -118.250000".to_string(),
        ) {
            FitNote::Improved { start, from, to } => {
                assert_eq!((start, from, to), (3, -120.5, -118.25));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_sentence_of_no_known_form_is_kept_as_written() {
        for text in [
            "a note from another version",
            "restart 0 improved the LML from 1.000000 to 2.000000",
            "used jitter 1e-3 on the diagonal of K",
            "start: stopped (tired); accepted, gradient norm 1.00e-5",
            "GP correlation matrix R + r I (3x4) is not positive definite: with relative \
             jitter 1e-8",
        ] {
            let n = FitNote::from(text.to_string());
            assert_eq!(n, FitNote::Other(text.into()), "{text}");
            assert!(matches!(&n, FitNote::Other(t) if t == text), "{n:?}");
            assert_eq!(n.to_string(), text);
        }
    }
}
