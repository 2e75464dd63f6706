//! The exponential's matrix kernels for small fixed sizes, in lanes.
//!
//! A column of the result is computed at once: `C[:, j] = sum_l A[:, l] B[l, j]`,
//! with the rows `i` as lanes of `[f64; N]` arrays, lower and upper bounds
//! apart. Every lane does the same thing, so the compiler turns the loops
//! into vector instructions, and no horizontal sum is needed.
//!
//! Rounding: the corner products and the sums are computed rounding to
//! nearest, with no step per operation; each entry is widened once, at the
//! end, by an a-priori bound of all the errors (see `Sum::finish`). For the `m` terms
//! `t_l` of a bound (each the nearest-rounded minimum or maximum of four
//! corner products), the computed sum `S` and the computed sum `A` of the
//! `|t_l|` satisfy the bound below. The kernels sum `max(|lo_l|, |hi_l|)`
//! instead, one sum for both bounds; rounded addition is monotone, so that
//! sum is at least `A` for either bound and the bound still holds with it.
//!
//! ```text
//! |sum_l exact_l - S| <= (gamma_{m-1} + u / (1 - u)) sum |t_l| + m eta / 2
//!                     <= (m + 1) u A + m eta
//! ```
//!
//! with `u = 2^-53` and `eta = 2^-1074` (a product may underflow; a sum
//! that underflows is exact). The step from the first line to the second
//! holds for `m <= 2^20`, which covers every size here, and needs no sum to
//! overflow, which `A <= 2^1000` ensures. Entries that fail that test become
//! `[-inf, +inf]`. The bound is about as tight as stepping every operation
//! outward, and it halves the instructions.
//!
//! Only for finite inputs: then no product is `0 * inf` and no sum is
//! `inf - inf`, so no NaN can arise and the plain corner formula holds.
//! Callers check that and fall back to the scalar kernels otherwise.

use crate::interval::Interval;
use crate::policy::{down, max, min, up};

type Lanes<const N: usize> = [f64; N];

/// The corner products' minimum and maximum, lane by lane, rounded to nearest.
#[inline(always)]
fn mul<const N: usize>(
    alo: &Lanes<N>,
    ahi: &Lanes<N>,
    blo: &Lanes<N>,
    bhi: &Lanes<N>,
) -> (Lanes<N>, Lanes<N>) {
    let mut lo = [0.0; N];
    let mut hi = [0.0; N];
    for i in 0..N {
        let (p1, p2, p3, p4) = (
            alo[i] * blo[i],
            alo[i] * bhi[i],
            ahi[i] * blo[i],
            ahi[i] * bhi[i],
        );
        lo[i] = min(min(p1, p2), min(p3, p4));
        hi[i] = max(max(p1, p2), max(p3, p4));
    }
    (lo, hi)
}

/// The bounds of `x^2` lane by lane, rounded to nearest: like a corner
/// product, each is the nearest float to an exact bound, so a [`Sum`] covers
/// its error in the same way.
#[inline(always)]
fn sqr<const N: usize>(lo: &Lanes<N>, hi: &Lanes<N>) -> (Lanes<N>, Lanes<N>) {
    let mut slo = [0.0; N];
    let mut shi = [0.0; N];
    for i in 0..N {
        let (l, h) = (lo[i].abs(), hi[i].abs());
        let (small, big) = (min(l, h), max(l, h));
        slo[i] = select(lo[i] < 0.0 && hi[i] > 0.0, 0.0, small * small);
        shi[i] = big * big;
    }
    (slo, shi)
}

/// 0 for a finite `x`, NaN for an infinite one, without a branch.
#[inline(always)]
#[allow(clippy::eq_op)]
fn zero_if_finite(x: f64) -> f64 {
    x - x
}

/// `if keep { a } else { b }` by bit masks, which the compiler keeps in
/// vector registers where a branch would not vectorize.
#[inline(always)]
fn select(keep: bool, a: f64, b: f64) -> f64 {
    let mask = (keep as u64).wrapping_neg();
    f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

/// Above this sum of magnitudes (2^1000) a bound is not finished but made infinite.
const LIMIT: f64 = 1.0715086071862673e301;

/// Sums of terms rounded to nearest, with the sums of their magnitudes for
/// the final rounding (see the module documentation).
struct Sum<const N: usize> {
    lo: Lanes<N>,
    hi: Lanes<N>,
    /// The sum of `max(|lo|, |hi|)` over the terms: one magnitude bounds the
    /// errors of both bounds, for one operation per term fewer than two sums.
    mag: Lanes<N>,
}

impl<const N: usize> Sum<N> {
    #[inline(always)]
    fn first(lo: Lanes<N>, hi: Lanes<N>) -> Self {
        Sum {
            mag: std::array::from_fn(|i| max(lo[i].abs(), hi[i].abs())),
            lo,
            hi,
        }
    }

    #[inline(always)]
    fn add(&mut self, lo: &Lanes<N>, hi: &Lanes<N>) {
        for i in 0..N {
            self.lo[i] += lo[i];
            self.hi[i] += hi[i];
            self.mag[i] += max(lo[i].abs(), hi[i].abs());
        }
    }

    /// Rigorous bounds of the exact sums of `terms` terms.
    ///
    /// With `m` terms the sums are within `(m + 1) u A + m eta` of the exact
    /// ones (module documentation). The bound is `lo = fl(S - E)` with
    /// `E = fl(fl(c A) + tau)`, `c = (m + 4) u` and `tau = 4 m eta`, all
    /// rounded to nearest and with no outward step. `E` is at least
    /// `(1 - 2 u) c A + 2 m eta` (two roundings, and `eta` below normal
    /// numbers), which pays for, in units of `u A`:
    ///
    /// - the sums' error, `m + 1`;
    /// - the final subtraction's rounding, `|S - E| + eta / (2 u)`, with
    ///   `|S| <= 1.01 A` for the few terms here: `1.01 + O(m u)`;
    /// - where the first term is `x d~` with `d~ = x_ii + x_jj` rounded to
    ///   nearest (the exact square's combined term), the distance from
    ///   every `x d` to `x d~`, at most `u / (1 - u) mag(x) mag(d~) <=
    ///   (1 + 3 u) |t_1|`: `1 + 3 u`;
    ///
    /// in all `m + 3.01 + O(m u) <= (1 - 3 u)(m + 4)`. Likewise `hi = fl(S + E)`.
    /// `worst` keeps the lane-wise largest magnitude sum, for
    /// [`LaneMatrix::mul_tracked`].
    #[inline(always)]
    fn finish(&self, terms: usize, worst: &mut Lanes<N>) -> (Lanes<N>, Lanes<N>) {
        let c = (terms + 4) as f64 * (1.0 / 9007199254740992.0); // (m + 4) 2^-53, exact
        let tiny = (4 * terms) as f64 * f64::from_bits(1); // 4 m eta, exact
        let mut lo = [0.0; N];
        let mut hi = [0.0; N];
        for i in 0..N {
            let err = c * self.mag[i] + tiny;
            let finite = self.mag[i] <= LIMIT;
            lo[i] = select(finite, self.lo[i] - err, f64::NEG_INFINITY);
            hi[i] = select(finite, self.hi[i] + err, f64::INFINITY);
            worst[i] = max(worst[i], self.mag[i]);
        }
        (lo, hi)
    }
}

/// An N x N interval matrix as columns of lanes: `lo[c][r]` and `hi[c][r]`
/// are the bounds of entry `(r, c)`. The exponential of a small matrix keeps
/// its work in this form from start to end (see `expm::small`), and the
/// slice kernels below load into it and store out of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LaneMatrix<const N: usize> {
    pub(crate) lo: [Lanes<N>; N],
    pub(crate) hi: [Lanes<N>; N],
}

impl<const N: usize> LaneMatrix<N> {
    /// All bounds zero: a start for results that overwrite every entry.
    const ZERO: Self = LaneMatrix {
        lo: [[0.0; N]; N],
        hi: [[0.0; N]; N],
    };

    /// The bounds of a column-major N x N matrix.
    #[inline(always)]
    pub(crate) fn load(x: &[Interval]) -> Self {
        let x = &x[..N * N];
        let mut m = LaneMatrix {
            lo: [[0.0; N]; N],
            hi: [[0.0; N]; N],
        };
        for c in 0..N {
            for r in 0..N {
                m.lo[c][r] = x[r + c * N].lo();
                m.hi[c][r] = x[r + c * N].hi();
            }
        }
        m
    }

    /// Writes the matrix to a column-major slice.
    #[inline(always)]
    pub(crate) fn store(&self, out: &mut [Interval]) {
        let out = &mut out[..N * N];
        for c in 0..N {
            for r in 0..N {
                out[r + c * N] = Interval::from_bounds(self.lo[c][r], self.hi[c][r]);
            }
        }
    }

    /// Entry `(r, c)`.
    #[inline(always)]
    pub(crate) fn get(&self, r: usize, c: usize) -> Interval {
        Interval::from_bounds(self.lo[c][r], self.hi[c][r])
    }

    /// Sets entry `(r, c)`.
    #[inline(always)]
    pub(crate) fn set(&mut self, r: usize, c: usize, v: Interval) {
        (self.lo[c][r], self.hi[c][r]) = (v.lo(), v.hi());
    }

    /// Whether every bound is finite, the precondition of [`mul`](Self::mul)
    /// and [`square`](Self::square): `b - b` is 0 for a finite `b` and NaN otherwise.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lane-wise loops are what vectorizes
    pub(crate) fn is_bounded(&self) -> bool {
        let mut acc = [0.0; N];
        for c in 0..N {
            for r in 0..N {
                acc[r] += zero_if_finite(self.lo[c][r]) + zero_if_finite(self.hi[c][r]);
            }
        }
        acc.iter().sum::<f64>() == 0.0
    }

    /// Every entry `(r, c)` times `factor[c][r]`, each a power of two, where
    /// all those products are exact: then the result is what
    /// [`Interval::scale`] gives, bit for bit (the exact product, and +0 for
    /// a zero bound). Returns `false` and leaves `self` as it was otherwise
    /// (a product below 2^-900, the scalar rounding's fast range, or above
    /// the largest float), and the caller scales entry by entry.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    pub(crate) fn scale_exact(&mut self, factor: &[Lanes<N>; N]) -> bool {
        // 2^-900: at and above it, and below the largest float, a product by
        // a power of two is exact and the scalar rounding takes it as it is.
        const FLOOR: f64 = f64::from_bits(((1023 - 900) as u64) << 52);
        let mut out = *self;
        let mut bad = [0.0f64; N];
        for c in 0..N {
            for r in 0..N {
                let f = factor[c][r];
                let (a, b) = (self.lo[c][r] * f, self.hi[c][r] * f);
                let (lo, hi) = if f > 0.0 { (a, b) } else { (b, a) };
                let fits = |p: f64, x: f64| (p.abs() >= FLOOR && p.abs() <= f64::MAX) || x == 0.0;
                let ok = fits(a, self.lo[c][r]) && fits(b, self.hi[c][r]);
                bad[r] += select(ok, 0.0, 1.0);
                // -0 becomes +0, as the scalar rounding gives; a factor 1
                // leaves the entry as it is, as the callers' loops do.
                let one = f == 1.0;
                out.lo[c][r] = select(one, self.lo[c][r], lo + 0.0);
                out.hi[c][r] = select(one, self.hi[c][r], hi + 0.0);
            }
        }
        if bad.iter().sum::<f64>() != 0.0 {
            return false;
        }
        *self = out;
        true
    }

    /// Every entry `(r, c)` times `factor[c][r]`, each a power of two, as
    /// [`Interval::scale`] rounds it (a factor 1 leaves the entry as it is):
    /// in lanes where every product is exact, else entry by entry.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    pub(crate) fn scale_by_powers_of_two(&mut self, factor: &[Lanes<N>; N]) {
        if self.scale_exact(factor) {
            return;
        }
        for c in 0..N {
            for r in 0..N {
                let f = factor[c][r];
                if f != 1.0 {
                    self.set(r, c, self.get(r, c).scale(f));
                }
            }
        }
    }

    /// Every entry divided by a positive float, rounded outward; by 1, exactly.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    pub(crate) fn div_positive(&self, k: f64) -> Self {
        if k == 1.0 {
            return *self;
        }
        let mut out = *self;
        for c in 0..N {
            for r in 0..N {
                out.lo[c][r] = down(self.lo[c][r] / k);
                out.hi[c][r] = up(self.hi[c][r] / k);
            }
        }
        out
    }

    /// `self * b`, for finite bounds.
    #[inline(always)]
    pub(crate) fn mul(&self, b: &Self) -> Self {
        self.mul_tracked(b).0
    }

    /// `self * b` and whether every bound of it is finite, for finite bounds.
    #[inline(always)]
    pub(crate) fn mul_tracked(&self, b: &Self) -> (Self, bool) {
        let mut worst = [0.0; N];
        let mut out = Self::ZERO;
        for j in 0..N {
            let (blo, bhi) = ([b.lo[j][0]; N], [b.hi[j][0]; N]);
            let (tlo, thi) = mul(&self.lo[0], &self.hi[0], &blo, &bhi);
            let mut acc = Sum::first(tlo, thi);
            for l in 1..N {
                let (blo, bhi) = ([b.lo[j][l]; N], [b.hi[j][l]; N]);
                let (tlo, thi) = mul(&self.lo[l], &self.hi[l], &blo, &bhi);
                acc.add(&tlo, &thi);
            }
            (out.lo[j], out.hi[j]) = acc.finish(N, &mut worst);
        }
        (out, worst.iter().all(|&w| w <= LIMIT))
    }

    /// `self^2` by the exact square, for finite bounds.
    ///
    /// For column `j`, lane `i` accumulates the single-use expression of entry
    /// `(i, j)`: the `l = j` term is `x_ij (x_ii + x_jj)` (lane `j`: `x_jj^2`),
    /// and each `l != j` term `x_il x_lj` leaves out lane `l`, whose product is
    /// already inside that combined term.
    #[inline(always)]
    pub(crate) fn square(&self) -> Self {
        self.square_tracked().0
    }

    /// `self^2` and whether every bound of it is finite, for finite bounds.
    #[inline(always)]
    pub(crate) fn square_tracked(&self) -> (Self, bool) {
        let mut worst = [0.0; N];
        let (lo, hi) = (&self.lo, &self.hi);
        let dlo: Lanes<N> = std::array::from_fn(|i| lo[i][i]);
        let dhi: Lanes<N> = std::array::from_fn(|i| hi[i][i]);
        let (sq_lo, sq_hi) = sqr(&dlo, &dhi);
        let mut out = Self::ZERO;
        // Column l with lane l zeroed, once: its products with x_lj leave out
        // lane l, whose term is inside the combined one, with no mask per term.
        let mut zlo = *lo;
        let mut zhi = *hi;
        for l in 0..N {
            let lf = l as f64;
            for i in 0..N {
                let here = i as f64 == lf;
                zlo[l][i] = if here { 0.0 } else { zlo[l][i] };
                zhi[l][i] = if here { 0.0 } else { zhi[l][i] };
            }
        }
        for j in 0..N {
            // x_ii + x_jj rounded to nearest: Sum::finish covers its error.
            let slo: Lanes<N> = std::array::from_fn(|i| dlo[i] + lo[j][j]);
            let shi: Lanes<N> = std::array::from_fn(|i| dhi[i] + hi[j][j]);
            let (mut tlo, mut thi) = mul(&lo[j], &hi[j], &slo, &shi);
            // Lane j takes x_jj^2, by a lane mask: storing into one lane of a
            // vector that is then read back whole stalls the pipeline.
            let jf = j as f64;
            for i in 0..N {
                let here = i as f64 == jf;
                tlo[i] = if here { sq_lo[i] } else { tlo[i] };
                thi[i] = if here { sq_hi[i] } else { thi[i] };
            }
            let mut acc = Sum::first(tlo, thi);
            for l in 0..N {
                if l != j {
                    let (tlo, thi) = mul(&zlo[l], &zhi[l], &[lo[j][l]; N], &[hi[j][l]; N]);
                    acc.add(&tlo, &thi);
                }
            }
            (out.lo[j], out.hi[j]) = acc.finish(N, &mut worst);
        }
        (out, worst.iter().all(|&w| w <= LIMIT))
    }
}

impl<const N: usize> LaneMatrix<N> {
    /// The upper right block of the exact square of `[[e, f], [0, e]]`, for
    /// finite bounds: per entry `f_ij (e_ii + e_jj) + sum_{k != i} e_ik f_kj +
    /// sum_{k != j} f_ik e_kj` (see `expm::sensitivity`), and whether it is
    /// finite. With `cross = (a, b)` it adds `a b + b a`, the term by which
    /// the corner block of a 3 x 3 block matrix differs (second derivatives).
    #[inline(always)]
    pub(crate) fn upper_right_square(
        e: &Self,
        f: &Self,
        cross: Option<(&Self, &Self)>,
    ) -> (Self, bool) {
        let mut worst = [0.0; N];
        let dlo: Lanes<N> = std::array::from_fn(|i| e.lo[i][i]);
        let dhi: Lanes<N> = std::array::from_fn(|i| e.hi[i][i]);
        let mut out = *f;
        for j in 0..N {
            // e_ii + e_jj rounded to nearest, as in `square_tracked`.
            let slo: Lanes<N> = std::array::from_fn(|i| dlo[i] + e.lo[j][j]);
            let shi: Lanes<N> = std::array::from_fn(|i| dhi[i] + e.hi[j][j]);
            let (tlo, thi) = mul(&f.lo[j], &f.hi[j], &slo, &shi);
            let mut acc = Sum::first(tlo, thi);
            for k in 0..N {
                // e_ik f_kj for k != i: lane k is already in the first term.
                let (mut tlo, mut thi) =
                    mul(&e.lo[k], &e.hi[k], &[f.lo[j][k]; N], &[f.hi[j][k]; N]);
                (tlo[k], thi[k]) = (0.0, 0.0);
                acc.add(&tlo, &thi);
                if k != j {
                    let (tlo, thi) = mul(&f.lo[k], &f.hi[k], &[e.lo[j][k]; N], &[e.hi[j][k]; N]);
                    acc.add(&tlo, &thi);
                }
                if let Some((a, b)) = cross {
                    let (tlo, thi) = mul(&a.lo[k], &a.hi[k], &[b.lo[j][k]; N], &[b.hi[j][k]; N]);
                    acc.add(&tlo, &thi);
                    let (tlo, thi) = mul(&b.lo[k], &b.hi[k], &[a.lo[j][k]; N], &[a.hi[j][k]; N]);
                    acc.add(&tlo, &thi);
                }
            }
            let terms = if cross.is_some() { 4 * N } else { 2 * N };
            (out.lo[j], out.hi[j]) = acc.finish(terms, &mut worst);
        }
        (out, worst.iter().all(|&w| w <= LIMIT))
    }
}

/// `out = a * b` for column-major N x N matrices with finite bounds.
#[inline(always)]
pub(crate) fn mul_into<const N: usize>(a: &[Interval], b: &[Interval], out: &mut [Interval]) {
    LaneMatrix::<N>::load(a)
        .mul(&LaneMatrix::load(b))
        .store(out)
}

/// `out = x^2` by the exact square, for a column-major N x N matrix with finite bounds.
#[inline(always)]
pub(crate) fn square_into<const N: usize>(x: &[Interval], out: &mut [Interval]) {
    LaneMatrix::<N>::load(x).square().store(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::round::exp2i;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// `scale_exact` is `Interval::scale` entry by entry, bit for bit, where
    /// it accepts, and leaves the matrix alone where it refuses.
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn exact_scaling_is_the_scalar_scaling() {
        let mut rng = StdRng::seed_from_u64(5);
        let specials = [
            0.0,
            -0.0,
            1e-310,
            -3e-300,
            1e300,
            f64::MAX,
            2.0f64.powi(-900),
        ];
        let (mut accepted, mut refused) = (0, 0);
        for case in 0..4000 {
            let x: Vec<Interval> = (0..16)
                .map(|_| {
                    let mut v = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
                    if rng.random_range(0..40) == 0 {
                        v[0] = specials[rng.random_range(0..specials.len())];
                    }
                    if rng.random_range(0..40) == 0 {
                        v[1] = specials[rng.random_range(0..specials.len())];
                    }
                    Interval::new(v[0].min(v[1]), v[0].max(v[1])).unwrap()
                })
                .collect();
            let e: [i32; 4] = std::array::from_fn(|_| rng.random_range(-3..4) * (case % 5 * 300));
            let sign = if case % 2 == 0 { 1.0 } else { -1.0 };
            let factor: [[f64; 4]; 4] =
                std::array::from_fn(|c| std::array::from_fn(|r| sign * exp2i(e[c] - e[r])));
            let before = LaneMatrix::<4>::load(&x);
            let mut m = before;
            if m.scale_exact(&factor) {
                accepted += 1;
                for c in 0..4 {
                    for r in 0..4 {
                        let f = factor[c][r];
                        let want = if f == 1.0 {
                            before.get(r, c)
                        } else {
                            before.get(r, c).scale(f)
                        };
                        let got = m.get(r, c);
                        assert_eq!(
                            got.lo().to_bits(),
                            want.lo().to_bits(),
                            "case {case} ({r}, {c})"
                        );
                        assert_eq!(
                            got.hi().to_bits(),
                            want.hi().to_bits(),
                            "case {case} ({r}, {c})"
                        );
                    }
                }
            } else {
                refused += 1;
                assert_eq!(m, before);
            }
        }
        assert!(accepted > 500 && refused > 500, "{accepted} {refused}");
    }
}
