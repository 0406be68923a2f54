//! The versioned env ids, `<Target>-<Plant>-v<N>` for the base scenarios and
//! `<Target>-<Plant>-<Tier>-v<N>` for the tiers, and the spec each one builds.
//!
//! v1, all targets: the papers' camera (600 px focal lengths, (320, 240), 640 x 480), the desired
//! image at 0.5 m from the target as in the papers' set-ups scaled to an arm's workspace, initial
//! poses within +-5 cm (x, y), +-10 cm (z) and 20 degrees of the desired one with the target
//! at least 20 px inside the image, ||e||^2 < 1e-4 for
//! success, 20 s before truncation (500 steps of 0.04 s; the dynamic arm is servoed at 50 Hz,
//! 1000 steps of 0.02 s, each one 20 ms Rapier step), reward `negative_error_v1`.

use super::settle::SettleSpec;
use super::spec::{
    ActionSpec, DepthInfo, EnvSpec, InitialPoses, JointStarts, NearBoundary, OutOfBounds, Perturbations, PlantSpec,
    RewardSpec, Rotations, SpecError,
};
use crate::camera::{Camera, Intrinsics};
use crate::features::{FeatureSet, Marks, Orientation};
use crate::geometry::PoseVector;
use crate::object::TargetSpec;
use crate::plant::arm::UR5E_HOME;
use crate::plant::{ArmConfig, Dynamics};

const TARGETS: [&str; 5] = ["ThreePoints", "FourPoints", "Sphere", "CCTarget", "SpecialSphere"];
const PLANTS: [&str; 3] = ["FreeCamera", "Arm", "ArmDynamic"];

/// A tier beside v1's base scenarios, and the targets and plants it is registered for.
struct Tier {
    name: &'static str,
    targets: &'static [&'static str],
    plants: &'static [&'static str],
}

/// The roll family is for point targets: a sphere's image does not change under a roll, and the
/// marks of CCTarget and SpecialSphere turn with the ball's centre kept in place. The joints
/// tiers (ideal and real loop, as Wide and Perturbed) and the wrist tier are for the kinematic
/// arm and the point targets: their starts turn the camera's last joint far, which a ball's
/// image does not see, and the limits and singularities they test are kinematic.
const TIERS: [Tier; 6] = [
    Tier {
        name: "Wide",
        targets: &TARGETS,
        plants: &["FreeCamera"],
    },
    Tier {
        name: "Roll",
        targets: &["ThreePoints", "FourPoints"],
        plants: &["FreeCamera"],
    },
    Tier {
        name: "Perturbed",
        targets: &TARGETS,
        plants: &["FreeCamera"],
    },
    Tier {
        name: "Joints",
        targets: &["ThreePoints", "FourPoints"],
        plants: &["Arm"],
    },
    Tier {
        name: "JointsPerturbed",
        targets: &["ThreePoints", "FourPoints"],
        plants: &["Arm"],
    },
    Tier {
        name: "Wrist",
        targets: &["ThreePoints", "FourPoints"],
        plants: &["Arm"],
    },
];

/// The versions every scenario is registered at: v1, success at the first step with ||e||^2
/// below a threshold (frozen: the papers' reproduction); v2, success when the camera has settled
/// at the desired pose (`settle`).
pub const VERSIONS: [u32; 2] = [1, 2];

/// Every registered env id, in a fixed order: for each version, the base scenarios, then each
/// tier's.
pub fn env_ids() -> Vec<String> {
    VERSIONS
        .iter()
        .flat_map(|v| {
            let base = TARGETS
                .iter()
                .flat_map(move |t| PLANTS.iter().map(move |p| format!("{t}-{p}-v{v}")));
            let tiers = TIERS.iter().flat_map(move |tier| {
                tier.targets
                    .iter()
                    .flat_map(move |t| tier.plants.iter().map(move |p| format!("{t}-{p}-{}-v{v}", tier.name)))
            });
            base.chain(tiers)
        })
        .collect()
}

/// A registered id taken apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IdParts<'a> {
    pub target: &'a str,
    pub plant: &'a str,
    /// None for the base scenario.
    pub tier: Option<&'a str>,
    pub version: u32,
}

/// The parts of a registered id: what every reader of an id (the board's families, the Python
/// package's hyperparameters) takes it apart by.
pub fn id_parts(id: &str) -> Option<IdParts<'_>> {
    let registered = |target: &str, plant: &str| TARGETS.contains(&target) && PLANTS.contains(&plant);
    let (rest, version) = id.rsplit_once("-v")?;
    let version: u32 = version
        .parse()
        .ok()
        .filter(|v| VERSIONS.contains(v) && version == v.to_string())?;
    let (target, plant, tier) = match rest.split('-').collect::<Vec<_>>()[..] {
        [target, plant] if registered(target, plant) => (target, plant, None),
        [target, plant, tier]
            if TIERS
                .iter()
                .any(|t| t.name == tier && t.targets.contains(&target) && t.plants.contains(&plant)) =>
        {
            (target, plant, Some(tier))
        }
        _ => return None,
    };
    Some(IdParts {
        target,
        plant,
        tier,
        version,
    })
}

/// The family and tier (`base` for the base scenario, else the tier's name) of a registered id.
/// A family is `<Target>-<Plant>` at v1 and `<Target>-<Plant>-v<N>` after it: its tiers are
/// ranked together, and runs judged by different criteria never are.
pub fn family_of(id: &str) -> Option<(String, String)> {
    let p = id_parts(id)?;
    let family = match p.version {
        1 => format!("{}-{}", p.target, p.plant),
        v => format!("{}-{}-v{v}", p.target, p.plant),
    };
    Some((family, p.tier.unwrap_or("base").to_string()))
}

/// The spec of a registered env id with the top-level fields of `config` replaced (the HTTP
/// sessions' and the Python envs' `config`; see `EnvSpec::with_overrides`).
pub fn make_spec_with(
    id: &str,
    config: Option<serde_json::Map<String, serde_json::Value>>,
) -> Result<EnvSpec, SpecError> {
    let spec = make_spec(id)?;
    match config {
        None => Ok(spec),
        Some(patch) => spec.with_overrides(patch),
    }
}

/// The spec of a registered env id.
pub fn make_spec(id: &str) -> Result<EnvSpec, SpecError> {
    let unknown = || SpecError::UnknownId(id.to_string());
    let IdParts {
        target,
        plant,
        tier,
        version,
    } = id_parts(id).ok_or_else(unknown)?;
    let (target_spec, feature, depth) = match target {
        // The T-RO 2011 triangle scaled by 1/5: r = 0.1 m, points 0.5 m from the desired camera.
        "ThreePoints" => (
            TargetSpec::ThreePoints { r: 0.1, z: None },
            FeatureSet::SSp {
                orientation: Orientation::Xi,
            },
            0.47,
        ),
        "FourPoints" => (TargetSpec::FourPoints { side: 0.1 }, FeatureSet::SPp { n: None }, 0.5),
        "Sphere" => (TargetSpec::Sphere { radius: 0.05 }, FeatureSet::S, 0.5),
        "CCTarget" => (
            TargetSpec::CcTarget {
                radius: 0.05,
                mark: None,
            },
            FeatureSet::SCc,
            0.5,
        ),
        "SpecialSphere" => (
            TargetSpec::SpecialSphere {
                radius: 0.05,
                angle: None,
            },
            FeatureSet::SN { marks: Marks::Surface },
            0.5,
        ),
        _ => return Err(unknown()),
    };
    let plant = match plant {
        "FreeCamera" => PlantSpec::FreeCamera { dt: 0.04 },
        "Arm" if tier == Some("Wrist") => PlantSpec::Arm(Box::new(ArmConfig {
            home: Some(wrist_home()),
            ..ArmConfig::default()
        })),
        "Arm" => PlantSpec::Arm(Box::default()),
        "ArmDynamic" => PlantSpec::Arm(Box::new(ArmConfig {
            dynamics: Dynamics::Dynamic,
            control_period: 0.02,
            ..ArmConfig::default()
        })),
        _ => return Err(unknown()),
    };
    let plant_dt = match &plant {
        PlantSpec::FreeCamera { dt } => *dt,
        PlantSpec::Arm(a) => a.control_period,
    };
    let initial = match tier {
        None => InitialPoses::boxed([0.05, 0.05, 0.1], 20f64.to_radians(), 20.0),
        Some("Wide" | "Perturbed") => wide(),
        Some("Joints" | "JointsPerturbed") => joints(),
        Some("Wrist") => wrist(),
        Some(_) => roll(),
    };
    let real_loop = matches!(tier, Some("Perturbed" | "JointsPerturbed"));
    Ok(EnvSpec {
        id: id.to_string(),
        target: target_spec,
        plant,
        camera: Camera::default(),
        calibration_error: None,
        pixel_noise: if real_loop { 0.5 } else { 0.0 },
        feature,
        desired: PoseVector {
            t: [0.0, 0.0, depth],
            tu: [0.0; 3],
        },
        initial,
        depths: if real_loop { DepthInfo::Desired } else { DepthInfo::True },
        perturbations: real_loop.then(perturbed),
        fixed_errors: None,
        action: ActionSpec::CameraTwist,
        twist_bounds: [1.0, std::f64::consts::FRAC_PI_2],
        out_of_bounds: OutOfBounds::Clip,
        threshold: 1e-4,
        settle: (version >= 2).then_some(SettleSpec::V2),
        max_steps: (20.0 / plant_dt).round() as usize,
        max_cond_j: 1e4,
        max_range: 2.0,
        reward: if version >= 2 {
            RewardSpec::SettleV2
        } else {
            RewardSpec::NegativeErrorV1
        },
    })
}

/// The wide tier's starts: the camera anywhere in a 0.6 m cube about the desired pose, turned
/// any way (uniform over SO(3)) as long as the target is fully in view 20 px inside the border;
/// one start in five sees it within 40 px of that border; every start certified solvable by
/// ground-truth PBVS. Uniform rotations and positions kept where the target is visible are the
/// uniform distribution over the visible region.
fn wide() -> InitialPoses {
    InitialPoses {
        orientation: Rotations::Uniform,
        near_boundary: Some(NearBoundary {
            share: 0.2,
            within: 40.0,
        }),
        certified: true,
        ..InitialPoses::boxed([0.3; 3], std::f64::consts::PI, 20.0)
    }
}

/// The perturbed tiers' loop (with the wide or the joints tier's starts): 0.5 px of pixel
/// noise, depths known only at the desired pose (T-RO 2011 eq. (25)'s P^_z = P*_z), each
/// intrinsic off by up to 25% (T-RO 2009 §VI-A3 tries 20% to 57%), R^ within a factor 2 of R
/// (§VI-A2 tries 0.1 to 10), the image one or two periods late and the command one period late.
fn perturbed() -> Perturbations {
    Perturbations {
        calibration: Intrinsics {
            px: 0.25,
            py: 0.25,
            u0: 0.25,
            v0: 0.25,
        },
        radius: 2.0,
        image_latency: [1, 2],
        command_latency: 1,
    }
}

/// The roll family's starts: the desired position, turned about the optical axis by up to pi
/// either way (T-RO 2011 §IV-A: the classical point features retreat the camera as the angle
/// nears pi; s_sp turns in place). Certified by ground-truth PBVS, which turns in place too.
fn roll() -> InitialPoses {
    InitialPoses {
        orientation: Rotations::OpticalAxis,
        certified: true,
        ..InitialPoses::boxed([0.0; 3], std::f64::consts::PI, 20.0)
    }
}

/// The joints tier's starts (the built-in UR5e): each joint uniform about home, within 30 degrees
/// for the base, shoulder and elbow, 45 and 80 for the first two wrist joints and over the whole
/// range for the last, so that the roll back to the desired view may run into its limit; three
/// starts in ten with a joint within 20 degrees of a limit.
fn joints() -> InitialPoses {
    drawn_joints([30.0, 30.0, 30.0, 45.0, 80.0, 180.0], 0.3)
}

/// The wrist tier's home: UR5e's with the second wrist joint at -10 degrees, 10 degrees from the
/// wrist singularity (q5 = 0), so that the camera looks 10 degrees below the horizon at a target
/// 0.5 m away. Looking down, as from the usual home, a camera that sees the target is never
/// near that singularity: there the optical axis is horizontal.
fn wrist_home() -> Vec<f64> {
    let mut q = UR5E_HOME.to_vec();
    q[4] = (-10f64).to_radians();
    q
}

/// The wrist tier's starts: each joint uniform about that home, within 20 degrees for the base,
/// shoulder and elbow, 45 for the wrist's first two joints and 90 for the last, so that the
/// second wrist joint starts on either side of the singularity.
fn wrist() -> InitialPoses {
    drawn_joints([20.0, 20.0, 20.0, 45.0, 45.0, 90.0], 0.0)
}

/// Joints drawn within `spread` degrees of home, a share `near` of the starts with a joint within
/// 20 degrees of a limit, the target in view 20 px inside the border, every start certified by
/// ground-truth PBVS on the same arm, limits and obstacles.
fn drawn_joints(spread: [f64; 6], near: f64) -> InitialPoses {
    InitialPoses {
        certified: true,
        joints: Some(JointStarts {
            spread: spread.map(f64::to_radians).to_vec(),
            near_limit_share: near,
            near_limit: 20f64.to_radians(),
        }),
        ..InitialPoses::boxed([0.0; 3], 0.0, 20.0)
    }
}

#[cfg(test)]
mod tests {
    use super::{PLANTS, TARGETS, TIERS, env_ids, family_of};

    #[test]
    fn the_registered_ids_are_exactly_the_ids_with_a_family() {
        let ids = env_ids();
        // Every target, plant and tier combined, registered or not, and a few that are no id.
        let mut candidates: Vec<String> = [
            "Nope-FreeCamera-v1",
            "ThreePoints-FreeCamera-v3",
            "ThreePoints-FreeCamera-v02",
        ]
        .map(String::from)
        .to_vec();
        for v in 1..=3 {
            for t in TARGETS {
                for p in PLANTS {
                    candidates.push(format!("{t}-{p}-v{v}"));
                    candidates.extend(TIERS.iter().map(|tier| format!("{t}-{p}-{}-v{v}", tier.name)));
                }
            }
        }
        for id in &candidates {
            assert_eq!(family_of(id).is_some(), ids.contains(id), "{id}");
        }
        assert_eq!(
            family_of("Sphere-FreeCamera-Wide-v1"),
            Some(("Sphere-FreeCamera".to_string(), "Wide".to_string()))
        );
        assert_eq!(
            family_of("Sphere-Arm-v1"),
            Some(("Sphere-Arm".to_string(), "base".to_string()))
        );
        // A v2 family is its own: runs judged by other criteria are not ranked with v1's.
        assert_eq!(
            family_of("Sphere-Arm-Wide-v2"),
            None,
            "no such tier: Wide is the free camera's"
        );
        assert_eq!(
            family_of("ThreePoints-Arm-Joints-v2"),
            Some(("ThreePoints-Arm-v2".to_string(), "Joints".to_string()))
        );
        assert_eq!(ids.len(), 2 * ids.iter().filter(|id| id.ends_with("-v1")).count());
    }
}
