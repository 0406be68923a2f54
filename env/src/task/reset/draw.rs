//! The seeded distribution of initial camera poses (`InitialPoses`): the place a scenario's
//! start distribution is drawn from.

use crate::geometry::{Pose, rotation_from_theta_u};
use crate::task::InitialPoses;
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// c*Tc drawn from the spec's distribution: t uniform per axis, a uniformly random axis, an
/// angle uniform in [0, rotation].
pub(super) fn draw(initial: &InitialPoses, rng: &mut ChaCha8Rng) -> Pose {
    let t = Vector3::from_fn(|i, _| {
        let b = initial.translation[i];
        if b > 0.0 { rng.random_range(-b..=b) } else { 0.0 }
    });
    let axis = loop {
        let a = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
        let n: f64 = a.norm();
        if n > 1e-9 {
            break a / n;
        }
    };
    let angle = if initial.rotation > 0.0 {
        rng.random_range(0.0..=initial.rotation)
    } else {
        0.0
    };
    Pose::from_parts(t.into(), rotation_from_theta_u(&(axis * angle)))
}
