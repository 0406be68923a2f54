//! The native half of the `servoarena` Python package: the Rust env behind a small pyo3 class.
//! Physics runs with the GIL released; observations come back as fresh float32 arrays.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use servoarena_env::task::{Env, EnvError, ResetOptions, env_ids as ids, make_spec};

fn err(e: EnvError) -> PyErr {
    match e {
        EnvError::NotReset | EnvError::EpisodeOver => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// What `step` gives Python: (obs, reward, terminated, truncated, info_json).
type StepResult<'py> = (Bound<'py, PyArray1<f32>>, f64, bool, bool, String);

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

    /// (obs, info_json).
    #[pyo3(signature = (seed=None, options_json=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        options_json: Option<&str>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, String)> {
        let options: ResetOptions = match options_json {
            None => ResetOptions::default(),
            Some(t) => serde_json::from_str(t).map_err(|e| PyValueError::new_err(format!("options: {e}")))?,
        };
        let env = &mut self.env;
        let (obs, info) = py.detach(|| env.reset(seed, &options)).map_err(err)?;
        Ok((
            PyArray1::from_vec(py, obs.vector()),
            serde_json::to_string(&info).unwrap_or_default(),
        ))
    }

    /// (obs, reward, terminated, truncated, info_json) for an action in physical units.
    fn step<'py>(&mut self, py: Python<'py>, action: PyReadonlyArray1<'py, f64>) -> PyResult<StepResult<'py>> {
        let a = action.as_slice()?.to_vec();
        let env = &mut self.env;
        let s = py.detach(|| env.step(&a)).map_err(err)?;
        Ok((
            PyArray1::from_vec(py, s.obs.vector()),
            s.reward,
            s.terminated,
            s.truncated,
            serde_json::to_string(&s.info).unwrap_or_default(),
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
