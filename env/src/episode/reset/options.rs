//! What a reset is given and what it works out: the options one episode may override, and the
//! prepared episode a vector env holds until every member's reset has worked.

use crate::episode::state::Episode;
use crate::geometry::PoseVector;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// What `reset` may override for one episode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ResetOptions {
    /// c*Tc: an explicit initial camera pose in the desired frame (instead of a draw); refused
    /// where the target is not fully in view from it.
    #[serde(default)]
    pub initial: Option<PoseVector>,
    /// An explicit initial joint configuration (arm envs only): one angle (rad) per joint,
    /// inside the joint limits.
    #[serde(default)]
    #[cfg_attr(feature = "schema", schema(min_items = 1, max_items = 12))]
    pub q: Option<Vec<f64>>,
    /// c*To for this episode.
    #[serde(default)]
    pub desired: Option<PoseVector>,
    /// Pixel noise (px) for this episode.
    #[serde(default)]
    #[cfg_attr(feature = "schema", schema(minimum = 0.0, maximum = 100.0))]
    pub pixel_noise: Option<f64>,
}

/// A reset worked out by `Env::prepare_reset`, for `Env::apply_reset`.
pub struct PreparedReset {
    pub(in crate::episode) rng: ChaCha8Rng,
    pub(in crate::episode) episode: Episode,
}
