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

/// A reward's formula and why, as an env's description shows them: written here, beside the
/// code, so that a new variant cannot ship without its text.
pub(crate) struct RewardText {
    pub formula: &'static str,
    pub rationale: &'static str,
}

pub(crate) fn describe(spec: RewardSpec) -> RewardText {
    match spec {
        RewardSpec::NegativeErrorV1 => RewardText {
            formula: "r = -||e|| each step (e = s - s*, after the step); a failure that ends the episode costs \
                      the steps it leaves, each at max(||e||, 1)",
            rationale: "dense, zero at the goal and on one scale for every controller; ending an episode by \
                        failing never pays more than staying where it is",
        },
    }
}
