//! Scored evaluation sessions: a bearer token opens one, the server picks every episode's seed
//! (a hidden suite is drawn afresh for each evaluation and its seeds stay secret) and keeps the
//! score; the client only resets and sends actions, episode after episode. When the last episode
//! ends the run is stored whole. Results cannot be posted: there is no route that takes them.
//! Every route needs the token that started the evaluation, and every start is recorded in the
//! database (rate limit, attempts, how it ended).

use super::AppState;
use super::authorize::{Caller, Scored, bearer, revoked_error};
use super::blocking::blocking;
use super::connections::Peer;
use super::envs::spec_with;
use super::error::{ApiError, JsonBody};
use super::store::{Holder, Kind, ScoredEvaluation, Session, SessionEnv, SessionId, format_id};
use super::wire::{LosslessFloat, Space, StepResponse};
use crate::db::{EvaluationEnd, NewEvaluation, NewRun, RunController};
use axum::Json;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use serde::{Deserialize, Serialize};
use servoarena_env::episode::Info;
use servoarena_env::eval::{
    Aggregate, Builtin, EpisodeMetrics, Evaluation, EvaluationError, SUITE_EPISODES, Suite, SuiteKind,
};
use servoarena_env::scenario::{Axis, id_parts};
use std::collections::BTreeMap;
use std::sync::Arc;
use utoipa::ToSchema;

type Shared = State<Arc<AppState>>;

/// POST /v1/evaluations.
#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateEvaluation {
    pub env_id: String,
    /// `public` (default) or `hidden`.
    #[serde(default = "public")]
    pub suite: SuiteKind,
    /// The name the leaderboard shows: 1 to 80 characters once trimmed, and not a built-in
    /// controller's (`pbvs`, `zero`, `default`, `s_sp/lambda=16`, ...: 422 `reserved_controller_name`).
    #[schema(min_length = 1, max_length = 80, pattern = r"\S")]
    pub controller_name: String,
    /// The first N episodes of the suite (default and at most 100).
    #[serde(default = "full", deserialize_with = "super::wire::integer")]
    #[schema(minimum = 1, maximum = 100)]
    pub episodes: usize,
    /// What the client says of its controller (a reference agent's card: algorithm, training
    /// command, seed, wall time, versions), kept with the run and shown on its page as declared,
    /// unchecked: a JSON object of at most 16 KiB. `"kind": "learned"` marks the run on the board
    /// as a learning agent's.
    #[serde(default, deserialize_with = "super::wire::optional_object")]
    #[schema(value_type = Option<Object>)]
    pub controller_card: Option<serde_json::Map<String, serde_json::Value>>,
    /// A robustness envelope instead of the plain suite: the suite runs at every point of these
    /// axes of a base id (the base first, then each axis's magnitudes outwards), each point's
    /// episodes stored as a run of its own. Public suite only.
    #[serde(default)]
    pub envelope: Option<EnvelopeAxes>,
}

/// The axes of an envelope evaluation.
#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EnvelopeAxes {
    /// Every axis when empty or left out.
    #[serde(default)]
    #[schema(max_items = 6)]
    pub axes: Vec<Axis>,
}

/// The largest `controller_card`, serialised.
pub const CARD_BYTES: usize = 16 * 1024;

fn public() -> SuiteKind {
    SuiteKind::Public
}
fn full() -> usize {
    SUITE_EPISODES
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EvaluationCreated {
    pub evaluation_id: String,
    pub env_id: String,
    pub spec_hash: String,
    pub suite: SuiteKind,
    /// Over every envelope point, if an envelope.
    pub episodes: usize,
    /// An envelope's points in the order they run, each for the suite's episodes (null on a
    /// plain evaluation).
    pub envelope_points: Option<Vec<String>>,
    pub observation_space: Space,
    pub action_space: Space,
    pub idle_ttl_s: f64,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EvaluationReset {
    pub obs: Vec<f32>,
    pub info: Info,
    /// The episode's index in the suite.
    pub episode: usize,
    /// The episode's seed on the public suite (null on the hidden one).
    #[schema(format = "uint64", minimum = 0, maximum = 18446744073709551615usize)]
    pub seed: Option<u64>,
    /// The envelope point the episode runs at (null on a plain evaluation).
    pub envelope_point: Option<String>,
}

/// POST /v1/evaluations/{id}/step.
#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluationStepRequest {
    /// The env's action (a camera twist: 6; joint velocities: one per joint, at most 12).
    #[schema(min_items = 1, max_items = 12)]
    pub action: Vec<LosslessFloat>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EvaluationStep {
    /// obs, reward, terminated, truncated, info: a session step's answer.
    #[serde(flatten)]
    pub step: StepResponse,
    pub episode: usize,
    /// Set when this step ended the episode: what it scored.
    pub metrics: Option<EpisodeMetrics>,
    /// Set when this step ended the suite: the stored run (an envelope's base run).
    pub run_id: Option<i64>,
    /// An envelope's stored runs by point, once stored.
    pub run_ids: Option<BTreeMap<String, i64>>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EvaluationStatus {
    pub evaluation_id: String,
    pub env_id: String,
    pub suite: SuiteKind,
    pub controller_name: String,
    pub episodes: usize,
    pub episodes_done: usize,
    /// The running episode, if one runs.
    pub running: Option<usize>,
    /// `running`, `between_episodes` or `complete`.
    pub status: &'static str,
    /// The finished episodes' aggregates so far (over every point of an envelope).
    pub aggregate: Aggregate,
    pub run_id: Option<i64>,
    /// An envelope's stored runs by point, once stored.
    pub run_ids: Option<BTreeMap<String, i64>>,
}

/// The runs stored, as the answers give them: the first, and an envelope's by point.
fn stored_runs(e: &ScoredEvaluation) -> (Option<i64>, Option<BTreeMap<String, i64>>) {
    let Some(ids) = &e.run_ids else { return (None, None) };
    let points: Option<BTreeMap<String, i64>> = e
        .evaluation
        .runs()
        .iter()
        .zip(ids)
        .map(|((point, _, _), id)| point.map(|p| (p.to_string(), *id)))
        .collect();
    (ids.first().copied(), points)
}

fn evaluation_error(e: EvaluationError) -> ApiError {
    let m = e.to_string();
    match e {
        EvaluationError::EpisodeRunning(_) => ApiError::new(StatusCode::CONFLICT, "episode_running", m),
        EvaluationError::NoEpisode => ApiError::new(StatusCode::CONFLICT, "not_reset", m),
        EvaluationError::Complete => ApiError::new(StatusCode::CONFLICT, "evaluation_complete", m),
        EvaluationError::Env(e) => e.into(),
    }
}

/// Opens a scored evaluation of one env id's suite (bearer token required).
#[utoipa::path(post, path = "/v1/evaluations", request_body = CreateEvaluation,
    responses((status = 201, body = EvaluationCreated), (status = 401, body = ApiError), (status = 404, body = ApiError),
        (status = 422, body = ApiError), (status = 429, body = ApiError)),
    security(("bearer" = [])))]
pub async fn create_evaluation(
    State(s): Shared,
    peer: Peer,
    headers: HeaderMap,
    JsonBody(req): JsonBody<CreateEvaluation>,
) -> Result<(StatusCode, Json<EvaluationCreated>), ApiError> {
    let token = bearer(&headers)?;
    let token_id = {
        let s = s.clone();
        blocking(move || Caller::of(&s, &token)?.starting()).await?
    };
    if req.episodes == 0 || req.episodes > SUITE_EPISODES {
        return Err(
            ApiError::unprocessable("bad_episodes", format!("episodes must be in 1..={SUITE_EPISODES}"))
                .field("episodes")
                .expected(format!("1..={SUITE_EPISODES}"), req.episodes.to_string()),
        );
    }
    let name = req.controller_name.trim().to_string();
    if name.is_empty() || name.chars().count() > 80 {
        return Err(
            ApiError::unprocessable("bad_controller_name", "controller_name must be 1 to 80 characters")
                .field("controller_name"),
        );
    }
    let card = req.controller_card.clone();
    if let Some(c) = &card {
        let bytes = serde_json::to_string(c).map_or(usize::MAX, |t| t.len());
        if bytes > CARD_BYTES {
            return Err(ApiError::unprocessable(
                "bad_controller_card",
                format!("controller_card must be at most {CARD_BYTES} bytes of JSON, not {bytes}"),
            )
            .field("controller_card"));
        }
    }
    let spec = spec_with(&req.env_id, None)?;
    let axes = match &req.envelope {
        None => None,
        Some(_) if req.suite != SuiteKind::Public => {
            return Err(ApiError::unprocessable(
                "envelope_public_only",
                "an envelope runs the base id's public starts: give suite public",
            )
            .field("suite"));
        }
        Some(_) if id_parts(&req.env_id).is_none_or(|p| p.tier.is_some()) => {
            return Err(ApiError::unprocessable(
                "envelope_needs_base_id",
                format!(
                    "{:?} is a tier: an envelope varies a base id (<Target>-<Plant>-v<N>)",
                    req.env_id
                ),
            )
            .field("env_id"));
        }
        Some(e) if e.axes.is_empty() => Some(Axis::ALL.to_vec()),
        Some(e) => {
            let mut axes = e.axes.clone();
            axes.dedup();
            Some(axes)
        }
    };
    // A board row named `pbvs` or `s_sp/lambda=16` would read as the built-in's, whatever its kind.
    if Builtin::parse(&name.to_ascii_lowercase(), &spec).is_ok() {
        return Err(ApiError::unprocessable(
            "reserved_controller_name",
            format!("{name:?} is the name of a built-in controller: an external run may not wear it"),
        )
        .field("controller_name"));
    }
    let (env_id, kind, episodes) = (req.env_id.clone(), req.suite, req.episodes);
    let (evaluation, row, name, s) = blocking(move || {
        let suite = Suite::of(&env_id, kind, &s.secret, episodes);
        let nonce = suite.nonce;
        let evaluation = match &axes {
            None => Evaluation::new(spec, suite),
            Some(axes) => Evaluation::envelope(&spec, axes, suite),
        }
        .map_err(ApiError::from)?;
        let started = s
            .db()
            .start_evaluation(
                &NewEvaluation {
                    token_id,
                    env_id: &env_id,
                    spec_hash: evaluation.env().spec_hash(),
                    suite: kind,
                    controller_name: &name,
                    episodes: evaluation.episodes(),
                    nonce,
                },
                s.evaluations_per_hour,
            )
            .map_err(ApiError::store_unavailable)?;
        let row = started.map_err(|limited| {
            let mut e = ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "rate_limited",
                format!(
                    "this token started {} evaluations in the last hour, its limit; retry in {} s",
                    limited.limit, limited.retry_after_s
                ),
            );
            e.retry_after = Some(limited.retry_after_s);
            e
        })?;
        Ok((evaluation, row, name, s))
    })
    .await?;
    let env = evaluation.env();
    let created = EvaluationCreated {
        evaluation_id: String::new(),
        env_id: req.env_id.clone(),
        spec_hash: format!("{:016x}", env.spec_hash()),
        suite: req.suite,
        episodes: evaluation.episodes(),
        envelope_points: evaluation.points(),
        observation_space: Space::observation(env),
        action_space: Space::action(env),
        idle_ttl_s: s.sessions.limits.idle_ttl.as_secs_f64(),
    };
    let inserted = s.sessions.insert(
        Session {
            env: SessionEnv::Evaluation(Box::new(ScoredEvaluation {
                row,
                evaluation,
                controller: RunController::Client { name, token_id, card },
                started_at: crate::db::now(),
                run_ids: None,
            })),
            env_id: req.env_id,
            steps: 0,
        },
        Holder::Evaluation {
            token: token_id,
            client: peer.0,
        },
    );
    // A start the store has no room for did not happen.
    let id = match inserted {
        Ok(id) => id,
        Err(e) => {
            blocking(move || s.db().forget_evaluation(row).map_err(ApiError::store_unavailable)).await?;
            return Err(e);
        }
    };
    Ok((
        StatusCode::CREATED,
        Json(EvaluationCreated {
            evaluation_id: format_id(id),
            ..created
        }),
    ))
}

/// Where an evaluation stands.
#[utoipa::path(get, path = "/v1/evaluations/{evaluation_id}", params(("evaluation_id" = String, Path)),
    responses((status = 200, body = EvaluationStatus), (status = 401, body = ApiError), (status = 404, body = ApiError),
        (status = 410, body = ApiError), (status = 503, body = ApiError)),
    security(("bearer" = [])))]
pub async fn evaluation(State(s): Shared, route: Scored) -> Result<Json<EvaluationStatus>, ApiError> {
    let id = route.id;
    blocking(move || {
        route.open(&s, |g| {
            let e = g.evaluation();
            if e.evaluation.is_complete() && e.run_ids.is_none() {
                e.run_ids = Some(store(&s, id, e)?);
            }
            let (run_id, run_ids) = stored_runs(e);
            let metrics: Vec<EpisodeMetrics> = e.evaluation.results().iter().map(|(m, _)| m.clone()).collect();
            Ok(Json(EvaluationStatus {
                evaluation_id: format_id(id),
                env_id: e.evaluation.suite().env_id.clone(),
                suite: e.evaluation.suite().kind,
                controller_name: e.controller.name(),
                episodes: e.evaluation.episodes(),
                episodes_done: metrics.len(),
                running: e.evaluation.running(),
                status: if e.evaluation.is_complete() {
                    "complete"
                } else if e.evaluation.running().is_some() {
                    "running"
                } else {
                    "between_episodes"
                },
                aggregate: Aggregate::of(&metrics),
                run_id,
                run_ids,
            }))
        })
    })
    .await
}

/// Abandons an evaluation: no run is stored, and its record says `abandoned`. Deleting it again
/// is not an error.
#[utoipa::path(delete, path = "/v1/evaluations/{evaluation_id}", params(("evaluation_id" = String, Path)),
    responses((status = 204), (status = 401, body = ApiError), (status = 404, body = ApiError),
        (status = 410, body = ApiError), (status = 503, body = ApiError)),
    security(("bearer" = [])))]
pub async fn delete_evaluation(State(s): Shared, route: Scored) -> Result<StatusCode, ApiError> {
    let id = route.id;
    let deleted = blocking(move || {
        route.open(&s, |g| {
            s.sessions.remove(id, Kind::Evaluation)?;
            // A complete evaluation's record already says so; only a running one is abandoned.
            s.db()
                .end_evaluation(g.evaluation().row, EvaluationEnd::Abandoned)
                .map_err(ApiError::store_unavailable)
                .map(|_| ())
        })
    })
    .await;
    match deleted {
        // Gone already (expired or deleted): deleting it again is not an error.
        Err(e) if e.status == StatusCode::GONE && e.code != "token_revoked" => Ok(StatusCode::NO_CONTENT),
        r => r.map(|()| StatusCode::NO_CONTENT),
    }
}

/// Starts the suite's next episode on the seed the server holds.
#[utoipa::path(post, path = "/v1/evaluations/{evaluation_id}/reset", params(("evaluation_id" = String, Path)),
    responses((status = 200, body = EvaluationReset), (status = 401, body = ApiError), (status = 404, body = ApiError),
        (status = 409, body = ApiError), (status = 410, body = ApiError), (status = 503, body = ApiError)),
    security(("bearer" = [])))]
pub async fn reset_evaluation(State(s): Shared, route: Scored) -> Result<Json<EvaluationReset>, ApiError> {
    let (id, peer) = (route.id, route.peer);
    blocking(move || {
        route.open(&s, |g| {
            let e = &mut g.evaluation().evaluation;
            let (obs, info, episode) = e.reset().map_err(evaluation_error)?;
            s.sessions.evaluation_reset(id, peer.0);
            let seed = (e.suite().kind == SuiteKind::Public).then(|| e.seed(episode));
            Ok(Json(EvaluationReset {
                obs: obs.vector(),
                info,
                episode,
                seed,
                envelope_point: e.point().map(str::to_string),
            }))
        })
    })
    .await
}

/// Steps the running episode. The step that ends the last episode stores the run.
#[utoipa::path(post, path = "/v1/evaluations/{evaluation_id}/step", params(("evaluation_id" = String, Path)),
    request_body = EvaluationStepRequest,
    responses((status = 200, body = EvaluationStep), (status = 401, body = ApiError), (status = 404, body = ApiError),
        (status = 409, body = ApiError), (status = 410, body = ApiError), (status = 422, body = ApiError),
        (status = 503, body = ApiError)),
    security(("bearer" = [])))]
pub async fn step_evaluation(
    State(s): Shared,
    route: Scored,
    JsonBody(req): JsonBody<EvaluationStepRequest>,
) -> Result<Json<EvaluationStep>, ApiError> {
    let id = route.id;
    blocking(move || {
        route.open(&s, |g| {
            let scored = g.evaluation();
            let e = &mut scored.evaluation;
            let n = e.env().action_bounds().len();
            let action = super::wire::action(&req.action, n, "action")?;
            let episode = e
                .running()
                .ok_or_else(|| evaluation_error(EvaluationError::NoEpisode))?;
            let step = e.step(&action).map_err(evaluation_error)?;
            let ended = step.terminated || step.truncated;
            let metrics = ended.then(|| e.results().last().map(|(m, _)| m.clone())).flatten();
            if e.is_complete() {
                s.sessions.evaluation_complete(id);
            }
            if e.is_complete() && scored.run_ids.is_none() {
                // A failed write is logged and retried by GET /v1/evaluations/{id}; the step stands.
                // An evaluation whose token was revoked meanwhile is not stored.
                match store(&s, id, scored) {
                    Ok(run_ids) => scored.run_ids = Some(run_ids),
                    Err(e) if e.status == StatusCode::GONE => return Err(e),
                    Err(_) => {}
                }
            } else if ended {
                let done = scored.evaluation.results().len();
                if let Err(e) = s.db().evaluation_progress(scored.row, done) {
                    ApiError::store_unavailable(e);
                }
            }
            let (run_id, run_ids) = stored_runs(scored);
            let answer = EvaluationStep {
                step: StepResponse::of(step),
                episode,
                metrics,
                run_id,
                run_ids,
            };
            g.steps += 1;
            Ok(Json(answer))
        })
    })
    .await
}

/// Writes the complete runs (one per leg) and marks their evaluation complete (one
/// transaction). An evaluation that has ended meanwhile (its token revoked from the CLI) is not
/// stored: 410.
fn store(s: &AppState, id: SessionId, scored: &ScoredEvaluation) -> Result<Vec<i64>, ApiError> {
    let e = &scored.evaluation;
    let runs: Vec<NewRun> = e
        .runs()
        .into_iter()
        .map(|(point, spec_hash, results)| NewRun {
            spec_hash,
            controller: &scored.controller,
            suite: e.suite(),
            results,
            started_at: scored.started_at,
            envelope: point.map(str::to_string),
        })
        .collect();
    let stored = s
        .db()
        .complete_evaluation(scored.row, &runs)
        .map_err(ApiError::store_unavailable)?;
    stored.map_err(|status| {
        if status == "revoked" {
            s.sessions.revoke(id);
            revoked_error()
        } else {
            ApiError::new(
                StatusCode::GONE,
                "session_expired",
                format!("the evaluation ended ({status}) before its last step"),
            )
        }
    })
}

/// Records the evaluations that expired (idle TTL or maximum age) as `expired`: the reaper calls
/// this on a blocking thread.
pub fn record_expired(s: &AppState) {
    for session in s.sessions.take_expired_evaluations() {
        let mut g = session.lock().unwrap_or_else(|p| p.into_inner());
        let row = g.evaluation().row;
        drop(g);
        if let Err(e) = s.db().end_evaluation(row, EvaluationEnd::Expired) {
            ApiError::store_unavailable(e);
        }
    }
}
