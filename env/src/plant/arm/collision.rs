//! Contacts between the arm's moving links and the things around it (table, target).
//!
//! The obstacles are fixed Rapier bodies with colliders; the test is parry's exact shape
//! intersection at the links' current poses, run once per control period in both dynamics
//! modes, so that a contact ends the episode the same way whether or not physics is stepped.

use crate::geometry::Pose;
use nalgebra::UnitQuaternion;
use rapier3d::parry::query;
use rapier3d::prelude::*;

/// A fixed body the arm must not touch.
#[derive(Clone)]
pub struct Obstacle {
    pub name: String,
    pub shape: SharedShape,
    /// Its pose in the world (base) frame.
    pub pose: Pose,
}

impl Obstacle {
    /// A 4 m x 4 m x 0.1 m table whose top face is at z = `top`.
    pub fn table(top: f64) -> Self {
        let mut pose = Pose::identity();
        pose.translation.vector.z = top - 0.05;
        Self {
            name: "table".into(),
            shape: SharedShape::cuboid(2.0, 2.0, 0.05),
            pose,
        }
    }

    pub(super) fn insert(self, world: &mut PhysicsWorld) -> (ColliderHandle, String) {
        let t = self.pose.translation.vector;
        let q = UnitQuaternion::from_rotation_matrix(&self.pose.rotation);
        let pose = rapier3d::math::Pose::from_parts(
            Vector::new(t.x as f32, t.y as f32, t.z as f32),
            rapier3d::math::Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
        );
        let body = world.bodies.insert(RigidBodyBuilder::fixed().pose(pose));
        let collider = ColliderBuilder::new(self.shape).build();
        let handle = world.colliders.insert_with_parent(collider, body, &mut world.bodies);
        (handle, self.name)
    }
}

/// The name of the first obstacle that a collider of a moving link intersects.
pub(super) fn first_contact(
    colliders: &ColliderSet,
    multibody: &Multibody,
    arm: &[(ColliderHandle, usize)],
    obstacles: &[(ColliderHandle, String)],
) -> Option<String> {
    // The obstacles do not move: their boxes once per call.
    let boxes: Vec<_> = obstacles.iter().map(|(o, _)| colliders[*o].compute_aabb()).collect();
    for &(c, link) in arm {
        let collider = &colliders[c];
        let local = collider.position_wrt_parent().copied().unwrap_or_default();
        let pose = *multibody.link(link)?.local_to_world() * local;
        let aabb = collider.shape().compute_aabb(&pose);
        for ((o, name), obstacle_box) in obstacles.iter().zip(&boxes) {
            let obstacle = &colliders[*o];
            // Bounding boxes first: most pairs are far apart.
            if !aabb.intersects(obstacle_box) {
                continue;
            }
            if query::intersection_test(&pose, collider.shape(), obstacle.position(), obstacle.shape())
                .is_ok_and(|i| i.intersecting)
            {
                return Some(name.clone());
            }
        }
    }
    None
}
