//! s_pp: perspective coordinates of N points (T-RO 2011 eq. (21)).

use super::{Estimates, Feature, FeatureError, Measured, Ranges, require_points};
use crate::camera::View;
use nalgebra::{DMatrix, DVector};

/// s_pp = (x_0, y_0, ..., x_{N-1}, y_{N-1}) with x = X/Z, y = Y/Z, for the first `n` points.
#[derive(Clone, Copy, Debug)]
pub struct PerspectivePoints {
    pub n: usize,
}

/// The smallest z of a unit-sphere point given perspective coordinates (cos 89.9 degrees):
/// farther off axis x = X/Z is unbounded.
pub const MIN_Z: f64 = 1.745e-3;

impl Feature for PerspectivePoints {
    fn name(&self) -> &'static str {
        "s_pp"
    }

    fn dim(&self) -> usize {
        2 * self.n
    }

    /// x and y of each point stay in the image.
    fn bounds(&self, r: &Ranges) -> (Vec<f64>, Vec<f64>) {
        let [x0, x1, y0, y1] = r.image;
        ([x0, y0].repeat(self.n), [x1, y1].repeat(self.n))
    }

    /// T-RO 2011 eq. (21): the rows of L_t (depth-dependent) and L_r of each point.
    fn measure(&self, view: &View, _reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        require_points(view, self.n)?;
        if est.depths.len() < self.n {
            return Err(FeatureError::DepthCount(est.depths.len(), self.n));
        }
        let mut s = DVector::zeros(2 * self.n);
        let mut l = DMatrix::zeros(2 * self.n, 6);
        for i in 0..self.n {
            // Perspective coordinates from the unit sphere, so any central camera can provide them.
            let ps = view.sphere_point(i);
            if ps.z < MIN_Z {
                return Err(FeatureError::Degenerate(
                    "point at 90 degrees or more off the optical axis",
                ));
            }
            let (x, y) = (ps.x / ps.z, ps.y / ps.z);
            let iz = 1.0 / est.depths[i];
            s[2 * i] = x;
            s[2 * i + 1] = y;
            let rx = [-iz, 0.0, x * iz, x * y, -(1.0 + x * x), y];
            let ry = [0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x];
            for k in 0..6 {
                l[(2 * i, k)] = rx[k];
                l[(2 * i + 1, k)] = ry[k];
            }
        }
        Ok(Measured { s, l })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::features::check::{PoseDraws, check_against_finite_differences};
    use crate::geometry::PoseVector;
    use crate::object::{four_point_square, three_points};

    #[test]
    fn s_pp_interaction_matrix_matches_finite_differences() {
        let desired = PoseVector {
            t: [0.0, 0.0, 2.35],
            tu: [0.0; 3],
        }
        .to_pose();
        check_against_finite_differences(
            &PerspectivePoints { n: 3 },
            &three_points(0.5, 0.15),
            &Camera::default(),
            &PoseDraws {
                desired,
                t: 0.4,
                angle: 0.6,
                poses: 200,
                seed: 11,
            },
        );
        let desired = PoseVector {
            t: [0.0, 0.0, 0.75],
            tu: [0.0; 3],
        }
        .to_pose();
        check_against_finite_differences(
            &PerspectivePoints { n: 4 },
            &four_point_square(0.2),
            &Camera::default(),
            &PoseDraws {
                desired,
                t: 0.2,
                angle: 0.5,
                poses: 200,
                seed: 12,
            },
        );
    }
}
