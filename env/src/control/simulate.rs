//! A config's case run as an episode of its env (`ServoConfig::spec`) under its law, through the
//! one episode loop (`drive`), recorded iteration by iteration; and the first commands of a case.

use super::controller::{Controller, LawController, Task};
use super::run::drive;
use crate::episode::{Env, EnvError, Observation, Reason, ResetOptions};
use crate::geometry::{Pose, PoseVector, theta_u};
use crate::law::{Interaction, LawOutput, condition_number};
use crate::scenario::{ConfigError, ServoConfig};
use nalgebra::DMatrix;
use nalgebra::Point3;
use serde::Serialize;

/// One iteration of the loop, as `simulate` prints it (one JSON line each).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Iteration {
    pub k: usize,
    pub s: Vec<f64>,
    pub e: Vec<f64>,
    pub e2: f64,
    /// The command applied (after saturation), (v, w) in the camera frame.
    pub v: [f64; 6],
    pub saturation: f64,
    pub lambda: f64,
    pub cond_l: f64,
    /// cond(L_v) of the translation block, for lower block-triangular sets (s_sp).
    pub cond_lv: Option<f64>,
    /// c*Tc before the command is applied.
    pub pose: PoseVector,
    /// Pixel coordinates of the target's points, then of the centre of gravity of the ball's image
    /// when the target has a ball (image trajectories).
    pub pixels: Vec<[f64; 2]>,
}

impl Iteration {
    /// The iteration `k` of a law whose output at c*Tc = `pose` was `out`.
    fn of(k: usize, out: &LawOutput, pose: &Pose, pixels: Vec<[f64; 2]>) -> Self {
        Self {
            k,
            s: out.s.iter().copied().collect(),
            e: out.error.iter().copied().collect(),
            e2: out.error.norm_squared(),
            v: out.v.into(),
            saturation: out.saturation,
            lambda: out.lambda,
            cond_l: condition_number(&out.l),
            cond_lv: cond_lv(&out.l),
            pose: PoseVector::from_pose(pose),
            pixels,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub name: String,
    pub feature: String,
    /// How the run ended: `success` when the law's own ||e||^2 fell below the threshold,
    /// `time_limit` at the iteration cap, or the env's reason (`target_lost`, and on the arm
    /// `collision` and `singular`). None when the law failed (`law_error`).
    pub reason: Option<Reason>,
    /// Why the law gave no command: it could not be computed, or it diverged.
    pub law_error: Option<String>,
    /// Iterations run; for a converged run, the index at which ||e||^2 fell below the threshold.
    pub iterations: usize,
    pub final_e2: f64,
    /// |c*t_c| at the end (m).
    pub final_translation_error: f64,
    /// Angle of c*R_c at the end (rad).
    pub final_rotation_error: f64,
    /// Length of the path of the camera centre (m).
    pub path_length: f64,
    pub initial_cond_l: f64,
    pub initial_cond_lv: Option<f64>,
    /// The largest |v| over the run (m/s): zero for the rotation-only cases of s_sp.
    pub max_translation_speed: f64,
}

impl Summary {
    pub fn converged(&self) -> bool {
        self.reason == Some(Reason::Success)
    }

    /// How the run ended, in a word: the reason's code, or `law_failed`.
    pub fn ending(&self) -> &'static str {
        self.reason.as_ref().map_or("law_failed", Reason::code)
    }

    /// Whether the camera ran off: the iteration cap, or a law that diverged.
    pub fn ran_away(&self) -> bool {
        self.reason == Some(Reason::TimeLimit) || self.law_error.as_deref() == Some(DIVERGED)
    }
}

/// The law error of a run whose ||e||^2 passed 1e12 or stopped being a number.
pub const DIVERGED: &str = "the law diverged";

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    pub iterations: Vec<Iteration>,
    pub summary: Summary,
}

/// cond(L_v) when L = [[L_v, 0], [.., ..]] is 6 x 6 with a zero upper-right block.
fn cond_lv(l: &DMatrix<f64>) -> Option<f64> {
    (l.nrows() == 6 && l.view((0, 3), (3, 3)).iter().all(|x| *x == 0.0))
        .then(|| condition_number(&l.view((0, 0), (3, 3)).into_owned()))
}

/// Where a recorded law stopped the run by declining to act.
enum Stop {
    Converged,
    Diverged,
    Failed(String),
}

/// The config's law, keeping every output: the papers' runs end when the law's own error (read
/// with its own depth and radius estimates) is below the threshold, which only the law knows.
struct Recorded {
    law: LawController,
    threshold: f64,
    outputs: Vec<LawOutput>,
    stop: Option<Stop>,
}

impl Controller for Recorded {
    fn name(&self) -> String {
        self.law.name()
    }

    fn reset(&mut self, task: &Task) -> Result<(), String> {
        self.law.reset(task)
    }

    fn act(&mut self, obs: &Observation) -> Result<Vec<f64>, String> {
        let out = self
            .law
            .output(obs)
            .inspect_err(|e| self.stop = Some(Stop::Failed(e.clone())))?;
        let (e2, v) = (out.error.norm_squared(), out.v.iter().copied().collect());
        self.outputs.push(out);
        self.stop = if !e2.is_finite() || e2 > 1e12 {
            Some(Stop::Diverged)
        } else if e2 < self.threshold {
            Some(Stop::Converged)
        } else {
            return Ok(v);
        };
        Err("the run is over".into())
    }
}

/// c*Tc now.
fn camera_in_desired(env: &Env) -> Pose {
    env.desired_camera_pose().inverse() * env.camera_pose().expect("an episode runs")
}

/// Pixel coordinates of the target's points that the true camera can project, then the centre
/// of gravity of the ball's image (T-RO 2009 Fig. 14(c) plots its track).
fn pixels(env: &Env) -> Vec<[f64; 2]> {
    let (truth, target) = (&env.spec().camera, env.target());
    let c_t_o = env.camera_pose().expect("an episode runs").inverse() * env.target_pose().expect("an episode runs");
    let mut out: Vec<[f64; 2]> = target
        .points
        .iter()
        .filter_map(|p| truth.project(&(c_t_o * Point3::from(*p)).coords))
        .map(|m| truth.to_pixel(&m).into())
        .collect();
    if let Some(b) = target.ball {
        let o = (c_t_o * Point3::from(b.centre)).coords;
        if let Ok(m) = truth.sphere_moments(&o, b.radius) {
            let px = m.to_pixel(truth);
            out.push([px.gx, px.gy]);
        }
    }
    out
}

/// Runs the config's law from its initial pose until convergence, loss of the target, failure or
/// divergence of the law, or the iteration cap: on the free-flying camera, or on the arm when the
/// config has one (the camera driven to c*Tc by IK, the law's twists mapped to joint velocities).
pub fn simulate(config: &ServoConfig) -> Result<Run, ConfigError> {
    let invalid = |e: EnvError| ConfigError::Invalid(e.to_string());
    // A law that cannot be built at the desired view is refused as `first_commands` refuses it.
    let feature = config.law(&config.target())?.feature.name().to_string();
    let mut env = Env::new(config.spec()).map_err(invalid)?;
    let mut law = Recorded {
        law: LawController::new(config.feature.clone(), config.law.clone()),
        threshold: config.threshold,
        outputs: Vec::new(),
        stop: None,
    };
    let options = ResetOptions {
        initial: Some(config.initial),
        ..Default::default()
    };
    let (mut poses, mut images) = (Vec::new(), Vec::new());
    let driven = drive(&mut env, &mut law, 0, &options, |env, _| {
        poses.push(camera_in_desired(env));
        images.push(pixels(env));
    });
    let mut reason = match driven {
        Ok(d) => d.info.reason,
        // A start where the target is not in view.
        Err(EnvError::BadOptions(why)) => Some(Reason::TargetLost(why)),
        Err(e) => return Err(invalid(e)),
    };
    // At the iteration cap the law has not yet seen the last image.
    if reason == Some(Reason::TimeLimit) {
        let last = env.last_observation().expect("an episode ran").clone();
        // It may converge, diverge or fail there (`stop`); otherwise the cap stands.
        let _ = law.act(&last);
    }
    let law_error = match law.stop {
        Some(Stop::Converged) => {
            reason = Some(Reason::Success);
            None
        }
        Some(Stop::Diverged) => Some(DIVERGED.to_string()),
        Some(Stop::Failed(why)) => Some(why),
        None => None,
    };
    if law_error.is_some() {
        reason = None;
    }
    let iterations: Vec<Iteration> = law
        .outputs
        .iter()
        .zip(poses.iter().zip(images))
        .enumerate()
        .map(|(k, (out, (pose, px)))| Iteration::of(k, out, pose, px))
        .collect();
    let path_length = poses
        .windows(2)
        .map(|w| (w[1].translation.vector - w[0].translation.vector).norm())
        .sum();
    let end = poses.last().copied().unwrap_or_else(|| config.initial.to_pose());
    let first = iterations.first();
    let speed = |v: &[f64; 6]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let summary = Summary {
        name: config.name.clone(),
        feature,
        reason,
        law_error,
        iterations: iterations.len().saturating_sub(1),
        final_e2: iterations.last().map_or(f64::NAN, |i| i.e2),
        final_translation_error: end.translation.vector.norm(),
        final_rotation_error: theta_u(&end.rotation).norm(),
        path_length,
        initial_cond_l: first.map_or(f64::NAN, |i| i.cond_l),
        initial_cond_lv: first.and_then(|i| i.cond_lv),
        max_translation_speed: iterations.iter().map(|i| speed(&i.v)).fold(0.0, f64::max),
    };
    Ok(Run { iterations, summary })
}

/// The first command at the initial pose under each interaction choice.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Commands {
    pub current: [f64; 6],
    pub desired: [f64; 6],
    pub mean: [f64; 6],
}

/// What `servoarena features` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FirstCommands {
    pub feature: String,
    pub s: Vec<f64>,
    pub s_star: Vec<f64>,
    pub e: Vec<f64>,
    /// L at the initial pose (rows).
    pub l: Vec<Vec<f64>>,
    /// L* at the desired pose (rows).
    pub l_star: Vec<Vec<f64>>,
    pub cond_l: f64,
    pub cond_lv: Option<f64>,
    pub commands: Commands,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// s, s*, e, L and the first command under CURRENT, DESIRED and MEAN at the initial pose.
pub fn first_commands(config: &ServoConfig) -> Result<FirstCommands, ConfigError> {
    let target = config.target();
    let law = config.law(&target)?;
    let c_t_o = config.initial_pose();
    let view = crate::camera::View::capture(&config.camera, &config.believed_camera(), &c_t_o, &target)?;
    let z = target.depths(&c_t_o);
    let at = |i| law.command_with(&view, &z, i).map_err(ConfigError::Law);
    let (cur, des, mean) = (
        at(Interaction::Current)?,
        at(Interaction::Desired)?,
        at(Interaction::Mean)?,
    );
    Ok(FirstCommands {
        feature: law.feature.name().to_string(),
        s: cur.s.iter().copied().collect(),
        s_star: law.desired().s.iter().copied().collect(),
        e: cur.error.iter().copied().collect(),
        cond_l: condition_number(&cur.l),
        cond_lv: cond_lv(&cur.l),
        l: rows(&cur.l),
        l_star: rows(&law.desired().l),
        commands: Commands {
            current: cur.v.into(),
            desired: des.v.into(),
            mean: mean.v.into(),
        },
    })
}
