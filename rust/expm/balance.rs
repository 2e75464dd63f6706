//! Diagonal balancing by powers of two.
//!
//! `exp(A t) = D exp(D^-1 A D t) D^-1` for any invertible diagonal `D`. With
//! `D` made of powers of two, `D^-1 A D` is the exact image of the whole set
//! `A` (each entry is multiplied by a positive constant, so no dependency is
//! lost), and the rescaling is exact away from over- and underflow, where the
//! directed rounding of [`Interval::scale`] keeps it rigorous anyway.
//! Balancing makes the row and column norms comparable (as LAPACK's `gebal`
//! does), which keeps the width growth of each squaring, about
//! `2 ||exp(X 2^k)||`, from compounding in badly scaled coordinates such as
//! positions next to velocities.

use crate::interval::Interval;
use crate::round::exp2i;

/// Exponents `e_i` of `D = diag(2^e_i)` that balance the magnitudes of `x`
/// (column-major n x n).
pub(crate) fn balancing_exponents(x: &[Interval], n: usize) -> Vec<i32> {
    let mut e = vec![0i32; n];
    let mag: Vec<f64> = x.iter().map(|v| v.mag()).collect();
    balance_into(|i, j| mag[i + j * n], &mut e);
    e
}

/// The largest |e_i| of `D = diag(2^e_i)`. Every factor of the similarity and
/// of its inverse is then `2^(e_j - e_i)` with |e_j - e_i| <= 1022: a finite
/// normal number, so that rescaling a zero entry gives zero, never 0 * inf.
const MAX_EXPONENT: i32 = 511;

/// The balancing exponents, into `e` (one per row, zero on entry), from the
/// magnitude `mag(i, j)` of each entry. They stay zero if a magnitude is infinite.
///
/// Where one side of a row is empty (a zero off-diagonal column with a
/// nonzero row, as in an upper-triangular matrix, or the reverse), there is
/// nothing to balance it against, and shrinking the nonzero side always
/// lowers the norm. It is shrunk until it is no larger than the largest
/// diagonal magnitude, which similarity leaves unchanged and which sets the
/// scale of the eigenvalues: [[-1, 1e12], [0, -2]] becomes [[-1, 0.9], [0, -2]].
#[inline(always)]
pub(crate) fn balance_into(mag: impl Fn(usize, usize) -> f64, e: &mut [i32]) {
    let n = e.len();
    for i in 0..n {
        for j in 0..n {
            if !mag(i, j).is_finite() {
                return;
            }
        }
    }
    let diagonal = (0..n).map(|i| mag(i, i)).fold(0.0, crate::policy::max);
    for _sweep in 0..32 {
        let mut changed = false;
        for i in 0..n {
            // Off-diagonal row and column sums of D^-1 |X| D at the current D.
            let (mut r, mut c) = (0.0f64, 0.0f64);
            for j in 0..n {
                if j != i {
                    let s = e[j] - e[i];
                    c += mag(j, i) * exp2i(-s);
                    r += mag(i, j) * exp2i(s);
                }
            }
            // Scaling d_i by 2^k multiplies the column by 2^k and divides the row.
            let k = if r == 0.0 && c == 0.0 {
                continue;
            } else if r == 0.0 || c == 0.0 {
                // Shrink the nonzero side to the diagonal's scale, if it is larger.
                let side = r.max(c);
                if diagonal == 0.0 || side <= diagonal {
                    continue;
                }
                let k = (side / diagonal).log2().ceil().min(MAX_EXPONENT as f64) as i32;
                if r > 0.0 {
                    k
                } else {
                    -k
                }
            } else {
                // k = round(log2(r / c) / 2) is 0 exactly when 1/2 < r / c < 2,
                // the common case, which needs no logarithm.
                let ratio = r / c;
                if ratio > 0.5 && ratio < 2.0 {
                    continue;
                }
                let k = (ratio.log2() / 2.0)
                    .round()
                    .clamp(-MAX_EXPONENT as f64, MAX_EXPONENT as f64)
                    as i32;
                if k == 0 || (r * exp2i(-k) + c * exp2i(k)) >= 0.95 * (r + c) {
                    continue;
                }
                k
            };
            let next = e[i] + k;
            if k != 0 && next.abs() <= MAX_EXPONENT {
                e[i] = next;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

/// `D^-1 X D` for `D = diag(2^e_i)`.
pub(crate) fn similarity(x: &[Interval], n: usize, e: &[i32]) -> Vec<Interval> {
    let mut out = x.to_vec();
    for j in 0..n {
        for i in 0..n {
            let k = e[j] - e[i];
            if k != 0 {
                out[i + j * n] = out[i + j * n].scale(exp2i(k));
            }
        }
    }
    out
}

/// Undoes [`similarity`]: `D Y D^-1`.
pub(crate) fn unbalance(y: &mut [Interval], n: usize, e: &[i32]) {
    for j in 0..n {
        for i in 0..n {
            let k = e[i] - e[j];
            if k != 0 {
                y[i + j * n] = y[i + j * n].scale(exp2i(k));
            }
        }
    }
}
