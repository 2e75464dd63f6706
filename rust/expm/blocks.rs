//! A verified block-diagonalising basis of a float matrix, for repeated and
//! defective eigenvalues as well as simple ones.
//!
//! An eigenvector basis fails exactly where the systems of this project need
//! it most: an integrator fed by a step's constant state is a Jordan block of
//! zeros, whose computed eigenvectors are parallel (condition 10^277 on the
//! suspension with a Step road and an output). Here the basis is
//!
//! ```text
//! T = D Q X W,   T^-1 A T = B = diag(B_1, ..., B_c) + (small coupling)
//! ```
//!
//! * `D` balances `A` by powers of two (a better conditioned Schur form);
//! * `Q` is the orthogonal factor of the real Schur form `S = Q^T D^-1 A D Q`,
//!   with 1 x 1 blocks for real eigenvalues and 2 x 2 blocks for complex pairs;
//! * the diagonal blocks of `S` are grouped into clusters of close
//!   eigenvalues, and `X` (unit upper block triangular) removes the coupling
//!   between different clusters by the Sylvester equations
//!   `S_ii X_ij - X_ij S_jj = -(...)` (Bavely and Stewart's block
//!   diagonalisation, done on the unordered Schur form: the recurrence does not
//!   need a cluster's blocks to be adjacent). Inside a cluster the coupling of
//!   `S` stays: one upper quasi-triangular block spanning the cluster's
//!   invariant subspace, so a Jordan block is never split;
//! * `W` turns each 2 x 2 diagonal block into a scaled rotation
//!   `[[s, w], [-w, s]]`, which squares without wrapping.
//!
//! The clusters are chosen by separation against conditioning: the finest
//! single-linkage grouping of the eigenvalues (closest pairs merged first,
//! any two within [`MERGE_FLOOR`] of the scale always) whose `T` has a
//! condition number at most [`MAX_CONDITION`]. A split Jordan block costs
//! `1 / sep` in `X` and fails that test, so it is merged; one cluster of
//! everything gives `T = D Q W`, as well conditioned as the balancing.
//!
//! Nothing above has to be exact: `T` is whatever float matrix results, and
//! only its inverse is verified (`T^-1 in R + Z`, from the exact residual
//! `I - R T`, see `modal::similarity`). Every enclosure built on the basis
//! takes `T^-1 A T` in interval arithmetic, so its rigour never rests on the
//! block structure, only its tightness does.

use super::{balance, modal};
use crate::interval::Interval;
use crate::round::exp2i;
use nalgebra::{DMatrix, DVector, Dyn, Schur};

/// The largest size taken: the basis costs O(n^3) floats per candidate
/// grouping (at most n of them) and its verification O(n^3) exact dot products.
pub const MAX_N: usize = 128;

/// The largest condition number `||T||_1 ||T^-1||_1` accepted. Widths of
/// enclosures carried through the basis grow with it; a grouping beyond it
/// is coarsened (a perturbed Jordan block of size 2 splits by about
/// `sqrt(u)`, which would give 10^8).
pub const MAX_CONDITION: f64 = 1e6;

/// The relative deflation thresholds of the Schur iteration, tried in turn
/// until one converges (see [`real_schur`]).
const SCHUR_TOLERANCES: [f64; 4] = [f64::EPSILON, 1e-13, 1e-11, 1e-9];

/// Eigenvalues closer than this fraction of `max |A_ij|` (balanced) are in one
/// cluster whatever the conditioning: rounding alone moves the eigenvalues of
/// a Jordan block of size k by about `u^(1/k)`.
pub const MERGE_FLOOR: f64 = 1e-6;

/// A verified basis: `T` (column-major floats), an enclosure of `T^-1`, and
/// the structure of `T^-1 A T`.
pub struct BlockBasis {
    pub n: usize,
    pub t: Vec<f64>,
    pub ti: Vec<Interval>,
    /// The sizes of the diagonal blocks of `T^-1 A T` (one per cluster), in order.
    pub clusters: Vec<usize>,
    /// The first index of each 2 x 2 block `[[s, w], [-w, s]]` on the diagonal
    /// (a complex pair; inside a cluster, coupled to its neighbours above).
    pub pairs: Vec<usize>,
    /// `||T||_1 ||R||_1` for the float inverse R, about the condition number.
    pub condition: f64,
}

/// (first index, size 1 or 2) of each diagonal block of a Schur form.
type Blocks = Vec<(usize, usize)>;

/// The verified block basis of the column-major float matrix `a` (n x n),
/// or `None` where none can be verified (a non-finite entry, a Schur form
/// that does not converge, a basis whose residual is not small).
pub fn block_basis(a: &[f64], n: usize) -> Option<BlockBasis> {
    if n == 0 || n > MAX_N || a.len() != n * n || a.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut e = vec![0i32; n];
    balance::balance_into(|i, j| a[i + j * n].abs(), &mut e);
    // Balancing by wildly different powers of two conditions T badly in turn:
    // then the unbalanced matrix is tried too, and the better basis kept.
    let mut best = float_basis(a, n, &e);
    if best.as_ref().is_none_or(|b| b.3 > MAX_CONDITION) {
        let plain = float_basis(a, n, &vec![0; n]);
        if plain
            .as_ref()
            .is_some_and(|p| best.as_ref().is_none_or(|b| p.3 < b.3))
        {
            best = plain;
        }
    }
    let (t, clusters, pairs, condition) = best?;
    let zero = vec![0.0; n * n];
    let (sim, _) = modal::similarity(a, &zero, &t, &zero, n)?;
    let (r, z) = sim.inverse();
    let ti: Vec<Interval> = r
        .iter()
        .zip(z)
        .map(|(&r, z)| Interval::from_bounds(r, r) + z)
        .collect();
    ti.iter().all(|v| v.is_bounded()).then_some(BlockBasis {
        n,
        t,
        ti,
        clusters,
        pairs,
        condition,
    })
}

type FloatBasis = (Vec<f64>, Vec<usize>, Vec<usize>, f64);

/// The float basis for the balancing exponents `e`: (T, cluster sizes, pair
/// starts, condition), the finest grouping within [`MAX_CONDITION`], or the
/// best conditioned one if none is.
fn float_basis(a: &[f64], n: usize, e: &[i32]) -> Option<FloatBasis> {
    let mb = DMatrix::from_fn(n, n, |i, j| a[i + j * n] * exp2i(e[j] - e[i]));
    if mb.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let scale = mb.amax().max(f64::MIN_POSITIVE);
    let (q, s, blocks) = schur_form(mb)?;
    let lambda: Vec<(f64, f64)> = blocks.iter().map(|&(k, size)| eigen(&s, k, size)).collect();
    let m = blocks.len();
    // Single linkage: the pairs of blocks by distance, merged in that order.
    let mut links: Vec<(f64, usize, usize)> = (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .map(|(i, j)| {
            let (dr, di) = (lambda[i].0 - lambda[j].0, lambda[i].1 - lambda[j].1);
            (dr.hypot(di), i, j)
        })
        .collect();
    links.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut parent: Vec<usize> = (0..m).collect();
    fn root(parent: &[usize], mut x: usize) -> usize {
        while parent[x] != x {
            x = parent[x];
        }
        x
    }
    let mut next = 0;
    let mut fallback: Option<FloatBasis> = None;
    loop {
        while next < links.len() && links[next].0 <= MERGE_FLOOR * scale {
            let (_, i, j) = links[next];
            let (ri, rj) = (root(&parent, i), root(&parent, j));
            parent[ri] = rj;
            next += 1;
        }
        let cluster: Vec<usize> = (0..m).map(|i| root(&parent, i)).collect();
        if let Some(basis) = assemble(&q, &s, &blocks, &lambda, &cluster, e) {
            if basis.3 <= MAX_CONDITION {
                return Some(basis);
            }
            if fallback.as_ref().is_none_or(|f| basis.3 < f.3) {
                fallback = Some(basis);
            }
        }
        // The next link that joins two different clusters.
        loop {
            if next >= links.len() {
                return fallback;
            }
            let (_, i, j) = links[next];
            next += 1;
            let (ri, rj) = (root(&parent, i), root(&parent, j));
            if ri != rj {
                parent[ri] = rj;
                break;
            }
        }
    }
}

/// The real Schur form `m = Q S Q^T`, with every 2 x 2 diagonal block holding a
/// complex pair (one with real eigenvalues is triangularised by a rotation).
fn schur_form(m: DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>, Blocks)> {
    let n = m.nrows();
    let schur = real_schur(m)?;
    let (mut q, mut s) = schur.unpack();
    if s.iter().chain(q.iter()).any(|v| !v.is_finite()) {
        return None;
    }
    let mut blocks = Vec::new();
    let mut k = 0;
    while k < n {
        if k + 1 < n && s[(k + 1, k)] != 0.0 {
            let (a, b, c, d) = (s[(k, k)], s[(k, k + 1)], s[(k + 1, k)], s[(k + 1, k + 1)]);
            let p = 0.5 * (a - d);
            let disc = p * p + b * c;
            if disc < 0.0 {
                blocks.push((k, 2));
                k += 2;
                continue;
            }
            // Real eigenvalues: rotate the eigenvector of l = (a + d)/2 + p + sgn sqrt(disc) ...
            // onto the first axis. (x, y) = (l - d, c) solves the second row.
            let root = disc.sqrt();
            let l = 0.5 * (a + d) + if p >= 0.0 { root } else { -root };
            let (x, y) = (l - d, c);
            let r = x.hypot(y);
            if r > 0.0 && r.is_finite() {
                let (cs, sn) = (x / r, y / r);
                // S <- G^T S G, Q <- Q G, G = [[cs, -sn], [sn, cs]] on rows/columns k, k + 1.
                for j in 0..n {
                    let (u, v) = (s[(k, j)], s[(k + 1, j)]);
                    s[(k, j)] = cs * u + sn * v;
                    s[(k + 1, j)] = -sn * u + cs * v;
                }
                for i in 0..n {
                    let (u, v) = (s[(i, k)], s[(i, k + 1)]);
                    s[(i, k)] = cs * u + sn * v;
                    s[(i, k + 1)] = -sn * u + cs * v;
                    let (u, v) = (q[(i, k)], q[(i, k + 1)]);
                    q[(i, k)] = cs * u + sn * v;
                    q[(i, k + 1)] = -sn * u + cs * v;
                }
            }
            s[(k + 1, k)] = 0.0; // what is left is rounding; T is verified as it is
        }
        blocks.push((k, 1));
        k += 1;
    }
    Some((q, s, blocks))
}

/// The real Schur decomposition of `m`, at the tightest of
/// [`SCHUR_TOLERANCES`] that converges. Francis steps without exceptional
/// shifts can stall on a cluster of nearly defective eigenvalues, with a
/// subdiagonal entry stuck just above the deflation threshold; a looser
/// threshold deflates it. Every basis built on the form is verified as it
/// comes, so a looser form costs coupling left between blocks, never rigour.
pub(crate) fn real_schur(m: DMatrix<f64>) -> Option<Schur<f64, Dyn>> {
    let iterations = 64 * m.nrows().max(4);
    SCHUR_TOLERANCES
        .iter()
        .find_map(|&eps| Schur::try_new(m.clone(), eps, iterations))
}

/// The eigenvalue of a diagonal block, `(re, im)` with `im >= 0`.
fn eigen(s: &DMatrix<f64>, k: usize, size: usize) -> (f64, f64) {
    if size == 1 {
        return (s[(k, k)], 0.0);
    }
    let (a, b, c, d) = (s[(k, k)], s[(k, k + 1)], s[(k + 1, k)], s[(k + 1, k + 1)]);
    let p = 0.5 * (a - d);
    (0.5 * (a + d), (-(p * p + b * c)).max(0.0).sqrt())
}

/// `T = D Q X W` for one grouping, its columns grouped by cluster:
/// (T, cluster sizes, pair starts, condition), or `None` where a Sylvester
/// equation is singular or a value is not finite.
fn assemble(
    q: &DMatrix<f64>,
    s: &DMatrix<f64>,
    blocks: &Blocks,
    lambda: &[(f64, f64)],
    cluster: &[usize],
    e: &[i32],
) -> Option<FloatBasis> {
    let n = s.nrows();
    let (x, b) = decouple(s, blocks, cluster)?;
    // W: each 2 x 2 diagonal block of B to [[s, w], [-w, s]]. With
    // M = [[m00, m01], [m10, m11]] and l = s + i w, v = (m01, l - m00) is an
    // eigenvector, and M [Re v, Im v] = [Re v, Im v] [[s, w], [-w, s]]; the
    // phase that makes Re v and Im v orthogonal conditions the pair best.
    let mut w = DMatrix::<f64>::identity(n, n);
    for (&(k, size), &(re, im)) in blocks.iter().zip(lambda) {
        if size != 2 {
            continue;
        }
        let v = [(b[(k, k + 1)], 0.0), (re - b[(k, k)], im)];
        let (xx, yy, xy) = (
            v[0].0 * v[0].0 + v[1].0 * v[1].0,
            v[0].1 * v[0].1 + v[1].1 * v[1].1,
            v[0].0 * v[0].1 + v[1].0 * v[1].1,
        );
        let phi = 0.5 * (-2.0 * xy).atan2(xx - yy);
        let (c, sn) = (phi.cos(), phi.sin());
        for (r, &(vr, vi)) in v.iter().enumerate() {
            w[(k + r, k)] = vr * c - vi * sn;
            w[(k + r, k + 1)] = vr * sn + vi * c;
        }
    }
    let mut t = q * x * w;
    for i in 0..n {
        let f = exp2i(e[i]);
        for j in 0..n {
            t[(i, j)] *= f;
        }
    }
    // Columns to unit size, both of a pair alike (the rotation form stays).
    for &(k, size) in blocks {
        let norm = (t.columns(k, size).norm_squared() / size as f64).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        t.columns_mut(k, size).scale_mut(1.0 / norm);
    }
    // Group the columns by cluster, in the order of the clusters' first blocks.
    let mut order = Vec::with_capacity(n);
    let mut clusters = Vec::new();
    let mut pairs = Vec::new();
    let mut seen: Vec<usize> = Vec::new();
    for &c0 in cluster {
        if seen.contains(&c0) {
            continue;
        }
        seen.push(c0);
        let start = order.len();
        for (&(k, size), &c) in blocks.iter().zip(cluster) {
            if c == c0 {
                if size == 2 {
                    pairs.push(order.len());
                }
                order.extend(k..k + size);
            }
        }
        clusters.push(order.len() - start);
    }
    let mut tp = DMatrix::from_fn(n, n, |i, j| t[(i, order[j])]);
    // Each pair's phase, last: its largest row made (r, 0). A rotation of the
    // pair's columns commutes with its block, so the form stays; what changes
    // is |T|, whose entries the tubes' magnitude bounds multiply (one zero
    // per pair where the orthogonal phase spreads both columns over every row).
    for &k in &pairs {
        let row = (0..n)
            .max_by(|&a, &b| {
                let ra = tp[(a, k)].hypot(tp[(a, k + 1)]);
                let rb = tp[(b, k)].hypot(tp[(b, k + 1)]);
                ra.total_cmp(&rb)
            })
            .unwrap_or(0);
        let r = tp[(row, k)].hypot(tp[(row, k + 1)]);
        if !(r > 0.0 && r.is_finite()) {
            continue;
        }
        let (c, sn) = (tp[(row, k)] / r, tp[(row, k + 1)] / r);
        for i in 0..n {
            let (u, v) = (tp[(i, k)], tp[(i, k + 1)]);
            tp[(i, k)] = c * u + sn * v;
            tp[(i, k + 1)] = c * v - sn * u;
        }
        tp[(row, k + 1)] = 0.0;
    }
    let r = tp.clone().try_inverse()?;
    let norm1 = |m: &DMatrix<f64>| {
        (0..n)
            .map(|j| m.column(j).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let condition = norm1(&tp) * norm1(&r);
    if !condition.is_finite() || tp.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some((tp.as_slice().to_vec(), clusters, pairs, condition))
}

/// `X` (unit upper block triangular) and `B` with `S X = X B`, where `B` keeps
/// `S`'s coupling inside each cluster and has none between clusters.
///
/// Entry (i, j) of `S X = X B` for blocks i < j reads
/// `S_ii X_ij - X_ij S_jj + rhs = B_ij`, with
/// `rhs = S_ij + sum_(i<k<j) (S_ik X_kj - X_ik B_kj)`, all known when the
/// columns go left to right and each column upwards. In one cluster
/// `X_ij = 0` and `B_ij = rhs`; between two, `B_ij = 0` and `X_ij` solves
/// the Sylvester equation, which is regular since the blocks' eigenvalues differ.
fn decouple(
    s: &DMatrix<f64>,
    blocks: &Blocks,
    cluster: &[usize],
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = s.nrows();
    let mut x = DMatrix::<f64>::identity(n, n);
    let mut b = DMatrix::<f64>::zeros(n, n);
    for (bj, &(kj, sj)) in blocks.iter().enumerate() {
        b.view_mut((kj, kj), (sj, sj))
            .copy_from(&s.view((kj, kj), (sj, sj)));
        for bi in (0..bj).rev() {
            let (ki, si) = blocks[bi];
            let mut rhs: DMatrix<f64> = s.view((ki, kj), (si, sj)).into_owned();
            for &(kk, sk) in &blocks[bi + 1..bj] {
                rhs += s.view((ki, kk), (si, sk)) * x.view((kk, kj), (sk, sj));
                rhs -= x.view((ki, kk), (si, sk)) * b.view((kk, kj), (sk, sj));
            }
            if cluster[bi] == cluster[bj] {
                b.view_mut((ki, kj), (si, sj)).copy_from(&rhs);
            } else {
                let sol = sylvester(
                    &s.view((ki, ki), (si, si)).into_owned(),
                    &s.view((kj, kj), (sj, sj)).into_owned(),
                    &rhs,
                )?;
                x.view_mut((ki, kj), (si, sj)).copy_from(&sol);
            }
        }
    }
    (x.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())).then_some((x, b))
}

/// `X` with `P X - X Q = -C` for blocks of size 1 or 2, by its Kronecker form
/// `(I (x) P - Q^T (x) I) vec X = -vec C`.
fn sylvester(p: &DMatrix<f64>, q: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let (si, sj) = (p.nrows(), q.nrows());
    let dim = si * sj;
    let mut k = DMatrix::<f64>::zeros(dim, dim);
    let mut rhs = DVector::<f64>::zeros(dim);
    for col in 0..sj {
        for row in 0..si {
            let at = row + col * si;
            rhs[at] = -c[(row, col)];
            for rr in 0..si {
                k[(at, rr + col * si)] += p[(row, rr)];
            }
            for cc in 0..sj {
                k[(at, row + cc * si)] -= q[(cc, col)];
            }
        }
    }
    let sol = k.lu().solve(&rhs)?;
    sol.iter()
        .all(|v| v.is_finite())
        .then(|| DMatrix::from_fn(si, sj, |r, c| sol[r + c * si]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::tests::q;
    use num_rational::BigRational;

    /// The exact inverse of a float matrix, by Gauss-Jordan over the rationals.
    fn exact_inverse(t: &[f64], n: usize) -> Vec<BigRational> {
        let mut m: Vec<Vec<BigRational>> = (0..n)
            .map(|i| {
                (0..2 * n)
                    .map(|j| {
                        if j < n {
                            q(t[i + j * n])
                        } else if j - n == i {
                            q(1.0)
                        } else {
                            q(0.0)
                        }
                    })
                    .collect()
            })
            .collect();
        for c in 0..n {
            let p = (c..n).find(|&r| m[r][c] != q(0.0)).expect("singular");
            m.swap(c, p);
            let pivot = m[c][c].clone();
            for v in m[c].iter_mut() {
                *v = v.clone() / pivot.clone();
            }
            for r in 0..n {
                if r != c {
                    let f = m[r][c].clone();
                    let row_c = m[c].clone();
                    for (v, w) in m[r].iter_mut().zip(row_c) {
                        *v = v.clone() - f.clone() * w;
                    }
                }
            }
        }
        let mut out = vec![q(0.0); n * n];
        for i in 0..n {
            for j in 0..n {
                out[i + j * n] = m[i][n + j].clone();
            }
        }
        out
    }

    fn check(a: &[f64], n: usize) -> BlockBasis {
        let basis = block_basis(a, n).expect("a verified basis");
        let exact = exact_inverse(&basis.t, n);
        for (v, x) in basis.ti.iter().zip(&exact) {
            assert!(q(v.lo()) <= *x && *x <= q(v.hi()), "{v:?}");
        }
        assert!(basis.condition <= MAX_CONDITION);
        assert_eq!(basis.clusters.iter().sum::<usize>(), n);
        basis
    }

    /// B = T^-1 A T in floats, to look at its structure.
    fn transformed(a: &[f64], basis: &BlockBasis) -> DMatrix<f64> {
        let n = basis.n;
        let t = DMatrix::from_column_slice(n, n, &basis.t);
        let ti = DMatrix::from_fn(n, n, |i, j| basis.ti[i + j * n].mid());
        ti * DMatrix::from_column_slice(n, n, a) * t
    }

    #[test]
    fn a_jordan_block_is_one_cluster() {
        // [[0, 1], [0, 0]] next to a damped rotation: the zeros stay together.
        let rows = [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, -0.5, 3.0],
            [0.0, 0.0, -3.0, -0.5],
        ];
        let a: Vec<f64> = (0..16).map(|k| rows[k % 4][k / 4]).collect();
        let basis = check(&a, 4);
        let mut sizes = basis.clusters.clone();
        sizes.sort();
        assert_eq!(sizes, vec![2, 2]);
        assert_eq!(basis.pairs.len(), 1);
        let b = transformed(&a, &basis);
        let k = basis.pairs[0];
        // The pair's block is a scaled rotation.
        assert!((b[(k, k)] + 0.5).abs() < 1e-12 && (b[(k + 1, k + 1)] + 0.5).abs() < 1e-12);
        assert!((b[(k, k + 1)] + b[(k + 1, k)]).abs() < 1e-12);
        assert!((b[(k, k + 1)].abs() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn simple_eigenvalues_give_a_diagonal_form() {
        let rows = [[-1.0, 2.0, 0.5], [0.0, -3.0, 1.0], [0.0, 0.0, -7.0]];
        let a: Vec<f64> = (0..9).map(|k| rows[k % 3][k / 3]).collect();
        let basis = check(&a, 3);
        assert_eq!(basis.clusters, vec![1, 1, 1]);
        let b = transformed(&a, &basis);
        for i in 0..3 {
            for j in 0..3 {
                if i != j {
                    assert!(b[(i, j)].abs() < 1e-12, "{b}");
                }
            }
        }
    }

    #[test]
    fn a_repeated_semisimple_eigenvalue_is_kept_whole() {
        // -2 twice, not defective, coupled to -1 above.
        let rows = [[-2.0, 0.0, 1.0], [0.0, -2.0, 1.0], [0.0, 0.0, -1.0]];
        let a: Vec<f64> = (0..9).map(|k| rows[k % 3][k / 3]).collect();
        let basis = check(&a, 3);
        let mut sizes = basis.clusters.clone();
        sizes.sort();
        assert!(sizes == vec![1, 1, 1] || sizes == vec![1, 2], "{sizes:?}");
    }

    #[test]
    fn a_stalling_schur_iteration_still_gives_a_basis() {
        // A nearly defective triple eigenvalue near -0.979 beside a complex
        // pair (found by test_blocks' hypothesis strategy): the Francis
        // iteration never deflates at the machine epsilon.
        let rows = [
            [
                0.645742165658193,
                2.8601383843922283,
                -1.394752608963066,
                0.3302736794520375,
                -0.9037827745059843,
            ],
            [
                -2.6738333505452703,
                0.8182814814747372,
                -0.1519553768543002,
                -0.35363262706961274,
                0.4512071785473226,
            ],
            [
                -0.9824095067990573,
                1.3897972827562086,
                -1.3093833602703042,
                -0.10863799661380912,
                0.04959127101137323,
            ],
            [
                -1.7033328522409865,
                1.14161451351024,
                -0.09552459321361283,
                -1.2044887625678258,
                0.2879765426998145,
            ],
            [
                -1.659956458630592,
                -1.1535320080763152,
                0.7595223328121098,
                -0.28578681517666404,
                -0.3374985962151511,
            ],
        ];
        let a: Vec<f64> = (0..25).map(|k| rows[k % 5][k / 5]).collect();
        let basis = check(&a, 5);
        assert_eq!(basis.pairs.len(), 1);
    }

    #[test]
    fn bad_input_gives_none() {
        assert!(block_basis(&[f64::NAN], 1).is_none());
        assert!(block_basis(&[1.0, 2.0], 1).is_none());
        assert!(block_basis(&[], 0).is_none());
    }
}
