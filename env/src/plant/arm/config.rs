//! The arm's config: how joints follow commands, the control and physics periods, the motors,
//! the damped least squares and the table, each with its default.

use super::UrdfSource;
use crate::geometry::PoseVector;
use serde::{Deserialize, Serialize};

/// How joints follow their commands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Dynamics {
    /// Joints track the commanded velocities exactly; limits are enforced here.
    #[default]
    Kinematic,
    /// Velocity motors with the URDF's torque limits, under gravity: the arm lags and sags.
    Dynamic,
}

/// Everything that defines an arm plant, as written in an env spec.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    #[serde(default)]
    pub urdf: UrdfSource,
    /// The link the camera is mounted on.
    #[serde(default = "tool0")]
    pub end_effector: String,
    /// fTc: the camera in the end-effector frame (optical axis along the flange's z by default).
    #[serde(default = "camera_mount")]
    pub hand_eye: PoseVector,
    #[serde(default)]
    pub dynamics: Dynamics,
    /// Control period (s): one env step.
    #[serde(default = "period")]
    pub control_period: f64,
    /// Length of one Rapier step (s, dynamic mode): a period is round(control_period /
    /// physics_dt) steps. 20 ms is the longest step at which the stiff drives stay accurate.
    #[serde(default = "physics_dt")]
    pub physics_dt: f64,
    /// Rapier solver iterations per physics step (dynamic mode).
    #[serde(default = "one")]
    pub solver_iterations: usize,
    /// Drive stiffness (N m/rad) on the integrated velocity command q_ref (dynamic mode).
    #[serde(default = "motor_stiffness")]
    pub motor_stiffness: f64,
    /// Drive damping (N m s/rad): torque = k (q_ref - q) + d (q_dot* - q_dot), clipped to the effort limit.
    #[serde(default = "motor_damping")]
    pub motor_damping: f64,
    /// Deceleration (rad/s^2) the drives allow themselves before a position limit (dynamic mode):
    /// an arm with inertia cannot stop dead at a limit, so the command slows down as the limit
    /// nears, |q_dot| <= sqrt(2 a d), as industrial controllers do. Kinematic joints stop dead.
    #[serde(default = "braking")]
    pub braking: f64,
    /// Damping of the least-squares camera-twist mapping.
    #[serde(default = "dls_damping")]
    pub dls_damping: f64,
    /// Joint configuration at which the camera is at its desired pose (the built-in arm's home
    /// looks straight down); zeros for a user's URDF when absent.
    #[serde(default)]
    pub home: Option<Vec<f64>>,
    /// z of the table's top face in the base frame (m); None: no table.
    #[serde(default = "table_top")]
    pub table_top: Option<f64>,
}

fn tool0() -> String {
    "tool0".into()
}
fn camera_mount() -> PoseVector {
    PoseVector {
        t: [0.0, 0.0, 0.03],
        tu: [0.0, 0.0, 0.0],
    }
}
fn period() -> f64 {
    0.04
}
fn physics_dt() -> f64 {
    0.02
}
fn one() -> usize {
    1
}
fn motor_stiffness() -> f64 {
    5e4
}
fn motor_damping() -> f64 {
    1000.0
}
fn braking() -> f64 {
    10.0
}
fn dls_damping() -> f64 {
    1e-3
}
fn table_top() -> Option<f64> {
    Some(-0.07)
}

impl ArmConfig {
    /// Rapier steps per control period.
    pub fn substeps(&self) -> usize {
        ((self.control_period / self.physics_dt).round() as usize).max(1)
    }
}

impl Default for ArmConfig {
    fn default() -> Self {
        serde_json::from_str("{}").expect("every field has a default")
    }
}

/// The built-in arm's home: shoulder up, elbow bent, flange (and camera) looking straight down.
pub const UR5E_HOME: [f64; 6] = [
    0.0,
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_2,
    0.0,
];
