//! The admin side: participants and progress, a replay of any session, and the export
//! downloads. Token required (query `token=` or `Authorization: Bearer`); every stored
//! string is HTML-escaped on the way out.

use std::fmt::Write as _;

use axum::Json;
use axum::extract::rejection::PathRejection;
use axum::extract::{Path, Query, State};
use axum::http::HeaderMap;
use axum::http::header::{AUTHORIZATION, CACHE_CONTROL, CONTENT_DISPOSITION, CONTENT_TYPE};
use axum::response::{Html, IntoResponse, Response};
use serde::{Deserialize, Serialize};

use crate::AppState;
use crate::api::path_param;
use crate::config::PRACTICE_ID;
use crate::error::{Result, StudyError};
use crate::export::{self, ParticipantExport};
use crate::store::{ParticipantRow, Store};

/// The admin token as given in the query.
#[derive(Debug, Deserialize)]
pub struct TokenQuery {
    /// The token.
    pub token: Option<String>,
}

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

/// Compares without an early exit, so the time taken does not reveal a matching prefix.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

fn authorize(state: &AppState, q: &TokenQuery, headers: &HeaderMap) -> Result<String> {
    let bearer = headers
        .get(AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "));
    let given = q
        .token
        .as_deref()
        .or(bearer)
        .ok_or(StudyError::Unauthorized)?;
    if same_secret(given.as_bytes(), state.config().admin_token.as_bytes()) {
        Ok(given.to_string())
    } else {
        Err(StudyError::Unauthorized)
    }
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
    /// Order kind.
    pub order_kind: String,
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
    /// "scenario", "survey" or "done".
    pub stage: &'static str,
}

fn progress(store: &Store) -> Result<Vec<Progress>> {
    let mut out = Vec::new();
    for p in store.participants()? {
        let clicks = store.clicks(p.id)?.len();
        out.push(progress_of(p, clicks));
    }
    Ok(out)
}

fn progress_of(p: ParticipantRow, clicks: usize) -> Progress {
    let flow_len = p.flow().len();
    let stage = if p.done_ms.is_some() {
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
<title>Tidepool study admin</title><style>body{font-family:sans-serif;margin:1.5em}\
table{border-collapse:collapse}td,th{border:1px solid #999;padding:.2em .5em;text-align:left}\
</style></head><body>";

/// `GET /admin`: participants, progress and links to replays and downloads.
pub async fn page(
    State(state): State<AppState>,
    Query(q): Query<TokenQuery>,
    headers: HeaderMap,
) -> Result<Html<String>> {
    let token = authorize(&state, &q, &headers)?;
    let list = blocking(&state, |s| progress(s.store())).await?;
    let t = encode_component(&token);
    let mut h = String::from(PAGE_HEAD);
    let _ = write!(
        h,
        "<h1>Tidepool study</h1><p>{} participants. Download: \
         <a href=\"/api/admin/export?token={t}\">everything (JSON)</a>, \
         <a href=\"/api/admin/export/clicks.csv?token={t}\">clicks.csv</a>, \
         <a href=\"/api/admin/export/survey.csv?token={t}\">survey.csv</a>.</p>\
         <table><tr><th>code</th><th>name</th><th>order</th><th>stage</th><th>finished</th>\
         <th>clicks</th><th>replay</th></tr>",
        list.len()
    );
    for p in &list {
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
                format!("<a href=\"/admin/replay/{code}/{id}?token={t}\">{label}</a>")
            })
            .collect();
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{} {:?}</td><td>{}</td><td>{}/{}</td><td>{}</td><td>{}</td></tr>",
            escape_html(&p.code),
            escape_html(p.name.as_deref().unwrap_or("")),
            escape_html(&p.order_kind),
            p.order,
            p.stage,
            p.finished,
            p.count,
            p.clicks,
            links.join(" ")
        );
    }
    h.push_str("</table></body></html>");
    Ok(Html(h))
}

/// `GET /admin/replay/{code}/{scenario}`: the waypoints in order, with timing.
pub async fn replay_page(
    State(state): State<AppState>,
    Query(q): Query<TokenQuery>,
    headers: HeaderMap,
    path: Result<Path<(String, usize)>, PathRejection>,
) -> Result<Html<String>> {
    let token = authorize(&state, &q, &headers)?;
    let (code, scenario) = path_param(path)?;
    let (p, clicks, finishes) = blocking(&state, move |s| {
        let store = s.store();
        let p = store
            .participants()?
            .into_iter()
            .find(|p| p.code == code)
            .ok_or_else(|| StudyError::NotFound(format!("no participant with code {code:?}")))?;
        let clicks = store.clicks(p.id)?;
        let finishes = store.finishes(p.id)?;
        Ok((p, clicks, finishes))
    })
    .await?;
    let mut h = String::from(PAGE_HEAD);
    let _ = write!(
        h,
        "<p><a href=\"/admin?token={}\">back</a></p><h1>{} &mdash; scenario {scenario}</h1>\
         <table><tr><th>seq</th><th>col</th><th>row</th><th>time (s)</th><th>since previous (s)</th>\
         <th>revealed</th><th>samples</th></tr>",
        encode_component(&token),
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
    h.push_str("</body></html>");
    Ok(Html(h))
}

/// `GET /api/admin/participants`: the progress list as JSON.
pub async fn participants(
    State(state): State<AppState>,
    Query(q): Query<TokenQuery>,
    headers: HeaderMap,
) -> Result<Json<Vec<Progress>>> {
    authorize(&state, &q, &headers)?;
    Ok(Json(blocking(&state, |s| progress(s.store())).await?))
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
    q: &TokenQuery,
    headers: &HeaderMap,
    content_type: &'static str,
    file: &'static str,
    render: fn(&[ParticipantExport]) -> Result<String>,
) -> Result<Response> {
    authorize(state, q, headers)?;
    let body = render(&gathered(state).await?)?;
    Ok(download(content_type, file, body))
}

/// `GET /api/admin/export`: everything (participants, clicks with cells, surveys, runs) as JSON.
pub async fn export_json(
    State(state): State<AppState>,
    Query(q): Query<TokenQuery>,
    headers: HeaderMap,
) -> Result<Response> {
    let (ct, file) = ("application/json", "attachment; filename=\"study.json\"");
    export_download(&state, &q, &headers, ct, file, export::export_json).await
}

/// `GET /api/admin/export/clicks.csv`.
pub async fn clicks_csv(
    State(state): State<AppState>,
    Query(q): Query<TokenQuery>,
    headers: HeaderMap,
) -> Result<Response> {
    let (ct, file) = (
        "text/csv; charset=utf-8",
        "attachment; filename=\"clicks.csv\"",
    );
    export_download(&state, &q, &headers, ct, file, export::clicks_csv).await
}

/// `GET /api/admin/export/survey.csv`.
pub async fn survey_csv(
    State(state): State<AppState>,
    Query(q): Query<TokenQuery>,
    headers: HeaderMap,
) -> Result<Response> {
    let (ct, file) = (
        "text/csv; charset=utf-8",
        "attachment; filename=\"survey.csv\"",
    );
    export_download(&state, &q, &headers, ct, file, export::survey_csv).await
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
        assert!(same_secret(b"abc", b"abc"));
        assert!(!same_secret(b"abc", b"abd"));
        assert!(!same_secret(b"abc", b"abcd"));
    }
}
