//! `Env`, the episode state machine, with gymnasium's semantics: `reset(seed, options)` gives
//! (obs, info); `step(action)` gives (obs, reward, terminated, truncated, info).
//!
//! Termination reasons, in the order they are checked after a step: `collision` (a moving link
//! touches the table or the target), `target_lost` (a point behind the camera, outside the
//! image or hidden, or the feature not computable), `singular` (cond of the arm's camera
//! Jacobian above the spec's bound), `success` (v1: ||e||^2 below the threshold; v2: the true
//! pose held in the settle tolerance for the dwell); then
//! `time_limit` truncates. A joint at a position limit is *reported* (info.arm.joint_limits) and
//! does not end the episode: the joint stops there, as on a real arm, and the controller may
//! still succeed.

use super::action::{check_action, clip_action};
use super::error::EnvError;
use super::observation::{Info, Observation, Reason, Step};
use super::oracle::Oracle;
use super::reset::home_of;
use super::reset::options::{PreparedReset, ResetOptions};
use super::settle::PoseError;
use super::state::{Episode, Plant, state_hash};
use crate::camera::{Camera, View};
use crate::features::{Estimates, Feature, Ranges};
use crate::geometry::{Pose, rotation_from_theta_u};
use crate::object::Target;
use crate::plant::{Arm, ArmCommand, ArmModel, ArmReport};
use crate::scenario::{
    ActionSpec, DepthInfo, EnvSpec, PlantSpec, StepOutcome, fixes_orientation, observation_bounds, ranges, reward,
};
use nalgebra::{DVector, Point3, Vector2, Vector3, Vector6};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::sync::Arc;

/// A scenario that runs episodes.
pub struct Env {
    pub(super) spec: Arc<EnvSpec>,
    spec_hash: u64,
    pub(super) target: Target,
    feature: Box<dyn Feature>,
    pub(super) truth: Camera,
    pub(super) believed: Camera,
    pub(super) arm_model: Option<Arc<ArmModel>>,
    /// wTc*: the desired camera pose (the arm's home; the identity for a free camera).
    pub(super) w_t_desired: Pose,
    /// What bounds the feature's values (the observation space).
    ranges: Ranges,
    pub(super) rng: Option<ChaCha8Rng>,
    episode: Option<Episode>,
    /// The privileged reference that certifies drawn starts (`initial.certified`).
    pub(super) oracle: Option<Box<dyn Oracle>>,
}

impl Env {
    /// An env of `spec` whose drawn starts `oracle` certifies. `Env::new` (in `control`, the
    /// layer that runs episodes) gives a certified spec its oracle.
    pub(crate) fn with_oracle(spec: EnvSpec, oracle: Option<Box<dyn Oracle>>) -> Result<Self, EnvError> {
        spec.validate()?;
        let target = spec.target.build();
        let feature = spec.feature.build_for(&target);
        let truth = spec.camera;
        let believed = spec.calibration_error.map_or(truth, |e| truth.with_relative_errors(&e));
        let (arm_model, w_t_desired) = match &spec.plant {
            PlantSpec::FreeCamera { .. } => (None, Pose::identity()),
            PlantSpec::Arm(config) => {
                let model = Arc::new(
                    ArmModel::load(&config.urdf, &config.end_effector).map_err(|e| EnvError::Spec(e.to_string()))?,
                );
                let home = home_of(config.home.as_deref(), &config.urdf, model.dof())?;
                if let Some(j) = &spec.initial.joints
                    && j.spread.len() != model.dof()
                {
                    return Err(EnvError::Spec(format!(
                        "initial.joints.spread needs {} angles",
                        model.dof()
                    )));
                }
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
            oracle,
        };
        // A spec whose own desired pose gives no s* could never reset: refused here, not at
        // every reset.
        env.desired_at(&env.spec.desired.to_pose(), &env.believed, &env.told_target())
            .map_err(EnvError::Spec)?;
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
            feature: self.spec.feature.build_for(&self.target),
            truth: self.truth,
            believed: self.believed,
            arm_model: self.arm_model.clone(),
            w_t_desired: self.w_t_desired,
            ranges: self.ranges.clone(),
            rng: None,
            episode: None,
            oracle: self.oracle.as_ref().map(|o| o.twin()),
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

    /// The target as the current episode's controller is told it (its radius R^ may differ
    /// from the true one).
    pub fn known_target(&self) -> Option<&Target> {
        self.episode.as_ref().map(|e| &e.known)
    }

    /// The target as the spec's fixed depth error tells it: its radius R^ = (1 + depth) R.
    pub(super) fn told_target(&self) -> Target {
        let mut known = self.target.clone();
        if let (Some(ball), Some(f)) = (&mut known.ball, &self.spec.fixed_errors) {
            ball.radius *= 1.0 + f.depth;
        }
        known
    }

    /// Depths as the controller is given them: off by the spec's fixed depth error.
    fn told_depths(&self, mut depths: Vec<f64>) -> Vec<f64> {
        if let Some(f) = self.spec.fixed_errors.filter(|f| f.depth != 0.0) {
            depths.iter_mut().for_each(|z| *z *= 1.0 + f.depth);
        }
        depths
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
    pub(super) fn desired_at(
        &self,
        c_t_o_desired: &Pose,
        believed: &Camera,
        known: &Target,
    ) -> Result<(View, Vec<f64>, DVector<f64>), String> {
        let reference = View::capture(&self.truth, believed, c_t_o_desired, &self.target)
            .map_err(|e| format!("the target is not visible at the desired pose: {e}"))?;
        let desired_depths = self.told_depths(self.target.depths(c_t_o_desired));
        let est = estimates(known, &desired_depths, &desired_depths);
        let s_star = self
            .feature
            .measure(&reference, &reference, &est)
            .map_err(|e| format!("the feature cannot be computed at the desired pose: {e}"))?
            .s;
        Ok((reference, desired_depths, s_star))
    }

    /// The image, the spec's feature and the depths at the current pose, and ||e||.
    pub(super) fn observe(&self, ep: &Episode, rng: &mut ChaCha8Rng) -> Result<(Observation, f64), String> {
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
        let view = View::capture_noisy(&self.truth, &ep.believed, &c_t_o, &self.target, &mut noise)
            .map_err(|e| e.to_string())?;
        let depths = match self.spec.depths {
            DepthInfo::True => self.told_depths(self.target.depths(&c_t_o)),
            DepthInfo::Desired => ep.desired_depths.clone(),
        };
        let est = estimates(&ep.known, &depths, &ep.desired_depths);
        let m = self
            .feature
            .measure(&view, &ep.reference, &est)
            .map_err(|e| e.to_string())?;
        // The score reads the image without its noise: noise of a fraction of a pixel already
        // puts a sphere's ||e||^2 above 1e-4, and success must mean the pose, not a lucky frame.
        let e_norm = if sigma > 0.0 {
            let clean = View::capture(&self.truth, &ep.believed, &c_t_o, &self.target).map_err(|e| e.to_string())?;
            let s = self
                .feature
                .measure(&clean, &ep.reference, &est)
                .map_err(|e| e.to_string())?
                .s;
            self.feature.error(s.as_slice(), ep.s_star.as_slice()).norm()
        } else {
            self.feature.error(m.s.as_slice(), ep.s_star.as_slice()).norm()
        };
        let obs = Observation {
            s: m.s.data.into(),
            s_star: ep.s_star.as_slice().to_vec(),
            q: ep.plant.q(),
            view,
            depths,
        };
        Ok((obs, e_norm))
    }

    /// e = s - s* of an observation, its angles wrapped as the feature wraps them.
    pub fn error(&self, obs: &Observation) -> Vec<f64> {
        self.feature.error(&obs.s, &obs.s_star).as_slice().to_vec()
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
            .measure(
                &ep.last.view,
                &ep.reference,
                &estimates(&ep.known, &ep.last.depths, &ep.desired_depths),
            )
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
        let limits = self.arm_model.as_ref().map_or(&[][..], |m| &m.limits[..]);
        observation_bounds(self.feature.as_ref(), &self.ranges, limits)
    }

    /// Whether `step` would take `action`: its length, finite numbers, and its bounds under the
    /// `reject` policy.
    pub fn check_action(&self, action: &[f64]) -> Result<(), EnvError> {
        Ok(check_action(action, &self.action_bounds(), self.spec.out_of_bounds)?)
    }

    /// Advances the episode by one control period.
    pub fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        let ep = self.episode.as_ref().ok_or(EnvError::NotReset)?;
        if ep.done {
            return Err(EnvError::EpisodeOver);
        }
        // The bounds once per step: checking and clipping read the same ones.
        let bounds = self.action_bounds();
        check_action(action, &bounds, self.spec.out_of_bounds)?;
        let (clipped, action_clipped) = clip_action(action, &bounds);
        let mut rng = self.rng.take().expect("an episode has an RNG");
        let mut ep = self.episode.take().expect("checked above");
        // The command applied now is the one sent `command_latency` periods ago.
        ep.pending_commands.push_back(clipped);
        let mut clipped = ep.pending_commands.pop_front().expect("just pushed");
        // A wrong hand-eye calibration: the twist moves the camera in a rotated frame.
        if let Some(f) = self.spec.fixed_errors.filter(|f| f.hand_eye != [0.0; 3]) {
            let r = rotation_from_theta_u(&Vector3::from(f.hand_eye));
            for part in clipped.chunks_exact_mut(3) {
                let turned = r * Vector3::from_column_slice(part);
                part.copy_from_slice(turned.as_slice());
            }
        }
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
        // v2 judges the true pose, whatever the controller's image says (v1 skips the work).
        let in_tolerance = ep.settling.is_some() && {
            let error = PoseError::of(&ep.plant.camera_pose(), &self.w_t_desired, self.ball_centre(&ep));
            ep.settling.as_mut().is_some_and(|s| s.observe(ep.k, error))
        };
        let reason = if let Some(c) = report.as_ref().and_then(|r| r.collision.clone()) {
            Some(Reason::Collision(c))
        } else if let Err(e) = &observed {
            Some(Reason::TargetLost(e.clone()))
        } else if report
            .as_ref()
            .is_some_and(|r| r.cond_j.is_nan() || r.cond_j > self.spec.max_cond_j)
        {
            Some(Reason::Singular)
        } else if match &ep.settling {
            Some(s) => s.settled(),
            None => observed.as_ref().is_ok_and(|(_, e)| e * e < self.spec.threshold),
        } {
            Some(Reason::Success)
        } else {
            None
        };
        // A lost target leaves the last image as the observation. The controller is given the
        // image taken `image_latency` periods ago.
        if let Ok((obs, e)) = observed {
            ep.e_norm = e;
            ep.pending_images.push_back(obs);
            if ep.pending_images.len() > ep.image_latency {
                ep.last = ep.pending_images.pop_front().expect("longer than the latency");
            }
        }
        let failed = reason.as_ref().is_some_and(Reason::is_failure);
        let terminated = reason.is_some();
        let truncated = !terminated && ep.k >= self.spec.max_steps;
        let reason = if truncated { Some(Reason::TimeLimit) } else { reason };
        ep.done = terminated || truncated;
        let r = reward(
            self.spec.reward,
            StepOutcome {
                e_norm: ep.e_norm,
                failed,
                succeeded: reason == Some(Reason::Success),
                steps_left: self.spec.max_steps.saturating_sub(ep.k - 1),
                settled: in_tolerance,
            },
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
        let fixes = fixes_orientation(&self.spec.target);
        Info {
            settle: ep
                .settling
                .as_ref()
                .filter(|_| ep.done)
                .map(|s| s.report(ep.k, self.spec.dt(), fixes)),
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

impl Env {
    /// The plain ball's centre in the world (None where the target fixes the whole pose): the
    /// point whose place in the camera frame v2 judges on a ball.
    fn ball_centre(&self, ep: &Episode) -> Option<Point3<f64>> {
        let ball = self
            .target
            .ball
            .as_ref()
            .filter(|_| !fixes_orientation(&self.spec.target))?;
        Some(ep.w_t_o * Point3::from(Vector3::from(ball.centre)))
    }
}

/// What the feature is computed with besides the image: the depths and the radius the
/// controller believes.
fn estimates(known: &Target, depths: &[f64], desired_depths: &[f64]) -> Estimates {
    Estimates {
        depths: depths.to_vec(),
        desired_depths: desired_depths.to_vec(),
        radius: known.ball.map_or(1.0, |b| b.radius),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::arm::UrdfSource;
    use crate::scenario::make_spec;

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
