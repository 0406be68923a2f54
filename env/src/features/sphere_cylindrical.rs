//! s_p = (rho, theta, s_z): cylindrical coordinates of s = O/R, for cameras with a dead angle at
//! the image centre (T-RO 2009 §III-C).

use super::sphere::centre_of_view;
use super::{Estimates, Feature, FeatureError, Measured, Ranges};
use crate::camera::View;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::{PI, TAU};

/// s_p = (rho, theta, s_z) (T-RO 2009 eq. (17)): the ball turns about the optical axis in the
/// image instead of crossing the centre, where a paracatadioptric camera is blind.
#[derive(Clone, Copy, Debug)]
pub struct SphereCylindrical;

impl Feature for SphereCylindrical {
    fn name(&self) -> &'static str {
        "s_p"
    }

    fn dim(&self) -> usize {
        3
    }

    /// rho and |s_z| are at most |s|; theta is an angle.
    fn bounds(&self, r: &Ranges) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0, -PI, -r.ball], vec![r.ball, PI, r.ball])
    }

    /// s_p from s (eq. (17), theta by atan2 so that it covers all four quadrants), L from eq. (18).
    fn measure(&self, view: &View, _reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        let s = centre_of_view(view)?;
        let rho = s.x.hypot(s.y);
        if rho < 1e-9 {
            return Err(FeatureError::Degenerate(
                "ball centre on the optical axis: theta undefined",
            ));
        }
        let theta = s.y.atan2(s.x);
        Ok(Measured {
            s: DVector::from_column_slice(&[rho, theta, s.z]),
            l: interaction(rho, theta, s.z, est.radius),
        })
    }

    /// e = s_p - s_p*, with the theta component wrapped into (-pi, pi].
    fn error(&self, s: &[f64], s_star: &[f64]) -> DVector<f64> {
        let mut e = super::difference(s, s_star);
        e[1] = wrap_angle(e[1]);
        e
    }
}

/// L_{s_p} of T-RO 2009 eq. (18), with R^ for R.
fn interaction(rho: f64, theta: f64, sz: f64, radius: f64) -> DMatrix<f64> {
    let (sn, c) = theta.sin_cos();
    let r = radius;
    DMatrix::from_row_slice(
        3,
        6,
        &[
            -c / r,
            -sn / r,
            0.0,
            sn * sz,
            -c * sz,
            0.0,
            sn / (rho * r),
            -c / (rho * r),
            0.0,
            c * sz / rho,
            sn * sz / rho,
            -1.0,
            0.0,
            0.0,
            -1.0 / r,
            -rho * sn,
            rho * c,
            0.0,
        ],
    )
}

/// The angle `a` brought into (-pi, pi].
fn wrap_angle(a: f64) -> f64 {
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Camera, Intrinsics};
    use crate::features::check::{PoseDraws, check_against_finite_differences, random_pose, true_estimates};
    use crate::geometry::{Pose, PoseVector};
    use crate::object::sphere;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn at(t: [f64; 3]) -> Pose {
        PoseVector { t, tu: [0.0; 3] }.to_pose()
    }

    #[test]
    fn s_p_interaction_matrix_matches_finite_differences_paracatadioptric() {
        check_against_finite_differences(
            &SphereCylindrical,
            &sphere(0.1),
            &Camera::unified(Intrinsics::default(), 1.0, 2.5),
            &PoseDraws {
                desired: at([-0.25, 0.15, 1.0]),
                t: 0.1,
                angle: 0.2,
                poses: 200,
                seed: 41,
            },
        );
    }

    #[test]
    fn s_p_interaction_matrix_matches_finite_differences_perspective() {
        check_against_finite_differences(
            &SphereCylindrical,
            &sphere(0.1),
            &Camera::default(),
            &PoseDraws {
                desired: at([0.2, 0.12, 1.0]),
                t: 0.08,
                angle: 0.12,
                poses: 200,
                seed: 42,
            },
        );
    }

    #[test]
    fn s_p_is_cylindrical_coordinates_of_s() {
        let mut rng = ChaCha8Rng::seed_from_u64(43);
        let cam = Camera::unified(Intrinsics::default(), 1.0, 2.5);
        let target = sphere(0.1);
        let desired = at([-0.25, -0.15, 1.0]);
        let mut done = 0;
        while done < 200 {
            let pose = random_pose(&mut rng, &desired, 0.1, 0.2);
            let Ok(view) = View::capture(&cam, &cam, &pose, &target) else {
                continue;
            };
            let m = SphereCylindrical
                .measure(&view, &view, &true_estimates(&target, &pose))
                .unwrap();
            let o = pose.translation.vector / 0.1;
            let want = [o.x.hypot(o.y), o.y.atan2(o.x), o.z];
            for (got, want) in m.s.iter().zip(want) {
                assert!((got - want).abs() < 1e-9 * (1.0 + want.abs()));
            }
            done += 1;
        }
    }

    #[test]
    fn theta_error_wraps_across_pi() {
        let a = DVector::from_column_slice(&[1.0, PI - 0.1, 5.0]);
        let b = DVector::from_column_slice(&[1.0, -PI + 0.1, 5.0]);
        let e = SphereCylindrical.error(a.as_slice(), b.as_slice());
        assert!((e[1] + 0.2).abs() < 1e-12, "{e:?}");
        assert!((SphereCylindrical.error(b.as_slice(), a.as_slice())[1] - 0.2).abs() < 1e-12);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(PI), PI);
    }

    #[test]
    fn ball_on_the_optical_axis_is_degenerate() {
        let target = sphere(0.1);
        let pose = at([0.0, 0.0, 1.0]);
        let cam = Camera::default();
        let view = View::capture(&cam, &cam, &pose, &target).unwrap();
        assert!(matches!(
            SphereCylindrical.measure(&view, &view, &true_estimates(&target, &pose)),
            Err(FeatureError::Degenerate(_))
        ));
    }
}
