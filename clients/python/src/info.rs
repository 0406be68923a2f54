//! `info` for Python, built natively: one env's dict (the keys and values of the HTTP API's
//! JSON, the arm's vectors as numpy arrays), and a vector env's dict in gymnasium's batched
//! layout (`VectorEnv._add_info`: an array per key over the members, a `_key` mask beside it).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3::{IntoPyObjectExt, intern};
use servoarena_env::plant::ArmReport;
use servoarena_env::task::Info;

/// One env's info.
pub fn info_dict<'py>(py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "step"), info.step)?;
    d.set_item(intern!(py, "e2"), info.e2)?;
    d.set_item(intern!(py, "reason"), info.reason.as_ref().map(|r| r.code()))?;
    d.set_item(
        intern!(py, "reason_detail"),
        info.reason.as_ref().and_then(|r| r.detail()),
    )?;
    d.set_item(intern!(py, "is_success"), info.is_success)?;
    d.set_item(intern!(py, "action_clipped"), info.action_clipped)?;
    match &info.arm {
        None => d.set_item(intern!(py, "arm"), py.None())?,
        Some(a) => d.set_item(intern!(py, "arm"), arm_dict(py, a)?)?,
    }
    d.set_item(intern!(py, "state_hash"), format!("{:016x}", info.state_hash))?;
    d.set_item(intern!(py, "spec_hash"), format!("{:016x}", info.spec_hash))?;
    Ok(d)
}

fn arm_dict<'py>(py: Python<'py>, a: &ArmReport) -> PyResult<Bound<'py, PyDict>> {
    let arm = PyDict::new(py);
    arm.set_item(intern!(py, "q"), PyArray1::from_slice(py, &a.q))?;
    arm.set_item(intern!(py, "q_dot"), PyArray1::from_slice(py, &a.q_dot))?;
    arm.set_item(intern!(py, "q_dot_command"), PyArray1::from_slice(py, &a.q_dot_command))?;
    arm.set_item(intern!(py, "joint_limits"), PyArray1::from_slice(py, &a.joint_limits))?;
    arm.set_item(intern!(py, "saturation"), a.saturation)?;
    arm.set_item(intern!(py, "manipulability"), a.manipulability)?;
    arm.set_item(intern!(py, "cond_j"), a.cond_j)?;
    arm.set_item(intern!(py, "collision"), &a.collision)?;
    Ok(arm)
}

/// Sets `key` and its mask `_key`, as `_add_info` does. Every key of a level has the same mask
/// (the members that have an info), so one array serves them all.
fn put<'py>(d: &Bound<'py, PyDict>, key: &str, value: Bound<'py, PyAny>, mask: &Bound<'py, PyAny>) -> PyResult<()> {
    d.set_item(key, value)?;
    d.set_item(format!("_{key}"), mask)
}

/// One array over the members: values where a member has an info, `default` elsewhere.
fn column<'py, T: numpy::Element + Copy, I>(
    py: Python<'py>,
    members: &[Option<I>],
    default: T,
    f: impl Fn(&I) -> T,
) -> Bound<'py, PyAny> {
    let v: Vec<T> = members.iter().map(|m| m.as_ref().map_or(default, &f)).collect();
    PyArray1::from_vec(py, v).into_any()
}

/// An object array over the members (None where a member has no info).
fn objects<'py, I>(
    py: Python<'py>,
    members: &[Option<I>],
    f: impl Fn(&I) -> PyResult<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let v = members
        .iter()
        .map(|m| m.as_ref().map_or_else(|| Ok(py.None()), &f))
        .collect::<PyResult<Vec<_>>>()?;
    Ok(PyArray1::from_vec(py, v).into_any())
}

/// An n x k array of per-member vectors (zeros where a member has no info).
fn matrix<'py, T: numpy::Element + Copy + Default>(
    py: Python<'py>,
    rows: &[Option<&[T]>],
) -> PyResult<Bound<'py, PyAny>> {
    let k = rows.iter().flatten().map(|r| r.len()).next().unwrap_or(0);
    let mut flat = Vec::with_capacity(rows.len() * k);
    for r in rows {
        match r {
            Some(r) => flat.extend_from_slice(r),
            None => flat.extend(std::iter::repeat_n(T::default(), k)),
        }
    }
    Ok(PyArray1::from_vec(py, flat).reshape([rows.len(), k])?.into_any())
}

/// A vector env's info: gymnasium's batched layout of the members' infos (None: a member without
/// one, e.g. outside a reset mask). Equal to what `_add_info` makes of `info_dict`'s dicts.
pub fn vector_infos<'py>(py: Python<'py>, members: &[Option<&Info>]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let present: Vec<bool> = members.iter().map(Option::is_some).collect();
    let Some(first) = members.iter().flatten().next() else {
        return Ok(d);
    };
    let mask = &PyArray1::from_vec(py, present).into_any();
    put(&d, "step", column(py, members, 0i64, |i| i.step as i64), mask)?;
    put(&d, "e2", column(py, members, 0.0, |i| i.e2), mask)?;
    put(
        &d,
        "reason",
        objects(py, members, |i| i.reason.as_ref().map(|r| r.code()).into_py_any(py))?,
        mask,
    )?;
    put(
        &d,
        "reason_detail",
        objects(py, members, |i| {
            i.reason.as_ref().and_then(|r| r.detail()).into_py_any(py)
        })?,
        mask,
    )?;
    put(&d, "is_success", column(py, members, false, |i| i.is_success), mask)?;
    put(
        &d,
        "action_clipped",
        column(py, members, false, |i| i.action_clipped),
        mask,
    )?;
    if first.arm.is_some() {
        let arms: Vec<Option<&ArmReport>> = members.iter().map(|m| m.and_then(|i| i.arm.as_ref())).collect();
        let arm = PyDict::new(py);
        let rows = |f: fn(&ArmReport) -> &[f64]| arms.iter().map(|a| a.map(f)).collect::<Vec<_>>();
        put(&arm, "q", matrix(py, &rows(|a| &a.q))?, mask)?;
        put(&arm, "q_dot", matrix(py, &rows(|a| &a.q_dot))?, mask)?;
        put(&arm, "q_dot_command", matrix(py, &rows(|a| &a.q_dot_command))?, mask)?;
        let limits: Vec<Option<&[bool]>> = arms.iter().map(|a| a.map(|a| a.joint_limits.as_slice())).collect();
        put(&arm, "joint_limits", matrix(py, &limits)?, mask)?;
        put(&arm, "saturation", column(py, &arms, 0.0, |a| a.saturation), mask)?;
        put(
            &arm,
            "manipulability",
            column(py, &arms, 0.0, |a| a.manipulability),
            mask,
        )?;
        put(&arm, "cond_j", column(py, &arms, 0.0, |a| a.cond_j), mask)?;
        put(
            &arm,
            "collision",
            objects(py, &arms, |a| a.collision.as_deref().into_py_any(py))?,
            mask,
        )?;
        put(&d, "arm", arm.into_any(), mask)?;
    } else {
        put(&d, "arm", objects(py, members, |_| Ok(py.None()))?, mask)?;
    }
    put(
        &d,
        "state_hash",
        objects(py, members, |i| format!("{:016x}", i.state_hash).into_py_any(py))?,
        mask,
    )?;
    put(
        &d,
        "spec_hash",
        objects(py, members, |i| format!("{:016x}", i.spec_hash).into_py_any(py))?,
        mask,
    )?;
    Ok(d)
}

/// `same_step`'s extra keys: the ended members' last observations and infos.
pub fn add_finals<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, finals: &[Option<(&Vec<f32>, &Info)>]) -> PyResult<()> {
    if finals.iter().all(Option::is_none) {
        return Ok(());
    }
    let mask = &PyArray1::from_vec(py, finals.iter().map(Option::is_some).collect()).into_any();
    let obs = objects(py, finals, |(o, _)| PyArray1::from_slice(py, o).into_py_any(py))?;
    put(d, "final_obs", obs, mask)?;
    let infos: Vec<Option<&Info>> = finals.iter().map(|f| f.map(|(_, i)| i)).collect();
    put(d, "final_info", vector_infos(py, &infos)?.into_any(), mask)
}
