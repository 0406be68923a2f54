//! What travels over HTTP: request and response bodies, lossless floats and spaces.

use serde::{Deserialize, Serialize};
use servoarena_env::task::{Env, EnvSpec, Info};
use utoipa::ToSchema;

/// The strings that stand for the floats JSON cannot carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub enum SpecialFloat {
    #[serde(rename = "inf", alias = "Infinity", alias = "+inf")]
    Inf,
    #[serde(rename = "-inf", alias = "-Infinity")]
    NegInf,
    #[serde(rename = "nan", alias = "NaN")]
    Nan,
}

/// A float that survives JSON: a number, or `"inf"`, `"-inf"`, `"nan"`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum LosslessFloat {
    Number(f64),
    Special(SpecialFloat),
}

impl From<f64> for LosslessFloat {
    fn from(x: f64) -> Self {
        if x.is_finite() {
            Self::Number(x)
        } else if x.is_nan() {
            Self::Special(SpecialFloat::Nan)
        } else if x > 0.0 {
            Self::Special(SpecialFloat::Inf)
        } else {
            Self::Special(SpecialFloat::NegInf)
        }
    }
}

impl From<LosslessFloat> for f64 {
    fn from(x: LosslessFloat) -> f64 {
        match x {
            LosslessFloat::Number(x) => x,
            LosslessFloat::Special(SpecialFloat::Inf) => f64::INFINITY,
            LosslessFloat::Special(SpecialFloat::NegInf) => f64::NEG_INFINITY,
            LosslessFloat::Special(SpecialFloat::Nan) => f64::NAN,
        }
    }
}

/// An action off the wire: `n` finite numbers, or a 422 naming `field` and what was wrong.
pub fn action(values: &[LosslessFloat], n: usize, field: &str) -> Result<Vec<f64>, crate::http::error::ApiError> {
    use crate::http::error::ApiError;
    let a: Vec<f64> = values.iter().map(|x| f64::from(*x)).collect();
    if a.len() != n {
        return Err(
            ApiError::unprocessable("bad_action", format!("an action needs {n} numbers"))
                .field(field)
                .expected(format!("{n} numbers"), a.len().to_string()),
        );
    }
    if let Some(i) = a.iter().position(|x| !x.is_finite()) {
        return Err(ApiError::unprocessable("bad_action", "actions must be finite numbers")
            .field(&format!("{field}[{i}]"))
            .expected("a finite number", a[i].to_string()));
    }
    Ok(a)
}

/// A gymnasium space, with per-element bounds.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
#[serde(tag = "type")]
pub enum Space {
    Box {
        shape: Vec<usize>,
        /// `float32` (observations) or `float64` (actions).
        dtype: String,
        low: Vec<LosslessFloat>,
        high: Vec<LosslessFloat>,
    },
}

impl Space {
    fn boxed(dtype: &str, low: &[f64], high: &[f64]) -> Self {
        Self::Box {
            shape: vec![low.len()],
            dtype: dtype.into(),
            low: low.iter().map(|x| (*x).into()).collect(),
            high: high.iter().map(|x| (*x).into()).collect(),
        }
    }

    pub fn observation(env: &Env) -> Self {
        let (low, high) = env.observation_bounds();
        Self::boxed("float32", &low, &high)
    }

    pub fn action(env: &Env) -> Self {
        let high = env.action_bounds();
        let low: Vec<f64> = high.iter().map(|h| -h).collect();
        Self::boxed("float64", &low, &high)
    }
}

/// GET /v1/info.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct ServerInfo {
    pub server: String,
    pub version: String,
    /// The wire protocol's version (the /v1 prefix).
    pub protocol: String,
    pub rapier: String,
    pub rapier_features: Vec<String>,
    pub envs: Vec<EnvSummary>,
    /// Sessions, batches and evaluations open now.
    pub sessions: usize,
    /// Complete runs in the leaderboard database.
    pub leaderboard_runs: usize,
    /// The database's schema version (migrations applied).
    pub schema_version: i64,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EnvSummary {
    pub id: String,
    pub spec_hash: String,
}

/// One element of the observation or action vector.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct Element {
    pub index: usize,
    pub name: String,
    pub unit: String,
    pub description: String,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct Termination {
    pub code: String,
    /// `terminated` or `truncated`.
    pub kind: String,
    pub when: String,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct TimeLimit {
    pub max_steps: usize,
    /// Seconds per step.
    pub dt: f64,
    pub seconds: f64,
}

/// GET /v1/envs/{env_id}.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EnvDescription {
    pub id: String,
    pub spec_hash: String,
    /// The full spec (the JSON `servoarena envs --full` prints).
    #[schema(value_type = Object)]
    pub spec: serde_json::Value,
    pub observation_space: Space,
    pub action_space: Space,
    pub observation_elements: Vec<Element>,
    pub action_elements: Vec<Element>,
    pub reward: String,
    pub termination: Vec<Termination>,
    pub time_limit: TimeLimit,
}

impl EnvDescription {
    pub fn of(env: &Env) -> Self {
        let spec: &EnvSpec = env.spec();
        let k = env.observation_bounds().0.len();
        let dof = env.action_bounds().len();
        let n = env.feature_dim();
        let q = k - 2 * n;
        let feature = serde_json::to_value(&spec.feature)
            .ok()
            .and_then(|v| v["kind"].as_str().map(String::from));
        let feature = feature.unwrap_or_default();
        let mut obs = Vec::new();
        for i in 0..n {
            obs.push(element(
                i,
                &format!("s[{i}]"),
                "feature",
                &format!("component {i} of {feature} at the current image"),
            ));
        }
        for i in 0..n {
            obs.push(element(
                n + i,
                &format!("s*[{i}]"),
                "feature",
                &format!("component {i} of {feature} at the desired image"),
            ));
        }
        for i in 0..q {
            obs.push(element(
                2 * n + i,
                &format!("q[{i}]"),
                "rad",
                &format!("position of joint {i}"),
            ));
        }
        let actions = if dof == 6 && matches!(spec.action, servoarena_env::task::ActionSpec::CameraTwist) {
            ["v_x", "v_y", "v_z", "w_x", "w_y", "w_z"]
                .iter()
                .enumerate()
                .map(|(i, name)| {
                    let (unit, what) = if i < 3 { ("m/s", "linear") } else { ("rad/s", "angular") };
                    element(
                        i,
                        name,
                        unit,
                        &format!(
                            "{what} velocity of the camera along its own axis {}",
                            ["x", "y", "z"][i % 3]
                        ),
                    )
                })
                .collect()
        } else {
            (0..dof)
                .map(|i| element(i, &format!("q_dot[{i}]"), "rad/s", &format!("velocity of joint {i}")))
                .collect()
        };
        let t = |code: &str, kind: &str, when: &str| Termination {
            code: code.into(),
            kind: kind.into(),
            when: when.into(),
        };
        Self {
            id: spec.id.clone(),
            spec_hash: format!("{:016x}", env.spec_hash()),
            spec: serde_json::to_value(spec).unwrap_or_default(),
            observation_space: Space::observation(env),
            action_space: Space::action(env),
            observation_elements: obs,
            action_elements: actions,
            reward: "negative_error_v1: r = -||e|| each step (e = s - s*, after the step); a failure that ends the episode costs the steps it leaves, each at max(||e||, 1)".into(),
            termination: vec![
                t("collision", "terminated", "a moving link of the arm touches the table or the target"),
                t("target_lost", "terminated", "a point is behind the camera, outside the image or hidden, or the feature cannot be computed"),
                t("singular", "terminated", "cond(J) of the arm's camera Jacobian exceeds spec.max_cond_j"),
                t("success", "terminated", "||e||^2 < spec.threshold"),
                t("time_limit", "truncated", "spec.max_steps steps"),
            ],
            time_limit: TimeLimit {
                max_steps: spec.max_steps,
                dt: spec.dt(),
                seconds: spec.max_steps as f64 * spec.dt(),
            },
        }
    }
}

fn element(index: usize, name: &str, unit: &str, description: &str) -> Element {
    Element {
        index,
        name: name.into(),
        unit: unit.into(),
        description: description.into(),
    }
}

/// POST /v1/sessions.
#[derive(Clone, Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateSession {
    pub env_id: String,
    /// Fields of the env's spec to override (e.g. `{"pixel_noise": 0.5}`); the session's spec
    /// hash says which spec it runs.
    #[serde(default)]
    #[schema(value_type = Object)]
    pub config: Option<serde_json::Map<String, serde_json::Value>>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct SessionCreated {
    pub session_id: String,
    pub env_id: String,
    pub spec_hash: String,
    /// The spec the session runs (the registered one with the config applied).
    #[schema(value_type = Object)]
    pub spec: serde_json::Value,
    pub observation_space: Space,
    pub action_space: Space,
    /// Seconds without a request before the session expires.
    pub idle_ttl_s: f64,
    /// The control period (s): one step.
    pub dt_s: f64,
}

/// POST /v1/sessions/{id}/reset.
#[derive(Clone, Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ResetRequest {
    #[serde(default)]
    pub seed: Option<u64>,
    /// `initial` (c*Tc), `q` (joints), `desired` (c*To), `pixel_noise`.
    #[serde(default)]
    #[schema(value_type = Object)]
    pub options: Option<servoarena_env::task::ResetOptions>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct ResetResponse {
    pub obs: Vec<f32>,
    #[schema(value_type = Object)]
    pub info: Info,
}

/// POST /v1/sessions/{id}/step.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StepRequest {
    pub action: Vec<LosslessFloat>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct StepResponse {
    pub obs: Vec<f32>,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    /// step, e2, reason (code or null), reason_detail, is_success, action_clipped, arm (q, q_dot, joint_limits,
    /// saturation, manipulability, cond_j, collision), state_hash, spec_hash.
    #[schema(value_type = Object)]
    pub info: Info,
}

impl StepResponse {
    pub fn of(step: servoarena_env::task::Step) -> Self {
        Self {
            obs: step.obs.vector(),
            reward: step.reward,
            terminated: step.terminated,
            truncated: step.truncated,
            info: step.info,
        }
    }
}

/// GET /v1/sessions/{id}.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct SessionStatus {
    pub session_id: String,
    pub env_id: String,
    /// `needs_reset`, `running` or `done`.
    pub status: String,
    /// Steps over the session's life.
    pub steps: u64,
    /// Unix time (s) at which the session expires if idle.
    pub expires_at: f64,
}
