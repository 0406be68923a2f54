//! theta-u: the axis-angle vector of a rotation (log and exp of SO(3)), robust near 0 and near pi.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// `sin(x) / x`, with its Taylor series near 0 so that it is exact to machine precision there.
pub fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 { 1.0 - x * x / 6.0 } else { x.sin() / x }
}

/// `(1 - cos x) / x^2`, the second Rodrigues coefficient, robust near 0.
fn one_minus_cos_over_sq(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        0.5 - x * x / 24.0
    } else {
        let h = 0.5 * x;
        let s = sinc(h);
        0.5 * s * s
    }
}

/// The skew-symmetric matrix `[v]x`, such that `[v]x w = v x w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// exp of so(3): the rotation of angle `|tu|` about `tu / |tu|` (Rodrigues, T-RO 2011 eq. (13)).
pub fn rotation_from_theta_u(tu: &Vector3<f64>) -> Rotation3<f64> {
    let theta = tu.norm();
    let k = skew(tu);
    let m = Matrix3::identity() + sinc(theta) * k + one_minus_cos_over_sq(theta) * k * k;
    Rotation3::from_matrix_unchecked(m)
}

/// The angle of `r` in [0, pi]: nalgebra's `Rotation3::angle`, but never NaN. Its acos reads
/// (trace - 1) / 2, which rounding puts a hair above 1 at a rotation that has converged to the
/// identity.
pub fn rotation_angle(r: &Rotation3<f64>) -> f64 {
    let m = r.matrix();
    ((m[(0, 0)] + m[(1, 1)] + m[(2, 2)] - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
}

/// log of SO(3): the theta-u vector of `r`, with theta in [0, pi].
///
/// The angle comes from `atan2(sin, cos)` (no `acos` loss of precision near 0 or pi). Near 0 the
/// axis comes from the antisymmetric part divided by `sinc`; near pi, where that part vanishes,
/// it comes from the symmetric part `(R + R^T)/2 - cos(theta) I = (1 - cos(theta)) u u^T`.
pub fn theta_u(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let a = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5;
    let s = a.norm();
    let c = ((m.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = s.atan2(c);
    if c > -0.9 {
        return a / sinc(theta);
    }
    // Near pi: u u^T from the symmetric part, using the largest diagonal element for stability.
    let one_c = 1.0 - c;
    let k = (0..3).max_by(|&i, &j| m[(i, i)].total_cmp(&m[(j, j)])).unwrap_or(0);
    let mut u = Vector3::zeros();
    u[k] = ((m[(k, k)] - c) / one_c).max(0.0).sqrt();
    for j in 0..3 {
        if j != k {
            u[j] = 0.5 * (m[(j, k)] + m[(k, j)]) / (one_c * u[k]);
        }
    }
    if u.dot(&a) < 0.0 {
        u = -u;
    }
    u.normalize() * theta
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_angle_of_a_rotation_rounded_past_the_identity_is_zero_not_nan() {
        // A trace of 3 + 2 ulp: what a camera converged onto its desired pose can give.
        let m = Matrix3::from_diagonal(&Vector3::new(1.0 + f64::EPSILON, 1.0 + f64::EPSILON, 1.0));
        let r = Rotation3::from_matrix_unchecked(m);
        assert!(r.angle().is_nan(), "nalgebra's acos has no clamp");
        assert_eq!(rotation_angle(&r), 0.0);
        for tu in [Vector3::new(0.3, -0.2, 0.1), Vector3::new(0.0, 3.0, 0.0)] {
            let r = rotation_from_theta_u(&tu);
            assert_eq!(rotation_angle(&r), r.angle());
        }
    }

    fn random_axis(rng: &mut ChaCha8Rng) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }

    #[test]
    fn theta_u_round_trips_near_zero_mid_range_and_pi() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let angles = [
            0.0,
            1e-12,
            1e-8,
            1e-5,
            1e-3,
            0.5,
            2.0,
            3.0,
            std::f64::consts::PI - 1e-3,
            std::f64::consts::PI - 1e-6,
            std::f64::consts::PI - 1e-9,
        ];
        for &theta in &angles {
            for _ in 0..50 {
                let tu = random_axis(&mut rng) * theta;
                let back = theta_u(&rotation_from_theta_u(&tu));
                assert!((back - tu).norm() < 1e-9, "theta {theta}: {tu:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn theta_u_at_exactly_pi_gives_an_axis_of_that_rotation() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..50 {
            let u = random_axis(&mut rng);
            let r = rotation_from_theta_u(&(u * std::f64::consts::PI));
            let back = theta_u(&r);
            assert!((back.norm() - std::f64::consts::PI).abs() < 1e-9);
            // At pi, u and -u are the same rotation.
            assert!((rotation_from_theta_u(&back).matrix() - r.matrix()).norm() < 1e-9);
        }
    }

    #[test]
    fn exp_matches_nalgebra_and_is_orthonormal() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let tu = random_axis(&mut rng) * rng.random_range(0.0..3.1);
            let r = rotation_from_theta_u(&tu);
            let na = Rotation3::from_scaled_axis(tu);
            assert!((r.matrix() - na.matrix()).norm() < 1e-12);
            assert!((r.matrix() * r.matrix().transpose() - Matrix3::identity()).norm() < 1e-12);
        }
    }

    #[test]
    fn skew_is_the_cross_product() {
        let a = Vector3::new(0.3, -1.2, 2.0);
        let b = Vector3::new(-0.7, 0.4, 0.9);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }

    #[test]
    fn sinc_is_continuous_at_its_switch() {
        let x = 1e-4;
        assert!((sinc(x * (1.0 - 1e-12)) - x.sin() / x).abs() < 1e-15);
        assert_eq!(sinc(0.0), 1.0);
    }
}
