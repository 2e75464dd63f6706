//! The Python face of expression tapes ([`crate::tape`]): `ivexpm._core.Tape`.
//!
//! The Python layer records a tape by tracing a function once
//! (`ivexpm._tape`) and hands it over as arrays: one row `(op, a, b)` per
//! slot, with `op` an index into [`OPS`], and the constants' bounds. Every
//! evaluation is then one call, over a whole batch of points or boxes.

use super::{guarded, in_core, in_core_quick, Error, Interval};
use crate::hyperdual::HyperDual;
use crate::tape::{Op, Tape, PARALLEL_SLOTS};
use numpy::{
    PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The operations' names, in the order of their codes: `(op, a, b)` means
/// const `a` (an index into the constants), param `a`, `a + b`, `a - b`,
/// `a * b`, `a / b`, `-a`, `a^2`, `a^b` (an integer `b`) and `sqrt(a)`.
pub(super) const OPS: [&str; 10] = [
    "const", "param", "add", "sub", "mul", "div", "neg", "sqr", "powi", "sqrt",
];

fn op_of(row: [i64; 3], k: usize, consts: &[Interval]) -> PyResult<Op> {
    let [code, a, b] = row;
    let slot = |x: i64| {
        usize::try_from(x)
            .map_err(|_| PyValueError::new_err(format!("tape row {k}: operand {x} is negative")))
    };
    let (ua, ub) = (slot(a), slot(b));
    Ok(match code {
        0 => {
            let c = consts.get(ua?).copied();
            Op::Const(c.ok_or_else(|| {
                PyValueError::new_err(format!("tape row {k}: constant {a} does not exist"))
            })?)
        }
        1 => Op::Param(ua?),
        2 => Op::Add(ua?, ub?),
        3 => Op::Sub(ua?, ub?),
        4 => Op::Mul(ua?, ub?),
        5 => Op::Div(ua?, ub?),
        6 => Op::Neg(ua?),
        7 => Op::Sqr(ua?),
        8 => Op::Powi(
            ua?,
            i32::try_from(b)
                .map_err(|_| PyValueError::new_err(format!("tape row {k}: power {b}")))?,
        ),
        9 => Op::Sqrt(ua?),
        _ => {
            return Err(PyValueError::new_err(format!(
                "tape row {k}: unknown op {code}"
            )))
        }
    })
}

fn slice<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: &'a numpy::PyReadonlyArray<'_, T, D>,
    name: &str,
) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a C-contiguous array")))
}

fn boxes(lo: &[f64], hi: &[f64], what: &str) -> Result<Vec<Interval>, Error> {
    super::intervals(lo, hi, what)
}

/// A float64 array of the given shape holding `v` (row-major).
fn shaped<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, v).reshape(shape)
}

type Bounds<'py> = (Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>);

fn bounds<'py>(py: Python<'py>, v: &[Interval], shape: &[usize]) -> PyResult<Bounds<'py>> {
    Ok((
        shaped(py, v.iter().map(|x| x.lo()).collect(), shape)?,
        shaped(py, v.iter().map(|x| x.hi()).collect(), shape)?,
    ))
}

/// An expression tape: a family's formulas in `params` parameters, evaluated
/// by the core on points, boxes, duals and hyper-duals.
#[pyclass(name = "Tape", module = "ivexpm._core", frozen)]
pub struct PyTape {
    pub(super) inner: Tape,
}

impl PyTape {
    /// Runs `f` off the GIL; on the pool (interruptible) when `count`
    /// evaluations make a batch that the tape runs in parallel.
    fn run<T: Send>(
        &self,
        py: Python<'_>,
        count: usize,
        f: impl FnOnce(&Tape) -> Result<T, Error> + Send,
    ) -> PyResult<T> {
        let tape = &self.inner;
        if count.saturating_mul(tape.len()) >= PARALLEL_SLOTS {
            in_core(py, || f(tape))
        } else {
            in_core_quick(py, || f(tape))
        }
    }

    fn count(&self, rows: usize, cols: usize, name: &str) -> PyResult<usize> {
        if cols != self.inner.params() {
            return Err(PyValueError::new_err(format!(
                "{name} must have shape (P, {}), got (P, {cols})",
                self.inner.params()
            )));
        }
        Ok(rows)
    }
}

#[pymethods]
impl PyTape {
    #[new]
    fn new(
        params: usize,
        code: PyReadonlyArray2<'_, i64>,
        const_lo: PyReadonlyArray1<'_, f64>,
        const_hi: PyReadonlyArray1<'_, f64>,
        outputs: PyReadonlyArray1<'_, i64>,
    ) -> PyResult<PyTape> {
        guarded(|| {
            if code.shape()[1] != 3 {
                return Err(PyValueError::new_err("code must have shape (slots, 3)"));
            }
            let consts = boxes(
                slice(&const_lo, "const_lo")?,
                slice(&const_hi, "const_hi")?,
                "constants",
            )?;
            let rows = slice(&code, "code")?;
            let ops = rows
                .chunks_exact(3)
                .enumerate()
                .map(|(k, r)| op_of([r[0], r[1], r[2]], k, &consts))
                .collect::<PyResult<Vec<Op>>>()?;
            let outs = slice(&outputs, "outputs")?
                .iter()
                .map(|&o| {
                    usize::try_from(o)
                        .map_err(|_| PyValueError::new_err(format!("tape output {o} is negative")))
                })
                .collect::<PyResult<Vec<usize>>>()?;
            Ok(PyTape {
                inner: Tape::new(params, ops, outs)?,
            })
        })
    }

    /// The number of parameters.
    #[getter]
    fn params(&self) -> usize {
        self.inner.params()
    }

    /// The number of outputs.
    #[getter]
    fn outputs(&self) -> usize {
        self.inner.outputs()
    }

    /// The outputs in floating point at each row of ``points`` (P, d): (P, m).
    /// Not rigorous: for ranking points only.
    fn floats<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let [rows, cols] = [points.shape()[0], points.shape()[1]];
        let count = self.count(rows, cols, "points")?;
        let p = slice(&points, "points")?;
        let out = self.run(py, count, |t| t.floats(p, count))?;
        shaped(py, out, &[count, self.inner.outputs()])
    }

    /// Enclosures of the outputs over each box ``[lo, hi]`` (rows of (P, d)
    /// arrays; equal bounds for points): the bounds, each (P, m).
    fn intervals<'py>(
        &self,
        py: Python<'py>,
        lo: PyReadonlyArray2<'py, f64>,
        hi: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bounds<'py>> {
        let count = self.count(lo.shape()[0], lo.shape()[1], "lo")?;
        let b = boxes(slice(&lo, "lo")?, slice(&hi, "hi")?, "boxes")?;
        let out = self.run(py, count, |t| t.intervals(&b, count))?;
        bounds(py, &out, &[count, self.inner.outputs()])
    }

    /// Enclosures of the outputs (P, m) and of their gradients (P, m, d)
    /// over each box, as (value lo, value hi, gradient lo, gradient hi).
    fn gradients<'py>(
        &self,
        py: Python<'py>,
        lo: PyReadonlyArray2<'py, f64>,
        hi: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bounds<'py>, Bounds<'py>)> {
        let count = self.count(lo.shape()[0], lo.shape()[1], "lo")?;
        let b = boxes(slice(&lo, "lo")?, slice(&hi, "hi")?, "boxes")?;
        let (values, grads) = self.run(py, count, |t| t.gradients(&b, count))?;
        let (m, d) = (self.inner.outputs(), self.inner.params());
        Ok((
            bounds(py, &values, &[count, m])?,
            bounds(py, &grads, &[count, m, d])?,
        ))
    }

    /// Enclosures of the outputs over one box, tightened by monotonicity
    /// (the core's `Tape::monotone`): their bounds, each (m,).
    fn monotone<'py>(
        &self,
        py: Python<'py>,
        lo: PyReadonlyArray1<'py, f64>,
        hi: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bounds<'py>> {
        let b = boxes(slice(&lo, "lo")?, slice(&hi, "hi")?, "box")?;
        if b.len() != self.inner.params() {
            return Err(PyValueError::new_err(format!(
                "the box has {} intervals for {} parameters",
                b.len(),
                self.inner.params()
            )));
        }
        let out = self.run(py, 1, |t| t.monotone(&b))?;
        bounds(py, &out, &[self.inner.outputs()])
    }

    /// Enclosures over one box of the outputs (m,), their gradients (m, d)
    /// and their Hessians (m, d (d + 1) / 2: the pairs j <= k in order), each
    /// as (lo, hi).
    fn hyperduals<'py>(
        &self,
        py: Python<'py>,
        lo: PyReadonlyArray1<'py, f64>,
        hi: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bounds<'py>, Bounds<'py>, Bounds<'py>)> {
        let b = boxes(slice(&lo, "lo")?, slice(&hi, "hi")?, "box")?;
        let d = self.inner.params();
        let duals: Vec<HyperDual> = self.run(py, 1, |t| t.hyperduals(&b))?;
        let m = duals.len();
        let values: Vec<Interval> = duals.iter().map(|h| h.value).collect();
        let grads: Vec<Interval> = duals.iter().flat_map(|h| h.grad.iter().copied()).collect();
        let hess: Vec<Interval> = duals.iter().flat_map(|h| h.hess.iter().copied()).collect();
        Ok((
            bounds(py, &values, &[m])?,
            bounds(py, &grads, &[m, d])?,
            bounds(py, &hess, &[m, d * (d + 1) / 2])?,
        ))
    }
}
