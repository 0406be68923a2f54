//! Test harness: every interaction matrix against central differences of its feature under small
//! camera twists, on seeded random poses.

use super::{Estimates, Feature};
use crate::camera::{Camera, View};
use crate::geometry::{Pose, PoseVector, exp_twist};
use crate::object::Target;
use nalgebra::{DVector, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The desired pose of T-RO 2011 §IV-A: c*t_o = (0, 0, 2.35) m, no rotation.
pub fn tro2011_desired() -> Pose {
    PoseVector {
        t: [0.0, 0.0, 2.35],
        tu: [0.0; 3],
    }
    .to_pose()
}

/// True estimates at a pose: the depth of every point and the true radius (the desired depths
/// are the pose's own: a reference view taken there).
pub fn true_estimates(target: &Target, c_t_o: &Pose) -> Estimates {
    Estimates {
        depths: target.depths(c_t_o),
        desired_depths: target.depths(c_t_o),
        radius: target.ball.map_or(1.0, |b| b.radius),
    }
}

/// A camera displaced from the desired one by a random c*Tc: translation in [-t, t]^3, rotation of
/// angle up to `angle` about a random axis. Returns cTo.
pub fn random_pose(rng: &mut ChaCha8Rng, desired: &Pose, t: f64, angle: f64) -> Pose {
    let axis = loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm() > 0.1 && v.norm() <= 1.0 {
            break v.normalize();
        }
    };
    let tu = axis * rng.random_range(0.0..angle);
    let cd_t_c = PoseVector {
        t: [
            rng.random_range(-t..t),
            rng.random_range(-t..t),
            rng.random_range(-t..t),
        ],
        tu: [tu.x, tu.y, tu.z],
    }
    .to_pose();
    cd_t_c.inverse() * desired
}

/// Where a finite-difference check draws its poses: `poses` seeded draws of c*Tc around the
/// desired cTo, translations in +-`t` (m) per axis, rotations by up to `angle` (rad).
pub struct PoseDraws {
    pub desired: Pose,
    pub t: f64,
    pub angle: f64,
    pub poses: usize,
    pub seed: u64,
}

/// Asserts `L v` = central difference of s along exp(h v) to 1e-5 relative, for the six unit
/// twists and two random ones, on `draws.poses` random poses where the feature is defined.
pub fn check_against_finite_differences(feature: &dyn Feature, target: &Target, camera: &Camera, draws: &PoseDraws) {
    let PoseDraws {
        desired,
        t,
        angle,
        poses: n,
        seed,
    } = *draws;
    let desired = &desired;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let reference = View::capture(camera, camera, desired, target).expect("desired pose must be visible");
    let h = 1e-6;
    let (mut done, mut tries) = (0, 0);
    while done < n {
        tries += 1;
        assert!(
            tries < 50 * n,
            "{}: too few valid random poses ({done} of {n})",
            feature.name()
        );
        let pose = random_pose(&mut rng, desired, t, angle);
        let Ok(view) = View::capture(camera, camera, &pose, target) else {
            continue;
        };
        let at = |p: &Pose| Estimates {
            desired_depths: target.depths(desired),
            ..true_estimates(target, p)
        };
        let Ok(m) = feature.measure(&view, &reference, &at(&pose)) else {
            continue;
        };
        let mut twists: Vec<Vector6<f64>> = (0..6).map(|k| Vector6::from_fn(|i, _| (i == k) as u8 as f64)).collect();
        for _ in 0..2 {
            twists.push(Vector6::from_fn(|_, _| rng.random_range(-1.0..1.0)));
        }
        let mut ok = true;
        let mut fds = vec![];
        for v in &twists {
            let s_at = |sign: f64| -> Option<DVector<f64>> {
                let moved = exp_twist(v, sign * h).inverse() * pose;
                let view = View::capture(camera, camera, &moved, target).ok()?;
                feature.measure(&view, &reference, &at(&moved)).ok().map(|m| m.s)
            };
            let (Some(sp), Some(sm)) = (s_at(1.0), s_at(-1.0)) else {
                ok = false;
                break;
            };
            fds.push(feature.error(sp.as_slice(), sm.as_slice()) / (2.0 * h));
        }
        if !ok {
            continue;
        }
        for (v, fd) in twists.iter().zip(&fds) {
            let lv = &m.l * DVector::from_column_slice(v.as_slice());
            let tol = 1e-5 * lv.norm() + 1e-8 * (1.0 + m.s.norm());
            let err = (fd - &lv).norm();
            assert!(
                err <= tol,
                "{}: L v differs from finite differences by {err:e} (tol {tol:e})\npose {:?}\nv {v:?}\nLv {lv:?}\nfd {fd:?}",
                feature.name(),
                PoseVector::from_pose(&pose),
            );
        }
        done += 1;
    }
}
