//! Runs a config's law on the FreeCamera, iteration by iteration.

use super::config::{ConfigError, ServoConfig, depths};
use crate::camera::{Camera, View};
use crate::geometry::{Pose, PoseVector, theta_u};
use crate::law::{Interaction, LawOutput, ServoLaw, condition_number};
use crate::plant::ArmConfig;
use crate::plant::FreeCamera;
use crate::target::Target;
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

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", content = "detail", rename_all = "snake_case")]
pub enum Outcome {
    Converged,
    MaxIterations,
    TargetLost(String),
    LawFailed(String),
    Diverged,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub name: String,
    pub feature: String,
    pub outcome: Outcome,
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

/// A config's law closed around the FreeCamera: one `step` is one iteration of the loop (image,
/// features, law, integration). `simulate` records it; `servoarena bench` times it.
pub struct ServoLoop {
    law: ServoLaw,
    target: Target,
    truth: Camera,
    believed: Camera,
    w_t_o: Pose,
    pub camera: FreeCamera,
}

impl ServoLoop {
    pub fn new(config: &ServoConfig) -> Result<Self, ConfigError> {
        let target = config.target();
        let law = config.law(&target)?;
        Ok(Self {
            law,
            target,
            truth: config.camera,
            believed: config.believed_camera(),
            // World frame = desired camera frame.
            w_t_o: config.desired_pose(),
            camera: FreeCamera::new(config.initial.to_pose(), config.dt),
        })
    }

    /// The law's output at the current pose, without moving.
    pub fn observe(&self) -> Result<LawOutput, Outcome> {
        let c_t_o = self.camera.object_in_camera(&self.w_t_o);
        let view = View::capture(&self.truth, &self.believed, &c_t_o, &self.target)
            .map_err(|e| Outcome::TargetLost(e.to_string()))?;
        self.law
            .command(&view, &depths(&self.target, &c_t_o))
            .map_err(|e| Outcome::LawFailed(e.to_string()))
    }

    /// Observes, then applies the command for one period.
    pub fn step(&mut self) -> Result<LawOutput, Outcome> {
        let out = self.observe()?;
        self.camera.step(&out.v);
        Ok(out)
    }

    /// Pixel coordinates of the target's points that the true camera can project.
    fn pixels(&self) -> Vec<[f64; 2]> {
        let c_t_o = self.camera.object_in_camera(&self.w_t_o);
        let mut out: Vec<[f64; 2]> = self
            .target
            .points
            .iter()
            .filter_map(|p| self.truth.project(&(c_t_o * Point3::from(*p)).coords))
            .map(|m| {
                let px = self.truth.to_pixel(&m);
                [px.x, px.y]
            })
            .collect();
        // The centre of gravity of the ball's image (T-RO 2009 Fig. 14(c) plots its track).
        if let Some(b) = self.target.ball {
            let o = (c_t_o * Point3::from(b.centre)).coords;
            if let Ok(m) = self.truth.sphere_moments(&o, b.radius) {
                let px = m.to_pixel(&self.truth);
                out.push([px.gx, px.gy]);
            }
        }
        out
    }
}

/// Runs the config's law from its initial pose until convergence, loss of the target, failure of
/// the law, divergence or the iteration cap: on the free-flying camera, or on the arm when the
/// config has one.
pub fn simulate(config: &ServoConfig) -> Result<Run, ConfigError> {
    if let Some(arm) = &config.arm {
        return simulate_on_arm(config, arm);
    }
    let mut servo = ServoLoop::new(config)?;
    let mut iterations = Vec::new();
    let mut path_length = 0.0;
    let outcome = loop {
        let k = iterations.len();
        let out = match servo.observe() {
            Ok(o) => o,
            Err(outcome) => break outcome,
        };
        let e2 = out.error.norm_squared();
        iterations.push(Iteration::of(k, &out, &servo.camera.w_t_c, servo.pixels()));
        if !e2.is_finite() || e2 > 1e12 {
            break Outcome::Diverged;
        }
        if e2 < config.threshold {
            break Outcome::Converged;
        }
        if k + 1 >= config.max_iterations {
            break Outcome::MaxIterations;
        }
        let before = servo.camera.w_t_c.translation.vector;
        servo.camera.step(&out.v);
        path_length += (servo.camera.w_t_c.translation.vector - before).norm();
    };
    let summary = summarize(
        config,
        servo.law.feature.name(),
        outcome,
        &iterations,
        path_length,
        &servo.camera.w_t_c,
    );
    Ok(Run { iterations, summary })
}

/// The summary of a run that ended with `outcome` at c*Tc = `end`.
fn summarize(
    config: &ServoConfig,
    feature: &str,
    outcome: Outcome,
    iterations: &[Iteration],
    path_length: f64,
    end: &Pose,
) -> Summary {
    let first = iterations.first();
    let speed = |v: &[f64; 6]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    Summary {
        name: config.name.clone(),
        feature: feature.to_string(),
        outcome,
        iterations: iterations.len().saturating_sub(1),
        final_e2: iterations.last().map_or(f64::NAN, |i| i.e2),
        final_translation_error: end.translation.vector.norm(),
        final_rotation_error: theta_u(&end.rotation).norm(),
        path_length,
        initial_cond_l: first.map_or(f64::NAN, |i| i.cond_l),
        initial_cond_lv: first.and_then(|i| i.cond_lv),
        max_translation_speed: iterations.iter().map(|i| speed(&i.v)).fold(0.0, f64::max),
    }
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
    let view = View::capture(&config.camera, &config.believed_camera(), &c_t_o, &target)?;
    let z = depths(&target, &c_t_o);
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

/// The config's law on the Rapier arm, through the env's episode code: the target is placed at
/// c*To from the arm's home camera (the desired pose), the camera is driven to c*Tc by IK, and
/// each iteration sends the law's camera twist, which the arm maps to joint velocities (damped
/// least squares) under its joint limits. Iterations are recorded as on the free camera, with
/// c*Tc read from the arm.
fn simulate_on_arm(config: &ServoConfig, arm: &ArmConfig) -> Result<Run, ConfigError> {
    let invalid = |e: super::EnvError| ConfigError::Invalid(e.to_string());
    let mut spec = super::make_spec("ThreePoints-Arm-v1").expect("a registered id");
    spec.id = format!("{}-on-the-arm", config.name);
    spec.target = config.target.clone();
    spec.plant = super::PlantSpec::Arm(Box::new(ArmConfig {
        control_period: config.dt,
        ..arm.clone()
    }));
    spec.camera = config.camera;
    spec.calibration_error = config.calibration_error;
    spec.feature = config.feature.clone();
    spec.desired = config.desired;
    spec.threshold = config.threshold;
    spec.max_steps = config.max_iterations;
    spec.max_range = spec
        .max_range
        .max(2.0 * config.desired.to_pose().translation.vector.norm());
    let mut env = super::Env::new(spec).map_err(invalid)?;
    let target = config.target();
    let law = config.law(&target)?;
    let options = super::ResetOptions {
        initial: Some(config.initial),
        ..Default::default()
    };
    let (mut obs, _) = env.reset(Some(0), &options).map_err(invalid)?;
    let desired = env.desired_camera_pose();
    let c_star_t_c = |env: &super::Env| desired.inverse() * env.camera_pose().expect("an episode runs");
    let mut iterations = Vec::new();
    let mut path_length = 0.0;
    let outcome = loop {
        let k = iterations.len();
        let out = match law.command(&obs.view, &obs.depths) {
            Ok(o) => o,
            Err(e) => break Outcome::LawFailed(e.to_string()),
        };
        let e2 = out.error.norm_squared();
        let pose = c_star_t_c(&env);
        let pixels = obs
            .view
            .points
            .iter()
            .map(|m| obs.view.camera.to_pixel(m).into())
            .collect();
        iterations.push(Iteration::of(k, &out, &pose, pixels));
        if e2 < config.threshold {
            break Outcome::Converged;
        }
        let step = env.step(out.v.as_slice()).map_err(invalid)?;
        path_length += (c_star_t_c(&env).translation.vector - pose.translation.vector).norm();
        obs = step.obs;
        match step.info.reason {
            Some(super::Reason::TargetLost(why)) => break Outcome::TargetLost(why),
            Some(super::Reason::Collision(with)) => break Outcome::LawFailed(format!("the arm hit {with}")),
            Some(super::Reason::Singular) => break Outcome::LawFailed("the arm's Jacobian is singular".into()),
            Some(super::Reason::TimeLimit) => break Outcome::MaxIterations,
            // Success on the env's side is the same test as ours, made at the next iteration.
            Some(super::Reason::Success) | None => {}
        }
    };
    let end = c_star_t_c(&env);
    let summary = summarize(config, law.feature.name(), outcome, &iterations, path_length, &end);
    Ok(Run { iterations, summary })
}
