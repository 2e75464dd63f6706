//! Verified eigenpairs of every matrix in an interval matrix, and first-order
//! models of a family's eigenvalues over a piece of its parameter box.
//!
//! **One eigenpair (Krawczyk).** For an approximate eigenpair `(l, v)` of the
//! midpoint, scaled so that `v_k = 1` at its largest entry, the unknowns are
//! `x = (lambda, v_i for i != k)` and `F(x) = M v - lambda v`. For any two
//! points, `F(x) - F(x~) = S (x - x~)` exactly, where `S` has the columns of
//! `M - l I` for `i != k` and `-v` for the `lambda` column: the slope form
//! needs `v` over the box, and no `lambda`. With `R ~ inv(S(x~))`, if
//! `K = -R F(x~) + (I - R S(X)) (X - x~)` lies in the interior of `X - x~`,
//! then for every `M` in the interval matrix there is exactly one eigenpair
//! in `X` (Krawczyk; Rump, Acta Numerica 2010, §13.4), and `x~ + K` holds it.
//!
//! **Models over a piece.** With right pairs enclosed over the piece's
//! matrices, and left ones (`M^T u = lambda u`) likewise, every eigenvalue is
//! simple throughout the piece when the n enclosures are disjoint. It is then
//! analytic in `p`, with `d lambda / d p_k = u^T A_k v / (u^T v)` for any
//! scaling of `u` and `v`. That gradient, enclosed over the piece from the
//! derivative enclosures `A_k`, gives by the mean value theorem (applied to the
//! real and imaginary parts) `lambda(p) in lambda(c) + G (p - c)` for every
//! `p` in the piece, with `lambda(c)` from a Krawczyk step at the centre.

use super::complex::CInterval;
use crate::expm::blocks::real_schur;
use crate::expm::modal::{eigenvector, float_basis, similarity};
use crate::interval::Interval;
use nalgebra::{Complex, DMatrix, DVector};

/// Attempts of the Krawczyk iteration before giving up.
const ATTEMPTS: usize = 8;

/// An eigenpair enclosure: every matrix in the set has exactly one eigenpair
/// `(lambda, v)` with `lambda` in `value`, `v` in `vector` and `v_k = 1`.
#[derive(Clone, Debug)]
pub struct Pair {
    pub value: CInterval,
    pub vector: Vec<CInterval>,
}

fn at(m: &[Interval], n: usize, i: usize, j: usize) -> Interval {
    m[i + j * n]
}

/// `sum_j a_j b_j` over complex intervals.
fn cdot(a: impl Iterator<Item = CInterval>, b: impl Iterator<Item = CInterval>) -> CInterval {
    a.zip(b).fold(CInterval::ZERO, |s, (x, y)| s + x * y)
}

/// A matrix that depends on parameters: `centre + sum_k slope_k delta_k` for
/// every `delta_k` in its interval (`[-r_k, r_k]` over a piece), with interval
/// matrices `centre` and `slope_k` (column-major). Kept in this form rather
/// than as one interval matrix, a parameter moves all of its entries at once,
/// which the Krawczyk step below sees.
pub struct Parametric<'a> {
    pub centre: &'a [Interval],
    pub terms: Vec<(&'a [Interval], Interval)>,
}

fn matvec(m: &[Interval], n: usize, x: &[CInterval]) -> Vec<CInterval> {
    (0..n)
        .map(|i| {
            cdot(
                (0..n).map(|j| CInterval::real(at(m, n, i, j))),
                x.iter().copied(),
            )
        })
        .collect()
}

/// `R m` for a complex float matrix `R` and a real interval matrix `m`.
fn left_mul(r: &[CInterval], m: &[Interval], n: usize) -> Vec<CInterval> {
    let mut out = vec![CInterval::ZERO; n * n];
    for j in 0..n {
        for i in 0..n {
            out[i + j * n] = cdot(
                (0..n).map(|l| r[i + l * n]),
                (0..n).map(|l| CInterval::real(at(m, n, l, j))),
            );
        }
    }
    out
}

/// The Krawczyk enclosure of the eigenpair near `(l, v)` of every matrix of
/// `m`, or `None` where it does not verify.
pub fn eigenpair(
    m: &Parametric<'_>,
    n: usize,
    l: Complex<f64>,
    v: &[Complex<f64>],
) -> Option<Pair> {
    let k = (0..n).max_by(|&a, &b| v[a].norm().total_cmp(&v[b].norm()))?;
    if v[k].norm() == 0.0 {
        return None;
    }
    let vt: Vec<Complex<f64>> = v.iter().map(|z| z / v[k]).collect();
    let lc = CInterval::point(l)?;
    let vc: Vec<CInterval> = vt
        .iter()
        .map(|&z| CInterval::point(z))
        .collect::<Option<_>>()?;
    let mc = m.centre;
    // The slope matrix at x~ in floats, and R ~ its inverse.
    let s_float = DMatrix::from_fn(n, n, |i, j| {
        if j == k {
            -vt[i]
        } else {
            let delta = if i == j { l } else { Complex::new(0.0, 0.0) };
            Complex::new(at(mc, n, i, j).mid(), 0.0) - delta
        }
    });
    let r = s_float.try_inverse()?;
    if r.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return None;
    }
    let rc: Vec<CInterval> = r
        .iter()
        .map(|&z| CInterval::point(z))
        .collect::<Option<_>>()?;
    let rij = |i: usize, j: usize| rc[i + j * n];
    let r_times = |x: &[CInterval]| -> Vec<CInterval> {
        (0..n)
            .map(|i| cdot((0..n).map(|j| rij(i, j)), x.iter().copied()))
            .collect()
    };
    // z = -R F(x~), F(x~) = (M_c - l I) v~ + sum_k delta_k (B_k v~).
    let f: Vec<CInterval> = matvec(mc, n, &vc)
        .into_iter()
        .zip(&vc)
        .map(|(a, &b)| a - lc * b)
        .collect();
    let mut z: Vec<CInterval> = r_times(&f).into_iter().map(|x| -x).collect();
    for &(b, delta) in &m.terms {
        for (zi, x) in z.iter_mut().zip(r_times(&matvec(b, n, &vc))) {
            *zi = *zi - x.scale(delta);
        }
    }
    // I - R S_c over the columns i != k, and D_k = R B_k with column k zeroed:
    // neither depends on X.
    let m_minus = |i: usize, j: usize| {
        let delta = if i == j { lc } else { CInterval::ZERO };
        CInterval::real(at(mc, n, i, j)) - delta
    };
    let mut fixed = vec![CInterval::ZERO; n * n];
    for j in (0..n).filter(|&j| j != k) {
        for i in 0..n {
            let rs = cdot((0..n).map(|l2| rij(i, l2)), (0..n).map(|l2| m_minus(l2, j)));
            let delta = if i == j {
                CInterval::ONE
            } else {
                CInterval::ZERO
            };
            fixed[i + j * n] = delta - rs;
        }
    }
    let moving: Vec<(Vec<CInterval>, Interval)> = m
        .terms
        .iter()
        .map(|&(b, delta)| {
            let mut d = left_mul(&rc, b, n);
            for i in 0..n {
                d[i + k * n] = CInterval::ZERO;
            }
            (d, delta)
        })
        .collect();
    let mut y: Vec<CInterval> = z.iter().map(|&zi| inflate(zi)).collect();
    for _ in 0..ATTEMPTS {
        // Column k of I - R S(X) is e_k + R V over X (V_k = 1 exactly).
        let vx: Vec<CInterval> = (0..n)
            .map(|i| if i == k { CInterval::ONE } else { vc[i] + y[i] })
            .collect();
        let rv = r_times(&vx);
        let mut kx: Vec<CInterval> = (0..n)
            .map(|i| {
                let col_k = if i == k {
                    CInterval::ONE
                } else {
                    CInterval::ZERO
                } + rv[i];
                let rest = cdot(
                    (0..n).filter(|&j| j != k).map(|j| fixed[i + j * n]),
                    (0..n).filter(|&j| j != k).map(|j| y[j]),
                );
                z[i] + col_k * y[k] + rest
            })
            .collect();
        for (d, delta) in &moving {
            let dy: Vec<CInterval> = (0..n)
                .map(|i| cdot((0..n).map(|j| d[i + j * n]), y.iter().copied()))
                .collect();
            for (ki, x) in kx.iter_mut().zip(dy) {
                *ki = *ki - x.scale(*delta);
            }
        }
        if !kx.iter().all(|x| x.is_bounded()) {
            return None;
        }
        if kx.iter().zip(&y).all(|(a, b)| a.inside(*b)) {
            let value = lc + kx[k];
            let vector = (0..n)
                .map(|i| {
                    if i == k {
                        CInterval::ONE
                    } else {
                        vc[i] + kx[i]
                    }
                })
                .collect();
            return Some(Pair { value, vector });
        }
        // Inflate K itself, not its hull with Y: a Y that only grows would
        // grow the terms that depend on it too, and never be contracted.
        y = kx.iter().map(|&a| inflate(a)).collect();
    }
    None
}

/// `x` widened by a tenth of its magnitude and a little more: the
/// epsilon-inflation that lets a Krawczyk iteration contract.
fn inflate(x: CInterval) -> CInterval {
    let grow = |v: Interval| {
        let r = 0.1 * v.mag() + 1e-300;
        v + Interval::from_bounds(-r, r)
    };
    CInterval::new(grow(x.re), grow(x.im))
}

/// A first-order model of one eigenvalue over a piece: `lambda(p)` lies in
/// `centre + sum_k grad_k (p_k - c_k)` for every `p` in the piece, and in
/// `range`.
#[derive(Clone, Debug)]
pub struct EigenModel {
    pub centre: CInterval,
    pub grad: Vec<CInterval>,
    pub range: CInterval,
}

/// A complex quantity over a piece: `centre + sum_k grad_k (p_k - c_k)` holds
/// it for every `p` in the piece, and so does `range`.
#[derive(Clone, Debug)]
pub struct Affine {
    pub centre: CInterval,
    pub grad: Vec<CInterval>,
    pub range: CInterval,
}

/// One mode of a response `x(t) = sum_j c_j e^(lambda_j t)` over a piece: its
/// eigenvalue's model and, per state `i`, the model of `c_ij`.
#[derive(Clone, Debug)]
pub struct ModeModel {
    pub lambda: EigenModel,
    pub coeff: Vec<Affine>,
}

/// [`mode_models`] without the coefficients' use: the eigenvalue models alone
/// (the coefficients of `x0 = e_1`, computed and dropped).
pub fn eigen_models(
    centre: &[Interval],
    slopes: &[Vec<Interval>],
    radii: &[f64],
    n: usize,
) -> Option<Vec<EigenModel>> {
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
        mode_models(centre, slopes, radii, &x0, n)?
            .into_iter()
            .map(|m| m.lambda)
            .collect(),
    )
}

/// Models of all n eigenvalues of a family over a piece, from `centre`
/// (thin enclosures of A at the piece's centre, column-major), `slopes` (each
/// dA/dp_k over the piece) and `radii` (the piece's half-widths `r_k`):
/// `A(p) in centre + sum_k slopes_k (p_k - c_k)` by the mean value theorem.
/// `None` where a pair does not verify or two eigenvalues may meet in the
/// piece. With them, the coefficients `c_ij` of the response from `x0` (a
/// real interval vector): `x_i(t; p) = sum_j c_ij(p) e^(lambda_j(p) t)`.
pub fn mode_models(
    centre: &[Interval],
    slopes: &[Vec<Interval>],
    radii: &[f64],
    x0: &[Interval],
    n: usize,
) -> Option<Vec<ModeModel>> {
    if slopes.len() != radii.len()
        || x0.len() != n
        || radii.iter().any(|r| !(r.is_finite() && *r >= 0.0))
    {
        return None;
    }
    // In the centre's real modal basis T the matrices are nearly block
    // diagonal and their entries comparable, where the original states' units
    // can differ by orders of magnitude: T^-1 M T has M's eigenvalues and the
    // same gradients, and the Krawczyk steps contract on far wider pieces.
    let mids: Vec<f64> = centre.iter().map(|x| x.mid()).collect();
    if let Some((t, _)) = float_basis(&mids, n) {
        let zero = vec![0.0; n * n];
        // T^-1 M T, and (R, Z) with T^-1 in R + Z.
        type Moved = (Vec<Interval>, (Vec<f64>, Vec<Interval>));
        let similar = |m: &[Interval]| -> Option<Moved> {
            let (am, ar): (Vec<f64>, Vec<f64>) = m.iter().map(|x| (x.mid(), x.rad())).unzip();
            let (sim, b) = similarity(&am, &ar, &t, &zero, n)?;
            Some((b, sim.inverse()))
        };
        let moved = (|| {
            let slopes = slopes
                .iter()
                .map(|s| Some(similar(s)?.0))
                .collect::<Option<Vec<_>>>()?;
            let (c, (r, z)) = similar(centre)?;
            // y0 = T^-1 x0, with T^-1 in R + Z.
            let y0: Vec<CInterval> = (0..n)
                .map(|i| {
                    let mut acc = Interval::ZERO;
                    for (m, &x) in x0.iter().enumerate() {
                        acc = acc
                            + (Interval::from_bounds(r[i + m * n], r[i + m * n]) + z[i + m * n])
                                * x;
                    }
                    CInterval::real(acc)
                })
                .collect();
            Some((c, slopes, y0))
        })();
        if let Some((c, s, y0)) = moved {
            if let Some(mut models) = models_in_basis(&c, &s, radii, &y0, n) {
                // Back to the original states: c^A = T c^B for every part.
                let back = |x: &[CInterval]| -> Vec<CInterval> {
                    (0..n)
                        .map(|i| {
                            cdot(
                                (0..n).map(|m| {
                                    CInterval::real(Interval::from_bounds(
                                        t[i + m * n],
                                        t[i + m * n],
                                    ))
                                }),
                                x.iter().copied(),
                            )
                        })
                        .collect()
                };
                for mode in &mut models {
                    let d = radii.len();
                    let centre = back(&mode.coeff.iter().map(|a| a.centre).collect::<Vec<_>>());
                    let range = back(&mode.coeff.iter().map(|a| a.range).collect::<Vec<_>>());
                    let grads: Vec<Vec<CInterval>> = (0..d)
                        .map(|k| back(&mode.coeff.iter().map(|a| a.grad[k]).collect::<Vec<_>>()))
                        .collect();
                    mode.coeff = (0..n)
                        .map(|i| Affine {
                            centre: centre[i],
                            grad: (0..d).map(|k| grads[k][i]).collect(),
                            range: range[i],
                        })
                        .collect();
                }
                return Some(models);
            }
        }
    }
    let x0c: Vec<CInterval> = x0.iter().map(|&x| CInterval::real(x)).collect();
    models_in_basis(centre, slopes, radii, &x0c, n)
}

/// [`mode_models`] in the basis the matrices (and `x0`) are given in.
fn models_in_basis(
    centre: &[Interval],
    slopes: &[Vec<Interval>],
    radii: &[f64],
    x0: &[CInterval],
    n: usize,
) -> Option<Vec<ModeModel>> {
    let mid = DMatrix::from_fn(n, n, |i, j| centre[i + j * n].mid());
    if mid.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let eig = real_schur(mid.clone())?.complex_eigenvalues();
    let scale = mid.amax().max(f64::MIN_POSITIVE);
    let complex = |m: &DMatrix<f64>| m.map(|v| Complex::new(v, 0.0));
    let (mc, mtc) = (complex(&mid), complex(&mid.transpose()));
    let transpose = |m: &[Interval]| -> Vec<Interval> {
        (0..n * n).map(|idx| m[(idx / n) + (idx % n) * n]).collect()
    };
    let deltas: Vec<Interval> = radii
        .iter()
        .map(|&r| Interval::from_bounds(-r, r))
        .collect();
    let (centre_t, slopes_t) = (
        transpose(centre),
        slopes.iter().map(|s| transpose(s)).collect::<Vec<_>>(),
    );
    let piece = Parametric {
        centre,
        terms: slopes
            .iter()
            .map(|s| s.as_slice())
            .zip(deltas.iter().copied())
            .collect(),
    };
    let piece_t = Parametric {
        centre: &centre_t,
        terms: slopes_t
            .iter()
            .map(|s| s.as_slice())
            .zip(deltas.iter().copied())
            .collect(),
    };
    let point = Parametric {
        centre,
        terms: vec![],
    };
    let point_t = Parametric {
        centre: &centre_t,
        terms: vec![],
    };
    let mut right = Vec::with_capacity(n);
    let mut left = Vec::with_capacity(n);
    let mut at_centre = Vec::with_capacity(n);
    let mut at_centre_left = Vec::with_capacity(n);
    for &l in eig.iter() {
        let v: DVector<Complex<f64>> = eigenvector(&mc, l, scale)?;
        let u: DVector<Complex<f64>> = eigenvector(&mtc, l, scale)?;
        at_centre.push(eigenpair(&point, n, l, v.as_slice())?);
        at_centre_left.push(eigenpair(&point_t, n, l, u.as_slice())?);
        right.push(eigenpair(&piece, n, l, v.as_slice())?);
        left.push(eigenpair(&piece_t, n, l, u.as_slice())?);
    }
    // Simple throughout the piece: every right range apart from every other
    // eigenvalue's right and left ranges, and so are the centre's pairs.
    let apart = |a: CInterval, b: CInterval| {
        a.re.hi() < b.re.lo()
            || b.re.hi() < a.re.lo()
            || a.im.hi() < b.im.lo()
            || b.im.hi() < a.im.lo()
    };
    for j in 0..n {
        for l in 0..n {
            // The centre's pair is mode j's too: its eigenvalue lies in no
            // other mode's range.
            if j != l
                && !(apart(right[j].value, right[l].value)
                    && apart(left[j].value, right[l].value)
                    && apart(at_centre[j].value, right[l].value)
                    && apart(at_centre_left[j].value, right[l].value))
            {
                return None;
            }
        }
    }
    let mut models = Vec::with_capacity(n);
    for j in 0..n {
        let (u, v) = (&left[j].vector, &right[j].vector);
        let uv = cdot(u.iter().copied(), v.iter().copied());
        let grad = slopes
            .iter()
            .map(|ak| {
                cdot(u.iter().copied(), matvec(ak, n, v).into_iter())
                    .checked_div(uv)
                    .ok()
            })
            .collect::<Option<Vec<_>>>()?;
        models.push(EigenModel {
            centre: at_centre[j].value,
            grad,
            range: right[j].value,
        });
    }
    let coeffs = coefficients(&right, &left, &at_centre, &at_centre_left, slopes, x0, n)?;
    Some(
        models
            .into_iter()
            .zip(coeffs)
            .map(|(lambda, coeff)| ModeModel { lambda, coeff })
            .collect(),
    )
}

/// `P y = v (u^T y) / (u^T v)`: the spectral projector of a pair applied to `y`.
fn project(u: &[CInterval], v: &[CInterval], y: &[CInterval]) -> Option<Vec<CInterval>> {
    let uv = cdot(u.iter().copied(), v.iter().copied());
    let s = cdot(u.iter().copied(), y.iter().copied())
        .checked_div(uv)
        .ok()?;
    Some(v.iter().map(|&vi| vi * s).collect())
}

/// The coefficient models `c_j = P_j x0` of every mode: at the centre, over
/// the piece, and their gradients over the piece, by
/// `dP_j / dp_k = sum_{l != j} (P_l A_k P_j + P_j A_k P_l) / (lambda_j - lambda_l)`
/// (the derivative of a simple eigenvalue's spectral projector), so
/// `dc_j / dp_k = sum_{l != j} (P_l A_k c_j + P_j A_k c_l) / (lambda_j - lambda_l)`.
fn coefficients(
    right: &[Pair],
    left: &[Pair],
    right_c: &[Pair],
    left_c: &[Pair],
    slopes: &[Vec<Interval>],
    x0: &[CInterval],
    n: usize,
) -> Option<Vec<Vec<Affine>>> {
    let over: Vec<Vec<CInterval>> = (0..n)
        .map(|j| project(&left[j].vector, &right[j].vector, x0))
        .collect::<Option<_>>()?;
    let mut out = Vec::with_capacity(n);
    for j in 0..n {
        let at_c = project(&left_c[j].vector, &right_c[j].vector, x0)?;
        let mut grads = vec![Vec::with_capacity(slopes.len()); n];
        for ak in slopes {
            let mut g = vec![CInterval::ZERO; n];
            let akc_j = matvec(ak, n, &over[j]);
            for l in (0..n).filter(|&l| l != j) {
                let gap = right[j].value - right[l].value;
                let a = project(&left[l].vector, &right[l].vector, &akc_j)?;
                let b = project(&left[j].vector, &right[j].vector, &matvec(ak, n, &over[l]))?;
                for i in 0..n {
                    g[i] = g[i] + (a[i] + b[i]).checked_div(gap).ok()?;
                }
            }
            for i in 0..n {
                grads[i].push(g[i]);
            }
        }
        out.push(
            (0..n)
                .map(|i| Affine {
                    centre: at_c[i],
                    grad: std::mem::take(&mut grads[i]),
                    range: over[j][i],
                })
                .collect(),
        );
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi).unwrap()
    }

    /// A(k) = [[0, 1], [-k, -0.4]]: lambda = -0.2 +- i sqrt(k - 0.04).
    fn family(k: (f64, f64)) -> (Vec<Interval>, Vec<Vec<Interval>>, Vec<f64>) {
        let c = 0.5 * (k.0 + k.1);
        let centre = vec![Interval::ZERO, iv(-c, -c), Interval::ONE, iv(-0.4, -0.4)];
        let slope = vec![
            Interval::ZERO,
            iv(-1.0, -1.0),
            Interval::ZERO,
            Interval::ZERO,
        ];
        (centre, vec![slope], vec![0.5 * (k.1 - k.0)])
    }

    #[test]
    fn eigenvalues_of_an_oscillator_lie_in_their_models() {
        let (lo, hi) = (3.8, 4.2);
        let (centre, slopes, radii) = family((lo, hi));
        let models = eigen_models(&centre, &slopes, &radii, 2).expect("verifies");
        let c = 0.5 * (lo + hi);
        for k in [3.8, 3.9, 4.0, 4.1, 4.2] {
            let w = (k - 0.04f64).sqrt();
            for exact in [Complex::new(-0.2, w), Complex::new(-0.2, -w)] {
                let hit = models.iter().any(|m| {
                    let dp = iv(k - c, k - c);
                    let model = m.centre + m.grad[0].scale(dp);
                    let inside = |z: CInterval| z.re.contains(exact.re) && z.im.contains(exact.im);
                    inside(model) && inside(m.range)
                });
                assert!(hit, "lambda {exact} at k = {k} in no model: {models:?}");
            }
        }
        // The gradient is -1 / (2 i w) = i / (2 w): near 0.25 i at the centre.
        let g = models.iter().find(|m| m.centre.im.lo() > 0.0).unwrap().grad[0];
        assert!(g.im.contains(0.5 / (4.0f64 - 0.04).sqrt()) && g.re.contains(0.0));
        // Wider than the gradient's range over the piece (0.245 to 0.258), by
        // the dependency between the eigenvector enclosures; still a model.
        assert!(g.im.wid() < 0.1, "{g:?}");
    }

    #[test]
    fn meeting_eigenvalues_are_refused() {
        // k near 0.04: the pair meets on the real axis inside the piece.
        let (centre, slopes, radii) = family((0.0, 0.1));
        assert!(eigen_models(&centre, &slopes, &radii, 2).is_none());
    }
}
