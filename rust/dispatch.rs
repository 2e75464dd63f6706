//! Run-time choice of hardware FMA for the hot loops.
//!
//! The error-free product behind every directed multiplication needs a fused
//! multiply-add. On baseline x86-64, which is what wheels are built for (no
//! `-C target-cpu=native`), `f64::mul_add` is a software routine. A function
//! wrapped in [`fma_dispatched!`] is compiled twice, once with the `fma`
//! target feature, and the copy is chosen when the CPU has it. The roundings
//! it calls are `#[inline(always)]`, so they are compiled inside each copy.

/// Wraps `fn name(args) body` so that its body runs with FMA when available.
macro_rules! fma_dispatched {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn generic($($arg: $ty),*) $(-> $ret)? $body

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "fma")]
            fn with_fma($($arg: $ty),*) $(-> $ret)? {
                generic($($arg),*)
            }

            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports FMA, as checked on the line above.
                return unsafe { with_fma($($arg),*) };
            }
            generic($($arg),*)
        }
    };
}
