//! The simulation loop: owns time, step cutting, slack detection, records and observers.

use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use super::stepper::{NewtonError, Stepper};
use super::{steady, Failure, SimSettings};
use crate::disc::{AnyDisc, Boundary, Grid};
use crate::model::{CableModel, TailModel};
use crate::motion::TowMotion;

/// One row of the time series, at the end of a nominal step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// Time, s.
    pub t: f64,
    /// Tow point position (x east, y north, z up), m.
    pub tow: [f64; 3],
    /// Tail position, m.
    pub tail: [f64; 3],
    /// Tail depth (positive down), m.
    pub tail_depth: f64,
    /// Tension at the tow point, N.
    pub tow_tension: f64,
    /// Least tension over the nodes, N.
    pub min_tension: f64,
    /// Node of the least tension.
    pub min_tension_node: usize,
    /// Greatest tension over the nodes, N.
    pub max_tension: f64,
    /// Largest bending moment `|(M1, M2)|` over the cells, N m (0 without bending).
    pub max_bending_moment: f64,
    /// Largest curvature `|(kappa1, kappa2)|` over the cells, 1/m (0 without bending).
    pub max_curvature: f64,
    /// Largest twist `|kappa3|` over the cells, rad/m (0 without torsion).
    pub max_twist: f64,
    /// Newton iterations spent on this step (all sub-steps).
    pub newton_iterations: usize,
    /// Length of the step that ended here, s (0 at the start).
    pub time_step_s: f64,
}

/// The cable's shape at one output time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Shape {
    /// Time, s.
    pub t: f64,
    /// Unstretched arc length of each node, m.
    pub s: Vec<f64>,
    /// Node positions (x, y, z up), m.
    pub r: Vec<[f64; 3]>,
    /// Node tensions, N.
    pub tension: Vec<f64>,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Reached the end time.
    Completed,
    /// Stopped early; see the failure.
    Failed,
    /// Stopped at the end of a step because an observer asked (an interrupt).
    Interrupted,
}

impl Status {
    /// As written in summary.json.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
        }
    }
}

/// Extremes of a run's time series, kept as it runs (so they survive without the history).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Extremes {
    /// `[min, max]` tail depth, m.
    pub tail_depth_m: [f64; 2],
    /// `[min, max]` tow-point tension, N.
    pub tow_tension_n: [f64; 2],
    /// `[min, max]` tension anywhere on the cable, N.
    pub tension_n: [f64; 2],
    /// Largest bending moment anywhere, any time, N m.
    pub max_bending_moment_n_m: f64,
    /// Largest curvature, 1/m.
    pub max_curvature_1_m: f64,
    /// Largest twist, rad/m.
    pub max_twist_rad_m: f64,
}

impl Default for Extremes {
    fn default() -> Self {
        Self {
            tail_depth_m: [f64::INFINITY, f64::NEG_INFINITY],
            tow_tension_n: [f64::INFINITY, f64::NEG_INFINITY],
            tension_n: [f64::INFINITY, f64::NEG_INFINITY],
            max_bending_moment_n_m: 0.0,
            max_curvature_1_m: 0.0,
            max_twist_rad_m: 0.0,
        }
    }
}

impl Extremes {
    /// Takes one record in.
    pub fn add(&mut self, r: &StepRecord) {
        self.tail_depth_m = [self.tail_depth_m[0].min(r.tail_depth), self.tail_depth_m[1].max(r.tail_depth)];
        self.tow_tension_n = [self.tow_tension_n[0].min(r.tow_tension), self.tow_tension_n[1].max(r.tow_tension)];
        self.tension_n = [self.tension_n[0].min(r.min_tension), self.tension_n[1].max(r.max_tension)];
        self.max_bending_moment_n_m = self.max_bending_moment_n_m.max(r.max_bending_moment);
        self.max_curvature_1_m = self.max_curvature_1_m.max(r.max_curvature);
        self.max_twist_rad_m = self.max_twist_rad_m.max(r.max_twist);
    }
}

/// Everything a run computed, kept even when it fails.
#[derive(Clone, Debug, Serialize)]
pub struct SimResult {
    /// Completed or failed.
    pub status: Status,
    /// Where and why it failed.
    pub failure: Option<Failure>,
    /// Time series, one row per nominal step, from t = 0 (only the first and the last without
    /// `keep_history`).
    pub records: Vec<StepRecord>,
    /// Shapes at output times (only the first and the last without `keep_history`).
    pub shapes: Vec<Shape>,
    /// Extremes over every step.
    pub extremes: Extremes,
    /// Accepted steps (sub-steps included).
    pub steps: usize,
    /// Newton iterations in all.
    pub newton_iterations: usize,
    /// Step halvings.
    pub step_cuts: usize,
    /// Adaptive steps refused for their error estimate (and taken again shorter).
    pub rejected_steps: usize,
    /// Shortest accepted step, s.
    pub least_step_s: f64,
    /// Longest accepted step, s.
    pub largest_step_s: f64,
    /// LU factorisations of the Newton matrix.
    pub factorizations: usize,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// Nodes of the grid.
    pub nodes: usize,
    /// Last state reached (unknowns in node order).
    #[serde(skip)]
    pub final_state: Vec<f64>,
}

impl SimResult {
    /// The largest distance between the nodes of this run and of `other` (a run of the same
    /// grid) at the output times both saved, m: a run's error against a finer one.
    pub fn position_gap(&self, other: &SimResult) -> f64 {
        let mut worst = 0.0f64;
        for a in &self.shapes {
            if let Some(b) = other.shapes.iter().find(|b| (b.t - a.t).abs() < 1e-6) {
                for (p, q) in a.r.iter().zip(&b.r) {
                    worst = worst.max(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
                }
            }
        }
        worst
    }
}

/// The state at the end of a step, for observers that need more than the record.
#[derive(Clone, Copy, Debug)]
pub struct StateView<'a> {
    /// The discretisation (layout of `y`).
    pub disc: &'a AnyDisc,
    /// Unknowns in node order.
    pub y: &'a [f64],
    /// Their rates, as the time scheme carries them (zero at the steady start).
    pub ydot: &'a [f64],
    /// Node positions, m.
    pub positions: &'a [Vector3<f64>],
}

/// Hooks into a run: the CLI's progress bar, a test's recorder.
pub trait Observer {
    /// Before the first step.
    fn on_init(&mut self, _duration: f64) {}
    /// After each nominal step, with the state reached.
    fn on_step(&mut self, _record: &StepRecord, _state: &StateView<'_>) {}
    /// At each output time (the first and the last included), with the shape.
    fn on_shape(&mut self, _shape: &Shape) {}
    /// Asked after each step: `true` stops the run there, as interrupted.
    fn should_stop(&self) -> bool {
        false
    }
    /// After the run.
    fn on_final(&mut self, _result: &SimResult) {}
}

fn record(
    model: &CableModel,
    disc: &AnyDisc,
    y: &[f64],
    t: f64,
    top: Vector3<f64>,
    iters: usize,
) -> (StepRecord, Vec<Vector3<f64>>) {
    let r = disc.positions(model, y, top);
    let nn = disc.grid().nodes();
    let (mut tmin, mut jmin, mut tmax) = (f64::INFINITY, 0, f64::NEG_INFINITY);
    for j in 0..nn {
        let tj = disc.tension(y, j);
        if j == nn - 1 && model.tail == TailModel::Free {
            continue;
        }
        if tj < tmin {
            tmin = tj;
            jmin = j;
        }
        tmax = tmax.max(tj);
    }
    let tail = r[nn - 1];
    let (mut mmax, mut kmax, mut tw) = (0.0f64, 0.0f64, 0.0f64);
    if let AnyDisc::Full(d) = disc {
        for i in 0..d.grid.cells() {
            let m = d.cell_moment(y, i);
            let k = d.cell_curvature(model, y, i);
            mmax = mmax.max(m[0].hypot(m[1]));
            kmax = kmax.max(k[0].hypot(k[1]));
            tw = tw.max(k[2].abs());
        }
    }
    let rec = StepRecord {
        t,
        tow: [top.x, top.y, top.z],
        tail: [tail.x, tail.y, tail.z],
        tail_depth: -tail.z,
        tow_tension: disc.tension(y, 0),
        min_tension: tmin,
        min_tension_node: jmin,
        max_tension: tmax,
        max_bending_moment: mmax,
        max_curvature: kmax,
        max_twist: tw,
        newton_iterations: iters,
        time_step_s: 0.0,
    };
    (rec, r)
}

fn shape(disc: &AnyDisc, y: &[f64], t: f64, r: &[Vector3<f64>]) -> Shape {
    Shape {
        t,
        s: disc.grid().s.clone(),
        r: r.iter().map(|p| [p.x, p.y, p.z]).collect(),
        tension: (0..disc.grid().nodes()).map(|j| disc.tension(y, j)).collect(),
    }
}

/// The tow point's position and velocity at `t`.
fn tow_point(motion: &dyn TowMotion, model: &CableModel, t: f64) -> (Vector3<f64>, Vector3<f64>) {
    let s = motion.state(t);
    (Vector3::new(s.x, s.y, s.heave - model.tow_depth), Vector3::new(s.vx, s.vy, s.vz))
}

fn describe(e: &NewtonError, t: f64, min_tension: f64, t_ref: f64, full: bool) -> Failure {
    let hint = if full && min_tension < 0.0 {
        // Every grid of the crash stops measured runs through; a failure in compression is new.
        format!(" The cable was in compression ({min_tension:.1} N): a smaller time step or more segments may carry it through.")
    } else if full {
        format!(" The least tension was {min_tension:.1} N. A smaller time step, more segments or a smaller rho_infinity may carry it through.")
    } else if min_tension < 0.02 * t_ref {
        format!(" The tension fell to {min_tension:.1} N: a slack cable makes the tension-and-drag model ill-posed; this scene needs bending.")
    } else {
        String::new()
    };
    match *e {
        NewtonError::NoConvergence { node, update, residual } => Failure {
            time_s: t,
            node,
            residual,
            reason: format!(
                "Newton did not converge after the step was cut to its limit (scaled update {update:.2e}).{hint}"
            ),
        },
        NewtonError::Singular { node } => {
            Failure { time_s: t, node, residual: f64::NAN, reason: format!("singular Newton matrix.{hint}") }
        }
        NewtonError::NonFinite { node } => {
            Failure { time_s: t, node, residual: f64::NAN, reason: format!("non-finite value in the solve.{hint}") }
        }
    }
}

fn empty_result(nodes: usize) -> SimResult {
    SimResult {
        status: Status::Failed,
        failure: None,
        records: Vec::new(),
        shapes: Vec::new(),
        extremes: Extremes::default(),
        steps: 0,
        newton_iterations: 0,
        step_cuts: 0,
        rejected_steps: 0,
        least_step_s: 0.0,
        largest_step_s: 0.0,
        factorizations: 0,
        wall_time_s: 0.0,
        nodes,
        final_state: Vec::new(),
    }
}

/// The error rate (in tolerances) above which a step is refused, where shortening helps.
const REFUSE_RATE: f64 = 4.0;

/// The error rate a new step aims at: below 1, so that a step grown to it is rarely refused.
const AIM: f64 = 0.7;

/// Growth below this factor is not worth a changed step (a factorisation, and some of
/// generalized-alpha's accuracy at the change).
const LEAST_GROWTH: f64 = 1.25;

/// Node positions and tensions, as the error control measures a state.
type Measured = (Vec<Vector3<f64>>, Vec<f64>);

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
struct ErrorControl {
    position_tol: f64,
    tension_tol: f64,
    min_step: f64,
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
    fn new(a: &crate::settings::AdaptiveSettings, model: &CableModel, speed: f64, duration: f64) -> Self {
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
    fn target(&self, t: f64, proposed: f64, stop: f64) -> f64 {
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
    fn measure(disc: &AnyDisc, model: &CableModel, y: &[f64], top: Vector3<f64>) -> Measured {
        let r = disc.positions(model, y, top);
        let tension = (0..r.len()).map(|j| disc.tension(y, j)).collect();
        (r, tension)
    }

    /// Records an accepted state at `t`.
    fn accept(&mut self, t: f64, measured: Measured) {
        if self.history.len() == 3 {
            self.history.pop_front();
        }
        self.history.push_back((t, measured.0, measured.1));
    }

    /// Estimates the signed local errors (in tolerances) of a step of length `h` to `t` with
    /// these positions and tensions into `self.delta`; `false` while the history is too short.
    fn estimate(&mut self, t: f64, h: f64, measured: &Measured) -> bool {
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
    fn decide(&mut self, h: f64) -> Option<f64> {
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
    fn refused_factor(&self) -> f64 {
        self.shortened_from.map(|(_, f, _)| f).unwrap_or(0.5)
    }
}

/// The steady straight tow at the tow point's t = 0 velocity, as a run with one record and one
/// shape (what `towcable steady` writes).
pub fn steady_tow(model: &CableModel, motion: &dyn TowMotion, settings: &SimSettings, segments: usize) -> SimResult {
    let start = Instant::now();
    let disc = AnyDisc::new(model, Grid::new(model, segments));
    let mut result = empty_result(disc.grid().nodes());
    let mut stepper =
        Stepper::new(model, disc, settings.rho_infinity, settings.newton_tolerance, settings.max_newton_iterations);
    let (top, vel) = tow_point(motion, model, 0.0);
    match steady(&mut stepper, vel) {
        Ok(y) => {
            let (rec, r) = record(model, &stepper.disc, &y, 0.0, top, 0);
            result.shapes.push(shape(&stepper.disc, &y, 0.0, &r));
            result.extremes.add(&rec);
            result.records.push(rec);
            result.status = Status::Completed;
            result.final_state = y;
        }
        Err(e) => result.failure = Some(Failure { time_s: 0.0, node: e.node, residual: e.residual, reason: e.reason }),
    }
    result.factorizations = stepper.factorizations;
    result.newton_iterations = stepper.iterations;
    result.wall_time_s = start.elapsed().as_secs_f64();
    result
}

/// Runs a scene's simulation from its steady tow at t = 0.
pub fn simulate(
    model: &CableModel,
    motion: &dyn TowMotion,
    settings: &SimSettings,
    segments: usize,
    observers: &mut [&mut dyn Observer],
) -> SimResult {
    let start = Instant::now();
    let disc = AnyDisc::new(model, Grid::new(model, segments));
    let nodes = disc.grid().nodes();
    let mut stepper =
        Stepper::new(model, disc, settings.rho_infinity, settings.newton_tolerance, settings.max_newton_iterations);
    let mut result = empty_result(nodes);
    for o in observers.iter_mut() {
        o.on_init(settings.duration);
    }
    let (top0, vel0) = tow_point(motion, model, 0.0);
    let mut y = match steady(&mut stepper, vel0) {
        Ok(y) => y,
        Err(e) => {
            result.failure = Some(Failure {
                time_s: 0.0,
                node: e.node,
                residual: e.residual,
                reason: format!("initial steady tow: {}", e.reason),
            });
            result.wall_time_s = start.elapsed().as_secs_f64();
            for o in observers.iter_mut() {
                o.on_final(&result);
            }
            return result;
        }
    };
    let disc = stepper.disc.clone();
    let (rec, r) = record(model, &disc, &y, 0.0, top0, 0);
    let t_ref = rec.max_tension.max(1.0);
    let m_ref = disc.moment_scale(&y);
    stepper.set_scales(vel0.norm().max(motion.state(settings.duration).speed).max(1.0), t_ref, m_ref);
    let first_shape = shape(&disc, &y, 0.0, &r);
    // The steady start's rates.
    let mut ydot = vec![0.0; y.len()];
    result.extremes.add(&rec);
    result.records.push(rec);
    for o in observers.iter_mut() {
        o.on_step(&rec, &StateView { disc: &disc, y: &y, ydot: &ydot, positions: &r });
        o.on_shape(&first_shape);
    }
    result.shapes.push(first_shape);
    let keep = settings.keep_history;
    let mut interrupted = false;
    let n = disc.n();
    let mut y_new = vec![0.0; n];
    let mut ydot_new = vec![0.0; n];
    let mut t = 0.0;
    let dt = settings.time_step;
    let n_steps = (settings.duration / dt - 1e-9).ceil().max(0.0) as usize;
    // The next output time, counted from the interval (a sum of tiny intervals would never reach
    // the run's time).
    let mut outputs_done = 1.0f64;
    let mut next_output = settings.output_interval;
    let mut h = dt;
    let mut min_tension = rec.min_tension;
    // Adaptive steps: the controller (with its history) and its proposed next step.
    let mut adaptive = settings.adaptive.as_ref().map(|a| {
        let mut c = ErrorControl::new(a, model, vel0.norm(), settings.duration);
        c.accept(0.0, ErrorControl::measure(&disc, model, &y, top0));
        c
    });
    let mut proposed = dt;
    // The last accepted step's length and the rates it started from.
    let mut last_step: Option<(f64, Vec<f64>)> = None;
    let mut ydot_shifted = vec![0.0; y.len()];
    let breakpoints = motion.breakpoints();
    let (mut least_step, mut largest_step) = (f64::INFINITY, 0.0f64);
    let mut k = 0;
    'steps: loop {
        let t_target = match &adaptive {
            None if k < n_steps => ((k + 1) as f64 * dt).min(settings.duration),
            None => break,
            Some(_) if t >= settings.duration - 1e-9 * dt => break,
            Some(c) => {
                let k_break = breakpoints.partition_point(|b| *b <= t + 1e-9 * dt);
                let next_break = breakpoints.get(k_break).copied().unwrap_or(f64::INFINITY);
                c.target(t, proposed, next_output.min(settings.duration).min(next_break))
            }
        };
        k += 1;
        let t_start = t;
        // A step cut for Newton's sake grows back to the error control's proposal.
        let planned = proposed;
        if adaptive.is_some() {
            // The target, not the proposal, sets the step: it lands on the next stop.
            h = t_target - t;
        }
        let mut t_target = t_target;
        let mut iters = 0;
        let mut cuts = 0;
        while t < t_target - 1e-12 * dt {
            h = h.min(t_target - t);
            let (pos, vel) = tow_point(motion, model, t + h);
            let clamp = Boundary::clamped_tangent(model, motion.state(t + h).heading_deg);
            let top = Boundary { velocity: vel, z: pos.z, frame_ref: disc.top_frame(&y), clamp, tail_torque: 0.0 };
            stepper.careful = cuts > 0;
            let last = last_step.as_ref().map(|(h_last, before)| (*h_last, before.as_slice()));
            let rates = stepper.ga.start_rates(&ydot, last, h, &mut ydot_shifted);
            match stepper.step(&y, rates, h, top, &mut y_new, &mut ydot_new) {
                Ok(it) => {
                    iters += it;
                    if let Some(c) = adaptive.as_mut() {
                        let measured = ErrorControl::measure(&disc, model, &y_new, pos);
                        let judged = c.estimate(t + h, h, &measured).then(|| c.decide(h));
                        match judged {
                            Some(None) => {
                                // Refused: the state stays at t; try again shorter.
                                result.rejected_steps += 1;
                                h = (c.refused_factor() * h).max(c.min_step);
                                t_target = t + h;
                                continue;
                            }
                            Some(Some(next)) => {
                                proposed = if cuts > 0 { next.max((2.0 * h).min(planned)) } else { next }
                            }
                            // No estimate yet (the first two steps): the step stays.
                            None => proposed = if cuts > 0 { (2.0 * h).min(planned) } else { h },
                        }
                        c.accept(t + h, measured);
                        t_target = t + h;
                    }
                    // The step taken, and the rates it started from, for the next one's shift.
                    let before = last_step.get_or_insert_with(|| (h, Vec::new()));
                    before.0 = h;
                    before.1.clear();
                    before.1.extend_from_slice(rates);
                    // Land exactly on the target: a sum of steps drifts by round-off, and the
                    // sliver of a step it would leave makes the rates (y - y_n) / h blow up.
                    t = if t_target - (t + h) <= 1e-6 * dt { t_target } else { t + h };
                    std::mem::swap(&mut y, &mut y_new);
                    std::mem::swap(&mut ydot, &mut ydot_new);
                    result.steps += 1;
                    least_step = least_step.min(h);
                    largest_step = largest_step.max(h);
                    h = if adaptive.is_some() { proposed } else { (2.0 * h).min(dt) };
                    // Slack: the reduced model loses its transverse stiffness.
                    let (mut tmin, mut jmin) = (f64::INFINITY, 0);
                    for j in 0..nodes {
                        if j == nodes - 1 && model.tail == TailModel::Free {
                            continue;
                        }
                        let tj = disc.tension(&y, j);
                        if tj < tmin {
                            tmin = tj;
                            jmin = j;
                        }
                    }
                    min_tension = tmin;
                    if tmin <= settings.slack_tension && !model.is_full() {
                        result.failure = Some(Failure {
                            time_s: t,
                            node: jmin,
                            residual: f64::NAN,
                            reason: format!("the cable went slack (tension {tmin:.1} N at node {jmin}); the tension-and-drag model is ill-posed without tension, and this scene needs bending"),
                        });
                        result.newton_iterations += iters;
                        break 'steps;
                    }
                }
                Err(e) => {
                    cuts += 1;
                    result.step_cuts += 1;
                    if cuts > settings.max_step_cuts {
                        result.failure = Some(describe(&e, t + h, min_tension, t_ref, model.is_full()));
                        result.newton_iterations += iters;
                        break 'steps;
                    }
                    h *= 0.5;
                    if adaptive.is_some() {
                        t_target = t + h;
                    }
                }
            }
        }
        result.newton_iterations += iters;
        let (top, _) = tow_point(motion, model, t);
        let (mut rec, r) = record(model, &disc, &y, t, top, iters);
        rec.time_step_s = t - t_start;
        result.extremes.add(&rec);
        for o in observers.iter_mut() {
            o.on_step(&rec, &StateView { disc: &disc, y: &y, ydot: &ydot, positions: &r });
        }
        let stop = observers.iter().any(|o| o.should_stop());
        let last = t >= settings.duration - 1e-12 * dt;
        if t >= next_output - 1e-9 * dt || last || stop {
            let sh = shape(&disc, &y, t, &r);
            for o in observers.iter_mut() {
                o.on_shape(&sh);
            }
            if keep || last || stop {
                result.shapes.push(sh);
            }
            outputs_done = outputs_done.max((t / settings.output_interval + 1e-9).floor() + 1.0);
            next_output = outputs_done * settings.output_interval;
        }
        // Without the history, the first and the latest record stand in for the run so far.
        if !keep && result.records.len() > 1 {
            result.records.pop();
        }
        result.records.push(rec);
        if stop {
            interrupted = true;
            break;
        }
    }
    if result.failure.is_some() {
        // Keep the last state reached, including a slack one, for the record.
        let (top, _) = tow_point(motion, model, t);
        let (rec, r) = record(model, &disc, &y, t, top, 0);
        result.extremes.add(&rec);
        if result.records.last().map(|l| l.t) != Some(t) {
            if !keep && result.records.len() > 1 {
                result.records.pop();
            }
            result.records.push(rec);
            for o in observers.iter_mut() {
                o.on_step(&rec, &StateView { disc: &disc, y: &y, ydot: &ydot, positions: &r });
            }
        }
        let sh = shape(&disc, &y, t, &r);
        for o in observers.iter_mut() {
            o.on_shape(&sh);
        }
        result.shapes.push(sh);
    } else if interrupted {
        result.status = Status::Interrupted;
    } else {
        result.status = Status::Completed;
    }
    result.factorizations = stepper.factorizations;
    if result.steps > 0 {
        result.least_step_s = least_step;
        result.largest_step_s = largest_step;
    }
    result.final_state = y;
    result.wall_time_s = start.elapsed().as_secs_f64();
    for o in observers.iter_mut() {
        o.on_final(&result);
    }
    result
}
