//! Run-time choice of CPU features for the hot loops.
//!
//! Wheels are built for baseline x86-64 (no `-C target-cpu=native`), where
//! `f64::mul_add` is a software routine and vectors are two lanes wide. A
//! function wrapped in [`cpu_dispatched!`] is compiled twice, once with the
//! named target features, and that copy runs when the CPU has them. What it
//! calls is `#[inline(always)]`, so it is compiled inside each copy.

/// `cpu_dispatched!(["avx2", "fma"], fn name(args) -> ret { body })`: the
/// body runs with the named features when the CPU supports all of them.
/// A single feature needs no brackets.
macro_rules! cpu_dispatched {
    ([$($feature:tt),+], $(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn generic($($arg: $ty),*) $(-> $ret)? $body

            #[cfg(target_arch = "x86_64")]
            $(#[target_feature(enable = $feature)])+
            fn with_feature($($arg: $ty),*) $(-> $ret)? {
                generic($($arg),*)
            }

            #[cfg(target_arch = "x86_64")]
            if $(std::arch::is_x86_feature_detected!($feature))&&+ {
                // SAFETY: the CPU supports the features, as checked on the line above.
                return unsafe { with_feature($($arg),*) };
            }
            generic($($arg),*)
        }
    };
    ($feature:tt, $($rest:tt)*) => {
        cpu_dispatched! { [$feature], $($rest)* }
    };
}
