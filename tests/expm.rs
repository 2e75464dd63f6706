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
    extern "C" {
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
