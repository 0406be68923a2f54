//! Velocity saturation by one common factor, which keeps the direction of the twist.

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};

/// Per-axis bounds: |v_i| <= v_max (m/s) and |w_i| <= w_max (rad/s), as ViSP's
/// vpRobot::saturateVelocities; defaults 1 m/s and 90 deg/s, the action bounds of every v1 env.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Saturation {
    pub v_max: f64,
    pub w_max: f64,
}

impl Default for Saturation {
    fn default() -> Self {
        Self {
            v_max: 1.0,
            w_max: std::f64::consts::FRAC_PI_2,
        }
    }
}

impl Saturation {
    /// The saturated twist and the factor it was divided by (1 when no bound is hit).
    pub fn apply(&self, v: &Vector6<f64>) -> (Vector6<f64>, f64) {
        let mut k: f64 = 1.0;
        for i in 0..6 {
            let bound = if i < 3 { self.v_max } else { self.w_max };
            k = k.max(v[i].abs() / bound);
        }
        (v / k, k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_common_factor_keeps_direction() {
        let s = Saturation::default();
        let v = Vector6::new(2.0, -0.5, 0.1, 0.0, 3.0, 0.0);
        let (out, k) = s.apply(&v);
        assert!((k - 2.0).abs() < 1e-15);
        assert!((out - v / 2.0).norm() < 1e-15);
        assert!(out.iter().take(3).all(|x| x.abs() <= 1.0) && out.iter().skip(3).all(|x| x.abs() <= s.w_max));
        let small = Vector6::repeat(0.1);
        assert_eq!(s.apply(&small), (small, 1.0));
    }
}
