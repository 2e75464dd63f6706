//! exp(M(p) t) as a Taylor model: the Taylor series in model arithmetic after
//! scaling by 2^-s, its truncation remainder, and s squarings.

use super::model::{up, Model, Space};
use crate::round::exp2i;

/// The series order of a full exponential.
pub const ORDER: usize = 12;

/// A model of exp(M(p) t) from one of M(p), or None where the scaling cannot
/// be made exact or the norm is not finite.
pub fn expm(space: &Space, x: &Model, t: f64, order: usize) -> Option<Model> {
    let norm = space.norm(x) * t.abs();
    if !norm.is_finite() || order == 0 {
        return None;
    }
    let mut s = 0i32;
    while norm * exp2i(-s) > 0.5 {
        s += 1;
    }
    // exp(Y)^(2^s) = exp(M t) needs Y = M t 2^-s exactly.
    let a = t * exp2i(-s);
    if a * exp2i(s) != t {
        return None;
    }
    let mut y = x.clone();
    space.scale(&mut y, a, true);
    // Horner: H = I + Y / K, then H = I + Y H / k for k = K - 1, ..., 1.
    let mut h = y.clone();
    space.scale(&mut h, 1.0 / order as f64, order.is_power_of_two());
    space.plus_identity(&mut h);
    for k in (1..order).rev() {
        h = space.mul(&y, &h);
        space.scale(&mut h, 1.0 / k as f64, k.is_power_of_two());
        space.plus_identity(&mut h);
    }
    // ||exp(Y) - sum_{k <= K} Y^k / k!|| <= ny^(K+1) / ((K+1)! (1 - ny / (K+2)))
    // for ny = ||Y|| < K + 2, which bounds every entry too. A few dozen
    // roundings of positive numbers: the factor (1 + 2^-30) covers them.
    let ny = space.norm(&y);
    let k1 = (order + 1) as f64;
    if ny.is_nan() || ny >= k1 + 1.0 {
        return None;
    }
    let mut rho = 1.0;
    for i in 1..=order + 1 {
        rho *= ny / i as f64;
    }
    // (An underflow of rho is covered by the absolute term of `up`.)
    rho = rho / (1.0 - ny / (k1 + 1.0)) * (1.0 + exp2i(-30));
    h.rem.iter_mut().for_each(|e| *e = up(*e + rho));
    for _ in 0..s {
        h = space.mul(&h, &h);
    }
    Some(h)
}
