//! Timing the env inside Rust, for scripts/bench_python.py only (the `bench` feature, which the
//! shipped wheel leaves out): the same steps as a Python loop, minus the Python boundary, so
//! that the benchmark can state what the boundary costs.

use crate::{NativeEnv, NativeVectorEnv, closed_err, err, vector_err};
use numpy::{PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use servoarena_env::episode::ResetOptions;

/// Seconds to step `env` through `actions` (n x k, physical units), resetting (without a seed)
/// where an episode ends.
#[pyfunction]
fn time_steps(py: Python<'_>, mut env: PyRefMut<'_, NativeEnv>, actions: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
    if env.closed {
        return Err(closed_err());
    }
    let rows: Vec<Vec<f64>> = actions.as_array().rows().into_iter().map(|r| r.to_vec()).collect();
    let env = &mut env.env;
    py.detach(|| {
        let start = std::time::Instant::now();
        for r in &rows {
            let s = env.step(r)?;
            if s.terminated || s.truncated {
                env.reset(None, &ResetOptions::default())?;
            }
        }
        Ok(start.elapsed().as_secs_f64())
    })
    .map_err(err)
}

/// Seconds to step the vector env through `actions` (steps x n x k, physical units).
#[pyfunction]
fn time_vector_steps(
    py: Python<'_>,
    mut envs: PyRefMut<'_, NativeVectorEnv>,
    actions: PyReadonlyArray3<'_, f64>,
) -> PyResult<f64> {
    if envs.closed {
        return Err(closed_err());
    }
    let steps: Vec<Vec<Vec<f64>>> = actions
        .as_array()
        .outer_iter()
        .map(|s| s.rows().into_iter().map(|r| r.to_vec()).collect())
        .collect();
    let envs = &mut envs.envs;
    py.detach(|| {
        let start = std::time::Instant::now();
        for s in &steps {
            envs.step(s)?;
        }
        Ok(start.elapsed().as_secs_f64())
    })
    .map_err(vector_err)
}

pub fn add(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(time_steps, m)?)?;
    m.add_function(wrap_pyfunction!(time_vector_steps, m)?)
}
