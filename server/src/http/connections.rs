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
use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::convert::Infallible;
use std::future::Future;
use std::net::{IpAddr, Ipv6Addr};
use std::num::NonZeroUsize;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tower::ServiceExt;
use tower_http::timeout::RequestBodyDeadline;

/// The client a request came from, as the per-client shares count it: an IPv4 address, or an
/// IPv6 address's /64 (one host's usual allocation, which it could otherwise cycle through).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Peer(pub IpAddr);

impl Peer {
    pub fn of(ip: IpAddr) -> Self {
        match ip.to_canonical() {
            IpAddr::V6(v6) => Peer(IpAddr::V6(Ipv6Addr::from_bits(v6.to_bits() & !u128::from(u64::MAX)))),
            v4 => Peer(v4),
        }
    }
}

/// The peer `serve` recorded; a request that came by no connection (a router called in
/// process) is the unspecified address.
impl<S: Send + Sync> FromRequestParts<S> for Peer {
    type Rejection = Infallible;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        Ok(parts
            .extensions
            .get::<Peer>()
            .copied()
            .unwrap_or(Peer(IpAddr::from([0, 0, 0, 0]))))
    }
}

/// How long a connection may take over a request, and how many the server serves at once.
#[derive(Clone, Copy, Debug)]
pub struct ConnectionLimits {
    /// The longest a connection may sit idle before a request, or take to send its head.
    pub idle_timeout: Duration,
    /// The longest a request's body may take to arrive after its head.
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
    http.timer(TokioTimer::new()).header_read_timeout(limits.idle_timeout);
    let mut stop = std::pin::pin!(stop);
    loop {
        let (stream, peer, permit) = tokio::select! {
            _ = &mut stop => break,
            accepted = accept(&listener, &permits) => accepted,
        };
        // Answers are one small write each: no reason to hold them for Nagle's algorithm.
        stream.set_nodelay(true).ok();
        let service = RequestBodyDeadline::new(router.clone(), limits.request_timeout).map_request(
            move |mut req: hyper::Request<hyper::body::Incoming>| {
                req.extensions_mut().insert(peer);
                req
            },
        );
        let service = TowerToHyperService::new(service);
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
async fn accept(listener: &TcpListener, permits: &Arc<Semaphore>) -> (TcpStream, Peer, OwnedSemaphorePermit) {
    let permit = permits
        .clone()
        .acquire_owned()
        .await
        .expect("the semaphore is never closed");
    loop {
        match listener.accept().await {
            Ok((stream, addr)) => return (stream, Peer::of(addr.ip()), permit),
            Err(e) => {
                tracing::warn!(error = %e, "accept failed");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}
