//! The Python face of the modal engine ([`crate::engine`]), for its tests and
//! for the Python layer while the engine is built.

use super::in_core_quick;
use super::python_tape::PyTape;
use crate::engine::affine::Af;
use crate::engine::complex::CInterval;
use crate::engine::eigen::mode_models as models;
use crate::engine::envelope::piece_form;
use crate::engine::envelope::{modal_envelope as envelope, Resolution};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The four bounds (re lo, re hi, im lo, im hi) of each complex interval.
fn parts(z: impl Iterator<Item = CInterval>) -> Vec<f64> {
    z.flat_map(|c| [c.re.lo(), c.re.hi(), c.im.lo(), c.im.hi()])
        .collect()
}

/// A box's bounds and a start's intervals, checked.
fn piece_args<'a>(
    lo: &'a PyReadonlyArray1<'_, f64>,
    hi: &'a PyReadonlyArray1<'_, f64>,
    x0_lo: &PyReadonlyArray1<'_, f64>,
    x0_hi: &PyReadonlyArray1<'_, f64>,
) -> PyResult<(&'a [f64], &'a [f64], Vec<crate::interval::Interval>)> {
    let x0 = super::intervals(
        super::read(x0_lo, "x0_lo")?,
        super::read(x0_hi, "x0_hi")?,
        "x0",
    )?;
    Ok((super::read(lo, "lo")?, super::read(hi, "hi")?, x0))
}

/// A C-contiguous 2-D array's values, row by row.
fn contiguous<'a>(x: &'a PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<&'a [f64]> {
    x.as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a contiguous float64 array")))
}

type Arrays<'py> = Vec<Bound<'py, PyArrayDyn<f64>>>;
type Bounds<'py> = (Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>);

/// Models of a family's modes over the piece `[lo, hi]`, for the family whose
/// n x n entries, row by row, are `tape`'s outputs, and the start `x0`.
/// Returns ``None`` where a pair does not verify or eigenvalues may meet,
/// else four arrays whose last axis holds (re lo, re hi, im lo, im hi): the
/// eigenvalues' second-order forms as a centre (n, 4) that holds all but the
/// first-order terms and the coefficients (n, d, 4) of the offsets from the
/// piece's centre, and the
/// same for the coefficients c[j, i] of mode j in state i, (n, n, 4) and
/// (n, n, d, 4).
#[pyfunction]
pub(super) fn mode_models<'py>(
    py: Python<'py>,
    tape: &PyTape,
    n: usize,
    lo: PyReadonlyArray1<'py, f64>,
    hi: PyReadonlyArray1<'py, f64>,
    x0_lo: PyReadonlyArray1<'py, f64>,
    x0_hi: PyReadonlyArray1<'py, f64>,
) -> PyResult<Option<Arrays<'py>>> {
    let (lo, hi, x0) = piece_args(&lo, &hi, &x0_lo, &x0_hi)?;
    let tape = &tape.inner;
    let d = tape.params();
    if n == 0 || tape.outputs() != n * n || lo.len() != d || hi.len() != d || x0.len() != n {
        return Err(PyValueError::new_err(format!(
            "mode_models: a tape of {} outputs for n = {n} (n >= 1); lo and hi need {d} entries, x0 {n}",
            tape.outputs()
        )));
    }
    // Round-to-nearest, which the core's error-free transformations assume,
    // whatever the caller's mode; off the GIL.
    let found = in_core_quick(py, || {
        Ok::<_, PyErr>(piece_form(tape, n, lo, hi).and_then(|f| Some((models(&f, &x0)?, f.piece))))
    })?;
    let Some((found, piece)) = found else {
        return Ok(None);
    };
    let centre = |f: &Af| f.c + f.second(&piece) + f.e;
    let array = |v: Vec<f64>, shape: &[usize]| PyArray1::from_vec(py, v).reshape(shape);
    Ok(Some(vec![
        array(parts(found.iter().map(|m| centre(&m.lambda))), &[n, 4])?,
        array(
            parts(found.iter().flat_map(|m| m.lambda.g.iter().copied())),
            &[n, d, 4],
        )?,
        array(
            parts(found.iter().flat_map(|m| m.coeff.iter().map(centre))),
            &[n, n, 4],
        )?,
        array(
            parts(
                found
                    .iter()
                    .flat_map(|m| m.coeff.iter().flat_map(|a| a.g.iter().copied())),
            ),
            &[n, n, d, 4],
        )?,
    ]))
}

/// The modal-exponent envelope of `e^(A(p) t) x0` over the box `[lo, hi]`
/// for the family whose n x n entries, row by row, are `tape`'s outputs: at
/// each of `times`, bounds `(lo, hi)` of shape (k, n), unbounded where no
/// piece's modes verified. `levels` halvings of the box by phase spread
/// (2^levels pieces at most), then up to `splits` halvings per time and state
/// where its bound's ends are. `known_lo` and `known_hi` (k, n), an enclosure
/// that holds already, stop the halving of an end it holds as closely.
#[pyfunction]
#[pyo3(signature = (tape, n, lo, hi, x0_lo, x0_hi, times, levels, splits = 0, known_lo = None, known_hi = None))]
#[allow(clippy::too_many_arguments)]
pub(super) fn modal_envelope<'py>(
    py: Python<'py>,
    tape: &PyTape,
    n: usize,
    lo: PyReadonlyArray1<'py, f64>,
    hi: PyReadonlyArray1<'py, f64>,
    x0_lo: PyReadonlyArray1<'py, f64>,
    x0_hi: PyReadonlyArray1<'py, f64>,
    times: PyReadonlyArray1<'py, f64>,
    levels: usize,
    splits: usize,
    known_lo: Option<PyReadonlyArray2<'py, f64>>,
    known_hi: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bounds<'py>> {
    let (lo, hi, x0) = piece_args(&lo, &hi, &x0_lo, &x0_hi)?;
    let times = super::read(&times, "times")?;
    let tape = &tape.inner;
    let resolution = Resolution { levels, splits };
    let known = match (&known_lo, &known_hi) {
        (None, None) => Vec::new(),
        (Some(a), Some(b)) => super::intervals(
            contiguous(a, "known_lo")?,
            contiguous(b, "known_hi")?,
            "known",
        )?,
        _ => {
            return Err(PyValueError::new_err(
                "modal_envelope: known_lo and known_hi go together",
            ))
        }
    };
    let out = super::in_core(py, || {
        envelope(tape, n, lo, hi, &x0, times, resolution, &known)
    })?;
    let k = times.len();
    let (l, h): (Vec<f64>, Vec<f64>) = out.iter().map(|x| (x.lo(), x.hi())).unzip();
    Ok((
        PyArray1::from_vec(py, l).reshape(&[k, n][..])?,
        PyArray1::from_vec(py, h).reshape(&[k, n][..])?,
    ))
}
