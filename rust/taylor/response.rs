//! Taylor models of x(t_k; p) = exp(A(p) t_k) X0 at a grid of times.
//!
//! In a basis V of eigenvectors of A(c), B(p) = V^-1 A(p) V has a nearly
//! diagonal centre, so the remainders of exp(B t) do not wrap rotations
//! when multiplied by magnitudes. V^-1 is W + Delta with |Delta| <= eps
//! entrywise, an enclosure the caller verified.
//!
//! The models of exp(B t_k) come from a chain of time steps:
//! exp(B t_k) = exp(B t_(k-1)) exp(B h_k) holds exactly, since h_k =
//! t_k - t_(k-1) is exact in floats (Sterbenz) where t_k <= 2 t_(k-1). Each
//! step multiplies R by about |exp(B h)|, so at least every [`RESTART`] steps
//! the chain restarts: by the square of the model at t_k / 2 where that is a
//! grid time already done (one product), otherwise by a fresh exponential.

use super::model::{complex_mul_add_rect, kappa, modulus, real_mul_add, up, Model, Space};
use super::series::{expm, ORDER};
use crate::error::Error;
use std::collections::HashMap;

/// A fresh start of the chain of steps at least every this many steps; from
/// half of it on, a time whose half is a grid time restarts it by a square.
pub const RESTART: usize = 32;

/// What [`response`] needs: A(p)'s model, the basis and the grid.
pub struct Problem<'a> {
    /// The state dimension n and the columns q of X0.
    pub n: usize,
    pub q: usize,
    /// The box radii r (d).
    pub r: &'a [f64],
    /// A(p) in the original coordinates, real: the blocks c0, `c1[j]`, `c2[jk]`
    /// (each n x n row-major, laid out as [`Space`] says) and R (n x n).
    pub a: &'a [f64],
    pub a_rem: &'a [f64],
    /// V (real and imaginary parts), and W with |V^-1 - W| <= eps entrywise
    /// (eps n x n).
    pub v: (&'a [f64], &'a [f64]),
    pub w: (&'a [f64], &'a [f64]),
    pub eps: &'a [f64],
    /// Non-decreasing, finite times.
    pub times: &'a [f64],
    /// X0, n x q row-major.
    pub x0: &'a [f64],
}

/// The models of x(t_k; p), real: `q0` (k, n, q), `g` (k, d, n, q),
/// `c` (k, pairs, n, q) and the remainder bounds `rem` (k, n, q).
pub struct Response {
    pub q0: Vec<f64>,
    pub g: Vec<f64>,
    pub c: Vec<f64>,
    pub rem: Vec<f64>,
}

fn shape(what: &str) -> Error {
    Error::Shape {
        what: format!("taylor response: {what}"),
    }
}

/// The models of exp(A(p) t_k) X0 over the box, or `Ok(None)` where they
/// cannot be found (times not sorted, a norm too large, an unbounded
/// remainder).
pub fn response(p: &Problem<'_>) -> Result<Option<Response>, Error> {
    let (n, q) = (p.n, p.q);
    if n == 0 || n > super::model::MAX_N {
        return Err(shape(&format!(
            "n = {n} must be in 1..={}",
            super::model::MAX_N
        )));
    }
    if p.r.iter().any(|&x| !(x.is_finite() && x >= 0.0)) {
        return Err(shape("the radii must be finite and >= 0"));
    }
    let space = Space::new(n, p.r);
    let b = n * n;
    let nc = space.blocks();
    let sized = |x: &[f64], len: usize| x.len() == len;
    if !sized(p.a, nc * b) || !sized(p.a_rem, b) {
        return Err(shape(&format!(
            "A needs {nc} blocks of {n} x {n} and an n x n R"
        )));
    }
    if !(sized(p.v.0, b) && sized(p.v.1, b) && sized(p.w.0, b) && sized(p.w.1, b)) {
        return Err(shape("V and W must be n x n"));
    }
    if !sized(p.x0, n * q) {
        return Err(shape("X0 must be n x q"));
    }
    let all_finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
    if !(all_finite(p.a) && all_finite(p.v.0) && all_finite(p.v.1) && all_finite(p.w.0))
        || !(all_finite(p.w.1) && all_finite(p.x0) && all_finite(p.eps))
    {
        return Ok(None);
    }
    if !sized(p.eps, b) {
        return Err(shape("eps must be n x n"));
    }
    if !(p.a_rem.iter().all(|&x| x >= 0.0) && p.eps.iter().all(|&x| x >= 0.0)) {
        return Err(shape("A's remainder bound and eps must be >= 0"));
    }
    let a = space.model(p.a.to_vec(), vec![0.0; nc * b], p.a_rem.to_vec());
    let vm = space.constant(p.v.0, p.v.1, vec![0.0; b]);
    let wm = space.constant(p.w.0, p.w.1, p.eps.to_vec());
    let bm = space.mul(&wm, &space.mul(&a, &vm));
    Ok(Chain::new(&space, bm).run(p))
}

/// The chain of time steps over one B(p).
struct Chain<'s> {
    space: &'s Space,
    b: Model,
    b_norm: f64,
    steps: Vec<(f64, Model)>,
}

impl<'s> Chain<'s> {
    fn new(space: &'s Space, b: Model) -> Chain<'s> {
        let b_norm = space.norm(&b);
        Chain {
            space,
            b,
            b_norm,
            steps: Vec::new(),
        }
    }

    /// A model of exp(B h), from a known step h0 close to h where there is one.
    /// The steps of a float grid differ by an ulp or so; then exp(B h) =
    /// exp(B h0) exp(B (h - h0)) exactly, h - h0 is exact (Sterbenz), and
    /// exp(B (h - h0)), with ||B (h - h0)|| tiny, needs no scaling and a
    /// series of order 4 only.
    fn step(&mut self, h: f64) -> Option<usize> {
        if let Some(i) = self.steps.iter().position(|(h0, _)| *h0 == h) {
            return Some(i);
        }
        let near = self.steps.iter().position(|(h0, _)| {
            0.5 * h0 <= h && h <= 2.0 * h0 && self.b_norm * (h - h0).abs() <= 1e-6
        });
        let m = match near {
            Some(i) => {
                let small = expm(self.space, &self.b, h - self.steps[i].0, 4)?;
                self.space.mul(&self.steps[i].1, &small)
            }
            None => expm(self.space, &self.b, h, ORDER)?,
        };
        self.steps.push((h, m));
        Some(self.steps.len() - 1)
    }

    fn run(mut self, p: &Problem<'_>) -> Option<Response> {
        let space = self.space;
        let (n, q, d, k) = (p.n, p.q, space.d, p.times.len());
        let pairs = space.pairs.len();
        let proj = Projection::new(space, p);
        let mut out = Response {
            q0: Vec::with_capacity(k * n * q),
            g: Vec::with_capacity(k * d * n * q),
            c: Vec::with_capacity(k * pairs * n * q),
            rem: Vec::with_capacity(k * n * q),
        };
        let mut by_time: HashMap<u64, Model> = HashMap::new();
        let mut previous = 0.0f64;
        let mut since = RESTART;
        // The previous time's model, kept in by_time (for the squares) only.
        let mut last: Option<u64> = None;
        for &t in p.times {
            if !(t >= previous && t.is_finite()) {
                return None;
            }
            let half = by_time.get(&(t / 2.0).to_bits());
            let double = half.is_some() && since >= RESTART / 2;
            let stepping = since < RESTART && !double;
            let prev = last.and_then(|key| by_time.get(&key));
            let e = match (prev, half) {
                (Some(prev), _) if stepping && previous > 0.0 && t <= 2.0 * previous => {
                    since += 1;
                    let i = self.step(t - previous)?;
                    space.mul(prev, &self.steps[i].1)
                }
                // exp(B t) = exp(B t/2)^2 exactly (t/2 is exact).
                (_, Some(h)) if double => {
                    since = 0;
                    space.mul(h, h)
                }
                _ => {
                    since = 0;
                    expm(space, &self.b, t, ORDER)?
                }
            };
            proj.apply(&e, &mut out);
            by_time.insert(t.to_bits(), e);
            last = Some(t.to_bits());
            previous = t;
        }
        out.rem.iter().all(|x| x.is_finite()).then_some(out)
    }
}

/// x = V E(p) (w + delta): w = W X0 and |V^-1 X0 - w| <= ew.
struct Projection<'s> {
    space: &'s Space,
    q: usize,
    w: (Vec<f64>, Vec<f64>),
    w_mag: Vec<f64>,
    ew: Vec<f64>,
    v: (Vec<f64>, Vec<f64>),
    v_mag: Vec<f64>,
}

impl<'s> Projection<'s> {
    fn new(space: &'s Space, p: &Problem<'_>) -> Projection<'s> {
        let (n, q) = (p.n, p.q);
        let kappa = kappa(n);
        let zero = vec![0.0; n * q];
        let mut w = (zero.clone(), zero.clone());
        complex_mul_add_rect(n, n, q, p.w.0, p.w.1, p.x0, &zero, &mut w.0, &mut w.1);
        let w_mod: Vec<f64> =
            p.w.0
                .iter()
                .zip(p.w.1)
                .map(|(&a, &b)| modulus(a, b))
                .collect();
        let x_abs: Vec<f64> = p.x0.iter().map(|x| x.abs()).collect();
        // ew = kappa(n) |W| |X0| + eps |X0|.
        let mut ew = vec![0.0; n * q];
        real_mul_add(n, n, q, &w_mod, &x_abs, &mut ew);
        let mut inverse = vec![0.0; n * q];
        real_mul_add(n, n, q, p.eps, &x_abs, &mut inverse);
        for (e, extra) in ew.iter_mut().zip(&inverse) {
            *e = up(kappa * *e + extra);
        }
        let w_mag = w.0.iter().zip(&w.1).map(|(&a, &b)| modulus(a, b)).collect();
        let v = (p.v.0.to_vec(), p.v.1.to_vec());
        let v_mag = v.0.iter().zip(&v.1).map(|(&a, &b)| modulus(a, b)).collect();
        Projection {
            space,
            q,
            w,
            w_mag,
            ew,
            v,
            v_mag,
        }
    }

    /// Appends the real parts of V E_k w for every coefficient block k, and R.
    fn apply(&self, e: &Model, out: &mut Response) {
        project(self, e, out);
    }
}

cpu_dispatched!(
    ["avx2", "fma"],
    /// [`Projection::apply`], compiled for the CPU's vector units where it has them.
    fn project(this: &Projection<'_>, e: &Model, out: &mut Response) {
        let space = this.space;
        let (n, q, d) = (space.n, this.q, space.d);
        let kappa = kappa(n);
        let (b, bq, nc) = (n * n, n * q, space.blocks());
        // y = E w for every block at once: the blocks, one under the other, are a
        // (blocks n) x n matrix.
        let mut yr = vec![0.0; nc * bq];
        let mut yi = vec![0.0; nc * bq];
        complex_mul_add_rect(
            nc * n,
            n,
            q,
            &e.re,
            &e.im,
            &this.w.0,
            &this.w.1,
            &mut yr,
            &mut yi,
        );
        // R_y = R_E |w| + |E(p)| ew + kappa(n) (|E0| + first + second) |w|.
        let mag = space.magnitude(e);
        let poly: Vec<f64> = (0..b)
            .map(|i| e.mag0[i] + e.first[i] + e.second[i])
            .collect();
        let mut ry = vec![0.0; bq];
        real_mul_add(n, n, q, &e.rem, &this.w_mag, &mut ry);
        real_mul_add(n, n, q, &mag, &this.ew, &mut ry);
        let mut rounding = vec![0.0; bq];
        real_mul_add(n, n, q, &poly, &this.w_mag, &mut rounding);
        let ry: Vec<f64> = ry
            .iter()
            .zip(&rounding)
            .map(|(&x, &y)| up(x + kappa * y))
            .collect();
        // The bound of y's polynomial over the box, for the rounding of V y.
        let mut y_poly = vec![0.0; bq];
        for k in 0..nc {
            let weight = match k {
                0 => 1.0,
                k if k <= d => space.r[k - 1],
                k => space.rr[k - 1 - d],
            };
            for i in 0..bq {
                y_poly[i] += weight * modulus(yr[k * bq + i], yi[k * bq + i]);
            }
        }
        // x = Re(V y) = V_re y_re - V_im y_im for every block at once, with the
        // blocks side by side: an n x (blocks q) matrix. Each entry is a float
        // sum of 2 n products, so its rounding is below kappa(2 n) |V| |y|.
        let wide = nc * q;
        let (mut wr, mut wi) = (vec![0.0; n * wide], vec![0.0; n * wide]);
        for k in 0..nc {
            for i in 0..n {
                for c in 0..q {
                    wr[i * wide + k * q + c] = yr[k * bq + i * q + c];
                    wi[i * wide + k * q + c] = -yi[k * bq + i * q + c];
                }
            }
        }
        let mut x = vec![0.0; n * wide];
        real_mul_add(n, n, wide, &this.v.0, &wr, &mut x);
        real_mul_add(n, n, wide, &this.v.1, &wi, &mut x);
        for k in 0..nc {
            let target = match k {
                0 => &mut out.q0,
                k if k <= d => &mut out.g,
                _ => &mut out.c,
            };
            for i in 0..n {
                target.extend_from_slice(&x[i * wide + k * q..i * wide + (k + 1) * q]);
            }
        }
        // R_x = |V| R_y + kappa(2 n) |V| |y| (y's polynomial over the box).
        let kappa2 = super::model::kappa(2 * n);
        let mut rx = vec![0.0; bq];
        real_mul_add(n, n, q, &this.v_mag, &ry, &mut rx);
        let mut rounding = vec![0.0; bq];
        real_mul_add(n, n, q, &this.v_mag, &y_poly, &mut rounding);
        out.rem.extend(
            rx.iter()
                .zip(&rounding)
                .map(|(&x, &y)| up(up(x) + kappa2 * up(y))),
        );
    }
);

#[cfg(test)]
mod tests {
    use super::*;

    /// A(p) = [[p0, p1], [-p1, p0]]: exp(A t) x0 = e^(p0 t) (cos p1 t, -sin p1 t)
    /// for x0 = (1, 0). Its eigenbasis V = [[1, 1], [i, -i]] has the exact
    /// inverse [[1, -i], [1, i]] / 2, so the complex path runs with eps = 0.
    #[test]
    fn models_of_a_damped_rotation_contain_its_closed_form() {
        let (n, r) = (2, [0.05, 0.1]);
        let c = [-0.5, 2.0];
        let mut a = vec![0.0; 6 * 4]; // c0, c1[0], c1[1], three zero c2 blocks
        a[..4].copy_from_slice(&[c[0], c[1], -c[1], c[0]]);
        a[4..8].copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
        a[8..12].copy_from_slice(&[0.0, 1.0, -1.0, 0.0]);
        let times: Vec<f64> = (1..=40).map(|k| k as f64 * 0.1).collect();
        let problem = Problem {
            n,
            q: 1,
            r: &r,
            a: &a,
            a_rem: &[0.0; 4],
            v: (&[1.0, 1.0, 0.0, 0.0], &[0.0, 0.0, 1.0, -1.0]),
            w: (&[0.5, 0.0, 0.5, 0.0], &[0.0, -0.5, 0.0, 0.5]),
            eps: &[0.0; 4],
            times: &times,
            x0: &[1.0, 0.0],
        };
        let out = response(&problem).unwrap().unwrap();
        let pairs = [(0, 0), (0, 1), (1, 1)];
        let mut widest = 0.0f64;
        for (k, &t) in times.iter().enumerate() {
            for u in [-1.0, -0.5, 0.0, 0.3, 1.0] {
                for v in [-1.0, -0.2, 0.0, 0.7, 1.0] {
                    let d = [u * r[0], v * r[1]];
                    let (p0, p1) = (c[0] + d[0], c[1] + d[1]);
                    let exact = [
                        (p0 * t).exp() * (p1 * t).cos(),
                        -(p0 * t).exp() * (p1 * t).sin(),
                    ];
                    for i in 0..n {
                        let mut value = out.q0[k * n + i];
                        for (j, dj) in d.iter().enumerate() {
                            value += out.g[(k * 2 + j) * n + i] * dj;
                        }
                        for (p, &(j, l)) in pairs.iter().enumerate() {
                            value += out.c[(k * 3 + p) * n + i] * d[j] * d[l];
                        }
                        let rem = out.rem[k * n + i];
                        // The closed form in floats is within a few ulps of the truth.
                        assert!(
                            (value - exact[i]).abs() <= rem + 1e-15,
                            "t = {t}, x{i}: {value} vs {exact:?} (R = {rem})"
                        );
                        widest = widest.max(rem);
                    }
                }
            }
        }
        // The dropped third-order terms, about e^(p0 t) (t r)^3 / 6 (6e-3 at
        // most here): below a tenth of the first-order spread t r e^(p0 t).
        assert!(widest > 0.0 && widest < 1e-2, "R = {widest}");
    }

    #[test]
    fn unsorted_times_and_bad_shapes_are_refused() {
        let r = [0.1];
        let a = vec![0.0; 3];
        let mut problem = Problem {
            n: 1,
            q: 1,
            r: &r,
            a: &a,
            a_rem: &[0.0],
            v: (&[1.0], &[0.0]),
            w: (&[1.0], &[0.0]),
            eps: &[0.0],
            times: &[1.0, 0.5],
            x0: &[1.0],
        };
        assert!(response(&problem).unwrap().is_none());
        problem.times = &[0.5, 1.0];
        assert!(response(&problem).unwrap().is_some());
        problem.a = &a[..2];
        assert!(matches!(response(&problem), Err(Error::Shape { .. })));
    }
}
