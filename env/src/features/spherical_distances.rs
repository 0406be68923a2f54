//! s_t = (d01, d02, d12): distances between the spherical projections of three points, invariant
//! to camera rotations (T-RO 2011 §II-A, eqs. (1)-(5)), and the singularity analysis of its L_v
//! (Theorem 1, eqs. (48)-(53)).

use super::{Estimates, Feature, FeatureError, Measured, Ranges, range_of, require_points};
use crate::camera::View;
use nalgebra::{DMatrix, DVector, Matrix3, RowVector3, Vector3};

/// The point pairs of s_t, in the paper's order.
const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

/// s_t of the first three points of a view.
#[derive(Clone, Copy, Debug, Default)]
pub struct SphericalDistances;

impl SphericalDistances {
    /// s_t and the 3x3 block L_v (eq. (5)) from the spherical points and their estimated ranges.
    pub fn distances_and_lv(
        ps: &[Vector3<f64>; 3],
        ranges: &[f64; 3],
    ) -> Result<(Vector3<f64>, Matrix3<f64>), FeatureError> {
        let mut d = Vector3::zeros();
        let mut lv = Matrix3::zeros();
        for (row, &(i, j)) in PAIRS.iter().enumerate() {
            let dij = (ps[i] - ps[j]).norm(); // eq. (1)
            if dij < 1e-12 {
                return Err(FeatureError::Degenerate("two points project to the same image point"));
            }
            d[row] = dij;
            // eq. (4): (1/d_ij) (p_is^T Gamma_j / |P_j| + p_js^T Gamma_i / |P_i|), Gamma_k = I - p_ks p_ks^T.
            let gi = ps[j].transpose() - ps[i].transpose() * ps[i].dot(&ps[j]);
            let gj = ps[i].transpose() - ps[j].transpose() * ps[i].dot(&ps[j]);
            let r: RowVector3<f64> = (gj / ranges[j] + gi / ranges[i]) / dij;
            lv.set_row(row, &r);
        }
        Ok((d, lv))
    }

    /// The spherical points and estimated ranges of the first three points of a view.
    pub fn spherical_points(view: &View, est: &Estimates) -> Result<([Vector3<f64>; 3], [f64; 3]), FeatureError> {
        require_points(view, 3)?;
        let ps = [view.sphere_point(0), view.sphere_point(1), view.sphere_point(2)];
        let ranges = [
            range_of(view, est, 0)?,
            range_of(view, est, 1)?,
            range_of(view, est, 2)?,
        ];
        Ok((ps, ranges))
    }
}

impl Feature for SphericalDistances {
    fn name(&self) -> &'static str {
        "s_t"
    }

    fn dim(&self) -> usize {
        3
    }

    /// Chords of the unit sphere.
    fn bounds(&self, _: &Ranges) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 3], vec![2.0; 3])
    }

    /// L_{s_t} = [L_v 0] (eq. (5)): the zero rotation block is the invariance to rotations.
    fn measure(&self, view: &View, _reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        let (ps, ranges) = Self::spherical_points(view, est)?;
        let (d, lv) = Self::distances_and_lv(&ps, &ranges)?;
        let mut l = DMatrix::zeros(3, 6);
        l.view_mut((0, 0), (3, 3)).copy_from(&lv);
        Ok(Measured {
            s: DVector::from_column_slice(d.as_slice()),
            l,
        })
    }
}

/// det(L_v) in the factorised form of T-RO 2011 eq. (50), from the points in the camera frame:
/// alpha01 alpha02 alpha12 (k10 k02 k21 + k01 k20 k12) |P1, P0, P2| with
/// alpha_ij = 1/(d_ij |P_i| |P_j|) and k_ij = 1 - (|P_i|/|P_j|) cos(P_i, P_j) (eq. (48)).
pub fn det_lv_factorised(p: &[Vector3<f64>; 3]) -> f64 {
    let n = [p[0].norm(), p[1].norm(), p[2].norm()];
    let cos = |i: usize, j: usize| p[i].dot(&p[j]) / (n[i] * n[j]);
    let k = |i: usize, j: usize| 1.0 - n[i] / n[j] * cos(i, j);
    let alpha = |i: usize, j: usize| 1.0 / ((p[i] / n[i] - p[j] / n[j]).norm() * n[i] * n[j]);
    let triple = Matrix3::from_columns(&[p[1], p[0], p[2]]).determinant();
    alpha(0, 1) * alpha(0, 2) * alpha(1, 2) * (k(1, 0) * k(0, 2) * k(2, 1) + k(0, 1) * k(2, 0) * k(1, 2)) * triple
}

/// Signed distance, in the plane of the three points, from the orthogonal projection of the camera
/// centre (the origin of the frame the points are given in) to their circumcircle: zero exactly
/// when the camera is on the cylinder of singularities of Theorem 1 (eqs. (51)-(54)), negative
/// inside it.
pub fn circumcircle_distance(p: &[Vector3<f64>; 3]) -> f64 {
    let (a, b) = (p[0] - p[2], p[1] - p[2]);
    let axb = a.cross(&b);
    let centre = p[2] + (b * a.norm_squared() - a * b.norm_squared()).cross(&axb) / (2.0 * axb.norm_squared());
    let radius = (p[0] - centre).norm();
    let n = axb.normalize();
    let foot = n * p[0].dot(&n);
    (foot - centre).norm() - radius
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::features::check::{
        PoseDraws, check_against_finite_differences, random_pose, tro2011_desired, true_estimates,
    };
    use crate::geometry::exp_twist;
    use crate::object::three_points;
    use nalgebra::{Point3, Vector6};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn camera_points(pose: &crate::geometry::Pose) -> [Vector3<f64>; 3] {
        let t = three_points(0.5, 0.15);
        [0, 1, 2].map(|i| (pose * Point3::from(t.point(i))).coords)
    }

    #[test]
    fn s_t_interaction_matrix_matches_finite_differences() {
        check_against_finite_differences(
            &SphericalDistances,
            &three_points(0.5, 0.15),
            &Camera::default(),
            &PoseDraws {
                desired: tro2011_desired(),
                t: 0.5,
                angle: 0.6,
                poses: 200,
                seed: 21,
            },
        );
    }

    #[test]
    fn rotation_block_is_exactly_zero_and_distances_are_rotation_invariant() {
        let cam = Camera::unified(Default::default(), 0.0, 1.0);
        let target = three_points(0.5, 0.15);
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let reference = View::capture(&cam, &cam, &tro2011_desired(), &target).unwrap();
        for _ in 0..200 {
            let pose = random_pose(&mut rng, &tro2011_desired(), 0.4, 0.5);
            let Ok(view) = View::capture(&cam, &cam, &pose, &target) else {
                continue;
            };
            let m = SphericalDistances
                .measure(&view, &reference, &true_estimates(&target, &pose))
                .unwrap();
            assert_eq!(m.l.view((0, 3), (3, 3)).iter().filter(|x| **x != 0.0).count(), 0);
            // A pure rotation of the camera (any size) leaves every d_ij unchanged.
            let w = Vector6::new(0.0, 0.0, 0.0, 0.1, -0.2, 0.15);
            let rotated = exp_twist(&w, 1.0).inverse() * pose;
            if let Ok(v2) = View::capture(&cam, &cam, &rotated, &target) {
                let m2 = SphericalDistances
                    .measure(&v2, &reference, &true_estimates(&target, &rotated))
                    .unwrap();
                assert!((m2.s - &m.s).norm() < 1e-13);
            }
        }
    }

    #[test]
    fn det_lv_equals_its_factorised_form() {
        let target = three_points(0.5, 0.15);
        let cam = Camera::default();
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let reference = View::capture(&cam, &cam, &tro2011_desired(), &target).unwrap();
        let mut checked = 0;
        while checked < 200 {
            let pose = random_pose(&mut rng, &tro2011_desired(), 0.8, 0.6);
            let Ok(view) = View::capture(&cam, &cam, &pose, &target) else {
                continue;
            };
            let m = SphericalDistances
                .measure(&view, &reference, &true_estimates(&target, &pose))
                .unwrap();
            let det = m.l.view((0, 0), (3, 3)).determinant();
            let fact = det_lv_factorised(&camera_points(&pose));
            assert!(
                (det - fact).abs() <= 1e-10 * det.abs().max(1e-12),
                "det {det} vs eq. (50) {fact}"
            );
            checked += 1;
        }
    }

    /// det(L_v) (eq. (50)) divided by the product of the row norms of L_v: a scale-free measure,
    /// |det| <= 1, that is 1 for orthogonal rows.
    fn normalised_det(p: &[Vector3<f64>; 3]) -> f64 {
        let ps = p.map(|q| q.normalize());
        let (_, lv) = SphericalDistances::distances_and_lv(&ps, &p.map(|q| q.norm())).unwrap();
        det_lv_factorised(p) / (0..3).map(|r| lv.row(r).norm()).product::<f64>()
    }

    #[test]
    fn det_lv_vanishes_on_the_cylinder_and_for_aligned_points_only() {
        // Camera centres on the cylinder: the foot of the camera on the plane of the points is on
        // the circumcircle (radius 0.5, centred on the object z axis, plane z = 0.15).
        for k in 0..12 {
            let phi = k as f64 * std::f64::consts::TAU / 12.0 + 0.1;
            for &(rho, height) in &[(0.5, -1.5), (0.5, -0.8), (0.3, -1.5), (0.8, -1.2), (0.0, -2.0)] {
                let centre = Vector3::new(rho * phi.cos(), rho * phi.sin(), 0.15 + height);
                // Camera frame parallel to the object frame: cTo has translation -centre.
                let pose = crate::geometry::Pose::from_parts((-centre).into(), nalgebra::Rotation3::identity());
                let p = camera_points(&pose);
                let det = normalised_det(&p);
                let dist = circumcircle_distance(&p);
                assert!((dist - (rho - 0.5)).abs() < 1e-12);
                if rho == 0.5 {
                    assert!(det.abs() < 1e-9, "on the cylinder det = {det}");
                } else {
                    assert!(det.abs() > 1e-2, "off the cylinder (rho {rho}) det = {det}");
                }
            }
        }
        // Approaching the cylinder, det(L_v) goes to zero linearly in the distance to it: it is a
        // simple zero of the determinant, not a small value everywhere near it.
        let det_at = |rho: f64| {
            let centre = Vector3::new(rho * 0.3f64.cos(), rho * 0.3f64.sin(), -1.0);
            let pose = crate::geometry::Pose::from_parts((-centre).into(), nalgebra::Rotation3::identity());
            normalised_det(&camera_points(&pose))
        };
        let slopes = [1e-2, 1e-3, 1e-4].map(|eps| det_at(0.5 + eps) / eps);
        assert!(slopes[2].abs() > 1e-2);
        assert!(((slopes[1] - slopes[2]) / slopes[2]).abs() < 1e-2, "{slopes:?}");
        assert!(det_at(0.5 - 1e-4).signum() != det_at(0.5 + 1e-4).signum());
        // Aligned points: |P1, P0, P2| = 0, whatever the camera position.
        let aligned = [
            Vector3::new(-0.3, 0.1, 2.0),
            Vector3::new(0.0, 0.1, 2.0),
            Vector3::new(0.4, 0.1, 2.0),
        ];
        assert!(det_lv_factorised(&aligned).abs() < 1e-14);
    }
}
