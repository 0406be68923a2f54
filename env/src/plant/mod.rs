//! What moves the camera. FreeCamera: the camera is the robot (both papers' simulations); the arm
//! (a Rapier multibody) comes with the arm issue.

mod free_camera;

pub use free_camera::FreeCamera;
