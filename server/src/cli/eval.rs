//! `servoarena eval`: a suite run with a built-in law or a policy behind a URL, a progress bar,
//! a table, and the run stored in the leaderboard database; or runs computed elsewhere (a Ray
//! sweep), checked and stored.

use super::remote_policy::RemotePolicy;
use crate::db::{Db, NewRun, RunController};
use indicatif::{ProgressBar, ProgressStyle};
use servoarena_env::eval::{Aggregate, Builtin, EpisodeMetrics, RunResults, Suite, SuiteKind, all_baselines, evaluate};
use servoarena_env::{
    control::Controller,
    scenario::{env_ids, make_spec},
};
use std::path::Path;

/// What to evaluate.
pub struct Request<'a> {
    /// One env id, or every one.
    pub env: Option<&'a str>,
    /// A built-in name or a URL; None with `all_baselines`.
    pub controller: Option<&'a str>,
    pub all_baselines: bool,
    pub suite: SuiteKind,
    pub episodes: usize,
    pub db: &'a Path,
    /// One JSON line per run instead of the table.
    pub json: bool,
}

pub fn run(req: Request) -> Result<(), Box<dyn std::error::Error>> {
    if req.episodes == 0 || req.episodes > servoarena_env::eval::SUITE_EPISODES {
        return Err(format!("--episodes must be 1 to {}", servoarena_env::eval::SUITE_EPISODES).into());
    }
    let ids = match req.env {
        Some(id) => vec![make_spec(id)?.id],
        None if req.all_baselines => env_ids(),
        None => return Err("give --env ID, or --all-baselines for every env id".into()),
    };
    let mut plan = Vec::new();
    for id in &ids {
        let spec = make_spec(id)?;
        match (req.controller, req.all_baselines) {
            (_, true) => plan.extend(
                all_baselines(&spec)
                    .into_iter()
                    .map(|b| (id.clone(), RunController::Builtin(b))),
            ),
            (Some(url), false) if url.starts_with("http://") || url.starts_with("https://") => {
                plan.push((id.clone(), RunController::Url(url.to_string())))
            }
            (Some(name), false) => plan.push((id.clone(), RunController::Builtin(Builtin::parse(name, &spec)?))),
            (None, false) => return Err("give --controller NAME|URL or --all-baselines".into()),
        }
    }
    let mut db = Db::open(req.db)?;
    let secret = db.hidden_secret()?;
    let bar = ProgressBar::new((plan.len() * req.episodes) as u64);
    bar.set_style(ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} episodes ({eta} left) {msg}",
    )?);
    // Rows go to stdout (the bar, on stderr, draws only on a terminal).
    let print = |line: String| bar.suspend(|| println!("{line}"));
    if !req.json {
        print(header());
    }
    for (id, controller) in plan {
        let spec = make_spec(&id)?;
        let suite = Suite::of(&id, req.suite, &secret, req.episodes);
        let name = controller.name();
        // Built-in laws run their episodes in parallel; an external policy keeps its actions.
        let (parallel, keep_actions) = match &controller {
            RunController::Builtin(_) => (true, false),
            _ => (false, true),
        };
        bar.set_message(format!("{id} {name}"));
        let make = || -> Box<dyn Controller> {
            match &controller {
                RunController::Builtin(b) => b.controller(),
                RunController::Url(u) => Box::new(RemotePolicy::new(u)),
                RunController::Client { .. } => unreachable!("the CLI plans builtins and URLs only"),
            }
        };
        let started_at = crate::db::now();
        let results = evaluate(&spec, &suite.seeds, &make, parallel, keep_actions, &|| bar.inc(1))?;
        let run_id = db.insert_run(&NewRun {
            spec_hash: spec.hash(),
            controller: &controller,
            suite: &suite,
            results: &results,
            started_at,
            envelope: None,
        })?;
        let metrics: Vec<_> = results.into_iter().map(|(m, _)| m).collect();
        print(line(req.json, run_id, &id, &name, req.suite, &metrics));
    }
    bar.finish_and_clear();
    if !req.json {
        eprintln!("stored in the leaderboard database {}", crate::db::shown(req.db));
    }
    Ok(())
}

/// `eval --results FILE`: every run in the file checked by this binary (one episode of each
/// re-run here), then all of them stored in one transaction, so a sweep lands whole or not at all.
pub fn store(path: &Path, db: &Path, json: bool) -> Result<(), Box<dyn std::error::Error>> {
    let text = if path == Path::new("-") {
        std::io::read_to_string(std::io::stdin())?
    } else {
        std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?
    };
    let runs: Vec<RunResults> = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if runs.is_empty() {
        return Err(format!("{}: no runs", path.display()).into());
    }
    let mut checked = Vec::with_capacity(runs.len());
    for r in &runs {
        let (spec, builtin) = r.verify(1)?;
        let suite = Suite::public(&r.env_id, r.episodes.len());
        let results: Vec<_> = r.episodes.iter().map(|m| (m.clone(), Vec::new())).collect();
        checked.push((
            spec.hash(),
            RunController::Builtin(builtin),
            suite,
            results,
            r.envelope.clone(),
        ));
    }
    let now = crate::db::now();
    let new_runs: Vec<NewRun> = checked
        .iter()
        .map(|(spec_hash, controller, suite, results, envelope)| NewRun {
            spec_hash: *spec_hash,
            controller,
            suite,
            results,
            started_at: now,
            envelope: envelope.clone(),
        })
        .collect();
    let ids = Db::open(db)?.insert_runs(&new_runs)?;
    if !json {
        println!("{}", header());
    }
    for (r, run_id) in runs.iter().zip(ids) {
        let printed = line(json, run_id, &r.env_id, &r.controller, SuiteKind::Public, &r.episodes);
        println!("{printed}");
    }
    if !json {
        eprintln!("stored in the leaderboard database {}", crate::db::shown(db));
    }
    Ok(())
}

fn header() -> String {
    format!(
        "{:<28} {:<22} {:>4} {:>18} {:>22} {:>9} {:>6}",
        "env", "controller", "n", "success [95% CI]", "IQM steps [95% CI]", "path (m)", "run"
    )
}

/// What `eval` prints of one stored run: a JSON line (aggregates and episodes) with `--json`,
/// else a table row.
fn line(json: bool, run_id: i64, id: &str, name: &str, suite: SuiteKind, episodes: &[EpisodeMetrics]) -> String {
    let a = Aggregate::of(episodes);
    if json {
        serde_json::json!({ "run_id": run_id, "env_id": id, "controller": name,
            "suite": suite, "aggregate": a, "episodes": episodes })
        .to_string()
    } else {
        row(id, name, &a, run_id)
    }
}

fn row(id: &str, name: &str, a: &Aggregate, run_id: i64) -> String {
    let iqm = match (a.iqm_steps, a.iqm_steps_ci) {
        (Some(m), Some(ci)) => format!("{m:.1} [{:.1}, {:.1}]", ci.low, ci.high),
        _ => "-".into(),
    };
    format!(
        "{id:<28} {name:<22} {:>4} {:>18} {iqm:>22} {:>9.3} {run_id:>6}",
        a.episodes,
        format!(
            "{:.2} [{:.2}, {:.2}]",
            a.success_rate, a.success_rate_ci.low, a.success_rate_ci.high
        ),
        a.mean_path_length
    )
}
