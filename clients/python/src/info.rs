//! `info` for Python, built natively: one env's dict (the keys and values of the HTTP API's
//! JSON, the arm's vectors as numpy arrays), and a vector env's dict in gymnasium's batched
//! layout (`VectorEnv._add_info`: an array per key over the members, a `_key` mask beside it).
//!
//! This runs once per step, so it creates no object it can avoid: keys are interned, every dict
//! is a copy of a template that holds its keys already (and a value that is None is left to it),
//! arrays are numpy's own (no Rust-owned base object), and what a vector env's infos have in
//! common from step to step is made once (`VectorInfos`).

use numpy::{Element, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString};
use pyo3::{IntoPyObjectExt, intern};
use servoarena_env::plant::ArmReport;
use servoarena_env::{
    episode::{Info, SettleReport},
    vector::MemberStep,
};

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

/// A dict holding `keys` with None values and, given a mask value, each key's `_key` right after
/// it holding that value: what a step's dict is copied from, so that setting its keys afterwards
/// neither grows the table nor inserts (a dict filled key by key grows twice on the way to the
/// vector info's 18 keys).
fn template(py: Python<'_>, keys: &[&str], mask: Option<&Bound<'_, PyAny>>) -> PyResult<Py<PyDict>> {
    let d = PyDict::new(py);
    for k in keys {
        d.set_item(PyString::intern(py, k), py.None())?;
        if let Some(m) = mask {
            d.set_item(PyString::intern(py, &format!("_{k}")), m)?;
        }
    }
    Ok(d.unbind())
}

/// A copy of the template of one env's info level, made once per process.
fn keyed<'py>(py: Python<'py>, made: &'static PyOnceLock<Py<PyDict>>, keys: &[&str]) -> PyResult<Bound<'py, PyDict>> {
    made.get_or_try_init(py, || template(py, keys, None))?.bind(py).copy()
}

/// The info's keys (the wire's), in the order they are set.
const KEYS: [&str; 10] = Info::KEYS;

/// One env's info; `spec_hash` is the env's (constant) hash string.
pub fn info_dict<'py>(py: Python<'py>, info: &Info, spec_hash: &Bound<'py, PyString>) -> PyResult<Bound<'py, PyDict>> {
    static TEMPLATE: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
    let d = keyed(py, &TEMPLATE, &KEYS)?;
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
    if let Some(s) = &info.settle {
        d.set_item(intern!(py, "settle"), settle_dict(py, s)?)?;
    }
    Ok(d)
}

/// A v2 episode's settle report, with the wire's keys (`SettleReport`'s fields).
fn settle_dict<'py>(py: Python<'py>, s: &SettleReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "first_entry_s"), s.first_entry_s)?;
    d.set_item(intern!(py, "stabilization_time_s"), s.stabilization_time_s)?;
    d.set_item(intern!(py, "steady_position_error"), s.steady_position_error)?;
    d.set_item(intern!(py, "steady_rotation_error"), s.steady_rotation_error)?;
    d.set_item(intern!(py, "overshoot_position"), s.overshoot_position)?;
    d.set_item(intern!(py, "overshoot_rotation"), s.overshoot_rotation)?;
    d.set_item(intern!(py, "stay_steps"), s.stay_steps)?;
    d.set_item(intern!(py, "dwell_steps"), s.dwell_steps)?;
    Ok(d)
}

/// The arm's keys (the wire's), in the order they are set.
const ARM_KEYS: [&str; 8] = ArmReport::KEYS;
fn arm_dict<'py>(py: Python<'py>, a: &ArmReport) -> PyResult<Bound<'py, PyDict>> {
    static TEMPLATE: PyOnceLock<Py<PyDict>> = PyOnceLock::new();
    let arm = keyed(py, &TEMPLATE, &ARM_KEYS)?;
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

/// A fresh array of `n` values, not yet written: its maker fills it in full (`fill`) before
/// Python sees it.
fn blank<T: Element>(py: Python<'_>, n: usize) -> Bound<'_, PyArray1<T>> {
    // SAFETY: numpy allocates it; the values are written before it is shown (see above).
    unsafe { PyArray1::<T>::new(py, [n], false) }
}

/// A fresh n x k array, not yet written (as `blank`; filled by `fill_rows`).
fn blank_rows<T: Element>(py: Python<'_>, n: usize, k: usize) -> Bound<'_, PyArray2<T>> {
    // SAFETY: as in `blank`.
    unsafe { PyArray2::<T>::new(py, [n, k], false) }
}

/// Writes a blank array: `f` of each member's value, `default` where a member has none.
fn fill<T: Element + Copy, I>(a: &Bound<'_, PyArray1<T>>, members: &[Option<I>], default: T, f: impl Fn(&I) -> T) {
    // SAFETY: a blank array that nothing has read or shown yet.
    let data = unsafe { a.as_slice_mut() }.expect("a fresh array is contiguous");
    for (x, m) in data.iter_mut().zip(members) {
        *x = m.as_ref().map_or(default, &f);
    }
}

/// Writes a blank n x k array: a member's row, zeros where a member has none.
fn fill_rows<T: Element + Copy + Default>(a: &Bound<'_, PyArray2<T>>, rows: &[Option<&[T]>]) {
    let k = a.shape()[1];
    // SAFETY: as in `fill`.
    let data = unsafe { a.as_slice_mut() }.expect("a fresh array is contiguous");
    for (chunk, r) in data.chunks_exact_mut(k.max(1)).zip(rows) {
        match r {
            Some(r) => chunk.copy_from_slice(r),
            None => chunk.fill(T::default()),
        }
    }
}

/// One array over the members: values where a member has one, `default` elsewhere.
fn column<'py, T: Element + Copy, I>(
    py: Python<'py>,
    members: &[Option<I>],
    default: T,
    f: impl Fn(&I) -> T,
) -> Bound<'py, PyArray1<T>> {
    let out = blank(py, members.len());
    fill(&out, members, default, f);
    out
}

/// Writes a fresh object array (numpy fills one with NULL): `f` of each member's value, None
/// where a member has none, each object moved straight into its slot. If `f` fails, the slots
/// not yet written stay NULL, which numpy's deallocation skips.
fn fill_objects<I>(
    a: &Bound<'_, PyArray1<Py<PyAny>>>,
    members: &[Option<I>],
    f: impl Fn(&I) -> PyResult<Py<PyAny>>,
) -> PyResult<()> {
    let py = a.py();
    for (i, m) in members.iter().enumerate().take(a.len()) {
        let x = m.as_ref().map_or_else(|| Ok(py.None()), &f)?;
        // SAFETY: in bounds, and a NULL slot: an owned reference, written once.
        unsafe { a.uget_raw([i]).write(x) };
    }
    Ok(())
}

/// A fresh object array over the members (None where a member has no value).
fn objects<'py, I>(
    py: Python<'py>,
    members: &[Option<I>],
    f: impl Fn(&I) -> PyResult<Py<PyAny>>,
) -> PyResult<Bound<'py, PyArray1<Py<PyAny>>>> {
    let out = blank(py, members.len());
    fill_objects(&out, members, f)?;
    Ok(out)
}

/// An n x m float32 array of the members' observations.
pub fn rows<'a, 'py>(
    py: Python<'py>,
    rows: impl ExactSizeIterator<Item = &'a [f32]>,
    m: usize,
) -> Bound<'py, PyArray2<f32>> {
    let rows: Vec<Option<&[f32]>> = rows.map(Some).collect();
    let out = blank_rows(py, rows.len(), m);
    fill_rows(&out, &rows);
    out
}

/// Makes `a` read-only: it is shared by the infos of every step.
fn frozen<'py, T>(a: Bound<'py, T>) -> PyResult<Py<T>> {
    a.as_any().call_method1(intern!(a.py(), "setflags"), (false,))?;
    Ok(a.unbind())
}

/// What a vector step gives Python: (obs n x m, rewards, terminated, truncated, infos).
pub type VectorStepResult<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
);

/// A vector env's infos in gymnasium's batched layout (`VectorEnv._add_info` of `info_dict`'s
/// dicts), with what is the same at every step made once. At a step every member has an info,
/// so every mask is all true and the spec-hash column never changes: the templates hold them
/// (a dict copy shares them), and an object column with no value in it (`reason`,
/// `reason_detail`, `collision` while no member has one) is one array of None. A step then
/// makes only the arrays whose values change, and sets only their keys. The shared arrays are
/// read-only, so that writing into one is an error rather than a change to the next step's info.
///
/// An info's arrays are made blank and put in their dicts first, and filled once the values
/// exist (`Blank*`): a step makes them on the calling thread while the other cores step their
/// members (`VectorEnv::step_while`), so that this share of Python's work overlaps the step.
pub struct VectorInfos {
    n: usize,
    /// The arm's joint count (None on a free camera).
    joints: Option<usize>,
    /// Every key with its `_key`: the masks all true, `spec_hash` set, the rest None.
    full: Py<PyDict>,
    /// The arm's keys, the same way.
    full_arm: Py<PyDict>,
    /// Every key with its `_key`, all None: for infos that some members lack.
    some: Py<PyDict>,
    some_arm: Py<PyDict>,
    nones: Py<PyArray1<Py<PyAny>>>,
    spec_hash: Py<PyString>,
}

/// A batched info's arrays, in their dicts, not yet written.
pub struct BlankInfos {
    d: Py<PyDict>,
    /// The masks where some members have no info; None: the templates' all-true ones.
    mask: Option<Py<PyArray1<bool>>>,
    step: Py<PyArray1<i64>>,
    e2: Py<PyArray1<f64>>,
    is_success: Py<PyArray1<bool>>,
    action_clipped: Py<PyArray1<bool>>,
    state_hash: Py<PyArray1<Py<PyAny>>>,
    arm: Option<BlankArm>,
}

/// The arm's part of `BlankInfos`.
struct BlankArm {
    d: Py<PyDict>,
    q: Py<PyArray2<f64>>,
    q_dot: Py<PyArray2<f64>>,
    q_dot_command: Py<PyArray2<f64>>,
    joint_limits: Py<PyArray2<bool>>,
    saturation: Py<PyArray1<f64>>,
    manipulability: Py<PyArray1<f64>>,
    cond_j: Py<PyArray1<f64>>,
}

/// A vector step's arrays, not yet written.
pub struct BlankStep {
    obs: Py<PyArray2<f32>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    infos: BlankInfos,
}

impl VectorInfos {
    /// For `n` members of an env whose spec hash (as info gives it) is `spec_hash`, with
    /// `joints` arm joints (None on a free camera).
    pub fn new(py: Python<'_>, n: usize, joints: Option<usize>, spec_hash: &Bound<'_, PyString>) -> PyResult<Self> {
        let all = vec![Some(()); n];
        let mask = frozen(column(py, &all, false, |_| true))?;
        let nones = frozen(objects(py, &all, |_| Ok(py.None()))?)?;
        let hashes = frozen(objects(py, &all, |_| Ok(spec_hash.clone().into_any().unbind()))?)?;
        let (mask, none) = (mask.bind(py).as_any(), py.None().into_bound(py));
        let full = template(py, &KEYS, Some(mask))?;
        full.bind(py).set_item(intern!(py, "spec_hash"), hashes)?;
        Ok(Self {
            n,
            joints,
            full,
            full_arm: template(py, &ARM_KEYS, Some(mask))?,
            some: template(py, &KEYS, Some(&none))?,
            some_arm: template(py, &ARM_KEYS, Some(&none))?,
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

    /// The arrays of a batched info, `mask` giving the members that have one (None: all).
    fn blank_infos(&self, py: Python<'_>, mask: Option<Bound<'_, PyArray1<bool>>>) -> PyResult<BlankInfos> {
        let (n, m) = (self.n, mask.as_ref());
        let d = match m {
            None => self.full.bind(py).copy()?,
            Some(_) => self.some.bind(py).copy()?,
        };
        let step = blank::<i64>(py, n);
        let e2 = blank::<f64>(py, n);
        let is_success = blank::<bool>(py, n);
        let action_clipped = blank::<bool>(py, n);
        let state_hash = blank::<Py<PyAny>>(py, n);
        put!(d, "step", &step, m);
        put!(d, "e2", &e2, m);
        put!(d, "is_success", &is_success, m);
        put!(d, "action_clipped", &action_clipped, m);
        put!(d, "state_hash", &state_hash, m);
        let arm = match self.joints {
            Some(k) => {
                let a = match m {
                    None => self.full_arm.bind(py).copy()?,
                    Some(_) => self.some_arm.bind(py).copy()?,
                };
                let arm = BlankArm {
                    q: blank_rows(py, n, k).unbind(),
                    q_dot: blank_rows(py, n, k).unbind(),
                    q_dot_command: blank_rows(py, n, k).unbind(),
                    joint_limits: blank_rows(py, n, k).unbind(),
                    saturation: blank(py, n).unbind(),
                    manipulability: blank(py, n).unbind(),
                    cond_j: blank(py, n).unbind(),
                    d: a.clone().unbind(),
                };
                put!(a, "q", &arm.q, m);
                put!(a, "q_dot", &arm.q_dot, m);
                put!(a, "q_dot_command", &arm.q_dot_command, m);
                put!(a, "joint_limits", &arm.joint_limits, m);
                put!(a, "saturation", &arm.saturation, m);
                put!(a, "manipulability", &arm.manipulability, m);
                put!(a, "cond_j", &arm.cond_j, m);
                put!(d, "arm", &a, m);
                Some(arm)
            }
            None => {
                put!(d, "arm", self.nones.bind(py), m);
                None
            }
        };
        Ok(BlankInfos {
            d: d.unbind(),
            mask: mask.map(Bound::unbind),
            step: step.unbind(),
            e2: e2.unbind(),
            is_success: is_success.unbind(),
            action_clipped: action_clipped.unbind(),
            state_hash: state_hash.unbind(),
            arm,
        })
    }

    /// The batched infos of the members (None: a member without one, e.g. outside a reset mask).
    pub fn batch<'py>(&self, py: Python<'py>, members: &[Option<&Info>]) -> PyResult<Bound<'py, PyDict>> {
        if members.iter().all(Option::is_none) {
            return Ok(PyDict::new(py));
        }
        let mask = (!members.iter().all(Option::is_some)).then(|| column(py, members, false, |_| true));
        self.blank_infos(py, mask)?.fill(py, self, members)
    }

    /// A step's arrays (observations of `m` numbers), to fill once the members have stepped.
    pub fn blank_step(&self, py: Python<'_>, m: usize) -> PyResult<BlankStep> {
        Ok(BlankStep {
            obs: blank_rows(py, self.n, m).unbind(),
            rewards: blank(py, self.n).unbind(),
            terminated: blank(py, self.n).unbind(),
            truncated: blank(py, self.n).unbind(),
            infos: self.blank_infos(py, None)?,
        })
    }

    /// `same_step`'s extra keys: the ended members' last observations and infos.
    fn add_finals<'py>(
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

impl BlankInfos {
    /// Writes the members' values (`members`: as many as the arrays have rows).
    fn fill<'py>(
        self,
        py: Python<'py>,
        infos: &VectorInfos,
        members: &[Option<&Info>],
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = self.d.into_bound(py);
        let mask = self.mask.map(|m| m.into_bound(py));
        let m = mask.as_ref();
        fill(self.step.bind(py), members, 0i64, |i| i.step as i64);
        fill(self.e2.bind(py), members, 0.0, |i| i.e2);
        fill(self.is_success.bind(py), members, false, |i| i.is_success);
        fill(self.action_clipped.bind(py), members, false, |i| i.action_clipped);
        fill_objects(self.state_hash.bind(py), members, |i| {
            Ok(hex(py, i.state_hash).into_any().unbind())
        })?;
        put!(
            d,
            "reason",
            infos.optional(py, members, |i| i.reason.as_ref().map(|r| r.code()))?,
            m
        );
        put!(
            d,
            "reason_detail",
            infos.optional(py, members, |i| i.reason.as_ref().and_then(|r| r.detail()))?,
            m
        );
        let settles: Vec<Option<&SettleReport>> = members.iter().map(|i| i.and_then(|i| i.settle.as_ref())).collect();
        let settle = match settles.iter().all(Option::is_none) {
            true => infos.nones.bind(py).clone().into_any(),
            false => objects(py, &settles, |s| Ok(settle_dict(py, s)?.into_any().unbind()))?.into_any(),
        };
        put!(d, "settle", settle, m);
        if let Some(arm) = self.arm {
            let arms: Vec<Option<&ArmReport>> = members.iter().map(|m| m.and_then(|i| i.arm.as_ref())).collect();
            let rows = |f: fn(&ArmReport) -> &[f64]| arms.iter().map(|a| a.map(f)).collect::<Vec<_>>();
            fill_rows(arm.q.bind(py), &rows(|a| &a.q));
            fill_rows(arm.q_dot.bind(py), &rows(|a| &a.q_dot));
            fill_rows(arm.q_dot_command.bind(py), &rows(|a| &a.q_dot_command));
            let limits: Vec<Option<&[bool]>> = arms.iter().map(|a| a.map(|a| a.joint_limits.as_slice())).collect();
            fill_rows(arm.joint_limits.bind(py), &limits);
            fill(arm.saturation.bind(py), &arms, 0.0, |a| a.saturation);
            fill(arm.manipulability.bind(py), &arms, 0.0, |a| a.manipulability);
            fill(arm.cond_j.bind(py), &arms, 0.0, |a| a.cond_j);
            put!(
                arm.d.bind(py),
                "collision",
                infos.optional(py, &arms, |a| a.collision.as_deref())?,
                m
            );
        }
        if m.is_some() {
            let spec_hash = infos.spec_hash.bind(py);
            put!(
                d,
                "spec_hash",
                objects(py, members, |_| Ok(spec_hash.clone().into_any().unbind()))?,
                m
            );
        }
        Ok(d)
    }
}

impl BlankStep {
    /// Writes the members' results: what the vector step gives Python.
    pub fn fill<'py>(
        self,
        py: Python<'py>,
        infos: &VectorInfos,
        members: &[MemberStep],
    ) -> PyResult<VectorStepResult<'py>> {
        let all: Vec<Option<&MemberStep>> = members.iter().map(Some).collect();
        let obs = self.obs.into_bound(py);
        let rows: Vec<Option<&[f32]>> = members.iter().map(|s| Some(s.obs.as_slice())).collect();
        fill_rows(&obs, &rows);
        let rewards = self.rewards.into_bound(py);
        fill(&rewards, &all, 0.0, |s| s.reward);
        let terminated = self.terminated.into_bound(py);
        fill(&terminated, &all, false, |s| s.terminated);
        let truncated = self.truncated.into_bound(py);
        fill(&truncated, &all, false, |s| s.truncated);
        let member_infos: Vec<Option<&Info>> = members.iter().map(|s| Some(&s.info)).collect();
        let d = self.infos.fill(py, infos, &member_infos)?;
        let finals: Vec<Option<(&Vec<f32>, &Info)>> = members
            .iter()
            .map(|s| s.final_obs.as_ref().zip(s.final_info.as_ref()))
            .collect();
        infos.add_finals(py, &d, &finals)?;
        Ok((obs, rewards, terminated, truncated, d))
    }
}
