//! `servoarena envelope`: a controller's robustness envelope on a family. Each grid point of
//! each axis is a suite of the base id's public seeds on the point's spec, stored as a run that
//! names its point; the table gives each axis's reach with its interval.

use super::remote_policy::RemotePolicy;
use crate::db::{Db, NewRun, RunController};
use indicatif::{ProgressBar, ProgressStyle};
use servoarena_env::control::Controller;
use servoarena_env::eval::{Builtin, SUITE_EPISODES, Suite, all_baselines, axis_envelopes, point_key, run_points};
use servoarena_env::scenario::{Axis, ENVELOPE_VERSION, Point, base_id, make_spec};
use std::path::Path;

/// What to run.
pub struct Request<'a> {
    /// `<Target>-<Plant>[-v<N>]`.
    pub family: &'a str,
    /// A built-in name or a URL; None with `all_baselines`.
    pub controller: Option<&'a str>,
    pub all_baselines: bool,
    /// Every axis when empty.
    pub axes: &'a [String],
    pub episodes: usize,
    pub db: &'a Path,
    /// One JSON line per controller instead of the table.
    pub json: bool,
}

pub fn run(req: Request) -> Result<(), Box<dyn std::error::Error>> {
    if req.episodes == 0 || req.episodes > SUITE_EPISODES {
        return Err(format!("--episodes must be 1 to {SUITE_EPISODES}").into());
    }
    let id = base_id(req.family)?;
    let base = make_spec(&id)?;
    let axes: Vec<Axis> = match req.axes.is_empty() {
        true => Axis::ALL.to_vec(),
        false => req.axes.iter().map(|a| Axis::parse(a)).collect::<Result<_, _>>()?,
    };
    let controllers: Vec<RunController> = match (req.controller, req.all_baselines) {
        (_, true) => all_baselines(&base).into_iter().map(RunController::Builtin).collect(),
        (Some(url), false) if url.starts_with("http://") || url.starts_with("https://") => {
            vec![RunController::Url(url.to_string())]
        }
        (Some(name), false) => vec![RunController::Builtin(Builtin::parse(name, &base)?)],
        (None, false) => return Err("give --controller NAME|URL or --all-baselines".into()),
    };
    let suite = Suite::public(&id, req.episodes);
    let points = servoarena_env::eval::points_of(&axes).len();
    let mut db = Db::open(req.db)?;
    let bar = ProgressBar::new((controllers.len() * points * req.episodes) as u64);
    bar.set_style(ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} episodes ({eta} left) {msg}",
    )?);
    let print = |line: String| bar.suspend(|| println!("{line}"));
    if !req.json {
        print(format!(
            "{id}: envelope grids of version {ENVELOPE_VERSION} on {} public starts, success as the id scores it{}",
            req.episodes,
            match base.settle {
                Some(_) => " (v2: the settled pose)",
                None => " (v1: the first step with ||e||^2 below the threshold)",
            }
        ));
        print(header(&axes));
    }
    for controller in controllers {
        let name = controller.name();
        bar.set_message(name.clone());
        let make = || -> Box<dyn Controller> {
            match &controller {
                RunController::Builtin(b) => b.controller(),
                RunController::Url(u) => Box::new(RemotePolicy::new(u)),
                RunController::Client { .. } => unreachable!("the CLI plans builtins and URLs only"),
            }
        };
        // A built-in runs its episodes in parallel; a remote policy one at a time, its actions kept.
        let builtin = matches!(controller, RunController::Builtin(_));
        let started_at = crate::db::now();
        let runs = run_points(&base, &axes, &suite.seeds, &make, builtin, !builtin, &|| bar.inc(1))?;
        let new_runs: Vec<NewRun> = runs
            .iter()
            .map(|(point, spec, results)| NewRun {
                spec_hash: spec.hash(),
                controller: &controller,
                suite: &suite,
                results,
                started_at,
                envelope: Some(point_key(point)),
            })
            .collect();
        let ids = db.insert_runs(&new_runs)?;
        let scores: Vec<(Point, usize, usize)> = runs
            .iter()
            .map(|(p, _, r)| (*p, r.iter().filter(|(m, _)| m.success).count(), r.len()))
            .collect();
        let envelopes = axis_envelopes(&axes, &scores);
        if req.json {
            let run_ids: serde_json::Map<String, serde_json::Value> = runs
                .iter()
                .zip(&ids)
                .map(|((p, _, _), id)| (point_key(p), (*id).into()))
                .collect();
            print(
                serde_json::json!({ "env_id": id, "controller": name, "envelope_version": ENVELOPE_VERSION,
                    "episodes": req.episodes, "axes": envelopes, "run_ids": run_ids })
                .to_string(),
            );
        } else {
            let cells: Vec<String> = envelopes.iter().map(|e| format!("{:>22}", e.label)).collect();
            print(format!("{name:<40} {}", cells.join(" ")));
        }
    }
    bar.finish_and_clear();
    if !req.json {
        eprintln!("stored in the leaderboard database {}", crate::db::shown(req.db));
    }
    Ok(())
}

fn header(axes: &[Axis]) -> String {
    let cells: Vec<String> = axes.iter().map(|a| format!("{:>22}", a.name())).collect();
    format!("{:<40} {}", "controller", cells.join(" "))
}
