//! One episode of a controller on an env: the trace and the summary `servoarena run` prints.

use super::controller::{Controller, Task};
use crate::episode::{Env, EnvError, Info, Observation, Reason, ResetOptions, Step};
use serde::Serialize;

/// One step of the trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceStep {
    pub k: usize,
    pub action: Vec<f64>,
    pub reward: f64,
    pub e2: f64,
    pub s: Vec<f64>,
    pub q: Vec<f64>,
    #[serde(serialize_with = "crate::scenario::hex")]
    pub state_hash: u64,
}

/// How an episode went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeSummary {
    pub env: String,
    #[serde(serialize_with = "crate::scenario::hex")]
    pub spec_hash: u64,
    pub controller: String,
    pub seed: u64,
    pub steps: usize,
    #[serde(rename = "return")]
    pub episode_return: f64,
    pub reason: Option<Reason>,
    pub is_success: bool,
    pub final_e2: f64,
    /// Set when the controller failed to produce an action (the episode stops there).
    pub controller_error: Option<String>,
    #[serde(serialize_with = "crate::scenario::hex")]
    pub state_hash: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeRun {
    pub trace: Vec<TraceStep>,
    pub summary: EpisodeSummary,
}

/// What `drive` reports as the episode goes.
pub enum Event<'a> {
    /// After the reset, before the first action.
    Reset(&'a Observation, &'a Info),
    /// After each step: the action the controller gave and what the env made of it.
    Step(&'a [f64], &'a Step),
}

/// How a driven episode ended.
pub struct EpisodeEnd {
    pub info: Info,
    pub episode_return: f64,
    /// Set when the controller failed to produce an action (the episode stops there).
    pub controller_error: Option<String>,
}

/// Runs `controller` on `env` from `reset(seed, options)` to the end of the episode, telling `on`
/// about the reset and every step: the one episode loop behind traces, `run`, evaluation suites
/// and the config runs of `simulate`. It stops early where the controller gives no action.
pub fn drive(
    env: &mut Env,
    controller: &mut dyn Controller,
    seed: u64,
    options: &ResetOptions,
    mut on: impl FnMut(&Env, Event),
) -> Result<EpisodeEnd, EnvError> {
    let (mut obs, mut info) = env.reset(Some(seed), options)?;
    on(env, Event::Reset(&obs, &info));
    let bounds = env.action_bounds();
    let task = Task::of(env, &bounds).expect("reset gives an episode");
    let mut controller_error = controller.reset(&task).err();
    let mut ret = 0.0;
    while controller_error.is_none() {
        let action = match controller.act(&obs) {
            Ok(a) => a,
            Err(e) => {
                controller_error = Some(e);
                break;
            }
        };
        let step = env.step(&action)?;
        ret += step.reward;
        on(env, Event::Step(&action, &step));
        let over = step.terminated || step.truncated;
        (obs, info) = (step.obs, step.info);
        if over {
            break;
        }
    }
    Ok(EpisodeEnd {
        info,
        episode_return: ret,
        controller_error,
    })
}

/// Runs `controller` on `env` from `reset(seed)` to the end of the episode, with its trace.
pub fn run_episode(env: &mut Env, controller: &mut dyn Controller, seed: u64) -> Result<EpisodeRun, EnvError> {
    let mut trace = Vec::new();
    let driven = drive(env, controller, seed, &ResetOptions::default(), |_, event| {
        if let Event::Step(action, step) = event {
            trace.push(TraceStep {
                k: step.info.step,
                action: action.to_vec(),
                reward: step.reward,
                e2: step.info.e2,
                s: step.obs.s.clone(),
                q: step.obs.q.clone(),
                state_hash: step.info.state_hash,
            });
        }
    })?;
    let info = driven.info;
    let summary = EpisodeSummary {
        env: env.spec().id.clone(),
        spec_hash: env.spec_hash(),
        controller: controller.name(),
        seed,
        steps: info.step,
        episode_return: driven.episode_return,
        is_success: info.is_success,
        reason: info.reason,
        final_e2: info.e2,
        controller_error: driven.controller_error,
        state_hash: info.state_hash,
    };
    Ok(EpisodeRun { trace, summary })
}
