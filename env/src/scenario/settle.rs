//! v2's success: the camera settled at the desired pose. v1 ends an episode at the first step
//! with ||e||^2 below a threshold, judged in the id's own feature space: a touch, which a
//! policy can make while passing through. v2 judges the true pose, as ISO 9283 judges an
//! industrial robot's: within a tolerance of the desired pose, in the DOFs the target fixes, and
//! held there for a dwell.

use crate::object::TargetSpec;
use serde::{Deserialize, Serialize};

/// The tolerance and the dwell of v2's success.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SettleSpec {
    /// Position tolerance (m): of the camera from its desired pose (||c*t_c||), or, where the
    /// target is a plain ball (which fixes only its centre), of the ball's centre in the camera
    /// frame from where it is at the desired pose.
    pub position: f64,
    /// Rotation tolerance (rad): the angle of c*R_c. Not judged on a plain ball, whose image
    /// does not change as the camera turns about its centre.
    pub rotation: f64,
    /// How long the pose must stay within both (s): a whole number of control periods. Leaving
    /// the tolerance restarts it; the episode terminates with success when it ends.
    pub dwell: f64,
}

impl SettleSpec {
    /// v2's: 1 mm and 0.5 deg held for 1 s. The laws and ground-truth PBVS come far inside it on
    /// the ideal loop (their ||e||^2 falls to 1e-9 and below, sub-micrometre), while the v1 band
    /// ||e||^2 < 1e-4 lets a camera stop 2 to 49 mm away; 1 s is 25 periods of the free camera
    /// and the kinematic arm, 50 of the dynamic arm: longer than any oscillation a high gain
    /// starts under latency takes to show.
    pub const V2: Self = Self {
        position: 1e-3,
        rotation: 0.5 * std::f64::consts::PI / 180.0,
        dwell: 1.0,
    };

    /// The dwell in control periods of `dt` s.
    pub fn dwell_steps(&self, dt: f64) -> usize {
        (self.dwell / dt).round() as usize
    }

    /// Checked against the control period `dt` (s) and the episode's `max_steps`.
    pub(super) fn validate(&self, dt: f64, max_steps: usize) -> Result<(), String> {
        let positive = |x: f64| x > 0.0 && x.is_finite();
        if !(positive(self.position) && self.position <= 1.0) {
            return Err("settle.position must be in (0, 1] m".into());
        }
        if !(positive(self.rotation) && self.rotation <= std::f64::consts::PI) {
            return Err("settle.rotation must be in (0, pi] rad".into());
        }
        let n = self.dwell / dt;
        // A dwell between two periods would be counted one way or the other by rounding.
        if !(positive(self.dwell) && n >= 1.0 && (n - n.round()).abs() < 1e-9 * n.max(1.0)) {
            return Err(format!(
                "settle.dwell must be a whole number (>= 1) of control periods of {dt} s"
            ));
        }
        if self.dwell_steps(dt) >= max_steps {
            return Err("settle.dwell must be shorter than max_steps".into());
        }
        Ok(())
    }
}

/// Whether the target fixes the camera's whole pose (points, the CC target, the special sphere),
/// not just a point of it (the plain ball).
pub fn fixes_orientation(target: &TargetSpec) -> bool {
    !matches!(target, TargetSpec::Sphere { .. })
}
