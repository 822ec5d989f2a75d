//! The browser assets, embedded so the study runs offline from one binary.

use axum::extract::Path;
use axum::http::header::{CACHE_CONTROL, CONTENT_TYPE};
use axum::response::{IntoResponse, Response};

use crate::error::StudyError;

/// The welcome page (and the whole single-page study).
pub const INDEX_HTML: &str = include_str!("../assets/index.html");
/// The study's script.
pub const APP_JS: &str = include_str!("../assets/app.js");
/// The study's style sheet.
pub const STYLE_CSS: &str = include_str!("../assets/style.css");
/// The admin pages' script (login, logout, resume links).
pub const ADMIN_JS: &str = include_str!("../assets/admin.js");
/// The admin pages' style sheet.
pub const ADMIN_CSS: &str = include_str!("../assets/admin.css");
/// The site icon.
pub const FAVICON_SVG: &str = include_str!("../assets/favicon.svg");

fn asset_response(content_type: &'static str, body: &'static str) -> Response {
    // no-cache: after an update, a returning participant must not run a stale script.
    (
        [(CONTENT_TYPE, content_type), (CACHE_CONTROL, "no-cache")],
        body,
    )
        .into_response()
}

/// `GET /`.
pub async fn index() -> Response {
    asset_response("text/html; charset=utf-8", INDEX_HTML)
}

/// `GET /assets/{file}`.
pub async fn asset(Path(file): Path<String>) -> Response {
    match file.as_str() {
        "app.js" => asset_response("text/javascript; charset=utf-8", APP_JS),
        "style.css" => asset_response("text/css; charset=utf-8", STYLE_CSS),
        "admin.js" => asset_response("text/javascript; charset=utf-8", ADMIN_JS),
        "admin.css" => asset_response("text/css; charset=utf-8", ADMIN_CSS),
        "favicon.svg" => asset_response("image/svg+xml", FAVICON_SVG),
        _ => StudyError::NotFound(format!("no asset {file:?}")).into_response(),
    }
}

/// `GET /favicon.ico`: the SVG icon (browsers ask for this address whatever the page links).
pub async fn favicon() -> Response {
    asset_response("image/svg+xml", FAVICON_SVG)
}
