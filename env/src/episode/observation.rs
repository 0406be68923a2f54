//! What every reset and step gives back: the observation, the info and the reason an episode
//! ended. `Info` is the info schema of every transport: the in-process Python dict, the HTTP
//! JSON and the remote Python dict are all made from its `Serialize`.

use super::settle::SettleReport;
use crate::camera::View;
use crate::plant::ArmReport;
use serde::Serialize;

/// What a controller receives after reset and after every step.
#[derive(Clone, Debug)]
pub struct Observation {
    /// The spec's feature at the current image.
    pub s: Vec<f64>,
    pub s_star: Vec<f64>,
    /// Joint positions (arm), empty for a free camera.
    pub q: Vec<f64>,
    /// What the camera sees, read with the controller's (possibly miscalibrated) camera.
    pub view: View,
    /// Point depths as the spec makes them available (true or desired).
    pub depths: Vec<f64>,
}

impl Observation {
    /// The float32 vector RL agents see: (s, s*, q).
    pub fn vector(&self) -> Vec<f32> {
        self.s
            .iter()
            .chain(&self.s_star)
            .chain(&self.q)
            .map(|x| *x as f32)
            .collect()
    }
}

/// Why an episode ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "code", content = "detail", rename_all = "snake_case")]
pub enum Reason {
    Success,
    TargetLost(String),
    Collision(String),
    Singular,
    TimeLimit,
}

impl Reason {
    /// Every code, as `code` gives them.
    pub const CODES: [&'static str; 5] = ["success", "target_lost", "collision", "singular", "time_limit"];

    /// The code on the wire (`success`, `target_lost`, ...).
    pub fn code(&self) -> &'static str {
        match self {
            Reason::Success => "success",
            Reason::TargetLost(_) => "target_lost",
            Reason::Collision(_) => "collision",
            Reason::Singular => "singular",
            Reason::TimeLimit => "time_limit",
        }
    }

    /// What was lost or hit.
    pub fn detail(&self) -> Option<&str> {
        match self {
            Reason::TargetLost(d) | Reason::Collision(d) => Some(d),
            _ => None,
        }
    }

    /// Whether the reason is a failure that ends the episode early (and costs its reward).
    pub fn is_failure(&self) -> bool {
        matches!(self, Reason::Collision(_) | Reason::TargetLost(_) | Reason::Singular)
    }
}

/// gymnasium's `info`: nothing volatile (no timings), so that equal seeds give equal infos. Every
/// key is present at every step with one type, so that gymnasium's vector envs can batch it.
#[derive(Clone, Debug, PartialEq)]
pub struct Info {
    pub step: usize,
    /// ||e||^2 of the spec's feature.
    pub e2: f64,
    /// Set when the episode ends; on the wire `reason` (the code) and `reason_detail`.
    pub reason: Option<Reason>,
    /// Whether the episode ended in success (false while it runs).
    pub is_success: bool,
    /// Whether the action was outside its bounds and clipped.
    pub action_clipped: bool,
    pub arm: Option<ArmReport>,
    /// FNV-1a of the plant state and the observation (16 hex digits on the wire).
    pub state_hash: u64,
    pub spec_hash: u64,
    /// v2, once the episode has ended: how the true pose settled (null while it runs, and at v1).
    pub settle: Option<SettleReport>,
}

impl Info {
    /// The keys of the info on every transport, in order.
    pub const KEYS: [&'static str; 10] = [
        "step",
        "e2",
        "reason",
        "reason_detail",
        "is_success",
        "action_clipped",
        "arm",
        "state_hash",
        "spec_hash",
        "settle",
    ];
}

impl Serialize for Info {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let [step, e2, reason, detail, success, clipped, arm, state, spec, settle] = Self::KEYS;
        let mut m = ser.serialize_struct("Info", Self::KEYS.len())?;
        m.serialize_field(step, &self.step)?;
        m.serialize_field(e2, &self.e2)?;
        m.serialize_field(reason, &self.reason.as_ref().map(Reason::code))?;
        m.serialize_field(detail, &self.reason.as_ref().and_then(Reason::detail))?;
        m.serialize_field(success, &self.is_success)?;
        m.serialize_field(clipped, &self.action_clipped)?;
        m.serialize_field(arm, &self.arm)?;
        m.serialize_field(state, &format!("{:016x}", self.state_hash))?;
        m.serialize_field(spec, &format!("{:016x}", self.spec_hash))?;
        m.serialize_field(settle, &self.settle)?;
        m.end()
    }
}

/// The info's OpenAPI schema, from `KEYS` as `Serialize` writes them: what a generated client
/// types its `info` with.
#[cfg(feature = "schema")]
impl utoipa::PartialSchema for Info {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::ToSchema;
        use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
        use utoipa::openapi::{Ref, RefOr, Schema};
        let [step, e2, reason, detail, success, clipped, arm, state, spec, settle] = Self::KEYS;
        let of = |t: Type, about: &str| ObjectBuilder::new().schema_type(t).description(Some(about));
        let or_null = |inner: RefOr<Schema>, about: &str| -> RefOr<Schema> {
            Schema::OneOf(
                OneOfBuilder::new()
                    .item(ObjectBuilder::new().schema_type(Type::Null))
                    .item(inner)
                    .description(Some(about))
                    .build(),
            )
            .into()
        };
        let hash = |about: &str| of(Type::String, about).pattern(Some("^[0-9a-f]{16}$"));
        let codes = ObjectBuilder::new()
            .schema_type(Type::String)
            .enum_values(Some(Reason::CODES));
        let object = ObjectBuilder::new()
            .property(step, of(Type::Integer, "steps since the reset").minimum(Some(0)))
            .property(e2, of(Type::Number, "||e||^2 of the spec's feature"))
            .property(
                reason,
                or_null(codes.build().into(), "why the episode ended (null while it runs)"),
            )
            .property(
                detail,
                or_null(of(Type::String, "").build().into(), "what was lost or hit"),
            )
            .property(success, of(Type::Boolean, "whether the episode ended in success"))
            .property(
                clipped,
                of(Type::Boolean, "whether the action was outside its bounds and clipped"),
            )
            .property(
                arm,
                or_null(
                    Ref::from_schema_name(ArmReport::name()).into(),
                    "the arm's period (null for a free camera)",
                ),
            )
            .property(state, hash("FNV-1a of the plant state and the observation"))
            .property(spec, hash("the spec's hash"))
            .property(
                settle,
                or_null(
                    Ref::from_schema_name(SettleReport::name()).into(),
                    "v2, at the episode's end: how the true pose settled (null while it runs, and at v1)",
                ),
            );
        Self::KEYS
            .iter()
            .fold(object, |o, k| o.required(*k))
            .additional_properties(Some(utoipa::openapi::schema::AdditionalProperties::FreeForm(false)))
            .build()
            .into()
    }
}

#[cfg(feature = "schema")]
impl utoipa::ToSchema for Info {
    fn schemas(schemas: &mut Vec<(String, utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>)>) {
        use utoipa::{PartialSchema, ToSchema};
        schemas.push((ArmReport::name().into(), ArmReport::schema()));
        schemas.push((SettleReport::name().into(), SettleReport::schema()));
        <ArmReport as ToSchema>::schemas(schemas);
        <SettleReport as ToSchema>::schemas(schemas);
    }
}

/// One step's result.
#[derive(Clone, Debug)]
pub struct Step {
    pub obs: Observation,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The keys every transport builds its info from are the keys the info serialises with.
    #[test]
    fn the_info_keys_are_the_serialised_keys() {
        let keys = |v: serde_json::Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
        let arm = ArmReport {
            q: vec![0.0],
            q_dot: vec![0.0],
            q_dot_command: vec![0.0],
            joint_limits: vec![false],
            saturation: 1.0,
            manipulability: 0.1,
            cond_j: 2.0,
            collision: None,
        };
        let info = Info {
            step: 0,
            e2: 0.0,
            reason: None,
            is_success: false,
            action_clipped: false,
            arm: Some(arm.clone()),
            state_hash: 0,
            spec_hash: 0,
            settle: None,
        };
        let sorted = |k: &[&str]| {
            let mut k: Vec<String> = k.iter().map(|s| s.to_string()).collect();
            k.sort();
            k
        };
        assert_eq!(keys(serde_json::to_value(&info).unwrap()), sorted(&Info::KEYS));
        assert_eq!(keys(serde_json::to_value(&arm).unwrap()), sorted(&ArmReport::KEYS));
        let codes = [
            Reason::Success,
            Reason::TargetLost(String::new()),
            Reason::Collision(String::new()),
            Reason::Singular,
            Reason::TimeLimit,
        ]
        .map(|r| r.code());
        assert_eq!(codes, Reason::CODES);
    }
}
