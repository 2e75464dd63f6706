//! # ivexpm
//!
//! Guaranteed enclosures of the matrix exponential `exp(A t)` for interval
//! matrices `A`, as in Trabelsi, Yvars, Louati & Haddar (Int. J. Interactive
//! Design and Manufacturing 9(2), 2015, §4) and Goldsztejn & Neumaier
//! (Reliable Computing 2014).
//!
//! * [`round`]: directed rounding by error-free transformations, with no
//!   change of the FPU rounding mode;
//! * [`fpenv`]: round-to-nearest at the entry points, whatever the caller set;
//! * [`Interval`]: tightest IEEE 1788 interval arithmetic on `f64` bounds;
//! * [`IntervalMatrix`]: products, the exact square and norms over nalgebra;
//! * [`expm()`]: the Taylor, Horner and scaling-and-squaring enclosures;
//! * [`taylor`]: order-2 Taylor models of exp(A(p) t) X0 over a parameter box;
//! * [`hyperdual`]: intervals with interval first and second derivatives;
//! * [`interrupt`]: stopping long computations early, on request.
//!
//! Every result is an over-approximation of the exact set. The crate knows
//! nothing about Python: the bindings live behind the `python` feature.

#[macro_use]
mod dispatch;
pub mod engine;
pub mod error;
pub mod expm;
pub mod fpenv;
pub mod hyperdual;
pub mod interrupt;
pub mod interval;
mod lanes;
pub mod matrix;
mod midrad;
mod policy;
pub mod round;
mod shifted;
pub mod tape;
pub mod taylor;

#[cfg(feature = "python")]
mod python;

// The integration tests (tests/suite.rs) are compiled into the unit-test
// binary: one build of the crate for both, where a test binary of their own
// would compile its generic code a third time (issue 21, item 10). They use
// only the public API, by the crate's own name, as an outside crate would.
#[cfg(test)]
extern crate self as ivexpm;
#[cfg(test)]
#[path = "../tests/suite.rs"]
mod suite;

pub use error::Error;
pub use expm::{
    expm, expm_batch, expm_batch_into, expm_one_into, expm_sensitivities_into, Expm, ExpmParams,
    Method, Options,
};
pub use interval::Interval;
pub use matrix::IntervalMatrix;
