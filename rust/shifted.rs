//! Products of small interval matrices whose entries keep one sign, in the
//! shifted midpoint-radius form of Rump ("Fast interval matrix
//! multiplication", Numer. Algorithms 61, 2012), for the lane sizes 10 to 18.
//!
//! For `a ∈ <ma, ra>` with `ra <= |ma|`, and `b` likewise, the product's
//! exact range is `<ma mb + ρa ρb, |ma| rb + ra |mb|>` with `ρ = sign(m) r`:
//! the centre moves by `ρa ρb` and the radius loses the `ra rb` of the plain
//! form. Summed over an inner index, that is the infimum-supremum product in
//! exact arithmetic, as two float products: four fused multiply-adds per
//! term, against the lane kernels' four corner products and their minima and
//! maxima, in two sets of lanes.
//!
//! The square needs one more condition to equal the exact square of
//! [`crate::lanes`]: that `x_ij (x_ii + x_jj) = x_ij x_ii + x_ij x_jj`, which
//! holds when every diagonal entry has the same sign (the exponential's
//! squarings, whose diagonal is near one). Where a condition fails, the
//! caller takes the lane kernel.
//!
//! Rounding (docs/algorithms.md, "Shifted products"): with `u = 2^-53`,
//! `η = 2^-1074` and `γ_m = m u / (1 - m u)`, the centre
//! `M = fl(fl(Σ ma mb) + fl(Σ ρa ρb))` is within
//! `γ_{N+1} Σ (|ma||mb| + ra rb) + 2 N η` of its value; the radius product
//! `S = fl(Σ |ma| q1 + ra q2)` with `q1 >= rb + γ_{N+1} |mb|` and
//! `q2 >= |mb| + γ_{N+1} rb` (less `η/2` each where the products underflow)
//! covers the radius and that error once divided by `1 - γ_2N`, with the
//! rows' underflow terms; the bounds are then finished as in
//! [`crate::midrad`]. The result is rigorous, and within `(3N + 20) u A` of
//! the lane kernels' bounds, for `A = Σ_l |a_il| |b_lj|` (they widen each
//! entry by `(N + 4) u A`); on the exponential's thin entries, where the
//! radius sum is far below `A`, within `(N + 9) u A`.

use crate::interval::Interval;
use crate::round::{div_up, mul_up, sub_down};

type Lanes<const N: usize> = [f64; N];

/// `u`, the unit roundoff of round-to-nearest `f64`.
const U: f64 = f64::EPSILON / 2.0;

/// `1 + 8 u`: one rounding to nearest of a non-negative `x` times it is at
/// least `x / (1 - u)^2` for a normal product, and at least `x` otherwise.
const INFLATE: f64 = 1.0 + 8.0 * U;

/// A factor, column by column: midpoints, their magnitudes, radii (covering
/// the bounds) and `ρ = sign(m) r`.
struct Parts<const N: usize> {
    mid: [Lanes<N>; N],
    abs: [Lanes<N>; N],
    rad: [Lanes<N>; N],
    rho: [Lanes<N>; N],
}

/// The larger of two numbers that are not NaN, in one instruction.
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

impl<const N: usize> Parts<N> {
    const ZERO: Self = Parts {
        mid: [[0.0; N]; N],
        abs: [[0.0; N]; N],
        rad: [[0.0; N]; N],
        rho: [[0.0; N]; N],
    };
}

/// Fills `p` with the parts of a column-major N x N matrix with finite
/// bounds; `false` where an entry's ball holds numbers of both signs.
///
/// Any float will do as the midpoint; the distances to the bounds are
/// rounded to nearest (exactly where subnormal), so one inflation covers them.
#[inline(always)]
fn parts_into<const N: usize>(x: &[Interval], p: &mut Parts<N>) -> bool {
    let x = &x[..N * N];
    let mut one_sign = true;
    for c in 0..N {
        for i in 0..N {
            let v = x[i + c * N];
            // Halving first cannot overflow.
            let m = 0.5 * v.lo() + 0.5 * v.hi();
            let r = larger((m - v.lo()).abs(), (v.hi() - m).abs()) * INFLATE;
            one_sign &= r <= m.abs();
            p.mid[c][i] = m;
            p.abs[c][i] = m.abs();
            p.rad[c][i] = r;
            p.rho[c][i] = r.copysign(m);
        }
    }
    one_sign
}

/// Rows `I0..I0 + W` of column `j` of the product: the centre `M`, and the
/// radius sum `S` (module documentation), in registers.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise loops are what vectorizes
fn tile<const N: usize, const W: usize, const I0: usize>(
    pa: &Parts<N>,
    pb: &Parts<N>,
    q: &[[Lanes<N>; N]; 2],
    j: usize,
) -> ([f64; W], [f64; W]) {
    // Two sums each for the centre and the radius: four chains of dependent
    // operations, and the centre's error bound has N + 1 terms, not 2N.
    let (mut mid, mut shift, mut rad, mut rad2) = ([0.0; W], [0.0; W], [0.0; W], [0.0; W]);
    for l in 0..N {
        let (bm, bp, b1, b2) = (pb.mid[j][l], pb.rho[j][l], q[0][j][l], q[1][j][l]);
        let am: &[f64; W] = pa.mid[l][I0..I0 + W].try_into().unwrap();
        let ap: &[f64; W] = pa.rho[l][I0..I0 + W].try_into().unwrap();
        let aa: &[f64; W] = pa.abs[l][I0..I0 + W].try_into().unwrap();
        let ar: &[f64; W] = pa.rad[l][I0..I0 + W].try_into().unwrap();
        for i in 0..W {
            mid[i] = am[i].mul_add(bm, mid[i]);
            shift[i] = ap[i].mul_add(bp, shift[i]);
            rad[i] = aa[i].mul_add(b1, rad[i]);
            rad2[i] = ar[i].mul_add(b2, rad2[i]);
        }
    }
    (
        std::array::from_fn(|i| mid[i] + shift[i]),
        std::array::from_fn(|i| rad[i] + rad2[i]),
    )
}

/// `γ_m = m u / (1 - m u)`, rounded up (`m u` and `1 - m u` are exact).
fn gamma(m: usize) -> f64 {
    let mu = m as f64 * U;
    div_up(mu, 1.0 - mu)
}

/// `out = a b` (or `a a` for `b = None`, the square) for column-major N x N
/// matrices with finite bounds, when their entries keep one sign (and, for
/// the square, the diagonal does); `false`, with `out` untouched, otherwise.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise loops are what vectorizes
pub(crate) fn mul_into<const N: usize>(
    a: &[Interval],
    b: Option<&[Interval]>,
    out: &mut [Interval],
) -> bool {
    const { assert!(matches!(N, 10 | 12 | 16 | 18), "a size without tiles") };
    let mut pa = Parts::<N>::ZERO;
    if !parts_into(a, &mut pa) {
        return false;
    }
    // Set only for a product, not a square (each set of parts is 4 N^2 floats).
    let mut own;
    let pb = match b {
        Some(b) => {
            own = Parts::<N>::ZERO;
            if !parts_into(b, &mut own) {
                return false;
            }
            &own
        }
        None => {
            let diagonal = (0..N).map(|i| pa.mid[i][i]);
            let positive = diagonal.clone().all(|m| m >= 0.0);
            if !positive && !diagonal.clone().all(|m| m <= 0.0) {
                return false;
            }
            &pa
        }
    };
    let eta = f64::from_bits(1);
    // q1 = fl(fl(rb + fl(c |mb|)) (1 + 8u)) >= rb + γ |mb| - η/2, and q2 likewise,
    // for c = γ_{N+1} (1 + 4u): the product c |mb| is at least γ |mb| unless
    // it underflows.
    let c = mul_up(gamma(N + 1), 1.0 + 4.0 * U);
    let mut q = [[[0.0; N]; N]; 2];
    for j in 0..N {
        for l in 0..N {
            q[0][j][l] = (pb.rad[j][l] + c * pb.abs[j][l]) * INFLATE;
            q[1][j][l] = (pb.abs[j][l] + c * pb.rad[j][l]) * INFLATE;
        }
    }
    // The rows' largest |ma_il| or ra_il, for the underflows of c |mb| and c rb.
    let mut row_max = [0.0_f64; N];
    for l in 0..N {
        for i in 0..N {
            row_max[i] = larger(row_max[i], larger(pa.abs[l][i], pa.rad[l][i]));
        }
    }
    // R = fl(fl(S scale) + tail_i) >= S / (1 - γ_2N) + 2Nη σ + 2Nη + Nη row_max_i,
    // with tail_i = fl(fl(2Nη row_max_i) + base), base = (8N + 4) η (exact).
    let scale = mul_up(div_up(1.0, sub_down(1.0, gamma(2 * N))), INFLATE);
    let row_eta = (2 * N) as f64 * eta; // exact: a multiple of the least subnormal
    let base = (8 * N + 4) as f64 * eta;
    let tail: Lanes<N> = std::array::from_fn(|i| row_eta * row_max[i] + base);
    let out = &mut out[..N * N];
    let mut finite = true;
    let mut finish = |j: usize, i0: usize, mid: &[f64], rad: &[f64]| {
        for (i, (m, s)) in mid.iter().zip(rad).enumerate() {
            let r = s * scale + tail[i0 + i];
            // fl(M -+ R') lies outside M -+ R (crate::midrad, step 5).
            let wide = (m.abs() * (4.0 * U) + r) * INFLATE;
            finite &= m.abs() + r < f64::INFINITY;
            out[i0 + i + j * N] = Interval::from_bounds(m - wide, m + wide);
        }
    };
    macro_rules! tiles {
        ($j:expr; $($w:literal @ $i0:literal),*) => {{
            $(
                let (m, r) = tile::<N, $w, $i0>(&pa, pb, &q, $j);
                finish($j, $i0, &m, &r);
            )*
        }};
    }
    for j in 0..N {
        // Tiles of at most 8 rows (two vectors of four) at fixed offsets.
        match N {
            10 => tiles!(j; 8 @ 0, 2 @ 8),
            12 => tiles!(j; 8 @ 0, 4 @ 8),
            16 => tiles!(j; 8 @ 0, 8 @ 8),
            18 => tiles!(j; 8 @ 0, 8 @ 8, 2 @ 16),
            _ => unreachable!("the size is checked at compile time"),
        }
    }
    if !finite {
        // An overflow, or a NaN from one: those entries are [-inf, +inf].
        for j in 0..N {
            for i in 0..N {
                let o = &mut out[i + j * N];
                if !(o.lo().is_finite() && o.hi().is_finite()) {
                    *o = Interval::ENTIRE;
                }
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::tests::{exact_mul, q};
    use num_rational::BigRational;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// A column-major N x N matrix whose entries keep one sign, with a
    /// positive diagonal, at the given scale.
    fn one_sign<const N: usize>(rng: &mut StdRng, scale: f64) -> Vec<Interval> {
        (0..N * N)
            .map(|k| {
                let mut m = (rng.random::<f64>() - 0.5) * scale;
                if k % (N + 1) == 0 {
                    m = m.abs() + 0.5 * scale;
                }
                let r = m.abs() * rng.random::<f64>() * 0.6;
                Interval::new(m - r, m + r).unwrap()
            })
            .collect()
    }

    /// Against exact rationals, and within a few rounding units of the lanes,
    /// the kernel it stands in for.
    fn check<const N: usize>(seed: u64) {
        let mut rng = StdRng::seed_from_u64(seed);
        for scale in [1.0, 1e-3, 1e-160, 1e-300, 2f64.powi(250)] {
            let a = one_sign::<N>(&mut rng, scale);
            let b = one_sign::<N>(&mut rng, scale);
            for square in [false, true] {
                let other = if square { None } else { Some(&b[..]) };
                let mut out = vec![Interval::ZERO; N * N];
                assert!(mul_into::<N>(&a, other, &mut out));
                let mut lanes = vec![Interval::ZERO; N * N];
                match other {
                    None => crate::lanes::square_into::<N>(&a, &mut lanes),
                    Some(b) => crate::lanes::mul_into::<N>(&a, b, &mut lanes),
                }
                let b = other.unwrap_or(&a);
                for j in 0..N {
                    for i in 0..N {
                        let (mut lo, mut hi) = (q(0.0), q(0.0));
                        let mut terms = 0.0;
                        for l in 0..N {
                            let (x, y) = (a[i + l * N], b[l + j * N]);
                            let (plo, phi): (BigRational, BigRational) = exact_mul(x, y);
                            lo += plo;
                            hi += phi;
                            terms += x.mag() * y.mag();
                        }
                        let o = out[i + j * N];
                        assert!(
                            q(o.lo()) <= lo && hi <= q(o.hi()),
                            "N={N} scale={scale:e} square={square} ({i}, {j}): {o:?} misses"
                        );
                        let t = lanes[i + j * N];
                        // The rounding terms above, at most (N + 1) u A for the
                        // centre, 4 u A for the bounds, 2 u A for the balls and
                        // (2N + 9) u A for the radius sum's scale.
                        let slack = (3 * N + 20) as f64 * U * terms + 1e-300;
                        assert!(
                            o.lo() >= t.lo() - slack && o.hi() <= t.hi() + slack,
                            "N={N} ({i}, {j}): {o:?} against the lanes' {t:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn products_enclose_the_exact_ones_and_match_the_lanes() {
        check::<10>(1);
        check::<12>(2);
        check::<16>(3);
        check::<18>(4);
    }

    #[test]
    fn entries_of_both_signs_and_mixed_diagonals_are_declined() {
        let mut rng = StdRng::seed_from_u64(9);
        let mut a = one_sign::<10>(&mut rng, 1.0);
        let mut out = vec![Interval::ZERO; 100];
        a[3] = Interval::new(-0.1, 0.2).unwrap();
        assert!(!mul_into::<10>(&a, None, &mut out));
        assert!(out.iter().all(|v| *v == Interval::ZERO));
        a[3] = Interval::new(0.1, 0.2).unwrap();
        a[11] = Interval::new(-2.0, -1.5).unwrap(); // the diagonal's second entry
        assert!(!mul_into::<10>(&a, None, &mut out));
        // A product has no diagonal condition.
        let b = a.clone();
        assert!(mul_into::<10>(&a, Some(&b), &mut out));
    }
}
