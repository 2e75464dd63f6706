//! Closed real intervals with `f64` bounds and tightest (IEEE 1788) arithmetic.
//!
//! An [`Interval`] is a nonempty closed set `[lo, hi]` of reals with
//! `lo <= hi`, `lo < +inf` and `hi > -inf`; unbounded ends are allowed.
//! Every operation returns an enclosure of the exact range, and its bounds
//! are the exact range's bounds rounded outward to the nearest floats, so the
//! result is the tightest interval of floats that contains it.
//! The empty set is not represented: operations whose exact result is empty
//! (`sqrt([-2, -1])`, `x / [0, 0]`, a disjoint intersection) return
//! [`Error::Empty`].

use crate::error::Error;
use crate::round;
use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

/// A nonempty closed interval `[lo, hi]` of the extended reals' finite part.
#[derive(Clone, Copy, PartialEq)]
pub struct Interval {
    lo: f64,
    hi: f64,
}

impl fmt::Debug for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{:e}, {:e}]", self.lo, self.hi)
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}, {}]", self.lo, self.hi)
    }
}

impl Default for Interval {
    fn default() -> Self {
        Interval::ZERO
    }
}

impl Interval {
    /// `[0, 0]`.
    pub const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };
    /// `[1, 1]`.
    pub const ONE: Interval = Interval { lo: 1.0, hi: 1.0 };
    /// The whole real line `[-inf, +inf]`.
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// The interval `[lo, hi]`.
    ///
    /// Fails with [`Error::NaN`] if a bound is NaN, and with
    /// [`Error::InvalidBounds`] if `lo > hi`, `lo = +inf` or `hi = -inf`.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let x = Interval::new(1.0, 2.0).unwrap();
    /// assert_eq!((x.lo(), x.hi()), (1.0, 2.0));
    /// assert!(Interval::new(2.0, 1.0).is_err());
    /// assert!(Interval::new(f64::NAN, 1.0).is_err());
    /// ```
    pub fn new(lo: f64, hi: f64) -> Result<Interval, Error> {
        Self::checked(lo, hi, "interval")
    }

    /// Like [`Interval::new`], with `what` naming the value in the error.
    pub fn checked(lo: f64, hi: f64, what: &str) -> Result<Interval, Error> {
        Self::checked_with(lo, hi, || what.to_string())
    }

    /// Like [`Interval::checked`], building the name only for an error, so
    /// that validating many entries formats nothing when they are valid.
    #[inline]
    pub fn checked_with(
        lo: f64,
        hi: f64,
        what: impl FnOnce() -> String,
    ) -> Result<Interval, Error> {
        if lo <= hi && lo < f64::INFINITY && hi > f64::NEG_INFINITY {
            return Ok(Interval { lo, hi }); // false for NaN bounds
        }
        let what = what();
        if lo.is_nan() {
            Err(Error::NaN {
                what: format!("{what}.lo"),
            })
        } else if hi.is_nan() {
            Err(Error::NaN {
                what: format!("{what}.hi"),
            })
        } else {
            Err(Error::InvalidBounds { what, lo, hi })
        }
    }

    /// The point interval `[x, x]`; fails for NaN and infinite `x`.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// assert_eq!(Interval::point(0.5).unwrap().wid(), 0.0);
    /// ```
    pub fn point(x: f64) -> Result<Interval, Error> {
        Self::new(x, x)
    }

    /// Builds an interval from bounds the caller has already validated
    /// (used by kernels whose bounds come from other intervals).
    #[inline]
    pub(crate) const fn from_bounds(lo: f64, hi: f64) -> Interval {
        Interval { lo, hi }
    }

    /// The lower bound.
    #[inline]
    pub fn lo(self) -> f64 {
        self.lo
    }

    /// The upper bound.
    #[inline]
    pub fn hi(self) -> f64 {
        self.hi
    }

    /// Whether both bounds are finite.
    #[inline]
    pub fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// A float inside the interval near its centre (IEEE 1788 `mid`):
    /// 0 for the entire line, `±f64::MAX` for half-lines.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// assert_eq!(Interval::new(1.0, 3.0).unwrap().mid(), 2.0);
    /// assert_eq!(Interval::ENTIRE.mid(), 0.0);
    /// ```
    pub fn mid(self) -> f64 {
        match (self.lo.is_finite(), self.hi.is_finite()) {
            (true, true) => {
                let m = 0.5 * self.lo + 0.5 * self.hi;
                m.clamp(self.lo, self.hi)
            }
            (false, false) => 0.0,
            (false, true) => -f64::MAX,
            (true, false) => f64::MAX,
        }
    }

    /// An upper bound of the largest distance from [`mid`](Self::mid) to a bound.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// assert_eq!(Interval::new(1.0, 3.0).unwrap().rad(), 1.0);
    /// ```
    pub fn rad(self) -> f64 {
        let m = self.mid();
        round::sub_up(self.hi, m).max(round::sub_up(m, self.lo))
    }

    /// The width `hi - lo`, rounded up.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// assert_eq!(Interval::new(-1.0, 3.0).unwrap().wid(), 4.0);
    /// ```
    #[inline]
    pub fn wid(self) -> f64 {
        round::sub_up(self.hi, self.lo)
    }

    /// The magnitude `max |x|` over the interval.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// assert_eq!(Interval::new(-5.0, 3.0).unwrap().mag(), 5.0);
    /// ```
    #[inline]
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// The smallest interval containing both.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let h = Interval::new(0.0, 1.0).unwrap().hull(Interval::new(3.0, 4.0).unwrap());
    /// assert_eq!((h.lo(), h.hi()), (0.0, 4.0));
    /// ```
    #[inline]
    pub fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// The common part, or [`Error::Empty`] if the two are disjoint.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let a = Interval::new(0.0, 2.0).unwrap();
    /// let b = Interval::new(1.0, 3.0).unwrap();
    /// assert_eq!(a.intersection(b).unwrap(), Interval::new(1.0, 2.0).unwrap());
    /// assert!(a.intersection(Interval::point(5.0).unwrap()).is_err());
    /// ```
    pub fn intersection(self, other: Interval) -> Result<Interval, Error> {
        let lo = self.lo.max(other.lo);
        let hi = self.hi.min(other.hi);
        if lo > hi {
            Err(Error::Empty { op: "intersection" })
        } else {
            Ok(Interval { lo, hi })
        }
    }

    /// Whether the real `x` lies in the interval (false for NaN).
    ///
    /// ```
    /// use ivexpm::Interval;
    /// assert!(Interval::new(0.0, 1.0).unwrap().contains(1.0));
    /// ```
    #[inline]
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// Whether `self` is a subset of `other`.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let a = Interval::new(1.0, 2.0).unwrap();
    /// assert!(a.subset(Interval::ENTIRE));
    /// ```
    #[inline]
    pub fn subset(self, other: Interval) -> bool {
        other.lo <= self.lo && self.hi <= other.hi
    }

    /// The range of `x^2`, tighter than `x * x` when `x` contains 0.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let x = Interval::new(-2.0, 1.0).unwrap();
    /// assert_eq!(x.sqr(), Interval::new(0.0, 4.0).unwrap());
    /// ```
    pub fn sqr(self) -> Interval {
        let (a, b) = (self.lo, self.hi);
        if a >= 0.0 {
            Interval {
                lo: round::mul_down(a, a),
                hi: round::mul_up(b, b),
            }
        } else if b <= 0.0 {
            Interval {
                lo: round::mul_down(b, b),
                hi: round::mul_up(a, a),
            }
        } else {
            Interval {
                lo: 0.0,
                hi: round::mul_up(a, a).max(round::mul_up(b, b)),
            }
        }
    }

    /// The range of `sqrt` over the non-negative part; [`Error::Empty`] if there is none.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let r = Interval::new(-1.0, 4.0).unwrap().sqrt().unwrap();
    /// assert_eq!(r, Interval::new(0.0, 2.0).unwrap());
    /// ```
    pub fn sqrt(self) -> Result<Interval, Error> {
        if self.hi < 0.0 {
            return Err(Error::Empty { op: "sqrt" });
        }
        Ok(Interval {
            lo: round::sqrt_down(self.lo.max(0.0)),
            hi: round::sqrt_up(self.hi),
        })
    }

    /// The range of `|x|`.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// assert_eq!(Interval::new(-3.0, 1.0).unwrap().abs(), Interval::new(0.0, 3.0).unwrap());
    /// ```
    pub fn abs(self) -> Interval {
        if self.lo >= 0.0 {
            self.pos()
        } else if self.hi <= 0.0 {
            -self
        } else {
            Interval {
                lo: 0.0,
                hi: (-self.lo).max(self.hi),
            }
        }
    }

    /// The interval itself, with a `-0` bound normalised to `+0` (IEEE 1788 `pos`).
    #[inline]
    pub fn pos(self) -> Interval {
        Interval {
            lo: self.lo + 0.0,
            hi: self.hi + 0.0,
        }
    }

    /// `1 / x`, as [`Interval::checked_div`] with numerator `[1, 1]`.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let r = Interval::new(2.0, 4.0).unwrap().recip().unwrap();
    /// assert_eq!(r, Interval::new(0.25, 0.5).unwrap());
    /// ```
    pub fn recip(self) -> Result<Interval, Error> {
        Interval::ONE.checked_div(self)
    }

    /// The quotient range `{x / y : x in self, y in rhs, y != 0}`, closed, as IEEE 1788
    /// defines it: `[1, 2] / [0, 1] = [1, +inf]`, `[1, 2] / [-1, 1]` is entire,
    /// and `x / [0, 0]` is empty ([`Error::Empty`]).
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let one_two = Interval::new(1.0, 2.0).unwrap();
    /// let q = one_two.checked_div(Interval::new(0.0, 1.0).unwrap()).unwrap();
    /// assert_eq!((q.lo(), q.hi()), (1.0, f64::INFINITY));
    /// assert_eq!(one_two.checked_div(Interval::new(-1.0, 1.0).unwrap()).unwrap(), Interval::ENTIRE);
    /// ```
    pub fn checked_div(self, rhs: Interval) -> Result<Interval, Error> {
        let (a1, a2) = (self.lo, self.hi);
        let (b1, b2) = (rhs.lo, rhs.hi);
        if b1 == 0.0 && b2 == 0.0 {
            return Err(Error::Empty { op: "division" });
        }
        let (lo, hi) = if b1 > 0.0 {
            if a1 >= 0.0 {
                (round::div_down(a1, b2), round::div_up(a2, b1))
            } else if a2 <= 0.0 {
                (round::div_down(a1, b1), round::div_up(a2, b2))
            } else {
                (round::div_down(a1, b1), round::div_up(a2, b1))
            }
        } else if b2 < 0.0 {
            if a1 >= 0.0 {
                (round::div_down(a2, b2), round::div_up(a1, b1))
            } else if a2 <= 0.0 {
                (round::div_down(a2, b1), round::div_up(a1, b2))
            } else {
                (round::div_down(a2, b2), round::div_up(a1, b2))
            }
        } else if a1 == 0.0 && a2 == 0.0 {
            (0.0, 0.0)
        } else if a2 < 0.0 {
            if b1 == 0.0 {
                (f64::NEG_INFINITY, round::div_up(a2, b2))
            } else if b2 == 0.0 {
                (round::div_down(a2, b1), f64::INFINITY)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        } else if a1 > 0.0 {
            if b1 == 0.0 {
                (round::div_down(a1, b2), f64::INFINITY)
            } else if b2 == 0.0 {
                (f64::NEG_INFINITY, round::div_up(a1, b1))
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        } else if (b1 < 0.0 && b2 > 0.0) || (a1 < 0.0 && a2 > 0.0) {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else if a1 == 0.0 {
            // a = [0, a2] with a2 > 0: the quotient keeps the sign of the divisor.
            if b1 == 0.0 {
                (0.0, f64::INFINITY)
            } else {
                (f64::NEG_INFINITY, 0.0)
            }
        } else if b1 == 0.0 {
            // a = [a1, 0] with a1 < 0.
            (f64::NEG_INFINITY, 0.0)
        } else {
            (0.0, f64::INFINITY)
        };
        Ok(Interval {
            lo: lo + 0.0,
            hi: hi + 0.0,
        })
    }

    /// `self * c` for a finite float `c`, as the product with `[c, c]`.
    ///
    /// ```
    /// use ivexpm::Interval;
    /// let x = Interval::new(1.0, 2.0).unwrap();
    /// assert_eq!(x.scale(-2.0), Interval::new(-4.0, -2.0).unwrap());
    /// ```
    #[inline(always)]
    pub fn scale(self, c: f64) -> Interval {
        if c >= 0.0 {
            Interval {
                lo: round::mul_down(self.lo, c),
                hi: round::mul_up(self.hi, c),
            }
        } else {
            Interval {
                lo: round::mul_down(self.hi, c),
                hi: round::mul_up(self.lo, c),
            }
        }
    }

    /// `self / c` for a finite nonzero float `c`.
    #[inline(always)]
    pub fn div_scalar(self, c: f64) -> Interval {
        debug_assert!(c != 0.0 && c.is_finite());
        if c > 0.0 {
            Interval {
                lo: round::div_down(self.lo, c),
                hi: round::div_up(self.hi, c),
            }
        } else {
            Interval {
                lo: round::div_down(self.hi, c),
                hi: round::div_up(self.lo, c),
            }
        }
    }
}

impl Neg for Interval {
    type Output = Interval;
    #[inline]
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Add for Interval {
    type Output = Interval;
    #[inline(always)]
    fn add(self, rhs: Interval) -> Interval {
        Interval {
            lo: round::add_down(self.lo, rhs.lo),
            hi: round::add_up(self.hi, rhs.hi),
        }
    }
}

impl Sub for Interval {
    type Output = Interval;
    #[inline(always)]
    fn sub(self, rhs: Interval) -> Interval {
        Interval {
            lo: round::sub_down(self.lo, rhs.hi),
            hi: round::sub_up(self.hi, rhs.lo),
        }
    }
}

impl Mul for Interval {
    type Output = Interval;
    /// The product range, with the IEEE 1788 convention `[0, 0] * entire = [0, 0]`.
    #[inline(always)]
    fn mul(self, rhs: Interval) -> Interval {
        use round::{mul_down as d, mul_up as u};
        let (a1, a2) = (self.lo, self.hi);
        let (b1, b2) = (rhs.lo, rhs.hi);
        let (lo, hi) = if a1 >= 0.0 {
            if b1 >= 0.0 {
                (d(a1, b1), u(a2, b2))
            } else if b2 <= 0.0 {
                (d(a2, b1), u(a1, b2))
            } else {
                (d(a2, b1), u(a2, b2))
            }
        } else if a2 <= 0.0 {
            if b1 >= 0.0 {
                (d(a1, b2), u(a2, b1))
            } else if b2 <= 0.0 {
                (d(a2, b2), u(a1, b1))
            } else {
                (d(a1, b2), u(a1, b1))
            }
        } else if b1 >= 0.0 {
            (d(a1, b2), u(a2, b2))
        } else if b2 <= 0.0 {
            (d(a2, b1), u(a1, b1))
        } else {
            (d(a1, b2).min(d(a2, b1)), u(a1, b1).max(u(a2, b2)))
        };
        Interval { lo, hi }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi).unwrap()
    }

    #[test]
    fn zero_times_entire_is_zero() {
        assert_eq!(Interval::ZERO * Interval::ENTIRE, Interval::ZERO);
    }

    #[test]
    fn division_by_intervals_containing_zero() {
        assert_eq!(
            iv(1.0, 2.0).checked_div(iv(0.0, 1.0)).unwrap(),
            iv(1.0, f64::INFINITY)
        );
        assert_eq!(
            iv(1.0, 2.0).checked_div(iv(-1.0, 1.0)).unwrap(),
            Interval::ENTIRE
        );
        assert!(iv(1.0, 2.0).checked_div(Interval::ZERO).is_err());
    }

    #[test]
    fn constructors_reject_bad_bounds() {
        assert!(Interval::new(f64::INFINITY, f64::INFINITY).is_err());
        assert!(Interval::new(f64::NEG_INFINITY, f64::NEG_INFINITY).is_err());
        assert!(Interval::point(f64::NAN).is_err());
    }
}
