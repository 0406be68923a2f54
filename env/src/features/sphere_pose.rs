//! s_n = (s, theta-u): six features for a marked ball, the CC target or the special sphere
//! (T-RO 2009 §V-A2, §V-B, §V-C).
//!
//! The partial pose (cto/R, cRo) is recovered from the image alone: s from the ellipse moments
//! (eqs. (13)-(16)), then the marks lifted to the unit sphere and placed in 3-D up to the scale R.

use super::sphere::{centre_of_view, interaction as centre_interaction};
use super::{Estimates, Feature, FeatureError, Measured, Ranges, angles, concat, l_omega, require_points, symmetric};
use crate::camera::View;
use crate::geometry::theta_u;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// Where the second mark lies (the first, P1, is always on the sphere's surface).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Marks {
    /// CC target (T-RO 2009 §V-A): P3 ends the tangent vector P1P3 at P1.
    Tangent,
    /// Special sphere (T-RO 2009 §V-B): P2 is a second point of the surface.
    #[default]
    Surface,
}

/// The three translational features.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpherePoseTranslation {
    /// s = O/R (T-RO 2009 eq. (7)), linearly linked to v: s_n = (s, theta-u), eq. (27).
    S,
    /// s_t = s* - c*Rc s = c*t_c / R (T-RO 2009 eq. (38)): translation decoupled from rotation.
    St,
}

/// s_n = (s, theta-u) or (s_t, theta-u), theta-u of c*Rc = c*Ro (cRo)^T, the desired cRo read
/// from the reference view.
#[derive(Clone, Copy, Debug)]
pub struct SpherePose {
    pub marks: Marks,
    pub translation: SpherePoseTranslation,
}

impl Feature for SpherePose {
    fn name(&self) -> &'static str {
        match self.translation {
            SpherePoseTranslation::S => "s_n",
            SpherePoseTranslation::St => "s_n_st",
        }
    }

    fn dim(&self) -> usize {
        6
    }

    /// |s| is bounded by the range, |s_t| = |s* - c*Rc s| by twice that; theta-u is an angle.
    fn bounds(&self, r: &Ranges) -> (Vec<f64>, Vec<f64>) {
        let b = match self.translation {
            SpherePoseTranslation::S => r.ball,
            SpherePoseTranslation::St => 2.0 * r.ball,
        };
        concat([symmetric(3, b), angles()])
    }

    /// T-RO 2009 eq. (27) for (s, theta-u) and eq. (39) for (s_t, theta-u), R^ for R.
    fn measure(&self, view: &View, reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        let (s, c_r_o) = partial_pose(view, self.marks)?;
        let (s_star, cd_r_o) = partial_pose(reference, self.marks)?;
        let cd_r_c = cd_r_o * c_r_o.inverse();
        let tu = theta_u(&cd_r_c);
        let mut l = DMatrix::zeros(6, 6);
        let top = match self.translation {
            SpherePoseTranslation::S => {
                l.rows_mut(0, 3).copy_from(&centre_interaction(&s, est.radius));
                s
            }
            SpherePoseTranslation::St => {
                l.fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&(cd_r_c.matrix() / est.radius));
                s_star - cd_r_c * s
            }
        };
        l.fixed_view_mut::<3, 3>(3, 3).copy_from(&l_omega(&tu, 1.0)); // T-RO 2009 eq. (28)
        Ok(Measured {
            s: DVector::from_iterator(6, top.iter().chain(tu.iter()).copied()),
            l,
        })
    }
}

/// (cto/R, cRo) from the image of a marked ball: s, then cRo = [r1 r2 r3] with r3 from P1
/// (T-RO 2009 eqs. (30)-(33)) and r2 from the second mark (eqs. (29), (35), (37)).
fn partial_pose(view: &View, marks: Marks) -> Result<(Vector3<f64>, Rotation3<f64>), FeatureError> {
    require_points(view, 2)?;
    let s = centre_of_view(view)?;
    let p1 = surface_point(&s, &view.sphere_point(0))?;
    // T-RO 2009 eqs. (30), (33): r3 = (cto - P1)/R = s - (K1/r) p1s, unit since |O - P1| = R.
    let r3 = s - p1;
    let p2 = match marks {
        Marks::Surface => surface_point(&s, &view.sphere_point(1))?,
        Marks::Tangent => tangent_point(&p1, &r3, &view.sphere_point(1))?,
    };
    let r2 = second_axis(&(p2 - p1), &r3)?;
    let r1 = r2.cross(&r3);
    Ok((
        s,
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[r1, r2, r3])),
    ))
}

/// P/R of a mark on the sphere, seen along the unit ray `ps`: ||P||/R = K/r with
/// K = cos(phi) - sqrt(r^2 - sin^2(phi)), cos(phi) = o_s . p_s, r = 1/||s|| (T-RO 2009
/// eqs. (31)-(32), (34); the paper writes phi for o_s . p_s, which is cos(phi)).
///
/// sigma = -1 picks the nearer intersection of the ray with the ball, the one that faces the
/// camera: (P - O) . P = -||P|| ||O|| sqrt(r^2 - sin^2 phi) < 0, i.e. ||P|| < K_O. The image alone
/// cannot tell that a true mark is hidden behind the ball (its ray meets the front first), so
/// occlusion must be decided where the image is formed; here a ray that misses the ball or grazes
/// its rim (r^2 - sin^2 phi <= 0, where visibility is undecided and dP/dt is unbounded) is rejected.
pub(crate) fn surface_point(s: &Vector3<f64>, ps: &Vector3<f64>) -> Result<Vector3<f64>, FeatureError> {
    let d = s.norm();
    let r = 1.0 / d;
    let cos_phi = s.dot(ps) / d;
    let disc = r * r - (1.0 - cos_phi * cos_phi);
    if disc <= 0.0 {
        return Err(FeatureError::Degenerate("mark outside the ball's image or on its rim"));
    }
    let k = cos_phi - disc.sqrt();
    if k <= 0.0 {
        return Err(FeatureError::Degenerate("mark ray points away from the ball"));
    }
    Ok(ps * (k / r))
}

/// P3/R of the CC target's tangent mark: P3 is on the tangent plane at P1, (X - P1) . r3 = 0,
/// so P3/R = ((P1/R) . r3 / (p3s . r3)) p3s. (T-RO 2009 recovers it with the diffeomorphism of
/// its ref. [15]; this is the same geometry written as a ray-plane intersection.)
///
/// P3 cannot be hidden while P1 faces the camera: the camera and P3 lie on the same side of that
/// tangent plane, the side away from the ball.
pub(crate) fn tangent_point(
    p1: &Vector3<f64>,
    r3: &Vector3<f64>,
    p3s: &Vector3<f64>,
) -> Result<Vector3<f64>, FeatureError> {
    let den = p3s.dot(r3);
    let lambda = p1.dot(r3) / den;
    if den.abs() < 1e-12 || lambda <= 0.0 {
        return Err(FeatureError::Degenerate(
            "tangent mark seen edge-on or behind the camera",
        ));
    }
    Ok(p3s * lambda)
}

/// r2 from a = (P2 - P1)/R = lambda1 r3 + lambda2 r2 (T-RO 2009 eqs. (29), (35), (37)), lambda2 > 0.
///
/// The sign follows eq. (35), a12 = P2 - P1, and the target frames (P2 - P1 has a positive r2
/// component). T-RO 2009 eq. (36) prints K1/r p1s - K2/r p2s, which is P1 - P2: it would give -r2
/// and a cRo off by a half-turn about r3 (harmless in c*Ro cRo^T, wrong as a pose).
fn second_axis(a: &Vector3<f64>, r3: &Vector3<f64>) -> Result<Vector3<f64>, FeatureError> {
    let along = a - r3 * a.dot(r3);
    let n = along.norm();
    if n < 1e-9 * (1.0 + a.norm()) {
        return Err(FeatureError::Degenerate("second mark aligned with r3"));
    }
    Ok(along / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Camera, Intrinsics};
    use crate::features::check::{PoseDraws, check_against_finite_differences, random_pose, true_estimates};
    use crate::geometry::{Pose, PoseVector};
    use crate::object::{Target, cc_target, special_sphere, sphere};
    use nalgebra::Point3;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const R: f64 = 0.1;
    const T: f64 = 0.1;
    const ANGLE: f64 = 0.3;

    /// c*To: the ball 0.8 m ahead, P1 facing the camera.
    fn desired() -> Pose {
        PoseVector {
            t: [0.0, 0.0, 0.8],
            tu: [0.0; 3],
        }
        .to_pose()
    }

    fn targets() -> [(Marks, Target); 2] {
        [
            (Marks::Tangent, cc_target(R, R / 2.0)),
            (Marks::Surface, special_sphere(R, 40f64.to_radians())),
        ]
    }

    fn cameras() -> [Camera; 2] {
        [Camera::default(), Camera::unified(Intrinsics::default(), 0.6, 2.0)]
    }

    /// Every surface mark faces the camera: (P - O) . P < 0 (the premise of sigma = -1).
    fn assert_marks_visible(target: &Target, pose: &Pose) {
        let o = pose.translation.vector;
        for (i, p) in target.points.iter().enumerate() {
            let pc = (pose * Point3::from(Vector3::from(*p))).coords;
            let on_surface = ((pc - o).norm() - R).abs() < 1e-12;
            assert!(!on_surface || (pc - o).dot(&pc) < 0.0, "mark {i} hidden");
        }
    }

    /// Runs `check` on `n` random visible poses of each target and camera.
    fn for_random_views(n: usize, seed: u64, check: impl Fn(Marks, &Target, &View, &View)) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for cam in cameras() {
            for (marks, target) in targets() {
                let reference = View::capture(&cam, &cam, &desired(), &target).unwrap();
                let mut done = 0;
                while done < n {
                    let pose = random_pose(&mut rng, &desired(), T, ANGLE);
                    let Ok(view) = View::capture(&cam, &cam, &pose, &target) else {
                        continue;
                    };
                    assert_marks_visible(&target, &pose);
                    check(marks, &target, &view, &reference);
                    done += 1;
                }
            }
        }
    }

    #[test]
    fn recovered_rotation_is_the_true_c_r_o() {
        for_random_views(200, 51, |marks, _, view, _| {
            let (s, c_r_o) = partial_pose(view, marks).unwrap();
            assert!((s - view.pose.translation.vector / R).norm() < 1e-9 * s.norm());
            let err = (c_r_o.matrix() - view.pose.rotation.matrix()).norm();
            assert!(err < 1e-9, "{marks:?}: cRo off by {err:e}");
        });
    }

    #[test]
    fn theta_u_part_is_that_of_the_true_c_star_r_c() {
        let feature = |marks| SpherePose {
            marks,
            translation: SpherePoseTranslation::S,
        };
        for_random_views(200, 52, |marks, target, view, reference| {
            let m = feature(marks)
                .measure(view, reference, &true_estimates(target, &view.pose))
                .unwrap();
            let want = theta_u(&(reference.pose.rotation * view.pose.rotation.inverse()));
            let got = Vector3::new(m.s[3], m.s[4], m.s[5]);
            assert!((got - want).norm() < 1e-9, "{got:?} vs {want:?}");
        });
    }

    /// T-RO 2009 §V-C: s_t = c*t_c / R.
    #[test]
    fn s_t_is_the_scaled_translation_of_c_star_t_c() {
        let feature = |marks| SpherePose {
            marks,
            translation: SpherePoseTranslation::St,
        };
        for_random_views(200, 53, |marks, target, view, reference| {
            let m = feature(marks)
                .measure(view, reference, &true_estimates(target, &view.pose))
                .unwrap();
            let want = (reference.pose * view.pose.inverse()).translation.vector / R;
            let got = Vector3::new(m.s[0], m.s[1], m.s[2]);
            assert!((got - want).norm() < 1e-9, "{got:?} vs {want:?}");
        });
    }

    fn check_fd(marks: Marks, translation: SpherePoseTranslation, seed: u64) {
        let target = targets()
            .into_iter()
            .find(|(m, _)| *m == marks)
            .map(|(_, t)| t)
            .unwrap();
        check_against_finite_differences(
            &SpherePose { marks, translation },
            &target,
            &Camera::default(),
            &PoseDraws {
                desired: desired(),
                t: T,
                angle: ANGLE,
                poses: 200,
                seed,
            },
        );
    }

    #[test]
    fn s_n_cc_target_interaction_matrix_matches_finite_differences() {
        check_fd(Marks::Tangent, SpherePoseTranslation::S, 61);
    }

    #[test]
    fn s_n_special_sphere_interaction_matrix_matches_finite_differences() {
        check_fd(Marks::Surface, SpherePoseTranslation::S, 62);
    }

    #[test]
    fn s_n_st_interaction_matrix_matches_finite_differences() {
        check_fd(Marks::Tangent, SpherePoseTranslation::St, 63);
        check_fd(Marks::Surface, SpherePoseTranslation::St, 64);
    }

    /// T-RO 2009 eq. (41): L_{s_n*} L^_{s_n*}^-1 has the triple eigenvalues R^/R and 1.
    #[test]
    fn local_stability_eigenvalues_at_the_desired_pose() {
        let cam = Camera::default();
        for (marks, target) in targets() {
            let view = View::capture(&cam, &cam, &desired(), &target).unwrap();
            let feature = SpherePose {
                marks,
                translation: SpherePoseTranslation::S,
            };
            let est = true_estimates(&target, &desired());
            let l = feature.measure(&view, &view, &est).unwrap().l;
            for k in [2.0, 0.5] {
                let est_hat = Estimates {
                    radius: k * R,
                    ..est.clone()
                };
                let l_hat = feature.measure(&view, &view, &est_hat).unwrap().l;
                let prod = &l * l_hat.try_inverse().unwrap();
                let mut got: Vec<_> = prod.complex_eigenvalues().iter().copied().collect();
                got.sort_by(|a, b| a.re.total_cmp(&b.re));
                let mut want = [k, k, k, 1.0, 1.0, 1.0];
                want.sort_by(f64::total_cmp);
                for (g, w) in got.iter().zip(want) {
                    assert!((g.re - w).abs() < 1e-9 && g.im.abs() < 1e-9, "{got:?} vs {want:?}");
                }
            }
        }
    }

    #[test]
    fn mark_outside_the_ball_image_is_degenerate() {
        let cam = Camera::default();
        for (marks, target) in targets() {
            let mut view = View::capture(&cam, &cam, &desired(), &target).unwrap();
            view.points[0].x += 0.3;
            assert!(matches!(partial_pose(&view, marks), Err(FeatureError::Degenerate(_))));
        }
    }

    #[test]
    fn plain_ball_lacks_the_marks() {
        let cam = Camera::default();
        let view = View::capture(&cam, &cam, &desired(), &sphere(R)).unwrap();
        assert_eq!(
            partial_pose(&view, Marks::Surface).unwrap_err(),
            FeatureError::MissingPoints { needed: 2, got: 0 }
        );
    }
}
