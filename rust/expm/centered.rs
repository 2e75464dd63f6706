//! A centred form of `exp(A t)` for interval matrices whose entries vary
//! independently, with the derivatives taken at the centre.
//!
//! For `A = A_c + Δ`, Taylor's theorem along the segment from `A_c` gives
//!
//! ```text
//! exp(A t) = exp(A_c t) + sum_ij F_ij Δ_ij + R,
//! R = ∫_0^1 (1 - τ) H(A_c + τΔ, Δ) dτ,
//! ```
//!
//! where `F_ij` is the derivative of `exp(A t)` at `A_c` along the unit
//! matrix `E_ij`, and `H(X, Δ)` the second derivative at `X` along `Δ`
//! twice. The weights `2 (1 - τ)` are non-negative and integrate to one, so
//! `R` lies in half the hull of `H(X, Δ)` over `X` in the box and `Δ` in
//! `D = A - A_c`: one interval evaluation of `H` over the box and `D` (the
//! sensitivities' second derivative with `A_DD = 0`) encloses it.
//!
//! The first-order part is where the width is: its range over the box is
//! exactly `sum_ij |F_ij| rad(Δ_ij)` around `exp(A_c t)`, the hull of the
//! linearisation, with each `F_ij` a thin enclosure at a point. Interval
//! arithmetic over the whole box instead lets every entry of `A` take a
//! different value in each product, which is what makes scaling and
//! squaring wide on boxes with many independent entries. The second-order
//! part is a worst case over the box, so the result is a little wider than
//! the hull; it is intersected with the box's own exponential.
//!
//! The cost is one exponential of `A_c` with a derivative per uncertain entry
//! (about `d` times an exponential's work), and one with a second derivative
//! over the box.

use super::expm_sensitivities_into;
use crate::error::{zeroed, Error};
use crate::interval::Interval;
use rayon::prelude::*;

/// Directions per job of the centre's derivatives: the grain at which the
/// uncertain entries are spread over the thread pool.
const DIRECTIONS_PER_JOB: usize = 16;

/// Encloses `exp(A t_k)` by the centred form (module documentation), for a
/// column-major n x n interval matrix `a` with finite bounds, writing time `k`
/// to block `k` of `out` (n x n each).
pub fn expm_centered_into(
    a: &[Interval],
    n: usize,
    times: &[f64],
    out: &mut [Interval],
) -> Result<(), Error> {
    let nn = n * n;
    if n == 0 || a.len() != nn || out.len() != times.len() * nn {
        return Err(Error::Shape {
            what: format!(
                "expm_centered_into: A has {} entries and the result {} (n = {n}, {} times)",
                a.len(),
                out.len(),
                times.len()
            ),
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
    // The centre, and the offsets D = A - A_c, rounded outward.
    let centre: Vec<Interval> = a
        .iter()
        .map(|x| Interval::from_bounds(x.mid(), x.mid()))
        .collect();
    let offsets: Vec<Interval> = a.iter().zip(&centre).map(|(&x, &c)| x - c).collect();
    let uncertain: Vec<usize> = (0..nn).filter(|&i| a[i].lo() < a[i].hi()).collect();

    // exp(A t) over the box, and H over the box along D (A_DD = 0).
    let k = times.len();
    let mut e_box = zeroed(k * nn, "the box's exponentials")?;
    let mut f_box = zeroed(k * nn, "the box's derivatives")?;
    let mut h_box = zeroed(k * nn, "the second derivatives")?;
    let no_second = vec![Interval::ZERO; nn];
    expm_sensitivities_into(
        a, &offsets, &no_second, n, times, &mut e_box, &mut f_box, &mut h_box,
    )?;

    // exp(A_c t) and sum_ij F_ij D_ij, the directions in jobs on the pool.
    let jobs: Vec<&[usize]> = uncertain.chunks(DIRECTIONS_PER_JOB).collect();
    let linear = |entries: &[usize]| -> Result<(Vec<Interval>, Vec<Interval>), Error> {
        let mut sum = vec![Interval::ZERO; k * nn];
        if entries.is_empty() {
            let mut e = zeroed(k * nn, "the centre's exponentials")?;
            expm_sensitivities_into(&centre, &[], &[], n, times, &mut e, &mut [], &mut [])?;
            return Ok((e, sum));
        }
        let mut dirs = zeroed(entries.len() * nn, "the directions")?;
        for (j, &i) in entries.iter().enumerate() {
            dirs[j * nn + i] = Interval::ONE;
        }
        let mut e = zeroed(k * nn, "the centre's exponentials")?;
        let mut f = zeroed(k * dirs.len(), "the centre's derivatives")?;
        expm_sensitivities_into(&centre, &dirs, &[], n, times, &mut e, &mut f, &mut [])?;
        for (s, f) in sum.chunks_exact_mut(nn).zip(f.chunks_exact(dirs.len())) {
            for (fj, &i) in f.chunks_exact(nn).zip(entries) {
                for (s, &g) in s.iter_mut().zip(fj) {
                    *s = *s + g * offsets[i];
                }
            }
        }
        Ok((e, sum))
    };
    let parts: Vec<(Vec<Interval>, Vec<Interval>)> = if jobs.len() <= 1 {
        vec![linear(jobs.first().copied().unwrap_or(&[]))?]
    } else {
        jobs.into_par_iter().map(linear).collect::<Result<_, _>>()?
    };

    let centre_exp = &parts[0].0;
    for (i, o) in out.iter_mut().enumerate() {
        let mut x = centre_exp[i] + h_box[i].scale(0.5);
        for (_, sum) in &parts {
            x = x + sum[i];
        }
        // Both enclose exp(M t) for every M in the box, so they meet; a NaN
        // or an overflow in either leaves the other.
        *o = x.intersection(e_box[i]).unwrap_or(e_box[i]);
    }
    Ok(())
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
    fn unbounded_entries_and_wrong_shapes_are_errors() {
        let a = vec![Interval::ENTIRE; 4];
        let mut out = vec![Interval::ZERO; 4];
        assert!(expm_centered_into(&a, 2, &[1.0], &mut out).is_err());
        assert!(expm_centered_into(&a[..3], 2, &[1.0], &mut out).is_err());
    }
}
