//! Order-2 Taylor models of complex n x n matrix functions over a box of
//! real parameters, and their arithmetic.
//!
//! A model of M(p) over |p - c| <= r is
//!
//! ```text
//! c0 + sum_j c1[j] d_j + sum_{j <= k} c2[jk] d_j d_k  +  E(p),   |E(p)| <= R,
//! ```
//!
//! with d = p - c, complex float coefficient matrices, and a real entrywise
//! bound R. A product keeps the terms up to degree 2 and puts the dropped
//! ones (degree 3 and 4, bounded by magnitudes over the box) and every
//! rounding into R.
//!
//! # Rounding
//!
//! * Every stored bound (`mag0`, `first`, `second`, `rem`) is an upper bound
//!   of what it names. A bound is computed from other bounds by float sums
//!   and products of non-negative numbers, at most a few times 16 n roundings
//!   deep, and then inflated once by `up`: a relative 2^-40 (far above
//!   (16 n + 16) u for n <= [`MAX_N`]) plus 1e-300 for underflow.
//! * A coefficient of a product accumulates L complex terms x y (L = n for
//!   c0, 2 n for c1 and 4 n for c2: up to four block products). Each
//!   component is a float sum of L terms, each term (a b - c d) rounded
//!   twice; its error is at most gamma_(L+1) times the sum of |a b| + |c d|
//!   <= |x| |y|. For the complex entry that is sqrt(2) gamma_(L+1) sum |x| |y|,
//!   below `kappa(L)` = 1.5 (L + 1) u times the magnitudes' product.

/// The relative rounding bound of a complex sum of `terms` products (see the
/// module documentation): 1.5 > sqrt(2) / (1 - (terms + 1) u).
pub(super) fn kappa(terms: usize) -> f64 {
    1.5 * (terms as f64 + 1.0) * U
}

/// The unit roundoff of f64, 2^-53.
pub(super) const U: f64 = f64::EPSILON / 2.0;
/// The largest matrix dimension: the inflation of `up` covers the roundings
/// of the bound computations up to it.
pub const MAX_N: usize = 64;
const INFLATE: f64 = 1.0 + 1.0 / (1u64 << 40) as f64;
const TINY: f64 = 1e-300;

/// A computed non-negative bound, inflated to cover its own roundings.
#[inline(always)]
pub(super) fn up(x: f64) -> f64 {
    x * INFLATE + TINY
}

/// An upper bound of |re + i im| (relative error of the square root path
/// below 3 u, covered by the factor; |re| + |im| where the squares underflow).
#[inline(always)]
pub(super) fn modulus(re: f64, im: f64) -> f64 {
    let s = re * re + im * im;
    if s >= 1e-290 {
        s.sqrt() * (1.0 + 4.0 * U)
    } else {
        re.abs() + im.abs()
    }
}

/// The box |p - c| <= r and the layout of a model's coefficient blocks:
/// c0, then `c1[j]` for j < d, then c2 for the pairs (0, 0), (0, 1), ..., (1, 1), ...
pub struct Space {
    pub(super) n: usize,
    pub(super) d: usize,
    pub(super) r: Vec<f64>,
    pub(super) pairs: Vec<(usize, usize)>,
    /// Upper bounds of r_j r_k, one per pair.
    pub(super) rr: Vec<f64>,
}

impl Space {
    /// The layout for n x n matrices over the radii `r` (non-negative, finite;
    /// the caller checks).
    pub fn new(n: usize, r: &[f64]) -> Space {
        let d = r.len();
        let pairs: Vec<(usize, usize)> = (0..d).flat_map(|j| (j..d).map(move |k| (j, k))).collect();
        let rr = pairs.iter().map(|&(j, k)| up(r[j] * r[k])).collect();
        Space {
            n,
            d,
            r: r.to_vec(),
            pairs,
            rr,
        }
    }

    /// Coefficient blocks per model: 1 + d + d (d + 1) / 2.
    pub fn blocks(&self) -> usize {
        1 + self.d + self.pairs.len()
    }

    fn block(&self) -> usize {
        self.n * self.n
    }

    /// A model from its coefficients (`blocks()` row-major n x n blocks of real
    /// and imaginary parts) and remainder bound.
    pub fn model(&self, re: Vec<f64>, im: Vec<f64>, rem: Vec<f64>) -> Model {
        let b = self.block();
        debug_assert!(re.len() == self.blocks() * b && im.len() == re.len() && rem.len() == b);
        let mut m = Model {
            re,
            im,
            rem,
            mag0: vec![0.0; b],
            first: vec![0.0; b],
            second: vec![0.0; b],
        };
        self.refresh_bounds(&mut m);
        m
    }

    /// A constant model: `c0` (real and imaginary parts) with remainder `rem`.
    pub fn constant(&self, c0_re: &[f64], c0_im: &[f64], rem: Vec<f64>) -> Model {
        let b = self.block();
        let mut re = vec![0.0; self.blocks() * b];
        let mut im = re.clone();
        re[..b].copy_from_slice(c0_re);
        im[..b].copy_from_slice(c0_im);
        self.model(re, im, rem)
    }

    /// Recomputes `mag0`, `first` and `second` from the coefficients.
    fn refresh_bounds(&self, m: &mut Model) {
        let Model {
            re,
            im,
            mag0,
            first,
            second,
            ..
        } = m;
        coefficient_bounds(self.d, &self.r, &self.rr, (re, im), (mag0, first, second));
    }

    /// >= |M(p)| over the box, entrywise.
    pub fn magnitude(&self, m: &Model) -> Vec<f64> {
        (0..self.block())
            .map(|e| up(m.mag0[e] + m.first[e] + m.second[e] + m.rem[e]))
            .collect()
    }

    /// >= the infinity norm of M(p) over the box.
    pub fn norm(&self, m: &Model) -> f64 {
        let n = self.n;
        let mag = self.magnitude(m);
        let rows = mag.chunks(n).map(|row| row.iter().sum::<f64>());
        up(rows.fold(0.0, f64::max))
    }

    /// M a, in place. `exact`: `a` is the intended factor; otherwise `a` is a
    /// float within a relative u of it, and the difference goes into R.
    pub fn scale(&self, m: &mut Model, a: f64, exact: bool) {
        let abs_a = a.abs();
        m.re.iter_mut().for_each(|x| *x *= a);
        m.im.iter_mut().for_each(|x| *x *= a);
        // One rounding per coefficient component: u |a c| each; an inexact
        // factor adds (a_true - a) M(p), below 2 u |a| |M(p)|.
        let c = if exact { U } else { 3.0 * U };
        for e in 0..self.block() {
            let poly = m.mag0[e] + m.first[e] + m.second[e];
            let extra = if exact { 0.0 } else { 2.0 * U * m.rem[e] };
            m.rem[e] = up(abs_a * (m.rem[e] + c * poly + extra));
            m.mag0[e] = up(abs_a * m.mag0[e]);
            m.first[e] = up(abs_a * m.first[e]);
            m.second[e] = up(abs_a * m.second[e]);
        }
    }

    /// M + I, in place.
    pub fn plus_identity(&self, m: &mut Model) {
        let n = self.n;
        for i in 0..n {
            let e = i * n + i;
            m.re[e] += 1.0;
            // From the new entry itself: |c + 1| is often well below |c| + 1.
            m.mag0[e] = modulus(m.re[e], m.im[e]);
            m.rem[e] = up(m.rem[e] + U * m.mag0[e]);
        }
    }

    /// The product S O.
    pub fn mul(&self, s: &Model, o: &Model) -> Model {
        let b = self.block();
        let mut re = vec![0.0; self.blocks() * b];
        let mut im = vec![0.0; self.blocks() * b];
        product_coefficients(
            self.n,
            self.d,
            &self.pairs,
            (&s.re, &s.im),
            (&o.re, &o.im),
            (&mut re, &mut im),
        );
        let rem = self.product_remainder(s, o);
        self.model(re, im, rem)
    }

    /// R of S O: with P = |c0| + first + second of each factor,
    /// P_s R_o + R_s (P_o + R_o) for the remainders, s1 o2 + s2 (o1 + o2) for
    /// the dropped degree 3 and 4 terms, and for the roundings of the
    /// coefficients kappa(n) |s0| |o0| plus kappa(4 n) times
    /// |s0| (o1 + o2) + (s1 + s2) |o0| + s1 o1: each coefficient's error
    /// weighed by its monomial's bound over the box, summed over the pairs,
    /// gives these products of the bounds.
    fn product_remainder(&self, s: &Model, o: &Model) -> Vec<f64> {
        let b = self.block();
        let mut out = vec![0.0; b];
        // The sums of the factors' bounds and the partial products, in one allocation.
        let mut work = vec![0.0; 7 * b];
        remainder_bounds(self.n, s, o, &mut work, &mut out);
        out
    }
}

cpu_dispatched!(
    ["avx2", "fma"],
    /// [`Space::product_remainder`]'s bounds into `out`, with `work` (7 blocks)
    /// for the sums of the factors' bounds and the partial products.
    fn remainder_bounds(n: usize, s: &Model, o: &Model, work: &mut [f64], out: &mut [f64]) {
        let b = n * n;
        let (ps, work) = work.split_at_mut(b);
        let (po_ro, work) = work.split_at_mut(b);
        let (o12, work) = work.split_at_mut(b);
        let (s12, work) = work.split_at_mut(b);
        let (acc, work) = work.split_at_mut(b);
        let (centre, rest) = work.split_at_mut(b);
        for e in 0..b {
            ps[e] = s.mag0[e] + s.first[e] + s.second[e];
            po_ro[e] = o.mag0[e] + o.first[e] + o.second[e] + o.rem[e];
            o12[e] = o.first[e] + o.second[e];
            s12[e] = s.first[e] + s.second[e];
        }
        real_mul_add(n, n, n, ps, &o.rem, acc);
        real_mul_add(n, n, n, &s.rem, po_ro, acc);
        real_mul_add(n, n, n, &s.first, &o.second, acc);
        real_mul_add(n, n, n, &s.second, o12, acc);
        real_mul_add(n, n, n, &s.mag0, &o.mag0, centre);
        real_mul_add(n, n, n, &s.mag0, o12, rest);
        real_mul_add(n, n, n, s12, &o.mag0, rest);
        real_mul_add(n, n, n, &s.first, &o.first, rest);
        let (k1, k4) = (kappa(n), kappa(4 * n));
        for e in 0..b {
            out[e] = up(acc[e] + k1 * centre[e] + k4 * rest[e]);
        }
    }
);

/// A Taylor model (see the module documentation): coefficient blocks as the
/// [`Space`] lays them out, R, and the cached bounds of the polynomial parts.
#[derive(Clone)]
pub struct Model {
    pub(super) re: Vec<f64>,
    pub(super) im: Vec<f64>,
    pub(super) rem: Vec<f64>,
    /// >= |c0| entrywise.
    pub(super) mag0: Vec<f64>,
    /// >= sum_j r_j |c1[j]|.
    pub(super) first: Vec<f64>,
    /// >= sum_p r_j r_k |c2[p]|.
    pub(super) second: Vec<f64>,
}

type Parts<'a> = (&'a [f64], &'a [f64]);

cpu_dispatched!(
    ["avx2", "fma"],
    /// `mag0` = |c0|, `first` = sum_j r_j |c1[j]| and `second` = sum_p rr_p |c2[p]|
    /// entrywise, from the coefficient blocks (one block is `mag0.len()` long);
    /// `first` and `second` inflated by `up` (their float sums).
    fn coefficient_bounds(
        d: usize,
        r: &[f64],
        rr: &[f64],
        c: Parts<'_>,
        bounds: (&mut [f64], &mut [f64], &mut [f64]),
    ) {
        let (mag0, first, second) = bounds;
        let b = mag0.len();
        let block = |k: usize| (&c.0[k * b..(k + 1) * b], &c.1[k * b..(k + 1) * b]);
        let (c0r, c0i) = block(0);
        for e in 0..b {
            mag0[e] = modulus(c0r[e], c0i[e]);
        }
        first.fill(0.0);
        for (j, &rj) in r.iter().enumerate().take(d) {
            let (cr, ci) = block(1 + j);
            for e in 0..b {
                first[e] += rj * modulus(cr[e], ci[e]);
            }
        }
        second.fill(0.0);
        for (p, &w) in rr.iter().enumerate() {
            let (cr, ci) = block(1 + d + p);
            for e in 0..b {
                second[e] += w * modulus(cr[e], ci[e]);
            }
        }
        first.iter_mut().for_each(|x| *x = up(*x));
        second.iter_mut().for_each(|x| *x = up(*x));
    }
);

cpu_dispatched!(
    ["avx2", "fma"],
    /// The coefficients of the product S O, truncated to degree 2, added to
    /// `out` (real and imaginary parts of every block, as [`Space`] lays them
    /// out): c0 = s0 o0, c1[j] = s0 o1[j] + s1[j] o0, c2[jk] = s0 o2[jk] +
    /// s2[jk] o0 + s1[j] o1[k] (+ s1[k] o1[j] for j != k). One call for all
    /// the blocks, so the size is matched once and every block product inlined.
    fn product_coefficients(
        n: usize,
        d: usize,
        pairs: &[(usize, usize)],
        s: Parts<'_>,
        o: Parts<'_>,
        out: (&mut [f64], &mut [f64]),
    ) {
        match n {
            2 => coefficient_blocks::<2>(2, d, pairs, s, o, out),
            3 => coefficient_blocks::<3>(3, d, pairs, s, o, out),
            4 => coefficient_blocks::<4>(4, d, pairs, s, o, out),
            5 => coefficient_blocks::<5>(5, d, pairs, s, o, out),
            6 => coefficient_blocks::<6>(6, d, pairs, s, o, out),
            _ => coefficient_blocks::<0>(n, d, pairs, s, o, out),
        }
    }
);

/// The block products of [`product_coefficients`], with the kernel for the
/// size N (0: any size n). Plain functions, not closures, so that they are
/// compiled inside the caller's target features.
#[inline(always)]
fn coefficient_blocks<const N: usize>(
    n: usize,
    d: usize,
    pairs: &[(usize, usize)],
    s: Parts<'_>,
    o: Parts<'_>,
    out: (&mut [f64], &mut [f64]),
) {
    let (re, im) = out;
    one_block::<N>(n, s, o, re, im, 0, 0, 0);
    for j in 1..=d {
        one_block::<N>(n, s, o, re, im, j, 0, j);
        one_block::<N>(n, s, o, re, im, j, j, 0);
    }
    for (p, &(j, k)) in pairs.iter().enumerate() {
        let q = 1 + d + p;
        one_block::<N>(n, s, o, re, im, q, 0, q);
        one_block::<N>(n, s, o, re, im, q, q, 0);
        one_block::<N>(n, s, o, re, im, q, 1 + j, 1 + k);
        if j != k {
            one_block::<N>(n, s, o, re, im, q, 1 + k, 1 + j);
        }
    }
}

/// Block `to` of the output += block `xb` of S times block `yb` of O.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn one_block<const N: usize>(
    n: usize,
    s: Parts<'_>,
    o: Parts<'_>,
    re: &mut [f64],
    im: &mut [f64],
    to: usize,
    xb: usize,
    yb: usize,
) {
    let b = n * n;
    let (xs, ys, os) = (
        xb * b..(xb + 1) * b,
        yb * b..(yb + 1) * b,
        to * b..(to + 1) * b,
    );
    let (xr, xi, yr, yi) = (&s.0[xs.clone()], &s.1[xs], &o.0[ys.clone()], &o.1[ys]);
    let (or, oi) = (&mut re[os.clone()], &mut im[os]);
    if N == 0 {
        complex_kernel(n, n, n, xr, xi, yr, yi, or, oi);
    } else {
        complex_block::<N>(xr, xi, yr, yi, or, oi);
    }
}

/// The complex kernel for a constant size, with each output row held in
/// registers over the inner loop (the same operations in the same order).
#[inline(always)]
fn complex_block<const N: usize>(
    xr: &[f64],
    xi: &[f64],
    yr: &[f64],
    yi: &[f64],
    or: &mut [f64],
    oi: &mut [f64],
) {
    // Each slice cut to its block once, so that the row slices below need no checks.
    let (xr, xi, yr, yi) = (&xr[..N * N], &xi[..N * N], &yr[..N * N], &yi[..N * N]);
    let (or, oi) = (&mut or[..N * N], &mut oi[..N * N]);
    for i in 0..N {
        let mut zr: [f64; N] = or[i * N..(i + 1) * N].try_into().expect("a block row");
        let mut zi: [f64; N] = oi[i * N..(i + 1) * N].try_into().expect("a block row");
        for m in 0..N {
            let (ar, ai) = (xr[i * N + m], xi[i * N + m]);
            let br: &[f64; N] = yr[m * N..(m + 1) * N].try_into().expect("a block row");
            let bi: &[f64; N] = yi[m * N..(m + 1) * N].try_into().expect("a block row");
            for j in 0..N {
                zr[j] += ar * br[j] - ai * bi[j];
                zi[j] += ar * bi[j] + ai * br[j];
            }
        }
        or[i * N..(i + 1) * N].copy_from_slice(&zr);
        oi[i * N..(i + 1) * N].copy_from_slice(&zi);
    }
}

/// out += x y for a complex (rows x inner) x (inner x cols) product of
/// row-major blocks held as real and imaginary parts.
#[allow(clippy::too_many_arguments)]
pub(super) fn complex_mul_add_rect(
    rows: usize,
    inner: usize,
    cols: usize,
    xr: &[f64],
    xi: &[f64],
    yr: &[f64],
    yi: &[f64],
    or: &mut [f64],
    oi: &mut [f64],
) {
    if cols == 1 {
        // A matrix times a vector: each row a dot product, in the same order
        // of operations as the kernel (so with the same rounding bound).
        for i in 0..rows {
            let (ar, ai) = (
                &xr[i * inner..(i + 1) * inner],
                &xi[i * inner..(i + 1) * inner],
            );
            let (mut zr, mut zi) = (or[i], oi[i]);
            for m in 0..inner {
                zr += ar[m] * yr[m] - ai[m] * yi[m];
                zi += ar[m] * yi[m] + ai[m] * yr[m];
            }
            or[i] = zr;
            oi[i] = zi;
        }
        return;
    }
    complex_kernel(rows, inner, cols, xr, xi, yr, yi, or, oi);
}

/// The body of the complex products for any sizes (the small square blocks
/// have [`complex_block`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn complex_kernel(
    rows: usize,
    inner: usize,
    cols: usize,
    xr: &[f64],
    xi: &[f64],
    yr: &[f64],
    yi: &[f64],
    or: &mut [f64],
    oi: &mut [f64],
) {
    for i in 0..rows {
        let (zr, zi) = (
            &mut or[i * cols..(i + 1) * cols],
            &mut oi[i * cols..(i + 1) * cols],
        );
        for m in 0..inner {
            let (ar, ai) = (xr[i * inner + m], xi[i * inner + m]);
            let (br, bi) = (&yr[m * cols..(m + 1) * cols], &yi[m * cols..(m + 1) * cols]);
            for j in 0..cols {
                zr[j] += ar * br[j] - ai * bi[j];
                zi[j] += ar * bi[j] + ai * br[j];
            }
        }
    }
}

/// out += x y for real row-major (rows x inner) x (inner x cols) blocks.
#[inline(always)]
pub(super) fn real_mul_add(
    rows: usize,
    inner: usize,
    cols: usize,
    x: &[f64],
    y: &[f64],
    out: &mut [f64],
) {
    if rows == inner && inner == cols {
        match rows {
            2 => return real_block::<2>(x, y, out),
            3 => return real_block::<3>(x, y, out),
            4 => return real_block::<4>(x, y, out),
            5 => return real_block::<5>(x, y, out),
            6 => return real_block::<6>(x, y, out),
            _ => {}
        }
    }
    let (x, y, out) = (
        &x[..rows * inner],
        &y[..inner * cols],
        &mut out[..rows * cols],
    );
    for i in 0..rows {
        let row = &mut out[i * cols..(i + 1) * cols];
        for m in 0..inner {
            let a = x[i * inner + m];
            for (o, &v) in row.iter_mut().zip(&y[m * cols..(m + 1) * cols]) {
                *o += a * v;
            }
        }
    }
}

/// [`real_mul_add`] for square blocks of a constant size, each output row
/// held in registers (the same operations in the same order).
#[inline(always)]
fn real_block<const N: usize>(x: &[f64], y: &[f64], out: &mut [f64]) {
    let (x, y, out) = (&x[..N * N], &y[..N * N], &mut out[..N * N]);
    for i in 0..N {
        let mut z: [f64; N] = out[i * N..(i + 1) * N].try_into().expect("a block row");
        for m in 0..N {
            let a = x[i * N + m];
            let b: &[f64; N] = y[m * N..(m + 1) * N].try_into().expect("a block row");
            for j in 0..N {
                z[j] += a * b[j];
            }
        }
        out[i * N..(i + 1) * N].copy_from_slice(&z);
    }
}
