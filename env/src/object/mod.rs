//! The objects servoed to, the targets: their geometry in the object frame (metres).

mod cc_target;
mod coplanar_points;
mod special_sphere;
mod sphere;
mod three_points;

pub use cc_target::cc_target;
pub use coplanar_points::{coplanar_points, four_point_square};
pub use special_sphere::special_sphere;
pub use sphere::sphere;
pub use three_points::three_points;

use crate::geometry::Pose;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A ball in the object frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ball {
    pub centre: [f64; 3],
    pub radius: f64,
}

/// What the camera looks at: marked points and, for spherical targets, a ball.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Points in the object frame, in the order the features index them.
    pub points: Vec<[f64; 3]>,
    pub ball: Option<Ball>,
}

impl Target {
    pub fn point(&self, i: usize) -> Vector3<f64> {
        Vector3::from(self.points[i])
    }

    /// The depth (z in the camera frame) of every point with the target at cTo.
    pub fn depths(&self, c_t_o: &Pose) -> Vec<f64> {
        self.points
            .iter()
            .map(|p| (c_t_o * nalgebra::Point3::from(*p)).z)
            .collect()
    }
}

/// A target as written in a config file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TargetSpec {
    /// The equilateral triangle of T-RO 2011 §IV-A (circumradius `r`, default 0.5 m), its points
    /// at height `z` in the object frame (default 0.3 r).
    ThreePoints {
        #[serde(default = "half")]
        r: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        z: Option<f64>,
    },
    /// The 4-point square of the classic IBVS tutorials (side `side`, default 0.2 m).
    FourPoints {
        #[serde(default = "fifth")]
        side: f64,
    },
    /// Any coplanar points given in the object frame.
    Points { points: Vec<[f64; 3]> },
    /// A sphere of radius `radius`.
    Sphere { radius: f64 },
    /// A sphere with a tangent mark (Cowan-Chang target), mark length `mark` (default radius/2).
    CcTarget { radius: f64, mark: Option<f64> },
    /// A sphere with two surface marks `angle` rad apart (default 40 deg).
    SpecialSphere { radius: f64, angle: Option<f64> },
}

fn half() -> f64 {
    0.5
}
fn fifth() -> f64 {
    0.2
}

impl TargetSpec {
    /// Sizes positive and finite, points finite, a mark angle inside (0, pi).
    pub fn validate(&self) -> Result<(), String> {
        let size = |x: f64, what: &str| match x > 0.0 && x.is_finite() {
            true => Ok(()),
            false => Err(format!("the target's {what} must be positive and finite")),
        };
        match self {
            Self::ThreePoints { z: Some(z), .. } if !z.is_finite() => Err("the target's z must be finite".into()),
            Self::ThreePoints { r, .. } => size(*r, "r"),
            Self::FourPoints { side } => size(*side, "side"),
            Self::Points { points } if points.is_empty() => Err("the target needs at least one point".into()),
            Self::Points { points } if points.iter().flatten().any(|x| !x.is_finite()) => {
                Err("the target's points must be finite".into())
            }
            Self::Points { .. } => Ok(()),
            Self::Sphere { radius } => size(*radius, "radius"),
            Self::CcTarget { radius, mark } => size(*radius, "radius").and(mark.map_or(Ok(()), |m| size(m, "mark"))),
            Self::SpecialSphere { radius, angle } => size(*radius, "radius").and(match angle {
                Some(a) if !(*a > 0.0 && *a < std::f64::consts::PI) => {
                    Err("the marks' angle must be in (0, pi)".into())
                }
                _ => Ok(()),
            }),
        }
    }

    pub fn build(&self) -> Target {
        match self {
            Self::ThreePoints { r, z } => three_points(*r, z.unwrap_or(0.3 * r)),
            Self::FourPoints { side } => four_point_square(*side),
            Self::Points { points } => coplanar_points(points),
            Self::Sphere { radius } => sphere(*radius),
            Self::CcTarget { radius, mark } => cc_target(*radius, mark.unwrap_or(radius / 2.0)),
            Self::SpecialSphere { radius, angle } => special_sphere(*radius, angle.unwrap_or(40f64.to_radians())),
        }
    }
}
