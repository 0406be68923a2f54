//! Visual features: one trait, one file per feature set of the papers.
//!
//! A feature is built from what the camera sees (a [`View`]), gives its value `s` and its
//! interaction matrix `L` (k x 6, so that `s_dot = L v_c` with `v_c = (v, omega)` in the camera
//! frame), and its error to a desired value. Features whose value is a relative rotation (xi of
//! T-RO 2011, theta-u and zeta of T-RO 2009) take it with respect to a reference view, the desired
//! one, so that their desired value is zero — as ViSP's vpFeatureThetaU is built from c*Rc.

mod cowan_chang;
mod estimated_pose;
mod perspective_points;
mod pose;
mod registry;
mod sphere;
mod sphere_cylindrical;
mod sphere_pose;
mod spherical_distances;
mod stack;
mod two_point_orientation;

#[cfg(test)]
pub(crate) mod check;

pub use cowan_chang::CowanChang;
pub use estimated_pose::EstimatedPose;
pub use perspective_points::{MIN_Z, PerspectivePoints};
pub use pose::PoseFeature;
pub use registry::FeatureSet;
pub use sphere::SphereCentre;
pub use sphere_cylindrical::SphereCylindrical;
pub use sphere_pose::{Marks, SpherePose, SpherePoseTranslation};
pub use spherical_distances::{SphericalDistances, circumcircle_distance, det_lv_factorised};
pub use stack::Stack;
pub use two_point_orientation::{Orientation, TwoPointFrame, TwoPointOrientation, l_omega};

use crate::camera::View;
use nalgebra::{DMatrix, DVector};

/// The 3-D quantities an interaction matrix needs and an image does not give: point depths and
/// the ball radius. The law decides where they come from (true, desired, constant, scaled).
#[derive(Clone, Debug, PartialEq)]
pub struct Estimates {
    /// Estimated depth P^_iz of each target point, in the target's point order (m).
    pub depths: Vec<f64>,
    /// The same at the desired pose, as the law knows them (what a pose estimated from the
    /// desired image starts from).
    pub desired_depths: Vec<f64>,
    /// Estimated ball radius R^ (m).
    pub radius: f64,
}

/// A feature's value and interaction matrix at one view.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub s: DVector<f64>,
    pub l: DMatrix<f64>,
}

/// Why a feature cannot be computed from a view.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FeatureError {
    #[error("the feature needs {needed} points, the target has {got}")]
    MissingPoints { needed: usize, got: usize },
    #[error("the feature needs the image of a ball")]
    MissingBall,
    #[error("{0} depth estimates given, {1} points")]
    DepthCount(usize, usize),
    #[error("degenerate configuration: {0}")]
    Degenerate(&'static str),
}

/// What bounds a feature's values over an episode: the image (read with the believed camera)
/// and how far the target may be. It gives an agent a finite observation space.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranges {
    /// Extremes of the perspective coordinates x = X/Z, y = Y/Z of an imaged point:
    /// [x_min, x_max, y_min, y_max].
    pub image: [f64; 4],
    /// An upper bound of |s| = |O|/R, the ball's centre over its radius.
    pub ball: f64,
    /// An upper bound of |c*t_c|, the camera's distance from the desired pose (m).
    pub translation: f64,
}

/// `n` rows bounded by +-`b`.
pub(crate) fn symmetric(n: usize, b: f64) -> (Vec<f64>, Vec<f64>) {
    (vec![-b; n], vec![b; n])
}

/// Three rows of a theta-u vector: its angle is at most pi.
pub(crate) fn angles() -> (Vec<f64>, Vec<f64>) {
    symmetric(3, std::f64::consts::PI)
}

/// Bounds laid end to end.
pub(crate) fn concat(parts: impl IntoIterator<Item = (Vec<f64>, Vec<f64>)>) -> (Vec<f64>, Vec<f64>) {
    parts
        .into_iter()
        .fold((Vec::new(), Vec::new()), |(mut lo, mut hi), (l, h)| {
            lo.extend(l);
            hi.extend(h);
            (lo, hi)
        })
}

/// One visual feature set (ViSP's vpBasicFeature is the model).
pub trait Feature: Send + Sync {
    /// The name used in configs and results (the papers' symbol: "s_sp", "s_pp", "s_n", ...).
    fn name(&self) -> &'static str;
    /// The number k of rows of s and L.
    fn dim(&self) -> usize;
    /// s and L at `view`; relative-rotation components are taken w.r.t. `reference`.
    fn measure(&self, view: &View, reference: &View, estimates: &Estimates) -> Result<Measured, FeatureError>;
    /// (low, high) of each row of s over every view within `ranges`: the observation space.
    fn bounds(&self, ranges: &Ranges) -> (Vec<f64>, Vec<f64>);
    /// e = s - s*, overridden where a component is an angle that must wrap.
    /// Slices, so that a stack hands each part its rows without copying them.
    fn error(&self, s: &[f64], s_star: &[f64]) -> DVector<f64> {
        difference(s, s_star)
    }
}

/// s - s*, component by component.
pub(crate) fn difference(s: &[f64], s_star: &[f64]) -> DVector<f64> {
    DVector::from_iterator(s.len(), s.iter().zip(s_star).map(|(a, b)| a - b))
}

/// The first `n` points of a view, or an error naming how many the feature needs.
pub(crate) fn require_points(view: &View, n: usize) -> Result<(), FeatureError> {
    if view.points.len() < n {
        return Err(FeatureError::MissingPoints {
            needed: n,
            got: view.points.len(),
        });
    }
    Ok(())
}

/// The estimated range |P^_i| = |P^_iz| / |p_siz| of point `i` (T-RO 2011 eq. (25): the depth
/// times rho_i, where rho_i = 1/|p_siz| is measured in the image).
pub fn range_of(view: &View, estimates: &Estimates, i: usize) -> Result<f64, FeatureError> {
    if estimates.depths.len() < view.points.len() {
        return Err(FeatureError::DepthCount(estimates.depths.len(), view.points.len()));
    }
    let ps = view.sphere_point(i);
    if ps.z.abs() < 1e-12 {
        return Err(FeatureError::Degenerate("point at 90 degrees from the optical axis"));
    }
    Ok((estimates.depths[i] / ps.z).abs())
}
