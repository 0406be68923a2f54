//! What a rendered frame of an episode shows, as numbers: the target's image now and at the
//! desired pose, in true pixels, and the scene (camera poses, target, arm, table). The Python
//! package draws it (in-process and over HTTP alike, GET /v1/sessions/{id}/frame).

use super::env::Env;
use crate::geometry::Pose;
use crate::scenario::PlantSpec;
use nalgebra::{Point3, Vector3};
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Frame {
    /// The image size in pixels.
    pub width: f64,
    pub height: f64,
    pub now: Image,
    pub desired: Image,
    /// wTc, 4 x 4 row-major.
    pub camera: Vec<f64>,
    /// The desired camera pose in the world, 4 x 4 row-major.
    pub desired_camera: Vec<f64>,
    /// The target's points in the world.
    pub target_points: Vec<[f64; 3]>,
    pub ball: Option<Ball>,
    /// The arm's link origins in the world, root first (empty for a free camera).
    pub links: Vec<[f64; 3]>,
    /// The table's height (m), where the arm has one.
    pub table_top: Option<f64>,
}

/// The target as the true camera sees it from one pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Image {
    /// Each point's pixel (u, v); null behind the camera.
    pub points: Vec<Option<[f64; 2]>>,
    /// The ball's image ellipse in pixels: centre (gx, gy) and centred moments n20, n11, n02.
    pub ball: Option<[f64; 5]>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Ball {
    pub centre: [f64; 3],
    pub radius: f64,
}

impl Env {
    /// The current episode's frame; None before the first reset.
    pub fn frame(&self) -> Option<Frame> {
        let (w_t_c, w_t_o) = (self.camera_pose()?, self.target_pose()?);
        let cam = self.spec().camera;
        let target = self.target();
        let image = |w_t_c: &Pose| {
            let c_t_o = w_t_c.inverse() * w_t_o;
            let points = target
                .points
                .iter()
                .map(|p| {
                    let pc = c_t_o * Point3::from(Vector3::from(*p));
                    cam.project(&pc.coords).map(|m| {
                        let px = cam.to_pixel(&m);
                        [px.x, px.y]
                    })
                })
                .collect();
            let ball = target.ball.and_then(|b| {
                let o = (c_t_o * Point3::from(Vector3::from(b.centre))).coords;
                cam.sphere_moments(&o, b.radius).ok().map(|m| {
                    let m = m.to_pixel(&cam);
                    [m.gx, m.gy, m.n20, m.n11, m.n02]
                })
            });
            Image { points, ball }
        };
        let matrix = |p: &Pose| p.to_homogeneous().transpose().as_slice().to_vec();
        let desired = self.desired_camera_pose();
        Some(Frame {
            width: cam.width,
            height: cam.height,
            now: image(&w_t_c),
            desired: image(&desired),
            camera: matrix(&w_t_c),
            desired_camera: matrix(&desired),
            target_points: target
                .points
                .iter()
                .map(|p| {
                    let w = w_t_o * Point3::from(Vector3::from(*p));
                    [w.x, w.y, w.z]
                })
                .collect(),
            ball: target.ball.map(|b| {
                let c = w_t_o * Point3::from(Vector3::from(b.centre));
                Ball {
                    centre: [c.x, c.y, c.z],
                    radius: b.radius,
                }
            }),
            links: self.arm_links(),
            table_top: match &self.spec().plant {
                PlantSpec::Arm(a) => a.table_top,
                PlantSpec::FreeCamera { .. } => None,
            },
        })
    }
}
