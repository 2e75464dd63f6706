//! Lower bounds of a quadratic q(x) = sum_j lin_j x_j + sum_p quad_p x_j x_k
//! over the box |x_j| <= r_j, by branch and bound.
//!
//! On a sub-box m + [-rho, rho] the quadratic is re-centred at m: its value
//! at m, its slope there, each parameter's own terms bounded exactly (a
//! quadratic in one variable), and the cross terms by magnitudes. The box is
//! first halved `splits` times everywhere, each sub-box along the parameter
//! whose cross terms weigh most in it. Then, up to `refine` more times and
//! while the bound is more than `gap` of the quadratic's size below the
//! smallest value found at the sub-boxes' centres and own-term minima, the
//! sub-boxes whose bound lies above that value (by more than the roundings)
//! are dropped, since they cannot hold the minimum, and the others halved.
//!
//! The bounds are computed in floats: the caller subtracts a margin of
//! 64 (d + 2)^2 (splits + refine + 1) u times the size, which covers their
//! roundings (the same margin decides which sub-boxes are dropped).

use super::model::U;

/// How far [`lower_bound`] refines.
#[derive(Clone, Copy, Debug)]
pub struct Refinement {
    pub splits: usize,
    pub refine: usize,
    pub gap: f64,
    /// The most sub-boxes alive at once for one quadratic.
    pub max_boxes: usize,
}

/// min of a x + b x^2 over |x| <= rho, in floats, and where it is taken:
/// at an end, or, for b > 0, at the vertex -a / (2 b) when it lies inside.
/// The vertex is found without forming a^2 or 2 b, which overflow for
/// coefficients near MAX; a minimum that still overflows is -inf.
#[inline(always)]
pub fn one_variable_min(a: f64, b: f64, rho: f64) -> (f64, f64) {
    let ends = (-a * rho).min(a * rho) + b * rho * rho;
    let mut x = if a > 0.0 { -rho } else { rho };
    let mut low = ends;
    if b > 0.0 {
        let at = -(a / b) * 0.5;
        if at.abs() < rho {
            let vertex = 0.5 * a * at; // a x + b x^2 at x = -a / (2 b)
            if vertex < ends {
                x = at;
                low = vertex;
            }
        }
    }
    if !low.is_finite() {
        low = f64::NEG_INFINITY;
    }
    (low, x.clamp(-rho, rho))
}

/// One quadratic's terms, with the pairs (j, k), j <= k, in order.
struct Quadratic<'a> {
    lin: &'a [f64],
    quad: &'a [f64],
    pairs: &'a [(usize, usize)],
}

/// What a sub-box gives: its lower bound, a value the quadratic takes in it,
/// and the parameter to halve next (None: no cross terms, nothing to gain).
struct Bound {
    low: f64,
    taken: f64,
    split: Option<usize>,
}

impl Quadratic<'_> {
    #[inline(always)]
    fn value(&self, x: &[f64]) -> f64 {
        let linear: f64 = self.lin.iter().zip(x).map(|(a, b)| a * b).sum();
        let square: f64 = self
            .pairs
            .iter()
            .zip(self.quad)
            .map(|(&(j, k), q)| q * x[j] * x[k])
            .sum();
        linear + square
    }

    #[inline(always)]
    fn bound(
        &self,
        m: &[f64],
        rho: &[f64],
        slope: &mut [f64],
        point: &mut [f64],
        weight: &mut [f64],
    ) -> Bound {
        let centre = self.value(m);
        slope.copy_from_slice(self.lin);
        weight.fill(0.0);
        let mut cross = 0.0;
        for (&(j, k), &q) in self.pairs.iter().zip(self.quad) {
            slope[j] += q * m[k];
            slope[k] += q * m[j];
            if j != k {
                let w = q.abs() * rho[j] * rho[k];
                cross += w;
                weight[j] += w;
                weight[k] += w;
            }
        }
        let mut own = 0.0;
        point.copy_from_slice(m);
        for (p, &(j, k)) in self.pairs.iter().enumerate() {
            if j == k {
                let (low, x) = one_variable_min(slope[j], self.quad[p], rho[j]);
                own += low;
                point[j] += x;
            }
        }
        let taken = self.value(point).min(centre);
        let (mut split, mut heaviest) = (None, 0.0);
        for (j, &w) in weight.iter().enumerate() {
            if w > heaviest {
                split = Some(j);
                heaviest = w;
            }
        }
        Bound {
            low: centre + own - cross,
            taken,
            split,
        }
    }
}

/// The size of the quadratic over the box: sum |lin_j| r_j + sum |quad_p| r_j r_k.
#[inline(always)]
fn size(q: &Quadratic<'_>, r: &[f64]) -> f64 {
    let linear: f64 = q.lin.iter().zip(r).map(|(a, b)| a.abs() * b).sum();
    let square: f64 = q
        .pairs
        .iter()
        .zip(q.quad)
        .map(|(&(j, k), c)| c.abs() * r[j] * r[k])
        .sum();
    linear + square
}

/// The working buffers of [`lower_bound`], reused from one quadratic to the next.
#[derive(Default)]
pub(super) struct Scratch {
    centres: Vec<f64>,
    radii: Vec<f64>,
    next_c: Vec<f64>,
    next_r: Vec<f64>,
    bounds: Vec<Bound>,
    keep: Vec<usize>,
    slope: Vec<f64>,
    point: Vec<f64>,
    weight: Vec<f64>,
}

/// The rounding margin of a bound after `levels` halvings, for a quadratic
/// of this size (see the module documentation).
#[inline(always)]
pub(super) fn margin(d: usize, levels: usize, size: f64) -> f64 {
    64.0 * ((d + 2) * (d + 2)) as f64 * (levels + 1) as f64 * U * size + 1e-300
}

/// The pairs (j, k), j <= k, in order.
pub(super) fn all_pairs(d: usize) -> Vec<(usize, usize)> {
    (0..d).flat_map(|j| (j..d).map(move |k| (j, k))).collect()
}

/// What [`lower_bound`] finds: a lower bound of the quadratic over the box,
/// and the smallest value it found the quadratic to take there, both in floats.
#[derive(Clone, Copy, Debug)]
pub(super) struct Minimum {
    pub low: f64,
    pub taken: f64,
}

/// A lower bound, in floats, of one quadratic over |x| <= r (see the module
/// documentation; the caller subtracts the rounding margin). The refinement
/// also stops once the bound reaches `stop`: a caller that only needs to know
/// the minimum is at least `stop` passes it (+inf for none).
#[inline(always)]
pub(super) fn lower_bound(
    lin: &[f64],
    quad: &[f64],
    pairs: &[(usize, usize)],
    r: &[f64],
    how: Refinement,
    stop: f64,
    w: &mut Scratch,
) -> Minimum {
    let q = Quadratic { lin, quad, pairs };
    let d = r.len();
    let levels = how.splits + how.refine;
    let size = size(&q, r);
    let slack = margin(d, levels, size);
    w.slope.resize(d, 0.0);
    w.point.resize(d, 0.0);
    w.weight.resize(d, 0.0);
    w.centres.clear();
    w.centres.resize(d, 0.0);
    w.radii.clear();
    w.radii.extend_from_slice(r);
    // The bound of the sub-boxes already settled, and the smallest value seen.
    let mut best = f64::INFINITY;
    let mut found = f64::INFINITY;
    for level in 0..=levels {
        let count = w.radii.len() / d;
        w.bounds.clear();
        for b in 0..count {
            let at = b * d..(b + 1) * d;
            let bound = q.bound(
                &w.centres[at.clone()],
                &w.radii[at],
                &mut w.slope,
                &mut w.point,
                &mut w.weight,
            );
            w.bounds.push(bound);
        }
        w.keep.clear();
        let top = w
            .bounds
            .iter()
            .map(|b| b.taken)
            .fold(f64::INFINITY, f64::min);
        let bottom = w.bounds.iter().map(|b| b.low).fold(f64::INFINITY, f64::min);
        found = found.min(top);
        if best.min(bottom) >= stop {
            return Minimum {
                low: best.min(bottom),
                taken: found,
            };
        }
        if level >= how.splits {
            let open = top - bottom > how.gap * size;
            for (b, bound) in w.bounds.iter().enumerate() {
                if bound.low > top + slack {
                    continue; // cannot hold the minimum
                }
                if open && bound.split.is_some() {
                    w.keep.push(b);
                } else {
                    best = best.min(bound.low);
                }
            }
            if level == levels || 2 * w.keep.len() > how.max_boxes || w.keep.is_empty() {
                return Minimum {
                    low: w.keep.iter().fold(best, |m, &b| m.min(w.bounds[b].low)),
                    taken: found,
                };
            }
        } else {
            w.keep.extend(0..count);
        }
        // Halve each kept sub-box along its heaviest parameter, a little more
        // than half, so that the halves still cover it although the new
        // centres may be rounded (by u |m| <= u r_j).
        w.next_c.clear();
        w.next_r.clear();
        for &b in &w.keep {
            let (m, rho) = (&w.centres[b * d..(b + 1) * d], &w.radii[b * d..(b + 1) * d]);
            match w.bounds[b].split {
                Some(j) => {
                    for side in [-1.0, 1.0] {
                        let start = w.next_c.len();
                        w.next_c.extend_from_slice(m);
                        w.next_r.extend_from_slice(rho);
                        w.next_c[start + j] += side * 0.5 * rho[j];
                        w.next_r[start + j] = 0.5 * rho[j] * (1.0 + 2f64.powi(-40)) + 1e-300;
                    }
                }
                None => {
                    w.next_c.extend_from_slice(m);
                    w.next_r.extend_from_slice(rho);
                }
            }
        }
        std::mem::swap(&mut w.centres, &mut w.next_c);
        std::mem::swap(&mut w.radii, &mut w.next_r);
    }
    Minimum {
        low: best,
        taken: found,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_variable_minimum_at_the_vertex_and_at_the_ends() {
        assert_eq!(one_variable_min(0.0, 1.0, 1.0), (0.0, 0.0));
        assert_eq!(one_variable_min(1.0, 0.0, 2.0), (-2.0, -2.0));
        // x^2 - x over |x| <= 1: minimum -1/4 at x = 1/2.
        assert_eq!(one_variable_min(-1.0, 1.0, 1.0), (-0.25, 0.5));
        // Concave: an end.
        assert_eq!(one_variable_min(0.5, -1.0, 1.0), (-1.5, -1.0));
    }

    #[test]
    fn branch_and_bound_reaches_corner_and_edge_minima() {
        // x y over the unit box: minimum -1 at the corners (1, -1) and (-1, 1);
        // the plain cross-term bound is -1 too, and never below it.
        let how = Refinement {
            splits: 1,
            refine: 12,
            gap: 1e-4,
            max_boxes: 1 << 13,
        };
        let (pairs, mut w) = (all_pairs(2), Scratch::default());
        let low = lower_bound(
            &[0.0, 0.0],
            &[0.0, 1.0, 0.0],
            &pairs,
            &[1.0, 1.0],
            how,
            f64::INFINITY,
            &mut w,
        )
        .low;
        assert!(low <= -1.0 && low > -1.0 - 1e-12);
        // x^2 + y^2 + 1.9 x y - x is convex, its stationary point (2 / 0.39, ...)
        // lies outside the box, and on the edges its minimum is -0.9025, at
        // (1, -0.95). The bound lies below it and closes in on it.
        let low = lower_bound(
            &[-1.0, 0.0],
            &[1.0, 1.9, 1.0],
            &pairs,
            &[1.0, 1.0],
            how,
            f64::INFINITY,
            &mut w,
        )
        .low;
        assert!(low <= -0.9025, "{low}");
        assert!(low > -0.9025 - 1e-3, "{low}");
    }
}
