//! The participant API handlers: thin wrappers that parse, hand the work to
//! [`crate::session`] on the database writer thread, and answer JSON.

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, PathRejection};
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::de::DeserializeOwned;

use crate::AppState;
use crate::error::{Result, StudyError, bad};
use crate::session::{self, ClickAnswer, ClickRequest, FinishRequest, JoinRequest, SurveyRequest};
use crate::store::now_ms;

/// The body as JSON of type `T`; any rejection or syntax error becomes a clear 4xx.
pub(crate) fn json_body<T: DeserializeOwned>(body: Result<Bytes, BytesRejection>) -> Result<T> {
    let bytes = body.map_err(|e| StudyError::Http {
        status: e.status(),
        message: if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            format!(
                "the request body is larger than {} bytes",
                crate::MAX_BODY_BYTES
            )
        } else {
            e.body_text()
        },
    })?;
    serde_json::from_slice(&bytes).map_err(|e| bad(format!("malformed JSON: {e}")))
}

/// A path parameter, or a clear 400.
pub(crate) fn path_param<T>(p: Result<Path<T>, PathRejection>) -> Result<T> {
    p.map(|Path(v)| v)
        .map_err(|e| bad(format!("bad address: {}", e.body_text())))
}

/// `POST /api/participants`: create or resume.
pub async fn join(
    State(state): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<session::State>> {
    let req: JoinRequest = json_body(body)?;
    let now = now_ms();
    Ok(Json(
        state
            .db(move |u| session::join(u.config, u.conn, &req, now))
            .await?,
    ))
}

/// `GET /api/participants/{code}`.
pub async fn get_state(
    State(state): State<AppState>,
    code: Result<Path<String>, PathRejection>,
) -> Result<Json<session::State>> {
    let code = path_param(code)?;
    Ok(Json(
        state
            .db(move |u| session::get(u.config, u.conn, &code))
            .await?,
    ))
}

/// `POST /api/participants/{code}/clicks`.
pub async fn click(
    State(state): State<AppState>,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<ClickAnswer>> {
    let code = path_param(code)?;
    let req: ClickRequest = json_body(body)?;
    let now = now_ms();
    Ok(Json(
        state
            .db(move |u| session::click(u.config, u.conn, u.missions, &code, &req, now))
            .await?,
    ))
}

/// `POST /api/participants/{code}/finish`.
pub async fn finish(
    State(state): State<AppState>,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<session::State>> {
    let code = path_param(code)?;
    let req: FinishRequest = json_body(body)?;
    let now = now_ms();
    Ok(Json(
        state
            .db(move |u| session::finish(u.config, u.conn, &code, &req, now))
            .await?,
    ))
}

/// `POST /api/participants/{code}/survey`.
pub async fn survey(
    State(state): State<AppState>,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<session::State>> {
    let code = path_param(code)?;
    let req: SurveyRequest = json_body(body)?;
    let now = now_ms();
    Ok(Json(
        state
            .db(move |u| session::survey(u.config, u.conn, &code, &req, now))
            .await?,
    ))
}

/// Any other address.
pub async fn not_found() -> StudyError {
    StudyError::NotFound("no such page or endpoint".into())
}
