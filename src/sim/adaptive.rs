//! Error control for adaptive time steps: the local error estimated from the accepted states,
//! carried over the cable's settling time, and the next step it allows.

use nalgebra::Vector3;

use crate::disc::AnyDisc;
use crate::model::CableModel;

/// The error rate (in tolerances) above which a step is refused, where shortening helps.
const REFUSE_RATE: f64 = 4.0;

/// The error rate a new step aims at: below 1, so that a step grown to it is rarely refused.
const AIM: f64 = 0.7;

/// Growth below this factor is not worth a changed step (a factorisation, and some of
/// generalized-alpha's accuracy at the change).
const LEAST_GROWTH: f64 = 1.25;

/// Node positions and tensions, as the error control measures a state.
pub(super) type Measured = (Vec<Vector3<f64>>, Vec<f64>);

/// Error control for adaptive steps (see [`crate::settings::AdaptiveSettings`]).
///
/// **The estimate.** Each converged step's node positions and tensions are compared with their
/// quadratic extrapolation from the last three accepted states: the difference is
/// `y''' / 6 (t - t_(n-2)) (t - t_(n-1)) (t - t_n)`, from which the step's own local error (the
/// trapezoidal family's `h^3 y''' / 12`) follows, a signed vector per node. The state's rates
/// are not used: generalized-alpha's rates are its own, shifted within the step when
/// `rho_infinity < 1`. The first two steps, with no history yet, are `time_step_s`.
///
/// **The error carried.** A towed cable forgets a disturbance over its settling time `tau`
/// (cable length over tow speed). Each node carries the sum of its accepted local errors,
/// decaying over `tau`; a step that would carry more than the tolerance is refused. The sum is
/// signed: the errors of a steady forcing (a turn) add up, those of a transient (a kink of the
/// tow point's acceleration running down the cable, axial ringing after a snap) change sign
/// and do not, so they do not force the step down.
///
/// **The step.** The error rate is the part of a step's local error along the error already
/// carried, per unit time, over `tau` (`lte tau / h`, in tolerances): what the run would carry
/// if it kept on so. The next step aims the rate (or the carried error, if larger) at [`AIM`]:
/// it grows as `tol^(1/2)`. Where shortening a step did not cut its rate as a smooth error's
/// would, the step goes back to its length before and holds until the rate falls below 1. A
/// step held only by the error carried, whose own rate is far below what is left, doubles.
pub(super) struct ErrorControl {
    position_tol: f64,
    tension_tol: f64,
    pub min_step: f64,
    max_step: f64,
    tau: f64,
    /// The last accepted states, oldest first: time, node positions, node tensions.
    history: std::collections::VecDeque<(f64, Vec<Vector3<f64>>, Vec<f64>)>,
    /// The last estimate's signed local errors per node, in tolerances.
    delta: Measured,
    /// The errors carried per node, in tolerances.
    carried: Measured,
    /// The rate, factor and step before the last shortening, until the step after it is judged.
    shortened_from: Option<(f64, f64, f64)>,
    /// Shortening did not cut the rate as a smooth error's would: hold the step.
    stubborn: bool,
}

impl ErrorControl {
    pub(super) fn new(a: &crate::settings::AdaptiveSettings, model: &CableModel, speed: f64, duration: f64) -> Self {
        let tau = (model.length() / speed.max(1.0)).min(duration.max(1.0));
        Self {
            position_tol: a.position_tol,
            tension_tol: a.tension_tol,
            min_step: a.min_step,
            max_step: a.max_step,
            tau,
            history: Default::default(),
            delta: Default::default(),
            carried: Default::default(),
            shortened_from: None,
            stubborn: false,
        }
    }

    /// The end of the next step from `t`: the proposed step within its bounds, shortened to
    /// divide the time to `stop` (the next output time or breakpoint of the motion) into equal
    /// steps, so the steps land on it and stay equal from one output interval to the next (a
    /// changed step costs a factorisation).
    pub(super) fn target(&self, t: f64, proposed: f64, stop: f64) -> f64 {
        let h = proposed.clamp(self.min_step, self.max_step);
        let remaining = stop - t;
        // A hair over a whole number of steps (round-off) is that number, not one more sliver.
        let n = (remaining / h - 1e-6).ceil().max(1.0);
        if n <= 1.0 {
            stop
        } else {
            t + remaining / n
        }
    }

    /// What the estimate needs of a state: its node positions and tensions.
    pub(super) fn measure(
        disc: &AnyDisc,
        model: &CableModel,
        y: &[f64],
        top: Vector3<f64>,
        reel: Option<crate::disc::Reel>,
    ) -> Measured {
        let r = disc.positions_reeled(model, y, top, reel);
        let tension = (0..r.len()).map(|j| disc.tension(y, j)).collect();
        (r, tension)
    }

    /// Records an accepted state at `t`.
    pub(super) fn accept(&mut self, t: f64, measured: Measured) {
        if self.history.len() == 3 {
            self.history.pop_front();
        }
        self.history.push_back((t, measured.0, measured.1));
    }

    /// Estimates the signed local errors (in tolerances) of a step of length `h` to `t` with
    /// these positions and tensions into `self.delta`; `false` while the history is too short.
    pub(super) fn estimate(&mut self, t: f64, h: f64, measured: &Measured) -> bool {
        if self.history.len() < 3 {
            return false;
        }
        let [(t0, r0, f0), (t1, r1, f1), (t2, r2, f2)] = [&self.history[0], &self.history[1], &self.history[2]];
        // Lagrange weights of the quadratic through the three at t.
        let w0 = (t - t1) * (t - t2) / ((t0 - t1) * (t0 - t2));
        let w1 = (t - t0) * (t - t2) / ((t1 - t0) * (t1 - t2));
        let w2 = (t - t0) * (t - t1) / ((t2 - t0) * (t2 - t1));
        // The local error over the extrapolation's: (h^3 / 12) / (prod / 6).
        let share = h * h * h / (2.0 * (t - t0) * (t - t1) * (t - t2));
        let (r, f) = measured;
        let (kp, kt) = (share / self.position_tol, share / self.tension_tol);
        self.delta.0.clear();
        self.delta.1.clear();
        for j in 0..r.len() {
            self.delta.0.push((r[j] - (r0[j] * w0 + r1[j] * w1 + r2[j] * w2)) * kp);
            // An infinite tolerance (tensions not controlled) makes the tension's error 0.
            self.delta.1.push((f[j] - (f0[j] * w0 + f1[j] * w1 + f2[j] * w2)) * kt);
        }
        true
    }

    /// Judges a converged step of length `h` with the estimate in `self.delta`: refuse it
    /// (`None`: take it again shorter, by [`ErrorControl::refused_factor`]) or accept it,
    /// carrying its errors, and propose the next step.
    pub(super) fn decide(&mut self, h: f64) -> Option<f64> {
        let n = self.delta.0.len();
        if self.carried.0.len() != n {
            self.carried = (vec![Vector3::zeros(); n], vec![0.0; n]);
        }
        let decay = (-h / self.tau).exp();
        // The error carried after this step, and the step's error along what is carried.
        let (mut carried, mut along) = (0.0f64, 0.0f64);
        for j in 0..n {
            let (a, d) = (self.carried.0[j] * decay, self.delta.0[j]);
            carried = carried.max((a + d).norm());
            let an = a.norm();
            if an > 0.0 {
                along = along.max(d.dot(&a) / an);
            }
            let (a, d) = (self.carried.1[j] * decay, self.delta.1[j]);
            carried = carried.max((a + d).abs());
            along = along.max(d * a.signum());
        }
        let rate = along * self.tau / h;
        // The first step after a shortening tells whether it helped: a smooth error's rate
        // falls as the step squared, so at least as the step.
        let mut undo = None;
        if let Some((before, f, h_before)) = self.shortened_from.take() {
            self.stubborn = rate > before * f;
            if self.stubborn {
                undo = Some(h_before);
            }
        }
        let bounded = h <= self.min_step * (1.0 + 1e-9);
        if !bounded && (carried > 1.0 || (rate > REFUSE_RATE && !self.stubborn)) {
            let f = (AIM / rate.max(carried)).sqrt().clamp(0.25, 0.5);
            self.shortened_from = Some((rate, f, h));
            return None;
        }
        for j in 0..n {
            self.carried.0[j] = self.carried.0[j] * decay + self.delta.0[j];
            self.carried.1[j] = self.carried.1[j] * decay + self.delta.1[j];
        }
        let mut f = (AIM / rate.max(carried).max(1e-12)).sqrt();
        // The error carried is spent: shorter steps do not take it back. A step that it alone
        // holds, whose own rate is under a sixteenth of the tolerance left, doubles. Otherwise a
        // run that carried much error out of a snap keeps its shortest step until that error
        // decays (the complete crash stop at 0.01 m: 200 s of 0.06 s steps, 3409 in all).
        let left = (1.0 - carried).max(0.05 * AIM);
        if f < LEAST_GROWTH && rate * 16.0 <= left {
            f = 2.0;
        }
        if rate > 1.0 {
            if self.stubborn || bounded {
                // Shortening bought nothing: back to the step before it, and hold.
                return Some(undo.unwrap_or(h).min(self.max_step));
            }
            let f = f.max(0.5);
            self.shortened_from = Some((rate, f, h));
            return Some((f * h).max(self.min_step));
        }
        self.stubborn = false;
        if f >= LEAST_GROWTH && self.history.len() == 3 {
            return Some((f.min(2.0) * h).min(self.max_step));
        }
        Some(h)
    }

    /// How far a refused step is shortened.
    pub(super) fn refused_factor(&self) -> f64 {
        self.shortened_from.map(|(_, f, _)| f).unwrap_or(0.5)
    }
}
