//! What moves the camera. FreeCamera: the camera is the robot (both papers' simulations). Arm: a
//! Rapier multibody with joint limits carrying the camera (DESIGN §3).

pub mod arm;
mod free_camera;

pub use arm::{Arm, ArmCommand, ArmConfig, ArmModel, ArmReport, Dynamics};
pub use free_camera::FreeCamera;
