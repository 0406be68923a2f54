//! `servoarena-bench bench-envs`: single-threaded env steps per second in-process, per plant, the heap
//! an env instance holds, and a 4-env vector env on the arm (members in parallel). Printed, never
//! asserted. `scripts/bench-arm.sh` runs it beside gymnasium's MuJoCo Reacher-v5, prints the
//! ratios and writes them, with the machine and the commit, to docs/benchmarks/bench-envs.md.

use crate::memory::held_by;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use servoarena_env::{
    control::{Event, LawController, drive},
    episode::{Env, ResetOptions},
    scenario::make_spec,
    vector::{Autoreset, VectorEnv},
};
use std::time::Instant;

#[derive(Serialize)]
struct Figure {
    env: String,
    /// `random` (pre-generated actions), `law` (the env's built-in law in the loop), `vector4`
    /// (random actions, 4 envs stepped together) or `pair` (random actions, two threads each
    /// stepping an env of its own: what two cores give at most, to read `vector4` against).
    actions: &'static str,
    steps: usize,
    episodes: usize,
    steps_per_s: f64,
    /// Heap held by one env after a reset.
    bytes_per_env: usize,
}

/// Random actions (as `random_actions`), `n` members per step of a vector env (next_step
/// autoreset, a worker kept warm as in-process Python does): env steps counted.
fn vector(env: &Env, n: usize, steps: usize) -> Result<(f64, usize), Box<dyn std::error::Error>> {
    let mut v = VectorEnv::new(env.spec().clone(), n, Autoreset::NextStep)?;
    v.keep_warm(true);
    let bounds = env.action_bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let actions: Vec<Vec<Vec<f64>>> = (0..steps / n)
        .map(|_| {
            (0..n)
                .map(|_| bounds.iter().map(|b| rng.random_range(-0.1..0.1) * b).collect())
                .collect()
        })
        .collect();
    v.reset(&v.seeds(None, Some(0))?, &ResetOptions::default(), None)?;
    let mut episodes = n;
    let t = Instant::now();
    for a in &actions {
        episodes += v.step(a)?.iter().filter(|s| s.terminated || s.truncated).count();
    }
    Ok((t.elapsed().as_secs_f64(), episodes))
}

/// Two threads, each stepping an env of its own through `random_actions`, started together:
/// env steps counted over the slower thread's time. What the machine's cores give two
/// independent envs, the ceiling against which `vector4` is read.
fn pair(env: &Env, steps: usize) -> Result<(f64, usize), Box<dyn std::error::Error>> {
    let mut envs = [Env::new(env.spec().clone())?, Env::new(env.spec().clone())?];
    let start = std::sync::Barrier::new(2);
    // The two shares add up to `steps` exactly, as the figure counts.
    let shares = [steps / 2, steps - steps / 2];
    let runs: Vec<Result<(f64, usize), String>> = std::thread::scope(|scope| {
        let handles: Vec<_> = envs
            .iter_mut()
            .zip(shares)
            .map(|(e, share)| {
                let start = &start;
                scope.spawn(move || {
                    start.wait();
                    random_actions(e, share).map_err(|err| err.to_string())
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a bench thread panicked"))
            .collect()
    });
    let mut slowest = 0.0f64;
    let mut episodes = 0;
    for r in runs {
        let (secs, eps) = r?;
        slowest = slowest.max(secs);
        episodes += eps;
    }
    Ok((slowest, episodes))
}

/// Random actions: uniform in +-10% of the bounds, so that episodes last (at full bounds the
/// target leaves the image within a few steps and resets dominate). Resets are timed, as the
/// peer's are.
fn random_actions(env: &mut Env, steps: usize) -> Result<(f64, usize), Box<dyn std::error::Error>> {
    let bounds = env.action_bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let actions: Vec<Vec<f64>> = (0..steps)
        .map(|_| bounds.iter().map(|b| rng.random_range(-0.1..0.1) * b).collect())
        .collect();
    env.reset(Some(0), &ResetOptions::default())?;
    let mut episodes = 1;
    let t = Instant::now();
    for a in &actions {
        let s = env.step(a)?;
        if s.terminated || s.truncated {
            env.reset(None, &ResetOptions::default())?;
            episodes += 1;
        }
    }
    Ok((t.elapsed().as_secs_f64(), episodes))
}

/// The env's own feature set and law through the one episode loop, episode after episode on
/// seeds 0, 1, ... until at least `steps` steps (law time included): the steps counted and the
/// episodes.
fn law(env: &mut Env, steps: usize) -> Result<(f64, usize, usize), Box<dyn std::error::Error>> {
    let mut controller = LawController::default_for(env.spec().feature.clone());
    let (mut done, mut episodes) = (0, 0);
    let t = Instant::now();
    while done < steps {
        let end = drive(
            env,
            &mut controller,
            episodes as u64,
            &ResetOptions::default(),
            |_, event| {
                if let Event::Step(..) = event {
                    done += 1;
                }
            },
        )?;
        if let Some(e) = end.controller_error {
            return Err(format!("the law failed: {e}").into());
        }
        episodes += 1;
    }
    Ok((t.elapsed().as_secs_f64(), done, episodes))
}

pub fn run(steps: usize, json: bool, only: Option<&str>) -> Result<(), Box<dyn std::error::Error>> {
    let ids = [
        "ThreePoints-FreeCamera-v1",
        "ThreePoints-Arm-v1",
        "ThreePoints-ArmDynamic-v1",
    ];
    for id in ids.into_iter().filter(|id| only.is_none_or(|o| *id == o)) {
        let (mut env, bytes) = held_by(|| -> Result<Env, Box<dyn std::error::Error>> {
            let mut env = Env::new(make_spec(id)?)?;
            env.reset(Some(0), &ResetOptions::default())?;
            Ok(env)
        })?;
        let with_steps = |(secs, episodes)| (secs, steps, episodes);
        let mut figures = vec![
            ("random", with_steps(random_actions(&mut env, steps)?)),
            ("law", law(&mut env, steps)?),
        ];
        if !id.contains("FreeCamera") {
            figures.push(("vector4", with_steps(vector(&env, 4, steps)?)));
            figures.push(("pair", with_steps(pair(&env, steps)?)));
        }
        for (kind, (secs, steps, episodes)) in figures {
            let f = Figure {
                env: id.to_string(),
                actions: kind,
                steps,
                episodes,
                steps_per_s: steps as f64 / secs,
                bytes_per_env: bytes,
            };
            if json {
                println!("{}", serde_json::to_string(&f)?);
            } else {
                println!(
                    "{:<28} {:<7} {:>10.0} steps/s  ({} steps, {} episodes, {} KiB per env)",
                    f.env,
                    f.actions,
                    f.steps_per_s,
                    f.steps,
                    f.episodes,
                    f.bytes_per_env / 1024
                );
            }
        }
    }
    Ok(())
}
