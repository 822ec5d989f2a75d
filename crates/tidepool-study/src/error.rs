//! The study's typed errors and how they become HTTP answers: bad input is a 4xx with a
//! message a participant can act on; anything internal is a 500 that says only that.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

/// Everything that can go wrong in the study server, its store or its export.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The request is malformed or asks for something impossible (400).
    #[error("{0}")]
    BadRequest(String),
    /// No such participant or scenario (404).
    #[error("{0}")]
    NotFound(String),
    /// The request does not fit the participant's progress (409).
    #[error("{0}")]
    Conflict(String),
    /// Missing or wrong admin token (401).
    #[error("a valid admin token is required: log in at /admin")]
    Unauthorized,
    /// Not allowed (403): no session for this participant, a code off the roster, or a
    /// cross-origin request. The message says what to do and carries no session data.
    #[error("{message}")]
    Forbidden {
        /// What was refused and what to do.
        message: String,
        /// True when the resume key would let the person in (the page then asks for it).
        need_resume_key: bool,
    },
    /// Too many requests from one address (429).
    #[error("too many requests from your address; please wait {retry_after_s} s and try again")]
    TooManyRequests {
        /// Seconds until the next request is allowed.
        retry_after_s: u64,
    },
    /// A request rejected by the HTTP layer (body too large, wrong method, ...), with its status.
    #[error("{message}")]
    Http {
        /// The status to answer with.
        status: StatusCode,
        /// What was wrong.
        message: String,
    },
    /// The study configuration cannot run.
    #[error("study configuration: {0}")]
    Config(String),
    /// The database was run with another study file than the one given: starting a new
    /// study version is the caller's decision (the export records each participant's).
    #[error(
        "the database runs study version {version} from {was}; {now} differs: start version \
         {} (the export records each participant's version), restore the old file, or use \
         another database", .version + 1
    )]
    StudyChanged {
        /// The database's latest study version.
        version: i64,
        /// The file (name and hash) it was run with.
        was: String,
        /// The file given now.
        now: String,
    },
    /// The study file has a mistake (its file, line and key).
    #[error("study configuration: {0}")]
    StudyFile(#[from] tidepool_core::error::FileError),
    /// The stored data contradicts itself or the configured fields.
    #[error("inconsistent study data: {0}")]
    Integrity(String),
    /// A database failure.
    #[error("database: {0}")]
    Db(#[from] rusqlite::Error),
    /// A core-library failure (fields, files).
    #[error(transparent)]
    Core(#[from] tidepool_core::Error),
    /// A file-system failure outside the core writers.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A background task died (a panic in blocking database work).
    #[error("background task failed: {0}")]
    Task(String),
}

/// Result with [`StudyError`].
pub type Result<T, E = StudyError> = std::result::Result<T, E>;

impl StudyError {
    /// The HTTP status this error answers with.
    pub fn status(&self) -> StatusCode {
        match self {
            StudyError::BadRequest(_) => StatusCode::BAD_REQUEST,
            StudyError::NotFound(_) => StatusCode::NOT_FOUND,
            StudyError::Conflict(_) => StatusCode::CONFLICT,
            StudyError::Unauthorized => StatusCode::UNAUTHORIZED,
            StudyError::Forbidden { .. } => StatusCode::FORBIDDEN,
            StudyError::TooManyRequests { .. } => StatusCode::TOO_MANY_REQUESTS,
            StudyError::Http { status, .. } => *status,
            _ => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
}

/// Shorthand for a 400.
pub fn bad(message: impl Into<String>) -> StudyError {
    StudyError::BadRequest(message.into())
}

/// Shorthand for a 403 without a resume-key hint.
pub fn forbidden(message: impl Into<String>) -> StudyError {
    StudyError::Forbidden {
        message: message.into(),
        need_resume_key: false,
    }
}

/// Shorthand for a 409.
pub fn conflict(message: impl Into<String>) -> StudyError {
    StudyError::Conflict(message.into())
}

impl IntoResponse for StudyError {
    fn into_response(self) -> Response {
        let status = self.status();
        let message = if status.is_server_error() {
            // The details (SQL, paths) stay in the server log, never in the answer.
            tracing::error!(error = %self, "internal error");
            "internal server error".to_string()
        } else {
            self.to_string()
        };
        let mut body = serde_json::json!({ "error": message });
        if let StudyError::Forbidden {
            need_resume_key: true,
            ..
        } = &self
        {
            body["need"] = "resume_key".into();
        }
        let mut resp = (status, Json(body)).into_response();
        let headers = resp.headers_mut();
        if status == StatusCode::UNAUTHORIZED {
            headers.insert(
                axum::http::header::WWW_AUTHENTICATE,
                axum::http::HeaderValue::from_static("Bearer"),
            );
        }
        if let StudyError::TooManyRequests { retry_after_s } = self {
            headers.insert(axum::http::header::RETRY_AFTER, retry_after_s.into());
        }
        resp
    }
}
