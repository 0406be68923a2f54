//! Robustness envelopes on the board: each controller's latest run at every point of a base
//! id's axes (`servoarena envelope`), read into each axis's reach, and the family's plot of an
//! axis. Runs of a point whose spec this server builds otherwise are left out.

use super::AppState;
use super::blocking::blocking;
use super::error::{ApiError, PathParam, QueryParams};
use crate::db::RunRow;
use axum::Json;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use servoarena_env::eval::{AxisEnvelope, axis_envelopes, point_of_key, spec_at};
use servoarena_env::scenario::{Axis, ENVELOPE_VERSION, EnvSpec, KEPT, Point, id_parts, make_spec};
use std::collections::BTreeMap;
use std::sync::Arc;
use utoipa::{IntoParams, ToSchema};

/// An axis and its grid.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct AxisGrid {
    pub axis: Axis,
    pub unit: String,
    pub grid: Vec<f64>,
}

/// The envelopes of every controller run on one base id.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EnvelopeBoard {
    pub env_id: String,
    pub envelope_version: u32,
    /// What success is on these runs: the env id's own criterion.
    pub criterion: String,
    /// The success rate a magnitude must keep to lie in the envelope.
    pub kept: f64,
    pub axes: Vec<AxisGrid>,
    /// By name; the oracles last.
    pub entries: Vec<EnvelopeEntry>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EnvelopeEntry {
    pub controller: String,
    /// It in words, as the leaderboard shows it.
    pub label: String,
    pub controller_kind: String,
    pub learned: bool,
    pub oracle: bool,
    /// Each axis it ran beyond the base point, in `axes`' order.
    pub envelopes: Vec<AxisEnvelope>,
    /// The run behind each point (`base` or `<axis>=<magnitude>`).
    pub run_ids: BTreeMap<String, i64>,
}

/// The base id of a path, or 404.
fn base_spec(s: &AppState, env_id: &str) -> Result<EnvSpec, ApiError> {
    let unknown = || {
        ApiError::not_found(
            "unknown_env",
            format!("{env_id:?} is not a base env id; envelopes vary the base scenarios (GET /v1/envs)"),
        )
        .field("env_id")
    };
    if !s.envs.iter().any(|e| e.id == env_id) || id_parts(env_id).is_none_or(|p| p.tier.is_some()) {
        return Err(unknown());
    }
    make_spec(env_id).map_err(|_| unknown())
}

/// Who ran (a name, a kind and a token), and their runs with the point of each.
type ByController = BTreeMap<(String, String, Option<i64>), Vec<(Point, RunRow)>>;

/// Every controller's envelopes on `base`, from its latest run at each point.
fn entries(base: &EnvSpec, runs: Vec<(RunRow, Option<i64>)>) -> Vec<EnvelopeEntry> {
    let mut hashes = BTreeMap::new();
    let mut by_controller = ByController::new();
    for (run, token) in runs {
        let Some(key) = run.envelope.clone() else { continue };
        let hash = hashes
            .entry(key.clone())
            .or_insert_with(|| spec_at(base, &key).ok().map(|s| format!("{:016x}", s.hash())));
        if let (Ok(point), Some(hash)) = (point_of_key(&key), hash.as_ref())
            && *hash == run.spec_hash
        {
            by_controller
                .entry((run.controller.clone(), run.controller_kind.clone(), token))
                .or_default()
                .push((point, run));
        }
    }
    let mut entries: Vec<EnvelopeEntry> = by_controller
        .into_values()
        .map(|runs| {
            let scores: Vec<(Point, usize, usize)> = runs
                .iter()
                .map(|(p, r)| (*p, r.aggregate.successes, r.episodes))
                .collect();
            let envelopes = axis_envelopes(&Axis::ALL, &scores);
            let first = &runs[0].1;
            EnvelopeEntry {
                controller: first.controller.clone(),
                label: first.label.clone(),
                controller_kind: first.controller_kind.clone(),
                learned: runs.iter().any(|(_, r)| r.learned),
                oracle: runs.iter().all(|(_, r)| r.oracle),
                envelopes,
                run_ids: runs
                    .iter()
                    .map(|(_, r)| (r.envelope.clone().unwrap_or_default(), r.run_id))
                    .collect(),
            }
        })
        .collect();
    entries.sort_by(|a, b| a.oracle.cmp(&b.oracle).then_with(|| a.controller.cmp(&b.controller)));
    entries
}

fn board(s: &AppState, env_id: &str) -> Result<EnvelopeBoard, ApiError> {
    let base = base_spec(s, env_id)?;
    let runs = s.db().envelope_runs(env_id).map_err(ApiError::store_unavailable)?;
    Ok(EnvelopeBoard {
        env_id: env_id.to_string(),
        envelope_version: ENVELOPE_VERSION,
        criterion: match base.settle {
            Some(t) => format!(
                "v2: the true pose within {} mm and {}° of the desired one for {} s",
                t.position * 1000.0,
                t.rotation.to_degrees(),
                t.dwell
            ),
            None => format!("v1: the first step with ||e||^2 below {}", base.threshold),
        },
        kept: KEPT,
        axes: Axis::ALL
            .into_iter()
            .map(|axis| AxisGrid {
                axis,
                unit: axis.unit().into(),
                grid: axis.grid().to_vec(),
            })
            .collect(),
        entries: entries(&base, runs),
    })
}

/// Each controller's robustness envelopes on a base id: for every axis run, the success at each
/// magnitude (Wilson's interval) and how far it keeps 90%.
#[utoipa::path(get, path = "/v1/envelopes/{env_id}", params(("env_id" = String, Path)),
    responses((status = 200, body = EnvelopeBoard), (status = 404, body = ApiError)))]
pub async fn envelopes(
    State(s): State<Arc<AppState>>,
    PathParam(env_id): PathParam<String>,
) -> Result<Json<EnvelopeBoard>, ApiError> {
    blocking(move || board(&s, &env_id).map(Json)).await
}

#[derive(Clone, Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct PlotQuery {
    /// Draw this controller bold, the others in grey.
    pub controller: Option<String>,
}

/// An axis's envelope plot on a base id: success against magnitude, one curve per controller
/// (PNG).
#[utoipa::path(get, path = "/v1/envelopes/{env_id}/{figure}",
    params(("env_id" = String, Path), ("figure" = String, Path, description = "<axis>.png, e.g. latency.png"), PlotQuery),
    responses((status = 200, content_type = "image/png"), (status = 400, body = ApiError), (status = 404, body = ApiError)))]
pub async fn plot(
    State(s): State<Arc<AppState>>,
    PathParam((env_id, figure)): PathParam<(String, String)>,
    QueryParams(q): QueryParams<PlotQuery>,
) -> Result<Response, ApiError> {
    let axis = figure
        .strip_suffix(".png")
        .and_then(|a| Axis::parse(a).ok())
        .ok_or_else(|| {
            let names: Vec<String> = Axis::ALL.iter().map(|a| format!("{}.png", a.name())).collect();
            ApiError::not_found("unknown_figure", format!("figures: {}", names.join(", ")))
        })?;
    let png = blocking(move || {
        let b = board(&s, &env_id)?;
        let series: Vec<(String, Vec<(f64, f64)>)> = b
            .entries
            .iter()
            .filter_map(|e| {
                let env = e.envelopes.iter().find(|v| v.axis == axis)?;
                Some((
                    e.controller.clone(),
                    env.points.iter().map(|p| (p.magnitude, p.success_rate)).collect(),
                ))
            })
            .collect();
        let title = format!("{env_id}: success against {} ({})", axis.name(), axis.unit());
        crate::plot::envelope(&title, axis.unit(), &series, KEPT, q.controller.as_deref())
            .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "plot_failed", e.to_string()))
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, "image/png")], png).into_response())
}
