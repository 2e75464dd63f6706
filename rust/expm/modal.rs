//! `exp(A t)` of a point (or nearly point) matrix in its real modal basis,
//! for large `||A t||`.
//!
//! Scaling and squaring loses about a bit per squaring: each squaring
//! doubles the relative width, and on an oscillating mode `|E|^2` exceeds
//! `|E^2|` by up to `sqrt 2` more. At `||A t|| ~ 2^18` that is far above
//! what a point matrix, known exactly, deserves. Here no squaring runs on the
//! oscillation:
//!
//! * `T` is a float basis of real eigenvectors (`Re v`, `Im v` for a complex
//!   pair), `R ~ inv(T)` in floats, and `T^-1 in R + Z` from the residual
//!   `C = I - R T` computed exactly (so `Z` is about `u |C| |R|`, not
//!   `u cond(T) |R|`).
//! * `B = T^-1 A T` is enclosed from error-free dot products, so its width is
//!   about an ulp of each entry. It is nearly block diagonal, with blocks
//!   close to `[[s, w], [-w, s]]` (a complex pair `s +- i w`) or `[s]`.
//! * `P` is that block-diagonal float matrix. Each block is normal, so
//!   `exp(P t)` is `e^(s t) [[cos w t, sin w t], [-sin w t, cos w t]]`, from
//!   rigorous scalar `exp`, `cos` and `sin`, with `||exp(P_i t)||_2 = e^(s_i t)`.
//! * `N = B - P` is tiny. With `nu_ij >= ||N_ij||_2` (blocks), the block norms
//!   of `exp(B t) - exp(P t)` are at most those of `exp((S + nu) t) - exp(S t)`,
//!   `S = diag(s_i)`: a comparison (Metzler) system, whose difference is the
//!   corner of `exp([[S + nu, nu], [0, S]] t)`, enclosed by scaling and squaring
//!   on a matrix without rotations. A coupling between two modes thus counts
//!   about `nu / |s_i - s_j|`, not `nu t`.
//! * `exp(A t) = T exp(B t) T^-1` exactly, so `T E (R + Z)` in interval
//!   arithmetic encloses it.
//!
//! Every step is rigorous on its own; where one cannot be made (a defective
//! or badly conditioned basis, a non-finite value), the caller keeps the
//! scaling-and-squaring enclosure alone.

use super::balance;
use crate::interval::Interval;
use crate::matrix::{mul_into, norm_inf};
use crate::round::{self, exp2i};
use nalgebra::{Complex, DMatrix, DVector};

/// Below this magnitude a product's fma residual may be inexact (see `round.rs`).
const TINY: f64 = f64::from_bits(((1023 - 200) as u64) << 52); // 2^-200

/// The largest size the modal path takes: its basis costs O(n^3) floats, the
/// exact dot products O(n^3) error-free terms.
pub(super) const MAX_N: usize = 32;

/// A verified modal basis of `A`: `exp(A t) = T exp(B t) T^-1`, `T^-1 in R + Z`,
/// and `B`'s block structure with its normal part `P` and the norms of `B - P`.
pub(super) struct Modal {
    n: usize,
    /// `T = T1 + T2`, rounded outward.
    t: Vec<Interval>,
    ti: Vec<Interval>,
    /// (first index, size 1 or 2) of each diagonal block.
    blocks: Vec<(usize, usize)>,
    /// Per block: enclosures of `s` and `w` of `P_i = s I + w J` (`w = 0`
    /// for a 1 x 1 block), over every matrix in the set.
    normal: Vec<(Interval, Interval)>,
    /// `nu[i + j m] >= ||(B - P)_ij||_2` for blocks i, j (m blocks).
    nu: Vec<f64>,
}

/// `(s, e)` with `s = RN(a + b)` and `s + e = a + b` exactly (Knuth's TwoSum),
/// or `None` if an intermediate is not finite.
#[inline]
fn two_sum(a: f64, b: f64) -> Option<(f64, f64)> {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s.is_finite() && e.is_finite()).then_some((s, e))
}

/// `c + sum a_k b_k` as `hi + lo + err` exactly, with `hi`, `lo` floats and
/// `err` an interval of width about `n^2 u^2 sum |a_k b_k|`.
///
/// Each product is `p + e` exactly (`e = fma(a, b, -p)`) unless it is tiny,
/// where its directed roundings bound it instead. The `p` and `e` are summed
/// by a cascade of TwoSums, whose rounding errors, all small, are summed in
/// interval arithmetic; `lo` is that tail's midpoint.
fn dot(c: f64, pairs: impl Iterator<Item = (f64, f64)>) -> Option<(f64, f64, Interval)> {
    fn push(s: &mut f64, tail: &mut Interval, x: f64) -> Option<()> {
        let (q, e) = two_sum(*s, x)?;
        *s = q;
        *tail = *tail + Interval::from_bounds(e, e);
        Some(())
    }
    let mut s = c;
    let mut tail = Interval::ZERO;
    for (a, b) in pairs {
        let p = a * b;
        if !p.is_finite() {
            return None;
        }
        if a == 0.0 || b == 0.0 {
            continue;
        }
        if p.abs() >= TINY {
            let e = a.mul_add(b, -p);
            push(&mut s, &mut tail, p)?;
            push(&mut s, &mut tail, e)?;
        } else {
            let (lo, hi) = round::mul_round(a, b);
            tail = tail + Interval::from_bounds(lo, hi);
        }
    }
    if !tail.is_bounded() {
        return None;
    }
    let lo = tail.mid();
    let err = tail - Interval::from_bounds(lo, lo);
    err.is_bounded().then_some((s, lo, err))
}

/// `hi + lo + err` as one interval.
#[inline]
fn hull3(hi: f64, lo: f64, err: Interval) -> Interval {
    Interval::from_bounds(hi, hi) + Interval::from_bounds(lo, lo) + err
}

fn point(x: f64) -> Interval {
    Interval::from_bounds(x, x)
}

/// `a b` for column-major n x n interval matrices, every bound rounded exactly.
fn mul(a: &[Interval], b: &[Interval], n: usize) -> Vec<Interval> {
    let mut out = vec![Interval::ZERO; n * n];
    mul_into(a, b, &mut out, n, n, n);
    out
}

/// (first index, size 1 or 2) of each diagonal block of `B`.
pub(crate) type Blocks = Vec<(usize, usize)>;

/// The float eigenvector basis of the column-major `m` (real columns for a
/// real eigenvalue, `Re v`, `Im v` for a pair `s +- i w`, `w > 0`), and its blocks.
///
/// The eigenvectors come from the balanced matrix (its row and column scales
/// are comparable, so the basis is better conditioned) by two steps of
/// inverse iteration at each eigenvalue of the real Schur form.
pub(crate) fn float_basis(m: &[f64], n: usize) -> Option<(Vec<f64>, Blocks)> {
    let mut e = vec![0i32; n];
    balance::balance_into(|i, j| m[i + j * n].abs(), &mut e);
    let mb = DMatrix::from_fn(n, n, |i, j| m[i + j * n] * exp2i(e[j] - e[i]));
    if mb.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = super::blocks::real_schur(mb.clone())?;
    let eig = schur.complex_eigenvalues();
    let (up, down) = (
        eig.iter().filter(|l| l.im > 0.0).count(),
        eig.iter().filter(|l| l.im < 0.0).count(),
    );
    if up != down || eig.iter().any(|l| !l.re.is_finite() || !l.im.is_finite()) {
        return None;
    }
    let scale = mb.amax().max(f64::MIN_POSITIVE);
    let mc: DMatrix<Complex<f64>> = mb.map(|v| Complex::new(v, 0.0));
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut blocks = Vec::new();
    for l in eig.iter().filter(|l| l.im >= 0.0) {
        let v = eigenvector(&mc, *l, scale)?;
        let start = cols.len();
        if l.im == 0.0 {
            // A real eigenvalue has a real eigenvector; v is one times a phase.
            let k = (0..n).max_by(|&a, &b| v[a].norm().total_cmp(&v[b].norm()))?;
            let phase = v[k].conj() / v[k].norm();
            let x: Vec<f64> = v.iter().map(|z| (z * phase).re).collect();
            let norm = x.iter().map(|a| a * a).sum::<f64>().sqrt();
            cols.push(x.iter().map(|a| a / norm).collect());
            blocks.push((start, 1));
        } else {
            // The phase that makes Re v and Im v orthogonal conditions the pair best.
            let (x, y): (Vec<f64>, Vec<f64>) = v.iter().map(|z| (z.re, z.im)).unzip();
            let (a, b) = (dot_f(&x, &x), dot_f(&y, &y));
            let phi = 0.5 * (-2.0 * dot_f(&x, &y)).atan2(a - b);
            let rot = Complex::new(phi.cos(), phi.sin());
            let w: Vec<Complex<f64>> = v.iter().map(|z| z * rot).collect();
            let norm = w.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            // Both columns scaled alike: the block keeps the form [[s, w], [-w, s]].
            cols.push(w.iter().map(|z| z.re / norm).collect());
            cols.push(w.iter().map(|z| z.im / norm).collect());
            blocks.push((start, 2));
        }
    }
    if cols.len() != n {
        return None;
    }
    // Undo the balancing: T = D T_b (rows times 2^e_i). Rounding here is
    // harmless: T is whatever float matrix results, and is verified as such.
    let t: Vec<f64> = (0..n * n)
        .map(|k| cols[k / n][k % n] * exp2i(e[k % n]))
        .collect();
    t.iter().all(|v| v.is_finite()).then_some((t, blocks))
}

fn dot_f(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// An approximate eigenvector of `mc` for the eigenvalue `l`: two steps of
/// inverse iteration, shifted a little where `mc - l I` is exactly singular.
pub(crate) fn eigenvector(
    mc: &DMatrix<Complex<f64>>,
    l: Complex<f64>,
    scale: f64,
) -> Option<DVector<Complex<f64>>> {
    let n = mc.nrows();
    for attempt in 0..3 {
        let shift = l + Complex::new(scale * 1e-14 * attempt as f64, 0.0);
        let lu = (mc - DMatrix::<Complex<f64>>::identity(n, n) * shift).lu();
        let mut v = DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.37 * i as f64, 0.0));
        let mut ok = true;
        for _ in 0..2 {
            match lu.solve(&v) {
                Some(w) if w.iter().all(|z| z.re.is_finite() && z.im.is_finite()) => {
                    let norm = w.iter().map(|z| z.norm()).fold(0.0, f64::max);
                    if !(norm > 0.0 && norm.is_finite()) {
                        ok = false;
                        break;
                    }
                    v = w.map(|z| z / norm);
                }
                _ => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            return Some(v);
        }
    }
    None
}

/// The rigorous part of a basis `T = T1 + T2` (two float matrices, summed
/// exactly): `R ~ inv(T1)`, `Z` with `T^-1 in R + Z`, and `B` enclosing
/// `T^-1 M T` for every `M` with `|M - Am| <= Ar` entrywise.
pub(crate) struct Similarity {
    r: Vec<f64>,
    z: Vec<Interval>,
    /// `M T = H + L + W`: floats H, L and a small interval W.
    h: Vec<f64>,
    l: Vec<f64>,
    /// `R W + Z (H + L + W)`: with `R (H + L)`, this is `B`.
    rest: Vec<Interval>,
}

/// The [`Similarity`] of a basis and an enclosure of `B`.
pub(crate) fn similarity(
    am: &[f64],
    ar: &[f64],
    t1: &[f64],
    t2: &[f64],
    n: usize,
) -> Option<(Similarity, Vec<Interval>)> {
    let at = |m: &[f64], i: usize, j: usize| m[i + j * n];
    let r = DMatrix::from_column_slice(n, n, t1).try_inverse()?;
    let r: Vec<f64> = r.as_slice().to_vec();
    if r.iter().any(|v| !v.is_finite()) {
        return None;
    }
    // C = I - R T, from exact dot products: about an ulp of each entry wide.
    let mut c = vec![Interval::ZERO; n * n];
    for j in 0..n {
        for i in 0..n {
            let delta = if i == j { 1.0 } else { 0.0 };
            let pairs = (0..n)
                .map(|l| (-at(&r, i, l), at(t1, l, j)))
                .chain((0..n).map(|l| (-at(&r, i, l), at(t2, l, j))));
            let (hi, lo, err) = dot(delta, pairs)?;
            c[i + j * n] = hull3(hi, lo, err);
        }
    }
    let rv: Vec<Interval> = r.iter().map(|&v| point(v)).collect();
    let c_norm = norm_inf(&c, n, n);
    if c_norm.is_nan() || c_norm >= 0.5 {
        return None;
    }
    // T^-1 = (I - C)^-1 R = R + C R + C^2 (I - C)^-1 R, and the last term is at
    // most ||C||^2 ||R|| / (1 - ||C||) in the infinity norm, so in every entry.
    let r_norm = norm_inf(&rv, n, n);
    let ball = round::div_up(
        round::mul_up(round::mul_up(c_norm, c_norm), r_norm),
        round::sub_down(1.0, c_norm),
    );
    if !ball.is_finite() {
        return None;
    }
    let ball = Interval::from_bounds(-ball, ball);
    let z: Vec<Interval> = mul(&c, &rv, n).into_iter().map(|v| v + ball).collect();
    // M T = H + L + W: H, L floats from exact dot products of Am T, W their
    // remainder and the radius of A.
    let mut h = vec![0.0; n * n];
    let mut l = vec![0.0; n * n];
    let mut w = vec![Interval::ZERO; n * n];
    for j in 0..n {
        for i in 0..n {
            let pairs = (0..n)
                .map(|k| (at(am, i, k), at(t1, k, j)))
                .chain((0..n).map(|k| (at(am, i, k), at(t2, k, j))));
            let (hi, lo, err) = dot(0.0, pairs)?;
            let mut spread = 0.0;
            for k in 0..n {
                let tk = round::add_up(at(t1, k, j).abs(), at(t2, k, j).abs());
                spread = round::add_up(spread, round::mul_up(at(ar, i, k), tk));
            }
            h[i + j * n] = hi;
            l[i + j * n] = lo;
            w[i + j * n] = err + Interval::from_bounds(-spread, spread);
        }
    }
    // B = T^-1 M T in R (H + L) + R W + Z (H + L + W); the last two are small.
    let mt: Vec<Interval> = (0..n * n)
        .map(|k| point(h[k]) + point(l[k]) + w[k])
        .collect();
    let rest: Vec<Interval> = mul(&rv, &w, n)
        .into_iter()
        .zip(mul(&z, &mt, n))
        .map(|(a, b)| a + b)
        .collect();
    let sim = Similarity { r, z, h, l, rest };
    let zero = vec![0.0; n * n];
    let b = sim.shifted(&zero, n)?;
    Some((sim, b))
}

impl Similarity {
    /// `(R, Z)` with `T^-1 in R + Z`.
    pub(crate) fn inverse(self) -> (Vec<f64>, Vec<Interval>) {
        (self.r, self.z)
    }

    /// An enclosure of `B - shift` for a float matrix `shift`: `R (H + L)`
    /// less the shift by exact dot products, so the width of each entry is
    /// about an ulp of that entry (not of `B`'s), plus the small rest.
    fn shifted(&self, shift: &[f64], n: usize) -> Option<Vec<Interval>> {
        let at = |m: &[f64], i: usize, j: usize| m[i + j * n];
        let mut b = vec![Interval::ZERO; n * n];
        for j in 0..n {
            for i in 0..n {
                let pairs = (0..n)
                    .map(|k| (at(&self.r, i, k), at(&self.h, k, j)))
                    .chain((0..n).map(|k| (at(&self.r, i, k), at(&self.l, k, j))));
                let (hi, lo, err) = dot(-at(shift, i, j), pairs)?;
                let v = hull3(hi, lo, err) + self.rest[i + j * n];
                if !v.is_bounded() {
                    return None;
                }
                b[i + j * n] = v;
            }
        }
        Some(b)
    }
}

/// Each block's normal part `(s, w)` of `P_i = s I + w J` (`J = [[0, 1], [-1, 0]]`),
/// from `B`'s midpoints: any floats would be rigorous, these make `B - P` small.
fn normal_parts(b: &[Interval], n: usize, blocks: &[(usize, usize)]) -> Vec<(f64, f64)> {
    let g = |i: usize, j: usize| b[i + j * n].mid();
    blocks
        .iter()
        .map(|&(k, size)| {
            if size == 1 {
                (g(k, k), 0.0)
            } else {
                (
                    0.5 * (g(k, k) + g(k + 1, k + 1)),
                    0.5 * (g(k, k + 1) - g(k + 1, k)),
                )
            }
        })
        .collect()
}

/// A first-order correction `X` of the basis, `T (I + X)`, from the midpoint
/// of `B = P + N`: `P X - X P = dP - N`, with `dP` the part of `N` that `P`
/// absorbs. Off the diagonal that is the Sylvester equation
/// `P_i X_ij - X_ij P_j = -N_ij`; on a 2 x 2 block `P_i X - X P_i = w [J, X]`
/// is symmetric and traceless, and `X = [[0, 0], [-p/w, -q/w]]` cancels the
/// part `[[p, q], [q, -p]]` of `N_ii`. `None` where an equation is singular.
fn correction(
    b: &[Interval],
    n: usize,
    blocks: &[(usize, usize)],
    normal: &[(f64, f64)],
) -> Option<Vec<f64>> {
    let g = |i: usize, j: usize| b[i + j * n].mid();
    let block = |bi: usize| -> [[f64; 2]; 2] {
        let (s, w) = normal[bi];
        [[s, w], [-w, s]]
    };
    let mut x = vec![0.0; n * n];
    for (bi, &(ki, si)) in blocks.iter().enumerate() {
        for (bj, &(kj, sj)) in blocks.iter().enumerate() {
            if bi == bj {
                if si == 2 {
                    let (_, w) = normal[bi];
                    let p = 0.5 * (g(ki, ki) - g(ki + 1, ki + 1));
                    let q = 0.5 * (g(ki, ki + 1) + g(ki + 1, ki));
                    x[ki + 1 + ki * n] = -p / w;
                    x[ki + 1 + (ki + 1) * n] = -q / w;
                }
                continue;
            }
            // vec(P_i X - X P_j) = (I (x) P_i - P_j^T (x) I) vec(X), X si x sj.
            let (pi, pj) = (block(bi), block(bj));
            let dim = si * sj;
            let mut k = DMatrix::<f64>::zeros(dim, dim);
            let mut rhs = DVector::<f64>::zeros(dim);
            for c in 0..sj {
                for r in 0..si {
                    let row = r + c * si;
                    rhs[row] = -g(ki + r, kj + c);
                    for rr in 0..si {
                        k[(row, rr + c * si)] += pi[r][rr];
                    }
                    for cc in 0..sj {
                        k[(row, r + cc * si)] -= pj[cc][c];
                    }
                }
            }
            let sol = k.lu().solve(&rhs)?;
            for c in 0..sj {
                for r in 0..si {
                    x[ki + r + (kj + c) * n] = sol[r + c * si];
                }
            }
        }
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

impl Modal {
    /// The verified basis of the column-major interval matrix `a`, or `None`
    /// where it cannot be verified (the caller then keeps scaling and squaring).
    ///
    /// A float basis is only as good as its roundings: `B - P` would be about
    /// `u cond(T) ||A||`, and in `exp(B t)` that counts `t` times. So the float
    /// basis `T1` is corrected once, to `T1 + T2` with `T2 = T1 X` a second
    /// float matrix, which leaves `B - P` at about the width of `B`.
    pub(super) fn new(a: &[Interval], n: usize) -> Option<Modal> {
        if n == 0 || n > MAX_N || a.iter().any(|v| !v.is_bounded()) {
            return None;
        }
        // A = Am + [-Ar, Ar] entrywise, Am a float.
        let am: Vec<f64> = a.iter().map(|v| v.mid()).collect();
        let ar: Vec<f64> = a
            .iter()
            .zip(&am)
            .map(|(v, &m)| round::sub_up(v.hi(), m).max(round::sub_up(m, v.lo())))
            .collect();
        let (t1, blocks) = float_basis(&am, n)?;
        let zero = vec![0.0; n * n];
        let (first, first_b) = similarity(&am, &ar, &t1, &zero, n)?;
        let x = correction(&first_b, n, &blocks, &normal_parts(&first_b, n, &blocks))?;
        let t1m = DMatrix::from_column_slice(n, n, &t1);
        let t2: Vec<f64> = (t1m * DMatrix::from_column_slice(n, n, &x))
            .as_slice()
            .to_vec();
        let (t2, sim, b) = match similarity(&am, &ar, &t1, &t2, n) {
            Some((s, b)) if t2.iter().all(|v| v.is_finite()) => (t2, s, b),
            _ => (zero, first, first_b), // the corrected basis did not verify: the first holds
        };
        // N = B - P directly, so that its width is that of N's entries, not B's.
        let normal = normal_parts(&b, n, &blocks);
        let mut p = vec![0.0; n * n];
        for (&(k, size), &(s, om)) in blocks.iter().zip(&normal) {
            for d in 0..size {
                p[k + d + (k + d) * n] = s;
            }
            if size == 2 {
                p[k + (k + 1) * n] = om;
                p[k + 1 + k * n] = -om;
            }
        }
        let mut d = sim.shifted(&p, n)?;
        let Similarity { r, z, .. } = sim;
        // B - P = D. The part of a diagonal block of D that commutes with P_i
        // (a I + b J, from the rounding of s and w to floats) moves into P_i,
        // as intervals: it is the same for every matrix, and exp(P_i t) takes
        // intervals. What is left of the block, [[p, q], [q, -p]], is N_ii.
        let normal: Vec<(Interval, Interval)> = blocks
            .iter()
            .zip(&normal)
            .map(|(&(k, size), &(s, om))| {
                let at = |i: usize, j: usize| d[i + j * n];
                if size == 1 {
                    (point(s) + at(k, k), Interval::ZERO)
                } else {
                    let half = |v: Interval| v.scale(0.5);
                    let a = half(at(k, k) + at(k + 1, k + 1));
                    let b = half(at(k, k + 1) - at(k + 1, k));
                    (point(s) + a, point(om) + b)
                }
            })
            .collect();
        for &(k, size) in &blocks {
            if size == 1 {
                d[k + k * n] = Interval::ZERO;
            } else {
                let at = |i: usize, j: usize| d[i + j * n];
                let p = (at(k, k) - at(k + 1, k + 1)).scale(0.5);
                let q = (at(k, k + 1) + at(k + 1, k)).scale(0.5);
                d[k + k * n] = p;
                d[k + 1 + (k + 1) * n] = -p;
                d[k + (k + 1) * n] = q;
                d[k + 1 + k * n] = q;
            }
        }
        // ||N_ij||_2 <= its Frobenius norm, rounded up.
        let m = blocks.len();
        let mut nu = vec![0.0; m * m];
        for (bi, &(ki, si)) in blocks.iter().enumerate() {
            for (bj, &(kj, sj)) in blocks.iter().enumerate() {
                let mut sq = 0.0;
                for i in ki..ki + si {
                    for j in kj..kj + sj {
                        let v = d[i + j * n].mag();
                        sq = round::add_up(sq, round::mul_up(v, v));
                    }
                }
                let v = round::sqrt_up(sq);
                if !v.is_finite() {
                    return None;
                }
                nu[bi + bj * m] = v;
            }
        }
        let ti: Vec<Interval> = r.iter().zip(&z).map(|(&r, &z)| point(r) + z).collect();
        let t: Vec<Interval> = t1
            .iter()
            .zip(&t2)
            .map(|(&a, &b)| point(a) + point(b))
            .collect();
        Some(Modal {
            n,
            t,
            ti,
            blocks,
            normal,
            nu,
        })
    }

    /// An enclosure of `exp(A t)` (column-major), or `None` where a step
    /// gives no finite bound.
    ///
    /// With `B = P + N` and `nu_ij >= ||N_ij||_2`, the variation of constants
    /// `exp(B t) = exp(P t) + int_0^t exp(P (t - r)) N exp(B r) dr`, in block
    /// norms (`||exp(P_i r)||_2 = e^(s_i r)`, `P_i` being normal), bounds
    /// `||exp(B t)_ij - [i = j] exp(P_i t)||_2` by `Delta_ij`, the same entry
    /// of `exp((S + nu) t) - exp(S t)` (`S = diag(s_i)`): the kernel is
    /// nonnegative, so the comparison system majorises (Gronwall). Its Dyson
    /// series is a sum of nonnegative terms; the first is
    /// `nu_ij phi(s_i, s_j)`, `phi(a, b) = int_0^t e^(a (t - r) + b r) dr`,
    /// and with every `e^(s_i r) <= e^(mu r)` (`mu = max s_i`) the k-th is at
    /// most `e^(mu t) (nu t)^k / k!`, so the rest is at most
    /// `e^(mu t) (e^x - 1 - x) <= e^(mu t) x^2` for `x = ||nu t||_inf <= 1/2`.
    /// A coupling between two modes thus counts about `nu / |s_i - s_j|`.
    pub(super) fn enclose(&self, t: f64) -> Option<Vec<Interval>> {
        let (n, m) = (self.n, self.blocks.len());
        if !t.is_finite() {
            return None;
        }
        // exp(A t) = exp((-A) |t|): with B negated, P's blocks are (-s, -w).
        let (sign, tau) = if t < 0.0 { (-1.0, -t) } else { (1.0, t) };
        let tv = point(tau);
        let rates: Vec<Interval> = self.normal.iter().map(|&(s, _)| s.scale(sign)).collect();
        let growth: Vec<Interval> = rates
            .iter()
            .map(|&s| exp_interval(s * tv))
            .collect::<Option<_>>()?;
        // e^(mu t) for mu >= every s_i: the largest growth.
        let top = growth.iter().map(|g| g.hi()).fold(0.0, f64::max);
        let mut x: f64 = 0.0;
        for i in 0..m {
            let mut row = 0.0;
            for j in 0..m {
                row = round::add_up(row, round::mul_up(self.nu[i + j * m], tau));
            }
            x = x.max(row);
        }
        if x.is_nan() || x > 0.5 {
            return None;
        }
        let rest = round::mul_up(top, round::mul_up(x, x));
        let phi = |i: usize, j: usize| -> f64 {
            // The integrand is at most e^(max(a, b) t), so phi <= t e^(max(a, b) t).
            let crude = round::mul_up(tau, growth[i].hi().max(growth[j].hi()));
            if i == j {
                return crude; // phi(a, a) = t e^(a t) exactly
            }
            // phi(a, b) = (e^(a t) - e^(b t)) / (a - b) for a != b.
            let gap = rates[i] - rates[j];
            match (growth[i] - growth[j]).checked_div(gap) {
                Ok(v) if v.is_bounded() && !gap.contains(0.0) => crude.min(v.hi()),
                _ => crude,
            }
        };
        // E = exp(P tau) plus [-Delta_ij, Delta_ij] on block (i, j).
        let mut e = vec![Interval::ZERO; n * n];
        for (bi, &(ki, si)) in self.blocks.iter().enumerate() {
            if si == 1 {
                e[ki + ki * n] = growth[bi];
            } else {
                let (sin, cos) = sin_cos(self.normal[bi].1.scale(sign) * tv);
                let (c, sn) = (growth[bi] * cos, growth[bi] * sin);
                e[ki + ki * n] = c;
                e[ki + 1 + (ki + 1) * n] = c;
                e[ki + (ki + 1) * n] = sn;
                e[ki + 1 + ki * n] = -sn;
            }
            for (bj, &(kj, sj)) in self.blocks.iter().enumerate() {
                let delta = round::add_up(round::mul_up(self.nu[bi + bj * m], phi(bi, bj)), rest);
                if !delta.is_finite() {
                    return None;
                }
                let ball = Interval::from_bounds(-delta, delta);
                for i in ki..ki + si {
                    for j in kj..kj + sj {
                        e[i + j * n] = e[i + j * n] + ball;
                    }
                }
            }
        }
        let out = mul(&mul(&self.t, &e, n), &self.ti, n);
        out.iter().all(|v| v.is_bounded()).then_some(out)
    }
}

/// ln 2 = LN_2 + l and pi/2 = FRAC_PI_2 + h, with `l` and `h` in these
/// brackets, one ulp of each wide (a test checks them by rationals).
pub(crate) fn ln2_low() -> Interval {
    let l: f64 = 2.319_046_813_846_299_6e-17;
    Interval::from_bounds(l.next_down(), l.next_up())
}

/// See [`ln2_low`].
pub(crate) fn half_pi_low() -> Interval {
    let h: f64 = 6.123_233_995_736_766e-17;
    Interval::from_bounds(h.next_down(), h.next_up())
}

/// `x - k (c + low)` for an integer `k`: `k c = p + e` exactly (an fma), so
/// `x - p` is exact where it matters (Sterbenz) and the width of the result
/// is that of `x` plus about `|k|` ulps of `low`, not an ulp of `k c`.
pub(crate) fn reduce(x: Interval, k: f64, c: f64, low: Interval) -> Interval {
    let p = k * c;
    let e = k.mul_add(c, -p);
    (x - point(p)) - point(e) - point(k) * low
}

/// An enclosure of `e^x` for every `x` in a bounded `x`, or `None` if it may overflow.
///
/// `x = k ln 2 + r` with `|r| <= 0.35 + wid`, `ln 2` in two parts, so `r` is
/// about as wide as `x`. Then
/// `e^r` by its Taylor series of order 20 plus the remainder bound, times `2^k`.
pub(crate) fn exp_interval(x: Interval) -> Option<Interval> {
    if !x.is_bounded() || x.hi() > 709.0 {
        return None;
    }
    if x.hi() < -746.0 {
        return Some(Interval::from_bounds(0.0, f64::from_bits(1)));
    }
    let k = (x.mid() / std::f64::consts::LN_2)
        .round()
        .clamp(-1100.0, 1100.0);
    let r = reduce(x, k, std::f64::consts::LN_2, ln2_low());
    let rm = r.mag();
    let order = 20;
    let rho = super::remainder_bound(rm, order)?;
    let mut s = Interval::ONE;
    for j in (1..=order).rev() {
        s = Interval::ONE + (r * s).div_scalar(j as f64);
    }
    let s = s + Interval::from_bounds(-rho, rho);
    // 2^k in two exact halves, each a normal power of two for |k| <= 1100.
    let k = k as i32;
    let (k1, k2) = (k / 2, k - k / 2);
    let v = s.scale(exp2i(k1)).scale(exp2i(k2));
    let v = Interval::from_bounds(v.lo().max(0.0), v.hi());
    v.is_bounded().then_some(v)
}

/// Enclosures of `(sin y, cos y)` for every `y` in `y`.
///
/// `y = k pi/2 + r`, `pi/2` in two parts (so `r` is about as wide as `y`),
/// then Taylor series of `sin r` and `cos r` of
/// degrees 27 and 26 with the remainder bounds, and the quadrant's signs.
/// Beyond `|r| <= 1` (a huge or wide `y`), `[-1, 1]`.
pub(crate) fn sin_cos(y: Interval) -> (Interval, Interval) {
    let unit = Interval::from_bounds(-1.0, 1.0);
    if !y.is_bounded() || y.mag() > 1e15 {
        return (unit, unit);
    }
    let k = (y.mid() / std::f64::consts::FRAC_PI_2).round();
    let r = reduce(y, k, std::f64::consts::FRAC_PI_2, half_pi_low());
    let rm = r.mag();
    if rm.is_nan() || rm > 1.0 {
        return (unit, unit);
    }
    let r2 = r.sqr();
    let terms = 13;
    let (mut s, mut c) = (Interval::ONE, Interval::ONE);
    for j in (1..=terms).rev() {
        let j = j as f64;
        s = Interval::ONE - (r2 * s).div_scalar((2.0 * j) * (2.0 * j + 1.0));
        c = Interval::ONE - (r2 * c).div_scalar((2.0 * j - 1.0) * (2.0 * j));
    }
    // The next terms are |r|^29/29! and |r|^28/28!; the exponential's tail bounds each.
    let (Some(rs), Some(rc)) = (
        super::remainder_bound(rm, 2 * terms + 2),
        super::remainder_bound(rm, 2 * terms + 1),
    ) else {
        return (unit, unit);
    };
    let sin_r = r * s + Interval::from_bounds(-rs, rs);
    let cos_r = c + Interval::from_bounds(-rc, rc);
    quadrant(k, sin_r, cos_r)
}

/// `(sin y, cos y)` from those of `r = y - k pi/2`, clipped to [-1, 1].
pub(crate) fn quadrant(k: f64, sin_r: Interval, cos_r: Interval) -> (Interval, Interval) {
    let (sin, cos) = match (k.rem_euclid(4.0)) as u8 {
        0 => (sin_r, cos_r),
        1 => (cos_r, -sin_r),
        2 => (-sin_r, -cos_r),
        _ => (-cos_r, sin_r),
    };
    let clip = |v: Interval| Interval::from_bounds(v.lo().max(-1.0), v.hi().min(1.0));
    (clip(sin), clip(cos))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::tests::q;
    use num_bigint::BigInt;
    use num_rational::BigRational;

    fn rat(n: i64, d: i64) -> BigRational {
        BigRational::new(BigInt::from(n), BigInt::from(d))
    }

    /// ln 2 = sum 1/(k 2^k), with a tail below 1/((K+1) 2^K); pi/2 by
    /// Machin's formula, each arctangent's alternating tail below its next
    /// term. Both within 1e-40, far inside the gap to either bracket end.
    #[test]
    fn the_constants_lie_in_their_brackets() {
        let mut ln2_value = rat(0, 1);
        for k in 1..=140u32 {
            ln2_value += BigRational::new(BigInt::from(1), BigInt::from(k) << k as usize);
        }
        let atan = |x: i64| {
            let mut s = rat(0, 1);
            for k in 0..40i64 {
                let term = BigRational::new(
                    BigInt::from(1),
                    BigInt::from(2 * k + 1) * BigInt::from(x).pow(2 * k as u32 + 1),
                );
                s = if k % 2 == 0 { s + term } else { s - term };
            }
            s
        };
        let half_pi_value = (atan(5) * rat(4, 1) - atan(239)) * rat(2, 1);
        let eps = rat(1, 10).pow(40);
        let cases = [
            (std::f64::consts::LN_2, ln2_low(), ln2_value),
            (std::f64::consts::FRAC_PI_2, half_pi_low(), half_pi_value),
        ];
        for (c, low, value) in cases {
            let rest = value - q(c);
            assert!(q(low.lo()) < rest.clone() - eps.clone());
            assert!(q(low.hi()) > rest + eps.clone());
        }
    }

    /// exp, sin and cos against std at points where the reduction matters:
    /// the enclosure holds the float result within an ulp or two, and is a
    /// few ulps wide.
    #[test]
    fn scalar_functions_are_tight() {
        for k in -300..300 {
            let x = k as f64 * 1.37;
            let e = exp_interval(point(x)).unwrap();
            let f = x.exp();
            let ulp = f * f64::EPSILON;
            assert!(
                e.lo() <= f + 2.0 * ulp && e.hi() >= f - 2.0 * ulp,
                "exp({x}) {e:?}"
            );
            assert!(e.wid() <= (8.0 + x.abs()) * ulp, "exp({x}) {e:?}");
            let (s, c) = sin_cos(point(x));
            for (v, f) in [(s, x.sin()), (c, x.cos())] {
                assert!(
                    v.lo() <= f + 1e-15 && v.hi() >= f - 1e-15,
                    "{x}: {v:?} vs {f}"
                );
                assert!(
                    v.wid() <= 4.0 * f64::EPSILON * (1.0 + x.abs()),
                    "{x}: {v:?}"
                );
            }
        }
        assert_eq!(exp_interval(point(800.0)), None);
        assert!(exp_interval(point(-800.0)).unwrap().contains(0.0));
    }
}
