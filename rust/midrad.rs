//! Interval matrix products in midpoint-radius form, on float matrix
//! products (Rump's idea), for the sizes where entry-by-entry interval
//! arithmetic is far too slow.
//!
//! Each factor is split into a midpoint and a radius matrix, `X ⊆ <m, r>`.
//! For `a ∈ <ma, ra>` and `b ∈ <mb, rb>`, `|a b - ma mb| <= |ma| rb +
//! ra (|mb| + rb)`, so the product lies in `<ma mb, |ma| rb + ra (|mb| + rb)>`.
//! Both parts are float matrix products rounded to nearest (nalgebra's gemm,
//! matrixmultiply underneath), and a-priori bounds of their rounding errors
//! make the result rigorous with no change of rounding mode. The entry-wise
//! steps are rounded to nearest too, each inflated by a factor that covers
//! its own rounding, so that they vectorize; only the scalar constants use
//! the exactly rounded operations of [`crate::round`]. The derivation, step by step, is in docs/algorithms.md
//! ("Midpoint-radius products"); in short, with `u = 2^-53`, `η = 2^-1074`
//! and `γ_m = m u / (1 - m u)`:
//!
//! - `M = fl(ma mb)` with inner dimension `k` is within `γ_k |ma||mb| + 2 k η`
//!   of `ma mb`, whatever the order of the sums;
//! - the radius and that error are one product of non-negative matrices,
//!   `S = fl([|ma| ra] [q1; q2])` with `q1 >= rb + 2 γ_k |mb|` (less `η/2`
//!   where that product underflows) and `q2 >= |mb| + rb`: the exact product
//!   of those factors is at most `(S + 2 k η) / (1 - γ_2k)`;
//! - so `R >= S / (1 - γ_2k) + k η (2 / (1 - γ_2k) + 2 + max|ma|)`
//!   covers the radius and every rounding error, and the result is
//!   `[M - R, M + R]`, rounded outward.
//!
//! Compared with the infimum-supremum product of [`crate::matrix`], the
//! midpoint-radius one is at most 1.5 times wider, and as tight as it for
//! thin intervals (relative radii well below one), the case of large models.
//! It costs three float matrix products of the same size. Entries whose
//! bounds overflow, and only those, come out as `[-inf, +inf]`.
//!
//! Large products run on the core's thread pool by blocks of columns, and
//! check the caller's interrupt token between blocks.

use crate::interval::Interval;
use crate::round::{add_up, div_up, mul_up, sub_down};
use nalgebra::{DMatrixView, DMatrixViewMut};
use rayon::prelude::*;

/// `u`, the unit roundoff of round-to-nearest `f64`.
const U: f64 = f64::EPSILON / 2.0;

/// Multiply-adds (`n k p`) from which a product is split into column blocks
/// on the thread pool: about 0.1 ms of float work (from n = 51 for a square).
const PARALLEL_WORK: usize = 1 << 17;

/// The most columns of the result per block: the grain of parallelism, and of
/// polling for an interrupt (a block of an 800 x 800 product is a few
/// milliseconds).
const BLOCK_COLUMNS: usize = 32;

/// `γ_m = m u / (1 - m u)`, rounded up.
fn gamma(m: usize) -> f64 {
    let mu = mul_up(m as f64, U);
    div_up(mu, sub_down(1.0, mu))
}

/// `1 + 8 u`: a factor by which one rounding to nearest of a non-negative
/// `x`, times it, is still at least `x / (1 - u)^2` when the product is a
/// normal number (and at least `x` when it is subnormal).
const INFLATE: f64 = 1.0 + 8.0 * U;

cpu_dispatched! { "avx2",
/// A midpoint and a radius for each entry, with `x ⊆ <mid, rad>`.
///
/// Any float will do as the midpoint. The distances to the bounds are
/// rounded to nearest, exactly where they are subnormal and within `u`
/// otherwise, so one inflation covers them.
fn split(x: &[Interval]) -> (Vec<f64>, Vec<f64>) {
    // Halving first cannot overflow.
    let mid: Vec<f64> = x.iter().map(|v| 0.5 * v.lo() + 0.5 * v.hi()).collect();
    let rad = x
        .iter()
        .zip(&mid)
        .map(|(v, m)| larger((m - v.lo()).abs(), (v.hi() - m).abs()) * INFLATE)
        .collect();
    (mid, rad)
}
}

/// The larger of two numbers that are not NaN, in one instruction (`f64::max`
/// also handles NaN, which these are not).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

cpu_dispatched! { "avx2",
/// The radius product's left factor `[|ma| ra]` (n x 2k) and the largest
/// `|ma_il|` of each row.
fn left_factor(ma: &[f64], ra: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut abs_a = Vec::with_capacity(2 * ma.len());
    abs_a.extend(ma.iter().map(|x| x.abs()));
    abs_a.extend_from_slice(ra);
    let mut row_max = vec![0.0_f64; n];
    for col in abs_a[..ma.len()].chunks_exact(n) {
        for (m, x) in row_max.iter_mut().zip(col) {
            *m = larger(*m, *x);
        }
    }
    (abs_a, row_max)
}
}

cpu_dispatched! { "avx2",
/// The radius product's right factor `[q1; q2]` (2k x p), column by column:
/// `q1 = (rb + c |mb|)(1 + 8u)` and `q2 = (|mb| + rb)(1 + 8u)`.
fn right_factor(mb: &[f64], rb: &[f64], k: usize, c: f64) -> Vec<f64> {
    let mut q = Vec::with_capacity(2 * mb.len());
    for (m, r) in mb.chunks_exact(k).zip(rb.chunks_exact(k)) {
        q.extend(m.iter().zip(r).map(|(m, r)| (r + c * m.abs()) * INFLATE));
        q.extend(m.iter().zip(r).map(|(m, r)| (m.abs() + r) * INFLATE));
    }
    q
}
}

cpu_dispatched! { "avx2",
/// A block's bounds from its midpoints `mid` and radius sums `rad` (n rows):
/// `R = fl(S scale + tail_i)`, widened to `R' = fl(fl(fl(4 u |M|) + R)(1 + 8 u))`,
/// for which `fl(M -+ R')` lies outside `M -+ R` (docs/algorithms.md, step 5).
/// Entries whose midpoint or radius overflowed are `[-inf, +inf]`.
fn finish(mid: &[f64], rad: &[f64], tail: &[f64], scale: f64, out: &mut [Interval]) {
    let n = tail.len();
    let mut finite = true;
    let columns = out.chunks_exact_mut(n).zip(mid.chunks_exact(n)).zip(rad.chunks_exact(n));
    for ((o, m), s) in columns {
        for (((o, m), s), tail) in o.iter_mut().zip(m).zip(s).zip(tail) {
            let r = s * scale + tail;
            let wide = (m.abs() * (4.0 * U) + r) * INFLATE;
            // False where m or r is NaN or infinite (or their sum overflows).
            finite &= m.abs() + r < f64::INFINITY;
            *o = Interval::from_bounds(m - wide, m + wide);
        }
    }
    if !finite {
        let tails = tail.iter().cycle();
        for (((o, m), s), tail) in out.iter_mut().zip(mid).zip(rad).zip(tails) {
            if !(m.is_finite() && (s * scale + tail).is_finite()) {
                *o = Interval::ENTIRE;
            }
        }
    }
}
}

/// `out = a b` for column-major `a` (n x k) and `b` (k x p) with finite
/// bounds, in midpoint-radius form (module documentation).
pub(crate) fn mul_into(
    a: &[Interval],
    b: &[Interval],
    out: &mut [Interval],
    n: usize,
    k: usize,
    p: usize,
) {
    let (a, b, out) = (&a[..n * k], &b[..k * p], &mut out[..n * p]);
    if n == 0 || p == 0 {
        return;
    }
    if k == 0 {
        out.fill(Interval::ZERO);
        return;
    }
    let (ma, ra) = split(a);
    // A square (most of an exponential's products) splits its factor once.
    let square = std::ptr::eq(a, b) && n == k;
    let split_b;
    let (mb, rb) = if square {
        (&ma, &ra)
    } else {
        split_b = split(b);
        (&split_b.0, &split_b.1)
    };
    // [|ma| ra], n x 2k: the columns of |ma|, then those of ra; and
    // max_l |ma_il|, row by row.
    let (abs_a, row_max) = left_factor(&ma, &ra, n);
    // [q1; q2], 2k x p, column by column: each a sum rounded to nearest
    // (exact where it is subnormal), then inflated; q1's product c |mb| may
    // also underflow, by at most η/2, which `tail` pays for below.
    let q = right_factor(mb, rb, k, mul_up(2.0, gamma(k)));
    // R >= S scale + tail'_i in row i, with scale = 1 / (1 - γ_2k) and
    // tail'_i = 2 k η scale + 2 k η + k max_l |ma_il| η, all rounded up;
    // computed per entry as fl(fl(S scale') + tail_i), where
    // scale' = scale (1 + 8 u) pays for the product's rounding and
    // tail_i >= (tail'_i + η)(1 + 4 u) for its underflow and the sum's rounding.
    let eta = f64::from_bits(1);
    let scale = div_up(1.0, sub_down(1.0, gamma(2 * k)));
    // The products' underflows, η/2 each, and their growth through the sums.
    let k_eta = (2 * k) as f64 * eta; // exact: a multiple of the least subnormal
    let rounding = add_up(mul_up(k_eta, scale), k_eta);
    // tail_i = fl(fl(2 k η max_l |ma_il|) + base), rounded to nearest: the
    // product is at least 2 k η m (1 - u) - η/2, which is at least k η m (1 + 4 u)
    // less η/2, and base pays for that η/2 and the sum's rounding. (Directed
    // products of subnormals are slow, and there is one per row.)
    let base = mul_up(add_up(rounding, 2.0 * eta), INFLATE);
    let tail: Vec<f64> = row_max.iter().map(|m| k_eta * m + base).collect();
    let scale = mul_up(scale, INFLATE);
    let ma = DMatrixView::from_slice(&ma, n, k);
    let abs_a = DMatrixView::from_slice(&abs_a, n, 2 * k);
    // One block of result columns [j0, j0 + cols).
    let block = |j0: usize, out: &mut [Interval]| {
        let cols = out.len() / n;
        let mut mid = vec![0.0; n * cols];
        let mut rad = vec![0.0; n * cols];
        DMatrixViewMut::from_slice(&mut mid, n, cols).gemm(
            1.0,
            &ma,
            &DMatrixView::from_slice(&mb[j0 * k..][..k * cols], k, cols),
            0.0,
        );
        DMatrixViewMut::from_slice(&mut rad, n, cols).gemm(
            1.0,
            &abs_a,
            &DMatrixView::from_slice(&q[2 * j0 * k..][..2 * k * cols], 2 * k, cols),
            0.0,
        );
        finish(&mid, &rad, &tail, scale, out);
    };
    if n * k * p < PARALLEL_WORK {
        block(0, out);
        return;
    }
    // Blocks of at most BLOCK_COLUMNS columns, at least two, of equal widths
    // (give or take one), so that both cores have work.
    let cols = p.div_ceil(p.div_ceil(BLOCK_COLUMNS).max(2));
    let token = crate::interrupt::current();
    out.par_chunks_mut(n * cols)
        .enumerate()
        .for_each(|(i, chunk)| {
            if token.is_requested() {
                // The caller reports the interrupt; what it discards is still
                // an enclosure.
                chunk.fill(Interval::ENTIRE);
            } else {
                block(i * cols, chunk);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::tests::{exact_mul, q};
    use num_rational::BigRational;
    use proptest::prelude::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// The exact bounds of `sum_l a_il b_lj`, the hull of the exact products.
    fn exact_entry(
        a: &[Interval],
        b: &[Interval],
        n: usize,
        k: usize,
        i: usize,
        j: usize,
    ) -> (BigRational, BigRational) {
        let (mut lo, mut hi) = (q(0.0), q(0.0));
        for l in 0..k {
            let (plo, phi) = exact_mul(a[i + l * n], b[l + j * k]);
            lo += plo;
            hi += phi;
        }
        (lo, hi)
    }

    fn interval(scale: f64) -> impl Strategy<Value = Interval> {
        (-1.0..1.0f64, 0.0..1.0f64, -60i32..60).prop_map(move |(m, r, e)| {
            let m = m * scale * 2f64.powi(e / 20);
            let r = r * r * r * scale;
            Interval::from_bounds(m - r, m + r)
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn encloses_the_exact_product(
            (n, k, p) in (1usize..7, 1usize..7, 1usize..7),
            scale in prop_oneof![Just(1.0), Just(1e-300), Just(1e300), Just(1e-160)],
            // With 1e-300 products underflow into the subnormals (against 1e300
            // only the error term 2 γ_k |mb| does); with 1e300, some overflow.
            scale_b in prop_oneof![Just(1.0), Just(1e-20), Just(1e8), Just(1e-300)],
            seed in proptest::collection::vec(interval(1.0), 2 * 36),
        ) {
            let a: Vec<Interval> = seed[..n * k].iter().map(|v| v.scale(scale)).collect();
            let b: Vec<Interval> = seed[36..36 + k * p].iter().map(|v| v.scale(scale_b)).collect();
            let mut out = vec![Interval::ZERO; n * p];
            mul_into(&a, &b, &mut out, n, k, p);
            for j in 0..p {
                for i in 0..n {
                    let (lo, hi) = exact_entry(&a, &b, n, k, i, j);
                    let o = out[i + j * n];
                    prop_assert!(o.lo().is_infinite() || q(o.lo()) <= lo, "({i}, {j}) lo {o:?}");
                    prop_assert!(o.hi().is_infinite() || q(o.hi()) >= hi, "({i}, {j}) hi {o:?}");
                }
            }
        }
    }

    #[test]
    fn a_large_product_encloses_and_is_nearly_as_tight_as_the_exact_one() {
        // 80 x 80: the parallel, blocked path; entries with radii 1e-3.
        let n = 80;
        let x: Vec<Interval> = (0..n * n)
            .map(|i| {
                let m = ((i * 7919) % 1000) as f64 / 500.0 - 1.0;
                Interval::from_bounds(m - 1e-3 * m.abs(), m + 1e-3 * m.abs())
            })
            .collect();
        let mut mr = vec![Interval::ZERO; n * n];
        mul_into(&x, &x, &mut mr, n, n, n);
        let mut tight = vec![Interval::ZERO; n * n];
        crate::matrix::mul_into(&x, &x, &mut tight, n, n, n);
        for (i, (m, t)) in mr.iter().zip(&tight).enumerate() {
            assert!(
                m.lo() <= t.lo() && t.hi() <= m.hi(),
                "entry {i}: {m:?} does not hold {t:?}"
            );
            let (wm, wt) = (m.hi() - m.lo(), t.hi() - t.lo());
            assert!(wm <= 1.5 * wt + 1e-12, "entry {i}: {m:?} against {t:?}");
        }
    }

    #[test]
    fn products_near_the_bottom_of_the_normal_range_are_enclosed() {
        // Step 5's cases meet at 2^-1022 and 2^-1021: point and thin 2 x 2
        // products whose entries land on either side, against exact rationals.
        let mut rng = StdRng::seed_from_u64(12345);
        let mut next = || rng.random::<f64>();
        for e in -1080..-990 {
            for _ in 0..20 {
                let x = (1.0 + next()) * 2f64.powi(e / 2);
                let y = (1.0 + next()) * 2f64.powi(e - e / 2);
                let w = if next() < 0.5 { 0.0 } else { next() * 1e-15 };
                let a = [
                    Interval::from_bounds(x, x + x * w),
                    Interval::from_bounds(-y, -y),
                    Interval::from_bounds(y, y),
                    Interval::from_bounds(x, x),
                ];
                let b = [a[3], a[2], a[1], a[0]];
                let mut out = [Interval::ZERO; 4];
                mul_into(&a, &b, &mut out, 2, 2, 2);
                for j in 0..2 {
                    for i in 0..2 {
                        let (lo, hi) = exact_entry(&a, &b, 2, 2, i, j);
                        let o = out[i + j * 2];
                        assert!(
                            q(o.lo()) <= lo && hi <= q(o.hi()),
                            "2^{e}: ({i}, {j}) {o:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn overflow_gives_entire_entries_only_where_it_happens() {
        let big = Interval::from_bounds(1e308, 1.5e308);
        let one = Interval::ONE;
        // Row 0 of a overflows against b; row 1 does not.
        let a = [big, one, big, one]; // column-major 2 x 2: [[big, big], [1, 1]]
        let b = [one, one, one, one];
        let mut out = [Interval::ZERO; 4];
        mul_into(&a, &b, &mut out, 2, 2, 2);
        assert_eq!(out[0], Interval::ENTIRE);
        assert!(out[1].lo() <= 2.0 && out[1].hi() >= 2.0 && out[1].hi() - out[1].lo() < 1e-14);
    }
}
