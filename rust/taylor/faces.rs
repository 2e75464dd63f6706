//! Bounds of a Taylor model's output over a face of its box.
//!
//! A face fixes some parameters at an end (-1 the lower, +1 the upper) and
//! leaves the others free (0). On it the model's quadratic has a fixed part
//! and a quadratic in the free parameters, with the cross terms of a fixed
//! and a free parameter folded into the linear part; its minimum is bounded
//! by [`super::quadratic`]'s branch and bound, and R bounds the rest.
//!
//! The end's offset from the centre is taken as -r_j or +r_j; the exact
//! offset is within `tau` of it (for either end), and the model changes by
//! at most tau_j L_j over that distance, with L_j = |g_j| + 2 |c_jj| r_j +
//! sum_k |c_jk| r_k its slope bound in d_j over the box.

use super::model::up;
use super::quadratic::{all_pairs, lower_bound, margin, Refinement, Scratch};
use rayon::prelude::*;

/// One output's model over the box for each entry e: `q0[e]`, `g` (E, d),
/// `c` (E, pairs), `rem[e]`, and the face `pattern` (E, d) of -1, 0, +1. An
/// entry whose pattern holds a NaN is skipped: its bound is -inf (+inf for
/// an upper bound), which says nothing.
pub struct Faces<'a> {
    pub q0: &'a [f64],
    pub g: &'a [f64],
    pub c: &'a [f64],
    pub rem: &'a [f64],
    pub pattern: &'a [f64],
    pub r: &'a [f64],
    /// The distance from r_j to the exact offset of the lower and upper end.
    pub tau: (&'a [f64], &'a [f64]),
    /// Per entry, a bound it is enough to know that the output's bound lies
    /// beyond (above it for a lower bound, below for an upper one; -inf and
    /// +inf for none): past it the branch and bound stops. The callers pass
    /// what other pieces' [`Reached::reach`] says, which no valid bound can pass.
    pub cutoff: &'a [f64],
}

/// Per entry, a bound of the output over its face, and a value `reach` it
/// takes there up to the roundings: at or above its minimum for a lower
/// bound, at or below its maximum for an upper one.
pub struct Reached {
    pub bound: Vec<f64>,
    pub reach: Vec<f64>,
}

/// Above this size of a model over its box (sum of |coefficient| times the
/// radii), its face bounds are not computed: -inf and +inf.
const HUGE: f64 = f64::MAX / 64.0;

/// Lower bounds (or upper bounds, for `lower = false`) of each entry's output
/// over its face.
pub fn face_bounds(f: &Faces<'_>, lower: bool, how: Refinement) -> Reached {
    let d = f.r.len();
    let pairs = all_pairs(d);
    let entries = f.q0.len();
    let s = if lower { 1.0 } else { -1.0 };
    let both: Vec<(f64, f64)> = (0..entries)
        .into_par_iter()
        .map_init(
            || (Scratch::default(), vec![0.0; d], vec![0.0; pairs.len()]),
            |(w, lin, quad), e| {
                let (bound, reach) = entry_bound(f, &pairs, e, lower, how, w, lin, quad);
                (s * bound, s * reach)
            },
        )
        .collect();
    let (bound, reach) = both.into_iter().unzip();
    Reached { bound, reach }
}

cpu_dispatched!(
    ["avx2", "fma"],
    /// The lower bound of s x over entry e's face, s = +1 (`lower`) or -1, and a
    /// value s x takes there (up to the roundings) at or above its minimum.
    #[allow(clippy::too_many_arguments)]
    fn entry_bound(
        f: &Faces<'_>,
        pairs: &[(usize, usize)],
        e: usize,
        lower: bool,
        how: Refinement,
        w: &mut Scratch,
        lin: &mut [f64],
        quad: &mut [f64],
    ) -> (f64, f64) {
        let (d, np) = (f.r.len(), pairs.len());
        let s = if lower { 1.0 } else { -1.0 };
        let (g, c) = (&f.g[e * d..(e + 1) * d], &f.c[e * np..(e + 1) * np]);
        let pattern = &f.pattern[e * d..(e + 1) * d];
        if pattern.iter().any(|p| p.is_nan()) {
            return (f64::NEG_INFINITY, f64::INFINITY);
        }
        // The fixed offsets (0 where free), derived when needed: no allocation per entry.
        let delta = |j: usize| pattern[j] * f.r[j];
        let fixed = |j: usize| pattern[j] != 0.0;
        let mut value = s * f.q0[e];
        let mut size = f.q0[e].abs();
        for j in 0..d {
            size += g[j].abs() * f.r[j];
            if fixed(j) {
                value += s * g[j] * delta(j);
                lin[j] = 0.0;
            } else {
                lin[j] = s * g[j];
            }
        }
        for (p, &(j, k)) in pairs.iter().enumerate() {
            let cp = s * c[p];
            size += c[p].abs() * f.r[j] * f.r[k];
            quad[p] = 0.0;
            match (fixed(j), fixed(k)) {
                (true, true) => value += cp * delta(j) * delta(k),
                (true, false) => lin[k] += cp * delta(j),
                (false, true) => lin[j] += cp * delta(k),
                (false, false) => quad[p] = cp,
            }
        }
        // Moving a fixed d_j from +-r_j to the exact end changes the model by at
        // most tau_j L_j (`slack`); moving any d_j into the box, by at most
        // max(tau) L_j (`inward`, for `reach`).
        let (mut slack, mut inward) = (0.0, 0.0);
        for j in 0..d {
            let mut slope = g[j].abs();
            for (p, &(u, v)) in pairs.iter().enumerate() {
                if u == j || v == j {
                    let other = if u == j { v } else { u };
                    slope += c[p].abs() * if u == v { 2.0 } else { 1.0 } * f.r[other];
                }
            }
            inward += up(slope * f.tau.0[j].max(f.tau.1[j]));
            let tau = match pattern[j] {
                p if p < 0.0 => f.tau.0[j],
                p if p > 0.0 => f.tau.1[j],
                _ => continue,
            };
            slack += up(slope * tau);
        }
        if size.is_nan() || size >= HUGE {
            // The float sums below could overflow where the exact ones do not.
            return (f64::NEG_INFINITY, f64::INFINITY);
        }
        let rounding = margin(d, how.splits + how.refine, size);
        let below = f.rem[e] + rounding + up(slack);
        // The quadratic's bound that would put the output's past the cutoff (a
        // float estimate: stopping only saves work, the bound holds either way).
        let stop = s * f.cutoff[e] - value + below;
        let free = lower_bound(lin, quad, pairs, f.r, how, stop, w);
        let bound = (value + free.low - below).next_down();
        // The model at the point where the quadratic took `taken`, moved into the
        // face, plus R: a value of s x there, and so at or above its minimum (the
        // margin, for a quadratic of this size, covers the roundings of the sum).
        let reach = (value + free.taken + f.rem[e] + rounding + inward).next_up();
        // Coefficients near MAX overflow the slopes, and inf * 0 (a zero tau or
        // radius) is NaN: then nothing is known, which -inf and +inf say.
        if bound.is_nan() || reach.is_nan() {
            return (f64::NEG_INFINITY, f64::INFINITY);
        }
        (bound, reach)
    }
);
