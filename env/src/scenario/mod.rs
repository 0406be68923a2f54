//! What an env is, before anything steps: its spec and hash (`spec`, `hash`), the versioned ids
//! and tiers (`registry`), the reward (`reward`), v2's settled success (`settle`), the robustness
//! envelopes' axes (`envelope`), the observation space's bounds (`bounds`) and the papers' cases
//! as config files (`config`).
//!
//! Must not depend on `episode`, `control` or `vector`: a scenario is data, and stepping it is
//! the layer above.

mod bounds;
mod config;
mod envelope;
mod hash;
mod registry;
mod reward;
mod settle;
mod spec;

pub(crate) use bounds::{observation_bounds, ranges};
pub use config::{ConfigError, ServoConfig};
pub use envelope::{Axis, ENVELOPE_VERSION, KEPT, Point, base_id};
pub use hash::Fnv1a;
pub(crate) use hash::hex;
pub use registry::{IdParts, VERSIONS, env_ids, family_of, id_parts, make_spec, make_spec_with};
pub(crate) use reward::describe as describe_reward;
pub use reward::{StepOutcome, reward};
pub use settle::{SettleSpec, fixes_orientation};
pub use spec::{
    ActionSpec, DepthInfo, EnvSpec, FixedErrors, InitialPoses, JointStarts, MAX_LATENCY, MAX_PIXEL_NOISE, NearBoundary,
    OutOfBounds, Perturbations, PlantSpec, RewardSpec, Rotations, SpecError,
};
