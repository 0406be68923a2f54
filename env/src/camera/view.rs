//! What a controller sees: the image of a target, measured with the true camera and read back
//! with the controller's (possibly miscalibrated) camera.

use super::model::{Camera, CameraError};
use super::sphere_image::EllipseMoments;
use crate::geometry::Pose;
use crate::target::Target;
use nalgebra::{Vector2, Vector3};

/// One image, in the normalised coordinates of the controller's camera model.
#[derive(Clone, Debug)]
pub struct View {
    /// The camera the controller believes in (its intrinsics read the pixels; its xi lifts them).
    pub camera: Camera,
    /// Normalised image coordinates of the target's points, in the target's order.
    pub points: Vec<Vector2<f64>>,
    /// Metric moments of the ball's image, when the target has a ball.
    pub ball: Option<EllipseMoments>,
    /// The object pose cTo as known to a pose-based controller (the true pose in simulation).
    pub pose: Pose,
}

impl View {
    /// Images `target` at pose `c_t_o` with the true camera `truth`, and reads the pixels back
    /// with `believed` (T-RO 2009 Fig. 4: calibration errors enter at the pixel-to-metre step).
    pub fn capture(truth: &Camera, believed: &Camera, c_t_o: &Pose, target: &Target) -> Result<Self, CameraError> {
        let mut points = Vec::with_capacity(target.points.len());
        for (i, p) in target.points.iter().enumerate() {
            let pc = c_t_o * nalgebra::Point3::from(Vector3::from(*p));
            let m = truth.project(&pc.coords).ok_or(CameraError::NotProjectable(i))?;
            let px = truth.to_pixel(&m);
            if !truth.in_image(&px) {
                return Err(CameraError::OutsideImage(i));
            }
            points.push(believed.to_metre(&px));
        }
        let ball = match &target.ball {
            None => None,
            Some(b) => {
                let o = c_t_o * nalgebra::Point3::from(Vector3::from(b.centre));
                let px = truth.sphere_moments(&o.coords, b.radius)?.to_pixel(truth);
                // The ellipse's bounding box (half-widths 2 sqrt(n20), 2 sqrt(n02)) must be in the image.
                let (hx, hy) = (2.0 * px.n20.sqrt(), 2.0 * px.n02.sqrt());
                let corners = [
                    Vector2::new(px.gx - hx, px.gy - hy),
                    Vector2::new(px.gx + hx, px.gy + hy),
                ];
                if !corners.iter().all(|c| truth.in_image(c)) {
                    return Err(CameraError::SphereOutsideImage);
                }
                Some(px.to_metre(believed))
            }
        };
        Ok(Self {
            camera: *believed,
            points,
            ball,
            pose: *c_t_o,
        })
    }

    /// The spherical projection p_s of point `i` (T-RO 2011 §II-A), lifted with the believed camera.
    pub fn sphere_point(&self, i: usize) -> Vector3<f64> {
        self.camera.lift(&self.points[i])
    }
}
