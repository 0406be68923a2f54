//! The search behind env/tuned-gains.json. The papers leave the gain free, and steps to converge
//! follow it, so every law variant also runs with a constant lambda and with ViSP's adaptive gain
//! chosen per env id on training seeds (never a suite's) by one grid search, `tune`.

use super::tuned::{Scored, Tuned};
use super::{Aggregate, Builtin, evaluate};
use crate::law::Gain;
use crate::{episode::EnvError, scenario::EnvSpec};

/// The training seeds: 0..TRAINING_EPISODES, far below the public suite's (`PUBLIC_SEED_BASE`)
/// and, with probability 1 - 2^-58 per seed, not among the hidden suites' 64-bit draws.
pub const TRAINING_EPISODES: u64 = 50;

/// The constant gains tried: up to past lambda dt = 1 (a deadbeat step) on every plant's period,
/// so that the search, not the grid, finds where a larger gain stops paying.
pub const LAMBDAS: [f64; 9] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];
/// ViSP's adaptive gain lambda(x) = (l0 - linf) exp(-slope0 x / (l0 - linf)) + linf: these l0
/// (near convergence), linf (far from it) and slope0 (at x = 0) tried, every combination.
pub const L0: [f64; 6] = [2.0, 4.0, 8.0, 16.0, 32.0, 64.0];
pub const LINF: [f64; 3] = [0.25, 0.5, 1.0];
pub const SLOPE0: [f64; 2] = [10.0, 30.0];

/// What the file says of the search, written into it.
pub fn about() -> String {
    format!(
        "Written by `servoarena tune`. For every env id and every law variant of `all_baselines` \
         (ground-truth PBVS aside), each constant lambda in {LAMBDAS:?} and each adaptive gain \
         (l0, linf, slope0) in {L0:?} x {LINF:?} x {SLOPE0:?} runs on the training seeds \
         0..{TRAINING_EPISODES}; kept: the most successes, then the fewest IQM steps, then the \
         first in that order. The suites' seeds are never used."
    )
}

/// The best of `grid` (what the file records, the gain) for `base` on `seeds`: the most
/// successes, then the fewest IQM steps, then the first.
fn best<G>(spec: &EnvSpec, base: &Builtin, seeds: &[u64], grid: Vec<(G, Gain)>) -> Result<Scored<G>, EnvError> {
    let mut best: Option<Scored<G>> = None;
    for (recorded, gain) in grid {
        let b = base.with_gain(gain);
        let runs = evaluate(spec, seeds, &|| b.controller(), true, false, &|| {})?;
        let metrics: Vec<_> = runs.into_iter().map(|(m, _)| m).collect();
        let a = Aggregate::of(&metrics);
        let s = Scored {
            gain: recorded,
            successes: a.successes,
            iqm_steps: a.iqm_steps,
        };
        let steps = |s: &Scored<G>| s.iqm_steps.unwrap_or(f64::INFINITY);
        best = match best {
            Some(b) if b.successes > s.successes || (b.successes == s.successes && steps(&b) <= steps(&s)) => Some(b),
            _ => Some(s),
        };
    }
    Ok(best.expect("the grids are not empty"))
}

/// Runs `base` with every gain of the grid on the training seeds of `spec` and keeps the best
/// constant and the best adaptive gain.
pub fn tune(spec: &EnvSpec, base: &Builtin) -> Result<Tuned, EnvError> {
    let seeds: Vec<u64> = (0..TRAINING_EPISODES).collect();
    let constant = LAMBDAS
        .iter()
        .map(|&lambda| (lambda, Gain::Constant { lambda }))
        .collect();
    let mut adaptive = Vec::new();
    for l0 in L0 {
        for linf in LINF {
            for slope0 in SLOPE0 {
                adaptive.push(([l0, linf, slope0], Gain::Adaptive { l0, linf, slope0 }));
            }
        }
    }
    Ok(Tuned {
        lambda: best(spec, base, &seeds, constant)?,
        adaptive: best(spec, base, &seeds, adaptive)?,
    })
}
