//! Rectangular complex intervals: `re + i im` with interval parts.
//!
//! Each operation encloses the exact result for every pair of complex
//! numbers in its operands, because it is the textbook formula evaluated in
//! interval arithmetic (each real operation enclosing its exact result). A
//! product of rectangles is a rectangle around a rotated rectangle, so it
//! overestimates a little; that is the price of staying rectangular.

use crate::error::Error;
use crate::interval::Interval;
use nalgebra::Complex;
use std::ops::{Add, Mul, Neg, Sub};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CInterval {
    pub re: Interval,
    pub im: Interval,
}

impl CInterval {
    pub const ZERO: CInterval = CInterval {
        re: Interval::ZERO,
        im: Interval::ZERO,
    };
    pub const ONE: CInterval = CInterval {
        re: Interval::ONE,
        im: Interval::ZERO,
    };

    pub fn new(re: Interval, im: Interval) -> CInterval {
        CInterval { re, im }
    }

    /// The thin interval of a complex float, or `None` for a non-finite part.
    pub fn point(z: Complex<f64>) -> Option<CInterval> {
        Some(CInterval {
            re: Interval::point(z.re).ok()?,
            im: Interval::point(z.im).ok()?,
        })
    }

    /// A real interval.
    pub fn real(x: Interval) -> CInterval {
        CInterval {
            re: x,
            im: Interval::ZERO,
        }
    }

    pub fn mid(self) -> Complex<f64> {
        Complex::new(self.re.mid(), self.im.mid())
    }

    /// An upper bound of `|z|` over the rectangle.
    pub fn mag(self) -> f64 {
        (self.re.sqr() + self.im.sqr()).hi().sqrt().next_up()
    }

    pub fn is_bounded(self) -> bool {
        self.re.is_bounded() && self.im.is_bounded()
    }

    /// Whether `self` lies in the interior of `other` (both parts strictly).
    pub fn inside(self, other: CInterval) -> bool {
        let strictly = |a: Interval, b: Interval| b.lo() < a.lo() && a.hi() < b.hi();
        strictly(self.re, other.re) && strictly(self.im, other.im)
    }

    pub fn conj(self) -> CInterval {
        CInterval {
            re: self.re,
            im: -self.im,
        }
    }

    pub fn hull(self, o: CInterval) -> CInterval {
        CInterval {
            re: self.re.hull(o.re),
            im: self.im.hull(o.im),
        }
    }

    /// `self / o`, as `self conj(o) / |o|^2`; an error where `o` may be 0.
    pub fn checked_div(self, o: CInterval) -> Result<CInterval, Error> {
        let norm = o.re.sqr() + o.im.sqr();
        if norm.lo() <= 0.0 {
            return Err(Error::Empty {
                op: "complex division by an interval that holds 0",
            });
        }
        let num = self * o.conj();
        Ok(CInterval {
            re: num.re.checked_div(norm)?,
            im: num.im.checked_div(norm)?,
        })
    }

    /// `self * x` for a real interval `x`.
    pub fn scale(self, x: Interval) -> CInterval {
        CInterval {
            re: self.re * x,
            im: self.im * x,
        }
    }
}

impl Add for CInterval {
    type Output = CInterval;
    fn add(self, o: CInterval) -> CInterval {
        CInterval {
            re: self.re + o.re,
            im: self.im + o.im,
        }
    }
}

impl Sub for CInterval {
    type Output = CInterval;
    fn sub(self, o: CInterval) -> CInterval {
        CInterval {
            re: self.re - o.re,
            im: self.im - o.im,
        }
    }
}

impl Neg for CInterval {
    type Output = CInterval;
    fn neg(self) -> CInterval {
        CInterval {
            re: -self.re,
            im: -self.im,
        }
    }
}

impl Mul for CInterval {
    type Output = CInterval;
    fn mul(self, o: CInterval) -> CInterval {
        CInterval {
            re: self.re * o.re - self.im * o.im,
            im: self.re * o.im + self.im * o.re,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: (f64, f64), im: (f64, f64)) -> CInterval {
        CInterval::new(
            Interval::new(re.0, re.1).unwrap(),
            Interval::new(im.0, im.1).unwrap(),
        )
    }

    #[test]
    fn products_and_quotients_contain_those_of_members() {
        let a = c((1.0, 2.0), (-1.0, 0.5));
        let b = c((0.5, 1.5), (2.0, 3.0));
        let (p, q) = (a * b, a.checked_div(b).unwrap());
        for x in [
            Complex::new(1.0, -1.0),
            Complex::new(2.0, 0.5),
            Complex::new(1.5, 0.0),
        ] {
            for y in [
                Complex::new(0.5, 2.0),
                Complex::new(1.5, 3.0),
                Complex::new(1.0, 2.5),
            ] {
                let (xp, xq) = (x * y, x / y);
                assert!(p.re.contains(xp.re) && p.im.contains(xp.im), "{x} * {y}");
                assert!(q.re.contains(xq.re) && q.im.contains(xq.im), "{x} / {y}");
            }
        }
        assert!(a.checked_div(c((-1.0, 1.0), (0.0, 0.0))).is_err());
        assert!(c((0.0, 0.0), (0.0, 0.0)).inside(c((-1.0, 1.0), (-1.0, 1.0))));
        assert!(!c((0.0, 1.0), (0.0, 0.0)).inside(c((-1.0, 1.0), (-1.0, 1.0))));
        assert!(c((3.0, 3.0), (4.0, 4.0)).mag() >= 5.0);
    }
}
