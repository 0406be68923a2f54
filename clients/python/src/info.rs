//! `info` for Python, built natively: one env's dict (the keys and values of the HTTP API's
//! JSON, the arm's vectors as numpy arrays), and a vector env's dict in gymnasium's batched
//! layout (`VectorEnv._add_info`: an array per key over the members, a `_key` mask beside it).
//!
//! This runs once per step, so it creates no object it can avoid: keys are interned, every dict
//! is a copy of a template that holds its keys already, arrays are numpy's own (no Rust-owned
//! base object), and the constant spec hash is made once.

use numpy::{Element, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString};
use pyo3::{IntoPyObjectExt, intern};
use servoarena_env::plant::ArmReport;
use servoarena_env::task::Info;

/// 16 hex digits, as on the wire.
pub fn hex<'py>(py: Python<'py>, x: u64) -> Bound<'py, PyString> {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut s = [0u8; 16];
    for (i, c) in s.iter_mut().enumerate() {
        *c = DIGITS[((x >> (60 - 4 * i)) & 0xf) as usize];
    }
    PyString::new(py, std::str::from_utf8(&s).expect("hex digits are ASCII"))
}

/// A fresh 1-D numpy array holding `values` (numpy owns the memory).
pub fn array<'py, T: Element + Copy>(py: Python<'py>, values: &[T]) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_slice(py, values)
}

/// A fresh dict with `keys` (values None) copied from a template made once: the copy shares
/// the template's key table, so that setting the keys afterwards neither grows the table nor
/// inserts (a dict filled key by key grows twice on the way to the vector info's 18 keys).
/// With `masks`, each key is followed by its `_key` (the vector info's layout). The caller sets
/// every key.
fn keyed<'py>(
    py: Python<'py>,
    template: &'static PyOnceLock<Py<PyDict>>,
    keys: &[&str],
    masks: bool,
) -> PyResult<Bound<'py, PyDict>> {
    template
        .get_or_try_init(py, || {
            let d = PyDict::new(py);
            for k in keys {
                d.set_item(PyString::intern(py, k), py.None())?;
                if masks {
                    d.set_item(PyString::intern(py, &format!("_{k}")), py.None())?;
                }
            }
            Ok::<_, PyErr>(d.unbind())
        })?
        .bind(py)
        .copy()
}

/// The info's keys, in the order they are set.
const KEYS: [&str; 9] = [
    "step",
    "e2",
    "reason",
    "reason_detail",
    "is_success",
    "action_clipped",
    "arm",
    "state_hash",
    "spec_hash",
];

/// One env's info; `spec_hash` is the env's (constant) hash string.
pub fn info_dict<'py>(py: Python<'py>, info: &Info, spec_hash: &Bound<'py, PyString>) -> PyResult<Bound<'py, PyDict>> {
    static TEMPLATE: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
    let d = keyed(py, &TEMPLATE, &KEYS, false)?;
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
    d.set_item(intern!(py, "state_hash"), hex(py, info.state_hash))?;
    d.set_item(intern!(py, "spec_hash"), spec_hash)?;
    Ok(d)
}

/// The arm's keys, in the order they are set.
const ARM_KEYS: [&str; 8] = [
    "q",
    "q_dot",
    "q_dot_command",
    "joint_limits",
    "saturation",
    "manipulability",
    "cond_j",
    "collision",
];

fn arm_dict<'py>(py: Python<'py>, a: &ArmReport) -> PyResult<Bound<'py, PyDict>> {
    static TEMPLATE: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
    let arm = keyed(py, &TEMPLATE, &ARM_KEYS, false)?;
    arm.set_item(intern!(py, "q"), array(py, &a.q))?;
    arm.set_item(intern!(py, "q_dot"), array(py, &a.q_dot))?;
    arm.set_item(intern!(py, "q_dot_command"), array(py, &a.q_dot_command))?;
    arm.set_item(intern!(py, "joint_limits"), array(py, &a.joint_limits))?;
    arm.set_item(intern!(py, "saturation"), a.saturation)?;
    arm.set_item(intern!(py, "manipulability"), a.manipulability)?;
    arm.set_item(intern!(py, "cond_j"), a.cond_j)?;
    arm.set_item(intern!(py, "collision"), &a.collision)?;
    Ok(arm)
}

/// Sets `key` and its mask `_key` (both interned), as `_add_info` does. Every key of a level
/// has the same mask (the members that have an info), so one array serves them all.
macro_rules! put {
    ($d:expr, $key:literal, $value:expr, $mask:expr) => {{
        let py = $d.py();
        $d.set_item(intern!(py, $key), $value)?;
        $d.set_item(intern!(py, concat!("_", $key)), $mask)?;
    }};
}

/// One array over the members: values where a member has an info, `default` elsewhere.
fn column<'py, T: Element + Copy, I>(
    py: Python<'py>,
    members: &[Option<I>],
    default: T,
    f: impl Fn(&I) -> T,
) -> Bound<'py, PyArray1<T>> {
    let out = unsafe { PyArray1::<T>::new(py, [members.len()], false) };
    // SAFETY: a fresh array that nothing else sees, written in full before it is shown.
    let data = unsafe { out.as_slice_mut() }.expect("a fresh array is contiguous");
    for (x, m) in data.iter_mut().zip(members) {
        *x = m.as_ref().map_or(default, &f);
    }
    out
}

/// An object array over the members (None where a member has no info), each object moved
/// straight into its slot (no list of them first, no second reference to drop).
fn objects<'py, I>(
    py: Python<'py>,
    members: &[Option<I>],
    f: impl Fn(&I) -> PyResult<Py<PyAny>>,
) -> PyResult<Bound<'py, PyArray1<Py<PyAny>>>> {
    // SAFETY: a fresh object array, which numpy fills with NULL; each slot is written once with
    // an owned reference before the array is shown. If `f` fails, the slots not yet written
    // stay NULL, which numpy's deallocation skips.
    let out = unsafe { PyArray1::<Py<PyAny>>::new(py, [members.len()], false) };
    for (i, m) in members.iter().enumerate() {
        let x = m.as_ref().map_or_else(|| Ok(py.None()), &f)?;
        unsafe { out.uget_raw([i]).write(x) };
    }
    Ok(out)
}

/// An n x k array of per-member vectors (zeros where a member has no info).
fn matrix<'py, T: Element + Copy + Default>(py: Python<'py>, rows: &[Option<&[T]>]) -> Bound<'py, PyArray2<T>> {
    let k = rows.iter().flatten().map(|r| r.len()).next().unwrap_or(0);
    let out = unsafe { PyArray2::<T>::new(py, [rows.len(), k], false) };
    // SAFETY: as in `column`.
    let data = unsafe { out.as_slice_mut() }.expect("a fresh array is contiguous");
    for (chunk, r) in data.chunks_exact_mut(k.max(1)).zip(rows) {
        match r {
            Some(r) => chunk.copy_from_slice(r),
            None => chunk.fill(T::default()),
        }
    }
    out
}

/// An n x m float32 array of the members' observations.
pub fn rows<'a, 'py>(
    py: Python<'py>,
    rows: impl ExactSizeIterator<Item = &'a [f32]>,
    m: usize,
) -> Bound<'py, PyArray2<f32>> {
    let rows: Vec<Option<&[f32]>> = rows.map(Some).collect();
    debug_assert!(rows.iter().flatten().all(|r| r.len() == m));
    matrix(py, &rows)
}

/// A vector env's info: gymnasium's batched layout of the members' infos (None: a member without
/// one, e.g. outside a reset mask). Equal to what `_add_info` makes of `info_dict`'s dicts.
pub fn vector_infos<'py>(
    py: Python<'py>,
    members: &[Option<&Info>],
    spec_hash: &Bound<'py, PyString>,
) -> PyResult<Bound<'py, PyDict>> {
    let Some(first) = members.iter().flatten().next() else {
        return Ok(PyDict::new(py));
    };
    static TEMPLATE: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
    let d = keyed(py, &TEMPLATE, &KEYS, true)?;
    let mask = &column(py, members, false, |_| true);
    put!(d, "step", column(py, members, 0i64, |i| i.step as i64), mask);
    put!(d, "e2", column(py, members, 0.0, |i| i.e2), mask);
    put!(
        d,
        "reason",
        objects(py, members, |i| i.reason.as_ref().map(|r| r.code()).into_py_any(py))?,
        mask
    );
    put!(
        d,
        "reason_detail",
        objects(py, members, |i| i
            .reason
            .as_ref()
            .and_then(|r| r.detail())
            .into_py_any(py))?,
        mask
    );
    put!(d, "is_success", column(py, members, false, |i| i.is_success), mask);
    put!(
        d,
        "action_clipped",
        column(py, members, false, |i| i.action_clipped),
        mask
    );
    if first.arm.is_some() {
        let arms: Vec<Option<&ArmReport>> = members.iter().map(|m| m.and_then(|i| i.arm.as_ref())).collect();
        static ARM: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
        let arm = keyed(py, &ARM, &ARM_KEYS, true)?;
        let rows = |f: fn(&ArmReport) -> &[f64]| arms.iter().map(|a| a.map(f)).collect::<Vec<_>>();
        put!(arm, "q", matrix(py, &rows(|a| &a.q)), mask);
        put!(arm, "q_dot", matrix(py, &rows(|a| &a.q_dot)), mask);
        put!(arm, "q_dot_command", matrix(py, &rows(|a| &a.q_dot_command)), mask);
        let limits: Vec<Option<&[bool]>> = arms.iter().map(|a| a.map(|a| a.joint_limits.as_slice())).collect();
        put!(arm, "joint_limits", matrix(py, &limits), mask);
        put!(arm, "saturation", column(py, &arms, 0.0, |a| a.saturation), mask);
        put!(
            arm,
            "manipulability",
            column(py, &arms, 0.0, |a| a.manipulability),
            mask
        );
        put!(arm, "cond_j", column(py, &arms, 0.0, |a| a.cond_j), mask);
        put!(
            arm,
            "collision",
            objects(py, &arms, |a| a.collision.as_deref().into_py_any(py))?,
            mask
        );
        put!(d, "arm", arm, mask);
    } else {
        put!(d, "arm", objects(py, members, |_| Ok(py.None()))?, mask);
    }
    put!(
        d,
        "state_hash",
        objects(py, members, |i| Ok(hex(py, i.state_hash).into_any().unbind()))?,
        mask
    );
    put!(
        d,
        "spec_hash",
        objects(py, members, |_| Ok(spec_hash.clone().into_any().unbind()))?,
        mask
    );
    Ok(d)
}

/// `same_step`'s extra keys: the ended members' last observations and infos.
pub fn add_finals<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    finals: &[Option<(&Vec<f32>, &Info)>],
    spec_hash: &Bound<'py, PyString>,
) -> PyResult<()> {
    if finals.iter().all(Option::is_none) {
        return Ok(());
    }
    let mask = &column(py, finals, false, |_| true);
    let obs = objects(py, finals, |(o, _)| array(py, o).into_py_any(py))?;
    put!(d, "final_obs", obs, mask);
    let infos: Vec<Option<&Info>> = finals.iter().map(|f| f.map(|(_, i)| i)).collect();
    put!(d, "final_info", vector_infos(py, &infos, spec_hash)?, mask);
    Ok(())
}
