//! The Python bindings (`ivexpm._core`): the only module that knows pyo3.
//!
//! Arrays cross the boundary as C-contiguous float64 numpy arrays; the thin
//! Python package (`python/ivexpm`) validates shapes and names offending
//! entries before calling in, and the core checks again. Core errors become
//! `ValueError`; a panic, which would be a bug, is caught and reported as
//! `RuntimeError` instead of reaching Python as `PanicException`.
//!
//! Every call into the numerics sets round-to-nearest for the call whatever
//! mode the caller's thread uses (`fpenv`). Work long enough to interrupt goes
//! through [`in_core`]: it releases the GIL and runs on this process's own
//! thread pool, which is rebuilt after a `fork` (the parent's worker threads do
//! not exist in a child, and rayon's global pool would wait for them forever).
//! Shorter work runs on the calling thread ([`in_core_quick`]), and a single
//! small exponential keeps the GIL too ([`in_core_held`]).

use crate::error::{zeroed, Error};
use crate::expm::centered::{expm_centered_family_into, expm_centered_into, Family};
use crate::expm::{expm_batch_into, expm_one_into, expm_sensitivities_into, Method, Options};
use crate::fpenv::NearestRounding;
use crate::interrupt::Interrupt;
use crate::interval::Interval;
use crate::matrix::mul_into;
use numpy::ndarray::{ArrayD, Dimension, IxDyn};
use numpy::{
    IntoPyArray, PyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray1,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyFloat;
use rayon::prelude::*;
use std::hint::black_box;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::OutOfMemory { .. } => PyMemoryError::new_err(e.to_string()),
            _ => PyValueError::new_err(e.to_string()),
        }
    }
}

/// Runs `f` and turns a panic into `RuntimeError`.
fn guarded<T, E: Into<PyErr>>(f: impl FnOnce() -> Result<T, E>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(Into::into),
        Err(_) => Err(PyRuntimeError::new_err(
            "internal error in ivexpm._core (a Rust panic); please report it",
        )),
    }
}

/// The worker threads of the process that built them, by process id.
static POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);

/// This process's thread pool: built on first use, and again in a forked
/// child. Its threads round to nearest from the start. The size is rayon's
/// default: RAYON_NUM_THREADS where set, else one thread per CPU.
fn pool() -> PyResult<Arc<rayon::ThreadPool>> {
    let pid = std::process::id();
    // A poisoned lock only means that a thread panicked while holding it; the
    // pool it guards is still whole.
    let mut slot = POOL.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((owner, pool)) = slot.as_ref()
        && *owner == pid
    {
        return Ok(Arc::clone(pool));
    }
    if let Some((_, inherited)) = slot.take() {
        // A fork copied the parent's pool but not its threads: dropping it
        // would signal threads that are not there, so it is left alone.
        std::mem::forget(inherited);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("ivexpm-{i}"))
        .start_handler(|_| crate::fpenv::set_nearest())
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("ivexpm: cannot start threads: {e}")))?;
    let pool = Arc::new(pool);
    *slot = Some((pid, Arc::clone(&pool)));
    Ok(pool)
}

/// Runs `f` on the calling thread, without the GIL, under round-to-nearest,
/// with panics turned into `RuntimeError`: for work too short to interrupt,
/// where handing it to the pool would cost more than the work (a 4 x 4
/// exponential takes a few microseconds). `f` must not run parallel code,
/// which would start rayon's global pool, the one a fork breaks.
fn in_core_quick<T: Send, E: Into<PyErr> + Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, E> + Send,
) -> PyResult<T> {
    py.detach(|| {
        let _nearest = NearestRounding::new();
        guarded(f)
    })
}

/// How often a running core call lets Python's signal handlers run.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// [`in_core_quick`] that Ctrl-C can stop: while `f` runs on the pool, the
/// calling thread runs Python's signal handlers every [`SIGNAL_POLL`]. When one
/// raises (KeyboardInterrupt on the main thread), the work's
/// [`Interrupt`] is requested, the core's loops stop at their next matrix
/// product, and the handler's exception is raised here.
fn in_core<T: Send, E: Into<PyErr> + Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, E> + Send,
) -> PyResult<T> {
    let pool = pool()?;
    let token = Interrupt::new();
    let (tx, rx) = mpsc::channel();
    let token_ref = &token;
    let (result, raised) = py.detach(move || {
        pool.in_place_scope(|s| {
            s.spawn(move |_| {
                // The receiver outlives the scope: the send cannot fail.
                let _ = tx.send(token_ref.scope(|| guarded(f)));
            });
            let mut raised: Option<PyErr> = None;
            loop {
                match rx.recv_timeout(SIGNAL_POLL) {
                    Ok(r) => return (r, raised),
                    Err(mpsc::RecvTimeoutError::Timeout) if raised.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            raised = Some(e);
                            token_ref.request();
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        let lost = PyRuntimeError::new_err(
                            "internal error in ivexpm._core (a lost result); please report it",
                        );
                        return (Err(lost), raised);
                    }
                }
            }
        })
    });
    match raised {
        Some(e) => Err(e),
        None => result,
    }
}

/// A closed interval [lo, hi] with f64 bounds and tightest outward-rounded arithmetic.
#[pyclass(name = "Interval", module = "ivexpm", frozen, eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyInterval {
    inner: Interval,
}

/// Converts a Python number or Interval to an enclosing interval, or `None`
/// for other types (arithmetic then returns `NotImplemented`).
///
/// Floats are taken exactly, as are integers up to 2^53. Other integers,
/// `Fraction`, `Decimal` and numpy scalars (`longdouble` among them) are
/// enclosed outward (`python_real`): the interval holds the exact number
/// given, and a magnitude beyond `f64::MAX` gives `[MAX, inf]` (or
/// `[-inf, -MAX]`). Strings are not operands.
fn operand(x: &Bound<'_, PyAny>) -> PyResult<Option<Interval>> {
    if let Ok(iv) = x.cast::<PyInterval>() {
        return Ok(Some(iv.get().inner));
    }
    if x.is_instance_of::<pyo3::types::PyString>() {
        return Ok(None);
    }
    match real_bounds(x, "operand")? {
        Some((lo, hi)) => Ok(Some(Interval::checked(lo, hi, "operand")?)),
        None => Ok(None),
    }
}

/// A constructor argument: a real number, or a decimal string such as "0.1",
/// "1/3" or "[0.1, 0.2]" (IEEE 1788 interval literals), as outward (lo, hi).
fn constructor_bounds(x: &Bound<'_, PyAny>, what: &str) -> PyResult<(f64, f64)> {
    if let Ok(iv) = x.cast::<PyInterval>() {
        let iv = iv.get().inner;
        return Ok((iv.lo(), iv.hi()));
    }
    real_bounds(x, what)?.ok_or_else(|| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "Interval: {what} must be a real number or a decimal string, got {}",
            type_name(x)
        ))
    })
}

fn type_name(x: &Bound<'_, PyAny>) -> String {
    x.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default()
}

fn wrap(inner: Interval) -> PyInterval {
    PyInterval { inner }
}

#[pymethods]
impl PyInterval {
    #[new]
    #[pyo3(signature = (lo, hi=None))]
    fn new(lo: &Bound<'_, PyAny>, hi: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let _nearest = NearestRounding::new();
        let low = constructor_bounds(lo, "lo")?;
        let high = match hi {
            None => low,
            Some(h) => constructor_bounds(h, "hi")?,
        };
        Ok(wrap(Interval::checked(low.0, high.1, "Interval")?))
    }

    #[getter]
    fn lo(&self) -> f64 {
        self.inner.lo()
    }
    #[getter]
    fn hi(&self) -> f64 {
        self.inner.hi()
    }
    #[getter]
    fn mid(&self) -> f64 {
        let _nearest = NearestRounding::new();
        black_box(self.inner).mid()
    }
    #[getter]
    fn rad(&self) -> f64 {
        let _nearest = NearestRounding::new();
        black_box(self.inner).rad()
    }
    #[getter]
    fn wid(&self) -> f64 {
        let _nearest = NearestRounding::new();
        black_box(self.inner).wid()
    }
    #[getter]
    fn mag(&self) -> f64 {
        self.inner.mag()
    }
    fn sqr(&self) -> Self {
        let _nearest = NearestRounding::new();
        wrap(black_box(self.inner).sqr())
    }
    /// sin of every value of the interval, rounded outward.
    fn sin(&self) -> Self {
        let _nearest = NearestRounding::new();
        wrap(crate::engine::narrow::sin_cos_interval(black_box(self.inner)).0)
    }
    /// cos of every value of the interval, rounded outward.
    fn cos(&self) -> Self {
        let _nearest = NearestRounding::new();
        wrap(crate::engine::narrow::sin_cos_interval(black_box(self.inner)).1)
    }
    fn sqrt(&self) -> PyResult<Self> {
        let _nearest = NearestRounding::new();
        Ok(wrap(black_box(self.inner).sqrt()?))
    }
    fn abs(&self) -> Self {
        wrap(self.inner.abs())
    }
    fn hull(&self, other: &Bound<'_, PyAny>) -> PyResult<Self> {
        let o = require(other, "hull")?;
        Ok(wrap(self.inner.hull(o)))
    }
    fn intersection(&self, other: &Bound<'_, PyAny>) -> PyResult<Self> {
        let o = require(other, "intersection")?;
        Ok(wrap(self.inner.intersection(o)?))
    }
    fn contains(&self, x: &Bound<'_, PyAny>) -> PyResult<bool> {
        let o = require(x, "contains")?;
        Ok(o.subset(self.inner))
    }
    fn subset(&self, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        let o = require(other, "subset")?;
        Ok(self.inner.subset(o))
    }
    fn __contains__(&self, x: &Bound<'_, PyAny>) -> PyResult<bool> {
        self.contains(x)
    }
    fn __neg__(&self) -> Self {
        wrap(-self.inner)
    }
    fn __pos__(&self) -> Self {
        *self
    }
    fn __abs__(&self) -> Self {
        self.abs()
    }
    fn __add__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| Ok(self.inner + b))
    }
    fn __radd__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| Ok(b + self.inner))
    }
    fn __sub__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| Ok(self.inner - b))
    }
    fn __rsub__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| Ok(b - self.inner))
    }
    fn __mul__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| Ok(self.inner * b))
    }
    fn __rmul__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| Ok(b * self.inner))
    }
    fn __truediv__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| divide(self.inner, b))
    }
    fn __rtruediv__(&self, py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        binop(py, o, |b| divide(b, self.inner))
    }
    fn __hash__(&self) -> u64 {
        let lo = self.inner.lo() + 0.0;
        let hi = self.inner.hi() + 0.0;
        lo.to_bits().rotate_left(17) ^ hi.to_bits()
    }
    fn __repr__(&self) -> String {
        format!(
            "Interval({}, {})",
            py_float(self.inner.lo()),
            py_float(self.inner.hi())
        )
    }
    fn __str__(&self) -> String {
        format!(
            "[{}, {}]",
            py_float(self.inner.lo()),
            py_float(self.inner.hi())
        )
    }
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (f64, f64))> {
        Ok((
            py.get_type::<PyInterval>().into_any(),
            (self.inner.lo(), self.inner.hi()),
        ))
    }
}

/// Applies `f` to the converted operand, or returns `NotImplemented` so that
/// Python tries the other operand and finally raises `TypeError`.
fn binop(
    py: Python<'_>,
    o: &Bound<'_, PyAny>,
    f: impl FnOnce(Interval) -> PyResult<Interval>,
) -> PyResult<Py<PyAny>> {
    let _nearest = NearestRounding::new();
    match operand(o)? {
        Some(b) => Ok(Py::new(py, wrap(f(black_box(b))?))?.into_any()),
        None => Ok(py.NotImplemented().into_any()),
    }
}

fn divide(a: Interval, b: Interval) -> PyResult<Interval> {
    a.checked_div(b).map_err(|_| {
        PyValueError::new_err("Interval division by [0, 0]: the result is the empty set")
    })
}

fn require(x: &Bound<'_, PyAny>, op: &str) -> PyResult<Interval> {
    operand(x)?.ok_or_else(|| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "Interval.{op}: expected an Interval or a real number, got {}",
            type_name(x)
        ))
    })
}

/// Python's repr of a float (shortest round-trip), with inf spelled as Python does.
fn py_float(x: f64) -> String {
    if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        format!("{x:?}")
    }
}

type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn read<'a>(a: &'a PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<&'a [f64]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a contiguous float64 array")))
}

fn intervals(lo: &[f64], hi: &[f64], what: &str) -> Result<Vec<Interval>, Error> {
    if lo.len() != hi.len() {
        return Err(Error::Shape {
            what: format!(
                "{what}: lo has {} entries but hi has {}",
                lo.len(),
                hi.len()
            ),
        });
    }
    lo.iter()
        .zip(hi)
        .enumerate()
        .map(|(k, (&l, &h))| Interval::checked_with(l, h, || format!("{what}[{k}]")))
        .collect()
}

fn split<'py>(py: Python<'py>, v: &[Interval]) -> Pair<'py> {
    let lo: Vec<f64> = v.iter().map(|x| x.lo()).collect();
    let hi: Vec<f64> = v.iter().map(|x| x.hi()).collect();
    (lo.into_pyarray(py), hi.into_pyarray(py))
}

/// Entrywise interval operation `op` on flat arrays of equal length.
#[pyfunction]
fn elementwise<'py>(
    py: Python<'py>,
    op: &str,
    alo: PyReadonlyArray1<'py, f64>,
    ahi: PyReadonlyArray1<'py, f64>,
    blo: PyReadonlyArray1<'py, f64>,
    bhi: PyReadonlyArray1<'py, f64>,
) -> PyResult<Pair<'py>> {
    let a = intervals(read(&alo, "a.lo")?, read(&ahi, "a.hi")?, "a")?;
    let b = intervals(read(&blo, "b.lo")?, read(&bhi, "b.hi")?, "b")?;
    if a.len() != b.len() {
        return Err(PyValueError::new_err(
            "elementwise: operands differ in size",
        ));
    }
    let f: fn(Interval, Interval) -> Result<Interval, Error> = match op {
        "add" => |x, y| Ok(x + y),
        "sub" => |x, y| Ok(x - y),
        "mul" => |x, y| Ok(x * y),
        "div" => {
            // A divisor of [0, 0] has no quotient; the error names the first such entry.
            if let Some(k) = b.iter().position(|y| y.lo() == 0.0 && y.hi() == 0.0) {
                return Err(PyValueError::new_err(format!(
                    "elementwise division: divisor entry {k} is [0, 0]"
                )));
            }
            |x, y| x.checked_div(y)
        }
        _ => {
            return Err(PyValueError::new_err(format!(
                "elementwise: unknown op {op:?}"
            )))
        }
    };
    let run = || {
        let mut out = zeroed(a.len(), "the result")?;
        // In runs, between which Ctrl-C is seen.
        for ((o, x), y) in out
            .chunks_mut(INTERRUPT_WORK)
            .zip(a.chunks(INTERRUPT_WORK))
            .zip(b.chunks(INTERRUPT_WORK))
        {
            if crate::interrupt::requested() {
                return Err(Error::Interrupted);
            }
            for ((o, &x), &y) in o.iter_mut().zip(x).zip(y) {
                *o = f(x, y)?;
            }
        }
        Ok::<_, Error>(out)
    };
    let out = in_core_sized(py, a.len(), run)?;
    Ok(split(py, &out))
}

/// IEEE 1788 midpoints and radii of a flat interval array.
#[pyfunction]
fn midrad<'py>(
    py: Python<'py>,
    lo: PyReadonlyArray1<'py, f64>,
    hi: PyReadonlyArray1<'py, f64>,
) -> PyResult<Pair<'py>> {
    let a = intervals(read(&lo, "lo")?, read(&hi, "hi")?, "A")?;
    let (mid, rad) = in_core_quick(py, || {
        let mid: Vec<f64> = a.iter().map(|x| x.mid()).collect();
        let rad: Vec<f64> = a.iter().map(|x| x.rad()).collect();
        Ok::<_, Error>((mid, rad))
    })?;
    Ok((mid.into_pyarray(py), rad.into_pyarray(py)))
}

/// Batched interval matrix product of row-major (b, n, k) and (b, k, p) arrays, flattened.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn matmul<'py>(
    py: Python<'py>,
    alo: PyReadonlyArray1<'py, f64>,
    ahi: PyReadonlyArray1<'py, f64>,
    blo: PyReadonlyArray1<'py, f64>,
    bhi: PyReadonlyArray1<'py, f64>,
    batch: usize,
    n: usize,
    k: usize,
    p: usize,
) -> PyResult<Pair<'py>> {
    let a = intervals(read(&alo, "a.lo")?, read(&ahi, "a.hi")?, "a")?;
    let b = intervals(read(&blo, "b.lo")?, read(&bhi, "b.hi")?, "b")?;
    if a.len() != batch * n * k || b.len() != batch * k * p {
        return Err(PyValueError::new_err(
            "matmul: array sizes do not match the shapes",
        ));
    }
    let run = || {
        let mut out = zeroed(batch.saturating_mul(n).saturating_mul(p), "the product")?;
        // A row-major n x k buffer is the column-major buffer of A^T, and
        // (A B)^T = B^T A^T, so the column-major kernel on (B^T, A^T) writes
        // A B in row-major order, whose rows are the kernel's columns: a run
        // of rows is a contiguous block, computed by the same operations as in
        // one call, so a large product is cut into runs between which Ctrl-C
        // is seen.
        let rows = (INTERRUPT_WORK / (k * p).max(1)).clamp(1, n.max(1));
        for i in 0..batch {
            let (bt, at) = (
                &b[i * k * p..(i + 1) * k * p],
                &a[i * n * k..(i + 1) * n * k],
            );
            let out_i = &mut out[i * n * p..(i + 1) * n * p];
            for (r, block) in out_i.chunks_mut((rows * p).max(1)).enumerate() {
                if crate::interrupt::requested() {
                    return Err(Error::Interrupted);
                }
                let count = block.len() / p.max(1);
                mul_into(bt, &at[r * rows * k..][..count * k], block, p, k, count);
            }
        }
        Ok::<_, Error>(out)
    };
    let work = batch.saturating_mul(n).saturating_mul(k).saturating_mul(p);
    let out = in_core_sized(py, work, run)?;
    Ok(split(py, &out))
}

type ExpmOut<'py> = (
    Bound<'py, PyArrayDyn<f64>>,
    Bound<'py, PyArrayDyn<f64>>,
    Bound<'py, PyArray1<u64>>,
);

/// Encloses exp(A_j t_k) for row-major (batch, n, n) bounds and times (k,).
/// Returns the lower and upper bounds, shaped `shape` (the product of whose
/// leading dimensions is k * batch), and per result (order, squarings,
/// bounded) flattened; shaping here keeps small calls cheap.
#[pyfunction]
#[pyo3(signature = (lo, hi, batch, n, times, method, shape, order=None, squarings=None))]
#[allow(clippy::too_many_arguments)]
fn expm<'py>(
    py: Python<'py>,
    lo: PyReadonlyArray1<'py, f64>,
    hi: PyReadonlyArray1<'py, f64>,
    batch: usize,
    n: usize,
    times: Times<'py>,
    method: &str,
    shape: Vec<usize>,
    order: Option<usize>,
    squarings: Option<u32>,
) -> PyResult<ExpmOut<'py>> {
    let method: Method = method.parse()?;
    let lo = read(&lo, "lo")?;
    let hi = read(&hi, "hi")?;
    let times = match &times {
        Times::One(t) => vec![t.value()],
        Times::Many(a) => {
            let t = read(a, "times")?;
            let mut v = zeroed(t.len(), "the times")?;
            v.copy_from_slice(t);
            v
        }
    };
    if lo.len() != batch * n * n || hi.len() != lo.len() {
        return Err(PyValueError::new_err(
            "expm: array sizes do not match the shapes",
        ));
    }
    let nn = n * n;
    let opts = Options { order, squarings };
    let total = batch * times.len();
    if shape.iter().product::<usize>() != total * nn {
        return Err(PyValueError::new_err(
            "expm: shape does not match the results",
        ));
    }
    // The layout conversions run without the GIL too: for a large batch they
    // are a fifth of the work.
    // Below about a millisecond of work the call is not worth interrupting, and
    // the polling thread would cost more than the work.
    let work = total.saturating_mul(n.saturating_mul(nn));
    let run = || -> PyResult<_> {
        let entries = column_major(lo, hi, n, "A")?;
        let mut out = zeroed(total.saturating_mul(nn), "the exponentials")?;
        let params = expm_batch_into(&entries, n, &times, method, opts, &mut out)?;
        let (out_lo, out_hi) = row_major(&out, n)?;
        Ok((out_lo, out_hi, params))
    };
    let (out_lo, out_hi, params) = in_core_sized(py, work, run)?;
    let info: Vec<u64> = params
        .iter()
        .flat_map(|p| [p.order as u64, u64::from(p.squarings), u64::from(p.bounded)])
        .collect();
    let shaped = |v: Vec<f64>| {
        ArrayD::from_shape_vec(IxDyn(&shape), v)
            .map_err(|e| PyValueError::new_err(format!("expm: {e}")))
    };
    Ok((
        frozen(shaped(out_lo)?.into_pyarray(py)),
        frozen(shaped(out_hi)?.into_pyarray(py)),
        info.into_pyarray(py),
    ))
}

type MatrixPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Encloses exp(A t) for one n x n matrix at one finite time, the most common
/// call, with its bounds as C-contiguous float64 arrays: the result's bounds,
/// read-only, and nothing else. `expm` does the same for any batch, with more
/// work around a small enclosure than the enclosure itself (flat views, a
/// shape, the parameters, a borrow of each input array and a container per
/// output array). Returns `None` for any other input (a layout, a shape or a
/// time this path does not take) without looking further: the caller then
/// hands the call to `expm`, which takes it or names what is wrong.
#[pyfunction]
fn expm_one<'py>(
    py: Python<'py>,
    lo: &Bound<'py, PyAny>,
    hi: &Bound<'py, PyAny>,
    t: f64,
    method: &str,
) -> PyResult<Option<MatrixPair<'py>>> {
    let method: Method = method.parse()?;
    let (Ok(lo), Ok(hi)) = (lo.cast::<PyArray2<f64>>(), hi.cast::<PyArray2<f64>>()) else {
        return Ok(None);
    };
    let n = lo.shape()[0];
    // `as_slice` takes Fortran order too, which would read the transpose.
    let row_major = lo.is_c_contiguous() && hi.is_c_contiguous();
    if n == 0 || lo.shape() != [n, n] || hi.shape() != [n, n] || !row_major || !t.is_finite() {
        return Ok(None);
    }
    // SAFETY: the GIL is held until the bounds are copied (no Python code can
    // write them meanwhile), and the slices do not outlive the copy. This is
    // what the borrow of `PyReadonlyArray` guards, without its bookkeeping.
    let (Ok(lo), Ok(hi)) = (unsafe { lo.as_slice() }, unsafe { hi.as_slice() }) else {
        return Ok(None);
    };
    let nn = n * n;
    let run = |entries: &[Interval], out: &mut [Interval]| -> PyResult<()> {
        expm_one_into(entries, n, t, method, Options::default(), out)?;
        Ok(())
    };
    // Up to 8 x 8 (the models' sizes) the matrix and its exponential live on
    // the stack: two heap buffers fewer.
    let mut small = [Interval::ZERO; 2 * STACK_ENTRIES];
    let mut heap: Vec<Interval>;
    let (entries, out) = if nn <= STACK_ENTRIES {
        let (entries, out) = small.split_at_mut(STACK_ENTRIES);
        (&mut entries[..nn], &mut out[..nn])
    } else {
        heap = zeroed(2 * nn, "the exponential")?;
        heap.split_at_mut(nn)
    };
    column_major_into(lo, hi, n, "A", entries)?;
    let entries = &*entries;
    if n.saturating_mul(nn) < QUICK_WORK {
        in_core_held(|| run(entries, &mut *out))?;
    } else {
        in_core(py, || run(entries, &mut *out))?;
    }
    // SAFETY: new arrays, C-contiguous n x n, that nothing else refers to yet;
    // every entry is written below before they are handed out.
    let (out_lo, out_hi) = unsafe {
        (
            PyArray2::<f64>::new(py, [n, n], false),
            PyArray2::<f64>::new(py, [n, n], false),
        )
    };
    let (plo, phi) = (out_lo.data(), out_hi.data());
    for i in 0..n {
        for j in 0..n {
            let v = out[i + j * n];
            // SAFETY: i * n + j < n * n, the length of both arrays.
            unsafe {
                plo.add(i * n + j).write(v.lo());
                phi.add(i * n + j).write(v.hi());
            }
        }
    }
    Ok(Some((frozen(out_lo), frozen(out_hi))))
}

/// [`in_core_quick`] for `work` below [`QUICK_WORK`] operations, where the
/// polling thread would cost more than the work; [`in_core`], which Ctrl-C
/// stops, above.
fn in_core_sized<T: Send, E: Into<PyErr> + Send>(
    py: Python<'_>,
    work: usize,
    f: impl FnOnce() -> Result<T, E> + Send,
) -> PyResult<T> {
    if work < QUICK_WORK {
        in_core_quick(py, f)
    } else {
        in_core(py, f)
    }
}

/// [`in_core_quick`] without releasing the GIL, for work of a few
/// microseconds, too short for another Python thread to get much done
/// meanwhile, and too short to interrupt, so Ctrl-C loses nothing either.
fn in_core_held<T, E: Into<PyErr>>(f: impl FnOnce() -> Result<T, E>) -> PyResult<T> {
    let _nearest = NearestRounding::new();
    guarded(f)
}

/// The operations (multiply-adds, or entries) between two looks at the
/// interrupt token in `matmul` and `elementwise`: about a millisecond of work.
const INTERRUPT_WORK: usize = 1 << 18;

/// Multiply-adds (results times n^3) below which an `expm` call runs on the
/// calling thread without polling for Ctrl-C: the core's own threshold for
/// going parallel, a few tens of microseconds of work.
const QUICK_WORK: usize = crate::expm::PARALLEL_WORK;

/// The times of a call: one float (the common call, without building an
/// array for it) or a 1-D float64 array.
#[derive(FromPyObject)]
enum Times<'py> {
    One(Bound<'py, PyFloat>),
    Many(PyReadonlyArray1<'py, f64>),
}

/// A new result array, made read-only as IntervalMatrix keeps its bounds,
/// here rather than by a second call from Python.
fn frozen<'py, D: Dimension>(a: Bound<'py, PyArray<f64, D>>) -> Bound<'py, PyArray<f64, D>> {
    // SAFETY: `a` was created by the caller a moment ago and nothing borrows
    // it, so clearing its WRITEABLE flag is what `ndarray.setflags(write=False)`
    // would do. (`readwrite().make_nonwriteable()` does the same through the
    // borrow checker, at a microsecond per array.)
    unsafe {
        (*numpy::npyffi::_PyArray_GET_ITEM_DATA(a.as_array_ptr())).flags &=
            !numpy::npyffi::NPY_ARRAY_WRITEABLE;
    }
    a
}

/// Above this many entries the layout conversions run in parallel (about
/// 0.4 us per 4 x 4 matrix on one thread, a fifth of its exponential).
const PARALLEL_ENTRIES: usize = 1 << 14;

/// Row-major (count, n, n) bounds to column-major intervals, named `what[k]` on error
/// (the first bad entry, scanning each matrix by columns).
fn column_major(lo: &[f64], hi: &[f64], n: usize, what: &str) -> PyResult<Vec<Interval>> {
    let nn = n * n;
    if n == 0 || lo.len() != hi.len() || !lo.len().is_multiple_of(nn) {
        return Err(PyValueError::new_err(format!(
            "{what}: {} and {} bounds do not form n x n matrices with n = {n}",
            lo.len(),
            hi.len()
        )));
    }
    let mut out = zeroed(lo.len(), "the matrices")?;
    column_major_into(lo, hi, n, what, &mut out)?;
    Ok(out)
}

/// [`column_major`] into `out`, whose length is that of `lo` and `hi`, a
/// multiple of n^2.
fn column_major_into(
    lo: &[f64],
    hi: &[f64],
    n: usize,
    what: &str,
    out: &mut [Interval],
) -> PyResult<()> {
    let nn = n * n;
    let convert = |(b, block): (usize, &mut [Interval])| -> PyResult<()> {
        for j in 0..n {
            for i in 0..n {
                let k = b * nn + i * n + j;
                block[i + j * n] = Interval::checked_with(lo[k], hi[k], || format!("{what}[{k}]"))?;
            }
        }
        Ok(())
    };
    if lo.len() >= PARALLEL_ENTRIES {
        let checked: Vec<PyResult<()>> = out.par_chunks_mut(nn).enumerate().map(convert).collect();
        checked.into_iter().collect::<PyResult<()>>() // the first error, in matrix order
    } else {
        out.chunks_mut(nn).enumerate().try_for_each(convert)
    }
}

/// The entries of the matrices that [`expm_one`] keeps on the stack: 8 x 8.
const STACK_ENTRIES: usize = 64;

/// Column-major n x n blocks back to row-major bounds.
fn row_major(v: &[Interval], n: usize) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let nn = n * n;
    let (mut lo, mut hi) = (
        zeroed(v.len(), "the bounds")?,
        zeroed(v.len(), "the bounds")?,
    );
    let convert = |((lo_b, hi_b), block): ((&mut [f64], &mut [f64]), &[Interval])| {
        for i in 0..n {
            for j in 0..n {
                lo_b[i * n + j] = block[i + j * n].lo();
                hi_b[i * n + j] = block[i + j * n].hi();
            }
        }
    };
    if nn == 0 {
        return Ok((lo, hi));
    }
    if v.len() >= PARALLEL_ENTRIES {
        lo.par_chunks_mut(nn)
            .zip(hi.par_chunks_mut(nn))
            .zip(v.par_chunks(nn))
            .for_each(convert);
    } else {
        lo.chunks_mut(nn)
            .zip(hi.chunks_mut(nn))
            .zip(v.chunks(nn))
            .for_each(convert);
    }
    Ok((lo, hi))
}

type SensitivitiesOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// exp(A t_k) and its derivatives along directions D_j (the upper right
/// blocks of exp([[A, D_j], [0, A]] t_k)), for row-major A (n, n), D (d, n, n)
/// and times (k,); with second derivatives S (pairs, n, n) of A, also the
/// second derivatives of exp(A t_k). Returns flat row-major bounds of
/// E (k, n, n), F (k, d, n, n) and H (k, pairs, n, n).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn expm_sensitivities<'py>(
    py: Python<'py>,
    lo: PyReadonlyArray1<'py, f64>,
    hi: PyReadonlyArray1<'py, f64>,
    dlo: PyReadonlyArray1<'py, f64>,
    dhi: PyReadonlyArray1<'py, f64>,
    slo: PyReadonlyArray1<'py, f64>,
    shi: PyReadonlyArray1<'py, f64>,
    n: usize,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<SensitivitiesOut<'py>> {
    let (lo, hi) = (read(&lo, "lo")?, read(&hi, "hi")?);
    let (dlo, dhi) = (read(&dlo, "dlo")?, read(&dhi, "dhi")?);
    let (slo, shi) = (read(&slo, "slo")?, read(&shi, "shi")?);
    let times = read(&times, "times")?;
    let (e, f, h) = in_core(py, || -> PyResult<_> {
        let a = column_major(lo, hi, n, "A")?;
        if a.len() != n * n {
            return Err(PyValueError::new_err(
                "expm_sensitivities: A must be one n x n matrix",
            ));
        }
        let blocks = |l: &[f64], h: &[f64], what: &str| -> PyResult<Vec<Interval>> {
            if l.is_empty() {
                Ok(Vec::new())
            } else {
                column_major(l, h, n, what)
            }
        };
        let dirs = blocks(dlo, dhi, "D")?;
        let seconds = blocks(slo, shi, "S")?;
        let per = |m: usize| times.len().saturating_mul(m);
        let mut e = zeroed(per(n * n), "the exponentials")?;
        let mut f = zeroed(per(dirs.len()), "the first derivatives")?;
        let mut h = zeroed(per(seconds.len()), "the second derivatives")?;
        expm_sensitivities_into(&a, &dirs, &seconds, n, times, &mut e, &mut f, &mut h)?;
        Ok((e, f, h))
    })?;
    let (elo, ehi) = row_major(&e, n)?;
    let (flo, fhi) = row_major(&f, n)?;
    let (hlo, hhi) = row_major(&h, n)?;
    Ok((
        elo.into_pyarray(py),
        ehi.into_pyarray(py),
        flo.into_pyarray(py),
        fhi.into_pyarray(py),
        hlo.into_pyarray(py),
        hhi.into_pyarray(py),
    ))
}

/// exp(A t_k) by the centred form with derivatives at the centre
/// (`expm::centered`), for a row-major interval matrix A (n, n) with finite
/// bounds and times (k,). Returns flat row-major bounds of E (k, n, n).
#[pyfunction]
fn expm_centered<'py>(
    py: Python<'py>,
    lo: PyReadonlyArray1<'py, f64>,
    hi: PyReadonlyArray1<'py, f64>,
    n: usize,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<Pair<'py>> {
    let (lo, hi) = (read(&lo, "lo")?, read(&hi, "hi")?);
    let times = read(&times, "times")?;
    let e = in_core(py, || -> PyResult<_> {
        let a = column_major(lo, hi, n, "A")?;
        if a.len() != n * n {
            return Err(PyValueError::new_err(
                "expm_centered: A must be one n x n matrix",
            ));
        }
        let mut e = zeroed(times.len().saturating_mul(n * n), "the exponentials")?;
        expm_centered_into(&a, n, times, &mut e)?;
        Ok(e)
    })?;
    let (elo, ehi) = row_major(&e, n)?;
    Ok((elo.into_pyarray(py), ehi.into_pyarray(py)))
}

/// exp(A(p) t_k) R over a box of parameters by the centred form
/// (`expm::centered`): row-major enclosures of A(c) (n, n), of the slopes
/// dA/dp_j at c (d, n, n), of the second derivatives over the box for the
/// pairs j <= l (pairs, n, n; empty for an affine family) and of A over the
/// box (n, n); the radii (d,), a float R (n, q) and the times (k,). Returns
/// flat row-major bounds of (k, n, q).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn expm_centered_family<'py>(
    py: Python<'py>,
    centre: (PyReadonlyArray1<'py, f64>, PyReadonlyArray1<'py, f64>),
    slopes: (PyReadonlyArray1<'py, f64>, PyReadonlyArray1<'py, f64>),
    second: (PyReadonlyArray1<'py, f64>, PyReadonlyArray1<'py, f64>),
    whole: (PyReadonlyArray1<'py, f64>, PyReadonlyArray1<'py, f64>),
    radii: PyReadonlyArray1<'py, f64>,
    n: usize,
    right: PyReadonlyArray1<'py, f64>,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<Pair<'py>> {
    let c = (read(&centre.0, "centre lo")?, read(&centre.1, "centre hi")?);
    let sl = (read(&slopes.0, "slopes lo")?, read(&slopes.1, "slopes hi")?);
    let se = (read(&second.0, "second lo")?, read(&second.1, "second hi")?);
    let w = (read(&whole.0, "whole lo")?, read(&whole.1, "whole hi")?);
    let (radii, right, times) = (
        read(&radii, "radii")?,
        read(&right, "R")?,
        read(&times, "times")?,
    );
    let e = in_core(py, || -> PyResult<_> {
        if n == 0 || !right.len().is_multiple_of(n) {
            return Err(PyValueError::new_err(format!(
                "expm_centered_family: R has {} entries, not n x q with n = {n}",
                right.len()
            )));
        }
        let q = right.len() / n;
        let blocks = |b: (&[f64], &[f64]), what: &str| -> PyResult<Vec<Interval>> {
            if b.0.is_empty() && b.1.is_empty() {
                Ok(Vec::new())
            } else {
                column_major(b.0, b.1, n, what)
            }
        };
        let centre = column_major(c.0, c.1, n, "centre")?;
        let whole = column_major(w.0, w.1, n, "whole")?;
        let (slopes, second) = (blocks(sl, "slopes")?, blocks(se, "second")?);
        let r: Vec<f64> = (0..n * q).map(|k| right[(k % n) * q + k / n]).collect();
        let family = Family {
            centre: &centre,
            slopes: &slopes,
            radii,
            second: &second,
            whole: &whole,
        };
        let mut e = zeroed(times.len().saturating_mul(n * q), "the bounds")?;
        expm_centered_family_into(&family, n, &r, q, times, &mut e)?;
        // Column-major n x q blocks to row-major bounds.
        let (mut lo, mut hi) = (
            zeroed(e.len(), "the bounds")?,
            zeroed(e.len(), "the bounds")?,
        );
        for (b, block) in e.chunks_exact(n * q).enumerate() {
            for (k, x) in block.iter().enumerate() {
                let at = b * n * q + (k % n) * q + k / n;
                lo[at] = x.lo();
                hi[at] = x.hi();
            }
        }
        Ok((lo, hi))
    })?;
    Ok((e.0.into_pyarray(py), e.1.into_pyarray(py)))
}

/// Order-2 Taylor models of exp(A(p) t_k) X0 over the box |p - c| <= r
/// (see the crate's `taylor` module): A's real coefficient blocks `a`
/// (1 + d + d (d + 1) / 2 blocks of n x n, row-major) and remainder bound
/// `a_rem` (n x n), the basis V and W with |V^-1 - W| <= eps (n x n), the radii,
/// the times and X0 (n x q). Returns flat (q0, g, c, rem), shaped (k, n, q),
/// (k, d, n, q), (k, pairs, n, q) and (k, n, q), or None.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn taylor_response<'py>(
    py: Python<'py>,
    a: PyReadonlyArray1<'py, f64>,
    a_rem: PyReadonlyArray1<'py, f64>,
    v_re: PyReadonlyArray1<'py, f64>,
    v_im: PyReadonlyArray1<'py, f64>,
    w_re: PyReadonlyArray1<'py, f64>,
    w_im: PyReadonlyArray1<'py, f64>,
    eps: PyReadonlyArray1<'py, f64>,
    r: PyReadonlyArray1<'py, f64>,
    times: PyReadonlyArray1<'py, f64>,
    x0: PyReadonlyArray1<'py, f64>,
    n: usize,
    q: usize,
) -> PyResult<Option<TaylorOut<'py>>> {
    let problem = crate::taylor::Problem {
        n,
        q,
        r: read(&r, "r")?,
        a: read(&a, "a")?,
        a_rem: read(&a_rem, "a_rem")?,
        v: (read(&v_re, "v_re")?, read(&v_im, "v_im")?),
        w: (read(&w_re, "w_re")?, read(&w_im, "w_im")?),
        eps: read(&eps, "eps")?,
        times: read(&times, "times")?,
        x0: read(&x0, "x0")?,
    };
    let out = in_core(py, || crate::taylor::response(&problem))?;
    Ok(out.map(|o| {
        (
            o.q0.into_pyarray(py),
            o.g.into_pyarray(py),
            o.c.into_pyarray(py),
            o.rem.into_pyarray(py),
        )
    }))
}

/// Bounds of Taylor models over faces of their box (see the crate's
/// `taylor::faces`): for each entry e, the model `q0[e]`, `g` (E, d),
/// `c` (E, pairs), `rem[e]`, the face `pattern` (E, d) of -1, 0, +1, the
/// radii, the ends' offset slack `tau_lo`, `tau_hi`, the `cutoff` (E,) past
/// which a bound need not be refined, and the branch and bound's `splits`,
/// `refine`, `gap` and `max_boxes`. Returns lower bounds (or upper bounds for
/// `lower = False`) and the values the output reaches on the faces.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn face_bounds<'py>(
    py: Python<'py>,
    q0: PyReadonlyArray1<'py, f64>,
    g: PyReadonlyArray1<'py, f64>,
    c: PyReadonlyArray1<'py, f64>,
    rem: PyReadonlyArray1<'py, f64>,
    pattern: PyReadonlyArray1<'py, f64>,
    r: PyReadonlyArray1<'py, f64>,
    tau_lo: PyReadonlyArray1<'py, f64>,
    tau_hi: PyReadonlyArray1<'py, f64>,
    cutoff: PyReadonlyArray1<'py, f64>,
    lower: bool,
    splits: usize,
    refine: usize,
    gap: f64,
    max_boxes: usize,
) -> PyResult<FaceOut<'py>> {
    let faces = crate::taylor::faces::Faces {
        q0: read(&q0, "q0")?,
        g: read(&g, "g")?,
        c: read(&c, "c")?,
        rem: read(&rem, "rem")?,
        pattern: read(&pattern, "pattern")?,
        r: read(&r, "r")?,
        tau: (read(&tau_lo, "tau_lo")?, read(&tau_hi, "tau_hi")?),
        cutoff: read(&cutoff, "cutoff")?,
    };
    let (e, d) = (faces.q0.len(), faces.r.len());
    let sized = |x: &[f64], per: usize| x.len() == e * per;
    if d == 0
        || !(sized(faces.g, d) && sized(faces.c, d * (d + 1) / 2) && sized(faces.rem, 1))
        || !(sized(faces.pattern, d) && faces.tau.0.len() == d && faces.tau.1.len() == d)
        || !sized(faces.cutoff, 1)
    {
        return Err(PyValueError::new_err(format!(
            "face_bounds: for {e} entries and d = {d} > 0 parameters, g and pattern need \
             (E, d), c (E, d (d + 1) / 2), rem and cutoff (E,), tau_lo and tau_hi (d,)"
        )));
    }
    if !faces.r.iter().all(|x| x.is_finite() && *x >= 0.0) || gap.is_nan() || gap < 0.0 {
        return Err(PyValueError::new_err(
            "face_bounds: r and gap must be finite and >= 0",
        ));
    }
    let how = crate::taylor::quadratic::Refinement {
        splits,
        refine,
        gap,
        max_boxes,
    };
    let out = in_core(py, || {
        Ok::<_, Error>(crate::taylor::faces::face_bounds(&faces, lower, how))
    })?;
    Ok((out.bound.into_pyarray(py), out.reach.into_pyarray(py)))
}

type FaceOut<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

type TaylorOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

type BlockBasisOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Vec<usize>,
    Vec<usize>,
    f64,
);

/// A verified block-diagonalising basis of the row-major float matrix `a`
/// (n, n), see `expm/blocks.rs`: flat row-major T, the bounds of an
/// enclosure of T^-1, the cluster sizes, the first index of each 2 x 2
/// rotation block, and the condition estimate; None where no basis verifies.
#[pyfunction]
fn block_basis<'py>(
    py: Python<'py>,
    a: PyReadonlyArray1<'py, f64>,
    n: usize,
) -> PyResult<Option<BlockBasisOut<'py>>> {
    let a = read(&a, "a")?;
    if n == 0 || a.len() != n * n {
        return Err(PyValueError::new_err(format!(
            "block_basis: a has {} entries, not n * n with n = {n}",
            a.len()
        )));
    }
    let col: Vec<f64> = (0..n * n).map(|k| a[(k % n) * n + k / n]).collect();
    let basis = in_core_quick(py, || {
        Ok::<_, Error>(crate::expm::blocks::block_basis(&col, n))
    })?;
    let Some(b) = basis else { return Ok(None) };
    let t: Vec<f64> = (0..n * n).map(|k| b.t[(k % n) * n + k / n]).collect();
    let (lo, hi) = row_major(&b.ti, n)?;
    Ok(Some((
        t.into_pyarray(py),
        lo.into_pyarray(py),
        hi.into_pyarray(py),
        b.clusters,
        b.pairs,
        b.condition,
    )))
}

/// Sets round-to-nearest on the calling thread, for the Python layer's own
/// numpy arithmetic; returns the caller's mode to give back to
/// `restore_rounding`, or None when it was round-to-nearest already.
#[pyfunction]
fn enter_nearest_rounding() -> Option<i32> {
    let guard = NearestRounding::new();
    let saved = guard.caller_mode();
    // The caller restores the mode with `restore_rounding`, after its work.
    std::mem::forget(guard);
    saved
}

/// Restores a rounding mode that `enter_nearest_rounding` returned.
#[pyfunction]
fn restore_rounding(mode: i32) {
    crate::fpenv::restore(mode);
}

#[path = "python_real.rs"]
mod python_real;
use python_real::real_bounds;
#[path = "python_tape.rs"]
mod python_tape;

#[path = "python_engine.rs"]
mod python_engine;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyInterval>()?;
    m.add_class::<python_tape::PyTape>()?;
    m.add("TAPE_OPS", python_tape::OPS.to_vec())?;
    m.add("TAPE_MAX_POWER", crate::tape::MAX_POWER)?;
    m.add_function(wrap_pyfunction!(elementwise, m)?)?;
    m.add_function(wrap_pyfunction!(midrad, m)?)?;
    m.add_function(wrap_pyfunction!(matmul, m)?)?;
    m.add_function(wrap_pyfunction!(expm, m)?)?;
    m.add_function(wrap_pyfunction!(expm_one, m)?)?;
    m.add_function(wrap_pyfunction!(expm_sensitivities, m)?)?;
    m.add_function(wrap_pyfunction!(expm_centered, m)?)?;
    m.add_function(wrap_pyfunction!(expm_centered_family, m)?)?;
    m.add_function(wrap_pyfunction!(taylor_response, m)?)?;
    m.add_function(wrap_pyfunction!(face_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(python_real::py_real_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(block_basis, m)?)?;
    m.add_function(wrap_pyfunction!(python_engine::mode_models, m)?)?;
    m.add_function(wrap_pyfunction!(python_engine::modal_envelope, m)?)?;
    m.add_function(wrap_pyfunction!(enter_nearest_rounding, m)?)?;
    m.add_function(wrap_pyfunction!(restore_rounding, m)?)?;
    m.add("MAX_ORDER", crate::expm::MAX_ORDER)?;
    m.add("MAX_SQUARINGS", crate::expm::MAX_SQUARINGS)?;
    m.add("TAYLOR_MAX_N", crate::taylor::model::MAX_N)?;
    Ok(())
}
