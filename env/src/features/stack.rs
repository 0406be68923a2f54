//! Stacked features: s = (s_1, ..., s_n), L = [L_1; ...; L_n], as ViSP's vpServo stacks them.

use super::{Estimates, Feature, FeatureError, Measured, Ranges, concat};
use crate::camera::View;
use nalgebra::{DMatrix, DVector};

/// Several features read as one; s_sp = (s_t, xi) of T-RO 2011 eq. (18) is a stack.
pub struct Stack {
    pub name: &'static str,
    pub parts: Vec<Box<dyn Feature>>,
}

impl Feature for Stack {
    fn name(&self) -> &'static str {
        self.name
    }

    fn dim(&self) -> usize {
        self.parts.iter().map(|p| p.dim()).sum()
    }

    fn bounds(&self, r: &Ranges) -> (Vec<f64>, Vec<f64>) {
        concat(self.parts.iter().map(|p| p.bounds(r)))
    }

    fn measure(&self, view: &View, reference: &View, est: &Estimates) -> Result<Measured, FeatureError> {
        let k = self.dim();
        let mut s = DVector::zeros(k);
        let mut l = DMatrix::zeros(k, 6);
        let mut row = 0;
        for part in &self.parts {
            let m = part.measure(view, reference, est)?;
            let d = part.dim();
            s.rows_mut(row, d).copy_from(&m.s);
            l.view_mut((row, 0), (d, 6)).copy_from(&m.l);
            row += d;
        }
        Ok(Measured { s, l })
    }

    fn error(&self, s: &[f64], s_star: &[f64]) -> DVector<f64> {
        let mut e = DVector::zeros(s.len());
        let mut row = 0;
        for part in &self.parts {
            let d = part.dim();
            let pe = part.error(&s[row..row + d], &s_star[row..row + d]);
            e.rows_mut(row, d).copy_from(&pe);
            row += d;
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use crate::camera::{Camera, View};
    use crate::features::check::{PoseDraws, check_against_finite_differences};
    use crate::features::{FeatureSet, Orientation};
    use crate::geometry::PoseVector;
    use crate::object::three_points;

    #[test]
    fn s_sp_is_lower_block_triangular_and_matches_finite_differences() {
        let desired = PoseVector {
            t: [0.0, 0.0, 2.35],
            tu: [0.0; 3],
        }
        .to_pose();
        for orientation in [Orientation::Xi, Orientation::XiPrime] {
            let f = FeatureSet::SSp { orientation }.build_for(&three_points(0.5, 0.15));
            let pose = PoseVector {
                t: [0.1, -0.2, 2.1],
                tu: [0.2, -0.1, 0.3],
            }
            .to_pose();
            let view = View::capture(&Camera::default(), &Camera::default(), &pose, &three_points(0.5, 0.15)).unwrap();
            let reference = View::capture(
                &Camera::default(),
                &Camera::default(),
                &desired,
                &three_points(0.5, 0.15),
            )
            .unwrap();
            let m = f
                .measure(
                    &view,
                    &reference,
                    &crate::features::check::true_estimates(&three_points(0.5, 0.15), &pose),
                )
                .unwrap();
            assert!(m.l.view((0, 3), (3, 3)).iter().all(|x| *x == 0.0));
            assert!(m.l.view((3, 0), (3, 3)).norm() > 1e-3);
            check_against_finite_differences(
                f.as_ref(),
                &three_points(0.5, 0.15),
                &Camera::default(),
                &PoseDraws {
                    desired,
                    t: 0.5,
                    angle: 0.8,
                    poses: 200,
                    seed: 41,
                },
            );
        }
    }
}
