//! Outward float bounds of the exact value of a Python real number.
//!
//! A float64 holds every float64, float32 and integer up to 2^53 exactly;
//! other inputs need rounding, and rounding to nearest can leave the number
//! the user meant outside the interval (`float(2**53 + 1)` is `2**53`). Each
//! such number becomes the two floats around it, as IEEE 1788 libraries do
//! with decimal strings: Python ints, `Fraction` (any `numbers.Rational`),
//! `Decimal`, numpy integers and floats (`longdouble` among them), decimal
//! strings (`"0.1"`, `"1/3"`, `"-2.5e-3"`, `"inf"`) and IEEE 1788 interval
//! literals (`"[0.1, 0.2]"`). A magnitude beyond the largest float gives
//! `[MAX, inf]` or `[-inf, -MAX]`, never an error.
//!
//! The exact work is Python's own: its int true division is correctly
//! rounded, and its ints compare exactly, so a bound is the nearest float
//! stepped once where it lies on the wrong side. This module asks only the
//! standard library and numpy, never the `ivexpm` package (which sits above
//! the core).

use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError, PyZeroDivisionError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyComplex, PyFloat, PyInt, PyString, PyTuple, PyType};

/// Integers of at most this magnitude are floats exactly.
const EXACT_INT: u64 = 1 << 53;

/// Types of the standard library and numpy, each imported once.
macro_rules! python_types {
    ($($fn_name:ident => $module:literal . $name:literal;)*) => {$(
        fn $fn_name(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
            static CELL: PyOnceLock<Py<PyType>> = PyOnceLock::new();
            CELL.import(py, $module, $name)
        }
    )*};
}

python_types! {
    np_integer => "numpy"."integer";
    np_floating => "numpy"."floating";
    np_complexfloating => "numpy"."complexfloating";
    np_ndarray => "numpy"."ndarray";
    rational_type => "numbers"."Rational";
    real_type => "numbers"."Real";
    decimal_type => "decimal"."Decimal";
    fraction_type => "fractions"."Fraction";
}

/// Floats `(lo, hi)` with `lo <= x <= hi` exactly, or `None` if `x` is no
/// real number. NaN gives `(nan, nan)`, for the caller to reject with its
/// own message; `what` names `x` in the errors of a string that is no number.
pub(super) fn real_bounds(x: &Bound<'_, PyAny>, what: &str) -> PyResult<Option<(f64, f64)>> {
    let py = x.py();
    if x.is_instance_of::<PyFloat>() {
        // numpy's float64 too, a subclass of float.
        let f: f64 = x.extract()?;
        return Ok(Some((f, f)));
    }
    if x.is_instance_of::<PyInt>() || x.is_instance(np_integer(py)?)? {
        // bool too
        if let Ok(v) = x.extract::<i64>()
            && v.unsigned_abs() <= EXACT_INT
        {
            return Ok(Some((v as f64, v as f64)));
        }
        let v = py.get_type::<PyInt>().call1((x,))?;
        return rational_bounds(&v, &1i64.into_pyobject(py)?.into_any()).map(Some);
    }
    if x.is_instance(rational_type(py)?)? {
        let int = py.get_type::<PyInt>();
        let num = int.call1((x.getattr("numerator")?,))?;
        let den = int.call1((x.getattr("denominator")?,))?;
        return fraction_bounds(&fraction_type(py)?.call1((num, den))?).map(Some);
    }
    if x.is_instance(decimal_type(py)?)? {
        if x.call_method0("is_nan")?.is_truthy()? {
            return Ok(Some((f64::NAN, f64::NAN)));
        }
        if x.call_method0("is_infinite")?.is_truthy()? {
            let f: f64 = py.get_type::<PyFloat>().call1((x,))?.extract()?;
            return Ok(Some((f, f)));
        }
        return fraction_bounds(&fraction_type(py)?.call1((x,))?).map(Some);
    }
    if x.is_instance(np_floating(py)?)? {
        // float16, float32, longdouble; float() only where it is exact (a
        // longdouble beyond the floats' range would overflow, with a warning).
        let finite: bool = py
            .import("numpy")?
            .getattr("isfinite")?
            .call1((x,))?
            .is_truthy()?;
        if !finite {
            let f: f64 = py.get_type::<PyFloat>().call1((x,))?.extract()?;
            return Ok(Some((f, f)));
        }
        return ratio_bounds(x).map(Some);
    }
    if let Ok(text) = x.cast::<PyString>() {
        return parse(py, &text.to_cow()?, what).map(Some);
    }
    if x.is_instance(np_ndarray(py)?)? && x.getattr("ndim")?.extract::<usize>()? == 0 {
        return real_bounds(&x.get_item(PyTuple::empty(py))?, what);
    }
    if x.is_instance_of::<PyComplex>()
        || x.is_instance(np_complexfloating(py)?)?
        || x.is_instance_of::<PyBytes>()
    {
        return Ok(None);
    }
    if x.hasattr("as_integer_ratio")? {
        return ratio_bounds(x).map(Some);
    }
    if x.is_instance(real_type(py)?)? || x.hasattr("__float__")? {
        return faithful_bounds(x);
    }
    Ok(None)
}

/// The bounds of `x.as_integer_ratio()`.
fn ratio_bounds(x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
    let ratio = x.call_method0("as_integer_ratio")?;
    let fraction = fraction_type(x.py())?.call1((ratio.get_item(0)?, ratio.get_item(1)?))?;
    fraction_bounds(&fraction)
}

/// The bounds of a `Fraction`, whose denominator is positive.
fn fraction_bounds(q: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
    rational_bounds(&q.getattr("numerator")?, &q.getattr("denominator")?)
}

/// The bounds of `num / den` for Python ints with `den > 0`.
fn rational_bounds(num: &Bound<'_, PyAny>, den: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
    Ok((round_down(num, den)?, -round_down(&num.neg()?, den)?))
}

/// The largest float at most `num / den` (`-inf` below `-MAX`), for Python
/// ints with `den > 0`.
fn round_down(num: &Bound<'_, PyAny>, den: &Bound<'_, PyAny>) -> PyResult<f64> {
    let py = num.py();
    let f: f64 = match num.div(den) {
        // Correctly rounded to nearest.
        Ok(f) => f.extract()?,
        Err(e) if e.is_instance_of::<PyOverflowError>(py) => {
            return Ok(if num.gt(0)? {
                f64::MAX
            } else {
                f64::NEG_INFINITY
            });
        }
        Err(e) => return Err(e),
    };
    if f.is_infinite() {
        return Ok(if f > 0.0 { f64::MAX } else { f64::NEG_INFINITY });
    }
    // f = a / b exactly; f > num / den if and only if a den > num b.
    let ratio = PyFloat::new(py, f).call_method0("as_integer_ratio")?;
    let (a, b) = (ratio.get_item(0)?, ratio.get_item(1)?);
    Ok(if a.mul(den)?.gt(num.mul(&b)?)? {
        f.next_down()
    } else {
        f
    })
}

/// Another real type (mpmath's mpf, say): `float()` is taken as faithful
/// (within an ulp) and comparisons with floats as exact, as they are for the
/// numeric types of the scientific stack.
fn faithful_bounds(x: &Bound<'_, PyAny>) -> PyResult<Option<(f64, f64)>> {
    let py = x.py();
    let f: f64 = match py.get_type::<PyFloat>().call1((x,)) {
        Ok(f) => f.extract()?,
        Err(e) if e.is_instance_of::<PyOverflowError>(py) => {
            return Ok(Some(if x.gt(0)? {
                (f64::MAX, f64::INFINITY)
            } else {
                (f64::NEG_INFINITY, -f64::MAX)
            }));
        }
        Err(e) if e.is_instance_of::<PyTypeError>(py) || e.is_instance_of::<PyValueError>(py) => {
            return Ok(None);
        }
        Err(e) => return Err(e),
    };
    if f.is_nan() || x.eq(f)? {
        return Ok(Some((f, f)));
    }
    if f.is_infinite() {
        return Ok(Some(if f > 0.0 {
            (f64::MAX, f64::INFINITY)
        } else {
            (f64::NEG_INFINITY, -f64::MAX)
        }));
    }
    Ok(Some(if x.gt(f)? {
        (f, f.next_up())
    } else {
        (f.next_down(), f)
    }))
}

/// A decimal number, a fraction (`"1/3"`), an infinity or an IEEE 1788
/// interval literal (`"[0.1, 0.2]"`, `"[0.5]"`), enclosed outward.
fn parse(py: Python<'_>, text: &str, what: &str) -> PyResult<(f64, f64)> {
    // The text as Python shows it, for the errors only.
    let shown = || -> PyResult<String> { Ok(PyString::new(py, text).repr()?.to_string()) };
    let s = text.trim();
    if s.len() >= 2 && s.starts_with('[') && s.ends_with(']') {
        let parts: Vec<&str> = s[1..s.len() - 1].split(',').map(str::trim).collect();
        if parts.len() == 1 && !parts[0].is_empty() {
            return parse(py, parts[0], what);
        }
        if parts.len() != 2 || parts.iter().any(|p| p.is_empty()) {
            return Err(PyValueError::new_err(format!(
                "{what} = {} is not an interval literal such as '[0.1, 0.2]'",
                shown()?
            )));
        }
        let (lo, _) = parse(py, parts[0], what)?;
        let (_, hi) = parse(py, parts[1], what)?;
        if lo > hi {
            return Err(PyValueError::new_err(format!(
                "{what} = {} has its lower bound above its upper bound",
                shown()?
            )));
        }
        return Ok((lo, hi));
    }
    match s.to_lowercase().as_str() {
        "inf" | "+inf" | "infinity" | "+infinity" => return Ok((f64::INFINITY, f64::INFINITY)),
        "-inf" | "-infinity" => return Ok((f64::NEG_INFINITY, f64::NEG_INFINITY)),
        _ => {}
    }
    match fraction_type(py)?.call1((s,)) {
        Ok(q) => fraction_bounds(&q),
        Err(e)
            if e.is_instance_of::<PyValueError>(py)
                || e.is_instance_of::<PyZeroDivisionError>(py) =>
        {
            Err(PyValueError::new_err(format!(
                "{what} = {} is not a decimal number, a fraction such as '1/3', \
                 or an interval literal such as '[0.1, 0.2]'",
                shown()?
            )))
        }
        Err(e) => Err(e),
    }
}

/// `real_bounds(x, what)`: floats `(lo, hi)` around the exact value of the
/// real number `x`, or `None` when it is none (see the module documentation).
#[pyfunction(name = "real_bounds")]
pub(super) fn py_real_bounds(x: &Bound<'_, PyAny>, what: &str) -> PyResult<Option<(f64, f64)>> {
    real_bounds(x, what)
}
