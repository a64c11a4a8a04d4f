//! The forward simulator's check of a plan, and the naive baseline a plan must beat: the
//! fastest plain semicircle that keeps every band.

use nalgebra::Vector3;
use serde::Serialize;

use super::guess::start_state;
use super::{Plan, PlanProblem};
use crate::disc::Grid;
use crate::model::CableModel;
use crate::motion::{Leg, LegPath, SeriesPath, TowMotion};
use crate::sim::{self, Observer, SimSettings, StateView, StepRecord};

/// The forward simulator's check of a plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// Every band held and the simulation completed.
    pub passed: bool,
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
    /// The simulator's status.
    pub simulation: String,
    /// Check grid: segments and time step, s.
    pub segments: usize,
    /// Time step of the check, s.
    pub time_step_s: f64,
}

/// Extremes over the constrained arc lengths at every step, and the array's distance from
/// the new line.
struct BandWatch {
    s_range: [f64; 2],
    line: Line,
    deepest: f64,
    shallowest: f64,
    min_tension: f64,
    max_tow: f64,
    /// `(t, farthest constrained node from the line)` at every step.
    off_line: Vec<(f64, f64)>,
    tail_depth: f64,
    tow_tension: f64,
}

/// The new survey line: points with cross-track `offset` from the start, along `normal`.
#[derive(Clone, Copy, Debug)]
struct Line {
    origin: Vector3<f64>,
    normal: Vector3<f64>,
    offset: f64,
}

impl Line {
    fn of(problem: &PlanProblem) -> Self {
        let h0 = problem.start.heading_deg.to_radians();
        Self {
            origin: Vector3::new(problem.start.x, problem.start.y, 0.0),
            normal: Vector3::new(h0.cos(), -h0.sin(), 0.0),
            offset: problem.goal.offset_m,
        }
    }

    fn distance(&self, p: &Vector3<f64>) -> f64 {
        ((p - self.origin).dot(&self.normal) - self.offset).abs()
    }
}

impl BandWatch {
    fn new(problem: &PlanProblem) -> Self {
        let plan_grid = Grid::new(&problem.model, problem.segments);
        let s_range = [plan_grid.s[problem.bands.depth_nodes[0]], plan_grid.s[problem.bands.depth_nodes[1]]];
        Self {
            s_range,
            line: Line::of(problem),
            deepest: f64::NEG_INFINITY,
            shallowest: f64::INFINITY,
            min_tension: f64::INFINITY,
            max_tow: f64::NEG_INFINITY,
            off_line: Vec::new(),
            tail_depth: f64::NAN,
            tow_tension: f64::NAN,
        }
    }

    /// The largest violation of the bands: `(depth m, tension N)`.
    fn violations(&self, problem: &PlanProblem) -> (f64, f64) {
        let b = &problem.bands;
        let depth = (self.deepest - b.depth_m[1]).max(b.depth_m[0] - self.shallowest).max(0.0);
        let tension = (self.max_tow - b.max_tow_tension_n).max(b.min_tension_n - self.min_tension).max(0.0);
        (depth, tension)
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
        for j in 0..g.nodes() {
            if g.s[j] >= self.s_range[0] - 1e-9 && g.s[j] <= self.s_range[1] + 1e-9 {
                let depth = -s.positions[j].z;
                self.deepest = self.deepest.max(depth);
                self.shallowest = self.shallowest.min(depth);
                self.min_tension = self.min_tension.min(s.disc.tension(s.y, j));
                off = off.max(self.line.distance(&s.positions[j]));
            }
        }
        self.off_line.push((r.t, off));
        self.max_tow = self.max_tow.max(r.tow_tension);
        self.tail_depth = -s.positions[g.nodes() - 1].z;
        self.tow_tension = r.tow_tension;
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
/// (the vessel follows the plan's positions and velocities), and measures the margins. The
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
    let samples: Vec<(f64, f64, f64)> = plan.t.iter().zip(&plan.vessel).map(|(t, v)| (*t, v[0], v[1])).collect();
    let vels: Vec<(f64, f64)> =
        plan.vessel.iter().map(|v| (v[3] * v[2].to_radians().sin(), v[3] * v[2].to_radians().cos())).collect();
    let motion = SeriesPath::with_velocities(&samples, &vels);
    let duration = plan.duration();
    let settings =
        SimSettings { time_step: dt, duration, output_interval: duration.max(dt), rho_infinity, ..Default::default() };
    let mut watch = BandWatch::new(problem);
    let run = sim::simulate(model, &motion, &settings, segments, &mut [&mut watch]);
    let (depth_violation, tension_violation) = watch.violations(problem);
    let end = motion.state(duration);
    let line = Line::of(problem);
    let heading_error = ((end.heading_deg - problem.goal.heading_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
    let completed = run.status == sim::Status::Completed;
    let steady = steady_reference(model, segments, problem.goal.heading_deg, problem.goal.speed_m_s);
    let (tail_err, tow_err) = match steady {
        Some((d, t)) if completed => (watch.tail_depth - d, watch.tow_tension - t),
        _ => (f64::NAN, f64::NAN),
    };
    let b = &problem.bands;
    Verification {
        passed: completed && depth_violation == 0.0 && tension_violation == 0.0,
        max_depth_violation_m: depth_violation,
        max_tension_violation_n: tension_violation,
        deepest_m: watch.deepest,
        shallowest_m: watch.shallowest,
        depth_margin_deep_m: b.depth_m[1] - watch.deepest,
        depth_margin_shallow_m: watch.shallowest - b.depth_m[0],
        max_tow_tension_n: watch.max_tow,
        min_tension_n: watch.min_tension,
        heading_error_deg: heading_error,
        offset_error_m: line.distance(&Vector3::new(end.x, end.y, 0.0)),
        array_off_line_m: watch.off_line.last().map(|x| x.1).unwrap_or(f64::NAN),
        steady_tail_depth_error_m: tail_err,
        steady_tow_tension_error_n: tow_err,
        simulation: match &run.failure {
            None => "completed".into(),
            Some(f) => format!("failed {f}"),
        },
        segments,
        time_step_s: dt,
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
    let mut watch = BandWatch::new(problem);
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
    let vmax = vmax.min(problem.limits.turn_rate_deg_s.to_radians() * radius);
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
