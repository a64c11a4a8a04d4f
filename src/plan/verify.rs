//! The forward simulator's check of a plan, and the naive baseline a plan must beat: the
//! fastest plain semicircle that keeps every band.

use nalgebra::Vector3;
use serde::Serialize;

use super::guess::start_state;
use super::{GoalLines, Plan, PlanProblem};
use crate::disc::Grid;
use crate::model::CableModel;
use crate::motion::{Leg, LegPath, TowMotion};
use crate::sim::{self, Observer, SimSettings, StateView, StepRecord};

/// What a check measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckKind {
    /// Deepest constrained node against the band's deep edge, m.
    DepthDeep,
    /// Shallowest constrained node against the band's shallow edge, m.
    DepthShallow,
    /// Highest tow-point tension against its limit, N.
    TowTension,
    /// Least tension on the constrained nodes against the floor, N.
    LeastTension,
    /// Farthest constrained node from the new line at the end, m.
    ArrayOnLine,
    /// Tail depth at the end against the steady tow's, m.
    SteadyTailDepth,
    /// The vessel's final heading against the goal's, degrees.
    FinalHeading,
    /// The vessel's final cross-track offset against the goal's, m.
    FinalOffset,
}

impl CheckKind {
    /// Its name in files (`depth_deep`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::DepthDeep => "depth_deep",
            Self::DepthShallow => "depth_shallow",
            Self::TowTension => "tow_tension",
            Self::LeastTension => "least_tension",
            Self::ArrayOnLine => "array_on_line",
            Self::SteadyTailDepth => "steady_tail_depth",
            Self::FinalHeading => "final_heading",
            Self::FinalOffset => "final_offset",
        }
    }

    /// The unit of its limit, value and margin.
    pub fn unit(self) -> &'static str {
        match self {
            Self::TowTension | Self::LeastTension => "N",
            Self::FinalHeading => "deg",
            _ => "m",
        }
    }
}

/// One checked limit: `margin` is how far inside it the value stayed (negative: missed).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// What was checked.
    pub name: CheckKind,
    /// The limit.
    pub limit: f64,
    /// The value the check measured.
    pub value: f64,
    /// The distance inside the limit (negative: outside).
    pub margin: f64,
    /// `margin >= 0`.
    pub passed: bool,
}

impl Check {
    /// An upper limit: `value <= limit`.
    fn at_most(name: CheckKind, value: f64, limit: f64) -> Self {
        let margin = limit - value;
        Self { name, limit, value, margin, passed: margin >= 0.0 }
    }

    /// A lower limit: `value >= limit`.
    fn at_least(name: CheckKind, value: f64, limit: f64) -> Self {
        let margin = value - limit;
        Self { name, limit, value, margin, passed: margin >= 0.0 }
    }
}

/// The vessel's final heading within this of the goal's, degrees (the plan's heading is exact;
/// this catches a check that did not fly the plan).
pub(crate) const HEADING_TOL_DEG: f64 = 0.1;

/// The vessel's final offset within this of the goal's, m.
pub(crate) const OFFSET_TOL_M: f64 = 1.0;

/// The check's extremes over time: at every check step.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CheckSeries {
    /// Time, s.
    pub t: Vec<f64>,
    /// Shallowest constrained node, m.
    pub shallowest_m: Vec<f64>,
    /// Deepest constrained node, m.
    pub deepest_m: Vec<f64>,
    /// Tow-point tension, N.
    pub tow_tension_n: Vec<f64>,
}

/// The forward simulator's check of a plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// The simulation completed and every check passed.
    pub passed: bool,
    /// Every band and end condition: limit, value, margin, passed.
    pub checks: Vec<Check>,
    /// How far the constrained nodes went outside the depth band (0 if inside), m.
    pub max_depth_violation_m: f64,
    /// How far the tensions went outside their bands (0 if inside), N.
    pub max_tension_violation_n: f64,
    /// Deepest constrained node, m.
    pub deepest_m: f64,
    /// Shallowest constrained node, m.
    pub shallowest_m: f64,
    /// Margin to the deepest edge of the band (negative: violated), m.
    pub depth_margin_deep_m: f64,
    /// Margin to the shallowest edge of the band (negative: violated), m.
    pub depth_margin_shallow_m: f64,
    /// Highest tension at the tow point, N.
    pub max_tow_tension_n: f64,
    /// Least tension on the constrained nodes (every node of the check grid, the tail end
    /// included), N.
    pub min_tension_n: f64,
    /// Final heading error, degrees.
    pub heading_error_deg: f64,
    /// Final cross-track error of the vessel, m.
    pub offset_error_m: f64,
    /// Farthest constrained node from the new line at the end, m.
    pub array_off_line_m: f64,
    /// Tail depth at the end minus the steady tow's at the final speed, m.
    pub steady_tail_depth_error_m: f64,
    /// Tow tension at the end minus the steady tow's, N.
    pub steady_tow_tension_error_n: f64,
    /// How the check's simulation ended.
    pub simulation: crate::sim::RunEnd,
    /// Check grid: segments and time step, s.
    pub segments: usize,
    /// Time step of the check, s.
    pub time_step_s: f64,
    /// The least and greatest scope the check flew, m, when the winch moves (the planned
    /// scope: the drum flies its plan in every world).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scope_m: Option<[f64; 2]>,
    /// The extremes over time, for the plot.
    #[serde(skip)]
    pub series: CheckSeries,
    /// The cable's shape at evenly spaced times (at most [`CHECK_FRAMES`]), for the report.
    #[serde(skip)]
    pub frames: Vec<crate::sim::Shape>,
    /// The constrained section as distances from the tail, m: `[nearest, farthest]`.
    #[serde(skip)]
    pub constrained_from_tail_m: [f64; 2],
}

/// The section under the depth band as distances from the tail, m `[nearest, farthest]` (on
/// the planning grid; the same material whatever the scope, as the sections behind the first
/// keep their length).
pub fn constrained_from_tail_m(problem: &PlanProblem) -> [f64; 2] {
    let g = Grid::new(&problem.model, problem.segments);
    let length = g.s.last().copied().unwrap_or(0.0);
    [length - g.s[problem.bands.depth_nodes[1]], length - g.s[problem.bands.depth_nodes[0]]]
}

/// The most shapes a plan's check keeps for its report.
pub const CHECK_FRAMES: usize = 240;

impl Verification {
    /// The checks that failed.
    pub fn failed(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| !c.passed)
    }
}

/// Extremes over the constrained arc lengths at every step, and the array's distance from
/// the new line.
pub(crate) struct BandWatch {
    s_range: [f64; 2],
    line: Line,
    pub(crate) deepest: f64,
    pub(crate) shallowest: f64,
    pub(crate) min_tension: f64,
    pub(crate) max_tow: f64,
    /// `(t, farthest constrained node from the line)` at every step.
    pub(crate) off_line: Vec<(f64, f64)>,
    tail_depth: f64,
    tow_tension: f64,
    /// The least and greatest scope seen, with a winch.
    scope: Option<[f64; 2]>,
    series: CheckSeries,
}

/// A new line: points with cross-track `offset` from the start, along `normal`.
#[derive(Clone, Copy, Debug)]
struct Line {
    origin: Vector3<f64>,
    normal: Vector3<f64>,
    offset: f64,
}

impl Line {
    fn of(problem: &PlanProblem, offset: f64) -> Self {
        let h0 = problem.start.heading_deg.to_radians();
        Self {
            origin: Vector3::new(problem.start.x, problem.start.y, 0.0),
            normal: Vector3::new(h0.cos(), -h0.sin(), 0.0),
            offset,
        }
    }

    fn distance(&self, p: &Vector3<f64>) -> f64 {
        ((p - self.origin).dot(&self.normal) - self.offset).abs()
    }
}

impl BandWatch {
    pub(crate) fn new(problem: &PlanProblem, lines: &GoalLines) -> Self {
        let plan_grid = Grid::new(&problem.model, problem.segments);
        let s_range = [plan_grid.s[problem.bands.depth_nodes[0]], plan_grid.s[problem.bands.depth_nodes[1]]];
        Self {
            s_range,
            line: Line::of(problem, lines.array_offset_m),
            deepest: f64::NEG_INFINITY,
            shallowest: f64::INFINITY,
            min_tension: f64::INFINITY,
            max_tow: f64::NEG_INFINITY,
            off_line: Vec::new(),
            tail_depth: f64::NAN,
            tow_tension: f64::NAN,
            scope: None,
            series: CheckSeries::default(),
        }
    }

    /// The largest violation of the bands: `(depth m, tension N)`.
    pub(crate) fn violations(&self, problem: &PlanProblem) -> (f64, f64) {
        let b = &problem.bands;
        let depth = (self.deepest - b.depth_m.deep).max(b.depth_m.shallow - self.shallowest).max(0.0);
        let tension = (self.max_tow - b.max_tow_tension_n).max(b.min_tension_n - self.min_tension).max(0.0);
        (depth, tension)
    }

    /// The depth band, the tow tension and the least tension, as checks.
    pub(crate) fn band_checks(&self, problem: &PlanProblem) -> Vec<Check> {
        let b = &problem.bands;
        let mut checks = vec![
            Check::at_most(CheckKind::DepthDeep, self.deepest, b.depth_m.deep),
            Check::at_least(CheckKind::DepthShallow, self.shallowest, b.depth_m.shallow),
            Check::at_most(CheckKind::TowTension, self.max_tow, b.max_tow_tension_n),
        ];
        if b.min_tension_n.is_finite() {
            checks.push(Check::at_least(CheckKind::LeastTension, self.min_tension, b.min_tension_n));
        }
        checks
    }

    /// The earliest time after which the array stays within `tol` of the line.
    fn on_line_from(&self, tol: f64) -> Option<f64> {
        let last_off = self.off_line.iter().rposition(|(_, d)| *d > tol);
        match last_off {
            None => self.off_line.first().map(|(t, _)| *t),
            Some(i) => self.off_line.get(i + 1).map(|(t, _)| *t),
        }
    }
}

impl Observer for BandWatch {
    fn on_step(&mut self, r: &StepRecord, s: &StateView<'_>) {
        let g = s.disc.grid();
        let mut off = 0.0f64;
        let (mut deep, mut shallow) = (f64::NEG_INFINITY, f64::INFINITY);
        for j in 0..g.nodes() {
            if g.s[j] >= self.s_range[0] - 1e-9 && g.s[j] <= self.s_range[1] + 1e-9 {
                let depth = -s.positions[j].z;
                deep = deep.max(depth);
                shallow = shallow.min(depth);
                self.deepest = self.deepest.max(depth);
                self.shallowest = self.shallowest.min(depth);
                self.min_tension = self.min_tension.min(s.disc.tension(s.y, j));
                off = off.max(self.line.distance(&s.positions[j]));
            }
        }
        self.off_line.push((r.t, off));
        self.series.t.push(r.t);
        self.series.deepest_m.push(deep);
        self.series.shallowest_m.push(shallow);
        self.series.tow_tension_n.push(r.tow_tension);
        self.max_tow = self.max_tow.max(r.tow_tension);
        self.tail_depth = -s.positions[g.nodes() - 1].z;
        self.tow_tension = r.tow_tension;
        if let Some(scope) = r.scope {
            let [lo, hi] = self.scope.unwrap_or([scope, scope]);
            self.scope = Some([lo.min(scope), hi.max(scope)]);
        }
    }
}

/// The bands of `problem` checked on the straight steady tow at `state`'s heading and speed
/// in `model`'s world, on a grid of `segments` (the simulator's initial steady tow; no time
/// is stepped): whether that world's straight run before or after a maneuver can keep them
/// at all. `Err`: the steady tow failed, and why.
pub(crate) fn straight_checks(
    problem: &PlanProblem,
    model: &CableModel,
    segments: usize,
    state: crate::motion::VesselState,
) -> Result<Vec<Check>, String> {
    let mut watch = BandWatch::new(problem, &GoalLines::new(problem.goal.offset_m, [0.0, 0.0]));
    let settings = SimSettings { duration: 0.0, output_interval: 1.0, ..Default::default() };
    let path = LegPath::new(state, &[]);
    let run = sim::simulate(model, &path, &settings, segments, &mut [&mut watch]);
    match run.failure {
        Some(f) => Err(f.reason),
        None => Ok(watch.band_checks(problem)),
    }
}

/// Tail depth and tow tension of the steady tow at `speed` on the check model.
fn steady_reference(model: &CableModel, segments: usize, heading_deg: f64, speed: f64) -> Option<(f64, f64)> {
    let start = crate::motion::VesselState {
        x: 0.0,
        y: 0.0,
        vx: 0.0,
        vy: 0.0,
        heading_deg,
        speed,
        turn_rate_deg_s: 0.0,
        heave: 0.0,
        vz: 0.0,
    };
    let path = LegPath::new(start, &[]);
    let run = sim::steady_tow(model, &path, &SimSettings::default(), segments);
    let rec = run.records.first()?;
    Some((rec.tail_depth, rec.tow_tension))
}

/// Re-simulates a plan with the forward simulator on a grid of `segments` at time step `dt`
/// (the vessel flies the plan's track exactly, [`crate::motion::KnotPath`] through its knots,
/// and the drum its scope), and measures the margins of every band and end condition. The
/// simulator's damping is the scenes' default for the model (`rho_infinity` 0.3 with bending,
/// 0.8 without); [`verify_with`] takes it from the check's scene.
pub fn verify(plan: &Plan, problem: &PlanProblem, model: &CableModel, segments: usize, dt: f64) -> Verification {
    let rho = sim::default_rho_infinity(model.has(crate::model::Effect::Bending));
    verify_with(plan, problem, model, segments, dt, rho)
}

/// [`verify`] with generalized-alpha's high-frequency spectral radius `rho_infinity`.
pub fn verify_with(
    plan: &Plan,
    problem: &PlanProblem,
    model: &CableModel,
    segments: usize,
    dt: f64,
    rho_infinity: f64,
) -> Verification {
    let motion = plan.motion();
    verify_motion(
        motion.as_ref(),
        plan.duration(),
        problem,
        &plan.lines,
        model,
        segments,
        dt,
        rho_infinity,
        CHECK_FRAMES,
    )
}

/// The checks of [`verify_with`] for any tow-point motion over `duration`: what a plan's check
/// scene gives, also in a perturbed world (the Monte Carlo ensemble, [`crate::ensemble`]),
/// keeping at most `frames` shapes (none with 0).
#[allow(clippy::too_many_arguments)]
pub(crate) fn verify_motion(
    motion: &dyn TowMotion,
    duration: f64,
    problem: &PlanProblem,
    lines: &GoalLines,
    model: &CableModel,
    segments: usize,
    dt: f64,
    rho_infinity: f64,
    frames: usize,
) -> Verification {
    let settings =
        SimSettings { time_step: dt, duration, output_interval: duration.max(dt), rho_infinity, ..Default::default() };
    let mut watch = BandWatch::new(problem, lines);
    let mut shapes = sim::Frames::new(duration, frames);
    let mut observers: Vec<&mut dyn sim::Observer> = vec![&mut watch];
    if frames > 0 {
        observers.push(&mut shapes);
    }
    let run = sim::simulate(model, motion, &settings, segments, &mut observers);
    let (depth_violation, tension_violation) = watch.violations(problem);
    let end = motion.state(duration);
    let line = Line::of(problem, lines.vessel_offset_m);
    let heading_error = crate::angle::signed_deg(end.heading_deg - problem.goal.heading_deg).abs();
    let completed = run.status == sim::Status::Completed;
    // The steady tow the end is measured against is in the current of the end, on the scope
    // of the end.
    let mut at_end = model.frozen_at(duration);
    if let (Some(reel), Some(first)) = (motion.reel(duration), at_end.sections.first_mut()) {
        first.length = reel.scope;
    }
    let steady = steady_reference(&at_end, segments, problem.goal.heading_deg, problem.goal.speed_m_s);
    let (tail_err, tow_err) = match steady {
        Some((d, t)) if completed => (watch.tail_depth - d, watch.tow_tension - t),
        _ => (f64::NAN, f64::NAN),
    };
    let b = &problem.bands;
    let g = &problem.goal;
    let offset_error = line.distance(&Vector3::new(end.x, end.y, 0.0));
    let array_off_line = watch.off_line.last().map(|x| x.1).unwrap_or(f64::NAN);
    let mut checks = watch.band_checks(problem);
    if let Some(tol) = g.array_on_line_m {
        checks.push(Check::at_most(CheckKind::ArrayOnLine, array_off_line, tol));
    }
    if let Some(tol) = g.steady_depth_m {
        checks.push(Check::at_most(CheckKind::SteadyTailDepth, tail_err.abs(), tol));
    }
    checks.push(Check::at_most(CheckKind::FinalHeading, heading_error, HEADING_TOL_DEG));
    checks.push(Check::at_most(CheckKind::FinalOffset, offset_error, OFFSET_TOL_M));
    // A NaN (a run that did not complete) fails its check.
    checks.iter_mut().for_each(|c| c.passed = c.passed && c.value.is_finite());
    Verification {
        passed: completed && checks.iter().all(|c| c.passed),
        checks,
        max_depth_violation_m: depth_violation,
        max_tension_violation_n: tension_violation,
        deepest_m: watch.deepest,
        shallowest_m: watch.shallowest,
        depth_margin_deep_m: b.depth_m.deep - watch.deepest,
        depth_margin_shallow_m: watch.shallowest - b.depth_m.shallow,
        max_tow_tension_n: watch.max_tow,
        min_tension_n: watch.min_tension,
        heading_error_deg: heading_error,
        offset_error_m: offset_error,
        array_off_line_m: array_off_line,
        steady_tail_depth_error_m: tail_err,
        steady_tow_tension_error_n: tow_err,
        simulation: crate::sim::RunEnd::of(&run),
        segments,
        time_step_s: dt,
        scope_m: watch.scope,
        constrained_from_tail_m: constrained_from_tail_m(problem),
        series: watch.series,
        frames: if frames > 0 { shapes.into_shapes() } else { Vec::new() },
    }
}

/// A plain semicircle (constant turn rate at constant speed) run through the simulator.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Semicircle {
    /// Speed in the turn, m/s.
    pub speed_m_s: f64,
    /// Whether every band held.
    pub passed: bool,
    /// Largest depth violation, m.
    pub depth_violation_m: f64,
    /// Largest tension violation, N.
    pub tension_violation_n: f64,
    /// Deepest constrained node, m.
    pub deepest_m: f64,
    /// Shallowest constrained node, m.
    pub shallowest_m: f64,
    /// Time from the start until the array is back on the new line (every constrained node
    /// within the tolerance from then on), s; `None` if it never is within the run.
    pub on_line_s: Option<f64>,
}

/// Simulates the plain semicircle at `speed`: the speed change to it at the largest
/// acceleration, the constant-rate half turn onto the new line, the speed change to the goal
/// speed, then straight; measures the bands and when the array is within `tol` of the line.
pub fn semicircle(
    problem: &PlanProblem,
    model: &CableModel,
    segments: usize,
    dt: f64,
    speed: f64,
    tol: f64,
) -> Semicircle {
    let start = start_state(problem);
    let a = problem.limits.accel_m_s2;
    let mut legs = Vec::new();
    if (speed - start.speed).abs() > 1e-9 {
        legs.push(Leg::Speed { accel: a * (speed - start.speed).signum(), duration: (speed - start.speed).abs() / a });
    }
    let radius = problem.goal.offset_m.abs() / 2.0;
    let rate = (speed / radius).to_degrees() * problem.goal.offset_m.signum();
    legs.push(Leg::Turn { rate_deg_s: rate, duration: 180.0 / rate.abs() });
    let goal = problem.goal.speed_m_s;
    if (goal - speed).abs() > 1e-9 {
        legs.push(Leg::Speed { accel: a * (goal - speed).signum(), duration: (goal - speed).abs() / a });
    }
    let path = LegPath::new(start, &legs);
    let duration = path.legs_end() + 3.0 * model.length() / goal;
    let settings = SimSettings { time_step: dt, duration, output_interval: duration, ..Default::default() };
    // The plain semicircle ends on the vessel's line: its array is judged on that line.
    let plain = GoalLines::new(problem.goal.offset_m, [0.0, 0.0]);
    let mut watch = BandWatch::new(problem, &plain);
    let run = sim::simulate(model, &path, &settings, segments, &mut [&mut watch]);
    let (dv, tv) = watch.violations(problem);
    let completed = run.status == sim::Status::Completed;
    Semicircle {
        speed_m_s: speed,
        passed: completed && dv == 0.0 && tv == 0.0,
        depth_violation_m: dv,
        tension_violation_n: tv,
        deepest_m: watch.deepest,
        shallowest_m: watch.shallowest,
        on_line_s: if completed { watch.on_line_from(tol) } else { None },
    }
}

/// The fastest plain semicircle that keeps every band: its speed found by bisection between
/// the least speed that holds (scanned upwards from the least speed of the limits) and the
/// greatest. `None` if no speed holds.
pub fn fastest_semicircle(
    problem: &PlanProblem,
    model: &CableModel,
    segments: usize,
    dt: f64,
    tol: f64,
) -> Option<Semicircle> {
    let [vmin, vmax] = problem.limits.speed_m_s;
    let radius = problem.goal.offset_m.abs() / 2.0;
    let vmax = vmax.min(problem.limits.turn_rate_rad_s() * radius);
    let run = |v: f64| semicircle(problem, model, segments, dt, v, tol);
    let top = run(vmax);
    if top.passed {
        return Some(top);
    }
    // The fastest passing speed of the coarse scan: from the top down, stopping at the first.
    let mut ok = (0..8).rev().map(|i| vmin + (vmax - vmin) * i as f64 / 8.0).map(run).find(|s| s.passed)?;
    let mut hi = ok.speed_m_s + (vmax - vmin) / 8.0;
    for _ in 0..8 {
        let mid = 0.5 * (ok.speed_m_s + hi);
        let s = run(mid);
        if s.passed {
            ok = s;
        } else {
            hi = mid;
        }
    }
    Some(ok)
}
