//! The built-in controllers by name, and the variants `eval --all-baselines` runs per target:
//! every feature set the papers pair with the target, with L^ at the current pose, at the desired
//! pose or their mean (CURRENT, DESIRED, MEAN), with true or desired depths where L^ needs
//! depths, and PBVS where the target gives a pose: ground truth (the oracle) and estimated from
//! the image (its depths start the estimate); each law also with the gains tuned for the id.

use super::tuned::shipped;
use crate::features::{FeatureSet, Marks, Orientation};
use crate::law::{DepthSource, Gain, Interaction, LawConfig};
use crate::object::TargetSpec;
use crate::{
    control::{Controller, LawController, Zero},
    scenario::EnvSpec,
};
use serde::{Deserialize, Serialize};

/// A built-in controller: what a run stores as its controller config, and what replays it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Builtin {
    /// Sends zero: the floor every law must beat.
    Zero,
    /// A servo law on a feature set.
    Law { feature: FeatureSet, law: LawConfig },
}

/// Which tuned gain a law runs with.
enum TunedGain {
    Constant,
    Adaptive,
}

const INTERACTIONS: [Interaction; 3] = [Interaction::Current, Interaction::Desired, Interaction::Mean];

impl Builtin {
    /// The paper's law for `feature`, with L^ from `interaction` and depths from `depth`.
    fn law(feature: FeatureSet, interaction: Interaction, depth: DepthSource) -> Self {
        let LawController { feature, config, .. } = LawController::default_for(feature);
        Builtin::Law {
            feature,
            law: LawConfig {
                interaction,
                depth,
                ..config
            },
        }
    }

    /// `zero`, `default` (the env's feature set with its paper's law), or
    /// `<feature>[/current|/desired|/mean][/z-desired][/lambda=X|/adaptive=l0,linf,slope0]` (e.g.
    /// `s_pp/mean/z-desired/lambda=4`): the names `id` gives. On a CC target the s_n sets use its
    /// tangent mark.
    pub fn parse(name: &str, spec: &EnvSpec) -> Result<Self, String> {
        if name == "zero" {
            return Ok(Builtin::Zero);
        }
        let mut parts = name.split('/');
        let kind = parts.next().unwrap_or_default();
        let feature = if kind == "default" {
            spec.feature.clone()
        } else {
            let f: FeatureSet = serde_json::from_value(serde_json::json!({ "kind": kind })).map_err(|_| {
                format!("unknown controller {name:?}: use zero, default or <feature>[/desired|/mean][/z-desired]")
            })?;
            for_target(f, &spec.target)
        };
        let (mut interaction, mut depth, mut gain) = (Interaction::Current, DepthSource::True, None);
        for p in parts {
            match p.split_once('=') {
                Some(("lambda", v)) => gain = Some(parse_gain(name, v, 1)?),
                Some(("adaptive", v)) => gain = Some(parse_gain(name, v, 3)?),
                _ => match p {
                    "current" => interaction = Interaction::Current,
                    "desired" => interaction = Interaction::Desired,
                    "mean" => interaction = Interaction::Mean,
                    "z-desired" => depth = DepthSource::Desired,
                    _ => return Err(format!("unknown controller option {p:?} in {name:?}")),
                },
            }
        }
        let law = Self::law(feature, interaction, depth);
        Ok(match gain {
            Some(g) => law.with_gain(g),
            None => law,
        })
    }

    /// Whether it reads the true pose from the simulation (PBVS on `features::pose`): the
    /// privileged reference that certifies the tiers' starts, not a competitor.
    pub fn is_oracle(&self) -> bool {
        matches!(
            self,
            Builtin::Law {
                feature: FeatureSet::Pbvs,
                ..
            }
        )
    }

    /// The name `parse` reads back: the feature kind, then the non-default choices.
    pub fn id(&self) -> String {
        match self {
            Builtin::Zero => "zero".into(),
            Builtin::Law { feature, law } => {
                let mut id = kind_of(feature);
                match law.interaction {
                    Interaction::Current => {}
                    Interaction::Desired => id.push_str("/desired"),
                    Interaction::Mean => id.push_str("/mean"),
                }
                if law.depth == DepthSource::Desired {
                    id.push_str("/z-desired");
                }
                match law.gain {
                    g if g == Gain::default() => {}
                    Gain::Constant { lambda } => id.push_str(&format!("/lambda={lambda}")),
                    Gain::Adaptive { l0, linf, slope0 } => id.push_str(&format!("/adaptive={l0},{linf},{slope0}")),
                }
                id
            }
        }
    }

    /// Whether `all_baselines` gives it tuned twins: a law (ground-truth PBVS aside) with the
    /// papers' gain.
    pub fn tunable(&self) -> bool {
        matches!(self, Builtin::Law { feature, law } if *feature != FeatureSet::Pbvs && law.gain == Gain::default())
    }

    /// This variant with `gain`.
    pub fn with_gain(&self, gain: Gain) -> Builtin {
        match self {
            Builtin::Law { feature, law } => Builtin::Law {
                feature: feature.clone(),
                law: LawConfig { gain, ..law.clone() },
            },
            other => other.clone(),
        }
    }

    /// Which of the gains tuned for `env_id` (env/tuned-gains.json) it runs with, if one.
    fn tuned_for(&self, env_id: &str) -> Option<TunedGain> {
        let Builtin::Law { law, .. } = self else { return None };
        let t = shipped()
            .gains
            .get(env_id)?
            .get(&self.with_gain(Gain::default()).id())?;
        let [l0, linf, slope0] = t.adaptive.gain;
        match law.gain {
            g if g == Gain::default() => None,
            Gain::Constant { lambda } if lambda == t.lambda.gain => Some(TunedGain::Constant),
            g if g == (Gain::Adaptive { l0, linf, slope0 }) => Some(TunedGain::Adaptive),
            _ => None,
        }
    }

    /// Its name across a family's tiers: `id` with a gain tuned for `env_id` written `tuned`
    /// instead of its values (`s_sp/mean/adaptive=tuned`), since each tier has gains of its own
    /// and the family board counts one tuned variant once.
    pub fn family_id(&self, env_id: &str) -> String {
        match self.tuned_for(env_id) {
            Some(TunedGain::Constant) => format!("{}/lambda=tuned", self.with_gain(Gain::default()).id()),
            Some(TunedGain::Adaptive) => format!("{}/adaptive=tuned", self.with_gain(Gain::default()).id()),
            None => self.id(),
        }
    }

    /// How the board shows it on `env_id`, in words: the feature set, where L^ is taken, the
    /// depths when they are not the true ones, the gain (`s_pp · mean L · tuned λ = 32`).
    /// `values: false` leaves a tuned gain's numbers out, as a family entry spans tiers.
    pub fn label(&self, env_id: &str, values: bool) -> String {
        let Builtin::Law { feature, law } = self else {
            return "zero".into();
        };
        let kind = kind_of(feature);
        let mut parts = vec![kind.clone()];
        if !kind.starts_with("pbvs") {
            parts.push(
                match law.interaction {
                    Interaction::Current => "current L",
                    Interaction::Desired => "desired L",
                    Interaction::Mean => "mean L",
                }
                .into(),
            );
        }
        if law.depth == DepthSource::Desired {
            parts.push("desired depths".into());
        }
        let tuned = if self.tuned_for(env_id).is_some() { "tuned " } else { "" };
        parts.push(match (law.gain, values || tuned.is_empty()) {
            (Gain::Constant { .. }, false) => "tuned λ".into(),
            (Gain::Adaptive { .. }, false) => "tuned adaptive λ".into(),
            (Gain::Constant { lambda }, true) => format!("{tuned}λ = {lambda}"),
            (Gain::Adaptive { l0, linf, slope0 }, true) => {
                format!("{tuned}adaptive λ {l0} → {linf}, slope {slope0}")
            }
        });
        parts.join(" · ")
    }

    pub fn controller(&self) -> Box<dyn Controller> {
        match self {
            Builtin::Zero => Box::new(Zero::default()),
            Builtin::Law { feature, law } => Box::new(LawController::new(feature.clone(), law.clone())),
        }
    }
}

fn kind_of(feature: &FeatureSet) -> String {
    serde_json::to_value(feature)
        .ok()
        .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(String::from))
        .unwrap_or_else(|| "law".into())
}

/// `lambda=X` (`count` 1) or `adaptive=l0,linf,slope0` (`count` 3): positive finite numbers,
/// l0 > linf for the adaptive gain.
fn parse_gain(name: &str, value: &str, count: usize) -> Result<Gain, String> {
    let bad =
        || format!("bad gain in {name:?}: use lambda=X or adaptive=l0,linf,slope0 with positive numbers and l0 > linf");
    let xs: Vec<f64> = value
        .split(',')
        .map(|x| x.parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0))
        .collect::<Option<_>>()
        .ok_or_else(bad)?;
    match xs[..] {
        [lambda] if count == 1 => Ok(Gain::Constant { lambda }),
        [l0, linf, slope0] if count == 3 && l0 > linf => Ok(Gain::Adaptive { l0, linf, slope0 }),
        _ => Err(bad()),
    }
}

/// The variant of `feature` that fits `target` (the s_n sets read a CC target's tangent mark).
fn for_target(feature: FeatureSet, target: &TargetSpec) -> FeatureSet {
    match (feature, target) {
        (FeatureSet::SN { .. }, TargetSpec::CcTarget { .. }) => FeatureSet::SN { marks: Marks::Tangent },
        (FeatureSet::SNSt { .. }, TargetSpec::CcTarget { .. }) => FeatureSet::SNSt { marks: Marks::Tangent },
        (f, _) => f,
    }
}

/// Every built-in law variant that applies to the spec's target, the env's own feature set first.
pub fn all_baselines(spec: &EnvSpec) -> Vec<Builtin> {
    let xi = Orientation::Xi;
    // (feature, whether L^ uses point depths)
    let sets: Vec<(FeatureSet, bool)> = match &spec.target {
        TargetSpec::ThreePoints { .. } => vec![
            (FeatureSet::SSp { orientation: xi }, true),
            (FeatureSet::SPp { n: None }, true),
            (FeatureSet::PbvsPnp, true),
            (FeatureSet::Pbvs, false),
        ],
        TargetSpec::FourPoints { .. } | TargetSpec::Points { .. } => vec![
            (FeatureSet::SPp { n: None }, true),
            (FeatureSet::PbvsPnp, true),
            (FeatureSet::Pbvs, false),
        ],
        // s_p = (rho, theta, s_z) is undefined on the optical axis (T-RO 2009 §IV-B), where
        // every registered desired image puts the ball: it does not apply to these envs.
        TargetSpec::Sphere { .. } => vec![(FeatureSet::S, false)],
        TargetSpec::CcTarget { .. } => vec![
            (FeatureSet::SCc, false),
            (FeatureSet::SN { marks: Marks::Tangent }, false),
            (FeatureSet::SNSt { marks: Marks::Tangent }, false),
        ],
        TargetSpec::SpecialSphere { .. } => vec![
            (FeatureSet::SN { marks: Marks::Surface }, false),
            (FeatureSet::SNSt { marks: Marks::Surface }, false),
        ],
    };
    let mut out = Vec::new();
    for (feature, uses_depths) in sets {
        if feature == FeatureSet::Pbvs {
            // PBVS servos the pose itself: no interaction-matrix or depth choice.
            out.push(Builtin::law(feature, Interaction::Current, DepthSource::True));
            continue;
        }
        let depths: &[DepthSource] = if uses_depths {
            &[DepthSource::True, DepthSource::Desired]
        } else {
            &[DepthSource::True]
        };
        for d in depths {
            for i in INTERACTIONS {
                // L* is built at the desired pose, where the true depths are the desired ones.
                // PBVS's L is that of the pose it estimates: no choice of L^ applies.
                if (i == Interaction::Desired && *d == DepthSource::Desired)
                    || (feature == FeatureSet::PbvsPnp && i != Interaction::Current)
                {
                    continue;
                }
                let base = Builtin::law(feature.clone(), i, d.clone());
                // Beside the papers' lambda = 0.5, the gains tuned for this id (env/tuned-gains.json).
                let tuned = shipped().gains.get(&spec.id).and_then(|v| v.get(&base.id())).map(|t| {
                    let [l0, linf, slope0] = t.adaptive.gain;
                    [
                        base.with_gain(Gain::Constant { lambda: t.lambda.gain }),
                        base.with_gain(Gain::Adaptive { l0, linf, slope0 }),
                    ]
                });
                let tuned: Vec<Builtin> = tuned.into_iter().flatten().filter(|b| *b != base).collect();
                out.push(base);
                out.extend(tuned);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::make_spec;

    #[test]
    fn pbvs_on_estimated_poses_competes_and_only_ground_truth_pbvs_is_the_oracle() {
        for id in ["ThreePoints-FreeCamera-v1", "FourPoints-Arm-v1"] {
            let spec = make_spec(id).unwrap();
            let all = all_baselines(&spec);
            let ids: Vec<String> = all.iter().map(Builtin::id).collect();
            let pnp: Vec<&String> = ids.iter().filter(|i| i.starts_with("pbvs_pnp")).collect();
            // True and desired depths, each with the papers' gain and the two tuned ones; no L^ choice.
            assert_eq!(pnp.len(), 6, "{id}: {pnp:?}");
            assert!(pnp.iter().any(|i| *i == "pbvs_pnp") && pnp.iter().any(|i| *i == "pbvs_pnp/z-desired"));
            assert!(!pnp.iter().any(|i| i.contains("/desired") || i.contains("/mean")));
            let oracles: Vec<String> = all.iter().filter(|b| b.is_oracle()).map(Builtin::id).collect();
            assert_eq!(oracles, vec!["pbvs".to_string()], "{id}");
            for name in pnp {
                assert_eq!(Builtin::parse(name, &spec).unwrap().id(), *name);
            }
        }
        let sphere = make_spec("Sphere-FreeCamera-v1").unwrap();
        assert!(!all_baselines(&sphere).iter().any(|b| b.id().starts_with("pbvs")));
    }

    #[test]
    fn variants_read_in_words_and_a_tuned_gain_is_one_family_entry_across_tiers() {
        let base = make_spec("ThreePoints-FreeCamera-v1").unwrap();
        let law = Builtin::parse("s_pp/mean/z-desired", &base).unwrap();
        assert_eq!(law.label(&base.id, true), "s_pp · mean L · desired depths · λ = 0.5");
        assert_eq!(Builtin::Zero.label(&base.id, true), "zero");
        assert_eq!(
            Builtin::parse("pbvs_pnp", &base).unwrap().label(&base.id, true),
            "pbvs_pnp · λ = 0.5"
        );
        // A gain that is not the id's tuned one keeps its values in both names.
        let own = Builtin::parse("s_sp/lambda=7.5", &base).unwrap();
        assert_eq!(
            (own.family_id(&base.id), own.label(&base.id, false)),
            ("s_sp/lambda=7.5".into(), "s_sp · current L · λ = 7.5".into())
        );
        // Each tier's tuned gains differ; their family names agree.
        let mut names = std::collections::BTreeSet::new();
        for id in [
            "ThreePoints-FreeCamera-v1",
            "ThreePoints-FreeCamera-Wide-v1",
            "ThreePoints-FreeCamera-Roll-v1",
        ] {
            let spec = make_spec(id).unwrap();
            let tuned: Vec<Builtin> = all_baselines(&spec)
                .into_iter()
                .filter(|b| b.id().starts_with("s_sp/mean/adaptive="))
                .collect();
            assert_eq!(tuned.len(), 1, "{id}");
            assert!(
                tuned[0]
                    .label(id, true)
                    .starts_with("s_sp · mean L · tuned adaptive λ "),
                "{id}"
            );
            assert_eq!(tuned[0].label(id, false), "s_sp · mean L · tuned adaptive λ");
            names.insert(tuned[0].family_id(id));
        }
        assert_eq!(
            names.into_iter().collect::<Vec<_>>(),
            vec!["s_sp/mean/adaptive=tuned".to_string()]
        );
    }
}
