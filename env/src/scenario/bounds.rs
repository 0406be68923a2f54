//! The observation space's bounds: what bounds each feature's values while the target is in
//! view and within `max_range`, which every observation of an episode is.

use super::spec::EnvSpec;
use crate::camera::{Camera, Intrinsics};
use crate::features::{Feature, MIN_Z, Ranges};
use crate::object::Target;
use crate::plant::arm::JointLimits;
use nalgebra::Vector2;

/// Bounds of `Observation::vector()`: the feature's bounds for s and for s*, then the joint
/// limits.
pub(crate) fn observation_bounds(
    feature: &dyn Feature,
    ranges: &Ranges,
    limits: &[JointLimits],
) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = feature.bounds(ranges);
    let low = lo.iter().chain(&lo).copied().chain(limits.iter().map(|l| l.lower));
    let high = hi.iter().chain(&hi).copied().chain(limits.iter().map(|l| l.upper));
    (low.collect(), high.collect())
}

/// The ranges the observation bounds are built from. The image extremes are read at the image
/// border with every camera the controller may believe (the spec's, or each corner of the
/// perturbations' calibration box), widened by 32 px plus ten standard deviations of the
/// spec's pixel noise; a point seen at more than 89.9 degrees off axis has no perspective
/// coordinates. |O|/R is at most max_range/R^ + 1 for the smallest R^, doubled for
/// calibration errors.
pub(crate) fn ranges(spec: &EnvSpec, truth: &Camera, believed: &Camera, target: &Target) -> Ranges {
    let margin = 32.0 + 10.0 * spec.pixel_noise;
    let (w, h) = (truth.width + 2.0 * margin, truth.height + 2.0 * margin);
    let n = 256;
    let cameras: Vec<Camera> = match &spec.perturbations {
        None => vec![*believed],
        Some(p) => {
            let c = p.calibration;
            (0..16)
                .map(|corner| {
                    let sign = |bit: usize| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
                    truth.with_relative_errors(&Intrinsics {
                        px: sign(0) * c.px,
                        py: sign(1) * c.py,
                        u0: sign(2) * c.u0,
                        v0: sign(3) * c.v0,
                    })
                })
                .collect()
        }
    };
    let mut image = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for believed in &cameras {
        for k in 0..=n {
            let t = k as f64 / n as f64;
            for (u, v) in [(t * w, 0.0), (t * w, h), (0.0, t * h), (w, t * h)] {
                let p = believed.lift(&believed.to_metre(&Vector2::new(u - margin, v - margin)));
                let z = p.z.max(MIN_Z);
                let (x, y) = (p.x / z, p.y / z);
                image = [image[0].min(x), image[1].max(x), image[2].min(y), image[3].max(y)];
            }
        }
    }
    let smallest = spec.perturbations.map_or(1.0, |p| 1.0 / p.radius);
    let radius = target.ball.map_or(1.0, |b| b.radius) * smallest;
    Ranges {
        image,
        ball: 2.0 * (spec.max_range / radius + 1.0),
        translation: 2.0 * spec.max_range,
    }
}
