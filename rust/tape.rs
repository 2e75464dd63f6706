//! Expression tapes: a parameter family's formulas as data.
//!
//! A [`Tape`] is a straight-line program over `d` parameters: each slot is a
//! constant, a parameter, or one operation on earlier slots, and some slots
//! are the outputs (a matrix's entries, row by row). The Python layer records
//! one by running the user's function once on tracer objects; the core then
//! evaluates it wherever a family needs values, with no Python in the loop:
//!
//! - in floating point at points ([`Tape::floats`]), only to rank points;
//! - in interval arithmetic over boxes or thin points ([`Tape::intervals`]):
//!   each slot encloses its formula's range over the box, since every
//!   operation encloses its exact result for all operands in its inputs;
//! - on first-order duals ([`Tape::gradients`]) and on hyper-duals
//!   ([`Tape::hyperduals`]), which carry enclosures of the partial
//!   derivatives over the box by the sum, product, quotient and chain rules,
//!   each in interval arithmetic.
//!
//! Operations are `+ - * /`, negation, squares, integer powers and square
//! roots. A square root must have a nonnegative argument on the whole box (the
//! formula is not defined elsewhere), and a division by `[0, 0]` is an error;
//! a divisor that merely contains zero gives unbounded enclosures, which the
//! caller reports.

use crate::error::Error;
use crate::hyperdual::HyperDual;
use crate::interval::Interval;
use crate::round;
use rayon::prelude::*;

/// One slot of a tape: operands are indices of earlier slots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    Const(Interval),
    Param(usize),
    Add(usize, usize),
    Sub(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
    Neg(usize),
    Sqr(usize),
    Powi(usize, i32),
    Sqrt(usize),
}

/// The largest |n| of an integer power: beyond it every base other than
/// 0 and +-1 under- or overflows anyway.
pub const MAX_POWER: i32 = 1 << 16;

/// A straight-line program in `params` parameters with some slots as outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct Tape {
    params: usize,
    ops: Vec<Op>,
    outputs: Vec<usize>,
}

impl Tape {
    /// Checks that every operand names an earlier slot, every parameter index
    /// is below `params`, and every output names a slot.
    pub fn new(params: usize, ops: Vec<Op>, outputs: Vec<usize>) -> Result<Tape, Error> {
        let bad = |what: String| Error::Shape { what };
        for (k, op) in ops.iter().enumerate() {
            let earlier = |a: usize| a < k;
            let ok = match *op {
                Op::Const(_) => true,
                Op::Param(j) => j < params,
                Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => {
                    earlier(a) && earlier(b)
                }
                Op::Neg(a) | Op::Sqr(a) | Op::Sqrt(a) => earlier(a),
                Op::Powi(a, n) => earlier(a) && n.unsigned_abs() <= MAX_POWER.unsigned_abs(),
            };
            if !ok {
                return Err(bad(format!(
                    "tape slot {k} ({op:?}) refers to a later slot, a parameter beyond {params}, or a power beyond {MAX_POWER}"
                )));
            }
        }
        if let Some(&o) = outputs.iter().find(|&&o| o >= ops.len()) {
            return Err(bad(format!(
                "tape output {o} is not one of its {} slots",
                ops.len()
            )));
        }
        Ok(Tape {
            params,
            ops,
            outputs,
        })
    }

    /// The number of parameters.
    pub fn params(&self) -> usize {
        self.params
    }

    /// The number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// The number of slots.
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    /// Whether the tape has no slot (then it has no output either).
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    fn run<T: Number>(&self, vars: &[T], d: usize) -> Result<Vec<T>, Error> {
        let mut slots: Vec<T> = Vec::with_capacity(self.ops.len());
        for op in &self.ops {
            let v = match *op {
                Op::Const(c) => T::constant(c, d),
                Op::Param(j) => vars[j].clone(),
                Op::Add(a, b) => slots[a].add(&slots[b]),
                Op::Sub(a, b) => slots[a].sub(&slots[b]),
                Op::Mul(a, b) => slots[a].mul(&slots[b]),
                Op::Div(a, b) => slots[a].div(&slots[b])?,
                Op::Neg(a) => slots[a].neg(),
                Op::Sqr(a) => slots[a].sqr(),
                Op::Powi(a, n) => slots[a].powi(n)?,
                Op::Sqrt(a) => slots[a].sqrt()?,
            };
            slots.push(v);
        }
        Ok(self.outputs.iter().map(|&o| slots[o].clone()).collect())
    }

    fn check_args(&self, len: usize, count: usize, what: &str) -> Result<usize, Error> {
        if count.checked_mul(self.params) != Some(len) {
            return Err(Error::Shape {
                what: format!(
                    "{what}: {len} values do not form {count} points of {} parameters",
                    self.params
                ),
            });
        }
        Ok(count)
    }

    /// The outputs in floating point at each of the `count` points (row-major,
    /// `count x d`): `count x outputs` values, not rigorous.
    pub fn floats(&self, points: &[f64], count: usize) -> Result<Vec<f64>, Error> {
        let count = self.check_args(points.len(), count, "floats")?;
        self.batch(count, |k| {
            let vars: Vec<f64> = points[k * self.params..][..self.params].to_vec();
            self.run(&vars, self.params)
        })
    }

    /// Enclosures of the outputs' ranges over each of `count` boxes
    /// (row-major, `count x d` intervals; thin ones for points):
    /// `count x outputs` intervals.
    pub fn intervals(&self, boxes: &[Interval], count: usize) -> Result<Vec<Interval>, Error> {
        let count = self.check_args(boxes.len(), count, "intervals")?;
        self.batch(count, |k| {
            self.run(&boxes[k * self.params..][..self.params], self.params)
        })
    }

    /// Enclosures of the outputs and of their gradients over each of `count`
    /// boxes: `(count x outputs values, count x outputs x d partials)`.
    pub fn gradients(
        &self,
        boxes: &[Interval],
        count: usize,
    ) -> Result<(Vec<Interval>, Vec<Interval>), Error> {
        let d = self.params;
        let count = self.check_args(boxes.len(), count, "gradients")?;
        let duals = self.batch(count, |k| {
            let vars: Vec<Dual> = boxes[k * d..][..d]
                .iter()
                .enumerate()
                .map(|(j, &x)| Dual::variable(x, j, d))
                .collect();
            self.run(&vars, d)
        })?;
        let values = duals.iter().map(|x| x.value).collect();
        let grads = duals.iter().flat_map(|x| x.grad.iter().copied()).collect();
        Ok((values, grads))
    }

    /// Enclosures of the outputs' ranges over one box, tightened by
    /// monotonicity: where an output's partial derivative along `p_j` has a
    /// fixed sign over the whole box, its minimum and maximum lie on the
    /// faces `p_j = lo_j` and `p_j = hi_j`. So each output's lower bound is
    /// evaluated with every such parameter at its minimising end (the others
    /// stay intervals), its upper bound at the other ends, and the result is
    /// intersected with the plain enclosure. A parameter that occurs several
    /// times then no longer widens the bound.
    pub fn monotone(&self, domain: &[Interval]) -> Result<Vec<Interval>, Error> {
        let d = self.params;
        let (values, grads) = self.gradients(domain, 1)?;
        let m = self.outputs.len();
        let ends = |o: usize, low: bool| -> Vec<Interval> {
            (0..d)
                .map(|j| {
                    let (x, g) = (domain[j], grads[o * d + j]);
                    let rising = g.lo() >= 0.0;
                    if !(rising || g.hi() <= 0.0) {
                        return x;
                    }
                    let at = if rising == low { x.lo() } else { x.hi() };
                    Interval::new(at, at).unwrap_or(x)
                })
                .collect()
        };
        (0..m)
            .map(|o| {
                // A face on which some slot cannot be evaluated (a slot this
                // output does not use may divide by zero there) keeps the plain
                // bound, which holds anyway.
                let v = values[o];
                let lo = self.run(&ends(o, true), d).map_or(v.lo(), |x| x[o].lo());
                let hi = self.run(&ends(o, false), d).map_or(v.hi(), |x| x[o].hi());
                Interval::new(lo.max(v.lo()), hi.min(v.hi()))
            })
            .collect()
    }

    /// The outputs as hyper-duals over one box: values, gradients and Hessians.
    pub fn hyperduals(&self, domain: &[Interval]) -> Result<Vec<HyperDual>, Error> {
        let d = self.params;
        if domain.len() != d {
            return Err(Error::Shape {
                what: format!("hyperduals: {} intervals for {d} parameters", domain.len()),
            });
        }
        let vars = domain
            .iter()
            .enumerate()
            .map(|(j, &x)| HyperDual::variable(x, j, d))
            .collect::<Result<Vec<_>, _>>()?;
        self.run(&vars, d)
    }

    /// `count` evaluations, each giving this tape's outputs, concatenated in
    /// order; on the core's pool when the work is large.
    fn batch<T: Send>(
        &self,
        count: usize,
        one: impl Fn(usize) -> Result<Vec<T>, Error> + Sync + Send,
    ) -> Result<Vec<T>, Error> {
        let parallel = count.saturating_mul(self.ops.len()) >= PARALLEL_SLOTS;
        let parts: Vec<Vec<T>> = if parallel {
            (0..count)
                .into_par_iter()
                .map(one)
                .collect::<Result<_, _>>()?
        } else {
            (0..count).map(one).collect::<Result<_, _>>()?
        };
        Ok(parts.into_iter().flatten().collect())
    }
}

/// Slots evaluated (points times tape length) above which a batch runs in
/// parallel: about a tenth of a millisecond of interval work.
pub const PARALLEL_SLOTS: usize = 1 << 14;

/// What a tape computes on: the operations, each enclosing its exact result
/// (except on floats, which only rank points).
trait Number: Clone + Send {
    fn constant(c: Interval, d: usize) -> Self;
    fn add(&self, o: &Self) -> Self;
    fn sub(&self, o: &Self) -> Self;
    fn mul(&self, o: &Self) -> Self;
    fn div(&self, o: &Self) -> Result<Self, Error>;
    fn neg(&self) -> Self;
    fn sqr(&self) -> Self;
    fn powi(&self, n: i32) -> Result<Self, Error>;
    fn sqrt(&self) -> Result<Self, Error>;
}

impl Number for f64 {
    fn constant(c: Interval, _: usize) -> f64 {
        c.mid()
    }
    fn add(&self, o: &f64) -> f64 {
        self + o
    }
    fn sub(&self, o: &f64) -> f64 {
        self - o
    }
    fn mul(&self, o: &f64) -> f64 {
        self * o
    }
    fn div(&self, o: &f64) -> Result<f64, Error> {
        Ok(self / o)
    }
    fn neg(&self) -> f64 {
        -self
    }
    fn sqr(&self) -> f64 {
        self * self
    }
    fn powi(&self, n: i32) -> Result<f64, Error> {
        Ok(f64::powi(*self, n))
    }
    fn sqrt(&self) -> Result<f64, Error> {
        Ok(f64::sqrt(*self))
    }
}

/// The square root of an interval that is nonnegative throughout: the
/// formula is not defined where its argument is negative.
fn sqrt_interval(x: Interval) -> Result<Interval, Error> {
    if x.lo() < 0.0 || x.lo().is_nan() {
        return Err(Error::InvalidParameter {
            name: "sqrt",
            message: format!(
                "sqrt of [{}, {}]: its argument must be nonnegative on the whole box",
                x.lo(),
                x.hi()
            ),
        });
    }
    x.sqrt()
}

/// `x^n` for `n >= 0` and `x >= 0`, rounded down (`up = false`) or up:
/// products of nonnegative floats rounded one way bound the exact power.
fn pow_nonneg(x: f64, n: u32, up: bool) -> f64 {
    let mul = |a: f64, b: f64| {
        if up {
            round::mul_up(a, b)
        } else {
            round::mul_down(a, b)
        }
    };
    let (mut acc, mut base, mut e) = (1.0, x, n);
    while e > 0 {
        if e & 1 == 1 {
            acc = mul(acc, base);
        }
        e >>= 1;
        if e > 0 {
            base = mul(base, base);
        }
    }
    acc
}

/// The range of `x^n`, tight: odd powers are increasing, even ones are
/// decreasing then increasing with their minimum at 0.
fn powi_interval(x: Interval, n: i32) -> Result<Interval, Error> {
    if n < 0 {
        let p = powi_interval(x, -n)?;
        return Interval::point(1.0)?.checked_div(p);
    }
    let m = n as u32;
    if m == 0 {
        return Interval::point(1.0);
    }
    let (a, b) = (x.lo(), x.hi());
    let signed = |v: f64, up: bool| {
        if v >= 0.0 {
            pow_nonneg(v, m, up)
        } else {
            -pow_nonneg(-v, m, !up)
        }
    };
    let (lo, hi) = if m % 2 == 1 {
        (signed(a, false), signed(b, true))
    } else if a >= 0.0 {
        (pow_nonneg(a, m, false), pow_nonneg(b, m, true))
    } else if b <= 0.0 {
        (pow_nonneg(-b, m, false), pow_nonneg(-a, m, true))
    } else {
        (0.0, pow_nonneg(a.abs().max(b), m, true))
    };
    Interval::new(lo, hi)
}

impl Number for Interval {
    fn constant(c: Interval, _: usize) -> Interval {
        c
    }
    fn add(&self, o: &Interval) -> Interval {
        *self + *o
    }
    fn sub(&self, o: &Interval) -> Interval {
        *self - *o
    }
    fn mul(&self, o: &Interval) -> Interval {
        *self * *o
    }
    fn div(&self, o: &Interval) -> Result<Interval, Error> {
        self.checked_div(*o)
    }
    fn neg(&self) -> Interval {
        -*self
    }
    fn sqr(&self) -> Interval {
        Interval::sqr(*self)
    }
    fn powi(&self, n: i32) -> Result<Interval, Error> {
        powi_interval(*self, n)
    }
    fn sqrt(&self) -> Result<Interval, Error> {
        sqrt_interval(*self)
    }
}

/// An interval value with interval first partial derivatives (forward mode).
#[derive(Clone, Debug, PartialEq)]
pub struct Dual {
    pub value: Interval,
    pub grad: Vec<Interval>,
}

impl Dual {
    fn variable(x: Interval, j: usize, d: usize) -> Dual {
        let mut grad = vec![Interval::default(); d];
        grad[j] = Interval::ONE;
        Dual { value: x, grad }
    }

    /// The chain rule through a scalar function with value `value` and
    /// derivative `slope` at this dual's value.
    fn chain(&self, value: Interval, slope: Interval) -> Dual {
        Dual {
            value,
            grad: self.grad.iter().map(|&g| g * slope).collect(),
        }
    }
}

impl Number for Dual {
    fn constant(c: Interval, d: usize) -> Dual {
        Dual {
            value: c,
            grad: vec![Interval::default(); d],
        }
    }
    fn add(&self, o: &Dual) -> Dual {
        Dual {
            value: self.value + o.value,
            grad: self
                .grad
                .iter()
                .zip(&o.grad)
                .map(|(&a, &b)| a + b)
                .collect(),
        }
    }
    fn sub(&self, o: &Dual) -> Dual {
        Dual {
            value: self.value - o.value,
            grad: self
                .grad
                .iter()
                .zip(&o.grad)
                .map(|(&a, &b)| a - b)
                .collect(),
        }
    }
    fn mul(&self, o: &Dual) -> Dual {
        let (u, v) = (self.value, o.value);
        Dual {
            value: u * v,
            grad: self
                .grad
                .iter()
                .zip(&o.grad)
                .map(|(&a, &b)| a * v + u * b)
                .collect(),
        }
    }
    fn div(&self, o: &Dual) -> Result<Dual, Error> {
        // d(u / v) = (du - q dv) / v, with q enclosing u / v.
        let q = self.value.checked_div(o.value)?;
        let grad = self
            .grad
            .iter()
            .zip(&o.grad)
            .map(|(&a, &b)| (a - q * b).checked_div(o.value))
            .collect::<Result<_, _>>()?;
        Ok(Dual { value: q, grad })
    }
    fn neg(&self) -> Dual {
        Dual {
            value: -self.value,
            grad: self.grad.iter().map(|&g| -g).collect(),
        }
    }
    fn sqr(&self) -> Dual {
        self.chain(self.value.sqr(), self.value.scale(2.0))
    }
    fn powi(&self, n: i32) -> Result<Dual, Error> {
        if n == 0 {
            return Ok(Dual::constant(Interval::ONE, self.grad.len()));
        }
        let slope = powi_interval(self.value, n - 1)?.scale(n as f64);
        Ok(self.chain(powi_interval(self.value, n)?, slope))
    }
    fn sqrt(&self) -> Result<Dual, Error> {
        // (sqrt u)' = u' / (2 sqrt u): unbounded where u reaches 0.
        let s = sqrt_interval(self.value)?;
        let slope = Interval::ONE.checked_div(s.scale(2.0))?;
        Ok(self.chain(s, slope))
    }
}

impl Number for HyperDual {
    fn constant(c: Interval, d: usize) -> HyperDual {
        HyperDual::constant(c, d)
    }
    fn add(&self, o: &HyperDual) -> HyperDual {
        HyperDual::add(self, o).expect("a tape's hyper-duals share their dimension")
    }
    fn sub(&self, o: &HyperDual) -> HyperDual {
        HyperDual::sub(self, o).expect("a tape's hyper-duals share their dimension")
    }
    fn mul(&self, o: &HyperDual) -> HyperDual {
        HyperDual::mul(self, o).expect("a tape's hyper-duals share their dimension")
    }
    fn div(&self, o: &HyperDual) -> Result<HyperDual, Error> {
        HyperDual::div(self, o)
    }
    fn neg(&self) -> HyperDual {
        HyperDual::neg(self)
    }
    fn sqr(&self) -> HyperDual {
        let two_x = self.value.scale(2.0);
        self.chain(self.value.sqr(), two_x, Interval::ONE.scale(2.0))
    }
    fn powi(&self, n: i32) -> Result<HyperDual, Error> {
        if n == 0 {
            return Ok(HyperDual::constant(Interval::ONE, self.dims()));
        }
        let x = self.value;
        let slope = powi_interval(x, n - 1)?.scale(n as f64);
        let curve = if n == 1 {
            Interval::default()
        } else {
            powi_interval(x, n - 2)?
                .scale(n as f64)
                .scale((n - 1) as f64)
        };
        Ok(self.chain(powi_interval(x, n)?, slope, curve))
    }
    fn sqrt(&self) -> Result<HyperDual, Error> {
        // s = sqrt u: s' = u' / (2 s) and s'' = u'' / (2 s) - u' u'^T / (4 s^3).
        let s = sqrt_interval(self.value)?;
        let half_inv = Interval::ONE.checked_div(s.scale(2.0))?;
        let curve = -(half_inv * half_inv * half_inv).scale(2.0);
        Ok(self.chain(s, half_inv, curve))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi).unwrap()
    }

    /// f(k, m) = [-k / m, (k - 1)^3, sqrt(k m), 1 / m^2] as a tape.
    fn tape() -> Tape {
        use Op::*;
        let ops = vec![
            Param(0),             // 0: k
            Param(1),             // 1: m
            Div(0, 1),            // 2: k / m
            Neg(2),               // 3
            Const(Interval::ONE), // 4
            Sub(0, 4),            // 5: k - 1
            Powi(5, 3),           // 6
            Mul(0, 1),            // 7
            Sqrt(7),              // 8
            Powi(1, -2),          // 9
        ];
        Tape::new(2, ops, vec![3, 6, 8, 9]).unwrap()
    }

    #[test]
    fn malformed_tapes_are_refused() {
        use Op::*;
        assert!(Tape::new(1, vec![Add(0, 1), Param(0)], vec![]).is_err());
        assert!(Tape::new(1, vec![Param(1)], vec![]).is_err());
        assert!(Tape::new(1, vec![Param(0)], vec![1]).is_err());
        assert!(Tape::new(1, vec![Param(0), Powi(0, MAX_POWER + 1)], vec![]).is_err());
        assert!(Tape::new(1, vec![Param(0), Powi(0, i32::MIN)], vec![]).is_err());
        assert!(tape().floats(&[1.0, 2.0, 3.0], 1).is_err());
        let constant = Tape::new(0, vec![Const(Interval::ONE)], vec![0]).unwrap();
        assert_eq!(constant.floats(&[], 3).unwrap(), vec![1.0; 3]);
    }

    #[test]
    fn floats_and_thin_intervals_agree_with_the_formulas() {
        let (k, m) = (3.0, 2.0);
        let f = tape().floats(&[k, m], 1).unwrap();
        assert_eq!(f, vec![-1.5, 8.0, 6f64.sqrt(), 0.25]);
        let i = tape().intervals(&[iv(k, k), iv(m, m)], 1).unwrap();
        for (x, e) in i.iter().zip(&f) {
            assert!(x.contains(*e) && x.wid() <= 1e-15 * e.abs(), "{x:?} {e}");
        }
    }

    #[test]
    fn powers_are_tight_and_outward() {
        let cube = powi_interval(iv(-1.0, 2.0), 3).unwrap();
        assert_eq!((cube.lo(), cube.hi()), (-1.0, 8.0));
        let even = powi_interval(iv(-3.0, 2.0), 4).unwrap();
        assert_eq!((even.lo(), even.hi()), (0.0, 81.0));
        let x = 1.0 + f64::EPSILON;
        let p = powi_interval(iv(x, x), 7).unwrap();
        assert!(p.lo() < p.hi() && p.contains(1.0 + 7.0 * f64::EPSILON));
        assert!(powi_interval(iv(0.0, 0.0), -1).is_err());
        let big = powi_interval(iv(1e200, 1e200), 2).unwrap();
        assert_eq!(big.hi(), f64::INFINITY);
        assert!(big.lo().is_finite() || big.lo() == f64::MAX);
    }

    #[test]
    fn a_negative_square_root_or_a_zero_divisor_is_an_error() {
        // m in [-1, 1]: k m < 0 somewhere.
        assert!(tape().intervals(&[iv(1.0, 2.0), iv(-1.0, 1.0)], 1).is_err());
        use Op::*;
        let t = Tape::new(1, vec![Const(Interval::ONE), Param(0), Div(0, 1)], vec![2]).unwrap();
        assert!(t.intervals(&[iv(0.0, 0.0)], 1).is_err());
        let wide = t.intervals(&[iv(-1.0, 1.0)], 1).unwrap()[0];
        assert!(!wide.is_bounded());
    }

    /// The derivatives of the four outputs at (k, m) in closed form.
    fn exact(k: f64, m: f64) -> [[f64; 6]; 4] {
        let s = (k * m).sqrt();
        [
            [
                -k / m,
                -1.0 / m,
                k / (m * m),
                0.0,
                1.0 / (m * m),
                -2.0 * k / (m * m * m),
            ],
            [
                (k - 1.0).powi(3),
                3.0 * (k - 1.0).powi(2),
                0.0,
                6.0 * (k - 1.0),
                0.0,
                0.0,
            ],
            [
                s,
                m / (2.0 * s),
                k / (2.0 * s),
                -m * m / (4.0 * s.powi(3)),
                1.0 / (2.0 * s) - k * m / (4.0 * s.powi(3)),
                -k * k / (4.0 * s.powi(3)),
            ],
            [
                1.0 / (m * m),
                0.0,
                -2.0 / (m * m * m),
                0.0,
                0.0,
                6.0 / (m * m * m * m),
            ],
        ]
    }

    #[test]
    fn derivatives_over_a_box_contain_those_at_its_points() {
        let domain = [iv(2.5, 3.5), iv(1.5, 2.5)];
        let hd = tape().hyperduals(&domain).unwrap();
        let (vals, grads) = tape().gradients(&domain, 1).unwrap();
        for k in [2.5, 2.9, 3.5] {
            for m in [1.5, 2.2, 2.5] {
                let e = exact(k, m);
                for (o, h) in hd.iter().enumerate() {
                    let got = [
                        h.value, h.grad[0], h.grad[1], h.hess[0], h.hess[1], h.hess[2],
                    ];
                    for (g, x) in got.iter().zip(e[o]) {
                        assert!(g.contains(x), "output {o} at ({k}, {m}): {g:?} misses {x}");
                    }
                    assert!(vals[o].contains(e[o][0]));
                    assert!(grads[2 * o].contains(e[o][1]) && grads[2 * o + 1].contains(e[o][2]));
                }
            }
        }
    }

    #[test]
    fn monotone_bounds_are_the_exact_range_of_a_repeated_parameter() {
        use Op::*;
        // m / (m + k) over m in [1, 2], k in [3, 4]: increasing in m, decreasing
        // in k, so the range is [1 / 5, 2 / 5]; plain intervals give [1/6, 1/2].
        let ops = vec![Param(0), Param(1), Add(0, 1), Div(0, 2)];
        let t = Tape::new(2, ops, vec![3]).unwrap();
        let domain = [iv(1.0, 2.0), iv(3.0, 4.0)];
        let plain = t.intervals(&domain, 1).unwrap()[0];
        let tight = t.monotone(&domain).unwrap()[0];
        assert!(plain.contains(1.0 / 6.0) && plain.contains(0.5));
        assert!(tight.contains(0.2) && tight.contains(0.4));
        assert!(tight.lo() >= 0.2 - 1e-16 && tight.hi() <= 0.4 + 1e-16);
        // An output whose face evaluation fails elsewhere in the tape (0 * (1 / p)
        // at p = 0, a slot of another output) keeps its plain bound.
        let ops = vec![Param(0), Const(Interval::ONE), Div(1, 0), Add(0, 1)];
        let t = Tape::new(1, ops, vec![3, 2]).unwrap();
        let wide = t.monotone(&[iv(0.0, 1.0)]);
        assert!(wide.is_ok(), "{wide:?}");
        assert_eq!(wide.unwrap()[0], iv(1.0, 2.0));
        // A non-monotone output keeps its plain enclosure.
        let t = tape();
        let domain = [iv(2.5, 3.5), iv(1.5, 2.5)];
        for (m, p) in t
            .monotone(&domain)
            .unwrap()
            .iter()
            .zip(t.intervals(&domain, 1).unwrap())
        {
            assert!(p.lo() <= m.lo() && m.hi() <= p.hi());
        }
    }

    #[test]
    fn thin_derivatives_are_a_few_ulps_wide() {
        let (k, m) = (3.0, 2.0);
        let hd = tape().hyperduals(&[iv(k, k), iv(m, m)]).unwrap();
        for (h, e) in hd.iter().zip(exact(k, m)) {
            let got = [
                h.value, h.grad[0], h.grad[1], h.hess[0], h.hess[1], h.hess[2],
            ];
            for (g, x) in got.iter().zip(e) {
                assert!(
                    g.contains(x) && g.wid() <= 1e-14 * (1.0 + x.abs()),
                    "{g:?} vs {x}"
                );
            }
        }
    }

    #[test]
    fn batches_give_each_point_its_own_outputs() {
        let points: Vec<f64> = (0..5000)
            .flat_map(|i| [2.0 + i as f64 * 1e-3, 1.5])
            .collect();
        let f = tape().floats(&points, 5000).unwrap();
        assert_eq!(f.len(), 5000 * 4);
        let one = tape().floats(&points[2 * 4321..2 * 4322], 1).unwrap();
        assert_eq!(&f[4 * 4321..4 * 4322], &one[..]);
        let boxes: Vec<Interval> = points.iter().map(|&x| iv(x, x)).collect();
        let (v, g) = tape().gradients(&boxes, 5000).unwrap();
        assert_eq!((v.len(), g.len()), (5000 * 4, 5000 * 4 * 2));
    }
}
