//! The human study as a web application: an axum app over a SQLite store, driving the same
//! Mission as the robots, with the browser assets embedded in the binary.
//!
//! Build the state with [`AppState::new`], the router with [`app`], and run it with [`serve`];
//! [`export()`] writes what `tidepool evaluate` reads.

pub mod admin;
pub mod api;
pub mod assets;
pub mod assist;
pub mod auth;
pub mod codes;
pub mod config;
pub mod error;
pub mod export;
pub mod guard;
pub mod loadtest;
pub mod net;
pub mod rehearsal;
pub mod session;
pub mod source;
pub mod store;
pub mod study_file;
mod writer;

use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::handler::Handler;
use axum::http::header::{
    CACHE_CONTROL, CONTENT_SECURITY_POLICY, REFERRER_POLICY, STRICT_TRANSPORT_SECURITY,
    X_CONTENT_TYPE_OPTIONS, X_FRAME_OPTIONS,
};
use axum::http::{HeaderValue, StatusCode};
use axum::middleware::from_fn_with_state;
use axum::routing::{MethodRouter, get};
use tower_http::set_header::SetResponseHeaderLayer;
use tower_http::timeout::TimeoutLayer;

pub use codes::Roster;
pub use config::{Access, Limits, Order, PRACTICE_ID, StudyConfig, StudyScenario};
pub use error::{Result, StudyError};
pub use export::{ExportSummary, export};
pub use net::{ServeOptions, tls_config};
pub use store::Store;

/// The content security policy of every answer: scripts, styles and everything else from the
/// study itself only, no inline script or style, no framing by any site.
pub const CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self'; \
    img-src 'self' data:; connect-src 'self'; object-src 'none'; base-uri 'none'; \
    form-action 'self'; frame-ancestors 'none'";

/// Largest request body accepted, bytes.
pub const MAX_BODY_BYTES: usize = 16 * 1024;

/// Everything a request handler needs: the checked configuration and the store.
#[derive(Clone, Debug)]
pub struct AppState {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    config: Arc<StudyConfig>,
    store: Arc<Store>,
    writer: writer::Writer,
    admin_sessions: auth::AdminSessions,
    limits: guard::RateLimits,
    index: String,
    assistant: assist::Assistant,
}

impl AppState {
    /// Checks `config`, pairs it with `store` and starts the database writer thread (which
    /// stops when the last clone of the state is dropped).
    pub fn new(mut config: StudyConfig, store: Store) -> Result<AppState> {
        config.check()?;
        let source = config
            .source
            .as_ref()
            .map(|(n, t)| (n.as_str(), t.as_str()));
        config.study_version = store.register_study(source, config.new_study_version)?;
        let index = assets::render_index(&config.design);
        let (config, store) = (Arc::new(config), Arc::new(store));
        let board = Arc::new(assist::Board::default());
        let writer = writer::Writer::start(config.clone(), store.clone(), board.clone())?;
        let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
        let assistant = assist::Assistant::new(workers, board);
        let limits = guard::RateLimits::new(&config.limits);
        Ok(AppState {
            inner: Arc::new(Inner {
                config,
                store,
                writer,
                admin_sessions: auth::AdminSessions::default(),
                limits,
                index,
                assistant,
            }),
        })
    }

    /// The open admin login sessions.
    pub fn admin_sessions(&self) -> &auth::AdminSessions {
        &self.inner.admin_sessions
    }

    /// The per-address rate limiters.
    pub fn limits(&self) -> &guard::RateLimits {
        &self.inner.limits
    }

    /// The study configuration.
    pub fn config(&self) -> &StudyConfig {
        &self.inner.config
    }

    /// The study page, with the study's texts and survey filled in.
    pub fn index_html(&self) -> &str {
        &self.inner.index
    }

    /// The suggestion for `job`, from the planner pool (`None` when the mission is over).
    /// A failing planner is logged and gives no suggestion: the click it follows is stored.
    pub async fn suggest(&self, job: assist::AssistJob) -> Option<tidepool_core::Cell> {
        let (planner, scenario) = (job.planner.clone(), job.scenario);
        match self
            .inner
            .assistant
            .suggest(self.inner.config.clone(), job)
            .await
        {
            Ok(c) => c,
            Err(e) => {
                tracing::warn!(planner = planner.name(), scenario, "no suggestion: {e}");
                None
            }
        }
    }

    /// The store.
    pub fn store(&self) -> &Store {
        &self.inner.store
    }

    /// Runs database work on the writer thread, answering after its commit (see
    /// [`writer`]): clicks of many participants share one fsync.
    pub(crate) async fn db<T, F>(&self, f: F) -> Result<T>
    where
        T: Send + 'static,
        F: FnOnce(&mut writer::Unit<'_>) -> Result<T> + Send + 'static,
    {
        self.inner.writer.run(f).await
    }

    /// [`AppState::db`] for work that deletes a person's data: answers once the deleted
    /// bytes are in no file (the write-ahead log emptied after the commit).
    pub(crate) async fn db_erasing<T, F>(&self, f: F) -> Result<T>
    where
        T: Send + 'static,
        F: FnOnce(&mut writer::Unit<'_>) -> Result<T> + Send + 'static,
    {
        self.inner.writer.run_erasing(f).await
    }
}

/// A POST route behind the same-origin rule ([`guard::same_origin`]). The rule is layered on
/// the route's own method rather than on the router, so a method the route lacks is answered
/// 405 with `Allow`. Every route that changes state is made with this (the others are GETs).
fn post<H, T>(state: &AppState, handler: H) -> MethodRouter<AppState>
where
    H: Handler<T, AppState>,
    T: 'static,
{
    axum::routing::post(handler).route_layer(from_fn_with_state(state.clone(), guard::same_origin))
}

/// The study's router: pages, assets, the participant API and the admin API, behind the
/// known-host and same-origin rules, per-address rate limits, deadlines and the security
/// headers.
pub fn app(state: AppState) -> Router {
    let limits = state.config().limits.clone();
    let timeout = |d| TimeoutLayer::with_status_code(StatusCode::REQUEST_TIMEOUT, d);
    let no_store = || {
        SetResponseHeaderLayer::if_not_present(CACHE_CONTROL, HeaderValue::from_static("no-store"))
    };
    let joins = Router::new()
        .route("/api/participants", post(&state, api::join))
        .route("/api/admin/login", post(&state, admin::login))
        .route_layer(from_fn_with_state(state.clone(), guard::limit_joins))
        .layer(no_store())
        .layer(timeout(limits.request_timeout));
    let participant = Router::new()
        .route("/api/study", get(api::study))
        .route("/api/participants/{code}", get(api::get_state))
        .route("/api/participants/{code}/clicks", post(&state, api::click))
        .route("/api/participants/{code}/finish", post(&state, api::finish))
        .route("/api/participants/{code}/survey", post(&state, api::survey))
        .route(
            "/api/participants/{code}/withdraw",
            post(&state, api::withdraw),
        )
        .route_layer(from_fn_with_state(state.clone(), guard::limit_requests))
        .layer(no_store())
        .layer(timeout(limits.request_timeout));
    let admin = Router::new()
        .route("/admin", get(admin::page))
        .route("/admin/replay/{code}/{scenario}", get(admin::replay_page))
        .route("/api/admin/logout", post(&state, admin::logout))
        .route("/api/admin/participants", get(admin::participants))
        .route(
            "/api/admin/participants/{code}/resume",
            post(&state, admin::resume_link),
        )
        .route(
            "/api/admin/participants/{code}/delete",
            post(&state, admin::delete_participant),
        )
        .route("/api/admin/export", get(admin::export_json))
        .route("/api/admin/export/clicks.csv", get(admin::clicks_csv))
        .route("/api/admin/export/survey.csv", get(admin::survey_csv))
        .route_layer(from_fn_with_state(state.clone(), guard::limit_bearer))
        .layer(no_store())
        .layer(timeout(limits.admin_timeout));
    let pages = Router::new()
        .route("/", get(assets::index))
        .route("/favicon.ico", get(assets::favicon))
        .route("/assets/{file}", get(assets::asset))
        .route_layer(from_fn_with_state(state.clone(), guard::limit_requests))
        .layer(timeout(limits.request_timeout));
    let https = state.config().access.https();
    let router = Router::new()
        .merge(joins)
        .merge(participant)
        .merge(admin)
        .merge(pages)
        .fallback(api::not_found)
        .layer(from_fn_with_state(state.clone(), guard::known_host))
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(header(CONTENT_SECURITY_POLICY, CSP))
        .layer(header(X_FRAME_OPTIONS, "DENY"))
        .layer(header(X_CONTENT_TYPE_OPTIONS, "nosniff"))
        .layer(header(REFERRER_POLICY, "no-referrer"));
    let router = if https {
        router.layer(header(STRICT_TRANSPORT_SECURITY, "max-age=31536000"))
    } else {
        router
    };
    router.with_state(state)
}

fn header(
    name: axum::http::HeaderName,
    value: &'static str,
) -> SetResponseHeaderLayer<HeaderValue> {
    SetResponseHeaderLayer::overriding(name, HeaderValue::from_static(value))
}

/// Serves the study on `listener` until Ctrl-C (or SIGTERM), with `options`' connection cap,
/// deadlines and TLS, then finishes open requests.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    options: ServeOptions,
) -> std::io::Result<()> {
    net::serve_app(listener, app(state), options, net::shutdown_signal()).await
}
