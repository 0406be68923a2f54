//! The episode state machine, with gymnasium's semantics (DESIGN §4): `reset(seed, options)`
//! gives (obs, info); `step(action)` gives (obs, reward, terminated, truncated, info).
//!
//! Termination reasons, in the order they are checked after a step: `collision` (a moving link
//! touches the table or the target), `target_lost` (a point behind the camera, outside the
//! image or hidden, or the feature not computable), `singular` (cond of the arm's camera
//! Jacobian above the spec's bound), `success` (||e||^2 below the threshold); then
//! `time_limit` truncates. A joint at a position limit is *reported* (info.arm.joint_limits) and
//! does not end the episode: the joint stops there, as on a real arm, and the controller may
//! still succeed.

use super::reward::reward;
use super::spec::{ActionSpec, DepthInfo, EnvSpec, Fnv1a, MAX_PIXEL_NOISE, OutOfBounds, PlantSpec, SpecError};
use crate::camera::{Camera, View};
use crate::features::{Estimates, Feature, MIN_Z, Ranges};
use crate::geometry::{Pose, PoseVector, rotation_from_theta_u};
use crate::plant::arm::{Obstacle, UR5E_HOME, UrdfSource};
use crate::plant::{Arm, ArmCommand, ArmModel, ArmReport, FreeCamera};
use crate::target::Target;
use nalgebra::{DVector, Point3, Vector2, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d::prelude::SharedShape;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What a controller receives after reset and after every step.
#[derive(Clone, Debug)]
pub struct Observation {
    /// The spec's feature at the current image.
    pub s: Vec<f64>,
    pub s_star: Vec<f64>,
    /// Joint positions (arm), empty for a free camera.
    pub q: Vec<f64>,
    /// What the camera sees, read with the controller's (possibly miscalibrated) camera.
    pub view: View,
    /// Point depths as the spec makes them available (true or desired).
    pub depths: Vec<f64>,
}

impl Observation {
    /// The float32 vector RL agents see: (s, s*, q).
    pub fn vector(&self) -> Vec<f32> {
        self.s
            .iter()
            .chain(&self.s_star)
            .chain(&self.q)
            .map(|x| *x as f32)
            .collect()
    }
}

/// Why an episode ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "code", content = "detail", rename_all = "snake_case")]
pub enum Reason {
    Success,
    TargetLost(String),
    Collision(String),
    Singular,
    TimeLimit,
}

impl Reason {
    /// The code on the wire (`success`, `target_lost`, ...).
    pub fn code(&self) -> &'static str {
        match self {
            Reason::Success => "success",
            Reason::TargetLost(_) => "target_lost",
            Reason::Collision(_) => "collision",
            Reason::Singular => "singular",
            Reason::TimeLimit => "time_limit",
        }
    }

    /// What was lost or hit.
    pub fn detail(&self) -> Option<&str> {
        match self {
            Reason::TargetLost(d) | Reason::Collision(d) => Some(d),
            _ => None,
        }
    }
}

/// gymnasium's `info`: nothing volatile (no timings), so that equal seeds give equal infos. Every
/// key is present at every step with one type, so that gymnasium's vector envs can batch it.
#[derive(Clone, Debug, PartialEq)]
pub struct Info {
    pub step: usize,
    /// ||e||^2 of the spec's feature.
    pub e2: f64,
    /// Set when the episode ends; on the wire `reason` (the code) and `reason_detail`.
    pub reason: Option<Reason>,
    /// Whether the episode ended in success (false while it runs).
    pub is_success: bool,
    /// Whether the action was outside its bounds and clipped.
    pub action_clipped: bool,
    pub arm: Option<ArmReport>,
    /// FNV-1a of the plant state and the observation (16 hex digits on the wire).
    pub state_hash: u64,
    pub spec_hash: u64,
}

impl Serialize for Info {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut m = ser.serialize_struct("Info", 9)?;
        m.serialize_field("step", &self.step)?;
        m.serialize_field("e2", &self.e2)?;
        m.serialize_field("reason", &self.reason.as_ref().map(Reason::code))?;
        m.serialize_field("reason_detail", &self.reason.as_ref().and_then(Reason::detail))?;
        m.serialize_field("is_success", &self.is_success)?;
        m.serialize_field("action_clipped", &self.action_clipped)?;
        m.serialize_field("arm", &self.arm)?;
        m.serialize_field("state_hash", &format!("{:016x}", self.state_hash))?;
        m.serialize_field("spec_hash", &format!("{:016x}", self.spec_hash))?;
        m.end()
    }
}

/// One step's result.
#[derive(Clone, Debug)]
pub struct Step {
    pub obs: Observation,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
}

/// What `reset` may override for one episode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResetOptions {
    /// c*Tc: an explicit initial camera pose in the desired frame (instead of a draw).
    #[serde(default)]
    pub initial: Option<PoseVector>,
    /// An explicit initial joint configuration (arm).
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// c*To for this episode.
    #[serde(default)]
    pub desired: Option<PoseVector>,
    /// Pixel noise (px) for this episode.
    #[serde(default)]
    pub pixel_noise: Option<f64>,
}

/// Why a call was refused. A refused call changes nothing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EnvError {
    #[error("{0}")]
    Spec(String),
    #[error("the env has not been reset; call reset first")]
    NotReset,
    #[error("the episode is over; call reset")]
    EpisodeOver,
    #[error("invalid action: {0}")]
    BadAction(String),
    #[error("invalid reset options: {0}")]
    BadOptions(String),
    #[error("no initial pose found: {0}")]
    NoInitialPose(String),
}

impl From<SpecError> for EnvError {
    fn from(e: SpecError) -> Self {
        Self::Spec(e.to_string())
    }
}

/// Refuses an action with a component that is not a finite number (the Python remote env checks
/// what it sends with this too: JSON cannot carry one).
pub fn finite_action(action: &[f64]) -> Result<(), EnvError> {
    match action.iter().position(|a| !a.is_finite()) {
        Some(i) => Err(EnvError::BadAction(format!("component {i} is not a finite number"))),
        None => Ok(()),
    }
}

/// A reset worked out by `Env::prepare_reset`, for `Env::apply_reset`.
pub struct PreparedReset {
    rng: ChaCha8Rng,
    episode: Episode,
}

enum Plant {
    Free(FreeCamera),
    Arm(Box<Arm>),
}

impl Plant {
    fn camera_pose(&self) -> Pose {
        match self {
            Plant::Free(c) => c.w_t_c,
            Plant::Arm(a) => a.camera_pose(),
        }
    }
}

struct Episode {
    plant: Plant,
    /// wTo.
    w_t_o: Pose,
    reference: View,
    s_star: DVector<f64>,
    desired_depths: Vec<f64>,
    pixel_noise: f64,
    k: usize,
    done: bool,
    last: Observation,
    /// ||e|| of `last`.
    e_norm: f64,
}

/// A scenario that runs episodes.
pub struct Env {
    spec: Arc<EnvSpec>,
    spec_hash: u64,
    target: Target,
    feature: Box<dyn Feature>,
    truth: Camera,
    believed: Camera,
    arm_model: Option<Arc<ArmModel>>,
    /// wTc*: the desired camera pose (the arm's home; the identity for a free camera).
    w_t_desired: Pose,
    /// What bounds the feature's values (the observation space).
    ranges: Ranges,
    rng: Option<ChaCha8Rng>,
    episode: Option<Episode>,
}

/// Seeded draws give up after this many rejected initial poses.
const MAX_DRAWS: usize = 1000;

impl Env {
    pub fn new(spec: EnvSpec) -> Result<Self, EnvError> {
        spec.validate()?;
        let target = spec.target.build();
        let feature = spec.feature.build_for(target.points.len());
        let truth = spec.camera;
        let believed = spec.calibration_error.map_or(truth, |e| truth.with_relative_errors(&e));
        let (arm_model, w_t_desired) = match &spec.plant {
            PlantSpec::FreeCamera { .. } => (None, Pose::identity()),
            PlantSpec::Arm(config) => {
                let model = Arc::new(
                    ArmModel::load(&config.urdf, &config.end_effector).map_err(|e| EnvError::Spec(e.to_string()))?,
                );
                let home = home_of(config.home.as_deref(), &config.urdf, model.dof())?;
                let arm = Arm::new(model.clone(), (**config).clone(), &[], &home)
                    .map_err(|e| EnvError::Spec(e.to_string()))?;
                let pose = arm.camera_pose();
                (Some(model), pose)
            }
        };
        let spec_hash = spec.hash();
        let ranges = ranges(&spec, &truth, &believed, &target);
        let env = Self {
            spec: Arc::new(spec),
            spec_hash,
            target,
            feature,
            truth,
            believed,
            arm_model,
            w_t_desired,
            ranges,
            rng: None,
            episode: None,
        };
        // A spec whose own desired pose gives no s* could never reset: refused here, not at
        // every reset.
        env.desired_at(&env.spec.desired.to_pose()).map_err(EnvError::Spec)?;
        Ok(env)
    }

    /// A new, unreset env of this one's spec, sharing what never changes: the spec and the arm
    /// model parsed from its URDF. A vector env's members are made this way, so that a user's
    /// URDF (up to 256 KiB) is parsed and kept once, not once per member.
    pub fn twin(&self) -> Self {
        Self {
            spec: self.spec.clone(),
            spec_hash: self.spec_hash,
            target: self.target.clone(),
            feature: self.spec.feature.build_for(self.target.points.len()),
            truth: self.truth,
            believed: self.believed,
            arm_model: self.arm_model.clone(),
            w_t_desired: self.w_t_desired,
            ranges: self.ranges.clone(),
            rng: None,
            episode: None,
        }
    }

    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    pub fn spec_hash(&self) -> u64 {
        self.spec_hash
    }

    pub fn target(&self) -> &Target {
        &self.target
    }

    /// The desired view and depths of the current episode (what a controller is taught).
    pub fn desired(&self) -> Option<(&View, &[f64])> {
        self.episode
            .as_ref()
            .map(|e| (&e.reference, e.desired_depths.as_slice()))
    }

    /// The camera pose wTc now (for traces and tests; controllers see only the observation).
    pub fn camera_pose(&self) -> Option<Pose> {
        self.episode.as_ref().map(|e| e.plant.camera_pose())
    }

    /// The target pose wTo of the current episode.
    pub fn target_pose(&self) -> Option<Pose> {
        self.episode.as_ref().map(|e| e.w_t_o)
    }

    /// The arm's link origins in the world, root first (empty for a free camera).
    pub fn arm_links(&self) -> Vec<[f64; 3]> {
        match self.episode.as_ref().map(|e| &e.plant) {
            Some(Plant::Arm(a)) => a.link_origins(),
            _ => Vec::new(),
        }
    }

    /// wTc*.
    pub fn desired_camera_pose(&self) -> Pose {
        self.w_t_desired
    }

    /// Starts an episode. `seed` reseeds the episode RNG; without one the RNG continues (and is
    /// seeded from the OS on the first reset), as in gymnasium. A refused reset changes nothing.
    pub fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(Observation, Info), EnvError> {
        let next = self.prepare_reset(seed, options)?;
        Ok(self.apply_reset(next))
    }

    /// The episode a reset would start, worked out without touching the env: a vector env
    /// prepares every member's reset before it applies any, so that one refusal moves nothing.
    pub fn prepare_reset(&self, seed: Option<u64>, options: &ResetOptions) -> Result<PreparedReset, EnvError> {
        let noise = options.pixel_noise.unwrap_or(self.spec.pixel_noise);
        if !(0.0..=MAX_PIXEL_NOISE).contains(&noise) {
            return Err(EnvError::BadOptions("pixel_noise must be in [0, 100] px".into()));
        }
        if options.q.is_some() && self.arm_model.is_none() {
            return Err(EnvError::BadOptions("q applies to an arm".into()));
        }
        if options.q.is_some() && options.initial.is_some() {
            return Err(EnvError::BadOptions("give q or initial, not both".into()));
        }
        for p in [&options.initial, &options.desired].into_iter().flatten() {
            if !p.t.iter().chain(&p.tu).all(|x| x.is_finite()) {
                return Err(EnvError::BadOptions("poses must be finite".into()));
            }
        }
        let mut rng = match (seed, &self.rng) {
            (Some(s), _) => ChaCha8Rng::seed_from_u64(s),
            (None, Some(r)) => r.clone(),
            (None, None) => ChaCha8Rng::from_os_rng(),
        };
        let episode = self.start(&mut rng, options, noise)?;
        Ok(PreparedReset { rng, episode })
    }

    /// Starts the prepared episode (which cannot fail): it replaces the RNG and the episode.
    pub fn apply_reset(&mut self, next: PreparedReset) -> (Observation, Info) {
        let PreparedReset { rng, episode } = next;
        self.rng = Some(rng);
        // On the arm the reset's info carries the arm's state too: every info has the same keys
        // and types, which gymnasium's vector envs need.
        let arm = match &episode.plant {
            Plant::Arm(a) => Some(a.report_at_rest()),
            Plant::Free(_) => None,
        };
        let info = self.info(&episode, None, false, arm);
        let obs = episode.last.clone();
        self.episode = Some(episode);
        (obs, info)
    }

    /// The desired view, its depths and s* at the desired pose `c_t_o_desired`, or why the task
    /// has none there.
    fn desired_at(&self, c_t_o_desired: &Pose) -> Result<(View, Vec<f64>, DVector<f64>), String> {
        let reference = View::capture(&self.truth, &self.believed, c_t_o_desired, &self.target)
            .map_err(|e| format!("the target is not visible at the desired pose: {e}"))?;
        let desired_depths = depths(&self.target, c_t_o_desired);
        let est = self.estimates(&desired_depths);
        let s_star = self
            .feature
            .measure(&reference, &reference, &est)
            .map_err(|e| format!("the feature cannot be computed at the desired pose: {e}"))?
            .s;
        Ok((reference, desired_depths, s_star))
    }

    fn start(&self, rng: &mut ChaCha8Rng, options: &ResetOptions, noise: f64) -> Result<Episode, EnvError> {
        let c_t_o_desired = options.desired.unwrap_or(self.spec.desired).to_pose();
        if c_t_o_desired.translation.vector.norm() > self.spec.max_range {
            return Err(EnvError::BadOptions(
                "the desired pose is farther from the target than max_range".into(),
            ));
        }
        let (reference, desired_depths, s_star) = self.desired_at(&c_t_o_desired).map_err(EnvError::BadOptions)?;
        let w_t_o = self.w_t_desired * c_t_o_desired;
        let mut plant = match (&self.spec.plant, &self.arm_model) {
            (PlantSpec::FreeCamera { dt }, _) => Plant::Free(FreeCamera::new(self.w_t_desired, *dt)),
            (PlantSpec::Arm(config), Some(model)) => {
                let home = home_of(config.home.as_deref(), &config.urdf, model.dof())?;
                let obstacles = [target_obstacle(&self.target, &w_t_o)];
                Plant::Arm(Box::new(
                    Arm::new(model.clone(), (**config).clone(), &obstacles, &home)
                        .map_err(|e| EnvError::Spec(e.to_string()))?,
                ))
            }
            (PlantSpec::Arm(_), None) => unreachable!("an arm spec has a model"),
        };
        // Where the episode starts: the target in view, `margin` px inside the border for draws.
        let m = if options.initial.is_some() || options.q.is_some() {
            0.0
        } else {
            self.spec.initial.margin
        };
        let mut inner = self.truth;
        inner.intrinsics.u0 -= m;
        inner.intrinsics.v0 -= m;
        inner.width -= 2.0 * m;
        inner.height -= 2.0 * m;
        let explicit = options.initial.is_some() || options.q.is_some();
        let mut why = String::new();
        for _ in 0..if explicit { 1 } else { MAX_DRAWS } {
            let placed = match (&mut plant, &options.q) {
                (Plant::Arm(arm), Some(q)) => place_joints(arm, q),
                (plant, _) => {
                    let c_star_t_c = match options.initial {
                        Some(p) => p.to_pose(),
                        None => draw(&self.spec.initial, rng),
                    };
                    place_camera(plant, &(self.w_t_desired * c_star_t_c))
                }
            };
            match placed.and_then(|_| {
                let c_t_o = plant.camera_pose().inverse() * w_t_o;
                View::capture(&inner, &inner, &c_t_o, &self.target)
                    .map(|_| ())
                    .map_err(|e| format!("target not visible: {e}"))
            }) {
                Ok(()) => {
                    let mut episode = Episode {
                        plant,
                        w_t_o,
                        reference,
                        s_star,
                        desired_depths,
                        pixel_noise: noise,
                        k: 0,
                        done: false,
                        last: empty_observation(),
                        e_norm: f64::NAN,
                    };
                    (episode.last, episode.e_norm) = self
                        .observe(&episode, rng)
                        .map_err(|e| EnvError::NoInitialPose(format!("the feature cannot be computed: {e}")))?;
                    return Ok(episode);
                }
                Err(e) => why = e,
            }
        }
        Err(if explicit {
            EnvError::BadOptions(why)
        } else {
            EnvError::NoInitialPose(format!("{MAX_DRAWS} draws rejected; last: {why}"))
        })
    }

    fn estimates(&self, depths: &[f64]) -> Estimates {
        Estimates {
            depths: depths.to_vec(),
            radius: self.target.ball.map_or(1.0, |b| b.radius),
        }
    }

    /// The image, the spec's feature and the depths at the current pose, and ||e||.
    fn observe(&self, ep: &Episode, rng: &mut ChaCha8Rng) -> Result<(Observation, f64), String> {
        let c_t_o = ep.plant.camera_pose().inverse() * ep.w_t_o;
        let range = c_t_o.translation.vector.norm();
        if range > self.spec.max_range {
            return Err(format!(
                "the target is {range:.3} m away, beyond max_range {} m",
                self.spec.max_range
            ));
        }
        let sigma = ep.pixel_noise;
        let mut noise = || {
            if sigma > 0.0 {
                let (a, b): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
                Vector2::new(a, b) * sigma
            } else {
                Vector2::zeros()
            }
        };
        let view = View::capture_noisy(&self.truth, &self.believed, &c_t_o, &self.target, &mut noise)
            .map_err(|e| e.to_string())?;
        let depths = match self.spec.depths {
            DepthInfo::True => depths(&self.target, &c_t_o),
            DepthInfo::Desired => ep.desired_depths.clone(),
        };
        let m = self
            .feature
            .measure(&view, &ep.reference, &self.estimates(&depths))
            .map_err(|e| e.to_string())?;
        let q = match &ep.plant {
            Plant::Free(_) => Vec::new(),
            Plant::Arm(a) => a.q().to_vec(),
        };
        let e_norm = self.feature.error(m.s.as_slice(), ep.s_star.as_slice()).norm();
        let obs = Observation {
            s: m.s.data.into(),
            s_star: ep.s_star.as_slice().to_vec(),
            q,
            view,
            depths,
        };
        Ok((obs, e_norm))
    }

    /// The action's length and bounds: a camera twist (6) or one velocity per joint.
    pub fn action_bounds(&self) -> Vec<f64> {
        match (self.spec.action, &self.arm_model) {
            (ActionSpec::JointVelocities, Some(m)) => m.limits.iter().map(|l| l.velocity).collect(),
            _ => {
                let [v, w] = self.spec.twist_bounds;
                vec![v, v, v, w, w, w]
            }
        }
    }

    /// The hash of the episode's state that every info carries (None before the first reset).
    pub fn state_hash(&self) -> Option<u64> {
        self.episode.as_ref().map(state_hash)
    }

    /// `needs_reset` (never reset), `running`, or `done` (ended; reset to go on).
    pub fn status(&self) -> &'static str {
        match &self.episode {
            None => "needs_reset",
            Some(e) if e.done => "done",
            Some(_) => "running",
        }
    }

    /// The current episode's last observation.
    pub fn last_observation(&self) -> Option<&Observation> {
        self.episode.as_ref().map(|e| &e.last)
    }

    /// cond(L) of the spec's feature at the last observation (its image and depths): how well
    /// the feature constrains the camera there. Infinite where L is singular.
    pub fn interaction_condition(&self) -> Option<f64> {
        let ep = self.episode.as_ref()?;
        let m = self
            .feature
            .measure(&ep.last.view, &ep.reference, &self.estimates(&ep.last.depths))
            .ok()?;
        Some(crate::law::condition_number(&m.l))
    }

    /// The arm's joint count, the length of the info's joint vectors (None on a free camera).
    pub fn arm_dof(&self) -> Option<usize> {
        self.arm_model.as_ref().map(|m| m.dof())
    }

    /// The number of components of s.
    pub fn feature_dim(&self) -> usize {
        self.feature.dim()
    }

    /// Bounds of `Observation::vector()`: the feature's bounds for s and for s*, then the joint
    /// limits. They hold while the target is in view and within `max_range`, which every
    /// observation of an episode is.
    pub fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let (lo, hi) = self.feature.bounds(&self.ranges);
        let limits = self.arm_model.as_ref().map_or(&[][..], |m| &m.limits[..]);
        let low = lo.iter().chain(&lo).copied().chain(limits.iter().map(|l| l.lower));
        let high = hi.iter().chain(&hi).copied().chain(limits.iter().map(|l| l.upper));
        (low.collect(), high.collect())
    }

    /// Whether `step` would take `action`: its length, finite numbers, and its bounds under the
    /// `reject` policy.
    pub fn check_action(&self, action: &[f64]) -> Result<(), EnvError> {
        let bounds = self.action_bounds();
        if action.len() != bounds.len() {
            return Err(EnvError::BadAction(format!(
                "{} numbers expected, got {}",
                bounds.len(),
                action.len()
            )));
        }
        finite_action(action)?;
        if self.spec.out_of_bounds == OutOfBounds::Reject
            && let Some(i) = action.iter().zip(&bounds).position(|(a, b)| a.abs() > *b)
        {
            return Err(EnvError::BadAction(format!(
                "component {i} is {} outside its bound +-{}",
                action[i], bounds[i]
            )));
        }
        Ok(())
    }

    /// Advances the episode by one control period.
    pub fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        let ep = self.episode.as_ref().ok_or(EnvError::NotReset)?;
        if ep.done {
            return Err(EnvError::EpisodeOver);
        }
        self.check_action(action)?;
        let bounds = self.action_bounds();
        let clipped: Vec<f64> = action.iter().zip(&bounds).map(|(a, b)| a.clamp(-b, *b)).collect();
        let action_clipped = clipped != action;
        let mut rng = self.rng.take().expect("an episode has an RNG");
        let mut ep = self.episode.take().expect("checked above");
        let report = match &mut ep.plant {
            Plant::Free(cam) => {
                cam.step(&Vector6::from_column_slice(&clipped));
                None
            }
            Plant::Arm(arm) => Some(arm.step(&match self.spec.action {
                ActionSpec::CameraTwist => ArmCommand::CameraTwist(Vector6::from_column_slice(&clipped)),
                ActionSpec::JointVelocities => ArmCommand::JointVelocities(DVector::from_vec(clipped)),
            })),
        };
        ep.k += 1;
        let observed = self.observe(&ep, &mut rng);
        let reason = if let Some(c) = report.as_ref().and_then(|r| r.collision.clone()) {
            Some(Reason::Collision(c))
        } else if let Err(e) = &observed {
            Some(Reason::TargetLost(e.clone()))
        } else if report
            .as_ref()
            .is_some_and(|r| r.cond_j.is_nan() || r.cond_j > self.spec.max_cond_j)
        {
            Some(Reason::Singular)
        } else if observed.as_ref().is_ok_and(|(_, e)| e * e < self.spec.threshold) {
            Some(Reason::Success)
        } else {
            None
        };
        // A lost target leaves the last image as the observation.
        if let Ok((obs, e)) = observed {
            (ep.last, ep.e_norm) = (obs, e);
        }
        let e = ep.e_norm;
        let failed = matches!(
            reason,
            Some(Reason::Collision(_) | Reason::TargetLost(_) | Reason::Singular)
        );
        let terminated = reason.is_some();
        let truncated = !terminated && ep.k >= self.spec.max_steps;
        let reason = if truncated { Some(Reason::TimeLimit) } else { reason };
        ep.done = terminated || truncated;
        let r = reward(
            self.spec.reward,
            e,
            failed,
            self.spec.max_steps.saturating_sub(ep.k - 1),
        );
        let info = self.info(&ep, reason, action_clipped, report);
        let obs = ep.last.clone();
        self.episode = Some(ep);
        self.rng = Some(rng);
        Ok(Step {
            obs,
            reward: r,
            terminated,
            truncated,
            info,
        })
    }

    fn info(&self, ep: &Episode, reason: Option<Reason>, action_clipped: bool, arm: Option<ArmReport>) -> Info {
        Info {
            step: ep.k,
            e2: ep.e_norm * ep.e_norm,
            is_success: reason == Some(Reason::Success),
            reason,
            action_clipped,
            arm,
            state_hash: state_hash(ep),
            spec_hash: self.spec_hash,
        }
    }
}

/// The arm's home: the config's, else UR5e's for the built-in arm, else zeros.
fn home_of(home: Option<&[f64]>, urdf: &UrdfSource, dof: usize) -> Result<Vec<f64>, EnvError> {
    let q = match (home, urdf) {
        (Some(h), _) => h.to_vec(),
        (None, UrdfSource::Ur5e) => UR5E_HOME.to_vec(),
        (None, _) => vec![0.0; dof],
    };
    if q.len() != dof {
        return Err(EnvError::Spec(format!("home needs {dof} joint angles")));
    }
    Ok(q)
}

/// c*Tc drawn from the spec's distribution.
fn draw(initial: &super::spec::InitialPoses, rng: &mut ChaCha8Rng) -> Pose {
    let t = Vector3::from_fn(|i, _| {
        let b = initial.translation[i];
        if b > 0.0 { rng.random_range(-b..=b) } else { 0.0 }
    });
    let axis = loop {
        let a = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
        let n: f64 = a.norm();
        if n > 1e-9 {
            break a / n;
        }
    };
    let angle = if initial.rotation > 0.0 {
        rng.random_range(0.0..=initial.rotation)
    } else {
        0.0
    };
    Pose::from_parts(t.into(), rotation_from_theta_u(&(axis * angle)))
}

fn place_camera(plant: &mut Plant, w_t_c: &Pose) -> Result<(), String> {
    match plant {
        Plant::Free(cam) => {
            cam.w_t_c = *w_t_c;
            Ok(())
        }
        Plant::Arm(arm) => {
            let home = arm.q().to_vec();
            arm.reach(w_t_c)
                .map_err(|r| format!("out of reach (residual {r:.2e})"))?;
            if let Some(c) = arm.collision() {
                arm.set_configuration(&home);
                return Err(format!("the arm would touch the {c}"));
            }
            Ok(())
        }
    }
}

fn place_joints(arm: &mut Arm, q: &[f64]) -> Result<(), String> {
    let limits = &arm.model().limits;
    if q.len() != limits.len() || q.iter().any(|x| !x.is_finite()) {
        return Err(format!("q needs {} finite joint angles", limits.len()));
    }
    if let Some(i) = q.iter().zip(limits).position(|(q, l)| *q < l.lower || *q > l.upper) {
        return Err(format!("joint {i} is outside its limits"));
    }
    arm.set_configuration(q);
    if let Some(c) = arm.collision() {
        return Err(format!("the arm touches the {c}"));
    }
    Ok(())
}

/// The target as a fixed obstacle: its ball, or a 1 cm plate just behind its points.
fn target_obstacle(target: &Target, w_t_o: &Pose) -> Obstacle {
    if let Some(b) = target.ball {
        let mut pose = *w_t_o;
        pose.translation.vector += w_t_o.rotation * Vector3::from(b.centre);
        return Obstacle {
            name: "target".into(),
            shape: SharedShape::ball(b.radius as f32),
            pose,
        };
    }
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for p in &target.points {
        let p = Vector3::from(*p);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let half = (hi - lo) / 2.0 + Vector3::new(0.01, 0.01, 0.0);
    let centre = Vector3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, hi.z + 0.006);
    Obstacle {
        name: "target".into(),
        shape: SharedShape::cuboid(half.x as f32, half.y as f32, 0.005),
        pose: w_t_o * Pose::from_parts(centre.into(), nalgebra::Rotation3::identity()),
    }
}

/// True depth of every target point at pose cTo.
fn depths(target: &Target, c_t_o: &Pose) -> Vec<f64> {
    target.points.iter().map(|p| (c_t_o * Point3::from(*p)).z).collect()
}

fn empty_observation() -> Observation {
    Observation {
        s: Vec::new(),
        s_star: Vec::new(),
        q: Vec::new(),
        view: View {
            camera: Camera::default(),
            points: Vec::new(),
            ball: None,
            pose: Pose::identity(),
        },
        depths: Vec::new(),
    }
}

/// FNV-1a over the bits of the step count, the camera pose, the joint state and s.
fn state_hash(ep: &Episode) -> u64 {
    let mut h = Fnv1a::default();
    h.write(&(ep.k as u64).to_le_bytes());
    let m = ep.plant.camera_pose().to_homogeneous();
    let joints: &[&[f64]] = match &ep.plant {
        Plant::Free(_) => &[],
        Plant::Arm(a) => &[a.q(), a.q_dot()],
    };
    for x in m.iter().chain(joints.iter().flat_map(|j| j.iter())).chain(&ep.last.s) {
        h.write(&x.to_bits().to_le_bytes());
    }
    h.0
}

/// The ranges the observation bounds are built from. The image extremes are read at the image
/// border with the believed camera, widened by 32 px plus ten standard deviations of the
/// spec's pixel noise; a point seen at more than 89.9 degrees off axis has no perspective
/// coordinates. |O|/R is at most max_range/R + 1, doubled for calibration errors.
fn ranges(spec: &EnvSpec, truth: &Camera, believed: &Camera, target: &Target) -> Ranges {
    let margin = 32.0 + 10.0 * spec.pixel_noise;
    let (w, h) = (truth.width + 2.0 * margin, truth.height + 2.0 * margin);
    let n = 256;
    let mut image = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for k in 0..=n {
        let t = k as f64 / n as f64;
        for (u, v) in [(t * w, 0.0), (t * w, h), (0.0, t * h), (w, t * h)] {
            let p = believed.lift(&believed.to_metre(&Vector2::new(u - margin, v - margin)));
            let z = p.z.max(MIN_Z);
            let (x, y) = (p.x / z, p.y / z);
            image = [image[0].min(x), image[1].max(x), image[2].min(y), image[3].max(y)];
        }
    }
    let radius = target.ball.map_or(1.0, |b| b.radius);
    Ranges {
        image,
        ball: 2.0 * (spec.max_range / radius + 1.0),
        translation: 2.0 * spec.max_range,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::make_spec;

    /// A twin shares the spec and the parsed arm, and runs the same episodes, bit for bit, as
    /// an env made from the spec.
    #[test]
    fn a_twin_shares_the_arm_model_and_runs_the_same_episodes() {
        let mut spec = make_spec("ThreePoints-ArmDynamic-v1").unwrap();
        let PlantSpec::Arm(arm) = &mut spec.plant else {
            unreachable!()
        };
        arm.urdf = UrdfSource::Text(crate::plant::arm::UR5E_URDF.into());
        let made = Env::new(spec).unwrap();
        let mut twin = made.twin();
        assert!(Arc::ptr_eq(&made.spec, &twin.spec));
        assert!(Arc::ptr_eq(
            made.arm_model.as_ref().unwrap(),
            twin.arm_model.as_ref().unwrap()
        ));
        let mut made = made;
        for seed in [0, 7] {
            assert_eq!(
                made.reset(Some(seed), &ResetOptions::default()).unwrap().0.vector(),
                twin.reset(Some(seed), &ResetOptions::default()).unwrap().0.vector()
            );
            for k in 0..60 {
                let a = vec![0.02 * (k as f64).sin(), 0.01, -0.01, 0.05, 0.0, 0.02];
                let (x, y) = (made.step(&a).unwrap(), twin.step(&a).unwrap());
                assert_eq!(x.obs.vector(), y.obs.vector());
                assert_eq!(x.reward.to_bits(), y.reward.to_bits());
            }
            assert_eq!(made.state_hash(), twin.state_hash());
        }
    }
}
