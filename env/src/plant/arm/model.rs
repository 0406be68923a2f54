//! An arm read from a URDF: the Rapier robot, which joints the camera rides on, their limits,
//! and where the end-effector frame sits on its Rapier link.

use crate::geometry::Pose;
use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::{RigidBodyBuilder, RigidBodyType};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot, urdf_rs};
use serde::{Deserialize, Serialize};

/// The project's UR5e-class arm, written by scripts/make-urdf.py from Universal Robots' published
/// UR5e DH parameters, link masses, joint speed and torque limits.
pub const UR5E_URDF: &str = include_str!("../../../assets/ur5e.urdf");

/// The largest URDF text read, its most joints, and the most joints the camera may ride on: a
/// step's and a reset's work grow with the joints, so a long chain must not stall a server.
pub const MAX_URDF_BYTES: usize = 256 * 1024;
pub const MAX_JOINTS: usize = 64;
pub const MAX_DOF: usize = 12;

/// Where an arm's URDF comes from.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum UrdfSource {
    /// The built-in UR5e-class arm.
    #[default]
    Ur5e,
    /// A user's URDF text (primitive shapes only; meshes are not loaded).
    Text(String),
}

/// Why an arm cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ArmError {
    #[error("invalid URDF: {0}")]
    Urdf(String),
    #[error("the URDF has no link named {0:?}")]
    NoSuchLink(String),
    #[error(
        "joint {0:?} is not a revolute joint with limits (continuous, prismatic and floating joints are not supported)"
    )]
    UnsupportedJoint(String),
    #[error("joint {0:?} needs positive velocity and effort limits and lower < upper")]
    BadLimits(String),
    #[error("the end-effector link {0:?} is not moved by any joint")]
    NoJoints(String),
    #[error("invalid arm config: {0}")]
    Invalid(String),
}

/// Limits of one controlled joint, from the URDF's `<limit>`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    /// rad/s
    pub velocity: f64,
    /// N m
    pub effort: f64,
}

/// A parsed arm, shared by every episode that uses it (the world is rebuilt from it at reset).
#[derive(Clone, Debug)]
pub struct ArmModel {
    pub robot: UrdfRobot,
    /// Index in `robot.links` of the link that carries the end-effector frame.
    pub ee_link: usize,
    /// The end-effector frame on that link (non-identity when empty fixed links were squeezed).
    pub ee_offset: Pose,
    /// `robot.joints` indices of the joints from the root to the end effector, root first.
    pub chain: Vec<usize>,
    pub names: Vec<String>,
    pub limits: Vec<JointLimits>,
}

impl ArmModel {
    pub fn load(source: &UrdfSource, end_effector: &str) -> Result<Self, ArmError> {
        let text = match source {
            UrdfSource::Ur5e => UR5E_URDF,
            UrdfSource::Text(t) => t.as_str(),
        };
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            // A sleeping arm ignores new motor targets.
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..Default::default()
        };
        if text.len() > MAX_URDF_BYTES {
            return Err(ArmError::Urdf(format!("a URDF is at most {MAX_URDF_BYTES} bytes")));
        }
        // rapier3d-urdf panics on some malformed graphs (e.g. a joint naming a missing link);
        // check what it indexes first so that bad input is an error.
        let parsed = urdf_rs::read_from_string(text).map_err(|e| ArmError::Urdf(e.to_string()))?;
        for j in &parsed.joints {
            for l in [&j.parent.link, &j.child.link] {
                if !parsed.links.iter().any(|k| &k.name == l) {
                    return Err(ArmError::Urdf(format!("joint {:?} names a missing link {l:?}", j.name)));
                }
            }
        }
        is_a_tree(&parsed)?;
        numbers_are_sound(&parsed)?;
        let (robot, urdf) =
            UrdfRobot::from_str(text, options, std::path::Path::new(".")).map_err(|e| ArmError::Urdf(e.to_string()))?;
        let ee_urdf = urdf
            .links
            .iter()
            .position(|l| l.name == end_effector)
            .ok_or_else(|| ArmError::NoSuchLink(end_effector.to_string()))?;
        // Walk up from the end effector: compose the fixed joints of squeezed links, collect
        // the movable joints.
        let mut ee_offset = Pose::identity();
        let mut at = ee_urdf;
        let ee_link = loop {
            if let Some(k) = robot.links.iter().position(|l| l.urdf_link_index == at) {
                break k;
            }
            let j = urdf
                .joints
                .iter()
                .find(|j| j.child.link == urdf.links[at].name)
                .ok_or_else(|| ArmError::NoJoints(end_effector.to_string()))?;
            ee_offset = urdf_pose(&j.origin) * ee_offset;
            at = urdf.links.iter().position(|l| l.name == j.parent.link).unwrap_or(at);
        };
        let mut chain = Vec::new();
        let mut link = ee_link;
        while let Some(k) = robot.joints.iter().position(|j| j.link2 == link) {
            let j = &urdf.joints[robot.joints[k].source_urdf_joint_index()];
            match j.joint_type {
                urdf_rs::JointType::Fixed => {}
                urdf_rs::JointType::Revolute => chain.push(k),
                _ => return Err(ArmError::UnsupportedJoint(j.name.clone())),
            }
            link = robot.joints[k].link1;
        }
        chain.reverse();
        if chain.is_empty() {
            return Err(ArmError::NoJoints(end_effector.to_string()));
        }
        if chain.len() > MAX_DOF {
            return Err(ArmError::Invalid(format!(
                "the camera rides on {} joints; at most {MAX_DOF}",
                chain.len()
            )));
        }
        if robot.links[link].body.body_type() != RigidBodyType::Fixed {
            return Err(ArmError::Invalid("the arm's root link is not fixed".into()));
        }
        let mut names = Vec::new();
        let mut limits = Vec::new();
        for &k in &chain {
            let j = &urdf.joints[robot.joints[k].source_urdf_joint_index()];
            let l = JointLimits {
                lower: j.limit.lower,
                upper: j.limit.upper,
                velocity: j.limit.velocity,
                effort: j.limit.effort,
            };
            if !(l.lower < l.upper && l.velocity > 0.0 && l.effort > 0.0 && l.lower.is_finite() && l.upper.is_finite())
            {
                return Err(ArmError::BadLimits(j.name.clone()));
            }
            names.push(j.name.clone());
            limits.push(l);
        }
        Ok(Self {
            robot,
            ee_link,
            ee_offset,
            chain,
            names,
            limits,
        })
    }

    pub fn dof(&self) -> usize {
        self.chain.len()
    }
}

/// A URDF's joints must form a tree: each link the child of one joint at most, and no chain
/// of parents that comes back on itself. rapier3d-urdf panics on a link with two parents, and
/// walks a loop without end (or until memory runs out).
fn is_a_tree(urdf: &urdf_rs::Robot) -> Result<(), ArmError> {
    if urdf.joints.len() > MAX_JOINTS {
        return Err(ArmError::Urdf(format!("a URDF has at most {MAX_JOINTS} joints")));
    }
    let mut parent = std::collections::BTreeMap::new();
    for j in &urdf.joints {
        if let Some(first) = parent.insert(j.child.link.as_str(), j) {
            return Err(ArmError::Urdf(format!(
                "link {:?} is the child of two joints ({:?} and {:?})",
                j.child.link, first.name, j.name
            )));
        }
    }
    for link in &urdf.links {
        // With one parent per link, a walk up that takes more steps than there are joints
        // has gone round a loop.
        let mut at = link.name.as_str();
        for _ in 0..=urdf.joints.len() {
            match parent.get(at) {
                Some(j) => at = &j.parent.link,
                None => break,
            }
        }
        if parent.contains_key(at) {
            return Err(ArmError::Urdf(format!(
                "the joints form a loop through link {:?}",
                link.name
            )));
        }
    }
    Ok(())
}

/// Finite poses, axes and inertias, and shapes of positive size: parry asserts on a negative
/// cylinder (a panic), and a NaN mass or offset makes every later observation NaN.
fn numbers_are_sound(urdf: &urdf_rs::Robot) -> Result<(), ArmError> {
    let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
    let pose = |p: &urdf_rs::Pose| finite(&p.xyz.0) && finite(&p.rpy.0);
    let positive = |x: &[f64]| x.iter().all(|v| *v > 0.0 && v.is_finite());
    let shape = |g: &urdf_rs::Geometry| match g {
        urdf_rs::Geometry::Box { size } => positive(&size.0),
        urdf_rs::Geometry::Cylinder { radius, length } => positive(&[*radius, *length]),
        urdf_rs::Geometry::Capsule { radius, length } => positive(&[*radius]) && *length >= 0.0 && length.is_finite(),
        urdf_rs::Geometry::Sphere { radius } => positive(&[*radius]),
        urdf_rs::Geometry::Mesh { scale, .. } => scale.as_ref().is_none_or(|s| finite(&s.0)),
    };
    let bad = |what: String| Err(ArmError::Urdf(what));
    for l in &urdf.links {
        let i = &l.inertial;
        let m = &i.inertia;
        let inertia = [m.ixx, m.ixy, m.ixz, m.iyy, m.iyz, m.izz];
        if !(i.mass.value >= 0.0 && i.mass.value.is_finite() && finite(&inertia) && pose(&i.origin)) {
            return bad(format!(
                "link {:?}: its mass, inertia and their origin must be finite (mass >= 0)",
                l.name
            ));
        }
        let shapes = l.collision.iter().map(|c| (&c.origin, &c.geometry));
        if !shapes
            .chain(l.visual.iter().map(|v| (&v.origin, &v.geometry)))
            .all(|(o, g)| pose(o) && shape(g))
        {
            return bad(format!(
                "link {:?}: every shape needs a finite origin and a positive, finite size",
                l.name
            ));
        }
    }
    for j in &urdf.joints {
        if !(pose(&j.origin) && finite(&j.axis.xyz.0) && j.axis.xyz.0.iter().any(|v| *v != 0.0)) {
            return bad(format!(
                "joint {:?}: its origin and axis must be finite, the axis not zero",
                j.name
            ));
        }
    }
    Ok(())
}

fn urdf_pose(p: &urdf_rs::Pose) -> Pose {
    let [r, pi, y] = p.rpy.0;
    let rot = nalgebra::Rotation3::from_euler_angles(r, pi, y);
    Pose::from_parts(Translation3::from(Vector3::from(p.xyz.0)), rot)
}

/// A Rapier (f32, glam) pose in f64: the one conversion at the plant boundary.
pub fn pose_from_rapier(p: &rapier3d::math::Pose) -> Pose {
    let q = p.rotation;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(q.w as f64, q.x as f64, q.y as f64, q.z as f64));
    let t = p.translation;
    Pose::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        q.to_rotation_matrix(),
    )
}
