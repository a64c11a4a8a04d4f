//! The filter: the controller's estimate of the vessel, the current, the drag and the cable,
//! from the measurements alone (the module docs of [`super`] say what and why).

use serde::Serialize;

use super::flown::{reel_step, towed, with_estimate, Flown};
use super::{Control, Measurement, Reading};
use crate::model::CableModel;
use crate::motion::{TowMotion, VesselState};
use crate::plan::{CablePredictor, Measured, PlanProblem};
use crate::winch::OrderedDrum;

/// The cable predictor's step, s: the re-plan's own prediction takes eight per planning step.
pub const PREDICT_STEP_S: f64 = 4.0;

/// The step a re-plan's check flies in, s: shorter than the predictors', for the tension's
/// quicker swings near the tail.
pub const CHECK_STEP_S: f64 = 2.0;

/// The current's running mean spans at most this many readings.
const CURRENT_WINDOW: f64 = 120.0;

/// A position fix moves the estimate this share of the way to it.
const POSITION_GAIN: f64 = 0.2;

/// A compass reading moves the heading this share of the way to it.
const HEADING_GAIN: f64 = 0.5;

/// The speed made good per speed ordered, learnt at this gain per reading.
const SPEED_RATIO_GAIN: f64 = 0.01;

/// The cable predictors are towed along the orders' own heading, drawn toward the estimate at
/// this gain per tick: the box step's stiff mode is undamped, so the compass's and GNSS's
/// noise at every step would pile up in the predicted tension as a sawtooth.
const SMOOTH_GAIN: f64 = 0.01;

/// Gauss-Newton steps on the first readings.
const FIRST_FITS: usize = 4;

/// A fit of the drag moves it by at most this much.
const MAX_DRAG_STEP: f64 = 0.1;

/// The cable predictor is flown again from its start when the drag or the current moved by
/// more than these since it was last flown.
const REPLAY_DRAG: f64 = 0.002;
const REPLAY_CURRENT_M_S: f64 = 0.002;

/// What the controller believes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// Time, s of the maneuver.
    pub t: f64,
    /// East, m.
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// Heading, rad (continuous).
    pub heading_rad: f64,
    /// Speed over ground, m/s.
    pub speed_m_s: f64,
    /// Turn rate, rad/s (the one ordered).
    pub turn_rate_rad_s: f64,
    /// Speed made good per speed ordered.
    pub speed_ratio: f64,
    /// The current at the surface, m/s (east, north).
    pub current_m_s: [f64; 2],
    /// The forecast's error: the current at the surface minus the forecast's, m/s.
    pub current_error_m_s: [f64; 2],
    /// Scale of the model's drag.
    pub drag_scale: f64,
}

impl Estimate {
    /// As the vessel's state.
    pub fn vessel(&self) -> VesselState {
        let (s, c) = self.heading_rad.sin_cos();
        VesselState {
            x: self.x,
            y: self.y,
            vx: self.speed_m_s * s,
            vy: self.speed_m_s * c,
            heading_deg: crate::angle::heading_deg(self.heading_rad.to_degrees()),
            speed: self.speed_m_s,
            turn_rate_deg_s: self.turn_rate_rad_s.to_degrees(),
            heave: 0.0,
            vz: 0.0,
        }
    }
}

/// Mean depth per sensor and mean tension over a window, against the prediction.
#[derive(Clone, Debug, Default)]
struct Misfit {
    depth: Vec<f64>,
    depth_n: usize,
    tension: f64,
    tension_sum: f64,
    tension_n: usize,
}

/// The filter's state: the estimate, the running sums it comes from, and the planner's model
/// of the cable flown along the estimated track.
#[derive(Clone, Debug)]
pub struct Estimator {
    problem: PlanProblem,
    /// The planner's model as the problem has it: what the estimate scales and shifts.
    base: CableModel,
    /// The check's model and grid, if known: the planning grid's own error in the steady
    /// tow against it is taken out of the misfit, so that the drag fitted is the world's,
    /// not the planning grid's (whose error the plan's bands already allow for).
    reference: Option<(CableModel, usize)>,
    control: Control,
    est: Estimate,
    forecast_surface: [f64; 2],
    current_readings: f64,
    /// The ordered speed and turn rate since the last advance.
    order: (f64, f64),
    /// The cable every [`PREDICT_STEP_S`]: what the depth sensors and the load cell are
    /// compared with.
    fine: Flown,
    /// The cable at the plan's knots, by the planning step's own box steps: what a re-plan
    /// starts from (a state between knots, or one flown in shorter steps, carries the box
    /// step's undamped sawtooth of the tension into the re-plan, and its steady end fails).
    coarse: Flown,
    /// The cable on the check's grid in the check's model (with the estimate), flown as the
    /// fine predictor is: what a re-plan is checked from.
    check: Option<Flown>,
    /// The knots the coarse predictor steps to next: the plan's ahead, each with the heading
    /// (degrees) and speed (m/s) the vessel is ordered to have there (a speed of NaN: the
    /// estimate's).
    knots_ahead: Vec<(f64, f64, f64)>,
    /// The vessel's estimate at the coarse predictor's last knot.
    at_knot: VesselState,
    /// The estimate at the previous tick: `(t, x, y, heading rad, speed)`, to interpolate a
    /// knot between ticks, and the towing heading then.
    before: (f64, f64, f64, f64, f64, f64),
    /// The heading the predictors are towed along (rad): the orders integrated, drawn slowly
    /// to the estimate.
    towing_heading: f64,
    flown_with: (f64, [f64; 2]),
    misfit: Misfit,
    failure: Option<String>,
}

/// The readings of one instant by kind.
#[derive(Default)]
struct Batch<'a> {
    gnss: Option<[f64; 4]>,
    log: Option<[f64; 2]>,
    heading: Option<f64>,
    depth: Option<&'a [f64]>,
    tension: Option<f64>,
}

impl<'a> Batch<'a> {
    fn of(ms: &'a [Measurement]) -> Self {
        let mut b = Self::default();
        for m in ms {
            match &m.reading {
                Reading::Gnss { x, y, vx, vy } => b.gnss = Some([*x, *y, *vx, *vy]),
                Reading::Log { along_m_s, across_m_s } => b.log = Some([*along_m_s, *across_m_s]),
                Reading::Heading { deg } => b.heading = Some(*deg),
                Reading::Depth { m } => b.depth = Some(m),
                Reading::Tension { n } => b.tension = Some(*n),
            }
        }
        b
    }
}

/// The water velocity a log reading says, turned to east and north by heading `h` (rad).
fn water_velocity(log: [f64; 2], h: f64) -> [f64; 2] {
    let (s, c) = h.sin_cos();
    [log[0] * s + log[1] * c, log[0] * c - log[1] * s]
}

impl Estimator {
    /// The first estimate, from the first readings (GNSS, the log and the compass at least),
    /// the vessel assumed straight and steady (a run starts so): the planner's model
    /// `problem.model` with the drag fitted to the first depths and tension.
    pub fn start(
        problem: &PlanProblem,
        control: &Control,
        reference: Option<(CableModel, usize)>,
        t: f64,
        first: &[Measurement],
        drum: Option<&OrderedDrum>,
    ) -> Result<Self, String> {
        // The first look may span a while of the steady tow: its readings by instant.
        let mut batches: Vec<Batch<'_>> = Vec::new();
        let mut from = 0;
        for k in 1..=first.len() {
            if k == first.len() || first[k].t != first[from].t {
                batches.push(Batch::of(&first[from..k]));
                from = k;
            }
        }
        let last = |f: &dyn Fn(&Batch<'_>) -> bool| batches.iter().rev().find(|b| f(b));
        let (Some(g), Some(h)) =
            (last(&|b| b.gnss.is_some()).and_then(|b| b.gnss), last(&|b| b.heading.is_some()).and_then(|b| b.heading))
        else {
            return Err("the first readings need GNSS, the log and the compass".into());
        };
        let heading_rad = h.to_radians();
        // The current: the mean over the first look's pairs of GNSS and log readings.
        let (mut sum, mut pairs) = ([0.0; 2], 0.0);
        for b in &batches {
            if let (Some(g), Some(log)) = (b.gnss, b.log) {
                let w = water_velocity(log, b.heading.map_or(heading_rad, f64::to_radians));
                sum = [sum[0] + g[2] - w[0], sum[1] + g[3] - w[1]];
                pairs += 1.0;
            }
        }
        if pairs == 0.0 {
            return Err("the first readings need GNSS, the log and the compass".into());
        }
        let current = [sum[0] / pairs, sum[1] / pairs];
        // The speed made good per the plan's start speed, which the vessel was ordered.
        let made_good: Vec<f64> = batches.iter().filter_map(|b| b.gnss).map(|g| g[2].hypot(g[3])).collect();
        let speed_ratio = made_good.iter().sum::<f64>() / made_good.len() as f64 / problem.start.speed.max(0.1);
        let surface = problem.model.current.at(0.0, 0.0).0;
        let forecast_surface = [surface.x, surface.y];
        let speed = g[2].hypot(g[3]);
        let est = Estimate {
            t,
            x: g[0],
            y: g[1],
            heading_rad,
            speed_m_s: speed,
            turn_rate_rad_s: 0.0,
            speed_ratio,
            current_m_s: current,
            current_error_m_s: [current[0] - forecast_surface[0], current[1] - forecast_surface[1]],
            drag_scale: 1.0,
        };
        let model = with_estimate(&problem.model, 1.0, est.current_error_m_s);
        let first_problem = PlanProblem { model, restart: None, scenarios: Vec::new(), ..problem.clone() };
        let cable = CablePredictor::steady(&first_problem, h, speed).map_err(|e| format!("{e}"))?;
        let reel = drum.map(|d| d.at(t));
        let fine = Flown::new(cable.clone(), (t, h, speed), reel);
        let mut me = Self {
            reference,
            base: problem.model.clone(),
            problem: first_problem,
            control: control.clone(),
            est,
            forecast_surface,
            current_readings: pairs,
            order: (speed, 0.0),
            coarse: Flown::new(cable, (t, h, speed), reel),
            check: None,
            fine,
            knots_ahead: Vec::new(),
            at_knot: est.vessel(),
            before: (t, g[0], g[1], heading_rad, speed, heading_rad),
            towing_heading: heading_rad,
            flown_with: (1.0, est.current_error_m_s),
            misfit: Misfit::default(),
            failure: None,
        };
        me.check = me.reference.as_ref().and_then(|(model, segments)| {
            let p = me.check_problem(model, *segments);
            Some(Flown::new(CablePredictor::steady(&p, h, speed).ok()?, (t, h, speed), reel))
        });
        // The first look is of a steady tow: its misfit is fitted to convergence (each step
        // against the steady tow of the drag the last one found).
        for _ in 0..FIRST_FITS {
            for b in &batches {
                me.take_misfit(b);
            }
            me.fit_drag(drum);
        }
        Ok(me)
    }

    /// The estimate.
    pub fn estimate(&self) -> &Estimate {
        &self.est
    }

    /// The estimated world on the planning grid: the planner's model with the drag scaled
    /// and the forecast's error added at every depth.
    pub fn model(&self) -> &CableModel {
        self.fine.cable.model()
    }

    /// What a re-plan starts from: the estimate at the last knot the coarse predictor
    /// reached (the re-plan takes over at the next), the drum there.
    pub fn measured(&self, drum: Option<&OrderedDrum>) -> Measured {
        Measured {
            elapsed_s: self.coarse.track.last().map_or(self.est.t, |k| k.0),
            vessel: self.at_knot,
            cable: self.coarse.cable.state().to_vec(),
            winch: drum.map(|d| d.at(self.coarse.last_t())),
        }
    }

    /// The knots the coarse predictor steps to from now on, `(t, heading deg, speed)` (a
    /// plan's, from the knot it takes over at), replacing those ahead. The cable is towed
    /// along the ordered track, not the estimated one: the estimate's noise, and each
    /// re-plan's jump back to the plan, would kick the box step's undamped stiff mode.
    pub fn set_knots(&mut self, knots: &[(f64, f64, f64)]) {
        let last = self.coarse.track.last().map_or(f64::NEG_INFINITY, |k| k.0);
        self.knots_ahead = knots.iter().copied().filter(|k| k.0 > last + 1e-9).collect();
    }

    /// Dead-reckons to `t` on the orders given since the last call (`speed` ordered, m/s,
    /// and `turn_rate`, rad/s), and flies the cable predictor along, on the `drum` as ordered
    /// (the controller's) when the plan commands the winch.
    pub fn advance(&mut self, t: f64, order: (f64, f64), drum: Option<&OrderedDrum>) -> Result<(), String> {
        let dt = t - self.est.t;
        if dt <= 0.0 {
            self.order = order;
            return Ok(());
        }
        let e = &mut self.est;
        let (v0, r0) = (e.speed_m_s, e.turn_rate_rad_s);
        let (v1, r1) = (e.speed_ratio * self.order.0, self.order.1);
        // The truth's orders ramp over a tick: speed and turn rate linear, heading quadratic.
        let h_mid = e.heading_rad + dt * (0.375 * r0 + 0.125 * r1);
        let v_mid = 0.5 * (v0 + v1);
        e.x += v_mid * h_mid.sin() * dt;
        e.y += v_mid * h_mid.cos() * dt;
        e.heading_rad += 0.5 * (r0 + r1) * dt;
        self.towing_heading += 0.5 * (r0 + r1) * dt;
        e.speed_m_s = v1;
        e.turn_rate_rad_s = r1;
        e.t = t;
        self.order = order;
        if t - self.fine.last_t() >= PREDICT_STEP_S - 1e-9 {
            let h = crate::angle::heading_deg(self.towing_heading.to_degrees());
            let reel = drum.map(|d| d.at(t));
            self.fine
                .step_to(t, h, self.est.speed_m_s, reel)
                .map_err(|e| format!("the cable's prediction at {t:.1} s: {e}"))?;
            if let Some(check) = &mut self.check {
                // The check's own predictor failing only leaves the re-plans unchecked.
                if check.step_to(t, h, self.est.speed_m_s, reel).is_err() {
                    self.check = None;
                }
            }
        }
        Ok(())
    }

    /// Steps the coarse predictor to every knot the estimate has passed, the vessel's state
    /// there between the last two ticks' estimates.
    fn pass_knots(&mut self, drum: Option<&OrderedDrum>) -> Result<(), String> {
        let (t0, x0, y0, _, v0, _) = self.before;
        let e = self.est;
        while let Some(&(tk, heading_deg, speed)) = self.knots_ahead.first() {
            if tk > e.t + 1e-9 {
                break;
            }
            self.knots_ahead.remove(0);
            let w = if e.t > t0 { ((tk - t0) / (e.t - t0)).clamp(0.0, 1.0) } else { 1.0 };
            let lerp = |a: f64, b: f64| a + w * (b - a);
            let v = if speed.is_nan() { lerp(v0, e.speed_m_s) } else { speed };
            let reel = drum.map(|d| d.at(tk));
            self.coarse
                .step_to(tk, heading_deg, v, reel)
                .map_err(|err| format!("the cable's prediction at {tk:.1} s: {err}"))?;
            let (s, c) = heading_deg.to_radians().sin_cos();
            self.at_knot = VesselState {
                x: lerp(x0, e.x),
                y: lerp(y0, e.y),
                vx: v * s,
                vy: v * c,
                heading_deg,
                speed: v,
                turn_rate_deg_s: e.turn_rate_rad_s.to_degrees(),
                heave: 0.0,
                vz: 0.0,
            };
        }
        self.before = (e.t, e.x, e.y, e.heading_rad, e.speed_m_s, self.towing_heading);
        Ok(())
    }

    /// Takes in the readings of the estimate's time (the coarse predictor flies to the knots
    /// passed on `drum`).
    pub fn correct(&mut self, ms: &[Measurement], drum: Option<&OrderedDrum>) {
        let b = Batch::of(ms);
        let e = &mut self.est;
        if let Some(h) = b.heading {
            let d = crate::angle::signed_deg(h - e.heading_rad.to_degrees()).to_radians();
            e.heading_rad += HEADING_GAIN * d;
        }
        let lag = crate::angle::signed_deg((e.heading_rad - self.towing_heading).to_degrees()).to_radians();
        self.towing_heading += SMOOTH_GAIN * lag;
        if let Some(g) = b.gnss {
            e.x += POSITION_GAIN * (g[0] - e.x);
            e.y += POSITION_GAIN * (g[1] - e.y);
            let made_good = g[2].hypot(g[3]);
            if self.order.0 > 0.1 {
                e.speed_ratio += SPEED_RATIO_GAIN * (made_good / self.order.0 - e.speed_ratio);
            }
            if let Some(log) = b.log {
                let h = b.heading.map_or(e.heading_rad, f64::to_radians);
                let w = water_velocity(log, h);
                self.current_readings += 1.0;
                let k = 1.0 / self.current_readings.min(CURRENT_WINDOW);
                for i in 0..2 {
                    e.current_m_s[i] += k * (g[2 + i] - w[i] - e.current_m_s[i]);
                    e.current_error_m_s[i] = e.current_m_s[i] - self.forecast_surface[i];
                }
            }
        }
        self.take_misfit(&b);
        if let Err(why) = self.pass_knots(drum) {
            self.failure = Some(why);
        }
    }

    /// Why the cable's prediction stopped, if it did.
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// Adds the depth and tension readings against the cable predictor's.
    fn take_misfit(&mut self, b: &Batch<'_>) {
        let sensors = &self.control.sensors;
        if let (Some(d), Some(s)) = (b.depth, &sensors.depth) {
            let predicted = self.fine.cable.depths(&s.positions_m);
            let m = &mut self.misfit;
            m.depth.resize(predicted.len(), 0.0);
            for (i, (z, p)) in d.iter().zip(&predicted).enumerate() {
                m.depth[i] += z - p;
            }
            m.depth_n += 1;
        }
        if let (Some(t), Some(_)) = (b.tension, &sensors.tension) {
            let m = &mut self.misfit;
            m.tension += t - self.fine.cable.tow_tension();
            m.tension_sum += t;
            m.tension_n += 1;
        }
    }

    /// Fits the drag's scale to the misfit gathered since the last fit (one Gauss-Newton
    /// step, the sensitivity that of the steady tow at the estimated heading and speed),
    /// then flies the cable predictor again from its start if the drag or the current moved.
    pub fn fit_drag(&mut self, drum: Option<&OrderedDrum>) {
        let m = std::mem::take(&mut self.misfit);
        let sensors = &self.control.sensors;
        let (mut num, mut den) = (0.0, 0.0);
        if m.depth_n > 0 || m.tension_n > 0 {
            let d0 = self.est.drag_scale;
            let h = self.est.heading_rad.to_degrees();
            let v = self.est.speed_m_s.max(0.1);
            // The steady tows are on the drum's scope now, and the sensors (on the sections
            // behind the first) as far along it as the scope has moved.
            let reel = drum.map(|d| d.at(self.est.t));
            let shift = reel.map_or(0.0, |r| r.scope - self.base.sections[0].length);
            let arcs: Vec<f64> =
                sensors.depth.as_ref().map_or(Vec::new(), |s| s.positions_m.iter().map(|a| a + shift).collect());
            let on_scope = |mut model: CableModel| {
                if let (Some(r), Some(first)) = (reel, model.sections.first_mut()) {
                    first.length = r.scope;
                }
                model
            };
            let at = |d: f64| {
                let model = on_scope(with_estimate(&self.base, d, self.est.current_error_m_s));
                let p = PlanProblem { model, ..self.problem.clone() };
                CablePredictor::steady(&p, h, v).ok()
            };
            // The planning grid's steady error against the check's, at this estimate.
            let grid_error = self.reference.as_ref().and_then(|(model, segments)| {
                let here = at(d0)?;
                let check_model = on_scope(with_estimate(model, d0, self.est.current_error_m_s));
                let p = PlanProblem { model: check_model, segments: *segments, ..self.problem.clone() };
                let check = CablePredictor::steady(&p, h, v).ok()?;
                let depths = sensors.depth.as_ref().map(|_| {
                    let (a, b) = (check.depths(&arcs), here.depths(&arcs));
                    a.iter().zip(&b).map(|(a, b)| a - b).collect::<Vec<_>>()
                });
                Some((depths.unwrap_or_default(), check.tow_tension() - here.tow_tension()))
            });
            let (depth_bias, tension_bias) = grid_error.unwrap_or_default();
            if let (Some(lo), Some(hi)) = (at(d0 * 0.98), at(d0 * 1.02)) {
                let step = 0.04 * d0;
                if let (Some(s), true) = (&sensors.depth, m.depth_n > 0) {
                    let (a, b) = (lo.depths(&arcs), hi.depths(&arcs));
                    let var = s.std_m.max(1e-3).powi(2) / m.depth_n as f64;
                    for i in 0..a.len().min(m.depth.len()) {
                        let sens = (b[i] - a[i]) / step;
                        let r = m.depth[i] / m.depth_n as f64 - depth_bias.get(i).copied().unwrap_or(0.0);
                        num += sens * r / var;
                        den += sens * sens / var;
                    }
                }
                if let (Some(s), true) = (&sensors.tension, m.tension_n > 0) {
                    let mean = m.tension_sum / m.tension_n as f64;
                    let var = (s.std.max(1e-4) * mean).powi(2) / m.tension_n as f64;
                    let sens = (hi.tow_tension() - lo.tow_tension()) / step;
                    num += sens * (m.tension / m.tension_n as f64 - tension_bias) / var;
                    den += sens * sens / var;
                }
            }
            if den > 0.0 {
                let dd = (num / den).clamp(-MAX_DRAG_STEP, MAX_DRAG_STEP);
                self.est.drag_scale = (d0 + dd).clamp(0.5, 2.0);
            }
        }
        let (d, c) = self.flown_with;
        let moved = (self.est.drag_scale - d).abs() > REPLAY_DRAG
            || (self.est.current_error_m_s[0] - c[0]).hypot(self.est.current_error_m_s[1] - c[1]) > REPLAY_CURRENT_M_S;
        if moved {
            self.replay();
        }
    }

    /// Flies both cable predictors again from the start along the estimated track, in the
    /// model of the present estimate (its drag and current assumed the same throughout).
    fn replay(&mut self) {
        let model = with_estimate(&self.base, self.est.drag_scale, self.est.current_error_m_s);
        let p = PlanProblem { model, ..self.problem.clone() };
        if let (Some(fine), Some(coarse)) = (self.fine.replayed(&p), self.coarse.replayed(&p)) {
            self.fine = fine;
            self.coarse = coarse;
            self.flown_with = (self.est.drag_scale, self.est.current_error_m_s);
            if let (Some(check), Some((model, segments))) = (&self.check, &self.reference) {
                self.check = check.replayed(&self.check_problem(model, *segments));
            }
        }
    }

    /// The check's model with the estimate, on the check's grid.
    fn check_problem(&self, model: &CableModel, segments: usize) -> PlanProblem {
        let model = with_estimate(model, self.est.drag_scale, self.est.current_error_m_s);
        PlanProblem { model, segments, ..self.problem.clone() }
    }

    /// The extremes of the bands' quantities, `[deepest, shallowest, largest tow tension,
    /// least tension on the section]`, when the check's predictor flies on from now along
    /// `path` (the last plan's track until `takes_over`, then `plan`'s) to `end`, in steps of
    /// `CHECK_STEP_S` (2 s): a re-plan judged on a finer grid than its own. `None` without a
    /// check predictor, or if it fails.
    pub fn check_flight(
        &self,
        before: &dyn TowMotion,
        after: &dyn TowMotion,
        takes_over: f64,
        end: f64,
        arcs: &[f64],
    ) -> Option<[f64; 4]> {
        let check = self.check.as_ref()?;
        let mut cable = check.cable.clone();
        let mut t = check.last_t();
        let mut worst = [f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY];
        while t < end - 1e-9 {
            let t1 = (t + CHECK_STEP_S).min(end);
            let motion = if t1 < takes_over { before } else { after };
            let s = motion.state(t1);
            let reel = reel_step(motion.reel(t), motion.reel(t1));
            cable.step_reeled(&towed(s.heading_deg, s.speed), t1 - t, reel).ok()?;
            let depths = cable.depths(arcs);
            worst[0] = depths.iter().copied().fold(worst[0], f64::max);
            worst[1] = depths.iter().copied().fold(worst[1], f64::min);
            worst[2] = worst[2].max(cable.tow_tension());
            worst[3] = worst[3].min(cable.least_tension_between(arcs[0], arcs[arcs.len() - 1]));
            t = t1;
        }
        Some(worst)
    }
}
