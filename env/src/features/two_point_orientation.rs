//! xi: the theta-u of a rotation built from the spherical images of two points
//! (T-RO 2011 §II-B, eqs. (6)-(17)).

use super::{Estimates, Feature, FeatureError, Measured, Ranges, angles, range_of, require_points};
use crate::camera::View;
use crate::geometry::{sinc, skew, theta_u};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Which of the two equivalent parameterisations of the relative rotation to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Orientation {
    /// xi = theta-u(cR_p p*R_c*) with L_w of eq. (15).
    #[default]
    Xi,
    /// xi' = theta-u(c*R_p* pR_c) with L_w of eq. (17).
    XiPrime,
}

/// The orientation feature of points `i` and `j` of a view (P1 and P2 in the paper's s_sp).
#[derive(Clone, Copy, Debug)]
pub struct TwoPointOrientation {
    pub i: usize,
    pub j: usize,
    pub orientation: Orientation,
}

impl Default for TwoPointOrientation {
    fn default() -> Self {
        Self {
            i: 1,
            j: 2,
            orientation: Orientation::Xi,
        }
    }
}

/// cR_p = [v1 v2 v3] of eq. (7), built from two spherical points: v1 = p_is, v2 the normalised
/// projection of p_js - p_is on the plane orthogonal to p_is, v3 = v1 x v2.
#[derive(Clone, Copy, Debug)]
pub struct TwoPointFrame {
    pub v: Matrix3<f64>,
    /// p_is . p_js
    pub cos: f64,
    /// |Gamma_pis (p_js - p_is)|
    pub nu: f64,
}

impl TwoPointFrame {
    pub fn new(pi: &Vector3<f64>, pj: &Vector3<f64>) -> Result<Self, FeatureError> {
        let cos = pi.dot(pj);
        let u = pj - pi * cos; // eq. (38) of Appendix A
        let nu = u.norm();
        if nu < 1e-12 {
            return Err(FeatureError::Degenerate("C, P_i and P_j are aligned"));
        }
        let v2 = u / nu;
        Ok(Self {
            v: Matrix3::from_columns(&[*pi, v2, pi.cross(&v2)]),
            cos,
            nu,
        })
    }

    /// L_{w,v} of eq. (11): the translation part of the tangent vector zeta = L_{w,v} v - w
    /// (eq. (9)), valid for any configuration of the two points; ranges |P_i|, |P_j|.
    pub fn l_omega_v(&self, range_i: f64, range_j: f64) -> Matrix3<f64> {
        let (v1, v2, v3) = (self.v.column(0), self.v.column(1), self.v.column(2));
        let delta_p = (self.cos * range_j - range_i) / (range_j * self.nu);
        (v1 * v3.transpose() * delta_p + v2 * v3.transpose() - v3 * v2.transpose()) / range_i
    }
}

/// (1 - sinc(th)/sinc^2(th/2)) / th^2, the coefficient of [xi]x^2 in L_w, robust near 0.
fn lw_quadratic_coefficient(theta: f64) -> f64 {
    if theta < 1e-3 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        let h = sinc(0.5 * theta);
        (1.0 - sinc(theta) / (h * h)) / (theta * theta)
    }
}

/// L_w(theta, u) of eq. (17) (`sign` = +1, for xi' and for c*Rc-type theta-u, T-RO 2009 eq. (28))
/// or of eq. (15) (`sign` = -1, for xi): sign I + 1/2 [tu]x + sign c(theta) [tu]x^2.
pub fn l_omega(tu: &Vector3<f64>, sign: f64) -> Matrix3<f64> {
    let k = skew(tu);
    Matrix3::identity() * sign + k * 0.5 + k * k * (sign * lw_quadratic_coefficient(tu.norm()))
}

impl Feature for TwoPointOrientation {
    fn name(&self) -> &'static str {
        match self.orientation {
            Orientation::Xi => "xi",
            Orientation::XiPrime => "xi_prime",
        }
    }

    fn dim(&self) -> usize {
        3
    }

    /// A theta-u vector.
    fn bounds(&self, _: &Ranges) -> (Vec<f64>, Vec<f64>) {
        angles()
    }

    /// L_xi = [-L_w L_{w,v}, L_w] (eq. (6), from eqs. (14)-(16)).
    fn measure(&self, view: &View, reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        require_points(view, self.i.max(self.j) + 1)?;
        let frame = TwoPointFrame::new(&view.sphere_point(self.i), &view.sphere_point(self.j))?;
        let frame_star = TwoPointFrame::new(&reference.sphere_point(self.i), &reference.sphere_point(self.j))?.v;
        let lwv = frame.l_omega_v(range_of(view, est, self.i)?, range_of(view, est, self.j)?);
        let frame = frame.v;
        let (xi, lw) = match self.orientation {
            Orientation::Xi => {
                let xi = theta_u(&Rotation3::from_matrix_unchecked(frame * frame_star.transpose()));
                (xi, l_omega(&xi, -1.0))
            }
            Orientation::XiPrime => {
                let xi = theta_u(&Rotation3::from_matrix_unchecked(frame_star * frame.transpose()));
                (xi, l_omega(&xi, 1.0))
            }
        };
        let mut l = DMatrix::zeros(3, 6);
        l.view_mut((0, 0), (3, 3)).copy_from(&(-lw * lwv));
        l.view_mut((0, 3), (3, 3)).copy_from(&lw);
        Ok(Measured {
            s: DVector::from_column_slice(xi.as_slice()),
            l,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::features::check::{
        PoseDraws, check_against_finite_differences, random_pose, tro2011_desired, true_estimates,
    };
    use crate::object::three_points;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn xi_and_xi_prime_interaction_matrices_match_finite_differences() {
        for (orientation, seed) in [(Orientation::Xi, 31), (Orientation::XiPrime, 32)] {
            let f = TwoPointOrientation {
                orientation,
                ..Default::default()
            };
            check_against_finite_differences(
                &f,
                &three_points(0.5, 0.15),
                &Camera::default(),
                &PoseDraws {
                    desired: tro2011_desired(),
                    t: 0.5,
                    angle: 0.8,
                    poses: 200,
                    seed,
                },
            );
        }
    }

    #[test]
    fn xi_on_a_fish_eye_camera_matches_finite_differences() {
        let cam = Camera::unified(Default::default(), 0.7, 2.0);
        check_against_finite_differences(
            &TwoPointOrientation::default(),
            &three_points(0.5, 0.15),
            &cam,
            &PoseDraws {
                desired: tro2011_desired(),
                t: 0.5,
                angle: 0.8,
                poses: 200,
                seed: 33,
            },
        );
    }

    #[test]
    fn l_omega_inverse_maps_xi_to_minus_xi_and_xi_prime_is_minus_xi() {
        let mut rng = ChaCha8Rng::seed_from_u64(34);
        let target = three_points(0.5, 0.15);
        let cam = Camera::default();
        let reference = View::capture(&cam, &cam, &tro2011_desired(), &target).unwrap();
        let mut n = 0;
        while n < 200 {
            let pose = random_pose(&mut rng, &tro2011_desired(), 0.3, 1.2);
            let Ok(view) = View::capture(&cam, &cam, &pose, &target) else {
                continue;
            };
            let est = true_estimates(&target, &pose);
            let xi = TwoPointOrientation::default()
                .measure(&view, &reference, &est)
                .unwrap()
                .s;
            let xi = Vector3::new(xi[0], xi[1], xi[2]);
            // T-RO 2011 §III-A: L_w^-1(theta, u) xi = -xi, which turns eq. (19) into eq. (20).
            let lw_inv = l_omega(&xi, -1.0).try_inverse().unwrap();
            assert!((lw_inv * xi + xi).norm() < 1e-12 * (1.0 + xi.norm()));
            // det L_w = -1 / sinc^2(theta/2) (Appendix B).
            let s = sinc(0.5 * xi.norm());
            assert!((l_omega(&xi, -1.0).determinant() + 1.0 / (s * s)).abs() < 1e-12);
            let f = TwoPointOrientation {
                orientation: Orientation::XiPrime,
                ..Default::default()
            };
            let xp = f.measure(&view, &reference, &est).unwrap().s;
            assert!((xp + DVector::from_column_slice(xi.as_slice())).norm() < 1e-12);
            n += 1;
        }
    }

    #[test]
    fn general_l_omega_v_equals_the_specific_one_for_a_tangent_mark() {
        // T-RO 2011 §II-B: when OP_i ⟂ P_iP_j, delta_c = -r3.v2 / r3.v1 equals delta_p (eq. (10) = (11)).
        let o = Vector3::new(0.1, -0.05, 1.0);
        let r3 = Vector3::new(0.2, 0.1, 1.0).normalize();
        let pi = o - r3 * 0.1;
        let tangent = r3.cross(&Vector3::x()).normalize();
        let pj = pi + tangent * 0.07;
        let frame = TwoPointFrame::new(&pi.normalize(), &pj.normalize()).unwrap();
        let r3c = (o - pi).normalize();
        let delta_c = -r3c.dot(&frame.v.column(1)) / r3c.dot(&frame.v.column(0));
        let delta_p = (frame.cos * pj.norm() - pi.norm()) / (pj.norm() * frame.nu);
        assert!((delta_c - delta_p).abs() < 1e-12, "{delta_c} vs {delta_p}");
    }
}
