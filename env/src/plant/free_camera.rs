//! A free-flying camera integrated exactly, as ViSP's vpSimulatorCamera.

use crate::geometry::{Pose, exp_twist};
use nalgebra::Vector6;

/// The camera pose wTc, moved by a constant body twist over each period: wTc <- wTc exp(v dt).
#[derive(Clone, Debug, PartialEq)]
pub struct FreeCamera {
    pub w_t_c: Pose,
    /// Control period (s): 0.04 s in every FreeCamera env and config unless one sets another.
    pub dt: f64,
}

impl FreeCamera {
    pub fn new(w_t_c: Pose, dt: f64) -> Self {
        Self { w_t_c, dt }
    }

    /// Applies the camera twist `v` = (v, w), in the camera frame, for one period.
    pub fn step(&mut self, v: &Vector6<f64>) {
        self.w_t_c *= exp_twist(v, self.dt);
    }

    /// cTo for an object at wTo.
    pub fn object_in_camera(&self, w_t_o: &Pose) -> Pose {
        self.w_t_c.inverse() * w_t_o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PoseVector;

    #[test]
    fn twist_measured_from_consecutive_poses_equals_the_command() {
        let mut cam = FreeCamera::new(
            PoseVector {
                t: [0.1, 0.2, -0.3],
                tu: [0.3, -0.2, 0.1],
            }
            .to_pose(),
            0.04,
        );
        let v = Vector6::new(0.2, -0.1, 0.05, 0.3, 0.4, -0.5);
        let before = cam.w_t_c;
        cam.step(&v);
        let delta = before.inverse() * cam.w_t_c;
        let tu = crate::geometry::theta_u(&delta.rotation) / 0.04;
        for i in 0..3 {
            assert!((tu[i] - v[i + 3]).abs() < 1e-12);
        }
        // Back along the same twist returns to the start.
        cam.step(&(-v));
        assert!((cam.w_t_c.translation.vector - before.translation.vector).norm() < 1e-14);
    }
}
