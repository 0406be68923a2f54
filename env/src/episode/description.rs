//! What an env is, told by the env itself: spaces, reward, episode end and start distribution,
//! read from its spec and the definitions in `observation` and `reward`, so that the server, the
//! CLI and the Python package show one text and never restate it.
//!
//! Past 500 lines on purpose: the description's sections and their one text rendering, side by
//! side so that a field and its sentence change together.

use super::env::Env;
use super::observation::Reason;
use crate::plant::Dynamics;
use crate::scenario::describe_reward as reward_text;
use crate::scenario::{
    ActionSpec, DepthInfo, EnvSpec, InitialPoses, OutOfBounds, PlantSpec, Rotations, SettleSpec, fixes_orientation,
};
use serde::Serialize;
use std::fmt::Write;

/// An env described in the sections of gymnasium's classic-control docstrings.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Description {
    pub id: String,
    /// N of the id's `-vN` (None for a spec file whose id has none).
    pub version: Option<u32>,
    pub spec_hash: String,
    /// What is servoed, by what, seeing what.
    pub summary: String,
    pub observation: ObservationSpace,
    pub action: ActionSpace,
    pub reward: RewardDescription,
    /// Every way an episode ends, in the order `step` checks them.
    pub termination: Vec<Termination>,
    pub time_limit: TimeLimit,
    pub start: StartDistribution,
    /// What the controller's image and knowledge get wrong: pixel noise, calibration, depths,
    /// radius, latency.
    pub sensing: String,
    /// The spec's top-level fields and their values: what `config` may replace.
    pub arguments: Vec<Argument>,
}

/// One element of the observation or action vector.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Element {
    pub index: usize,
    pub name: String,
    pub unit: String,
    pub description: String,
}

/// A run of consecutive elements of the observation that mean one thing: s, s* or q.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ObservationBlock {
    pub name: String,
    /// Index of its first element in the vector.
    pub start: usize,
    pub len: usize,
    pub unit: String,
    pub meaning: String,
    /// Per-element bounds (finite).
    pub low: Vec<f64>,
    pub high: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ObservationSpace {
    /// `float32`.
    pub dtype: String,
    pub shape: Vec<usize>,
    pub blocks: Vec<ObservationBlock>,
    pub elements: Vec<Element>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ActionSpace {
    /// `camera_twist` or `joint_velocities`.
    pub kind: String,
    /// `float64`.
    pub dtype: String,
    pub shape: Vec<usize>,
    pub elements: Vec<Element>,
    /// Per-element bounds in physical units; the low bound is -high.
    pub high: Vec<f64>,
    /// `clip` or `reject`.
    pub out_of_bounds: String,
    /// What `out_of_bounds` does with an action outside its bounds.
    pub out_of_bounds_meaning: String,
    /// How a normalised action in [-1, 1] maps to physical units.
    pub normalisation: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct RewardDescription {
    /// The spec's reward version (`negative_error_v1`).
    pub name: String,
    pub formula: String,
    pub rationale: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Termination {
    /// The code `info.reason` carries (`success`, `target_lost`, ...).
    pub code: String,
    /// `terminated` or `truncated`.
    pub kind: String,
    pub when: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct TimeLimit {
    pub max_steps: usize,
    /// Seconds per step.
    pub dt: f64,
    pub seconds: f64,
}

/// The seeded distribution of initial poses, from the spec's `initial` and `desired`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct StartDistribution {
    /// c*To: the target in the desired camera frame (m, theta-u rad).
    pub desired_t: [f64; 3],
    pub desired_tu: [f64; 3],
    /// c*Tc's translation is uniform in +-this per axis (m).
    pub translation: [f64; 3],
    /// c*Tc's rotation has an angle of at most this (rad).
    pub rotation: f64,
    /// `axis_angle` (a uniform axis, the angle uniform in [0, rotation]), `uniform` (uniform
    /// over the rotations of angle at most `rotation`) or `optical_axis` (about the optical axis,
    /// the angle uniform in [-rotation, rotation]).
    pub orientation: String,
    /// Draws with the target less than this far inside the image border (px) are redrawn.
    pub margin: f64,
    /// The share of starts drawn near the visibility boundary, if asked for.
    pub near_boundary_share: Option<f64>,
    /// Such a start is not inside a border this much wider than `margin` (px).
    pub near_boundary_within: Option<f64>,
    /// Whether a start is kept only if ground-truth PBVS reaches the desired pose from it.
    pub certified: bool,
    /// Arm: each joint drawn uniform within this of its home angle (rad), in place of c*Tc.
    pub joint_spread: Option<Vec<f64>>,
    /// The share of joint-space starts with a joint within `near_limit` of a limit.
    pub near_limit_share: Option<f64>,
    /// rad.
    pub near_limit: Option<f64>,
    pub rejection: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Argument {
    pub name: String,
    /// Any JSON value (a number, a string, null, an object...): utoipa gives it a typeless schema.
    pub value: serde_json::Value,
}

/// Every termination reason in the order `step` checks them, each naming the next: the match is
/// exhaustive, so a new `Reason` does not compile until it is placed in this chain.
fn next_reason(r: &Reason) -> Option<Reason> {
    match r {
        Reason::Collision(_) => Some(Reason::TargetLost(String::new())),
        Reason::TargetLost(_) => Some(Reason::Singular),
        Reason::Singular => Some(Reason::Success),
        Reason::Success => Some(Reason::TimeLimit),
        Reason::TimeLimit => None,
    }
}

/// Every reason, in check order.
pub(crate) fn reasons() -> Vec<Reason> {
    std::iter::successors(Some(Reason::Collision(String::new())), next_reason).collect()
}

/// When `step` ends an episode for `r`, and whether it terminates or truncates it; success as
/// the spec judges it (v1's threshold, or v2's `settle`, on a target that `fixes` the whole pose
/// or not).
fn ending(r: &Reason, settle: Option<&SettleSpec>, fixes: bool) -> (&'static str, String) {
    if let (Reason::Success, Some(s)) = (r, settle) {
        let what = if fixes {
            format!(
                "the true camera pose within spec.settle.position = {} m and spec.settle.rotation = {} rad of the \
                 desired pose",
                number(s.position),
                number(s.rotation)
            )
        } else {
            format!(
                "the ball's true centre, in the camera frame, within spec.settle.position = {} m of where it is at \
                 the desired pose (a plain ball fixes no orientation)",
                number(s.position)
            )
        };
        return (
            "terminated",
            format!(
                "{what}, held for spec.settle.dwell = {} s; leaving restarts the dwell. Judged on the true pose, \
                 which neither the observation nor info shows while the episode runs",
                number(s.dwell)
            ),
        );
    }
    let (kind, when) = plain_ending(r);
    (kind, when.to_string())
}

fn plain_ending(r: &Reason) -> (&'static str, &'static str) {
    match r {
        Reason::Collision(_) => ("terminated", "a moving link of the arm touches the table or the target"),
        Reason::TargetLost(_) => (
            "terminated",
            "a point is behind the camera, outside the image or hidden, or the feature cannot be computed",
        ),
        Reason::Singular => (
            "terminated",
            "cond(J) of the arm's camera Jacobian exceeds spec.max_cond_j",
        ),
        Reason::Success => ("terminated", "||e||^2 < spec.threshold"),
        Reason::TimeLimit => ("truncated", "spec.max_steps steps"),
    }
}

/// Why a draw is redrawn, for the spec's initial poses.
fn rejection(i: &InitialPoses) -> String {
    let mut why = "a draw is redrawn when the target is not fully visible at least `margin` px inside the image \
                   border, or (arm) when the pose is out of reach, outside the joint limits or in contact"
        .to_string();
    if let Some(b) = i.near_boundary {
        why.push_str(&format!(
            "; a share {} of the starts must also see the target outside a border {} px wider",
            b.share, b.within
        ));
    }
    if let Some(j) = i.joints.as_ref().filter(|j| j.near_limit_share > 0.0) {
        why.push_str(&format!(
            "; a share {} of the starts must also have a joint within {} rad of one of its limits",
            j.near_limit_share,
            number(j.near_limit)
        ));
    }
    if i.certified {
        why.push_str("; a start is kept only if ground-truth PBVS reaches the desired pose from it");
    }
    why.push_str("; reset(seed) makes the draw reproducible, reset options may set the pose");
    why
}

/// The `kind` tag of a serialised spec field (`"s_sp"` of `{"kind": "s_sp"}`).
fn kind_of<T: Serialize>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v["kind"].as_str().map(String::from))
        .unwrap_or_default()
}

fn element(index: usize, name: &str, unit: &str, description: String) -> Element {
    Element {
        index,
        name: name.into(),
        unit: unit.into(),
        description,
    }
}

impl Description {
    pub fn of(env: &Env) -> Self {
        let spec = env.spec();
        let (low, high) = env.observation_bounds();
        let bounds = env.action_bounds();
        let (k, dof, n) = (low.len(), bounds.len(), env.feature_dim());
        let feature = kind_of(&spec.feature);
        let mut blocks = vec![
            ObservationBlock {
                name: "s".into(),
                start: 0,
                len: n,
                unit: "feature".into(),
                meaning: format!("{feature} at the current image"),
                low: low[..n].to_vec(),
                high: high[..n].to_vec(),
            },
            ObservationBlock {
                name: "s*".into(),
                start: n,
                len: n,
                unit: "feature".into(),
                meaning: format!("{feature} at the desired image (constant over an episode)"),
                low: low[n..2 * n].to_vec(),
                high: high[n..2 * n].to_vec(),
            },
        ];
        if k > 2 * n {
            blocks.push(ObservationBlock {
                name: "q".into(),
                start: 2 * n,
                len: k - 2 * n,
                unit: "rad".into(),
                meaning: "the arm's joint positions, within the joint limits".into(),
                low: low[2 * n..].to_vec(),
                high: high[2 * n..].to_vec(),
            });
        }
        let at = |i| format!("component {i} of {feature}");
        let mut observation = Vec::with_capacity(k);
        for i in 0..n {
            observation.push(element(
                i,
                &format!("s[{i}]"),
                "feature",
                format!("{} at the current image", at(i)),
            ));
        }
        for i in 0..n {
            observation.push(element(
                n + i,
                &format!("s*[{i}]"),
                "feature",
                format!("{} at the desired image", at(i)),
            ));
        }
        for i in 0..k - 2 * n {
            observation.push(element(
                2 * n + i,
                &format!("q[{i}]"),
                "rad",
                format!("position of joint {i}"),
            ));
        }
        let twist = dof == 6 && spec.action == ActionSpec::CameraTwist;
        let actions = if twist {
            ["v_x", "v_y", "v_z", "w_x", "w_y", "w_z"]
                .iter()
                .enumerate()
                .map(|(i, name)| {
                    let (unit, what) = if i < 3 { ("m/s", "linear") } else { ("rad/s", "angular") };
                    let axis = ["x", "y", "z"][i % 3];
                    element(
                        i,
                        name,
                        unit,
                        format!("{what} velocity of the camera along its own axis {axis}"),
                    )
                })
                .collect()
        } else {
            (0..dof)
                .map(|i| element(i, &format!("q_dot[{i}]"), "rad/s", format!("velocity of joint {i}")))
                .collect()
        };
        let out_of_bounds_meaning = match spec.out_of_bounds {
            OutOfBounds::Clip => "clipped to its bounds, and info.action_clipped set",
            OutOfBounds::Reject => "refused (the step does not happen)",
        };
        let reward = reward_text(spec.reward);
        let plant = match &spec.plant {
            PlantSpec::FreeCamera { .. } => "a free-flying camera (wTc <- wTc exp(v dt))".to_string(),
            PlantSpec::Arm(a) => match a.dynamics {
                Dynamics::Kinematic => "a camera on a 6-DOF arm whose joints track the commanded velocities exactly",
                Dynamics::Dynamic => {
                    "a camera on a 6-DOF arm driven by velocity motors within their torque limits, under gravity"
                }
            }
            .to_string(),
        };
        let camera = if spec.camera.xi == 0.0 {
            "perspective"
        } else {
            "central catadioptric"
        };
        let arguments = match serde_json::to_value(spec) {
            Ok(serde_json::Value::Object(m)) => m
                .into_iter()
                .filter(|(name, _)| name != "id")
                .map(|(name, value)| Argument { name, value })
                .collect(),
            _ => Vec::new(),
        };
        let i = &spec.initial;
        Self {
            id: spec.id.clone(),
            version: spec.id.rsplit_once("-v").and_then(|(_, v)| v.parse().ok()),
            spec_hash: format!("{:016x}", env.spec_hash()),
            summary: format!(
                "The plant: {plant}. The target: {} (seen by a {camera} camera, {} x {} px). The task: \
                 servo the visual feature {feature} to s*, its value at the desired pose c*To. Each step \
                 lasts {} s.",
                kind_of(&spec.target),
                spec.camera.width,
                spec.camera.height,
                spec.dt()
            ),
            observation: ObservationSpace {
                dtype: "float32".into(),
                shape: vec![k],
                blocks,
                elements: observation,
            },
            action: ActionSpace {
                kind: kind_of(&spec.action),
                dtype: "float64".into(),
                shape: vec![dof],
                elements: actions,
                high: bounds,
                out_of_bounds: serde_json::to_value(spec.out_of_bounds)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                out_of_bounds_meaning: out_of_bounds_meaning.into(),
                normalisation: "a normalised action a in [-1, 1] (the Python package's default) is a * high, \
                                component by component; HTTP and the Rust env take physical units"
                    .into(),
            },
            reward: RewardDescription {
                name: kind_of(&spec.reward),
                formula: reward.formula.into(),
                rationale: reward.rationale.into(),
            },
            termination: reasons()
                .iter()
                .map(|r| {
                    let (kind, when) = ending(r, spec.settle.as_ref(), fixes_orientation(&spec.target));
                    Termination {
                        code: r.code().into(),
                        kind: kind.into(),
                        when,
                    }
                })
                .collect(),
            time_limit: TimeLimit {
                max_steps: spec.max_steps,
                dt: spec.dt(),
                seconds: spec.max_steps as f64 * spec.dt(),
            },
            start: StartDistribution {
                desired_t: spec.desired.t,
                desired_tu: spec.desired.tu,
                translation: i.translation,
                rotation: i.rotation,
                orientation: match i.orientation {
                    Rotations::AxisAngle => "axis_angle",
                    Rotations::Uniform => "uniform",
                    Rotations::OpticalAxis => "optical_axis",
                }
                .into(),
                margin: i.margin,
                near_boundary_share: i.near_boundary.map(|b| b.share),
                near_boundary_within: i.near_boundary.map(|b| b.within),
                certified: i.certified,
                joint_spread: i.joints.as_ref().map(|j| j.spread.clone()),
                near_limit_share: i.joints.as_ref().map(|j| j.near_limit_share),
                near_limit: i.joints.as_ref().map(|j| j.near_limit),
                rejection: rejection(i),
            },
            sensing: sensing(spec),
            arguments,
        }
    }

    /// The description as markdown, in the sections of gymnasium's classic-control docstrings.
    pub fn text(&self) -> String {
        let mut t = String::new();
        // Writing to a String cannot fail.
        let _ = self.write_text(&mut t);
        t
    }

    fn write_text(&self, t: &mut String) -> std::fmt::Result {
        let fmt = |x: &[f64]| x.iter().map(|v| number(*v)).collect::<Vec<_>>().join(", ");
        let argument = |name: &str| {
            self.arguments
                .iter()
                .find(|a| a.name == name)
                .map_or_else(|| "-".to_string(), |a| a.value.to_string())
        };
        writeln!(t, "# {} (spec {})\n", self.id, self.spec_hash)?;
        writeln!(t, "## Description\n\n{}\n", self.summary)?;
        let a = &self.action;
        writeln!(t, "## Action Space\n")?;
        writeln!(
            t,
            "Box(-high, high, ({},), {}): {}, high = [{}]. An action outside its bounds is {}; {}.\n",
            a.shape[0],
            a.dtype,
            a.kind,
            fmt(&a.high),
            a.out_of_bounds_meaning,
            a.normalisation
        )?;
        writeln!(t, "| index | name | unit | bound | meaning |\n|---|---|---|---|---|")?;
        for (e, h) in a.elements.iter().zip(&a.high) {
            writeln!(
                t,
                "| {} | {} | {} | ±{h:.6} | {} |",
                e.index, e.name, e.unit, e.description
            )?;
        }
        let o = &self.observation;
        writeln!(t, "\n## Observation Space\n")?;
        writeln!(
            t,
            "Box(low, high, ({},), {}): the concatenation of the blocks below.\n",
            o.shape[0], o.dtype
        )?;
        writeln!(
            t,
            "| block | indices | unit | meaning | low | high |\n|---|---|---|---|---|---|"
        )?;
        for b in &o.blocks {
            writeln!(
                t,
                "| {} | {}..{} | {} | {} | [{}] | [{}] |",
                b.name,
                b.start,
                b.start + b.len,
                b.unit,
                b.meaning,
                fmt(&b.low),
                fmt(&b.high)
            )?;
        }
        let r = &self.reward;
        writeln!(
            t,
            "\n## Rewards\n\n`{}`: {}.\n\nWhy: {}.\n",
            r.name, r.formula, r.rationale
        )?;
        let s = &self.start;
        let (angle, degrees) = (number(s.rotation), number(s.rotation.to_degrees()));
        let rotation = match s.orientation.as_str() {
            "uniform" => format!("a rotation uniform over those of angle at most {angle} rad ({degrees} deg)"),
            "optical_axis" => {
                format!("a rotation about the optical axis by an angle uniform in ±{angle} rad (±{degrees} deg)")
            }
            _ => format!(
                "a rotation by an angle uniform in [0, {angle}] rad ({degrees} deg) about a uniformly random axis"
            ),
        };
        let drawn = match &s.joint_spread {
            Some(spread) => format!(
                "The initial joint angles are drawn each uniform within ±[{}] rad of home, clipped to the limits",
                fmt(spread)
            ),
            None => format!(
                "The initial camera pose c*Tc is drawn with t uniform in ±[{}] m per axis and {rotation}",
                fmt(&s.translation)
            ),
        };
        writeln!(
            t,
            "## Starting State\n\nThe desired pose c*To is t = [{}] m, theta-u = [{}] rad. {drawn}; {} (margin = {} px).\n",
            fmt(&s.desired_t),
            fmt(&s.desired_tu),
            s.rejection,
            number(s.margin)
        )?;
        writeln!(t, "## Sensing\n\n{}\n", self.sensing)?;
        writeln!(
            t,
            "## Episode End\n\nIn this order, after each step (info.reason gives the code):\n"
        )?;
        for e in &self.termination {
            writeln!(t, "- `{}` ({}): {}", e.code, e.kind, e.when)?;
        }
        let l = &self.time_limit;
        let success = if self.arguments.iter().any(|a| a.name == "settle") {
            format!("settle = {} (threshold, v1's, is not read)", argument("settle"))
        } else {
            format!("threshold = {}", argument("threshold"))
        };
        writeln!(
            t,
            "\nHere {success}, max_cond_j = {}, and max_steps = {} steps of {} s ({} s); a target \
             farther than max_range = {} m is lost too.\n",
            argument("max_cond_j"),
            l.max_steps,
            l.dt,
            l.seconds,
            argument("max_range")
        )?;
        writeln!(
            t,
            "## Arguments\n\nA session's or a Python env's `config` replaces any of these top-level spec \
             fields (the spec hash then changes):\n"
        )?;
        for arg in &self.arguments {
            writeln!(t, "- `{}` = `{}`", arg.name, arg.value)?;
        }
        writeln!(t, "\n## Version History\n")?;
        match self.version {
            Some(1) => writeln!(
                t,
                "- v1: the first version: success at the first step with ||e||^2 below spec.threshold."
            ),
            Some(2) => writeln!(
                t,
                "- v1: success at the first step with ||e||^2 below spec.threshold: a touch, judged in the \
                 feature's own space, which a policy can make while passing through (it stays registered \
                 unchanged).\n- v2: success when the true pose has settled at the desired pose (spec.settle), \
                 the settle_v2 reward. The tolerance is 1 mm and 0.5 deg: the laws and ground-truth PBVS \
                 come far inside it on the ideal loop (||e||^2 falls to 1e-9 and below), while v1's band \
                 lets a camera stop 2 to 49 mm away; the dwell of 1 s outlasts the oscillation a high gain \
                 starts under latency."
            ),
            Some(v) => writeln!(
                t,
                "- v{v}: the current version; v1 to v{} stay registered unchanged.",
                v - 1
            ),
            None => writeln!(t, "- unversioned (a spec file's id)."),
        }
    }
}

/// What the controller is given, said from the spec's noise, calibration, depths,
/// perturbations and fixed errors.
fn sensing(spec: &EnvSpec) -> String {
    let mut parts = Vec::new();
    parts.push(match spec.pixel_noise {
        0.0 => "Pixel coordinates are exact".to_string(),
        n => format!(
            "Pixel coordinates carry Gaussian noise of {} px standard deviation (success and reward read \
             the image without it)",
            number(n)
        ),
    });
    if let Some(e) = spec.calibration_error {
        parts.push(format!(
            "the image is read with intrinsics off by relative errors p_x {}, p_y {}, u_0 {}, v_0 {}",
            number(e.px),
            number(e.py),
            number(e.u0),
            number(e.v0)
        ));
    }
    parts.push(
        match spec.depths {
            DepthInfo::True => "the point depths given are the true ones at the current pose",
            DepthInfo::Desired => "the point depths given are those at the desired pose, all episode long",
        }
        .to_string(),
    );
    if let Some(p) = spec.perturbations {
        let c = p.calibration;
        parts.push(format!(
            "each episode draws its own miscalibration (relative errors uniform in ±{} on p_x, ±{} on p_y, \
             ±{} on u_0, ±{} on v_0), the sphere radius the controller is told (R^/R log-uniform in \
             [1/{r}, {r}]) and the image's latency ({} to {} periods, uniform); every command is applied {} \
             period(s) after it is sent, zero before the first arrives",
            number(c.px),
            number(c.py),
            number(c.u0),
            number(c.v0),
            p.image_latency[0],
            p.image_latency[1],
            p.command_latency,
            r = number(p.radius),
        ));
    }
    if let Some(f) = spec.fixed_errors {
        let angle = f.hand_eye.iter().map(|x| x * x).sum::<f64>().sqrt();
        parts.push(format!(
            "in every episode alike, commands are applied {} period(s) late, camera twists move the camera in a \
             frame turned by {}° (a hand-eye error, theta-u [{}, {}, {}] rad), and every depth and radius \
             the controller is told is off by {}%",
            f.command_latency,
            number(angle.to_degrees()),
            number(f.hand_eye[0]),
            number(f.hand_eye[1]),
            number(f.hand_eye[2]),
            number(100.0 * f.depth),
        ));
    }
    format!("{}.", parts.join("; "))
}

/// A number for the text: at most 6 decimals, without trailing zeros.
fn number(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{env_ids, make_spec};

    /// Every `Reason` the episode can end with: an exhaustive match, so that a new variant must
    /// be added here, where the test below then checks that the description lists it.
    fn every_reason() -> Vec<Reason> {
        let all = [
            Reason::Success,
            Reason::TargetLost(String::new()),
            Reason::Collision(String::new()),
            Reason::Singular,
            Reason::TimeLimit,
        ];
        for r in &all {
            match r {
                Reason::Success
                | Reason::TargetLost(_)
                | Reason::Collision(_)
                | Reason::Singular
                | Reason::TimeLimit => {}
            }
        }
        all.to_vec()
    }

    #[test]
    fn termination_codes_are_the_reasons_codes_in_check_order() {
        let env = Env::new(make_spec("Sphere-Arm-v1").unwrap()).unwrap();
        let d = Description::of(&env);
        let codes: Vec<&str> = d.termination.iter().map(|t| t.code.as_str()).collect();
        let mut listed = codes.clone();
        listed.sort();
        let mut expected: Vec<&str> = every_reason().iter().map(Reason::code).collect();
        expected.sort();
        assert_eq!(listed, expected);
        // The order `Env::step` checks them in.
        assert_eq!(codes, ["collision", "target_lost", "singular", "success", "time_limit"]);
        let kinds: Vec<&str> = d.termination.iter().map(|t| t.kind.as_str()).collect();
        assert_eq!(
            kinds,
            ["terminated", "terminated", "terminated", "terminated", "truncated"]
        );
    }

    #[test]
    fn blocks_and_elements_cover_the_observation_and_action_vectors() {
        for id in env_ids() {
            let env = Env::new(make_spec(&id).unwrap()).unwrap();
            let d = Description::of(&env);
            let (low, high) = env.observation_bounds();
            assert_eq!(d.observation.shape, [low.len()], "{id}");
            assert_eq!(d.observation.elements.len(), low.len(), "{id}");
            let (mut l, mut h, mut next) = (Vec::new(), Vec::new(), 0);
            for b in &d.observation.blocks {
                assert_eq!(b.start, next, "{id}: {}", b.name);
                assert_eq!((b.low.len(), b.high.len()), (b.len, b.len), "{id}: {}", b.name);
                next += b.len;
                l.extend(&b.low);
                h.extend(&b.high);
            }
            let k = low.len();
            assert_eq!((l, h), (low, high), "{id}");
            let names: Vec<&str> = d.observation.blocks.iter().map(|b| b.name.as_str()).collect();
            let arm = env.arm_dof().is_some();
            assert_eq!(
                names,
                if arm { &["s", "s*", "q"][..] } else { &["s", "s*"][..] },
                "{id}"
            );
            assert_eq!(d.action.high, env.action_bounds(), "{id}");
            assert_eq!(d.action.elements.len(), d.action.high.len(), "{id}");
            for (i, e) in d.observation.elements.iter().chain(&d.action.elements).enumerate() {
                let index = if i < k { i } else { i - k };
                assert_eq!(e.index, index, "{id}: {}", e.name);
            }
        }
    }

    #[test]
    fn the_start_and_time_limit_are_the_specs() {
        let mut spec = make_spec("ThreePoints-FreeCamera-v1").unwrap();
        spec.initial.translation = [0.01, 0.02, 0.03];
        spec.initial.rotation = 0.25;
        spec.max_steps = 77;
        let d = Description::of(&Env::new(spec.clone()).unwrap());
        assert_eq!(d.start.translation, [0.01, 0.02, 0.03]);
        assert_eq!(d.start.rotation, 0.25);
        assert_eq!(d.start.margin, spec.initial.margin);
        assert_eq!(d.start.orientation, "axis_angle");
        assert_eq!((d.start.near_boundary_share, d.start.certified), (None, false));
        assert_eq!(d.start.desired_t, spec.desired.t);
        assert_eq!(d.time_limit.max_steps, 77);
        assert_eq!(d.time_limit.seconds, 77.0 * 0.04);
        assert_eq!(d.version, Some(1));
        let max_steps = d.arguments.iter().find(|a| a.name == "max_steps").unwrap();
        assert_eq!(max_steps.value, serde_json::json!(77));
        assert!(d.arguments.iter().all(|a| a.name != "id"));
    }

    #[test]
    fn the_text_has_every_section_and_every_termination_code() {
        let d = Description::of(&Env::new(make_spec("CCTarget-ArmDynamic-v1").unwrap()).unwrap());
        let text = d.text();
        let mut at = 0;
        for section in [
            "## Description",
            "## Action Space",
            "## Observation Space",
            "## Rewards",
            "## Starting State",
            "## Sensing",
            "## Episode End",
            "## Arguments",
            "## Version History",
        ] {
            let i = text[at..]
                .find(section)
                .unwrap_or_else(|| panic!("{section} missing or out of order"));
            at += i;
        }
        for t in &d.termination {
            assert!(
                text.contains(&format!("- `{}` ({}): {}", t.code, t.kind, t.when)),
                "{}",
                t.code
            );
        }
        assert!(text.contains(&d.reward.formula));
        let q = d.observation.blocks.last().unwrap();
        assert_eq!(q.name, "q");
        assert!(
            text.contains(&format!("| q | {}..{} | rad |", q.start, q.start + 6)),
            "{text}"
        );
        assert!(text.contains("threshold = 0.0001, max_cond_j = 10000.0"), "{text}");
    }
}
