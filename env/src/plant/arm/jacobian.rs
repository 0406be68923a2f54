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

    /// The Gram matrix of the smaller side: J^T J (n x n) when n <= 6, else J J^T (6 x 6), in
    /// the top-left m x m of a 6 x 6 (m = min(n, 6); no heap). Its eigenvalues are the squared
    /// singular values of J that can be non-zero.
    fn gram(&self) -> (Matrix6<f64>, usize) {
        let n = self.j.ncols();
        let m = n.min(6);
        let mut g = Matrix6::zeros();
        let mut put = |a: usize, b: usize, x: f64| {
            g[(a, b)] = x;
            g[(b, a)] = x;
        };
        if n == 6 {
            // The same dot products as the general case, on fixed-size columns, cheaper than
            // J's dynamically sized ones: this runs three times per arm step.
            let j = Matrix6::from_column_slice(self.j.as_slice());
            for a in 0..6 {
                for b in a..6 {
                    put(a, b, j.column(a).dot(&j.column(b)));
                }
            }
        } else {
            for a in 0..m {
                for b in a..m {
                    let x = if n < 6 {
                        self.j.column(a).dot(&self.j.column(b))
                    } else {
                        self.j.row(a).dot(&self.j.row(b))
                    };
                    put(a, b, x);
                }
            }
        }
        (g, m)
    }

    /// Damped least squares, the joint velocities minimising ||J q_dot - v||^2 + mu^2 ||q_dot||^2
    /// (Nakamura-Hanafusa, Wampler): (J^T J + mu^2 I)^-1 J^T v, or J^T (J J^T + mu^2 I)^-1 v
    /// for a redundant arm. Zero when the system cannot be solved (mu = 0 at a singularity).
    pub fn dls(&self, v: &Vector6<f64>, mu: f64) -> DVector<f64> {
        let (mut g, m) = self.gram();
        for i in 0..m {
            g[(i, i)] += mu * mu;
        }
        let n = self.j.ncols();
        if n == 6 {
            // Six joints: nalgebra's fixed-size types, the same algorithm and numbers without
            // the heap (this runs twice per arm step).
            let j = Matrix6::from_column_slice(self.j.as_slice());
            return match g.cholesky() {
                Some(c) => DVector::from_column_slice(c.solve(&(j.transpose() * v)).as_slice()),
                None => DVector::zeros(n),
            };
        }
        let g = DMatrix::from_fn(m, m, |a, b| g[(a, b)]);
        let v = DVector::from_column_slice(v.as_slice());
        let Some(c) = g.cholesky() else {
            return DVector::zeros(n);
        };
        if n < 6 {
            c.solve(&(self.j.transpose() * v))
        } else {
            self.j.transpose() * c.solve(&v)
        }
    }

    /// Yoshikawa's manipulability sqrt(det(J J^T)) (sqrt(det(J^T J)) for an arm of fewer than
    /// six joints), and the condition number sigma_max / sigma_min of J (infinite when singular),
    /// from the eigenvalues of the Gram matrix.
    pub fn manipulability_and_condition(&self) -> (f64, f64) {
        let (g, m) = self.gram();
        let ev = symmetric_eigenvalues(g, m);
        let ev = &ev[..m];
        if ev.iter().any(|x| x.is_nan()) {
            // A J that is not finite: NaN, which the env ends as `singular`.
            return (f64::NAN, f64::NAN);
        }
        let (max, min) = ev
            .iter()
            .fold((0.0f64, f64::INFINITY), |(a, b), x| (a.max(*x), b.min(*x)));
        let w = ev.iter().map(|x| x.max(0.0)).product::<f64>().sqrt();
        (w, if min > 0.0 { (max / min).sqrt() } else { f64::INFINITY })
    }
}

/// The eigenvalues of the symmetric matrix in the top-left m x m of `g` (m <= 6), in the first
/// m entries: Householder reduction to tridiagonal form, then implicit symmetric QR steps with
/// Wilkinson's shift (Golub and Van Loan, Matrix Computations, algorithms 8.3.1 and 8.3.2),
/// values only, on plain arrays: it runs after every arm step, and a general eigensolver does
/// more work than the values need. Entries that are not finite give NaN eigenvalues.
fn symmetric_eigenvalues(g: Matrix6<f64>, m: usize) -> [f64; 6] {
    let mut a: [[f64; 6]; 6] = g.into();
    let (mut d, mut e) = ([0.0f64; 6], [0.0f64; 6]);
    // Scaled to entries of at most 1, so that sqrt(x^2 + z^2) neither overflows nor underflows.
    let mut scale = 0.0f64;
    for row in &a[..m] {
        for x in &row[..m] {
            if !x.is_finite() {
                return [f64::NAN; 6];
            }
            scale = scale.max(x.abs());
        }
    }
    if scale == 0.0 {
        return d;
    }
    for row in &mut a[..m] {
        for x in &mut row[..m] {
            *x /= scale;
        }
    }
    // Householder: column k below the diagonal becomes (alpha, 0, ..), the trailing block
    // A <- H A H with H = I - 2 v v^T / (v^T v) = A - v q^T - q v^T.
    for k in 0..m.saturating_sub(2) {
        let t = k + 1;
        let norm = (t..m).map(|i| a[k][i] * a[k][i]).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        let alpha = if a[k][t] > 0.0 { -norm } else { norm };
        let mut v = [0.0f64; 6];
        v[t..m].copy_from_slice(&a[k][t..m]);
        v[t] -= alpha;
        let h: f64 = v[t..m].iter().map(|x| x * x).sum();
        let mut q = [0.0f64; 6];
        for i in t..m {
            q[i] = 2.0 / h * (t..m).map(|j| a[j][i] * v[j]).sum::<f64>();
        }
        let kk = (t..m).map(|i| v[i] * q[i]).sum::<f64>() / h;
        for i in t..m {
            q[i] -= kk * v[i];
        }
        for j in t..m {
            for i in t..m {
                a[j][i] -= v[i] * q[j] + q[i] * v[j];
            }
        }
        e[k] = alpha;
    }
    for i in 0..m {
        d[i] = a[i][i];
    }
    if m >= 2 {
        e[m - 2] = a[m - 2][m - 1];
    }
    // Implicit QR on the unreduced block lo..=hi, deflating the converged bottom eigenvalue.
    let small = |e: f64, a: f64, b: f64| e.abs() <= f64::EPSILON * (a.abs() + b.abs());
    let mut hi = m.saturating_sub(1);
    let mut budget = 30 * m;
    while hi > 0 && budget > 0 {
        if small(e[hi - 1], d[hi - 1], d[hi]) {
            hi -= 1;
            continue;
        }
        budget -= 1;
        let mut lo = hi - 1;
        while lo > 0 && !small(e[lo - 1], d[lo - 1], d[lo]) {
            lo -= 1;
        }
        let delta = (d[hi - 1] - d[hi]) / 2.0;
        let b = e[hi - 1];
        let sign = if delta >= 0.0 { 1.0 } else { -1.0 };
        let mu = d[hi] - b * b / (delta + sign * (delta * delta + b * b).sqrt());
        let (mut x, mut z) = (d[lo] - mu, e[lo]);
        for k in lo..hi {
            // The rotation of rows and columns k, k + 1 that takes (x, z) to (r, 0).
            let r = (x * x + z * z).sqrt();
            let (c, s) = if r == 0.0 { (1.0, 0.0) } else { (x / r, z / r) };
            if k > lo {
                e[k - 1] = r;
            }
            let (dk, dk1, ek) = (d[k], d[k + 1], e[k]);
            d[k] = c * c * dk + 2.0 * c * s * ek + s * s * dk1;
            d[k + 1] = s * s * dk - 2.0 * c * s * ek + c * c * dk1;
            e[k] = c * s * (dk1 - dk) + (c * c - s * s) * ek;
            if k + 1 < hi {
                // The bulge below the band, chased down by the next rotation.
                z = s * e[k + 1];
                e[k + 1] *= c;
                x = e[k];
            }
        }
    }
    if hi > 0 {
        // Not converged: no eigenvalue is trusted.
        return [f64::NAN; 6];
    }
    d.iter_mut().for_each(|x| *x *= scale);
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn sorted(mut v: Vec<f64>) -> Vec<f64> {
        v.sort_by(f64::total_cmp);
        v
    }

    /// Against nalgebra's eigensolver on every size up to six: random symmetric matrices, Gram
    /// matrices of rank-deficient and badly scaled J's, diagonal ones, repeated eigenvalues,
    /// zero; and NaN or infinity in, NaN out (also as cond(J) and manipulability).
    #[test]
    fn eigenvalues_match_nalgebras_symmetric_eigensolver() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for m in 1..=6 {
            let mut cases: Vec<DMatrix<f64>> = Vec::new();
            for _ in 0..200 {
                let a = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
                cases.push(&a + a.transpose());
                let rank = rng.random_range(0..=m);
                let scale = 10f64.powi(rng.random_range(-6..=6));
                let j = DMatrix::from_fn(m, rank, |_, _| rng.random_range(-1.0..1.0) * scale);
                cases.push(&j * j.transpose());
            }
            cases.push(DMatrix::from_diagonal(&DVector::from_fn(m, |i, _| i as f64 - 2.0)));
            cases.push(DMatrix::identity(m, m) * 3.0);
            cases.push(DMatrix::zeros(m, m));
            for c in &cases {
                let mut g = Matrix6::zeros();
                g.view_mut((0, 0), (m, m)).copy_from(c);
                let got = sorted(symmetric_eigenvalues(g, m)[..m].to_vec());
                let want = sorted(c.clone().symmetric_eigenvalues().iter().copied().collect());
                let scale = want.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                for (x, y) in got.iter().zip(&want) {
                    assert!(
                        (x - y).abs() <= 1e-12 * scale + 1e-300,
                        "{m} x {m}: {got:?} vs {want:?}"
                    );
                }
            }
        }
        let mut g = Matrix6::identity();
        g[(2, 3)] = f64::NAN;
        g[(3, 2)] = f64::NAN;
        assert!(symmetric_eigenvalues(g, 6).iter().all(|x| x.is_nan()));
        assert!(
            symmetric_eigenvalues(Matrix6::repeat(f64::NAN), 6)
                .iter()
                .all(|x| x.is_nan())
        );
        g[(2, 3)] = f64::INFINITY;
        g[(3, 2)] = f64::INFINITY;
        assert!(symmetric_eigenvalues(g, 6).iter().all(|x| x.is_nan()));
        // And through J: neither measure is a number.
        for n in [5, 6, 7] {
            let mut j = DMatrix::from_fn(6, n, |r, c| (r + 2 * c) as f64);
            j[(1, 2)] = f64::NAN;
            let (w, cond) = TaskJacobian { j }.manipulability_and_condition();
            assert!(w.is_nan() && cond.is_nan(), "{n} joints: {w} {cond}");
        }
    }
}
