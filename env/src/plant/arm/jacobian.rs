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

    /// The Gram matrix of the smaller side: J^T J (n x n) when n <= 6, else J J^T (6 x 6). Its
    /// eigenvalues are the squared singular values of J that can be non-zero.
    fn gram(&self) -> (DMatrix<f64>, bool) {
        let n = self.j.ncols();
        let small = n <= 6;
        let m = if small { n } else { 6 };
        let mut g = DMatrix::zeros(m, m);
        for a in 0..m {
            for b in a..m {
                let x = if small {
                    self.j.column(a).dot(&self.j.column(b))
                } else {
                    self.j.row(a).dot(&self.j.row(b))
                };
                g[(a, b)] = x;
                g[(b, a)] = x;
            }
        }
        (g, small)
    }

    /// Damped least squares, the joint velocities minimising ||J q_dot - v||^2 + mu^2 ||q_dot||^2
    /// (Nakamura-Hanafusa, Wampler): (J^T J + mu^2 I)^-1 J^T v, or J^T (J J^T + mu^2 I)^-1 v
    /// for a redundant arm. Zero when the system cannot be solved (mu = 0 at a singularity).
    pub fn dls(&self, v: &Vector6<f64>, mu: f64) -> DVector<f64> {
        let (mut g, small) = self.gram();
        for i in 0..g.nrows() {
            g[(i, i)] += mu * mu;
        }
        let n = self.j.ncols();
        if n == 6 {
            // Six joints: nalgebra's fixed-size types, the same algorithm and numbers without
            // the heap (this runs twice per arm step).
            let j = Matrix6::from_column_slice(self.j.as_slice());
            return match Matrix6::from_column_slice(g.as_slice()).cholesky() {
                Some(c) => DVector::from_column_slice(c.solve(&(j.transpose() * v)).as_slice()),
                None => DVector::zeros(n),
            };
        }
        let v = DVector::from_column_slice(v.as_slice());
        let Some(c) = g.cholesky() else {
            return DVector::zeros(n);
        };
        if small {
            c.solve(&(self.j.transpose() * v))
        } else {
            self.j.transpose() * c.solve(&v)
        }
    }

    /// Yoshikawa's manipulability sqrt(det(J J^T)) (sqrt(det(J^T J)) for an arm of fewer than
    /// six joints), and the condition number sigma_max / sigma_min of J (infinite when singular).
    pub fn manipulability_and_condition(&self) -> (f64, f64) {
        let of = |ev: &[f64]| {
            let (max, min) = ev
                .iter()
                .fold((0.0f64, f64::INFINITY), |(a, b), x| (a.max(*x), b.min(*x)));
            let w = ev.iter().map(|x| x.max(0.0)).product::<f64>().sqrt();
            (w, if min > 0.0 { (max / min).sqrt() } else { f64::INFINITY })
        };
        let g = self.gram().0;
        // A six-joint arm's 6 x 6 Gram matrix goes through nalgebra's fixed-size eigensolver:
        // the same algorithm and the same numbers, in a quarter fewer instructions (no heap).
        if g.shape() == (6, 6) {
            of(Matrix6::from_column_slice(g.as_slice())
                .symmetric_eigenvalues()
                .as_slice())
        } else {
            of(g.symmetric_eigenvalues().as_slice())
        }
    }
}
