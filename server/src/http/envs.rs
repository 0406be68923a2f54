//! The env resource: every registered env described (GET /v1/envs, /v1/envs/{id}), and the spec a
//! session, batch or evaluation of an env id runs.

use super::AppState;
use super::error::{ApiError, PathParam};
use super::wire::EnvDescription;
use axum::Json;
use axum::extract::State;
use servoarena_env::scenario::{EnvSpec, SpecError, make_spec_with};
use std::sync::Arc;

/// Every registered env, described.
#[utoipa::path(get, path = "/v1/envs", responses((status = 200, body = Vec<EnvDescription>)))]
pub async fn envs(State(s): State<Arc<AppState>>) -> Json<Vec<EnvDescription>> {
    Json(s.envs.clone())
}

/// One env: spaces (per-element bounds, infinities as strings), units, reward, termination.
///
/// `description` is the env's own account of itself, block by block (`servoarena envs --full`
/// prints it as text).
#[utoipa::path(get, path = "/v1/envs/{env_id}", params(("env_id" = String, Path)),
    responses((status = 200, body = EnvDescription), (status = 404, body = ApiError)))]
pub async fn env(
    State(s): State<Arc<AppState>>,
    PathParam(env_id): PathParam<String>,
) -> Result<Json<EnvDescription>, ApiError> {
    s.envs
        .iter()
        .find(|e| e.id == env_id)
        .cloned()
        .map(Json)
        .ok_or_else(|| unknown_env(&env_id))
}

fn unknown_env(id: &str) -> ApiError {
    ApiError::not_found("unknown_env", format!("unknown env id {id:?}; GET /v1/envs lists them")).field("env_id")
}

/// The spec of `env_id` with the top-level fields of `config` replaced.
pub fn spec_with(
    env_id: &str,
    config: Option<serde_json::Map<String, serde_json::Value>>,
) -> Result<EnvSpec, ApiError> {
    make_spec_with(env_id, config).map_err(|e| match e {
        SpecError::UnknownId(_) => unknown_env(env_id),
        e => ApiError::unprocessable("bad_config", e.to_string()).field("config"),
    })
}
