//! Property tests of the core's public entry points (proptest).
//!
//! Every entry point is called on random, often hostile, input: finite and
//! non-finite values, subnormals, sizes 0 to 5, large orders. A call must not
//! panic (each runs under `catch_unwind`), must return `Err` exactly where its
//! documentation says so, and its result must never hold a NaN bound and must
//! contain the exact value, which the tests compute exactly:
//!
//! * single interval operations, matrix sums and products, the exact square,
//!   hyper-duals and Taylor-model face bounds against `BigRational` arithmetic
//!   on exact members of the operands (their bounds, rational points between
//!   them, and reals beyond every float inside unbounded intervals);
//! * exponentials (every method, batches, sensitivities, Taylor models of the
//!   response) against an exact series: the point matrix `X = M t` is an exact
//!   rational (its entries are floats), `exp(X 2^-s)` is summed in fixed-point
//!   balls with 2^-1200 resolution, every rounding and the series' tail
//!   (`||Y||^(K+1) / (K+1)! / (1 - ||Y|| / (K+2))`) going into the radii, and
//!   squared `s` times. With `||X 2^-s|| <= 1/4` the tail is below 2^-200 on the
//!   first pass; an entry that this cannot decide is redone with the tail below
//!   2^-1150, far below every float's spacing. Entries that are exactly zero
//!   (unreachable in the graph of `X`) stay exact.
//!
//! The default case counts keep the whole file to a few seconds in
//! `--release`; `PROPTEST_CASES=N` raises every count to at least N, by hand:
//!
//! ```text
//! PROPTEST_CASES=5000 cargo test --profile ci --test properties
//! ```
//!
//! Lines marked `known: issue 13 item N` keep a strategy inside its documented
//! limits. The bugs these properties found beyond issue 13 have regression
//! tests at the end.

use ivexpm::expm::{remainder_bound, MAX_SQUARINGS};
use ivexpm::hyperdual::{pair_index, HyperDual};
use ivexpm::tape::{Op as TapeOp, Tape};
use ivexpm::taylor::faces::{face_bounds, Faces};
use ivexpm::taylor::quadratic::Refinement;
use ivexpm::taylor::{response, Problem};
use ivexpm::{
    expm, expm_batch, expm_batch_into, expm_sensitivities_into, Error, Interval, IntervalMatrix,
    Method, Options,
};
use nalgebra::{DMatrix, DVector};
use num_bigint::{BigInt, BigUint, Sign};
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use std::panic::{catch_unwind, AssertUnwindSafe};

// ---------------------------------------------------------------------------
// Budgets

/// `default` cases, or PROPTEST_CASES if that is larger.
fn config(default: u32) -> ProptestConfig {
    let asked = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse::<u32>().ok())
        .unwrap_or(0);
    ProptestConfig {
        cases: default.max(asked),
        failure_persistence: None,
        max_shrink_iters: 2048,
        ..ProptestConfig::default()
    }
}

/// Runs `f`, turning a panic into a test failure that names the call.
fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|e| {
        let msg = e
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        TestCaseError::fail(format!("{what} panicked: {msg}"))
    })
}

// ---------------------------------------------------------------------------
// Exact reals

fn q(x: f64) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

fn pow2(k: i32) -> BigRational {
    let two = BigRational::from_integer(BigInt::from(2));
    if k >= 0 {
        num_traits::pow(two, k as usize)
    } else {
        num_traits::pow(two, (-k) as usize).recip()
    }
}

/// A real beyond every float: a member of every interval unbounded on that side.
fn beyond() -> BigRational {
    pow2(1100)
}

/// Exact members of [lo, hi]: the finite bounds, points between them, and reals
/// beyond every float on an unbounded side.
fn members(x: Interval) -> Vec<BigRational> {
    let (lo, hi) = (x.lo(), x.hi());
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => {
            let (a, b) = (q(lo), q(hi));
            let third = &a + (&b - &a) / BigRational::from_integer(3.into());
            let mid = (&a + &b) / BigRational::from_integer(2.into());
            vec![a, b, mid, third]
        }
        (false, true) => {
            let b = q(hi);
            vec![b.clone(), &b - BigRational::one(), &b - beyond()]
        }
        (true, false) => {
            let a = q(lo);
            vec![a.clone(), &a + BigRational::one(), &a + beyond()]
        }
        (false, false) => vec![BigRational::zero(), beyond(), -beyond()],
    }
}

fn encloses(x: Interval, v: &BigRational) -> bool {
    (x.lo() == f64::NEG_INFINITY || q(x.lo()) <= *v) && (x.hi() == f64::INFINITY || *v <= q(x.hi()))
}

/// A valid interval: no NaN, lo <= hi, lo < +inf, hi > -inf.
fn check_valid(x: Interval, what: &str) -> Result<(), TestCaseError> {
    let (lo, hi) = (x.lo(), x.hi());
    prop_assert!(
        !lo.is_nan() && !hi.is_nan() && lo <= hi && lo < f64::INFINITY && hi > f64::NEG_INFINITY,
        "{what}: invalid result {x:?}"
    );
    Ok(())
}

fn check_encloses(x: Interval, vs: &[BigRational], what: &str) -> Result<(), TestCaseError> {
    check_valid(x, what)?;
    for v in vs {
        prop_assert!(
            encloses(x, v),
            "{what} = {x:?} misses {:e}",
            v.to_f64().unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Strategies

const SPECIALS: [f64; 22] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    0.1,
    3.0,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    2.225073858507201e-308, // largest subnormal
    1e-300,
    f64::EPSILON,
    1.0 + f64::EPSILON,
    9007199254740992.0,
    1e300,
    1e308,
    -1e308,
    f64::MAX,
    -f64::MAX,
    8.98846567431158e307, // 2^1023
];

/// Finite floats of every kind: bit patterns, moderate values and special ones.
fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::sample::select(SPECIALS.to_vec()),
        3 => any::<u64>().prop_map(f64::from_bits).prop_filter("finite", |x| x.is_finite()),
        3 => -10.0f64..10.0,
        1 => (-64i32..64).prop_map(f64::from),
    ]
}

fn extended() -> impl Strategy<Value = f64> {
    prop_oneof![9 => finite(), 1 => prop::sample::select(vec![f64::INFINITY, f64::NEG_INFINITY])]
}

/// Any interval, unbounded ones included.
fn interval() -> impl Strategy<Value = Interval> {
    (extended(), extended()).prop_map(|(a, b)| {
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let lo = if lo == f64::INFINITY { f64::MAX } else { lo };
        let hi = if hi == f64::NEG_INFINITY {
            -f64::MAX
        } else {
            hi
        };
        Interval::new(lo, hi).expect("valid by construction")
    })
}

/// Intervals with finite bounds, for the exact-hull oracles.
fn bounded_interval() -> impl Strategy<Value = Interval> {
    (finite(), finite()).prop_map(|(a, b)| Interval::new(a.min(b), a.max(b)).unwrap())
}

// ---------------------------------------------------------------------------
// Interval

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn interval_constructors_refuse_exactly_the_invalid_bounds(
        a in prop_oneof![9 => extended(), 1 => Just(f64::NAN)],
        b in prop_oneof![9 => extended(), 1 => Just(f64::NAN)],
    ) {
        let got = no_panic("Interval::new", || Interval::new(a, b))?;
        let valid = a <= b && a < f64::INFINITY && b > f64::NEG_INFINITY;
        match got {
            Ok(x) => {
                prop_assert!(valid, "[{a}, {b}] accepted");
                prop_assert!(x.lo() == a && x.hi() == b);
            }
            Err(Error::NaN { .. }) => prop_assert!(a.is_nan() || b.is_nan()),
            Err(Error::InvalidBounds { .. }) => prop_assert!(!valid && !a.is_nan() && !b.is_nan()),
            Err(e) => prop_assert!(false, "[{a}, {b}]: unexpected error {e}"),
        }
        let p = no_panic("Interval::point", || Interval::point(a))?;
        prop_assert_eq!(p.is_ok(), a.is_finite());
    }

    #[test]
    fn interval_arithmetic_contains_the_exact_results(x in interval(), y in interval(), c in finite()) {
        let (xs, ys) = (members(x), members(y));
        let each = |f: &dyn Fn(&BigRational, &BigRational) -> BigRational| {
            xs.iter().flat_map(|a| ys.iter().map(move |b| f(a, b))).collect::<Vec<_>>()
        };
        check_encloses(no_panic("add", || x + y)?, &each(&|a, b| a + b), &format!("{x:?} + {y:?}"))?;
        check_encloses(no_panic("sub", || x - y)?, &each(&|a, b| a - b), &format!("{x:?} - {y:?}"))?;
        check_encloses(no_panic("mul", || x * y)?, &each(&|a, b| a * b), &format!("{x:?} * {y:?}"))?;
        let quotient = no_panic("checked_div", || x.checked_div(y))?;
        if y.lo() == 0.0 && y.hi() == 0.0 {
            prop_assert!(matches!(quotient, Err(Error::Empty { .. })), "x / [0, 0] must be empty");
        } else {
            let q = quotient.map_err(|e| TestCaseError::fail(format!("{x:?} / {y:?}: {e}")))?;
            let exact: Vec<BigRational> = xs
                .iter()
                .flat_map(|a| ys.iter().filter(|b| !b.is_zero()).map(move |b| a / b))
                .collect();
            check_encloses(q, &exact, &format!("{x:?} / {y:?}"))?;
        }
        let r = no_panic("recip", || x.recip())?;
        if x.lo() == 0.0 && x.hi() == 0.0 {
            prop_assert!(r.is_err());
        } else {
            let exact: Vec<BigRational> = xs.iter().filter(|a| !a.is_zero()).map(|a| a.recip()).collect();
            check_encloses(r.unwrap(), &exact, &format!("1 / {x:?}"))?;
        }
        let scaled = no_panic("scale", || x.scale(c))?;
        check_encloses(scaled, &xs.iter().map(|a| a * q(c)).collect::<Vec<_>>(), &format!("{x:?} * {c:e}"))?;
        if c != 0.0 {
            let d = no_panic("div_scalar", || x.div_scalar(c))?;
            check_encloses(d, &xs.iter().map(|a| a / q(c)).collect::<Vec<_>>(), &format!("{x:?} / {c:e}"))?;
        }
    }

    #[test]
    fn interval_unary_operations_contain_the_exact_results(x in interval()) {
        let xs = members(x);
        check_encloses(-x, &xs.iter().map(|a| -a).collect::<Vec<_>>(), "neg")?;
        check_encloses(x.sqr(), &xs.iter().map(|a| a * a).collect::<Vec<_>>(), &format!("sqr {x:?}"))?;
        check_encloses(x.abs(), &xs.iter().map(|a| a.abs()).collect::<Vec<_>>(), &format!("abs {x:?}"))?;
        check_encloses(x.pos(), &xs, "pos")?;
        prop_assert!(x.pos().lo().to_bits() != (-0.0f64).to_bits() && x.pos().hi().to_bits() != (-0.0f64).to_bits());
        match no_panic("sqrt", || x.sqrt())? {
            Err(_) => prop_assert!(x.hi() < 0.0),
            Ok(s) => {
                check_valid(s, "sqrt")?;
                prop_assert!(x.hi() >= 0.0);
                for a in xs.iter().filter(|a| !a.is_negative()) {
                    // sqrt(a) in [lo, hi] <=> (lo <= 0 or lo^2 <= a) and (hi = inf or a <= hi^2).
                    prop_assert!(s.lo() <= 0.0 || q(s.lo()) * q(s.lo()) <= *a, "sqrt {x:?} = {s:?}");
                    prop_assert!(s.hi() == f64::INFINITY || *a <= q(s.hi()) * q(s.hi()), "sqrt {x:?} = {s:?}");
                }
            }
        }
        let (m, r, w, g) = (x.mid(), x.rad(), x.wid(), x.mag());
        prop_assert!(x.contains(m) && m.is_finite(), "mid {m} of {x:?}");
        if x.is_bounded() {
            let (lo, hi, mq) = (q(x.lo()), q(x.hi()), q(m));
            let max = q(f64::MAX);
            // rad and wid are rounded up: +inf only where the exact value exceeds MAX.
            let exact_rad = (&hi - &mq).abs().max((&mq - &lo).abs());
            prop_assert!(if r.is_finite() { q(r) >= exact_rad } else { exact_rad > max }, "rad {r} of {x:?}");
            prop_assert!(if w.is_finite() { q(w) >= &hi - &lo } else { &hi - &lo > max }, "wid {w} of {x:?}");
            prop_assert!(g == x.lo().abs().max(x.hi().abs()));
        } else {
            prop_assert!(w == f64::INFINITY && r == f64::INFINITY && g == f64::INFINITY);
        }
    }

    #[test]
    fn interval_set_operations(x in interval(), y in interval()) {
        let h = x.hull(y);
        check_encloses(h, &[members(x), members(y)].concat(), "hull")?;
        match no_panic("intersection", || x.intersection(y))? {
            Ok(m) => {
                prop_assert!(m.subset(x) && m.subset(y));
                let both: Vec<BigRational> = [members(x), members(y)]
                    .concat()
                    .into_iter()
                    .filter(|v| encloses(x, v) && encloses(y, v))
                    .collect();
                check_encloses(m, &both, "intersection")?;
            }
            Err(e) => {
                prop_assert!(matches!(e, Error::Empty { .. }), "an unexpected result");
                prop_assert!(x.hi() < y.lo() || y.hi() < x.lo(), "{x:?} and {y:?} meet");
            }
        }
        prop_assert_eq!(x.subset(y), y.lo() <= x.lo() && x.hi() <= y.hi());
        prop_assert!(!x.contains(f64::NAN));
    }
}

// ---------------------------------------------------------------------------
// Expression tapes

/// `q^n` for a nonzero rational or `n >= 0`.
fn rational_pow(a: &BigRational, n: i32) -> BigRational {
    let p = (0..n.unsigned_abs()).fold(BigRational::one(), |acc, _| acc * a);
    if n < 0 {
        p.recip()
    } else {
        p
    }
}

proptest! {
    #![proptest_config(config(256))]

    /// x^n and its derivative n x^(n-1) over a box, from a one-slot tape,
    /// contain the exact values at members of the box.
    #[test]
    fn tape_powers_and_their_slopes_contain_the_exact_ones(x in bounded_interval(), n in -6i32..=9) {
        let tape = Tape::new(1, vec![TapeOp::Param(0), TapeOp::Powi(0, n)], vec![1]).unwrap();
        let members: Vec<BigRational> = members(x).into_iter().filter(|a| n >= 0 || !a.is_zero()).collect();
        match no_panic("powi", || tape.gradients(&[x], 1))? {
            Err(_) => prop_assert!(n < 0, "x^{n} of {x:?} failed"),
            Ok((v, g)) => {
                let powers: Vec<BigRational> = members.iter().map(|a| rational_pow(a, n)).collect();
                check_encloses(v[0], &powers, &format!("{x:?}^{n}"))?;
                let nq = BigRational::from_integer(n.into());
                let slopes: Vec<BigRational> = members
                    .iter()
                    .map(|a| if n == 0 { BigRational::zero() } else { &nq * rational_pow(a, n - 1) })
                    .collect();
                check_encloses(g[0], &slopes, &format!("d/dx {x:?}^{n}"))?;
                let (lo, hi) = (v[0].lo(), v[0].hi());
                if n >= 0 && x.lo() == x.hi() && lo.is_finite() && hi.is_finite() && lo.abs() >= f64::MIN_POSITIVE {
                    // A point: n roundings of a relative 2^-53 each, at most.
                    prop_assert!(hi - lo <= 4.0 * f64::from(n) * f64::EPSILON * hi.abs(), "{x:?}^{n} = {:?}", v[0]);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Interval matrices

fn dims() -> impl Strategy<Value = (usize, usize)> {
    (0usize..=5, 0usize..=5)
}

fn interval_matrix(r: usize, c: usize, bounded: bool) -> BoxedStrategy<IntervalMatrix> {
    let entry = if bounded {
        bounded_interval().boxed()
    } else {
        interval().boxed()
    };
    prop::collection::vec(entry, r * c)
        .prop_map(move |v| IntervalMatrix::from_intervals(DMatrix::from_vec(r, c, v)))
        .boxed()
}

/// The exact hull of `sum_l a_il b_lj` over the box: each term's variables are
/// its own, so the hull is the sum of the terms' exact hulls.
fn exact_product_hull(
    a: &IntervalMatrix,
    b: &IntervalMatrix,
    i: usize,
    j: usize,
) -> (BigRational, BigRational) {
    let (mut lo, mut hi) = (BigRational::zero(), BigRational::zero());
    for l in 0..a.shape().1 {
        let (x, y) = (a.get(i, l), b.get(l, j));
        let c = [
            q(x.lo()) * q(y.lo()),
            q(x.lo()) * q(y.hi()),
            q(x.hi()) * q(y.lo()),
            q(x.hi()) * q(y.hi()),
        ];
        lo += c.iter().min().unwrap();
        hi += c.iter().max().unwrap();
    }
    (lo, hi)
}

fn exact_range_mul(
    x: (BigRational, BigRational),
    y: (BigRational, BigRational),
) -> (BigRational, BigRational) {
    let c = [&x.0 * &y.0, &x.0 * &y.1, &x.1 * &y.0, &x.1 * &y.1];
    (
        c.iter().min().unwrap().clone(),
        c.iter().max().unwrap().clone(),
    )
}

fn range(x: Interval) -> (BigRational, BigRational) {
    (q(x.lo()), q(x.hi()))
}

fn check_contains_range(
    x: Interval,
    r: &(BigRational, BigRational),
    what: &str,
) -> Result<(), TestCaseError> {
    check_valid(x, what)?;
    prop_assert!(
        encloses(x, &r.0) && encloses(x, &r.1),
        "{what} = {x:?} misses [{:e}, {:e}]",
        r.0.to_f64().unwrap_or(f64::NAN),
        r.1.to_f64().unwrap_or(f64::NAN)
    );
    Ok(())
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn matrix_constructors_check_shapes_and_bounds(
        (r, c) in dims(),
        (r2, c2) in dims(),
        lo in prop::collection::vec(prop_oneof![9 => extended(), 1 => Just(f64::NAN)], 25),
        hi in prop::collection::vec(prop_oneof![9 => extended(), 1 => Just(f64::NAN)], 25),
        same in any::<bool>(),
    ) {
        let (r2, c2) = if same { (r, c) } else { (r2, c2) };
        let l = DMatrix::from_iterator(r, c, lo.iter().copied().take(r * c));
        let h = DMatrix::from_iterator(r2, c2, hi.iter().copied().take(r2 * c2));
        let got = no_panic("IntervalMatrix::new", || IntervalMatrix::new(&l, &h))?;
        if (r, c) != (r2, c2) {
            prop_assert!(matches!(got, Err(Error::Shape { .. })), "an unexpected result");
            return Ok(());
        }
        let valid = l.iter().zip(h.iter()).all(|(&a, &b)| a <= b && a < f64::INFINITY && b > f64::NEG_INFINITY);
        match got {
            Ok(m) => {
                prop_assert!(valid);
                prop_assert_eq!(m.shape(), (r, c));
                prop_assert!(m.lo() == l && m.hi() == h);
                prop_assert!(m.contains(&l) && m.contains(&h));
                prop_assert_eq!(m.is_bounded(), l.iter().chain(h.iter()).all(|v| v.is_finite()));
            }
            Err(Error::NaN { .. } | Error::InvalidBounds { .. }) => prop_assert!(!valid),
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
        let p = no_panic("IntervalMatrix::point", || IntervalMatrix::point(&l))?;
        prop_assert_eq!(p.is_ok(), l.iter().all(|v| v.is_finite()));
        let eye = IntervalMatrix::identity(r);
        prop_assert_eq!(eye.shape(), (r, r));
    }

    #[test]
    fn matrix_sums_and_products_contain_the_exact_hull(
        (a, b, a2, bounded) in product_operands(),
        c in finite(),
    ) {
        let (n, k) = a.shape();
        let (k2, p) = b.shape();
        // Sums and differences, entry by entry.
        let s = no_panic("add", || a.add(&a2))?.map_err(|e| TestCaseError::fail(e.to_string()))?;
        let d = no_panic("sub", || a.sub(&a2))?.map_err(|e| TestCaseError::fail(e.to_string()))?;
        for i in 0..n {
            for j in 0..k {
                let (x, y) = (a.get(i, j), a2.get(i, j));
                let sums: Vec<_> = members(x).iter().flat_map(|u| members(y).into_iter().map(move |v| u + v)).collect();
                let diffs: Vec<_> = members(x).iter().flat_map(|u| members(y).into_iter().map(move |v| u - v)).collect();
                check_encloses(s.get(i, j), &sums, "add")?;
                check_encloses(d.get(i, j), &diffs, "sub")?;
            }
        }
        let sc = no_panic("scale", || a.scale(c))?;
        for i in 0..n {
            for j in 0..k {
                check_encloses(sc.get(i, j), &members(a.get(i, j)).iter().map(|u| u * q(c)).collect::<Vec<_>>(), "scale")?;
            }
        }
        prop_assert!(matches!(a.add(&b), Err(Error::Shape { .. })) || (n, k) == (k2, p), "an unexpected result");
        // The product.
        let prod = no_panic("mul", || a.mul(&b))?;
        if k != k2 {
            prop_assert!(matches!(prod, Err(Error::Shape { .. })), "an unexpected result");
            return Ok(());
        }
        let prod = prod.map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(prod.shape(), (n, p));
        for i in 0..n {
            for j in 0..p {
                if bounded {
                    check_contains_range(prod.get(i, j), &exact_product_hull(&a, &b, i, j), &format!("(A B)[{i}, {j}]"))?;
                } else {
                    // Members of each entry, one choice per sample.
                    for pick in 0..3 {
                        let mut sum = BigRational::zero();
                        for l in 0..k {
                            let (x, y) = (members(a.get(i, l)), members(b.get(l, j)));
                            sum += &x[(pick + l) % x.len()] * &y[(pick + 2 * l + 1) % y.len()];
                        }
                        check_encloses(prod.get(i, j), &[sum], &format!("(A B)[{i}, {j}]"))?;
                    }
                }
            }
        }
        // The matrix-vector product is the product with one column.
        if p > 0 {
            let x = DVector::from_iterator(k, (0..k).map(|l| b.get(l, 0)));
            let mv = no_panic("mul_vec", || a.mul_vec(&x))?.map_err(|e| TestCaseError::fail(e.to_string()))?;
            for i in 0..n {
                prop_assert_eq!(mv[i], prod.get(i, 0));
            }
        }
        let bad = DVector::from_element(k + 1, Interval::ONE);
        prop_assert!(matches!(a.mul_vec(&bad), Err(Error::Shape { .. })), "an unexpected result");
        // The norm bounds every row sum of magnitudes.
        let norm = no_panic("norm_inf", || a.norm_inf())?;
        prop_assert!(!norm.is_nan() && norm >= 0.0);
        for i in 0..n {
            if (0..k).all(|j| a.get(i, j).is_bounded()) {
                let row: BigRational = (0..k).map(|j| q(a.get(i, j).mag())).sum();
                prop_assert!(norm == f64::INFINITY || q(norm) >= row, "norm_inf {norm} < row {i}");
            } else {
                prop_assert!(norm == f64::INFINITY);
            }
        }
    }

    #[test]
    fn the_exact_square_contains_its_exact_range(
        (x, bounded) in (0usize..=5, 0usize..=5, any::<bool>(), any::<bool>()).prop_flat_map(|(r, c, square, bounded)| {
            (interval_matrix(r, if square { r } else { c }, bounded), Just(bounded))
        }),
    ) {
        let (r, c) = x.shape();
        let sq = no_panic("square", || x.square())?;
        if r != c {
            prop_assert!(matches!(sq, Err(Error::Shape { .. })), "an unexpected result");
            return Ok(());
        }
        let sq = sq.map_err(|e| TestCaseError::fail(e.to_string()))?;
        let n = r;
        for i in 0..n {
            for j in 0..n {
                let got = sq.get(i, j);
                if bounded {
                    // Single use of each variable: x_ij (x_ii + x_jj) + sum_{l != i, j} x_il x_lj
                    // (x_ii^2 + sum_{l != i} x_il x_li on the diagonal) has this exact range.
                    let mut range_sum = if i == j {
                        let (lo, hi) = range(x.get(i, i));
                        let cands = [&lo * &lo, &hi * &hi];
                        let max = cands.iter().max().unwrap().clone();
                        let min = if !lo.is_positive() && !hi.is_negative() {
                            BigRational::zero()
                        } else {
                            cands.iter().min().unwrap().clone()
                        };
                        (min, max)
                    } else {
                        let (a, b) = (range(x.get(i, i)), range(x.get(j, j)));
                        exact_range_mul(range(x.get(i, j)), (&a.0 + &b.0, &a.1 + &b.1))
                    };
                    for l in 0..n {
                        if l != i && l != j {
                            let t = exact_range_mul(range(x.get(i, l)), range(x.get(l, j)));
                            range_sum = (&range_sum.0 + &t.0, &range_sum.1 + &t.1);
                        }
                    }
                    check_contains_range(got, &range_sum, &format!("X^2[{i}, {j}]"))?;
                } else {
                    check_valid(got, "X^2")?;
                }
            }
        }
    }
}

/// (A, B, A2, bounded): A and A2 of one shape, B with as many rows as A has columns,
/// or sometimes not.
fn product_operands(
) -> impl Strategy<Value = (IntervalMatrix, IntervalMatrix, IntervalMatrix, bool)> {
    (
        0usize..=5,
        0usize..=5,
        0usize..=5,
        0usize..=5,
        any::<bool>(),
        any::<bool>(),
    )
        .prop_flat_map(|(n, k, p, k2, fits, bounded)| {
            let k2 = if fits { k } else { k2 };
            (
                interval_matrix(n, k, bounded),
                interval_matrix(k2, p, bounded),
                interval_matrix(n, k, bounded),
                Just(bounded),
            )
        })
}

// ---------------------------------------------------------------------------
// The exact oracle of exp(X): fixed-point balls

/// Fraction bits of the balls: below every float's spacing (2^-1074).
const P: usize = 1200;

/// The reals in [(c - r) 2^-P, (c + r) 2^-P], r >= 0.
#[derive(Clone, Debug)]
struct Ball {
    c: BigInt,
    r: BigInt,
}

/// floor(x 2^-p), and whether it was exact.
fn floor_shift(x: &BigInt, p: usize) -> (BigInt, bool) {
    let (sign, mag) = (x.sign(), x.magnitude());
    let q: BigUint = mag >> p;
    let exact = (&q << p) == *mag;
    let q = BigInt::from(q);
    match (sign, exact) {
        (Sign::Minus, true) => (-q, true),
        (Sign::Minus, false) => (-q - 1, false),
        _ => (q, exact),
    }
}

/// ceil(x 2^-p) for x >= 0.
fn ceil_shift(x: &BigInt, p: usize) -> BigInt {
    let (q, exact) = floor_shift(x, p);
    if exact {
        q
    } else {
        q + 1
    }
}

impl Ball {
    fn zero() -> Ball {
        Ball {
            c: BigInt::zero(),
            r: BigInt::zero(),
        }
    }

    fn one() -> Ball {
        Ball {
            c: BigInt::one() << P,
            r: BigInt::zero(),
        }
    }

    fn from_rational(x: &BigRational) -> Ball {
        let scaled = x * BigRational::from_integer(BigInt::one() << P);
        let fl = scaled.floor();
        let exact = fl == scaled;
        Ball {
            c: fl.to_integer(),
            r: if exact { BigInt::zero() } else { BigInt::one() },
        }
    }

    fn is_exact_zero(&self) -> bool {
        self.c.is_zero() && self.r.is_zero()
    }

    fn add(&self, o: &Ball) -> Ball {
        Ball {
            c: &self.c + &o.c,
            r: &self.r + &o.r,
        }
    }

    fn div_small(&self, k: u64) -> Ball {
        let k = BigInt::from(k);
        let (sign, mag) = (self.c.sign(), self.c.magnitude().clone());
        let kk = k.magnitude();
        let (quo, rem) = (&mag / kk, &mag % kk);
        let quo = BigInt::from(quo);
        let c = if sign == Sign::Minus {
            if rem.is_zero() {
                -quo
            } else {
                -quo - 1
            }
        } else {
            quo
        };
        let r_mag = self.r.magnitude();
        let r = BigInt::from(
            r_mag / kk
                + if (r_mag % kk).is_zero() {
                    BigUint::zero()
                } else {
                    BigUint::one()
                },
        );
        Ball {
            c,
            r: r + if rem.is_zero() {
                BigInt::zero()
            } else {
                BigInt::one()
            },
        }
    }

    /// The units of an upper bound of |x|.
    fn mag(&self) -> BigInt {
        self.c.abs() + &self.r
    }
}

/// `a b` for row-major n x n ball matrices: exact sums of products, one rounding.
fn ball_matmul(a: &[Ball], b: &[Ball], n: usize) -> Vec<Ball> {
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let (mut c, mut r) = (BigInt::zero(), BigInt::zero());
            for l in 0..n {
                let (x, y) = (&a[i * n + l], &b[l * n + j]);
                if x.is_exact_zero() || y.is_exact_zero() {
                    continue;
                }
                c += &x.c * &y.c;
                r += x.c.abs() * &y.r + &x.r * y.c.abs() + &x.r * &y.r;
            }
            let (c, exact) = floor_shift(&c, P);
            let r = ceil_shift(&r, P) + if exact { BigInt::zero() } else { BigInt::one() };
            out.push(Ball { c, r });
        }
    }
    out
}

/// Which entries of exp(X) can be nonzero: j reachable from i in the graph of X.
fn reachable(x: &[BigRational], n: usize) -> Vec<bool> {
    let mut reach: Vec<bool> = (0..n * n)
        .map(|k| k / n == k % n || !x[k].is_zero())
        .collect();
    for l in 0..n {
        for i in 0..n {
            if reach[i * n + l] {
                for j in 0..n {
                    if reach[l * n + j] {
                        reach[i * n + j] = true;
                    }
                }
            }
        }
    }
    reach
}

/// exp(X) for an exact rational row-major n x n X, as balls; the series after
/// scaling has its tail below 2^-tail_bits (relative to one).
fn exp_balls(x: &[BigRational], n: usize, tail_bits: usize) -> Vec<Ball> {
    let norm: BigRational = (0..n)
        .map(|i| (0..n).map(|j| x[i * n + j].abs()).sum::<BigRational>())
        .max()
        .unwrap_or_else(BigRational::zero);
    let quarter = pow2(-2);
    let mut s = 0i32;
    while norm.clone() * pow2(-s) > quarter {
        s += 1;
    }
    let y: Vec<Ball> = x
        .iter()
        .map(|v| Ball::from_rational(&(v * pow2(-s))))
        .collect();
    // ||Y|| <= 2^-e with e >= 1 (the radii of Y are a few units of 2^-P).
    let ny = (0..n)
        .map(|i| (0..n).map(|j| y[i * n + j].mag()).sum::<BigInt>())
        .max()
        .unwrap_or_else(BigInt::zero);
    let e = if ny.is_zero() {
        P
    } else {
        P.saturating_sub(ny.bits() as usize).max(1)
    };
    let identity: Vec<Ball> = (0..n * n)
        .map(|k| {
            if k / n == k % n {
                Ball::one()
            } else {
                Ball::zero()
            }
        })
        .collect();
    let mut sum = identity.clone();
    let mut term = identity;
    let mut k = 0usize;
    let mut log_fact = 0.0f64;
    // Tail <= 2 * 2^(-e (K+1)) / (K+1)!: stop once that is below 2^-tail_bits.
    while !ny.is_zero() {
        k += 1;
        term = ball_matmul(&term, &y, n)
            .iter()
            .map(|b| b.div_small(k as u64))
            .collect();
        sum = sum.iter().zip(&term).map(|(a, b)| a.add(b)).collect();
        log_fact += ((k + 1) as f64).log2();
        if (e * (k + 1)) as f64 + log_fact - 1.0 > tail_bits as f64 + 8.0 || k > 2000 {
            break;
        }
    }
    if !ny.is_zero() {
        // The tail in units: ceil(2^(P + 1 - e (K+1)) / (K+1)!), on reachable entries only.
        let fact: BigInt = (1..=(k + 1) as u64).map(BigInt::from).product();
        let shift = P as i64 + 1 - (e * (k + 1)) as i64;
        let tail = if shift < 0 {
            BigInt::one()
        } else {
            let num = BigInt::one() << shift as usize;
            let (quo, rem) = (&num / &fact, &num % &fact);
            quo + if rem.is_zero() { 0 } else { 1 }
        };
        let reach = reachable(x, n);
        for (b, &r) in sum.iter_mut().zip(&reach) {
            if r {
                b.r += &tail;
            }
        }
    }
    for _ in 0..s {
        sum = ball_matmul(&sum, &sum, n);
    }
    sum
}

fn units(x: f64) -> BigInt {
    (q(x) * BigRational::from_integer(BigInt::one() << P)).to_integer()
}

#[derive(PartialEq, Debug)]
enum Verdict {
    Inside,
    Outside,
    Undecided,
}

fn verdict(x: Interval, b: &Ball) -> Verdict {
    let (lo, hi) = (&b.c - &b.r, &b.c + &b.r);
    let below = x.lo().is_finite() && hi < units(x.lo());
    let above = x.hi().is_finite() && lo > units(x.hi());
    if below || above {
        return Verdict::Outside;
    }
    let low_ok = !x.lo().is_finite() || lo >= units(x.lo());
    let high_ok = !x.hi().is_finite() || hi <= units(x.hi());
    if low_ok && high_ok {
        Verdict::Inside
    } else {
        Verdict::Undecided
    }
}

fn ball_f64(b: &Ball) -> f64 {
    (BigRational::new(b.c.clone(), BigInt::one() << P))
        .to_f64()
        .unwrap_or(f64::NAN)
}

/// Checks that `got(i, j)` contains exp(X)[i, j] for every entry; `what` names the call.
fn check_exp(
    x: &[BigRational],
    n: usize,
    got: &dyn Fn(usize, usize) -> Interval,
    what: &str,
) -> Result<(), TestCaseError> {
    let mut balls = exp_balls(x, n, 200);
    if (0..n * n).any(|k| verdict(got(k / n, k % n), &balls[k]) != Verdict::Inside) {
        balls = exp_balls(x, n, 1150);
    }
    for (k, ball) in balls.iter().enumerate() {
        let (i, j) = (k / n, k % n);
        let v = verdict(got(i, j), ball);
        prop_assert!(
            v != Verdict::Outside,
            "{what}: entry ({i}, {j}) = {:?} misses exp(X) = {:e} (X = {:?})",
            got(i, j),
            ball_f64(ball),
            x.iter()
                .map(|v| v.to_f64().unwrap_or(f64::NAN))
                .collect::<Vec<_>>()
        );
    }
    Ok(())
}

/// `M t` exactly, row-major, for a float matrix M (row-major).
fn times_t(m: &[f64], t: f64) -> Vec<BigRational> {
    m.iter().map(|&v| q(v) * q(t)).collect()
}

/// A bound of ||M t||_inf in floats, only to decide whether the oracle is affordable.
fn norm_estimate(m: &[f64], n: usize, t: f64) -> f64 {
    (0..n)
        .map(|i| (0..n).map(|j| m[i * n + j].abs()).sum::<f64>())
        .fold(0.0, f64::max)
        * t.abs()
}

/// Float points of the interval matrix `a` (row-major results): its two corners, then
/// vertices and interior points chosen by `pick`.
fn points_of(a: &IntervalMatrix, picks: &[u64]) -> Vec<Vec<f64>> {
    let n = a.shape().0;
    let finite_or = |v: f64, other: f64| {
        if v.is_finite() {
            v
        } else if other.is_finite() {
            other
        } else {
            0.0
        }
    };
    let mut out = Vec::new();
    for (idx, &pick) in picks.iter().enumerate() {
        let mut m = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let x = a.get(i, j);
                let (lo, hi) = (finite_or(x.lo(), x.hi()), finite_or(x.hi(), x.lo()));
                let choice = if idx == 0 {
                    0
                } else if idx == 1 {
                    1
                } else {
                    (pick >> ((i * n + j) % 60)) % 3
                };
                let v = match choice {
                    0 => lo,
                    1 => hi,
                    _ => {
                        let mid = 0.5 * lo + 0.5 * hi;
                        mid.clamp(lo, hi)
                    }
                };
                m.push(v);
            }
        }
        out.push(m);
    }
    out
}

/// The oracle itself: it accepts the tightest float bracket of e and of exact entries,
/// and refuses a bracket one float off, and a result that drops an entry.
#[test]
fn the_exact_oracle_decides_one_float_away() {
    let iv = |lo: f64, hi: f64| Interval::new(lo, hi).unwrap();
    let e_lo = std::f64::consts::E; // 2.71828182845904509... < e
    let x = vec![q(1.0)];
    let inside = check_exp(&x, 1, &|_, _| iv(e_lo, e_lo.next_up()), "tight bracket");
    assert!(inside.is_ok(), "{inside:?}");
    assert!(check_exp(
        &x,
        1,
        &|_, _| iv(e_lo.next_up(), e_lo.next_up().next_up()),
        "above"
    )
    .is_err());
    assert!(check_exp(&x, 1, &|_, _| iv(e_lo.next_down(), e_lo), "below").is_err());
    // exp([[0, 1], [0, 0]]) = [[1, 1], [0, 1]] exactly: point intervals are inside, and
    // a zero-width interval at 0 for the (0, 1) entry is not.
    let x = vec![q(0.0), q(1.0), q(0.0), q(0.0)];
    let exact = |i: usize, j: usize| {
        if i == 1 && j == 0 {
            Interval::ZERO
        } else {
            Interval::ONE
        }
    };
    assert!(check_exp(&x, 2, &exact, "exact").is_ok());
    let dropped = |i: usize, j: usize| {
        if i == j {
            Interval::ONE
        } else {
            Interval::ZERO
        }
    };
    assert!(check_exp(&x, 2, &dropped, "dropped").is_err());
    // A case that needs squarings: exp(30) = 1.0686474581524463e13 (to 17 digits).
    let x = vec![q(30.0)];
    let near = 1.0686474581524463e13;
    assert!(check_exp(
        &x,
        1,
        &|_, _| iv(near * (1.0 - 1e-15), near * (1.0 + 1e-15)),
        "e^30"
    )
    .is_ok());
    assert!(check_exp(
        &x,
        1,
        &|_, _| iv(near * (1.0 + 1e-15), near * (1.0 + 2e-15)),
        "e^30"
    )
    .is_err());
}

// ---------------------------------------------------------------------------
// Exponentials

fn method() -> impl Strategy<Value = Method> {
    prop::sample::select(vec![
        Method::Taylor,
        Method::Horner,
        Method::ScalingSquaring,
    ])
}

/// Overrides of the automatic order and squarings, valid or not.
/// known: issue 13 item 3 -- orders of 10^9 and beyond run for minutes (the Horner
/// loop has no bound): orders here stay below 20 000.
fn options() -> impl Strategy<Value = Options> {
    let order = prop_oneof![
        6 => Just(None),
        3 => (0usize..40).prop_map(Some),
        1 => (40usize..20_000).prop_map(Some),
    ];
    let squarings = prop_oneof![
        6 => Just(None),
        3 => (0u32..80).prop_map(Some),
        1 => prop::sample::select(vec![MAX_SQUARINGS, MAX_SQUARINGS + 1, u32::MAX]).prop_map(Some),
    ];
    (order, squarings).prop_map(|(order, squarings)| Options { order, squarings })
}

fn time() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-8, 5e-324, 1e-300, -3.5, 10.0]),
        2 => -4.0f64..4.0,
        1 => finite(),
    ]
}

/// Square interval matrices with structure, scale and width (row-major centres).
fn square_matrix(max_n: usize) -> impl Strategy<Value = IntervalMatrix> {
    (1..=max_n)
        .prop_flat_map(|n| {
            (
                Just(n),
                prop::sample::select(vec![
                    0.0, 1e-300, 1e-8, 0.1, 0.5, 1.0, 2.0, 4.0, 10.0, 1e3, 1e308,
                ]),
                prop::collection::vec(-1.0f64..1.0, n * n),
                prop::collection::vec(0.0f64..1.0, n * n),
                prop::sample::select(vec!["general", "general", "diagonal", "upper", "nilpotent"]),
                prop::sample::select(vec![0.0, 0.0, 1e-16, 1e-9, 1e-3, 0.1, 0.5, f64::INFINITY]),
                prop::collection::vec(prop::sample::select(SPECIALS.to_vec()), n * n),
                any::<bool>(),
                // Entries of mixed magnitudes: a scale per entry, as badly scaled models have.
                prop_oneof![
                    3 => Just(None),
                    1 => prop::collection::vec(
                        prop::sample::select(vec![1e-300, 1e-8, 0.3, 1.0, 1e8, 1e300, 1e308]),
                        n * n,
                    )
                    .prop_map(Some),
                ],
            )
        })
        .prop_map(
            |(n, scale, c, w, structure, width, specials, use_specials, mixed)| {
                let keep = |i: usize, j: usize| match structure {
                    "diagonal" => i == j,
                    "upper" => i <= j,
                    "nilpotent" => i < j,
                    _ => true,
                };
                let entry = |i: usize, j: usize| {
                    if !keep(i, j) {
                        return Interval::ZERO;
                    }
                    let k = i * n + j;
                    let scale = mixed.as_ref().map_or(scale, |m| m[k]);
                    let centre = if use_specials && k.is_multiple_of(3) {
                        specials[k]
                    } else {
                        c[k] * scale
                    };
                    let rad = if width == f64::INFINITY {
                        if k == 0 {
                            f64::INFINITY
                        } else {
                            0.0
                        }
                    } else {
                        w[k] * width * centre.abs()
                    };
                    let (lo, hi) = (centre - rad, centre + rad);
                    let lo = if lo.is_nan() { f64::NEG_INFINITY } else { lo };
                    let hi = if hi.is_nan() { f64::INFINITY } else { hi };
                    Interval::new(lo, hi).unwrap_or(Interval::ENTIRE)
                };
                IntervalMatrix::from_intervals(DMatrix::from_fn(n, n, entry))
            },
        )
}

/// What an exponential's result must satisfy: valid entries, `bounded` telling the
/// truth, and containment of exp(M t) at sampled points M (where affordable).
fn check_expm_result(
    a: &IntervalMatrix,
    t: f64,
    got: &dyn Fn(usize, usize) -> Interval,
    bounded: bool,
    picks: &[u64],
    what: &str,
) -> Result<(), TestCaseError> {
    let n = a.shape().0;
    let mut all_finite = true;
    for i in 0..n {
        for j in 0..n {
            let x = got(i, j);
            check_valid(x, what)?;
            all_finite &= x.is_bounded();
        }
    }
    prop_assert_eq!(bounded, all_finite, "{}: `bounded` says {}", what, bounded);
    for m in points_of(a, picks) {
        if norm_estimate(&m, n, t) <= 40.0 {
            check_exp(
                &times_t(&m, t),
                n,
                got,
                &format!("{what} at t = {t:e}, M = {m:?}"),
            )?;
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(64))]

    /// The brief's oracle: point matrices with ||M t|| <= 1, every method and override.
    #[test]
    fn expm_of_small_point_matrices_contains_the_exact_exponential(
        n in 1usize..=5,
        entries in prop::collection::vec(
            prop_oneof![4 => -1.0f64..1.0, 1 => prop::sample::select(SPECIALS.to_vec())],
            25,
        ),
        t in time(),
        method in method(),
        opts in options(),
    ) {
        let raw = &entries[..n * n];
        let norm = norm_estimate(raw, n, t);
        let shrink = if norm > 1.0 { 1.0 / norm } else { 1.0 };
        let m: Vec<f64> = raw.iter().map(|v| v * shrink).collect();
        prop_assume!(norm_estimate(&m, n, t) <= 1.0 && m.iter().all(|v| v.is_finite()));
        let a = IntervalMatrix::point(&DMatrix::from_row_slice(n, n, &m)).unwrap();
        let got = no_panic("expm", || expm(&a, t, method, opts))?;
        match got {
            Ok(e) => {
                let get = |i: usize, j: usize| e.matrix.get(i, j);
                check_exp(&times_t(&m, t), n, &get, &format!("{method:?} {opts:?}"))?;
                if opts.squarings.is_none() && method != Method::ScalingSquaring {
                    prop_assert_eq!(e.squarings, 0);
                }
            }
            Err(Error::InvalidParameter { .. }) => {
                prop_assert!(opts != Options::default(), "{method:?} refused default options");
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }

    #[test]
    fn expm_of_interval_matrices_contains_sampled_exponentials(
        a in square_matrix(5),
        t in time(),
        method in method(),
        opts in prop_oneof![3 => Just(Options::default()), 1 => options()],
        picks in prop::collection::vec(any::<u64>(), 4),
    ) {
        let got = no_panic("expm", || expm(&a, t, method, opts))?;
        match got {
            Ok(e) => {
                prop_assert_eq!(e.matrix.shape(), a.shape());
                let get = |i: usize, j: usize| e.matrix.get(i, j);
                check_expm_result(&a, t, &get, e.bounded, &picks, &format!("{method:?} {opts:?}"))?;
            }
            Err(Error::InvalidParameter { name, .. }) => {
                prop_assert!(opts != Options::default(), "{method:?} refused default options");
                prop_assert!(name == "order" || name == "squarings");
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }

    #[test]
    fn expm_refuses_what_its_documentation_says(
        (r, c) in (0usize..=5, 0usize..=5),
        entries in prop::collection::vec(interval(), 25),
        t in prop_oneof![3 => finite(), 1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY])],
        method in method(),
        opts in options(),
    ) {
        let a = IntervalMatrix::from_intervals(DMatrix::from_iterator(r, c, entries.iter().copied().take(r * c)));
        let got = no_panic("expm", || expm(&a, t, method, opts))?;
        if r != c || r == 0 {
            prop_assert!(matches!(got, Err(Error::Shape { .. })), "shape ({r}, {c}) accepted");
            return Ok(());
        }
        if !t.is_finite() {
            prop_assert!(matches!(got, Err(Error::InvalidParameter { name: "t", .. })), "an unexpected result");
            return Ok(());
        }
        let squarings_bad = opts.squarings.is_some_and(|s| s > MAX_SQUARINGS)
            || (method != Method::ScalingSquaring && opts.squarings.is_some_and(|s| s != 0));
        match got {
            Ok(e) => {
                prop_assert!(!squarings_bad, "squarings {:?} accepted for {method:?}", opts.squarings);
                let get = |i: usize, j: usize| e.matrix.get(i, j);
                check_expm_result(&a, t, &get, e.bounded, &[1, 2, 3], &format!("{method:?} {opts:?}"))?;
            }
            Err(Error::InvalidParameter { name, .. }) => {
                prop_assert!(opts.order.is_some() || opts.squarings.is_some(), "refused default options");
                prop_assert!(name == "order" || name == "squarings");
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn batches_agree_with_single_calls_and_contain_the_exponentials(
        mats in prop::collection::vec(square_matrix(4), 0..3),
        times in prop::collection::vec(time(), 0..4),
        doubling in any::<bool>(),
        method in method(),
        opts in prop_oneof![3 => Just(Options::default()), 1 => options()],
    ) {
        // Doubling grids (t, 2t, 4t) take the squaring chains of expm_batch_into.
        let times: Vec<f64> = if doubling && !times.is_empty() {
            (0..4).map(|k| times[0] * f64::from(1u32 << k)).collect()
        } else {
            times
        };
        let got = no_panic("expm_batch", || expm_batch(&mats, &times, method, opts))?;
        if times.iter().any(|t| !t.is_finite()) {
            // A doubled time can overflow to inf: refused before any work, even with no matrix.
            prop_assert!(matches!(got, Err(Error::InvalidParameter { name: "t", .. })), "an unexpected result");
            return Ok(());
        }
        let singles: Vec<_> = times
            .iter()
            .flat_map(|&t| mats.iter().map(move |a| (a, t)))
            .map(|(a, t)| expm(a, t, method, opts))
            .collect();
        match got {
            Ok(results) => {
                prop_assert_eq!(results.len(), singles.len());
                for (r, s) in results.iter().zip(&singles) {
                    prop_assert_eq!(Some(r), s.as_ref().ok());
                }
            }
            Err(e) => prop_assert!(singles.iter().any(|s| s.as_ref().err() == Some(&e)), "{e}"),
        }
        // The same matrices, flat: only those of the first one's size.
        let Some(first) = mats.first() else { return Ok(()) };
        let n = first.shape().0;
        let same: Vec<&IntervalMatrix> = mats.iter().filter(|m| m.shape().0 == n).collect();
        let flat: Vec<Interval> = same.iter().flat_map(|m| m.as_slice().iter().copied()).collect();
        let mut out = vec![Interval::ZERO; times.len() * flat.len()];
        let got = no_panic("expm_batch_into", || expm_batch_into(&flat, n, &times, method, opts, &mut out))?;
        match got {
            Ok(params) => {
                prop_assert_eq!(params.len(), times.len() * same.len());
                for (k, &t) in times.iter().enumerate() {
                    for (j, a) in same.iter().enumerate() {
                        let idx = k * same.len() + j;
                        let block = &out[idx * n * n..(idx + 1) * n * n];
                        let get = |r: usize, c: usize| block[r + c * n]; // column-major
                        check_expm_result(a, t, &get, params[idx].bounded, &[7, 11], &format!("batch_into {method:?}"))?;
                    }
                }
            }
            Err(Error::InvalidParameter { .. }) => prop_assert!(opts != Options::default()),
            Err(e) => prop_assert!(false, "expm_batch_into: unexpected error {e}"),
        }
        // Buffers that do not fit are refused.
        let mut short = vec![Interval::ZERO; out.len() + 1];
        let bad = no_panic("expm_batch_into", || expm_batch_into(&flat, n, &times, method, opts, &mut short))?;
        prop_assert!(matches!(bad, Err(Error::Shape { .. })), "an unexpected result");
        let bad = no_panic("expm_batch_into", || expm_batch_into(&flat, 0, &times, method, opts, &mut out))?;
        prop_assert!(matches!(bad, Err(Error::Shape { .. })), "an unexpected result");
        if n > 1 {
            let ragged = &flat[..flat.len() - 1];
            let mut o = vec![Interval::ZERO; times.len() * ragged.len()];
            let bad = no_panic("expm_batch_into", || expm_batch_into(ragged, n, &times, method, opts, &mut o))?;
            prop_assert!(matches!(bad, Err(Error::Shape { .. })), "an unexpected result");
        }
    }
}

// ---------------------------------------------------------------------------
// Sensitivities

/// Row-major n x n blocks of a column-major interval slice.
fn at(v: &[Interval], n: usize, block: usize, i: usize, j: usize) -> Interval {
    v[block * n * n + i + j * n]
}

fn point_block(v: &[Interval], n: usize, block: usize, pick: u64) -> Vec<f64> {
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let x = at(v, n, block, i, j);
            let choice = (pick >> ((i * n + j) % 60)) % 3;
            let (lo, hi) = (x.lo(), x.hi());
            out.push(match choice {
                0 => lo,
                1 => hi,
                _ => (0.5 * lo + 0.5 * hi).clamp(lo, hi),
            });
        }
    }
    out
}

/// Places row-major n x n `m` at block (bi, bj) of a row-major (size n) x (size n) matrix.
fn put(big: &mut [f64], size: usize, n: usize, m: &[f64], bi: usize, bj: usize, scale: f64) {
    for i in 0..n {
        for j in 0..n {
            big[(bi * n + i) * size * n + bj * n + j] = m[i * n + j] * scale;
        }
    }
}

fn bounded_square(n: usize, scale: f64) -> BoxedStrategy<Vec<Interval>> {
    prop::collection::vec(
        (
            -1.0f64..1.0,
            prop::sample::select(vec![0.0, 0.0, 1e-6, 0.01, 0.2]),
        ),
        n * n,
    )
    .prop_map(move |v| {
        v.into_iter()
            .map(|(c, w)| {
                let c = c * scale;
                Interval::new(c - w * c.abs(), c + w * c.abs()).unwrap()
            })
            .collect()
    })
    .boxed()
}

proptest! {
    #![proptest_config(config(24))]

    #[test]
    fn sensitivities_contain_the_block_exponentials(
        (n, d, seconds, a, dirs, sec) in (1usize..=3, 0usize..=2, any::<bool>()).prop_flat_map(|(n, d, s)| {
            let n = if s { n.min(2) } else { n }; // the 3n x 3n oracle is the costly one
            let pairs = d * (d + 1) / 2;
            (
                Just(n),
                Just(d),
                Just(s),
                bounded_square(n, 1.5),
                prop::collection::vec(bounded_square(n, 1.0), d),
                prop::collection::vec(bounded_square(n, 0.5), if s { pairs } else { 0 }),
            )
        }),
        times in prop::collection::vec(prop::sample::select(vec![0.0, 0.25, 0.5, 1.0, -1.0, 2.0]), 1..4),
        pick in any::<u64>(),
    ) {
        // Column-major blocks, as the core takes them.
        let col = |m: &Vec<Interval>| -> Vec<Interval> {
            (0..n * n).map(|k| m[(k % n) * n + k / n]).collect()
        };
        let a_c = col(&a);
        let dirs_c: Vec<Interval> = dirs.iter().flat_map(col).collect();
        let sec_c: Vec<Interval> = sec.iter().flat_map(col).collect();
        let pairs = if seconds { d * (d + 1) / 2 } else { 0 };
        let k = times.len();
        let mut e = vec![Interval::ZERO; k * n * n];
        let mut f = vec![Interval::ZERO; k * d * n * n];
        let mut h = vec![Interval::ZERO; k * pairs * n * n];
        let got = no_panic("expm_sensitivities_into", || {
            expm_sensitivities_into(&a_c, &dirs_c, &sec_c, n, &times, &mut e, &mut f, &mut h)
        })?;
        let params = got.map_err(|err| TestCaseError::fail(format!("expm_sensitivities_into: {err}")))?;
        prop_assert_eq!(params.len(), k);
        for v in e.iter().chain(&f).chain(&h) {
            check_valid(*v, "sensitivities")?;
        }
        // One sampled point of (A, A_j, A_jk), the same for every output.
        let am = point_block(&a_c, n, 0, pick);
        let dm: Vec<Vec<f64>> = (0..d).map(|j| point_block(&dirs_c, n, j, pick.rotate_left(7 * j as u32 + 3))).collect();
        let sm: Vec<Vec<f64>> = (0..pairs).map(|p| point_block(&sec_c, n, p, pick.rotate_left(11 * p as u32 + 5))).collect();
        for (ti, &t) in times.iter().enumerate() {
            check_exp(&times_t(&am, t), n, &|i, j| at(&e, n, ti, i, j), &format!("E at t = {t}"))?;
            for (j, dj) in dm.iter().enumerate() {
                // The derivative along A_j: the upper right block of exp([[A, A_j], [0, A]] t).
                let mut big = vec![0.0; 4 * n * n];
                put(&mut big, 2, n, &am, 0, 0, 1.0);
                put(&mut big, 2, n, &am, 1, 1, 1.0);
                put(&mut big, 2, n, dj, 0, 1, 1.0);
                let x = times_t(&big, t);
                let balls_check = |r: usize, c: usize| -> Interval {
                    if r < n && c >= n { at(&f, n, ti * d + j, r, c - n) } else { Interval::ENTIRE }
                };
                check_exp(&x, 2 * n, &balls_check, &format!("F_{j} at t = {t}"))?;
            }
            for (p, (j, l)) in (0..d).flat_map(|j| (j..d).map(move |l| (j, l))).enumerate().take(pairs) {
                prop_assert_eq!(pair_index(j, l, d), p);
                // H_jl = [exp([[A, A_j, A_jl], [0, A, A_l], [0, 0, A]] t)]_13
                //      + [exp([[A, A_l, 0], [0, A, A_j], [0, 0, A]] t)]_13: the sum of two
                // corners, each contained in an interval that the check reads off H.
                let corner = |first: &[f64], z: Option<&[f64]>, second: &[f64]| -> Vec<BigRational> {
                    let mut big = vec![0.0; 9 * n * n];
                    for b in 0..3 {
                        put(&mut big, 3, n, &am, b, b, 1.0);
                    }
                    put(&mut big, 3, n, first, 0, 1, 1.0);
                    put(&mut big, 3, n, second, 1, 2, 1.0);
                    if let Some(z) = z {
                        put(&mut big, 3, n, z, 0, 2, 1.0);
                    }
                    times_t(&big, t)
                };
                if ti > 0 {
                    continue; // one time is enough for the costly oracle
                }
                let (x1, x2) = (corner(&dm[j], Some(&sm[p]), &dm[l]), corner(&dm[l], None, &dm[j]));
                let sums = |bits: usize| -> Vec<(Interval, Ball)> {
                    let (c1, c2) = (exp_balls(&x1, 3 * n, bits), exp_balls(&x2, 3 * n, bits));
                    (0..n * n)
                        .map(|k| {
                            let (r, c) = (k / n, k % n);
                            let sum = c1[r * 3 * n + 2 * n + c].add(&c2[r * 3 * n + 2 * n + c]);
                            (at(&h, n, ti * pairs + p, r, c), sum)
                        })
                        .collect()
                };
                let mut cmp = sums(200);
                if cmp.iter().any(|(got, sum)| verdict(*got, sum) != Verdict::Inside) {
                    cmp = sums(1150);
                }
                for (k, (got, sum)) in cmp.iter().enumerate() {
                    prop_assert!(verdict(*got, sum) != Verdict::Outside,
                        "H_{j}{l}[{}, {}] at t = {t}: {got:?} misses {:e}", k / n, k % n, ball_f64(sum));
                }
            }
        }
        // Shapes that do not fit are refused.
        let mut short = vec![Interval::ZERO; e.len() + 1];
        let bad = no_panic("expm_sensitivities_into", || {
            expm_sensitivities_into(&a_c, &dirs_c, &sec_c, n, &times, &mut short, &mut f, &mut h)
        })?;
        prop_assert!(matches!(bad, Err(Error::Shape { .. })), "an unexpected result");
        let bad = no_panic("expm_sensitivities_into", || {
            expm_sensitivities_into(&a_c, &dirs_c, &sec_c, 0, &times, &mut e, &mut f, &mut h)
        })?;
        prop_assert!(matches!(bad, Err(Error::Shape { .. })), "an unexpected result");
        let nan_t = [f64::NAN];
        let mut e1 = vec![Interval::ZERO; n * n];
        let mut f1 = vec![Interval::ZERO; d * n * n];
        let mut h1 = vec![Interval::ZERO; pairs * n * n];
        let bad = no_panic("expm_sensitivities_into", || {
            expm_sensitivities_into(&a_c, &dirs_c, &sec_c, n, &nan_t, &mut e1, &mut f1, &mut h1)
        })?;
        prop_assert!(matches!(bad, Err(Error::InvalidParameter { .. })), "an unexpected result");
    }

    #[test]
    fn sensitivities_of_hostile_inputs_do_not_panic(
        n in 0usize..=4,
        d in 0usize..=2,
        entries in prop::collection::vec(interval(), 64),
        times in prop::collection::vec(prop_oneof![3 => time(), 1 => finite()], 0..3),
        with_seconds in any::<bool>(),
        extra in 0usize..2,
    ) {
        let nn = n * n;
        let pairs = if with_seconds { d * (d + 1) / 2 } else { 0 };
        let take = |from: usize, count: usize| entries.iter().cycle().skip(from).take(count).copied().collect::<Vec<_>>();
        let a = take(0, nn);
        let dirs = take(3, d * nn + if n > 0 { 0 } else { extra });
        let sec = take(5, pairs * nn);
        let k = times.len();
        let mut e = vec![Interval::ZERO; k * nn];
        let mut f = vec![Interval::ZERO; k * d * nn];
        let mut h = vec![Interval::ZERO; k * pairs * nn];
        let got = no_panic("expm_sensitivities_into", || {
            expm_sensitivities_into(&a, &dirs, &sec, n, &times, &mut e, &mut f, &mut h)
        })?;
        match got {
            Ok(params) => {
                prop_assert!(n > 0);
                for (i, p) in params.iter().enumerate() {
                    let all: Vec<Interval> = e[i * nn..(i + 1) * nn]
                        .iter()
                        .chain(&f[i * d * nn..(i + 1) * d * nn])
                        .chain(&h[i * pairs * nn..(i + 1) * pairs * nn])
                        .copied()
                        .collect();
                    for v in &all {
                        check_valid(*v, "sensitivities")?;
                    }
                    prop_assert_eq!(p.bounded, all.iter().all(|v| v.is_bounded()));
                }
            }
            Err(Error::Shape { .. }) => prop_assert!(n == 0),
            Err(err) => prop_assert!(false, "unexpected error {err}"),
        }
    }
}

// ---------------------------------------------------------------------------
// The remainder bound

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn remainder_bound_bounds_the_series_tail(
        n in prop_oneof![
            3 => 0.0f64..4.0,
            1 => prop::sample::select(vec![0.0, 5e-324, 1e-300, 0.25, 1.0, 10.0, 100.0, 1e300, f64::MAX,
                f64::INFINITY, f64::NAN, -1.0, -0.0]),
            1 => finite(),
        ],
        // known: issue 13 item 3 -- a huge order loops order times: orders stay below 10^5.
        order in prop_oneof![3 => 0usize..60, 1 => 60usize..400, 1 => 400usize..100_000],
    ) {
        let got = no_panic("remainder_bound", || remainder_bound(n, order))?;
        let applies = n >= 0.0 && n.is_finite() && n < (order + 2) as f64;
        match got {
            None => {
                // Either the series bound does not apply or it is not finite.
                if applies && order < 400 && n <= 1.0 {
                    prop_assert!(false, "remainder_bound({n}, {order}) gave None");
                }
            }
            Some(r) => {
                prop_assert!(applies, "remainder_bound({n}, {order}) = {r} where it does not apply");
                prop_assert!(r.is_finite() && r >= 0.0);
                if order < 400 {
                    // n^(K+1) / ((K+1)! (1 - n / (K+2))), exactly.
                    let nq = q(n);
                    let k1 = order + 1;
                    let fact: BigInt = (1..=k1 as u64).map(BigInt::from).product();
                    let pow = num_traits::pow(nq.clone(), k1);
                    let denom = BigRational::from_integer(fact)
                        * (BigRational::one() - nq / BigRational::from_integer(BigInt::from(order + 2)));
                    prop_assert!(q(r) >= pow / denom, "remainder_bound({n:e}, {order}) = {r:e} is too small");
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Hyper-duals: random formulas against exact second-order forward differentiation

#[derive(Clone, Debug)]
enum Op {
    Var(usize),
    Const(Interval),
    Add(usize, usize),
    Sub(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
    Neg(usize),
    AddI(usize, Interval),
    MulI(usize, Interval),
    Recip(usize),
}

/// f, its gradient and its Hessian's pairs at a point, exactly.
#[derive(Clone, Debug)]
struct Exact {
    v: BigRational,
    g: Vec<BigRational>,
    h: Vec<BigRational>,
}

impl Exact {
    fn constant(v: BigRational, d: usize) -> Exact {
        Exact {
            v,
            g: vec![BigRational::zero(); d],
            h: vec![BigRational::zero(); d * (d + 1) / 2],
        }
    }
    fn add(&self, o: &Exact) -> Exact {
        Exact {
            v: &self.v + &o.v,
            g: self.g.iter().zip(&o.g).map(|(a, b)| a + b).collect(),
            h: self.h.iter().zip(&o.h).map(|(a, b)| a + b).collect(),
        }
    }
    fn neg(&self) -> Exact {
        Exact {
            v: -&self.v,
            g: self.g.iter().map(|a| -a).collect(),
            h: self.h.iter().map(|a| -a).collect(),
        }
    }
    fn mul(&self, o: &Exact) -> Exact {
        let d = self.g.len();
        let mut h = Vec::new();
        for j in 0..d {
            for k in j..d {
                let p = pair_index(j, k, d);
                h.push(
                    &self.h[p] * &o.v
                        + &self.g[j] * &o.g[k]
                        + &self.g[k] * &o.g[j]
                        + &self.v * &o.h[p],
                );
            }
        }
        Exact {
            v: &self.v * &o.v,
            g: (0..d)
                .map(|j| &self.g[j] * &o.v + &self.v * &o.g[j])
                .collect(),
            h,
        }
    }
    fn recip(&self) -> Option<Exact> {
        if self.v.is_zero() {
            return None;
        }
        let d = self.g.len();
        let inv = self.v.recip();
        let inv2 = &inv * &inv;
        let inv3 = &inv2 * &inv;
        let two = BigRational::from_integer(2.into());
        let mut h = Vec::new();
        for j in 0..d {
            for k in j..d {
                let p = pair_index(j, k, d);
                h.push(&two * &self.g[j] * &self.g[k] * &inv3 - &self.h[p] * &inv2);
            }
        }
        Some(Exact {
            v: inv,
            g: self.g.iter().map(|g| -(g * &inv2)).collect(),
            h,
        })
    }
}

fn formula(d: usize) -> impl Strategy<Value = Vec<Op>> {
    let iv = bounded_interval_small();
    prop::collection::vec((0u8..11, 0usize..64, 0usize..64, iv), 1..9).prop_map(move |raw| {
        let mut ops: Vec<Op> = (0..d).map(Op::Var).collect();
        for (kind, x, y, c) in raw {
            let (x, y) = (x % ops.len(), y % ops.len());
            ops.push(match kind {
                0 => Op::Const(c),
                1 | 2 => Op::Add(x, y),
                3 => Op::Sub(x, y),
                4 | 5 => Op::Mul(x, y),
                6 => Op::Div(x, y),
                7 => Op::Neg(x),
                8 => Op::AddI(x, c),
                9 => Op::MulI(x, c),
                _ => Op::Recip(x),
            });
            if kind == 6 && x == y {
                ops.pop();
                ops.push(Op::Recip(x));
            }
        }
        ops
    })
}

fn bounded_interval_small() -> impl Strategy<Value = Interval> {
    prop_oneof![
        3 => (-4.0f64..4.0, 0.0f64..1.0).prop_map(|(c, w)| Interval::new(c - w, c + w).unwrap()),
        1 => bounded_interval(),
        1 => prop::sample::select(vec![Interval::ZERO, Interval::ONE]),
    ]
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn hyperduals_contain_the_exact_derivatives(
        d in 1usize..=3,
        ops in (1usize..=3).prop_flat_map(formula),
        boxes in prop::collection::vec(bounded_interval_small(), 3),
        picks in prop::collection::vec(0usize..4, 3),
    ) {
        let ops: Vec<Op> = ops.into_iter().map(|op| match op {
            Op::Var(k) => Op::Var(k % d),
            other => other,
        }).collect();
        let bx: Vec<Interval> = boxes[..d].to_vec();
        let point: Vec<BigRational> = bx.iter().zip(&picks).map(|(x, &p)| {
            let m = members(*x);
            m[p % m.len()].clone()
        }).collect();
        let mut hd: Vec<Option<HyperDual>> = Vec::new();
        let mut ex: Vec<Option<Exact>> = Vec::new();
        for op in &ops {
            let (h, e) = no_panic("hyper-dual", || -> (Option<HyperDual>, Option<Exact>) {
                let g = |k: usize| hd[k].clone();
                let x = |k: usize| ex[k].clone();
                type Binary<'f> = &'f dyn Fn(&HyperDual, &HyperDual) -> Result<HyperDual, Error>;
                let pair = |a: Option<HyperDual>, b: Option<HyperDual>, f: Binary<'_>| {
                    match (a, b) { (Some(a), Some(b)) => f(&a, &b).ok(), _ => None }
                };
                let both = |a: Option<Exact>, b: Option<Exact>, f: &dyn Fn(&Exact, &Exact) -> Option<Exact>| {
                    match (a, b) { (Some(a), Some(b)) => f(&a, &b), _ => None }
                };
                match op {
                    Op::Var(k) => (HyperDual::variable(bx[*k], *k, d).ok(), Some({
                        let mut e = Exact::constant(point[*k].clone(), d);
                        e.g[*k] = BigRational::one();
                        e
                    })),
                    Op::Const(c) => (Some(HyperDual::constant(*c, d)), Some(Exact::constant(q(c.lo()), d))),
                    Op::Add(a, b) => (pair(g(*a), g(*b), &|u, v| u.add(v)), both(x(*a), x(*b), &|u, v| Some(u.add(v)))),
                    Op::Sub(a, b) => (pair(g(*a), g(*b), &|u, v| u.sub(v)), both(x(*a), x(*b), &|u, v| Some(u.add(&v.neg())))),
                    Op::Mul(a, b) => (pair(g(*a), g(*b), &|u, v| u.mul(v)), both(x(*a), x(*b), &|u, v| Some(u.mul(v)))),
                    Op::Div(a, b) => (
                        pair(g(*a), g(*b), &|u, v| u.div(v)),
                        both(x(*a), x(*b), &|u, v| v.recip().map(|r| u.mul(&r))),
                    ),
                    Op::Neg(a) => (g(*a).map(|u| u.neg()), x(*a).map(|u| u.neg())),
                    Op::AddI(a, c) => (g(*a).map(|u| u.add_interval(*c)), x(*a).map(|u| u.add(&Exact::constant(q(c.hi()), d)))),
                    Op::MulI(a, c) => (g(*a).map(|u| u.mul_interval(*c)), x(*a).map(|u| u.mul(&Exact::constant(q(c.lo()), d)))),
                    Op::Recip(a) => (g(*a).and_then(|u| u.recip().ok()), x(*a).and_then(|u| u.recip())),
                }
            })?;
            // An interval value of [0, 0] divides to an error; the exact value is then 0 too.
            if let (None, Some(_)) = (&h, &e)
                && !matches!(op, Op::Div(..) | Op::Recip(..)) {
                    prop_assert!(false, "{op:?} failed on hyper-duals");
                }
            if let (Some(h), Some(e)) = (&h, &e) {
                prop_assert_eq!(h.grad.len(), d);
                prop_assert_eq!(h.hess.len(), d * (d + 1) / 2);
                check_encloses(h.value, std::slice::from_ref(&e.v), &format!("value of {op:?}"))?;
                for j in 0..d {
                    check_encloses(h.grad[j], std::slice::from_ref(&e.g[j]), &format!("d/dp{j} of {op:?}"))?;
                }
                for p in 0..h.hess.len() {
                    check_encloses(h.hess[p], std::slice::from_ref(&e.h[p]), &format!("hessian[{p}] of {op:?}"))?;
                }
            }
            hd.push(h);
            ex.push(e);
        }
        // Mixed sizes and a variable outside are errors, not panics.
        let x = HyperDual::variable(Interval::ONE, 0, d).unwrap();
        let y = HyperDual::constant(Interval::ONE, d + 1);
        prop_assert!(x.add(&y).is_err() && x.mul(&y).is_err() && x.div(&y).is_err() && x.sub(&y).is_err());
        prop_assert!(HyperDual::variable(Interval::ONE, d, d).is_err());
        prop_assert!(HyperDual::constant(Interval::ZERO, d).recip().is_err());
    }
}

// ---------------------------------------------------------------------------
// Taylor models: face bounds and the response

fn pairs_of(d: usize) -> Vec<(usize, usize)> {
    (0..d).flat_map(|j| (j..d).map(move |k| (j, k))).collect()
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn face_bounds_bound_the_model_on_its_face(
        d in 1usize..=3,
        entries in 1usize..=3,
        coef in prop::collection::vec(prop_oneof![4 => -3.0f64..3.0, 1 => finite()], 40),
        r in prop::collection::vec(prop_oneof![3 => 0.0f64..1.0, 1 => Just(0.0)], 3),
        // tau_j = r_j minus the exact offset of an end, so 0 <= tau_j <= r_j (a share here).
        tau in prop::collection::vec(prop_oneof![3 => Just(0.0), 1 => 0.0f64..1e-3, 1 => 0.0f64..=1.0], 6),
        patterns in prop::collection::vec(prop::sample::select(vec![-1.0, 0.0, 0.0, 1.0]), 9),
        lower in any::<bool>(),
        how in (0usize..3, 0usize..4, prop::sample::select(vec![0.0, 1e-3, 0.5]), 1usize..64),
        samples in prop::collection::vec(prop::collection::vec(0.0f64..=1.0, 3), 4),
    ) {
        let np = d * (d + 1) / 2;
        let take = |from: usize, count: usize| coef.iter().cycle().skip(from).take(count).copied().collect::<Vec<f64>>();
        let q0 = take(0, entries);
        let g = take(3, entries * d);
        let c = take(7, entries * np);
        let rem: Vec<f64> = take(13, entries).iter().map(|v| v.abs()).collect();
        let pattern: Vec<f64> = patterns.iter().cycle().take(entries * d).copied().collect();
        let rr = &r[..d];
        let tau_lo: Vec<f64> = (0..d).map(|j| tau[j] * rr[j]).collect();
        let tau_hi: Vec<f64> = (0..d).map(|j| tau[3 + j] * rr[j]).collect();
        let cutoff = vec![if lower { f64::NEG_INFINITY } else { f64::INFINITY }; entries];
        let faces = Faces {
            q0: &q0,
            g: &g,
            c: &c,
            rem: &rem,
            pattern: &pattern,
            r: rr,
            tau: (&tau_lo, &tau_hi),
            cutoff: &cutoff,
        };
        let refinement = Refinement { splits: how.0, refine: how.1, gap: how.2, max_boxes: how.3 };
        let out = no_panic("face_bounds", || face_bounds(&faces, lower, refinement))?;
        prop_assert_eq!(out.bound.len(), entries);
        prop_assert_eq!(out.reach.len(), entries);
        let finite_in = coef.iter().all(|v| v.is_finite()) && rem.iter().all(|v| v.is_finite());
        for e in 0..entries {
            let bound = out.bound[e];
            if !finite_in {
                continue;
            }
            prop_assert!(!bound.is_nan(), "face bound {e} is NaN");
            // The model at points of the face: fixed parameters at their exact ends, at
            // offsets r - tau' for 0 <= tau' <= tau, the free ones anywhere in [-r, r].
            for s in &samples {
                let delta: Vec<BigRational> = (0..d).map(|j| {
                    let pj = pattern[e * d + j];
                    let u = q(s[j]);
                    if pj == 0.0 {
                        q(rr[j]) * (u * BigRational::from_integer(2.into()) - BigRational::one())
                    } else {
                        let t = if pj < 0.0 { tau_lo[j] } else { tau_hi[j] };
                        q(pj) * (q(rr[j]) - q(t) * u)
                    }
                }).collect();
                let mut value = q(q0[e]);
                for j in 0..d {
                    value += q(g[e * d + j]) * &delta[j];
                }
                for (p, &(j, k)) in pairs_of(d).iter().enumerate() {
                    value += q(c[e * np + p]) * &delta[j] * &delta[k];
                }
                if lower {
                    let least = value - q(rem[e]);
                    prop_assert!(bound == f64::NEG_INFINITY || q(bound) <= least,
                        "lower face bound {bound:e} above a value {:e} of the output", least.to_f64().unwrap());
                } else {
                    let most = value + q(rem[e]);
                    prop_assert!(bound == f64::INFINITY || q(bound) >= most,
                        "upper face bound {bound:e} below a value {:e} of the output", most.to_f64().unwrap());
                }
            }
        }
    }
}

/// The exact inverse of an invertible row-major n x n rational matrix (Gauss-Jordan).
fn exact_inverse(m: &[BigRational], n: usize) -> Vec<BigRational> {
    let mut a: Vec<Vec<BigRational>> = (0..n)
        .map(|i| {
            let mut row = m[i * n..(i + 1) * n].to_vec();
            row.extend((0..n).map(|j| {
                if i == j {
                    BigRational::one()
                } else {
                    BigRational::zero()
                }
            }));
            row
        })
        .collect();
    for col in 0..n {
        let pivot = (col..n)
            .find(|&r| !a[r][col].is_zero())
            .expect("invertible");
        a.swap(col, pivot);
        let p = a[col][col].clone();
        for x in a[col].iter_mut() {
            *x = &*x / &p;
        }
        for r in 0..n {
            if r != col && !a[r][col].is_zero() {
                let f = a[r][col].clone();
                let pivot_row = a[col].clone();
                for (x, y) in a[r].iter_mut().zip(&pivot_row) {
                    *x -= &f * y;
                }
            }
        }
    }
    a.into_iter().flat_map(|row| row[n..].to_vec()).collect()
}

/// The smallest float >= x, for x >= 0.
fn round_up(x: BigRational) -> f64 {
    let f = x.to_f64().unwrap();
    if q(f) < x {
        f.next_up()
    } else {
        f
    }
}

/// Found by this suite: a face bound was NaN for finite coefficients above
/// MAX / 2. The slope bound |c_jj| 2 r_j overflows to +inf, and +inf times tau_j = 0
/// (or times r_j = 0) is NaN, which reaches the bound and `reach`.
#[test]
fn face_bounds_of_huge_coefficients_are_not_nan() {
    // The model on the face d = r is 1e308 r^2 = 1e302: the bound must be below it, not NaN.
    let out = one_face_lower_bound(0.0, 1e308, 1.0, 1e-3);
    assert!(
        !out.bound[0].is_nan() && out.bound[0] <= 1e302,
        "bound {:?}",
        out.bound
    );
    assert!(!out.reach[0].is_nan(), "reach {:?}", out.reach);
}

/// The lower face bound of g d + c d^2 over |d| <= r on the face `pattern`
/// (0: d free, +-1: d at that end), without refinement.
fn one_face_lower_bound(g: f64, c: f64, pattern: f64, r: f64) -> ivexpm::taylor::faces::Reached {
    let f = Faces {
        q0: &[0.0],
        g: &[g],
        c: &[c],
        rem: &[0.0],
        pattern: &[pattern],
        r: &[r],
        tau: (&[0.0], &[0.0]),
        cutoff: &[f64::NEG_INFINITY],
    };
    let how = Refinement {
        splits: 0,
        refine: 0,
        gap: 0.0,
        max_boxes: 1,
    };
    face_bounds(&f, true, how)
}

/// Found by this suite at 3000 cases: with a huge square coefficient, the vertex of
/// 1.34e154 d + 1e308 d^2 was lost to the overflow of a^2 and 2 b, and the lower
/// bound came from an end, 1.9e306 above the true minimum, about -0.45.
#[test]
fn face_bounds_find_the_vertex_of_a_huge_quadratic() {
    let out = one_face_lower_bound(1.340_780_792_994_259_7e154, 1e308, 0.0, 0.137);
    // The minimum, -g^2 / (4 c), is about -0.449.
    assert!(out.bound[0] <= -0.449, "bound {:?}", out.bound);
}

proptest! {
    #![proptest_config(config(24))]

    /// Taylor models of exp(A(p) t) X0 with A(p) = c0 + sum_j c1_j d_j + sum_jk c2_jk d_j d_k + E,
    /// |E| <= R, in the basis V = W = I: at sampled d and E, the exact response lies within
    /// rem of the model's polynomial.
    #[test]
    fn taylor_response_contains_the_exact_response(
        n in 1usize..=3,
        d in 1usize..=2,
        q_cols in 1usize..=2,
        coef in prop::collection::vec(-1.0f64..1.0, 64),
        r in prop::collection::vec(prop::sample::select(vec![0.0, 1e-3, 0.05, 0.2]), 2),
        a_rem_scale in prop::sample::select(vec![0.0, 0.0, 1e-9, 1e-3]),
        times in prop::collection::vec(prop::sample::select(vec![0.0, 0.1, 0.25, 0.5, 1.0, 2.0]), 1..4),
        picks in prop::collection::vec(any::<u64>(), 2),
        basis in prop_oneof![Just(None), prop::collection::vec(-0.3f64..0.3, 9).prop_map(Some)],
    ) {
        let mut times = times;
        times.sort_by(f64::total_cmp);
        let pairs = pairs_of(d);
        let nc = 1 + d + pairs.len();
        let b = n * n;
        let scale = |k: usize| match k { 0 => 1.0, k if k <= d => 0.5, _ => 0.1 };
        let a: Vec<f64> = (0..nc * b)
            .map(|i| coef[i % 64] * scale(i / b) * if i / b == 0 { 2.0 } else { 1.0 })
            .collect();
        let a_rem: Vec<f64> = (0..b).map(|i| coef[(i + 17) % 64].abs() * a_rem_scale).collect();
        let eye: Vec<f64> = (0..b).map(|i| if i / n == i % n { 1.0 } else { 0.0 }).collect();
        let zeros = vec![0.0; b];
        let x0: Vec<f64> = (0..n * q_cols).map(|i| coef[(i + 31) % 64]).collect();
        // The basis: V = I + M (diagonally dominant), W = V^-1 rounded to floats, and
        // eps >= |V^-1 - W| from the exact inverse.
        let (v, w, eps) = match &basis {
            None => (eye.clone(), eye.clone(), zeros.clone()),
            Some(m) => {
                let v: Vec<f64> = (0..b).map(|i| eye[i] + m[i]).collect();
                let inv = exact_inverse(&v.iter().map(|&x| q(x)).collect::<Vec<_>>(), n);
                let w: Vec<f64> = inv.iter().map(|x| x.to_f64().unwrap()).collect();
                let eps: Vec<f64> = inv.iter().zip(&w).map(|(x, &f)| round_up((x - q(f)).abs())).collect();
                (v, w, eps)
            }
        };
        let problem = Problem {
            n, q: q_cols, r: &r[..d], a: &a, a_rem: &a_rem, v: (&v, &zeros), w: (&w, &zeros),
            eps: &eps, times: &times, x0: &x0,
        };
        let got = no_panic("taylor::response", || response(&problem))?;
        let out = match got {
            Ok(Some(out)) => out,
            Ok(None) => return Ok(()), // the models could not be found: allowed
            Err(e) => return Err(TestCaseError::fail(format!("taylor::response: {e}"))),
        };
        let k = times.len();
        prop_assert_eq!(out.q0.len(), k * n * q_cols);
        prop_assert_eq!(out.g.len(), k * d * n * q_cols);
        prop_assert_eq!(out.c.len(), k * pairs.len() * n * q_cols);
        prop_assert_eq!(out.rem.len(), k * n * q_cols);
        prop_assert!(out.rem.iter().all(|v| v.is_finite() && *v >= 0.0));
        for &pick in &picks {
            // A point d of the box (a vertex or the centre on each axis) and an E (a corner of |E| <= R).
            let delta: Vec<f64> = (0..d).map(|j| r[j] * [-1.0, 0.0, 1.0][((pick >> (2 * j)) % 3) as usize]).collect();
            let e_sign: Vec<f64> = (0..b).map(|i| [-1.0, 0.0, 1.0][((pick >> (8 + i % 50)) % 3) as usize]).collect();
            let dq: Vec<BigRational> = delta.iter().map(|&v| q(v)).collect();
            let mut am: Vec<BigRational> = (0..b).map(|i| q(a[i]) + q(a_rem[i]) * q(e_sign[i])).collect();
            for j in 0..d {
                for i in 0..b {
                    am[i] += q(a[(1 + j) * b + i]) * &dq[j];
                }
            }
            for (p, &(j, l)) in pairs.iter().enumerate() {
                for i in 0..b {
                    am[i] += q(a[(1 + d + p) * b + i]) * &dq[j] * &dq[l];
                }
            }
            for (ti, &t) in times.iter().enumerate() {
                let x: Vec<BigRational> = am.iter().map(|v| v * q(t)).collect();
                let balls = exp_balls(&x, n, 1150);
                for i in 0..n {
                    for c in 0..q_cols {
                        // The exact response entry exp(A t)[i, :] X0[:, c], as a ball.
                        let mut cen = BigInt::zero();
                        let mut rad = BigInt::zero();
                        for l in 0..n {
                            let xq = units(x0[l * q_cols + c]);
                            cen += &balls[i * n + l].c * &xq;
                            rad += &balls[i * n + l].r * xq.abs();
                        }
                        let cen = BigRational::new(cen, BigInt::one() << (2 * P));
                        let rad = BigRational::new(rad, BigInt::one() << (2 * P));
                        let base = ti * n * q_cols + i * q_cols + c;
                        let mut model = q(out.q0[base]);
                        for (j, dqj) in dq.iter().enumerate() {
                            model += q(out.g[(ti * d + j) * n * q_cols + i * q_cols + c]) * dqj;
                        }
                        for (p, &(j, l)) in pairs.iter().enumerate() {
                            model += q(out.c[(ti * pairs.len() + p) * n * q_cols + i * q_cols + c]) * &dq[j] * &dq[l];
                        }
                        let gap = (&cen - &model).abs() - &rad;
                        prop_assert!(gap <= q(out.rem[base]),
                            "t = {t}, x[{i}, {c}] at d = {delta:?}: the model misses by {:e} > rem {:e}",
                            gap.to_f64().unwrap(), out.rem[base]);
                    }
                }
            }
        }
    }

    #[test]
    fn taylor_response_of_hostile_problems_does_not_panic(
        n in 0usize..=3,
        d in 0usize..=2,
        q_cols in 0usize..=2,
        values in prop::collection::vec(
            prop_oneof![6 => -2.0f64..2.0, 1 => finite(), 1 => Just(f64::NAN), 1 => Just(f64::INFINITY)],
            96,
        ),
        r in prop::collection::vec(prop_oneof![3 => 0.0f64..0.5, 1 => finite(), 1 => Just(f64::NAN)], 2),
        times in prop::collection::vec(prop_oneof![3 => time(), 1 => finite(), 1 => Just(f64::NAN)], 0..4),
        off in prop::collection::vec(0usize..2, 6),
    ) {
        let pairs = d * (d + 1) / 2;
        let b = n * n;
        let take = |from: usize, count: usize| values.iter().cycle().skip(from).take(count).copied().collect::<Vec<f64>>();
        let a = take(0, (1 + d + pairs) * b + off[0]);
        let a_rem = take(5, b + off[1]);
        let v = (take(9, b + off[2]), take(13, b));
        let w = (take(17, b), take(21, b + off[3]));
        let eps = take(25, b + off[4]);
        let x0 = take(29, n * q_cols + off[5]);
        let problem = Problem {
            n,
            q: q_cols,
            r: &r[..d],
            a: &a,
            a_rem: &a_rem,
            v: (&v.0, &v.1),
            w: (&w.0, &w.1),
            eps: &eps,
            times: &times,
            x0: &x0,
        };
        let got = no_panic("taylor::response", || response(&problem))?;
        if let Ok(Some(out)) = got {
            let k = times.len();
            prop_assert_eq!(out.q0.len(), k * n * q_cols);
            prop_assert!(out.rem.iter().all(|v| !v.is_nan() && *v >= 0.0));
        }
    }
}

// ---------------------------------------------------------------------------
// Findings of this suite beyond issue 13: regression tests.

/// The balancing ratio r / c = 1e-170 / 1e170 underflows to 0, so k = i32::MIN (and
/// `-k` overflows: a panic in a debug build); the matrix is balanced to zero and the
/// result is diag(e^-1, e^-2), which misses exp(A) = [[0.514, 2.7e-171], [2.7e169, 0.241]].
#[test]
fn balancing_of_a_badly_scaled_matrix_keeps_the_enclosure() {
    let a = IntervalMatrix::point(&DMatrix::from_row_slice(2, 2, &[-1.0, 1e-170, 1e170, -2.0]))
        .unwrap();
    let e = expm(&a, 1.0, Method::ScalingSquaring, Options::default())
        .unwrap()
        .matrix;
    // exp(A) = D exp(D^-1 A D) D^-1 with D = diag(1, 1e170), at 40 digits (mpmath):
    // (0, 0) = 0.51403666164084..., (1, 1) = 0.24142772397831...
    let around = |x: Interval, v: f64| x.lo() <= v * (1.0 + 1e-13) && v * (1.0 - 1e-13) <= x.hi();
    assert!(
        around(e.get(0, 0), 0.514_036_661_640_84) && around(e.get(1, 1), 0.241_427_723_978_31),
        "{e:?}"
    );
    assert!(
        around(e.get(1, 0), 2.726_089_376_625_3e169)
            && around(e.get(0, 1), 2.726_089_376_625_3e-171),
        "{e:?}"
    );
}

/// Balancing exponents (-1023, 0, -1024, -1024) put factors 2^1024 = +inf into the
/// similarity, and the lane kernels' exact scaling (`LaneMatrix::scale_exact`, which
/// takes any product of a zero as exact) computes 0 * inf = NaN: at t = 0 row 1 of the
/// "identity" holds NaN bounds. Python: `expm(A, 0.0)`, or `simulate` of a system with
/// this augmented matrix, which then fails with "a[6].lo is NaN".
#[test]
fn unbalancing_never_multiplies_zero_by_infinity() {
    let m = [
        0.0, 0.0, 1.0, 0.0, 1e308, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -0.3, 0.0,
    ];
    let a = IntervalMatrix::point(&DMatrix::from_row_slice(4, 4, &m)).unwrap();
    let e = expm(&a, 0.0, Method::ScalingSquaring, Options::default())
        .unwrap()
        .matrix;
    for i in 0..4 {
        for j in 0..4 {
            let x = e.get(i, j);
            assert!(!x.lo().is_nan() && !x.hi().is_nan(), "({i}, {j}) = {x:?}");
            assert!(
                x.contains(if i == j { 1.0 } else { 0.0 }),
                "({i}, {j}) = {x:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------
// Issue 13 item 3: an order beyond MAX_ORDER is refused, not run.

#[test]
fn huge_orders_return_promptly() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let a = IntervalMatrix::point(&DMatrix::from_element(2, 2, 0.5)).unwrap();
        let opts = Options {
            order: Some(1 << 40),
            squarings: None,
        };
        let _ = tx.send(expm(&a, 1.0, Method::Horner, opts).is_err());
    });
    let refused = rx.recv_timeout(std::time::Duration::from_secs(5));
    assert_eq!(
        refused,
        Ok(true),
        "order = 2^40 neither returned nor was refused within 5 s"
    );
}
