//! The accept loop: one hyper HTTP/1.1 connection per client, with the two bounds `axum::serve`
//! has no setting for. Without them a client could keep connections open that send nothing, or
//! half a request head, for ever, and enough of them would use up the process's file
//! descriptors and lock every other client out.
//!
//! - A connection has `request_timeout` to send each request head, counted from when the
//!   previous answer went out (hyper's header-read timer starts as soon as the connection waits
//!   for a head), and a request its body. An idle keep-alive connection is closed after that
//!   long; the Python and Rust clients open a new one on their next call.
//! - At most `max_connections` are served at once; more wait in the kernel's backlog until one
//!   closes.

use axum::Router;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::num::NonZeroUsize;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tower_http::timeout::RequestBodyDeadline;

/// How long a connection may take over a request, and how many the server serves at once.
#[derive(Clone, Copy, Debug)]
pub struct ConnectionLimits {
    /// The longest a connection may take to send a request head (or its body), and the longest
    /// it may sit idle between requests.
    pub request_timeout: Duration,
    /// Connections served at once.
    pub max_connections: NonZeroUsize,
}

/// Serves `router` on every connection `listener` accepts until `stop` completes, then stops
/// accepting, lets each connection finish the request it is answering, and returns.
pub async fn serve(listener: TcpListener, router: Router, limits: ConnectionLimits, stop: impl Future<Output = ()>) {
    let permits = Arc::new(Semaphore::new(limits.max_connections.get()));
    let graceful = GracefulShutdown::new();
    let mut http = http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.request_timeout);
    let mut stop = std::pin::pin!(stop);
    loop {
        let (stream, permit) = tokio::select! {
            _ = &mut stop => break,
            accepted = accept(&listener, &permits) => accepted,
        };
        // Answers are one small write each: no reason to hold them for Nagle's algorithm.
        stream.set_nodelay(true).ok();
        let service = TowerToHyperService::new(RequestBodyDeadline::new(router.clone(), limits.request_timeout));
        let conn = graceful.watch(http.serve_connection(TokioIo::new(stream), service));
        tokio::spawn(async move {
            if let Err(e) = conn.await {
                tracing::debug!(error = %e, "connection closed");
            }
            drop(permit);
        });
    }
    drop(listener);
    graceful.shutdown().await;
}

/// The next connection, once fewer than the limit are open. An error from `accept` (out of
/// file descriptors, a connection reset in the backlog) is logged and retried after a pause,
/// as `axum::serve` does, rather than ending the server.
async fn accept(listener: &TcpListener, permits: &Arc<Semaphore>) -> (TcpStream, OwnedSemaphorePermit) {
    let permit = permits
        .clone()
        .acquire_owned()
        .await
        .expect("the semaphore is never closed");
    loop {
        match listener.accept().await {
            Ok((stream, _)) => return (stream, permit),
            Err(e) => {
                tracing::warn!(error = %e, "accept failed");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}
