//! Rigid poses and the twist exponential map.

use super::theta_u::{rotation_from_theta_u, sinc, skew, theta_u};
use nalgebra::{IsometryMatrix3, Matrix3, Translation3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// A rigid transform `aTb`, rotation stored as a matrix (cheap to compose and apply).
pub type Pose = IsometryMatrix3<f64>;

/// A pose on the wire: translation in metres and theta-u in radians, like ViSP's vpPoseVector.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PoseVector {
    /// Translation (m).
    #[cfg_attr(feature = "schema", schema(min_items = 3, max_items = 3))]
    pub t: [f64; 3],
    /// theta-u (rad).
    #[cfg_attr(feature = "schema", schema(min_items = 3, max_items = 3))]
    pub tu: [f64; 3],
}

impl PoseVector {
    pub fn to_pose(&self) -> Pose {
        Pose::from_parts(
            Translation3::new(self.t[0], self.t[1], self.t[2]),
            rotation_from_theta_u(&Vector3::from(self.tu)),
        )
    }

    pub fn from_pose(p: &Pose) -> Self {
        let tu = theta_u(&p.rotation);
        Self {
            t: [p.translation.x, p.translation.y, p.translation.z],
            tu: [tu.x, tu.y, tu.z],
        }
    }
}

/// exp of se(3): the displacement produced by the constant body twist `v` (v, omega) applied for `dt`.
///
/// Exact for a constant twist expressed in the moving frame, as ViSP's vpExponentialMap::direct:
/// R = exp([w dt]x) and t = V(w dt) v dt with V = I + (1 - cos th)/th^2 [w]x + (th - sin th)/th^3 [w]x^2.
pub fn exp_twist(v: &Vector6<f64>, dt: f64) -> Pose {
    let w = Vector3::new(v[3], v[4], v[5]) * dt;
    let u = Vector3::new(v[0], v[1], v[2]) * dt;
    let theta = w.norm();
    let k = skew(&w);
    let (b, c) = if theta < 1e-4 {
        let t2 = theta * theta;
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let h = sinc(0.5 * theta);
        (0.5 * h * h, (1.0 - sinc(theta)) / (theta * theta))
    };
    let vmat = Matrix3::identity() + b * k + c * k * k;
    Pose::from_parts(Translation3::from(vmat * u), rotation_from_theta_u(&w))
}

/// log of SE(3): the constant body twist that produces `p` in unit time (inverse of `exp_twist`).
///
/// w = theta-u(R) and v = V(w)^-1 t, V^-1 = I - [w]x / 2 + (1 - th sin th / (2 (1 - cos th))) [w]x^2 / th^2.
pub fn log_twist(p: &Pose) -> Vector6<f64> {
    let w = theta_u(&p.rotation);
    let theta = w.norm();
    let k = skew(&w);
    let c = if theta < 1e-4 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        (1.0 - theta * theta.sin() / (2.0 * (1.0 - theta.cos()))) / (theta * theta)
    };
    let v = (Matrix3::identity() - 0.5 * k + c * k * k) * p.translation.vector;
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_twist_inverts_exp_twist() {
        for (v, dt) in [
            (Vector6::new(0.3, -0.1, 0.2, 0.4, -0.7, 0.9), 1.0),
            (Vector6::new(0.3, -0.1, 0.2, 1e-6, 2e-6, 0.0), 1.0),
            (Vector6::new(-1.0, 0.5, 0.2, 0.0, 0.0, 0.0), 0.5),
            (Vector6::new(0.1, 0.2, 0.3, 2.0, -1.0, 1.5), 1.0),
        ] {
            let back = log_twist(&exp_twist(&v, dt)) / dt;
            assert!((back - v).norm() < 1e-12 * (1.0 + v.norm()), "{back} vs {v}");
        }
    }

    #[test]
    fn exp_twist_of_pure_translation_and_pure_rotation() {
        let p = exp_twist(&Vector6::new(0.1, -0.2, 0.3, 0.0, 0.0, 0.0), 2.0);
        assert!((p.translation.vector - Vector3::new(0.2, -0.4, 0.6)).norm() < 1e-15);
        let r = exp_twist(&Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.5), 1.0);
        assert!((theta_u(&r.rotation) - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
        assert!(r.translation.vector.norm() < 1e-15);
    }

    #[test]
    fn exp_twist_equals_many_small_steps() {
        // A constant body twist integrated in 100k tiny steps converges to the closed form.
        let v = Vector6::new(0.3, -0.1, 0.2, 0.4, -0.7, 0.9);
        let n = 100_000;
        let mut p = Pose::identity();
        let h = 1.0 / n as f64;
        for _ in 0..n {
            let w = Vector3::new(v[3], v[4], v[5]) * h;
            let step = Pose::from_parts(
                Translation3::from(Vector3::new(v[0], v[1], v[2]) * h),
                rotation_from_theta_u(&w),
            );
            p *= step;
        }
        let exact = exp_twist(&v, 1.0);
        assert!((p.translation.vector - exact.translation.vector).norm() < 1e-5);
        assert!((p.rotation.matrix() - exact.rotation.matrix()).norm() < 1e-9);
    }

    #[test]
    fn exp_twist_small_angle_branch_is_continuous() {
        let v = Vector6::new(0.3, -0.1, 0.2, 1.0, 0.0, 0.0);
        let a = exp_twist(&v, 0.99e-4);
        let b = exp_twist(&v, 1.01e-4);
        let ratio: f64 = (b.translation.vector - a.translation.vector).norm() / 0.02e-4;
        let speed = Vector3::new(0.3_f64, -0.1, 0.2).norm();
        assert!((ratio - speed).abs() < 1e-6);
    }

    #[test]
    fn pose_vector_round_trip() {
        let pv = PoseVector {
            t: [0.1, -0.2, 2.35],
            tu: [0.21, -0.31, 0.47],
        };
        let back = PoseVector::from_pose(&pv.to_pose());
        for i in 0..3 {
            assert!((back.t[i] - pv.t[i]).abs() < 1e-15);
            assert!((back.tu[i] - pv.tu[i]).abs() < 1e-14);
        }
    }
}
