//! The exponential schemes on examples with known hulls, overflow, and overrides.

use ivexpm::{expm, expm_batch, Interval, IntervalMatrix, Method, Options};
use nalgebra::{dmatrix, DMatrix};

fn paper_matrix() -> IntervalMatrix {
    IntervalMatrix::new(
        &dmatrix![-9.0, 0.0; 1.0, 2.0],
        &dmatrix![-7.0, 0.0; 1.0, 2.0],
    )
    .unwrap()
}

/// The exact hull of exp(A) for the paper's §4 example (double-precision ends).
fn paper_hull() -> [[(f64, f64); 2]; 2] {
    let f = |a: f64| (2f64.exp() - a.exp()) / (2.0 - a);
    let e2 = 2f64.exp();
    [
        [((-9f64).exp(), (-7f64).exp()), (0.0, 0.0)],
        [(f(-9.0), f(-7.0)), (e2, e2)],
    ]
}

fn run(a: &IntervalMatrix, t: f64, m: Method) -> IntervalMatrix {
    expm(a, t, m, Options::default()).unwrap().matrix
}

#[test]
fn paper_example_every_scheme_contains_the_hull() {
    let hull = paper_hull();
    for m in [Method::Taylor, Method::Horner, Method::ScalingSquaring] {
        let e = run(&paper_matrix(), 1.0, m);
        for (i, row) in hull.iter().enumerate() {
            for (j, &(lo, hi)) in row.iter().enumerate() {
                let x = e.get(i, j);
                assert!(
                    x.lo() <= lo && hi <= x.hi(),
                    "{m:?} ({i},{j}) {x:?} misses [{lo}, {hi}]"
                );
            }
        }
    }
}

#[test]
fn paper_example_scaling_squaring_is_within_two_percent() {
    let hull = paper_hull();
    let e = run(&paper_matrix(), 1.0, Method::ScalingSquaring);
    for (i, j) in [(0, 0), (1, 0)] {
        let (lo, hi) = hull[i][j];
        let ratio = e.get(i, j).wid() / (hi - lo);
        assert!(ratio <= 1.02, "({i},{j}) width ratio {ratio}");
    }
    // Point entries of the hull: the enclosure stays narrow.
    assert!(e.get(0, 1).wid() <= 1e-9);
    assert!(e.get(1, 1).wid() <= 1e-6 * 2f64.exp());
    // Tighter than the paper's Horner with reduction (n = 18, s = 40).
    assert!(e
        .get(0, 0)
        .subset(Interval::new(-0.000241, 0.000912).unwrap()));
    assert!(e
        .get(1, 0)
        .subset(Interval::new(0.656588, 0.821840).unwrap()));
}

#[test]
fn paper_example_ranking_taylor_horner_scaling() {
    let a = paper_matrix();
    let (t, h, s) = (
        run(&a, 1.0, Method::Taylor),
        run(&a, 1.0, Method::Horner),
        run(&a, 1.0, Method::ScalingSquaring),
    );
    for (i, j) in [(0, 0), (1, 0)] {
        assert!(
            t.get(i, j).wid() > h.get(i, j).wid(),
            "taylor vs horner at ({i},{j})"
        );
        assert!(
            h.get(i, j).wid() > s.get(i, j).wid(),
            "horner vs scaling_squaring at ({i},{j})"
        );
    }
}

#[test]
fn goldsztejn_neumaier_example() {
    // [[0, 1], [0, [-3, -2]]]: exp = [[1, (e^a - 1)/a], [0, e^a]], a in [-3, -2].
    let a = IntervalMatrix::new(
        &dmatrix![0.0, 1.0; 0.0, -3.0],
        &dmatrix![0.0, 1.0; 0.0, -2.0],
    )
    .unwrap();
    let e = run(&a, 1.0, Method::ScalingSquaring);
    let g = |x: f64| ((x).exp() - 1.0) / x;
    let hull = [
        ((1.0, 1.0), (g(-3.0), g(-2.0))),
        ((0.0, 0.0), ((-3f64).exp(), (-2f64).exp())),
    ];
    for (i, row) in hull.iter().enumerate() {
        for (j, &(lo, hi)) in [row.0, row.1].iter().enumerate() {
            let x = e.get(i, j);
            assert!(
                x.lo() <= lo && hi <= x.hi(),
                "({i},{j}) {x:?} misses [{lo}, {hi}]"
            );
            if hi > lo {
                assert!(
                    x.wid() / (hi - lo) <= 1.02,
                    "({i},{j}) ratio {}",
                    x.wid() / (hi - lo)
                );
            }
        }
    }
}

#[test]
fn overflow_gives_infinite_upper_bound_and_no_nan() {
    let a = IntervalMatrix::new(&dmatrix![700.0], &dmatrix![710.0]).unwrap();
    for m in [Method::ScalingSquaring, Method::Horner, Method::Taylor] {
        let e = expm(&a, 2.0, m, Options::default()).unwrap();
        let x = e.matrix.get(0, 0);
        assert_eq!(x.hi(), f64::INFINITY, "{m:?}");
        assert!(!x.lo().is_nan() && !x.hi().is_nan());
        assert!(!e.bounded);
    }
}

#[test]
fn negative_time_and_zero_time() {
    let a = paper_matrix();
    let e = run(&a, -0.5, Method::ScalingSquaring);
    assert!(e.get(0, 0).contains((4.0f64).exp()) && e.get(1, 1).contains((-1.0f64).exp()));
    let z = run(&a, 0.0, Method::ScalingSquaring);
    assert_eq!(z, IntervalMatrix::identity(2));
}

#[test]
fn overrides_that_leave_no_remainder_are_refused_with_a_hint() {
    let a = paper_matrix();
    let err = expm(
        &a,
        1.0,
        Method::Taylor,
        Options {
            order: Some(5),
            squarings: None,
        },
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("order") && msg.contains("use order >= 8"),
        "{msg}"
    );
    let err = expm(
        &a,
        1.0,
        Method::ScalingSquaring,
        Options {
            order: Some(2),
            squarings: Some(1),
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("squarings >= 2"), "{err}");
    let err = expm(
        &a,
        1.0,
        Method::Horner,
        Options {
            order: None,
            squarings: Some(3),
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("squarings"), "{err}");
}

#[test]
fn overrides_that_work_are_used() {
    let e = expm(
        &paper_matrix(),
        1.0,
        Method::ScalingSquaring,
        Options {
            order: Some(18),
            squarings: Some(40),
        },
    )
    .unwrap();
    assert_eq!((e.order, e.squarings), (18, 40));
    assert!(e.matrix.get(0, 0).contains((-8f64).exp()));
}

#[test]
fn non_square_and_non_finite_time_are_refused() {
    let a = IntervalMatrix::point(&DMatrix::from_element(2, 3, 1.0)).unwrap();
    assert!(expm(&a, 1.0, Method::Horner, Options::default()).is_err());
    assert!(expm(
        &paper_matrix(),
        f64::NAN,
        Method::Horner,
        Options::default()
    )
    .is_err());
    assert!(expm(
        &paper_matrix(),
        f64::INFINITY,
        Method::Horner,
        Options::default()
    )
    .is_err());
}

#[test]
fn batch_matches_single_calls() {
    let mats = vec![paper_matrix(), IntervalMatrix::identity(2)];
    let times = [0.25, 1.0, -2.0];
    let out = expm_batch(&mats, &times, Method::ScalingSquaring, Options::default()).unwrap();
    assert_eq!(out.len(), 6);
    for (k, &t) in times.iter().enumerate() {
        for (j, m) in mats.iter().enumerate() {
            let single = expm(m, t, Method::ScalingSquaring, Options::default()).unwrap();
            assert_eq!(out[k * mats.len() + j], single);
        }
    }
}

#[test]
fn unbounded_input_gives_entire_not_nan() {
    let a = IntervalMatrix::new(
        &dmatrix![0.0, f64::NEG_INFINITY; 0.0, 0.0],
        &dmatrix![0.0, 1.0; 0.0, 0.0],
    )
    .unwrap();
    let e = expm(&a, 1.0, Method::ScalingSquaring, Options::default()).unwrap();
    assert!(!e.bounded);
    assert!(e
        .matrix
        .as_slice()
        .iter()
        .all(|x| !x.lo().is_nan() && !x.hi().is_nan()));
}

#[test]
fn overflow_inside_the_squarings_of_a_lane_sized_matrix() {
    // 2x2 and 4x4 use the lane kernels until a bound overflows to +inf; the
    // scalar kernels then take over, and no NaN may appear.
    for n in [2, 4] {
        let lo = DMatrix::from_fn(n, n, |i, j| if i == j { 700.0 } else { -1.0 });
        let hi = DMatrix::from_fn(n, n, |i, j| if i == j { 710.0 } else { 1.0 });
        let a = IntervalMatrix::new(&lo, &hi).unwrap();
        let e = expm(&a, 2.0, Method::ScalingSquaring, Options::default()).unwrap();
        assert!(!e.bounded, "n={n}");
        for x in e.matrix.as_slice() {
            assert!(!x.lo().is_nan() && !x.hi().is_nan(), "n={n}: {x:?}");
        }
        assert_eq!(e.matrix.get(0, 0).hi(), f64::INFINITY);
    }
}

#[test]
fn batch_into_matches_batch_and_refuses_bad_shapes() {
    let mats = vec![
        paper_matrix(),
        IntervalMatrix::identity(2),
        paper_matrix().scale(-0.3),
    ];
    let times = [0.25, 1.0, -2.0];
    let flat: Vec<Interval> = mats.iter().flat_map(|m| m.as_slice().to_vec()).collect();
    let mut out = vec![Interval::ZERO; times.len() * flat.len()];
    let params = ivexpm::expm_batch_into(
        &flat,
        2,
        &times,
        Method::ScalingSquaring,
        Options::default(),
        &mut out,
    )
    .unwrap();
    let reference = expm_batch(&mats, &times, Method::ScalingSquaring, Options::default()).unwrap();
    for (k, r) in reference.iter().enumerate() {
        assert_eq!(&out[4 * k..4 * k + 4], r.matrix.as_slice());
        assert_eq!(
            (params[k].order, params[k].squarings, params[k].bounded),
            (r.order, r.squarings, r.bounded)
        );
    }
    let mut short = vec![Interval::ZERO; 3];
    assert!(ivexpm::expm_batch_into(
        &flat,
        2,
        &times,
        Method::Horner,
        Options::default(),
        &mut short
    )
    .is_err());
    assert!(ivexpm::expm_batch_into(
        &flat[..3],
        2,
        &times,
        Method::Horner,
        Options::default(),
        &mut out
    )
    .is_err());
    assert!(ivexpm::expm_batch_into(
        &flat,
        2,
        &[f64::NAN],
        Method::Horner,
        Options::default(),
        &mut out[..12]
    )
    .is_err());
}

/// A batch over a uniform grid squares the result at t to get the one at 2t
/// (doubling chains). Each result must still contain the exact exponential,
/// here checked against the per-time enclosure it should nearly equal, and
/// methods or overrides without automatic squarings must be unaffected.
#[test]
fn time_grids_reuse_doublings_without_changing_results() {
    use ivexpm::expm_batch_into;
    for n in [3usize, 9] {
        let lo = DMatrix::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.9 - (i == j) as u8 as f64
        });
        let hi = lo.map(|x| x + 0.01);
        let a = IntervalMatrix::new(&lo, &hi).unwrap();
        let times: Vec<f64> = (0..=64).map(|k| k as f64 * 0.125).collect();
        for (method, opts) in [
            (Method::ScalingSquaring, Options::default()),
            (Method::Horner, Options::default()),
            (
                Method::ScalingSquaring,
                Options {
                    order: None,
                    squarings: Some(12),
                },
            ),
        ] {
            let mut out = vec![Interval::ZERO; times.len() * n * n];
            let params = expm_batch_into(a.as_slice(), n, &times, method, opts, &mut out).unwrap();
            for (k, &t) in times.iter().enumerate() {
                let single = expm(&a, t, method, opts).unwrap();
                let block = &out[k * n * n..][..n * n];
                let chained = opts == Options::default() && method == Method::ScalingSquaring;
                if !chained {
                    assert_eq!(block, single.matrix.as_slice(), "n={n} t={t} {method:?}");
                    assert_eq!(params[k].squarings, single.squarings);
                    continue;
                }
                assert!(
                    params[k].squarings.abs_diff(single.squarings) <= 1,
                    "n={n} t={t}"
                );
                for (x, y) in block.iter().zip(single.matrix.as_slice()) {
                    assert!(x.intersection(*y).is_ok(), "n={n} t={t}: {x:?} vs {y:?}");
                    assert!(
                        x.wid() <= 1.01 * y.wid() + 1e-300,
                        "n={n} t={t}: {x:?} vs {y:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn an_order_beyond_the_maximum_is_refused() {
    let opts = Options {
        order: Some(ivexpm::expm::MAX_ORDER + 1),
        squarings: None,
    };
    let err = expm(&paper_matrix(), 1.0, Method::Horner, opts).unwrap_err();
    assert!(err.to_string().contains("exceeds the maximum"), "{err}");
}

#[test]
fn a_triangular_matrix_with_a_large_entry_is_balanced() {
    // Nothing flows into the first state: the (0, 1) entry has no partner to
    // balance against, and must still be scaled down (issue 13, item 8).
    let a = IntervalMatrix::point(&dmatrix![-1.0, 1e12; 0.0, -2.0]).unwrap();
    let e = run(&a, 1.0, Method::ScalingSquaring);
    let exact = 1e12 * ((-1f64).exp() - (-2f64).exp());
    let x = e.get(0, 1);
    assert!(x.lo() <= exact * (1.0 + 1e-14) && exact * (1.0 - 1e-14) <= x.hi());
    assert!(x.wid() <= 1e-12 * exact, "width {}", x.wid());
}

#[test]
fn results_do_not_depend_on_the_rounding_mode_under_the_guard() {
    unsafe extern "C" {
        fn fesetround(mode: i32) -> i32;
        fn fegetround() -> i32;
    }
    #[cfg(target_arch = "x86_64")]
    const DOWNWARD: i32 = 0x400;
    #[cfg(not(target_arch = "x86_64"))]
    const DOWNWARD: i32 = 0x800000;
    let a = paper_matrix();
    let nearest = run(&a, 1.0, Method::ScalingSquaring);
    // SAFETY: the mode is set back to nearest before any other float code of
    // this test runs (the guard inside), and restored to nearest at the end.
    unsafe {
        fesetround(DOWNWARD);
    }
    let directed = {
        let _nearest = ivexpm::fpenv::NearestRounding::new();
        assert!(ivexpm::fpenv::is_nearest());
        run(&a, 1.0, Method::ScalingSquaring)
    };
    let back = unsafe { fegetround() };
    unsafe {
        fesetround(0);
    }
    assert_eq!(back, DOWNWARD, "the guard restores the caller's mode");
    assert_eq!(nearest, directed);
}

#[test]
fn a_requested_interrupt_stops_a_large_exponential() {
    let n = 40;
    let m = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
    let a = IntervalMatrix::point(&m).unwrap();
    let token = ivexpm::interrupt::Interrupt::new();
    let free = token.scope(|| expm(&a, 1.0, Method::ScalingSquaring, Options::default()));
    assert!(free.is_ok());
    token.request();
    let stopped = token.scope(|| expm(&a, 1.0, Method::ScalingSquaring, Options::default()));
    assert_eq!(stopped.unwrap_err(), ivexpm::Error::Interrupted);
    let batch = token.scope(|| {
        expm_batch(
            &[a.clone(), a.clone()],
            &[1.0],
            Method::Horner,
            Options::default(),
        )
    });
    assert_eq!(batch.unwrap_err(), ivexpm::Error::Interrupted);
}

/// exp(A t) of a float matrix in fixed point with `FRAC` fractional bits
/// (Taylor on A t / 2^s with ||A t / 2^s|| <= 2^-10, then s squarings, every
/// product truncated). Its error, about 2^(s - FRAC) amplified by the norms
/// of the squares, is hundreds of bits below any float width: a reference
/// for containment.
mod fixed {
    use num_bigint::BigInt;
    use num_rational::BigRational;
    use num_traits::{One, ToPrimitive, Zero};

    pub const FRAC: usize = 600;

    pub fn fix(x: f64) -> BigInt {
        let r = BigRational::from_float(x).expect("finite")
            * BigRational::from_integer(BigInt::one() << FRAC);
        r.floor().to_integer()
    }

    pub fn fix_ceil(x: f64) -> BigInt {
        let r = BigRational::from_float(x).expect("finite")
            * BigRational::from_integer(BigInt::one() << FRAC);
        r.ceil().to_integer()
    }

    fn mul(a: &[BigInt], b: &[BigInt], n: usize) -> Vec<BigInt> {
        let mut out = vec![BigInt::zero(); n * n];
        for j in 0..n {
            for i in 0..n {
                let mut s = BigInt::zero();
                for k in 0..n {
                    s += &a[i + k * n] * &b[k + j * n];
                }
                out[i + j * n] = s >> FRAC;
            }
        }
        out
    }

    /// Column-major exp(A t), scaled by 2^FRAC.
    pub fn expm(a: &[f64], n: usize, t: f64) -> Vec<BigInt> {
        let ft = fix(t);
        let x: Vec<BigInt> = a.iter().map(|&v| (fix(v) * &ft) >> FRAC).collect();
        let norm = (0..n)
            .map(|i| (0..n).map(|j| a[i + j * n].abs()).sum::<f64>())
            .fold(0.0, f64::max)
            * t.abs();
        let mut s = 10;
        while norm / 2f64.powi(s - 10) > 1.0 {
            s += 1;
        }
        let x: Vec<BigInt> = x.into_iter().map(|v| v >> s as usize).collect();
        let one = BigInt::one() << FRAC;
        let identity = |m: &mut Vec<BigInt>| {
            for i in 0..n {
                m[i + i * n] += &one;
            }
        };
        let mut e = vec![BigInt::zero(); n * n];
        identity(&mut e);
        for k in (1..=60u32).rev() {
            let mut p = mul(&x, &e, n);
            for v in p.iter_mut() {
                *v = &*v / BigInt::from(k);
            }
            identity(&mut p);
            e = p;
        }
        for _ in 0..s {
            e = mul(&e, &e, n);
        }
        e
    }

    /// Whether every entry of `m` (bounds floored and ceiled to fixed point)
    /// contains the reference's, up to 2^-(FRAC - 200).
    pub fn contains(
        m: &ivexpm::IntervalMatrix,
        reference: &[BigInt],
        n: usize,
    ) -> Result<(), String> {
        let tol = BigInt::one() << 200;
        for j in 0..n {
            for i in 0..n {
                let v = m.get(i, j);
                let r = &reference[i + j * n];
                if fix(v.lo()) > r + &tol || fix_ceil(v.hi()) < r - &tol {
                    let approx = r.to_f64().unwrap_or(f64::NAN) / 2f64.powi(FRAC as i32);
                    return Err(format!("({i}, {j}): {v:?} misses {approx:e}"));
                }
            }
        }
        Ok(())
    }
}

/// The paper's nominal MacPherson A (`MacPherson.paper().state_space().A.mid`).
fn macpherson() -> DMatrix<f64> {
    dmatrix![
        0.0, 1.0, 0.0, 0.0;
        -12.043318318697281, 0.0, 7.341281576697991, 1.1492405214984451;
        0.0, 0.0, 0.0, 1.0;
        -22476.004773844055, 0.0, -8447.271960699542, -70.01816453921836
    ]
}

/// The relative width of a point matrix's enclosure: the widest entry over
/// the largest midpoint, and the same for the response to `x0`.
fn relative_widths(e: &IntervalMatrix, x0: &[f64]) -> (f64, f64) {
    let n = e.shape().0;
    let (mut w, mut m) = (0.0f64, 0.0f64);
    let mut worst_state = 0.0f64;
    for i in 0..n {
        let (mut xw, mut xm) = (0.0, 0.0);
        for (j, &x) in x0.iter().enumerate() {
            let v = e.get(i, j);
            w = w.max(v.wid());
            m = m.max(v.mid().abs());
            xw += v.wid() * x.abs();
            xm += v.mid() * x;
        }
        let xm: f64 = xm;
        worst_state = worst_state.max(xw / xm.abs());
    }
    (w / m, worst_state)
}

/// Scaling and squaring alone at the given number of squarings: an explicit
/// override, which the modal path never refines.
fn direct_expm(ia: &IntervalMatrix, t: f64, squarings: u32) -> ivexpm::Expm {
    let opts = Options {
        order: None,
        squarings: Some(squarings),
    };
    expm(ia, t, Method::ScalingSquaring, opts).unwrap()
}

/// A point matrix at ||A t|| ~ 3e5 (the paper's model at 10 s): the modal
/// enclosure contains the exact exponential and is 1e-12 wide, where scaling
/// and squaring alone gave 3.8e-10.
#[test]
fn a_point_matrix_at_a_large_norm_is_enclosed_to_full_precision() {
    let a = macpherson();
    let ia = IntervalMatrix::point(&a).unwrap();
    for t in [10.0, 1.0, 0.37, -0.05] {
        let e = expm(&ia, t, Method::ScalingSquaring, Options::default()).unwrap();
        let reference = fixed::expm(a.as_slice(), 4, t);
        fixed::contains(&e.matrix, &reference, 4).unwrap_or_else(|m| panic!("t = {t}: {m}"));
        let direct = direct_expm(&ia, t, e.squarings);
        for (x, y) in e.matrix.as_slice().iter().zip(direct.matrix.as_slice()) {
            assert!(x.subset(*y), "t = {t}: {x:?} is not inside {y:?}");
        }
        let (matrix, response) = relative_widths(&e.matrix, &[0.1, 0.0, 0.0, 0.0]);
        if t == 10.0 {
            assert!(
                matrix <= 1e-12 && response <= 1e-12,
                "{matrix:e} {response:e}"
            );
            let (before, _) = relative_widths(&direct.matrix, &[0.1, 0.0, 0.0, 0.0]);
            assert!(before > 100.0 * matrix, "{before:e} vs {matrix:e}");
        }
    }
}

/// Sampled point matrices T D T^-1 (real eigenvalues and rotations, stable
/// and growing, n = 1 to 6) at times where ||A t|| is large: every enclosure
/// contains the fixed-point exponential and lies inside scaling and
/// squaring's, and on most the modal path gains digits.
#[test]
fn sampled_point_matrices_contain_the_exact_exponential() {
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    let mut rng = StdRng::seed_from_u64(7);
    let (mut cases, mut better) = (0, 0);
    for case in 0..60 {
        let n = 1 + case % 6;
        let mut d = DMatrix::<f64>::zeros(n, n);
        let mut k = 0;
        while k < n {
            if k + 1 < n && rng.random::<f64>() < 0.6 {
                let (s, w) = (rng.random_range(-3.0..0.3), rng.random_range(0.5..60.0));
                d[(k, k)] = s;
                d[(k + 1, k + 1)] = s;
                d[(k, k + 1)] = w;
                d[(k + 1, k)] = -w;
                k += 2;
            } else {
                d[(k, k)] = rng.random_range(-40.0..0.5);
                k += 1;
            }
        }
        let t0 = DMatrix::from_fn(n, n, |i, j| {
            rng.random_range(-1.0..1.0) + if i == j { 2.0 } else { 0.0 }
        });
        let a = &t0 * d * t0.clone().try_inverse().unwrap();
        let t = [10.0, 3.0, -0.7, 25.0][case % 4];
        let ia = IntervalMatrix::point(&a).unwrap();
        let e = expm(&ia, t, Method::ScalingSquaring, Options::default()).unwrap();
        let reference = fixed::expm(a.as_slice(), n, t);
        fixed::contains(&e.matrix, &reference, n).unwrap_or_else(|m| panic!("case {case}: {m}"));
        let direct = direct_expm(&ia, t, e.squarings);
        fixed::contains(&direct.matrix, &reference, n).unwrap();
        let x0 = vec![1.0; n];
        let (new, _) = relative_widths(&e.matrix, &x0);
        let (old, _) = relative_widths(&direct.matrix, &x0);
        assert!(new <= old, "case {case}");
        if e.squarings >= 6 {
            cases += 1;
            if new < 0.1 * old {
                better += 1;
            }
        }
    }
    assert!(
        cases >= 30 && better * 10 >= cases * 8,
        "{better} of {cases}"
    );
}

/// Where no modal basis verifies (a Jordan block, a repeated rotation, a
/// zero matrix, a stiff triangle) the result is still an enclosure, and no
/// step panics.
#[test]
fn defective_and_repeated_spectra_are_still_enclosed() {
    let r = [[-0.5, 20.0], [-20.0, -0.5]];
    let cases: Vec<DMatrix<f64>> = vec![
        dmatrix![-1.0, 50.0; 0.0, -1.0],
        DMatrix::from_fn(
            4,
            4,
            |i, j| if i / 2 == j / 2 { r[i % 2][j % 2] } else { 0.0 },
        ),
        DMatrix::zeros(3, 3),
        dmatrix![-1000.0, 1.0; 0.0, -0.5],
        dmatrix![0.0, 1.0, 0.0; 0.0, 0.0, 1.0; 0.0, 0.0, 0.0].scale(100.0),
        dmatrix![-64.0],
        dmatrix![3.0, 40.0; -40.0, 3.0],
    ];
    for (c, a) in cases.iter().enumerate() {
        let n = a.nrows();
        for t in [20.0, 2.0, -1.5] {
            let ia = IntervalMatrix::point(a).unwrap();
            let e = expm(&ia, t, Method::ScalingSquaring, Options::default()).unwrap();
            if !e.bounded {
                continue; // e^(+1500): the direct enclosure overflows as well
            }
            let reference = fixed::expm(a.as_slice(), n, t);
            fixed::contains(&e.matrix, &reference, n)
                .unwrap_or_else(|m| panic!("case {c}, t = {t}: {m}"));
        }
    }
}

/// A nearly point matrix (radii 1e-13 of the entries) takes the modal path
/// too: the enclosure contains the exponential of its corners.
#[test]
fn a_nearly_point_matrix_contains_its_corners() {
    let a = macpherson();
    let lo = a.map(|v| v - 1e-13 * v.abs());
    let hi = a.map(|v| v + 1e-13 * v.abs());
    let ia = IntervalMatrix::new(&lo, &hi).unwrap();
    let e = expm(&ia, 10.0, Method::ScalingSquaring, Options::default()).unwrap();
    for m in [&lo, &hi, &a] {
        let reference = fixed::expm(m.as_slice(), 4, 10.0);
        fixed::contains(&e.matrix, &reference, 4).unwrap();
    }
}

/// One matrix at one time through `expm_one_into` is the batch of one, bit
/// for bit, parameters included; a wrong shape or time is an error.
#[test]
fn one_matrix_at_one_time_is_the_batch_of_one() {
    use ivexpm::{expm_batch_into, expm_one_into};
    for n in 1usize..=10 {
        let lo = DMatrix::from_fn(n, n, |i, j| {
            ((i * 5 + j * 3) % 7) as f64 * 0.2 - 0.6 - (i == j) as u8 as f64
        });
        let hi = lo.map(|x| x + 1e-3 * (1.0 + x.abs()));
        let a = IntervalMatrix::new(&lo, &hi).unwrap();
        for method in [Method::Taylor, Method::Horner, Method::ScalingSquaring] {
            for t in [0.0, 0.3, 1.0, -2.5] {
                let opts = Options::default();
                let mut one = vec![Interval::ZERO; n * n];
                let mut batch = vec![Interval::ZERO; n * n];
                let p = expm_one_into(a.as_slice(), n, t, method, opts, &mut one).unwrap();
                let q = expm_batch_into(a.as_slice(), n, &[t], method, opts, &mut batch).unwrap();
                assert_eq!(one, batch, "n={n} t={t} {method:?}");
                assert_eq!(
                    (p.order, p.squarings, p.bounded),
                    (q[0].order, q[0].squarings, q[0].bounded)
                );
            }
        }
    }
    let a = paper_matrix();
    let mut out = vec![Interval::ZERO; 4];
    let m = Method::ScalingSquaring;
    assert!(expm_one_into(a.as_slice(), 2, f64::NAN, m, Options::default(), &mut out).is_err());
    assert!(expm_one_into(a.as_slice(), 3, 1.0, m, Options::default(), &mut out).is_err());
    assert!(expm_one_into(a.as_slice(), 2, 1.0, m, Options::default(), &mut out[..3]).is_err());
}
