//! Guaranteed enclosures of `exp(A t)` for interval matrices `A`.
//!
//! The three schemes of the paper (§4) are [`Method::Taylor`],
//! [`Method::Horner`] and [`Method::ScalingSquaring`]. Each evaluates a
//! truncated series in interval arithmetic and adds a rigorous remainder
//! bound ([`remainder_bound`]) to every entry, so the result is always an
//! over-approximation: it contains `exp(M t)` for every point matrix `M` in
//! `A`. Where no finite bound can be established the entries become
//! `[-inf, +inf]` and [`Expm::bounded`] is false; the result is never NaN.

mod balance;
pub mod blocks;
pub mod centered;
mod horner;
pub(crate) mod modal;
mod remainder;
mod scaling_squaring;
mod sensitivity;
mod small;
mod taylor;

pub use remainder::remainder_bound;
use remainder::remainder_estimate;

use crate::error::Error;
use crate::interval::Interval;
use crate::matrix::{norm_inf_upper, IntervalMatrix};
use crate::policy::{Outward, Policy};
use crate::round::exp2i;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::str::FromStr;

/// Which enclosure scheme to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The truncated Taylor series with interval powers (paper eq. 1).
    Taylor,
    /// The Horner form of the series (paper eq. 3).
    Horner,
    /// Horner on `A t / 2^s`, then `s` exact squarings (paper eq. 4).
    ScalingSquaring,
}

impl Method {
    /// The name used by the Python API.
    pub fn name(self) -> &'static str {
        match self {
            Method::Taylor => "taylor",
            Method::Horner => "horner",
            Method::ScalingSquaring => "scaling_squaring",
        }
    }
}

impl FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Method, Error> {
        match s {
            "taylor" => Ok(Method::Taylor),
            "horner" => Ok(Method::Horner),
            "scaling_squaring" => Ok(Method::ScalingSquaring),
            other => Err(Error::InvalidParameter {
                name: "method",
                message: format!(
                    "unknown method {other:?}; expected one of \"taylor\", \"horner\", \"scaling_squaring\""
                ),
            }),
        }
    }
}

/// Optional overrides of the automatic parameter choice.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// The series order K.
    pub order: Option<usize>,
    /// The number of squarings s (scaling_squaring only).
    pub squarings: Option<u32>,
}

/// An enclosure of `exp(A t)` and the parameters that produced it.
#[derive(Clone, Debug, PartialEq)]
pub struct Expm {
    /// Contains `exp(M t)` for every `M` in `A`.
    pub matrix: IntervalMatrix,
    /// The series order K that was used.
    pub order: usize,
    /// The number of squarings s that was used (0 for taylor and horner).
    pub squarings: u32,
    /// False when no finite bound could be established for some entry.
    pub bounded: bool,
}

/// The largest series order, chosen or asked for (`order=` beyond it is an error),
/// and the largest number of squarings.
pub const MAX_ORDER: usize = 4096;
/// See [`MAX_ORDER`]. Beyond 1074 squarings, `A t / 2^s` underflows to zero.
pub const MAX_SQUARINGS: u32 = 1100;

/// For a point matrix, scale until `||A t / 2^s|| <= 1`: fewer squarings
/// amplify rounding errors less (each doubles them) and order ~16 is cheap.
const SCALED_NORM: f64 = 1.0;
/// The relative overestimation of the width that the automatic squarings aim
/// for on wide matrices (2^-12, about 0.024 %).
const EXCESS: f64 = 1.0 / 4096.0;
/// The remainder target, relative to the unit diagonal of exp(X).
const TOLERANCE: f64 = 1.0 / (1u64 << 62) as f64;
/// Where every entry of `X = A t / 2^s` has a width, the remainder may be
/// as large as this share of the narrowest entry's radius: it then widens
/// the result by about that share (2^-20, far below [`EXCESS`]), and the
/// series needs a term or two fewer than [`TOLERANCE`] would ask.
const WIDTH_SHARE: f64 = 1.0 / (1u64 << 20) as f64;

/// Encloses `exp(A t)` with the given scheme.
///
/// Fails for a non-square `a`, a non-finite `t`, and overrides that cannot
/// give a rigorous remainder; the message says which value would work.
///
/// ```
/// use ivexpm::{expm, IntervalMatrix, Method, Options};
/// use nalgebra::dmatrix;
/// // The paper's §4 example: A = [[[-9, -7], 0], [1, 2]].
/// let a = IntervalMatrix::new(&dmatrix![-9.0, 0.0; 1.0, 2.0], &dmatrix![-7.0, 0.0; 1.0, 2.0]).unwrap();
/// let e = expm(&a, 1.0, Method::ScalingSquaring, Options::default()).unwrap();
/// assert!(e.matrix.get(0, 0).contains((-8.0f64).exp()));
/// assert!(e.matrix.get(1, 1).contains(2.0f64.exp()));
/// ```
pub fn expm(a: &IntervalMatrix, t: f64, method: Method, opts: Options) -> Result<Expm, Error> {
    check_square(a)?;
    check_time(t)?;
    let n = a.shape().0;
    let mut out = vec![Interval::ZERO; n * n];
    let p = enclose_into(a.as_slice(), n, t, method, opts, &mut [&mut out[..]])?[0];
    Ok(Expm {
        matrix: IntervalMatrix::from_intervals(DMatrix::from_vec(n, n, out)),
        order: p.order,
        squarings: p.squarings,
        bounded: p.bounded,
    })
}

/// The enclosure of `exp(A t)` for a checked square `a` (column-major n x n)
/// and a finite `t`, written to `outs[0]`, and those at `t 2^i` (one more
/// squaring each, for scaling_squaring with automatic parameters) to `outs[i]`:
/// on the stack for small n, else by [`enclose_general`], and for a point
/// matrix with a large `||A t||` intersected with the modal enclosure.
fn enclose_into(
    a: &[Interval],
    n: usize,
    t: f64,
    method: Method,
    opts: Options,
    outs: &mut [&mut [Interval]],
) -> Result<Vec<ExpmParams>, Error> {
    enclose_shared(a, n, t, method, opts, outs, None)
}

/// A modal basis of one matrix, computed by the first job of a batch that
/// needs it and shared by the others (the basis costs several times the
/// enclosure at one time).
type SharedBasis = std::sync::OnceLock<Option<modal::Modal>>;

/// [`enclose_into`], with the modal basis of `a` kept in `shared` if given.
fn enclose_shared(
    a: &[Interval],
    n: usize,
    t: f64,
    method: Method,
    opts: Options,
    outs: &mut [&mut [Interval]],
    shared: Option<&SharedBasis>,
) -> Result<Vec<ExpmParams>, Error> {
    let mut params = enclose_direct(a, n, t, method, opts, outs)?;
    if chains_apply(method, opts)
        && params
            .first()
            .is_some_and(|p| p.squarings >= MODAL_SQUARINGS)
        && n <= modal::MAX_N
        && norm_rad(a, n, n) <= MODAL_WIDTH * norm_inf_upper(a, n, n)
    {
        let local;
        let basis = match shared {
            Some(cell) => cell.get_or_init(|| modal::Modal::new(a, n)),
            None => {
                local = modal::Modal::new(a, n);
                &local
            }
        };
        if let Some(basis) = basis {
            refine_modal(basis, t, &mut params, outs);
        }
    }
    Ok(params)
}

/// From this many squarings on (`||A t|| > 2^(s-1)` after balancing), a
/// point matrix's scaling and squaring has lost enough bits to its squarings
/// (about one each) that the modal enclosure is worth its cost.
const MODAL_SQUARINGS: u32 = 6;
/// The modal path is for point matrices, and those whose radii are below
/// this share of their norm: wider ones get most of their width from `A`,
/// which scaling and squaring follows well.
const MODAL_WIDTH: f64 = 1.0 / (1u64 << 30) as f64;

/// Intersects each `outs[i]` (at `t 2^i`) with the modal enclosure
/// (see `modal.rs`), where the basis can be verified: both contain `exp(M t)`
/// for every `M` in `A`, so their intersection does too.
fn refine_modal(
    basis: &modal::Modal,
    t: f64,
    params: &mut [ExpmParams],
    outs: &mut [&mut [Interval]],
) {
    for (i, (out, p)) in outs.iter_mut().zip(params.iter_mut()).enumerate() {
        if crate::interrupt::requested() {
            return; // the direct enclosures stand
        }
        let ti = t * exp2i(i as i32); // exact: doubling a float
        let Some(m) = basis.enclose(ti) else {
            continue;
        };
        for (o, v) in out.iter_mut().zip(&m) {
            if let Ok(x) = o.intersection(*v) {
                *o = x;
            }
        }
        p.bounded = out.iter().all(|v| v.is_bounded());
    }
}

/// The scaling-and-squaring (or Horner, Taylor) enclosure alone: on the
/// stack for small n, else by [`enclose_general`].
fn enclose_direct(
    a: &[Interval],
    n: usize,
    t: f64,
    method: Method,
    opts: Options,
    outs: &mut [&mut [Interval]],
) -> Result<Vec<ExpmParams>, Error> {
    debug_assert!(outs.len() == 1 || chains_apply(method, opts));
    match small::enclose(a, n, t, method, opts, outs) {
        Some(result) => result,
        None => enclose_general(a, n, t, method, opts, outs),
    }
}

/// Doubling chains (see [`doubling_chains`]) need squarings, and automatic
/// parameters: an override asks for one number of squarings at every time.
fn chains_apply(method: Method, opts: Options) -> bool {
    method == Method::ScalingSquaring && opts == Options::default()
}

cpu_dispatched! { "fma",
/// The enclosure for any size and method, on heap buffers.
fn enclose_general(
    a: &[Interval],
    n: usize,
    t: f64,
    method: Method,
    opts: Options,
    outs: &mut [&mut [Interval]],
) -> Result<Vec<ExpmParams>, Error> {
    let balance = if method == Method::ScalingSquaring {
        balance::balancing_exponents(a, n)
    } else {
        vec![0; n]
    };
    let b = balance::similarity(a, n, &balance);
    let (norm, rad) = scaled_norms(norm_inf_upper(&b, n, n), norm_rad(&b, n, n), t);
    let narrowest = min_rad(&b) * t.abs();
    let unbounded = |outs: &mut [&mut [Interval]]| {
        Ok(outs
            .iter_mut()
            .map(|out| {
                out.fill(Interval::ENTIRE);
                ExpmParams {
                    order: opts.order.unwrap_or(0),
                    squarings: opts.squarings.unwrap_or(0),
                    bounded: false,
                }
            })
            .collect())
    };
    let (order, squarings) = match choose(norm, rad, narrowest, method, opts)? {
        Some(p) => p,
        None => return unbounded(outs),
    };
    let (t1, t2) = time_factors(t, squarings);
    let x: Vec<Interval> = b
        .iter()
        .map(|v| match t2 {
            None => v.scale(t1),
            Some(t2) => v.scale(t1).scale(t2),
        })
        .collect();
    let rho = match remainder_bound(norm_inf_upper(&x, n, n), order) {
        Some(r) => r,
        None => return unbounded(outs),
    };
    let mut e = match method {
        Method::Taylor => taylor::taylor_sum(&x, n, order),
        Method::Horner | Method::ScalingSquaring => horner::horner_sum(&x, n, order),
    };
    if crate::interrupt::requested() {
        return Err(Error::Interrupted); // the sum was cut short
    }
    if rho > 0.0 {
        // Stepping outward is free next to the remainder; a zero one adds nothing.
        let r = Interval::from_bounds(-rho, rho);
        for v in e.iter_mut() {
            *v = Outward::add(*v, r);
        }
    }
    let mut params = Vec::with_capacity(outs.len());
    for (i, out) in outs.iter_mut().enumerate() {
        // outs[i] is the result at t 2^i: i more squarings.
        scaling_squaring::square_repeatedly(&mut e, n, if i == 0 { squarings } else { 1 });
        if crate::interrupt::requested() {
            return Err(Error::Interrupted); // the squarings were cut short
        }
        let mut y = e.clone();
        balance::unbalance(&mut y, n, &balance);
        out.copy_from_slice(&y);
        params.push(ExpmParams {
            order,
            squarings: squarings + i as u32,
            bounded: y.iter().all(|v| v.is_bounded()),
        });
    }
    Ok(params)
}
}

/// Encloses `exp(A_j t_k)` for every time and matrix, in parallel.
///
/// The result is ordered time-major: entry `k * mats.len() + j` belongs to
/// `(t_k, A_j)`. Inputs are checked before any work starts.
pub fn expm_batch(
    mats: &[IntervalMatrix],
    times: &[f64],
    method: Method,
    opts: Options,
) -> Result<Vec<Expm>, Error> {
    for a in mats {
        check_square(a)?;
    }
    check_times(times)?;
    let jobs = mats.len() * times.len();
    let token = crate::interrupt::current();
    let run = |idx: usize| {
        job(&token, || {
            expm(
                &mats[idx % mats.len()],
                times[idx / mats.len()],
                method,
                opts,
            )
        })
    };
    let work_per_job = mats.first().map_or(0, |a| a.shape().0.pow(3));
    if jobs * work_per_job < PARALLEL_WORK {
        (0..jobs).map(run).collect()
    } else {
        (0..jobs).into_par_iter().with_min_len(8).map(run).collect()
    }
}

/// What [`expm_batch_into`] reports for each result.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ExpmParams {
    /// The series order K that was used.
    pub order: usize,
    /// The number of squarings s that was used.
    pub squarings: u32,
    /// False when no finite bound could be established for some entry.
    pub bounded: bool,
}

/// Encloses `exp(A_j t_k)` for `count` column-major n x n matrices stored one
/// after another in `a`, writing result `(k, j)` to the n x n block
/// `k * count + j` of `out`: the layout of [`expm_batch`] without a matrix
/// allocated per input or result. Large batches run in parallel.
pub fn expm_batch_into(
    a: &[Interval],
    n: usize,
    times: &[f64],
    method: Method,
    opts: Options,
    out: &mut [Interval],
) -> Result<Vec<ExpmParams>, Error> {
    let nn = n * n;
    if n == 0 || !a.len().is_multiple_of(nn) || out.len() != times.len() * a.len() {
        return Err(Error::Shape {
            what: format!(
                "expm_batch_into: {} entries do not form n x n matrices with n = {n}, or the output holds {} entries",
                a.len(),
                out.len()
            ),
        });
    }
    check_times(times)?;
    let count = a.len() / nn;
    let parallel = times.len() * count * n.pow(3) >= PARALLEL_WORK;
    let chains = if chains_apply(method, opts) {
        doubling_chains(times)
    } else {
        (0..times.len()).map(|k| vec![k]).collect()
    };
    if chains.iter().all(|chain| chain.len() == 1) {
        // One result per job, in the order of the chains: block `k * count + j`
        // is (t_k, A_j) and needs no bookkeeping (nor an allocation per job).
        let token = crate::interrupt::current();
        let bases: Vec<SharedBasis> = (0..count).map(|_| SharedBasis::new()).collect();
        let run = |(idx, block): (usize, &mut [Interval])| {
            let (k, j) = (idx / count, idx % count);
            job(&token, || {
                let a_j = &a[j * nn..][..nn];
                enclose_shared(
                    a_j,
                    n,
                    times[k],
                    method,
                    opts,
                    &mut [block],
                    Some(&bases[j]),
                )
            })
            .map(|p| p[0])
        };
        return if parallel {
            out.par_chunks_mut(nn)
                .with_min_len(4)
                .enumerate()
                .map(run)
                .collect()
        } else {
            out.chunks_mut(nn).enumerate().map(run).collect()
        };
    }
    // Block k * count + j holds (t_k, A_j); each job is one matrix along one chain.
    let token = crate::interrupt::current();
    let mut slots: Vec<Option<&mut [Interval]>> = out.chunks_mut(nn).map(Some).collect();
    type Job<'a> = (usize, usize, Vec<&'a mut [Interval]>); // (matrix, chain, its blocks)
    let mut jobs: Vec<Job<'_>> = Vec::with_capacity(count.saturating_mul(chains.len()));
    for j in 0..count {
        // Listing millions of jobs takes seconds: Ctrl-C need not wait for it.
        if j % 4096 == 0 && token.is_requested() {
            return Err(Error::Interrupted);
        }
        for (c, chain) in chains.iter().enumerate() {
            let outs = chain
                .iter()
                .map(|&k| slots[k * count + j].take().expect("one job per block"))
                .collect();
            jobs.push((j, c, outs));
        }
    }
    let bases: Vec<SharedBasis> = (0..count).map(|_| SharedBasis::new()).collect();
    let run = |(j, c, mut outs): Job<'_>| {
        let a_j = &a[j * nn..][..nn];
        let t = times[chains[c][0]];
        job(&token, || {
            enclose_shared(a_j, n, t, method, opts, &mut outs, Some(&bases[j]))
        })
        .map(|p| (j, c, p))
    };
    let done: Result<Vec<_>, Error> = if parallel {
        jobs.into_par_iter().with_min_len(4).map(run).collect()
    } else {
        jobs.into_iter().map(run).collect()
    };
    let mut params = crate::error::filled(
        times.len().saturating_mul(count),
        ExpmParams::default(),
        "the exponentials' parameters",
    )?;
    for (j, c, ps) in done? {
        for (&k, p) in chains[c].iter().zip(ps) {
            params[k * count + j] = p;
        }
    }
    Ok(params)
}

/// One `n x n` matrix (column-major) at one time into `out`: what
/// [`expm_batch_into`] gives for a batch of one, bit for bit, on the calling
/// thread and without a batch's bookkeeping (its doubling chains, shared
/// bases and job list are five allocations, a fifth of a 4 x 4 call's
/// fixed cost).
pub fn expm_one_into(
    a: &[Interval],
    n: usize,
    t: f64,
    method: Method,
    opts: Options,
    out: &mut [Interval],
) -> Result<ExpmParams, Error> {
    let nn = n.saturating_mul(n);
    if n == 0 || a.len() != nn || out.len() != nn {
        return Err(Error::Shape {
            what: format!(
                "expm_one_into: {} entries and an output of {} do not form one n x n matrix with n = {n}",
                a.len(),
                out.len()
            ),
        });
    }
    check_time(t)?;
    if crate::interrupt::requested() {
        return Err(Error::Interrupted);
    }
    enclose_shared(a, n, t, method, opts, &mut [out], None).map(|p| p[0])
}

/// One job of a batch under the caller's interrupt token, which rayon's tasks
/// do not inherit; `Err(Interrupted)` without running once it is requested.
fn job<T>(
    token: &crate::interrupt::Interrupt,
    run: impl FnOnce() -> Result<T, Error>,
) -> Result<T, Error> {
    if token.is_requested() {
        return Err(Error::Interrupted);
    }
    token.scope(run)
}

/// `||A t||` and `||rad(A t)||` from the norms of `A` (the first an upper
/// bound, the second an estimate): scaling by `|t|` commutes with balancing.
#[inline(always)]
fn scaled_norms(norm: f64, rad: f64, t: f64) -> (f64, f64) {
    if t == 0.0 {
        return (0.0, 0.0); // exp(0) = I exactly, even for unbounded entries
    }
    (crate::round::mul_up(norm, t.abs()), rad * t.abs())
}

/// The factors that take `A` to `A t / 2^s`: one, `t 2^-s`, when that
/// product is exact (it is unless it underflows), or else `t` and then `2^-s`.
#[inline(always)]
fn time_factors(t: f64, squarings: u32) -> (f64, Option<f64>) {
    let down = exp2i(-(squarings as i32));
    let ts = t * down;
    if squarings == 0 || ts * exp2i(squarings as i32) == t {
        (ts, None)
    } else {
        (t, Some(down))
    }
}

/// Encloses `exp(A t_k)` and the directional derivatives of it along each of
/// `d` directions `A_j`: the upper right blocks of `exp([[A, A_j], [0, A]] t_k)`,
/// which share the work of `exp(A t_k)` (see `sensitivity.rs`). If `seconds`
/// holds the second derivatives `A_jk` (pairs j <= k in the order (0,0),
/// (0,1), ..., (1,1), ...), the second derivatives of `exp(A t_k)` go to `h`.
///
/// `a` is a column-major n x n matrix, and `dirs` and `seconds` hold n x n
/// matrices one after another. Result `k` goes to block `k` of `e` (one
/// matrix), `f` (d matrices) and `h` (one per pair). Times run in parallel.
#[allow(clippy::too_many_arguments)]
pub fn expm_sensitivities_into(
    a: &[Interval],
    dirs: &[Interval],
    seconds: &[Interval],
    n: usize,
    times: &[f64],
    e: &mut [Interval],
    f: &mut [Interval],
    h: &mut [Interval],
) -> Result<Vec<ExpmParams>, Error> {
    let nn = n * n;
    let d = if n == 0 { 0 } else { dirs.len() / nn };
    let pairs = d * (d + 1) / 2;
    let k = times.len();
    if n == 0
        || a.len() != nn
        || dirs.len() != d * nn
        || !(seconds.is_empty() || seconds.len() == pairs * nn)
        || e.len() != k * nn
        || f.len() != k * dirs.len()
        || h.len() != k * seconds.len()
    {
        return Err(Error::Shape {
            what: format!(
                "expm_sensitivities_into: A has {} entries, the directions {} and the second \
                 derivatives {} (n = {n}, d = {d}), for {k} times",
                a.len(),
                dirs.len(),
                seconds.len()
            ),
        });
    }
    check_times(times)?;
    // Per-time blocks of each output (empty ones when not asked for).
    fn blocks(v: &mut [Interval], size: usize, k: usize) -> Vec<&mut [Interval]> {
        if size == 0 {
            (0..k).map(|_| <&mut [Interval]>::default()).collect()
        } else {
            v.chunks_mut(size).collect()
        }
    }
    let mut slots: Vec<Option<sensitivity::Outputs<'_>>> = blocks(e, nn, k)
        .into_iter()
        .zip(blocks(f, dirs.len(), k))
        .zip(blocks(h, seconds.len(), k))
        .map(|((e, f), h)| Some(sensitivity::Outputs { e, f, h }))
        .collect();
    type Job<'a> = (f64, Vec<usize>, Vec<sensitivity::Outputs<'a>>);
    let jobs: Vec<Job<'_>> = doubling_chains(times)
        .into_iter()
        .map(|chain| {
            let outs = chain
                .iter()
                .map(|&i| slots[i].take().expect("one chain per time"))
                .collect();
            (times[chain[0]], chain, outs)
        })
        .collect();
    let token = crate::interrupt::current();
    let run = |(t, chain, outs): Job<'_>| {
        job(&token, || {
            sensitivity::enclose_sensitivities(a, dirs, seconds, n, t, outs)
        })
        .map(|p| (chain, p))
    };
    let work = k * (1 + d + pairs) * n.pow(3);
    let done: Result<Vec<_>, Error> = if work < PARALLEL_WORK {
        jobs.into_iter().map(run).collect()
    } else {
        jobs.into_par_iter().map(run).collect()
    };
    let mut params = vec![ExpmParams::default(); k];
    for (chain, ps) in done? {
        for (i, p) in chain.into_iter().zip(ps) {
            params[i] = p;
        }
    }
    Ok(params)
}

/// The times grouped into chains `t, 2t, 4t, ...` (indices into `times`):
/// a result at `2t` is the square of the one at `t`, so each chain costs one
/// exponential plus one squaring per further time. On a uniform grid
/// `k h` (where `2 (k h) = (2k) h` holds exactly) half the times come almost
/// free. Every time is in exactly one chain; zeros and repeats stand alone.
fn doubling_chains(times: &[f64]) -> Vec<Vec<usize>> {
    if times.len() <= 1 {
        return (0..times.len()).map(|k| vec![k]).collect();
    }
    let mut first: std::collections::HashMap<u64, usize> = std::collections::HashMap::new();
    for (i, &t) in times.iter().enumerate() {
        first.entry(t.to_bits()).or_insert(i);
    }
    let mut next: Vec<Option<usize>> = vec![None; times.len()];
    let mut has_parent = vec![false; times.len()];
    for (i, &t) in times.iter().enumerate() {
        let double = 2.0 * t;
        if t == 0.0 || !double.is_finite() || first.get(&t.to_bits()) != Some(&i) {
            continue;
        }
        if let Some(&j) = first.get(&double.to_bits()) {
            next[i] = Some(j);
            has_parent[j] = true;
        }
    }
    (0..times.len())
        .filter(|&i| !has_parent[i])
        .map(|head| {
            let mut chain = vec![head];
            while let Some(j) = next[*chain.last().expect("nonempty")] {
                chain.push(j);
            }
            chain
        })
        .collect()
}

/// Below this many multiply-adds (jobs times n^3) a batch runs on the calling thread.
pub(crate) const PARALLEL_WORK: usize = 4096;

fn check_times(times: &[f64]) -> Result<(), Error> {
    match times.iter().position(|t| !t.is_finite()) {
        Some(k) => Err(Error::InvalidParameter {
            name: "t",
            message: format!("t[{k}] = {} is not finite", times[k]),
        }),
        None => Ok(()),
    }
}

fn check_square(a: &IntervalMatrix) -> Result<(), Error> {
    let (r, c) = a.shape();
    if r != c || r == 0 {
        return Err(Error::Shape {
            what: format!("A must be a nonempty square matrix, got shape ({r}, {c})"),
        });
    }
    Ok(())
}

fn check_time(t: f64) -> Result<(), Error> {
    if t.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "t",
            message: format!("t = {t} is not finite"),
        })
    }
}

/// Automatic squarings from `norm = ||A t||` and `rad_norm = ||rad(A t)||`.
///
/// On a wide `X = A t / 2^s` the series overestimates the width by a
/// relative `~ ||A t|| 2^-s`: it halves with each squaring (measured on the
/// paper's §4 example and on random 4x4 matrices with radii 1e-3). Each
/// squaring also doubles the relative rounding error, about `2^s u`, which
/// balances that excess at `4^s ~ ||A t|| ||rad(A t)|| / (512 u)` (fitted on
/// the §4 example). We square until the excess is below [`EXCESS`] or the
/// rounding balance is reached, whichever comes first; a point matrix needs
/// only `||X|| <= 1`. `squarings=` overrides this for the last digits.
#[inline]
fn auto_squarings(norm: f64, rad_norm: f64) -> u32 {
    let s_point = squarings_for(norm, SCALED_NORM);
    let wide = norm * rad_norm / (256.0 * f64::EPSILON);
    if wide.is_nan() || wide <= 1.0 {
        return s_point;
    }
    let s_balance = (0.5 * wide.log2()).ceil() as u32;
    let s_excess = squarings_for(norm, EXCESS);
    s_balance
        .min(s_excess)
        .clamp(s_point, (s_point + 40).min(MAX_SQUARINGS))
}

/// A floating-point estimate of `max_i sum_j rad(x_ij)` for a column-major
/// n x p matrix, only for choosing parameters.
fn norm_rad(x: &[Interval], n: usize, p: usize) -> f64 {
    (0..n)
        .map(|i| {
            (0..p)
                .map(|j| 0.5 * (x[i + j * n].hi() - x[i + j * n].lo()))
                .sum::<f64>()
        })
        .fold(0.0, crate::policy::max) // not f64::max: see matrix::norm_inf_upper
}

/// The smallest radius of an entry, in floats, only for choosing the order
/// (see [`WIDTH_SHARE`]); 0 where an entry is a point.
fn min_rad(x: &[Interval]) -> f64 {
    x.iter()
        .map(|v| 0.5 * (v.hi() - v.lo()))
        .fold(f64::INFINITY, crate::policy::min)
}

/// The smallest s with `norm / 2^s <= target`.
#[inline]
fn squarings_for(norm: f64, target: f64) -> u32 {
    let mut s = 0;
    let mut v = norm;
    while v > target && s < MAX_SQUARINGS {
        v *= 0.5;
        s += 1;
    }
    s
}

/// The smallest order whose remainder estimate meets the tolerance at the scaled norm.
#[inline]
fn order_for(scaled_norm: f64, tolerance: f64) -> Option<usize> {
    let first = (scaled_norm.ceil() as usize).saturating_sub(1);
    if first > MAX_ORDER {
        return None;
    }
    // remainder_estimate(n, k) = n^(k+1)/(k+1)! / (1 - n/(k+2)): the power
    // term is carried from one k to the next, by the same products.
    let mut power = 1.0;
    for j in 1..=first + 1 {
        power *= scaled_norm / j as f64;
    }
    for k in first..=MAX_ORDER {
        if k > first {
            power *= scaled_norm / (k + 1) as f64;
        }
        let k2 = (k + 2) as f64;
        let estimate = if scaled_norm >= k2 {
            f64::INFINITY
        } else {
            power / (1.0 - scaled_norm / k2)
        };
        if estimate <= tolerance {
            return Some(k);
        }
    }
    None
}

/// Chooses (order, squarings) from `norm = ||A t||`, honouring overrides.
/// `Ok(None)` means no finite bound exists (an infinite norm, or a scheme
/// without scaling whose needed order exceeds [`MAX_ORDER`]).
#[inline]
fn choose(
    norm: f64,
    rad_norm: f64,
    narrowest: f64,
    method: Method,
    opts: Options,
) -> Result<Option<(usize, u32)>, Error> {
    if method != Method::ScalingSquaring && opts.squarings.is_some_and(|s| s != 0) {
        return Err(Error::InvalidParameter {
            name: "squarings",
            message: format!(
                "squarings applies only to method=\"scaling_squaring\", not {:?}",
                method.name()
            ),
        });
    }
    if let Some(s) = opts.squarings
        && s > MAX_SQUARINGS
    {
        return Err(Error::InvalidParameter {
            name: "squarings",
            message: format!("squarings = {s} exceeds the maximum {MAX_SQUARINGS}"),
        });
    }
    if let Some(k) = opts.order
        && k > MAX_ORDER
    {
        return Err(Error::InvalidParameter {
            name: "order",
            message: format!("order = {k} exceeds the maximum {MAX_ORDER}"),
        });
    }
    if !norm.is_finite() {
        return Ok(None);
    }
    let squarings = match (method, opts.squarings, opts.order) {
        (Method::ScalingSquaring, Some(s), _) => s,
        (Method::ScalingSquaring, None, None) => auto_squarings(norm, rad_norm),
        (Method::ScalingSquaring, None, Some(k)) => {
            // Scale until the given order meets the tolerance.
            let mut s = squarings_for(norm, SCALED_NORM.min((k + 1) as f64));
            while s < MAX_SQUARINGS && remainder_estimate(norm * exp2i(-(s as i32)), k) > TOLERANCE
            {
                s += 1;
            }
            s
        }
        _ => 0,
    };
    let scaled = norm * exp2i(-(squarings as i32));
    let tolerance = TOLERANCE.max(WIDTH_SHARE * narrowest * exp2i(-(squarings as i32)));
    match opts.order {
        Some(k) => {
            // Compare with a little slack for the rounding of the scaled norm.
            if scaled * (1.0 + 1e-12) >= (k + 2) as f64 {
                let need_order = (scaled * (1.0 + 1e-12)).floor() as usize - 1;
                let hint = if method == Method::ScalingSquaring {
                    let need_s = squarings_for(norm, (k + 1) as f64);
                    format!("use order >= {need_order} or squarings >= {need_s}")
                } else {
                    format!("use order >= {need_order} or method=\"scaling_squaring\"")
                };
                return Err(Error::InvalidParameter {
                    name: "order",
                    message: format!(
                        "order = {k} gives no rigorous remainder: the remainder bound needs \
                         ||A t / 2^s|| < order + 2, but ||A t / 2^{squarings}|| = {scaled:.6e}; {hint}"
                    ),
                });
            }
            Ok(Some((k, squarings)))
        }
        None => match order_for(scaled, tolerance) {
            Some(k) => Ok(Some((k, squarings))),
            None if method == Method::ScalingSquaring => Err(Error::InvalidParameter {
                name: "squarings",
                message: format!(
                    "squarings = {squarings} leaves ||A t / 2^s|| = {scaled:.6e}, which needs an order above {MAX_ORDER}; use more squarings"
                ),
            }),
            None => Ok(None),
        },
    }
}
