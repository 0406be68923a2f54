//! The JSON config of `servoarena features` and `servoarena simulate`: a papers' case, stated
//! as the papers state it (a law, a desired pose, one initial pose), which runs as an env spec.

use super::spec::{ActionSpec, DepthInfo, EnvSpec, InitialPoses, OutOfBounds, PlantSpec, RewardSpec};
use crate::camera::{Camera, Intrinsics, View};
use crate::features::{Feature, FeatureSet};
use crate::geometry::{Pose, PoseVector};
use crate::law::{LawConfig, LawError, ServoLaw};
use crate::object::{Target, TargetSpec};
use crate::plant::ArmConfig;
use serde::{Deserialize, Serialize};

/// One servoing case: target, camera, feature set, law, and the desired and initial poses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoConfig {
    /// A short name for the case, echoed in the output.
    #[serde(default)]
    pub name: String,
    pub target: TargetSpec,
    /// The true camera (defaults: the papers' perspective camera, 640 x 480).
    #[serde(default)]
    pub camera: Camera,
    /// Relative errors on the intrinsics the controller believes (e.g. px: 0.35 for +35%).
    #[serde(default)]
    pub calibration_error: Option<Intrinsics>,
    pub feature: FeatureSet,
    #[serde(default)]
    pub law: LawConfig,
    /// Control period (s).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// c*To: the object in the desired camera frame.
    pub desired: PoseVector,
    /// c*Tc: the initial camera in the desired camera frame (the papers' way of stating cases).
    pub initial: PoseVector,
    /// Convergence when ||e||^2 falls below this.
    #[serde(default = "default_threshold")]
    pub threshold: f64,
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Servo on the simulated arm instead of the free-flying camera: the arm's config (`{}` for
    /// the built-in UR5e-class arm); its control period is `dt`.
    #[serde(default)]
    pub arm: Option<ArmConfig>,
}

fn default_dt() -> f64 {
    0.04
}
fn default_threshold() -> f64 {
    1e-4
}
fn default_max_iterations() -> usize {
    2000
}

/// Why a config cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("invalid config: {0}")]
    Parse(#[from] serde_json::Error),
    #[error("invalid config: {0}")]
    Invalid(String),
    #[error("the target is not visible at the desired pose: {0}")]
    DesiredNotVisible(#[from] crate::camera::CameraError),
    #[error("the law cannot be built at the desired pose: {0}")]
    Law(#[from] LawError),
}

impl ServoConfig {
    pub fn from_json(text: &str) -> Result<Self, ConfigError> {
        let c: Self = serde_json::from_str(text)?;
        c.validate()?;
        Ok(c)
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: &str| Err(ConfigError::Invalid(m.to_string()));
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return bad("dt must be a positive number");
        }
        if self.threshold.is_nan() || self.threshold <= 0.0 {
            return bad("threshold must be positive");
        }
        if self.max_iterations < 2 || self.max_iterations > 1_000_000 {
            return bad("max_iterations must be in 2..=1000000");
        }
        self.camera.validate().map_err(ConfigError::Invalid)?;
        self.target.validate().map_err(ConfigError::Invalid)?;
        let believed = self.believed_camera().validate();
        believed.map_err(|e| ConfigError::Invalid(format!("calibration_error: {e}")))?;
        Ok(())
    }

    /// The controller's camera: the true one with the calibration errors applied.
    pub fn believed_camera(&self) -> Camera {
        self.calibration_error
            .map_or(self.camera, |e| self.camera.with_relative_errors(&e))
    }

    pub fn target(&self) -> Target {
        self.target.build()
    }

    pub fn feature(&self, target: &Target) -> Box<dyn Feature> {
        self.feature.build_for(target)
    }

    /// c*To.
    pub fn desired_pose(&self) -> Pose {
        self.desired.to_pose()
    }

    /// cTo at the start: (c*Tc)^-1 c*To.
    pub fn initial_pose(&self) -> Pose {
        self.initial.to_pose().inverse() * self.desired_pose()
    }

    /// The built-in law of this config, with its desired view.
    pub fn law(&self, target: &Target) -> Result<ServoLaw, ConfigError> {
        let desired = self.desired_pose();
        let reference = View::capture(&self.camera, &self.believed_camera(), &desired, target)?;
        Ok(ServoLaw::new(
            self.feature(target),
            self.law.clone(),
            reference,
            target.depths(&desired),
            target,
        )?)
    }

    /// The env the case runs in, started at `initial` (a reset option). The law decides when
    /// it has converged (its own ||e||^2, read with its own estimates, below `threshold`): the
    /// env never ends the run as a success, and truncates it after `max_iterations - 1` steps.
    /// The free camera takes the law's twist as it is (the papers bound it by the law's
    /// saturation alone); the arm bounds it as the arm envs do. Nothing farther than 1e9 m
    /// counts as out of range: a diverging law's run goes on to its iteration cap.
    pub fn spec(&self) -> EnvSpec {
        let (plant, twist_bounds) = match &self.arm {
            None => (PlantSpec::FreeCamera { dt: self.dt }, [f64::MAX; 2]),
            Some(arm) => (
                PlantSpec::Arm(Box::new(ArmConfig {
                    control_period: self.dt,
                    ..arm.clone()
                })),
                [1.0, std::f64::consts::FRAC_PI_2],
            ),
        };
        EnvSpec {
            id: format!("config:{}", self.name),
            target: self.target.clone(),
            plant,
            camera: self.camera,
            calibration_error: self.calibration_error,
            pixel_noise: 0.0,
            feature: self.feature.clone(),
            desired: self.desired,
            initial: InitialPoses::boxed([0.0; 3], 0.0, 0.0),
            depths: DepthInfo::True,
            perturbations: None,
            fixed_errors: None,
            action: ActionSpec::CameraTwist,
            twist_bounds,
            out_of_bounds: OutOfBounds::Clip,
            threshold: f64::MIN_POSITIVE,
            settle: None,
            max_steps: self.max_iterations - 1,
            max_cond_j: 1e4,
            max_range: 1e9,
            reward: RewardSpec::NegativeErrorV1,
        }
    }
}
