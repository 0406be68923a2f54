//! `servoarena bench-envs`: single-threaded env steps per second in-process, per plant, and the
//! heap an env instance holds. Printed, never asserted (DESIGN §5). `scripts/bench-arm.sh` runs
//! it beside gymnasium's MuJoCo Reacher-v5 and prints the ratios.

use crate::alloc_count::live_bytes;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use servoarena_env::task::{Controller, Env, LawController, ResetOptions, Task, make_spec};
use std::time::Instant;

#[derive(Serialize)]
struct Figure {
    env: String,
    /// `random` (pre-generated actions) or `law` (the env's built-in law in the loop).
    actions: &'static str,
    steps: usize,
    episodes: usize,
    steps_per_s: f64,
    /// Heap held by one env after a reset.
    bytes_per_env: usize,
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

/// The env's own feature set and law, episode after episode (law time included).
fn law(env: &mut Env, steps: usize) -> Result<(f64, usize), Box<dyn std::error::Error>> {
    let mut controller = LawController::default_for(env.spec().feature.clone());
    let bounds = env.action_bounds();
    let mut episodes = 0;
    let mut done = 0;
    let t = Instant::now();
    let mut seed = 0;
    while done < steps {
        let (mut obs, _) = env.reset(Some(seed), &ResetOptions::default())?;
        seed += 1;
        episodes += 1;
        controller.reset(&Task::of(env, &bounds).expect("reset"))?;
        loop {
            let s = env.step(&controller.act(&obs)?)?;
            done += 1;
            obs = s.obs;
            if s.terminated || s.truncated || done >= steps {
                break;
            }
        }
    }
    Ok((t.elapsed().as_secs_f64(), episodes))
}

pub fn run(steps: usize, json: bool, only: Option<&str>) -> Result<(), Box<dyn std::error::Error>> {
    let ids = [
        "ThreePoints-FreeCamera-v1",
        "ThreePoints-Arm-v1",
        "ThreePoints-ArmDynamic-v1",
    ];
    for id in ids.into_iter().filter(|id| only.is_none_or(|o| *id == o)) {
        let before = live_bytes();
        let mut env = Env::new(make_spec(id)?)?;
        env.reset(Some(0), &ResetOptions::default())?;
        let bytes = live_bytes().saturating_sub(before);
        for (kind, (secs, episodes)) in [
            ("random", random_actions(&mut env, steps)?),
            ("law", law(&mut env, steps)?),
        ] {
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
