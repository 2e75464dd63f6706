//! The Horner and scaling-and-squaring enclosures of an n x n matrix with
//! n <= 8, on the stack.
//!
//! The steps, formulas and rounding are those of the general path in
//! `mod.rs`, in the same order, so the two agree bit for bit (a test checks
//! this). What differs is where the matrix lives: in a [`LaneMatrix`] from
//! the scaled input to the unbalanced result, so there are no heap buffers
//! for matrices, no conversion between kernels, and the whole computation is
//! compiled for AVX2 and FMA when the CPU has them. Models of 2 to 8 states
//! are the common case, and at these sizes that overhead was about a third of
//! the time.
//!
//! The lane kernels need finite bounds. Where a product or a square would
//! see an infinite bound (an exponential that overflows), this path gives up
//! and the general path, whose scalar kernels handle infinities, runs instead.

use super::{choose, remainder_bound, scaled_norms, time_factors, ExpmParams, Method, Options};
use crate::error::Error;
use crate::interval::Interval;
use crate::lanes::LaneMatrix;
use crate::policy::{max, min, Outward, Policy};
use crate::round::exp2i;

/// What the small path concluded: a result, an error of the options, or
/// "run the general path".
pub(super) type Outcome = Option<Result<Vec<ExpmParams>, Error>>;

#[inline(always)]
fn enclose_n<const N: usize>(
    a: &[Interval],
    t: f64,
    method: Method,
    opts: Options,
    outs: &mut [&mut [Interval]],
) -> Outcome {
    debug_assert!(method != Method::Taylor);
    let a = &a[..N * N];
    let mut b = LaneMatrix::<N>::load(a);
    let mut e = [0i32; N];
    if method == Method::ScalingSquaring {
        super::balance::balance_into(|i, j| b.get(i, j).mag(), &mut e);
        if e.iter().any(|&k| k != 0) {
            b.scale_by_powers_of_two(&similarity_factors(&e, 1));
        }
    }
    let (norm, rad) = scaled_norms(norm_inf_upper(&b), norm_rad(&b), t);
    let narrowest = min_rad(&b) * t.abs();
    let (order, squarings) = match choose(norm, rad, narrowest, method, opts) {
        Err(err) => return Some(Err(err)),
        Ok(Some(p)) => p,
        Ok(None) => return None,
    };
    let (t1, t2) = time_factors(t, squarings);
    let mut x = b;
    // t 2^-s is a power of two when t is (t = 1 in most batches): then, if
    // no product leaves the normal range, all of them are exact, in lanes.
    let power_of_two = t2.is_none() && t1.to_bits() & ((1u64 << 52) - 1) == 0;
    if power_of_two {
        x.scale_by_powers_of_two(&[[t1; N]; N]);
    } else {
        for c in 0..N {
            for r in 0..N {
                let mut v = x.get(r, c).scale(t1);
                if let Some(t2) = t2 {
                    v = v.scale(t2);
                }
                x.set(r, c, v);
            }
        }
    }
    let rho = remainder_bound(norm_inf_upper(&x), order)?;
    if !x.is_bounded() {
        return None;
    }
    let mut h = horner(&x, order)?;
    if rho > 0.0 {
        let rem = Interval::from_bounds(-rho, rho);
        for c in 0..N {
            for r in 0..N {
                h.set(r, c, Outward::add(h.get(r, c), rem));
            }
        }
    }
    // h is finite: the Horner sum of a finite x of norm below K + 2, plus rho.
    // outs[i] is the result at t 2^i: i more squarings (see super::doubling_chains).
    let mut params = Vec::with_capacity(outs.len());
    for (i, out) in outs.iter_mut().enumerate() {
        let more = if i == 0 { squarings } else { 1 };
        for _ in 0..more {
            let (sq, bounded) = h.square_tracked();
            if !bounded {
                return None;
            }
            h = sq;
        }
        let mut y = h;
        if e.iter().any(|&k| k != 0) {
            y.scale_by_powers_of_two(&similarity_factors(&e, -1));
        }
        y.store(out);
        params.push(ExpmParams {
            order,
            squarings: squarings + i as u32,
            bounded: y.is_bounded(), // unbalancing can still overflow
        });
    }
    Some(Ok(params))
}

/// The factors `2^(sign (e_c - e_r))` of entry `(r, c)` under the balancing
/// similarity `D^-1 A D` (`sign = 1`) or its inverse (`sign = -1`), by column.
#[inline(always)]
fn similarity_factors<const N: usize>(e: &[i32; N], sign: i32) -> [[f64; N]; N] {
    std::array::from_fn(|c| std::array::from_fn(|r| exp2i(sign * (e[c] - e[r]))))
}

/// [`super::horner::horner_sum`] on lanes; `None` if a bound became infinite.
#[inline(always)]
fn horner<const N: usize>(x: &LaneMatrix<N>, order: usize) -> Option<LaneMatrix<N>> {
    let divided = |k: usize| x.div_positive(k as f64);
    let plus_identity = |mut m: LaneMatrix<N>| {
        for i in 0..N {
            m.set(i, i, Outward::add(m.get(i, i), Interval::ONE));
        }
        m
    };
    if order == 0 {
        return Some(identity());
    }
    // x is finite, so I + x/K is too, and each product says whether it stayed finite.
    let mut h = plus_identity(divided(order));
    for k in (1..order).rev() {
        let (p, bounded) = divided(k).mul_tracked(&h);
        if !bounded {
            return None;
        }
        h = plus_identity(p);
    }
    Some(h)
}

#[inline(always)]
fn identity<const N: usize>() -> LaneMatrix<N> {
    let mut m = LaneMatrix {
        lo: [[0.0; N]; N],
        hi: [[0.0; N]; N],
    };
    for i in 0..N {
        (m.lo[i][i], m.hi[i][i]) = (1.0, 1.0);
    }
    m
}

/// [`crate::matrix::norm_inf_upper`] with the same summation order.
#[inline(always)]
fn norm_inf_upper<const N: usize>(x: &LaneMatrix<N>) -> f64 {
    let inflate = 1.0 + 2.0 * N as f64 * f64::EPSILON;
    let mut best = 0.0_f64;
    for r in 0..N {
        let mut s = 0.0;
        for c in 0..N {
            s += x.get(r, c).mag();
        }
        // Not `best.max(s)`: see crate::matrix::norm_inf_upper.
        best = max(best, s);
    }
    if best == 0.0 {
        return 0.0;
    }
    crate::policy::up(best * inflate)
}

/// `super::norm_rad` with the same summation order.
#[inline(always)]
fn norm_rad<const N: usize>(x: &LaneMatrix<N>) -> f64 {
    (0..N)
        .map(|r| (0..N).map(|c| 0.5 * (x.hi[c][r] - x.lo[c][r])).sum::<f64>())
        .fold(0.0, max)
}

/// `super::min_rad` (a minimum is exact in any order).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise loops are what vectorizes
fn min_rad<const N: usize>(x: &LaneMatrix<N>) -> f64 {
    let mut m = [f64::INFINITY; N];
    for c in 0..N {
        for r in 0..N {
            m[r] = min(m[r], 0.5 * (x.hi[c][r] - x.lo[c][r]));
        }
    }
    m.into_iter().fold(f64::INFINITY, min)
}

macro_rules! small_sizes {
    ($($n:literal => $name:ident),*) => {
        $(
            cpu_only! { ["avx2", "fma"],
                fn $name(a: &[Interval], t: f64, method: Method, opts: Options, outs: &mut [&mut [Interval]]) -> Outcome {
                    enclose_n::<$n>(a, t, method, opts, outs)
                }
            }
        )*

        /// Encloses `exp(A t)` for a column-major n x n `a` into `outs` when n
        /// is one of the sizes handled here and the method is Horner or
        /// scaling_squaring; `None` means the general path must run.
        pub(super) fn enclose(
            a: &[Interval],
            n: usize,
            t: f64,
            method: Method,
            opts: Options,
            outs: &mut [&mut [Interval]],
        ) -> Outcome {
            if method == Method::Taylor {
                return None;
            }
            match n {
                $($n => $name(a, t, method, opts, outs).flatten(),)*
                _ => None,
            }
        }
    };
}

small_sizes! { 2 => enclose2, 3 => enclose3, 4 => enclose4, 5 => enclose5, 6 => enclose6, 7 => enclose7, 8 => enclose8 }

#[cfg(test)]
mod tests {
    use super::super::enclose_general;
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// The stack path must be the general path, bit for bit, including where
    /// it hands over (overflow) and where the options are refused.
    #[test]
    fn agrees_bit_for_bit_with_the_general_path() {
        let mut rng = StdRng::seed_from_u64(11);
        let mut handled = 0;
        for case in 0..3000 {
            let n = 2 + case % 7;
            let scale = [1e-3, 0.5, 3.0, 40.0, 400.0][case % 5];
            let rel = [0.0, 1e-8, 1e-3, 0.3][case / 5 % 4];
            let a: Vec<Interval> = (0..n * n)
                .map(|_| {
                    let m: f64 = rng.random_range(-scale..scale);
                    let r = rel * m.abs() * rng.random::<f64>();
                    Interval::new(m - r, m + r).unwrap()
                })
                .collect();
            let t = [1.0, -2.5, 0.0, 7.0][case % 4];
            let method = if case % 3 == 0 {
                Method::Horner
            } else {
                Method::ScalingSquaring
            };
            let opts = match case % 11 {
                3 => Options {
                    order: Some(6),
                    squarings: None,
                },
                7 => Options {
                    order: None,
                    squarings: Some(3),
                },
                _ => Options::default(),
            };
            let mut general = vec![Interval::ZERO; n * n];
            let mut stack = vec![Interval::ZERO; n * n];
            let want = enclose_general(&a, n, t, method, opts, &mut [&mut general[..]]);
            let Some(got) = enclose(&a, n, t, method, opts, &mut [&mut stack[..]]) else {
                continue;
            };
            handled += 1;
            match (want, got) {
                (Ok(w), Ok(g)) => {
                    assert_eq!(w, g, "case {case}");
                    for (x, y) in general.iter().zip(&stack) {
                        assert_eq!(x.lo().to_bits(), y.lo().to_bits(), "case {case}");
                        assert_eq!(x.hi().to_bits(), y.hi().to_bits(), "case {case}");
                    }
                }
                (Err(w), Err(g)) => assert_eq!(w.to_string(), g.to_string()),
                (w, g) => panic!("case {case}: {w:?} vs {g:?}"),
            }
        }
        // A CPU without AVX2 and FMA has no stack path (cpu_only!): every case is general.
        #[cfg(target_arch = "x86_64")]
        let lanes = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        #[cfg(not(target_arch = "x86_64"))]
        let lanes = true;
        assert!(
            !lanes || handled > 2000,
            "only {handled} cases took the stack path"
        );
    }

    macro_rules! norm_under_avx {
        ($($n:literal => $name:ident),*) => {$(
            cpu_dispatched! { ["avx2", "fma"],
                fn $name(x: &LaneMatrix<$n>) -> f64 {
                    norm_inf_upper(x)
                }
            }
        )*};
    }
    norm_under_avx! { 2 => norm2, 3 => norm3, 4 => norm4, 5 => norm5, 6 => norm6, 7 => norm7, 8 => norm8 }

    fn heavy_row<const N: usize>(row: usize) -> LaneMatrix<N> {
        let mut m = identity::<N>();
        for c in 0..N {
            for r in 0..N {
                let v = if r == row { 2.0 } else { 1.0 };
                m.set(r, c, Interval::new(-v, 0.5).unwrap());
            }
        }
        m
    }

    /// rustc 1.95 miscompiled `best.max(row_sum)` under AVX for N = 6 and 7,
    /// dropping the last row (see crate::matrix::norm_inf_upper): an
    /// underestimated norm gives an underestimated remainder.
    #[test]
    fn norms_see_every_row_under_avx() {
        macro_rules! check {
            ($($n:literal => $f:ident),*) => {$(
                for row in 0..$n {
                    let got = $f(&heavy_row::<$n>(row));
                    assert!(got >= 2.0 * $n as f64, "n = {}, heavy row {row}: {got}", $n);
                }
            )*};
        }
        check! { 2 => norm2, 3 => norm3, 4 => norm4, 5 => norm5, 6 => norm6, 7 => norm7, 8 => norm8 }
    }
}
