//! A built-in variant's run on a public suite, computed away from the leaderboard database (a Ray
//! worker computes it through the Python package) and handed to `servoarena eval --results`,
//! which checks it against its own build before storing it. The episodes are scored by the same
//! `evaluate` and `Recorder` as every other run.

use super::baselines::Builtin;
use super::envelope::spec_at;
use super::metrics::EpisodeMetrics;
use super::runner::evaluate;
use super::suite::{SUITE_EPISODES, Suite};
use crate::scenario::{EnvSpec, id_parts, make_spec};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunResults {
    pub env_id: String,
    /// The spec hash (hex) of the build that ran it: a worker on another build is refused.
    pub spec_hash: String,
    /// The variant's name, as `Builtin::id` writes it.
    pub controller: String,
    /// The public suite's first episodes, in order.
    pub episodes: Vec<EpisodeMetrics>,
    /// The robustness envelope point whose spec it ran on (`point_key`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub envelope: Option<String>,
}

impl RunResults {
    /// `controller` over the first `episodes` public episodes of `env_id` (at its envelope point
    /// `envelope`, if given), one after another on this thread (a Ray task holds one CPU).
    pub fn compute(env_id: &str, controller: &str, episodes: usize, envelope: Option<&str>) -> Result<Self, String> {
        if episodes == 0 || episodes > SUITE_EPISODES {
            return Err(format!("episodes must be 1 to {SUITE_EPISODES}, not {episodes}"));
        }
        let spec = spec_of(env_id, envelope)?;
        let builtin = Builtin::parse(controller, &spec)?;
        let metrics = run(&spec, &builtin, &Suite::public(env_id, episodes).seeds)?;
        Ok(Self {
            env_id: spec.id.clone(),
            spec_hash: format!("{:016x}", spec.hash()),
            controller: builtin.id(),
            episodes: metrics,
            envelope: envelope.map(str::to_string),
        })
    }

    /// The spec and variant the run claims, once it matches the running binary: the registered spec
    /// hash, the variant's own name, episodes numbered 0.. within a suite's size, and `recheck`
    /// of them (spread over the run) re-run here equal to the last bit, as deterministic
    /// episodes must be.
    pub fn verify(&self, recheck: usize) -> Result<(EnvSpec, Builtin), String> {
        let spec = spec_of(&self.env_id, self.envelope.as_deref())?;
        let ours = format!("{:016x}", spec.hash());
        if self.spec_hash != ours {
            return Err(format!(
                "{}: computed on spec {} but the registered one is {ours}: the workers run another build",
                self.env_id, self.spec_hash
            ));
        }
        let builtin = Builtin::parse(&self.controller, &spec)?;
        if builtin.id() != self.controller {
            return Err(format!(
                "{:?} is not a variant's own name (it is {:?})",
                self.controller,
                builtin.id()
            ));
        }
        let n = self.episodes.len();
        if n == 0 || n > SUITE_EPISODES {
            return Err(format!(
                "{} {}: {n} episodes (want 1 to {SUITE_EPISODES})",
                self.env_id, self.controller
            ));
        }
        if let Some((i, m)) = self.episodes.iter().enumerate().find(|(i, m)| m.episode != *i) {
            return Err(format!("episode {i} is numbered {}", m.episode));
        }
        let seeds = Suite::public(&self.env_id, n).seeds;
        for k in 0..recheck.min(n) {
            let i = k * n / recheck.min(n);
            let mut again = run(&spec, &builtin, &seeds[i..=i])?.remove(0);
            again.episode = i;
            if again != self.episodes[i] {
                return Err(format!(
                    "{} {} episode {i}: re-run here it scores differently ({:?} vs {:?})",
                    self.env_id, self.controller, again, self.episodes[i]
                ));
            }
        }
        Ok((spec, builtin))
    }
}

/// The registered spec of `env_id`, or of its envelope point (`base`, `<axis>=<magnitude>`).
fn spec_of(env_id: &str, envelope: Option<&str>) -> Result<EnvSpec, String> {
    let spec = make_spec(env_id).map_err(|e| e.to_string())?;
    match envelope {
        None => Ok(spec),
        Some(_) if id_parts(env_id).is_none_or(|p| p.tier.is_some()) => {
            Err(format!("{env_id} is a tier: envelopes vary base ids"))
        }
        Some(point) => spec_at(&spec, point),
    }
}

fn run(spec: &EnvSpec, builtin: &Builtin, seeds: &[u64]) -> Result<Vec<EpisodeMetrics>, String> {
    let results = evaluate(spec, seeds, &|| builtin.controller(), false, false, &|| {}).map_err(|e| e.to_string())?;
    Ok(results.into_iter().map(|(m, _)| m).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_computed_run_verifies_and_a_tampered_one_does_not() {
        let run = RunResults::compute("ThreePoints-FreeCamera-v1", "s_sp", 4, None).unwrap();
        assert_eq!(run.episodes.len(), 4);
        assert!(run.episodes.iter().all(|m| m.success));
        let (spec, builtin) = run.verify(4).unwrap();
        assert_eq!(
            (spec.id.as_str(), builtin.id().as_str()),
            ("ThreePoints-FreeCamera-v1", "s_sp")
        );

        let mut steps = run.clone();
        steps.episodes[2].steps -= 1;
        assert!(steps.verify(4).unwrap_err().contains("episode 2"));
        let mut hash = run.clone();
        hash.spec_hash = "0000000000000000".into();
        assert!(hash.verify(1).unwrap_err().contains("another build"));
        let mut order = run.clone();
        order.episodes.swap(0, 1);
        assert!(order.verify(0).unwrap_err().contains("numbered"));
        let mut name = run.clone();
        name.controller = "s_sp/current".into();
        assert!(name.verify(0).unwrap_err().contains("own name"));
        assert!(RunResults::compute("ThreePoints-FreeCamera-v1", "s_sp", 0, None).is_err());
        // At an envelope point: its own spec, checked as such; a point moved is another spec.
        let late = RunResults::compute("ThreePoints-FreeCamera-v2", "s_pp/lambda=32", 3, Some("latency=1")).unwrap();
        assert_ne!(
            late.spec_hash,
            RunResults::compute("ThreePoints-FreeCamera-v2", "s_pp/lambda=32", 3, None)
                .unwrap()
                .spec_hash
        );
        late.verify(3).unwrap();
        let mut moved = late.clone();
        moved.envelope = Some("latency=2".into());
        assert!(moved.verify(1).unwrap_err().contains("another build"));
        assert!(RunResults::compute("ThreePoints-FreeCamera-Wide-v2", "s_sp", 1, Some("base")).is_err());
        assert!(RunResults::compute("ThreePoints-FreeCamera-v1", "no-such-law", 1, None).is_err());
    }
}
