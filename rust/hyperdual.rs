//! Hyper-dual intervals: an interval value with interval first and second
//! partial derivatives in d variables.
//!
//! Evaluating a formula written with `+ - * /` on them gives enclosures of
//! the formula's value, gradient and Hessian over a box: each operation
//! applies the sum, product or quotient rule in interval arithmetic, and
//! every operand encloses its true value over the box, which is all the
//! induction needs. The Hessians are symmetric, so only the pairs j <= k are
//! kept, in the order (0, 0), (0, 1), ..., (1, 1), ...

use crate::error::Error;
use crate::interval::Interval;

/// f, its partials df/dp_j and d2f/dp_j dp_k (j <= k) over a box.
#[derive(Clone, Debug, PartialEq)]
pub struct HyperDual {
    pub value: Interval,
    pub grad: Vec<Interval>,
    pub hess: Vec<Interval>,
}

/// Where the pair (j, k), j <= k, sits among the d (d + 1) / 2 pairs.
pub fn pair_index(j: usize, k: usize, d: usize) -> usize {
    let (a, b) = if j <= k { (j, k) } else { (k, j) };
    // Rows 0..a hold d, d - 1, ..., d - a + 1 pairs.
    a * d - a * a.saturating_sub(1) / 2 + (b - a)
}

fn zeros(count: usize) -> Vec<Interval> {
    vec![Interval::default(); count]
}

impl HyperDual {
    /// A constant in d variables: zero derivatives.
    pub fn constant(value: Interval, d: usize) -> HyperDual {
        HyperDual {
            value,
            grad: zeros(d),
            hess: zeros(d * (d + 1) / 2),
        }
    }

    /// The variable p_index of d: derivative 1 along itself.
    pub fn variable(value: Interval, index: usize, d: usize) -> Result<HyperDual, Error> {
        if index >= d {
            return Err(Error::Shape {
                what: format!("hyper-dual variable {index} of {d}"),
            });
        }
        let mut x = HyperDual::constant(value, d);
        x.grad[index] = Interval::point(1.0)?;
        Ok(x)
    }

    /// The number of variables.
    pub fn dims(&self) -> usize {
        self.grad.len()
    }

    fn same_dims(&self, o: &HyperDual) -> Result<(), Error> {
        if self.dims() == o.dims() {
            Ok(())
        } else {
            Err(Error::Shape {
                what: format!(
                    "hyper-duals in {} and {} variables cannot be combined",
                    self.dims(),
                    o.dims()
                ),
            })
        }
    }

    fn map(&self, f: impl Fn(Interval) -> Interval) -> HyperDual {
        HyperDual {
            value: f(self.value),
            grad: self.grad.iter().map(|&g| f(g)).collect(),
            hess: self.hess.iter().map(|&h| f(h)).collect(),
        }
    }

    pub fn add(&self, o: &HyperDual) -> Result<HyperDual, Error> {
        self.same_dims(o)?;
        Ok(HyperDual {
            value: self.value + o.value,
            grad: self
                .grad
                .iter()
                .zip(&o.grad)
                .map(|(&a, &b)| a + b)
                .collect(),
            hess: self
                .hess
                .iter()
                .zip(&o.hess)
                .map(|(&a, &b)| a + b)
                .collect(),
        })
    }

    pub fn neg(&self) -> HyperDual {
        self.map(|x| -x)
    }

    pub fn sub(&self, o: &HyperDual) -> Result<HyperDual, Error> {
        self.add(&o.neg())
    }

    /// f + c for an interval constant c (the derivatives are unchanged).
    pub fn add_interval(&self, c: Interval) -> HyperDual {
        HyperDual {
            value: self.value + c,
            ..self.clone()
        }
    }

    /// f c for an interval constant c.
    pub fn mul_interval(&self, c: Interval) -> HyperDual {
        self.map(|x| x * c)
    }

    /// The product rule: (f g)_j = f_j g + f g_j and
    /// (f g)_jk = f_jk g + f_j g_k + f_k g_j + f g_jk.
    pub fn mul(&self, o: &HyperDual) -> Result<HyperDual, Error> {
        self.same_dims(o)?;
        let d = self.dims();
        let (a, b) = (self, o);
        let grad = (0..d)
            .map(|j| a.grad[j] * b.value + a.value * b.grad[j])
            .collect();
        let mut hess = Vec::with_capacity(a.hess.len());
        for j in 0..d {
            for k in j..d {
                let p = hess.len();
                hess.push(
                    a.hess[p] * b.value
                        + a.grad[j] * b.grad[k]
                        + a.grad[k] * b.grad[j]
                        + a.value * b.hess[p],
                );
            }
        }
        Ok(HyperDual {
            value: a.value * b.value,
            grad,
            hess,
        })
    }

    /// 1 / f: (1/f)_j = -f_j / f^2 and (1/f)_jk = 2 f_j f_k / f^3 - f_jk / f^2.
    /// An error where f's value is [0, 0].
    pub fn recip(&self) -> Result<HyperDual, Error> {
        let d = self.dims();
        let inv = Interval::point(1.0)?.checked_div(self.value)?;
        let inv2 = inv * inv;
        let inv3 = inv2 * inv;
        let two = Interval::point(2.0)?;
        let grad = self.grad.iter().map(|&g| -(g * inv2)).collect();
        let mut hess = Vec::with_capacity(self.hess.len());
        for j in 0..d {
            for k in j..d {
                let p = hess.len();
                hess.push(two * (self.grad[j] * self.grad[k]) * inv3 - self.hess[p] * inv2);
            }
        }
        Ok(HyperDual {
            value: inv,
            grad,
            hess,
        })
    }

    pub fn div(&self, o: &HyperDual) -> Result<HyperDual, Error> {
        self.mul(&o.recip()?)
    }

    /// The chain rule through a scalar function g with g(u) = `value`,
    /// g'(u) = `slope` and g''(u) = `curve` enclosed over this value:
    /// (g o u)_j = g' u_j and (g o u)_jk = g' u_jk + g'' u_j u_k.
    pub(crate) fn chain(&self, value: Interval, slope: Interval, curve: Interval) -> HyperDual {
        let d = self.dims();
        let grad = self.grad.iter().map(|&g| g * slope).collect();
        let mut hess = Vec::with_capacity(self.hess.len());
        for j in 0..d {
            for k in j..d {
                let p = hess.len();
                hess.push(self.hess[p] * slope + curve * (self.grad[j] * self.grad[k]));
            }
        }
        HyperDual { value, grad, hess }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(x: f64) -> Interval {
        Interval::point(x).unwrap()
    }

    #[test]
    fn pairs_are_numbered_in_order() {
        let d = 4;
        let mut p = 0;
        for j in 0..d {
            for k in j..d {
                assert_eq!(pair_index(j, k, d), p);
                assert_eq!(pair_index(k, j, d), p);
                p += 1;
            }
        }
    }

    /// f = x y / (x + 1) at (2, 3): f_x = y / (x + 1)^2 = 1/3, f_y = x / (x + 1)
    /// = 2/3, f_xx = -2 y / (x + 1)^3 = -2/9, f_xy = 1 / (x + 1)^2 = 1/9, f_yy = 0.
    #[test]
    fn a_rational_function_gets_its_derivatives() {
        let x = HyperDual::variable(iv(2.0), 0, 2).unwrap();
        let y = HyperDual::variable(iv(3.0), 1, 2).unwrap();
        let f = x.mul(&y).unwrap().div(&x.add_interval(iv(1.0))).unwrap();
        let expect = [2.0, 1.0 / 3.0, 2.0 / 3.0, -2.0 / 9.0, 1.0 / 9.0, 0.0];
        let got = [
            f.value, f.grad[0], f.grad[1], f.hess[0], f.hess[1], f.hess[2],
        ];
        for (g, e) in got.iter().zip(expect) {
            // Each enclosure holds the value and is a few ulps wide.
            assert!(g.lo() <= e && e <= g.hi(), "{g:?} vs {e}");
            assert!(g.wid() <= 1e-14 * (1.0 + e.abs()), "{g:?}");
        }
    }

    #[test]
    fn mixed_sizes_and_a_zero_divisor_are_errors() {
        let x = HyperDual::variable(iv(1.0), 0, 1).unwrap();
        let y = HyperDual::variable(iv(1.0), 0, 2).unwrap();
        assert!(x.add(&y).is_err() && x.mul(&y).is_err());
        assert!(HyperDual::constant(iv(0.0), 1).recip().is_err());
        assert!(HyperDual::variable(iv(1.0), 2, 2).is_err());
    }
}
