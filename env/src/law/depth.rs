//! Where the depths in an interaction matrix come from.

use crate::camera::View;
use serde::{Deserialize, Serialize};

/// The depth estimates P^_iz a law uses (T-RO 2011 §III-B, §IV).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DepthSource {
    /// The true depths at the pose (the papers' simulations).
    True,
    /// The true depths at the desired pose, P^_iz = P*_iz.
    Desired,
    /// One common desired depth estimated from the desired image and the known distance between
    /// points 0 and 1 (T-RO 2011 §IV-B, valid when the desired image plane is parallel to the points).
    DesiredFromDistance,
    /// The same depth for every point.
    Constant { z: f64 },
    /// Per-point scaled true depths, P^_iz = a_i P_iz (T-RO 2011 §IV-A: (0.5, 0.3, 0.75)).
    Scaled { a: Vec<f64> },
}

impl DepthSource {
    /// The estimates at a pose whose true depths are `at_pose`, the desired ones `at_desired`, and
    /// `from_distance` the §IV-B estimate (used only by `DesiredFromDistance`).
    pub fn resolve(&self, at_pose: &[f64], at_desired: &[f64], from_distance: f64) -> Vec<f64> {
        match self {
            Self::True => at_pose.to_vec(),
            Self::Desired => at_desired.to_vec(),
            Self::DesiredFromDistance => vec![from_distance; at_pose.len()],
            Self::Constant { z } => vec![*z; at_pose.len()],
            Self::Scaled { a } => at_pose
                .iter()
                .enumerate()
                .map(|(i, z)| z * a.get(i).copied().unwrap_or(1.0))
                .collect(),
        }
    }
}

/// T-RO 2011 §IV-B: P*_z = |P1* - P0*| / (rho0* |p1s* - p0s*|), with rho0* = sqrt(x0*^2 + y0*^2 + 1)
/// (eq. (25)) measured in the desired image and `distance` = |P1 - P0| from the target's model.
pub fn desired_depth_from_distance(desired: &View, distance: f64) -> Option<f64> {
    if desired.points.len() < 2 {
        return None;
    }
    let (p0, p1) = (desired.sphere_point(0), desired.sphere_point(1));
    let rho0 = 1.0 / p0.z;
    Some(distance / (rho0 * (p1 - p0).norm()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::geometry::PoseVector;
    use crate::object::three_points;

    #[test]
    fn desired_depth_estimate_is_exact_for_a_parallel_image_plane() {
        let target = three_points(0.5, 0.15);
        let pose = PoseVector {
            t: [0.0, 0.0, 2.35],
            tu: [0.0; 3],
        }
        .to_pose();
        let view = View::capture(&Camera::default(), &Camera::default(), &pose, &target).unwrap();
        let d = (target.point(1) - target.point(0)).norm();
        let z = desired_depth_from_distance(&view, d).unwrap();
        // Thales on (C, P0, P1) and (C, p0s, p1s) is exact when |P0| = |P1|, as here by symmetry.
        assert!((z - 2.5).abs() < 1e-12, "estimate {z}");
    }
}
