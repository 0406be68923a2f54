//! The PBVS reference: s = (c*t_c, theta-u(c*R_c)) from the true object pose (ViSP's vpFeatureTranslation
//! cdMc and vpFeatureThetaU cdRc).

use super::{Estimates, Feature, FeatureError, Measured, Ranges, angles, concat, l_omega, symmetric};
use crate::camera::View;
use crate::geometry::{Pose, theta_u};
use nalgebra::{DMatrix, DVector};

/// Position-based servoing on the pose of the current camera in the desired camera frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct PoseFeature;

impl Feature for PoseFeature {
    fn name(&self) -> &'static str {
        "pbvs"
    }

    fn dim(&self) -> usize {
        6
    }

    /// The translation is bounded by the range, theta-u is an angle.
    fn bounds(&self, r: &Ranges) -> (Vec<f64>, Vec<f64>) {
        concat([symmetric(3, r.translation), angles()])
    }

    /// The true pose read from the view (the simulation's), and the desired one from the reference.
    fn measure(&self, view: &View, reference: &View, _est: &Estimates) -> Result<Measured, FeatureError> {
        Ok(pose_error(&(reference.pose * view.pose.inverse())))
    }
}

/// s = (c*t_c, theta-u(c*R_c)) and L = [[c*R_c, 0], [0, L_w]] with L_w of T-RO 2009 eq. (28); s* = 0.
pub(crate) fn pose_error(cd_t_c: &Pose) -> Measured {
    let tu = theta_u(&cd_t_c.rotation);
    let mut s = DVector::zeros(6);
    s.rows_mut(0, 3).copy_from(&cd_t_c.translation.vector);
    s.rows_mut(3, 3).copy_from(&tu);
    let mut l = DMatrix::zeros(6, 6);
    l.view_mut((0, 0), (3, 3)).copy_from(cd_t_c.rotation.matrix());
    l.view_mut((3, 3), (3, 3)).copy_from(&l_omega(&tu, 1.0));
    Measured { s, l }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::features::check::{PoseDraws, check_against_finite_differences};
    use crate::geometry::PoseVector;
    use crate::object::four_point_square;

    #[test]
    fn pbvs_interaction_matrix_matches_finite_differences() {
        let desired = PoseVector {
            t: [0.0, 0.0, 0.75],
            tu: [0.0; 3],
        }
        .to_pose();
        check_against_finite_differences(
            &PoseFeature,
            &four_point_square(0.2),
            &Camera::default(),
            &PoseDraws {
                desired,
                t: 0.2,
                angle: 0.8,
                poses: 200,
                seed: 51,
            },
        );
    }
}
