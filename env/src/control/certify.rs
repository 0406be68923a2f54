//! The certifier of drawn starts: ground-truth PBVS run through the one episode loop. It lives
//! here, above `episode`, and is handed to the env it certifies for; so `Env::new` is here too.

use super::controller::LawController;
use super::run::drive;
use crate::episode::{Env, EnvError, Oracle, Reason, ResetOptions};
use crate::features::FeatureSet;
use crate::scenario::{DepthInfo, EnvSpec, InitialPoses};

impl Env {
    /// An env of `spec`; a certified spec (`initial.certified`) gets its oracle: the same env
    /// with ground-truth PBVS observed, without noise, calibration errors, latency or fixed errors.
    pub fn new(spec: EnvSpec) -> Result<Self, EnvError> {
        spec.validate()?;
        let oracle = match spec.initial.certified {
            false => None,
            true => Some(Box::new(Pbvs(Env::new(EnvSpec {
                feature: FeatureSet::Pbvs,
                pixel_noise: 0.0,
                calibration_error: None,
                depths: DepthInfo::True,
                perturbations: None,
                fixed_errors: None,
                initial: InitialPoses {
                    certified: false,
                    ..spec.initial.clone()
                },
                ..spec.clone()
            })?)) as Box<dyn Oracle>),
        };
        Env::with_oracle(spec, oracle)
    }
}

/// Ground-truth PBVS on a twin of this env, from the start it is asked about.
struct Pbvs(Env);

impl Oracle for Pbvs {
    fn certify(&self, start: &ResetOptions) -> Result<(), String> {
        let mut env = self.0.twin();
        let mut reference = LawController::default_for(FeatureSet::Pbvs);
        let end = drive(&mut env, &mut reference, 0, start, |_, _| {}).map_err(|e| e.to_string())?;
        match (end.info.is_success, end.info.reason, end.controller_error) {
            (true, _, _) => Ok(()),
            (_, _, Some(e)) => Err(format!("the reference fails from it: {e}")),
            (_, reason, _) => Err(format!(
                "the reference does not reach the desired pose from it ({})",
                reason.as_ref().map_or("running", Reason::code)
            )),
        }
    }

    fn twin(&self) -> Box<dyn Oracle> {
        Box::new(Pbvs(self.0.twin()))
    }
}
