//! `servoarena serve`: the gym-style HTTP API (axum, tokio) over the same `env` code the CLI and
//! the Python package use. The routes are declared in `router`; each resource's handlers in its
//! own file (`envs`, `sessions`, `batches`, `evaluations`, `leaderboard`, `families`,
//! `envelopes`, `service`); what every kind of session holds in `store`; bodies in `wire`,
//! errors in `error`.

// An `ApiError` is ~140 bytes; it is built once per refused request, so boxing it buys nothing.
#![allow(clippy::result_large_err)]

mod authorize;
mod batches;
mod blocking;
mod connections;
mod envelopes;
mod envs;
mod error;
mod evaluations;
mod families;
mod leaderboard;
mod lookup;
mod router;
mod service;
mod sessions;
mod store;
mod wire;

use crate::db::Db;
pub use connections::ConnectionLimits;
pub use error::BODY_LIMIT;
use router::app;
pub use router::log_panics;
use std::net::SocketAddr;
use std::sync::Mutex;
use store::Store;
pub use store::{Limits as SessionLimits, MAX_ENVS};
use wire::EnvDescription;

/// Everything the handlers share.
pub struct AppState {
    sessions: Store,
    /// Every registered env, described once at start-up.
    envs: Vec<EnvDescription>,
    /// The leaderboard database, locked only on blocking threads.
    db: Mutex<Db>,
    /// What the hidden suites are drawn from (read from the database once).
    secret: [u8; 32],
    /// Scored evaluations one token may start in an hour (`--evaluations-per-hour`).
    evaluations_per_hour: u32,
    /// Threads one batch step uses (`--batch-threads`; 0: one per core).
    batch_threads: usize,
}

impl AppState {
    fn db(&self) -> std::sync::MutexGuard<'_, Db> {
        self.db.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// How `serve` runs.
#[derive(Clone, Debug)]
pub struct ServeConfig {
    pub bind: SocketAddr,
    /// Sessions' lifetimes, and the capacity each kind of client has.
    pub sessions: SessionLimits,
    /// Request bodies above this many bytes get 413.
    pub body_limit: usize,
    /// The same for /v1/batches (n actions per request).
    pub batch_body_limit: usize,
    /// The leaderboard database (`:memory:` for none that outlives the process).
    pub db: std::path::PathBuf,
    /// What one client may hold: time to send a request, connections at once.
    pub connections: ConnectionLimits,
    /// Scored evaluations one token may start in any hour, counted from the database (so across
    /// restarts, and abandoned ones too).
    pub evaluations_per_hour: u32,
    /// Threads one batch step uses at most, the request's own included (0: one per core).
    pub batch_threads: usize,
}

/// Serves on a background thread (its own runtime) and returns the bound address: for
/// `servoarena-bench bench-http`, which is client and server in one process.
pub fn serve_on(config: ServeConfig) -> Result<SocketAddr, Box<dyn std::error::Error>> {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let (router, _) = runtime.block_on(async { app(&config) })?;
    let listener = runtime.block_on(tokio::net::TcpListener::bind(config.bind))?;
    let addr = listener.local_addr()?;
    let limits = config.connections;
    std::thread::spawn(move || {
        runtime.block_on(connections::serve(listener, router, limits, std::future::pending()));
    });
    Ok(addr)
}

/// Serves until SIGINT or SIGTERM, then drains in-flight requests.
pub async fn serve(config: ServeConfig) -> Result<(), Box<dyn std::error::Error>> {
    let (router, _) = app(&config)?;
    let listener = tokio::net::TcpListener::bind(config.bind).await?;
    let addr = listener.local_addr()?;
    // One line, the address last: what clients that start a server read off it.
    let db = crate::db::shown(&config.db);
    println!("servoarena (leaderboard database {db}) listening on http://{addr}");
    tracing::info!(%addr, %db, "listening");
    connections::serve(listener, router, config.connections, shutdown()).await;
    tracing::info!("stopped");
    Ok(())
}

async fn shutdown() {
    let ctrl_c = async {
        tokio::signal::ctrl_c().await.ok();
    };
    #[cfg(unix)]
    let term = async {
        if let Ok(mut s) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            s.recv().await;
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
