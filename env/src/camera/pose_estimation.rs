//! The object pose cTo from one image of known points, read with the camera the controller
//! believes: what a real pose-based servo has in place of the simulation's true pose.
//!
//! Virtual visual servoing (ViSP's vpPose::poseVirtualVS): a virtual camera is servoed, by
//! Gauss-Newton (then Levenberg-Marquardt) steps on its twist, until the model's points project
//! onto the measured ones.
//! The error is taken on the unit sphere (the lifted image points), so one formula holds for the
//! perspective and the unified camera alike. Three points have up to four exact poses (the P3P
//! ambiguity); the start, a pose from depth estimates, picks the one the iterations reach.

use super::View;
use crate::geometry::{Pose, exp_twist, skew};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Rotation3, Translation3, Vector3, Vector6};

/// Why no pose comes out of an image.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PoseEstimateError {
    #[error("a pose needs at least 3 points, {0} given")]
    TooFewPoints(usize),
    #[error("{0} image points for {1} model points")]
    Mismatch(usize, usize),
    #[error("the image points cannot be placed at the given depths")]
    BadDepths,
    #[error("the estimate put a point behind the camera")]
    Behind,
    #[error("the iterations did not converge")]
    NoConvergence,
}

const MAX_ITERATIONS: usize = 200;
/// Stop when an accepted step moves the virtual camera by less than this (m and rad).
const STEP_TOL: f64 = 1e-11;
/// Or when an accepted damped step lowers the squared error by less than this fraction.
const COST_TOL: f64 = 1e-12;

/// The pose that places `model` (object frame) at `depths` (z in the camera frame) along the
/// rays of `view`'s points: the absolute orientation of the two point sets (Kabsch), exact when
/// the depths are.
pub fn pose_from_depths(view: &View, model: &[[f64; 3]], depths: &[f64]) -> Result<Pose, PoseEstimateError> {
    check_counts(view, model)?;
    if depths.len() != model.len() {
        return Err(PoseEstimateError::BadDepths);
    }
    let camera: Vec<Vector3<f64>> = (0..model.len())
        .map(|i| {
            let b = view.sphere_point(i);
            (b.z > 1e-9 && depths[i] > 0.0).then(|| b * (depths[i] / b.z))
        })
        .collect::<Option<_>>()
        .ok_or(PoseEstimateError::BadDepths)?;
    let object: Vec<Vector3<f64>> = model.iter().map(|p| Vector3::from(*p)).collect();
    Ok(absolute_orientation(&object, &camera))
}

/// The rigid motion (R, t) minimising sum |R a_i + t - b_i|^2 (Kabsch, with the reflection removed).
fn absolute_orientation(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Pose {
    let n = a.len() as f64;
    let (ca, cb) = (a.iter().sum::<Vector3<f64>>() / n, b.iter().sum::<Vector3<f64>>() / n);
    let h: Matrix3<f64> = a.iter().zip(b).map(|(p, q)| (p - ca) * (q - cb).transpose()).sum();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap_or_default(), svd.v_t.unwrap_or_default());
    let d = (vt.transpose() * u.transpose()).determinant().signum();
    let r = vt.transpose() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = Rotation3::from_matrix_unchecked(r);
    Pose::from_parts(Translation3::from(cb - rotation * ca), rotation)
}

/// cTo refined from `start` until the model's points, seen along their rays, match `view`'s.
///
/// Each point gives r_i = u_i - b_i, with u_i = P_i / |P_i| the predicted ray and b_i the lifted
/// image point. Under a camera twist (v, w), P_dot = -v + [P]x w, so
/// u_dot = (I - u u^T) / |P| [-I, [P]x] (v, w). Gauss-Newton steps on J, and where they do not
/// settle (noisy rays of three points may have no exact pose), Levenberg-Marquardt's from the
/// same start. A step moves the virtual camera: c'To = exp(step)^-1 cTo. The rays are defined
/// behind the camera too, so an iterate may pass there; the estimate may not.
pub fn refine_pose(view: &View, model: &[[f64; 3]], start: &Pose) -> Result<Pose, PoseEstimateError> {
    check_counts(view, model)?;
    let rays: Vec<Vector3<f64>> = (0..model.len()).map(|i| view.sphere_point(i)).collect();
    let points: Vec<Vector3<f64>> = model.iter().map(|p| Vector3::from(*p)).collect();
    // Undamped first: its long steps cross the ridges between the rays' local minima.
    descend(&points, &rays, start, 0.0).or_else(|_| descend(&points, &rays, start, 1e-6))
}

/// Levenberg-Marquardt from `start` with initial damping `mu`; at 0, plain Gauss-Newton.
fn descend(
    points: &[Vector3<f64>],
    rays: &[Vector3<f64>],
    start: &Pose,
    mut mu: f64,
) -> Result<Pose, PoseEstimateError> {
    let mut c_t_o = *start;
    let (mut j, mut r) = residual(&c_t_o, points, rays).ok_or(PoseEstimateError::NoConvergence)?;
    for _ in 0..MAX_ITERATIONS {
        let jtj = Matrix6::from_fn(|a, b| j.column(a).dot(&j.column(b)));
        let jtr = Vector6::from_fn(|a, _| j.column(a).dot(&r));
        let damped = jtj + Matrix6::from_diagonal(&jtj.diagonal()) * mu;
        let step = damped
            .cholesky()
            .map(|c| -c.solve(&jtr))
            .ok_or(PoseEstimateError::NoConvergence)?;
        if !step.iter().all(|x| x.is_finite()) {
            return Err(PoseEstimateError::NoConvergence);
        }
        let next = exp_twist(&step, 1.0).inverse() * c_t_o;
        match residual(&next, points, rays) {
            // Gauss-Newton (mu = 0) takes every step; damped, only those that lower |r|.
            Some((jn, rn)) if mu == 0.0 || rn.norm_squared() <= r.norm_squared() => {
                let gain = r.norm_squared() - rn.norm_squared();
                let plateau = mu > 0.0 && gain <= COST_TOL * r.norm_squared();
                (c_t_o, j, r) = (next, jn, rn);
                // A tiny step is convergence only when it is a Gauss-Newton step, not a damped one;
                // a damped step that barely lowers |r| is a minimum with noise left in it.
                if (step.amax() < STEP_TOL && mu < 1e-3) || plateau {
                    return in_front(c_t_o, points);
                }
                mu /= 3.0;
            }
            // No step, however short, lowers |r|: a minimum, to rounding.
            _ if mu > 1e12 => return in_front(c_t_o, points),
            _ => mu *= 4.0,
        }
    }
    Err(PoseEstimateError::NoConvergence)
}

/// The estimate, unless it puts a point behind the camera.
fn in_front(c_t_o: Pose, points: &[Vector3<f64>]) -> Result<Pose, PoseEstimateError> {
    if points.iter().any(|x| (c_t_o * nalgebra::Point3::from(*x)).z <= 0.0) {
        return Err(PoseEstimateError::Behind);
    }
    Ok(c_t_o)
}

/// J (3n x 6) and r (3n) at cTo, or None when a point sits on the camera centre.
fn residual(c_t_o: &Pose, points: &[Vector3<f64>], rays: &[Vector3<f64>]) -> Option<(DMatrix<f64>, DVector<f64>)> {
    let n = points.len();
    let mut j = DMatrix::zeros(3 * n, 6);
    let mut r = DVector::zeros(3 * n);
    for (i, x) in points.iter().enumerate() {
        let p = (c_t_o * nalgebra::Point3::from(*x)).coords;
        let norm = p.norm();
        if norm < 1e-12 {
            return None;
        }
        let u = p / norm;
        let proj = (Matrix3::identity() - u * u.transpose()) / norm;
        j.view_mut((3 * i, 0), (3, 3)).copy_from(&(-proj));
        j.view_mut((3 * i, 3), (3, 3)).copy_from(&(proj * skew(&p)));
        r.rows_mut(3 * i, 3).copy_from(&(u - rays[i]));
    }
    Some((j, r))
}

/// cTo from `view`, started at the pose the depth estimates give.
pub fn estimate_pose(view: &View, model: &[[f64; 3]], depths: &[f64]) -> Result<Pose, PoseEstimateError> {
    refine_pose(view, model, &pose_from_depths(view, model, depths)?)
}

fn check_counts(view: &View, model: &[[f64; 3]]) -> Result<(), PoseEstimateError> {
    if model.len() < 3 {
        return Err(PoseEstimateError::TooFewPoints(model.len()));
    }
    if view.points.len() != model.len() {
        return Err(PoseEstimateError::Mismatch(view.points.len(), model.len()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Camera, Intrinsics};
    use crate::geometry::{PoseVector, theta_u};
    use crate::object::{four_point_square, three_points};

    /// `n` poses spread around c*To = (0, 0, z): translations up to `t` per axis, rotations up
    /// to `angle` about varied axes (a deterministic sweep, so a failure names its pose).
    fn around(z: f64, t: f64, angle: f64, n: usize) -> Vec<Pose> {
        (0..n)
            .map(|k| {
                let a = k as f64;
                let c_d_t_c = PoseVector {
                    t: [t * (1.3 * a).sin(), t * (2.1 * a).cos(), t * (0.7 * a).sin()],
                    tu: [
                        angle * (1.7 * a).sin(),
                        angle * (0.9 * a).cos(),
                        angle * (2.9 * a).sin(),
                    ]
                    .map(|x| x / 3f64.sqrt()),
                }
                .to_pose();
                c_d_t_c.inverse()
                    * PoseVector {
                        t: [0.0, 0.0, z],
                        tu: [0.0; 3],
                    }
                    .to_pose()
            })
            .collect()
    }

    fn distance(a: &Pose, b: &Pose) -> f64 {
        let d = a.inverse() * b;
        d.translation.vector.norm() + theta_u(&d.rotation).norm()
    }

    #[test]
    fn true_depths_give_the_true_pose_and_refining_keeps_it() {
        let cam = Camera::default();
        for target in [three_points(0.5, 0.15), four_point_square(0.2)] {
            for c_t_o in around(1.0, 0.2, 0.8, 200) {
                let Ok(view) = View::capture(&cam, &cam, &c_t_o, &target) else {
                    continue;
                };
                let from_depths = pose_from_depths(&view, &target.points, &target.depths(&c_t_o)).unwrap();
                assert!(distance(&from_depths, &c_t_o) < 1e-12);
                let est = estimate_pose(&view, &target.points, &target.depths(&c_t_o)).unwrap();
                assert!(distance(&est, &c_t_o) < 1e-10, "{}", distance(&est, &c_t_o));
            }
        }
    }

    #[test]
    fn four_points_are_recovered_from_a_rough_start() {
        // The square's pose is unique: wrong depths only slow the iterations down.
        let cam = Camera::default();
        let target = four_point_square(0.2);
        let desired = PoseVector {
            t: [0.0, 0.0, 0.75],
            tu: [0.0; 3],
        }
        .to_pose();
        let mut checked = 0;
        for c_t_o in around(0.75, 0.1, 0.6, 200) {
            let Ok(view) = View::capture(&cam, &cam, &c_t_o, &target) else {
                continue;
            };
            let est = estimate_pose(&view, &target.points, &target.depths(&desired)).unwrap();
            assert!(distance(&est, &c_t_o) < 1e-9, "{}", distance(&est, &c_t_o));
            checked += 1;
        }
        assert!(checked > 50, "{checked}");
    }

    #[test]
    fn an_omnidirectional_camera_gives_the_true_pose() {
        let cam = Camera::unified(Intrinsics::default(), 0.8, 1.2);
        let target = four_point_square(0.2);
        let c_t_o = PoseVector {
            t: [0.05, -0.03, 0.6],
            tu: [0.2, -0.1, 0.4],
        }
        .to_pose();
        let view = View::capture(&cam, &cam, &c_t_o, &target).unwrap();
        let desired_depths = vec![0.6; 4];
        let est = estimate_pose(&view, &target.points, &desired_depths).unwrap();
        assert!(distance(&est, &c_t_o) < 1e-10);
    }

    #[test]
    fn three_points_reach_the_exact_pose_nearest_their_start() {
        // Each P3P solution reprojects exactly; the start decides which one comes out.
        let cam = Camera::default();
        let target = three_points(0.5, 0.15);
        let c_t_o = PoseVector {
            t: [0.1, -0.05, 2.2],
            tu: [0.35, -0.2, 0.3],
        }
        .to_pose();
        let view = View::capture(&cam, &cam, &c_t_o, &target).unwrap();
        let reprojects = |est: &Pose| {
            target.points.iter().enumerate().all(|(i, p)| {
                let seen = cam
                    .project(&(est * nalgebra::Point3::from(Vector3::from(*p))).coords)
                    .unwrap();
                (seen - view.points[i]).norm() < 1e-10
            })
        };
        let near = estimate_pose(&view, &target.points, &[2.5; 3]).unwrap();
        assert!(reprojects(&near) && distance(&near, &c_t_o) < 1e-9);
        // Other starts reach other exact poses.
        let others = (0..96)
            .filter_map(|k| {
                let (a, tilt) = (
                    std::f64::consts::TAU * (k % 32) as f64 / 32.0,
                    0.4 * (1 + k / 32) as f64,
                );
                let start = PoseVector {
                    t: [0.1, -0.05, 2.2],
                    tu: [tilt * a.cos(), tilt * a.sin(), 0.3],
                }
                .to_pose();
                refine_pose(&view, &target.points, &start).ok()
            })
            .filter(|p| reprojects(p) && distance(p, &c_t_o) > 0.1)
            .count();
        assert!(others > 0);
    }

    #[test]
    fn a_miscalibrated_camera_biases_the_pose_and_bad_input_is_refused() {
        let truth = Camera::default();
        let believed = truth.with_relative_errors(&Intrinsics {
            px: 0.05,
            py: -0.05,
            u0: 0.02,
            v0: 0.02,
        });
        let target = four_point_square(0.2);
        let c_t_o = PoseVector {
            t: [0.02, 0.01, 0.75],
            tu: [0.1, 0.0, 0.0],
        }
        .to_pose();
        let view = View::capture(&truth, &believed, &c_t_o, &target).unwrap();
        let est = estimate_pose(&view, &target.points, &target.depths(&c_t_o)).unwrap();
        assert!(
            distance(&est, &c_t_o) > 1e-3,
            "the believed camera must show in the estimate"
        );
        assert_eq!(
            estimate_pose(&view, &target.points[..3], &[0.75; 3]).unwrap_err(),
            PoseEstimateError::Mismatch(4, 3)
        );
        assert_eq!(
            estimate_pose(&view, &target.points, &[0.75, -1.0, 0.75, 0.75]).unwrap_err(),
            PoseEstimateError::BadDepths
        );
    }
}
