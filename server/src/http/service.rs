//! What the server says about itself: versions and counts, liveness, and the echo floor of a
//! round trip.

use super::AppState;
use super::blocking::blocking;
use super::error::{ApiError, JsonBody};
use super::wire::{EnvSummary, ServerInfo, StepRequest};
use axum::Json;
use axum::extract::State;
use std::sync::Arc;

/// Server, protocol and Rapier versions, every env id with its spec hash, and counts.
#[utoipa::path(get, path = "/v1/info", responses((status = 200, body = ServerInfo), (status = 503, body = ApiError)))]
pub async fn info(State(s): State<Arc<AppState>>) -> Result<Json<ServerInfo>, ApiError> {
    let db = s.clone();
    let (leaderboard_runs, schema_version) = blocking(move || {
        let db = db.db();
        Ok((db.run_count(), db.schema_version()))
    })
    .await?;
    let open = s.sessions.counts();
    Ok(Json(ServerInfo {
        server: "servoarena".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        protocol: "1".into(),
        rapier: "0.36".into(),
        rapier_features: vec!["dim3".into(), "f32".into()],
        envs: s
            .envs
            .iter()
            .map(|e| EnvSummary {
                id: e.id.clone(),
                spec_hash: e.spec_hash.clone(),
            })
            .collect(),
        sessions: open.sessions,
        batches: open.batches,
        evaluations: open.evaluations,
        leaderboard_runs: leaderboard_runs.map_err(ApiError::store_unavailable)?,
        schema_version: schema_version.map_err(ApiError::store_unavailable)?,
    }))
}

/// Sends its body back: the floor of a round trip, for `servoarena-bench bench-http`.
#[utoipa::path(post, path = "/v1/echo", request_body = StepRequest,
    responses((status = 200, body = StepRequest), (status = 422, body = ApiError)))]
pub async fn echo(JsonBody(req): JsonBody<StepRequest>) -> Result<Json<StepRequest>, ApiError> {
    // What it sends back must be a step body, as the schema says: 1 to 12 numbers.
    let n = req.action.len();
    if !(1..=12).contains(&n) {
        return Err(
            ApiError::unprocessable("bad_action", format!("1 to 12 numbers expected, got {n}"))
                .field("action")
                .expected("1 to 12 numbers", n.to_string()),
        );
    }
    Ok(Json(req))
}

/// Liveness.
#[utoipa::path(get, path = "/healthz", responses((status = 200, body = String)))]
pub async fn healthz() -> &'static str {
    "ok"
}
