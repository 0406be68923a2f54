//! The leaderboard by family: each controller's latest run on every tier of a family (the base
//! scenario and its tiers), and one score across them (`servoarena_env::eval::family_score`).

use super::AppState;
use super::blocking::blocking;
use super::error::{ApiError, QueryParams};
use crate::db::RunRow;
use axum::Json;
use axum::extract::State;
use serde::{Deserialize, Serialize};
use servoarena_env::eval::{Interval, SuiteKind, family_score};
use servoarena_env::scenario::family_of;
use std::collections::BTreeMap;
use std::sync::Arc;
use utoipa::{IntoParams, ToSchema};

#[derive(Clone, Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct FamiliesQuery {
    /// Only this family (`<Target>-<Plant>`, e.g. `ThreePoints-FreeCamera`).
    pub family: Option<String>,
}

/// One family on one suite.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct FamilyBoard {
    pub family: String,
    /// Its ids: the base scenario, then its tiers.
    pub env_ids: Vec<String>,
    pub suite: SuiteKind,
    /// Controllers with a run on every id, best score first; the oracles after them.
    pub entries: Vec<FamilyEntry>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct FamilyEntry {
    /// The controller's name across the tiers: a built-in run with each tier's tuned gains is
    /// one entry (`s_sp/mean/adaptive=tuned`).
    pub controller: String,
    /// It in words (`s_sp · mean L · tuned adaptive λ`).
    pub label: String,
    pub controller_kind: String,
    pub learned: bool,
    /// A built-in that reads the true pose (`pbvs`): listed after every ranked entry.
    pub oracle: bool,
    /// The mean of the tiers' success rates, each tier weighted alike.
    pub score: f64,
    /// Wilson's 95% interval of the score read as a rate over (tiers × the fewest episodes of a
    /// tier's run): the pooled interval when every run has as many episodes.
    pub score_ci: Interval,
    /// Its latest run on each id, in `env_ids`' order (earlier runs do not count).
    pub runs: Vec<TierRun>,
    /// The attempts behind those runs, summed (see the leaderboard's `attempts`).
    pub attempts: u64,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct TierRun {
    pub env_id: String,
    /// `base`, or the tier's name.
    pub tier: String,
    pub run_id: i64,
    pub episodes: usize,
    pub success_rate: f64,
}

/// Every family (or one) on each suite: one score per controller across the family's tiers.
#[utoipa::path(get, path = "/v1/families", params(FamiliesQuery),
    responses((status = 200, body = Vec<FamilyBoard>), (status = 400, body = ApiError), (status = 404, body = ApiError)))]
pub async fn families(
    State(s): State<Arc<AppState>>,
    QueryParams(q): QueryParams<FamiliesQuery>,
) -> Result<Json<Vec<FamilyBoard>>, ApiError> {
    // Each family's ids with their current spec hashes, base scenario first (the env list's order).
    let mut families: BTreeMap<String, Vec<(String, String)>> = BTreeMap::new();
    for e in &s.envs {
        let Some((family, _)) = family_of(&e.id) else { continue };
        if q.family.as_ref().is_none_or(|f| *f == family) {
            families
                .entry(family)
                .or_default()
                .push((e.id.clone(), e.spec_hash.clone()));
        }
    }
    if let Some(f) = &q.family
        && families.is_empty()
    {
        return Err(ApiError::not_found("unknown_family", format!("unknown family {f:?}")).field("family"));
    }
    blocking(move || {
        let specs: Vec<(String, String)> = families.values().flatten().cloned().collect();
        let runs = s.db().latest_runs(&specs).map_err(ApiError::store_unavailable)?;
        let mut boards = Vec::new();
        for (family, ids) in &families {
            for suite in [SuiteKind::Public, SuiteKind::Hidden] {
                boards.push(board(family, ids, suite, &runs));
            }
        }
        Ok(Json(boards))
    })
    .await
}

/// The entries of one family and suite, from every controller's latest runs.
fn board(family: &str, ids: &[(String, String)], suite: SuiteKind, runs: &[(RunRow, Option<i64>)]) -> FamilyBoard {
    let env_ids: Vec<String> = ids.iter().map(|(id, _)| id.clone()).collect();
    // Who ran: a name, a kind and a token (two tokens' runs under one name are two entries).
    let mut by_controller: BTreeMap<(&str, &str, Option<i64>), Vec<&RunRow>> = BTreeMap::new();
    for (run, token) in runs {
        if run.suite == suite && env_ids.contains(&run.env_id) {
            let key = (run.family_controller.as_str(), run.controller_kind.as_str(), *token);
            by_controller.entry(key).or_default().push(run);
        }
    }
    let mut entries: Vec<FamilyEntry> = by_controller
        .into_iter()
        .filter_map(|((controller, kind, _), runs)| {
            let ordered: Vec<&RunRow> = env_ids
                .iter()
                .map(|id| runs.iter().find(|r| &r.env_id == id).copied())
                .collect::<Option<_>>()?;
            let counts: Vec<(usize, usize)> = ordered
                .iter()
                .map(|r| (r.aggregate.successes, r.aggregate.episodes))
                .collect();
            let (score, score_ci) = family_score(&counts)?;
            Some(FamilyEntry {
                controller: controller.to_string(),
                label: ordered[0].family_label.clone(),
                controller_kind: kind.to_string(),
                learned: ordered.iter().any(|r| r.learned),
                oracle: ordered.iter().all(|r| r.oracle),
                score,
                score_ci,
                attempts: ordered.iter().map(|r| r.attempts).sum(),
                runs: ordered
                    .iter()
                    .map(|r| TierRun {
                        env_id: r.env_id.clone(),
                        tier: r.tier.clone().unwrap_or_default(),
                        run_id: r.run_id,
                        episodes: r.episodes,
                        success_rate: r.aggregate.success_rate,
                    })
                    .collect(),
            })
        })
        .collect();
    entries.sort_by(|a, b| {
        (a.oracle.cmp(&b.oracle))
            .then(b.score.total_cmp(&a.score))
            .then_with(|| a.controller.cmp(&b.controller))
    });
    FamilyBoard {
        family: family.to_string(),
        env_ids,
        suite,
        entries,
    }
}
