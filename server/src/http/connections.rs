//! The accept loop: one hyper HTTP/1.1 connection per client, with the bounds `axum::serve` has
//! no setting for. Without them a client could keep connections open that send nothing, or half a
//! request head, for ever, or hold every connection the server serves, and lock every other client
//! out.
//!
//! - A connection has `idle_timeout` to send each request head, counted from when the previous
//!   answer went out (hyper's header-read timer starts as soon as the connection waits for a
//!   head), and `request_timeout` for a request's body. An idle keep-alive connection is closed
//!   after `idle_timeout`; the Python and Rust clients open a new one on their next call.
//! - One client address (an IPv6 /64) may hold `max_connections_per_client` at once. Its next
//!   connection is answered at once with 429 `too_many_connections` and closed.
//! - At most `max_connections` are served at once. When a new one comes and all are open, the
//!   connection idle longest (no request in flight) is closed to make room, so a holder of idle
//!   keep-alive connections cannot delay anyone; only when every connection is busy does the new
//!   one wait in the kernel's backlog.

use super::error::ApiError;
use axum::Router;
use axum::extract::FromRequestParts;
use axum::http::StatusCode;
use axum::http::request::Parts;
use axum::response::IntoResponse;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use std::collections::HashMap;
use std::convert::Infallible;
use std::future::Future;
use std::net::{IpAddr, Ipv6Addr};
use std::num::NonZeroUsize;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Notify, OwnedSemaphorePermit, Semaphore};
use tokio::task::JoinSet;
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
    /// Connections one client address may hold at once.
    pub max_connections_per_client: NonZeroUsize,
}

impl ConnectionLimits {
    /// A client's default share of the connections: a quarter, at least one.
    pub fn default_share(max_connections: NonZeroUsize) -> NonZeroUsize {
        NonZeroUsize::new(max_connections.get() / 4).unwrap_or(NonZeroUsize::MIN)
    }
}

/// How long a connection closed to make room may take to finish what it is sending: a head
/// half sent is not waited for, and an answer of a few KiB goes out well within it.
const EVICTION_GRACE: Duration = Duration::from_millis(50);

/// Refused connections answered at once; past this many more are dropped unanswered, so that a
/// flood of refusals holds no more than this.
const REFUSALS: usize = 64;

/// One open connection, as the accept loop sees it.
struct Open {
    peer: Peer,
    /// Requests in flight on it.
    busy: Arc<AtomicUsize>,
    /// When its last answer went out (or it was accepted).
    idle_since: Arc<Mutex<Instant>>,
    /// Asks it to close once its request in flight is answered.
    close: Arc<Notify>,
}

/// The open connections, by a number the accept loop gives each.
#[derive(Default)]
struct Registry {
    open: Mutex<HashMap<u64, Open>>,
}

impl Registry {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Open>> {
        self.open.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn held_by(&self, peer: Peer) -> usize {
        self.lock().values().filter(|o| o.peer == peer).count()
    }

    /// Asks the connection idle longest to close; false if every one is busy.
    fn close_idlest(&self) -> bool {
        let open = self.lock();
        let idlest = open
            .values()
            .filter(|o| o.busy.load(Ordering::Acquire) == 0)
            .min_by_key(|o| *o.idle_since.lock().unwrap_or_else(|p| p.into_inner()));
        idlest.map(|o| o.close.notify_one()).is_some()
    }
}

/// Serves `router` on every connection `listener` accepts until `stop` completes, then stops
/// accepting, lets each connection finish the request it is answering, and returns.
pub async fn serve(listener: TcpListener, router: Router, limits: ConnectionLimits, stop: impl Future<Output = ()>) {
    let permits = Arc::new(Semaphore::new(limits.max_connections.get()));
    let refusals = Arc::new(Semaphore::new(REFUSALS));
    let registry = Arc::new(Registry::default());
    let mut tasks = JoinSet::new();
    let mut http = http1::Builder::new();
    http.timer(TokioTimer::new()).header_read_timeout(limits.idle_timeout);
    let mut stop = std::pin::pin!(stop);
    let (stopping, stopped) = tokio::sync::watch::channel(false);
    let mut next = 0u64;
    loop {
        while tasks.try_join_next().is_some() {}
        let (stream, peer) = tokio::select! {
            _ = &mut stop => break,
            accepted = accept(&listener) => accepted,
        };
        // Answers are one small write each: no reason to hold them for Nagle's algorithm.
        stream.set_nodelay(true).ok();
        if registry.held_by(peer) >= limits.max_connections_per_client.get() {
            if let Ok(permit) = refusals.clone().try_acquire_owned() {
                tasks.spawn(refuse(http.clone(), stream, limits.max_connections_per_client, permit));
            }
            continue;
        }
        let permit = match permits.clone().try_acquire_owned() {
            Ok(p) => p,
            Err(_) => {
                registry.close_idlest();
                tokio::select! {
                    _ = &mut stop => break,
                    p = permits.clone().acquire_owned() => p.expect("the semaphore is never closed"),
                }
            }
        };
        next += 1;
        let (id, busy, idle_since, close) = (
            next,
            Arc::default(),
            Arc::new(Mutex::new(Instant::now())),
            Arc::default(),
        );
        registry.lock().insert(
            id,
            Open {
                peer,
                busy: Arc::clone(&busy),
                idle_since: Arc::clone(&idle_since),
                close: Arc::clone(&close),
            },
        );
        let answered = Arc::clone(&busy);
        let service = RequestBodyDeadline::new(router.clone(), limits.request_timeout)
            .map_request(move |mut req: hyper::Request<hyper::body::Incoming>| {
                busy.fetch_add(1, Ordering::AcqRel);
                req.extensions_mut().insert(peer);
                req
            })
            .map_response(move |r| {
                *idle_since.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
                answered.fetch_sub(1, Ordering::AcqRel);
                r
            });
        let conn = http.serve_connection(TokioIo::new(stream), TowerToHyperService::new(service));
        let registry = Arc::clone(&registry);
        let mut stopped = stopped.clone();
        tasks.spawn(async move {
            let mut conn = std::pin::pin!(conn);
            let closed = tokio::select! {
                r = conn.as_mut() => Some(r),
                // The server stops: the request in flight is answered, however long it takes.
                _ = async { stopped.wait_for(|s| *s).await.is_ok() } => {
                    conn.as_mut().graceful_shutdown();
                    Some(conn.await)
                }
                _ = close.notified() => {
                    conn.as_mut().graceful_shutdown();
                    tokio::time::timeout(EVICTION_GRACE, conn).await.ok()
                }
            };
            if let Some(Err(e)) = closed {
                tracing::debug!(error = %e, "connection closed");
            }
            registry.lock().remove(&id);
            drop(permit);
        });
    }
    drop(listener);
    stopping.send_replace(true);
    while tasks.join_next().await.is_some() {}
}

/// Answers a connection over its client's share: its first request gets 429
/// `too_many_connections`, and the connection closes.
async fn refuse(mut http: http1::Builder, stream: TcpStream, cap: NonZeroUsize, permit: OwnedSemaphorePermit) {
    http.keep_alive(false);
    let service = hyper::service::service_fn(move |_req: hyper::Request<hyper::body::Incoming>| async move {
        let mut e = ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "too_many_connections",
            format!("this client address holds its maximum of {cap} open connections; reuse or close one"),
        );
        e.retry_after = Some(1);
        Ok::<_, Infallible>(e.into_response())
    });
    http.serve_connection(TokioIo::new(stream), service).await.ok();
    drop(permit);
}

/// The next connection. An error from `accept` (out of file descriptors, a connection reset in
/// the backlog) is logged and retried after a pause, as `axum::serve` does, rather than ending
/// the server.
async fn accept(listener: &TcpListener) -> (TcpStream, Peer) {
    loop {
        match listener.accept().await {
            Ok((stream, addr)) => return (stream, Peer::of(addr.ip())),
            Err(e) => {
                tracing::warn!(error = %e, "accept failed");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}
