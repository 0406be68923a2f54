//! The native half of the `servoarena` Python package: the Rust env behind a small pyo3 class.
//! Physics runs with the GIL released; observations come back as fresh float32 arrays.
//!
//! About 500 lines: the three native classes (env, vector env, baseline), the action readers
//! they share and the built-in runs a Ray sweep fans out; each method is a thin call into the env crate (infos are built in `info`).

mod info;
#[cfg(feature = "bench")]
mod timing;

use info::{VectorInfos, VectorStepResult, array, hex, info_dict, rows};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyDict, PyString};
use servoarena_env::eval::{Builtin, PUBLIC_SEED_BASE, RunResults, all_baselines, point_key, points_of};
use servoarena_env::{
    control::{Controller, Task},
    episode::{ActionFault, Description, Env, EnvError, Info, ResetOptions, finite_action},
    scenario::{Axis, EnvSpec, env_ids as ids, id_parts, make_spec_with},
    vector::{Autoreset, MAX_MEMBERS, VectorEnv, VectorError},
};

fn err(e: EnvError) -> PyErr {
    match e {
        EnvError::NotReset | EnvError::EpisodeOver => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

fn vector_err(e: VectorError) -> PyErr {
    match e {
        VectorError::Member(_, EnvError::NotReset | EnvError::EpisodeOver)
        | VectorError::NotReset
        | VectorError::EpisodeOver(_) => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The registered spec of `env_id` with `config_json`'s top-level fields replaced.
fn spec_of(env_id: &str, config_json: Option<&str>) -> PyResult<EnvSpec> {
    let patch = config_json
        .map(serde_json::from_str)
        .transpose()
        .map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
    make_spec_with(env_id, patch).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn options_of(options_json: Option<&str>) -> PyResult<ResetOptions> {
    match options_json {
        None => Ok(ResetOptions::default()),
        Some(t) => serde_json::from_str(t).map_err(|e| PyValueError::new_err(format!("options: {e}"))),
    }
}

/// What `step` gives Python: (obs, reward, terminated, truncated, info).
type StepResult<'py> = (Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyDict>);

/// One env; `config_json` replaces top-level fields of the registered spec.
#[pyclass(module = "servoarena._native")]
struct NativeEnv {
    env: Env,
    /// What `step` multiplies an action by: the action bounds for a normalised action space.
    scale: Option<Vec<f64>>,
    /// The spec hash as info gives it, made once.
    spec_hash: Py<PyString>,
    /// After `close`, every call that would move the env is refused.
    closed: bool,
}

/// What a closed env answers.
fn closed_err() -> PyErr {
    PyRuntimeError::new_err("the env is closed")
}

/// An action from Python: a float32 or float64 array, or a sequence of numbers, times `scale`.
/// Text and bytes are not sequences of numbers, though Python iterates them.
fn action_of(action: &Bound<'_, PyAny>, scale: Option<&[f64]>) -> PyResult<Vec<f64>> {
    let refused = || PyValueError::new_err("an action is a 1-D array or sequence of numbers");
    let mut a: Vec<f64> = if let Ok(x) = action.cast::<PyArray1<f32>>() {
        x.readonly().as_array().iter().map(|v| f64::from(*v)).collect()
    } else if let Ok(x) = action.cast::<PyArray1<f64>>() {
        x.readonly().as_array().to_vec()
    } else if action.is_instance_of::<PyString>()
        || action.is_instance_of::<PyBytes>()
        || action.is_instance_of::<PyByteArray>()
    {
        return Err(refused());
    } else {
        action.extract::<Vec<f64>>().map_err(|_| refused())?
    };
    if let Some(scale) = scale {
        scale_action(&mut a, scale)?;
    }
    Ok(a)
}

/// n actions from Python: an n x k float32 or float64 array, or anything numpy reads as one,
/// times `scale`.
fn actions_of<'py>(py: Python<'py>, actions: &Bound<'py, PyAny>, scale: Option<&[f64]>) -> PyResult<Vec<Vec<f64>>> {
    let mut rows: Vec<Vec<f64>> = if let Ok(x) = actions.cast::<PyArray2<f32>>() {
        let x = x.readonly();
        x.as_array()
            .rows()
            .into_iter()
            .map(|r| r.iter().map(|v| f64::from(*v)).collect())
            .collect()
    } else if let Ok(x) = actions.cast::<PyArray2<f64>>() {
        x.readonly().as_array().rows().into_iter().map(|r| r.to_vec()).collect()
    } else {
        // Nested lists, another dtype: as numpy.asarray(actions, float64) reads them.
        let refused = |_| PyValueError::new_err("actions are an n x k array of numbers");
        let x = py
            .import(intern!(py, "numpy"))?
            .call_method1(intern!(py, "asarray"), (actions, intern!(py, "float64")))
            .map_err(refused)?;
        let x: PyReadonlyArray2<'py, f64> = x.extract().map_err(refused)?;
        x.as_array().rows().into_iter().map(|r| r.to_vec()).collect()
    };
    if let Some(k) = scale {
        for a in &mut rows {
            scale_action(a, k)?;
        }
    }
    Ok(rows)
}

/// An action as the in-process env reads it (`scale` for a normalised one), checked finite: the
/// remote env sends what this gives, so that both transports take and refuse the same actions
/// (JSON has no NaN or infinity to send).
#[pyfunction]
#[pyo3(signature = (action, scale=None))]
fn action_vector(action: &Bound<'_, PyAny>, scale: Option<Vec<f64>>) -> PyResult<Vec<f64>> {
    let a = action_of(action, scale.as_deref())?;
    finite_action(&a).map_err(err)?;
    Ok(a)
}

/// `action_vector` for a vector env's n actions.
#[pyfunction]
#[pyo3(signature = (actions, scale=None))]
fn action_rows<'py>(py: Python<'py>, actions: &Bound<'py, PyAny>, scale: Option<Vec<f64>>) -> PyResult<Vec<Vec<f64>>> {
    let rows = actions_of(py, actions, scale.as_deref())?;
    for (j, a) in rows.iter().enumerate() {
        finite_action(a).map_err(|e| vector_err(VectorError::Member(j, e)))?;
    }
    Ok(rows)
}

/// A normalised action times the bounds, refused when its length is not theirs.
fn scale_action(a: &mut [f64], scale: &[f64]) -> PyResult<()> {
    if a.len() != scale.len() {
        // The env's refusal, word for word, so that both transports refuse alike.
        let fault = ActionFault::Length {
            expected: scale.len(),
            got: a.len(),
        };
        return Err(err(fault.into()));
    }
    a.iter_mut().zip(scale).for_each(|(x, k)| *x *= k);
    Ok(())
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (env_id, config_json=None))]
    fn new(py: Python<'_>, env_id: &str, config_json: Option<&str>) -> PyResult<Self> {
        let env = Env::new(spec_of(env_id, config_json)?).map_err(err)?;
        let spec_hash = hex(py, env.spec_hash()).unbind();
        Ok(Self {
            env,
            scale: None,
            spec_hash,
            closed: false,
        })
    }

    /// The spec as JSON.
    fn spec_json(&self) -> String {
        serde_json::to_string(self.env.spec()).unwrap_or_default()
    }

    fn spec_hash(&self) -> String {
        format!("{:016x}", self.env.spec_hash())
    }

    /// The current episode's last observation vector (None before the first reset).
    fn last_observation<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.env.last_observation().map(|o| array(py, &o.vector()))
    }

    /// What `render` draws, as JSON (`Env::frame`, as GET /v1/sessions/{id}/frame gives it).
    fn frame_json(&self) -> PyResult<String> {
        if self.closed {
            return Err(closed_err());
        }
        let frame = self
            .env
            .frame()
            .ok_or_else(|| PyRuntimeError::new_err("call reset before render"))?;
        serde_json::to_string(&frame).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The control period (s): one step.
    fn dt(&self) -> f64 {
        self.env.spec().dt()
    }

    /// (low, high) of the observation vector.
    fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.env.observation_bounds()
    }

    /// Per-component bounds of an action (symmetric).
    fn action_bounds(&self) -> Vec<f64> {
        self.env.action_bounds()
    }

    /// (obs, info).
    #[pyo3(signature = (seed=None, options_json=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        options_json: Option<&str>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        if self.closed {
            return Err(closed_err());
        }
        let options = options_of(options_json)?;
        let env = &mut self.env;
        let (obs, info) = py.detach(|| env.reset(seed, &options)).map_err(err)?;
        Ok((array(py, &obs.vector()), info_dict(py, &info, self.spec_hash.bind(py))?))
    }

    /// Makes `step` take normalised actions: each component is multiplied by `scale` (the
    /// bounds); None for physical units.
    #[pyo3(signature = (scale=None))]
    fn set_action_scale(&mut self, scale: Option<Vec<f64>>) -> PyResult<()> {
        if scale
            .as_ref()
            .is_some_and(|s| s.len() != self.env.action_bounds().len())
        {
            return Err(PyValueError::new_err("one scale per action component"));
        }
        self.scale = scale;
        Ok(())
    }

    /// (obs, reward, terminated, truncated, info) for an action (physical units unless a scale
    /// was set), a float32/float64 array or a sequence.
    fn step<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<StepResult<'py>> {
        if self.closed {
            return Err(closed_err());
        }
        let a = action_of(action, self.scale.as_deref())?;
        let env = &mut self.env;
        let s = py.detach(|| env.step(&a)).map_err(err)?;
        Ok((
            array(py, &s.obs.vector()),
            s.reward,
            s.terminated,
            s.truncated,
            info_dict(py, &s.info, self.spec_hash.bind(py))?,
        ))
    }

    /// Refuses every later reset, step and frame (as a closed remote env does).
    fn close(&mut self) {
        self.closed = true;
    }
}

/// n envs of one id stepped together (members in parallel, the GIL released), with one of
/// gymnasium's autoreset modes: the same code as the server's batches.
#[pyclass(module = "servoarena._native")]
struct NativeVectorEnv {
    envs: VectorEnv,
    /// What `step` multiplies each action by (the bounds, for normalised actions).
    scale: Option<Vec<f64>>,
    /// What the members' infos share from step to step.
    infos: VectorInfos,
    /// The length of an observation (the bounds behind it take a feature's ranges to compute).
    obs_len: usize,
    /// After `close`, every call that would move the members is refused.
    closed: bool,
}

/// What a vector reset gives Python: (obs n x m, a dict per member or None outside the mask).
type VectorResetResult<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>);

#[pymethods]
impl NativeVectorEnv {
    #[new]
    #[pyo3(signature = (env_id, n, autoreset_mode="next_step", config_json=None))]
    fn new(py: Python<'_>, env_id: &str, n: usize, autoreset_mode: &str, config_json: Option<&str>) -> PyResult<Self> {
        let mode: Autoreset = serde_json::from_value(serde_json::Value::String(autoreset_mode.into()))
            .map_err(|_| PyValueError::new_err("autoreset_mode must be next_step, same_step or disabled"))?;
        let mut envs = VectorEnv::new(spec_of(env_id, config_json)?, n, mode).map_err(err)?;
        // A Python loop steps back to back: keep a worker awake between steps.
        envs.keep_warm(true);
        let first = &envs.envs()[0];
        let infos = VectorInfos::new(py, n, first.arm_dof(), &hex(py, first.spec_hash()))?;
        let obs_len = first.observation_bounds().0.len();
        Ok(Self {
            envs,
            scale: None,
            infos,
            obs_len,
            closed: false,
        })
    }

    /// (obs n x m, infos: a dict per member, None where the mask left it).
    #[pyo3(signature = (seeds=None, seed=None, options_json=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
        seed: Option<u64>,
        options_json: Option<&str>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<VectorResetResult<'py>> {
        if self.closed {
            return Err(closed_err());
        }
        let options = options_of(options_json)?;
        let envs = &mut self.envs;
        let out = py
            .detach(|| {
                let seeds = envs.seeds(seeds.as_deref(), seed)?;
                envs.reset(&seeds, &options, mask.as_deref())
            })
            .map_err(vector_err)?;
        let m = self.obs_len;
        let infos: Vec<Option<&Info>> = out.iter().map(|(_, i)| i.as_ref()).collect();
        let infos = self.infos.batch(py, &infos)?;
        Ok((rows(py, out.iter().map(|(o, _)| o.as_slice()), m), infos))
    }

    fn spec_hash(&self) -> String {
        format!("{:016x}", self.envs.envs()[0].spec_hash())
    }

    /// (low, high) of one member's observation vector.
    fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.envs.envs()[0].observation_bounds()
    }

    /// Per-component bounds of one member's action (symmetric).
    fn action_bounds(&self) -> Vec<f64> {
        self.envs.envs()[0].action_bounds()
    }

    /// Makes `step` take normalised actions (times `scale`, the bounds); None for physical units.
    #[pyo3(signature = (scale=None))]
    fn set_action_scale(&mut self, scale: Option<Vec<f64>>) -> PyResult<()> {
        if scale
            .as_ref()
            .is_some_and(|s| s.len() != self.envs.envs()[0].action_bounds().len())
        {
            return Err(PyValueError::new_err("one scale per action component"));
        }
        self.scale = scale;
        Ok(())
    }

    /// Whether the crew's workers stay awake for 0.3 ms after each step, ready for the next one
    /// (on by default); off, they park after each step.
    fn set_keep_warm(&mut self, on: bool) {
        self.envs.keep_warm(on);
    }

    /// The most threads a step uses, the caller's included (0: every core's).
    fn set_num_threads(&mut self, n: usize) {
        self.envs.set_threads(n);
    }

    /// The threads a step uses.
    #[getter]
    fn num_threads(&self) -> usize {
        self.envs.threads()
    }

    /// One step of every member; actions n x k (a float32 or float64 array, or anything numpy
    /// reads as one), physical units unless a scale was set.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<VectorStepResult<'py>> {
        if self.closed {
            return Err(closed_err());
        }
        let actions = actions_of(py, actions, self.scale.as_deref())?;
        let (envs, infos, m) = (&mut self.envs, &self.infos, self.obs_len);
        // The step's arrays are made while the other cores step their members.
        let mut blank = None;
        let members = py
            .detach(|| envs.step_while(&actions, || blank = Some(Python::attach(|py| infos.blank_step(py, m)))))
            .map_err(vector_err)?;
        blank.expect("made while the members stepped")?.fill(py, infos, members)
    }

    /// Refuses every later reset and step (as a closed remote vector env does).
    fn close(&mut self) {
        self.closed = true;
    }
}

/// A built-in controller (a servo law of the papers, or `zero`) acting on an in-process env.
/// The law needs the image and the depths, which the observation vector does not carry, so it
/// reads them from the env.
#[pyclass(module = "servoarena._native", unsendable)]
struct NativeBaseline {
    controller: Box<dyn Controller>,
}

#[pymethods]
impl NativeBaseline {
    #[new]
    fn new(name: &str, env: PyRef<'_, NativeEnv>) -> PyResult<Self> {
        let controller = Builtin::parse(name, env.env.spec())
            .map_err(PyValueError::new_err)?
            .controller();
        Ok(Self { controller })
    }

    fn name(&self) -> String {
        self.controller.name()
    }

    /// The action (physical units) for the env's current observation; `new_episode` tells the
    /// controller a reset happened (it is taught the desired image then).
    fn act(&mut self, env: PyRef<'_, NativeEnv>, new_episode: bool) -> PyResult<Vec<f64>> {
        let env = &env.env;
        let obs = env
            .last_observation()
            .ok_or_else(|| PyRuntimeError::new_err("call reset before asking the baseline for an action"))?;
        if new_episode {
            let bounds = env.action_bounds();
            let task = Task::of(env, &bounds).ok_or_else(|| PyRuntimeError::new_err("no episode"))?;
            self.controller.reset(&task).map_err(PyValueError::new_err)?;
        }
        self.controller.act(obs).map_err(PyValueError::new_err)
    }
}

/// Every registered env id.
#[pyfunction]
fn env_ids() -> Vec<String> {
    ids()
}

/// `{"target", "plant", "tier", "version"}` of a registered id (`tier` None for the base
/// scenario).
#[pyfunction]
fn env_id_parts<'py>(py: Python<'py>, env_id: &str) -> PyResult<Bound<'py, PyDict>> {
    let p = id_parts(env_id).ok_or_else(|| PyValueError::new_err(format!("unknown env id {env_id:?}")))?;
    let d = PyDict::new(py);
    d.set_item("target", p.target)?;
    d.set_item("plant", p.plant)?;
    d.set_item("tier", p.tier)?;
    d.set_item("version", p.version)?;
    Ok(d)
}

/// The largest seed a reset of `members` envs takes (member i gets seed + i).
#[pyfunction]
fn max_seed(members: usize) -> u64 {
    servoarena_env::vector::max_seed(members)
}

/// The built-in variants `servoarena eval --all-baselines` runs on `env_id`, by name.
#[pyfunction]
fn builtin_variants(env_id: &str) -> PyResult<Vec<String>> {
    let spec = spec_of(env_id, None)?;
    Ok(all_baselines(&spec).iter().map(Builtin::id).collect())
}

/// The built-in `controller` over the first `episodes` episodes of `env_id`'s public suite (at
/// the envelope point `envelope`, if given), scored as `servoarena eval` scores them, on this thread with the GIL released: the JSON run that
/// `servoarena eval --results` checks and stores.
#[pyfunction]
#[pyo3(signature = (env_id, controller, episodes, envelope=None))]
fn evaluate_builtin(
    py: Python<'_>,
    env_id: &str,
    controller: &str,
    episodes: usize,
    envelope: Option<&str>,
) -> PyResult<String> {
    let run = py
        .detach(|| RunResults::compute(env_id, controller, episodes, envelope))
        .map_err(PyValueError::new_err)?;
    serde_json::to_string(&run).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The points of a base id's envelope on `axes` (every axis when empty), in the order an
/// envelope evaluation runs them: each point's name and the `config` (JSON: the spec's
/// top-level fields it changes) that makes its env from the base id.
#[pyfunction]
fn envelope_points(env_id: &str, axes: Vec<String>) -> PyResult<Vec<(String, String)>> {
    let base = spec_of(env_id, None)?;
    let axes: Vec<Axis> = match axes.is_empty() {
        true => Axis::ALL.to_vec(),
        false => axes
            .iter()
            .map(|a| Axis::parse(a))
            .collect::<Result<_, _>>()
            .map_err(PyValueError::new_err)?,
    };
    let fields = |spec: &EnvSpec| match serde_json::to_value(spec) {
        Ok(serde_json::Value::Object(m)) => Ok(m),
        _ => Err(PyRuntimeError::new_err("a spec serialises to an object")),
    };
    let before = fields(&base)?;
    points_of(&axes)
        .iter()
        .map(|p| {
            let spec = p.apply(&base).map_err(|e| PyValueError::new_err(e.to_string()))?;
            let changed: serde_json::Map<String, serde_json::Value> = fields(&spec)?
                .into_iter()
                .filter(|(k, v)| before.get(k) != Some(v))
                .collect();
            Ok((point_key(p), serde_json::Value::Object(changed).to_string()))
        })
        .collect()
}

/// The env a spec (JSON) builds, as it describes itself: (the JSON the server's
/// GET /v1/envs/{id} gives as `description`, the text `servoarena envs --full` prints).
#[pyfunction]
fn describe(spec_json: &str) -> PyResult<(String, String)> {
    let spec = EnvSpec::from_json(spec_json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let d = Description::of(&Env::new(spec).map_err(err)?);
    let json = serde_json::to_string(&d).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok((json, d.text()))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeVectorEnv>()?;
    m.add_class::<NativeBaseline>()?;
    m.add_function(wrap_pyfunction!(env_ids, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(action_vector, m)?)?;
    m.add_function(wrap_pyfunction!(action_rows, m)?)?;
    m.add_function(wrap_pyfunction!(env_id_parts, m)?)?;
    m.add_function(wrap_pyfunction!(max_seed, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_variants, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_builtin, m)?)?;
    m.add_function(wrap_pyfunction!(envelope_points, m)?)?;
    m.add("MAX_MEMBERS", MAX_MEMBERS)?;
    m.add("PUBLIC_SEED_BASE", PUBLIC_SEED_BASE)?;
    #[cfg(feature = "bench")]
    timing::add(m)?;
    Ok(())
}
