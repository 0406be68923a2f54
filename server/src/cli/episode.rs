//! `envs` and `run`: the registered scenarios, and one episode of a controller on one of them.

use servoarena_env::eval::Builtin;
use servoarena_env::{
    control::run_episode,
    episode::{Description, Env},
    scenario::{EnvSpec, env_ids, make_spec},
};
use std::io::{BufWriter, Write};

/// The env: a registered id, or a spec file (JSON) when `env` ends in `.json`.
pub fn load_env(env: &str) -> Result<Env, Box<dyn std::error::Error>> {
    let spec = if env.ends_with(".json") {
        let text = std::fs::read_to_string(env).map_err(|e| format!("cannot read {env}: {e}"))?;
        EnvSpec::from_json(&text)?
    } else {
        make_spec(env)?
    };
    Ok(Env::new(spec)?)
}

/// Every registered env: its id and spec hash, its description as text (`full`), or its spec as
/// one JSON line (`json`).
pub fn envs(full: bool, json: bool) -> Result<(), Box<dyn std::error::Error>> {
    for id in env_ids() {
        let spec = make_spec(&id)?;
        if json {
            println!("{}", serde_json::to_string(&spec)?);
        } else if full {
            println!("{}", Description::of(&Env::new(spec)?).text());
        } else {
            println!("{id}\t{:016x}", spec.hash());
        }
    }
    Ok(())
}

/// One episode with its trace, or, for `episodes > 1`, one summary per seed from `seed` on and
/// the success rate.
pub fn run(
    env: &str,
    controller: &str,
    seed: u64,
    episodes: u64,
    summary_only: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut env = load_env(env)?;
    let mut controller = Builtin::parse(controller, env.spec())?.controller();
    let mut out = BufWriter::new(std::io::stdout().lock());
    let (mut successes, mut steps, mut ret) = (0u64, 0usize, 0.0);
    for s in seed..seed.saturating_add(episodes.max(1)) {
        let run = run_episode(&mut env, controller.as_mut(), s)?;
        if !summary_only && episodes <= 1 {
            for step in &run.trace {
                serde_json::to_writer(&mut out, step)?;
                out.write_all(b"\n")?;
            }
        }
        successes += run.summary.is_success as u64;
        steps += run.summary.steps;
        ret += run.summary.episode_return;
        serde_json::to_writer(&mut out, &serde_json::json!({ "summary": run.summary }))?;
        out.write_all(b"\n")?;
    }
    if episodes > 1 {
        let n = episodes as f64;
        let aggregate = serde_json::json!({ "aggregate": {
            "env": env.spec().id,
            "controller": controller.name(),
            "episodes": episodes,
            "success_rate": successes as f64 / n,
            "mean_steps": steps as f64 / n,
            "mean_return": ret / n,
        }});
        serde_json::to_writer(&mut out, &aggregate)?;
        out.write_all(b"\n")?;
    }
    Ok(())
}
