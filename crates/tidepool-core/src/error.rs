//! The crate's typed errors: every variant names what went wrong and where.

use std::path::PathBuf;

/// Everything that can go wrong inside the core library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Malformed input in a file or text, with the source name and 1-based line.
    #[error("{source_name}:{line}: {message}")]
    Parse {
        /// File name (or `<input>` for in-memory text).
        source_name: String,
        /// 1-based line number; 0 when the problem is the file as a whole.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file or folder given as input does not exist.
    #[error("invalid {what}: {}: no such file or folder", .path.display())]
    Missing {
        /// What it was given as (e.g. `runs`).
        what: &'static str,
        /// The path given.
        path: PathBuf,
    },
    /// A planner outside Tidepool (another process) failed a decision: it crashed, hung,
    /// broke the protocol or chose a cell it cannot go to.
    #[error("planner {planner}: {message}")]
    ExternalPlanner {
        /// The planner as it was named (`exec:CMD`).
        planner: String,
        /// What it did.
        message: String,
    },
    /// A parameter or argument is out of its allowed range.
    #[error("invalid {field}: {message}")]
    Invalid {
        /// The name of the parameter.
        field: String,
        /// Why it is invalid.
        message: String,
    },
    /// A symmetric matrix that must be positive definite failed its Cholesky
    /// factorisation with every jitter tried (faer's `NotPositiveDefinite`, with data).
    #[error(
        "{matrix} ({size}x{size}) is not positive definite: {}",
        cholesky_detail(*.pivot, .jitter_tried)
    )]
    NotPositiveDefinite {
        /// Which matrix, e.g. the GP's correlation matrix R + r I.
        matrix: &'static str,
        /// Its order.
        size: usize,
        /// The jitters added to the diagonal, relative to the signal variance, in the order
        /// tried; empty when none was in range.
        jitter_tried: Vec<f64>,
        /// 0-based index of the first non-positive pivot of the last attempt (`None` when
        /// nothing was attempted).
        pivot: Option<usize>,
    },
    /// A linear system has a zero (or non-finite) pivot in its LU factorisation.
    #[error("{system} ({size}x{size}) is singular: pivot {pivot} is {value}")]
    SingularSystem {
        /// Which system, e.g. V4's G w = v.
        system: &'static str,
        /// Its order.
        size: usize,
        /// 0-based index of the first bad pivot.
        pivot: usize,
        /// Its value (0, infinite or NaN).
        value: f64,
    },
    /// A linear system is singular to working precision: its estimated reciprocal condition
    /// number is below the accepted minimum.
    #[error(
        "{system} ({size}x{size}) is singular to working precision: rcond estimate {rcond:e} \
         < {min_rcond:e}"
    )]
    IllConditioned {
        /// Which system, e.g. V4's G w = v.
        system: &'static str,
        /// Its order.
        size: usize,
        /// The estimated reciprocal 1-norm condition number (may be NaN).
        rcond: f64,
        /// The smallest accepted value.
        min_rcond: f64,
    },
    /// A method needs more distinct points than it was given.
    #[error("{method} needs at least {needed} distinct points, got {distinct}")]
    TooFewPoints {
        /// The method, e.g. V4.
        method: &'static str,
        /// Distinct points after merging duplicates.
        distinct: usize,
        /// The fewest it can work with.
        needed: usize,
    },
    /// A computed quantity came out infinite or NaN.
    #[error("{what} {index} is not finite: {value}")]
    NonFinite {
        /// What was computed, e.g. a V4 weight.
        what: &'static str,
        /// 0-based index of the first non-finite entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Values that cannot be mapped linearly onto a range: constant (`lo == hi`), empty, or
    /// spread wider than an f64 holds.
    #[error("cannot scale {len} values with range [{lo}, {hi}] to {target_lo}..{target_hi}")]
    Unscalable {
        /// Smallest value (+inf when empty).
        lo: f64,
        /// Largest value (-inf when empty).
        hi: f64,
        /// How many values.
        len: usize,
        /// The lower end of the target range.
        target_lo: f64,
        /// The upper end of the target range.
        target_hi: f64,
    },
}

/// The tail of a [`Error::NotPositiveDefinite`] message: where the last attempt failed and
/// which jitters were tried.
fn cholesky_detail(pivot: Option<usize>, jitter_tried: &[f64]) -> String {
    if jitter_tried.is_empty() {
        return "no jitter in range was tried".to_string();
    }
    let list: Vec<String> = jitter_tried.iter().map(|j| format!("{j:.0e}")).collect();
    let at = pivot.map_or(String::new(), |p| {
        format!("Cholesky pivot {p} not positive ")
    });
    format!("{at}with relative jitter {}", list.join(", "))
}

/// A mistake in a file a person wrote (a sweep plan, a study file): the file, the line and
/// the key where they are known, and what is wrong; shown as `file:line: key: message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileError {
    /// The file's name as given.
    pub file: String,
    /// The 1-based line, when the mistake is at one place.
    pub line: Option<usize>,
    /// The key at fault (e.g. `variant.planner`), when one is.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl FileError {
    /// What is wrong with `key` at byte `offset` of `text`, the text of `file`.
    pub fn at(
        file: &str,
        text: &str,
        offset: usize,
        key: &str,
        message: impl Into<String>,
    ) -> Self {
        FileError {
            file: file.to_string(),
            line: Some(crate::io::line_at(text, offset)),
            key: Some(key.to_string()),
            message: message.into(),
        }
    }

    /// What is wrong with `key` as a whole (no one line to name).
    pub fn key(file: &str, key: &str, message: impl Into<String>) -> Self {
        FileError {
            file: file.to_string(),
            line: None,
            key: Some(key.to_string()),
            message: message.into(),
        }
    }

    /// A syntax or type error of the file's format, at byte `offset` of `text` when the
    /// parser knows where (no key: the parser's message names it).
    pub fn syntax(
        file: &str,
        text: &str,
        offset: Option<usize>,
        message: impl Into<String>,
    ) -> Self {
        FileError {
            file: file.to_string(),
            line: offset.map(|o| crate::io::line_at(text, o)),
            key: None,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for FileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": {k}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for FileError {}

/// Result with the core [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A parse error at `line` of `source_name`.
    pub fn parse(source_name: &str, line: usize, message: impl Into<String>) -> Self {
        Error::Parse {
            source_name: source_name.to_string(),
            line,
            message: message.into(),
        }
    }

    /// An invalid-parameter error for `field`.
    pub fn invalid(field: &str, message: impl Into<String>) -> Self {
        Error::Invalid {
            field: field.to_string(),
            message: message.into(),
        }
    }
}
