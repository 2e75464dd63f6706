//! Kernel timings: interval add/mul, interval matrix products, 4x4 expm
//! (single calls and batches).
//!
//! Run with `cargo bench` from the repository root (this package is a
//! default member of its workspace). Inputs are seeded random matrices with entries of
//! order one and relative radii of 1e-3, so ||A|| is about 1 to 2.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use ivexpm::{expm, expm_batch, Interval, IntervalMatrix, Method, Options};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::hint::black_box;

fn random_matrix(rng: &mut StdRng, n: usize, scale: f64) -> IntervalMatrix {
    let mid = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0) * scale);
    let rad = mid.map(|x| 1e-3 * x.abs());
    IntervalMatrix::new(&(&mid - &rad), &(&mid + &rad)).unwrap()
}

fn intervals(c: &mut Criterion) {
    let mut rng = StdRng::seed_from_u64(1);
    let xs: Vec<Interval> = (0..1024)
        .map(|_| {
            let a: f64 = rng.random_range(-10.0..10.0);
            Interval::new(a, a + rng.random_range(0.0..1.0)).unwrap()
        })
        .collect();
    let mut g = c.benchmark_group("interval");
    g.throughput(Throughput::Elements(1024));
    g.bench_function("add x1024", |b| {
        b.iter(|| xs.iter().fold(Interval::ZERO, |acc, &x| acc + black_box(x)))
    });
    g.bench_function("mul x1024", |b| {
        b.iter(|| {
            xs.windows(2)
                .map(|w| black_box(w[0]) * black_box(w[1]))
                .fold(0.0, |s, z| s + z.hi())
        })
    });
    g.finish();
}

fn products(c: &mut Criterion) {
    let mut rng = StdRng::seed_from_u64(2);
    let mut g = c.benchmark_group("matmul");
    for n in [4, 32] {
        let a = random_matrix(&mut rng, n, 1.0);
        let b = random_matrix(&mut rng, n, 1.0);
        g.bench_function(format!("{n}x{n}"), |bch| {
            bch.iter(|| black_box(&a).mul(black_box(&b)).unwrap())
        });
    }
    let a = random_matrix(&mut rng, 4, 1.0);
    g.bench_function("exact square 4x4", |bch| {
        bch.iter(|| black_box(&a).square().unwrap())
    });
    g.finish();
}

fn exponentials(c: &mut Criterion) {
    let mut rng = StdRng::seed_from_u64(3);
    let a = random_matrix(&mut rng, 4, 0.5);
    let point = IntervalMatrix::point(&a.as_matrix().map(|x| x.mid())).unwrap();
    let mut g = c.benchmark_group("expm 4x4");
    // `expm` on one matrix is the enclosure that a single call from Python
    // runs (`_core.expm_one`, through `expm_batch_into` with one matrix and one
    // time); the rest of that call's time is the bindings' and Python's
    // (benches/compare.py times the whole call and the core call alone).
    for m in [Method::Taylor, Method::Horner, Method::ScalingSquaring] {
        g.bench_function(m.name(), |b| {
            b.iter(|| expm(black_box(&a), 1.0, m, Options::default()).unwrap())
        });
    }
    g.bench_function("scaling_squaring point", |b| {
        b.iter(|| {
            expm(
                black_box(&point),
                1.0,
                Method::ScalingSquaring,
                Options::default(),
            )
            .unwrap()
        })
    });
    let batch: Vec<IntervalMatrix> = (0..1000).map(|_| random_matrix(&mut rng, 4, 0.5)).collect();
    g.throughput(Throughput::Elements(1000));
    g.bench_function("scaling_squaring batch of 1000", |b| {
        b.iter_batched(
            || batch.clone(),
            |mats| expm_batch(&mats, &[1.0], Method::ScalingSquaring, Options::default()).unwrap(),
            BatchSize::LargeInput,
        )
    });
    let flat: Vec<Interval> = batch.iter().flat_map(|m| m.as_slice().to_vec()).collect();
    let mut out = vec![Interval::ZERO; flat.len()];
    g.bench_function("scaling_squaring batch of 1000, flat buffers", |b| {
        b.iter(|| {
            ivexpm::expm_batch_into(
                &flat,
                4,
                &[1.0],
                Method::ScalingSquaring,
                Options::default(),
                &mut out,
            )
            .unwrap()
        })
    });
    g.finish();
}

/// The modal engine's elementary kernels: the narrow sin/cos against the
/// general routine it falls back to (the same call on a wide argument), the
/// narrow exp, and one zonogon range of 7 generators (14 edges).
fn modal(c: &mut Criterion) {
    use ivexpm::engine::complex::CInterval;
    use ivexpm::engine::exponent::zonogon_range;
    use ivexpm::engine::narrow::{exp, sin_cos_narrow};
    use nalgebra::Complex;
    let pts: Vec<Interval> = (0..256)
        .map(|i| Interval::point(0.37 * i as f64 - 40.0).unwrap())
        .collect();
    let wide: Vec<Interval> = pts
        .iter()
        .map(|x| Interval::new(x.lo(), x.lo() + 0.01).unwrap())
        .collect();
    let mut g = c.benchmark_group("modal");
    g.throughput(Throughput::Elements(256));
    g.bench_function("narrow sin_cos x256", |b| {
        b.iter(|| {
            pts.iter()
                .map(|&x| sin_cos_narrow(black_box(x)).1.hi())
                .sum::<f64>()
        })
    });
    g.bench_function("general sin_cos (wide) x256", |b| {
        b.iter(|| {
            wide.iter()
                .map(|&x| sin_cos_narrow(black_box(x)).1.hi())
                .sum::<f64>()
        })
    });
    g.bench_function("narrow exp x256", |b| {
        b.iter(|| {
            pts.iter()
                .map(|&x| exp(black_box(x)).map_or(0.0, |v| v.hi()))
                .sum::<f64>()
        })
    });
    g.finish();
    let gens: Vec<Complex<f64>> = (0..6)
        .map(|k| Complex::new(0.01 * (k as f64 + 1.0), 0.3 * (k as f64 - 2.5)))
        .collect();
    let z0 = CInterval::new(
        Interval::new(-1.0, -0.99).unwrap(),
        Interval::new(3.0, 3.01).unwrap(),
    );
    c.bench_function("modal/zonogon range, 7 generators", |b| {
        b.iter(|| zonogon_range(black_box(z0), black_box(&gens)))
    });
}

criterion_group!(benches, intervals, products, exponentials, modal);
criterion_main!(benches);
