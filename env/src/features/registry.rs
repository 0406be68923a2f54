//! The feature sets by name: one line per set, as configs and results spell them.

use super::{
    Feature, Orientation, PerspectivePoints, PoseFeature, SphericalDistances, Stack,
    TwoPointOrientation,
};
use serde::{Deserialize, Serialize};

/// A feature set as written in a config (`"feature": {"kind": "s_sp"}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", deny_unknown_fields)]
pub enum FeatureSet {
    /// Perspective coordinates of the first `n` points (T-RO 2011 eq. (21)); n defaults to all.
    #[serde(rename = "s_pp")]
    SPp { n: Option<usize> },
    /// s_t alone (3 rows, rotation-invariant; T-RO 2011 eq. (5)).
    #[serde(rename = "s_t")]
    St,
    /// xi (or xi') of points 1 and 2 alone (T-RO 2011 eq. (6)).
    #[serde(rename = "xi")]
    Xi {
        #[serde(default)]
        orientation: Orientation,
    },
    /// s_sp = (s_t, xi) (T-RO 2011 eq. (18)).
    #[serde(rename = "s_sp")]
    SSp {
        #[serde(default)]
        orientation: Orientation,
    },
    /// PBVS on (c*t_c, theta-u(c*R_c)).
    #[serde(rename = "pbvs")]
    Pbvs,
}

impl FeatureSet {
    /// The feature, for a target with `points` marked points where the set needs the count.
    pub fn build_for(&self, points: usize) -> Box<dyn Feature> {
        match self {
            Self::SPp { n } => Box::new(PerspectivePoints {
                n: n.unwrap_or(points),
            }),
            Self::St => Box::new(SphericalDistances),
            Self::Xi { orientation } => Box::new(TwoPointOrientation {
                orientation: *orientation,
                ..Default::default()
            }),
            Self::SSp { orientation } => Box::new(Stack {
                name: "s_sp",
                parts: vec![
                    Box::new(SphericalDistances),
                    Box::new(TwoPointOrientation {
                        orientation: *orientation,
                        ..Default::default()
                    }),
                ],
            }),
            Self::Pbvs => Box::new(PoseFeature),
        }
    }

    /// The feature for a three-point target.
    pub fn build(&self) -> Box<dyn Feature> {
        self.build_for(3)
    }
}
