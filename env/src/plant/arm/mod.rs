//! The arm plant: a Rapier reduced-coordinates multibody (read from a URDF) carrying the camera
//! on its flange, with joint position, velocity and torque limits (docs/envs.md, The arm).
//!
//! One control period takes joint velocities (a camera twist is mapped to them first, see
//! [`jacobian`]), shapes them to the limits, and then either integrates them exactly
//! (`kinematic`, as ViSP's simulated Viper850) or hands them to torque-limited velocity motors
//! and steps the physics under gravity (`dynamic`). Collisions of the moving links with the
//! table and the target are detected after each period.
//!
//! Past 500 lines on purpose: `Arm` is one Rapier world and the one period that steps it; its
//! command shaping, motor set-up and limit rows share the world's handles and the invariants of
//! a period, which a split would scatter. Its config, model, Jacobian, collisions and IK have
//! their own files.

mod collision;
mod config;
mod jacobian;
mod model;
mod reach;

pub use collision::Obstacle;
pub use config::{ArmConfig, Dynamics, UR5E_HOME};
pub use jacobian::TaskJacobian;
pub use model::{ArmError, ArmModel, JointLimits, UR5E_URDF, UrdfSource, pose_from_rapier};

use crate::geometry::Pose;
use nalgebra::{DVector, Vector6};
use rapier3d::prelude::*;
use serde::Serialize;
use std::sync::Arc;

/// A joint command, before shaping to the limits.
#[derive(Clone, Debug, PartialEq)]
pub enum ArmCommand {
    /// (v, w) of the camera, in the camera frame.
    CameraTwist(Vector6<f64>),
    JointVelocities(DVector<f64>),
}

/// What one control period did, reported in the env's info.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ArmReport {
    pub q: Vec<f64>,
    pub q_dot: Vec<f64>,
    /// The joint velocities sent after shaping.
    pub q_dot_command: Vec<f64>,
    /// Joints whose command was cut to stay inside their position limits.
    pub joint_limits: Vec<bool>,
    /// The common factor the joint velocities were divided by to respect their limits (>= 1).
    pub saturation: f64,
    /// sqrt(det(J J^T)) of the camera Jacobian at the end of the period.
    pub manipulability: f64,
    /// Condition number of the camera Jacobian at the end of the period.
    pub cond_j: f64,
    /// The obstacle a moving link touches at the end of the period.
    pub collision: Option<String>,
}

impl ArmReport {
    /// The keys of the arm's info on every transport, in order (serde's field names).
    pub const KEYS: [&'static str; 8] = [
        "q",
        "q_dot",
        "q_dot_command",
        "joint_limits",
        "saturation",
        "manipulability",
        "cond_j",
        "collision",
    ];
}

/// One arm in its world.
pub struct Arm {
    model: Arc<ArmModel>,
    pub config: ArmConfig,
    hand_eye: Pose,
    world: PhysicsWorld,
    mb: MultibodyJointHandle,
    /// Multibody link id and assembly id of each controlled joint, root first.
    links: Vec<usize>,
    dofs: Vec<usize>,
    /// Rapier's own position limits of each controlled joint (f32), as the solver reads them.
    rapier_limits: Vec<Option<[f32; 2]>>,
    ee: usize,
    /// The centre of mass of the camera's link, in that link's frame.
    ee_com: rapier3d::math::Vector,
    arm_colliders: Vec<(ColliderHandle, usize)>,
    obstacles: Vec<(ColliderHandle, String)>,
    q: Vec<f64>,
    q_dot: Vec<f64>,
    /// The drives' reference: the integral of the commanded joint velocities (dynamic mode).
    q_ref: Vec<f64>,
    jacobian: TaskJacobian,
}

impl Arm {
    /// Builds the world: the arm at configuration `q`, the table, and `obstacles`.
    pub fn new(model: Arc<ArmModel>, config: ArmConfig, obstacles: &[Obstacle], q: &[f64]) -> Result<Self, ArmError> {
        let bad = |m: &str| Err(ArmError::Invalid(m.to_string()));
        if !(config.control_period > 0.0 && config.control_period <= 1.0) {
            return bad("control_period must be in (0, 1] s");
        }
        if !(config.physics_dt > 0.0 && config.control_period / config.physics_dt <= 1000.0) {
            return bad("physics_dt must be positive, at most 1000 steps per control period");
        }
        if !(1..=50).contains(&config.solver_iterations) {
            return bad("solver_iterations must be in 1..=50");
        }
        // Bounds the work of one env step (a UR5e period at this bound takes about 0.4 s).
        if config.substeps() * config.solver_iterations > 1000 {
            return bad("a control period is at most 1000 solver passes (Rapier steps x solver_iterations)");
        }
        let gains = [
            config.motor_stiffness,
            config.motor_damping,
            config.dls_damping,
            config.braking,
        ];
        if !gains.iter().all(|g| *g >= 0.0 && g.is_finite()) {
            return bad("motor_stiffness, motor_damping, braking and dls_damping must be finite and non-negative");
        }
        if q.len() != model.dof() || q.iter().any(|x| !x.is_finite()) {
            return Err(ArmError::Invalid(format!(
                "a configuration needs {} finite joint angles",
                model.dof()
            )));
        }
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = (config.control_period / config.substeps() as f64) as f32;
        world.integration_parameters.num_solver_iterations = config.solver_iterations;
        let robot = model.robot.clone();
        let handles = robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            rapier3d_urdf::UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let handle_of = |k: usize| {
            handles.joints[k]
                .joint
                .ok_or_else(|| ArmError::Invalid("a joint did not load".into()))
        };
        let mb = handle_of(model.chain[0])?;
        let link_of = |w: &PhysicsWorld, h| w.multibody_joints.get(h).map(|(_, l)| l);
        let mut links = Vec::new();
        for &k in &model.chain {
            links.push(
                link_of(&world, handle_of(k)?).ok_or_else(|| ArmError::Invalid("joint not in the multibody".into()))?,
            );
        }
        let ee_body = handles.links[model.ee_link].body;
        let ee = world
            .multibody_joints
            .rigid_body_link(ee_body)
            .map(|l| l.id)
            .ok_or_else(|| ArmError::Invalid("the end effector is not in the multibody".into()))?;
        let ee_com = world.bodies[ee_body].local_center_of_mass();
        // Collisions are found by our own tests after each period (collision.rs), so the
        // solver does no contact work: the arm's colliders take part in no Rapier pair.
        let mut arm_colliders = Vec::new();
        for link in &handles.links {
            let id = world.multibody_joints.rigid_body_link(link.body).map(|l| l.id);
            for c in &link.colliders {
                world.colliders[c.handle].set_enabled(false);
                if let Some(id) = id.filter(|id| *id != 0) {
                    arm_colliders.push((c.handle, id));
                }
            }
        }
        let mut all = Vec::new();
        if let Some(top) = config.table_top {
            all.push(Obstacle::table(top));
        }
        all.extend(obstacles.iter().cloned());
        let obstacles = all.into_iter().map(|o| o.insert(&mut world)).collect();
        let (dofs, rapier_limits) = {
            let (m, _) = world.multibody_joints.get_mut(mb).expect("just inserted");
            m.forward_kinematics(&world.bodies, true);
            let dofs = links.iter().map(|&l| m.link(l).expect("link").assembly_id()).collect();
            let limits = links
                .iter()
                .map(|&l| {
                    let data = &m.link(l).expect("link").joint().data;
                    data.limits(JointAxis::AngX).map(|x| [x.min, x.max])
                })
                .collect();
            (dofs, limits)
        };
        let hand_eye = config.hand_eye.to_pose();
        let n = model.dof();
        let mut arm = Self {
            model,
            config,
            hand_eye,
            world,
            mb,
            links,
            dofs,
            rapier_limits,
            ee,
            ee_com,
            arm_colliders,
            obstacles,
            q: vec![0.0; n],
            q_dot: vec![0.0; n],
            q_ref: vec![0.0; n],
            jacobian: TaskJacobian {
                j: nalgebra::DMatrix::zeros(6, n),
            },
        };
        arm.set_configuration(q);
        if arm.config.dynamics == Dynamics::Dynamic {
            arm.configure_motors();
        }
        Ok(arm)
    }

    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    pub fn q(&self) -> &[f64] {
        &self.q
    }

    pub fn q_dot(&self) -> &[f64] {
        &self.q_dot
    }

    fn multibody(&self) -> &Multibody {
        self.world.multibody_joints.get(self.mb).expect("the arm's multibody").0
    }

    fn multibody_mut(&mut self) -> &mut Multibody {
        multibody_mut(&mut self.world, self.mb)
    }

    /// Puts the joints at `q` at rest and updates the link poses (resets and IK).
    pub fn set_configuration(&mut self, q: &[f64]) {
        let (links, dofs) = (self.links.clone(), self.dofs.clone());
        let m = self.multibody_mut();
        let mut disp = vec![0.0f32; m.ndofs()];
        for ((&l, &d), &qi) in links.iter().zip(&dofs).zip(q) {
            disp[d] = qi as f32 - m.link(l).expect("link").joint().coords()[3];
        }
        m.apply_displacements(&disp);
        m.generalized_velocity_mut().fill(0.0);
        self.refresh();
        self.q_dot.iter_mut().for_each(|v| *v = 0.0);
        // Keep the exact f64 angles (Rapier holds them rounded to f32).
        self.q.copy_from_slice(q);
        self.q_ref.copy_from_slice(q);
    }

    /// Forward kinematics and Jacobians at the current coordinates; rigid bodies follow.
    fn refresh(&mut self) {
        self.refresh_poses();
        self.jacobian = self.jacobian_of_pose();
    }

    fn refresh_poses(&mut self) {
        let PhysicsWorld {
            multibody_joints,
            bodies,
            ..
        } = &mut self.world;
        let (m, _) = multibody_joints.get_mut(self.mb).expect("the arm's multibody");
        m.forward_kinematics(bodies, false);
        m.update_rigid_bodies(bodies, false);
    }

    fn configure_motors(&mut self) {
        let links = self.links.clone();
        let limits = self.model.limits.clone();
        let m = self.multibody_mut();
        for (&l, lim) in links.iter().zip(&limits) {
            let data = &mut m.link_mut(l).expect("link").joint.data;
            data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            data.set_motor_max_force(JointAxis::AngX, lim.effort as f32);
        }
    }

    /// wTe: the end-effector frame in the base (world) frame.
    pub fn end_effector_pose(&self) -> Pose {
        pose_from_rapier(self.multibody().link(self.ee).expect("ee link").local_to_world()) * self.model.ee_offset
    }

    /// The origin of every link frame in the world, root first (for drawing the arm).
    pub fn link_origins(&self) -> Vec<[f64; 3]> {
        self.multibody()
            .links()
            .map(|l| {
                let t = pose_from_rapier(l.local_to_world()).translation.vector;
                [t.x, t.y, t.z]
            })
            .collect()
    }

    /// wTc: the camera in the world frame.
    pub fn camera_pose(&self) -> Pose {
        self.end_effector_pose() * self.hand_eye
    }

    /// The camera-point Jacobian, 6 x n, in the camera frame: v_c = J q_dot (kept up to date
    /// with the configuration).
    pub fn jacobian(&self) -> &TaskJacobian {
        &self.jacobian
    }

    /// The Jacobian at the current configuration displaced by `dq` (the state is not touched):
    /// Rapier's forward kinematics of the camera's branch, whose linear rows are at the link's
    /// centre of mass, moved to the camera point.
    fn jacobian_at(&self, dq: &[f64]) -> TaskJacobian {
        let m = self.multibody();
        let mut disp = vec![0.0f32; m.ndofs()];
        for (&a, x) in self.dofs.iter().zip(dq) {
            disp[a] = *x as f32;
        }
        let mut body = nalgebra::Matrix6xX::<f32>::zeros(m.ndofs());
        let link = m.forward_kinematics_single_link(&self.world.bodies, self.ee, Some(&disp), Some(&mut body));
        self.camera_jacobian(&body, &link)
    }

    /// The Jacobian at the current configuration from what Rapier's last forward kinematics of
    /// the whole multibody left (every caller runs one after the coordinates change): the same
    /// numbers as `jacobian_at` with no displacement, without recomputing the branch.
    fn jacobian_of_pose(&self) -> TaskJacobian {
        let m = self.multibody();
        let link = m.link(self.ee).expect("ee link");
        self.camera_jacobian(m.body_jacobian(self.ee), link.local_to_world())
    }

    /// The camera-point Jacobian from the camera link's body Jacobian and pose.
    fn camera_jacobian(&self, body: &nalgebra::Matrix6xX<f32>, link: &rapier3d::math::Pose) -> TaskJacobian {
        let link = pose_from_rapier(link);
        let c = self.ee_com;
        let com = link * nalgebra::Point3::new(c.x as f64, c.y as f64, c.z as f64);
        let w_t_c = link * self.model.ee_offset * self.hand_eye;
        TaskJacobian::from_com_jacobian(body, &self.dofs, &com.coords, &w_t_c)
    }

    /// Joint velocities for a command: the camera twist through damped least squares, then one
    /// common factor for the velocity limits, then a per-joint cut at the position limits.
    ///
    /// A twist is held over the whole period, as a robot's own controller holds it: the joint
    /// velocities are those that realise it at the middle of the period (J evaluated at
    /// q + q_dot0 T/2), so that the camera follows the twist to second order in T.
    fn shape(&self, command: &ArmCommand) -> (Vec<f64>, f64, Vec<bool>) {
        let t = self.config.control_period;
        let raw: Vec<f64> = match command {
            ArmCommand::CameraTwist(v) => {
                let mu = self.config.dls_damping;
                let half: Vec<f64> = self.jacobian().dls(v, mu).iter().map(|x| x * t / 2.0).collect();
                self.jacobian_at(&half).dls(v, mu).iter().copied().collect()
            }
            ArmCommand::JointVelocities(qd) => qd.iter().copied().collect(),
        };
        let limits = &self.model.limits;
        let saturation = raw
            .iter()
            .zip(limits)
            .map(|(v, l)| v.abs() / l.velocity)
            .fold(1.0, f64::max);
        let mut hit = vec![false; raw.len()];
        let brake = match self.config.dynamics {
            Dynamics::Kinematic => f64::INFINITY,
            Dynamics::Dynamic => self.config.braking,
        };
        let q_dot = raw
            .iter()
            .zip(limits)
            // The drives' reference, so that it never passes a limit (it is q in kinematic mode).
            .zip(&self.q_ref)
            .zip(&mut hit)
            .map(|(((v, l), q), h)| {
                let v = v / saturation;
                let stop = |d: f64| (2.0 * brake * d.max(0.0)).sqrt();
                let (lo, hi) = (
                    ((l.lower - q) / t).max(-stop(q - l.lower)),
                    ((l.upper - q) / t).min(stop(l.upper - q)),
                );
                *h = v < lo || v > hi;
                v.clamp(lo.min(0.0), hi.max(0.0))
            })
            .collect();
        (q_dot, saturation, hit)
    }

    /// The report of the arm at rest where it stands (the info of a reset): no command, no limit
    /// cut.
    pub fn report_at_rest(&self) -> ArmReport {
        let (manipulability, cond_j) = self.jacobian().manipulability_and_condition();
        let n = self.q.len();
        ArmReport {
            q: self.q.clone(),
            q_dot: self.q_dot.clone(),
            q_dot_command: vec![0.0; n],
            joint_limits: vec![false; n],
            saturation: 1.0,
            manipulability,
            cond_j,
            collision: self.collision(),
        }
    }

    /// One control period.
    pub fn step(&mut self, command: &ArmCommand) -> ArmReport {
        let (q_dot, saturation, joint_limits) = self.shape(command);
        match self.config.dynamics {
            Dynamics::Kinematic => {
                let t = self.config.control_period;
                let q: Vec<f64> = self.q.iter().zip(&q_dot).map(|(q, v)| q + v * t).collect();
                self.set_configuration(&q);
                self.q_dot.copy_from_slice(&q_dot);
            }
            Dynamics::Dynamic => self.step_dynamics(&q_dot),
        }
        let (manipulability, cond_j) = self.jacobian().manipulability_and_condition();
        ArmReport {
            q: self.q.clone(),
            q_dot: self.q_dot.clone(),
            q_dot_command: q_dot,
            joint_limits,
            saturation,
            manipulability,
            cond_j,
            collision: self.collision(),
        }
    }

    /// The drives: a stiff position loop on the integrated command plus velocity feed-forward, as
    /// a velocity-controlled industrial arm runs them; the torque is clipped to the effort limits.
    /// Gravity is not compensated: at rest the arm sags a few milliradians, as Rapier's implicit
    /// drive holds it (0.007 rad at the shoulder at home with the defaults).
    fn step_dynamics(&mut self, q_dot: &[f64]) {
        let (k, d) = (self.config.motor_stiffness as f32, self.config.motor_damping as f32);
        let n = self.config.substeps();
        let h = self.config.control_period / n as f64;
        let model = self.model.clone();
        let limits = &model.limits;
        let joints = self.links.len();
        let inv_dt = self.world.integration_parameters.inv_dt();
        let mut before = Vec::with_capacity(joints);
        let mut fix = Vec::new();
        for _ in 0..n {
            let m = multibody_mut(&mut self.world, self.mb);
            before.clear();
            for (((&l, v), r), rapier) in self
                .links
                .iter()
                .zip(q_dot)
                .zip(&mut self.q_ref)
                .zip(&self.rapier_limits)
            {
                *r += v * h;
                let joint = &mut m.link_mut(l).expect("link").joint;
                let c = joint.coords()[3];
                before.push(c);
                joint.data.set_motor(JointAxis::AngX, *r as f32, *v as f32, k, d);
                if let Some(lim) = rapier {
                    limit_row_where_it_acts(&mut joint.data, *lim, c, *v as f32, inv_dt);
                }
            }
            self.world.step();
            // The drives' velocity limit holds on the motion itself: a joint that moved farther
            // than its rating allows in this step is put back at the limit of that motion.
            let m = multibody_mut(&mut self.world, self.mb);
            fix.clear();
            fix.resize(m.ndofs(), 0.0f32);
            let mut clamped = false;
            for (((&l, &a), lim), b) in self.links.iter().zip(&self.dofs).zip(limits).zip(&before) {
                let max = (lim.velocity * h) as f32;
                let moved = angle(m, l) - b;
                if moved.abs() > max {
                    fix[a] = moved.clamp(-max, max) - moved;
                    clamped = true;
                }
                let mut v = m.generalized_velocity_mut();
                v[a] = v[a].clamp(-lim.velocity as f32, lim.velocity as f32);
            }
            if clamped {
                m.apply_displacements(&fix);
                self.refresh_poses();
            }
        }
        // The pipeline's last act was the forward kinematics of the new coordinates.
        self.jacobian = self.jacobian_of_pose();
        // q_dot is the motion over the period: Rapier keeps the velocity without its
        // position-correction part, which is not how fast the joint moved.
        let t = self.config.control_period;
        let m = self.world.multibody_joints.get(self.mb).expect("the arm's multibody").0;
        for ((q, q_dot), &l) in self.q.iter_mut().zip(&mut self.q_dot).zip(&self.links) {
            let new = angle(m, l) as f64;
            *q_dot = (new - *q) / t;
            *q = new;
        }
    }

    /// The first obstacle a moving link intersects, if any.
    pub fn collision(&self) -> Option<String> {
        let m = self.multibody();
        collision::first_contact(&self.world.colliders, m, &self.arm_colliders, &self.obstacles)
    }
}

/// Gives Rapier's solver the position-limit row of one revolute joint only on a Rapier step where
/// that row can act. Rapier builds the row on every step, with a solve against the mass matrix,
/// and the row bounds its impulse to zero unless the joint starts the step outside its limits;
/// the limits also cap the motor's target velocity at what reaches them within the step. Where
/// neither holds (`c` strictly inside, `target_vel` strictly inside that cap, both computed as
/// Rapier computes them) the row adds exactly nothing, and leaving it out saves its solve.
fn limit_row_where_it_acts(data: &mut GenericJoint, [lo, hi]: [f32; 2], c: f32, target_vel: f32, inv_dt: f32) {
    let inert = lo < c && c < hi && (lo - c) * inv_dt < target_vel && target_vel < (hi - c) * inv_dt;
    if inert {
        data.limit_axes.remove(JointAxesMask::ANG_X);
    } else {
        data.set_limits(JointAxis::AngX, [lo, hi]);
    }
}

/// Rapier's angle of the revolute joint of link `l` (f32).
fn angle(m: &Multibody, l: usize) -> f32 {
    m.link(l).expect("link").joint().coords()[3]
}

/// The arm's multibody in its world (a borrow of the world alone, so that the arm's other
/// fields stay readable beside it).
fn multibody_mut(world: &mut PhysicsWorld, mb: MultibodyJointHandle) -> &mut Multibody {
    world.multibody_joints.get_mut(mb).expect("the arm's multibody").0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Which position-limit rows Rapier's solver gets.
    #[derive(Clone, Copy, PartialEq)]
    enum Rows {
        /// The shipped arm: only where they can act.
        WhereTheyAct,
        /// Rapier as loaded: every row on every step.
        Every,
        /// None at all.
        None,
    }

    fn arm(config: &ArmConfig, rows: Rows) -> Arm {
        let model = Arc::new(ArmModel::load(&UrdfSource::Ur5e, "tool0").unwrap());
        let mut arm = Arm::new(model, config.clone(), &[], &UR5E_HOME).unwrap();
        if rows != Rows::WhereTheyAct {
            // Rapier's limits left as they are, never touched by the step.
            arm.rapier_limits.iter_mut().for_each(|l| *l = None);
        }
        if rows == Rows::None {
            let links = arm.links.clone();
            let m = arm.multibody_mut();
            for l in links {
                m.link_mut(l)
                    .unwrap()
                    .joint
                    .data
                    .limit_axes
                    .remove(JointAxesMask::ANG_X);
            }
        }
        arm
    }

    /// Rapier's own state of the arm: joint coordinates and generalized velocities, as bits.
    fn state(arm: &Arm) -> Vec<u32> {
        let m = arm.multibody();
        let coords = arm.links.iter().map(|&l| angle(m, l));
        coords
            .chain(m.generalized_velocity().iter().copied())
            .map(f32::to_bits)
            .collect()
    }

    /// Pushed past the upper limits, then the lower ones, then random commands: the rows act
    /// near the limits (the arm without them ends elsewhere), and the shipped arm, which leaves
    /// them out elsewhere, stays bit for bit on the arm that always has them.
    #[test]
    fn leaving_out_limit_rows_that_cannot_act_changes_no_bit() {
        let dynamic = |control_period| ArmConfig {
            dynamics: Dynamics::Dynamic,
            control_period,
            ..ArmConfig::default()
        };
        // Two 20 ms Rapier steps per period, and one (as the ArmDynamic envs run).
        for config in [dynamic(0.04), dynamic(0.02)] {
            let (mut shipped, mut every, mut none) = (
                arm(&config, Rows::WhereTheyAct),
                arm(&config, Rows::Every),
                arm(&config, Rows::None),
            );
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let mut differs = false;
            for k in 0..600 {
                let v: Vec<f64> = match k {
                    0..200 => vec![3.0; 6],
                    200..400 => vec![-3.0; 6],
                    _ => (0..6).map(|_| rng.random_range(-3.0..3.0)).collect(),
                };
                let c = ArmCommand::JointVelocities(DVector::from_vec(v));
                let (a, b, n) = (shipped.step(&c), every.step(&c), none.step(&c));
                assert_eq!(
                    state(&shipped),
                    state(&every),
                    "step {k}, period {}",
                    config.control_period
                );
                assert_eq!(a.q, b.q);
                assert_eq!(a.q_dot, b.q_dot);
                differs |= n.q != b.q;
            }
            assert!(differs, "period {}: the limit rows acted", config.control_period);
        }
    }
}
