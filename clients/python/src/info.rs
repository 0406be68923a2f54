//! `info` for Python, built natively: one env's dict (the keys and values of the HTTP API's
//! JSON, the arm's vectors as numpy arrays), and a vector env's dict in gymnasium's batched
//! layout (`VectorEnv._add_info`: an array per key over the members, a `_key` mask beside it).
//!
//! This runs once per step, so it creates no object it can avoid: keys are interned, every dict
//! is a copy of a template that holds its keys already (and a value that is None is left to it),
//! arrays are numpy's own (no Rust-owned base object), and what a vector env's infos have in
//! common from step to step is made once (`VectorInfos`).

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
    // The template's values are None: a key whose value is None is left as it is.
    d.set_item(intern!(py, "step"), info.step)?;
    d.set_item(intern!(py, "e2"), info.e2)?;
    if let Some(r) = &info.reason {
        d.set_item(intern!(py, "reason"), r.code())?;
        if let Some(detail) = r.detail() {
            d.set_item(intern!(py, "reason_detail"), detail)?;
        }
    }
    d.set_item(intern!(py, "is_success"), info.is_success)?;
    d.set_item(intern!(py, "action_clipped"), info.action_clipped)?;
    if let Some(a) = &info.arm {
        d.set_item(intern!(py, "arm"), arm_dict(py, a)?)?;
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
    if let Some(c) = &a.collision {
        arm.set_item(intern!(py, "collision"), c)?;
    }
    Ok(arm)
}

/// Sets `key` and, given a mask, its `_key` (both interned), as `_add_info` does. Every key of a
/// level has the same mask (the members that have an info), so one array serves them all.
macro_rules! put {
    ($d:expr, $key:literal, $value:expr, $mask:expr) => {{
        let py = $d.py();
        $d.set_item(intern!(py, $key), $value)?;
        if let Some(m) = $mask {
            $d.set_item(intern!(py, concat!("_", $key)), m)?;
        }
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

/// Makes `a` read-only: it is shared by the infos of every step.
fn frozen<'py, T>(a: Bound<'py, T>) -> PyResult<Py<T>> {
    a.as_any().call_method1(intern!(a.py(), "setflags"), (false,))?;
    Ok(a.unbind())
}

/// A vector env's infos in gymnasium's batched layout (`VectorEnv._add_info` of `info_dict`'s
/// dicts), with what is the same at every step made once. At a step every member has an info,
/// so every mask is all true and the spec-hash column never changes: the templates hold them
/// (a dict copy shares them), and an object column with no value in it (`reason`,
/// `reason_detail`, `collision` while no member has one) is one array of None. A step then
/// makes only the arrays whose values change, and sets only their keys. The shared arrays are
/// read-only, so that writing into one is an error rather than a change to the next step's info.
pub struct VectorInfos {
    /// Every key with its `_key`: the masks all true, `spec_hash` set, the rest None.
    full: Py<PyDict>,
    /// The arm's keys, the same way.
    full_arm: Py<PyDict>,
    nones: Py<PyArray1<Py<PyAny>>>,
    spec_hash: Py<PyString>,
}

impl VectorInfos {
    /// For `n` members of an env whose spec hash (as info gives it) is `spec_hash`.
    pub fn new(py: Python<'_>, n: usize, spec_hash: &Bound<'_, PyString>) -> PyResult<Self> {
        let all = vec![Some(()); n];
        let mask = frozen(column(py, &all, false, |_| true))?;
        let nones = frozen(objects(py, &all, |_| Ok(py.None()))?)?;
        let hashes = frozen(objects(py, &all, |_| Ok(spec_hash.clone().into_any().unbind()))?)?;
        let filled = |keys: &[&str]| -> PyResult<Py<PyDict>> {
            let d = PyDict::new(py);
            for k in keys {
                d.set_item(PyString::intern(py, k), py.None())?;
                d.set_item(PyString::intern(py, &format!("_{k}")), &mask)?;
            }
            Ok(d.unbind())
        };
        let full = filled(&KEYS)?;
        full.bind(py).set_item(intern!(py, "spec_hash"), hashes)?;
        Ok(Self {
            full,
            full_arm: filled(&ARM_KEYS)?,
            nones,
            spec_hash: spec_hash.clone().unbind(),
        })
    }

    /// An object column of optional values: the shared array of None when no member has one.
    fn optional<'py, I, T: IntoPyObject<'py>>(
        &self,
        py: Python<'py>,
        members: &[Option<I>],
        f: impl Fn(&I) -> Option<T>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if members.iter().flatten().all(|m| f(m).is_none()) {
            return Ok(self.nones.bind(py).clone().into_any());
        }
        Ok(objects(py, members, |m| f(m).into_py_any(py))?.into_any())
    }

    /// The batched infos of the members (None: a member without one, e.g. outside a reset mask).
    pub fn batch<'py>(&self, py: Python<'py>, members: &[Option<&Info>]) -> PyResult<Bound<'py, PyDict>> {
        let Some(first) = members.iter().flatten().next() else {
            return Ok(PyDict::new(py));
        };
        static TEMPLATE: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
        static ARM: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
        // With every member present the templates hold the masks; else each key gets this one.
        let full = members.iter().all(Option::is_some);
        let mask = (!full).then(|| column(py, members, false, |_| true));
        let mask = mask.as_ref();
        let d = if full {
            self.full.bind(py).copy()?
        } else {
            keyed(py, &TEMPLATE, &KEYS, true)?
        };
        put!(d, "step", column(py, members, 0i64, |i| i.step as i64), mask);
        put!(d, "e2", column(py, members, 0.0, |i| i.e2), mask);
        put!(
            d,
            "reason",
            self.optional(py, members, |i| i.reason.as_ref().map(|r| r.code()))?,
            mask
        );
        put!(
            d,
            "reason_detail",
            self.optional(py, members, |i| i.reason.as_ref().and_then(|r| r.detail()))?,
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
            let arm = if full {
                self.full_arm.bind(py).copy()?
            } else {
                keyed(py, &ARM, &ARM_KEYS, true)?
            };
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
                self.optional(py, &arms, |a| a.collision.as_deref())?,
                mask
            );
            put!(d, "arm", arm, mask);
        } else {
            put!(d, "arm", self.nones.bind(py), mask);
        }
        put!(
            d,
            "state_hash",
            objects(py, members, |i| Ok(hex(py, i.state_hash).into_any().unbind()))?,
            mask
        );
        if !full {
            let spec_hash = self.spec_hash.bind(py);
            put!(
                d,
                "spec_hash",
                objects(py, members, |_| Ok(spec_hash.clone().into_any().unbind()))?,
                mask
            );
        }
        Ok(d)
    }

    /// `same_step`'s extra keys: the ended members' last observations and infos.
    pub fn add_finals<'py>(
        &self,
        py: Python<'py>,
        d: &Bound<'py, PyDict>,
        finals: &[Option<(&Vec<f32>, &Info)>],
    ) -> PyResult<()> {
        if finals.iter().all(Option::is_none) {
            return Ok(());
        }
        let mask = Some(column(py, finals, false, |_| true));
        let obs = objects(py, finals, |(o, _)| array(py, o).into_py_any(py))?;
        put!(d, "final_obs", obs, mask.as_ref());
        let infos: Vec<Option<&Info>> = finals.iter().map(|f| f.map(|(_, i)| i)).collect();
        put!(d, "final_info", self.batch(py, &infos)?, mask.as_ref());
        Ok(())
    }
}
