//! The handlers of /v1. Physics runs on tokio's blocking threads, never on its async workers.

use super::AppState;
use super::error::{ApiError, JsonBody, PathParam};
use super::sessions::{Kind, Session, format_id, lock_kind, parse_id};
use super::wire::*;
use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use servoarena_env::task::{Env, EnvError, EnvSpec, Frame, make_spec};
use std::sync::Arc;

type Shared = State<Arc<AppState>>;

/// Runs `f` off the async workers: `block_in_place` hands this worker's queue to another thread
/// and runs `f` here as a blocking thread, without the hand-off and wake-up that `spawn_blocking`
/// costs (measured by `servoarena bench-http`: 21-24% over the echo floor against 27-30%). A panic
/// in `f` is a 500 with a JSON body, not a lost connection.
pub(super) async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::block_in_place(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))).unwrap_or_else(|_| {
        Err(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "the simulation failed",
        ))
    })
}

/// Server, protocol and Rapier versions, every env id with its spec hash, and counts.
#[utoipa::path(get, path = "/v1/info", responses((status = 200, body = ServerInfo), (status = 503, body = ApiError)))]
pub async fn info(State(s): Shared) -> Result<Json<ServerInfo>, ApiError> {
    let db = s.clone();
    let (leaderboard_runs, schema_version) = blocking(move || {
        let db = db.db();
        Ok((db.run_count(), db.schema_version()))
    })
    .await?;
    let store = super::evaluations::store_error;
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
        sessions: s.sessions.len(),
        leaderboard_runs: leaderboard_runs.map_err(store)?,
        schema_version: schema_version.map_err(store)?,
    }))
}

/// Every registered env, described.
#[utoipa::path(get, path = "/v1/envs", responses((status = 200, body = Vec<EnvDescription>)))]
pub async fn envs(State(s): Shared) -> Json<Vec<EnvDescription>> {
    Json(s.envs.clone())
}

/// One env: spaces (per-element bounds, infinities as strings), units, reward, termination.
#[utoipa::path(get, path = "/v1/envs/{env_id}", params(("env_id" = String, Path)),
    responses((status = 200, body = EnvDescription), (status = 404, body = ApiError)))]
pub async fn env(State(s): Shared, PathParam(env_id): PathParam<String>) -> Result<Json<EnvDescription>, ApiError> {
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
pub(super) fn spec_with(
    env_id: &str,
    config: Option<serde_json::Map<String, serde_json::Value>>,
) -> Result<EnvSpec, ApiError> {
    let spec = make_spec(env_id).map_err(|_| unknown_env(env_id))?;
    match config {
        None => Ok(spec),
        Some(patch) => spec
            .with_overrides(patch)
            .map_err(|e| ApiError::unprocessable("bad_config", e.to_string()).field("config")),
    }
}

/// Opens a session on an env: its own world, stepped only by this session's requests.
#[utoipa::path(post, path = "/v1/sessions", request_body = CreateSession,
    responses((status = 201, body = SessionCreated), (status = 404, body = ApiError), (status = 422, body = ApiError),
        (status = 429, body = ApiError)))]
pub async fn create_session(
    State(s): Shared,
    JsonBody(req): JsonBody<CreateSession>,
) -> Result<(StatusCode, Json<SessionCreated>), ApiError> {
    let spec = spec_with(&req.env_id, req.config)?;
    let env_id = req.env_id.clone();
    let env = blocking(move || Env::new(spec).map_err(ApiError::from)).await?;
    let created = SessionCreated {
        session_id: String::new(),
        env_id: env_id.clone(),
        spec_hash: format!("{:016x}", env.spec_hash()),
        spec: serde_json::to_value(env.spec()).unwrap_or_default(),
        observation_space: Space::observation(&env),
        action_space: Space::action(&env),
        idle_ttl_s: s.sessions.limits.idle_ttl.as_secs_f64(),
        dt_s: env.spec().dt(),
    };
    let id = s.sessions.insert(Session::single(env, env_id))?;
    Ok((
        StatusCode::CREATED,
        Json(SessionCreated {
            session_id: format_id(id),
            ..created
        }),
    ))
}

/// Status, step count and expiry of a session.
#[utoipa::path(get, path = "/v1/sessions/{session_id}", params(("session_id" = String, Path)),
    responses((status = 200, body = SessionStatus), (status = 404, body = ApiError), (status = 410, body = ApiError)))]
pub async fn session(
    State(s): Shared,
    PathParam(session_id): PathParam<String>,
) -> Result<Json<SessionStatus>, ApiError> {
    let id = parse_id(&session_id)?;
    let session = s.sessions.get(id)?;
    let expires_at = s.sessions.expires_at(id).unwrap_or(0.0);
    blocking(move || {
        let g = lock_kind(&session, Kind::Single)?;
        Ok(Json(SessionStatus {
            session_id: format_id(id),
            env_id: g.env_id.clone(),
            status: g.status().into(),
            steps: g.steps,
            expires_at,
        }))
    })
    .await
}

/// Ends a session. Deleting it again is not an error.
#[utoipa::path(delete, path = "/v1/sessions/{session_id}", params(("session_id" = String, Path)),
    responses((status = 204), (status = 404, body = ApiError)))]
pub async fn delete_session(
    State(s): Shared,
    PathParam(session_id): PathParam<String>,
) -> Result<StatusCode, ApiError> {
    s.sessions.remove(parse_id(&session_id)?, Kind::Single)?;
    Ok(StatusCode::NO_CONTENT)
}

/// gymnasium's reset(seed, options) -> (obs, info).
#[utoipa::path(post, path = "/v1/sessions/{session_id}/reset", params(("session_id" = String, Path)),
    request_body = ResetRequest,
    responses((status = 200, body = ResetResponse), (status = 404, body = ApiError), (status = 410, body = ApiError),
        (status = 422, body = ApiError)))]
pub async fn reset(
    State(s): Shared,
    PathParam(session_id): PathParam<String>,
    JsonBody(req): JsonBody<ResetRequest>,
) -> Result<Json<ResetResponse>, ApiError> {
    let session = s.sessions.get(parse_id(&session_id)?)?;
    blocking(move || {
        let mut g = lock_kind(&session, Kind::Single)?;
        let (obs, info) = g.env().reset(req.seed, &req.options.unwrap_or_default())?;
        Ok(Json(ResetResponse {
            obs: obs.vector(),
            info,
        }))
    })
    .await
}

/// gymnasium's step(action) -> (obs, reward, terminated, truncated, info).
#[utoipa::path(post, path = "/v1/sessions/{session_id}/step", params(("session_id" = String, Path)),
    request_body = StepRequest,
    responses((status = 200, body = StepResponse), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 410, body = ApiError), (status = 422, body = ApiError)))]
pub async fn step(
    State(s): Shared,
    PathParam(session_id): PathParam<String>,
    JsonBody(req): JsonBody<StepRequest>,
) -> Result<Json<StepResponse>, ApiError> {
    let session = s.sessions.get(parse_id(&session_id)?)?;
    blocking(move || {
        let mut g = lock_kind(&session, Kind::Single)?;
        let env = g.env();
        let action = super::wire::action(&req.action, env.action_bounds().len(), "action")?;
        let step = env.step(&action)?;
        g.steps += 1;
        Ok(Json(StepResponse::of(step)))
    })
    .await
}

/// What a rendered frame of the session shows, as numbers: the target's image now and at the
/// desired pose (true pixels) and the scene (camera poses, target, arm, table). The Python
/// package draws its rgb_array from it, in-process and remote alike.
#[utoipa::path(get, path = "/v1/sessions/{session_id}/frame", params(("session_id" = String, Path)),
    responses((status = 200, body = Frame), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 410, body = ApiError)))]
pub async fn frame(State(s): Shared, PathParam(session_id): PathParam<String>) -> Result<Json<Frame>, ApiError> {
    let session = s.sessions.get(parse_id(&session_id)?)?;
    blocking(move || {
        let mut g = lock_kind(&session, Kind::Single)?;
        let frame = g.env().frame().ok_or(EnvError::NotReset)?;
        Ok(Json(frame))
    })
    .await
}

/// Sends its body back: the floor of a round trip, for `servoarena bench-http`.
#[utoipa::path(post, path = "/v1/echo", request_body = StepRequest, responses((status = 200, body = StepRequest)))]
pub async fn echo(JsonBody(req): JsonBody<StepRequest>) -> Json<StepRequest> {
    Json(req)
}

/// Liveness.
#[utoipa::path(get, path = "/healthz", responses((status = 200, body = String)))]
pub async fn healthz() -> &'static str {
    "ok"
}
