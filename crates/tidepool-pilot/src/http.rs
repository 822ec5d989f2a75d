//! The pilot's HTTP/JSON API (docs/guide/vehicles.md has the schema). Every request carries
//! the mission's token (`Authorization: Bearer ...`); answers are JSON, errors
//! `{"error": "..."}` with 401 (no or wrong token), 404, 409 (a batch out of order, or
//! repeated with other rows), 413 (a body over 16 MiB), 422 (a refused batch: nothing
//! changed) or 500.
//!
//! - `GET /v1/mission`: the setup, the grid, progress and the waypoints sent.
//! - `POST /v1/batches` `{"seq": N, "samples": [{"t": s, "lon": deg, "lat": deg, "value": v}, ...]}`:
//!   the rows logged since the last answer (none in batch 1, at the start); the answer
//!   carries the next waypoint (`step`, `col`, `row`, `lon`, `lat`, and `steer`, the points
//!   to drive through to it, round land) or `null`, and `done`.
//! - `GET /v1/files/{name}`: `mission.geojson`, `mission.plan`, `mission.waypoints`,
//!   `mission.csv` (the waypoints sent, in the ground stations' formats), `next.*` (the
//!   next leg alone, in the same formats), `run.json` (the run record) and `log.csv` (every
//!   row received, for `tidepool pilot replay`).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Router;
use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, Path, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::{Next, from_fn_with_state};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Deserialize;
use tidepool_core::Error;
use tidepool_core::path::Fix;
use tower_http::timeout::TimeoutLayer;

use crate::service::token_matches;
use crate::{PilotError, Service};
use tidepool_core::io::MissionFormat;

/// The largest body accepted: about 200,000 rows.
pub const MAX_BODY_BYTES: usize = 16 << 20;

/// The service, shared by the handlers.
pub type Shared = Arc<Mutex<Service>>;

/// The handlers' state: the service, and its token's digest (checked without the lock).
#[derive(Clone)]
struct Api {
    service: Shared,
    token_sha256: Arc<str>,
}

/// A batch as posted.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchIn {
    seq: u64,
    samples: Vec<Fix>,
}

/// An error answer: status and `{"error": message}`.
struct ApiError(StatusCode, String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::json!({ "error": self.1 }).to_string();
        (self.0, json_headers(), body).into_response()
    }
}

impl From<PilotError> for ApiError {
    fn from(e: PilotError) -> Self {
        let status = match e {
            PilotError::Bad(_) => StatusCode::UNPROCESSABLE_ENTITY,
            PilotError::Conflict(_) => StatusCode::CONFLICT,
            _ => StatusCode::INTERNAL_SERVER_ERROR,
        };
        if status == StatusCode::INTERNAL_SERVER_ERROR {
            tracing::error!(error = %e, "pilot");
        }
        ApiError(status, e.to_string())
    }
}

fn json_headers() -> [(header::HeaderName, HeaderValue); 2] {
    [
        (
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        ),
        (header::CACHE_CONTROL, HeaderValue::from_static("no-store")),
    ]
}

/// Runs `f` on the service off the async threads (planning takes milliseconds).
async fn with_service<T: Send + 'static>(
    shared: Shared,
    f: impl FnOnce(&mut Service) -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(move || {
        let mut s = shared.lock().map_err(|_| {
            ApiError(
                StatusCode::INTERNAL_SERVER_ERROR,
                "the pilot failed earlier; restart it (nothing acknowledged is lost)".into(),
            )
        })?;
        f(&mut s)
    })
    .await
    .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
}

async fn mission(
    State(Api {
        service: shared, ..
    }): State<Api>,
) -> Result<Response, ApiError> {
    let body = with_service(shared, |s| Ok(s.status().to_string())).await?;
    Ok((json_headers(), body).into_response())
}

async fn batch(
    State(Api {
        service: shared, ..
    }): State<Api>,
    body: Bytes,
) -> Result<Response, ApiError> {
    let b: BatchIn = serde_json::from_slice(&body).map_err(|e| {
        ApiError(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!(
                "the body is not a batch ({{\"seq\": N, \"samples\": [{{\"t\", \"lon\", \"lat\", \"value\"}}, ...]}}): {e}"
            ),
        )
    })?;
    let reply = with_service(shared, move |s| {
        let error = |i: usize, m: String| Error::invalid(&format!("samples[{i}]"), m);
        Ok(s.apply(b.seq, b.samples, &error)?)
    })
    .await?;
    Ok((json_headers(), reply.body).into_response())
}

async fn file(
    State(Api {
        service: shared, ..
    }): State<Api>,
    Path(name): Path<String>,
) -> Result<Response, ApiError> {
    // mission.<ext>: the waypoints sent; next.<ext>: the next leg alone.
    let (stem, ext) = name.split_once('.').unwrap_or((name.as_str(), ""));
    let next = stem == "next";
    let format = MissionFormat::from_extension(ext)
        .filter(|f| matches!(stem, "mission" | "next") && ext == f.extension());
    let content_type = match (format, name.as_str()) {
        (Some(MissionFormat::Geojson), _) => "application/geo+json",
        (Some(MissionFormat::Plan), _) | (None, "run.json") => "application/json",
        (Some(MissionFormat::Wpl), _) => "text/plain; charset=utf-8",
        (Some(MissionFormat::Csv), _) | (None, "log.csv") => "text/csv; charset=utf-8",
        _ => return Err(not_found_error()),
    };
    let body = with_service(shared, move |s| match (format, name.as_str()) {
        (Some(f), _) if next => Ok(s.next_file(f)?),
        (Some(f), _) => Ok(s.mission_file(f)?),
        (None, "run.json") => serde_json::to_string_pretty(&s.run_record())
            .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string())),
        _ => Ok(s.log_csv()),
    })
    .await?;
    Ok((
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(content_type)),
            (header::CACHE_CONTROL, HeaderValue::from_static("no-store")),
        ],
        body,
    )
        .into_response())
}

fn not_found_error() -> ApiError {
    ApiError(StatusCode::NOT_FOUND, "no such endpoint".into())
}

async fn not_found() -> ApiError {
    not_found_error()
}

/// Refuses a request without the mission's token.
async fn bearer(State(api): State<Api>, req: Request, next: Next) -> Response {
    let presented = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::to_owned);
    let ok = presented.is_some_and(|t| token_matches(&api.token_sha256, t.trim()));
    if !ok {
        let mut r = ApiError(
            StatusCode::UNAUTHORIZED,
            "send the mission's token as Authorization: Bearer <token> (the file `token` in \
             its folder)"
                .into(),
        )
        .into_response();
        r.headers_mut()
            .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        return r;
    }
    next.run(req).await
}

/// The API's router over `shared`, which opens to its mission's token.
pub fn app(shared: Shared) -> Router {
    let token_sha256: Arc<str> = match shared.lock() {
        Ok(s) => s.token_sha256().into(),
        // No token matches an empty digest: every request is refused.
        Err(_) => "".into(),
    };
    let api = Api {
        service: shared,
        token_sha256,
    };
    Router::new()
        .route("/v1/mission", get(mission))
        .route("/v1/batches", post(batch))
        .route("/v1/files/{name}", get(file))
        .fallback(not_found)
        .layer(from_fn_with_state(api.clone(), bearer))
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            Duration::from_secs(60),
        ))
        .with_state(api)
}

/// Serves the API on `listener` until Ctrl-C or SIGTERM, with the study server's hardened
/// connection handling (header deadlines, connection caps).
pub async fn serve(listener: tokio::net::TcpListener, shared: Shared) -> std::io::Result<()> {
    tidepool_study::net::serve_app(
        listener,
        app(shared),
        tidepool_study::ServeOptions::default(),
        tidepool_study::net::shutdown_signal(),
    )
    .await
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;
    use axum::http::Request;
    use tidepool_core::path::MissionConfig;
    use tidepool_core::pilot::PilotSetup;
    use tidepool_core::planner::{PlannerKind, PlannerOpts};
    use tidepool_core::{Field, Grid};
    use tower::ServiceExt as _;

    fn api(tag: &str) -> (Router, String, std::path::PathBuf) {
        let dir =
            std::env::temp_dir().join(format!("tidepool-pilot-http-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let g = Grid::paper();
        let area = Field::new(g, vec![0.0; g.len()]).unwrap();
        let setup = PilotSetup {
            scenario: 1,
            planner: PlannerKind::Random.into(),
            opts: PlannerOpts::default(),
            mission: MissionConfig::default(),
            seed: 1,
            max_speed_m_s: 2.0,
        };
        let (service, token) = Service::create(&dir, area, "area.csv", setup).unwrap();
        (app(Arc::new(Mutex::new(service))), token, dir)
    }

    async fn call(app: &Router, req: Request<Body>) -> (StatusCode, String) {
        let r = app.clone().oneshot(req).await.unwrap();
        let status = r.status();
        let body = axum::body::to_bytes(r.into_body(), usize::MAX)
            .await
            .unwrap();
        (status, String::from_utf8_lossy(&body).into_owned())
    }

    #[tokio::test]
    async fn only_the_missions_token_opens_the_api_and_bodies_are_bounded() {
        let (app, token, dir) = api("token");
        // One pilot per folder: a second is refused while this one runs.
        let Err(e) = Service::open(&dir, None) else {
            panic!("a second pilot opened the folder");
        };
        assert!(e.to_string().contains("another pilot"), "{e}");
        let meta = std::fs::metadata(dir.join("token")).unwrap();
        assert_eq!(
            std::os::unix::fs::PermissionsExt::mode(&meta.permissions()) & 0o777,
            0o600
        );
        let get = |auth: Option<String>| {
            let mut b = Request::get("/v1/mission");
            if let Some(a) = auth {
                b = b.header(header::AUTHORIZATION, a);
            }
            b.body(Body::empty()).unwrap()
        };
        let (code, body) = call(&app, get(None)).await;
        assert_eq!(code, StatusCode::UNAUTHORIZED, "{body}");
        let wrong = format!("Bearer {}", "0".repeat(token.len()));
        assert_eq!(
            call(&app, get(Some(wrong))).await.0,
            StatusCode::UNAUTHORIZED
        );
        assert_eq!(
            call(&app, get(Some(token.clone()))).await.0,
            StatusCode::UNAUTHORIZED
        );
        let (code, body) = call(&app, get(Some(format!("Bearer {token}")))).await;
        assert_eq!(code, StatusCode::OK, "{body}");
        assert!(body.contains("\"next_seq\":1"), "{body}");
        let big = Request::post("/v1/batches")
            .header(header::AUTHORIZATION, format!("Bearer {token}"))
            .body(Body::from(vec![b' '; MAX_BODY_BYTES + 1]))
            .unwrap();
        assert_eq!(call(&app, big).await.0, StatusCode::PAYLOAD_TOO_LARGE);
        let (code, body) = call(
            &app,
            Request::get("/v1/files/pilot.sqlite")
                .header(header::AUTHORIZATION, format!("Bearer {token}"))
                .body(Body::empty())
                .unwrap(),
        )
        .await;
        assert_eq!(code, StatusCode::NOT_FOUND, "{body}");
    }
}
