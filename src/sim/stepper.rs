//! One implicit time step: generalized-alpha (Jansen, Whiting and Hulbert's first-order form) on
//! the box-discretised residual, solved by Newton with the exact banded Jacobian.
//!
//! For each nodal unknown, with `y_{n+1}` the Newton unknown:
//! `ydot_{n+1} = (y_{n+1} - y_n)/(gamma dt) - (1 - gamma)/gamma ydot_n`,
//! `Y = y_n + alpha_f (y_{n+1} - y_n)`, `Ydot = ydot_n + alpha_m (ydot_{n+1} - ydot_n)`,
//! and the residual is evaluated at `(Y, Ydot)`. With `alpha_m = (3 - rho)/(2 (1 + rho))`,
//! `alpha_f = 1/(1 + rho)`, `gamma = 1/2 + alpha_m - alpha_f` the scheme is second order and
//! A-stable, and `rho` (rho_infinity) is the amplification of the highest frequencies:
//! `rho = 1` is the undamped trapezoidal box scheme.

use crate::disc::{AnyDisc, Boundary, EvalPoint, Levels, Reel, VarKind};
use crate::linalg::BandMatrix;
use crate::model::CableModel;

/// Scaled Newton updates above this are damped by a backtracking line search.
const LINE_SEARCH_ABOVE: f64 = 0.1;
/// Halvings of a Newton step in the line search.
const MAX_BACKTRACKS: usize = 8;
/// A careful Newton (a retried step) may take this many times the usual iterations.
const CAREFUL_ITERATIONS: usize = 3;

/// Generalized-alpha parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenAlpha {
    /// Weight of the new rate.
    pub alpha_m: f64,
    /// Weight of the new state.
    pub alpha_f: f64,
    /// Newmark-type rate weight.
    pub gamma: f64,
}

impl GenAlpha {
    /// Second-order parameters for a high-frequency spectral radius `rho` in [0, 1].
    pub(crate) fn from_rho(rho: f64) -> Self {
        let alpha_m = 0.5 * (3.0 - rho) / (1.0 + rho);
        let alpha_f = 1.0 / (1.0 + rho);
        Self { alpha_m, alpha_f, gamma: 0.5 + alpha_m - alpha_f }
    }

    /// Where within a step the scheme's rates stand, as a share of the step: a state's rates
    /// approximate the derivative at `t_n + rate_lag() h`, not at `t_n`. From the step's
    /// equations: `Ydot = ydot_n + alpha_m (ydot_(n+1) - ydot_n)` must be the derivative at
    /// the state's level `t_n + alpha_f h`, so the lag is `alpha_f - alpha_m` (= `1/2 - gamma`,
    /// which is what makes the constant step second order).
    pub(crate) fn rate_lag(&self) -> f64 {
        self.alpha_f - self.alpha_m
    }

    /// The rates a step of length `h` must start from, given the rates `ydot` a step of length
    /// `h_before` produced from `ydot_before` (the rates it started from).
    ///
    /// A changed step moves the time the rates stand for by `rate_lag() (h - h_before)`; left
    /// as they are, every change of step costs a first-order error. Measured on the u-turn with
    /// steps alternating 2 and 4 s: 0.080 m, and 0.027 m with steps half as long (2.9x); shifted,
    /// 0.059 m and 0.015 m (4.0x, the second order of a constant step). The second derivative
    /// is taken from the two rates.
    pub fn shift_rates(&self, ydot: &[f64], ydot_before: &[f64], h_before: f64, h: f64, out: &mut [f64]) {
        let c = self.rate_lag() * (h - h_before) / h_before;
        for ((o, a), b) in out.iter_mut().zip(ydot).zip(ydot_before) {
            *o = a + c * (a - b);
        }
    }

    /// The rates a step of length `h` starts from: `ydot` itself, or, when the last step
    /// (`last`: its length and the rates it started from) was of another length, `ydot` shifted
    /// into `out` ([`GenAlpha::shift_rates`]).
    pub fn start_rates<'r>(
        &self,
        ydot: &'r [f64],
        last: Option<(f64, &[f64])>,
        h: f64,
        out: &'r mut [f64],
    ) -> &'r [f64] {
        match last {
            Some((h_last, before)) if (h - h_last).abs() > 1e-9 * h => {
                self.shift_rates(ydot, before, h_last, h, out);
                out
            }
            _ => ydot,
        }
    }
}

/// Why a Newton solve did not converge.
#[derive(Clone, Debug, PartialEq)]
pub enum NewtonError {
    /// No convergence within the iteration limit.
    NoConvergence {
        /// Node with the largest update in the last iteration.
        node: usize,
        /// Largest scaled update.
        update: f64,
        /// Largest residual entry.
        residual: f64,
    },
    /// The Newton matrix is singular.
    Singular {
        /// Node whose column had no pivot.
        node: usize,
    },
    /// A residual or update is not finite.
    NonFinite {
        /// First node with a non-finite value.
        node: usize,
    },
}

/// Newton solver over a discretisation with preallocated work arrays, reused across steps.
#[derive(Debug)]
pub struct Stepper<'a> {
    /// The model.
    pub model: &'a CableModel,
    /// The discretisation.
    pub disc: AnyDisc,
    /// Generalized-alpha parameters.
    pub ga: GenAlpha,
    /// Reference magnitude of each unknown, for the scaled convergence test.
    pub scale: Vec<f64>,
    /// Convergence tolerance on the scaled update.
    pub tol: f64,
    /// Newton iteration limit.
    pub max_iter: usize,
    /// Keep the factored Jacobian across iterations and steps while Newton converges fast
    /// (refreshed when the step size changes or the contraction rate drops); `false` is full
    /// Newton, a fresh factorisation every iteration.
    pub reuse_jacobian: bool,
    /// A careful Newton, for a step retried after a failure: a fresh Jacobian at every
    /// iterate, and every update (not only a large one) must lower the residual.
    pub careful: bool,
    /// Factorisations so far.
    pub factorizations: usize,
    /// Newton iterations so far.
    pub iterations: usize,
    factored: Option<Levels>,
    equilibrate: bool,
    jac: BandMatrix,
    row_scale: Vec<f64>,
    y_trial: Vec<f64>,
    res_trial: Vec<f64>,
    piv: Vec<usize>,
    res: Vec<f64>,
    y_mid: Vec<f64>,
    ydot_mid: Vec<f64>,
}

impl<'a> Stepper<'a> {
    /// A stepper with work arrays for `disc`.
    pub fn new(model: &'a CableModel, disc: impl Into<AnyDisc>, rho: f64, tol: f64, max_iter: usize) -> Self {
        let disc = disc.into();
        let n = disc.n();
        let jac = disc.new_jacobian();
        let mut s = Self {
            model,
            ga: GenAlpha::from_rho(rho),
            scale: vec![1.0; n],
            tol,
            max_iter,
            reuse_jacobian: true,
            careful: false,
            factorizations: 0,
            iterations: 0,
            factored: None,
            equilibrate: matches!(disc, AnyDisc::Full(_)),
            jac,
            row_scale: vec![1.0; n],
            y_trial: vec![0.0; n],
            res_trial: vec![0.0; n],
            piv: Vec::with_capacity(n),
            res: vec![0.0; n],
            y_mid: vec![0.0; n],
            ydot_mid: vec![0.0; n],
            disc,
        };
        s.set_scales(1.0, 1.0, 1.0);
        s
    }

    /// Sets reference magnitudes: speeds `u_ref` (m/s), forces `f_ref` (N), moments `m_ref` (N m).
    pub fn set_scales(&mut self, u_ref: f64, f_ref: f64, m_ref: f64) {
        let length = self.model.length();
        for k in 0..self.scale.len() {
            self.scale[k] = match self.disc.var_kind(k) {
                VarKind::Unit => 1.0,
                VarKind::Speed => u_ref.max(0.1),
                VarKind::Force => f_ref.max(1.0),
                VarKind::Moment => m_ref.max(1.0),
                VarKind::Length => length,
                VarKind::Rate => 0.01,
                VarKind::Strain => self.model.strain_scale(f_ref),
            };
        }
        self.factored = None;
    }

    /// Newton on `F(y) = 0` where `levels(y)` fills `(Y, Ydot)` and returns the level coefficients.
    fn newton(
        &mut self,
        y: &mut [f64],
        top: Boundary,
        time: f64,
        reel: Option<Reel>,
        reuse: bool,
        mut levels: impl FnMut(&[f64], &mut [f64], &mut [f64]) -> Levels,
    ) -> Result<usize, NewtonError> {
        let mut last = (0usize, f64::INFINITY, f64::NAN);
        let mut refresh = !reuse;
        let mut prev_update = f64::INFINITY;
        // A Newton still contracting fast at the limit is let finish (up to twice the limit):
        // after a hard start with a damped line search, it may need only one or two more.
        let mut limit = if self.careful { CAREFUL_ITERATIONS * self.max_iter } else { self.max_iter };
        let mut it = 0;
        while it < limit {
            it += 1;
            self.iterations += 1;
            let lv = levels(y, &mut self.y_mid, &mut self.ydot_mid);
            let factor = refresh || self.factored != Some(lv);
            let jac = if factor { Some(&mut self.jac) } else { None };
            let at = EvalPoint { y_new: y, y_mid: &self.y_mid, ydot_mid: &self.ydot_mid, top, levels: lv, time, reel };
            self.disc.assemble(self.model, &at, &mut self.res, jac);
            if let Some(r) = self.res.iter().position(|v| !v.is_finite()) {
                self.factored = None;
                return Err(NewtonError::NonFinite { node: self.disc.row_node(r) });
            }
            let res_max = self.res.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if factor {
                self.factorizations += 1;
                self.factored = None;
                // Equilibrate the complete model (unknowns in reference units, rows to unit size):
                // its forces, moments and angles span many decades. The reduced path solves in
                // unknowns scaled the same way but needs no row scaling.
                if self.equilibrate {
                    self.jac.row_scales(&self.scale, &mut self.row_scale);
                    self.jac.scale(&self.row_scale, &self.scale);
                }
                if let Err(col) = self.jac.factorize(&mut self.piv) {
                    return Err(NewtonError::Singular { node: self.disc.col_node(col) });
                }
                self.factored = Some(lv);
                refresh = !reuse;
            }
            let mut merit0 = 0.0;
            for (v, r) in self.res.iter_mut().zip(&self.row_scale) {
                *v = -*v * r;
                merit0 += *v * *v;
            }
            self.jac.solve_in_place(&self.piv, &mut self.res);
            if self.equilibrate {
                // The equilibrated solve works in scaled unknowns: dy = scale * dz.
                self.res.iter_mut().zip(&self.scale).for_each(|(d, s)| *d *= s);
            }
            let mut worst = (0usize, 0.0f64);
            for (j, dj) in self.res.iter().enumerate() {
                let e = (dj / self.scale[j]).abs();
                // A NaN update counts as the worst.
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                if !(e <= worst.1) {
                    worst = (j, e);
                }
            }
            if !worst.1.is_finite() {
                self.factored = None;
                return Err(NewtonError::NonFinite { node: self.disc.col_node(worst.0) });
            }
            // A large step is damped until the (row-scaled) residual decreases: buckling and
            // snap loads make the full step overshoot.
            let mut lambda = 1.0;
            if worst.1 > LINE_SEARCH_ABOVE || (self.careful && worst.1 > self.tol) {
                self.y_trial.copy_from_slice(y);
                for _ in 0..MAX_BACKTRACKS {
                    for j in 0..y.len() {
                        y[j] = self.y_trial[j] + lambda * self.res[j];
                    }
                    let lv = levels(y, &mut self.y_mid, &mut self.ydot_mid);
                    let at = EvalPoint {
                        y_new: y,
                        y_mid: &self.y_mid,
                        ydot_mid: &self.ydot_mid,
                        top,
                        levels: lv,
                        time,
                        reel,
                    };
                    self.disc.assemble(self.model, &at, &mut self.res_trial, None);
                    let merit: f64 = self.res_trial.iter().zip(&self.row_scale).map(|(v, r)| (v * r) * (v * r)).sum();
                    if merit.is_finite() && merit < (1.0 - 1e-4 * lambda) * merit0 {
                        break;
                    }
                    lambda *= 0.5;
                }
                worst.1 *= lambda;
            } else {
                for (yj, dj) in y.iter_mut().zip(self.res.iter()) {
                    *yj += dj;
                }
            }
            last = (self.disc.col_node(worst.0), worst.1, res_max);

            if worst.1 <= self.tol && lambda == 1.0 {
                return Ok(it);
            }
            // Round-off floor: a fresh exact Jacobian no longer halves an already tiny update.
            if factor && it >= 2 && worst.1 <= 1e3 * self.tol && worst.1 > 0.5 * prev_update {
                return Ok(it);
            }
            // A reused Jacobian that contracts slowly is refreshed at the current iterate.
            if !factor && (worst.1 > 0.6 * prev_update || it >= 6) {
                refresh = true;
            }
            if it == limit && limit == self.max_iter && lambda == 1.0 && worst.1 < 1e-2 && worst.1 < 0.1 * prev_update {
                limit = 2 * self.max_iter;
            }
            prev_update = worst.1;
        }
        self.factored = None;
        Err(NewtonError::NoConvergence { node: last.0, update: last.1, residual: last.2 })
    }

    /// Solves the steady residual (`Ydot = 0`) from the guess in `y`.
    pub fn solve_steady(&mut self, y: &mut [f64], top: Boundary) -> Result<usize, NewtonError> {
        self.factored = None;
        self.newton(y, top, top.time, top.reel.map(|r| r.end), false, |y, ym, yd| {
            ym.copy_from_slice(y);
            yd.iter_mut().for_each(|v| *v = 0.0);
            Levels { cy: 1.0, cd: 0.0 }
        })
    }

    /// One step of length `dt` from `(y_n, ydot_n)`; writes `(y, ydot)` at `n + 1`.
    /// `top` holds the tow point's velocity and height at `t_{n+1}`, and that time.
    pub fn step(
        &mut self,
        y_n: &[f64],
        ydot_n: &[f64],
        dt: f64,
        top: Boundary,
        y: &mut [f64],
        ydot: &mut [f64],
    ) -> Result<usize, NewtonError> {
        let GenAlpha { alpha_m, alpha_f, gamma } = self.ga;
        for ((yj, a), b) in y.iter_mut().zip(y_n).zip(ydot_n) {
            *yj = a + dt * b;
        }
        let c1 = 1.0 / (gamma * dt);
        let c2 = (1.0 - gamma) / gamma;
        let reuse = self.reuse_jacobian && !self.careful;
        // The loads act at n + alpha_f, where the scheme's states are.
        let time = top.time - (1.0 - alpha_f) * dt;
        let reel = top.reel.map(|r| r.at(alpha_f));
        let iters = self.newton(y, top, time, reel, reuse, |y, ym, yd| {
            for j in 0..y.len() {
                let ydot_new = (y[j] - y_n[j]) * c1 - c2 * ydot_n[j];
                ym[j] = y_n[j] + alpha_f * (y[j] - y_n[j]);
                yd[j] = ydot_n[j] + alpha_m * (ydot_new - ydot_n[j]);
            }
            Levels { cy: alpha_f, cd: alpha_m * c1 }
        })?;
        for j in 0..y.len() {
            ydot[j] = (y[j] - y_n[j]) * c1 - c2 * ydot_n[j];
        }
        Ok(iters)
    }
}
