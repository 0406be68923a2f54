//! The camera-point Jacobian of the arm and the damped least-squares map from a camera twist to
//! joint velocities.

use crate::geometry::{Pose, skew};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

/// J (6 x n) with v_c = J q_dot: rows (v, w) of the camera, in the camera frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskJacobian {
    pub j: DMatrix<f64>,
}

impl TaskJacobian {
    /// From Rapier's body Jacobian of the camera's link, whose linear rows give the world
    /// velocity of the link's centre of mass `com`: the camera point p moves at
    /// v_p = v_com + w x (p - com); both then rotate into the camera frame, R^T.
    pub fn from_com_jacobian(
        body: &nalgebra::Matrix6xX<f32>,
        dofs: &[usize],
        com: &Vector3<f64>,
        w_t_c: &Pose,
    ) -> Self {
        let r_t: Matrix3<f64> = w_t_c.rotation.matrix().transpose();
        let shift = skew(&(w_t_c.translation.vector - com));
        let mut j = DMatrix::zeros(6, dofs.len());
        for (c, &d) in dofs.iter().enumerate() {
            let col = body.column(d);
            let lin = Vector3::new(col[0] as f64, col[1] as f64, col[2] as f64);
            let ang = Vector3::new(col[3] as f64, col[4] as f64, col[5] as f64);
            let v = r_t * (lin - shift * ang);
            let w = r_t * ang;
            j.view_mut((0, c), (3, 1)).copy_from(&v);
            j.view_mut((3, c), (3, 1)).copy_from(&w);
        }
        Self { j }
    }

    /// q_dot = J^T (J J^T + mu^2 I)^-1 v: the least-squares joint velocities, damped so that they
    /// stay bounded near singularities (Nakamura-Hanafusa / Wampler).
    pub fn dls(&self, v: &Vector6<f64>, mu: f64) -> DVector<f64> {
        let jjt: Matrix6<f64> = (&self.j * self.j.transpose()).fixed_view::<6, 6>(0, 0).into_owned();
        let a = jjt + Matrix6::identity() * (mu * mu);
        match a.cholesky() {
            Some(c) => self.j.transpose() * DVector::from_column_slice(c.solve(v).as_slice()),
            None => DVector::zeros(self.j.ncols()),
        }
    }

    /// Yoshikawa's manipulability sqrt(det(J J^T)).
    pub fn manipulability(&self) -> f64 {
        (&self.j * self.j.transpose()).determinant().max(0.0).sqrt()
    }

    /// sigma_max / sigma_min of J (infinite at a singularity).
    pub fn condition_number(&self) -> f64 {
        let s = self.j.singular_values();
        let (max, min) = s
            .iter()
            .fold((0.0f64, f64::INFINITY), |(a, b), x| (a.max(*x), b.min(*x)));
        if min > 0.0 { max / min } else { f64::INFINITY }
    }
}
