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

/// Plain data whose all-zero bit pattern is a value: the one [`zeroed`] gives.
///
/// # Safety
/// Every field of an implementor is a float or an integer (so any bits are a
/// value), and all zero bits are a valid instance of the type.
pub unsafe trait Zeroable: Copy {}

// SAFETY: any bits are an f64; zero bits are +0.0.
unsafe impl Zeroable for f64 {}
// SAFETY: two f64 fields; zero bits are [+0, +0], Interval::ZERO.
unsafe impl Zeroable for crate::interval::Interval {}

/// [`filled`] with zeros, from memory the allocator hands out already zeroed
/// (`calloc`). A large block then comes as fresh pages from the system, which
/// are zero until first written, so it costs nothing until the kernels write
/// it: `filled` writes every byte first, which for a 1.2 GB batch output took
/// most of a second before the work (or a Ctrl-C) could start.
pub fn zeroed<T: Zeroable>(len: usize, what: &'static str) -> Result<Vec<T>, Error> {
    let bytes = len.saturating_mul(std::mem::size_of::<T>());
    let oom = || Error::OutOfMemory { what, bytes };
    let layout = std::alloc::Layout::array::<T>(len).map_err(|_| oom())?;
    if layout.size() == 0 {
        return Ok(Vec::new());
    }
    // SAFETY: the layout's size is nonzero (checked above).
    let ptr = unsafe { std::alloc::alloc_zeroed(layout) }.cast::<T>();
    if ptr.is_null() {
        return Err(oom());
    }
    // SAFETY: `ptr` comes from the global allocator with the layout of `len`
    // values of T, and all zero bits are a T (the trait's contract), so all
    // `len` of them are initialised.
    Ok(unsafe { Vec::from_raw_parts(ptr, len, len) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeroed_memory_holds_zeros_and_an_impossible_size_is_an_error() {
        let v: Vec<crate::interval::Interval> = zeroed(1000, "z").unwrap();
        assert!(v.iter().all(|&x| x == crate::interval::Interval::ZERO));
        assert!(zeroed::<f64>(0, "z").unwrap().is_empty());
        let e = zeroed::<f64>(usize::MAX / 4, "x").unwrap_err();
        assert!(matches!(e, Error::OutOfMemory { what: "x", .. }));
    }

    #[test]
    fn an_impossible_size_is_an_error_not_an_abort() {
        let e = filled(usize::MAX / 2, 0.0f64, "x").unwrap_err();
        assert!(matches!(e, Error::OutOfMemory { what: "x", .. }));
        assert!(e.to_string().starts_with("cannot allocate"));
        assert_eq!(filled(3, 1u8, "y").unwrap(), vec![1, 1, 1]);
    }
}
