//! /v1/batches: n envs of one id stepped by one request, in parallel on the available cores, with
//! gymnasium's vector-env autoreset modes. A batch lives in the session store (same TTL and cap).

use super::AppState;
use super::error::{ApiError, JsonBody};
use super::routes::{blocking, spec_with};
use super::sessions::{Autoreset, Batch, Session, format_id, lock_kind, parse_id};
use super::wire::{LosslessFloat, Space};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use servoarena_env::task::{Env, Info, ResetOptions};
use std::sync::Arc;
use utoipa::ToSchema;

/// The most envs one batch may hold (work per request is bounded).
pub const MAX_BATCH: usize = 1024;

#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateBatch {
    pub env_id: String,
    pub n: usize,
    #[serde(default = "next_step")]
    pub autoreset_mode: Autoreset,
    #[serde(default)]
    #[schema(value_type = Object)]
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
    #[serde(default)]
    pub seeds: Option<Vec<u64>>,
    #[serde(default)]
    pub seed: Option<u64>,
    #[serde(default)]
    #[schema(value_type = Object)]
    pub options: Option<ResetOptions>,
    /// Reset only the members marked true (the others keep their episode and last obs).
    #[serde(default)]
    pub mask: Option<Vec<bool>>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct BatchResetResponse {
    pub obs: Vec<Vec<f32>>,
    /// Per member; empty for a member outside the mask.
    #[schema(value_type = Vec<Object>)]
    pub infos: Vec<Option<Info>>,
}

/// A member's info; with `same_step`, a member reset in this step also carries the final obs and
/// info of the episode that ended.
#[derive(Clone, Debug, Serialize)]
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
    pub actions: Vec<Vec<LosslessFloat>>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct BatchStepResponse {
    pub obs: Vec<Vec<f32>>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// Per member; with `same_step`, a member reset in this step carries `final_obs` and `final_info`.
    #[schema(value_type = Vec<Object>)]
    pub infos: Vec<MemberInfo>,
}

type Shared = State<Arc<AppState>>;

/// Opens a batch of n envs of one id.
#[utoipa::path(post, path = "/v1/batches", request_body = CreateBatch,
    responses((status = 201, body = BatchCreated), (status = 404, body = ApiError), (status = 422, body = ApiError),
        (status = 429, body = ApiError)))]
pub async fn create_batch(
    State(s): Shared,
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
    let n = req.n;
    let envs = blocking(move || {
        (0..n)
            .map(|_| Env::new(spec.clone()).map_err(ApiError::from))
            .collect::<Result<Vec<_>, _>>()
    })
    .await?;
    let created = BatchCreated {
        batch_id: String::new(),
        env_id: req.env_id.clone(),
        n,
        spec_hash: format!("{:016x}", envs[0].spec_hash()),
        autoreset_mode: req.autoreset_mode,
        observation_space: Space::observation(&envs[0]),
        action_space: Space::action(&envs[0]),
        idle_ttl_s: s.sessions.limits.idle_ttl.as_secs_f64(),
    };
    let id = s.sessions.insert(Session {
        envs,
        env_id: req.env_id,
        steps: 0,
        batch: Some(Batch {
            autoreset: req.autoreset_mode,
            ended: vec![false; n],
        }),
    })?;
    Ok((
        StatusCode::CREATED,
        Json(BatchCreated {
            batch_id: format_id(id),
            ..created
        }),
    ))
}

/// Ends a batch (idempotent).
#[utoipa::path(delete, path = "/v1/batches/{batch_id}", params(("batch_id" = String, Path)),
    responses((status = 204), (status = 404, body = ApiError)))]
pub async fn delete_batch(State(s): Shared, Path(batch_id): Path<String>) -> Result<StatusCode, ApiError> {
    s.sessions.remove(parse_id(&batch_id)?)?;
    Ok(StatusCode::NO_CONTENT)
}

/// Resets the batch (or the masked members): gymnasium's vector reset.
#[utoipa::path(post, path = "/v1/batches/{batch_id}/reset", params(("batch_id" = String, Path)), request_body = BatchReset,
    responses((status = 200, body = BatchResetResponse), (status = 404, body = ApiError), (status = 410, body = ApiError),
        (status = 422, body = ApiError)))]
pub async fn reset_batch(
    State(s): Shared,
    Path(batch_id): Path<String>,
    JsonBody(req): JsonBody<BatchReset>,
) -> Result<Json<BatchResetResponse>, ApiError> {
    let session = s.sessions.get(parse_id(&batch_id)?)?;
    blocking(move || {
        let mut g = lock_kind(&session, true)?;
        let n = g.envs.len();
        let seeds: Vec<Option<u64>> = match (&req.seeds, req.seed) {
            (Some(_), Some(_)) => {
                return Err(ApiError::unprocessable("bad_reset", "give seeds or seed, not both").field("seeds"));
            }
            (Some(v), None) if v.len() != n => {
                return Err(ApiError::unprocessable("bad_reset", "one seed per member")
                    .field("seeds")
                    .expected(n.to_string(), v.len().to_string()));
            }
            (Some(v), None) => v.iter().map(|s| Some(*s)).collect(),
            (None, Some(s)) => (0..n as u64).map(|i| Some(s.wrapping_add(i))).collect(),
            (None, None) => vec![None; n],
        };
        let mask = req.mask.clone().unwrap_or_else(|| vec![true; n]);
        if mask.len() != n {
            return Err(ApiError::unprocessable("bad_reset", "one mask entry per member")
                .field("mask")
                .expected(n.to_string(), mask.len().to_string()));
        }
        if let Some(i) = (0..n).find(|i| !mask[*i] && g.envs[*i].last_observation().is_none()) {
            return Err(ApiError::unprocessable(
                "bad_reset",
                format!("member {i} has never been reset; it must be in the mask"),
            )
            .field("mask"));
        }
        let options = req.options.clone().unwrap_or_default();
        let mut obs = Vec::with_capacity(n);
        let mut infos = Vec::with_capacity(n);
        // Every member gets the same options and a refused reset changes nothing, so a refusal
        // comes from the first selected member, before any member moved.
        let mut fresh = Vec::with_capacity(n);
        for i in 0..n {
            fresh.push(if mask[i] {
                Some(g.envs[i].reset(seeds[i], &options)?)
            } else {
                None
            });
        }
        let Session { envs, batch, .. } = &mut *g;
        for (i, f) in fresh.into_iter().enumerate() {
            match f {
                Some((o, info)) => {
                    obs.push(o.vector());
                    infos.push(Some(info));
                    if let Some(b) = batch.as_mut() {
                        b.ended[i] = false;
                    }
                }
                None => {
                    obs.push(envs[i].last_observation().map(|o| o.vector()).unwrap_or_default());
                    infos.push(None);
                }
            }
        }
        Ok(Json(BatchResetResponse { obs, infos }))
    })
    .await
}

/// One member's result.
struct Out {
    obs: Vec<f32>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: MemberInfo,
}

/// Steps member `env` with `action` under the autoreset mode; `ended` says whether its episode
/// ended at the previous step.
fn step_member(env: &mut Env, action: &[f64], mode: Autoreset, ended: bool) -> Result<Out, ApiError> {
    if mode == Autoreset::NextStep && ended {
        let (o, info) = env.reset(None, &ResetOptions::default())?;
        return Ok(Out {
            obs: o.vector(),
            reward: 0.0,
            terminated: false,
            truncated: false,
            info: MemberInfo {
                info,
                final_obs: None,
                final_info: None,
            },
        });
    }
    let s = env.step(action)?;
    let mut obs = s.obs.vector();
    let mut info = MemberInfo {
        info: s.info,
        final_obs: None,
        final_info: None,
    };
    if mode == Autoreset::SameStep && (s.terminated || s.truncated) {
        let (o, reset_info) = env.reset(None, &ResetOptions::default())?;
        info = MemberInfo {
            info: reset_info,
            final_obs: Some(obs),
            final_info: Some(info.info),
        };
        obs = o.vector();
    }
    Ok(Out {
        obs,
        reward: s.reward,
        terminated: s.terminated,
        truncated: s.truncated,
        info,
    })
}

/// Steps every member: gymnasium's vector step. Checked in full before any member moves.
#[utoipa::path(post, path = "/v1/batches/{batch_id}/step", params(("batch_id" = String, Path)), request_body = BatchStep,
    responses((status = 200, body = BatchStepResponse), (status = 404, body = ApiError), (status = 409, body = ApiError),
        (status = 410, body = ApiError), (status = 422, body = ApiError)))]
pub async fn step_batch(
    State(s): Shared,
    Path(batch_id): Path<String>,
    JsonBody(req): JsonBody<BatchStep>,
) -> Result<Json<BatchStepResponse>, ApiError> {
    let session = s.sessions.get(parse_id(&batch_id)?)?;
    blocking(move || {
        let mut g = lock_kind(&session, true)?;
        let n = g.envs.len();
        if req.actions.len() != n {
            return Err(ApiError::unprocessable("bad_action", "one action per member")
                .field("actions")
                .expected(n.to_string(), req.actions.len().to_string()));
        }
        let k = g.envs[0].action_bounds().len();
        let mut actions = Vec::with_capacity(n);
        for (i, a) in req.actions.iter().enumerate() {
            actions.push(super::wire::action(a, k, &format!("actions[{i}]"))?);
        }
        let Session { envs, batch, steps, .. } = &mut *g;
        let batch = batch.as_mut().expect("checked");
        let mode = batch.autoreset;
        for (i, env) in envs.iter().enumerate() {
            let waiting = mode == Autoreset::NextStep && batch.ended[i];
            match env.status() {
                "running" => {}
                _ if waiting => {}
                "needs_reset" => {
                    return Err(ApiError::new(
                        StatusCode::CONFLICT,
                        "not_reset",
                        "reset the batch before stepping it",
                    ));
                }
                _ => {
                    return Err(ApiError::new(
                        StatusCode::CONFLICT,
                        "episode_over",
                        format!("member {i}'s episode is over; reset it (mask) before stepping"),
                    ));
                }
            }
        }
        let outs = parallel_step(envs, &actions, mode, &batch.ended)?;
        *steps += 1;
        let mut r = BatchStepResponse {
            obs: Vec::with_capacity(n),
            rewards: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            infos: Vec::with_capacity(n),
        };
        for (i, o) in outs.into_iter().enumerate() {
            batch.ended[i] = o.terminated || o.truncated;
            r.obs.push(o.obs);
            r.rewards.push(o.reward);
            r.terminated.push(o.terminated);
            r.truncated.push(o.truncated);
            r.infos.push(o.info);
        }
        Ok(Json(r))
    })
    .await
}

/// The members on rayon's pool (one thread per core, started once), at least 8 members per task:
/// a thread of its own per request would cost more than a batch of free-camera steps.
fn parallel_step(
    envs: &mut [Env],
    actions: &[Vec<f64>],
    mode: Autoreset,
    ended: &[bool],
) -> Result<Vec<Out>, ApiError> {
    use rayon::prelude::*;
    envs.par_iter_mut()
        .zip(actions.par_iter())
        .zip(ended.par_iter())
        .with_min_len(8)
        .map(|((e, a), d)| step_member(e, a, mode, *d))
        .collect()
}
