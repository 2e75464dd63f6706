//! Second-order models of a family's eigenvalues and of its response's
//! coefficients over a piece of its parameter box.
//!
//! In the centre's real modal basis (where the matrices are nearly block
//! diagonal and their entries comparable), every eigenpair of the piece's
//! matrices is enclosed as a first-order form in the parameters
//! ([`super::affine::form_pair`]: a Krawczyk step around a guess that moves
//! with them). When the n eigenvalue forms' ranges are disjoint, every
//! eigenvalue is simple throughout the piece, and the coefficients
//! `c_j = v_j (u_j^T x0) / (u_j^T v_j)` of the response
//! `x(t) = sum_j c_j e^(lambda_j t)` follow in the same forms.

use super::affine::{coefficients, form_pair, Af, PieceForm};
use super::complex::CInterval;
use crate::expm::blocks::real_schur;
use crate::expm::modal::{eigenvector, float_basis, similarity};
use crate::interval::Interval;
use nalgebra::{Complex, DMatrix, DVector};

/// One mode of a response `x(t) = sum_j c_j e^(lambda_j t)` over a piece: its
/// eigenvalue and, per state `i`, its coefficient `c_ij`, as second-order
/// forms in the parameters' offsets from the piece's centre.
#[derive(Clone, Debug)]
pub struct ModeModel {
    pub lambda: Af,
    pub coeff: Vec<Af>,
}

/// The eigenvalue forms of [`mode_models`] alone.
pub fn eigen_models(form: &PieceForm) -> Option<Vec<Af>> {
    let n = form.n;
    let x0: Vec<Interval> = (0..n)
        .map(|i| {
            if i == 0 {
                Interval::ONE
            } else {
                Interval::ZERO
            }
        })
        .collect();
    Some(
        mode_models(form, &x0)?
            .into_iter()
            .map(|m| m.lambda)
            .collect(),
    )
}

/// The linear map `x -> T x` on every part of a vector of forms.
fn map_forms(t: &[CInterval], x: &[Af], n: usize) -> Vec<Af> {
    (0..n)
        .map(|i| {
            (0..n).fold(Af::constant(CInterval::ZERO, x[0].g.len()), |s, m| {
                s.add(&x[m].times(t[i + m * n]))
            })
        })
        .collect()
}

/// Models of all n modes of a family over a piece (`form`, in the states'
/// basis), with the coefficients of the response from `x0` (a real interval
/// vector): `x_i(t; p) = sum_j c_ij(p) e^(lambda_j(p) t)`. `None` where a
/// pair does not verify or two eigenvalues may meet in the piece.
pub fn mode_models(form: &PieceForm, x0: &[Interval]) -> Option<Vec<ModeModel>> {
    let n = form.n;
    if x0.len() != n {
        return None;
    }
    // In the centre's real modal basis T the matrices are nearly block
    // diagonal and their entries comparable, where the original states' units
    // can differ by orders of magnitude: T^-1 A T has A's eigenvalues and the
    // Krawczyk steps contract on far wider pieces.
    let mids: Vec<f64> = form.entries.iter().map(|f| f.c.re.mid()).collect();
    if let Some((t, _)) = float_basis(&mids, n) {
        let zero = vec![0.0; n * n];
        let moved = (|| {
            let (sim, _) = similarity(&mids, &zero, &t, &zero, n)?;
            let (r, z) = sim.inverse();
            let ti: Vec<Interval> = (0..n * n)
                .map(|i| Interval::from_bounds(r[i], r[i]) + z[i])
                .collect();
            let tt: Vec<Interval> = t.iter().map(|&x| Interval::from_bounds(x, x)).collect();
            let b = form.similar(&tt, &ti)?;
            let y0: Vec<CInterval> = (0..n)
                .map(|i| CInterval::real(cdot_real(&ti, x0, i, n)))
                .collect();
            Some((b, y0))
        })();
        if let Some((b, y0)) = moved
            && let Some(mut models) = models_in_basis(&b, &y0)
        {
            // Back to the original states: c^A = T c^B for every part.
            let tc: Vec<CInterval> = t
                .iter()
                .map(|&x| CInterval::real(Interval::from_bounds(x, x)))
                .collect();
            for mode in &mut models {
                mode.coeff = map_forms(&tc, &mode.coeff, n);
            }
            return Some(models);
        }
    }
    let x0c: Vec<CInterval> = x0.iter().map(|&x| CInterval::real(x)).collect();
    models_in_basis(form, &x0c)
}

/// Row `i` of an interval matrix times an interval vector.
fn cdot_real(m: &[Interval], x: &[Interval], i: usize, n: usize) -> Interval {
    (0..n).fold(Interval::ZERO, |s, j| s + m[i + j * n] * x[j])
}

type Vector = DVector<Complex<f64>>;

/// The float eigenvalues of a form's centre matrix, and what its right and
/// left eigenvectors are computed from.
struct CentrePairs {
    eig: Vector,
    scale: f64,
    mc: DMatrix<Complex<f64>>,
    mtc: DMatrix<Complex<f64>>,
}

impl CentrePairs {
    fn of(form: &PieceForm) -> Option<CentrePairs> {
        let n = form.n;
        let mid = DMatrix::from_fn(n, n, |i, j| form.entries[i + j * n].c.re.mid());
        if mid.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let eig = real_schur(mid.clone())?.complex_eigenvalues();
        let scale = mid.amax().max(f64::MIN_POSITIVE);
        let complex = |m: &DMatrix<f64>| m.map(|v| Complex::new(v, 0.0));
        Some(CentrePairs {
            eig,
            scale,
            mc: complex(&mid),
            mtc: complex(&mid.transpose()),
        })
    }

    /// The right and left eigenvectors for the eigenvalue `l`.
    fn vectors(&self, l: Complex<f64>) -> Option<(Vector, Vector)> {
        Some((
            eigenvector(&self.mc, l, self.scale)?,
            eigenvector(&self.mtc, l, self.scale)?,
        ))
    }
}

/// [`mode_models`] in the basis the form (and `x0`) are given in.
fn models_in_basis(form: &PieceForm, x0: &[CInterval]) -> Option<Vec<ModeModel>> {
    let n = form.n;
    let form_t = form.transpose();
    let centre = CentrePairs::of(form)?;
    let mut right = Vec::with_capacity(n);
    let mut left = Vec::with_capacity(n);
    for &l in centre.eig.iter() {
        let (v, u) = centre.vectors(l)?;
        right.push(form_pair(form, l, v.as_slice())?);
        left.push(form_pair(&form_t, l, u.as_slice())?);
    }
    let piece = &form.piece;
    // Simple throughout the piece: every eigenvalue's range (right and left)
    // apart from every other one's, so each pair is its mode's everywhere.
    let apart = |a: CInterval, b: CInterval| {
        a.re.hi() < b.re.lo()
            || b.re.hi() < a.re.lo()
            || a.im.hi() < b.im.lo()
            || b.im.hi() < a.im.lo()
    };
    let values: Vec<(CInterval, CInterval)> = right
        .iter()
        .zip(&left)
        .map(|(r, l)| (r.value.range(piece), l.value.range(piece)))
        .collect();
    for j in 0..n {
        for l in (0..n).filter(|&l| l != j) {
            if !(apart(values[j].0, values[l].0) && apart(values[j].1, values[l].0)) {
                return None;
            }
        }
    }
    let coeffs = coefficients(&right, &left, x0, piece)?;
    Some(
        right
            .into_iter()
            .zip(coeffs)
            .map(|(r, coeff)| ModeModel {
                lambda: r.value,
                coeff,
            })
            .collect(),
    )
}

/// The parameter that moves the centre's eigenvalues most for their
/// distance to the nearest other one, by first-order perturbation in floats:
/// the largest `r_k |u_j^T A_k v_j| / (|u_j^T v_j| gap_j)` over the modes
/// `j`, with `A_k` the entries' first-order parts. A piece whose pairs do not
/// verify is halved along it: the Krawczyk step fails where a pair's
/// higher-order motion is large against its separation, and halving the
/// parameter behind that motion shrinks it most (a choice, not a bound).
pub fn most_moving(form: &PieceForm) -> Option<usize> {
    let (n, d) = (form.n, form.piece.d());
    let centre = CentrePairs::of(form)?;
    let eig = &centre.eig;
    let slopes: Vec<DMatrix<Complex<f64>>> = (0..d)
        .map(|k| {
            DMatrix::from_fn(n, n, |i, j| {
                let g = form.entries[i + j * n].g[k];
                Complex::new(g.re.mid(), g.im.mid())
            })
        })
        .collect();
    let mut score = vec![0.0f64; d];
    for (j, &l) in eig.iter().enumerate() {
        let (v, u) = centre.vectors(l)?;
        let uv = u.dot(&v).norm();
        let gap = eig
            .iter()
            .enumerate()
            .filter(|&(m, _)| m != j)
            .map(|(_, &o)| (o - l).norm())
            .fold(f64::INFINITY, f64::min)
            .max(f64::MIN_POSITIVE * centre.scale);
        for (k, a_k) in slopes.iter().enumerate() {
            let moved = u.dot(&(a_k * &v)).norm() / uv * form.piece.deltas[k].hi() / gap;
            if moved.is_finite() {
                score[k] = score[k].max(moved);
            }
        }
    }
    (0..d)
        .filter(|&k| score[k] > 0.0)
        .max_by(|&a, &b| score[a].total_cmp(&score[b]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tape::{Op, Tape};

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi).unwrap()
    }

    /// A(k) = [[0, 1], [-k, -0.4]]: lambda = -0.2 +- i sqrt(k - 0.04).
    fn family(k: (f64, f64)) -> (PieceForm, f64) {
        let ops = vec![
            Op::Const(Interval::ZERO),
            Op::Const(Interval::ONE),
            Op::Param(0),
            Op::Neg(2),
            Op::Const(iv(-0.4, -0.4)),
        ];
        let tape = Tape::new(1, ops, vec![0, 1, 3, 4]).unwrap();
        let form = crate::engine::envelope::piece_form(&tape, 2, &[k.0], &[k.1]).unwrap();
        (form, 0.5 * (k.0 + k.1))
    }

    /// A(k, c) = [[0, 1], [-k, -c]] over the box `[lo, hi]`.
    fn damped(lo: [f64; 2], hi: [f64; 2]) -> PieceForm {
        let ops = vec![
            Op::Const(Interval::ZERO),
            Op::Const(Interval::ONE),
            Op::Param(0),
            Op::Neg(2),
            Op::Param(1),
            Op::Neg(4),
        ];
        let tape = Tape::new(2, ops, vec![0, 1, 3, 5]).unwrap();
        crate::engine::envelope::piece_form(&tape, 2, &lo, &hi).unwrap()
    }

    #[test]
    fn the_rescue_halves_the_parameter_that_moves_the_eigenvalues_most() {
        // lambda = -c/2 +- i sqrt(k - c^2/4): d lambda/dk = i/(2 omega), about
        // 0.25 i, and d lambda/dc about -1/2; times the radii.
        assert_eq!(most_moving(&damped([3.9, 0.39], [4.1, 0.41])), Some(0));
        assert_eq!(most_moving(&damped([3.99, 0.3], [4.01, 0.5])), Some(1));
    }

    #[test]
    fn eigenvalues_of_an_oscillator_lie_in_their_models() {
        let (lo, hi) = (3.8, 4.2);
        let (form, c) = family((lo, hi));
        let models = eigen_models(&form).expect("verifies");
        for k in [3.8, 3.9, 4.0, 4.1, 4.2] {
            let w = (k - 0.04f64).sqrt();
            for exact in [Complex::new(-0.2, w), Complex::new(-0.2, -w)] {
                let hit = models.iter().any(|m| {
                    let dp = iv(k - c, k - c);
                    let model = m.c + m.e + m.g[0].scale(dp) + m.h[0].scale(dp.sqr());
                    let inside = |z: CInterval| z.re.contains(exact.re) && z.im.contains(exact.im);
                    inside(model) && inside(m.range(&form.piece))
                });
                assert!(hit, "lambda {exact} at k = {k} in no model: {models:?}");
            }
        }
        // The first- and second-order coefficients are the derivatives at
        // the centre, in floats: 1/(2w) i and -1/(8 w^3) i; the third-order
        // rest is the error.
        let m = models.iter().find(|m| m.c.im.lo() > 0.0).unwrap();
        let w = (4.0f64 - 0.04).sqrt();
        assert!((m.g[0].im.mid() - 0.5 / w).abs() < 1e-12 && m.g[0].re.mag() < 1e-12);
        assert!((m.h[0].im.mid() + 0.125 / w.powi(3)).abs() < 1e-12, "{m:?}");
        assert!(m.e.im.mag() < 1e-4, "{m:?}");
    }

    #[test]
    fn meeting_eigenvalues_are_refused() {
        // k near 0.04: the pair meets on the real axis inside the piece.
        let (form, _) = family((0.0, 0.1));
        assert!(eigen_models(&form).is_none());
    }
}
