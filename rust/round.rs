//! Directed rounding without touching the FPU rounding mode.
//!
//! Every function here returns the *correctly rounded* result of one real
//! operation on `f64` operands, rounded downward (`_down`) or upward (`_up`).
//! The hardware keeps rounding to nearest (the Rust compiler assumes it); the
//! sign of the rounding error is recovered with an error-free transformation:
//!
//! * addition: Knuth's TwoSum gives `a + b - RN(a + b)` exactly;
//! * multiplication: `fma(a, b, -p)` gives `a * b - p` exactly;
//! * division: the residual `fma(-q, b, a) = a - q b` has the sign of `a/b - q` times `sign(b)`;
//! * square root: the residual `fma(-s, s, a) = a - s^2` has the sign of `sqrt(a) - s`.
//!
//! When the rounded value is exact the result is that value; otherwise it is
//! the neighbouring float on the requested side. The residuals are exact only
//! away from underflow, so tiny operands are normalised to mantissas in [1, 2)
//! first and the final power-of-two scaling is rounded once (see
//! `round_scaled`). Overflow follows IEEE 754: a finite result beyond
//! `f64::MAX` rounds down to `MAX` and up to `+inf`.
//!
//! Operands must not be NaN. Products treat `0 * inf` as `0`, as the interval
//! product needs for its bounds (IEEE 1788 §10.5.3).

use std::cmp::Ordering;

/// Below this magnitude a product or quotient may lose low bits to underflow,
/// so the error-free residual is no longer exact.
const TINY: f64 = f64::from_bits(((1023 - 900) as u64) << 52); // 2^-900

/// 2^k for -1022 <= k <= 1023, built from its bit pattern.
#[inline]
fn pow2(k: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&k));
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// `x * 2^e` rounded to nearest with a single rounding, for |x| < 8.
fn ldexp_rn(x: f64, e: i32) -> f64 {
    if e > 1030 {
        x * f64::INFINITY
    } else if e > 1000 {
        // x * 2^1000 is exact (|x| < 8); the second product rounds once.
        (x * pow2(1000)) * pow2(e - 1000)
    } else if e >= -1000 {
        x * pow2(e)
    } else if e >= -1100 {
        // x * 2^(e + 200) is a normal number, so exact; the final scaling rounds once.
        (x * pow2(e + 200)) * pow2(-200)
    } else {
        // |x 2^e| < 2^-1097: far below half the smallest subnormal.
        0.0 * x.signum()
    }
}

/// `2^k` for any integer `k`: exact from `2^-1074` to `2^1023`, 0 below, `+inf` above.
///
/// ```
/// assert_eq!(ivexpm::round::exp2i(-3), 0.125);
/// assert_eq!(ivexpm::round::exp2i(-1074), f64::from_bits(1));
/// ```
#[inline]
pub fn exp2i(k: i32) -> f64 {
    ldexp_rn(1.0, k)
}

/// `x * 2^e` for a scaling that is known to be exact (no overflow, no lost bits).
fn ldexp_exact(x: f64, e: i32) -> f64 {
    let mut x = x;
    let mut e = e;
    while e > 1000 {
        x *= pow2(1000);
        e -= 1000;
    }
    while e < -1000 {
        x *= pow2(-1000);
        e += 1000;
    }
    x * pow2(e)
}

/// Splits a finite nonzero `x` into `(m, e)` with `x = m * 2^e` and 1 <= |m| < 2.
fn frexp(x: f64) -> (f64, i32) {
    debug_assert!(x.is_finite() && x != 0.0);
    let (x, bias) = if x.abs() < f64::MIN_POSITIVE {
        (x * pow2(64), -64)
    } else {
        (x, 0)
    };
    let bits = x.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i32 - 1023;
    let m = f64::from_bits((bits & !(0x7ff_u64 << 52)) | (1023_u64 << 52));
    (m, exp + bias)
}

/// Given `y` (with |y| < 8) and the sign `err` of a real δ with |δ| <= ulp(y)/2,
/// returns the downward and upward roundings of `(y + δ) * 2^e`.
///
/// The scaled value `q = RN(y 2^e)` is exact unless it over- or underflows.
/// In the subnormal range we recover `y - q 2^-e` exactly: it is a nonzero
/// multiple of ulp(y), hence larger than |δ|, or zero, in which case δ decides.
fn round_scaled(y: f64, err: Ordering, e: i32) -> (f64, f64) {
    let q = ldexp_rn(y, e);
    if q.is_infinite() {
        return if q > 0.0 {
            (f64::MAX, f64::INFINITY)
        } else {
            (f64::NEG_INFINITY, -f64::MAX)
        };
    }
    let side = if q.abs() > 2.0 * f64::MIN_POSITIVE {
        err
    } else {
        let back = if q == 0.0 { 0.0 } else { ldexp_exact(q, -e) };
        // Sterbenz (or back == 0): the difference is exact.
        let d = y - back;
        if d > 0.0 {
            Ordering::Greater
        } else if d < 0.0 {
            Ordering::Less
        } else {
            err
        }
    };
    split(q, side)
}

/// The two directed roundings of a real that lies on side `side` of the float `q`.
#[inline(always)]
fn split(q: f64, side: Ordering) -> (f64, f64) {
    match side {
        Ordering::Less => (q.next_down(), q),
        Ordering::Equal => (q, q),
        Ordering::Greater => (q, q.next_up()),
    }
}

/// `p` moved one float toward -inf when `down` is set, without a branch.
/// `p` must be finite and nonzero when `down` is set (true on every fast path).
#[inline(always)]
fn step_down_if(p: f64, down: bool) -> f64 {
    let bits = p.to_bits() as i64;
    let step = down as i64;
    // Positive floats step down by decrementing their bits, negative ones by incrementing.
    let sign = bits >> 63; // 0 or -1
    f64::from_bits((bits - step + 2 * (step & sign)) as u64)
}

/// `p` moved one float toward +inf when `up` is set, without a branch.
#[inline(always)]
fn step_up_if(p: f64, up: bool) -> f64 {
    -step_down_if(-p, up)
}

#[inline(always)]
fn sign_of(x: f64) -> Ordering {
    x.partial_cmp(&0.0).unwrap_or(Ordering::Equal)
}

/// The exact error `a + b - s` of `s = RN(a + b)` (Knuth's TwoSum), for finite `s`.
#[inline(always)]
fn two_sum_err(a: f64, b: f64, s: f64) -> f64 {
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    if e.is_finite() {
        e
    } else {
        // An intermediate overflowed: redo it on the halves, which are exact
        // for operands this large, and whose rounded sum is exactly s/2.
        let (ha, hb) = (0.5 * a, 0.5 * b);
        let hs = 0.5 * s;
        let hbb = hs - ha;
        (ha - (hs - hbb)) + (hb - hbb)
    }
}

/// Both directed roundings of `a + b`.
#[inline]
pub fn add_round(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    if s.is_finite() {
        split(s, sign_of(two_sum_err(a, b, s)))
    } else if a.is_infinite() || b.is_infinite() {
        (s, s)
    } else if s > 0.0 {
        (f64::MAX, f64::INFINITY)
    } else {
        (f64::NEG_INFINITY, -f64::MAX)
    }
}

/// `a + b` rounded toward -inf.
#[inline(always)]
pub fn add_down(a: f64, b: f64) -> f64 {
    let s = a + b;
    if s.is_finite() {
        step_down_if(s, two_sum_err(a, b, s) < 0.0)
    } else {
        add_round(a, b).0
    }
}

/// `a + b` rounded toward +inf.
#[inline(always)]
pub fn add_up(a: f64, b: f64) -> f64 {
    let s = a + b;
    if s.is_finite() {
        step_up_if(s, two_sum_err(a, b, s) > 0.0)
    } else {
        add_round(a, b).1
    }
}

/// `a - b` rounded toward -inf.
#[inline(always)]
pub fn sub_down(a: f64, b: f64) -> f64 {
    add_down(a, -b)
}

/// `a - b` rounded toward +inf.
#[inline(always)]
pub fn sub_up(a: f64, b: f64) -> f64 {
    add_up(a, -b)
}

/// Both directed roundings of `a * b`, with `0 * inf = 0`.
pub fn mul_round(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    if p.is_finite() && p.abs() >= TINY {
        return split(p, sign_of(a.mul_add(b, -p)));
    }
    if a == 0.0 || b == 0.0 {
        return (0.0, 0.0);
    }
    if a.is_infinite() || b.is_infinite() {
        return (p, p);
    }
    let (ma, ea) = frexp(a);
    let (mb, eb) = frexp(b);
    let y = ma * mb; // in [1, 4): normal, so the fma error is exact
    round_scaled(y, sign_of(ma.mul_add(mb, -y)), ea + eb)
}

/// `a * b` rounded toward -inf, with `0 * inf = 0`.
#[inline(always)]
pub fn mul_down(a: f64, b: f64) -> f64 {
    let p = a * b;
    if p.is_finite() && p.abs() >= TINY {
        step_down_if(p, a.mul_add(b, -p) < 0.0)
    } else {
        mul_round(a, b).0
    }
}

/// `a * b` rounded toward +inf, with `0 * inf = 0`.
#[inline(always)]
pub fn mul_up(a: f64, b: f64) -> f64 {
    let p = a * b;
    if p.is_finite() && p.abs() >= TINY {
        step_up_if(p, a.mul_add(b, -p) > 0.0)
    } else {
        mul_round(a, b).1
    }
}

/// Both directed roundings of `a / b` for `b != 0`.
#[inline(always)]
pub fn div_round(a: f64, b: f64) -> (f64, f64) {
    debug_assert!(b != 0.0);
    let q = a / b;
    if q.is_finite() && a.abs() >= TINY && q.abs() >= TINY {
        // a - q b is exact here; a/b - q has its sign times sign(b).
        let r = (-q).mul_add(b, a);
        let side = if b > 0.0 { sign_of(r) } else { sign_of(-r) };
        return split(q, side);
    }
    div_round_slow(a, b, q)
}

/// [`div_round`] near underflow and overflow, and for zero or infinite operands.
#[cold]
fn div_round_slow(a: f64, b: f64, q: f64) -> (f64, f64) {
    if a == 0.0 || a.is_infinite() || b.is_infinite() {
        return (q, q); // 0/b, inf/b and a/inf are exact
    }
    let (ma, ea) = frexp(a);
    let (mb, eb) = frexp(b);
    let y = ma / mb; // in (1/2, 2)
    let r = (-y).mul_add(mb, ma);
    let side = if mb > 0.0 { sign_of(r) } else { sign_of(-r) };
    round_scaled(y, side, ea - eb)
}

/// `a / b` rounded toward -inf, for `b != 0`.
#[inline(always)]
pub fn div_down(a: f64, b: f64) -> f64 {
    div_round(a, b).0
}

/// `a / b` rounded toward +inf, for `b != 0`.
#[inline(always)]
pub fn div_up(a: f64, b: f64) -> f64 {
    div_round(a, b).1
}

/// Both directed roundings of `sqrt(a)` for `a >= 0`.
pub fn sqrt_round(a: f64) -> (f64, f64) {
    debug_assert!(a >= 0.0);
    if a == 0.0 || a.is_infinite() {
        return (0.0 + a.sqrt(), a.sqrt());
    }
    if a >= TINY {
        let s = a.sqrt();
        return split(s, sign_of((-s).mul_add(s, a)));
    }
    // Scale by an even power of two so the residual is exact, then scale the
    // root back; the root lands in the normal range, so that scaling is exact.
    let a2 = (a * pow2(550)) * pow2(550);
    let s = a2.sqrt();
    let side = sign_of((-s).mul_add(s, a2));
    let (lo, hi) = split(s, side);
    (lo * pow2(-550), hi * pow2(-550))
}

/// `sqrt(a)` rounded toward -inf, for `a >= 0`.
#[inline]
pub fn sqrt_down(a: f64) -> f64 {
    sqrt_round(a).0
}

/// `sqrt(a)` rounded toward +inf, for `a >= 0`.
#[inline]
pub fn sqrt_up(a: f64) -> f64 {
    sqrt_round(a).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frexp_splits_normals_and_subnormals() {
        assert_eq!(frexp(3.0), (1.5, 1));
        assert_eq!(frexp(-0.75), (-1.5, -1));
        let tiny = f64::from_bits(1); // 2^-1074
        assert_eq!(frexp(tiny), (1.0, -1074));
    }

    #[test]
    fn one_tenth_is_bracketed_by_neighbours() {
        let (lo, hi) = div_round(1.0, 10.0);
        assert_eq!(hi, lo.next_up());
        assert!(lo < 0.1 || hi > 0.1);
    }

    #[test]
    fn overflow_goes_to_max_and_infinity() {
        assert_eq!(add_round(f64::MAX, f64::MAX), (f64::MAX, f64::INFINITY));
        assert_eq!(mul_round(-1e300, 1e300), (f64::NEG_INFINITY, -f64::MAX));
        assert_eq!(div_round(1e300, 1e-300), (f64::MAX, f64::INFINITY));
    }

    #[test]
    fn underflow_keeps_the_sign_of_the_error() {
        let tiny = f64::from_bits(1);
        assert_eq!(mul_round(tiny, 0.5), (0.0, tiny));
        assert_eq!(mul_round(-tiny, 0.5), (-tiny, 0.0));
        assert_eq!(div_round(tiny, 3.0), (0.0, tiny));
    }
}
