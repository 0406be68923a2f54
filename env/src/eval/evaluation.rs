//! A suite driven by a client, one action at a time: the server picks each episode's seed and
//! keeps the score, the client only acts. The same `Recorder` scores it as the built-in runner.

use super::metrics::{EpisodeMetrics, Recorder};
use super::suite::Suite;
use crate::{
    episode::{Env, EnvError, Info, Observation, ResetOptions, Step},
    scenario::EnvSpec,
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

pub struct Evaluation {
    env: Env,
    suite: Suite,
    recorder: Option<Recorder>,
    results: Vec<(EpisodeMetrics, Vec<f64>)>,
}

impl Evaluation {
    pub fn new(spec: EnvSpec, suite: Suite) -> Result<Self, EnvError> {
        Ok(Self {
            env: Env::new(spec)?,
            suite,
            recorder: None,
            results: Vec::new(),
        })
    }

    /// Starts the next episode of the suite on its seed: (obs, info, episode index).
    pub fn reset(&mut self) -> Result<(Observation, Info, usize), EvaluationError> {
        let i = self.results.len();
        if self.recorder.is_some() {
            return Err(EvaluationError::EpisodeRunning(i));
        }
        let seed = *self.suite.seeds.get(i).ok_or(EvaluationError::Complete)?;
        let (obs, info) = self.env.reset(Some(seed), &ResetOptions::default())?;
        self.recorder = Some(Recorder::start(&self.env, &info, i, true));
        Ok((obs, info, i))
    }

    /// Steps the running episode; when it ends, its metrics join the results.
    pub fn step(&mut self, action: &[f64]) -> Result<Step, EvaluationError> {
        let recorder = self.recorder.as_mut().ok_or(EvaluationError::NoEpisode)?;
        let step = self.env.step(action)?;
        recorder.record(&self.env, action, &step);
        if step.terminated || step.truncated {
            let r = self.recorder.take().expect("checked above");
            self.results.push(r.finish(&self.env, None));
        }
        Ok(step)
    }

    pub fn env(&self) -> &Env {
        &self.env
    }

    pub fn suite(&self) -> &Suite {
        &self.suite
    }

    /// The running episode's index, if one runs.
    pub fn running(&self) -> Option<usize> {
        self.recorder.as_ref().map(|_| self.results.len())
    }

    /// Finished episodes with their actions, in suite order.
    pub fn results(&self) -> &[(EpisodeMetrics, Vec<f64>)] {
        &self.results
    }

    pub fn is_complete(&self) -> bool {
        self.results.len() == self.suite.seeds.len()
    }
}
