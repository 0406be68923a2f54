//! The classical law on any feature, and its closed form for lower block-triangular sets.

use super::{DepthSource, Gain, Saturation, desired_depth_from_distance};
use crate::camera::View;
use crate::features::{Estimates, Feature, FeatureError, Measured};
use crate::object::Target;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// Which interaction matrix the law inverts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interaction {
    /// L^(s, estimates) at the current pose.
    #[default]
    Current,
    /// L* at the desired pose, constant.
    Desired,
    /// (L^ + L*) / 2.
    Mean,
}

/// How L^+ e is computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// Moore-Penrose pseudo-inverse (SVD), for any k x 6 matrix.
    #[default]
    PseudoInverse,
    /// The closed-form inverse of a 6 x 6 lower block-triangular L = [[A, 0], [C, D]] (T-RO 2011
    /// eq. (20) when D = L_w(xi)): v = -lambda A^-1 e_t, w = D^-1 (-lambda e_r - C v).
    BlockTriangular,
}

/// Everything that defines a built-in law, as written in a config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawConfig {
    #[serde(default)]
    pub interaction: Interaction,
    #[serde(default = "true_depths")]
    pub depth: DepthSource,
    /// R^ = radius_scale * R (T-RO 2009 §IV-A: any R^ > 0 converges).
    #[serde(default = "one")]
    pub radius_scale: f64,
    #[serde(default)]
    pub gain: Gain,
    #[serde(default)]
    pub solver: Solver,
    /// None disables saturation.
    #[serde(default = "some_saturation")]
    pub saturation: Option<Saturation>,
}

fn true_depths() -> DepthSource {
    DepthSource::True
}
fn one() -> f64 {
    1.0
}
fn some_saturation() -> Option<Saturation> {
    Some(Saturation::default())
}

impl Default for LawConfig {
    fn default() -> Self {
        Self {
            interaction: Interaction::Current,
            depth: DepthSource::True,
            radius_scale: 1.0,
            gain: Gain::default(),
            solver: Solver::PseudoInverse,
            saturation: some_saturation(),
        }
    }
}

/// Why a law cannot produce a command.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LawError {
    #[error(transparent)]
    Feature(#[from] FeatureError),
    #[error("the interaction matrix is singular")]
    Singular,
    #[error(
        "the desired depth cannot be estimated from the distance between points 0 and 1: the target has fewer than two points"
    )]
    NoDepthEstimate,
    #[error("the block-triangular solver needs a 6 x 6 matrix with a zero upper-right block ({0})")]
    NotBlockTriangular(&'static str),
}

/// One evaluation of the law.
#[derive(Clone, Debug, PartialEq)]
pub struct LawOutput {
    pub s: DVector<f64>,
    pub error: DVector<f64>,
    /// The interaction matrix the law inverted.
    pub l: DMatrix<f64>,
    pub lambda: f64,
    /// The command before saturation.
    pub raw: Vector6<f64>,
    /// The command sent to the plant.
    pub v: Vector6<f64>,
    /// The factor the command was divided by (1 when unsaturated).
    pub saturation: f64,
}

/// A feature, its desired value and a law configuration: a built-in controller.
pub struct ServoLaw {
    pub feature: Box<dyn Feature>,
    pub config: LawConfig,
    reference: View,
    desired: Measured,
    desired_depths: Vec<f64>,
    /// The depths at the desired pose as the configured source gives them.
    desired_estimate: Vec<f64>,
    from_distance: f64,
    radius: f64,
}

impl ServoLaw {
    /// `reference` is the desired view, `desired_depths` the true point depths at the desired pose.
    pub fn new(
        feature: Box<dyn Feature>,
        config: LawConfig,
        reference: View,
        desired_depths: Vec<f64>,
        target: &Target,
    ) -> Result<Self, LawError> {
        let radius = target.ball.map_or(1.0, |b| b.radius) * config.radius_scale;
        let from_distance = if target.points.len() >= 2 {
            desired_depth_from_distance(&reference, (target.point(1) - target.point(0)).norm()).unwrap_or(f64::NAN)
        } else {
            f64::NAN
        };
        let desired_estimate = config.depth.resolve(&desired_depths, &desired_depths, from_distance);
        let est = Estimates {
            depths: desired_estimate.clone(),
            desired_depths: desired_estimate.clone(),
            radius,
        };
        let desired = feature.measure(&reference, &reference, &est)?;
        Ok(Self {
            feature,
            config,
            reference,
            desired,
            desired_depths,
            desired_estimate,
            from_distance,
            radius,
        })
    }

    /// s* and L* (built with the configured depth source applied at the desired pose).
    pub fn desired(&self) -> &Measured {
        &self.desired
    }

    /// The estimates the law uses at a pose whose true point depths are `true_depths`.
    pub fn estimates(&self, true_depths: &[f64]) -> Estimates {
        Estimates {
            depths: self
                .config
                .depth
                .resolve(true_depths, &self.desired_depths, self.from_distance),
            desired_depths: self.desired_estimate.clone(),
            radius: self.radius,
        }
    }

    /// The command at `view` under the configured interaction choice.
    pub fn command(&self, view: &View, true_depths: &[f64]) -> Result<LawOutput, LawError> {
        self.command_with(view, true_depths, self.config.interaction)
    }

    /// The command at `view` with an explicit interaction choice (the `features` inspection tool
    /// prints all three).
    pub fn command_with(
        &self,
        view: &View,
        true_depths: &[f64],
        interaction: Interaction,
    ) -> Result<LawOutput, LawError> {
        let m = self
            .feature
            .measure(view, &self.reference, &self.estimates(true_depths))?;
        let error = self.feature.error(m.s.as_slice(), self.desired.s.as_slice());
        let l = match interaction {
            Interaction::Current => m.l,
            Interaction::Desired => self.desired.l.clone(),
            Interaction::Mean => (m.l + &self.desired.l) * 0.5,
        };
        let u = match self.config.solver {
            Solver::PseudoInverse => pseudo_inverse_times(&l, &error)?,
            Solver::BlockTriangular => block_triangular_solve(&l, &error)?,
        };
        let lambda = self.config.gain.at(u.amax());
        let raw = -lambda * u;
        let (v, saturation) = self.config.saturation.map_or((raw, 1.0), |s| s.apply(&raw));
        Ok(LawOutput {
            s: m.s,
            error,
            l,
            lambda,
            raw,
            v,
            saturation,
        })
    }
}

/// L^+ e by SVD; a matrix whose largest singular value is zero has no inverse.
fn pseudo_inverse_times(l: &DMatrix<f64>, e: &DVector<f64>) -> Result<Vector6<f64>, LawError> {
    let svd = l.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if !smax.is_normal() {
        return Err(LawError::Singular);
    }
    let x = svd.solve(e, smax * 1e-12).map_err(|_| LawError::Singular)?;
    Ok(Vector6::from_column_slice(x.as_slice()))
}

/// L^-1 e for L = [[A, 0], [C, D]]: x_t = A^-1 e_t, x_r = D^-1 (e_r - C x_t). With the law's
/// -lambda this is T-RO 2011 eq. (20); since L_w^-1 xi = -xi, w = lambda xi + L_{w,v} v.
fn block_triangular_solve(l: &DMatrix<f64>, e: &DVector<f64>) -> Result<Vector6<f64>, LawError> {
    if l.nrows() != 6 || l.ncols() != 6 {
        return Err(LawError::NotBlockTriangular("not 6 x 6"));
    }
    if l.view((0, 3), (3, 3)).iter().any(|x| *x != 0.0) {
        return Err(LawError::NotBlockTriangular("upper-right block is not zero"));
    }
    let a: Matrix3<f64> = l.fixed_view::<3, 3>(0, 0).into_owned();
    let c: Matrix3<f64> = l.fixed_view::<3, 3>(3, 0).into_owned();
    let d: Matrix3<f64> = l.fixed_view::<3, 3>(3, 3).into_owned();
    let et = Vector3::new(e[0], e[1], e[2]);
    let er = Vector3::new(e[3], e[4], e[5]);
    let xt = a.try_inverse().ok_or(LawError::Singular)? * et;
    let xr = d.try_inverse().ok_or(LawError::Singular)? * (er - c * xt);
    Ok(Vector6::new(xt.x, xt.y, xt.z, xr.x, xr.y, xr.z))
}

/// Ratio of the largest to the smallest singular value (infinite when singular).
pub fn condition_number(m: &DMatrix<f64>) -> f64 {
    let sv = m.singular_values();
    let (max, min) = (sv.max(), sv.min());
    if min > 0.0 { max / min } else { f64::INFINITY }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::features::check::random_pose;
    use crate::features::{FeatureSet, TwoPointFrame};
    use crate::geometry::PoseVector;
    use crate::object::three_points;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn law(solver: Solver, depth: DepthSource) -> (ServoLaw, crate::geometry::Pose) {
        let target = three_points(0.5, 0.15);
        let desired = PoseVector {
            t: [0.0, 0.0, 2.35],
            tu: [0.0; 3],
        }
        .to_pose();
        let cam = Camera::default();
        let reference = View::capture(&cam, &cam, &desired, &target).unwrap();
        let config = LawConfig {
            solver,
            depth,
            saturation: None,
            ..Default::default()
        };
        let z = target.depths(&desired);
        (
            ServoLaw::new(
                FeatureSet::SSp {
                    orientation: Default::default(),
                }
                .build_for(&target),
                config,
                reference,
                z,
                &target,
            )
            .unwrap(),
            desired,
        )
    }

    #[test]
    fn closed_form_eq_20_equals_the_pseudo_inverse_law_and_fixes_its_printed_sign() {
        let target = three_points(0.5, 0.15);
        let cam = Camera::default();
        let mut rng = ChaCha8Rng::seed_from_u64(61);
        for depth in [
            DepthSource::True,
            DepthSource::Scaled {
                a: vec![0.5, 0.3, 0.75],
            },
            DepthSource::Desired,
        ] {
            let (block, desired) = law(Solver::BlockTriangular, depth.clone());
            let (pinv, _) = law(Solver::PseudoInverse, depth);
            let mut n = 0;
            while n < 200 {
                let pose = random_pose(&mut rng, &desired, 0.4, 0.6);
                let Ok(view) = View::capture(&cam, &cam, &pose, &target) else {
                    continue;
                };
                let z = target.depths(&pose);
                let a = block.command(&view, &z).unwrap();
                let b = pinv.command(&view, &z).unwrap();
                assert!((a.v - b.v).norm() < 1e-9 * (1.0 + b.v.norm()), "{:?} vs {:?}", a.v, b.v);
                // w = +L_{w,v} v + lambda xi: the exact inverse of eq. (18). Eq. (20) as printed
                // (w = -L_{w,v} v + lambda xi) is not the inverse whenever v != 0.
                let est = block.estimates(&z);
                let r1 = crate::features::range_of(&view, &est, 1).unwrap();
                let r2 = crate::features::range_of(&view, &est, 2).unwrap();
                let lwv = TwoPointFrame::new(&view.sphere_point(1), &view.sphere_point(2))
                    .unwrap()
                    .l_omega_v(r1, r2);
                let v = Vector3::new(a.v[0], a.v[1], a.v[2]);
                let xi = Vector3::new(a.error[3], a.error[4], a.error[5]);
                let w = Vector3::new(a.v[3], a.v[4], a.v[5]);
                assert!((w - (lwv * v + xi * a.lambda)).norm() < 1e-9);
                if v.norm() > 1e-3 {
                    assert!((w - (-lwv * v + xi * a.lambda)).norm() > 1e-6);
                }
                n += 1;
            }
        }
    }

    #[test]
    fn desired_and_mean_invert_l_star_and_the_average() {
        let (law, _) = law(Solver::PseudoInverse, DepthSource::True);
        let target = three_points(0.5, 0.15);
        let cam = Camera::default();
        let pose = PoseVector {
            t: [0.1, -0.1, 2.2],
            tu: [0.1, -0.2, 0.3],
        }
        .to_pose();
        let view = View::capture(&cam, &cam, &pose, &target).unwrap();
        let z = target.depths(&pose);
        let [cur, des, mean] = [Interaction::Current, Interaction::Desired, Interaction::Mean]
            .map(|i| law.command_with(&view, &z, i).unwrap());
        assert_eq!(des.l, law.desired().l);
        assert!((&mean.l - (&cur.l + &law.desired().l) * 0.5).norm() < 1e-15);
        assert!(
            (cur.l.clone() - &des.l).norm() > 1e-3,
            "L and L* must differ away from the goal"
        );
        for o in [&cur, &des, &mean] {
            let expected = -o.lambda * o.l.clone().pseudo_inverse(1e-12).unwrap() * &o.error;
            assert!((DVector::from_column_slice(o.raw.as_slice()) - expected).norm() < 1e-10);
        }
        // At the desired view the error is zero, and so is every command.
        let reference = View::capture(
            &cam,
            &cam,
            &PoseVector {
                t: [0.0, 0.0, 2.35],
                tu: [0.0; 3],
            }
            .to_pose(),
            &target,
        )
        .unwrap();
        let zd = target.depths(
            &PoseVector {
                t: [0.0, 0.0, 2.35],
                tu: [0.0; 3],
            }
            .to_pose(),
        );
        for i in [Interaction::Current, Interaction::Desired, Interaction::Mean] {
            assert!(law.command_with(&reference, &zd, i).unwrap().v.norm() < 1e-12);
        }
    }

    #[test]
    fn block_solver_rejects_a_coupled_matrix() {
        let l = DMatrix::from_element(6, 6, 1.0);
        assert!(matches!(
            block_triangular_solve(&l, &DVector::zeros(6)),
            Err(LawError::NotBlockTriangular(_))
        ));
        assert!(matches!(
            pseudo_inverse_times(&DMatrix::zeros(6, 6), &DVector::zeros(6)),
            Err(LawError::Singular)
        ));
    }
}
