//! Reading the leaderboard: runs per env id, one run with its episodes, and one public episode
//! replayed for its plots (the run page of the web page at /).

use super::AppState;
use super::blocking::blocking;
use super::error::{ApiError, PathParam, QueryParams};
use crate::db::{EpisodeRow, RunRow};
use axum::Json;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{Html, IntoResponse, Response};
use serde::{Deserialize, Serialize};
use servoarena_env::eval::{Builtin, Recorded, ReplayStep, SuiteKind, replay, spec_at};
use servoarena_env::{control::Controller, scenario::make_spec};
use std::sync::Arc;
use utoipa::{IntoParams, ToSchema};

type Shared = State<Arc<AppState>>;

/// Runs per page unless `limit` says otherwise, and the most a page holds.
const PAGE: u32 = 50;
const MAX_PAGE: u32 = 500;

/// Query parameters: utoipa cannot see that through `QueryParams`, and would call them path ones.
#[derive(Clone, Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct LeaderboardQuery {
    /// Only this env id.
    pub env_id: Option<String>,
    /// Runs on this page (1 to 500, default 50).
    #[param(minimum = 1, maximum = 500, default = 50)]
    pub limit: Option<u32>,
    /// Runs skipped before this page, in the board's order (default 0).
    #[param(minimum = 0, maximum = 2147483647, default = 0)]
    pub offset: Option<u32>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct Leaderboard {
    /// One page of complete runs, best first per env id: success rate, then the IQM of steps,
    /// then the run id (a total order, so pages neither overlap nor skip).
    pub runs: Vec<RunRow>,
    /// Runs over all pages (with the `env_id` filter).
    pub total: u64,
    pub limit: u32,
    pub offset: u32,
    /// The next page's path and query, or null on the last page.
    pub next: Option<String>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct RunDetail {
    pub run: RunRow,
    /// The built-in's law, or what an external controller declared.
    #[schema(value_type = Object)]
    pub controller_config: serde_json::Value,
    pub episodes: Vec<EpisodeRow>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EpisodeReplay {
    pub run_id: i64,
    pub episode: usize,
    pub seed: u64,
    pub steps: Vec<ReplayStep>,
}

/// Complete runs (no partial run is ever listed).
#[utoipa::path(get, path = "/v1/leaderboard", params(LeaderboardQuery),
    responses((status = 200, body = Leaderboard), (status = 400, body = ApiError), (status = 404, body = ApiError)))]
pub async fn leaderboard(
    State(s): Shared,
    QueryParams(q): QueryParams<LeaderboardQuery>,
) -> Result<Json<Leaderboard>, ApiError> {
    if let Some(id) = &q.env_id
        && !s.envs.iter().any(|e| &e.id == id)
    {
        return Err(
            ApiError::not_found("unknown_env", format!("unknown env id {id:?}; GET /v1/envs lists them"))
                .field("env_id"),
        );
    }
    let limit = q.limit.unwrap_or(PAGE);
    if !(1..=MAX_PAGE).contains(&limit) {
        return Err(
            ApiError::bad_request("invalid_query", format!("limit must be 1 to {MAX_PAGE}"))
                .field("limit")
                .expected(format!("1..={MAX_PAGE}"), limit.to_string()),
        );
    }
    let offset = q.offset.unwrap_or(0);
    // The document's int32, which clients and schema checkers hold it to.
    if offset > i32::MAX as u32 {
        return Err(
            ApiError::bad_request("invalid_query", format!("offset must be 0 to {}", i32::MAX))
                .field("offset")
                .expected(format!("0..={}", i32::MAX), offset.to_string()),
        );
    }
    blocking(move || {
        let page = s
            .db()
            .leaderboard(q.env_id.as_deref(), limit, u64::from(offset))
            .map_err(ApiError::store_unavailable)?;
        let end = u64::from(offset) + page.runs.len() as u64;
        let next = (end < page.total && !page.runs.is_empty()).then(|| {
            let filter = q.env_id.as_ref().map_or(String::new(), |id| format!("env_id={id}&"));
            format!("/v1/leaderboard?{filter}limit={limit}&offset={end}")
        });
        Ok(Json(Leaderboard {
            runs: page.runs,
            total: page.total,
            limit,
            offset,
            next,
        }))
    })
    .await
}

fn unknown_run(id: impl std::fmt::Display) -> ApiError {
    ApiError::not_found("unknown_run", format!("no run {id}"))
}

/// Ids in paths are parsed here, so that a malformed one is a JSON 404 like an unknown one.
fn run_id(text: &str) -> Result<i64, ApiError> {
    text.parse().map_err(|_| unknown_run(format!("{text:?}")))
}

fn episode_index(run: i64, text: &str) -> Result<usize, ApiError> {
    text.parse()
        .map_err(|_| ApiError::not_found("unknown_episode", format!("no episode {text:?} in run {run}")))
}

/// One run: aggregates, controller config and every episode's metrics (seeds only on the
/// public suite).
#[utoipa::path(get, path = "/v1/runs/{run_id}", params(("run_id" = i64, Path)),
    responses((status = 200, body = RunDetail), (status = 404, body = ApiError)))]
pub async fn run(State(s): Shared, PathParam(run): PathParam<String>) -> Result<Json<RunDetail>, ApiError> {
    let run_id = run_id(&run)?;
    blocking(move || {
        let (run, controller_config, episodes) = s
            .db()
            .run(run_id)
            .map_err(ApiError::store_unavailable)?
            .ok_or_else(|| unknown_run(run_id))?;
        Ok(Json(RunDetail {
            run,
            controller_config,
            episodes,
        }))
    })
    .await
}

/// Replays one episode of a run on the public suite. Hidden-suite episodes are not replayed, to
/// anyone: their trajectories would give their initial poses away, and their seeds are not stored.
fn replayed(s: &AppState, run_id: i64, episode: usize) -> Result<EpisodeReplay, ApiError> {
    let input = s
        .db()
        .replay_input(run_id, episode)
        .map_err(ApiError::store_unavailable)?
        .ok_or_else(|| ApiError::not_found("unknown_episode", format!("no episode {episode} in run {run_id}")))?;
    let seed = match (input.suite, input.seed) {
        (SuiteKind::Public, Some(seed)) => seed,
        _ => {
            return Err(ApiError::new(
                StatusCode::FORBIDDEN,
                "hidden_suite",
                "episodes of the hidden suite are not replayed",
            ));
        }
    };
    let base = make_spec(&input.env_id).map_err(|_| unknown_run(run_id))?;
    let spec = match &input.envelope {
        Some(point) => spec_at(&base, point).map_err(|_| unknown_run(run_id))?,
        None => base,
    };
    if format!("{:016x}", spec.hash()) != input.spec_hash {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "spec_changed",
            "this server's spec of the env differs from the run's: it cannot replay it",
        ));
    }
    let mut controller: Box<dyn Controller> = match input.actions {
        Some(actions) => Box::new(Recorded::new(actions)),
        None => serde_json::from_value::<Builtin>(input.controller_config)
            .map_err(|_| {
                ApiError::new(
                    StatusCode::CONFLICT,
                    "not_replayable",
                    "the run kept neither actions nor a built-in",
                )
            })?
            .controller(),
    };
    let steps = replay(&spec, seed, controller.as_mut()).map_err(ApiError::from)?;
    Ok(EpisodeReplay {
        run_id,
        episode,
        seed,
        steps,
    })
}

/// One public episode replayed step by step: s - s*, actions, the camera in the desired frame.
#[utoipa::path(get, path = "/v1/runs/{run_id}/episodes/{episode}", params(("run_id" = i64, Path), ("episode" = u32, Path)),
    responses((status = 200, body = EpisodeReplay), (status = 403, body = ApiError), (status = 404, body = ApiError)))]
pub async fn episode(
    State(s): Shared,
    PathParam((run, episode)): PathParam<(String, String)>,
) -> Result<Json<EpisodeReplay>, ApiError> {
    let run_id = run_id(&run)?;
    let episode = episode_index(run_id, &episode)?;
    blocking(move || replayed(&s, run_id, episode).map(Json)).await
}

/// A figure of one public episode: `error` (s - s*), `velocity` (the actions) or `trajectory`
/// (the camera in the desired frame, 3-D), as PNG.
#[utoipa::path(get, path = "/v1/runs/{run_id}/episodes/{episode}/{figure}",
    params(("run_id" = i64, Path), ("episode" = u32, Path), ("figure" = String, Path, description = "error.png, velocity.png or trajectory.png")),
    responses((status = 200, content_type = "image/png"), (status = 403, body = ApiError), (status = 404, body = ApiError)))]
pub async fn figure(
    State(s): Shared,
    PathParam((run, episode, figure)): PathParam<(String, String, String)>,
) -> Result<Response, ApiError> {
    let run_id = run_id(&run)?;
    let episode = episode_index(run_id, &episode)?;
    let kind = figure
        .strip_suffix(".png")
        .filter(|k| ["error", "velocity", "trajectory"].contains(k))
        .ok_or_else(|| ApiError::not_found("unknown_figure", "figures: error.png, velocity.png, trajectory.png"))?
        .to_string();
    let png = blocking(move || {
        let r = replayed(&s, run_id, episode)?;
        let title = format!("run {run_id}, episode {episode}");
        let failed = |e: Box<dyn std::error::Error>| {
            ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "plot_failed", e.to_string())
        };
        let columns = |f: fn(&ReplayStep) -> &[f64], names: &[&str]| -> Vec<(String, Vec<f64>)> {
            let dim = r.steps.iter().map(|s| f(s).len()).max().unwrap_or(0);
            (0..dim)
                .map(|i| {
                    let name = names.get(i).map_or_else(|| format!("e{i}"), |n| n.to_string());
                    (name, r.steps.iter().filter_map(|s| f(s).get(i).copied()).collect())
                })
                .collect()
        };
        match kind.as_str() {
            "error" => crate::plot::curves(&format!("{title}: s - s*"), "error", &columns(|s| &s.error, &[]), false),
            "velocity" => crate::plot::curves(
                &format!("{title}: action"),
                "m/s, rad/s",
                &columns(|s| &s.action, &["vx", "vy", "vz", "wx", "wy", "wz"]),
                false,
            ),
            _ => crate::plot::trajectory(
                &format!("{title}: camera in the desired frame (m)"),
                &[("camera".into(), r.steps.iter().map(|s| s.camera).collect())],
            ),
        }
        .map_err(failed)
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, "image/png")], png).into_response())
}

/// The leaderboard page: a sortable table per env id and a run page with plots.
pub async fn page() -> Html<&'static str> {
    Html(include_str!("web/index.html"))
}
