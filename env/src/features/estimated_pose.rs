//! PBVS as a real camera runs it: s = (c*t_c, theta-u(c*R_c)) with both poses estimated from the
//! images (camera::pose_estimation) with the believed camera, so pixel noise, calibration errors
//! and unknown depths reach it as they reach the image-based laws.

use super::pose::pose_error;
use super::{Estimates, Feature, FeatureError, Measured, PoseFeature, Ranges};
use crate::camera::{PoseEstimateError, View, estimate_pose};

/// PBVS on poses estimated from the target's points (teaching by showing: the desired pose is
/// estimated from the desired image as the current one is from the current image, so s = 0
/// exactly where the two images agree, whatever the camera's errors).
#[derive(Clone, Debug)]
pub struct EstimatedPose {
    /// The target's points in its object frame: the model a pose estimator needs.
    pub model: Vec<[f64; 3]>,
}

impl Feature for EstimatedPose {
    fn name(&self) -> &'static str {
        "pbvs_pnp"
    }

    fn dim(&self) -> usize {
        6
    }

    fn bounds(&self, r: &Ranges) -> (Vec<f64>, Vec<f64>) {
        PoseFeature.bounds(r)
    }

    /// Each estimate starts at the pose the law's depth estimates give (the desired depths for
    /// the reference), which picks among the exact poses of three points.
    fn measure(&self, view: &View, reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        let pose = |v: &View, depths: &[f64]| estimate_pose(v, &self.model, depths).map_err(to_feature_error);
        let c_t_o = pose(view, &est.depths)?;
        let cd_t_o = pose(reference, &est.desired_depths)?;
        Ok(pose_error(&(cd_t_o * c_t_o.inverse())))
    }
}

fn to_feature_error(e: PoseEstimateError) -> FeatureError {
    match e {
        PoseEstimateError::TooFewPoints(got) => FeatureError::MissingPoints { needed: 3, got },
        PoseEstimateError::Mismatch(..) => FeatureError::Degenerate("image and model point counts differ"),
        PoseEstimateError::BadDepths => FeatureError::Degenerate("a depth estimate places a point behind the camera"),
        PoseEstimateError::Behind => FeatureError::Degenerate("the pose estimate puts a point behind the camera"),
        PoseEstimateError::NoConvergence => FeatureError::Degenerate("the pose estimate did not converge"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Camera, Intrinsics};
    use crate::features::check::{PoseDraws, check_against_finite_differences, tro2011_desired, true_estimates};
    use crate::geometry::PoseVector;
    use crate::object::{four_point_square, three_points};

    #[test]
    fn pbvs_pnp_interaction_matrix_matches_finite_differences() {
        let desired = PoseVector {
            t: [0.0, 0.0, 0.75],
            tu: [0.0; 3],
        }
        .to_pose();
        let target = four_point_square(0.2);
        check_against_finite_differences(
            &EstimatedPose {
                model: target.points.clone(),
            },
            &target,
            &Camera::default(),
            &PoseDraws {
                desired,
                t: 0.2,
                angle: 0.8,
                poses: 200,
                seed: 52,
            },
        );
    }

    #[test]
    fn with_an_exact_camera_it_equals_the_ground_truth_pbvs() {
        let cam = Camera::default();
        let target = three_points(0.5, 0.15);
        let feature = EstimatedPose {
            model: target.points.clone(),
        };
        let desired = tro2011_desired();
        let reference = View::capture(&cam, &cam, &desired, &target).unwrap();
        let c_t_o = PoseVector {
            t: [0.1, -0.05, 2.0],
            tu: [0.1, 0.2, 0.4],
        }
        .to_pose();
        let view = View::capture(&cam, &cam, &c_t_o, &target).unwrap();
        let est = Estimates {
            desired_depths: target.depths(&desired),
            ..true_estimates(&target, &c_t_o)
        };
        let got = feature.measure(&view, &reference, &est).unwrap();
        let truth = PoseFeature.measure(&view, &reference, &est).unwrap();
        assert!((got.s - truth.s).amax() < 1e-9);
        assert!((got.l - truth.l).amax() < 1e-9);
    }

    #[test]
    fn a_miscalibrated_camera_moves_s_but_not_where_it_vanishes() {
        let truth = Camera::default();
        let believed = truth.with_relative_errors(&Intrinsics {
            px: 0.1,
            py: -0.1,
            u0: 0.05,
            v0: -0.05,
        });
        let target = four_point_square(0.2);
        let feature = EstimatedPose {
            model: target.points.clone(),
        };
        let desired = PoseVector {
            t: [0.0, 0.0, 0.75],
            tu: [0.0; 3],
        }
        .to_pose();
        let reference = View::capture(&truth, &believed, &desired, &target).unwrap();
        let est = true_estimates(&target, &desired);
        assert!(feature.measure(&reference, &reference, &est).unwrap().s.amax() < 1e-12);
        let c_t_o = PoseVector {
            t: [0.05, 0.02, 0.7],
            tu: [0.0, 0.1, 0.3],
        }
        .to_pose();
        let view = View::capture(&truth, &believed, &c_t_o, &target).unwrap();
        let est = Estimates {
            desired_depths: target.depths(&desired),
            ..true_estimates(&target, &c_t_o)
        };
        let got = feature.measure(&view, &reference, &est).unwrap().s;
        let oracle = PoseFeature.measure(&view, &reference, &est).unwrap().s;
        assert!((got - oracle).amax() > 1e-3);
    }
}
