//! The exponential's matrix kernels for small fixed sizes, in lanes.
//!
//! A column of the result is computed at once: `C[:, j] = sum_l A[:, l] B[l, j]`,
//! with the rows `i` as lanes of `[f64; N]` arrays, lower and upper bounds
//! apart. Every lane does the same thing, so the compiler turns the loops
//! into vector instructions, and no horizontal sum is needed. The rounding
//! is [`Outward`](crate::policy::Outward)'s: nearest, then one float out.
//!
//! Only for finite bounds: then no product is `0 * inf` and no sum is
//! `inf - inf`, so no NaN can arise and the plain corner formula holds.
//! Callers check that and fall back to the scalar kernels otherwise.

use crate::interval::Interval;
use crate::policy::{down, max, min, up, Outward, Policy};

type Lanes<const N: usize> = [f64; N];

/// Lane-wise interval product, rounded outward.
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
        lo[i] = down(min(min(p1, p2), min(p3, p4)));
        hi[i] = up(max(max(p1, p2), max(p3, p4)));
    }
    (lo, hi)
}

/// Lane-wise interval sum, rounded outward, into `acc`.
#[inline(always)]
fn add_into<const N: usize>(acc: &mut (Lanes<N>, Lanes<N>), lo: &Lanes<N>, hi: &Lanes<N>) {
    for i in 0..N {
        acc.0[i] = down(acc.0[i] + lo[i]);
        acc.1[i] = up(acc.1[i] + hi[i]);
    }
}

/// The bounds of a column-major N x N matrix as columns of lanes.
#[inline(always)]
fn columns<const N: usize>(x: &[Interval]) -> ([Lanes<N>; N], [Lanes<N>; N]) {
    let mut lo = [[0.0; N]; N];
    let mut hi = [[0.0; N]; N];
    for c in 0..N {
        for r in 0..N {
            lo[c][r] = x[r + c * N].lo();
            hi[c][r] = x[r + c * N].hi();
        }
    }
    (lo, hi)
}

#[inline(always)]
fn store<const N: usize>(out: &mut [Interval], j: usize, acc: &(Lanes<N>, Lanes<N>)) {
    for i in 0..N {
        out[i + j * N] = Interval::from_bounds(acc.0[i], acc.1[i]);
    }
}

/// `out = a * b` for column-major N x N matrices with finite bounds.
#[inline(always)]
pub(crate) fn mul_into<const N: usize>(a: &[Interval], b: &[Interval], out: &mut [Interval]) {
    // Fixed lengths let the compiler drop every bounds check below.
    let (a, b, out) = (&a[..N * N], &b[..N * N], &mut out[..N * N]);
    let (alo, ahi) = columns::<N>(a);
    for j in 0..N {
        let bj = |l: usize| b[l + j * N];
        let (blo, bhi) = ([bj(0).lo(); N], [bj(0).hi(); N]);
        let mut acc = mul(&alo[0], &ahi[0], &blo, &bhi);
        for l in 1..N {
            let (blo, bhi) = ([bj(l).lo(); N], [bj(l).hi(); N]);
            let (tlo, thi) = mul(&alo[l], &ahi[l], &blo, &bhi);
            add_into(&mut acc, &tlo, &thi);
        }
        store(out, j, &acc);
    }
}

/// `out = x^2` by the exact square, for a column-major N x N matrix with finite bounds.
///
/// For column `j`, lane `i` accumulates the single-use expression of entry
/// `(i, j)`: the `l = j` term is `x_ij (x_ii + x_jj)` (lane `j`: `x_jj^2`),
/// and each `l != j` term `x_il x_lj` leaves out lane `l`, whose product is
/// already inside that combined term.
#[inline(always)]
pub(crate) fn square_into<const N: usize>(x: &[Interval], out: &mut [Interval]) {
    let (x, out) = (&x[..N * N], &mut out[..N * N]);
    let (lo, hi) = columns::<N>(x);
    let dlo: Lanes<N> = std::array::from_fn(|i| lo[i][i]);
    let dhi: Lanes<N> = std::array::from_fn(|i| hi[i][i]);
    for j in 0..N {
        let mut diag = (dlo, dhi);
        add_into(&mut diag, &[lo[j][j]; N], &[hi[j][j]; N]);
        let mut acc = mul(&lo[j], &hi[j], &diag.0, &diag.1);
        let sq = Outward::sqr(x[j + j * N]);
        (acc.0[j], acc.1[j]) = (sq.lo(), sq.hi());
        for l in 0..N {
            if l != j {
                let (mut tlo, mut thi) = mul(&lo[l], &hi[l], &[lo[j][l]; N], &[hi[j][l]; N]);
                (tlo[l], thi[l]) = (0.0, 0.0);
                add_into(&mut acc, &tlo, &thi);
            }
        }
        store(out, j, &acc);
    }
}
