//! Rigorous `exp`, `sin` and `cos` of narrow intervals, about thirty times
//! faster than the general ones of [`crate::expm::modal`], which the
//! modal-exponent bounds call millions of times.
//!
//! Each reduces its argument as the general ones do (`x = k ln 2 + r`, `y =
//! k pi/2 + r`, the constants in two parts), evaluates the Taylor polynomial
//! at the reduced interval's midpoint in floating point, and widens the value
//! by a bound of its rounding errors: Horner's scheme of degree `N` on floats
//! errs by at most `gamma_2N` times the polynomial of the coefficients'
//! magnitudes at `|r|` (Higham, *Accuracy and Stability of Numerical
//! Algorithms*, §5.1), and each stored coefficient `1/j!` (built by
//! repeated division) by a little over an ulp more. The truncated tail is
//! bounded like the exponential's series tail.
//! The distance to the interval's ends is added by the functions' Lipschitz
//! bounds (1 for `sin` and `cos`; `e^s` for `exp`).

use crate::expm::modal::{exp_interval, half_pi_low, ln2_low, quadrant, reduce, sin_cos};
use crate::interval::Interval;
use crate::round;

/// Above this width the general routines are used.
const NARROW: f64 = 1e-3;

/// `1/j!` for `j = 0..=18`.
const INV_FACT: [f64; 19] = {
    let mut c = [1.0f64; 19];
    let mut j = 1;
    while j < 19 {
        c[j] = c[j - 1] / j as f64;
        j += 1;
    }
    c
};

/// `sum_{j in terms} s_j x^j / j!` at a float `x`, with `s_j = sign(j)`, as
/// a rigorous interval: Horner's value widened by its error bound.
fn series(x: f64, degree: usize, sign: impl Fn(usize) -> f64) -> Interval {
    let (mut v, mut m) = (0.0f64, 0.0f64);
    let ax = x.abs();
    for j in (0..=degree).rev() {
        let c = sign(j) * INV_FACT[j];
        // Separate products and sums (two roundings a step, as the bound
        // counts): a software fma would cost more than the whole series.
        v = v * x + c;
        m = m * ax + c.abs();
    }
    // gamma_2N for the recurrence, about an ulp per stored coefficient (in
    // the +4), and 1 % on the magnitude's own rounding.
    let u = f64::EPSILON * 0.5;
    let err = round::mul_up(round::mul_up((2 * degree + 4) as f64, u), m * 1.01);
    Interval::from_bounds(round::sub_down(v, err), round::add_up(v, err))
}

/// The series tail `2 |r|^(N+1) / (N+1)!` for `|r| <= 1`, rounded up: the
/// float power's relative error, below `(N + 2) u`, is far inside the 1 %
/// added (and the stored `1/j!` may sit an ulp low).
fn tail(r: f64, degree: usize) -> f64 {
    2.02 * INV_FACT[(degree + 1).min(18)] * r.powi(degree as i32 + 1)
}

/// Half the width of `r` about its midpoint, rounded up, and the midpoint.
fn centred(r: Interval) -> (f64, f64) {
    let m = r.mid();
    (m, round::sub_up(r.hi(), m).max(round::sub_up(m, r.lo())))
}

/// An enclosure of `e^x` for every `x` in `x`, or `None` where it may
/// overflow.
pub fn exp(x: Interval) -> Option<Interval> {
    if !x.is_bounded() || x.hi() > 700.0 || x.lo() < -700.0 {
        return exp_interval(x);
    }
    if x.wid() > NARROW {
        // Increasing: its ends' values, each a narrow evaluation.
        let at = |v: f64| exp(Interval::from_bounds(v, v));
        return Some(Interval::from_bounds(at(x.lo())?.lo(), at(x.hi())?.hi()));
    }
    let k = (x.mid() / std::f64::consts::LN_2).round();
    let r = reduce(x, k, std::f64::consts::LN_2, ln2_low());
    let (m, rad) = centred(r);
    let degree = 15;
    let err = tail(r.mag(), degree);
    let v = series(m, degree, |_| 1.0);
    let v = Interval::from_bounds(
        round::sub_down(v.lo(), err).max(0.0),
        round::add_up(v.hi(), err),
    );
    // e^(m + s) = e^m e^s with |s| <= rad <= 1e-3: e^s in [1 - rad, 1 + 1.001 rad].
    let spread = Interval::from_bounds(
        round::sub_down(1.0, rad),
        round::add_up(1.0, round::mul_up(1.001, rad)),
    );
    let v = v * spread;
    let k = k as i32;
    let (k1, k2) = (k / 2, k - k / 2);
    let v = v.scale(round::exp2i(k1)).scale(round::exp2i(k2));
    let v = Interval::from_bounds(v.lo().max(0.0), v.hi());
    v.is_bounded().then_some(v)
}

/// Enclosures of `(sin y, cos y)` for every `y` in `y`, for one interval on
/// its own (`Interval.sin` and `.cos`): the full series where `y` is narrow
/// (1 to 5 float steps wide at a point), and where it is wide the hull of
/// the ends and of the extremes inside, which the series would give as
/// [-1, 1] once `y` reaches past a quadrant.
pub fn sin_cos_interval(y: Interval) -> (Interval, Interval) {
    if y.wid() <= NARROW {
        sin_cos(y)
    } else {
        sin_cos_narrow(y)
    }
}

/// Enclosures of `(sin y, cos y)` for every `y` in `y`.
pub fn sin_cos_narrow(y: Interval) -> (Interval, Interval) {
    if !y.is_bounded() || y.mag() > 1e9 {
        return sin_cos(y);
    }
    if y.wid() > NARROW {
        return sin_cos_wide(y);
    }
    let k = (y.mid() / std::f64::consts::FRAC_PI_2).round();
    let r = reduce(y, k, std::f64::consts::FRAC_PI_2, half_pi_low());
    if r.mag() > 1.0 {
        return sin_cos(y);
    }
    let (m, rad) = centred(r);
    let degree = 18;
    // Both are 1-Lipschitz: the midpoint's value, widened by the tail and
    // by the distance to the ends.
    let err = round::add_up(tail(r.mag(), degree), rad);
    let widen = |v: Interval| {
        Interval::from_bounds(round::sub_down(v.lo(), err), round::add_up(v.hi(), err))
    };
    let sin_r = widen(series(m, degree, |j| match j % 4 {
        1 => 1.0,
        3 => -1.0,
        _ => 0.0,
    }));
    let cos_r = widen(series(m, degree, |j| match j % 4 {
        0 => 1.0,
        2 => -1.0,
        _ => 0.0,
    }));
    quadrant(k, sin_r, cos_r)
}

/// sin and cos of a bounded interval wider than [`NARROW`] (and of
/// magnitude at most 1e9): the hull of their values at the two ends (narrow
/// evaluations), and of every extreme whose point may lie inside (sin is
/// +-1 at pi/2 + j pi, cos at j pi, each point enclosed in intervals; one
/// that may lie inside counts). About a fifth of the general routine's cost.
fn sin_cos_wide(y: Interval) -> (Interval, Interval) {
    let whole = Interval::from_bounds(-1.0, 1.0);
    if y.wid() >= 2.0 * std::f64::consts::PI {
        return (whole, whole);
    }
    let (lo, hi) = (y.lo(), y.hi());
    let (s0, c0) = sin_cos_narrow(Interval::from_bounds(lo, lo));
    let (s1, c1) = sin_cos_narrow(Interval::from_bounds(hi, hi));
    let (mut sin, mut cos) = (s0.hull(s1), c0.hull(c1));
    let half_pi = Interval::from_bounds(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2)
        + half_pi_low();
    // Every multiple of pi/2 in y has an index within one of these floats'.
    let first = (lo / std::f64::consts::FRAC_PI_2).floor() - 1.0;
    let last = (hi / std::f64::consts::FRAC_PI_2).ceil() + 1.0;
    let mut q = first;
    while q <= last {
        // q pi/2 = (q/2) pi: an extreme of cos for even q, of sin for odd q.
        let at = half_pi.scale(q);
        if at.hi() >= lo && at.lo() <= hi {
            let half = q / 2.0;
            let j = half.floor();
            let sign = if j.rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 };
            let one = Interval::from_bounds(sign, sign);
            if q.rem_euclid(2.0) == 0.0 {
                cos = cos.hull(one); // q pi/2 = j pi: cos = (-1)^j
            } else {
                sin = sin.hull(one); // pi/2 + j pi: sin = (-1)^j
            }
        }
        q += 1.0;
    }
    (
        sin.intersection(whole).unwrap_or(whole),
        cos.intersection(whole).unwrap_or(whole),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the general routines (rigorous themselves): every narrow
    /// enclosure overlaps theirs, and holds f64's own value to a few ulps.
    #[test]
    fn narrow_values_agree_with_the_general_ones() {
        let mut x = -40.0f64;
        while x < 40.0 {
            for w in [0.0, 1e-12, 1e-6] {
                let v = Interval::new(x, x + w).unwrap();
                let (a, b) = (exp(v).unwrap(), exp_interval(v).unwrap());
                assert!(
                    a.lo() <= b.hi() && b.lo() <= a.hi(),
                    "exp {v:?}: {a:?} {b:?}"
                );
                assert!(
                    a.wid() <= 1.01 * b.wid() + 1e-13 * b.mag(),
                    "exp {v:?}: {a:?} {b:?}"
                );
                assert!(a.contains(x.exp()) || (a.mid() - x.exp()).abs() < 4e-16 * x.exp());
                let ((s1, c1), (s2, c2)) = (sin_cos_narrow(v), sin_cos(v));
                assert!(
                    s1.lo() <= s2.hi() && s2.lo() <= s1.hi(),
                    "sin {v:?}: {s1:?} {s2:?}"
                );
                assert!(
                    c1.lo() <= c2.hi() && c2.lo() <= c1.hi(),
                    "cos {v:?}: {c1:?} {c2:?}"
                );
                assert!(s1.wid() < 1e-13 + 2.0 * w && c1.wid() < 1e-13 + 2.0 * w);
            }
            x += 0.0137;
        }
    }

    /// Wide arguments: inside the general routine's bounds up to 1e-14 (they
    /// widen by a Lipschitz term, mostly looser), and holding every sampled
    /// point's enclosure, extremes included.
    #[test]
    fn wide_values_hold_the_sampled_ones_within_the_general_ones() {
        let within =
            |a: Interval, b: Interval| a.lo() >= b.lo() - 1e-14 && a.hi() <= b.hi() + 1e-14;
        let mut x = -40.0f64;
        while x < 40.0 {
            for w in [2e-3, 0.1, 1.0, 1.6, 3.2, 6.0, 6.3, 9.0] {
                let v = Interval::new(x, x + w).unwrap();
                let ((s1, c1), (s2, c2)) = (sin_cos_narrow(v), sin_cos(v));
                assert!(within(s1, s2), "sin {v:?}: {s1:?} {s2:?}");
                assert!(within(c1, c2), "cos {v:?}: {c1:?} {c2:?}");
                for k in 0..=64 {
                    let p = x + w * f64::from(k) / 64.0;
                    let (sp, cp) = sin_cos_narrow(Interval::from_bounds(p, p));
                    // The true value lies in both enclosures: they meet.
                    let meet = |a: Interval, b: Interval| a.lo() <= b.hi() && b.lo() <= a.hi();
                    assert!(meet(sp, s1) && meet(cp, c1), "{p} in {v:?}");
                }
            }
            x += 0.0371;
        }
        // pi inside: cos reaches -1; pi/2 and 3 pi/2 inside: sin both ends.
        let (s, c) = sin_cos_narrow(Interval::new(3.0, 3.3).unwrap());
        assert_eq!(c.lo(), -1.0);
        assert!(s.lo() < 0.0 && s.hi() > 0.0 && s.hi() < 0.2);
        let (s, _) = sin_cos_narrow(Interval::new(1.5, 4.8).unwrap());
        assert_eq!((s.lo(), s.hi()), (-1.0, 1.0));
    }
}
