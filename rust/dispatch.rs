//! Run-time choice of CPU features for the hot loops.
//!
//! Wheels are built for baseline x86-64 (no `-C target-cpu=native`), where
//! `f64::mul_add` is a software routine and vectors are two lanes wide. A
//! function wrapped in [`cpu_dispatched!`] is compiled twice, once with the
//! named target features, and that copy runs when the CPU has them. What it
//! calls is `#[inline(always)]`, so it is compiled inside each copy.
//!
//! A kernel that only speeds up a general path (the lane kernels of fixed
//! sizes) is wrapped in [`cpu_only!`] instead: on x86-64 it is compiled once,
//! with the features, and a CPU without them takes the general path, as
//! rigorous (it rounds outward at each operation where the lanes widen once,
//! so the last bits may differ). The kernels are a large share of the crate's code,
//! so a second copy of each would cost build time and run nowhere that
//! matters (every x86-64 CPU since 2013 has AVX2 and FMA).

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

/// `cpu_only!(["avx2", "fma"], fn name(args) -> ret { body })`: `name`
/// returns `Some` of the body, run with the named features, where the CPU
/// supports all of them, and `None` elsewhere, where the caller takes its
/// general path. Off x86-64 the body is compiled plainly and always runs.
macro_rules! cpu_only {
    ([$($feature:tt),+], $(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $body:block) => {
        cpu_only! { @emit [$($feature),+] [$(#[$meta])*] $vis $name ($($arg: $ty),*) [-> $ret] [$ret] $body }
    };
    ([$($feature:tt),+], $(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        cpu_only! { @emit [$($feature),+] [$(#[$meta])*] $vis $name ($($arg: $ty),*) [] [()] $body }
    };
    (@emit [$($feature:tt),+] [$($meta:tt)*] $vis:vis $name:ident ($($arg:ident: $ty:ty),*) [$($arrow:tt)*] [$out:ty] $body:block) => {
        $($meta)*
        $vis fn $name($($arg: $ty),*) -> Option<$out> {
            #[cfg(target_arch = "x86_64")]
            {
                $(#[target_feature(enable = $feature)])+
                fn with_feature($($arg: $ty),*) $($arrow)* $body

                if $(std::arch::is_x86_feature_detected!($feature))&&+ && !$crate::dispatch::general_only() {
                    // SAFETY: the CPU supports the features, as checked on the line above.
                    return Some(unsafe { with_feature($($arg),*) });
                }
                None
            }
            #[cfg(not(target_arch = "x86_64"))]
            {
                fn plain($($arg: $ty),*) $($arrow)* $body
                Some(plain($($arg),*))
            }
        }
    };
}

#[cfg(test)]
thread_local! {
    static GENERAL_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether [`cpu_only!`] kernels stand down on this thread, as on a CPU
/// without their features: a test switch, always `false` outside tests.
#[inline(always)]
pub(crate) fn general_only() -> bool {
    #[cfg(test)]
    {
        GENERAL_ONLY.with(|g| g.get())
    }
    #[cfg(not(test))]
    {
        false
    }
}

/// Runs `f` on this thread as a CPU without the kernels' features would
/// (not on the pool's threads: for kernels called directly).
#[cfg(test)]
pub(crate) fn as_general_only<R>(f: impl FnOnce() -> R) -> R {
    struct Reset;
    impl Drop for Reset {
        fn drop(&mut self) {
            GENERAL_ONLY.with(|g| g.set(false)); // also when f panics
        }
    }
    GENERAL_ONLY.with(|g| g.set(true));
    let _reset = Reset;
    f()
}
