//! The human study as a web application: an axum app over a SQLite store, driving the same
//! Mission as the robots, with the browser assets embedded in the binary.
//!
//! Build the state with [`AppState::new`], the router with [`app`], and run it with [`serve`];
//! [`export()`] writes what `tidepool evaluate` reads.

pub mod admin;
pub mod api;
pub mod assets;
pub mod config;
pub mod error;
pub mod export;
pub mod session;
pub mod store;
mod writer;

use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post};

pub use config::{Order, PRACTICE_ID, StudyConfig, StudyScenario};
pub use error::{Result, StudyError};
pub use export::{ExportSummary, export};
pub use store::Store;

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
}

impl AppState {
    /// Checks `config`, pairs it with `store` and starts the database writer thread (which
    /// stops when the last clone of the state is dropped).
    pub fn new(config: StudyConfig, store: Store) -> Result<AppState> {
        config.check()?;
        let (config, store) = (Arc::new(config), Arc::new(store));
        let writer = writer::Writer::start(config.clone(), store.clone())?;
        Ok(AppState {
            inner: Arc::new(Inner {
                config,
                store,
                writer,
            }),
        })
    }

    /// The study configuration.
    pub fn config(&self) -> &StudyConfig {
        &self.inner.config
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
}

/// The study's router: pages, assets, the participant API and the admin API.
pub fn app(state: AppState) -> Router {
    Router::new()
        .route("/", get(assets::index))
        .route("/assets/{file}", get(assets::asset))
        .route("/api/participants", post(api::join))
        .route("/api/participants/{code}", get(api::get_state))
        .route("/api/participants/{code}/clicks", post(api::click))
        .route("/api/participants/{code}/finish", post(api::finish))
        .route("/api/participants/{code}/survey", post(api::survey))
        .route("/admin", get(admin::page))
        .route("/admin/replay/{code}/{scenario}", get(admin::replay_page))
        .route("/api/admin/participants", get(admin::participants))
        .route("/api/admin/export", get(admin::export_json))
        .route("/api/admin/export/clicks.csv", get(admin::clicks_csv))
        .route("/api/admin/export/survey.csv", get(admin::survey_csv))
        .fallback(api::not_found)
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .with_state(state)
}

/// Serves the study on `listener` until Ctrl-C (or SIGTERM), then finishes open requests.
pub async fn serve(listener: tokio::net::TcpListener, state: AppState) -> std::io::Result<()> {
    axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown())
        .await
}

async fn shutdown() {
    let ctrl_c = async {
        // If the handler cannot be installed, run until killed rather than stop at once.
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}
