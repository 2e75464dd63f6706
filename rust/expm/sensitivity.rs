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
use crate::policy::{max, Outward, Policy};
use crate::round::exp2i;

/// Where [`enclose_sensitivities`] writes: `exp(A t)` (n x n), the first
/// derivatives (d blocks), and, when second derivatives were given, the
/// second ones (one block per pair j <= k, in the order (0,0), (0,1), ...).
pub(crate) struct Outputs<'a> {
    pub(crate) e: &'a mut [Interval],
    pub(crate) f: &'a mut [Interval],
    pub(crate) h: &'a mut [Interval],
}

/// Enclosures of `exp(A t)`, of its derivatives `F_j` along the directions
/// `A_j` in `dirs` (upper right blocks of `exp([[A, A_j], [0, A]] t)`), and,
/// if `seconds` holds the second derivatives `A_jk` of A (pairs j <= k), of
/// the second derivatives
///
/// ```text
/// H_jk = [exp([[A, A_j, A_jk], [0, A, A_k], [0, 0, A]] t)]_13
///      + [exp([[A, A_k, 0], [0, A, A_j], [0, 0, A]] t)]_13,
/// ```
///
/// (for j = k this is twice the first corner with `A_jj / 2`, the same value).
/// With `M = [[E, F, G], [0, E, F'], [0, 0, E]]`, the corner of `M^2` is
/// `E G + G E + F F'`, so the sum of the two corners follows
/// `S <- E S + S E + F_j F_k + F_k F_j`, and Horner likewise.
///
/// `outs[i]` receives the results at `t 2^i`: each is one more squaring of
/// the previous one (see [`super::expm_sensitivities_into`]).
pub(crate) fn enclose_sensitivities(
    a: &[Interval],
    dirs: &[Interval],
    seconds: &[Interval],
    n: usize,
    t: f64,
    outs: Vec<Outputs<'_>>,
) -> Result<Vec<ExpmParams>, Error> {
    let nn = n * n;
    let d = dirs.len() / nn;
    let pairs: Vec<(usize, usize)> = if seconds.is_empty() {
        Vec::new()
    } else {
        (0..d).flat_map(|j| (j..d).map(move |k| (j, k))).collect()
    };
    let scaled =
        |m: &[Interval], c: f64| -> Vec<Interval> { m.iter().map(|v| v.scale(c)).collect() };
    let (x, y, z) = (scaled(a, t), scaled(dirs, t), scaled(seconds, t));
    // Row norms of the block matrices' rows: [X Y_j] and [X Y_j Z_jk].
    let rows_norm = |parts: &[&[Interval]]| norm_inf_upper(&parts.concat(), n, parts.len() * n);
    let rows_rad = |parts: &[&[Interval]]| norm_rad(&parts.concat(), n, parts.len() * n);
    let norms = |x: &[Interval], y: &[Interval], z: &[Interval]| {
        let first: Vec<f64> = (0..d)
            .map(|j| rows_norm(&[x, &y[j * nn..][..nn]]))
            .collect();
        let second: Vec<(f64, f64)> = pairs
            .iter()
            .enumerate()
            .map(|(p, &(j, k))| {
                let top = rows_norm(&[x, &y[j * nn..][..nn], &z[p * nn..][..nn]]);
                (max(top, first[k]), max(first[j], first[k]))
            })
            .collect();
        (norm_inf_upper(x, n, n), first, second)
    };
    let (nx, nf, ns) = norms(&x, &y, &z);
    let mut norm = nx;
    let mut rad = norm_rad(&x, n, n);
    for j in 0..d {
        norm = max(norm, nf[j]);
        rad = max(rad, rows_rad(&[&x, &y[j * nn..][..nn]]));
    }
    for (p, &(j, _)) in pairs.iter().enumerate() {
        norm = max(norm, ns[p].0);
        rad = max(rad, rows_rad(&[&x, &y[j * nn..][..nn], &z[p * nn..][..nn]]));
    }
    let unbounded = |outs: Vec<Outputs<'_>>| {
        Ok(outs
            .into_iter()
            .map(|o| {
                o.e.fill(Interval::ENTIRE);
                o.f.fill(Interval::ENTIRE);
                o.h.fill(Interval::ENTIRE);
                ExpmParams {
                    order: 0,
                    squarings: 0,
                    bounded: false,
                }
            })
            .collect())
    };
    let Some((order, squarings)) =
        choose(norm, rad, 0.0, Method::ScalingSquaring, Options::default())?
    else {
        return unbounded(outs);
    };
    let c = exp2i(-(squarings as i32));
    let (x, y, z) = (scaled(&x, c), scaled(&y, c), scaled(&z, c));
    let (nx, nf, ns) = norms(&x, &y, &z);
    let rho = |v: f64| remainder_bound(v, order);
    let (Some(rho_e), Some(rho_f), Some(rho_s)) = (
        rho(nx),
        nf.iter().map(|&v| rho(v)).collect::<Option<Vec<f64>>>(),
        ns.iter()
            .map(|&(v1, v2)| Some(crate::round::add_up(rho(v1)?, rho(v2)?)))
            .collect::<Option<Vec<f64>>>(),
    ) else {
        return unbounded(outs);
    };

    // Horner, from the innermost level I + X/K (with G_j = Y_j/K, S = Z/K):
    // S <- (X S + Y_j G_k + Y_k G_j + Z H)/k, G_j <- (X G_j + Y_j H)/k and
    // H <- X H/k + I, each sum divided once.
    let divided = |m: &mut [Interval], k: usize| {
        if k > 1 {
            for v in m.iter_mut() {
                *v = Outward::div_positive(*v, k as f64);
            }
        }
    };
    let top = order.max(1);
    let (mut h, mut g, mut s) = (x.clone(), y.clone(), z.clone());
    if order == 0 {
        h.fill(Interval::ZERO);
        g.fill(Interval::ZERO);
        s.fill(Interval::ZERO);
    }
    divided(&mut h, top);
    divided(&mut g, top);
    divided(&mut s, top);
    add_identity(&mut h, n);
    let mut prod = vec![Interval::ZERO; nn];
    let accumulate =
        |acc: &mut [Interval], a: &[Interval], b: &[Interval], prod: &mut [Interval]| {
            mul_into_outward(a, b, prod, n);
            for (o, p) in acc.iter_mut().zip(prod.iter()) {
                *o = Outward::add(*o, *p);
            }
        };
    let mut next_s = vec![Interval::ZERO; s.len()];
    let mut next_g = vec![Interval::ZERO; g.len()];
    for k in (1..order).rev() {
        for (p, &(j, l)) in pairs.iter().enumerate() {
            let acc = &mut next_s[p * nn..][..nn];
            mul_into_outward(&x, &s[p * nn..][..nn], acc, n);
            accumulate(acc, &y[j * nn..][..nn], &g[l * nn..][..nn], &mut prod);
            accumulate(acc, &y[l * nn..][..nn], &g[j * nn..][..nn], &mut prod);
            accumulate(acc, &z[p * nn..][..nn], &h, &mut prod);
            divided(acc, k);
        }
        for j in 0..d {
            let acc = &mut next_g[j * nn..][..nn];
            mul_into_outward(&x, &g[j * nn..][..nn], acc, n);
            accumulate(acc, &y[j * nn..][..nn], &h, &mut prod);
            divided(acc, k);
        }
        mul_into_outward(&x, &h, &mut prod, n);
        divided(&mut prod, k);
        add_identity(&mut prod, n);
        std::mem::swap(&mut h, &mut prod);
        std::mem::swap(&mut s, &mut next_s);
        std::mem::swap(&mut g, &mut next_g);
    }
    add_radius(&mut h, rho_e);
    for (gj, &r) in g.chunks_mut(nn).zip(&rho_f) {
        add_radius(gj, r);
    }
    for (sp, &r) in s.chunks_mut(nn).zip(&rho_s) {
        add_radius(sp, r);
    }

    let mut square = |h: &mut Vec<Interval>, g: &mut Vec<Interval>, s: &mut Vec<Interval>| {
        for (p, &(j, l)) in pairs.iter().enumerate() {
            let cross = (&g[j * nn..][..nn], &g[l * nn..][..nn]);
            upper_right_square(
                h,
                &s[p * nn..][..nn],
                Some(cross),
                &mut next_s[p * nn..][..nn],
                n,
            );
        }
        for (gj, o) in g.chunks(nn).zip(next_g.chunks_mut(nn)) {
            upper_right_square(h, gj, None, o, n);
        }
        square_into_outward(h, &mut prod, n);
        std::mem::swap(h, &mut prod);
        std::mem::swap(g, &mut next_g);
        std::mem::swap(s, &mut next_s);
    };
    for _ in 0..squarings {
        square(&mut h, &mut g, &mut s);
    }
    let mut params = Vec::with_capacity(outs.len());
    for (i, o) in outs.into_iter().enumerate() {
        if i > 0 {
            square(&mut h, &mut g, &mut s);
        }
        o.e.copy_from_slice(&h);
        o.f.copy_from_slice(&g);
        o.h.copy_from_slice(&s);
        params.push(ExpmParams {
            order,
            squarings: squarings + i as u32,
            bounded: h.iter().chain(&g).chain(&s).all(|v| v.is_bounded()),
        });
    }
    Ok(params)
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

type Cross<'a> = Option<(&'a [Interval], &'a [Interval])>;

/// The upper right block of the exact square of `[[e, f], [0, e]]`, plus
/// `a b + b a` for `cross = (a, b)`, into `out`: in lanes for the small
/// sizes with finite bounds, else entry by entry.
fn upper_right_square(
    e: &[Interval],
    f: &[Interval],
    cross: Cross<'_>,
    out: &mut [Interval],
    n: usize,
) {
    if !lane_upper_right_square(e, f, cross, out, n) {
        upper_right_square_scalar(e, f, cross, out, n);
    }
}

macro_rules! lane_sizes {
    ($($n:literal => $name:ident),*) => {
        $(
            cpu_only! { ["avx2", "fma"],
                fn $name(e: &[Interval], f: &[Interval], cross: Cross<'_>, out: &mut [Interval]) -> bool {
                    let (e, f) = (LaneMatrix::<$n>::load(e), LaneMatrix::<$n>::load(f));
                    let cross = cross.map(|(a, b)| (LaneMatrix::<$n>::load(a), LaneMatrix::<$n>::load(b)));
                    if !(e.is_bounded() && f.is_bounded()) {
                        return false;
                    }
                    if let Some((a, b)) = &cross {
                        if !(a.is_bounded() && b.is_bounded()) {
                            return false;
                        }
                    }
                    let cross = cross.as_ref().map(|(a, b)| (a, b));
                    LaneMatrix::upper_right_square(&e, &f, cross).0.store(out);
                    true
                }
            }
        )*

        /// Whether the lane kernel took it (sizes 2 to 9, finite bounds).
        fn lane_upper_right_square(e: &[Interval], f: &[Interval], cross: Cross<'_>, out: &mut [Interval], n: usize) -> bool {
            match n {
                $($n => $name(e, f, cross, out).unwrap_or(false),)*
                _ => false,
            }
        }
    };
}

lane_sizes! { 2 => ur2, 3 => ur3, 4 => ur4, 5 => ur5, 6 => ur6, 7 => ur7, 8 => ur8, 9 => ur9 }

cpu_dispatched! { "fma",
fn upper_right_square_scalar(e: &[Interval], f: &[Interval], cross: Cross<'_>, out: &mut [Interval], n: usize) {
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
                if let Some((a, b)) = cross {
                    acc = Outward::add(acc, Outward::mul(a[i + k * n], b[k + j * n]));
                    acc = Outward::add(acc, Outward::mul(b[i + k * n], a[k + j * n]));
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
    use crate::matrix::tests::{exact_mul, q};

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
            enclose_sensitivities(
                &a,
                &dirs,
                &[],
                n,
                t,
                vec![Outputs {
                    e: &mut e,
                    f: &mut f,
                    h: &mut [],
                }],
            )
            .unwrap();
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
                    &mut [&mut full[..]],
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
                upper_right_square(&e, &f, None, &mut lane, n);
                upper_right_square_scalar(&e, &f, None, &mut scalar, n);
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

    /// The second derivatives against the two 3n x 3n block exponentials
    /// whose corners they sum (both enclosures, computed alike).
    #[test]
    fn second_derivatives_match_the_block_exponentials() {
        let n = 2;
        let nn = n * n;
        let iv = |m: f64, r: f64| Interval::new(m - r, m + r).unwrap();
        let a: Vec<Interval> = [-1.0, 2.0, -0.5, -0.7]
            .iter()
            .map(|&m| iv(m, 0.01))
            .collect();
        let dirs: Vec<Interval> = [0.3, -0.2, 0.1, 0.4, -0.1, 0.2, 0.5, 0.1]
            .iter()
            .map(|&m| iv(m, 0.001))
            .collect();
        let seconds: Vec<Interval> = (0..3 * nn)
            .map(|k| iv(0.05 * k as f64 - 0.2, 0.002))
            .collect();
        let put = |m: &mut [Interval], src: &[Interval], bi: usize, bj: usize, scale: f64| {
            for c in 0..n {
                for r in 0..n {
                    m[(bi * n + r) + (bj * n + c) * 3 * n] = src[r + c * n].scale(scale);
                }
            }
        };
        for t in [0.2, 1.5] {
            let mut e = vec![Interval::ZERO; nn];
            let mut f = vec![Interval::ZERO; 2 * nn];
            let mut h = vec![Interval::ZERO; 3 * nn];
            let out = Outputs {
                e: &mut e,
                f: &mut f,
                h: &mut h,
            };
            enclose_sensitivities(&a, &dirs, &seconds, n, t, vec![out]).unwrap();
            for (p, (j, k)) in [(0, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                let corner = |first: usize, z: Option<&[Interval]>, second: usize, zs: f64| {
                    let mut m = vec![Interval::ZERO; 9 * nn];
                    for b in 0..3 {
                        put(&mut m, &a, b, b, 1.0);
                    }
                    put(&mut m, &dirs[first * nn..][..nn], 0, 1, 1.0);
                    put(&mut m, &dirs[second * nn..][..nn], 1, 2, 1.0);
                    if let Some(z) = z {
                        put(&mut m, z, 0, 2, zs);
                    }
                    let mut full = vec![Interval::ZERO; 9 * nn];
                    enclose_into(
                        &m,
                        3 * n,
                        t,
                        Method::ScalingSquaring,
                        Options::default(),
                        &mut [&mut full[..]],
                    )
                    .unwrap();
                    (0..nn)
                        .map(|q| full[(q % n) + (2 * n + q / n) * 3 * n])
                        .collect::<Vec<_>>()
                };
                let z = &seconds[p * nn..][..nn];
                let reference: Vec<Interval> = if j == k {
                    corner(j, Some(z), j, 0.5)
                        .iter()
                        .map(|v| v.scale(2.0))
                        .collect()
                } else {
                    let (c1, c2) = (corner(j, Some(z), k, 1.0), corner(k, None, j, 1.0));
                    c1.iter().zip(&c2).map(|(x, y)| *x + *y).collect()
                };
                for q in 0..nn {
                    let ours = h[p * nn + q];
                    assert!(
                        ours.intersection(reference[q]).is_ok(),
                        "t={t} pair {p}: {ours:?} vs {:?}",
                        reference[q]
                    );
                    assert!(
                        ours.wid() <= 1.1 * reference[q].wid() + 1e-12,
                        "t={t} pair {p}: {ours:?} vs {:?}",
                        reference[q]
                    );
                }
            }
        }
    }

    /// On a uniform grid the times 2t reuse t's enclosure (doubling chains);
    /// the results match per-time computations, whose squarings differ by at
    /// most the choice of s.
    #[test]
    fn doubling_chains_match_separate_times() {
        use super::super::expm_sensitivities_into;
        let n = 2;
        let iv = |m: f64, r: f64| Interval::new(m - r, m + r).unwrap();
        let a: Vec<Interval> = [-1.0, 3.0, -2.0, -0.4]
            .iter()
            .map(|&m| iv(m, 0.02))
            .collect();
        let dirs: Vec<Interval> = [0.2, 0.0, 0.1, -0.3].iter().map(|&m| iv(m, 1e-3)).collect();
        let times: Vec<f64> = (0..=40).map(|k| k as f64 * 0.25).collect();
        let mut e = vec![Interval::ZERO; times.len() * 4];
        let mut f = vec![Interval::ZERO; times.len() * 4];
        let params =
            expm_sensitivities_into(&a, &dirs, &[], n, &times, &mut e, &mut f, &mut []).unwrap();
        for (k, &t) in times.iter().enumerate() {
            let (mut e1, mut f1) = (vec![Interval::ZERO; 4], vec![Interval::ZERO; 4]);
            let one = Outputs {
                e: &mut e1,
                f: &mut f1,
                h: &mut [],
            };
            let p1 = enclose_sensitivities(&a, &dirs, &[], n, t, vec![one]).unwrap()[0];
            assert!(params[k].squarings.abs_diff(p1.squarings) <= 1, "t={t}");
            for (x, y) in e[k * 4..][..4]
                .iter()
                .zip(&e1)
                .chain(f[k * 4..][..4].iter().zip(&f1))
            {
                assert!(x.intersection(*y).is_ok(), "t={t}: {x:?} vs {y:?}");
                assert!(x.wid() <= 1.01 * y.wid() + 1e-15, "t={t}: {x:?} vs {y:?}");
            }
        }
    }
}
