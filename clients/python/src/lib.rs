//! The native half of the `servoarena` Python package: the Rust env behind a small pyo3 class.
//! Physics runs with the GIL released; observations come back as fresh float32 arrays.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use servoarena_env::task::{Env, EnvError, Info, ResetOptions, env_ids as ids, make_spec};

fn err(e: EnvError) -> PyErr {
    match e {
        EnvError::NotReset | EnvError::EpisodeOver => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// What `step` gives Python: (obs, reward, terminated, truncated, info).
type StepResult<'py> = (Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyDict>);

/// `info` as a dict, built directly (the same keys and values as the JSON the HTTP API sends).
fn info_dict<'py>(py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", info.step)?;
    d.set_item("e2", info.e2)?;
    match &info.reason {
        None => d.set_item("reason", py.None())?,
        Some(r) => {
            let reason = PyDict::new(py);
            reason.set_item("code", r.code())?;
            if let Some(detail) = r.detail() {
                reason.set_item("detail", detail)?;
            }
            d.set_item("reason", reason)?;
        }
    }
    d.set_item("is_success", info.is_success)?;
    d.set_item("action_clipped", info.action_clipped)?;
    match &info.arm {
        None => d.set_item("arm", py.None())?,
        Some(a) => {
            let arm = PyDict::new(py);
            arm.set_item("q", &a.q)?;
            arm.set_item("q_dot", &a.q_dot)?;
            arm.set_item("q_dot_command", &a.q_dot_command)?;
            arm.set_item("joint_limits", &a.joint_limits)?;
            arm.set_item("saturation", a.saturation)?;
            arm.set_item("manipulability", a.manipulability)?;
            arm.set_item("cond_j", a.cond_j)?;
            arm.set_item("collision", &a.collision)?;
            d.set_item("arm", arm)?;
        }
    }
    d.set_item("state_hash", format!("{:016x}", info.state_hash))?;
    d.set_item("spec_hash", format!("{:016x}", info.spec_hash))?;
    Ok(d)
}

/// One env; `config_json` replaces top-level fields of the registered spec.
#[pyclass(module = "servoarena._native")]
struct NativeEnv {
    env: Env,
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (env_id, config_json=None))]
    fn new(env_id: &str, config_json: Option<&str>) -> PyResult<Self> {
        let spec = make_spec(env_id).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let spec = match config_json {
            None => spec,
            Some(text) => {
                let patch = serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
                spec.with_overrides(patch)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?
            }
        };
        Ok(Self {
            env: Env::new(spec).map_err(err)?,
        })
    }

    /// The spec as JSON.
    fn spec_json(&self) -> String {
        serde_json::to_string(self.env.spec()).unwrap_or_default()
    }

    fn spec_hash(&self) -> String {
        format!("{:016x}", self.env.spec_hash())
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
        let options: ResetOptions = match options_json {
            None => ResetOptions::default(),
            Some(t) => serde_json::from_str(t).map_err(|e| PyValueError::new_err(format!("options: {e}")))?,
        };
        let env = &mut self.env;
        let (obs, info) = py.detach(|| env.reset(seed, &options)).map_err(err)?;
        Ok((PyArray1::from_vec(py, obs.vector()), info_dict(py, &info)?))
    }

    /// (obs, reward, terminated, truncated, info) for an action in physical units.
    fn step<'py>(&mut self, py: Python<'py>, action: PyReadonlyArray1<'py, f64>) -> PyResult<StepResult<'py>> {
        let a = action.as_slice()?.to_vec();
        let env = &mut self.env;
        let s = py.detach(|| env.step(&a)).map_err(err)?;
        Ok((
            PyArray1::from_vec(py, s.obs.vector()),
            s.reward,
            s.terminated,
            s.truncated,
            info_dict(py, &s.info)?,
        ))
    }
}

/// Every registered env id.
#[pyfunction]
fn env_ids() -> Vec<String> {
    ids()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_function(wrap_pyfunction!(env_ids, m)?)?;
    Ok(())
}
