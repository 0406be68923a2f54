//! The session resource: one env per session, gymnasium's reset and step over HTTP, and what a
//! rendered frame shows.

use super::AppState;
use super::blocking::blocking;
use super::connections::Peer;
use super::envs::spec_with;
use super::error::{ApiError, JsonBody, PathParam};
use super::lookup::Found;
use super::store::{Holder, Kind, Session, format_id, lock_kind, parse_id};
use super::wire::*;
use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use servoarena_env::episode::{Env, EnvError, Frame};
use std::sync::Arc;

type Shared = State<Arc<AppState>>;

/// Opens a session on an env: its own world, stepped only by this session's requests.
#[utoipa::path(post, path = "/v1/sessions", request_body = CreateSession,
    responses((status = 201, body = SessionCreated), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 422, body = ApiError), (status = 429, body = ApiError)))]
pub async fn create_session(
    State(s): Shared,
    peer: Peer,
    JsonBody(req): JsonBody<CreateSession>,
) -> Result<(StatusCode, Json<SessionCreated>), ApiError> {
    let spec = spec_with(&req.env_id, req.config)?;
    s.sessions.check_exclusive(&req.env_id, peer.0)?;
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
    let id = s
        .sessions
        .insert(Session::single(env, env_id), Holder::Client(peer.0))?;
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
pub async fn session(State(s): Shared, found: Found) -> Result<Json<SessionStatus>, ApiError> {
    let expires_at = s.sessions.expires_at(found.id).unwrap_or(0.0);
    blocking(move || {
        let g = lock_kind(&found.session, Kind::Single)?;
        Ok(Json(SessionStatus {
            session_id: format_id(found.id),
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
    responses((status = 200, body = ResetResponse), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 410, body = ApiError), (status = 422, body = ApiError)))]
pub async fn reset(
    State(s): Shared,
    peer: Peer,
    found: Found,
    JsonBody(req): JsonBody<ResetRequest>,
) -> Result<Json<ResetResponse>, ApiError> {
    blocking(move || {
        let mut g = lock_kind(&found.session, Kind::Single)?;
        s.sessions.check_exclusive(&g.env_id, peer.0)?;
        let (obs, info) = g.single_env().reset(req.seed, &req.options.unwrap_or_default())?;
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
pub async fn step(found: Found, JsonBody(req): JsonBody<StepRequest>) -> Result<Json<StepResponse>, ApiError> {
    blocking(move || {
        let mut g = lock_kind(&found.session, Kind::Single)?;
        let env = g.single_env();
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
pub async fn frame(found: Found) -> Result<Json<Frame>, ApiError> {
    blocking(move || {
        let mut g = lock_kind(&found.session, Kind::Single)?;
        let frame = g.single_env().frame().ok_or(EnvError::NotReset)?;
        Ok(Json(frame))
    })
    .await
}
