//! The one error type of the core. Arithmetic never fails; constructors,
//! set operations with an empty result and parameter checks do.

use std::fmt;

/// Why an operation of the core refused its input.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// A bound or a value is NaN. `what` names it (for example `"A[1, 0].lo"`).
    NaN { what: String },
    /// `lo > hi`, or a bound that makes the set empty (`lo = +inf`, `hi = -inf`).
    InvalidBounds { what: String, lo: f64, hi: f64 },
    /// The exact result is the empty set, which this crate does not represent.
    Empty { op: &'static str },
    /// Shapes that do not fit together.
    Shape { what: String },
    /// A parameter outside its admissible range; `message` says what would work.
    InvalidParameter { name: &'static str, message: String },
    /// The computation stopped early, on request ([`crate::interrupt`]).
    Interrupted,
    /// An array sized by the input could not be allocated: `what` names it.
    OutOfMemory { what: &'static str, bytes: usize },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NaN { what } => write!(f, "{what} is NaN"),
            Error::InvalidBounds { what, lo, hi } => {
                write!(f, "{what} has invalid bounds [{lo}, {hi}]: need lo <= hi, lo < +inf and hi > -inf")
            }
            Error::Empty { op } => write!(f, "{op}: the result is the empty set"),
            Error::Shape { what } => write!(f, "{what}"),
            Error::InvalidParameter { name, message } => write!(f, "{name}: {message}"),
            Error::Interrupted => write!(f, "interrupted"),
            Error::OutOfMemory { what, bytes } => {
                write!(f, "cannot allocate {bytes} bytes for {what}")
            }
        }
    }
}

impl std::error::Error for Error {}

/// A vector of `len` copies of `value`, or [`Error::OutOfMemory`] where `vec!`
/// would abort the process: for arrays whose size the caller chose (times,
/// batches), which a Python user can make larger than memory. Callers compute
/// `len` with saturating arithmetic, so an overflowing size fails here too.
pub fn filled<T: Clone>(len: usize, value: T, what: &'static str) -> Result<Vec<T>, Error> {
    let bytes = len.saturating_mul(std::mem::size_of::<T>());
    let mut v = Vec::new();
    v.try_reserve_exact(len)
        .map_err(|_| Error::OutOfMemory { what, bytes })?;
    v.resize(len, value);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_impossible_size_is_an_error_not_an_abort() {
        let e = filled(usize::MAX / 2, 0.0f64, "x").unwrap_err();
        assert!(matches!(e, Error::OutOfMemory { what: "x", .. }));
        assert!(e.to_string().starts_with("cannot allocate"));
        assert_eq!(filled(3, 1u8, "y").unwrap(), vec![1, 1, 1]);
    }
}
