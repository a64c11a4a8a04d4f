//! The controller: from measurements to orders. It keeps the vessel on its first line, flies
//! the plan through the maneuver (re-planning the rest of it from its estimate every
//! `replan_interval_s`), then keeps the new line; on a line it holds the speed within the
//! line speeds that keeps the array's steady tow inside its band in the estimated world.

use serde::Serialize;

use super::estimate::Estimator;
use super::line_speed::best_line_speed;
use super::{Control, Measurement};
use crate::model::CableModel;
use crate::motion::{KnotPath, TowMotion};
use crate::plan::{Plan, PlanProblem, PlanStatus};
use crate::winch::{OrderedDrum, WinchPath};

mod replan;

/// The line-keeping loop's natural frequency, rad/s: the cross-track error decays over
/// about a minute, slower than the compass and the GNSS fix settle, faster than the array.
const LINE_OMEGA: f64 = 0.02;

/// Its damping ratio.
const LINE_ZETA: f64 = 0.8;

/// The drag is fitted this often, s.
const FIT_INTERVAL_S: f64 = 30.0;

/// The drum closes the gap between the planned scope and its own over this time, s: the drum
/// does as ordered, so only the orders' own clipping leaves a gap.
const WINCH_TAU_S: f64 = 20.0;

/// The orders of one tick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Command {
    /// The speed ordered, m/s (what the engine is asked for).
    pub speed_m_s: f64,
    /// The turn rate ordered, deg/s.
    pub turn_rate_deg_s: f64,
    /// The winch's rate ordered, m/s (positive paying out), when the plan commands the winch.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub winch_m_s: Option<f64>,
}

/// What the controller is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// On the first line, before the maneuver.
    FirstLine,
    /// Flying the plan.
    Maneuver,
    /// On the new line.
    NewLine,
}

/// How a re-plan went.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReplanStatus {
    /// Planned and taken.
    Taken,
    /// Not planned: the rest of the last plan, flown from the estimated state in the estimated
    /// world, still meets every constraint on the planning grid, so the vessel flies it on.
    Kept,
    /// The planner's answer missed a constraint, or ran out of its iteration budget no nearer
    /// the constraints than the rest of the last plan: the vessel flies the last plan.
    Rejected,
    /// The planner failed: the vessel flies the last plan.
    Failed,
    /// No re-plan this close to the end: the vessel flies the rest of its plan.
    Refused,
}

/// One re-plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplanRecord {
    /// When, s of the maneuver.
    pub t_s: f64,
    /// The knot it takes over at, s.
    pub takes_over_s: Option<f64>,
    /// How it went.
    pub status: ReplanStatus,
    /// Why, in words.
    pub reason: String,
    /// The planner's status.
    pub plan_status: Option<PlanStatus>,
    /// SCP iterations.
    pub iterations: usize,
    /// Clarabel solves in them: every pass of their subproblems and corrections.
    pub qp_solves: usize,
    /// Wall time, s (not reproducible; nothing depends on it).
    pub wall_time_s: f64,
    /// The maneuver's planned end, s.
    pub planned_end_s: Option<f64>,
    /// Predicted margins on the planning grid: to the deep edge, to the shallow edge, m.
    pub predicted_depth_margins_m: Option<[f64; 2]>,
    /// Predicted margin to the tow-tension limit, N.
    pub predicted_tension_margin_n: Option<f64>,
    /// The goal speed it planned to, m/s.
    pub goal_speed_m_s: f64,
    /// Rounds planned (a round more for each check on the check's grid that missed).
    pub rounds: usize,
    /// The last round's check on the check's grid: by how much it came closer than the
    /// check's room (2.5 m, 25 N) to the deep edge, the shallow edge (m), the tow
    /// tension's limit and the least tension (N); negative: held with room to spare.
    pub checked_misses: Option<[f64; 4]>,
    /// The estimate it planned in: the drag's scale and the current's error (east, north).
    pub drag_scale: f64,
    /// m/s.
    pub current_error_m_s: [f64; 2],
}

/// The closed-loop controller. Its input is the time and the measurements; it holds the
/// maneuver's problem (the planner's model, limits and bands), the plan it flies and its
/// filter.
#[derive(Clone, Debug)]
pub struct Controller {
    problem: PlanProblem,
    control: Control,
    plan: Plan,
    path: KnotPath,
    /// The plan's scope, when it commands the winch.
    winch_path: Option<WinchPath>,
    estimator: Option<Estimator>,
    /// The last orders: speed m/s, turn rate rad/s.
    order: (f64, f64),
    /// The last winch rate ordered, m/s.
    winch_order: f64,
    /// The drum as ordered (it does as it is told), from the first tick, when the plan commands
    /// the winch: its scope flown whatever becomes of the filter, and the one the filter's
    /// predictors fly.
    drum: Option<OrderedDrum>,
    /// The speeds chosen for the first and the new line, m/s.
    line_speeds: [f64; 2],
    next_replan: f64,
    replanning: bool,
    next_fit: f64,
    replans: Vec<ReplanRecord>,
    /// Why the filter could not go on, if it could not (the vessel then flies its plan).
    filter_failure: Option<String>,
    /// The check's model and grid, for the filter's drag fit and the re-plans' check, and the
    /// bands the check judges.
    reference: Option<(CableModel, usize, crate::plan::Bands)>,
    /// The room the plan's own check had inside each band, at most the re-plans' check's room:
    /// deep m, shallow m, tow tension N, least tension N. The rest of a plan is kept while it
    /// stays within it.
    plan_room: [f64; 4],
}

impl Controller {
    /// A controller for `problem`'s maneuver flying `plan`.
    pub fn new(problem: &PlanProblem, plan: &Plan, control: &Control) -> Self {
        Self {
            problem: PlanProblem { restart: None, ..problem.clone() },
            control: control.clone(),
            plan: plan.clone(),
            path: KnotPath::new(plan.knots()),
            winch_path: plan.winch_path(),
            estimator: None,
            order: (problem.start.speed, 0.0),
            winch_order: 0.0,
            drum: None,
            line_speeds: [problem.start.speed, problem.goal.speed_m_s],
            next_replan: 0.0,
            replanning: true,
            next_fit: f64::NEG_INFINITY,
            replans: Vec::new(),
            filter_failure: None,
            reference: None,
            plan_room: [1.0, 1.0, 10.0, 10.0].map(|unit| unit * replan::CHECK_ROOM_M),
        }
    }

    /// The check's model (the problem's own, not a sampled world), grid and bands (the
    /// problem's): the filter fits the drag against the planner's model corrected by its
    /// grid's steady error against it, and each re-plan is flown on it from the filter's
    /// state there and planned again, tighter, where it misses.
    pub fn with_reference(mut self, model: CableModel, segments: usize, bands: crate::plan::Bands) -> Self {
        self.reference = Some((model, segments, bands));
        self
    }

    /// The plan's own check (open loop, the nominal world, the check's grid): the rest of the
    /// plan is kept, not re-planned, while it eats no more into its planned bands than the
    /// room that check had on each side (the plan was taken with that room; a stricter test
    /// re-planned in still water, where the filter's drag wanders by half a per cent). The
    /// tensions' margins are measured against the check's bands ([`Controller::with_reference`]).
    pub fn with_plan_check(mut self, check: &crate::plan::Verification) -> Self {
        let bands = self.reference.as_ref().map_or(&self.problem.bands, |r| &r.2);
        let had = [
            check.depth_margin_deep_m,
            check.depth_margin_shallow_m,
            bands.max_tow_tension_n - check.max_tow_tension_n,
            check.min_tension_n - bands.min_tension_n,
        ];
        for (room, had) in self.plan_room.iter_mut().zip(had) {
            *room = room.min(had.max(0.0));
        }
        self
    }

    /// The plan flown now.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Every re-plan so far.
    pub fn replans(&self) -> &[ReplanRecord] {
        &self.replans
    }

    /// The filter's estimate, once there are readings.
    pub fn estimator(&self) -> Option<&Estimator> {
        self.estimator.as_ref()
    }

    /// Why the filter stopped, if it did.
    pub fn filter_failure(&self) -> Option<&str> {
        self.filter_failure.as_deref()
    }

    /// The speeds chosen for the first and the new line, m/s.
    pub fn line_speeds(&self) -> [f64; 2] {
        self.line_speeds
    }

    /// What it is doing at `t`.
    pub fn phase(&self, t: f64) -> Phase {
        if t < 0.0 {
            Phase::FirstLine
        } else if t < self.plan.duration() {
            Phase::Maneuver
        } else {
            Phase::NewLine
        }
    }

    /// Whether the run is over at `t`: the plan flown and the new line held.
    pub fn finished(&self, t: f64) -> bool {
        t >= self.plan.duration() + self.control.hold_after_s - 1e-9
    }

    /// The orders at `t` (s of the maneuver) given the readings taken at `t`.
    pub fn tick(&mut self, t: f64, readings: &[Measurement]) -> Command {
        if self.problem.winch.is_some() {
            let scope = self.problem.model.sections[0].length;
            let order = self.winch_order;
            self.drum.get_or_insert_with(|| OrderedDrum::new(t, scope)).order(t, order);
        }
        match &mut self.estimator {
            None => match Estimator::start(
                &self.problem,
                &self.control,
                self.reference.clone().map(|r| (r.0, r.1)),
                t,
                readings,
                self.drum.as_ref(),
            ) {
                Ok(mut e) => {
                    e.set_knots(&run_in_knots(&self.plan, &self.problem, t));
                    let ratio = e.estimate().speed_ratio.max(0.5);
                    self.estimator = Some(e);
                    self.choose_line_speeds();
                    self.next_fit = t + FIT_INTERVAL_S;
                    // The run starts at the line speed chosen: the order that makes it good.
                    self.order.0 = self.line_speeds[0] / ratio;
                }
                Err(why) => self.filter_failure = Some(why),
            },
            Some(e) if self.filter_failure.is_none() => {
                if let Err(why) = e.advance(t, self.order, self.drum.as_ref()) {
                    self.filter_failure = Some(why);
                }
                e.correct(readings, self.drum.as_ref());
                if let Some(why) = e.failure() {
                    self.filter_failure = Some(why.to_string());
                }
                if t >= self.next_fit {
                    e.fit_drag(self.drum.as_ref());
                    self.next_fit += FIT_INTERVAL_S;
                    self.choose_line_speeds();
                }
            }
            Some(_) => {}
        }
        if t >= self.next_replan - 1e-9 && self.replanning && self.filter_failure.is_none() && self.estimator.is_some()
        {
            self.replan(t);
            while self.next_replan <= t + 1e-9 {
                self.next_replan += self.control.replan_interval_s;
            }
        }
        let (speed, turn_rate) = self.steer(t);
        let mut cmd = self.limit(speed, turn_rate);
        if self.problem.winch.is_some() {
            let wanted = self.winch_wanted(t);
            cmd.winch_m_s = Some(self.limit_winch(wanted));
        }
        cmd
    }

    /// The winch rate wanted at `t`: in the maneuver the plan's a tick ahead (the order takes
    /// a tick to act) and the gap to its scope closed over [`WINCH_TAU_S`]; on the lines, the
    /// drum at rest.
    fn winch_wanted(&self, t: f64) -> f64 {
        let (Some(path), Some(drum)) = (&self.winch_path, self.drum.as_ref().map(|d| d.at(t))) else {
            return 0.0;
        };
        if self.phase(t) != Phase::Maneuver {
            return 0.0;
        }
        let ahead = path.at(t + self.control.time_step_s);
        ahead.rate + (ahead.scope - drum.scope - drum.rate * self.control.time_step_s) / WINCH_TAU_S
    }

    /// The winch's order within its rate and its change per tick, and within the drum's
    /// limits at the next tick (those stop it first).
    fn limit_winch(&mut self, wanted: f64) -> f64 {
        let Some(w) = &self.problem.winch else { return 0.0 };
        let dt = self.control.time_step_s;
        let w0 = self.winch_order;
        let dw = w.accel_m_s2 * dt;
        let wanted = if wanted.is_finite() { wanted } else { w0 };
        let mut rate = wanted.clamp(w0 - dw, w0 + dw).clamp(-w.rate_m_s, w.rate_m_s);
        if let Some(drum) = self.drum.as_ref().map(|d| d.at(d.last().0)) {
            // The scope at the next tick, the rate ramping from the last order to this one.
            let [lo, hi] = w.scope_m;
            rate = rate.clamp(2.0 * (lo - drum.scope) / dt - w0, 2.0 * (hi - drum.scope) / dt - w0);
        }
        self.winch_order = rate;
        rate
    }

    /// The wanted speed over ground and turn rate (rad/s) before the limits.
    fn steer(&self, t: f64) -> (f64, f64) {
        let Some(est) = self.estimator.as_ref().map(|e| *e.estimate()) else {
            // Without an estimate the vessel flies its plan's orders.
            let p = self.path.state(t.max(0.0));
            return (p.speed, p.turn_rate_deg_s.to_radians());
        };
        let ratio = est.speed_ratio.max(0.5);
        let (point, heading, speed, rate) = match self.phase(t) {
            Phase::FirstLine => {
                let s = &self.problem.start;
                ([s.x, s.y], s.heading_deg.to_radians(), self.line_speeds[0], 0.0)
            }
            Phase::Maneuver => {
                // The orders take a tick to act: the plan's rates a tick ahead, its place now.
                let (p, next) = (self.path.state(t), self.path.state(t + self.control.time_step_s));
                ([p.x, p.y], p.heading_deg.to_radians(), next.speed, next.turn_rate_deg_s.to_radians())
            }
            Phase::NewLine => {
                // The vessel's new line, across from the start by the last plan's offset.
                let (s, off) = (&self.problem.start, self.plan.lines.vessel_offset_m);
                let h0 = s.heading_deg.to_radians();
                let point = [s.x + off * h0.cos(), s.y - off * h0.sin()];
                (point, self.problem.goal.heading_deg.to_radians(), self.line_speeds[1], 0.0)
            }
        };
        let (dx, dy) = (est.x - point[0], est.y - point[1]);
        let cross = dx * heading.cos() - dy * heading.sin();
        let heading_error = crate::angle::signed_deg((est.heading_rad - heading).to_degrees()).to_radians();
        let v = est.speed_m_s.max(0.5);
        let turn = rate - LINE_OMEGA * LINE_OMEGA / v * cross - 2.0 * LINE_ZETA * LINE_OMEGA * heading_error;
        // Along the track the speed is the plan's: a loop closing the distance to the plan
        // drove the vessel to its speed and turn-rate limits where the plan rides them (the
        // re-plans start from where the vessel is).
        (speed / ratio, turn)
    }

    /// The orders within the vessel's limits and rates from the last orders.
    fn limit(&mut self, speed: f64, turn_rate: f64) -> Command {
        let l = &self.problem.limits;
        let dt = self.control.time_step_s;
        let (v0, r0) = self.order;
        let dv = l.accel_m_s2 * dt;
        let dr = l.turn_accel_deg_s2.to_radians() * dt;
        let r_max = l.turn_rate_deg_s.to_radians();
        let speed = if speed.is_finite() { speed } else { v0 };
        let turn_rate = if turn_rate.is_finite() { turn_rate } else { r0 };
        let v = speed.clamp(v0 - dv, v0 + dv).clamp(l.speed_m_s[0], l.speed_m_s[1]);
        let r = turn_rate.clamp(r0 - dr, r0 + dr).clamp(-r_max, r_max);
        self.order = (v, r);
        Command { speed_m_s: v, turn_rate_deg_s: r.to_degrees(), winch_m_s: None }
    }

    /// The line speeds in the estimated world, for the first line's heading and the new one's.
    fn choose_line_speeds(&mut self) {
        let Some(e) = &self.estimator else { return };
        let model = e.model().clone();
        let s = &self.problem.start;
        let g = &self.problem.goal;
        // The new line's steady tow is on the scope the plan ends at.
        let mut at_end = model.clone();
        if let (Some(end), Some(first)) = (self.plan.scope.last(), at_end.sections.first_mut()) {
            first.length = end[0];
        }
        self.line_speeds = [
            best_line_speed(&self.problem, &model, s.heading_deg, s.speed, self.control.line_speed_m_s),
            best_line_speed(&self.problem, &at_end, g.heading_deg, g.speed_m_s, self.control.line_speed_m_s),
        ];
    }

    /// Flies `plan` from now on, its bands kept for the re-plans to come (the tightening of
    /// its rounds stays).
    fn take(&mut self, plan: Plan, bands: crate::plan::Bands) {
        self.problem.bands = bands;
        self.path = KnotPath::new(plan.knots());
        // The drum flies the last plan's scope until the new plan takes over at its first knot.
        let knots = |p: &Plan| p.t.iter().zip(&p.scope).map(|(t, s)| (*t, s[0], s[1])).collect::<Vec<_>>();
        let start = plan.t.first().copied().unwrap_or(0.0);
        let mut scope: Vec<_> = knots(&self.plan).into_iter().filter(|k| k.0 < start - 1e-9).collect();
        scope.extend(knots(&plan));
        self.winch_path = (!plan.scope.is_empty()).then(|| WinchPath::from_knots(scope));
        if let Some(e) = &mut self.estimator {
            e.set_knots(&plan_knots(&plan));
        }
        self.plan = plan;
    }
}

/// A plan's knots as the coarse predictor takes them: `(t, heading deg, speed)`.
fn plan_knots(plan: &Plan) -> Vec<(f64, f64, f64)> {
    plan.t.iter().zip(&plan.vessel).map(|(t, v)| (*t, v[2], v[3])).collect()
}

/// The coarse predictor's knots from the run-in's start `t0` to the plan's end: the run-in in
/// equal steps no longer than the plan's along the first line (at the estimated speed), then
/// the plan's knots.
fn run_in_knots(plan: &Plan, problem: &PlanProblem, t0: f64) -> Vec<(f64, f64, f64)> {
    let step = plan.t.get(1).zip(plan.t.first()).map_or(f64::INFINITY, |(b, a)| b - a);
    let start = plan.t.first().copied().unwrap_or(0.0);
    let n = ((start - t0) / step).ceil().max(0.0) as usize;
    let h = problem.start.heading_deg;
    let mut knots: Vec<_> = (1..=n).map(|i| (t0 + (start - t0) * i as f64 / n as f64, h, f64::NAN)).collect();
    knots.extend(plan_knots(plan).into_iter().skip(1));
    knots
}
