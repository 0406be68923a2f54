//! A suite driven by a client, one action at a time: the server picks each episode's seed and
//! keeps the score, the client only acts. The same `Recorder` scores it as the built-in runner.
//! An envelope evaluation runs the suite at every point of its axes, one point after another.

use super::envelope::{point_key, points_of};
use super::metrics::Recorder;
use super::runner::ScoredEpisode;
use super::suite::Suite;
use crate::{
    episode::{Env, EnvError, Info, Observation, ResetOptions, Step},
    scenario::{Axis, EnvSpec},
};

/// Why an evaluation refused a call (its state is unchanged).
#[derive(Debug, thiserror::Error)]
pub enum EvaluationError {
    #[error("episode {0} is still running: step it to its end before the next reset")]
    EpisodeRunning(usize),
    #[error("no episode is running: reset to start the next one")]
    NoEpisode,
    #[error("every episode of the suite has been run")]
    Complete,
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// One spec the suite runs on: the env id's own (a plain evaluation's one leg), or one point of a
/// robustness envelope.
struct Leg {
    /// The envelope point (`point_key`), or None.
    point: Option<String>,
    env: Env,
}

pub struct Evaluation {
    /// The suite runs on each leg in turn, every seed on one before the next.
    legs: Vec<Leg>,
    suite: Suite,
    recorder: Option<Recorder>,
    /// Every finished episode, leg after leg.
    results: Vec<ScoredEpisode>,
}

impl Evaluation {
    pub fn new(spec: EnvSpec, suite: Suite) -> Result<Self, EnvError> {
        Self::of(vec![(None, spec)], suite)
    }

    /// The suite at every point of `axes` of `base`'s envelope, in `points_of`'s order: what
    /// `servoarena envelope` runs in-process.
    pub fn envelope(base: &EnvSpec, axes: &[Axis], suite: Suite) -> Result<Self, EnvError> {
        let legs = points_of(axes)
            .iter()
            .map(|p| Ok((Some(point_key(p)), p.apply(base)?)))
            .collect::<Result<_, EnvError>>()?;
        Self::of(legs, suite)
    }

    fn of(legs: Vec<(Option<String>, EnvSpec)>, suite: Suite) -> Result<Self, EnvError> {
        Ok(Self {
            legs: legs
                .into_iter()
                .map(|(point, spec)| {
                    Ok(Leg {
                        point,
                        env: Env::new(spec)?,
                    })
                })
                .collect::<Result<_, EnvError>>()?,
            suite,
            recorder: None,
            results: Vec::new(),
        })
    }

    /// The leg of the next or running episode (the last one once complete).
    fn leg_index(&self) -> usize {
        (self.results.len() / self.suite.seeds.len().max(1)).min(self.legs.len() - 1)
    }

    fn leg(&self) -> &Leg {
        &self.legs[self.leg_index()]
    }

    /// Starts the next episode on its seed: (obs, info, its index over the whole evaluation).
    pub fn reset(&mut self) -> Result<(Observation, Info, usize), EvaluationError> {
        let i = self.results.len();
        if self.recorder.is_some() {
            return Err(EvaluationError::EpisodeRunning(i));
        }
        if self.is_complete() {
            return Err(EvaluationError::Complete);
        }
        let n = self.suite.seeds.len();
        let leg = self.leg_index();
        let env = &mut self.legs[leg].env;
        let (obs, info) = env.reset(Some(self.suite.seeds[i % n]), &ResetOptions::default())?;
        // Each leg's episodes are numbered as a suite's: 0 to n - 1.
        self.recorder = Some(Recorder::start(env, &info, i % n, true));
        Ok((obs, info, i))
    }

    /// Steps the running episode; when it ends, its metrics join the results.
    pub fn step(&mut self, action: &[f64]) -> Result<Step, EvaluationError> {
        let leg = self.leg_index();
        let recorder = self.recorder.as_mut().ok_or(EvaluationError::NoEpisode)?;
        let env = &mut self.legs[leg].env;
        let step = env.step(action)?;
        recorder.record(env, action, &step);
        if step.terminated || step.truncated {
            let r = self.recorder.take().expect("checked above");
            self.results.push(r.finish(env, None));
        }
        Ok(step)
    }

    /// The env of the next or running episode.
    pub fn env(&self) -> &Env {
        &self.leg().env
    }

    /// The envelope point of the next or running episode (None on a plain evaluation).
    pub fn point(&self) -> Option<&str> {
        self.leg().point.as_deref()
    }

    /// An envelope's points in the order they run (None on a plain evaluation).
    pub fn points(&self) -> Option<Vec<String>> {
        self.legs.iter().map(|l| l.point.clone()).collect()
    }

    pub fn suite(&self) -> &Suite {
        &self.suite
    }

    /// Episodes over every leg.
    pub fn episodes(&self) -> usize {
        self.legs.len() * self.suite.seeds.len()
    }

    /// The seed of episode `i` (over every leg).
    pub fn seed(&self, i: usize) -> u64 {
        self.suite.seeds[i % self.suite.seeds.len()]
    }

    /// The running episode's index, if one runs.
    pub fn running(&self) -> Option<usize> {
        self.recorder.as_ref().map(|_| self.results.len())
    }

    /// Finished episodes with their actions, in order, leg after leg.
    pub fn results(&self) -> &[ScoredEpisode] {
        &self.results
    }

    /// Each leg's point, spec hash and episodes, once complete: what is stored as runs.
    pub fn runs(&self) -> Vec<(Option<&str>, u64, &[ScoredEpisode])> {
        let n = self.suite.seeds.len();
        self.legs
            .iter()
            .zip(self.results.chunks(n.max(1)))
            .map(|(leg, r)| (leg.point.as_deref(), leg.env.spec_hash(), r))
            .collect()
    }

    pub fn is_complete(&self) -> bool {
        self.results.len() == self.episodes()
    }
}
