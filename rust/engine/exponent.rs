//! The range of one response term `Re(c(p) e^(lambda(p) t))` over a piece,
//! with no time stepping.
//!
//! Write the term as `e^a cos b` with `a + i b = log c(p) + lambda(p) t`.
//! From second-order forms of `lambda` and `c` over the piece, `a + i b`
//! lies in a zonogon: the centre's value plus one segment per parameter
//! (`(d log c / d p_k + t d lambda / d p_k) [-r_k, r_k]`, their midpoints), plus
//! an axis-aligned box for the second-order terms' range and the errors. `e^a cos b` has no critical
//! point in the plane (its gradient `e^a (cos b, -sin b)` never vanishes),
//! so its extremes over the zonogon lie on its boundary: 2 m edges for m
//! generators. Along an edge with direction `(alpha, beta)` its critical
//! points are where `alpha cos b = beta sin b`, that is `b = phi + j pi`;
//! between them it is monotone, and at them it is `(-1)^j cos(phi) e^a` with
//! `a` monotone along the edge, so the first two and last two of them and
//! the edge's ends hold its extremes. Each is evaluated in interval
//! arithmetic at an interval that holds it, so the range is rigorous.

use super::affine::{Af, Piece};
use super::complex::CInterval;
use super::eigen::ModeModel;
use super::narrow::{exp as exp_interval, sin_cos_narrow as sin_cos};
use crate::expm::modal::half_pi_low;
use crate::interval::Interval;
use crate::round;
use nalgebra::Complex;

fn pt(x: f64) -> Interval {
    Interval::from_bounds(x, x)
}

/// pi, one ulp wide around its float.
fn pi() -> Interval {
    (pt(std::f64::consts::FRAC_PI_2) + half_pi_low()).scale(2.0)
}

/// `e^a cos b` over the box `a x b`, or `None` where it may overflow.
fn re_exp(a: Interval, b: Interval) -> Option<Interval> {
    Some(exp_interval(a)? * sin_cos(b).1)
}

/// An interval that holds a root of `alpha cos b - beta sin b`
/// (`= R sin(phi - b)` with `phi = atan2(alpha, beta)`); every root is one
/// of it plus a multiple of pi. The float root is checked by the sign
/// change of the function across the interval.
fn critical_phase(alpha: f64, beta: f64) -> Option<Interval> {
    let phi = alpha.atan2(beta);
    let h = |b: f64| {
        let (s, c) = sin_cos(pt(b));
        pt(alpha) * c - pt(beta) * s
    };
    let mut eps = 8.0 * f64::EPSILON * phi.abs().max(1.0);
    for _ in 0..12 {
        let (lo, hi) = (phi - eps, phi + eps);
        if h(lo).lo() > 0.0 && h(hi).hi() < 0.0 {
            return Some(Interval::from_bounds(lo, hi));
        }
        eps *= 8.0;
    }
    None
}

/// An interval that holds an argument of every point of `c`, or `None` if
/// `c` is not inside an open half-plane through its midpoint's direction
/// (so may hold 0). Each corner's float argument is checked by the sign
/// change of `x sin t - y cos t` across its interval, with `x cos t + y sin t`
/// positive there; the arguments of a convex set in such a half-plane reach
/// their extremes at its corners.
pub fn argument(c: CInterval) -> Option<Interval> {
    let m = c.mid();
    if !(m.re.is_finite() && m.im.is_finite()) || (m.re == 0.0 && m.im == 0.0) {
        return None;
    }
    let near = m.im.atan2(m.re);
    let (two_pi, pi_f) = (2.0 * std::f64::consts::PI, std::f64::consts::PI);
    let mut out: Option<Interval> = None;
    for x in [c.re.lo(), c.re.hi()] {
        for y in [c.im.lo(), c.im.hi()] {
            if (pt(x) * pt(m.re) + pt(y) * pt(m.im)).lo() <= 0.0 {
                return None;
            }
            let mut th = y.atan2(x);
            if th - near > pi_f {
                th -= two_pi;
            } else if near - th > pi_f {
                th += two_pi;
            }
            let h = |t: Interval| {
                let (s, co) = sin_cos(t);
                (pt(x) * s - pt(y) * co, pt(x) * co + pt(y) * s)
            };
            let mut eps = 8.0 * f64::EPSILON * th.abs().max(1.0);
            let mut found = None;
            for _ in 0..12 {
                let span = Interval::from_bounds(th - eps, th + eps);
                let ok = h(pt(th - eps)).0.hi() < 0.0
                    && h(pt(th + eps)).0.lo() > 0.0
                    && h(span).1.lo() > 0.0;
                if ok {
                    found = Some(span);
                    break;
                }
                eps *= 8.0;
            }
            let span = found?;
            out = Some(out.map_or(span, |o| o.hull(span)));
        }
    }
    out
}

/// The range of `e^a cos b` over the segment from `v` to `w = v + g`
/// (`a` the real parts, `b` the imaginary ones), where `v` and `w` are thin
/// enclosures of its ends and `fv`, `fw` the function's ranges there, and
/// `phase` is [`critical_phase`] of `g`'s direction (`None` where `g` is
/// horizontal).
fn edge_range(
    v: CInterval,
    w: CInterval,
    g: Complex<f64>,
    fv: Interval,
    fw: Interval,
    phase: Option<Interval>,
) -> Option<Interval> {
    let mut range = fv.hull(fw);
    if g.im == 0.0 {
        return Some(range); // b fixed: monotone in a
    }
    let phase = phase?;
    let b_lo = v.im.lo().min(w.im.lo());
    let b_hi = v.im.hi().max(w.im.hi());
    let pi_f = std::f64::consts::PI;
    // Past 2^50 the float count of half-turns below may be off by more than
    // the one it allows for: the plain bound takes over.
    if b_lo.abs().max(b_hi.abs()) > 1e15 {
        return None;
    }
    let first = ((b_lo - phase.mid()) / pi_f).ceil();
    let last = ((b_hi - phase.mid()) / pi_f).floor();
    if !(first.is_finite() && last.is_finite()) || last - first > 1e12 {
        return None;
    }
    let unit = Interval::from_bounds(0.0, 1.0);
    let p = pi();
    let mut seen = [f64::NAN; 8];
    let candidates = (-1..=2)
        .map(|k| first + k as f64)
        .chain((-2..=1).map(|k| last + k as f64));
    for (slot, j) in candidates.enumerate() {
        if j < first - 1.0 || j > last + 1.0 || seen.contains(&j) {
            continue;
        }
        seen[slot] = j;
        let b = phase + p.scale(j);
        let Ok(s) = (b - v.im).div_scalar(g.im).intersection(unit) else {
            continue;
        };
        let a = v.re + s.scale(g.re);
        range = range.hull(re_exp(a, b)?);
    }
    Some(range)
}

/// `x y^T J`: the cross product of two plane vectors, in intervals.
fn cross(x: Complex<f64>, y: Complex<f64>) -> Interval {
    pt(x.re) * pt(y.im) - pt(x.im) * pt(y.re)
}

/// The range of `e^a cos b` for `a + i b` in `{z + sum_k s_k g_k : z in z0,
/// s_k in [-1, 1]}`, or `None` where it may overflow or a phase does not
/// verify.
pub fn zonogon_range(z0: CInterval, gens: &[Complex<f64>]) -> Option<Interval> {
    let bm = z0.im.mid();
    // The widths that go into the centre's box: z0's own, and what merging
    // near-parallel generators leaves over.
    let mut box_re = Interval::ZERO;
    let mut box_im = round::sub_up(z0.im.hi(), bm).max(round::sub_up(bm, z0.im.lo()));
    if !(bm.is_finite() && box_im.is_finite() && z0.re.is_bounded()) {
        return None;
    }
    // Generators oriented into the upper half-plane. Two whose order by angle
    // rounding cannot decide are merged (y = mu x + nu: s x + s' y lies in
    // [-1, 1] (1 + |mu|) x plus nu's box), so the walk below follows the
    // boundary exactly; vertical ones go into the box's height.
    let mut g: Vec<Complex<f64>> = Vec::with_capacity(gens.len() + 1);
    let merge = |g: &mut Vec<Complex<f64>>,
                 z: Complex<f64>,
                 box_re: &mut Interval,
                 box_im: &mut f64|
     -> Option<()> {
        if let Some(x) = g.iter_mut().find(|x| cross(**x, z).contains(0.0)) {
            let xc = CInterval::point(*x)?;
            let mu = (x.re * z.re + x.im * z.im) / (x.re * x.re + x.im * x.im);
            let nu = CInterval::point(z)? - xc.scale(pt(mu));
            // kappa >= 1 + |mu| exactly: the merged segment must cover both.
            let kappa = round::add_up(1.0, mu.abs());
            let merged = *x * kappa;
            let err = xc.scale(pt(kappa)) - CInterval::point(merged)?;
            let m = |v: Interval| Interval::from_bounds(-v.mag(), v.mag());
            *box_re = *box_re + m(nu.re) + m(err.re);
            *box_im = round::add_up(round::add_up(*box_im, nu.im.mag()), err.im.mag());
            *x = merged;
        } else {
            g.push(z);
        }
        Some(())
    };
    for &z in gens {
        if !(z.re.is_finite() && z.im.is_finite()) {
            return None;
        }
        if z.re == 0.0 {
            box_im = round::add_up(box_im, z.im.abs());
            continue;
        }
        let z = if z.im < 0.0 || (z.im == 0.0 && z.re < 0.0) {
            -z
        } else {
            z
        };
        merge(&mut g, z, &mut box_re, &mut box_im)?;
    }
    // A merge can bring a generator level with another: until none is.
    for _ in 0..gens.len() {
        let pair = (0..g.len()).find_map(|a| {
            ((a + 1)..g.len())
                .find(|&b| cross(g[a], g[b]).contains(0.0))
                .map(|b| (a, b))
        });
        let Some((_, b)) = pair else { break };
        let z = g.remove(b);
        merge(&mut g, z, &mut box_re, &mut box_im)?;
    }
    if box_im > 0.0 {
        g.push(Complex::new(0.0, box_im));
    }
    if g.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return None;
    }
    // The vertical generator joined after the merges: should rounding leave
    // any pair's order open (an underflowing product), give the bound up.
    for a in 0..g.len() {
        for b in (a + 1)..g.len() {
            if cross(g[a], g[b]).contains(0.0) {
                return None;
            }
        }
    }
    // Every pair's order is now certain, and consistent (it is that of the
    // angles in [0, pi)).
    g.sort_by(|x, y| {
        if cross(*x, *y).lo() > 0.0 {
            std::cmp::Ordering::Less
        } else {
            std::cmp::Ordering::Greater
        }
    });
    let centre = CInterval::new(z0.re + box_re, pt(bm));
    if g.is_empty() {
        return re_exp(centre.re, centre.im);
    }
    let gc: Vec<CInterval> = g
        .iter()
        .map(|&z| CInterval::point(z))
        .collect::<Option<_>>()?;
    // The boundary: from centre - sum g, add 2 g_k in angle order, then
    // subtract them in the same order.
    let mut v = gc.iter().fold(centre, |s, &x| s - x);
    // The edges along g_k and -g_k share their critical phases (the roots
    // of alpha cos b - beta sin b do not change with the sign of (alpha,
    // beta)): one verification per generator.
    let phases: Vec<Option<Interval>> = g
        .iter()
        .map(|z| {
            if z.im == 0.0 {
                None
            } else {
                critical_phase(z.re, z.im)
            }
        })
        .collect();
    let steps = g.iter().map(|z| z * 2.0).chain(g.iter().map(|z| z * -2.0));
    let mut fv = re_exp(v.re, v.im)?;
    let mut range = fv;
    for (e, step) in steps.enumerate() {
        let w = v + CInterval::point(step)?;
        let fw = re_exp(w.re, w.im)?;
        range = range.hull(edge_range(v, w, step, fv, fw, phases[e % g.len()])?);
        v = w;
        fv = fw;
    }
    Some(range)
}

/// The plain interval bound of `Re(c e^(lambda t))` for `c` and `lambda` in
/// boxes, or an unbounded interval where it may overflow.
fn plain_term(c: CInterval, lambda: CInterval, t: f64) -> Interval {
    let Some(e) = exp_interval(lambda.re * pt(t)) else {
        return Interval::ENTIRE;
    };
    let (s, co) = sin_cos(lambda.im * pt(t));
    c.re * e * co - c.im * e * s
}

/// What a term needs at every time, computed once per piece: with
/// `c = c0 (1 + w)`, `log c = log c0 + w - w^2/2 + rho` and
/// `|rho| <= |w|^3 / (3 (1 - |w|))`. So `log c` is `log |c0| + i arg c0`,
/// first-order terms `g_k / c0`, second-order ones `h / c0 - g g / (2 c0^2)`,
/// and an error box; `None` where `|w|` may reach a half on the piece.
struct LogModel {
    modulus: Interval,
    phase: Interval,
    first: Vec<CInterval>,
    second: Vec<CInterval>,
    error: CInterval,
}

fn log_model(c: &Af, piece: &Piece) -> Option<LogModel> {
    let c0 = c.c;
    let inv = CInterval::ONE.checked_div(c0).ok()?;
    let (l, q) = (c.first(piece), c.second(piece));
    let qe = q + c.e;
    let w = (l + qe) * inv;
    let big_w = w.mag();
    if big_w.is_nan() || big_w >= 0.5 {
        return None;
    }
    let rho = round::div_up(
        round::mul_up(round::mul_up(big_w, big_w), big_w),
        round::mul_down(3.0, round::sub_down(1.0, big_w)),
    );
    let inv2 = inv * inv;
    let half = CInterval::real(pt(0.5));
    let d = c.g.len();
    let mut second = Vec::with_capacity(c.h.len());
    for k in 0..d {
        for m in k..d {
            let gg = if k == m {
                c.g[k] * c.g[k]
            } else {
                c.g[k] * c.g[m] + c.g[m] * c.g[k]
            };
            let pi = crate::hyperdual::pair_index(k, m, d);
            second.push(c.h[pi] * inv - gg * inv2 * half);
        }
    }
    let two = CInterval::real(pt(2.0));
    let error = c.e * inv - (two * l * qe + qe * qe) * inv2 * half
        + CInterval::new(
            Interval::from_bounds(-rho, rho),
            Interval::from_bounds(-rho, rho),
        );
    Some(LogModel {
        modulus: (c0.re.sqr() + c0.im.sqr()).sqrt().ok()?,
        phase: argument(c0)?,
        first: c.g.iter().map(|&g| g * inv).collect(),
        second,
        error,
    })
}

/// A term below this share of its state's largest possible size, at a time,
/// keeps its plain bound: it cannot move the envelope.
const NEGLIGIBLE: f64 = 1e-9;

/// How many times each mode's term counts: a real family's modes come in
/// conjugate pairs whose terms are equal, so one of each pair is bounded
/// twice and the other not at all. The partner of a mode whose eigenvalue
/// range lies above the real axis is the one mode whose range meets its
/// conjugate's (the ranges are disjoint); a mode whose range meets the real
/// axis is its own partner and counts once.
fn multiplicities(lams: &[CInterval]) -> Vec<f64> {
    let n = lams.len();
    let mut count = vec![1.0; n];
    let meets = |a: CInterval, b: CInterval| {
        a.re.lo() <= b.re.hi()
            && b.re.lo() <= a.re.hi()
            && a.im.lo() <= b.im.hi()
            && b.im.lo() <= a.im.hi()
    };
    for j in 0..n {
        if lams[j].im.lo() > 0.0 && count[j] == 1.0 {
            let partners: Vec<usize> = (0..n)
                .filter(|&l| l != j && meets(lams[l], lams[j].conj()))
                .collect();
            if let [l] = partners[..]
                && count[l] == 1.0
            {
                count[j] = 2.0;
                count[l] = 0.0;
            }
        }
    }
    count
}

/// One piece's terms, with what their bounds need at every time computed
/// once: the log models of the coefficients, the ranges of the eigenvalues
/// and coefficients, and how many times each mode counts.
pub struct Terms {
    models: Vec<ModeModel>,
    piece: Piece,
    logs: Vec<Vec<Option<LogModel>>>,
    ranges: Vec<(CInterval, Vec<CInterval>)>,
    count: Vec<f64>,
}

impl Terms {
    pub fn new(models: Vec<ModeModel>, piece: Piece) -> Terms {
        let logs = models
            .iter()
            .map(|m| m.coeff.iter().map(|c| log_model(c, &piece)).collect())
            .collect();
        let ranges: Vec<(CInterval, Vec<CInterval>)> = models
            .iter()
            .map(|m| {
                (
                    m.lambda.range(&piece),
                    m.coeff.iter().map(|c| c.range(&piece)).collect(),
                )
            })
            .collect();
        let count = multiplicities(&ranges.iter().map(|r| r.0).collect::<Vec<_>>());
        Terms {
            models,
            piece,
            logs,
            ranges,
            count,
        }
    }

    /// The number of states.
    pub fn n(&self) -> usize {
        self.models.len()
    }

    /// The models, in the piece's offsets.
    pub fn models(&self) -> &[ModeModel] {
        &self.models
    }

    /// An enclosure of state `i` at time `t` over the whole piece.
    pub fn state(&self, i: usize, t: f64) -> Interval {
        self.bound(i, t, zonogon_term)
    }

    /// A cheaper, wider enclosure than [`Terms::state`]: each term over its
    /// zonogon's bounding box, not the zonogon.
    pub fn boxed(&self, i: usize, t: f64) -> Interval {
        self.bound(i, t, box_term)
    }

    fn bound(
        &self,
        i: usize,
        t: f64,
        term_of: fn(&LogModel, &Af, &Piece, f64) -> Option<Interval>,
    ) -> Interval {
        let n = self.n();
        let plain: Vec<Interval> = (0..n)
            .map(|j| plain_term(self.ranges[j].1[i], self.ranges[j].0, t))
            .collect();
        let size: f64 = plain
            .iter()
            .zip(&self.count)
            .map(|(p, c)| p.mag() * c)
            .sum();
        let mut sum = Interval::ZERO;
        for (j, mode) in self.models.iter().enumerate() {
            if self.count[j] == 0.0 {
                continue;
            }
            let mut term = plain[j];
            let negligible = term.mag() < NEGLIGIBLE * size;
            if let (false, Some(log)) = (negligible, &self.logs[j][i])
                && let Some(z) = term_of(log, &mode.lambda, &self.piece, t)
            {
                term = term.intersection(z).unwrap_or(term);
            }
            sum = sum + term.scale(self.count[j]);
        }
        sum
    }

    /// Enclosures of state `i` at time `t` at two points of the piece, each
    /// a value the response takes there: the corner where its first-order
    /// part is largest, and the opposite one (where it is smallest). The
    /// largest value over the piece is at least the first's lower end, the
    /// smallest at most the second's upper end.
    pub fn at_corners(&self, i: usize, t: f64) -> (Interval, Interval) {
        let d = self.piece.d();
        // The first-order slope of the state at the centre, in floats (a
        // choice of corner, not a bound).
        let mut slope = vec![0.0f64; d];
        for (j, mode) in self.models.iter().enumerate() {
            if self.count[j] == 0.0 {
                continue;
            }
            let (c, l) = (&mode.coeff[i], &mode.lambda);
            let e = Complex::new(l.c.re.mid() * t, l.c.im.mid() * t).exp();
            let c0 = c.c.mid();
            for (k, s) in slope.iter_mut().enumerate() {
                *s += self.count[j] * ((c.g[k].mid() + c0 * l.g[k].mid() * t) * e).re;
            }
        }
        let corner = |sign: f64| -> Vec<Interval> {
            (0..d)
                .map(|k| {
                    let r = self.piece.deltas[k].hi();
                    let x = if slope[k] * sign >= 0.0 { r } else { -r };
                    Interval::from_bounds(x, x)
                })
                .collect()
        };
        let value = |delta: &[Interval]| -> Interval {
            self.models
                .iter()
                .zip(&self.count)
                .filter(|&(_, &k)| k > 0.0)
                .fold(Interval::ZERO, |s, (m, &k)| {
                    let term = plain_term(m.coeff[i].at(delta), m.lambda.at(delta), t);
                    s + term.scale(k)
                })
        };
        (value(&corner(1.0)), value(&corner(-1.0)))
    }
}

/// Enclosures of the response `x_i(t) = sum_j Re(c_ij e^(lambda_j t))` of one
/// piece at each of `times`, `times.len() x n` values (row-major), from the
/// piece's mode models; the times in parallel.
pub fn response(models: &[ModeModel], piece: &Piece, times: &[f64]) -> Vec<Interval> {
    use rayon::prelude::*;
    let terms = Terms::new(models.to_vec(), piece.clone());
    let n = terms.n();
    let token = crate::interrupt::current();
    let mut out = vec![Interval::ZERO; times.len() * n];
    out.par_chunks_mut(n.max(1))
        .zip(times.par_iter())
        .for_each(|(row, &t)| {
            if token.is_requested() {
                row.fill(Interval::ENTIRE);
                return;
            }
            for (i, x) in row.iter_mut().enumerate() {
                *x = terms.state(i, t);
            }
        });
    out
}

/// The exponent `log c + lambda t` of one term over the piece at `t`: a
/// centre box and the generators (the offsets' radii folded in), or `None`
/// where it is unbounded.
fn exponent_zonogon(
    log: &LogModel,
    lam: &Af,
    piece: &Piece,
    t: f64,
) -> Option<(CInterval, Vec<Complex<f64>>)> {
    let tt = CInterval::real(pt(t));
    let (mut rho_re, mut rho_im) = (0.0f64, 0.0f64);
    let mut gens = Vec::with_capacity(piece.d());
    for (k, &dk) in piece.deltas.iter().enumerate() {
        let g = (log.first[k] + lam.g[k] * tt).scale(Interval::from_bounds(dk.hi(), dk.hi()));
        if !g.is_bounded() {
            return None;
        }
        let m = g.mid();
        let rad = |x: Interval, c: f64| round::sub_up(x.hi(), c).max(round::sub_up(c, x.lo()));
        rho_re = round::add_up(rho_re, rad(g.re, m.re));
        rho_im = round::add_up(rho_im, rad(g.im, m.im));
        gens.push(m);
    }
    let quad = log
        .second
        .iter()
        .zip(&lam.h)
        .zip(&piece.pairs)
        .fold(CInterval::ZERO, |s, ((&a, &b), &q)| {
            s + (a + b * tt).scale(q)
        });
    let rest = quad + log.error + lam.e * tt;
    let z0 = CInterval::new(
        lam.c.re * tt.re + rest.re + Interval::from_bounds(-rho_re, rho_re),
        log.phase + lam.c.im * tt.re + rest.im + Interval::from_bounds(-rho_im, rho_im),
    );
    Some((z0, gens))
}

/// The term's range over the piece at `t`: `|c0|` times the range of
/// `e^a cos b` over the exponent's zonogon.
fn zonogon_term(log: &LogModel, lam: &Af, piece: &Piece, t: f64) -> Option<Interval> {
    let (z0, gens) = exponent_zonogon(log, lam, piece, t)?;
    Some(zonogon_range(z0, &gens)? * log.modulus)
}

/// A cheaper, wider bound of the same term: `e^a cos b` over the zonogon's
/// bounding box (one evaluation where the zonogon takes its 2m edges).
fn box_term(log: &LogModel, lam: &Af, piece: &Piece, t: f64) -> Option<Interval> {
    let (z0, gens) = exponent_zonogon(log, lam, piece, t)?;
    let (re, im) = gens.iter().fold((0.0f64, 0.0f64), |(r, i), g| {
        (round::add_up(r, g.re.abs()), round::add_up(i, g.im.abs()))
    });
    if !(re.is_finite() && im.is_finite()) {
        return None;
    }
    let a = z0.re + Interval::from_bounds(-re, re);
    let b = z0.im + Interval::from_bounds(-im, im);
    Some(re_exp(a, b)? * log.modulus)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi).unwrap()
    }

    /// The range of e^a cos b over a zonogon by dense sampling of its
    /// parameters, a lower estimate of the true range.
    fn sampled(z0: Complex<f64>, gens: &[Complex<f64>]) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let m = gens.len();
        let steps = 40usize;
        let total = (steps + 1).pow(m as u32);
        for code in 0..total {
            let mut z = z0;
            let mut c = code;
            for g in gens {
                let s = (c % (steps + 1)) as f64 / steps as f64 * 2.0 - 1.0;
                c /= steps + 1;
                z += g * s;
            }
            let v = z.re.exp() * z.im.cos();
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    }

    #[test]
    fn zonogon_ranges_hold_the_sampled_ones_and_are_close() {
        let cases: Vec<(Complex<f64>, Vec<Complex<f64>>)> = vec![
            (Complex::new(0.0, 0.3), vec![Complex::new(0.1, 0.5)]),
            (
                Complex::new(-0.5, 2.0),
                vec![Complex::new(0.2, 1.7), Complex::new(-0.3, 0.9)],
            ),
            (
                Complex::new(0.1, -7.0),
                vec![
                    Complex::new(0.05, 4.0),
                    Complex::new(0.0, 0.2),
                    Complex::new(0.3, 0.0),
                ],
            ),
            // Parallel generators, and one of zero length.
            (
                Complex::new(0.0, 1.0),
                vec![
                    Complex::new(0.1, 0.2),
                    Complex::new(0.2, 0.4),
                    Complex::new(0.0, 0.0),
                ],
            ),
        ];
        for (z0, gens) in cases {
            let r = zonogon_range(CInterval::point(z0).unwrap(), &gens).unwrap();
            let (lo, hi) = sampled(z0, &gens);
            assert!(r.lo() <= lo && hi <= r.hi(), "{r:?} misses [{lo}, {hi}]");
            let scale = lo.abs().max(hi.abs());
            assert!(
                lo - r.lo() < 2e-2 * scale && r.hi() - hi < 2e-2 * scale,
                "{r:?} vs [{lo}, {hi}]"
            );
        }
    }

    #[test]
    fn arguments_hold_every_corner() {
        for (re, im) in [
            ((1.0, 1.1), (0.5, 0.6)),
            ((-2.0, -1.9), (-0.01, 0.01)),
            ((-1.0, -0.9), (1e-3, 2e-3)),
        ] {
            let c = CInterval::new(iv(re.0, re.1), iv(im.0, im.1));
            let a = argument(c).unwrap();
            for x in [re.0, re.1] {
                for y in [im.0, im.1] {
                    let t = y.atan2(x);
                    let hit = [-1.0, 0.0, 1.0]
                        .iter()
                        .any(|k| a.contains(t + k * 2.0 * std::f64::consts::PI));
                    assert!(hit, "{a:?} misses arg({x}, {y}) = {t}");
                }
            }
            assert!(a.wid() < 0.2, "{a:?}");
        }
        assert!(argument(CInterval::new(iv(-1.0, 1.0), iv(-1.0, 1.0))).is_none());
    }

    #[test]
    fn critical_phases_verify_in_every_quadrant() {
        for (a, b) in [
            (1.0, 2.0),
            (-1.0, 2.0),
            (1.0, -2.0),
            (-1.0, -2.0),
            (0.0, 1.0),
            (3.0, 1e-9),
        ] {
            let p = critical_phase(a, b).unwrap();
            assert!(
                (a * p.mid().cos() - b * p.mid().sin()).abs() < 1e-12,
                "{a} {b} {p:?}"
            );
        }
    }
}
