//! The rewards, by version. A new reward is a new variant and a new env version; old ones stay.

use super::spec::RewardSpec;

/// The reward of one step.
///
/// `negative_error_v1`: r = -||e|| (e = s - s*, the spec's feature, after the step), so that the
/// return is minus the summed error: dense, zero at the goal, and the same scale for every
/// controller. A failure that ends the episode (collision, target lost, singular) instead costs
/// the steps it leaves unplayed, each at the last error or 1, whichever is larger:
/// r = -(max_steps - k) max(||e||, 1). Ending an episode by failing never pays more than staying
/// where it is.
pub fn reward(spec: RewardSpec, e_norm: f64, failed: bool, steps_left: usize) -> f64 {
    match spec {
        RewardSpec::NegativeErrorV1 => {
            if failed {
                -(steps_left.max(1) as f64) * e_norm.max(1.0)
            } else {
                -e_norm
            }
        }
    }
}
