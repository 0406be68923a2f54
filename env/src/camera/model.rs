//! The unified central catadioptric camera model (Geyer-Daniilidis), T-RO 2009 §III-A and eq. (20).

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Pixel intrinsics: focal lengths in pixels per metre of the normalised plane and the principal point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Intrinsics {
    pub px: f64,
    pub py: f64,
    pub u0: f64,
    pub v0: f64,
}

impl Default for Intrinsics {
    /// The papers' perspective camera: (u0, v0) = (320, 240), (fu, fv) = (600, 600) (T-RO 2011 §IV-B).
    fn default() -> Self {
        Self {
            px: 600.0,
            py: 600.0,
            u0: 320.0,
            v0: 240.0,
        }
    }
}

/// A central camera: a point P goes to the unit sphere (P/|P|), then is projected perspectively from
/// a centre at distance `xi` behind the sphere centre (T-RO 2009 eq. (10)), then to pixels with
/// focal `p (phi - xi)` (eq. (20)). Perspective: xi = 0, phi = 1; paracatadioptric: xi = 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Camera {
    #[serde(flatten)]
    pub intrinsics: Intrinsics,
    /// Mirror parameter xi (0 for perspective).
    #[serde(default)]
    pub xi: f64,
    /// Mirror parameter phi (1 for perspective).
    #[serde(default = "one")]
    pub phi: f64,
    /// Image width in pixels.
    #[serde(default = "default_width")]
    pub width: f64,
    /// Image height in pixels.
    #[serde(default = "default_height")]
    pub height: f64,
}

fn one() -> f64 {
    1.0
}
fn default_width() -> f64 {
    640.0
}
fn default_height() -> f64 {
    480.0
}

impl Default for Camera {
    fn default() -> Self {
        Self::perspective(Intrinsics::default())
    }
}

impl Intrinsics {
    /// Finite, non-zero focal lengths and a finite principal point: else every pixel is NaN or
    /// infinite. A negative focal length is a mirrored axis (T-RO 2009 §VI-A3: px-negative
    /// calibration error), which the model handles.
    pub fn validate(&self) -> Result<(), String> {
        let Self { px, py, u0, v0 } = *self;
        if !(px != 0.0 && py != 0.0 && px.is_finite() && py.is_finite() && u0.is_finite() && v0.is_finite()) {
            return Err("px and py must be finite and non-zero, u0 and v0 finite".into());
        }
        Ok(())
    }
}

impl Camera {
    /// What the model needs: valid intrinsics, xi >= 0 and a finite phi != xi (the focal
    /// p (phi - xi) of T-RO 2009 eq. (20) is not zero), an image of positive size.
    pub fn validate(&self) -> Result<(), String> {
        self.intrinsics.validate()?;
        let Self {
            xi, phi, width, height, ..
        } = *self;
        if !(xi >= 0.0 && xi.is_finite() && phi.is_finite() && phi != xi) {
            return Err("the camera needs a finite xi >= 0 and a finite phi != xi".into());
        }
        if !(width > 0.0 && height > 0.0 && width.is_finite() && height.is_finite()) {
            return Err("the image width and height must be positive and finite".into());
        }
        Ok(())
    }
}

/// Why a camera could not image something.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("point {0} cannot be projected (behind the camera or at the blind spot of the mirror)")]
    NotProjectable(usize),
    #[error("point {0} is hidden behind the ball")]
    Occluded(usize),
    #[error("point {0} projects outside the image")]
    OutsideImage(usize),
    #[error("the sphere's image is not a closed ellipse in front of the camera: {0}")]
    SphereNotImaged(&'static str),
    #[error("the sphere's image leaves the image")]
    SphereOutsideImage,
}

impl Camera {
    pub fn perspective(intrinsics: Intrinsics) -> Self {
        Self {
            intrinsics,
            xi: 0.0,
            phi: 1.0,
            width: 640.0,
            height: 480.0,
        }
    }

    pub fn unified(intrinsics: Intrinsics, xi: f64, phi: f64) -> Self {
        Self {
            intrinsics,
            xi,
            phi,
            width: 640.0,
            height: 480.0,
        }
    }

    /// Normalised image coordinates m of a point P in the camera frame (eq. (10)), or None when
    /// `Z + xi |P| <= 0` (behind a perspective camera, the blind spot of a mirror).
    pub fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        let den = p.z + self.xi * p.norm();
        (den > 1e-12).then(|| Vector2::new(p.x / den, p.y / den))
    }

    /// The inverse of `project` up to scale: the point of the unit sphere imaged at m.
    pub fn lift(&self, m: &Vector2<f64>) -> Vector3<f64> {
        let r2 = m.norm_squared();
        let xi = self.xi;
        let eta = (xi + (1.0 + (1.0 - xi * xi) * r2).sqrt()) / (r2 + 1.0);
        Vector3::new(eta * m.x, eta * m.y, eta - xi)
    }

    /// Focal lengths of the normalised plane in pixels: p (phi - xi) (eq. (20)).
    fn gamma(&self) -> Vector2<f64> {
        let k = self.phi - self.xi;
        Vector2::new(self.intrinsics.px * k, self.intrinsics.py * k)
    }

    /// Metre (normalised) to pixel coordinates.
    pub fn to_pixel(&self, m: &Vector2<f64>) -> Vector2<f64> {
        let g = self.gamma();
        Vector2::new(self.intrinsics.u0 + g.x * m.x, self.intrinsics.v0 + g.y * m.y)
    }

    /// Pixel to metre (normalised) coordinates, T-RO 2009 eq. (20).
    pub fn to_metre(&self, px: &Vector2<f64>) -> Vector2<f64> {
        let g = self.gamma();
        Vector2::new((px.x - self.intrinsics.u0) / g.x, (px.y - self.intrinsics.v0) / g.y)
    }

    pub fn in_image(&self, px: &Vector2<f64>) -> bool {
        px.x >= 0.0 && px.y >= 0.0 && px.x <= self.width && px.y <= self.height
    }

    /// Scale of the moment conversion (eq. (20)): pixel moments = metric moments times this.
    pub(crate) fn moment_scale(&self) -> Vector2<f64> {
        self.gamma()
    }

    /// This camera with relative intrinsic errors applied, the way the papers state them
    /// (e.g. +35% p_x means p^_x = 1.35 p_x; for u0, v0 the percentage is of the true value).
    pub fn with_relative_errors(&self, e: &Intrinsics) -> Self {
        let i = self.intrinsics;
        Self {
            intrinsics: Intrinsics {
                px: i.px * (1.0 + e.px),
                py: i.py * (1.0 + e.py),
                u0: i.u0 * (1.0 + e.u0),
                v0: i.v0 * (1.0 + e.v0),
            },
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perspective_projection_is_x_over_z() {
        let c = Camera::default();
        let m = c.project(&Vector3::new(0.2, -0.1, 2.0)).unwrap();
        assert!((m - Vector2::new(0.1, -0.05)).norm() < 1e-15);
        assert!(c.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
        let px = c.to_pixel(&m);
        assert!((px - Vector2::new(380.0, 210.0)).norm() < 1e-12);
        assert!((c.to_metre(&px) - m).norm() < 1e-15);
    }

    #[test]
    fn lift_inverts_project_for_every_xi() {
        for &xi in &[0.0, 0.4, 0.8, 1.0, 1.3] {
            let c = Camera::unified(Intrinsics::default(), xi, 1.0 + xi + 0.5);
            for p in [
                Vector3::new(0.3, -0.2, 1.0),
                Vector3::new(-1.0, 0.5, 0.2),
                Vector3::new(0.4, 0.4, -0.1),
            ] {
                if let Some(m) = c.project(&p) {
                    let s = c.lift(&m);
                    assert!(
                        (s - p.normalize()).norm() < 1e-12,
                        "xi {xi}: {s:?} vs {:?}",
                        p.normalize()
                    );
                }
            }
        }
    }

    #[test]
    fn paracatadioptric_sees_behind_the_image_plane() {
        let c = Camera::unified(Intrinsics::default(), 1.0, 2.0);
        assert!(c.project(&Vector3::new(1.0, 0.0, -0.5)).is_some());
        assert!(c.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
    }
}
