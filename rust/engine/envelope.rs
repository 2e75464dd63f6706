//! The modal-exponent envelope of a tape family over its box: `x(t; p) =
//! e^(A(p) t) x0` for every `p` in the box, at many times, in one call.
//!
//! The box is cut into pieces; on each, the modes' second-order models
//! ([`super::eigen::mode_models`]) give every term's range at every time
//! ([`super::exponent::Terms`]), and the envelope is the hull over the
//! pieces. While a term's exponent spreads over more than [`SPREAD`] across a
//! piece, the piece is halved along the parameter that moves it most (see
//! [`spread`]), `levels` times at most; a piece whose modes do not verify
//! (eigenvalues that may meet, a pair Krawczyk cannot enclose) is halved along
//! the parameter that moves its eigenvalues most instead
//! ([`super::eigen::most_moving`]), up to [`RESCUE_LEVELS`] more times.
//!
//! Those pieces are the roots of a tree that each (time, state) refines on
//! its own, best first: while the bound's upper (lower) end is more than
//! [`GAP`] of the state's spread above the largest value the response
//! surely takes there (below the smallest), the piece that holds that end
//! is halved, `splits` times at most, [`DEEPER`] levels below its root at
//! most. A piece's halves are built once and shared by every time that
//! asks for them, so neighbouring times, whose extremes lie in the same
//! pieces, pay for them once. A leaf's bound is its terms' over their
//! zonogons' bounding boxes until it holds an end of the hull; only then
//! are the zonogons themselves ranged.

use super::affine::{Piece, PieceForm};
use super::eigen::{mode_models, most_moving, ModeModel};
use super::exponent::Terms;
use crate::error::Error;
use crate::interval::Interval;
use crate::round;
use crate::tape::Tape;
use std::sync::OnceLock;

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

/// How many levels below its root a piece may be halved by the refinement.
pub const DEEPER: usize = 4;

/// How many of those levels get models of their own (a new eigen-enclosure,
/// about as costly as a root's). Below them a half takes its parent's models
/// moved to its centre ([`super::affine::Af::shifted`]): nearly free, and
/// tighter only in the terms the halving shrinks, since the models' error
/// boxes stay the parent's.
const FRESH_LEVELS: usize = 1;

/// The refinement of a (time, state) stops once both ends of its bound are
/// within this share of the values it surely takes (their spread over the
/// pieces' corners, see [`Terms::at_corners`]) of one of them.
const GAP: f64 = 0.01;

/// A piece of the box: its terms (`None` where its modes did not verify),
/// the parameter it is halved along, and its halves, built on first use.
struct Node {
    lo: Vec<f64>,
    hi: Vec<f64>,
    terms: Option<Terms>,
    dim: Option<usize>,
    deeper: usize,
    halves: OnceLock<Option<Box<[Node; 2]>>>,
}

/// What a piece's response surely reaches at one (time, state): its
/// smallest value is at most `low`, its largest at least `high` (from two
/// points' enclosures; `low > high` is possible).
#[derive(Clone, Copy)]
struct Reached {
    low: f64,
    high: f64,
}

/// A verified piece's terms at one (time, state): its cheap bound
/// ([`Terms::boxed`]) and what it surely reaches ([`Terms::at_corners`]).
fn cheap(terms: &Terms, i: usize, t: f64) -> (Interval, Reached) {
    let (high, low) = terms.at_corners(i, t);
    let reached = Reached {
        low: low.hi().min(high.hi()),
        high: high.lo().max(low.lo()),
    };
    (terms.boxed(i, t), reached)
}

struct Job<'a> {
    tape: &'a Tape,
    n: usize,
    x0: &'a [Interval],
    t_max: f64,
    whole: Vec<f64>,
    splits: usize,
}

/// Where a piece is halved: at the middle of `dim`, if the piece has that
/// parameter (a point family has none) and the middle is strictly inside.
fn halves(lo: &[f64], hi: &[f64], k: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    if k >= lo.len() {
        return None;
    }
    let mid = 0.5 * lo[k] + 0.5 * hi[k];
    if !(lo[k] < mid && mid < hi[k]) {
        return None;
    }
    let (mut left_hi, mut right_lo) = (hi.to_vec(), lo.to_vec());
    left_hi[k] = mid;
    right_lo[k] = mid;
    Some((left_hi, right_lo))
}

impl Job<'_> {
    /// The piece `[lo, hi]` with its terms, and the parameter that moves
    /// them most (where they did not verify, the one that moves the
    /// eigenvalues most, see [`most_moving`]).
    fn node(&self, lo: &[f64], hi: &[f64], deeper: usize) -> (Node, f64) {
        let form = piece_form(self.tape, self.n, lo, hi);
        let models = form
            .as_ref()
            .and_then(|f| Some((mode_models(f, self.x0)?, f.piece.clone())));
        let (terms, dim, total) = match models {
            Some((m, r)) => {
                let (total, k) = spread(&m, &r, self.t_max);
                (Some(Terms::new(m, r)), Some(k), total)
            }
            None => {
                let k = form.as_ref().and_then(most_moving);
                let k = k.or_else(|| widest(lo, hi, &self.whole));
                (None, k, f64::INFINITY)
            }
        };
        let node = Node {
            lo: lo.to_vec(),
            hi: hi.to_vec(),
            terms,
            dim,
            deeper,
            halves: OnceLock::new(),
        };
        (node, total)
    }

    /// The roots over `[lo, hi]`: pieces halved by spread, `levels` (and
    /// `rescue` rescue) halvings left.
    fn roots(&self, lo: &[f64], hi: &[f64], levels: usize, rescue: usize) -> Vec<Node> {
        if crate::interrupt::requested() {
            return Vec::new();
        }
        let (node, total) = self.node(lo, hi, DEEPER);
        let next = match (&node.terms, node.dim) {
            (Some(_), Some(k)) if levels > 0 && total > SPREAD => Some((k, levels - 1, rescue)),
            (None, Some(k)) if rescue > 0 => Some((k, levels, rescue - 1)),
            _ => None,
        };
        let Some((k, levels, rescue)) = next else {
            return vec![node];
        };
        let Some((left_hi, right_lo)) = halves(lo, hi, k) else {
            return vec![node];
        };
        let token = crate::interrupt::current();
        let (mut a, b) = rayon::join(
            || token.scope(|| self.roots(lo, &left_hi, levels, rescue)),
            || token.scope(|| self.roots(&right_lo, hi, levels, rescue)),
        );
        a.extend(b);
        a
    }

    /// A half `[lo, hi]` of a verified piece, from the piece's own models
    /// moved to the half's centre: no new eigen-enclosure, and the models'
    /// error boxes stay the piece's.
    fn half(&self, parent: &Node, terms: &Terms, lo: &[f64], hi: &[f64]) -> Node {
        let d = lo.len();
        let centre: Vec<f64> = (0..d).map(|k| 0.5 * lo[k] + 0.5 * hi[k]).collect();
        let parent_centre = (0..d).map(|k| 0.5 * parent.lo[k] + 0.5 * parent.hi[k]);
        let shift: Vec<Interval> = centre
            .iter()
            .zip(parent_centre)
            .map(|(&c, p)| Interval::from_bounds(c, c) - Interval::from_bounds(p, p))
            .collect();
        let radii: Vec<f64> = (0..d)
            .map(|k| round::sub_up(hi[k], centre[k]).max(round::sub_up(centre[k], lo[k])))
            .collect();
        let models: Vec<ModeModel> = terms
            .models()
            .iter()
            .map(|m| ModeModel {
                lambda: m.lambda.shifted(&shift),
                coeff: m.coeff.iter().map(|c| c.shifted(&shift)).collect(),
            })
            .collect();
        let piece = Piece::new(&radii);
        let (_, k) = spread(&models, &piece, self.t_max);
        Node {
            lo: lo.to_vec(),
            hi: hi.to_vec(),
            terms: Some(Terms::new(models, piece)),
            dim: Some(k),
            deeper: parent.deeper - 1,
            halves: OnceLock::new(),
        }
    }

    /// The halves of a piece, built once; `None` when it may not or cannot
    /// be halved.
    fn halves_of<'n>(&self, node: &'n Node) -> Option<&'n [Node; 2]> {
        node.halves
            .get_or_init(|| {
                let k = node.dim.filter(|_| node.deeper > 0)?;
                let (left_hi, right_lo) = halves(&node.lo, &node.hi, k)?;
                let pair = match &node.terms {
                    Some(terms) if node.deeper + FRESH_LEVELS <= DEEPER => [
                        self.half(node, terms, &node.lo, &left_hi),
                        self.half(node, terms, &right_lo, &node.hi),
                    ],
                    _ => [
                        self.node(&node.lo, &left_hi, node.deeper - 1).0,
                        self.node(&right_lo, &node.hi, node.deeper - 1).0,
                    ],
                };
                Some(Box::new(pair))
            })
            .as_deref()
    }

    /// State `i`'s bound at `t` over the roots, refined best first (see the
    /// module's notes), where `known` holds already: an end of the bound
    /// is refined only while the known one's is not yet close.
    fn refine(&self, roots: &[Node], i: usize, t: f64, known: Interval) -> Interval {
        // Branch and bound: a leaf starts with its cheap bound and gets its
        // tight one (the zonogons, most of the cost) only when it holds an
        // end of the hull; a tight leaf that holds one is halved. Leaves
        // inside the hull never pay for their zonogons.
        // A piece whose modes did not verify is unbounded, and so is the hull.
        let Some(mut leaves) = roots
            .iter()
            .map(|r| Leaf::new(r, i, t, Interval::ENTIRE))
            .collect::<Option<Vec<Leaf>>>()
        else {
            return Interval::ENTIRE;
        };
        let mut splits = 0;
        loop {
            // The largest value is at least every leaf's reached high, the
            // smallest at most every leaf's reached low.
            let taken_hi = leaves
                .iter()
                .fold(f64::NEG_INFINITY, |m, x| m.max(x.reached.high));
            let taken_lo = leaves
                .iter()
                .fold(f64::INFINITY, |m, x| m.min(x.reached.low));
            let want = GAP * (taken_hi - taken_lo).max(0.0);
            let top = (0..leaves.len())
                .max_by(|&a, &b| leaves[a].bound.hi().total_cmp(&leaves[b].bound.hi()));
            let bottom = (0..leaves.len())
                .min_by(|&a, &b| leaves[a].bound.lo().total_cmp(&leaves[b].bound.lo()));
            let (Some(top), Some(bottom)) = (top, bottom) else {
                break;
            };
            // How far each end lies beyond the values taken, where it can
            // still move: a loose leaf can be tightened, a tight one halved
            // while splits are left.
            let open = |x: &Leaf| !x.tight || (x.halvable && splits < self.splits);
            let gap = |g: f64, x: &Leaf| {
                if !open(x) {
                    0.0
                } else if g.is_nan() {
                    f64::INFINITY
                } else {
                    g
                }
            };
            // An end the known bound already holds that close needs nothing.
            let end_hi = leaves[top].bound.hi().min(known.hi());
            let end_lo = leaves[bottom].bound.lo().max(known.lo());
            let gap_hi = gap(end_hi - taken_hi, &leaves[top]);
            let gap_lo = gap(taken_lo - end_lo, &leaves[bottom]);
            if gap_hi.max(gap_lo) <= want {
                break;
            }
            let at = if gap_hi >= gap_lo { top } else { bottom };
            if !leaves[at].tight {
                let leaf = &mut leaves[at];
                let b = leaf.terms.state(i, t);
                leaf.bound = b.intersection(leaf.bound).unwrap_or(leaf.bound);
                leaf.tight = true;
                continue;
            }
            match self.halves_of(leaves[at].node) {
                None => leaves[at].halvable = false,
                Some(two) => {
                    splits += 1;
                    // The parent's bound holds on each half too.
                    let parent = leaves[at].bound;
                    let (Some(a), Some(b)) = (
                        Leaf::new(&two[0], i, t, parent),
                        Leaf::new(&two[1], i, t, parent),
                    ) else {
                        // A fresh half did not verify: keep the parent whole.
                        leaves[at].halvable = false;
                        continue;
                    };
                    leaves[at] = a;
                    leaves.push(b);
                }
            }
        }
        leaves
            .iter()
            .map(|x| x.bound)
            .reduce(Interval::hull)
            .unwrap_or(Interval::ENTIRE)
    }
}

/// A leaf of a (time, state)'s refinement: its piece and its terms, its
/// bound (cheap or tight), what it surely reaches, and whether it may still
/// be halved.
struct Leaf<'n> {
    node: &'n Node,
    terms: &'n Terms,
    bound: Interval,
    reached: Reached,
    tight: bool,
    halvable: bool,
}

impl<'n> Leaf<'n> {
    /// A loose leaf for `node`, its bound cut to `within` (a bound that
    /// holds on the whole piece, its parent's); `None` where the piece's
    /// modes did not verify.
    fn new(node: &'n Node, i: usize, t: f64, within: Interval) -> Option<Leaf<'n>> {
        let terms = node.terms.as_ref()?;
        let (bound, reached) = cheap(terms, i, t);
        Some(Leaf {
            node,
            terms,
            bound: bound.intersection(within).unwrap_or(within),
            reached,
            tight: false,
            halvable: true,
        })
    }
}

/// How finely [`modal_envelope`] cuts the box: up to `levels` halvings by
/// phase spread for every time, then up to `splits` more per (time, state).
#[derive(Clone, Copy, Debug)]
pub struct Resolution {
    pub levels: usize,
    pub splits: usize,
}

/// Enclosures of `e^(A(p) t) x0` for every `p` in `[lo, hi]` at each of
/// `times`, `times.len() x n` (row-major), for the family whose `n x n`
/// matrix's entries, row by row, are `tape`'s outputs. Entries are unbounded
/// where no piece's modes verified; an interrupt is an error. `known`
/// (`times.len() x n`, or empty) is an enclosure that holds already, such as
/// another method's: where it is as close to the values taken as the
/// refinement would get, the refinement stops (the result is not cut to it).
#[allow(clippy::too_many_arguments)]
pub fn modal_envelope(
    tape: &Tape,
    n: usize,
    lo: &[f64],
    hi: &[f64],
    x0: &[Interval],
    times: &[f64],
    resolution: Resolution,
    known: &[Interval],
) -> Result<Vec<Interval>, Error> {
    let Resolution { levels, splits } = resolution;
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
    if !(known.is_empty() || known.len() == times.len() * n) {
        return Err(Error::Shape {
            what: format!(
                "modal_envelope: known has {} entries, not {} ({} times x n = {n})",
                known.len(),
                times.len() * n,
                times.len()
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
        t_max: times.iter().fold(0.0f64, |m, t| m.max(t.abs())),
        whole: lo.iter().zip(hi).map(|(a, b)| b - a).collect(),
        splits,
    };
    let roots = job.roots(lo, hi, levels, RESCUE_LEVELS);
    let token = crate::interrupt::current();
    let mut out = vec![Interval::ENTIRE; times.len() * n];
    {
        use rayon::prelude::*;
        out.par_chunks_mut(n)
            .zip(times.par_iter())
            .enumerate()
            .for_each(|(k, (row, &t))| {
                if token.is_requested() {
                    return;
                }
                for (i, x) in row.iter_mut().enumerate() {
                    let bound = known.get(k * n + i).copied().unwrap_or(Interval::ENTIRE);
                    *x = token.scope(|| job.refine(&roots, i, t, bound));
                }
            });
    }
    if crate::interrupt::requested() || token.is_requested() {
        return Err(Error::Interrupted);
    }
    Ok(out)
}
