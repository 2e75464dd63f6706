//! The Horner form of the truncated series (paper §4.2, eq. 3):
//! `I + X (I + X/2 (I + X/3 ( ... (I + X/K))))`. It uses `X` once per
//! level, so it widens less than [`taylor`](super::taylor).

use super::taylor::identity;
use crate::interval::Interval;
use crate::matrix::mul_into_outward;
use crate::policy::{Outward, Policy};

cpu_dispatched! { "fma",
/// Encloses `sum_{k=0}^{K} M^k / k!` for every `M` in `x` (column-major, n x n).
/// The innermost level, `I + X/K`, needs no product.
pub(crate) fn horner_sum(x: &[Interval], n: usize, order: usize) -> Vec<Interval> {
    // X / 1 is X: no rounding.
    let divided = |k: usize, out: &mut [Interval]| {
        for (d, s) in out.iter_mut().zip(x) {
            *d = if k == 1 {
                *s
            } else {
                Outward::div_positive(*s, k as f64)
            };
        }
    };
    let plus_identity = |m: &mut [Interval]| {
        for i in 0..n {
            m[i + i * n] = Outward::add(m[i + i * n], Interval::ONE);
        }
    };
    if order == 0 {
        return identity(n);
    }
    let mut h = vec![Interval::ZERO; n * n];
    divided(order, &mut h);
    plus_identity(&mut h);
    let mut xk = vec![Interval::ZERO; n * n];
    let mut prod = vec![Interval::ZERO; n * n];
    for k in (1..order).rev() {
        if crate::interrupt::requested() {
            break; // the caller returns Error::Interrupted
        }
        divided(k, &mut xk);
        mul_into_outward(&xk, &h, &mut prod, n);
        plus_identity(&mut prod);
        std::mem::swap(&mut h, &mut prod);
    }
    h
}
}
