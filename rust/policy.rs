//! Rounding policies for the matrix kernels.
//!
//! [`Tightest`] rounds every bound exactly (the arithmetic of [`Interval`]);
//! the public matrix products use it. [`Outward`] rounds each operation to
//! nearest and then moves the bound one float outward: still rigorous (the
//! float next to the nearest rounding is always on the far side of the exact
//! value), at most one float wider per operation than [`Tightest`], and free
//! of data-dependent branches, which matters inside the exponential, where
//! the sign case of an interval product is unpredictable. The exponential
//! kernels use it.

use crate::interval::Interval;

/// How a kernel multiplies, squares and accumulates intervals.
pub(crate) trait Policy {
    fn mul(a: Interval, b: Interval) -> Interval;
    fn sqr(a: Interval) -> Interval;
    fn add(a: Interval, b: Interval) -> Interval;
}

/// Exact directed rounding of every bound.
pub(crate) struct Tightest;

impl Policy for Tightest {
    #[inline(always)]
    fn mul(a: Interval, b: Interval) -> Interval {
        a * b
    }
    #[inline(always)]
    fn sqr(a: Interval) -> Interval {
        a.sqr()
    }
    #[inline(always)]
    fn add(a: Interval, b: Interval) -> Interval {
        a + b
    }
}

/// Round to nearest, then one float outward.
pub(crate) struct Outward;

/// The next float above `x`, for any `x` but NaN, without a branch
/// (`f64::next_up` branches on the sign, which is unpredictable here).
#[inline(always)]
pub(crate) fn up(x: f64) -> f64 {
    // Clamping +inf to MAX makes its successor +inf again; adding 0 turns -0
    // into +0, whose successor is the smallest subnormal.
    let x = min(x, f64::MAX) + 0.0;
    let bits = x.to_bits() as i64;
    // Non-negative floats grow with their bit pattern, negative ones shrink.
    f64::from_bits((bits + (1 | (bits >> 63))) as u64)
}

/// The next float below `x`, for any `x` but NaN, without a branch.
#[inline(always)]
pub(crate) fn down(x: f64) -> f64 {
    -up(-x)
}

/// `min` for operands known not to be NaN; compiles to `minsd`, unlike
/// `f64::min`, whose NaN rule costs a compare and a branch.
#[inline(always)]
pub(crate) fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max` for operands known not to be NaN.
#[inline(always)]
pub(crate) fn max(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

impl Policy for Outward {
    /// The hull of the four corner products. Rounding is monotone, so the
    /// minimum of the rounded corners, stepped down, bounds the exact minimum.
    #[inline(always)]
    fn mul(a: Interval, b: Interval) -> Interval {
        let (p1, p2, p3, p4) = (
            a.lo() * b.lo(),
            a.lo() * b.hi(),
            a.hi() * b.lo(),
            a.hi() * b.hi(),
        );
        // One test covers 0 * inf (NaN, defined as 0 by the interval product);
        // it also sends inf - inf here, which is rare and merely slower.
        if ((p1 + p2) + (p3 + p4)).is_nan() {
            return a * b;
        }
        Interval::from_bounds(
            down(min(min(p1, p2), min(p3, p4))),
            up(max(max(p1, p2), max(p3, p4))),
        )
    }

    #[inline(always)]
    fn sqr(a: Interval) -> Interval {
        let (l, h) = (a.lo().abs(), a.hi().abs());
        let straddles = a.lo() < 0.0 && a.hi() > 0.0;
        let (small, big) = (min(l, h), max(l, h));
        let lo = if straddles {
            0.0
        } else {
            max(down(small * small), 0.0)
        };
        Interval::from_bounds(lo, up(big * big))
    }

    #[inline(always)]
    fn add(a: Interval, b: Interval) -> Interval {
        Interval::from_bounds(down(a.lo() + b.lo()), up(a.hi() + b.hi()))
    }
}

impl Outward {
    /// `a / k` for a positive float `k`, rounded outward.
    #[inline(always)]
    pub(crate) fn div_positive(a: Interval, k: f64) -> Interval {
        debug_assert!(k > 0.0);
        Interval::from_bounds(down(a.lo() / k), up(a.hi() / k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_agree_with_std() {
        let tiny = f64::from_bits(1);
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            tiny,
            -tiny,
            f64::MAX,
            -f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-310,
            -3.5,
        ] {
            assert_eq!(up(x).to_bits(), x.next_up().to_bits(), "up({x:e})");
            assert_eq!(down(x).to_bits(), x.next_down().to_bits(), "down({x:e})");
        }
    }

    #[test]
    fn outward_contains_tightest() {
        let vals = [
            -3.0,
            -1.0,
            -0.0,
            0.0,
            0.1,
            1.0,
            7.0,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-320,
        ];
        for &a in &vals {
            for &b in &vals {
                for &c in &vals {
                    for &d in &vals {
                        let (Ok(x), Ok(y)) = (Interval::new(a, b), Interval::new(c, d)) else {
                            continue;
                        };
                        assert!(
                            Tightest::mul(x, y).subset(Outward::mul(x, y)),
                            "{x:?} * {y:?}"
                        );
                        assert!(
                            Tightest::add(x, y).subset(Outward::add(x, y)),
                            "{x:?} + {y:?}"
                        );
                    }
                }
                if let Ok(x) = Interval::new(a, b) {
                    assert!(Tightest::sqr(x).subset(Outward::sqr(x)), "sqr {x:?}");
                }
            }
        }
    }
}
