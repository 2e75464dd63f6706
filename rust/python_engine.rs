//! The Python face of the modal engine ([`crate::engine`]), for its tests and
//! for the Python layer while the engine is built.

use super::{guarded, Interval};
use crate::engine::eigen::eigen_models as models;
use numpy::{
    PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Column-major intervals of a row-major (n, n) pair of bound arrays.
fn matrix(lo: &[f64], hi: &[f64], n: usize, what: &str) -> PyResult<Vec<Interval>> {
    let v = super::intervals(lo, hi, what)?;
    Ok((0..n * n).map(|k| v[(k % n) * n + k / n]).collect())
}

type Arrays<'py> = Vec<Bound<'py, PyArrayDyn<f64>>>;

/// First-order models of a family's eigenvalues over a piece: from the bounds
/// of A at the centre, (n, n), of the d derivatives over the piece, (d, n, n),
/// and the piece's radii, (d,). Returns ``None`` where a pair does
/// not verify or eigenvalues may meet, else eight arrays: the centre values'
/// (re lo, re hi, im lo, im hi), (n,), and the gradients' likewise, (n, d).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub(super) fn eigen_models<'py>(
    py: Python<'py>,
    c_lo: PyReadonlyArray2<'py, f64>,
    c_hi: PyReadonlyArray2<'py, f64>,
    s_lo: PyReadonlyArray3<'py, f64>,
    s_hi: PyReadonlyArray3<'py, f64>,
    radii: PyReadonlyArray1<'py, f64>,
) -> PyResult<Option<Arrays<'py>>> {
    let n = c_lo.shape()[0];
    let d = s_lo.shape()[0];
    let read2 = |a: &PyReadonlyArray2<'py, f64>| a.as_array().iter().copied().collect::<Vec<f64>>();
    let read3 = |a: &PyReadonlyArray3<'py, f64>| a.as_array().iter().copied().collect::<Vec<f64>>();
    if c_lo.shape() != [n, n] || s_lo.shape() != [d, n, n] {
        return Err(PyValueError::new_err(
            "eigen_models: A must be (n, n) and its slopes (d, n, n)",
        ));
    }
    let centre = matrix(&read2(&c_lo), &read2(&c_hi), n, "centre")?;
    let radii: Vec<f64> = radii.as_array().iter().copied().collect();
    let (sl, sh) = (read3(&s_lo), read3(&s_hi));
    let slopes = (0..d)
        .map(|k| {
            matrix(
                &sl[k * n * n..][..n * n],
                &sh[k * n * n..][..n * n],
                n,
                "slopes",
            )
        })
        .collect::<PyResult<Vec<_>>>()?;
    let found = guarded(|| Ok::<_, PyErr>(models(&centre, &slopes, &radii, n)))?;
    let Some(found) = found else { return Ok(None) };
    let vec = |f: &dyn Fn(&crate::engine::eigen::EigenModel) -> Vec<f64>, shape: &[usize]| {
        PyArray1::from_vec(py, found.iter().flat_map(f).collect()).reshape(shape)
    };
    Ok(Some(vec![
        vec(&|m| vec![m.centre.re.lo()], &[n])?,
        vec(&|m| vec![m.centre.re.hi()], &[n])?,
        vec(&|m| vec![m.centre.im.lo()], &[n])?,
        vec(&|m| vec![m.centre.im.hi()], &[n])?,
        vec(&|m| m.grad.iter().map(|g| g.re.lo()).collect(), &[n, d])?,
        vec(&|m| m.grad.iter().map(|g| g.re.hi()).collect(), &[n, d])?,
        vec(&|m| m.grad.iter().map(|g| g.im.lo()).collect(), &[n, d])?,
        vec(&|m| m.grad.iter().map(|g| g.im.hi()).collect(), &[n, d])?,
    ]))
}
