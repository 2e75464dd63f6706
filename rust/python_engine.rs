//! The Python face of the modal engine ([`crate::engine`]), for its tests and
//! for the Python layer while the engine is built.

use super::{in_core_quick, Interval};
use crate::engine::complex::CInterval;
use crate::engine::eigen::mode_models as models;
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

/// The four bounds (re lo, re hi, im lo, im hi) of each complex interval.
fn parts(z: impl Iterator<Item = CInterval>) -> Vec<f64> {
    z.flat_map(|c| [c.re.lo(), c.re.hi(), c.im.lo(), c.im.hi()])
        .collect()
}

type Arrays<'py> = Vec<Bound<'py, PyArrayDyn<f64>>>;

/// First-order models of a family's modes over a piece: from the bounds of A
/// at the centre, (n, n), of the d derivatives over the piece, (d, n, n), the
/// piece's radii, (d,), and the start x0, (n,). Returns ``None`` where a pair
/// does not verify or eigenvalues may meet, else four arrays whose last axis
/// holds (re lo, re hi, im lo, im hi): the eigenvalues at the centre (n, 4)
/// and their gradients over the piece (n, d, 4), and the coefficients
/// c[j, i] of mode j in state i at the centre (n, n, 4) and their gradients
/// (n, n, d, 4).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub(super) fn mode_models<'py>(
    py: Python<'py>,
    c_lo: PyReadonlyArray2<'py, f64>,
    c_hi: PyReadonlyArray2<'py, f64>,
    s_lo: PyReadonlyArray3<'py, f64>,
    s_hi: PyReadonlyArray3<'py, f64>,
    radii: PyReadonlyArray1<'py, f64>,
    x0_lo: PyReadonlyArray1<'py, f64>,
    x0_hi: PyReadonlyArray1<'py, f64>,
) -> PyResult<Option<Arrays<'py>>> {
    let n = c_lo.shape()[0];
    let d = s_lo.shape()[0];
    let read2 = |a: &PyReadonlyArray2<'py, f64>| a.as_array().iter().copied().collect::<Vec<f64>>();
    let read3 = |a: &PyReadonlyArray3<'py, f64>| a.as_array().iter().copied().collect::<Vec<f64>>();
    let read1 = |a: &PyReadonlyArray1<'py, f64>| a.as_array().iter().copied().collect::<Vec<f64>>();
    if c_lo.shape() != [n, n]
        || c_hi.shape() != [n, n]
        || s_lo.shape() != [d, n, n]
        || s_hi.shape() != [d, n, n]
        || radii.len() != d
        || x0_lo.len() != n
        || x0_hi.len() != n
    {
        return Err(PyValueError::new_err(
            "mode_models: A must be (n, n), its slopes (d, n, n), the radii (d,) and x0 (n,)",
        ));
    }
    let centre = matrix(&read2(&c_lo), &read2(&c_hi), n, "centre")?;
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
    let radii = read1(&radii);
    let x0 = super::intervals(&read1(&x0_lo), &read1(&x0_hi), "x0")?;
    // Round-to-nearest, which the core's error-free transformations assume,
    // whatever the caller's mode; off the GIL.
    let found = in_core_quick(py, || {
        Ok::<_, PyErr>(models(&centre, &slopes, &radii, &x0, n))
    })?;
    let Some(found) = found else { return Ok(None) };
    let array = |v: Vec<f64>, shape: &[usize]| PyArray1::from_vec(py, v).reshape(shape);
    Ok(Some(vec![
        array(parts(found.iter().map(|m| m.lambda.centre)), &[n, 4])?,
        array(
            parts(found.iter().flat_map(|m| m.lambda.grad.iter().copied())),
            &[n, d, 4],
        )?,
        array(
            parts(found.iter().flat_map(|m| m.coeff.iter().map(|a| a.centre))),
            &[n, n, 4],
        )?,
        array(
            parts(
                found
                    .iter()
                    .flat_map(|m| m.coeff.iter().flat_map(|a| a.grad.iter().copied())),
            ),
            &[n, n, d, 4],
        )?,
    ]))
}
