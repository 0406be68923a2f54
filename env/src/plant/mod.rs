//! What moves the camera. FreeCamera: the camera is the robot (both papers' simulations). Arm: a
//! Rapier multibody with joint limits carrying the camera (docs/envs.md, The arm).

pub mod arm;
mod free_camera;

pub use arm::{Arm, ArmCommand, ArmConfig, ArmModel, ArmReport, Dynamics};
pub use free_camera::FreeCamera;
