//! The rewards, by version. A new reward is a new variant and a new env version; old ones stay.

use super::spec::RewardSpec;

/// What a step's reward reads: the feature error after the step, how the step ended, the steps
/// the episode had left before it, and (v2) whether the true pose is in the settle tolerance.
#[derive(Clone, Copy, Debug)]
pub struct StepOutcome {
    pub e_norm: f64,
    pub failed: bool,
    pub succeeded: bool,
    pub steps_left: usize,
    pub settled: bool,
}

/// The reward of one step.
///
/// `negative_error_v1`: r = -||e|| (e = s - s*, the spec's feature, after the step), so that the
/// return is minus the summed error: dense, zero at the goal, and the same scale for every
/// controller. A failure that ends the episode (collision, target lost, singular) instead costs
/// the steps it leaves unplayed, each at the last error or 1, whichever is larger:
/// r = -(max_steps - k) max(||e||, 1). Ending an episode by failing never pays more than staying
/// where it is.
///
/// `settle_v2`: v1's, plus 1 on each step that ends with the true pose in the settle tolerance,
/// and on the step that completes the dwell the steps it leaves, each counted as held (1 each).
/// Passing through the tolerance earns one step's 1; arriving and staying earns it every step
/// to the end, so a policy that settles early collects the most. The tolerance is judged on the
/// true pose: the reward is privileged, as a simulator's reward may be, and the observation
/// never carries it.
pub fn reward(spec: RewardSpec, o: StepOutcome) -> f64 {
    let failure = -(o.steps_left.max(1) as f64) * o.e_norm.max(1.0);
    match spec {
        RewardSpec::NegativeErrorV1 => {
            if o.failed {
                failure
            } else {
                -o.e_norm
            }
        }
        RewardSpec::SettleV2 => {
            if o.failed {
                failure
            } else if o.succeeded {
                -o.e_norm + o.steps_left as f64
            } else {
                -o.e_norm + if o.settled { 1.0 } else { 0.0 }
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
        RewardSpec::SettleV2 => RewardText {
            formula: "r = -||e|| + 1 if the true pose is in the settle tolerance after the step, else -||e||; \
                      the step that completes the dwell also earns the steps it leaves, 1 each; a failure \
                      that ends the episode costs the steps it leaves, each at max(||e||, 1)",
            rationale: "arriving and staying pays more than passing through: a pass earns one step's 1, a \
                        camera that settles earns 1 on every step to the end, earliest most; the tolerance \
                        is judged on the true pose, a privileged reward that the observation never carries",
        },
    }
}
