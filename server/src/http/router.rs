//! The one place the routes are declared: every resource's handlers, the OpenAPI document built
//! from them, the fallbacks and the middleware.

use super::error::ApiError;
use super::store::{Limits, Store};
use super::wire::EnvDescription;
use super::{AppState, ServeConfig, batches, envs, evaluations, leaderboard, service, sessions};
use crate::db::Db;
use axum::extract::{DefaultBodyLimit, MatchedPath, Request};
use axum::http::{HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use servoarena_env::task::{Env, env_ids, make_spec};
use sha2::{Digest, Sha256};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tracing::Instrument;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

#[derive(OpenApi)]
#[openapi(info(
    title = "servoarena",
    description = "Visual-servoing episodes over HTTP with gymnasium's reset/step semantics. Errors are JSON {code, message, field?, expected?, got?}."
),
    modifiers(&BearerAuth)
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
        sessions: Store::new(Limits {
            idle_ttl: config.idle_ttl,
            max_age: config.max_age,
            max_sessions: config.max_sessions,
        }),
        envs: described,
        db: Mutex::new(db),
        secret,
        evaluations_per_hour: config.evaluations_per_hour,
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
                .layer(DefaultBodyLimit::max(config.batch_body_limit)),
        )
        .routes(routes!(evaluations::create_evaluation))
        .routes(routes!(evaluations::evaluation, evaluations::delete_evaluation))
        .routes(routes!(evaluations::reset_evaluation))
        .routes(routes!(evaluations::step_evaluation))
        .routes(routes!(leaderboard::leaderboard))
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
        .layer(DefaultBodyLimit::max(config.body_limit))
        .layer(axum::middleware::from_fn(request_id));
    let reaper = state;
    tokio::spawn(async move {
        loop {
            tokio::time::sleep(Duration::from_millis(500)).await;
            reaper.sessions.reap();
            let s = reaper.clone();
            tokio::task::spawn_blocking(move || evaluations::record_expired(&s)).await.ok();
        }
    });
    Ok((router, api))
}

/// Adds, to every operation that takes a body, the refusals any body can get: 400 (malformed
/// JSON), 408 (sent too slowly), 413 (too large), 415 (not JSON) and 422 (not the schema), all
/// `ApiError`.
fn document_body_errors(mut doc: serde_json::Value) -> serde_json::Value {
    let error = serde_json::json!({
        "description": "refused: see code and message",
        "content": { "application/json": { "schema": { "$ref": "#/components/schemas/ApiError" } } }
    });
    if let Some(paths) = doc["paths"].as_object_mut() {
        for item in paths.values_mut() {
            for op in item.as_object_mut().into_iter().flat_map(|m| m.values_mut()) {
                if op.get("requestBody").is_none() {
                    continue;
                }
                if let Some(responses) = op["responses"].as_object_mut() {
                    for status in ["400", "408", "413", "415", "422"] {
                        responses.entry(status).or_insert_with(|| error.clone());
                    }
                }
            }
        }
    }
    doc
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
            format!("unmatched:{:02x}{:02x}{:02x}{:02x}", digest[0], digest[1], digest[2], digest[3])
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
