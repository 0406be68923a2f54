//! Putting the plant where an episode starts: the camera at a pose (IK on the arm), or the arm's
//! joints at a configuration, out of collision; and the target as the arm's obstacle.

use crate::episode::error::EnvError;
use crate::episode::state::Plant;
use crate::geometry::Pose;
use crate::object::Target;
use crate::plant::Arm;
use crate::plant::arm::{Obstacle, UR5E_HOME, UrdfSource};
use nalgebra::Vector3;
use rapier3d::prelude::SharedShape;

/// The arm's home: the config's, else UR5e's for the built-in arm, else zeros.
pub(in crate::episode) fn home_of(home: Option<&[f64]>, urdf: &UrdfSource, dof: usize) -> Result<Vec<f64>, EnvError> {
    let q = match (home, urdf) {
        (Some(h), _) => h.to_vec(),
        (None, UrdfSource::Ur5e) => UR5E_HOME.to_vec(),
        (None, _) => vec![0.0; dof],
    };
    if q.len() != dof {
        return Err(EnvError::Spec(format!("home needs {dof} joint angles")));
    }
    Ok(q)
}

/// The camera at wTc: set on a free camera, reached by IK on the arm (left at home when the
/// arm would touch something).
pub(super) fn place_camera(plant: &mut Plant, w_t_c: &Pose) -> Result<(), String> {
    match plant {
        Plant::Free(cam) => {
            cam.w_t_c = *w_t_c;
            Ok(())
        }
        Plant::Arm(arm) => {
            let home = arm.q().to_vec();
            arm.reach(w_t_c)
                .map_err(|r| format!("out of reach (residual {r:.2e})"))?;
            if let Some(c) = arm.collision() {
                arm.set_configuration(&home);
                return Err(format!("the arm would touch the {c}"));
            }
            Ok(())
        }
    }
}

/// The arm at joint angles `q`, inside its limits and out of contact.
pub(super) fn place_joints(arm: &mut Arm, q: &[f64]) -> Result<(), String> {
    let limits = &arm.model().limits;
    if q.len() != limits.len() || q.iter().any(|x| !x.is_finite()) {
        return Err(format!("q needs {} finite joint angles", limits.len()));
    }
    if let Some(i) = q.iter().zip(limits).position(|(q, l)| *q < l.lower || *q > l.upper) {
        return Err(format!("joint {i} is outside its limits"));
    }
    arm.set_configuration(q);
    if let Some(c) = arm.collision() {
        return Err(format!("the arm touches the {c}"));
    }
    Ok(())
}

/// The target as a fixed obstacle: its ball, or a 1 cm plate just behind its points.
pub(super) fn target_obstacle(target: &Target, w_t_o: &Pose) -> Obstacle {
    if let Some(b) = target.ball {
        let mut pose = *w_t_o;
        pose.translation.vector += w_t_o.rotation * Vector3::from(b.centre);
        return Obstacle {
            name: "target".into(),
            shape: SharedShape::ball(b.radius as f32),
            pose,
        };
    }
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for p in &target.points {
        let p = Vector3::from(*p);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let half = (hi - lo) / 2.0 + Vector3::new(0.01, 0.01, 0.0);
    let centre = Vector3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, hi.z + 0.006);
    Obstacle {
        name: "target".into(),
        shape: SharedShape::cuboid(half.x as f32, half.y as f32, 0.005),
        pose: w_t_o * Pose::from_parts(centre.into(), nalgebra::Rotation3::identity()),
    }
}
