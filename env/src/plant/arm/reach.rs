//! Inverse kinematics for resets: the joint configuration that puts the camera at a pose.

use super::Arm;
use crate::geometry::{Pose, log_twist};
use nalgebra::Vector6;

impl Arm {
    /// Moves the camera to `goal` (wTc) by damped least-squares steps from the current
    /// configuration, staying inside the joint limits. On success the arm rests there; on failure
    /// it is back where it started and the residual twist norm is returned.
    pub fn reach(&mut self, goal: &Pose) -> Result<(), f64> {
        let start = self.q.clone();
        let mut q = start.clone();
        let mut residual = f64::INFINITY;
        for _ in 0..200 {
            let err: Vector6<f64> = log_twist(&(self.camera_pose().inverse() * goal));
            residual = err.norm();
            if residual < 1e-5 {
                return Ok(());
            }
            // A full Gauss-Newton step, its size bounded so that the linearisation holds.
            let step = self.jacobian().dls(&err, 1e-3);
            let scale = (0.3 / step.amax()).min(1.0);
            for ((qi, s), l) in q.iter_mut().zip(step.iter()).zip(&self.model.limits) {
                *qi = (*qi + s * scale).clamp(l.lower, l.upper);
            }
            self.set_configuration(&q);
        }
        self.set_configuration(&start);
        Err(residual)
    }
}
