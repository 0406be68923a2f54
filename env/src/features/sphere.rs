//! s = O/R: the centre of a ball over its radius, from the ball's image on any central camera
//! (T-RO 2009 §II-B and §III-B).

use super::{Estimates, Feature, FeatureError, Measured, Ranges, symmetric};
use crate::camera::{EllipseMoments, View};
use crate::geometry::skew;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// s = (1/r) o_s = O/R (T-RO 2009 eq. (7)): three features, a linear link to the translation.
#[derive(Clone, Copy, Debug)]
pub struct SphereCentre;

impl Feature for SphereCentre {
    fn name(&self) -> &'static str {
        "s"
    }

    fn dim(&self) -> usize {
        3
    }

    /// |s| = |O|/R is bounded by the target's range.
    fn bounds(&self, r: &Ranges) -> (Vec<f64>, Vec<f64>) {
        symmetric(3, r.ball)
    }

    /// s from the ellipse moments (eqs. (13)-(16)), L from eq. (8) with R^ for R.
    fn measure(&self, view: &View, _reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        let s = centre_of_view(view)?;
        Ok(Measured {
            s: DVector::from_column_slice(s.as_slice()),
            l: interaction(&s, est.radius),
        })
    }
}

/// L_s = [-(1/R^) I_3, [s]x] (T-RO 2009 eq. (8)), 3 x 6.
pub(crate) fn interaction(s: &Vector3<f64>, radius: f64) -> DMatrix<f64> {
    let mut l = DMatrix::zeros(3, 6);
    l.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-Matrix3::identity() / radius));
    l.fixed_view_mut::<3, 3>(0, 3).copy_from(&skew(s));
    l
}

/// s of the view's ball, read with the believed camera's xi (the one code path of s, s_p, s_n).
pub(crate) fn centre_of_view(view: &View) -> Result<Vector3<f64>, FeatureError> {
    let ball = view.ball.as_ref().ok_or(FeatureError::MissingBall)?;
    centre_from_moments(ball, view.camera.xi)
}

/// s = O/R from the metric moments of the ball's image on a camera of mirror parameter `xi`.
pub(crate) fn centre_from_moments(m: &EllipseMoments, xi: f64) -> Result<Vector3<f64>, FeatureError> {
    let h2 = h2(m)?;
    let one_xi2 = 1.0 - xi * xi;
    // T-RO 2009 eq. (13): h1 = sqrt(h2 + 1 - xi^2) scales the centre of gravity.
    let h1_sq = h2 + one_xi2;
    if h1_sq <= 0.0 {
        return Err(FeatureError::Degenerate("ellipse moments inconsistent with xi"));
    }
    let h1 = h1_sq.sqrt();
    let (sx, sy) = (m.gx * h2 / h1, m.gy * h2 / h1);
    let rho2 = sx * sx + sy * sy;
    let sz = if (xi - 1.0).abs() < 1e-12 {
        // T-RO 2009 eq. (14), paracatadioptric: eq. (15) is 0/0 at xi = 1.
        (h2 - (rho2 - 1.0)) / (2.0 * h2.sqrt())
    } else {
        // T-RO 2009 eq. (15); for perspective (xi = 0) it is eq. (16), s_z = h1.
        let disc = h1_sq + one_xi2 * (rho2 - 1.0);
        if disc < 0.0 {
            return Err(FeatureError::Degenerate("ellipse moments inconsistent with xi"));
        }
        (h1 - xi * disc.sqrt()) / one_xi2
    };
    Ok(Vector3::new(sx, sy, sz))
}

/// h2(mu) of T-RO 2009 eq. (13): the second moment across the direction of g. At g = 0 the
/// ellipse is a circle centred at the origin and h2 = 1/(4 n20), its continuous extension.
fn h2(m: &EllipseMoments) -> Result<f64, FeatureError> {
    let g2 = m.gx * m.gx + m.gy * m.gy;
    let (num, den) = if g2 < 1e-18 {
        (1.0, 4.0 * m.n20)
    } else {
        let across = m.n20 * m.gy * m.gy + m.n02 * m.gx * m.gx - 2.0 * m.n11 * m.gx * m.gy;
        (g2, 4.0 * across)
    };
    if den.is_nan() || den <= 0.0 {
        return Err(FeatureError::Degenerate("ellipse of zero width"));
    }
    Ok(num / den)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Camera, Intrinsics};
    use crate::features::check::{PoseDraws, check_against_finite_differences, random_pose, true_estimates};
    use crate::geometry::{Pose, PoseVector};
    use crate::object::{sphere, three_points};
    use nalgebra::SymmetricEigen;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Perspective, paracatadioptric (xi = 1) and a 0 < xi < 1 mirror.
    fn cameras() -> [Camera; 3] {
        [
            Camera::default(),
            Camera::unified(Intrinsics::default(), 1.0, 2.5),
            Camera::unified(Intrinsics::default(), 0.6, 2.0),
        ]
    }

    fn at(t: [f64; 3]) -> Pose {
        PoseVector { t, tu: [0.0; 3] }.to_pose()
    }

    fn assert_close(s: &Vector3<f64>, o: &Vector3<f64>, what: &str) {
        assert!((s - o).norm() <= 1e-9 * o.norm(), "{what}: s {s:?} vs O/R {o:?}");
    }

    #[test]
    fn s_from_moments_is_centre_over_radius_on_every_camera() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for cam in cameras() {
            let mut done = 0;
            while done < 500 {
                let o = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-0.2..2.0),
                );
                let r = rng.random_range(0.02..0.3);
                let Ok(m) = cam.sphere_moments(&o, r) else {
                    continue;
                };
                let s = centre_from_moments(&m, cam.xi).unwrap();
                assert_close(&s, &(o / r), &format!("xi {}", cam.xi));
                done += 1;
            }
        }
    }

    #[test]
    fn s_of_a_view_is_centre_over_radius_at_random_poses() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let target = sphere(0.1);
        for cam in cameras() {
            let desired = at([0.15, -0.1, 1.0]);
            let mut done = 0;
            while done < 300 {
                let pose = random_pose(&mut rng, &desired, 0.3, 0.4);
                let Ok(view) = View::capture(&cam, &cam, &pose, &target) else {
                    continue;
                };
                let s = centre_of_view(&view).unwrap();
                assert_close(&s, &(pose.translation.vector / 0.1), "view");
                done += 1;
            }
        }
    }

    #[test]
    fn s_exactly_on_the_optical_axis_uses_the_circle_limit() {
        for cam in cameras() {
            let o = Vector3::new(0.0, 0.0, 1.2);
            let m = cam.sphere_moments(&o, 0.1).unwrap();
            assert_close(&centre_from_moments(&m, cam.xi).unwrap(), &(o / 0.1), "axis");
        }
    }

    #[test]
    fn missing_ball_is_an_error() {
        let target = three_points(0.1, 0.03);
        let cam = Camera::default();
        let pose = at([0.0, 0.0, 1.0]);
        let view = View::capture(&cam, &cam, &pose, &target).unwrap();
        let err = SphereCentre
            .measure(&view, &view, &true_estimates(&target, &pose))
            .unwrap_err();
        assert_eq!(err, FeatureError::MissingBall);
    }

    #[test]
    fn s_interaction_matrix_matches_finite_differences() {
        for (k, cam) in cameras().iter().enumerate() {
            check_against_finite_differences(
                &SphereCentre,
                &sphere(0.1),
                cam,
                &PoseDraws {
                    desired: at([0.05, -0.05, 1.0]),
                    t: 0.2,
                    angle: 0.3,
                    poses: 200,
                    seed: 30 + k as u64,
                },
            );
        }
    }

    /// T-RO 2009 §IV-A: L_s L^_s^+ has eigenvalues R^/R and R^(r^2 + R R^)/(R(r^2 + R^^2))
    /// (double), r = 1/||s||; all positive iff R^ > 0.
    #[test]
    fn eigenvalues_of_l_times_estimated_pseudo_inverse_are_the_papers() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let r_true = 0.1;
        for _ in 0..100 {
            let s = Vector3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(2.0..20.0),
            );
            let r = 1.0 / s.norm();
            for k in [1.0, 10.0, 0.1, -1.0, -0.3] {
                let r_hat = k * r_true;
                let l = interaction(&s, r_true);
                let l_hat_pinv = interaction(&s, r_hat).pseudo_inverse(1e-12).unwrap();
                let prod = &l * &l_hat_pinv;
                assert!((&prod - prod.transpose()).norm() < 1e-9, "not symmetric");
                let mut got: Vec<f64> = SymmetricEigen::new(prod).eigenvalues.iter().copied().collect();
                got.sort_by(f64::total_cmp);
                let single = r_hat / r_true;
                let double = r_hat * (r * r + r_true * r_hat) / (r_true * (r * r + r_hat * r_hat));
                let mut want = vec![single, double, double];
                want.sort_by(f64::total_cmp);
                for (g, w) in got.iter().zip(&want) {
                    assert!((g - w).abs() < 1e-9 * w.abs().max(1.0), "{got:?} vs {want:?}");
                }
                if k > 0.0 {
                    assert!(got.iter().all(|&g| g > 0.0));
                } else {
                    assert!(got.iter().any(|&g| g < 0.0));
                }
            }
        }
    }
}
