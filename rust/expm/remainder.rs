//! The rigorous truncation remainder of the exponential series.
//!
//! For every matrix `M` with `||M||_inf <= n` and `n < K + 2`,
//! `||exp(M) - sum_{k<=K} M^k/k!||_inf <= n^(K+1) / ((K+1)! (1 - n/(K+2)))`,
//! because the tail is dominated by a geometric series of ratio `n/(K+2)`
//! (the bound of the paper's eq. 2, from Goldsztejn & Neumaier 2014).

use crate::round;

/// An upper bound of `n^(K+1) / ((K+1)! (1 - n/(K+2)))`, evaluated with
/// upward rounding throughout, or `None` when `n >= K + 2` (the series bound
/// does not apply) or the bound is not finite.
///
/// ```
/// use ivexpm::expm::remainder_bound;
/// let r = remainder_bound(0.5, 10).unwrap();
/// assert!(r > 0.5f64.powi(11) / 39916800.0 && r < 1e-10);
/// assert!(remainder_bound(12.0, 10).is_none());
/// ```
// Inlined so that the FMA-compiled kernels use the hardware FMA in its steps.
#[inline(always)]
pub fn remainder_bound(n: f64, order: usize) -> Option<f64> {
    if n.is_nan() || n < 0.0 || !n.is_finite() {
        return None;
    }
    let k2 = (order + 2) as f64;
    let ratio = round::div_up(n, k2);
    if ratio.is_nan() || ratio >= 1.0 {
        return None;
    }
    // n^(K+1)/(K+1)! as a product of n/j, which neither overflows early nor underflows early.
    let mut r = 1.0;
    for j in 1..=order + 1 {
        r = round::mul_up(r, round::div_up(n, j as f64));
        if r == 0.0 {
            return Some(0.0);
        }
    }
    let r = round::div_up(r, round::sub_down(1.0, ratio));
    r.is_finite().then_some(r)
}

/// The same bound in plain floating point, only for choosing parameters.
#[inline(always)]
pub(crate) fn remainder_estimate(n: f64, order: usize) -> f64 {
    let k2 = (order + 2) as f64;
    if n >= k2 {
        return f64::INFINITY;
    }
    let mut r = 1.0;
    for j in 1..=order + 1 {
        r *= n / j as f64;
    }
    r / (1.0 - n / k2)
}
