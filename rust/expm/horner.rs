//! The Horner form of the truncated series (paper §4.2, eq. 3):
//! `I + X (I + X/2 (I + X/3 ( ... (I + X/K))))`. It uses `X` once per
//! level, so it widens less than [`taylor`](super::taylor).

use super::taylor::identity;
use crate::interval::Interval;
use crate::matrix::mul_into_outward;
use crate::policy::Outward;

cpu_dispatched! { "fma",
/// Encloses `sum_{k=0}^{K} M^k / k!` for every `M` in `x` (column-major, n x n).
pub(crate) fn horner_sum(x: &[Interval], n: usize, order: usize) -> Vec<Interval> {
    let mut h = identity(n);
    let mut xk = vec![Interval::ZERO; n * n];
    let mut prod = vec![Interval::ZERO; n * n];
    for k in (1..=order).rev() {
        let kf = k as f64;
        for (d, s) in xk.iter_mut().zip(x) {
            *d = Outward::div_positive(*s, kf);
        }
        mul_into_outward(&xk, &h, &mut prod, n);
        for i in 0..n {
            prod[i + i * n] = prod[i + i * n] + Interval::ONE;
        }
        std::mem::swap(&mut h, &mut prod);
    }
    h
}
}
