//! The seeded distribution of initial camera poses (`InitialPoses`): the place a scenario's
//! start distribution is drawn from.

use crate::geometry::{Pose, rotation_from_theta_u};
use crate::plant::arm::JointLimits;
use crate::scenario::{InitialPoses, JointStarts, Rotations};
use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3, Vector4};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// c*Tc drawn from the spec's distribution: t uniform per axis, then the rotation as
/// `orientation` says.
pub(super) fn draw(initial: &InitialPoses, rng: &mut ChaCha8Rng) -> Pose {
    let t = Vector3::from_fn(|i, _| {
        let b = initial.translation[i];
        if b > 0.0 { rng.random_range(-b..=b) } else { 0.0 }
    });
    let rotation = match initial.orientation {
        Rotations::AxisAngle => axis_angle(initial.rotation, rng),
        Rotations::Uniform => uniform(initial.rotation, rng),
        Rotations::OpticalAxis => {
            let angle = if initial.rotation > 0.0 {
                rng.random_range(-initial.rotation..=initial.rotation)
            } else {
                0.0
            };
            Rotation3::from_axis_angle(&Vector3::z_axis(), angle)
        }
    };
    Pose::from_parts(t.into(), rotation)
}

/// Joint angles drawn uniform within `spread` of `home`, clipped to the limits.
pub(super) fn draw_joints(
    joints: &JointStarts,
    home: &[f64],
    limits: &[JointLimits],
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    home.iter()
        .zip(&joints.spread)
        .zip(limits)
        .map(|((h, s), l)| {
            let q = if *s > 0.0 { h + rng.random_range(-s..=*s) } else { *h };
            q.clamp(l.lower, l.upper)
        })
        .collect()
}

/// Whether some joint of `q` is within `within` rad of one of its limits.
pub(super) fn near_a_limit(q: &[f64], limits: &[JointLimits], within: f64) -> bool {
    q.iter()
        .zip(limits)
        .any(|(q, l)| q - l.lower <= within || l.upper - q <= within)
}

/// A uniformly random axis, an angle uniform in [0, max].
fn axis_angle(max: f64, rng: &mut ChaCha8Rng) -> Rotation3<f64> {
    let axis = loop {
        let a = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
        let n: f64 = a.norm();
        if n > 1e-9 {
            break a / n;
        }
    };
    let angle = if max > 0.0 { rng.random_range(0.0..=max) } else { 0.0 };
    rotation_from_theta_u(&(axis * angle))
}

/// Uniform over the rotations of angle at most `max` (the Haar measure restricted): a unit
/// quaternion from four normals is uniform on SO(3); those past `max` are drawn again.
fn uniform(max: f64, rng: &mut ChaCha8Rng) -> Rotation3<f64> {
    loop {
        let q = Vector4::from_fn(|_, _| StandardNormal.sample(rng));
        let n: f64 = q.norm();
        if n < 1e-9 {
            continue;
        }
        let q = UnitQuaternion::from_quaternion(Quaternion::from_vector(q / n));
        if q.angle() <= max {
            return q.to_rotation_matrix();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The angle of a rotation uniform on SO(3) has the CDF (t - sin t) / pi; restricted to
    /// angles at most `max`, the same CDF renormalised.
    #[test]
    fn uniform_rotations_follow_the_haar_measure() {
        let cdf = |t: f64| (t - t.sin()) / std::f64::consts::PI;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for max in [std::f64::consts::PI, 1.0] {
            let n = 40_000;
            let angles: Vec<f64> = (0..n).map(|_| uniform(max, &mut rng).angle()).collect();
            assert!(angles.iter().all(|a| *a <= max + 1e-12));
            for k in 1..8 {
                let t = max * k as f64 / 8.0;
                let got = angles.iter().filter(|a| **a <= t).count() as f64 / n as f64;
                let want = cdf(t) / cdf(max);
                // Four standard deviations of a binomial proportion.
                let tol = 4.0 * (want * (1.0 - want) / n as f64).sqrt() + 1e-3;
                assert!((got - want).abs() < tol, "max {max}, t {t}: {got} vs {want}");
            }
        }
    }
}
