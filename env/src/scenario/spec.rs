//! An env spec: everything that defines a versioned scenario, and its hash.
//!
//! A spec is data (JSON in and out). Any change to what it builds — dynamics, reward,
//! observation, limits, termination — is a new version of the env id (`registry`); the hash of
//! the spec's canonical JSON goes into every result so that runs of different specs never mix.

use super::hash::Fnv1a;
use super::settle::SettleSpec;
use crate::camera::{Camera, Intrinsics};
use crate::features::FeatureSet;
use crate::geometry::PoseVector;
use crate::object::TargetSpec;
use crate::plant::ArmConfig;
use crate::plant::arm::{UR5E_URDF, UrdfSource};
use serde::{Deserialize, Serialize};

/// What moves the camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlantSpec {
    /// The camera is the robot, wTc <- wTc exp(v dt).
    FreeCamera {
        #[serde(default = "period")]
        dt: f64,
    },
    /// The arm, with the camera on its flange.
    Arm(Box<ArmConfig>),
}

fn period() -> f64 {
    0.04
}

/// `PlantSpec`'s schema, written out because the derived one composes the arm's variant as
/// `allOf` of `ArmConfig` and its tag, which `ArmConfig`'s closed property list then refuses:
/// here the tag joins the arm's properties in one closed object.
#[cfg(feature = "schema")]
impl utoipa::PartialSchema for PlantSpec {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use crate::plant::ArmConfig;
        use utoipa::openapi::RefOr;
        use utoipa::openapi::schema::{
            AdditionalProperties, KnownFormat, ObjectBuilder, OneOfBuilder, Schema, SchemaFormat, Type,
        };
        let kind = |k: &str| ObjectBuilder::new().schema_type(Type::String).enum_values(Some([k]));
        let free = ObjectBuilder::new()
            .description(Some("The camera is the robot, wTc <- wTc exp(v dt)."))
            .property("kind", kind("free_camera"))
            .required("kind")
            .property(
                "dt",
                ObjectBuilder::new()
                    .schema_type(Type::Number)
                    .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double))),
            )
            .additional_properties(Some(AdditionalProperties::FreeForm(false)));
        let RefOr::T(Schema::Object(mut arm)) = ArmConfig::schema() else {
            unreachable!("a struct's schema is an object")
        };
        arm.properties.insert("kind".into(), kind("arm").into());
        arm.required.push("kind".into());
        arm.description = Some("The arm, with the camera on its flange.".into());
        OneOfBuilder::new()
            .description(Some("What moves the camera."))
            .item(free)
            .item(arm)
            .into()
    }
}

#[cfg(feature = "schema")]
impl utoipa::ToSchema for PlantSpec {
    fn schemas(schemas: &mut Vec<(String, utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>)>) {
        use utoipa::ToSchema;
        <crate::plant::ArmConfig as ToSchema>::schemas(schemas);
    }
}

/// What an action is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ActionSpec {
    /// (v, w) of the camera in the camera frame, bounded per axis (m/s, rad/s).
    #[default]
    CameraTwist,
    /// Joint velocities (rad/s), bounded by the joints' velocity limits (arm only).
    JointVelocities,
}

/// The seeded distribution of initial poses: c*Tc = (t, theta-u) with t uniform in
/// [-translation, translation] per axis and a rotation of angle at most `rotation`, about a
/// uniformly random axis by an angle uniform in [0, rotation] (`axis_angle`), uniform over the
/// rotations of that angle at most (`uniform`: with `rotation` = pi, any orientation), or about
/// the optical axis by an angle uniform in [-rotation, rotation] (`optical_axis`). Draws
/// where the target is not fully visible at least `margin` pixels inside the image border, or
/// (arm) the pose is out of reach, outside the joint limits or in contact, are rejected and
/// redrawn; so are, where asked, draws off the visibility boundary (`near_boundary`) and draws
/// from which the privileged reference does not reach the desired pose (`certified`). An arm
/// may draw its joints instead of the camera pose (`joints`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct InitialPoses {
    /// m, per axis of the desired camera frame.
    pub translation: [f64; 3],
    /// rad.
    pub rotation: f64,
    /// px.
    #[serde(default = "margin")]
    pub margin: f64,
    #[serde(default, skip_serializing_if = "Rotations::is_axis_angle")]
    pub orientation: Rotations,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub near_boundary: Option<NearBoundary>,
    /// Keep a drawn start only if ground-truth PBVS (the true pose, on the same plant and
    /// limits, the target kept in view) reaches the desired pose from it: a failure from a
    /// certified start is the controller's, never the task's.
    #[serde(default, skip_serializing_if = "is_false")]
    pub certified: bool,
    /// Arm only: draw the joint angles, not c*Tc (`translation` and `rotation` then go unused).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<JointStarts>,
}

/// Starts drawn in joint space: each joint uniform within `spread` of its home angle, clipped to
/// its limits; a share of them with a joint near one of its limits. It reaches configurations
/// that a camera pose solved by IK from home does not (IK keeps to the branch nearest home).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct JointStarts {
    /// rad, one per joint.
    pub spread: Vec<f64>,
    /// The share of starts with a joint within `near_limit` of one of its limits, in [0, 1].
    pub near_limit_share: f64,
    /// rad.
    pub near_limit: f64,
}

impl InitialPoses {
    /// v1's distribution: a box of translations, rotations about a random axis, no other
    /// rejection than visibility and the arm's.
    pub fn boxed(translation: [f64; 3], rotation: f64, margin: f64) -> Self {
        Self {
            translation,
            rotation,
            margin,
            orientation: Rotations::AxisAngle,
            near_boundary: None,
            certified: false,
            joints: None,
        }
    }
}

/// How the rotation of a start is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Rotations {
    /// A uniformly random axis, an angle uniform in [0, rotation] (v1).
    #[default]
    AxisAngle,
    /// Uniform over the rotations of angle at most `rotation` (Haar measure, rejected above).
    Uniform,
    /// About the optical axis only, by an angle uniform in [-rotation, rotation].
    OpticalAxis,
}

impl Rotations {
    fn is_axis_angle(&self) -> bool {
        *self == Rotations::AxisAngle
    }
}

/// A share of starts drawn near the visibility boundary: each such start sees the target inside
/// the `margin` border but not inside a border `within` pixels wider.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct NearBoundary {
    /// The share of starts, in [0, 1].
    pub share: f64,
    /// px.
    pub within: f64,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn margin() -> f64 {
    20.0
}

/// The depths the controllers are given with each observation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum DepthInfo {
    /// The true depth of every point at the current pose (the papers' simulations).
    #[default]
    True,
    /// The depths at the desired pose, constant over the episode.
    Desired,
}

/// The errors of a real servo loop that the papers' ideal simulations leave out, drawn per
/// episode from the episode's seed: a miscalibrated camera and a misestimated sphere radius
/// (T-RO 2009 §IV and §VI-A2/3, where the laws are shown to tolerate them), and the latency of
/// image processing and of the command's transmission. Latency is what makes a gain costly: with
/// the image late, a gain high enough to converge in a few steps overshoots and oscillates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Perturbations {
    /// Bounds of the relative intrinsic errors: each of p^_x, p^_y, u^_0, v^_0 is off by a
    /// relative error drawn uniform in [-b, b] (the papers try 20% to 57%).
    pub calibration: Intrinsics,
    /// R^/R is drawn log-uniform in [1/radius, radius] (spheres; the papers try 0.1 to 10).
    pub radius: f64,
    /// The image reaches the controller this many periods late, drawn uniform in [min, max].
    pub image_latency: [usize; 2],
    /// A command is applied this many periods after it is sent (zero before the first arrives).
    pub command_latency: usize,
}

/// The most periods of latency a spec may ask for.
pub const MAX_LATENCY: usize = 25;

/// Errors of a real loop that stay the same in every episode, each by a stated amount: what a
/// robustness envelope varies one at a time (`envelope`), beside `calibration_error` and
/// `pixel_noise`. Nothing here is drawn, so a seed starts the same episode whatever they are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct FixedErrors {
    /// A command is applied this many periods after it is sent, beyond `perturbations`'.
    #[serde(default)]
    pub command_latency: usize,
    /// theta-u (rad) of the rotation R from the camera frame the controller commands in to the
    /// true one, as a wrong hand-eye calibration gives: a camera twist (v, w) moves the camera
    /// by (R v, R w).
    #[serde(default)]
    pub hand_eye: [f64; 3],
    /// The relative error of every depth and sphere radius the controller is given:
    /// Z^ = (1 + depth) Z and R^ = (1 + depth) R.
    #[serde(default)]
    pub depth: f64,
}

/// The policy for actions outside their bounds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum OutOfBounds {
    #[default]
    Clip,
    Reject,
}

/// The reward, versioned with the spec (see `reward.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RewardSpec {
    /// r = -||e|| each step; a failure that ends the episode costs the steps it leaves, at 1 each.
    NegativeErrorV1,
    /// v1's, plus 1 for each step in the settle tolerance, and the steps a success leaves
    /// counted as held (see `reward.rs`).
    SettleV2,
}

/// A scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// `<Target>-<Plant>-v<N>`.
    pub id: String,
    pub target: TargetSpec,
    pub plant: PlantSpec,
    /// The true camera (the papers' 600/600/320/240 perspective camera, 640 x 480, by default;
    /// fish-eye and paracatadioptric through xi of the unified model).
    #[serde(default)]
    pub camera: Camera,
    /// Relative errors on the intrinsics the controllers' view is read with.
    #[serde(default)]
    pub calibration_error: Option<Intrinsics>,
    /// Standard deviation of Gaussian noise on measured pixel coordinates (px).
    #[serde(default)]
    pub pixel_noise: f64,
    /// The feature set observed (and scored).
    pub feature: FeatureSet,
    /// c*To: the target in the desired camera frame.
    pub desired: PoseVector,
    pub initial: InitialPoses,
    #[serde(default)]
    pub depths: DepthInfo,
    /// What a real loop adds to the ideal one, drawn per episode (none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perturbations: Option<Perturbations>,
    /// What a real loop gets wrong by a fixed amount (none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed_errors: Option<FixedErrors>,
    #[serde(default)]
    pub action: ActionSpec,
    /// Bounds of a camera-twist action per axis: (m/s, rad/s).
    #[serde(default = "twist_bounds")]
    pub twist_bounds: [f64; 2],
    /// What an action outside its bounds gets: clipped (and flagged in info), or refused.
    #[serde(default)]
    pub out_of_bounds: OutOfBounds,
    /// v1's success: ||e||^2 below this. Not read where `settle` is given.
    pub threshold: f64,
    /// v2's success: the true pose within a tolerance of the desired pose for a dwell (absent
    /// at v1, whose specs and hashes it leaves as they were).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle: Option<SettleSpec>,
    /// Steps before the episode is truncated.
    pub max_steps: usize,
    /// The episode ends as `singular` when cond(J) of the arm exceeds this.
    #[serde(default = "max_cond")]
    pub max_cond_j: f64,
    /// The episode ends as `target_lost` when the target is farther than this from the camera
    /// (m). It bounds the depth-like components of the observation space.
    #[serde(default = "max_range")]
    pub max_range: f64,
    pub reward: RewardSpec,
}

impl EnvSpec {
    /// Every top-level field but `id`: the names a `config` may replace (`with_overrides`), which
    /// the server's schema lists so that a config naming anything else is refused by the schema too.
    pub const OVERRIDABLE: &'static [&'static str] = &[
        "target",
        "plant",
        "camera",
        "calibration_error",
        "pixel_noise",
        "feature",
        "desired",
        "initial",
        "depths",
        "perturbations",
        "fixed_errors",
        "action",
        "twist_bounds",
        "out_of_bounds",
        "threshold",
        "settle",
        "max_steps",
        "max_cond_j",
        "max_range",
        "reward",
    ];
}

fn twist_bounds() -> [f64; 2] {
    [1.0, std::f64::consts::FRAC_PI_2]
}
fn max_cond() -> f64 {
    1e4
}
fn max_range() -> f64 {
    2.0
}

/// Why a spec cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("unknown env id {0:?} (see `servoarena envs`)")]
    UnknownId(String),
    #[error("invalid env spec: {0}")]
    Invalid(String),
    #[error("invalid env spec: {0}")]
    Parse(#[from] serde_json::Error),
}

/// The largest pixel noise (std, px): already far past any image's size, and small enough that
/// squaring it stays finite (past about 1e154 px it overflows and the observation is NaN).
pub const MAX_PIXEL_NOISE: f64 = 100.0;

impl EnvSpec {
    pub fn from_json(text: &str) -> Result<Self, SpecError> {
        let s: Self = serde_json::from_str(text)?;
        s.validate()?;
        Ok(s)
    }

    pub fn validate(&self) -> Result<(), SpecError> {
        let bad = |m: &str| Err(SpecError::Invalid(m.to_string()));
        self.target.validate().map_err(SpecError::Invalid)?;
        self.camera.validate().map_err(SpecError::Invalid)?;
        if let Some(e) = &self.calibration_error {
            let believed = self.camera.with_relative_errors(e);
            believed
                .validate()
                .map_err(|e| SpecError::Invalid(format!("calibration_error: {e}")))?;
        }
        if !(0.0..=MAX_PIXEL_NOISE).contains(&self.pixel_noise) {
            return bad("pixel_noise must be in [0, 100] px");
        }
        if let Some(p) = &self.perturbations {
            let c = &p.calibration;
            // Below -100% a focal length or principal point changes sign: the laws then diverge
            // (T-RO 2009 §VI-A3), which no start can certify against.
            if ![c.px, c.py, c.u0, c.v0].iter().all(|b| (0.0..0.9).contains(b)) {
                return bad("perturbations.calibration bounds must be in [0, 0.9)");
            }
            if self.calibration_error.is_some() && [c.px, c.py, c.u0, c.v0].iter().any(|b| *b > 0.0) {
                return bad("give calibration_error or perturbations.calibration, not both");
            }
            if !(1.0..=100.0).contains(&p.radius) {
                return bad("perturbations.radius must be in [1, 100]");
            }
            let [lo, hi] = p.image_latency;
            if lo > hi || hi > MAX_LATENCY || p.command_latency > MAX_LATENCY {
                return bad("perturbations' latencies must be min <= max <= 25 periods");
            }
        }
        if let Some(f) = &self.fixed_errors {
            let drawn = self.perturbations.map_or(0, |p| p.command_latency);
            if drawn + f.command_latency > MAX_LATENCY {
                return bad(
                    "the command latencies of perturbations and fixed_errors must add up to 25 periods at most",
                );
            }
            let angle = f.hand_eye.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(0.0..=std::f64::consts::FRAC_PI_2).contains(&angle) {
                return bad("fixed_errors.hand_eye must be a rotation of at most pi/2");
            }
            if angle > 0.0 && self.action == ActionSpec::JointVelocities {
                return bad("fixed_errors.hand_eye rotates camera twists: it needs the camera_twist action");
            }
            // At -100% a depth or radius vanishes.
            if !(-0.9..=10.0).contains(&f.depth) {
                return bad("fixed_errors.depth must be in [-0.9, 10]");
            }
        }
        if !(self.threshold > 0.0 && self.threshold.is_finite()) {
            return bad("threshold must be positive");
        }
        if self.max_steps == 0 || self.max_steps > 1_000_000 {
            return bad("max_steps must be in 1..=1000000");
        }
        if let Some(s) = &self.settle {
            s.validate(self.dt(), self.max_steps).map_err(SpecError::Invalid)?;
        }
        // The settle reward pays for the tolerance, which only `settle` defines.
        if (self.reward == RewardSpec::SettleV2) != self.settle.is_some() {
            return bad("the settle_v2 reward goes with a settle criterion, and a settle criterion with it");
        }
        if !(self.max_range > 0.0 && self.max_range.is_finite()) {
            return bad("max_range must be positive");
        }
        if self.desired.t.iter().map(|t| t * t).sum::<f64>().sqrt() > self.max_range {
            return bad("the desired pose is farther from the target than max_range");
        }
        if !self.twist_bounds.iter().all(|b| *b > 0.0 && b.is_finite()) {
            return bad("twist_bounds must be positive");
        }
        let i = &self.initial;
        // A start beyond max_range could never keep the target in range; the bound also keeps
        // the draw's range finite (a box of 1e308 m overflowed).
        if !(i.translation.iter().all(|t| (0.0..=self.max_range).contains(t))
            && (0.0..=std::f64::consts::PI).contains(&i.rotation))
        {
            return bad("initial.translation must be in [0, max_range] and initial.rotation in [0, pi]");
        }
        // A margin that leaves no image inside it would reject every draw.
        let half = self.camera.width.min(self.camera.height) / 2.0;
        if !(0.0..half).contains(&i.margin) {
            return bad("initial.margin must be in [0, half the image's smaller side) px");
        }
        if let Some(n) = &i.near_boundary
            && !((0.0..=1.0).contains(&n.share) && n.within > 0.0 && i.margin + n.within < half)
        {
            return bad("initial.near_boundary needs a share in [0, 1] and 0 < within < half the image - margin px");
        }
        if let Some(j) = &i.joints {
            let two_pi = std::f64::consts::TAU;
            if !matches!(self.plant, PlantSpec::Arm(_)) {
                return bad("initial.joints applies to an arm");
            }
            if !(j.spread.iter().all(|s| (0.0..=two_pi).contains(s))
                && (0.0..=1.0).contains(&j.near_limit_share)
                && j.near_limit > 0.0
                && j.near_limit <= two_pi)
            {
                return bad("initial.joints needs spreads in [0, 2 pi], a share in [0, 1] and 0 < near_limit <= 2 pi");
            }
        }
        if let PlantSpec::FreeCamera { dt } = self.plant {
            if !(dt > 0.0 && dt <= 1.0) {
                return bad("dt must be in (0, 1] s");
            }
            if self.action == ActionSpec::JointVelocities {
                return bad("a free camera takes camera twists, not joint velocities");
            }
        }
        Ok(())
    }

    /// This spec with top-level fields replaced (`{"pixel_noise": 0.5}`): the HTTP sessions' and
    /// the Python envs' `config`. The id cannot change; the result is validated.
    pub fn with_overrides(self, patch: serde_json::Map<String, serde_json::Value>) -> Result<Self, SpecError> {
        if patch.contains_key("id") {
            return Err(SpecError::Invalid("config cannot change the env id".into()));
        }
        let mut value = serde_json::to_value(&self)?;
        for (k, v) in patch {
            value[&k] = v;
        }
        let spec: Self = serde_json::from_value(value)?;
        spec.validate()?;
        Ok(spec)
    }

    /// The control period (s).
    pub fn dt(&self) -> f64 {
        match &self.plant {
            PlantSpec::FreeCamera { dt } => *dt,
            PlantSpec::Arm(a) => a.control_period,
        }
    }

    /// FNV-1a (64 bit) of the canonical JSON and, for the built-in arm, of its URDF (which the
    /// JSON names but does not contain).
    pub fn hash(&self) -> u64 {
        let mut h = Fnv1a::default();
        h.write(serde_json::to_string(self).expect("a spec serialises").as_bytes());
        if let PlantSpec::Arm(a) = &self.plant
            && a.urdf == UrdfSource::Ur5e
        {
            h.write(UR5E_URDF.as_bytes());
        }
        h.0
    }
}

#[cfg(test)]
mod tests {
    use super::EnvSpec;
    use crate::scenario::make_spec;
    use std::collections::BTreeSet;

    #[test]
    fn overridable_names_every_field_but_the_id() {
        // A v2 tier with perturbations and fixed errors serialises every field (`perturbations`,
        // `fixed_errors` and `settle` are skipped when none).
        let mut spec = make_spec("ThreePoints-FreeCamera-Perturbed-v2").unwrap();
        spec.fixed_errors = Some(super::FixedErrors {
            depth: 0.1,
            ..Default::default()
        });
        assert!(spec.perturbations.is_some() && spec.settle.is_some());
        let serde_json::Value::Object(fields) = serde_json::to_value(&spec).unwrap() else {
            panic!()
        };
        let mut names: BTreeSet<&str> = fields.keys().map(String::as_str).collect();
        assert!(names.remove("id"));
        assert_eq!(names, EnvSpec::OVERRIDABLE.iter().copied().collect());
        // ... and each may be replaced by its own value.
        for name in EnvSpec::OVERRIDABLE {
            let patch = serde_json::Map::from_iter([(name.to_string(), fields[*name].clone())]);
            assert_eq!(spec.clone().with_overrides(patch).unwrap(), spec, "{name}");
        }
    }
}
