//! The modal-exponent envelope of a tape family over its box: `x(t; p) =
//! e^(A(p) t) x0` for every `p` in the box, at many times, in one call.
//!
//! The box is cut into pieces; on each, the modes' second-order models
//! ([`super::eigen::mode_models`]) give every term's range at every time
//! ([`super::exponent::response`]), and the envelope is the hull over the
//! pieces. While a term's exponent spreads over more than [`SPREAD`] across a
//! piece, the piece is halved along the parameter that moves it most (see
//! [`spread`]), `levels` times at most; a piece whose modes do not verify
//! (eigenvalues that may meet, a pair Krawczyk cannot enclose) is halved along
//! its widest parameter instead, up to [`RESCUE_LEVELS`] more times, and is
//! unbounded past them.

use super::affine::{Piece, PieceForm};
use super::eigen::{mode_models, ModeModel};
use super::exponent::response;
use crate::error::Error;
use crate::interval::Interval;
use crate::round;
use crate::tape::Tape;

/// How many more halvings a piece whose modes do not verify gets.
pub const RESCUE_LEVELS: usize = 4;

/// The deepest `levels` accepted: 2^12 pieces.
pub const MAX_LEVELS: usize = 12;

/// The family on the piece `[lo, hi]` as second-order forms, from the
/// tape's hyper-duals at the centre and over the piece.
pub(crate) fn piece_form(tape: &Tape, n: usize, lo: &[f64], hi: &[f64]) -> Option<PieceForm> {
    let d = lo.len();
    // Halves first: the sum of two large ends could overflow.
    let centre: Vec<f64> = lo.iter().zip(hi).map(|(a, b)| 0.5 * a + 0.5 * b).collect();
    let radii: Vec<f64> = (0..d)
        .map(|k| round::sub_up(hi[k], centre[k]).max(round::sub_up(centre[k], lo[k])))
        .collect();
    let point: Vec<Interval> = centre
        .iter()
        .map(|&c| Interval::from_bounds(c, c))
        .collect();
    let boxed: Vec<Interval> = (0..d)
        .map(|k| Interval::from_bounds(lo[k], hi[k]))
        .collect();
    let at = tape.hyperduals(&point).ok()?;
    let over = tape.hyperduals(&boxed).ok()?;
    let plain: Vec<Interval> = over.iter().map(|x| x.value).collect();
    PieceForm::new(&at, &over, &plain, &radii, n)
}

/// A piece is halved while some term's exponent spreads over more than
/// this many radians (or nepers) across it: the zonogon's edges then bend
/// little against the response, and the second-order rest stays small.
pub const SPREAD: f64 = 1.0;

/// A mode is followed only while `e^(Re lambda t)` is above this share of
/// its start: its exponent's spread after that cannot move the envelope.
const FADE: f64 = 1e-6;

/// The largest spread of a term's exponent over the piece, and the parameter
/// that contributes most to it (so halving it shrinks the spread most):
/// `r_k |d log c / d p_k + t d lambda / d p_k|`, with `t` the run's end or
/// the time the mode fades by [`FADE`], whichever is first.
fn spread(models: &[ModeModel], piece: &Piece, t_max: f64) -> (f64, usize) {
    let d = piece.d();
    let mut weight = vec![0.0f64; d];
    let mut total = 0.0f64;
    for m in models {
        let decay = -m.lambda.c.re.hi();
        let t = if decay > 0.0 {
            t_max.min(-FADE.ln() / decay)
        } else {
            t_max
        };
        for c in &m.coeff {
            let scale = c.c.mag();
            let mut sum = 0.0;
            for (k, w) in weight.iter_mut().enumerate() {
                let log = if scale > 0.0 {
                    c.g[k].mag() / scale
                } else {
                    0.0
                };
                let x = (m.lambda.g[k].mag() * t + log) * piece.deltas[k].hi();
                *w = w.max(x);
                sum += x;
            }
            total = total.max(sum);
        }
    }
    let k = (0..d)
        .max_by(|&a, &b| weight[a].total_cmp(&weight[b]))
        .unwrap_or(0);
    (total, k)
}

/// The widest parameter of a piece, relative to the box's (none without
/// parameters).
fn widest(lo: &[f64], hi: &[f64], whole: &[f64]) -> Option<usize> {
    (0..lo.len()).max_by(|&a, &b| {
        let w = |k: usize| (hi[k] - lo[k]) / whole[k].max(f64::MIN_POSITIVE);
        w(a).total_cmp(&w(b))
    })
}

struct Job<'a> {
    tape: &'a Tape,
    n: usize,
    x0: &'a [Interval],
    times: &'a [f64],
    t_max: f64,
    whole: Vec<f64>,
}

impl Job<'_> {
    fn unbounded(&self) -> Vec<Interval> {
        vec![Interval::ENTIRE; self.times.len() * self.n]
    }

    /// The envelope over the piece `[lo, hi]`, `levels` halvings (and
    /// `rescue` rescue halvings) left.
    fn piece(&self, lo: &[f64], hi: &[f64], levels: usize, rescue: usize) -> Vec<Interval> {
        if crate::interrupt::requested() {
            return self.unbounded();
        }
        let models = piece_form(self.tape, self.n, lo, hi)
            .and_then(|f| Some((mode_models(&f, self.x0)?, f.piece)));
        let split = match &models {
            Some((m, r)) if levels > 0 => {
                let (total, k) = spread(m, r, self.t_max);
                (total > SPREAD).then_some((k, levels - 1, rescue))
            }
            Some(_) => None,
            None if rescue > 0 => match widest(lo, hi, &self.whole) {
                Some(k) => Some((k, levels, rescue - 1)),
                None => return self.unbounded(),
            },
            None => return self.unbounded(),
        };
        if let Some((k, levels, rescue)) = split {
            let mid = 0.5 * lo[k] + 0.5 * hi[k];
            if !(lo[k] < mid && mid < hi[k]) {
                // Not halvable: this piece as it is, if its modes verified.
                return match &models {
                    Some((m, r)) => response(m, r, self.times),
                    None => self.unbounded(),
                };
            }
            let (mut left_hi, mut right_lo) = (hi.to_vec(), lo.to_vec());
            left_hi[k] = mid;
            right_lo[k] = mid;
            let token = crate::interrupt::current();
            let (a, b) = rayon::join(
                || token.scope(|| self.piece(lo, &left_hi, levels, rescue)),
                || token.scope(|| self.piece(&right_lo, hi, levels, rescue)),
            );
            return a.into_iter().zip(b).map(|(x, y)| x.hull(y)).collect();
        }
        let (m, r) = models.expect("verified above");
        response(&m, &r, self.times)
    }
}

/// Enclosures of `e^(A(p) t) x0` for every `p` in `[lo, hi]` at each of
/// `times`, `times.len() x n` (row-major), for the family whose `n x n`
/// matrix's entries, row by row, are `tape`'s outputs. Entries are unbounded
/// where no piece's modes verified; an interrupt is an error.
pub fn modal_envelope(
    tape: &Tape,
    n: usize,
    lo: &[f64],
    hi: &[f64],
    x0: &[Interval],
    times: &[f64],
    levels: usize,
) -> Result<Vec<Interval>, Error> {
    let d = tape.params();
    if n == 0 || tape.outputs() != n * n || lo.len() != d || hi.len() != d || x0.len() != n {
        return Err(Error::Shape {
            what: format!(
                "modal_envelope: a tape of {} outputs for n = {n}, {} and {} bounds for {d} \
                 parameters, x0 of {} entries",
                tape.outputs(),
                lo.len(),
                hi.len(),
                x0.len()
            ),
        });
    }
    if levels > MAX_LEVELS {
        return Err(Error::Shape {
            what: format!("modal_envelope: levels = {levels} is above {MAX_LEVELS}"),
        });
    }
    if lo
        .iter()
        .zip(hi)
        .any(|(a, b)| !(a.is_finite() && b.is_finite() && a <= b))
        || times.iter().any(|t| !t.is_finite())
    {
        return Err(Error::Shape {
            what: "modal_envelope: the box must be finite with lo <= hi, and the times finite"
                .into(),
        });
    }
    let job = Job {
        tape,
        n,
        x0,
        times,
        t_max: times.iter().fold(0.0f64, |m, t| m.max(t.abs())),
        whole: lo.iter().zip(hi).map(|(a, b)| b - a).collect(),
    };
    let out = job.piece(lo, hi, levels, RESCUE_LEVELS);
    if crate::interrupt::requested() {
        return Err(Error::Interrupted);
    }
    Ok(out)
}
