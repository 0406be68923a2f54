//! The image of a sphere on a central camera: an ellipse (T-RO 2009 eq. (12)) and its moments.

use super::model::{Camera, CameraError};
use nalgebra::{Matrix2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Moments of an image region: centre of gravity (g_x, g_y) and the centred moments of order 2
/// normalised by the area, n_ij = mu_ij / a (ViSP's convention; T-RO 2009 §III-B).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EllipseMoments {
    pub gx: f64,
    pub gy: f64,
    pub n20: f64,
    pub n11: f64,
    pub n02: f64,
}

impl EllipseMoments {
    /// Metric moments to pixel moments with the camera's intrinsics (inverse of eq. (20)).
    pub fn to_pixel(&self, cam: &Camera) -> Self {
        let g = cam.to_pixel(&Vector2::new(self.gx, self.gy));
        let k = cam.moment_scale();
        Self {
            gx: g.x,
            gy: g.y,
            n20: self.n20 * k.x * k.x,
            n11: self.n11 * k.x * k.y,
            n02: self.n02 * k.y * k.y,
        }
    }

    /// Pixel moments to metric moments, T-RO 2009 eq. (20).
    pub fn to_metre(&self, cam: &Camera) -> Self {
        let g = cam.to_metre(&Vector2::new(self.gx, self.gy));
        let k = cam.moment_scale();
        Self {
            gx: g.x,
            gy: g.y,
            n20: self.n20 / (k.x * k.x),
            n11: self.n11 / (k.x * k.y),
            n02: self.n02 / (k.y * k.y),
        }
    }
}

/// Coefficients (k0..k5) of k0 x^2 + k1 y^2 + 2 k2 xy + 2 k3 x + 2 k4 y + k5 = 0, the image of the
/// sphere of centre `o` (camera frame) and radius `r` on a camera of mirror parameter `xi`
/// (T-RO 2009 eq. (12)).
pub fn conic_of_sphere(o: &Vector3<f64>, r: f64, xi: f64) -> [f64; 6] {
    let ko = (o.norm_squared() - r * r).sqrt();
    let a = ko + xi * o.z;
    let a2 = a * a;
    let x2m1 = xi * xi - 1.0;
    let q = x2m1 * o.z - xi * a;
    [
        a2 + x2m1 * o.x * o.x,
        a2 + x2m1 * o.y * o.y,
        x2m1 * o.x * o.y,
        o.x * q,
        o.y * q,
        a2 + x2m1 * o.z * o.z - 2.0 * xi * o.z * a,
    ]
}

/// Moments of the region bounded by a conic that is an ellipse, in closed form: the centre is
/// g = -A^-1 b, and for the region (m-g)^T Q (m-g) <= 1 the normalised centred moments are Q^-1 / 4.
pub fn moments_of_conic(k: &[f64; 6]) -> Option<EllipseMoments> {
    let a = Matrix2::new(k[0], k[2], k[2], k[1]);
    let b = Vector2::new(k[3], k[4]);
    let a_inv = a.try_inverse()?;
    let g = -a_inv * b;
    let c = g.dot(&(a * g)) - k[5];
    // Q = A / c must be positive definite for a real ellipse.
    let q = a / c;
    if !(q[(0, 0)] > 0.0 && q.determinant() > 0.0) {
        return None;
    }
    let cov = a_inv * (c / 4.0);
    Some(EllipseMoments {
        gx: g.x,
        gy: g.y,
        n20: cov[(0, 0)],
        n11: cov[(0, 1)],
        n02: cov[(1, 1)],
    })
}

impl Camera {
    /// Metric moments of the image of a sphere of centre `o` (camera frame) and radius `r`.
    ///
    /// Fails when the camera is inside the sphere, when part of the sphere's visible cap falls in
    /// the blind region (Z + xi |P| <= 0), or when the conic is not an ellipse.
    pub fn sphere_moments(&self, o: &Vector3<f64>, r: f64) -> Result<EllipseMoments, CameraError> {
        let d = o.norm();
        if d <= r {
            return Err(CameraError::SphereNotImaged("camera inside the sphere"));
        }
        // The cap's rim makes the half-angle asin(r/d) with o_s; its lowest point must stay
        // strictly in front of the blind region m_sz > -xi (with a margin, where the ellipse degenerates).
        let half = (r / d).asin();
        let tilt = (o.z / d).clamp(-1.0, 1.0).acos();
        if (half + tilt).cos() <= -self.xi + 1e-3 {
            return Err(CameraError::SphereNotImaged("part of the sphere is behind the camera"));
        }
        moments_of_conic(&conic_of_sphere(o, r, self.xi)).ok_or(CameraError::SphereNotImaged("degenerate conic"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Intrinsics;

    /// Moments integrated on a grid over the true image of the sphere: a point m is inside iff its
    /// lifted ray meets the sphere (O . m_s >= K_O, T-RO 2009 eq. (5)) — independent of eq. (12).
    fn integrated(cam: &Camera, o: &Vector3<f64>, r: f64, guess: &EllipseMoments) -> EllipseMoments {
        let ko = (o.norm_squared() - r * r).sqrt();
        let hx = 4.0 * guess.n20.sqrt();
        let hy = 4.0 * guess.n02.sqrt();
        let n = 1500;
        let (dx, dy) = (2.0 * hx / n as f64, 2.0 * hy / n as f64);
        let (mut a, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                let x = guess.gx - hx + (i as f64 + 0.5) * dx;
                let y = guess.gy - hy + (j as f64 + 0.5) * dy;
                let ms = cam.lift(&Vector2::new(x, y));
                if o.dot(&ms) >= ko {
                    assert!(i > 0 && j > 0 && i < n - 1 && j < n - 1, "grid too small");
                    a += 1.0;
                    sx += x;
                    sy += y;
                    sxx += x * x;
                    sxy += x * y;
                    syy += y * y;
                }
            }
        }
        let (gx, gy) = (sx / a, sy / a);
        EllipseMoments {
            gx,
            gy,
            n20: sxx / a - gx * gx,
            n11: sxy / a - gx * gy,
            n02: syy / a - gy * gy,
        }
    }

    fn cameras() -> Vec<Camera> {
        vec![
            Camera::default(),
            Camera::unified(Intrinsics::default(), 0.6, 2.0),
            Camera::unified(Intrinsics::default(), 1.0, 2.5),
        ]
    }

    #[test]
    fn closed_form_moments_match_numerical_integration() {
        let spheres = [
            (Vector3::new(0.0, 0.0, 1.0), 0.1),
            (Vector3::new(0.3, -0.2, 1.2), 0.15),
            (Vector3::new(-0.4, 0.35, 0.9), 0.1),
        ];
        for cam in cameras() {
            for (o, r) in &spheres {
                let m = cam.sphere_moments(o, *r).unwrap();
                let num = integrated(&cam, o, *r, &m);
                let scale = m.n20.max(m.n02);
                let tol_g = 2e-3 * scale.sqrt();
                assert!(
                    (m.gx - num.gx).abs() < tol_g && (m.gy - num.gy).abs() < tol_g,
                    "xi {}: {m:?} vs {num:?}",
                    cam.xi
                );
                for (a, b) in [(m.n20, num.n20), (m.n11, num.n11), (m.n02, num.n02)] {
                    assert!((a - b).abs() < 5e-3 * scale, "xi {}: {m:?} vs {num:?}", cam.xi);
                }
            }
        }
    }

    #[test]
    fn rim_of_the_cap_lies_on_the_conic() {
        let (o, r) = (Vector3::new(0.3, -0.2, 1.2), 0.2);
        for cam in cameras() {
            let k = conic_of_sphere(&o, r, cam.xi);
            let os = o.normalize();
            let t1 = os.cross(&Vector3::x()).normalize();
            let t2 = os.cross(&t1);
            let (sin_a, cos_a) = (r / o.norm(), (1.0 - (r / o.norm()).powi(2)).sqrt());
            for i in 0..16 {
                let phi = i as f64 * std::f64::consts::TAU / 16.0;
                let ms = os * cos_a + (t1 * phi.cos() + t2 * phi.sin()) * sin_a;
                let m = cam.project(&ms).unwrap();
                let val = k[0] * m.x * m.x
                    + k[1] * m.y * m.y
                    + 2.0 * k[2] * m.x * m.y
                    + 2.0 * k[3] * m.x
                    + 2.0 * k[4] * m.y
                    + k[5];
                assert!(val.abs() < 1e-12, "xi {}: conic {val}", cam.xi);
            }
        }
    }

    #[test]
    fn centred_perspective_sphere_is_a_circle_of_known_radius() {
        let (z, r) = (2.0, 0.1);
        let m = Camera::default().sphere_moments(&Vector3::new(0.0, 0.0, z), r).unwrap();
        let rho2 = r * r / (z * z - r * r);
        assert!(m.gx.abs() < 1e-15 && m.gy.abs() < 1e-15 && m.n11.abs() < 1e-15);
        assert!((m.n20 - rho2 / 4.0).abs() < 1e-15 && (m.n02 - rho2 / 4.0).abs() < 1e-15);
    }

    #[test]
    fn pixel_moment_conversion_round_trips() {
        let cam = Camera::unified(
            Intrinsics {
                px: 700.0,
                py: 650.0,
                u0: 315.0,
                v0: 243.0,
            },
            0.8,
            2.1,
        );
        let m = cam.sphere_moments(&Vector3::new(0.2, 0.1, 1.0), 0.1).unwrap();
        let back = m.to_pixel(&cam).to_metre(&cam);
        assert!((back.gx - m.gx).abs() < 1e-14 && (back.n11 - m.n11).abs() < 1e-16);
    }

    #[test]
    fn sphere_behind_or_around_the_camera_is_rejected() {
        let cam = Camera::default();
        assert!(cam.sphere_moments(&Vector3::new(0.0, 0.0, -1.0), 0.1).is_err());
        assert!(cam.sphere_moments(&Vector3::new(0.0, 0.0, 0.05), 0.1).is_err());
        assert!(cam.sphere_moments(&Vector3::new(1.0, 0.0, 0.05), 0.1).is_err());
    }
}
