//! Interval matrices over nalgebra: sums, products, the exact square, norms.
//!
//! Every operation returns an enclosure of the set of exact results over all
//! point matrices inside the operands. Entries are stored column-major in a
//! `DMatrix<Interval>`; the kernels work on the raw slices so the expm loops
//! can reuse their buffers.

use crate::error::Error;
use crate::interval::Interval;
use crate::lanes;
use crate::policy::{Outward, Policy, Tightest};
use crate::round;
use nalgebra::{DMatrix, DVector};

/// A matrix whose entries are independent intervals.
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalMatrix {
    m: DMatrix<Interval>,
}

impl IntervalMatrix {
    /// The interval matrix `[lo, hi]`, entry by entry.
    ///
    /// Fails if the shapes differ, or if an entry has a NaN bound or `lo > hi`;
    /// the error names the entry, e.g. `A[1, 0]`.
    ///
    /// ```
    /// use ivexpm::IntervalMatrix;
    /// use nalgebra::dmatrix;
    /// let a = IntervalMatrix::new(&dmatrix![-9.0, 0.0; 1.0, 2.0], &dmatrix![-7.0, 0.0; 1.0, 2.0]).unwrap();
    /// assert_eq!(a.get(0, 0).wid(), 2.0);
    /// ```
    pub fn new(lo: &DMatrix<f64>, hi: &DMatrix<f64>) -> Result<IntervalMatrix, Error> {
        if lo.shape() != hi.shape() {
            return Err(Error::Shape {
                what: format!(
                    "lo has shape {:?} but hi has shape {:?}",
                    lo.shape(),
                    hi.shape()
                ),
            });
        }
        let mut entries = Vec::with_capacity(lo.len());
        for j in 0..lo.ncols() {
            for i in 0..lo.nrows() {
                entries.push(Interval::checked_with(lo[(i, j)], hi[(i, j)], || {
                    format!("A[{i}, {j}]")
                })?);
            }
        }
        Ok(IntervalMatrix {
            m: DMatrix::from_vec(lo.nrows(), lo.ncols(), entries),
        })
    }

    /// The point (zero-width) interval matrix of `m`; fails on NaN or infinite entries.
    pub fn point(m: &DMatrix<f64>) -> Result<IntervalMatrix, Error> {
        Self::new(m, m)
    }

    /// Wraps a matrix of intervals.
    pub fn from_intervals(m: DMatrix<Interval>) -> IntervalMatrix {
        IntervalMatrix { m }
    }

    /// The `n x n` identity.
    pub fn identity(n: usize) -> IntervalMatrix {
        IntervalMatrix {
            m: DMatrix::from_fn(n, n, |i, j| {
                if i == j {
                    Interval::ONE
                } else {
                    Interval::ZERO
                }
            }),
        }
    }

    /// Rows and columns.
    pub fn shape(&self) -> (usize, usize) {
        self.m.shape()
    }

    /// Entry `(i, j)`; panics outside the matrix, as nalgebra indexing does.
    pub fn get(&self, i: usize, j: usize) -> Interval {
        self.m[(i, j)]
    }

    /// The entries as a nalgebra matrix of intervals.
    pub fn as_matrix(&self) -> &DMatrix<Interval> {
        &self.m
    }

    /// The entries, column-major.
    pub fn as_slice(&self) -> &[Interval] {
        self.m.as_slice()
    }

    /// Lower bounds.
    pub fn lo(&self) -> DMatrix<f64> {
        self.m.map(|x| x.lo())
    }

    /// Upper bounds.
    pub fn hi(&self) -> DMatrix<f64> {
        self.m.map(|x| x.hi())
    }

    /// Whether every entry has finite bounds.
    pub fn is_bounded(&self) -> bool {
        self.m.iter().all(|x| x.is_bounded())
    }

    /// Whether the point matrix `p` lies inside, entry by entry.
    pub fn contains(&self, p: &DMatrix<f64>) -> bool {
        p.shape() == self.shape() && self.m.iter().zip(p.iter()).all(|(x, &v)| x.contains(v))
    }

    fn same_shape(&self, other: &IntervalMatrix, op: &str) -> Result<(), Error> {
        if self.shape() == other.shape() {
            Ok(())
        } else {
            Err(Error::Shape {
                what: format!(
                    "{op}: shapes {:?} and {:?} differ",
                    self.shape(),
                    other.shape()
                ),
            })
        }
    }

    /// The entrywise sum.
    pub fn add(&self, other: &IntervalMatrix) -> Result<IntervalMatrix, Error> {
        self.same_shape(other, "add")?;
        Ok(IntervalMatrix {
            m: self.m.zip_map(&other.m, |a, b| a + b),
        })
    }

    /// The entrywise difference.
    pub fn sub(&self, other: &IntervalMatrix) -> Result<IntervalMatrix, Error> {
        self.same_shape(other, "sub")?;
        Ok(IntervalMatrix {
            m: self.m.zip_map(&other.m, |a, b| a - b),
        })
    }

    /// Every entry times the finite float `c`.
    pub fn scale(&self, c: f64) -> IntervalMatrix {
        IntervalMatrix {
            m: self.m.map(|x| x.scale(c)),
        }
    }

    /// The interval matrix product: entry `(i, j)` encloses
    /// `{sum_k a_ik b_kj}` over all point choices, with directed rounding.
    ///
    /// ```
    /// use ivexpm::IntervalMatrix;
    /// use nalgebra::dmatrix;
    /// let a = IntervalMatrix::point(&dmatrix![1.0, 2.0; 3.0, 4.0]).unwrap();
    /// let p = a.mul(&IntervalMatrix::identity(2)).unwrap();
    /// assert_eq!(p, a);
    /// ```
    pub fn mul(&self, other: &IntervalMatrix) -> Result<IntervalMatrix, Error> {
        let (n, k) = self.shape();
        let (k2, p) = other.shape();
        if k != k2 {
            return Err(Error::Shape {
                what: format!(
                    "matmul: shapes {:?} and {:?} do not fit",
                    self.shape(),
                    other.shape()
                ),
            });
        }
        let mut out = vec![Interval::ZERO; n * p];
        mul_into(self.as_slice(), other.as_slice(), &mut out, n, k, p);
        Ok(IntervalMatrix {
            m: DMatrix::from_vec(n, p, out),
        })
    }

    /// The matrix-vector product, enclosing `{A x}` for all `A` and `x` inside.
    pub fn mul_vec(&self, x: &DVector<Interval>) -> Result<DVector<Interval>, Error> {
        let (n, k) = self.shape();
        if x.len() != k {
            return Err(Error::Shape {
                what: format!(
                    "matvec: matrix has {k} columns but the vector has {} entries",
                    x.len()
                ),
            });
        }
        let mut out = vec![Interval::ZERO; n];
        mul_into(self.as_slice(), x.as_slice(), &mut out, n, k, 1);
        Ok(DVector::from_vec(out))
    }

    /// The exact square: each entry of `X^2` is evaluated as a single-use
    /// expression, so it is the exact range of `(M^2)_ij` over `M in X`, up
    /// to outward rounding (Goldsztejn & Neumaier, Reliable Computing 2014).
    /// Fails for a non-square matrix.
    ///
    /// ```
    /// use ivexpm::{Interval, IntervalMatrix};
    /// use nalgebra::dmatrix;
    /// // [[x, 1], [0, 0]]^2 = [[x^2, x], [0, 0]]: x^2 for x in [-1, 1] is [0, 1], not [-1, 1].
    /// let x = IntervalMatrix::new(&dmatrix![-1.0, 1.0; 0.0, 0.0], &dmatrix![1.0, 1.0; 0.0, 0.0]).unwrap();
    /// assert_eq!(x.square().unwrap().get(0, 0), Interval::new(0.0, 1.0).unwrap());
    /// ```
    pub fn square(&self) -> Result<IntervalMatrix, Error> {
        let (n, k) = self.shape();
        if n != k {
            return Err(Error::Shape {
                what: format!(
                    "square: matrix must be square, got shape {:?}",
                    self.shape()
                ),
            });
        }
        let mut out = vec![Interval::ZERO; n * n];
        square_into(self.as_slice(), &mut out, n);
        Ok(IntervalMatrix {
            m: DMatrix::from_vec(n, n, out),
        })
    }

    /// An upper bound of `max_i sum_j mag(x_ij)`, which bounds `||M||_inf` for every `M` inside.
    pub fn norm_inf(&self) -> f64 {
        norm_inf(self.as_slice(), self.m.nrows(), self.m.ncols())
    }
}

cpu_dispatched! { "fma",
/// `out = a * b` for column-major `a` (n x k) and `b` (k x p), every bound rounded exactly.
pub(crate) fn mul_into(a: &[Interval], b: &[Interval], out: &mut [Interval], n: usize, k: usize, p: usize) {
    mul_kernel::<Tightest>(a, b, out, n, k, p)
}
}

cpu_dispatched! { "fma",
/// `out = x^2` by the exact square, for column-major square `x` (n x n), every bound rounded exactly.
pub(crate) fn square_into(x: &[Interval], out: &mut [Interval], n: usize) {
    square_kernel::<Tightest>(x, out, n)
}
}

/// Lane kernels for the sizes that matter most, compiled with AVX2 and FMA and run when the CPU has them:
/// 2 to 8 for models, and 10 to 18 for the block matrices of the sensitivities
/// (`[[A, dA], [0, A]]` of 4- to 9-state systems, used by python/ivexpm/tight.py);
/// the sizes between take the next lane kernel, padded ([`padded_size`]).
macro_rules! lane_kernels {
    ($($n:literal => $mul:ident, $sq:ident;)*) => {
        $(
            cpu_only! { ["avx2", "fma"],
                fn $mul(a: &[Interval], b: &[Interval], out: &mut [Interval]) {
                    lanes::mul_into::<$n>(a, b, out)
                }
            }
            cpu_only! { ["avx2", "fma"],
                fn $sq(x: &[Interval], out: &mut [Interval]) {
                    lanes::square_into::<$n>(x, out)
                }
            }
        )*

        /// [`mul_into`] of square n x n matrices with [`Outward`] rounding, for the exponential.
        pub(crate) fn mul_into_outward(a: &[Interval], b: &[Interval], out: &mut [Interval], n: usize) {
            if all_bounded(&a[..n * n]) && all_bounded(&b[..n * n]) {
                if shifted_into(a, Some(b), out, n) {
                    return;
                }
                // A lane size on a CPU without the lane kernels' features
                // (n = 18 too) takes the tightest product below: as rigorous,
                // outward at each operation, so its last bits may differ.
                let done = match n {
                    $($n => $mul(a, b, out).is_some(),)*
                    _ if n >= MIDRAD_FROM => return crate::midrad::mul_into(a, b, out, n, n, n),
                    _ => match padded_size(n) {
                        Some(m) => {
                            let mut product = vec![Interval::ZERO; m * m];
                            mul_into_outward(&pad(a, n, m), &pad(b, n, m), &mut product, m);
                            unpad(&product, m, out, n);
                            return;
                        }
                        None => false,
                    },
                };
                if done {
                    return;
                }
            }
            mul_kernel::<Outward>(a, b, out, n, n, n)
        }

        /// [`square_into`] with [`Outward`] rounding, for the exponential.
        /// From [`MIDRAD_FROM`] on, a midpoint-radius product `x x`, not the
        /// exact square: for the thin entries of large models the two agree
        /// to a few units in the last place, and only the product scales.
        /// At the lane sizes 10 to 18, the shifted product where it equals the
        /// exact square in exact arithmetic ([`shifted_into`]), else the lanes.
        pub(crate) fn square_into_outward(x: &[Interval], out: &mut [Interval], n: usize) {
            if all_bounded(&x[..n * n]) {
                if shifted_into(x, None, out, n) {
                    return;
                }
                let done = match n {
                    $($n => $sq(x, out).is_some(),)*
                    _ if n >= MIDRAD_FROM => return crate::midrad::mul_into(x, x, out, n, n, n),
                    _ => match padded_size(n) {
                        Some(m) => {
                            let mut square = vec![Interval::ZERO; m * m];
                            square_into_outward(&pad(x, n, m), &mut square, m);
                            unpad(&square, m, out, n);
                            return;
                        }
                        None => false,
                    },
                };
                if done {
                    return;
                }
            }
            square_kernel::<Outward>(x, out, n)
        }
    };
}

/// The size from which the exponential's products are midpoint-radius ones
/// on float matrix products ([`crate::midrad`]); n = 18 keeps its lane
/// kernel, which the match tries first (or, on a CPU without AVX2, the
/// tightest scalar product). Below it, the tightest products are also fast.
pub(crate) const MIDRAD_FROM: usize = 17;

lane_kernels! {
    2 => mul2, square2;
    3 => mul3, square3;
    4 => mul4, square4;
    5 => mul5, square5;
    6 => mul6, square6;
    7 => mul7, square7;
    8 => mul8, square8;
    10 => mul10, square10;
    12 => mul12, square12;
    16 => mul16, square16;
    18 => mul18, square18;
}

macro_rules! shifted_kernels {
    ($($n:literal => $name:ident;)*) => {
        $(
            cpu_only! { ["avx2", "fma"],
                fn $name(a: &[Interval], b: Option<&[Interval]>, out: &mut [Interval]) -> bool {
                    crate::shifted::mul_into::<$n>(a, b, out)
                }
            }
        )*

        /// `out = a b` (`a a` for `b = None`) by [`crate::shifted`], for finite
        /// n x n factors whose entries keep one sign: as tight as the lane
        /// kernels up to a few units of rounding, in about half their time.
        /// `false` where it does not apply; the caller then takes the lanes.
        fn shifted_into(a: &[Interval], b: Option<&[Interval]>, out: &mut [Interval], n: usize) -> bool {
            match n {
                $($n => $name(a, b, out) == Some(true),)*
                _ => false,
            }
        }
    };
}

shifted_kernels! {
    10 => shifted10;
    12 => shifted12;
    16 => shifted16;
    18 => shifted18;
}

/// The lane size that a size below [`MIDRAD_FROM`] without its own lane
/// kernel is padded to, with zero rows and columns, rather than taking the
/// scalar kernels (several times slower): the padded product's leading block
/// is the product itself (the extra terms are exact zeros), and each lane
/// kernel of its own would be a large share of the build (docs/performance.md).
fn padded_size(n: usize) -> Option<usize> {
    match n {
        9 => Some(10),
        11 => Some(12),
        13..=15 => Some(16),
        _ => None,
    }
}

/// `x` (n x n, column-major) in the leading block of an m x m zero matrix.
fn pad(x: &[Interval], n: usize, m: usize) -> Vec<Interval> {
    let mut y = vec![Interval::ZERO; m * m];
    for (to, from) in y.chunks_exact_mut(m).zip(x[..n * n].chunks_exact(n)) {
        to[..n].copy_from_slice(from);
    }
    y
}

/// The leading n x n block of `y` (m x m, column-major), into `out`.
fn unpad(y: &[Interval], m: usize, out: &mut [Interval], n: usize) {
    for (to, from) in out[..n * n].chunks_exact_mut(n).zip(y.chunks_exact(m)) {
        to.copy_from_slice(&from[..n]);
    }
}

/// Whether every bound is finite (the lane kernels' precondition), without
/// a branch per entry: `b - b` is 0 for a finite `b` and NaN for an infinite one.
#[inline]
fn all_bounded(x: &[Interval]) -> bool {
    x.iter()
        .map(|v| (v.lo() - v.lo()) + (v.hi() - v.hi()))
        .sum::<f64>()
        == 0.0
}

/// Entry `(i, j)` is `sum_l a_il b_lj`, accumulated from the first term so
/// that no rounding is spent on adding it to zero.
#[inline(always)]
fn mul_kernel<P: Policy>(
    a: &[Interval],
    b: &[Interval],
    out: &mut [Interval],
    n: usize,
    k: usize,
    p: usize,
) {
    for j in 0..p {
        let bj = &b[j * k..(j + 1) * k];
        for i in 0..n {
            let mut acc = Interval::ZERO;
            for (l, &blj) in bj.iter().enumerate() {
                let t = P::mul(a[i + l * n], blj);
                acc = if l == 0 { t } else { P::add(acc, t) };
            }
            out[i + j * n] = acc;
        }
    }
}

/// Each entry of `x^2` as a single-use expression (Goldsztejn & Neumaier):
/// `x_ij (x_ii + x_jj) + sum_{l != i, j} x_il x_lj` off the diagonal and
/// `x_ii^2 + sum_{l != i} x_il x_li` on it.
#[inline(always)]
fn square_kernel<P: Policy>(x: &[Interval], out: &mut [Interval], n: usize) {
    let (x, out) = (&x[..n * n], &mut out[..n * n]);
    for j in 0..n {
        for i in 0..n {
            let mut acc = if i == j {
                P::sqr(x[i + i * n])
            } else {
                P::mul(x[i + j * n], P::add(x[i + i * n], x[j + j * n]))
            };
            for l in 0..n {
                if l != i && l != j {
                    acc = P::add(acc, P::mul(x[i + l * n], x[l + j * n]));
                }
            }
            out[i + j * n] = acc;
        }
    }
}

/// Upper bound of the infinity norm of a column-major n x p interval matrix.
/// An upper bound of the infinity norm, cheaper than [`norm_inf`]: each row
/// is summed rounding to nearest, and the sum of p non-negative terms is then
/// at most `(1 + 2 p eps)` times too small, so that factor and one step up
/// make it an upper bound (at most a few ulps above the exact rounding).
pub(crate) fn norm_inf_upper(x: &[Interval], n: usize, p: usize) -> f64 {
    let inflate = 1.0 + 2.0 * p as f64 * f64::EPSILON;
    let mut best = 0.0_f64;
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..p {
            s += x[i + j * n].mag();
        }
        // Not `best.max(s)`: with AVX enabled and the loops unrolled for
        // n = 6 or 7, rustc 1.95 (LLVM) miscompiles that maxnum reduction and
        // drops the last row (tests::norms_see_every_row). A compare and
        // select is correct, and the row sums are never NaN.
        best = crate::policy::max(best, s);
    }
    if best == 0.0 {
        return 0.0; // exact, and keeps exp(0) the exact identity
    }
    crate::policy::up(best * inflate)
}

pub(crate) fn norm_inf(x: &[Interval], n: usize, p: usize) -> f64 {
    let mut best = 0.0_f64;
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..p {
            s = round::add_up(s, x[i + j * n].mag());
        }
        best = crate::policy::max(best, s); // see norm_inf_upper
    }
    best
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::dmatrix;
    use num_bigint::BigInt;
    use num_rational::BigRational;
    use num_traits::{Pow, ToPrimitive, Zero};

    #[test]
    fn exact_square_beats_the_product_on_a_dependent_entry() {
        let lo = dmatrix![-1.0, 1.0; 0.0, 0.0];
        let hi = dmatrix![1.0, 1.0; 0.0, 0.0];
        let x = IntervalMatrix::new(&lo, &hi).unwrap();
        let prod = x.mul(&x).unwrap();
        let sq = x.square().unwrap();
        assert!(sq.get(0, 1).subset(prod.get(0, 1)));
        assert_eq!(sq.get(0, 1), Interval::new(-1.0, 1.0).unwrap());
        assert_eq!(sq.get(0, 0), Interval::new(0.0, 1.0).unwrap());
        assert_eq!(prod.get(0, 0), Interval::new(-1.0, 1.0).unwrap());
    }

    /// `x` as an exact rational (also used by the tests of `expm::sensitivity`).
    pub(crate) fn q(x: f64) -> BigRational {
        BigRational::from_float(x).expect("finite")
    }

    /// The exact range of an interval product, as rationals.
    pub(crate) fn exact_mul(a: Interval, b: Interval) -> (BigRational, BigRational) {
        let c = [
            q(a.lo()) * q(b.lo()),
            q(a.lo()) * q(b.hi()),
            q(a.hi()) * q(b.lo()),
            q(a.hi()) * q(b.hi()),
        ];
        let lo = c.iter().min().unwrap().clone();
        let hi = c.iter().max().unwrap().clone();
        (lo, hi)
    }

    /// An exact dyadic number `m 2^e`. Every float, and every sum and product
    /// of floats, is one; unlike a rational it needs no gcd per operation, which
    /// with exponents near 2^-1074 and 2^250 made the lane test below slow.
    #[derive(Clone, Debug, PartialEq, Eq)]
    struct Dyadic {
        m: BigInt,
        e: i64,
    }

    impl Dyadic {
        fn of(x: f64) -> Self {
            let (mant, exp, sign) = num_traits::float::FloatCore::integer_decode(x);
            Dyadic {
                m: BigInt::from(sign) * BigInt::from(mant),
                e: i64::from(exp),
            }
        }
        fn zero() -> Self {
            Dyadic {
                m: BigInt::zero(),
                e: 0,
            }
        }
        /// Both at the smaller exponent.
        fn aligned(&self, other: &Self) -> (BigInt, BigInt, i64) {
            let e = self.e.min(other.e);
            let shift = |d: &Dyadic| d.m.clone() << usize::try_from(d.e - e).unwrap();
            (shift(self), shift(other), e)
        }
        fn add(&self, other: &Self) -> Self {
            let (a, b, e) = self.aligned(other);
            Dyadic { m: a + b, e }
        }
        fn mul(&self, other: &Self) -> Self {
            Dyadic {
                m: &self.m * &other.m,
                e: self.e + other.e,
            }
        }
        fn rational(&self) -> BigRational {
            let two = BigRational::from_integer(BigInt::from(2));
            BigRational::from_integer(self.m.clone()) * two.pow(i32::try_from(self.e).unwrap())
        }
    }

    impl PartialOrd for Dyadic {
        fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(other))
        }
    }

    impl Ord for Dyadic {
        fn cmp(&self, other: &Self) -> std::cmp::Ordering {
            let (a, b, _) = self.aligned(other);
            a.cmp(&b)
        }
    }

    /// The exact range of an interval product, as dyadics.
    fn dyadic_mul(a: Interval, b: Interval) -> (Dyadic, Dyadic) {
        let (al, ah, bl, bh) = (
            Dyadic::of(a.lo()),
            Dyadic::of(a.hi()),
            Dyadic::of(b.lo()),
            Dyadic::of(b.hi()),
        );
        let c = [al.mul(&bl), al.mul(&bh), ah.mul(&bl), ah.mul(&bh)];
        (
            c.iter().min().unwrap().clone(),
            c.iter().max().unwrap().clone(),
        )
    }

    /// The exact value of the interval expression of entry `(i, j)` of the
    /// product `x y`, or of the exact square of `x` when `y` is `None`.
    fn exact_entry(
        x: &[Interval],
        y: Option<&[Interval]>,
        n: usize,
        i: usize,
        j: usize,
    ) -> (BigRational, BigRational) {
        let at = |m: &[Interval], r: usize, c: usize| m[r + c * n];
        let (mut lo, mut hi) = (Dyadic::zero(), Dyadic::zero());
        let mut add = |(l, h): (Dyadic, Dyadic)| {
            lo = lo.add(&l);
            hi = hi.add(&h);
        };
        match y {
            Some(y) => (0..n).for_each(|l| add(dyadic_mul(at(x, i, l), at(y, l, j)))),
            None => {
                if i == j {
                    let v = at(x, i, i);
                    let (l, h) = (Dyadic::of(v.lo()), Dyadic::of(v.hi()));
                    let (ll, hh) = (l.mul(&l), h.mul(&h));
                    let sq_lo = if v.lo() <= 0.0 && v.hi() >= 0.0 {
                        Dyadic::zero()
                    } else {
                        ll.clone().min(hh.clone())
                    };
                    add((sq_lo, ll.max(hh)));
                } else {
                    let (d, e) = (at(x, i, i), at(x, j, j));
                    let c = at(x, i, j);
                    let slo = Dyadic::of(d.lo()).add(&Dyadic::of(e.lo()));
                    let shi = Dyadic::of(d.hi()).add(&Dyadic::of(e.hi()));
                    let (cl, ch) = (Dyadic::of(c.lo()), Dyadic::of(c.hi()));
                    let corners = [cl.mul(&slo), cl.mul(&shi), ch.mul(&slo), ch.mul(&shi)];
                    add((
                        corners.iter().min().unwrap().clone(),
                        corners.iter().max().unwrap().clone(),
                    ));
                }
                for l in (0..n).filter(|&l| l != i && l != j) {
                    add(dyadic_mul(at(x, i, l), at(x, l, j)));
                }
            }
        }
        (lo.rational(), hi.rational())
    }

    /// The lane kernels round once per entry by an a-priori error bound
    /// (crate::lanes); the result must contain the exact value of each
    /// entry's interval expression, computed here in rationals, and stay
    /// within the lanes' error bound of it, also for the sizes padded to the next lane
    /// kernel (9, 11, 13 to 15). Magnitudes reach the subnormal range and
    /// 2^500, where products underflow.
    #[test]
    fn lane_kernels_contain_the_exact_entries() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in (1..=16).chain([18]) {
            for trial in 0..18 {
                let scale = [1.0, 4.0, 1e-160, 1e-300, 2f64.powi(250), 1e-3][trial % 6];
                // From trial 12 on, entries keep one sign and the diagonal is
                // positive: the shifted kernels' case (crate::shifted).
                let one_sign = trial >= 12;
                let x: Vec<Interval> = (0..n * n)
                    .map(|k| {
                        let (mut m, mut r) = (rnd() * scale, rnd().abs() * 0.5 * scale);
                        if one_sign {
                            if k % (n + 1) == 0 {
                                m = m.abs() + 0.5 * scale;
                            }
                            r = m.abs() * rnd().abs() * 0.6;
                        }
                        if k % 5 == 3 {
                            Interval::new(m, m).unwrap() // points, whose products may be exact
                        } else {
                            Interval::new(m - r, m + r).unwrap()
                        }
                    })
                    .collect();
                let y: Vec<Interval> = (0..n * n).map(|k| x[(k * 7) % (n * n)]).collect();
                let mut lane = vec![Interval::ZERO; n * n];
                let mut general = vec![Interval::ZERO; n * n];
                for (what, other) in [("square", None), ("mul", Some(&y[..]))] {
                    let product = |out: &mut [Interval]| match other {
                        None => square_into_outward(&x, out, n),
                        Some(y) => mul_into_outward(&x, y, out, n),
                    };
                    product(&mut lane);
                    // What a CPU without AVX2 runs instead: the general kernels.
                    crate::dispatch::as_general_only(|| product(&mut general));
                    for j in 0..n {
                        for i in 0..n {
                            let (lo, hi) = exact_entry(&x, other, n, i, j);
                            for (path, got) in
                                [("lane", lane[i + j * n]), ("general", general[i + j * n])]
                            {
                                assert!(
                                    q(got.lo()) <= lo && hi <= q(got.hi()),
                                    "{what} {path} n={n} scale={scale:e} ({i}, {j}): {got:?} misses [{lo}, {hi}]"
                                );
                                // Twice the lanes' a-priori bound, (m + 4) u A
                                // for m terms (the padded size) whose
                                // magnitudes sum to A (crate::lanes), and a few
                                // ulps for the rationals' rounding to floats.
                                let terms = (0..n).map(|l| {
                                    x[i + l * n].mag()
                                        * other.map_or(x[l + j * n], |y| y[l + j * n]).mag()
                                });
                                let m = padded_size(n).unwrap_or(n) as f64;
                                let u = f64::EPSILON / 2.0;
                                let slack = 2.0 * (m + 4.0) * u * terms.sum::<f64>()
                                    + 4.0 * u * got.mag()
                                    + 1e-300;
                                assert!(
                                    got.lo() >= lo.to_f64().unwrap() - slack
                                        && got.hi() <= hi.to_f64().unwrap() + slack,
                                    "{what} {path} n={n} ({i}, {j}) scale={scale:e}: {got:?} is loose against [{lo}, {hi}]"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn errors_name_the_entry() {
        let lo = dmatrix![0.0, 2.0; 0.0, 0.0];
        let hi = dmatrix![0.0, 1.0; 0.0, 0.0];
        let err = IntervalMatrix::new(&lo, &hi).unwrap_err();
        assert!(err.to_string().contains("A[0, 1]"), "{err}");
    }

    #[test]
    fn norm_bounds_rows() {
        let x = IntervalMatrix::new(
            &dmatrix![-3.0, 1.0; 0.0, 0.5],
            &dmatrix![2.0, 1.0; 0.0, 0.5],
        )
        .unwrap();
        assert_eq!(x.norm_inf(), 4.0);
    }
}
