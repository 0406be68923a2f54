//! Following the true pose through a v2 episode: whether it is in the settle tolerance, how
//! long it has stayed, and what ISO 9283 reads off the approach (stabilization time, steady-state
//! error, overshoot). The env judges success with it; `info` carries its report only once the
//! episode has ended, as a score: a real rig does not know its true pose while it servos.

use crate::geometry::{Pose, rotation_angle};
use crate::scenario::{Fnv1a, SettleSpec};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// How far the true pose is from the desired one, in the DOFs the target fixes.
#[derive(Clone, Copy, Debug)]
pub(super) struct PoseError {
    /// m.
    position: f64,
    /// rad; None where the target does not fix the orientation.
    rotation: Option<f64>,
}

impl PoseError {
    /// The camera at wTc, its desired pose wTc*, and `centre`: the plain ball's centre in the world
    /// (None where the target fixes the whole pose).
    pub(super) fn of(w_t_c: &Pose, w_t_desired: &Pose, centre: Option<Point3<f64>>) -> Self {
        match centre {
            None => {
                let c_star_t_c = w_t_desired.inverse() * w_t_c;
                Self {
                    position: c_star_t_c.translation.vector.norm(),
                    rotation: Some(rotation_angle(&c_star_t_c.rotation)),
                }
            }
            Some(w_p) => Self {
                position: (w_t_c.inverse_transform_point(&w_p) - w_t_desired.inverse_transform_point(&w_p)).norm(),
                rotation: None,
            },
        }
    }

    fn within(&self, tolerance: &SettleSpec) -> bool {
        self.position <= tolerance.position && self.rotation.is_none_or(|r| r <= tolerance.rotation)
    }
}

/// What an ended v2 episode reports of its approach (times in s, from the reset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct SettleReport {
    /// When the pose first came into the tolerance; null if it never did.
    pub first_entry_s: Option<f64>,
    /// Stabilization time: when the stay that completed the dwell began; null without success.
    pub stabilization_time_s: Option<f64>,
    /// The mean position error (m) over the dwell; null without success.
    pub steady_position_error: Option<f64>,
    /// The mean rotation error (rad) over the dwell; null without success, or where the target
    /// does not fix the orientation.
    pub steady_rotation_error: Option<f64>,
    /// The largest position error (m) after the first entry: how far the camera swung out once
    /// it had arrived (at most the tolerance when it never left); null if it never entered.
    pub overshoot_position: Option<f64>,
    /// The largest rotation error (rad) after the first entry, likewise.
    pub overshoot_rotation: Option<f64>,
    /// Steps the current stay had lasted when the episode ended, and the dwell's steps.
    pub stay_steps: usize,
    pub dwell_steps: usize,
}

/// The settle state of one episode.
#[derive(Clone, Debug)]
pub(super) struct Settling {
    tolerance: SettleSpec,
    dwell: usize,
    /// Consecutive steps, up to the last, in the tolerance.
    stay: usize,
    /// Summed errors over the current stay.
    stay_position: f64,
    stay_rotation: f64,
    first_entry: Option<usize>,
    overshoot_position: f64,
    overshoot_rotation: f64,
}

impl Settling {
    pub(super) fn new(tolerance: SettleSpec, dt: f64) -> Self {
        Self {
            tolerance,
            dwell: tolerance.dwell_steps(dt),
            stay: 0,
            stay_position: 0.0,
            stay_rotation: 0.0,
            first_entry: None,
            overshoot_position: 0.0,
            overshoot_rotation: 0.0,
        }
    }

    /// Takes the error after step `k`; whether the pose is in the tolerance.
    pub(super) fn observe(&mut self, k: usize, e: PoseError) -> bool {
        let inside = e.within(&self.tolerance);
        let rotation = e.rotation.unwrap_or(0.0);
        if inside {
            self.stay += 1;
            self.stay_position += e.position;
            self.stay_rotation += rotation;
            self.first_entry.get_or_insert(k);
        } else {
            (self.stay, self.stay_position, self.stay_rotation) = (0, 0.0, 0.0);
        }
        if self.first_entry.is_some() {
            self.overshoot_position = self.overshoot_position.max(e.position);
            self.overshoot_rotation = self.overshoot_rotation.max(rotation);
        }
        inside
    }

    /// Whether the pose has stayed in the tolerance for the whole dwell.
    pub(super) fn settled(&self) -> bool {
        self.stay >= self.dwell
    }

    /// The report at the end of the episode, after step `k`; `fixes_orientation` as the target.
    pub(super) fn report(&self, k: usize, dt: f64, fixes_orientation: bool) -> SettleReport {
        let success = self.settled();
        let n = self.stay as f64;
        let rotation = |x: f64| fixes_orientation.then_some(x);
        SettleReport {
            first_entry_s: self.first_entry.map(|k| k as f64 * dt),
            stabilization_time_s: success.then(|| (k + 1 - self.stay) as f64 * dt),
            steady_position_error: success.then(|| self.stay_position / n),
            steady_rotation_error: success.then(|| self.stay_rotation / n).and_then(rotation),
            overshoot_position: self.first_entry.map(|_| self.overshoot_position),
            overshoot_rotation: self.first_entry.and_then(|_| rotation(self.overshoot_rotation)),
            stay_steps: self.stay,
            dwell_steps: self.dwell,
        }
    }

    /// Into the state hash: what the rest of the episode depends on.
    pub(super) fn hash_into(&self, h: &mut Fnv1a) {
        h.write(&(self.stay as u64).to_le_bytes());
        h.write(&self.first_entry.map_or(u64::MAX, |k| k as u64).to_le_bytes());
        for x in [
            self.stay_position,
            self.stay_rotation,
            self.overshoot_position,
            self.overshoot_rotation,
        ] {
            h.write(&x.to_bits().to_le_bytes());
        }
    }
}
