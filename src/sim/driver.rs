//! The simulation loop: owns time, step cutting, slack detection, records and observers.

use std::time::Instant;

use nalgebra::Vector3;

use super::adaptive::ErrorControl;
use super::result::{empty_result, Observer, Shape, SimResult, StateView, Status, StepRecord};
use super::stepper::{NewtonError, Stepper};
use super::{steady, Failure, SimSettings};
use crate::disc::{AnyDisc, Boundary, Grid, Reel, ReelStep};
use crate::model::{CableModel, TailModel};
use crate::motion::TowMotion;

fn record(
    model: &CableModel,
    disc: &AnyDisc,
    y: &[f64],
    t: f64,
    top: Vector3<f64>,
    reel: Option<Reel>,
    iters: usize,
) -> (StepRecord, Vec<Vector3<f64>>) {
    let r = disc.positions_reeled(model, y, top, reel);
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
        scope: reel.map(|r| r.scope),
    };
    (rec, r)
}

pub(crate) fn shape(disc: &AnyDisc, y: &[f64], t: f64, reel: Option<Reel>, r: &[Vector3<f64>]) -> Shape {
    Shape {
        t,
        s: disc.arcs(reel),
        r: r.iter().map(|p| [p.x, p.y, p.z]).collect(),
        tension: (0..disc.grid().nodes()).map(|j| disc.tension(y, j)).collect(),
    }
}

/// The winch over a step from `t0` to `t1`, if the motion has one.
fn reel_step(motion: &dyn TowMotion, t0: f64, t1: f64) -> Option<ReelStep> {
    Some(ReelStep { start: motion.reel(t0)?, end: motion.reel(t1)? })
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
            let reel = motion.reel(0.0);
            let (rec, r) = record(model, &stepper.disc, &y, 0.0, top, reel, 0);
            result.shapes.push(shape(&stepper.disc, &y, 0.0, reel, &r));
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
    let y = match steady(&mut stepper, vel0) {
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
    let (rec, r) = record(model, &disc, &y, 0.0, top0, motion.reel(0.0), 0);
    let t_ref = rec.max_tension.max(1.0);
    let m_ref = disc.moment_scale(&y);
    stepper.set_scales(vel0.norm().max(motion.state(settings.duration).speed).max(1.0), t_ref, m_ref);
    let first_shape = shape(&disc, &y, 0.0, motion.reel(0.0), &r);
    // The steady start's rates.
    let ydot = vec![0.0; y.len()];
    result.extremes.add(&rec);
    result.records.push(rec);
    for o in observers.iter_mut() {
        o.on_step(&rec, &StateView { disc: &disc, y: &y, ydot: &ydot, positions: &r, reel: motion.reel(0.0) });
        o.on_shape(&first_shape);
    }
    result.shapes.push(first_shape);
    let n = disc.n();
    let dt = settings.time_step;
    // Adaptive steps: the controller (with its history) and its proposed next step.
    let adaptive = settings.adaptive.as_ref().map(|a| {
        let mut c = ErrorControl::new(a, model, vel0.norm(), settings.duration);
        c.accept(0.0, ErrorControl::measure(&disc, model, &y, top0, motion.reel(0.0)));
        c
    });
    let mut run = Run {
        model,
        motion,
        settings,
        stepper,
        result,
        ydot_shifted: vec![0.0; y.len()],
        y,
        ydot,
        y_new: vec![0.0; n],
        ydot_new: vec![0.0; n],
        t: 0.0,
        h: dt,
        proposed: dt,
        min_tension: rec.min_tension,
        t_ref,
        adaptive,
        last_step: None,
        least_step: f64::INFINITY,
        largest_step: 0.0,
        disc,
    };
    let interrupted = run.steps(observers);
    run.finish(interrupted, observers, start)
}

/// A run under way: the simulator's state and its clock, the error control, and the result
/// so far.
struct Run<'a> {
    model: &'a CableModel,
    motion: &'a dyn TowMotion,
    settings: &'a SimSettings,
    stepper: Stepper<'a>,
    disc: AnyDisc,
    result: SimResult,
    y: Vec<f64>,
    ydot: Vec<f64>,
    y_new: Vec<f64>,
    ydot_new: Vec<f64>,
    ydot_shifted: Vec<f64>,
    t: f64,
    /// The step being tried.
    h: f64,
    /// The error control's proposed next step (the scene's step without it).
    proposed: f64,
    min_tension: f64,
    /// The steady start's largest tension, the scale of the failure's hints.
    t_ref: f64,
    adaptive: Option<ErrorControl>,
    /// The last accepted step's length and the rates it started from.
    last_step: Option<(f64, Vec<f64>)>,
    least_step: f64,
    largest_step: f64,
}

/// Why a nominal step ended the run: Newton failed past its cuts, or the cable went slack
/// (the failure is in the result).
struct Stopped;

impl Run<'_> {
    /// Every nominal step to the end (or a failure, or an observer's stop): whether it was
    /// interrupted.
    fn steps(&mut self, observers: &mut [&mut dyn Observer]) -> bool {
        let settings = self.settings;
        let dt = settings.time_step;
        let n_steps = (settings.duration / dt - 1e-9).ceil().max(0.0) as usize;
        // The next output time, counted from the interval (a sum of tiny intervals would never
        // reach the run's time).
        let mut outputs_done = 1.0f64;
        let mut next_output = settings.output_interval;
        let breakpoints = self.motion.breakpoints();
        let mut k = 0;
        loop {
            let t = self.t;
            let t_target = match &self.adaptive {
                None if k < n_steps => ((k + 1) as f64 * dt).min(settings.duration),
                None => return false,
                Some(_) if t >= settings.duration - 1e-9 * dt => return false,
                Some(c) => {
                    let k_break = breakpoints.partition_point(|b| *b <= t + 1e-9 * dt);
                    let next_break = breakpoints.get(k_break).copied().unwrap_or(f64::INFINITY);
                    c.target(t, self.proposed, next_output.min(settings.duration).min(next_break))
                }
            };
            k += 1;
            let t_start = t;
            let iters = match self.advance(t_target) {
                Ok(iters) => iters,
                Err(Stopped) => return false,
            };
            self.result.newton_iterations += iters;
            let (model, disc, t) = (self.model, &self.disc, self.t);
            let (top, _) = tow_point(self.motion, model, t);
            let reel = self.motion.reel(t);
            let (mut rec, r) = record(model, disc, &self.y, t, top, reel, iters);
            rec.time_step_s = t - t_start;
            self.result.extremes.add(&rec);
            for o in observers.iter_mut() {
                o.on_step(&rec, &StateView { disc, y: &self.y, ydot: &self.ydot, positions: &r, reel });
            }
            let stop = observers.iter().any(|o| o.should_stop());
            let last = t >= settings.duration - 1e-12 * dt;
            let keep = settings.keep_history;
            if t >= next_output - 1e-9 * dt || last || stop {
                let sh = shape(disc, &self.y, t, reel, &r);
                for o in observers.iter_mut() {
                    o.on_shape(&sh);
                }
                if keep || last || stop {
                    self.result.shapes.push(sh);
                }
                outputs_done = outputs_done.max((t / settings.output_interval + 1e-9).floor() + 1.0);
                next_output = outputs_done * settings.output_interval;
            }
            // Without the history, the first and the latest record stand in for the run so far.
            if !keep && self.result.records.len() > 1 {
                self.result.records.pop();
            }
            self.result.records.push(rec);
            if stop {
                return true;
            }
        }
    }

    /// Steps from `t` to `t_target`: Newton's failures cut the step, the error control refuses
    /// or accepts it (and moves the target to where it landed). The Newton iterations it took,
    /// or [`Stopped`] (the failure recorded, its iterations counted).
    fn advance(&mut self, t_target: f64) -> Result<usize, Stopped> {
        let (model, motion, settings) = (self.model, self.motion, self.settings);
        let dt = settings.time_step;
        let disc = &self.disc;
        let nodes = disc.grid().nodes();
        let result = &mut self.result;
        // A step cut for Newton's sake grows back to the error control's proposal.
        let planned = self.proposed;
        let mut h = self.h;
        let mut t = self.t;
        if self.adaptive.is_some() {
            // The target, not the proposal, sets the step: it lands on the next stop.
            h = t_target - t;
        }
        let mut t_target = t_target;
        let mut iters = 0;
        let mut cuts = 0;
        let mut outcome = Ok(());
        while t < t_target - 1e-12 * dt {
            h = h.min(t_target - t);
            let (pos, vel) = tow_point(motion, model, t + h);
            let clamp = Boundary::clamped_tangent(model, motion.state(t + h).heading_deg);
            let top = Boundary {
                velocity: vel,
                z: pos.z,
                frame_ref: disc.top_frame(&self.y),
                clamp,
                tail_torque: 0.0,
                time: t + h,
                reel: reel_step(motion, t, t + h),
            };
            self.stepper.careful = cuts > 0;
            let last = self.last_step.as_ref().map(|(h_last, before)| (*h_last, before.as_slice()));
            let rates = self.stepper.ga.start_rates(&self.ydot, last, h, &mut self.ydot_shifted);
            match self.stepper.step(&self.y, rates, h, top, &mut self.y_new, &mut self.ydot_new) {
                Ok(it) => {
                    iters += it;
                    if let Some(c) = self.adaptive.as_mut() {
                        let measured = ErrorControl::measure(disc, model, &self.y_new, pos, motion.reel(t + h));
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
                                self.proposed = if cuts > 0 { next.max((2.0 * h).min(planned)) } else { next }
                            }
                            // No estimate yet (the first two steps): the step stays.
                            None => self.proposed = if cuts > 0 { (2.0 * h).min(planned) } else { h },
                        }
                        c.accept(t + h, measured);
                        t_target = t + h;
                    }
                    // The step taken, and the rates it started from, for the next one's shift.
                    let before = self.last_step.get_or_insert_with(|| (h, Vec::new()));
                    before.0 = h;
                    before.1.clear();
                    before.1.extend_from_slice(rates);
                    // Land exactly on the target: a sum of steps drifts by round-off, and the
                    // sliver of a step it would leave makes the rates (y - y_n) / h blow up.
                    t = if t_target - (t + h) <= 1e-6 * dt { t_target } else { t + h };
                    std::mem::swap(&mut self.y, &mut self.y_new);
                    std::mem::swap(&mut self.ydot, &mut self.ydot_new);
                    result.steps += 1;
                    self.least_step = self.least_step.min(h);
                    self.largest_step = self.largest_step.max(h);
                    h = if self.adaptive.is_some() { self.proposed } else { (2.0 * h).min(dt) };
                    // Slack: the reduced model loses its transverse stiffness.
                    let (mut tmin, mut jmin) = (f64::INFINITY, 0);
                    for j in 0..nodes {
                        if j == nodes - 1 && model.tail == TailModel::Free {
                            continue;
                        }
                        let tj = disc.tension(&self.y, j);
                        if tj < tmin {
                            tmin = tj;
                            jmin = j;
                        }
                    }
                    self.min_tension = tmin;
                    if tmin <= settings.slack_tension && !model.is_full() {
                        result.failure = Some(Failure {
                            time_s: t,
                            node: jmin,
                            residual: f64::NAN,
                            reason: format!("the cable went slack (tension {tmin:.1} N at node {jmin}); the tension-and-drag model is ill-posed without tension, and this scene needs bending"),
                        });
                        outcome = Err(Stopped);
                        break;
                    }
                }
                Err(e) => {
                    cuts += 1;
                    result.step_cuts += 1;
                    if cuts > settings.max_step_cuts {
                        result.failure = Some(describe(&e, t + h, self.min_tension, self.t_ref, model.is_full()));
                        outcome = Err(Stopped);
                        break;
                    }
                    h *= 0.5;
                    if self.adaptive.is_some() {
                        t_target = t + h;
                    }
                }
            }
        }
        self.t = t;
        self.h = h;
        match outcome {
            Ok(()) => Ok(iters),
            Err(stopped) => {
                result.newton_iterations += iters;
                Err(stopped)
            }
        }
    }

    /// The result: a failed run keeps the last state reached (a slack one included), and
    /// every observer sees the end.
    fn finish(mut self, interrupted: bool, observers: &mut [&mut dyn Observer], start: Instant) -> SimResult {
        let (model, disc, t, keep) = (self.model, &self.disc, self.t, self.settings.keep_history);
        let result = &mut self.result;
        if result.failure.is_some() {
            let (top, _) = tow_point(self.motion, model, t);
            let reel = self.motion.reel(t);
            let (rec, r) = record(model, disc, &self.y, t, top, reel, 0);
            result.extremes.add(&rec);
            if result.records.last().map(|l| l.t) != Some(t) {
                if !keep && result.records.len() > 1 {
                    result.records.pop();
                }
                result.records.push(rec);
                for o in observers.iter_mut() {
                    o.on_step(&rec, &StateView { disc, y: &self.y, ydot: &self.ydot, positions: &r, reel });
                }
            }
            let sh = shape(disc, &self.y, t, reel, &r);
            for o in observers.iter_mut() {
                o.on_shape(&sh);
            }
            result.shapes.push(sh);
        } else if interrupted {
            result.status = Status::Interrupted;
        } else {
            result.status = Status::Completed;
        }
        result.factorizations = self.stepper.factorizations;
        if result.steps > 0 {
            result.least_step_s = self.least_step;
            result.largest_step_s = self.largest_step;
        }
        let mut result = self.result;
        result.final_state = self.y;
        result.wall_time_s = start.elapsed().as_secs_f64();
        for o in observers.iter_mut() {
            o.on_final(&result);
        }
        result
    }
}
