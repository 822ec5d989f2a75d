//! The participant API handlers: thin wrappers that parse, hand the work to
//! [`crate::session`] on the database writer thread, and answer JSON.

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, PathRejection};
use axum::extract::{Path, State};
use axum::http::header::SET_COOKIE;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;

use crate::AppState;
use crate::auth::{self, SESSION_COOKIE, SESSION_MAX_AGE, SecretHash};
use crate::codes::{MAX_CODE_CHARS, MAX_NAME_CHARS, MAX_TEXT_CHARS};
use crate::error::{Result, StudyError, bad};
use crate::session::{self, ClickAnswer, ClickRequest, FinishRequest, JoinRequest, SurveyRequest};
use crate::store::now_ms;

/// The hash of the session secret in the request's cookie, if it carries one.
fn session_of(headers: &HeaderMap) -> Option<SecretHash> {
    auth::cookie(headers, SESSION_COOKIE)
        .filter(|v| !v.is_empty())
        .map(auth::hash)
}

/// `GET /api/study`: what the page needs to know before anyone joins (one set of limits,
/// served by the server, so the page and the server never disagree).
pub async fn study(State(state): State<AppState>) -> Json<serde_json::Value> {
    let access = &state.config().access;
    Json(serde_json::json!({
        "limits": {
            "code_chars": MAX_CODE_CHARS,
            "name_chars": MAX_NAME_CHARS,
            "text_chars": MAX_TEXT_CHARS,
        },
        "roster": access.roster.is_some(),
        "completion": access.completion_url.is_some(),
    }))
}

/// `s` with its scenario's suggestion filled in, in an assisted condition.
async fn with_suggestion(state: &AppState, mut s: session::State) -> session::State {
    if let Some(job) = s.assist.take() {
        let cell = state.suggest(job).await;
        if let Some(scn) = s.scenario.as_mut() {
            scn.suggestion = cell.map(Into::into);
        }
    }
    s
}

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

/// `POST /api/participants`: create or resume; a new session's secret goes into the cookie.
pub async fn join(
    State(state): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response> {
    let req: JoinRequest = json_body(body)?;
    let sess = session_of(&headers);
    let now = now_ms();
    let joined = state
        .db(move |u| session::join(u.config, u.conn, &req, sess.as_ref(), now))
        .await?;
    let mut resp = Json(with_suggestion(&state, joined.state).await).into_response();
    if let Some(secret) = joined.new_session {
        let secure = state.config().access.https();
        let cookie = auth::set_cookie(SESSION_COOKIE, Some(&secret), SESSION_MAX_AGE, secure);
        let value = cookie
            .parse()
            .map_err(|_| StudyError::Integrity("a session cookie is not a header value".into()))?;
        resp.headers_mut().insert(SET_COOKIE, value);
    }
    Ok(resp)
}

/// `GET /api/participants/{code}`.
pub async fn get_state(
    State(state): State<AppState>,
    headers: HeaderMap,
    code: Result<Path<String>, PathRejection>,
) -> Result<Json<session::State>> {
    let code = path_param(code)?;
    let sess = session_of(&headers);
    let s = state
        .db(move |u| session::get(u.config, u.conn, &code, sess.as_ref()))
        .await?;
    Ok(Json(with_suggestion(&state, s).await))
}

/// `POST /api/participants/{code}/clicks`.
pub async fn click(
    State(state): State<AppState>,
    headers: HeaderMap,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<ClickAnswer>> {
    let code = path_param(code)?;
    let req: ClickRequest = json_body(body)?;
    let sess = session_of(&headers);
    let now = now_ms();
    let mut answer = state
        .db(move |u| {
            session::click(
                u.config,
                u.conn,
                u.missions,
                u.board,
                &code,
                sess.as_ref(),
                &req,
                now,
            )
        })
        .await?;
    if let Some(job) = answer.assist.take() {
        answer.suggestion = state.suggest(job).await.map(Into::into);
    }
    Ok(Json(answer))
}

/// A participant's state-changing request of type `R` (finish, survey, withdraw): parse,
/// run `f` on the writer thread, answer the new state (with its suggestion, if assisted).
async fn post_state<R: DeserializeOwned + Send + 'static>(
    state: &AppState,
    headers: &HeaderMap,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
    f: StateFn<R>,
    erases: Erases,
) -> Result<Json<session::State>> {
    let code = path_param(code)?;
    let req: R = json_body(body)?;
    let sess = session_of(headers);
    let now = now_ms();
    let work =
        move |u: &mut crate::writer::Unit<'_>| f(u.config, u.conn, &code, sess.as_ref(), &req, now);
    let s = match erases {
        Erases::Yes => state.db_erasing(work).await?,
        Erases::No => state.db(work).await?,
    };
    Ok(Json(with_suggestion(state, s).await))
}

/// Whether a [`post_state`] request deletes a person's data (then it is answered only once
/// the deleted bytes are gone from the write-ahead log too).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Erases {
    No,
    Yes,
}

/// What [`post_state`] runs: config, connection, code, session, request, time.
type StateFn<R> = fn(
    &crate::StudyConfig,
    &rusqlite::Connection,
    &str,
    Option<&SecretHash>,
    &R,
    i64,
) -> Result<session::State>;

/// `POST /api/participants/{code}/finish`.
pub async fn finish(
    State(state): State<AppState>,
    headers: HeaderMap,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<session::State>> {
    post_state::<FinishRequest>(&state, &headers, code, body, session::finish, Erases::No).await
}

/// `POST /api/participants/{code}/survey`.
pub async fn survey(
    State(state): State<AppState>,
    headers: HeaderMap,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<session::State>> {
    post_state::<SurveyRequest>(&state, &headers, code, body, session::survey, Erases::No).await
}

/// `POST /api/participants/{code}/withdraw` with `{"confirm": true}`.
pub async fn withdraw(
    State(state): State<AppState>,
    headers: HeaderMap,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<session::State>> {
    let f = session::withdraw;
    post_state::<session::WithdrawRequest>(&state, &headers, code, body, f, Erases::Yes).await
}

/// Any other address.
pub async fn not_found() -> StudyError {
    StudyError::NotFound("no such page or endpoint".into())
}
