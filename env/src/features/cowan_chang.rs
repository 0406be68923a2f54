//! s_cc = (r, o_s, zeta): the seven features of Cowan and Chang for the CC target, as revisited
//! in T-RO 2009 §V-A1 (eqs. (25)-(26)).

use super::sphere::centre_of_view;
use super::sphere_pose::{surface_point, tangent_point};
use super::{Estimates, Feature, FeatureError, Measured, Ranges, TwoPointOrientation, angles, concat, require_points};
use crate::camera::View;
use crate::geometry::skew;
use nalgebra::{DMatrix, DVector, Matrix3};

/// r = R/|O| (the radius of the dome's rim), o_s = O/|O| (its summit) and zeta = theta-u(V V*^-1)
/// with V built from the marks P1 and P3 as in eq. (25).
#[derive(Clone, Copy, Debug, Default)]
pub struct CowanChang;

impl Feature for CowanChang {
    fn name(&self) -> &'static str {
        "s_cc"
    }

    fn dim(&self) -> usize {
        7
    }

    /// r = R/|O| <= 1 outside the ball, o_s is a unit vector, zeta a theta-u vector.
    fn bounds(&self, _: &Ranges) -> (Vec<f64>, Vec<f64>) {
        concat([(vec![0.0, -1.0, -1.0, -1.0], vec![1.0; 4]), angles()])
    }

    /// Rows of eq. (26) for (r, o_s): r_dot = (r^2/R) o_s^T v, o_s_dot = -(r/R)(I - o_s o_s^T) v + [o_s]x w.
    /// For zeta, eq. (26) prints the tangent vector of zeta at zero (rotation block -I); the exact
    /// derivative of the theta-u is that of T-RO 2011's xi for the pair (P1, P3): [-L_w L_{w,v}, L_w]
    /// (T-RO 2011 eqs. (6), (10)-(11)), which is what is used here so that L is the true Jacobian.
    fn measure(&self, view: &View, reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        require_points(view, 2)?;
        let s = centre_of_view(view)?;
        let d = s.norm();
        let (r, os) = (1.0 / d, s / d);
        // The marks' ranges follow from the image and R^ alone (T-RO 2009 eqs. (31)-(32)): the
        // only 3-D parameter of the set is R, as for s and s_n.
        let (p1s, p3s) = (view.sphere_point(0), view.sphere_point(1));
        let p1 = surface_point(&s, &p1s)?;
        let p3 = tangent_point(&p1, &(s - p1), &p3s)?;
        let depths = vec![est.radius * p1.norm() * p1s.z, est.radius * p3.norm() * p3s.z];
        let zeta = TwoPointOrientation {
            i: 0,
            j: 1,
            orientation: Default::default(),
        }
        .measure(
            view,
            reference,
            &Estimates {
                depths,
                desired_depths: est.desired_depths.clone(),
                radius: est.radius,
            },
        )?;
        let mut sv = DVector::zeros(7);
        sv[0] = r;
        sv.rows_mut(1, 3).copy_from(&os);
        sv.rows_mut(4, 3).copy_from(&zeta.s);
        let mut l = DMatrix::zeros(7, 6);
        l.view_mut((0, 0), (1, 3))
            .copy_from(&(os.transpose() * (r * r / est.radius)));
        l.view_mut((1, 0), (3, 3))
            .copy_from(&((Matrix3::identity() - os * os.transpose()) * (-r / est.radius)));
        l.view_mut((1, 3), (3, 3)).copy_from(&skew(&os));
        l.view_mut((4, 0), (3, 6)).copy_from(&zeta.l);
        Ok(Measured { s: sv, l })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::features::check::{PoseDraws, check_against_finite_differences};
    use crate::geometry::PoseVector;
    use crate::object::cc_target;

    #[test]
    fn s_cc_interaction_matrix_matches_finite_differences() {
        let desired = PoseVector {
            t: [0.0, 0.0, 0.8],
            tu: [0.0; 3],
        }
        .to_pose();
        for cam in [Camera::default(), Camera::unified(Default::default(), 0.6, 2.0)] {
            check_against_finite_differences(
                &CowanChang,
                &cc_target(0.1, 0.05),
                &cam,
                &PoseDraws {
                    desired,
                    t: 0.1,
                    angle: 0.3,
                    poses: 200,
                    seed: 71,
                },
            );
        }
    }
}
