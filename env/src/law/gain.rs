//! The gain lambda of the law.

use serde::{Deserialize, Serialize};

/// Constant, or adaptive as ViSP's vpAdaptiveGain: lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf,
/// large near convergence (x -> 0: lambda -> l0) and small far from it (x -> inf: lambda -> linf),
/// with slope l0' at x = 0; here x = ||L^+ e||_inf.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Gain {
    Constant { lambda: f64 },
    Adaptive { l0: f64, linf: f64, slope0: f64 },
}

impl Default for Gain {
    fn default() -> Self {
        Self::Constant { lambda: 0.5 }
    }
}

impl Gain {
    pub fn at(&self, x: f64) -> f64 {
        match *self {
            Self::Constant { lambda } => lambda,
            Self::Adaptive { l0, linf, slope0 } => {
                let a = l0 - linf;
                if a.abs() < 1e-15 {
                    linf
                } else {
                    a * (-slope0 * x / a).exp() + linf
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_gain_has_its_limits_and_slope() {
        let g = Gain::Adaptive {
            l0: 4.0,
            linf: 0.4,
            slope0: 30.0,
        };
        assert!((g.at(0.0) - 4.0).abs() < 1e-15);
        assert!((g.at(1e3) - 0.4).abs() < 1e-12);
        let h = 1e-7;
        assert!(((g.at(h) - g.at(0.0)) / h + 30.0).abs() < 1e-4);
        assert_eq!(Gain::Constant { lambda: 0.3 }.at(12.0), 0.3);
    }
}
