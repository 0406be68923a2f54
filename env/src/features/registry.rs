//! The feature sets by name: one line per set, as configs and results spell them.

use super::{
    CowanChang, EstimatedPose, Feature, Marks, Orientation, PerspectivePoints, PoseFeature, SphereCentre,
    SphereCylindrical, SpherePose, SpherePoseTranslation, SphericalDistances, Stack, TwoPointOrientation,
};
use crate::object::Target;
use serde::{Deserialize, Serialize};

/// A feature set as written in a config (`"feature": {"kind": "s_sp"}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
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
    /// s = O/R of a ball (T-RO 2009 eq. (7)).
    #[serde(rename = "s")]
    S,
    /// s_p = (rho, theta, s_z), cylindrical coordinates of s (T-RO 2009 eq. (17)).
    #[serde(rename = "s_p")]
    SP,
    /// s_n = (s, theta-u) of a marked ball (T-RO 2009 eq. (27)); marks: `surface` (special
    /// sphere, default) or `tangent` (CC target).
    #[serde(rename = "s_n")]
    SN {
        #[serde(default)]
        marks: Marks,
    },
    /// (s_t, theta-u) with s_t = s* - c*Rc s (T-RO 2009 eqs. (38)-(39)).
    #[serde(rename = "s_n_st")]
    SNSt {
        #[serde(default)]
        marks: Marks,
    },
    /// s_cc = (r, o_s, zeta) of the CC target (T-RO 2009 eqs. (25)-(26)).
    #[serde(rename = "s_cc")]
    SCc,
    /// PBVS on (c*t_c, theta-u(c*R_c)) from the true pose: the privileged reference.
    #[serde(rename = "pbvs")]
    Pbvs,
    /// PBVS on the same s with both poses estimated from the images of the target's points.
    #[serde(rename = "pbvs_pnp")]
    PbvsPnp,
}

impl FeatureSet {
    /// The feature for `target` (the point count where the set needs it, the model for PnP).
    pub fn build_for(&self, target: &Target) -> Box<dyn Feature> {
        let points = target.points.len();
        match self {
            Self::SPp { n } => Box::new(PerspectivePoints { n: n.unwrap_or(points) }),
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
            Self::S => Box::new(SphereCentre),
            Self::SP => Box::new(SphereCylindrical),
            Self::SN { marks } => Box::new(SpherePose {
                marks: *marks,
                translation: SpherePoseTranslation::S,
            }),
            Self::SNSt { marks } => Box::new(SpherePose {
                marks: *marks,
                translation: SpherePoseTranslation::St,
            }),
            Self::SCc => Box::new(CowanChang),
            Self::Pbvs => Box::new(PoseFeature),
            Self::PbvsPnp => Box::new(EstimatedPose {
                model: target.points.clone(),
            }),
        }
    }
}
