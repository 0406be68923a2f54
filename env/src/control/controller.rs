//! Controllers: one trait for the built-in laws and for anything else that acts on observations.

use crate::camera::View;
use crate::episode::{Env, Observation};
use crate::features::FeatureSet;
use crate::law::{LawConfig, LawOutput, ServoLaw, Solver};
use crate::object::Target;

/// What a controller is told at the start of an episode: the desired image and depths (the
/// "teaching by showing" a visual servo needs), the target's known geometry and the period.
pub struct Task<'a> {
    pub desired: &'a View,
    pub desired_depths: &'a [f64],
    pub target: &'a Target,
    pub dt: f64,
    /// The action's bounds, one per component: camera twist (6) or joint velocities.
    pub action_bounds: &'a [f64],
}

impl<'a> Task<'a> {
    /// The task of the env's current episode, with the target as the episode tells it.
    pub fn of(env: &'a Env, action_bounds: &'a [f64]) -> Option<Self> {
        let (desired, desired_depths) = env.desired()?;
        Some(Self {
            desired,
            desired_depths,
            target: env.known_target()?,
            dt: env.spec().dt(),
            action_bounds,
        })
    }
}

/// Anything that turns observations into actions.
pub trait Controller {
    fn name(&self) -> String;
    /// Called after each reset, before the first `act`.
    fn reset(&mut self, task: &Task) -> Result<(), String>;
    fn act(&mut self, obs: &Observation) -> Result<Vec<f64>, String>;
}

/// A built-in servo law (the papers' baselines) as a controller: camera twists.
pub struct LawController {
    pub feature: FeatureSet,
    pub config: LawConfig,
    law: Option<ServoLaw>,
}

impl LawController {
    pub fn new(feature: FeatureSet, config: LawConfig) -> Self {
        Self {
            feature,
            config,
            law: None,
        }
    }

    /// The law the papers pair with a feature set: eq. (20)'s closed form for s_sp, the
    /// pseudo-inverse law for the others; gain 0.5, saturation 1 m/s and 90 deg/s.
    pub fn default_for(feature: FeatureSet) -> Self {
        let solver = match feature {
            FeatureSet::SSp { .. } => Solver::BlockTriangular,
            _ => Solver::PseudoInverse,
        };
        Self::new(
            feature,
            LawConfig {
                solver,
                ..LawConfig::default()
            },
        )
    }
}

impl LawController {
    /// The law's whole output at `obs`: its command, and the error, L, gain and saturation
    /// behind it (what `simulate` records).
    pub fn output(&self, obs: &Observation) -> Result<LawOutput, String> {
        let law = self.law.as_ref().ok_or("act before reset")?;
        law.command(&obs.view, &obs.depths).map_err(|e| e.to_string())
    }
}

impl Controller for LawController {
    fn name(&self) -> String {
        serde_json::to_value(&self.feature)
            .ok()
            .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(String::from))
            .unwrap_or_else(|| "law".into())
    }

    fn reset(&mut self, task: &Task) -> Result<(), String> {
        if task.action_bounds.len() != 6 {
            return Err("a servo law outputs camera twists; this env takes joint velocities".into());
        }
        let feature = self.feature.build_for(task.target);
        let law = ServoLaw::new(
            feature,
            self.config.clone(),
            task.desired.clone(),
            task.desired_depths.to_vec(),
            task.target,
        )
        .map_err(|e| e.to_string())?;
        self.law = Some(law);
        Ok(())
    }

    fn act(&mut self, obs: &Observation) -> Result<Vec<f64>, String> {
        Ok(self.output(obs)?.v.iter().copied().collect())
    }
}

/// Sends zero: the do-nothing baseline.
#[derive(Default)]
pub struct Zero(usize);

impl Controller for Zero {
    fn name(&self) -> String {
        "zero".into()
    }
    fn reset(&mut self, task: &Task) -> Result<(), String> {
        self.0 = task.action_bounds.len();
        Ok(())
    }
    fn act(&mut self, _: &Observation) -> Result<Vec<f64>, String> {
        Ok(vec![0.0; self.0])
    }
}
