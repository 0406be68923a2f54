//! The tuned gains of the built-in laws, as kept in env/tuned-gains.json (written by
//! `servoarena tune`, the search in `tuning`) and compiled in; `all_baselines` reads them.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// One gain's score on the training seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scored<G> {
    pub gain: G,
    pub successes: usize,
    /// IQM of the successful episodes' steps; None without a success.
    pub iqm_steps: Option<f64>,
}

/// A variant's chosen gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tuned {
    pub lambda: Scored<f64>,
    /// (l0, linf, slope0).
    pub adaptive: Scored<[f64; 3]>,
}

/// The file: how the gains were searched, then per env id and variant id the chosen gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TunedGains {
    pub about: String,
    pub gains: BTreeMap<String, BTreeMap<String, Tuned>>,
}

/// The gains of env/tuned-gains.json, compiled in.
pub fn shipped() -> &'static TunedGains {
    static FILE: OnceLock<TunedGains> = OnceLock::new();
    FILE.get_or_init(|| serde_json::from_str(include_str!("../../tuned-gains.json")).expect("tuned-gains.json parses"))
}
