//! The axes of a robustness envelope: one error of a real loop, varied alone over a stated grid
//! from a family's ideal base scenario while every other stays at zero. A point of a grid is a
//! registered override of the base spec, named `<axis>=<magnitude>` (`latency=2`) and hashed
//! like every spec, so a stored run names its spec exactly. The grids are versioned: a change to
//! an axis or a grid is a new `ENVELOPE_VERSION`.

use super::spec::{EnvSpec, FixedErrors, SpecError};
use crate::camera::Intrinsics;
use serde::{Deserialize, Serialize};

/// The version of the axes and grids below.
pub const ENVELOPE_VERSION: u32 = 1;

/// The success rate a controller must keep at a magnitude for it to lie inside its envelope.
pub const KEPT: f64 = 0.9;

/// One error of a real loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// Commands applied k control periods after they are sent.
    Latency,
    /// Both focal lengths believed too long by the same relative error.
    Focal,
    /// The principal point believed shifted by the same number of pixels in u and in v.
    PrincipalPoint,
    /// Camera twists applied in a frame turned about (1, 1, 1)/sqrt(3): a hand-eye error.
    HandEye,
    /// Gaussian noise on every measured pixel coordinate.
    PixelNoise,
    /// Every depth and sphere radius the controller is told off by the same relative error.
    Depth,
}

/// The axis a hand-eye error turns about: one that moves every component of a twist.
const HAND_EYE_AXIS: [f64; 3] = [0.577_350_269_189_625_8; 3];

impl Axis {
    pub const ALL: [Axis; 6] = [
        Axis::Latency,
        Axis::Focal,
        Axis::PrincipalPoint,
        Axis::HandEye,
        Axis::PixelNoise,
        Axis::Depth,
    ];

    /// The name in a point's name and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Latency => "latency",
            Axis::Focal => "focal",
            Axis::PrincipalPoint => "principal_point",
            Axis::HandEye => "hand_eye",
            Axis::PixelNoise => "pixel_noise",
            Axis::Depth => "depth",
        }
    }

    pub fn parse(name: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|a| a.name() == name).ok_or_else(|| {
            let names: Vec<_> = Self::ALL.iter().map(|a| a.name()).collect();
            format!("unknown envelope axis {name:?}: one of {}", names.join(", "))
        })
    }

    /// The unit magnitudes are given in.
    pub fn unit(self) -> &'static str {
        match self {
            Axis::Latency => "periods",
            Axis::Focal | Axis::Depth => "%",
            Axis::PrincipalPoint | Axis::PixelNoise => "px",
            Axis::HandEye => "deg",
        }
    }

    /// The grid, from zero outwards; depth goes both ways (a radius told too small and too
    /// large). Noise is dense below a pixel: v2's settled pose (1 mm, 0.5°) already feels
    /// tenths of a pixel on point targets, where a ball shrugs off a pixel.
    pub fn grid(self) -> &'static [f64] {
        match self {
            Axis::Latency => &[0.0, 1.0, 2.0, 3.0, 4.0],
            Axis::Focal => &[0.0, 6.0, 12.0, 18.0, 24.0, 30.0],
            Axis::PrincipalPoint => &[0.0, 6.0, 12.0, 18.0, 24.0, 30.0],
            Axis::HandEye => &[0.0, 2.0, 4.0, 6.0, 8.0, 10.0],
            Axis::PixelNoise => &[0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 3.0],
            Axis::Depth => &[-50.0, -25.0, 0.0, 25.0, 50.0, 100.0],
        }
    }

    /// The base spec with this error at `magnitude` (a grid point) and every other as the base
    /// has it. At zero it is the base spec itself, hash and all.
    pub fn apply(self, base: &EnvSpec, magnitude: f64) -> Result<EnvSpec, SpecError> {
        if !self.grid().contains(&magnitude) {
            return Err(SpecError::Invalid(format!(
                "{magnitude} is not on the {} grid {:?} ({})",
                self.name(),
                self.grid(),
                self.unit()
            )));
        }
        let mut spec = base.clone();
        if magnitude == 0.0 {
            return Ok(spec);
        }
        let mut fixed = spec.fixed_errors.unwrap_or_default();
        let i = spec.camera.intrinsics;
        match self {
            Axis::Latency => fixed.command_latency = magnitude as usize,
            Axis::Focal => {
                spec.calibration_error = Some(Intrinsics {
                    px: magnitude / 100.0,
                    py: magnitude / 100.0,
                    u0: 0.0,
                    v0: 0.0,
                })
            }
            Axis::PrincipalPoint => {
                spec.calibration_error = Some(Intrinsics {
                    px: 0.0,
                    py: 0.0,
                    u0: magnitude / i.u0,
                    v0: magnitude / i.v0,
                })
            }
            Axis::HandEye => fixed.hand_eye = HAND_EYE_AXIS.map(|c| c * magnitude.to_radians()),
            Axis::PixelNoise => spec.pixel_noise = magnitude,
            Axis::Depth => fixed.depth = magnitude / 100.0,
        }
        if fixed != FixedErrors::default() {
            spec.fixed_errors = Some(fixed);
        }
        spec.validate()?;
        Ok(spec)
    }
}

/// The base id of a family (`<Target>-<Plant>`, at the newest version unless `-v<N>` says):
/// the ideal scenario an envelope varies.
pub fn base_id(family: &str) -> Result<String, String> {
    let newest = super::VERSIONS[super::VERSIONS.len() - 1];
    let id = match super::id_parts(family) {
        Some(_) => family.to_string(),
        None => format!("{family}-v{newest}"),
    };
    match super::id_parts(&id) {
        Some(p) if p.tier.is_none() => Ok(id),
        _ => Err(format!(
            "{family:?} is not a family: give <Target>-<Plant>[-v<N>], e.g. ThreePoints-FreeCamera (tiers have no envelope)"
        )),
    }
}

/// One point of an axis's grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Point {
    pub axis: Axis,
    /// In the axis's unit.
    pub magnitude: f64,
}

impl Point {
    /// `<axis>=<magnitude>`, as runs store it.
    pub fn name(&self) -> String {
        format!("{}={}", self.axis.name(), self.magnitude)
    }

    /// A point's name back, refused off the grid.
    pub fn parse(name: &str) -> Result<Self, String> {
        let (axis, m) = name
            .split_once('=')
            .ok_or_else(|| format!("an envelope point is <axis>=<magnitude>, not {name:?}"))?;
        let axis = Axis::parse(axis)?;
        let magnitude: f64 = m.parse().map_err(|_| format!("{m:?} is not a number"))?;
        if !axis.grid().contains(&magnitude) {
            return Err(format!(
                "{magnitude} is not on the {} grid {:?}",
                axis.name(),
                axis.grid()
            ));
        }
        Ok(Self { axis, magnitude })
    }

    /// Every point of `axes`, in order; zero once per axis.
    pub fn grid(axes: &[Axis]) -> Vec<Point> {
        axes.iter()
            .flat_map(|&axis| axis.grid().iter().map(move |&magnitude| Point { axis, magnitude }))
            .collect()
    }

    pub fn apply(&self, base: &EnvSpec) -> Result<EnvSpec, SpecError> {
        self.axis.apply(base, self.magnitude)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::make_spec;

    #[test]
    fn every_point_is_a_valid_spec_named_and_hashed_apart_and_zero_is_the_base() {
        let norm: f64 = HAND_EYE_AXIS.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-15, "{norm}");
        for id in ["ThreePoints-FreeCamera-v2", "Sphere-Arm-v2", "CCTarget-ArmDynamic-v2"] {
            let base = make_spec(id).unwrap();
            let mut hashes = std::collections::HashSet::new();
            for p in Point::grid(&Axis::ALL) {
                let spec = p.apply(&base).unwrap();
                assert_eq!(Point::parse(&p.name()).unwrap(), p);
                if p.magnitude == 0.0 {
                    assert_eq!(spec, base);
                } else {
                    assert!(hashes.insert(spec.hash()), "{id} {}", p.name());
                    assert_ne!(spec.hash(), base.hash());
                }
            }
            // 5 latencies, 7 noise levels and 6 points on each other axis; zero is the base on
            // every axis.
            assert_eq!(hashes.len(), 4 + 6 + 4 * 5);
        }
        let base = make_spec("ThreePoints-FreeCamera-v2").unwrap();
        let pp = Point::parse("principal_point=30").unwrap().apply(&base).unwrap();
        let believed = pp
            .camera
            .with_relative_errors(&pp.calibration_error.unwrap())
            .intrinsics;
        assert!((believed.u0 - 350.0).abs() < 1e-9 && (believed.v0 - 270.0).abs() < 1e-9);
        let he = Point::parse("hand_eye=10").unwrap().apply(&base).unwrap();
        let angle: f64 = he
            .fixed_errors
            .unwrap()
            .hand_eye
            .iter()
            .map(|c| c * c)
            .sum::<f64>()
            .sqrt();
        assert!((angle.to_degrees() - 10.0).abs() < 1e-12);
        for bad in ["latency=5", "focal=7", "depth", "wind=1", "depth=x"] {
            assert!(Point::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(base_id("Sphere-Arm").unwrap(), "Sphere-Arm-v2");
        assert_eq!(base_id("Sphere-Arm-v1").unwrap(), "Sphere-Arm-v1");
        for bad in ["Sphere-Arm-Wide", "Sphere-Arm-Wide-v2", "Cube-Arm", ""] {
            assert!(base_id(bad).is_err(), "{bad}");
        }
    }
}
