//! `envs` and `run`: the registered scenarios, and one episode of a controller on one of them.

use servoarena_env::task::{Env, EnvSpec, controller_by_name, env_ids, make_spec, run_episode};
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

pub fn envs(full: bool) -> Result<(), Box<dyn std::error::Error>> {
    for id in env_ids() {
        let spec = make_spec(&id)?;
        if full {
            println!("{}", serde_json::to_string(&spec)?);
        } else {
            println!("{id}\t{:016x}", spec.hash());
        }
    }
    Ok(())
}

pub fn run(env: &str, controller: &str, seed: u64, summary_only: bool) -> Result<(), Box<dyn std::error::Error>> {
    let mut env = load_env(env)?;
    let mut controller = controller_by_name(controller, &env.spec().feature)?;
    let run = run_episode(&mut env, controller.as_mut(), seed)?;
    let mut out = BufWriter::new(std::io::stdout().lock());
    if !summary_only {
        for step in &run.trace {
            serde_json::to_writer(&mut out, step)?;
            out.write_all(b"\n")?;
        }
    }
    serde_json::to_writer(&mut out, &serde_json::json!({ "summary": run.summary }))?;
    out.write_all(b"\n")?;
    Ok(())
}
