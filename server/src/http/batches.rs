//! /v1/batches: n envs of one id stepped by one request, in parallel on the available cores, with
//! gymnasium's vector-env autoreset modes. A batch lives in the session store (same TTL and cap).

use super::AppState;
use super::blocking::blocking;
use super::connections::Peer;
use super::envs::spec_with;
use super::error::{ApiError, JsonBody, PathParam};
use super::lookup::Found;
use super::store::{Holder, Kind, Session, SessionEnv, format_id, lock_kind, parse_id};
use super::wire::{LosslessFloat, Space};
use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use servoarena_env::{
    episode::{Info, ResetOptions},
    vector::{Autoreset, VectorEnv, VectorError},
};
use std::sync::Arc;
use utoipa::ToSchema;

/// The most envs one batch may hold (work per request is bounded).
pub const MAX_BATCH: usize = servoarena_env::vector::MAX_MEMBERS;

#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateBatch {
    pub env_id: String,
    #[schema(minimum = 1, maximum = 1024)]
    #[serde(deserialize_with = "super::wire::integer")]
    pub n: usize,
    #[serde(default = "next_step")]
    pub autoreset_mode: Autoreset,
    #[serde(default)]
    #[schema(schema_with = super::wire::spec_overrides)]
    pub config: Option<serde_json::Map<String, Value>>,
}

fn next_step() -> Autoreset {
    Autoreset::NextStep
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct BatchCreated {
    pub batch_id: String,
    pub env_id: String,
    pub n: usize,
    pub spec_hash: String,
    pub autoreset_mode: Autoreset,
    /// The space of one member.
    pub observation_space: Space,
    pub action_space: Space,
    pub idle_ttl_s: f64,
}

#[derive(Clone, Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchReset {
    /// One seed per member; or `seed`, which gives member i the seed `seed + i`.
    #[serde(default, deserialize_with = "super::wire::optional_integers")]
    #[schema(max_items = 1024, value_type = Option<Vec<Seed>>)]
    pub seeds: Option<Vec<u64>>,
    #[serde(default, deserialize_with = "super::wire::optional_integer")]
    #[schema(format = "uint64", minimum = 0, maximum = 18446744073709551615usize)]
    pub seed: Option<u64>,
    #[serde(default, deserialize_with = "super::wire::optional_object")]
    pub options: Option<ResetOptions>,
    /// Reset only the members marked true (the others keep their episode and last obs).
    #[serde(default)]
    #[schema(max_items = 1024)]
    pub mask: Option<Vec<bool>>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct BatchResetResponse {
    pub obs: Vec<Vec<f32>>,
    /// Per member; null for a member outside the mask.
    pub infos: Vec<Option<Info>>,
}

/// A member's info; with `same_step`, a member reset in this step also carries the final obs and
/// info of the episode that ended.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct MemberInfo {
    #[serde(flatten)]
    pub info: Info,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_obs: Option<Vec<f32>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_info: Option<Info>,
}

#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchStep {
    /// n actions.
    #[schema(min_items = 1, max_items = 1024, value_type = Vec<Action>)]
    pub actions: Vec<Vec<LosslessFloat>>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct BatchStepResponse {
    pub obs: Vec<Vec<f32>>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// Per member; with `same_step`, a member reset in this step carries `final_obs` and `final_info`.
    pub infos: Vec<MemberInfo>,
}

/// A seed: any unsigned 64-bit integer.
#[derive(ToSchema)]
#[schema(value_type = u64, format = "uint64", minimum = 0, maximum = 18446744073709551615usize)]
#[allow(dead_code)]
struct Seed(u64);

/// One member's action: as many numbers as the env's action space has (a camera twist: 6; joint
/// velocities: one per joint, at most 12).
#[derive(ToSchema)]
#[schema(min_items = 1, max_items = 12)]
#[allow(dead_code)]
struct Action(Vec<LosslessFloat>);

type Shared = State<Arc<AppState>>;

/// Opens a batch of n envs of one id.
#[utoipa::path(post, path = "/v1/batches", request_body = CreateBatch,
    responses((status = 201, body = BatchCreated), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 422, body = ApiError), (status = 429, body = ApiError)))]
pub async fn create_batch(
    State(s): Shared,
    peer: Peer,
    JsonBody(req): JsonBody<CreateBatch>,
) -> Result<(StatusCode, Json<BatchCreated>), ApiError> {
    if req.n == 0 || req.n > MAX_BATCH {
        return Err(
            ApiError::unprocessable("bad_batch", format!("n must be in 1..={MAX_BATCH}"))
                .field("n")
                .expected(format!("1..={MAX_BATCH}"), req.n.to_string()),
        );
    }
    let spec = spec_with(&req.env_id, req.config)?;
    s.sessions.check_exclusive(&req.env_id, peer.0)?;
    let (n, mode) = (req.n, req.autoreset_mode);
    let threads = s.batch_threads;
    let batch = blocking(move || {
        let mut b = VectorEnv::new(spec, n, mode).map_err(ApiError::from)?;
        b.set_threads(threads);
        // A client's next request comes a round trip later: workers that park at once cost a
        // wake-up each step (a 64-env batch lost a third of its rate); awake, they yield their
        // cores to the server's other work.
        b.keep_warm(true);
        Ok(b)
    })
    .await?;
    let first = &batch.envs()[0];
    let created = BatchCreated {
        batch_id: String::new(),
        env_id: req.env_id.clone(),
        n,
        spec_hash: format!("{:016x}", first.spec_hash()),
        autoreset_mode: mode,
        observation_space: Space::observation(first),
        action_space: Space::action(first),
        idle_ttl_s: s.sessions.limits.idle_ttl.as_secs_f64(),
    };
    let id = s.sessions.insert(
        Session {
            env: SessionEnv::Batch(batch),
            env_id: req.env_id,
            steps: 0,
        },
        Holder::Client(peer.0),
    )?;
    Ok((
        StatusCode::CREATED,
        Json(BatchCreated {
            batch_id: format_id(id),
            ..created
        }),
    ))
}

/// Refusals of the vector env, as the batch routes report them.
fn vector_error(e: VectorError) -> ApiError {
    let m = e.to_string();
    match e {
        VectorError::Length { what, expected, got } => {
            let code = if what.starts_with("action") {
                "bad_action"
            } else {
                "bad_reset"
            };
            ApiError::unprocessable(code, m)
                .field(what)
                .expected(expected.to_string(), got.to_string())
        }
        VectorError::SeedsAndSeed => ApiError::unprocessable("bad_reset", m).field("seeds"),
        VectorError::SeedRange(..) => ApiError::unprocessable("bad_reset", m).field("seed"),
        VectorError::NeverReset(_) => ApiError::unprocessable("bad_reset", m).field("mask"),
        VectorError::NotReset => ApiError::new(StatusCode::CONFLICT, "not_reset", m),
        VectorError::EpisodeOver(_) => ApiError::new(StatusCode::CONFLICT, "episode_over", m),
        VectorError::Member(i, e) => {
            let action = matches!(e, servoarena_env::episode::EnvError::BadAction(_));
            // The member's own status and code, in a message that names the member.
            let err = ApiError {
                message: m,
                ..ApiError::from(e)
            };
            if action {
                err.field(&format!("actions[{i}]"))
            } else {
                err
            }
        }
    }
}

/// Ends a batch (idempotent).
#[utoipa::path(delete, path = "/v1/batches/{batch_id}", params(("batch_id" = String, Path)),
    responses((status = 204), (status = 404, body = ApiError)))]
pub async fn delete_batch(State(s): Shared, PathParam(batch_id): PathParam<String>) -> Result<StatusCode, ApiError> {
    s.sessions.remove(parse_id(&batch_id)?, Kind::Batch)?;
    Ok(StatusCode::NO_CONTENT)
}

/// Resets the batch (or the masked members): gymnasium's vector reset.
#[utoipa::path(post, path = "/v1/batches/{batch_id}/reset", params(("batch_id" = String, Path)), request_body = BatchReset,
    responses((status = 200, body = BatchResetResponse), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 410, body = ApiError), (status = 422, body = ApiError)))]
pub async fn reset_batch(
    State(s): Shared,
    peer: Peer,
    found: Found,
    JsonBody(req): JsonBody<BatchReset>,
) -> Result<Json<BatchResetResponse>, ApiError> {
    blocking(move || {
        let mut g = lock_kind(&found.session, Kind::Batch)?;
        s.sessions.check_exclusive(&g.env_id, peer.0)?;
        let batch = g.batch();
        let seeds = batch.seeds(req.seeds.as_deref(), req.seed).map_err(vector_error)?;
        let options = req.options.unwrap_or_default();
        let out = batch
            .reset(&seeds, &options, req.mask.as_deref())
            .map_err(vector_error)?;
        let (obs, infos) = out.into_iter().unzip();
        Ok(Json(BatchResetResponse { obs, infos }))
    })
    .await
}

/// Steps every member: gymnasium's vector step. Checked in full before any member moves.
#[utoipa::path(post, path = "/v1/batches/{batch_id}/step", params(("batch_id" = String, Path)), request_body = BatchStep,
    responses((status = 200, body = BatchStepResponse), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 410, body = ApiError), (status = 422, body = ApiError)))]
pub async fn step_batch(found: Found, JsonBody(req): JsonBody<BatchStep>) -> Result<Json<BatchStepResponse>, ApiError> {
    blocking(move || {
        let mut g = lock_kind(&found.session, Kind::Batch)?;
        let n = g.batch().len();
        if req.actions.len() != n {
            return Err(vector_error(VectorError::Length {
                what: "actions",
                expected: n,
                got: req.actions.len(),
            }));
        }
        let k = g.batch().envs()[0].action_bounds().len();
        let mut actions = Vec::with_capacity(n);
        for (i, a) in req.actions.iter().enumerate() {
            actions.push(super::wire::action(a, k, &format!("actions[{i}]"))?);
        }
        let members = g.batch().step(&actions).map_err(vector_error)?;
        let mut r = BatchStepResponse {
            obs: Vec::with_capacity(n),
            rewards: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            infos: Vec::with_capacity(n),
        };
        for m in members {
            r.obs.push(m.obs.clone());
            r.rewards.push(m.reward);
            r.terminated.push(m.terminated);
            r.truncated.push(m.truncated);
            r.infos.push(MemberInfo {
                info: m.info.clone(),
                final_obs: m.final_obs.clone(),
                final_info: m.final_info.clone(),
            });
        }
        g.steps += 1;
        Ok(Json(r))
    })
    .await
}
