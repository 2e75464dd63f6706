//! Each directed rounding is the exact rounding, checked against rational arithmetic.
//!
//! For every operation and operand pair the exact real result `x` is computed
//! with `BigRational`, and the test requires `lo <= x < next_up(lo)` and
//! `prev(hi) < x <= hi`: the bounds are the largest float below and the
//! smallest float above, never one unit further out.

use ivexpm::round;
use ivexpm::Interval;
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{Signed, Zero};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const CASES: u32 = 25_000; // per test; five tests make 10^5 operand pairs, plus the interval tests

fn q(x: f64) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

/// `lo` is the downward rounding of `x`.
fn is_down(lo: f64, x: &BigRational) -> bool {
    if lo == f64::NEG_INFINITY {
        return *x < q(-f64::MAX);
    }
    if !lo.is_finite() || q(lo) > *x {
        return false;
    }
    let next = lo.next_up();
    !next.is_finite() || *x < q(next)
}

/// `hi` is the upward rounding of `x`.
fn is_up(hi: f64, x: &BigRational) -> bool {
    if hi == f64::INFINITY {
        return *x > q(f64::MAX);
    }
    if !hi.is_finite() || q(hi) < *x {
        return false;
    }
    let prev = hi.next_down();
    !prev.is_finite() || *x > q(prev)
}

fn check(
    name: &str,
    a: f64,
    b: f64,
    lo: f64,
    hi: f64,
    x: &BigRational,
) -> Result<(), TestCaseError> {
    prop_assert!(
        is_down(lo, x),
        "{name}({a:e}, {b:e}): lower bound {lo:e} is not the downward rounding"
    );
    prop_assert!(
        is_up(hi, x),
        "{name}({a:e}, {b:e}): upper bound {hi:e} is not the upward rounding"
    );
    Ok(())
}

/// Finite floats: random bit patterns (every exponent, subnormals included),
/// floats near the underflow and overflow thresholds, and special values.
fn operand() -> impl Strategy<Value = f64> {
    let specials = prop::sample::select(vec![
        0.0,
        -0.0,
        1.0,
        -1.0,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        f64::from_bits(1),
        -f64::from_bits(1),
        f64::from_bits(0x000f_ffff_ffff_ffff),
        f64::MAX,
        -f64::MAX,
        f64::EPSILON,
        1.0 + f64::EPSILON,
        1.0 - f64::EPSILON / 2.0,
        0.1,
        3.0,
        2f64.powi(-900),
        2f64.powi(-969),
        2f64.powi(512),
    ]);
    let bits = any::<u64>()
        .prop_map(f64::from_bits)
        .prop_filter("finite", |x| x.is_finite());
    let scaled = (any::<bool>(), 0u64..(1u64 << 52), -1074i32..1024).prop_map(|(neg, m, e)| {
        let mant = f64::from_bits((1023u64 << 52) | m);
        let v = mant * 2f64.powi(e / 2) * 2f64.powi(e - e / 2);
        if neg {
            -v
        } else {
            v
        }
    });
    let moderate = (-1e6f64..1e6f64).prop_map(|x| x);
    prop_oneof![3 => bits, 3 => scaled.prop_filter("finite", |x| x.is_finite()), 2 => moderate, 1 => specials]
}

/// Operand pairs, including near-cancelling ones for sums.
fn pair() -> impl Strategy<Value = (f64, f64)> {
    let near = (operand(), -4i32..4, -3i64..4).prop_map(|(a, k, ulps)| {
        let mut b = -a * 2f64.powi(k);
        for _ in 0..ulps.unsigned_abs() {
            b = if ulps > 0 { b.next_up() } else { b.next_down() };
        }
        (a, if b.is_finite() { b } else { 1.0 })
    });
    prop_oneof![3 => (operand(), operand()), 1 => near]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn add_is_exactly_rounded((a, b) in pair()) {
        let x = q(a) + q(b);
        check("add", a, b, round::add_down(a, b), round::add_up(a, b), &x)?;
        let (lo, hi) = round::add_round(a, b);
        check("add_round", a, b, lo, hi, &x)?;
    }

    #[test]
    fn sub_is_exactly_rounded((a, b) in pair()) {
        let x = q(a) - q(b);
        check("sub", a, b, round::sub_down(a, b), round::sub_up(a, b), &x)?;
    }

    #[test]
    fn mul_is_exactly_rounded((a, b) in pair()) {
        let x = q(a) * q(b);
        check("mul", a, b, round::mul_down(a, b), round::mul_up(a, b), &x)?;
    }

    #[test]
    fn div_is_exactly_rounded((a, b) in pair()) {
        prop_assume!(b != 0.0);
        let x = q(a) / q(b);
        check("div", a, b, round::div_down(a, b), round::div_up(a, b), &x)?;
    }

    #[test]
    fn sqrt_is_exactly_rounded(a in operand()) {
        let a = a.abs();
        let (lo, hi) = round::sqrt_round(a);
        let qa = q(a);
        // lo <= sqrt(a) < next_up(lo), compared through squares.
        prop_assert!(lo >= 0.0 && q(lo) * q(lo) <= qa, "sqrt({a:e}) lower bound {lo:e} too high");
        let n = lo.next_up();
        prop_assert!(q(n) * q(n) > qa, "sqrt({a:e}) lower bound {lo:e} not tight");
        prop_assert!(q(hi) * q(hi) >= qa, "sqrt({a:e}) upper bound {hi:e} too low");
        if hi > 0.0 {
            let p = hi.next_down();
            prop_assert!(p < 0.0 || q(p) * q(p) < qa, "sqrt({a:e}) upper bound {hi:e} not tight");
        }
    }

    /// The interval product is the outward rounding of the exact min and max of the corner products.
    #[test]
    fn interval_mul_is_tight(a in operand(), b in operand(), c in operand(), d in operand()) {
        let x = Interval::new(a.min(b), a.max(b)).unwrap();
        let y = Interval::new(c.min(d), c.max(d)).unwrap();
        let z = x * y;
        let corners = [q(x.lo()) * q(y.lo()), q(x.lo()) * q(y.hi()), q(x.hi()) * q(y.lo()), q(x.hi()) * q(y.hi())];
        let min = corners.iter().min().unwrap().clone();
        let max = corners.iter().max().unwrap().clone();
        prop_assert!(is_down(z.lo(), &min), "{x:?} * {y:?} = {z:?}: lower bound");
        prop_assert!(is_up(z.hi(), &max), "{x:?} * {y:?} = {z:?}: upper bound");
    }

    /// Interval division by an interval without zero, against the exact corner quotients.
    #[test]
    fn interval_div_is_tight(a in operand(), b in operand(), c in operand(), d in operand(), neg in any::<bool>()) {
        let x = Interval::new(a.min(b), a.max(b)).unwrap();
        // A divisor on one side of zero.
        let (c, d) = (c.abs().max(f64::from_bits(1)), d.abs().max(f64::from_bits(1)));
        let y = Interval::new(c.min(d), c.max(d)).unwrap();
        let y = if neg { -y } else { y };
        let z = x.checked_div(y).unwrap();
        let corners = [q(x.lo()) / q(y.lo()), q(x.lo()) / q(y.hi()), q(x.hi()) / q(y.lo()), q(x.hi()) / q(y.hi())];
        let min = corners.iter().min().unwrap().clone();
        let max = corners.iter().max().unwrap().clone();
        prop_assert!(is_down(z.lo(), &min), "{x:?} / {y:?} = {z:?}: lower bound");
        prop_assert!(is_up(z.hi(), &max), "{x:?} / {y:?} = {z:?}: upper bound");
    }

    /// sqr against the exact range of x^2.
    #[test]
    fn interval_sqr_is_tight(a in operand(), b in operand()) {
        let x = Interval::new(a.min(b), a.max(b)).unwrap();
        let z = x.sqr();
        let (l, h) = (q(x.lo()), q(x.hi()));
        let max = if l.abs() > h.abs() { &l * &l } else { &h * &h };
        let min = if x.contains(0.0) { BigRational::zero() } else if l.is_positive() { &l * &l } else { &h * &h };
        prop_assert!(is_down(z.lo(), &min), "sqr {x:?} = {z:?}");
        prop_assert!(is_up(z.hi(), &max), "sqr {x:?} = {z:?}");
    }
}

#[test]
fn rational_helpers_are_sound() {
    let third = BigRational::new(BigInt::from(1), BigInt::from(3));
    let (lo, hi) = round::div_round(1.0, 3.0);
    assert!(is_down(lo, &third) && is_up(hi, &third));
    assert!(!is_down(hi, &third));
}
