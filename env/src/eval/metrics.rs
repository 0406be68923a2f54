//! What one episode scored. One `Recorder` follows every scored episode, whoever acts: the
//! built-in runner and the server's evaluation sessions feed it the same events.

use crate::episode::{Env, Info, Reason, SettleReport, Step};
use crate::geometry::{Pose, rotation_angle};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Per-episode metrics (docs/eval.md defines each one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct EpisodeMetrics {
    /// Index of the episode in its suite.
    pub episode: usize,
    pub success: bool,
    /// The reason code the episode ended with (`success`, `target_lost`, ...); null when the
    /// controller failed first.
    pub reason: Option<String>,
    /// Steps taken (steps to converge when `success`).
    pub steps: usize,
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// ||s - s*|| of the spec's feature at the end.
    pub final_feature_error: f64,
    /// ||c*t_c|| (m) at the end: how far the camera is from the desired pose.
    pub final_translation_error: f64,
    /// The angle of c*R_c (rad) at the end.
    pub final_rotation_error: f64,
    /// The length of the camera's path in the world (m).
    pub path_length: f64,
    /// Steps on which a joint position limit cut the command (arm).
    pub joint_limit_steps: usize,
    pub target_lost: bool,
    pub collision: bool,
    /// The largest cond(L) of the spec's feature along the episode (null where L was singular).
    pub max_cond_l: Option<f64>,
    /// The largest cond(J) of the arm's camera Jacobian (null for a free camera).
    pub max_cond_j: Option<f64>,
    /// Set when the controller failed to produce an action.
    pub controller_error: Option<String>,
    /// v2: how the true pose settled (stabilization time, steady-state error, overshoot), as the
    /// env reported it at the episode's end; absent at v1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle: Option<SettleReport>,
}

/// Follows one episode from its reset.
pub struct Recorder {
    episode: usize,
    desired: Pose,
    last_position: Vector3<f64>,
    path_length: f64,
    steps: usize,
    episode_return: f64,
    joint_limit_steps: usize,
    max_cond_l: f64,
    max_cond_j: Option<f64>,
    actions: Vec<f64>,
    keep_actions: bool,
    reason: Option<Reason>,
    e2: f64,
    settle: Option<SettleReport>,
}

impl Recorder {
    /// Starts on `env` right after the reset that gave `info`; `keep_actions` records the
    /// actions for replay.
    pub fn start(env: &Env, info: &Info, episode: usize, keep_actions: bool) -> Self {
        let pose = env.camera_pose().expect("an episode was reset");
        Self {
            episode,
            desired: env.desired_camera_pose(),
            last_position: pose.translation.vector,
            path_length: 0.0,
            steps: 0,
            episode_return: 0.0,
            joint_limit_steps: 0,
            max_cond_l: cond_of(env),
            max_cond_j: None,
            actions: Vec::new(),
            keep_actions,
            reason: None,
            e2: info.e2,
            settle: None,
        }
    }

    /// One step of the episode, right after `env.step(action)` gave `step`.
    pub fn record(&mut self, env: &Env, action: &[f64], step: &Step) {
        let position = env.camera_pose().expect("an episode runs").translation.vector;
        self.path_length += (position - self.last_position).norm();
        self.last_position = position;
        self.steps = step.info.step;
        self.episode_return += step.reward;
        if let Some(arm) = &step.info.arm {
            self.joint_limit_steps += arm.joint_limits.iter().any(|&b| b) as usize;
            let c = if arm.cond_j.is_nan() { f64::INFINITY } else { arm.cond_j };
            self.max_cond_j = Some(self.max_cond_j.map_or(c, |m| m.max(c)));
        }
        self.max_cond_l = self.max_cond_l.max(cond_of(env));
        if self.keep_actions {
            self.actions.extend_from_slice(action);
        }
        (self.reason, self.e2) = (step.info.reason.clone(), step.info.e2);
        self.settle.clone_from(&step.info.settle);
    }

    /// The metrics, with the actions when they were kept. `env` is still at the episode's end.
    pub fn finish(self, env: &Env, controller_error: Option<String>) -> (EpisodeMetrics, Vec<f64>) {
        let pose = env.camera_pose().expect("an episode was reset");
        let c_star_t_c = self.desired.inverse() * pose;
        let reason = self.reason;
        let finite = |x: f64| x.is_finite().then_some(x);
        let metrics = EpisodeMetrics {
            episode: self.episode,
            success: reason == Some(Reason::Success),
            target_lost: matches!(reason, Some(Reason::TargetLost(_))),
            collision: matches!(reason, Some(Reason::Collision(_))),
            reason: reason.as_ref().map(|r| r.code().to_string()),
            steps: self.steps,
            episode_return: self.episode_return,
            final_feature_error: self.e2.sqrt(),
            final_translation_error: c_star_t_c.translation.vector.norm(),
            final_rotation_error: rotation_angle(&c_star_t_c.rotation),
            path_length: self.path_length,
            joint_limit_steps: self.joint_limit_steps,
            max_cond_l: finite(self.max_cond_l),
            max_cond_j: self.max_cond_j.and_then(finite),
            controller_error,
            settle: self.settle,
        };
        (metrics, self.actions)
    }
}

/// cond(L) at the env's last observation; infinite where the feature cannot be computed.
fn cond_of(env: &Env) -> f64 {
    env.interaction_condition().unwrap_or(f64::INFINITY)
}
