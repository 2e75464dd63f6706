//! The truncated Taylor series `sum_{k<=K} X^k / k!` in interval arithmetic
//! (paper §4.1, eq. 1). Each power is an interval product of the previous
//! one, so every occurrence of `X` widens the result: the scheme is kept as
//! the paper's baseline.

use crate::interval::Interval;
use crate::matrix::mul_into_outward;
use crate::policy::Outward;

cpu_dispatched! { "fma",
/// Encloses `sum_{k=0}^{K} M^k / k!` for every `M` in `x` (column-major, n x n).
pub(crate) fn taylor_sum(x: &[Interval], n: usize, order: usize) -> Vec<Interval> {
    let mut sum = identity(n);
    let mut power = x.to_vec(); // X^k / k!
    let mut next = vec![Interval::ZERO; n * n];
    for k in 1..=order {
        if crate::interrupt::requested() {
            break; // the caller returns Error::Interrupted
        }
        if k > 1 {
            mul_into_outward(&power, x, &mut next, n);
            let kf = k as f64;
            for (p, q) in power.iter_mut().zip(&next) {
                *p = Outward::div_positive(*q, kf);
            }
        }
        for (s, p) in sum.iter_mut().zip(&power) {
            *s = *s + *p;
        }
    }
    sum
}
}

pub(crate) fn identity(n: usize) -> Vec<Interval> {
    let mut v = vec![Interval::ZERO; n * n];
    for i in 0..n {
        v[i + i * n] = Interval::ONE;
    }
    v
}
