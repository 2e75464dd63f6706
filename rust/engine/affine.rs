//! Second-order forms over a piece, and the eigenpairs and coefficients of a
//! family in them.
//!
//! **Forms.** An [`Af`] is `c + sum_k g_k delta_k + sum_{k <= m} h_km delta_k
//! delta_m + e` for every `delta_k` in `[-r_k, r_k]`: a centre, first- and
//! second-order coefficients and an error box, all complex intervals. Sums
//! are exact in this form; a product keeps the terms up to second order and
//! puts the rest into the error by range products; a reciprocal is
//! `1/c - D/c^2 + D^2/c^3 - D^3/(c^3 (c + D))` for the spread `D`. The
//! coefficients stay nearly thin, so the interval overestimation of the
//! factors reaches only the third-order error.
//!
//! **Eigenpairs.** From the family's second-order forms over a piece
//! ([`PieceForm`]), the float eigenpair `(l, v)` of the centre's midpoint
//! and its float derivatives of first and second order give a guess
//! `x~(delta)` of degree 2. A Krawczyk step around that moving guess,
//! `K = -R F(x~(delta)) + (I - R S(X)) Y`, with the residual's range over the
//! piece (third order, by construction), proves for every `p` exactly one
//! eigenpair in `x~(delta) + Y` once `K` lies inside `Y`. The pair is then a
//! form whose coefficients are floats and whose error is `Y`.

use super::complex::CInterval;
use crate::hyperdual::{pair_index, HyperDual};
use crate::interval::Interval;
use nalgebra::{Complex, DMatrix};

/// Attempts of a Krawczyk iteration before giving up.
const ATTEMPTS: usize = 10;

/// The ranges a piece gives its terms: `delta_k` in `[-r_k, r_k]`, and per
/// pair `k <= m` the range of `delta_k delta_m` (`[0, r_k^2]` on the
/// diagonal).
#[derive(Clone, Debug)]
pub struct Piece {
    pub deltas: Vec<Interval>,
    pub pairs: Vec<Interval>,
}

impl Piece {
    pub fn new(radii: &[f64]) -> Piece {
        let d = radii.len();
        let deltas: Vec<Interval> = radii
            .iter()
            .map(|&r| Interval::from_bounds(-r, r))
            .collect();
        let mut pairs = vec![Interval::ZERO; d * (d + 1) / 2];
        for k in 0..d {
            for m in k..d {
                pairs[pair_index(k, m, d)] = if k == m {
                    deltas[k].sqr()
                } else {
                    deltas[k] * deltas[m]
                };
            }
        }
        Piece { deltas, pairs }
    }

    pub fn d(&self) -> usize {
        self.deltas.len()
    }
}

/// `c + sum_k g_k delta_k + sum_{k <= m} h_km delta_k delta_m + e` over a
/// piece (see the module's notes).
#[derive(Clone, Debug)]
pub struct Af {
    pub c: CInterval,
    pub g: Vec<CInterval>,
    pub h: Vec<CInterval>,
    pub e: CInterval,
}

impl Af {
    pub fn constant(c: CInterval, d: usize) -> Af {
        Af {
            c,
            g: vec![CInterval::ZERO; d],
            h: vec![CInterval::ZERO; d * (d + 1) / 2],
            e: CInterval::ZERO,
        }
    }

    /// The form's values at the offsets `delta` (each a thin interval, or
    /// any interval inside the piece's range).
    pub fn at(&self, delta: &[Interval]) -> CInterval {
        let d = delta.len();
        let mut s = self.c + self.e;
        for k in 0..d {
            s = s + self.g[k].scale(delta[k]);
            for m in k..d {
                let q = if k == m {
                    delta[k].sqr()
                } else {
                    delta[k] * delta[m]
                };
                s = s + self.h[pair_index(k, m, d)].scale(q);
            }
        }
        s
    }

    /// The first-order part's range.
    pub fn first(&self, p: &Piece) -> CInterval {
        self.g
            .iter()
            .zip(&p.deltas)
            .fold(CInterval::ZERO, |s, (&g, &dk)| s + g.scale(dk))
    }

    /// The second-order part's range.
    pub fn second(&self, p: &Piece) -> CInterval {
        // Terms of exact zeros add exact zeros: skipped, the same bits.
        self.h
            .iter()
            .zip(&p.pairs)
            .filter(|(h, _)| **h != CInterval::ZERO)
            .fold(CInterval::ZERO, |s, (&h, &q)| s + h.scale(q))
    }

    /// Every value the form takes over the piece.
    pub fn range(&self, p: &Piece) -> CInterval {
        self.c + self.first(p) + self.second(p) + self.e
    }

    fn zip(&self, o: &Af, f: impl Fn(CInterval, CInterval) -> CInterval) -> Af {
        Af {
            c: f(self.c, o.c),
            g: self.g.iter().zip(&o.g).map(|(&a, &b)| f(a, b)).collect(),
            h: self.h.iter().zip(&o.h).map(|(&a, &b)| f(a, b)).collect(),
            e: f(self.e, o.e),
        }
    }

    pub fn add(&self, o: &Af) -> Af {
        self.zip(o, |a, b| a + b)
    }

    pub fn sub(&self, o: &Af) -> Af {
        self.zip(o, |a, b| a - b)
    }

    pub fn times(&self, s: CInterval) -> Af {
        Af {
            c: self.c * s,
            g: self.g.iter().map(|&a| a * s).collect(),
            h: self.h.iter().map(|&a| a * s).collect(),
            e: self.e * s,
        }
    }

    /// The second-order terms of `L_a L_b` for the first-order parts.
    fn outer(a: &[CInterval], b: &[CInterval]) -> Vec<CInterval> {
        let d = a.len();
        let mut h = vec![CInterval::ZERO; d * (d + 1) / 2];
        for k in 0..d {
            for m in k..d {
                h[pair_index(k, m, d)] = if k == m {
                    a[k] * b[k]
                } else {
                    a[k] * b[m] + a[m] * b[k]
                };
            }
        }
        h
    }

    pub fn mul(&self, o: &Af, p: &Piece) -> Af {
        let (la, qa, lb, qb) = (self.first(p), self.second(p), o.first(p), o.second(p));
        let lg = Af::outer(&self.g, &o.g);
        // Past second order: c_a e_b + c_b e_a + L_a Q_b + Q_a (L_b + Q_b)
        //   + (L_a + Q_a) e_b + e_a (L_b + Q_b + e_b).
        let e = self.c * o.e
            + o.c * self.e
            + la * qb
            + qa * (lb + qb)
            + (la + qa) * o.e
            + self.e * (lb + qb + o.e);
        Af {
            c: self.c * o.c,
            g: self
                .g
                .iter()
                .zip(&o.g)
                .map(|(&g1, &g2)| self.c * g2 + o.c * g1)
                .collect(),
            h: self
                .h
                .iter()
                .zip(&o.h)
                .zip(lg)
                .map(|((&h1, &h2), x)| self.c * h2 + o.c * h1 + x)
                .collect(),
            e,
        }
    }

    /// `1 / self`, or `None` where the form may vanish on the piece:
    /// `1/(c + D) = 1/c - D/c^2 + D^2/c^3 - D^3/(c^3 (c + D))`, `D = L + Q + e`.
    pub fn recip(&self, p: &Piece) -> Option<Af> {
        let c = self.c;
        let (l, q) = (self.first(p), self.second(p));
        let dr = l + q + self.e;
        let inv = CInterval::ONE.checked_div(c).ok()?;
        let (inv2, inv3) = (inv * inv, inv * inv * inv);
        let qe = q + self.e;
        let cube = (dr * dr * dr).checked_div(c * c * c * (c + dr)).ok()?;
        let ll = Af::outer(&self.g, &self.g);
        Some(Af {
            c: inv,
            g: self.g.iter().map(|&g| -(g * inv2)).collect(),
            h: self
                .h
                .iter()
                .zip(ll)
                .map(|(&h, x)| x * inv3 - h * inv2)
                .collect(),
            e: (CInterval::real(Interval::from_bounds(2.0, 2.0)) * l * qe + qe * qe) * inv3
                - self.e * inv2
                - cube,
        })
    }

    pub fn div(&self, o: &Af, p: &Piece) -> Option<Af> {
        Some(self.mul(&o.recip(p)?, p))
    }

    /// The same form around a moved centre: with `delta = shift + delta'`,
    /// the terms in `delta'` (the second-order ones and the error stay; the
    /// first-order ones gain `2 h_kk shift_k + sum_m h_km shift_m`). Valid on
    /// any piece inside the one the form was made for.
    pub fn shifted(&self, shift: &[Interval]) -> Af {
        let d = self.g.len();
        let mut c = self.c;
        let mut g = self.g.clone();
        for k in 0..d {
            c = c + self.g[k].scale(shift[k]);
            for m in k..d {
                let h = self.h[pair_index(k, m, d)];
                if k == m {
                    c = c + h.scale(shift[k].sqr());
                    g[k] = g[k] + h.scale(shift[k].scale(2.0));
                } else {
                    c = c + h.scale(shift[k] * shift[m]);
                    g[k] = g[k] + h.scale(shift[m]);
                    g[m] = g[m] + h.scale(shift[k]);
                }
            }
        }
        Af {
            c,
            g,
            h: self.h.clone(),
            e: self.e,
        }
    }
}

/// The range over the piece of `sum_i a_i b_i`, a sum of products of
/// second-order forms, with the products' third-order terms gathered by
/// monomial before they are bounded: where the sum's own third-order part
/// is small (a residual that vanishes to second order) its terms cancel,
/// which a product's range bound alone cannot see. Fourth-order terms and
/// the errors are bounded by ranges.
pub fn sum_of_products_range(terms: &[(&Af, &Af)], piece: &Piece) -> CInterval {
    let d = piece.d();
    let Some(&(first, _)) = terms.first() else {
        return CInterval::ZERO;
    };
    let mut acc = Af::constant(CInterval::ZERO, first.g.len());
    let mut cubic = vec![CInterval::ZERO; d * d * d];
    let mut rest = CInterval::ZERO;
    let slot = |i: usize, j: usize, l: usize| {
        let mut t = [i, j, l];
        t.sort_unstable();
        (t[0] * d + t[1]) * d + t[2]
    };
    for &(a, b) in terms {
        acc.c = acc.c + a.c * b.c;
        for k in 0..d {
            acc.g[k] = acc.g[k] + a.c * b.g[k] + b.c * a.g[k];
        }
        let gg = Af::outer(&a.g, &b.g);
        let zero = CInterval::ZERO;
        for (pi, x) in gg.into_iter().enumerate() {
            // Exact zeros skipped, as in the cubic sums below: the same bits.
            let (ah, bh) = (a.h[pi], b.h[pi]);
            let mut v = acc.h[pi];
            if bh != zero {
                v = v + a.c * bh;
            }
            if ah != zero {
                v = v + b.c * ah;
            }
            acc.h[pi] = v + x;
        }
        // Most second derivatives of a model's entries, and all of a
        // first-order form's, are exact zeros: their products add exact zeros
        // to the cubic sums, so skipping them leaves every bit as it was
        // (with 15 parameters, this loop was most of a piece's time).
        for m in 0..d {
            for q in m..d {
                let pi = pair_index(m, q, d);
                let (ah, bh) = (a.h[pi], b.h[pi]);
                if ah == zero && bh == zero {
                    continue;
                }
                for k in 0..d {
                    let s = slot(k, m, q);
                    cubic[s] = if ah == zero {
                        cubic[s] + a.g[k] * bh
                    } else if bh == zero {
                        cubic[s] + b.g[k] * ah
                    } else {
                        cubic[s] + a.g[k] * bh + b.g[k] * ah
                    };
                }
            }
        }
        let (qa, qb) = (a.second(piece), b.second(piece));
        let (la, lb) = (a.first(piece), b.first(piece));
        rest = rest + qa * qb + a.c * b.e + a.e * (b.c + lb + qb + b.e) + (la + qa) * b.e;
    }
    let mut range = acc.range(piece) + rest;
    for i in 0..d {
        for j in i..d {
            for l in j..d {
                let c = cubic[(i * d + j) * d + l];
                let m = piece.pairs[pair_index(i, j, d)] * piece.deltas[l];
                range = range + c.scale(m);
            }
        }
    }
    range
}

fn pt(z: Complex<f64>) -> CInterval {
    CInterval::new(
        Interval::from_bounds(z.re, z.re),
        Interval::from_bounds(z.im, z.im),
    )
}

fn real(x: f64) -> CInterval {
    CInterval::real(Interval::from_bounds(x, x))
}

/// The family over a piece as second-order forms, entry by entry
/// (column-major): `A(c) + sum_k A_k delta_k + sum_{k <= m} A_km delta_k
/// delta_m + E`, with float `A_k` and `A_km` (the midpoints of the
/// derivatives at the centre and of the Hessian over the piece), and `E`
/// the rest by Taylor's theorem with the Lagrange remainder; and its range.
pub struct PieceForm {
    pub n: usize,
    pub piece: Piece,
    pub entries: Vec<Af>,
    pub range: Vec<Interval>,
}

impl PieceForm {
    /// From the hyper-duals of the entries (row by row) at the centre (thin)
    /// and over the piece, its radii and its plain enclosure `boxed`.
    pub fn new(
        at: &[HyperDual],
        over: &[HyperDual],
        boxed: &[Interval],
        radii: &[f64],
        n: usize,
    ) -> Option<PieceForm> {
        let d = radii.len();
        let piece = Piece::new(radii);
        let mut entries = Vec::with_capacity(n * n);
        let mut range = Vec::with_capacity(n * n);
        for idx in 0..n * n {
            let o = (idx % n) * n + idx / n; // row-major output of (i, j)
            let (a, w) = (&at[o], &over[o]);
            let mut e = Interval::ZERO;
            let mut g = Vec::with_capacity(d);
            for k in 0..d {
                let gk = a.grad[k].mid();
                e = e + (a.grad[k] - Interval::from_bounds(gk, gk)) * piece.deltas[k];
                g.push(real(gk));
            }
            let mut h = vec![CInterval::ZERO; d * (d + 1) / 2];
            for k in 0..d {
                for m in k..d {
                    let pi = pair_index(k, m, d);
                    // 1/2 sum_{k,m} H_km delta_k delta_m: H_kk / 2 on the
                    // diagonal, H_km once for each pair k < m.
                    let hk = if k == m {
                        w.hess[pi].scale(0.5)
                    } else {
                        w.hess[pi]
                    };
                    let hm = hk.mid();
                    if !hm.is_finite() {
                        return None;
                    }
                    e = e + (hk - Interval::from_bounds(hm, hm)) * piece.pairs[pi];
                    h[pi] = real(hm);
                }
            }
            let form = Af {
                c: CInterval::real(a.value),
                g,
                h,
                e: CInterval::real(e),
            };
            let r = form.range(&piece).re;
            range.push(r.intersection(boxed[o]).unwrap_or(r));
            entries.push(form);
        }
        if !range.iter().all(|x| x.is_bounded()) {
            return None;
        }
        Some(PieceForm {
            n,
            piece,
            entries,
            range,
        })
    }

    /// The same family, transposed (for left eigenvectors).
    pub fn transpose(&self) -> PieceForm {
        let n = self.n;
        let t = |i: usize| i / n + (i % n) * n;
        PieceForm {
            n,
            piece: self.piece.clone(),
            entries: (0..n * n).map(|i| self.entries[t(i)].clone()).collect(),
            range: (0..n * n).map(|i| self.range[t(i)]).collect(),
        }
    }

    /// A basis change `B = T^-1 A T` applied to every part of every entry
    /// (a linear map), with `T^-1` in `ti` and `T` in `t` (interval
    /// matrices, column-major); the range is the range of the new forms.
    pub fn similar(&self, t: &[Interval], ti: &[Interval]) -> Option<PieceForm> {
        let n = self.n;
        let d = self.piece.d();
        let apply = |part: &dyn Fn(&Af) -> CInterval| -> Vec<CInterval> {
            // (T^-1 X T)_ij = sum_ab ti_ia X_ab t_bj.
            let x: Vec<CInterval> = self.entries.iter().map(part).collect();
            let mut xt = vec![CInterval::ZERO; n * n];
            for j in 0..n {
                for a in 0..n {
                    xt[a + j * n] =
                        (0..n).fold(CInterval::ZERO, |s, b| s + x[a + b * n].scale(t[b + j * n]));
                }
            }
            let mut out = vec![CInterval::ZERO; n * n];
            for j in 0..n {
                for i in 0..n {
                    out[i + j * n] = (0..n).fold(CInterval::ZERO, |s, a| {
                        s + xt[a + j * n].scale(ti[i + a * n])
                    });
                }
            }
            out
        };
        let c = apply(&|f: &Af| f.c);
        let e = apply(&|f: &Af| f.e);
        let g: Vec<Vec<CInterval>> = (0..d).map(|k| apply(&|f: &Af| f.g[k])).collect();
        let h: Vec<Vec<CInterval>> = (0..d * (d + 1) / 2)
            .map(|k| apply(&|f: &Af| f.h[k]))
            .collect();
        // Float first- and second-order parts again: their widths go to E.
        let mut entries = Vec::with_capacity(n * n);
        let mut range = Vec::with_capacity(n * n);
        for idx in 0..n * n {
            let mut err = e[idx];
            let mut thin = |x: CInterval, q: Interval| -> Option<CInterval> {
                let m = x.mid();
                if !(m.re.is_finite() && m.im.is_finite()) {
                    return None;
                }
                err = err + (x - pt(m)).scale(q);
                Some(pt(m))
            };
            let gs = (0..d)
                .map(|k| thin(g[k][idx], self.piece.deltas[k]))
                .collect::<Option<Vec<_>>>()?;
            let hs = (0..h.len())
                .map(|k| thin(h[k][idx], self.piece.pairs[k]))
                .collect::<Option<Vec<_>>>()?;
            let form = Af {
                c: c[idx],
                g: gs,
                h: hs,
                e: err,
            };
            range.push(form.range(&self.piece).re);
            entries.push(form);
        }
        if !range.iter().all(|x| x.is_bounded()) {
            return None;
        }
        Some(PieceForm {
            n,
            piece: self.piece.clone(),
            entries,
            range,
        })
    }
}

/// An eigenvalue and its eigenvector over a piece, as forms: for every `p`
/// the matrix `A(p)` has exactly one eigenpair in them (`v_k = 1` at the
/// vector's largest entry).
pub struct FormPair {
    pub value: Af,
    pub vector: Vec<Af>,
}

/// `sum_j a_j b_j` over complex intervals.
fn cdot(a: impl Iterator<Item = CInterval>, b: impl Iterator<Item = CInterval>) -> CInterval {
    a.zip(b).fold(CInterval::ZERO, |s, (x, y)| s + x * y)
}

fn finite(x: &[Complex<f64>]) -> bool {
    x.iter().all(|z| z.re.is_finite() && z.im.is_finite())
}

/// The eigenpair of the piece's matrices near the float pair `(l, v)` of the
/// centre's midpoint, or `None` where it does not verify.
///
/// The guess is the pair's Taylor polynomial of degree 2 in floats: with
/// `x = (lambda, v_i for i != k)` and the slope matrix `S` (columns of
/// `A - l I` for `i != k`, `-v` for `lambda`), `S x_k = -A_k v` and
/// `S x_km = -(A_k v_m + A_m v_k + A_km v - lambda_k v_m - lambda_m v_k)`
/// (halved terms on the diagonal). Its residual over the piece is then of
/// third order, and so is the Krawczyk box around it.
pub fn form_pair(m: &PieceForm, l: Complex<f64>, v: &[Complex<f64>]) -> Option<FormPair> {
    let n = m.n;
    let piece = &m.piece;
    let d = piece.d();
    let k = (0..n).max_by(|&a, &b| v[a].norm().total_cmp(&v[b].norm()))?;
    if v[k].norm() == 0.0 {
        return None;
    }
    let vt: Vec<Complex<f64>> = v.iter().map(|z| z / v[k]).collect();
    let entry = |i: usize, j: usize| &m.entries[i + j * n];
    let s_float = DMatrix::from_fn(n, n, |i, j| {
        if j == k {
            -vt[i]
        } else {
            let shift = if i == j { l } else { Complex::new(0.0, 0.0) };
            Complex::new(entry(i, j).c.re.mid(), 0.0) - shift
        }
    });
    let r = s_float.try_inverse()?;
    if !finite(r.as_slice()) {
        return None;
    }
    let solve = |b: &[Complex<f64>]| -> Vec<Complex<f64>> {
        (0..n)
            .map(|i| -(0..n).map(|j| r[(i, j)] * b[j]).sum::<Complex<f64>>())
            .collect()
    };
    let float_of = |x: CInterval| x.mid();
    let a_times = |part: &dyn Fn(&Af) -> CInterval, x: &[Complex<f64>]| -> Vec<Complex<f64>> {
        (0..n)
            .map(|i| (0..n).map(|j| float_of(part(entry(i, j))) * x[j]).sum())
            .collect()
    };
    // Splits x into (lambda part, vector with v_k = 0).
    let split = |x: Vec<Complex<f64>>| -> (Complex<f64>, Vec<Complex<f64>>) {
        let lam = x[k];
        let mut w = x;
        w[k] = Complex::new(0.0, 0.0);
        (lam, w)
    };
    let mut dl = Vec::with_capacity(d);
    let mut dv = Vec::with_capacity(d);
    for q in 0..d {
        let (lq, vq) = split(solve(&a_times(&|f: &Af| f.g[q], &vt)));
        dl.push(lq);
        dv.push(vq);
    }
    let mut hl = vec![Complex::new(0.0, 0.0); d * (d + 1) / 2];
    let mut hv = vec![vec![Complex::new(0.0, 0.0); n]; d * (d + 1) / 2];
    for a in 0..d {
        for b in a..d {
            let pi = pair_index(a, b, d);
            let ab = a_times(&|f: &Af| f.g[a], &dv[b]);
            let ba = a_times(&|f: &Af| f.g[b], &dv[a]);
            let hh = a_times(&|f: &Af| f.h[pi], &vt);
            let rhs: Vec<Complex<f64>> = (0..n)
                .map(|i| {
                    let cross = if a == b {
                        ab[i] - dl[a] * dv[a][i]
                    } else {
                        ab[i] + ba[i] - dl[a] * dv[b][i] - dl[b] * dv[a][i]
                    };
                    cross + hh[i]
                })
                .collect();
            let (lh, vh) = split(solve(&rhs));
            hl[pi] = lh;
            hv[pi] = vh;
        }
    }
    if !(finite(&dl) && finite(&hl) && dv.iter().chain(&hv).all(|x| finite(x))) {
        return None;
    }
    let value = Af {
        c: pt(l),
        g: dl.iter().map(|&z| pt(z)).collect(),
        h: hl.iter().map(|&z| pt(z)).collect(),
        e: CInterval::ZERO,
    };
    let vector: Vec<Af> = (0..n)
        .map(|i| Af {
            c: pt(vt[i]),
            g: dv.iter().map(|x| pt(x[i])).collect(),
            h: hv.iter().map(|x| pt(x[i])).collect(),
            e: CInterval::ZERO,
        })
        .collect();
    // The residual A(p) v~ - l~ v~ over the piece.
    let minus_l = value.times(real(-1.0));
    let residual: Vec<CInterval> = (0..n)
        .map(|i| {
            let mut products: Vec<(&Af, &Af)> = vec![(&vector[i], &minus_l)];
            products.extend(vector.iter().enumerate().map(|(j, vj)| (entry(i, j), vj)));
            sum_of_products_range(&products, piece)
        })
        .collect();
    // The preconditioner moves with the piece: R(delta) = R - sum_k R S_k R
    // delta_k, the first-order inverse of S(delta) = S0 + sum_k S_k delta_k
    // + ..., so that I - R(delta) S(delta) is of second order in delta where
    // a fixed R leaves it first order, and the step contracts on pieces
    // several times wider. Any R(delta) is a valid preconditioner at each p;
    // these forms define it exactly (float coefficients, no error box).
    let slope = |q: usize| -> DMatrix<Complex<f64>> {
        DMatrix::from_fn(n, n, |i, j| {
            if j == k {
                -dv[q][i]
            } else {
                let shift = if i == j {
                    dl[q]
                } else {
                    Complex::new(0.0, 0.0)
                };
                float_of(entry(i, j).g[q]) - shift
            }
        })
    };
    let moves: Vec<DMatrix<Complex<f64>>> = (0..d).map(|q| -(&r * slope(q) * &r)).collect();
    if !moves.iter().all(|x| finite(x.as_slice())) {
        return None;
    }
    let pre: Vec<Af> = (0..n * n)
        .map(|ij| {
            let (i, j) = (ij % n, ij / n);
            let mut f = Af::constant(pt(r[(i, j)]), d);
            for (q, mq) in moves.iter().enumerate() {
                f.g[q] = pt(mq[(i, j)]);
            }
            f
        })
        .collect();
    let pre_at = |i: usize, j: usize| &pre[i + j * n];
    let pre_range: Vec<CInterval> = pre.iter().map(|f| f.range(piece)).collect();
    let r_times = |x: &[CInterval]| -> Vec<CInterval> {
        (0..n)
            .map(|i| cdot((0..n).map(|j| pre_range[i + j * n]), x.iter().copied()))
            .collect()
    };
    let z: Vec<CInterval> = r_times(&residual).into_iter().map(|x| -x).collect();
    // S's columns j != k as forms: A(p) - lambda~ on the diagonal.
    let columns: Vec<Af> = (0..n * n)
        .map(|ij| {
            let (i, j) = (ij % n, ij / n);
            if j == k {
                Af::constant(CInterval::ZERO, d)
            } else if i == j {
                entry(i, j).sub(&value)
            } else {
                entry(i, j).clone()
            }
        })
        .collect();
    let mut fixed = vec![CInterval::ZERO; n * n]; // I - R S over the columns j != k
    for j in (0..n).filter(|&j| j != k) {
        for i in 0..n {
            let products: Vec<(&Af, &Af)> = (0..n)
                .map(|l| (pre_at(i, l), &columns[l + j * n]))
                .collect();
            let one = if i == j {
                CInterval::ONE
            } else {
                CInterval::ZERO
            };
            fixed[i + j * n] = one - sum_of_products_range(&products, piece);
        }
    }
    // Column k of I - R S(X) is e_k + R (v~ + y) over X, with v_k = 1: its
    // part e_k + R(delta) v~(delta) is of second order.
    let column_k: Vec<CInterval> = (0..n)
        .map(|i| {
            let products: Vec<(&Af, &Af)> = (0..n).map(|l| (pre_at(i, l), &vector[l])).collect();
            let one = if i == k {
                CInterval::ONE
            } else {
                CInterval::ZERO
            };
            one + sum_of_products_range(&products, piece)
        })
        .collect();
    let mut y: Vec<CInterval> = z.iter().map(|&zi| inflate(zi)).collect();
    for _ in 0..ATTEMPTS {
        let yv: Vec<CInterval> = (0..n)
            .map(|i| if i == k { CInterval::ZERO } else { y[i] })
            .collect();
        let ry = r_times(&yv);
        let kx: Vec<CInterval> = (0..n)
            .map(|i| {
                let col_k = column_k[i] + ry[i];
                let rest = cdot(
                    (0..n).filter(|&j| j != k).map(|j| fixed[i + j * n]),
                    (0..n).filter(|&j| j != k).map(|j| y[j]),
                );
                z[i] + col_k * y[k] + rest
            })
            .collect();
        if !kx.iter().all(|x| x.is_bounded()) {
            return None;
        }
        if kx.iter().zip(&y).all(|(a, b)| a.inside(*b)) {
            let mut value = value;
            value.e = kx[k];
            let mut vector = vector;
            for (i, x) in vector.iter_mut().enumerate() {
                if i != k {
                    x.e = kx[i];
                }
            }
            return Some(FormPair { value, vector });
        }
        y = kx.iter().map(|&a| inflate(a)).collect();
    }
    None
}

/// `x` widened by a tenth of its magnitude and a little more.
fn inflate(x: CInterval) -> CInterval {
    let grow = |v: Interval| {
        let r = 0.1 * v.mag() + 1e-300;
        v + Interval::from_bounds(-r, r)
    };
    CInterval::new(grow(x.re), grow(x.im))
}

/// The coefficients `c_j = v_j (u_j^T y0) / (u_j^T v_j)` of every mode in
/// every state (`[j][i]`), as forms, from right and left pairs.
pub fn coefficients(
    right: &[FormPair],
    left: &[FormPair],
    y0: &[CInterval],
    piece: &Piece,
) -> Option<Vec<Vec<Af>>> {
    let d = piece.d();
    right
        .iter()
        .zip(left)
        .map(|(r, l)| {
            let (u, v) = (&l.vector, &r.vector);
            let mut uy = Af::constant(CInterval::ZERO, d);
            let mut uv = Af::constant(CInterval::ZERO, d);
            for i in 0..u.len() {
                uy = uy.add(&u[i].times(y0[i]));
                uv = uv.add(&u[i].mul(&v[i], piece));
            }
            let s = uy.div(&uv, piece)?;
            Some(v.iter().map(|vi| vi.mul(&s, piece)).collect())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn form(d: usize, seed: u64) -> Af {
        // A deterministic spread of complex coefficients.
        let mut x = seed;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut z = || pt(Complex::new(next(), next()));
        Af {
            c: z(),
            g: (0..d).map(|_| z()).collect(),
            h: (0..d * (d + 1) / 2).map(|_| z()).collect(),
            e: CInterval::ZERO,
        }
    }

    /// The form's value at one offset, in intervals.
    fn at(f: &Af, delta: &[f64]) -> CInterval {
        let d = delta.len();
        let x: Vec<Interval> = delta.iter().map(|&v| Interval::from_bounds(v, v)).collect();
        let mut s = f.c + f.e;
        for k in 0..d {
            s = s + f.g[k].scale(x[k]);
            for m in k..d {
                s = s + f.h[pair_index(k, m, d)].scale(x[k] * x[m]);
            }
        }
        s
    }

    fn meets(a: CInterval, b: CInterval) -> bool {
        a.re.lo() <= b.re.hi()
            && b.re.lo() <= a.re.hi()
            && a.im.lo() <= b.im.hi()
            && b.im.lo() <= a.im.hi()
    }

    #[test]
    fn a_shifted_form_takes_the_same_values() {
        let d = 3;
        let f = form(d, 7);
        let shift = [0.25, -0.125, 0.375];
        let si: Vec<Interval> = shift.iter().map(|&v| Interval::from_bounds(v, v)).collect();
        let g = f.shifted(&si);
        for k in 0..20 {
            let u = [
                0.1 * k as f64 - 1.0,
                0.05 * k as f64 - 0.5,
                0.3 - 0.02 * k as f64,
            ];
            let moved: Vec<f64> = (0..d).map(|m| u[m] - shift[m]).collect();
            assert!(meets(at(&f, &u), at(&g, &moved)), "{k}");
        }
    }

    #[test]
    fn sums_of_products_hold_sampled_values_and_see_cancellation() {
        let d = 3;
        let piece = Piece::new(&[0.2, 0.1, 0.3]);
        let (a, b, c) = (form(d, 1), form(d, 2), form(d, 3));
        let minus_a = a.times(real(-1.0));
        let range = sum_of_products_range(&[(&a, &b), (&c, &b)], &piece);
        for k in 0..27 {
            let u = [
                0.2 * ((k % 3) as f64 - 1.0),
                0.1 * ((k / 3 % 3) as f64 - 1.0),
                0.3 * ((k / 9) as f64 - 1.0),
            ];
            let v = at(&a, &u) * at(&b, &u) + at(&c, &u) * at(&b, &u);
            assert!(meets(range, v), "{k}: {v:?} outside {range:?}");
        }
        // a b - a b: its third-order terms cancel (what is left is the
        // fourth-order ones' bound), where the product bounds keep each
        // product's.
        let zero = sum_of_products_range(&[(&a, &b), (&minus_a, &b)], &piece);
        let products = a.mul(&b, &piece).sub(&a.mul(&b, &piece)).range(&piece);
        assert!(
            zero.mag() < 0.25 * products.mag(),
            "{zero:?} vs {products:?}"
        );
    }
}
