//! What a controller sees: the image of a target, measured with the true camera and read back
//! with the controller's (possibly miscalibrated) camera.

use super::model::{Camera, CameraError};
use super::sphere_image::EllipseMoments;
use crate::geometry::Pose;
use crate::object::Target;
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
        Self::capture_noisy(truth, believed, c_t_o, target, &mut || Vector2::zeros())
    }

    /// `capture` with pixel noise: `noise()` is added to the pixel coordinates of every point
    /// and of the ellipse centre, after the visibility checks (noise does not hide a point).
    pub fn capture_noisy(
        truth: &Camera,
        believed: &Camera,
        c_t_o: &Pose,
        target: &Target,
        noise: &mut dyn FnMut() -> Vector2<f64>,
    ) -> Result<Self, CameraError> {
        let ball = target.ball.map(|b| {
            (
                (c_t_o * nalgebra::Point3::from(Vector3::from(b.centre))).coords,
                b.radius,
            )
        });
        let mut points = Vec::with_capacity(target.points.len());
        for (i, p) in target.points.iter().enumerate() {
            let pc = c_t_o * nalgebra::Point3::from(Vector3::from(*p));
            if ball.is_some_and(|(o, r)| hidden_by_ball(&pc.coords, &o, r)) {
                return Err(CameraError::Occluded(i));
            }
            let m = truth.project(&pc.coords).ok_or(CameraError::NotProjectable(i))?;
            let px = truth.to_pixel(&m);
            if !truth.in_image(&px) {
                return Err(CameraError::OutsideImage(i));
            }
            points.push(believed.to_metre(&(px + noise())));
        }
        let ball = match ball {
            None => None,
            Some((o, radius)) => {
                let px = truth.sphere_moments(&o, radius)?.to_pixel(truth);
                // The ellipse's bounding box (half-widths 2 sqrt(n20), 2 sqrt(n02)) must be in the image.
                let (hx, hy) = (2.0 * px.n20.sqrt(), 2.0 * px.n02.sqrt());
                let corners = [
                    Vector2::new(px.gx - hx, px.gy - hy),
                    Vector2::new(px.gx + hx, px.gy + hy),
                ];
                if !corners.iter().all(|c| truth.in_image(c)) {
                    return Err(CameraError::SphereOutsideImage);
                }
                let n = noise();
                let px = EllipseMoments {
                    gx: px.gx + n.x,
                    gy: px.gy + n.y,
                    ..px
                };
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

/// Whether the ball (centre `o`, radius `r`, camera frame) hides the point `p`: the ray from the
/// camera centre to `p` enters the ball before reaching `p`. A mark on the ball's surface that faces
/// the camera is the ray's first intersection and stays visible.
fn hidden_by_ball(p: &Vector3<f64>, o: &Vector3<f64>, r: f64) -> bool {
    let d = p.norm();
    let u = p / d;
    let b = u.dot(o);
    let disc = b * b - (o.norm_squared() - r * r);
    disc > 0.0 && b - disc.sqrt() < d * (1.0 - 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PoseVector;
    use crate::object::special_sphere;

    #[test]
    fn a_mark_behind_the_ball_is_occluded_and_one_in_front_is_not() {
        let cam = Camera::default();
        let target = special_sphere(0.1, 40f64.to_radians());
        let front = PoseVector {
            t: [0.0, 0.0, 0.8],
            tu: [0.0; 3],
        }
        .to_pose();
        assert!(View::capture(&cam, &cam, &front, &target).is_ok());
        // Turned half a turn about the image y axis, both marks face away from the camera.
        let back = PoseVector {
            t: [0.0, 0.0, 0.8],
            tu: [0.0, std::f64::consts::PI, 0.0],
        }
        .to_pose();
        assert_eq!(
            View::capture(&cam, &cam, &back, &target).unwrap_err(),
            CameraError::Occluded(0)
        );
        assert!(!hidden_by_ball(
            &Vector3::new(0.0, 0.0, 0.7),
            &Vector3::new(0.0, 0.0, 0.8),
            0.1
        ));
        assert!(hidden_by_ball(
            &Vector3::new(0.0, 0.0, 0.9),
            &Vector3::new(0.0, 0.0, 0.8),
            0.1
        ));
        assert!(!hidden_by_ball(
            &Vector3::new(0.5, 0.0, 0.9),
            &Vector3::new(0.0, 0.0, 0.8),
            0.1
        ));
    }
}
