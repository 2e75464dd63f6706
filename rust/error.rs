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
        }
    }
}

impl std::error::Error for Error {}
