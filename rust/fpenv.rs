//! The floating-point environment at the core's entry points.
//!
//! Every bound in this crate comes from error-free transformations
//! ([`crate::round`]), which are exact only under round-to-nearest, the mode
//! the Rust compiler assumes. A caller (C code, or Python through ctypes) may
//! have set another mode on its thread. Under round-downward, for example,
//! TwoSum no longer recovers the rounding error, and the scaling-and-squaring
//! bounds of a stable matrix come out as [-inf, inf]. [`NearestRounding`]
//! sets round-to-nearest for the duration of a call and restores the caller's
//! mode afterwards, so that results do not depend on it.
//!
//! The mode is per thread: worker threads set it when they start
//! ([`set_nearest`] as a rayon start handler).

use std::os::raw::c_int;

// C99 <fenv.h>, in the C library's libm, which the standard library links.
unsafe extern "C" {
    fn fegetround() -> c_int;
    fn fesetround(mode: c_int) -> c_int;
}

/// FE_TONEAREST: 0 on every target whose C library this crate is built for
/// (glibc and musl on x86-64 and AArch64, macOS, the Windows UCRT).
const FE_TONEAREST: c_int = 0;

/// Whether the calling thread rounds to nearest.
pub fn is_nearest() -> bool {
    // SAFETY: fegetround only reads the thread's floating-point control state.
    unsafe { fegetround() == FE_TONEAREST }
}

/// Sets round-to-nearest on the calling thread.
pub fn set_nearest() {
    // SAFETY: fesetround with a valid mode only writes the thread's control
    // state; round-to-nearest is the mode the compiled code assumes.
    unsafe {
        fesetround(FE_TONEAREST);
    }
}

/// Sets the rounding mode `mode`, one that `fegetround` returned earlier
/// (see [`NearestRounding::caller_mode`]).
pub fn restore(mode: i32) {
    // SAFETY: fesetround rejects (returns nonzero for) modes it does not know,
    // and otherwise only writes the thread's control state.
    unsafe {
        fesetround(mode);
    }
}

/// Round-to-nearest until dropped, then the caller's mode again.
///
/// Creating the guard costs one `fegetround` when the mode is already
/// round-to-nearest (the usual case), and a set and a restore otherwise.
///
/// ```
/// let _nearest = ivexpm::fpenv::NearestRounding::new();
/// assert!(ivexpm::fpenv::is_nearest());
/// ```
#[must_use = "the mode is restored when the guard is dropped"]
pub struct NearestRounding {
    saved: Option<c_int>,
}

impl NearestRounding {
    /// Sets round-to-nearest if the thread uses another mode.
    pub fn new() -> Self {
        // SAFETY: as in `is_nearest` and `set_nearest`.
        let mode = unsafe { fegetround() };
        if mode == FE_TONEAREST {
            return NearestRounding { saved: None };
        }
        set_nearest();
        NearestRounding { saved: Some(mode) }
    }

    /// The mode the caller had, when it was not round-to-nearest.
    pub fn caller_mode(&self) -> Option<i32> {
        self.saved
    }
}

impl Default for NearestRounding {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for NearestRounding {
    fn drop(&mut self) {
        if let Some(mode) = self.saved {
            restore(mode);
        }
    }
}
