//! A centred form of `exp(A(p) t) R` over a box of parameters, with the
//! derivatives taken at the centre.
//!
//! Let `A(c)` be the matrix at the box's centre and `M(δ) = A(c + δ) - A(c)`.
//! Taylor's theorem along the segment `τ ↦ A(c) + τ M` gives
//!
//! ```text
//! exp(A(c + δ) t) = exp(A(c) t) + L(M) + ∫_0^1 (1 - τ) H(A(c) + τ M, M) dτ,
//! ```
//!
//! with `L` the derivative of `exp(A t)` at `A(c)` (linear in its direction)
//! and `H(X, M)` the second derivative at `X` along `M` twice. The weights
//! `2 (1 - τ)` are non-negative and integrate to one, and `A(c) + τ M` lies
//! in any box that holds `A(c)` and `A(c + δ)`, so the last term lies in half
//! the hull of `H(X, M)` over `X` in the enclosure of `A` over the box and
//! `M` in `D`, that enclosure less `A(c)`: one interval evaluation of `H`, the
//! sensitivities' second derivative along `D` with `A_DD = 0`.
//!
//! The first-order part splits as `L(M) = sum_j F_j δ_j + L(N(δ))`, where
//! `F_j` is the derivative along `dA/dp_j` at `c` and `N(δ)` the rest of
//! `M`, of second order: `N ∈ sum_j ½ A_jj [0, r_j²] + sum_{j<l} A_jl [-r_j r_l,
//! r_j r_l]` with the second derivatives `A_jl` of `A` over the box (zero for
//! an affine family). The `F_j` are thin enclosures from one pass at the
//! centre with a direction per parameter, and the range of `sum_j F_j R δ_j`
//! over the box is `sum_j |F_j R| r_j` around `exp(A(c) t) R`: the hull of the
//! linearisation. What is left above the hull is the remainder, a worst case
//! over the box. The result is intersected with `exp(A t) R` over the box,
//! from the same pass as `H`.
//!
//! An interval matrix is the family of its entries ([`expm_centered_into`]).
//! Interval arithmetic over the whole box lets each entry take a different
//! value in each product, which is what makes scaling and squaring wide there.

use super::expm_sensitivities_into;
use crate::error::{zeroed, Error};
use crate::interval::Interval;
use crate::matrix::mul_into;
use crate::round::{div_up, mul_up};
use rayon::prelude::*;

/// Directions per job of the centre's derivatives: the grain at which the
/// parameters are spread over the thread pool.
const DIRECTIONS_PER_JOB: usize = 16;

/// A family `A(p)` over a box `|p - c| <= r` of `d` parameters, as the
/// centred form needs it. Matrices are column-major n x n, one after another.
pub struct Family<'a> {
    /// An enclosure of `A(c)`.
    pub centre: &'a [Interval],
    /// Enclosures of `dA/dp_j` at `c`, d matrices.
    pub slopes: &'a [Interval],
    /// The radii `r_j`.
    pub radii: &'a [f64],
    /// Enclosures of `d2A/dp_j dp_l` over the box for the pairs `j <= l` in
    /// the order (0, 0), (0, 1), ..., (1, 1), ...; empty where `A` is affine.
    pub second: &'a [Interval],
    /// An enclosure of `A(p)` over the box.
    pub whole: &'a [Interval],
}

/// Encloses `exp(A(p) t_k) R` for every `p` in the box by the centred form
/// (module documentation), for a float `R` (n x q, column-major), writing
/// time `k` to block `k` of `out` (n x q each). Where a bound of the family
/// is not finite the result is `[-inf, +inf]`.
pub fn expm_centered_family_into(
    family: &Family<'_>,
    n: usize,
    right: &[f64],
    q: usize,
    times: &[f64],
    out: &mut [Interval],
) -> Result<(), Error> {
    let nn = n * n;
    let d = family.radii.len();
    let pairs = d * (d + 1) / 2;
    if n == 0
        || family.centre.len() != nn
        || family.whole.len() != nn
        || family.slopes.len() != d * nn
        || !(family.second.is_empty() || family.second.len() == pairs * nn)
        || right.len() != n * q
        || out.len() != times.len() * n * q
    {
        return Err(Error::Shape {
            what: format!(
                "expm_centered_family_into: A(c) has {} entries, the slopes {}, the second \
                 derivatives {}, the box {} and R {} (n = {n}, d = {d}, q = {q}), for {} times \
                 and a result of {}",
                family.centre.len(),
                family.slopes.len(),
                family.second.len(),
                family.whole.len(),
                right.len(),
                times.len(),
                out.len()
            ),
        });
    }
    if q == 0 || times.is_empty() {
        return Ok(()); // nothing to enclose
    }
    let bounded = |m: &[Interval]| m.iter().all(|x| x.is_bounded());
    let finite = [family.centre, family.slopes, family.second, family.whole]
        .iter()
        .all(|m| bounded(m))
        && family.radii.iter().all(|r| r.is_finite() && *r >= 0.0)
        && right.iter().all(|x| x.is_finite());
    if !finite {
        out.fill(Interval::ENTIRE);
        return Ok(());
    }
    // The second-order rest N of A(c + δ) - A(c), and D = A(box) - A(c).
    let mut rest = vec![Interval::ZERO; nn];
    if !family.second.is_empty() {
        let mut p = 0;
        for j in 0..d {
            for l in j..d {
                let c = if j == l {
                    Interval::from_bounds(
                        0.0,
                        div_up(mul_up(family.radii[j], family.radii[j]), 2.0),
                    )
                } else {
                    let m = mul_up(family.radii[j], family.radii[l]);
                    Interval::from_bounds(-m, m)
                };
                for (r, &s) in rest.iter_mut().zip(&family.second[p * nn..][..nn]) {
                    *r = *r + c * s;
                }
                p += 1;
            }
        }
    }
    let offsets: Vec<Interval> = family
        .whole
        .iter()
        .zip(family.centre)
        .map(|(&w, &c)| w - c)
        .collect();
    let r_matrix: Vec<Interval> = right.iter().map(|&x| Interval::from_bounds(x, x)).collect();
    let k = times.len();
    let nq = n * q;
    let times_r = |m: &[Interval]| -> Vec<Interval> {
        let mut o = vec![Interval::ZERO; m.len() / n * q];
        for (o, m) in o.chunks_exact_mut(nq).zip(m.chunks_exact(nn)) {
            mul_into(m, &r_matrix, o, n, n, q);
        }
        o
    };

    // exp(A t) over the box, and H over the box along D (A_DD = 0).
    let mut e_box = zeroed(k * nn, "the box's exponentials")?;
    let mut f_box = zeroed(k * nn, "the box's derivatives")?;
    let mut h_box = zeroed(k * nn, "the second derivatives")?;
    let no_second = vec![Interval::ZERO; nn];
    expm_sensitivities_into(
        family.whole,
        &offsets,
        &no_second,
        n,
        times,
        &mut e_box,
        &mut f_box,
        &mut h_box,
    )?;
    drop(f_box);

    // exp(A(c) t) R and sum_j F_j R [-r_j, r_j] + L(N) R, the directions in
    // jobs on the pool (direction d is N, with the coefficient one).
    let affine = family.second.is_empty();
    let count = if affine { d } else { d + 1 };
    let direction = |j: usize| {
        if j < d {
            &family.slopes[j * nn..][..nn]
        } else {
            &rest[..]
        }
    };
    let coefficient = |j: usize| {
        if j < d {
            Interval::from_bounds(-family.radii[j], family.radii[j])
        } else {
            Interval::ONE
        }
    };
    let linear = |range: std::ops::Range<usize>| -> Result<(Vec<Interval>, Vec<Interval>), Error> {
        let m = range.len();
        let mut dirs = zeroed(m * nn, "the directions")?;
        for (block, j) in dirs.chunks_exact_mut(nn).zip(range.clone()) {
            block.copy_from_slice(direction(j));
        }
        let mut e = zeroed(k * nn, "the centre's exponentials")?;
        let mut f = zeroed(k * m * nn, "the centre's derivatives")?;
        expm_sensitivities_into(family.centre, &dirs, &[], n, times, &mut e, &mut f, &mut [])?;
        let mut sum = vec![Interval::ZERO; k * nq];
        if m > 0 {
            let fr = times_r(&f); // k * m blocks of n x q
            for (s, fr) in sum.chunks_exact_mut(nq).zip(fr.chunks_exact(m * nq)) {
                for (g, j) in fr.chunks_exact(nq).zip(range.clone()) {
                    let c = coefficient(j);
                    for (s, &g) in s.iter_mut().zip(g) {
                        *s = *s + g * c;
                    }
                }
            }
        }
        Ok((times_r(&e), sum))
    };
    let ranges: Vec<std::ops::Range<usize>> = (0..count.max(1))
        .step_by(DIRECTIONS_PER_JOB)
        .map(|j0| j0..(j0 + DIRECTIONS_PER_JOB).min(count))
        .collect();
    let parts: Vec<(Vec<Interval>, Vec<Interval>)> = if ranges.len() <= 1 {
        vec![linear(ranges.first().cloned().unwrap_or(0..0))?]
    } else {
        ranges
            .into_par_iter()
            .map(linear)
            .collect::<Result<_, _>>()?
    };

    let half_h: Vec<Interval> = h_box.iter().map(|h| h.scale(0.5)).collect();
    let (h_r, box_r) = (times_r(&half_h), times_r(&e_box));
    let centre_exp = &parts[0].0;
    for (i, o) in out.iter_mut().enumerate() {
        let mut x = centre_exp[i] + h_r[i];
        for (_, sum) in &parts {
            x = x + sum[i];
        }
        // Both enclose exp(A(p) t) R for every p in the box, so they meet; an
        // overflow in either leaves the other.
        *o = x.intersection(box_r[i]).unwrap_or(box_r[i]);
    }
    Ok(())
}

/// Encloses `exp(A t_k)` by the centred form, for a column-major n x n
/// interval matrix `a` with finite bounds whose uncertain entries are the
/// parameters, writing time `k` to block `k` of `out` (n x n each).
pub fn expm_centered_into(
    a: &[Interval],
    n: usize,
    times: &[f64],
    out: &mut [Interval],
) -> Result<(), Error> {
    let nn = n * n;
    if n == 0 || a.len() != nn {
        return Err(Error::Shape {
            what: format!("expm_centered_into: A has {} entries (n = {n})", a.len()),
        });
    }
    if let Some(i) = a.iter().position(|x| !x.is_bounded()) {
        return Err(Error::InvalidParameter {
            name: "A",
            message: format!(
                "entry ({}, {}) is unbounded; the centred form needs finite bounds",
                i % n,
                i / n
            ),
        });
    }
    let centre: Vec<Interval> = a
        .iter()
        .map(|x| Interval::from_bounds(x.mid(), x.mid()))
        .collect();
    let uncertain: Vec<usize> = (0..nn).filter(|&i| a[i].lo() < a[i].hi()).collect();
    let mut slopes = vec![Interval::ZERO; uncertain.len() * nn];
    let mut radii = Vec::with_capacity(uncertain.len());
    for (j, &i) in uncertain.iter().enumerate() {
        slopes[j * nn + i] = Interval::ONE;
        radii.push((a[i] - centre[i]).mag());
    }
    let identity: Vec<f64> = (0..nn)
        .map(|i| if i % (n + 1) == 0 { 1.0 } else { 0.0 })
        .collect();
    let family = Family {
        centre: &centre,
        slopes: &slopes,
        radii: &radii,
        second: &[],
        whole: a,
    };
    expm_centered_family_into(&family, n, &identity, n, times, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expm::{expm, Method, Options};
    use crate::matrix::IntervalMatrix;
    use nalgebra::DMatrix;

    fn column_major(m: &IntervalMatrix) -> Vec<Interval> {
        m.as_slice().to_vec()
    }

    /// exp of a 2 x 2 upper triangular [[a, b], [0, c]] in closed form, in
    /// floats: within a few units in the last place, far inside the 5 % boxes'
    /// widths (the 30-digit oracle of the 6 x 6 is tests/test_tight.py's).
    fn exp_triangular(a: f64, b: f64, c: f64) -> [f64; 4] {
        let off = if (a - c).abs() < 1e-12 {
            b * a.exp()
        } else {
            b * (a.exp() - c.exp()) / (a - c)
        };
        [a.exp(), 0.0, off, c.exp()] // column-major
    }

    #[test]
    fn encloses_sampled_points_and_is_narrower_than_scaling_and_squaring() {
        // A triangular 2 x 2 with three independent entries, 5 % each.
        let mid: [f64; 4] = [-1.0, 0.0, 0.7, -2.0];
        let lo = DMatrix::from_fn(2, 2, |i, j| {
            let m = mid[i + 2 * j];
            m - 0.05 * m.abs()
        });
        let hi = DMatrix::from_fn(2, 2, |i, j| {
            let m = mid[i + 2 * j];
            m + 0.05 * m.abs()
        });
        let a = IntervalMatrix::new(&lo, &hi).unwrap();
        let mut out = vec![Interval::ZERO; 4];
        expm_centered_into(&column_major(&a), 2, &[1.5], &mut out).unwrap();
        for s in 0..=10 {
            for u in 0..=10 {
                for v in 0..=10 {
                    let pick = |i: usize, w: usize| lo[i] + (hi[i] - lo[i]) * w as f64 / 10.0;
                    let e = exp_triangular(1.5 * pick(0, s), 1.5 * pick(2, u), 1.5 * pick(3, v));
                    for i in 0..4 {
                        assert!(
                            out[i].contains(e[i]),
                            "entry {i}: {:?} misses {}",
                            out[i],
                            e[i]
                        );
                    }
                }
            }
        }
        let ss = expm(&a, 1.5, Method::ScalingSquaring, Options::default()).unwrap();
        assert!(out[2].wid() <= ss.matrix.get(0, 1).wid());
    }

    #[test]
    fn a_point_matrix_gives_its_exponential() {
        // Thin, and meeting scaling and squaring's enclosure (both hold the exact value).
        let m = DMatrix::from_row_slice(2, 2, &[-1.0, 0.5, 0.0, -3.0]);
        let a = IntervalMatrix::point(&m).unwrap();
        let mut out = vec![Interval::ZERO; 4];
        expm_centered_into(&column_major(&a), 2, &[1.0], &mut out).unwrap();
        let ss = expm(&a, 1.0, Method::ScalingSquaring, Options::default()).unwrap();
        for (x, &other) in out.iter().zip(ss.matrix.as_slice()) {
            assert!(x.intersection(other).is_ok() && x.wid() < 1e-14, "{x:?}");
        }
    }

    #[test]
    fn a_family_that_is_not_affine_holds_its_samples() {
        // A(p) = [[-p^2, p], [0, -2]] for p in [0.9, 1.1], times R = [1, -1]^T:
        // A(c) at p = 1, dA/dp = [[-2, 1], [0, 0]] there, d2A/dp2 = [[-2, 0], [0, 0]].
        let iv = |lo: f64, hi: f64| Interval::from_bounds(lo, hi);
        let z = Interval::ZERO;
        let centre = [iv(-1.0, -1.0), z, iv(1.0, 1.0), iv(-2.0, -2.0)];
        let slopes = [iv(-2.0, -2.0), z, iv(1.0, 1.0), z];
        let second = [iv(-2.0, -2.0), z, z, z];
        let whole = [iv(-1.21, -0.81), z, iv(0.9, 1.1), iv(-2.0, -2.0)];
        let family = Family {
            centre: &centre,
            slopes: &slopes,
            radii: &[0.1000000000000001],
            second: &second,
            whole: &whole,
        };
        let mut out = vec![Interval::ZERO; 2];
        expm_centered_family_into(&family, 2, &[1.0, -1.0], 1, &[0.8], &mut out).unwrap();
        // No columns or no times: nothing to do, and no panic.
        expm_centered_family_into(&family, 2, &[], 0, &[0.8], &mut []).unwrap();
        expm_centered_family_into(&family, 2, &[1.0, -1.0], 1, &[], &mut []).unwrap();
        for s in 0..=40 {
            let p = 0.9 + 0.2 * s as f64 / 40.0;
            let e = exp_triangular(-0.8 * p * p, 0.8 * p, -1.6);
            let y = [e[0] - e[2], -e[3]];
            for i in 0..2 {
                assert!(
                    out[i].contains(y[i]),
                    "p = {p}, entry {i}: {:?} misses {}",
                    out[i],
                    y[i]
                );
            }
        }
        // Near the range: |dy0/dp| is about 1.1 here, over a width of 0.2.
        assert!(out[0].wid() < 0.3, "{:?}", out[0]);
    }

    #[test]
    fn unbounded_entries_and_wrong_shapes_are_errors() {
        let a = vec![Interval::ENTIRE; 4];
        let mut out = vec![Interval::ZERO; 4];
        assert!(expm_centered_into(&a, 2, &[1.0], &mut out).is_err());
        assert!(expm_centered_into(&a[..3], 2, &[1.0], &mut out).is_err());
    }
}
