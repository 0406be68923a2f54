//! SE(3) and SO(3) tools in f64: poses, the theta-u parameterisation, the twist exponential.
//!
//! Conventions (docs/conventions.md): a twist is `(v, omega)` expressed in the moving (camera) frame;
//! `aTb` maps coordinates in frame `b` to frame `a`.

mod pose;
mod theta_u;

pub use pose::{Pose, PoseVector, exp_twist, log_twist};
pub use theta_u::{rotation_angle, rotation_from_theta_u, sinc, skew, theta_u};
