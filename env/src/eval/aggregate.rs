//! What a run of episodes scored, with the intervals rliable recommends for few runs: Wilson's
//! score interval for the success rate and a percentile bootstrap for the interquartile mean.

use super::metrics::EpisodeMetrics;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A 95% interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Interval {
    pub low: f64,
    pub high: f64,
}

/// The aggregates of a run (docs/eval.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Aggregate {
    pub episodes: usize,
    pub successes: usize,
    /// Null (as each mean below) while no episode has ended: there is nothing to average.
    #[cfg_attr(feature = "schema", schema(nullable))]
    pub success_rate: f64,
    /// Wilson's 95% score interval of the success rate.
    pub success_rate_ci: Interval,
    /// Interquartile mean of the steps to converge, over the successful episodes.
    pub iqm_steps: Option<f64>,
    /// Its 95% percentile-bootstrap interval (2,000 resamples, a fixed seed).
    pub iqm_steps_ci: Option<Interval>,
    /// Mean camera path length (m), over all episodes.
    #[cfg_attr(feature = "schema", schema(nullable))]
    pub mean_path_length: f64,
    #[cfg_attr(feature = "schema", schema(nullable))]
    pub mean_final_feature_error: f64,
    #[cfg_attr(feature = "schema", schema(nullable))]
    pub mean_final_translation_error: f64,
    #[cfg_attr(feature = "schema", schema(nullable))]
    pub mean_final_rotation_error: f64,
    pub target_lost: usize,
    pub collisions: usize,
    pub joint_limit_steps: usize,
    pub controller_errors: usize,
    /// v2 (absent at v1, whose runs stay as they were): the interquartile mean of the
    /// stabilization time (s) over the successful episodes, and its bootstrap interval. It
    /// ranks v2's successes, where the steps add the fixed dwell to it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iqm_stabilization_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iqm_stabilization_s_ci: Option<Interval>,
    /// v2: the steady-state position error (m), the mean over each successful episode's dwell,
    /// averaged over the successful episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_steady_position_error: Option<f64>,
    /// v2: the same of the rotation error (rad), where the target fixes the orientation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_steady_rotation_error: Option<f64>,
}

/// z of the two-sided 95% normal interval.
const Z95: f64 = 1.959_963_984_540_054;
const RESAMPLES: usize = 2000;

impl Aggregate {
    pub fn of(episodes: &[EpisodeMetrics]) -> Self {
        let n = episodes.len();
        let successes = episodes.iter().filter(|e| e.success).count();
        let steps: Vec<f64> = episodes.iter().filter(|e| e.success).map(|e| e.steps as f64).collect();
        let mean = |f: fn(&EpisodeMetrics) -> f64| {
            if n == 0 {
                f64::NAN
            } else {
                episodes.iter().map(f).sum::<f64>() / n as f64
            }
        };
        // v2's settle reports of the successful episodes: none at v1.
        let settled: Vec<_> = episodes
            .iter()
            .filter(|e| e.success)
            .filter_map(|e| e.settle.as_ref())
            .collect();
        let v2 = episodes.iter().any(|e| e.settle.is_some());
        let stabilization: Vec<f64> = settled.iter().filter_map(|s| s.stabilization_time_s).collect();
        let average = |xs: Vec<f64>| (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64);
        Self {
            episodes: n,
            successes,
            success_rate: if n == 0 { f64::NAN } else { successes as f64 / n as f64 },
            success_rate_ci: wilson(successes, n),
            iqm_steps: iqm(&steps),
            iqm_steps_ci: bootstrap_iqm(&steps, RESAMPLES, 0),
            mean_path_length: mean(|e| e.path_length),
            mean_final_feature_error: mean(|e| e.final_feature_error),
            mean_final_translation_error: mean(|e| e.final_translation_error),
            mean_final_rotation_error: mean(|e| e.final_rotation_error),
            target_lost: episodes.iter().filter(|e| e.target_lost).count(),
            collisions: episodes.iter().filter(|e| e.collision).count(),
            joint_limit_steps: episodes.iter().map(|e| e.joint_limit_steps).sum(),
            controller_errors: episodes.iter().filter(|e| e.controller_error.is_some()).count(),
            iqm_stabilization_s: iqm(&stabilization).filter(|_| v2),
            iqm_stabilization_s_ci: bootstrap_iqm(&stabilization, RESAMPLES, 0).filter(|_| v2),
            mean_steady_position_error: average(settled.iter().filter_map(|s| s.steady_position_error).collect()),
            mean_steady_rotation_error: average(settled.iter().filter_map(|s| s.steady_rotation_error).collect()),
        }
    }
}

/// Wilson's score interval for `k` successes in `n` trials at 95%; [0, 1] when n = 0.
pub fn wilson(k: usize, n: usize) -> Interval {
    wilson_rate(if n == 0 { 0.0 } else { k as f64 / n as f64 }, n as f64)
}

/// Wilson's 95% interval of a rate `p` observed over `n` trials (`n` need not be whole).
pub(super) fn wilson_rate(p: f64, n: f64) -> Interval {
    if n <= 0.0 {
        return Interval { low: 0.0, high: 1.0 };
    }
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z95 / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Interval {
        low: (centre - half).max(0.0),
        high: (centre + half).min(1.0),
    }
}

/// The interquartile mean: the mean of what is left after cutting floor(n/4) values from each
/// end of the sorted sample (scipy's `trim_mean(x, 0.25)`, rliable's IQM). None when empty.
pub fn iqm(xs: &[f64]) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    Some(trimmed(&v))
}

fn trimmed(sorted: &[f64]) -> f64 {
    let cut = sorted.len() / 4;
    let kept = &sorted[cut..sorted.len() - cut];
    kept.iter().sum::<f64>() / kept.len() as f64
}

/// The 95% percentile-bootstrap interval of the IQM: `resamples` draws with replacement from a
/// seeded RNG, so the same sample always gives the same interval.
pub fn bootstrap_iqm(xs: &[f64], resamples: usize, seed: u64) -> Option<Interval> {
    if xs.is_empty() || resamples == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = vec![0.0; xs.len()];
    let mut stats: Vec<f64> = (0..resamples)
        .map(|_| {
            for d in draw.iter_mut() {
                *d = xs[rng.random_range(0..xs.len())];
            }
            draw.sort_by(f64::total_cmp);
            trimmed(&draw)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    Some(Interval {
        low: quantile(&stats, 0.025),
        high: quantile(&stats, 0.975),
    })
}

/// numpy's default (linear) quantile of a sorted sample.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_published_values() {
        // Wilson (1927) / Newcombe (1998), table I: 81 of 263 -> (0.2553, 0.3662) at 95%.
        let i = wilson(81, 263);
        assert!((i.low - 0.2553).abs() < 5e-4 && (i.high - 0.3662).abs() < 5e-4, "{i:?}");
        // All successes: the upper bound is 1, the lower one n / (n + z^2).
        let i = wilson(10, 10);
        assert!((i.high - 1.0).abs() < 1e-12);
        assert!((i.low - 10.0 / (10.0 + Z95 * Z95)).abs() < 1e-12);
        assert_eq!(wilson(0, 0), Interval { low: 0.0, high: 1.0 });
    }

    #[test]
    fn iqm_trims_a_quarter_from_each_end() {
        assert_eq!(iqm(&[]), None);
        assert_eq!(iqm(&[5.0]), Some(5.0));
        // 8 values: cut 2 each side -> mean of 3, 4, 5, 6.
        assert_eq!(iqm(&[8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0]), Some(4.5));
        // An outlier does not move it.
        assert_eq!(iqm(&[1.0, 2.0, 3.0, 1000.0]), Some(2.5));
    }

    #[test]
    fn bootstrap_interval_is_reproducible_and_brackets_the_iqm() {
        let xs: Vec<f64> = (0..50).map(|i| (i * 7 % 31) as f64 + 20.0).collect();
        let a = bootstrap_iqm(&xs, 2000, 0).unwrap();
        assert_eq!(Some(a), bootstrap_iqm(&xs, 2000, 0));
        let m = iqm(&xs).unwrap();
        assert!(a.low < m && m < a.high, "{a:?} {m}");
        // A constant sample has a zero-width interval.
        let c = bootstrap_iqm(&[3.0; 10], 100, 1).unwrap();
        assert_eq!((c.low, c.high), (3.0, 3.0));
    }
}
