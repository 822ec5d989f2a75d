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
    /// A parameter or argument is out of its allowed range.
    #[error("invalid {field}: {message}")]
    Invalid {
        /// The name of the parameter.
        field: String,
        /// Why it is invalid.
        message: String,
    },
    /// A linear-algebra step failed (e.g. a Cholesky factorisation).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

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
