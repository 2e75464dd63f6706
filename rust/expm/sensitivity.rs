//! Exponentials with their directional derivatives, sharing the work.
//!
//! For a direction `A_j`, the derivative of `exp(A t)` along `A_j` is the
//! upper right block of `exp([[A, A_j], [0, A]] t)`. Enclosing that 2n x 2n
//! block matrix costs about eight n x n exponentials, and `d` directions
//! repeat the `exp(A t)` part `d` times. The block structure survives every
//! step of Horner and of squaring: with `M = [[E, F], [0, E]]`,
//!
//! ```text
//! M^2 = [[E^2, E F + F E], [0, E^2]],
//! ```
//!
//! so one exact square of `E` serves all directions, and each direction adds
//! the upper right block only. That block is evaluated as the 2n x 2n exact
//! square evaluates it, as a single-use expression per entry:
//! `F_ij (E_ii + E_jj) + sum_{k != i} E_ik F_kj + sum_{k != j} F_ik E_kj`,
//! so nothing is lost against the full block exponential, at about a third of
//! its cost per direction.
//!
//! The truncation remainder of each block comes from the norm of `[X Y_j]`
//! (the top rows of the block, which dominate the bottom ones), and the one of
//! `exp(X)` from the norm of `X`.

use super::{choose, norm_rad, remainder_bound, ExpmParams, Method, Options};
use crate::error::Error;
use crate::interval::Interval;
use crate::lanes::LaneMatrix;
use crate::matrix::{mul_into_outward, norm_inf_upper, square_into_outward};
use crate::policy::{Outward, Policy};
use crate::round::exp2i;

/// Enclosures of `exp(A t)` (n x n) and of the upper right blocks of
/// `exp([[A, A_j], [0, A]] t)` for each of the `d` directions in `dirs`
/// (column-major n x n matrices one after another), written to `e` and `f`.
pub(crate) fn enclose_sensitivities(
    a: &[Interval],
    dirs: &[Interval],
    n: usize,
    t: f64,
    e: &mut [Interval],
    f: &mut [Interval],
) -> Result<ExpmParams, Error> {
    let nn = n * n;
    let d = dirs.len() / nn;
    let x: Vec<Interval> = a.iter().map(|v| v.scale(t)).collect();
    let y: Vec<Interval> = dirs.iter().map(|v| v.scale(t)).collect();
    // Norm and radius of the widest block's top rows [X Y_j].
    let top = |x: &[Interval], y_j: &[Interval]| [x, y_j].concat();
    let mut norm = norm_inf_upper(&x, n, n);
    let mut rad = norm_rad(&x, n);
    for y_j in y.chunks(nn) {
        let rows = top(&x, y_j);
        norm = crate::policy::max(norm, norm_inf_upper(&rows, n, 2 * n));
        rad = crate::policy::max(rad, norm_rad_rect(&rows, n, 2 * n));
    }
    let unbounded = |e: &mut [Interval], f: &mut [Interval]| {
        e.fill(Interval::ENTIRE);
        f.fill(Interval::ENTIRE);
        Ok(ExpmParams {
            order: 0,
            squarings: 0,
            bounded: false,
        })
    };
    let Some((order, squarings)) = choose(norm, rad, Method::ScalingSquaring, Options::default())?
    else {
        return unbounded(e, f);
    };
    let scale = exp2i(-(squarings as i32));
    let x: Vec<Interval> = x.iter().map(|v| v.scale(scale)).collect();
    let y: Vec<Interval> = y.iter().map(|v| v.scale(scale)).collect();
    let Some(rho_e) = remainder_bound(norm_inf_upper(&x, n, n), order) else {
        return unbounded(e, f);
    };
    let mut rho_f = Vec::with_capacity(d);
    for y_j in y.chunks(nn) {
        match remainder_bound(norm_inf_upper(&top(&x, y_j), n, 2 * n), order) {
            Some(r) => rho_f.push(r),
            None => return unbounded(e, f),
        }
    }

    // Horner on the block: H <- (X/k) H + I and G_j <- (X/k) G_j + (Y_j/k) H.
    let divided = |m: &[Interval], k: usize| -> Vec<Interval> {
        if k == 1 {
            return m.to_vec();
        }
        m.iter()
            .map(|v| Outward::div_positive(*v, k as f64))
            .collect()
    };
    let mut h = divided(&x, order.max(1));
    let mut g = divided(&y, order.max(1));
    if order == 0 {
        h.fill(Interval::ZERO);
        g.fill(Interval::ZERO);
    }
    add_identity(&mut h, n);
    let mut prod = vec![Interval::ZERO; nn];
    let mut tmp = vec![Interval::ZERO; nn];
    for k in (1..order).rev() {
        let xk = divided(&x, k);
        let yk = divided(&y, k);
        for j in 0..d {
            let gj = &mut g[j * nn..][..nn];
            mul_into_outward(&xk, gj, &mut prod, n);
            mul_into_outward(&yk[j * nn..][..nn], &h, &mut tmp, n);
            for ((out, p), q) in gj.iter_mut().zip(&prod).zip(&tmp) {
                *out = Outward::add(*p, *q);
            }
        }
        mul_into_outward(&xk, &h, &mut prod, n);
        add_identity(&mut prod, n);
        std::mem::swap(&mut h, &mut prod);
    }
    add_radius(&mut h, rho_e);
    for (gj, &r) in g.chunks_mut(nn).zip(&rho_f) {
        add_radius(gj, r);
    }

    let mut next_g = vec![Interval::ZERO; g.len()];
    for _ in 0..squarings {
        for (gj, out) in g.chunks(nn).zip(next_g.chunks_mut(nn)) {
            upper_right_square(&h, gj, out, n);
        }
        square_into_outward(&h, &mut prod, n);
        std::mem::swap(&mut h, &mut prod);
        std::mem::swap(&mut g, &mut next_g);
    }
    e.copy_from_slice(&h);
    f.copy_from_slice(&g);
    Ok(ExpmParams {
        order,
        squarings,
        bounded: h.iter().chain(&g).all(|v| v.is_bounded()),
    })
}

fn add_identity(m: &mut [Interval], n: usize) {
    for i in 0..n {
        m[i + i * n] = Outward::add(m[i + i * n], Interval::ONE);
    }
}

fn add_radius(m: &mut [Interval], rho: f64) {
    if rho > 0.0 {
        let r = Interval::from_bounds(-rho, rho);
        for v in m.iter_mut() {
            *v = Outward::add(*v, r);
        }
    }
}

/// A floating-point estimate of the largest row sum of radii of an n x p matrix.
fn norm_rad_rect(x: &[Interval], n: usize, p: usize) -> f64 {
    (0..n)
        .map(|i| {
            (0..p)
                .map(|j| 0.5 * (x[i + j * n].hi() - x[i + j * n].lo()))
                .sum::<f64>()
        })
        .fold(0.0, crate::policy::max)
}

/// The upper right block of the exact square of `[[e, f], [0, e]]` into
/// `out`: in lanes for the small sizes with finite bounds, else entry by entry.
fn upper_right_square(e: &[Interval], f: &[Interval], out: &mut [Interval], n: usize) {
    if !lane_upper_right_square(e, f, out, n) {
        upper_right_square_scalar(e, f, out, n);
    }
}

macro_rules! lane_sizes {
    ($($n:literal => $name:ident),*) => {
        $(
            cpu_dispatched! { ["avx2", "fma"],
                fn $name(e: &[Interval], f: &[Interval], out: &mut [Interval]) -> bool {
                    let (e, f) = (LaneMatrix::<$n>::load(e), LaneMatrix::<$n>::load(f));
                    if !(e.is_bounded() && f.is_bounded()) {
                        return false;
                    }
                    LaneMatrix::upper_right_square(&e, &f).0.store(out);
                    true
                }
            }
        )*

        /// Whether the lane kernel took it (sizes 2 to 9, finite bounds).
        fn lane_upper_right_square(e: &[Interval], f: &[Interval], out: &mut [Interval], n: usize) -> bool {
            match n {
                $($n => $name(e, f, out),)*
                _ => false,
            }
        }
    };
}

lane_sizes! { 2 => ur2, 3 => ur3, 4 => ur4, 5 => ur5, 6 => ur6, 7 => ur7, 8 => ur8, 9 => ur9 }

cpu_dispatched! { "fma",
fn upper_right_square_scalar(e: &[Interval], f: &[Interval], out: &mut [Interval], n: usize) {
    for j in 0..n {
        for i in 0..n {
            let mut acc = Outward::mul(f[i + j * n], Outward::add(e[i + i * n], e[j + j * n]));
            for k in 0..n {
                if k != i {
                    acc = Outward::add(acc, Outward::mul(e[i + k * n], f[k + j * n]));
                }
                if k != j {
                    acc = Outward::add(acc, Outward::mul(f[i + k * n], e[k + j * n]));
                }
            }
            out[i + j * n] = acc;
        }
    }
}
}

#[cfg(test)]
mod tests {
    use super::super::enclose_into;
    use super::*;

    /// Against the full 2n x 2n block exponential: both are enclosures, the
    /// structured one is computed the same way, so they nearly coincide.
    #[test]
    fn matches_the_block_exponential() {
        let n = 3;
        let a: Vec<Interval> = [-2.0, 1.0, 0.3, 0.5, -1.0, 0.2, -0.4, 0.7, -3.0]
            .iter()
            .map(|&m: &f64| Interval::new(m - 0.01 * m.abs(), m + 0.01 * m.abs()).unwrap())
            .collect();
        let dirs: Vec<Interval> = (0..2 * n * n)
            .map(|k| Interval::new(0.1 * k as f64 - 0.5, 0.1 * k as f64 - 0.49).unwrap())
            .collect();
        for t in [0.1, 1.0, 4.0] {
            let mut e = vec![Interval::ZERO; n * n];
            let mut f = vec![Interval::ZERO; 2 * n * n];
            enclose_sensitivities(&a, &dirs, n, t, &mut e, &mut f).unwrap();
            for j in 0..2 {
                let mut block = vec![Interval::ZERO; 4 * n * n];
                for c in 0..n {
                    for r in 0..n {
                        block[r + c * 2 * n] = a[r + c * n];
                        block[(r + n) + (c + n) * 2 * n] = a[r + c * n];
                        block[r + (c + n) * 2 * n] = dirs[j * n * n + r + c * n];
                    }
                }
                let mut full = vec![Interval::ZERO; 4 * n * n];
                enclose_into(
                    &block,
                    2 * n,
                    t,
                    Method::ScalingSquaring,
                    Options::default(),
                    &mut full,
                )
                .unwrap();
                for c in 0..n {
                    for r in 0..n {
                        let ours = f[j * n * n + r + c * n];
                        let theirs = full[r + (c + n) * 2 * n];
                        let both = ours.intersection(theirs);
                        assert!(both.is_ok(), "t={t} ({r},{c}): {ours:?} vs {theirs:?}");
                        assert!(
                            ours.wid() <= 1.05 * theirs.wid() + 1e-12,
                            "t={t}: {ours:?} vs {theirs:?}"
                        );
                        let ee = e[r + c * n];
                        assert!(ee.intersection(full[r + c * 2 * n]).is_ok());
                    }
                }
            }
        }
    }

    fn q(x: f64) -> num_rational::BigRational {
        num_rational::BigRational::from_float(x).unwrap()
    }

    fn exact_mul(
        a: Interval,
        b: Interval,
    ) -> (num_rational::BigRational, num_rational::BigRational) {
        let c = [
            q(a.lo()) * q(b.lo()),
            q(a.lo()) * q(b.hi()),
            q(a.hi()) * q(b.lo()),
            q(a.hi()) * q(b.hi()),
        ];
        (
            c.iter().min().unwrap().clone(),
            c.iter().max().unwrap().clone(),
        )
    }

    /// The lane and scalar kernels of the upper right block both contain the
    /// exact value of each entry's expression, computed in rationals.
    #[test]
    fn upper_right_square_contains_the_exact_entries() {
        let mut seed = 5u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in 1..=10 {
            for scale in [1.0, 1e-170, 1e120] {
                let mut m = || {
                    (0..n * n)
                        .map(|_| {
                            let (c, r) = (rnd() * scale, rnd().abs() * 0.3 * scale);
                            Interval::new(c - r, c + r).unwrap()
                        })
                        .collect::<Vec<_>>()
                };
                let (e, f) = (m(), m());
                let mut lane = vec![Interval::ZERO; n * n];
                let mut scalar = vec![Interval::ZERO; n * n];
                upper_right_square(&e, &f, &mut lane, n);
                upper_right_square_scalar(&e, &f, &mut scalar, n);
                for j in 0..n {
                    for i in 0..n {
                        let d = Interval::from_bounds(e[i + i * n].lo(), e[i + i * n].hi());
                        let djj = e[j + j * n];
                        let (slo, shi) = (q(d.lo()) + q(djj.lo()), q(d.hi()) + q(djj.hi()));
                        let fij = f[i + j * n];
                        let corners = [
                            q(fij.lo()) * &slo,
                            q(fij.lo()) * &shi,
                            q(fij.hi()) * &slo,
                            q(fij.hi()) * &shi,
                        ];
                        let mut lo = corners.iter().min().unwrap().clone();
                        let mut hi = corners.iter().max().unwrap().clone();
                        for k in 0..n {
                            if k != i {
                                let (l, h) = exact_mul(e[i + k * n], f[k + j * n]);
                                lo += l;
                                hi += h;
                            }
                            if k != j {
                                let (l, h) = exact_mul(f[i + k * n], e[k + j * n]);
                                lo += l;
                                hi += h;
                            }
                        }
                        for (what, got) in
                            [("lane", lane[i + j * n]), ("scalar", scalar[i + j * n])]
                        {
                            assert!(
                                q(got.lo()) <= lo && hi <= q(got.hi()),
                                "{what} n={n} scale={scale:e} ({i},{j}): {got:?}"
                            );
                        }
                    }
                }
            }
        }
    }
}
