//! Runs a suite with a controller on this machine's cores, and replays one episode for its plots.

use super::metrics::{EpisodeMetrics, Recorder};
use crate::{
    control::{Controller, Event, Task, drive},
    episode::{Env, EnvError, Observation, ResetOptions},
    scenario::EnvSpec,
};
use rayon::prelude::*;
use serde::Serialize;

/// One scored episode and its actions (empty unless kept).
pub type ScoredEpisode = (EpisodeMetrics, Vec<f64>);

/// A fresh controller for each worker (controllers keep per-episode state).
pub type MakeController<'a> = dyn Fn() -> Box<dyn Controller> + Sync + 'a;

/// Every episode of `suite` on envs of `spec`, in suite order, with the actions when
/// `keep_actions`. Episodes run in parallel over rayon's pool when `parallel` (a remote policy
/// may want them one at a time); `done` is called after each one (a progress bar).
pub fn evaluate(
    spec: &EnvSpec,
    seeds: &[u64],
    make: &MakeController,
    parallel: bool,
    keep_actions: bool,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<(EpisodeMetrics, Vec<f64>)>, EnvError> {
    let mut first = Env::new(spec.clone())?;
    let jobs: Vec<(usize, u64)> = seeds.iter().copied().enumerate().collect();
    let one = |env: &mut Env, controller: &mut Box<dyn Controller>, (i, seed): (usize, u64)| {
        let r = episode(env, controller.as_mut(), seed, i, keep_actions);
        done();
        r
    };
    if !parallel {
        let mut controller = make();
        return jobs.into_iter().map(|j| one(&mut first, &mut controller, j)).collect();
    }
    // Few, long splits: each builds its own env (an arm's loads its URDF) and controller.
    let min_len = jobs.len().div_ceil(2 * rayon::current_num_threads()).max(1);
    jobs.into_par_iter()
        .with_min_len(min_len)
        .map_init(
            || (Env::new(spec.clone()).expect("the spec built an env above"), make()),
            |(env, controller), j| one(env, controller, j),
        )
        .collect()
}

/// One scored episode: the `Recorder` fed by `drive`.
fn episode(
    env: &mut Env,
    controller: &mut dyn Controller,
    seed: u64,
    index: usize,
    keep_actions: bool,
) -> Result<(EpisodeMetrics, Vec<f64>), EnvError> {
    let mut recorder = None;
    let driven = drive(
        env,
        controller,
        seed,
        &ResetOptions::default(),
        |env, event| match event {
            Event::Reset(_, info) => recorder = Some(Recorder::start(env, info, index, keep_actions)),
            Event::Step(action, step) => {
                if let Some(r) = recorder.as_mut() {
                    r.record(env, action, step)
                }
            }
        },
    )?;
    let recorder = recorder.expect("drive reports the reset");
    Ok(recorder.finish(env, driven.controller_error))
}

/// One instant of a replayed episode: what the run page plots.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ReplayStep {
    pub k: usize,
    /// s - s* of the spec's feature (angles wrapped).
    pub error: Vec<f64>,
    pub e2: f64,
    /// The action that led here (empty at k = 0).
    pub action: Vec<f64>,
    /// The camera's position in the desired camera frame, c*t_c (m).
    pub camera: [f64; 3],
}

/// Replays the episode of `seed` with `controller` (a built-in, or `Recorded` actions): the same
/// env code gives the same trajectory, so runs store actions, not traces.
pub fn replay(spec: &EnvSpec, seed: u64, controller: &mut dyn Controller) -> Result<Vec<ReplayStep>, EnvError> {
    let mut env = Env::new(spec.clone())?;
    let mut out = Vec::new();
    let at = |env: &Env, obs: &Observation, e2: f64, k: usize, action: &[f64]| ReplayStep {
        k,
        error: env.error(obs),
        e2,
        action: action.to_vec(),
        camera: env.camera_pose().map_or([f64::NAN; 3], |p| {
            (env.desired_camera_pose().inverse() * p).translation.vector.into()
        }),
    };
    drive(
        &mut env,
        controller,
        seed,
        &ResetOptions::default(),
        |env, event| match event {
            Event::Reset(obs, info) => out.push(at(env, obs, info.e2, 0, &[])),
            Event::Step(action, step) => out.push(at(env, &step.obs, step.info.e2, step.info.step, action)),
        },
    )?;
    Ok(out)
}

/// Plays back stored actions: how an external controller's episode is replayed.
pub struct Recorded {
    actions: Vec<f64>,
    dim: usize,
    next: usize,
}

impl Recorded {
    /// `actions` flattened, one env action after the other.
    pub fn new(actions: Vec<f64>) -> Self {
        Self {
            actions,
            dim: 0,
            next: 0,
        }
    }
}

impl Controller for Recorded {
    fn name(&self) -> String {
        "recorded".into()
    }
    fn reset(&mut self, task: &Task) -> Result<(), String> {
        self.dim = task.action_bounds.len();
        if self.dim == 0 || !self.actions.len().is_multiple_of(self.dim) {
            return Err("the recorded actions do not fit this env's action".into());
        }
        self.next = 0;
        Ok(())
    }
    fn act(&mut self, _: &Observation) -> Result<Vec<f64>, String> {
        let a = self
            .actions
            .get(self.next..self.next + self.dim)
            .ok_or("the recorded actions ended")?
            .to_vec();
        self.next += self.dim;
        Ok(a)
    }
}
