//! What travels over HTTP: request and response bodies, lossless floats and spaces.

use serde::{Deserialize, Serialize};
use servoarena_env::episode::{ActionFault, Description, Element, Env, Info, Termination, TimeLimit, read_action};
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

/// An action off the wire, read as every transport reads it (`read_action`): `n` finite numbers,
/// or a 422 naming `field` and what was wrong.
pub fn action(values: &[LosslessFloat], n: usize, field: &str) -> Result<Vec<f64>, crate::http::error::ApiError> {
    use crate::http::error::ApiError;
    let a: Vec<f64> = values.iter().map(|x| f64::from(*x)).collect();
    read_action(&a, n).map_err(|fault| {
        let refused = ApiError::unprocessable("bad_action", fault.to_string());
        match fault {
            ActionFault::Length { expected, got } => refused
                .field(field)
                .expected(format!("{expected} numbers"), got.to_string()),
            ActionFault::NotFinite { index } | ActionFault::OutOfBounds { index, .. } => refused
                .field(&format!("{field}[{index}]"))
                .expected("a finite number", a[index].to_string()),
        }
    })?;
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
    /// Sessions open now (single envs).
    pub sessions: usize,
    /// Batches open now.
    pub batches: usize,
    /// Scored evaluations open now.
    pub evaluations: usize,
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

/// GET /v1/envs/{env_id}: the env's own description (`description`), and the fields clients
/// read from before it existed, each taken from it.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct EnvDescription {
    pub id: String,
    pub spec_hash: String,
    /// The full spec (the JSON `servoarena envs --json` prints).
    #[schema(value_type = servoarena_env::scenario::EnvSpec)]
    pub spec: serde_json::Value,
    pub observation_space: Space,
    pub action_space: Space,
    pub observation_elements: Vec<Element>,
    pub action_elements: Vec<Element>,
    /// `<reward version>: <formula>`.
    pub reward: String,
    pub termination: Vec<Termination>,
    pub time_limit: TimeLimit,
    /// What the env says of itself: spaces by block, reward and why, episode end, start
    /// distribution, arguments (`servoarena envs --full` prints it as text).
    pub description: Description,
}

impl EnvDescription {
    pub fn of(env: &Env) -> Self {
        let d = Description::of(env);
        Self {
            id: d.id.clone(),
            spec_hash: d.spec_hash.clone(),
            spec: serde_json::to_value(env.spec()).unwrap_or_default(),
            observation_space: Space::observation(env),
            action_space: Space::action(env),
            observation_elements: d.observation.elements.clone(),
            action_elements: d.action.elements.clone(),
            reward: format!("{}: {}", d.reward.name, d.reward.formula),
            termination: d.termination.clone(),
            time_limit: d.time_limit.clone(),
            description: d,
        }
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
    #[schema(schema_with = spec_overrides)]
    pub config: Option<serde_json::Map<String, serde_json::Value>>,
}

/// The schema of a `config`: an object of the spec's top-level fields (`EnvSpec::OVERRIDABLE`),
/// each typed as `EnvSpec`'s own field (its schema is derived from the Rust types) and none
/// required. Which values an env accepts beyond their types depends on the env (GET
/// /v1/envs/{id} lists its fields and values): those are the 422 `bad_config`s.
pub fn spec_overrides() -> utoipa::openapi::schema::Object {
    use servoarena_env::scenario::EnvSpec;
    use utoipa::PartialSchema;
    use utoipa::openapi::RefOr;
    use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, Schema, Type};
    let RefOr::T(Schema::Object(spec)) = EnvSpec::schema() else {
        unreachable!("a struct's schema is an object")
    };
    EnvSpec::OVERRIDABLE
        .iter()
        .fold(ObjectBuilder::new().schema_type(Type::Object), |o, name| {
            o.property(*name, spec.properties[*name].clone())
        })
        .additional_properties(Some(AdditionalProperties::FreeForm(false)))
        .description(Some(
            "Fields of the env's spec to replace, each with a value of that field's type; which values an \
             env accepts depends on the env (a 422 `bad_config` says why)",
        ))
        .build()
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct SessionCreated {
    pub session_id: String,
    pub env_id: String,
    pub spec_hash: String,
    /// The spec the session runs (the registered one with the config applied).
    #[schema(value_type = servoarena_env::scenario::EnvSpec)]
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
    #[serde(default, deserialize_with = "optional_integer")]
    #[schema(format = "uint64", minimum = 0, maximum = 18446744073709551615usize)]
    pub seed: Option<u64>,
    #[serde(default, deserialize_with = "optional_object")]
    pub options: Option<servoarena_env::episode::ResetOptions>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct ResetResponse {
    pub obs: Vec<f32>,
    pub info: Info,
}

/// POST /v1/sessions/{id}/step.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StepRequest {
    /// The env's action: as many numbers as its action space has (a camera twist: 6; joint velocities: one per joint, at most 12).
    #[schema(min_items = 1, max_items = 12)]
    pub action: Vec<LosslessFloat>,
}

#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct StepResponse {
    pub obs: Vec<f32>,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
}

impl StepResponse {
    pub fn of(step: servoarena_env::episode::Step) -> Self {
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

/// A non-negative JSON integer, also when written with a zero fraction (`961.0`): JSON Schema's
/// `integer`, which the OpenAPI document promises, takes both.
pub fn integer<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: TryFrom<u64>,
{
    use serde::de::{Error, Unexpected};
    let n = serde_json::Number::deserialize(d)?;
    let u = match (n.as_u64(), n.as_f64()) {
        (Some(u), _) => u,
        // Every f64 from 2^53 up to 2^64 is an integer, exactly a u64.
        (None, Some(f)) if f.fract() == 0.0 && (0.0..18_446_744_073_709_551_616.0).contains(&f) => f as u64,
        _ => {
            return Err(D::Error::invalid_value(
                Unexpected::Other(&n.to_string()),
                &"a non-negative integer",
            ));
        }
    };
    T::try_from(u).map_err(|_| D::Error::invalid_value(Unexpected::Unsigned(u), &"an integer in range"))
}

/// One value read by `integer`, for the optional and list forms below.
#[derive(Deserialize)]
struct Int<T: TryFrom<u64>>(#[serde(deserialize_with = "integer")] T);

/// `integer`, or null.
pub fn optional_integer<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: TryFrom<u64>,
{
    Ok(Option::<Int<T>>::deserialize(d)?.map(|i| i.0))
}

/// A list of `integer`s, or null.
pub fn optional_integers<'de, D, T>(d: D) -> Result<Option<Vec<T>>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: TryFrom<u64>,
{
    Ok(Option::<Vec<Int<T>>>::deserialize(d)?.map(|v| v.into_iter().map(|i| i.0).collect()))
}

/// A JSON object, or null: serde would read a struct from an array too (field by field), which
/// the schema's `object` refuses.
pub fn optional_object<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::de::DeserializeOwned,
{
    use serde::de::Error;
    match Option::<serde_json::Value>::deserialize(d)? {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(v @ serde_json::Value::Object(_)) => serde_json::from_value(v).map(Some).map_err(D::Error::custom),
        Some(_) => Err(D::Error::custom("expected a JSON object")),
    }
}
