//! The one place the routes are declared: every resource's handlers, the OpenAPI document built
//! from them, the fallbacks and the middleware.

use super::error::ApiError;
use super::error::BodyLimit;
use super::store::Store;
use super::wire::EnvDescription;
use super::{AppState, ServeConfig, batches, envelopes, envs, evaluations, families, leaderboard, service, sessions};
use crate::db::Db;
use axum::Extension;
use axum::extract::{MatchedPath, Request};
use axum::http::{HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use servoarena_env::{
    episode::Env,
    scenario::{env_ids, make_spec},
};
use sha2::{Digest, Sha256};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tower_http::catch_panic::CatchPanicLayer;
use tracing::Instrument;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

#[derive(OpenApi)]
#[openapi(info(
    title = "servoarena",
    description = "Visual-servoing episodes over HTTP with gymnasium's reset/step semantics. Errors are JSON {code, message, field?, expected?, got?}."
),
    modifiers(&BearerAuth),
    // A `config`'s fields are typed as the spec's (`wire::spec_overrides`), which refers to these.
    components(schemas(servoarena_env::scenario::EnvSpec))
)]
struct ApiDoc;

/// Declares the bearer token that POST /v1/evaluations needs (`servoarena token create`).
struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, api: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};
        api.components
            .get_or_insert_with(Default::default)
            .add_security_scheme("bearer", SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)));
    }
}

/// The router with its OpenAPI document.
pub fn app(config: &ServeConfig) -> Result<(axum::Router, utoipa::openapi::OpenApi), Box<dyn std::error::Error>> {
    let mut described = Vec::new();
    for id in env_ids() {
        described.push(EnvDescription::of(&Env::new(make_spec(&id)?)?));
    }
    let db = Db::open(&config.db).map_err(|e| format!("cannot open the database {}: {e}", config.db.display()))?;
    let secret = db.hidden_secret()?;
    // Evaluations lived in the previous server's memory: those it left running are over.
    let interrupted = db.interrupt_running()?;
    if interrupted > 0 {
        tracing::info!(interrupted, "evaluations left running by a previous server");
    }
    let state = Arc::new(AppState {
        sessions: Store::new(config.sessions),
        envs: described,
        db: Mutex::new(db),
        secret,
        evaluations_per_hour: config.evaluations_per_hour,
        batch_threads: config.batch_threads,
    });
    let (router, mut api) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(service::info))
        .routes(routes!(envs::envs))
        .routes(routes!(envs::env))
        .routes(routes!(sessions::create_session))
        .routes(routes!(sessions::session, sessions::delete_session))
        .routes(routes!(sessions::reset))
        .routes(routes!(sessions::step))
        .routes(routes!(sessions::frame))
        .routes(routes!(service::echo))
        .merge(
            OpenApiRouter::new()
                .routes(routes!(batches::create_batch))
                .routes(routes!(batches::delete_batch))
                .routes(routes!(batches::reset_batch))
                .routes(routes!(batches::step_batch))
                .layer(Extension(BodyLimit(config.batch_body_limit))),
        )
        .routes(routes!(evaluations::create_evaluation))
        .routes(routes!(evaluations::evaluation, evaluations::delete_evaluation))
        .routes(routes!(evaluations::reset_evaluation))
        .routes(routes!(evaluations::step_evaluation))
        .routes(routes!(leaderboard::leaderboard))
        .routes(routes!(families::families))
        .routes(routes!(envelopes::envelopes))
        .routes(routes!(envelopes::plot))
        .routes(routes!(leaderboard::run))
        .routes(routes!(leaderboard::episode))
        .routes(routes!(leaderboard::figure))
        .routes(routes!(service::healthz))
        .with_state(state.clone())
        .split_for_parts();
    api.info.version = env!("CARGO_PKG_VERSION").into();
    let doc = document_body_errors(serde_json::to_value(&api)?);
    let router = router
        .route("/v1/openapi.json", get(move || async move { axum::Json(doc) }))
        .route("/docs", get(docs))
        .route("/", get(leaderboard::page))
        .fallback(|| async { ApiError::not_found("no_route", "no such endpoint; see /v1/openapi.json") })
        .method_not_allowed_fallback(|| async {
            ApiError::new(
                StatusCode::METHOD_NOT_ALLOWED,
                "method_not_allowed",
                "method not allowed on this endpoint",
            )
        })
        .layer(Extension(BodyLimit(config.body_limit)));
    let reaper = state;
    tokio::spawn(async move {
        loop {
            tokio::time::sleep(Duration::from_millis(500)).await;
            reaper.sessions.reap();
            let s = reaper.clone();
            tokio::task::spawn_blocking(move || evaluations::record_expired(&s))
                .await
                .ok();
            if reaper.sessions.take_freed() {
                tokio::task::spawn_blocking(return_freed_memory);
            }
        }
    });
    Ok((with_layers(router), api))
}

/// What wraps every route: a request id and log span, `Connection: close` on an answer that
/// left the request's body unread, and a panic caught as a JSON 500 (logged by `log_panics`).
fn with_layers(router: axum::Router) -> axum::Router {
    router
        .layer(CatchPanicLayer::custom(|_| {
            ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                "the server failed on this request",
            )
            .into_response()
        }))
        .layer(axum::middleware::from_fn(close_if_unread))
        .layer(axum::middleware::from_fn(request_id))
}

/// Logs a panic as one JSON line (the subscriber's format, with the request's span and so its
/// id) instead of the default hook's plain text.
pub fn log_panics() {
    std::panic::set_hook(Box::new(|info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into());
        let location = info
            .location()
            .map(|l| format!("{}:{}", l.file(), l.line()))
            .unwrap_or_default();
        tracing::error!(panic = %message, %location, "panic");
    }));
}

/// Gives the heap that dropped sessions freed back to the OS: glibc keeps it otherwise (8,192
/// deleted arm envs held ~700 MiB resident for good).
fn return_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // malloc_trim only releases free pages of glibc's own heap.
        unsafe extern "C" {
            safe fn malloc_trim(pad: usize) -> std::ffi::c_int;
        }
        malloc_trim(0);
    }
}

/// Whether a request's body was read to its end.
struct Tracked {
    inner: axum::body::Body,
    done: Arc<AtomicBool>,
}

impl http_body::Body for Tracked {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        let polled = std::pin::Pin::new(&mut self.inner).poll_frame(cx);
        if matches!(polled, std::task::Poll::Ready(None)) || self.inner.is_end_stream() {
            self.done.store(true, Ordering::Relaxed);
        }
        polled
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// hyper cannot keep a connection whose last request body was left unread (a refusal before
/// the body, a route that takes none): it closes it. The answer says so, so that the client
/// does not send its next request into a closing connection.
async fn close_if_unread(req: Request, next: Next) -> Response {
    use http_body::Body as _;
    if req.body().is_end_stream() {
        return next.run(req).await;
    }
    let done = Arc::new(AtomicBool::new(false));
    let req = req.map(|inner| {
        axum::body::Body::new(Tracked {
            inner,
            done: done.clone(),
        })
    });
    let mut res = next.run(req).await;
    if !done.load(Ordering::Relaxed) {
        res.headers_mut()
            .insert(axum::http::header::CONNECTION, HeaderValue::from_static("close"));
    }
    res
}

/// Adds, to every operation that takes a body, the refusals any body can get: 400 (malformed
/// JSON, or not the schema), 408 (sent too slowly), 413 (too large) and 415 (not JSON), all
/// `ApiError`. A 422 (the env refuses what the schema allows) each operation states itself.
fn document_body_errors(mut doc: serde_json::Value) -> serde_json::Value {
    let error = serde_json::json!({
        "description": "refused: see code and message",
        "content": { "application/json": { "schema": { "$ref": "#/components/schemas/ApiError" } } }
    });
    if let Some(paths) = doc["paths"].as_object_mut() {
        for item in paths.values_mut() {
            for op in item.as_object_mut().into_iter().flat_map(|m| m.values_mut()) {
                let has_body = op.get("requestBody").is_some();
                let Some(responses) = op["responses"].as_object_mut() else {
                    continue;
                };
                if has_body {
                    for status in ["400", "408", "413", "415"] {
                        responses.entry(status).or_insert_with(|| error.clone());
                    }
                }
                // OpenAPI requires a description on every response; client generators refuse
                // a document without.
                for (status, response) in responses.iter_mut() {
                    if response
                        .get("description")
                        .and_then(|d| d.as_str())
                        .is_none_or(str::is_empty)
                    {
                        response["description"] = response_description(status).into();
                    }
                }
            }
        }
    }
    doc
}

/// What a response of `status` means on this API, where a route says no more.
fn response_description(status: &str) -> &'static str {
    match status {
        "200" => "the result",
        "201" => "created",
        "204" => "done; no body",
        "400" => "refused: the body or query does not fit the schema",
        "401" => "refused: no valid bearer token",
        "403" => "refused: not shown to anyone",
        "404" => "refused: no such env, session, evaluation, run or route",
        "409" => {
            "refused: the session's state does not allow it (not reset, or an episode running or over), or a scored evaluation of its plant runs from this address"
        }
        "410" => "gone: the session or evaluation ended or expired",
        "413" => "refused: the body is over the route's limit",
        "415" => "refused: the body is not application/json",
        "422" => "refused: a value is out of its bounds or not allowed",
        "429" => "refused: over a limit; Retry-After says when to try again",
        "503" => "the leaderboard's store is unavailable; retry",
        _ => "see code and message",
    }
}

static NEXT_REQUEST: AtomicU64 = AtomicU64::new(1);

/// Gives every request an id (the `x-request-id` response header) and a log span. The span names
/// the matched route's template (`/v1/evaluations/{evaluation_id}/step`), never the path itself:
/// a session or evaluation id is a capability and stays out of the logs; a path no route matched
/// is logged as a short hash.
async fn request_id(req: Request, next: Next) -> Response {
    let id = NEXT_REQUEST.fetch_add(1, Ordering::Relaxed);
    let route = match req.extensions().get::<MatchedPath>() {
        Some(m) => m.as_str().to_string(),
        None => {
            let digest = Sha256::digest(req.uri().path().as_bytes());
            format!(
                "unmatched:{:02x}{:02x}{:02x}{:02x}",
                digest[0], digest[1], digest[2], digest[3]
            )
        }
    };
    let span = tracing::info_span!("request", id, method = %req.method(), route = %route);
    async move {
        let mut res = next.run(req).await;
        tracing::info!(status = res.status().as_u16(), "done");
        res.headers_mut().insert("x-request-id", HeaderValue::from(id));
        res
    }
    .instrument(span)
    .await
}

/// A page listing the API, built from the OpenAPI document in the browser (no external assets).
async fn docs() -> impl IntoResponse {
    Html(include_str!("docs.html"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use tower::ServiceExt;

    /// Log lines, as the JSON subscriber writes them.
    #[derive(Clone, Default)]
    struct Lines(Arc<Mutex<Vec<u8>>>);

    impl Write for Lines {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_panic_is_a_json_500_and_one_json_log_line_with_the_request_id() {
        let lines = Lines::default();
        let writer = lines.clone();
        let subscriber = tracing_subscriber::fmt()
            .json()
            .with_writer(move || writer.clone())
            .finish();
        let _default = tracing::subscriber::set_default(subscriber);
        let previous = std::panic::take_hook();
        log_panics();
        // Not a production route: the router wrapped in the production layers.
        let router = with_layers(axum::Router::new().route(
            "/boom",
            get(|| async {
                if std::hint::black_box(true) {
                    panic!("deliberately");
                }
                "unreachable"
            }),
        ));
        let runtime = tokio::runtime::Builder::new_current_thread().build().unwrap();
        let res = runtime
            .block_on(router.oneshot(Request::get("/boom").body(axum::body::Body::empty()).unwrap()))
            .unwrap();
        std::panic::set_hook(previous);
        assert_eq!(res.status(), StatusCode::INTERNAL_SERVER_ERROR);
        let id: u64 = res.headers()["x-request-id"].to_str().unwrap().parse().unwrap();
        let body = runtime
            .block_on(axum::body::to_bytes(res.into_body(), 1 << 16))
            .unwrap();
        let body: serde_json::Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(body["code"], "internal", "{body}");
        assert!(body["message"].is_string(), "{body}");
        let logged = String::from_utf8(lines.0.lock().unwrap().clone()).unwrap();
        let panics: Vec<serde_json::Value> = logged
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not a JSON line ({e}): {l}")))
            .filter(|l: &serde_json::Value| l["fields"]["message"] == "panic")
            .collect();
        assert_eq!(panics.len(), 1, "{logged}");
        assert_eq!(panics[0]["fields"]["panic"], "deliberately", "{logged}");
        assert_eq!(panics[0]["level"], "ERROR");
        assert_eq!(panics[0]["span"]["id"], id, "{logged}");
    }
}
