//! The admin side: a login that trades the admin token for an `HttpOnly` session cookie,
//! participants and progress, a replay of any session, resume links, and the export
//! downloads. The API also takes `Authorization: Bearer <token>`; the token is never accepted
//! in, or written into, a URL, a link or a page. Every stored string is HTML-escaped on the
//! way out, and every admin answer is `Cache-Control: no-store`.

use std::fmt::Write as _;

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::header::{
    AUTHORIZATION, CACHE_CONTROL, CONTENT_DISPOSITION, CONTENT_TYPE, SET_COOKIE,
};
use axum::http::{HeaderMap, StatusCode, Uri};
use axum::response::{Html, IntoResponse, Response};
use serde::{Deserialize, Serialize};

use crate::AppState;
use crate::api::{json_body, path_param};
use crate::auth::{self, ADMIN_COOKIE, ADMIN_MAX_AGE, same_secret};
use crate::config::PRACTICE_ID;
use crate::error::{Result, StudyError, bad};
use crate::export::{self, ParticipantExport};
use crate::store::{self, ParticipantRow};

/// Escapes text for HTML element content and quoted attribute values.
pub fn escape_html(s: &str) -> String {
    html_escape::encode_quoted_attribute(s).into_owned()
}

/// Percent-encodes everything but unreserved characters, for one path segment or query value.
pub fn encode_component(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'~') {
            out.push(b as char);
        } else {
            let _ = write!(out, "%{b:02X}");
        }
    }
    out
}

/// Refuses a token in the address: it would stay in browser history, `Referer` headers and
/// proxy logs.
fn no_token_in_url(uri: &Uri) -> Result<()> {
    let in_query = uri
        .query()
        .is_some_and(|q| q.split('&').any(|kv| kv.split('=').next() == Some("token")));
    if in_query {
        return Err(bad(
            "the admin token is not accepted in a URL (it would be kept in browser history and \
             logs): log in at /admin, or send it as Authorization: Bearer",
        ));
    }
    Ok(())
}

/// Admits an admin session cookie or `Authorization: Bearer <token>` (compared in constant
/// time, length included).
fn authorize(state: &AppState, uri: &Uri, headers: &HeaderMap) -> Result<()> {
    no_token_in_url(uri)?;
    if auth::cookie(headers, ADMIN_COOKIE).is_some_and(|c| state.admin_sessions().check(c)) {
        return Ok(());
    }
    let bearer = headers
        .get(AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "));
    match bearer {
        Some(given) if same_secret(given.as_bytes(), state.config().admin_token.as_bytes()) => {
            Ok(())
        }
        _ => Err(StudyError::Unauthorized),
    }
}

/// `POST /api/admin/login` with `{"token": ...}`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoginRequest {
    /// The admin token printed when the server started.
    pub token: String,
}

/// `POST /api/admin/login`: the token for an `HttpOnly` admin session cookie (12 hours).
pub async fn login(
    State(state): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response> {
    let req: LoginRequest = json_body(body)?;
    if !same_secret(req.token.as_bytes(), state.config().admin_token.as_bytes()) {
        return Err(StudyError::Unauthorized);
    }
    let secret = state.admin_sessions().open()?;
    let cookie = auth::set_cookie(
        ADMIN_COOKIE,
        Some(&secret),
        ADMIN_MAX_AGE,
        state.config().access.https(),
    );
    Ok((
        StatusCode::NO_CONTENT,
        [(SET_COOKIE, cookie), (CACHE_CONTROL, "no-store".into())],
    )
        .into_response())
}

/// `POST /api/admin/logout`: ends the admin session and deletes its cookie.
pub async fn logout(State(state): State<AppState>, headers: HeaderMap) -> Response {
    if let Some(c) = auth::cookie(&headers, ADMIN_COOKIE) {
        state.admin_sessions().close(c);
    }
    let cookie = auth::set_cookie(
        ADMIN_COOKIE,
        None,
        ADMIN_MAX_AGE,
        state.config().access.https(),
    );
    (StatusCode::NO_CONTENT, [(SET_COOKIE, cookie)]).into_response()
}

/// A new resume key for a participant, and the link that resumes with it.
#[derive(Debug, Clone, Serialize)]
pub struct ResumeLink {
    /// The participant code.
    pub code: String,
    /// The new key (the old one stops working).
    pub resume_key: String,
    /// `<origin>/#code=...&resume=...`: a fragment, so neither the code nor the key is sent
    /// to any server or kept in its logs when the participant opens it.
    pub link: String,
}

/// `POST /api/admin/participants/{code}/resume`: a fresh resume key and link for a person
/// who lost theirs (or whose code someone else took first); their open sessions end.
pub async fn resume_link(
    State(state): State<AppState>,
    uri: Uri,
    headers: HeaderMap,
    code: Result<Path<String>, PathRejection>,
) -> Result<Response> {
    authorize(&state, &uri, &headers)?;
    let code = path_param(code)?;
    let origin = crate::guard::own_origin(&state.config().access, &headers).unwrap_or_default();
    let (code, key) = state
        .db(move |u| {
            let p = store::participant_by_code(u.conn, &code)?.ok_or_else(|| {
                StudyError::NotFound(format!("no participant with code {code:?}"))
            })?;
            Ok((p.code.clone(), crate::session::reset_access(u.conn, p.id)?))
        })
        .await?;
    let link = format!(
        "{origin}/#code={}&resume={}",
        encode_component(&code),
        encode_component(&key)
    );
    Ok(no_store(
        axum::Json(ResumeLink {
            code,
            resume_key: key,
            link,
        })
        .into_response(),
    ))
}

/// `POST /api/admin/participants/{code}/delete` with `{"confirm": true}`: removes a
/// participant's clicks, finishes, survey, name and sessions (logged in the audit table), so
/// their runs leave every export and report; the code stays, marked deleted.
pub async fn delete_participant(
    State(state): State<AppState>,
    uri: Uri,
    headers: HeaderMap,
    code: Result<Path<String>, PathRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response> {
    authorize(&state, &uri, &headers)?;
    let code = path_param(code)?;
    let req: crate::session::WithdrawRequest = json_body(body)?;
    if !req.confirm {
        return Err(bad("deleting needs confirm: true (it cannot be undone)"));
    }
    let now = store::now_ms();
    let code = state
        .db_erasing(move |u| {
            let p = store::participant_by_code(u.conn, &code)?.ok_or_else(|| {
                StudyError::NotFound(format!("no participant with code {code:?}"))
            })?;
            crate::session::remove(u.conn, &p, "admin", now)?;
            Ok(p.code)
        })
        .await?;
    Ok(no_store(
        Json(serde_json::json!({"code": code, "deleted": true})).into_response(),
    ))
}

/// `response` with `Cache-Control: no-store`.
fn no_store(mut response: Response) -> Response {
    response.headers_mut().insert(
        CACHE_CONTROL,
        axum::http::HeaderValue::from_static("no-store"),
    );
    response
}

const LOGIN_PAGE: &str = "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">\
<title>Tidepool study admin</title><link rel=\"icon\" href=\"/assets/favicon.svg\" type=\"image/svg+xml\">\
<link rel=\"stylesheet\" href=\"/assets/admin.css\"></head><body><h1>Tidepool study admin</h1>\
<form id=\"login-form\"><label for=\"token\">Admin token (printed when the server started)</label> \
<input id=\"token\" type=\"password\" autocomplete=\"current-password\" required> \
<button id=\"login\" type=\"submit\">Log in</button><p id=\"login-error\" role=\"alert\"></p></form>\
<script src=\"/assets/admin.js\"></script></body></html>";

/// For an admin page: `None` when authorised, the login page when not logged in, and the
/// error for anything else (a token in the URL).
fn page_access(state: &AppState, uri: &Uri, headers: &HeaderMap) -> Result<Option<Response>> {
    match authorize(state, uri, headers) {
        Ok(()) => Ok(None),
        Err(StudyError::Unauthorized) => Ok(Some(login_page())),
        Err(e) => Err(e),
    }
}

/// The login page, for an admin page asked for without a session (401, and no data).
fn login_page() -> Response {
    no_store((StatusCode::UNAUTHORIZED, Html(LOGIN_PAGE)).into_response())
}

/// One participant's progress, for the admin list.
#[derive(Debug, Clone, Serialize)]
pub struct Progress {
    /// Code as entered.
    pub code: String,
    /// Name as entered.
    pub name: Option<String>,
    /// Joined, ms since the Unix epoch.
    pub created_ms: i64,
    /// Order rule.
    pub order_kind: crate::config::Order,
    /// Their scenario order.
    pub order: Vec<usize>,
    /// Whether they have the practice field.
    pub practice: bool,
    /// Scenarios (practice excluded) finished.
    pub finished: usize,
    /// Scenarios in their order.
    pub count: usize,
    /// Clicks stored.
    pub clicks: usize,
    /// "scenario", "survey", "done" or "withdrawn".
    pub stage: &'static str,
    /// The study version they joined under (`None`: before study versions existed).
    pub study_version: Option<i64>,
    /// Their condition on each field of their flow (practice included), by scenario id.
    pub conditions: std::collections::BTreeMap<usize, String>,
}

fn progress(conn: &rusqlite::Connection) -> Result<Vec<Progress>> {
    let mut out = Vec::new();
    for p in store::all_participants(conn)? {
        let clicks = store::clicks_of(conn, p.id, None)?.len();
        out.push(progress_of(p, clicks));
    }
    Ok(out)
}

fn progress_of(p: ParticipantRow, clicks: usize) -> Progress {
    let flow_len = p.flow().len();
    let stage = if p.withdrawn_ms.is_some() {
        "withdrawn"
    } else if p.done_ms.is_some() {
        "done"
    } else if p.step >= flow_len {
        "survey"
    } else {
        "scenario"
    };
    Progress {
        finished: p.step.min(flow_len).saturating_sub(usize::from(p.practice)),
        count: p.order.len(),
        clicks,
        stage,
        code: p.code,
        name: p.name,
        created_ms: p.created_ms,
        order_kind: p.order_kind,
        order: p.order,
        practice: p.practice,
        study_version: p.study_version,
        conditions: p.conditions,
    }
}

async fn blocking<T: Send + 'static>(
    state: &AppState,
    f: impl FnOnce(&AppState) -> Result<T> + Send + 'static,
) -> Result<T> {
    let st = state.clone();
    tokio::task::spawn_blocking(move || f(&st))
        .await
        .map_err(|e| StudyError::Task(e.to_string()))?
}

const PAGE_HEAD: &str = "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">\
<title>Tidepool study admin</title><link rel=\"icon\" href=\"/assets/favicon.svg\" type=\"image/svg+xml\">\
<link rel=\"stylesheet\" href=\"/assets/admin.css\"></head><body>";

const PAGE_TAIL: &str = "<script src=\"/assets/admin.js\"></script></body></html>";

/// `GET /admin`: participants, progress and links to replays and downloads.
pub async fn page(State(state): State<AppState>, uri: Uri, headers: HeaderMap) -> Result<Response> {
    if let Some(page) = page_access(&state, &uri, &headers)? {
        return Ok(page);
    }
    let (list, versions) = blocking(&state, |s| {
        Ok((s.store().snapshot(progress)?, s.store().study_versions()?))
    })
    .await?;
    let cfg = state.config();
    let current = versions.iter().find(|v| v.version == cfg.study_version);
    let mut h = String::from(PAGE_HEAD);
    let _ = write!(
        h,
        "<h1>{}</h1><p><button id=\"logout\" type=\"button\">Log out</button></p>\
         <p id=\"study-version\">Study version {} of {}: {}{}.</p>\
         <p>{} participants. Download: \
         <a href=\"/api/admin/export\">everything (JSON)</a>, \
         <a href=\"/api/admin/export/clicks.csv\">clicks.csv</a>, \
         <a href=\"/api/admin/export/survey.csv\">survey.csv</a>.</p>\
         <table><tr><th>code</th><th>name</th><th>version</th><th>order</th><th>conditions</th>\
         <th>stage</th><th>finished</th><th>clicks</th><th>replay</th><th>resume</th></tr>",
        escape_html(&cfg.design.title),
        cfg.study_version,
        versions.len(),
        escape_html(current.map_or("?", |v| v.source.as_str())),
        current
            .filter(|v| !v.hash.is_empty())
            .map_or(String::new(), |v| format!(
                " (SHA-256 {})",
                escape_html(v.hash.get(..12).unwrap_or(&v.hash))
            )),
        list.len()
    );
    for p in &list {
        let conditions: Vec<String> = p
            .conditions
            .iter()
            .map(|(id, c)| {
                let field = if *id == PRACTICE_ID {
                    "practice".to_string()
                } else {
                    id.to_string()
                };
                format!("{field}: {}", escape_html(c))
            })
            .collect();
        let code = encode_component(&p.code);
        let practice = p.practice.then_some(PRACTICE_ID);
        let links: Vec<String> = practice
            .into_iter()
            .chain(p.order.iter().copied())
            .map(|id| {
                let label = if id == PRACTICE_ID {
                    "practice".to_string()
                } else {
                    id.to_string()
                };
                format!("<a href=\"/admin/replay/{code}/{id}\">{label}</a>")
            })
            .collect();
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{} {:?}</td><td class=\"conditions\">{}</td>\
             <td>{}</td><td>{}/{}</td><td>{}</td><td>{}</td>\
             <td><button type=\"button\" class=\"resume-link\" data-code=\"{}\">resume link</button> \
             <span class=\"resume-out\"></span> \
             <button type=\"button\" class=\"delete\" data-code=\"{}\">delete</button></td></tr>",
            escape_html(&p.code),
            escape_html(p.name.as_deref().unwrap_or("")),
            p.study_version
                .map_or("\u{2013}".to_string(), |v| v.to_string()),
            p.order_kind.name(),
            p.order,
            conditions.join(", "),
            p.stage,
            p.finished,
            p.count,
            p.clicks,
            links.join(" "),
            escape_html(&p.code),
            escape_html(&p.code)
        );
    }
    h.push_str("</table>");
    h.push_str(PAGE_TAIL);
    Ok(no_store(Html(h).into_response()))
}

/// `GET /admin/replay/{code}/{scenario}`: the waypoints in order, with timing.
pub async fn replay_page(
    State(state): State<AppState>,
    uri: Uri,
    headers: HeaderMap,
    path: Result<Path<(String, usize)>, PathRejection>,
) -> Result<Response> {
    if let Some(page) = page_access(&state, &uri, &headers)? {
        return Ok(page);
    }
    let (code, scenario) = path_param(path)?;
    let (p, clicks, finishes) = blocking(&state, move |s| {
        s.store().snapshot(|conn| {
            let p = store::participant_by_code(conn, &code)?.ok_or_else(|| {
                StudyError::NotFound(format!("no participant with code {code:?}"))
            })?;
            let clicks = store::clicks_of(conn, p.id, None)?;
            let finishes = store::finishes_of(conn, p.id)?;
            Ok((p, clicks, finishes))
        })
    })
    .await?;
    let mut h = String::from(PAGE_HEAD);
    let _ = write!(
        h,
        "<p><a href=\"/admin\">back</a></p><h1>{} &mdash; scenario {scenario}</h1>\
         <table><tr><th>seq</th><th>col</th><th>row</th><th>time (s)</th><th>since previous (s)</th>\
         <th>revealed</th><th>samples</th></tr>",
        escape_html(&p.code)
    );
    let mine: Vec<_> = clicks.iter().filter(|c| c.scenario == scenario).collect();
    let t0 = mine.first().map_or(0, |c| c.t_ms);
    let (mut prev, mut total) = (t0, 0);
    for c in &mine {
        total += c.revealed.len();
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{}</td><td>{total}</td></tr>",
            c.seq,
            c.cell.col,
            c.cell.row,
            (c.t_ms - t0) as f64 / 1000.0,
            (c.t_ms - prev) as f64 / 1000.0,
            c.revealed.len()
        );
        prev = c.t_ms;
    }
    h.push_str("</table>");
    match finishes.iter().find(|f| f.0 == scenario) {
        Some(f) => {
            let _ = write!(
                h,
                "<p>Finished {:.3} s after the first click.</p>",
                (f.1 - t0) as f64 / 1000.0
            );
        }
        None => h.push_str("<p>Not finished.</p>"),
    }
    h.push_str(PAGE_TAIL);
    Ok(no_store(Html(h).into_response()))
}

/// `GET /api/admin/participants`: the progress list as JSON.
pub async fn participants(
    State(state): State<AppState>,
    uri: Uri,
    headers: HeaderMap,
) -> Result<Response> {
    authorize(&state, &uri, &headers)?;
    let list = blocking(&state, |s| s.store().snapshot(progress)).await?;
    Ok(no_store(Json(list).into_response()))
}

async fn gathered(state: &AppState) -> Result<Vec<ParticipantExport>> {
    blocking(state, |s| export::gather(s.store(), &s.config().scenarios)).await
}

fn download(content_type: &'static str, file: &'static str, body: String) -> Response {
    (
        [
            (CONTENT_TYPE, content_type),
            (CACHE_CONTROL, "no-store"),
            (CONTENT_DISPOSITION, file),
        ],
        body,
    )
        .into_response()
}

/// One export, authorised, gathered and sent as a download named `file`.
async fn export_download(
    state: &AppState,
    uri: &Uri,
    headers: &HeaderMap,
    content_type: &'static str,
    file: &'static str,
    render: fn(&store::Store, &[ParticipantExport]) -> Result<String>,
) -> Result<Response> {
    authorize(state, uri, headers)?;
    let all = gathered(state).await?;
    let body = render(state.store(), &all)?;
    Ok(download(content_type, file, body))
}

/// `GET /api/admin/export`: everything (participants, clicks with cells, surveys, runs) as JSON.
pub async fn export_json(
    State(state): State<AppState>,
    uri: Uri,
    headers: HeaderMap,
) -> Result<Response> {
    let (ct, file) = ("application/json", "attachment; filename=\"study.json\"");
    export_download(&state, &uri, &headers, ct, file, |_, a| {
        export::export_json(a)
    })
    .await
}

/// `GET /api/admin/export/clicks.csv`.
pub async fn clicks_csv(
    State(state): State<AppState>,
    uri: Uri,
    headers: HeaderMap,
) -> Result<Response> {
    let (ct, file) = (
        "text/csv; charset=utf-8",
        "attachment; filename=\"clicks.csv\"",
    );
    export_download(&state, &uri, &headers, ct, file, |_, a| {
        export::clicks_csv(a)
    })
    .await
}

/// `GET /api/admin/export/survey.csv`.
pub async fn survey_csv(
    State(state): State<AppState>,
    uri: Uri,
    headers: HeaderMap,
) -> Result<Response> {
    let (ct, file) = (
        "text/csv; charset=utf-8",
        "attachment; filename=\"survey.csv\"",
    );
    export_download(&state, &uri, &headers, ct, file, |s, a| {
        export::survey_csv(a, &export::question_order(s)?)
    })
    .await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_and_encoding_leave_nothing_active() {
        assert_eq!(
            escape_html("<script>x</script>&\"'"),
            "&lt;script&gt;x&lt;/script&gt;&amp;&quot;&#x27;"
        );
        assert_eq!(encode_component("a/b ?&=é"), "a%2Fb%20%3F%26%3D%C3%A9");
    }
}
