//! The SCP loop: reference, convex subproblem (Clarabel), penalised trust region, statuses.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::Vector3;
use serde::Serialize;

use crate::disc::{AnyDisc, Boundary, Grid, Levels, VarKind};
use crate::model::CableModel;
use crate::motion::{Leg, LegPath, TowMotion, VesselState};

/// The starting guess holds straight after its turn for this many cable lengths: long enough for
/// the array to settle behind the vessel, short enough to leave the SCP little to take back.
const SETTLE_LENGTHS: f64 = 1.5;

/// The time of the planner's starting guess: a constant-rate turn whose radius meets the offset,
/// then straight for [`SETTLE_LENGTHS`] cable lengths.
pub fn naive_time(problem: &PlanProblem) -> f64 {
    naive(problem).1
}

/// The starting guess's legs and total time: the turn at the start speed, then the speed
/// change at the largest acceleration, then straight for [`SETTLE_LENGTHS`] cable lengths.
fn naive(problem: &PlanProblem) -> (Vec<Leg>, f64) {
    let turn = (problem.goal.heading_deg - problem.start.heading_deg).rem_euclid(360.0);
    let (turn, sign) = if turn > 180.0 { (360.0 - turn, -1.0) } else { (turn, 1.0) };
    let v0 = problem.start.speed.max(problem.limits.speed_m_s[0]);
    let rate = (v0 / (problem.goal.offset_m.abs() / 2.0).max(1.0)).to_degrees().min(problem.limits.turn_rate_deg_s);
    let mut legs = Vec::new();
    let mut time = 0.0;
    if turn > 0.0 {
        legs.push(Leg::Turn { rate_deg_s: sign * rate, duration: turn / rate });
        time += turn / rate;
    }
    let dv = problem.goal.speed_m_s - v0;
    if dv.abs() > 1e-9 {
        let a = problem.limits.accel_m_s2;
        legs.push(Leg::Speed { accel: a * dv.signum(), duration: dv.abs() / a });
        time += dv.abs() / a;
    }
    let sigma = (time + SETTLE_LENGTHS * problem.model.length() / problem.goal.speed_m_s.max(v0))
        .clamp(problem.time_s[0], problem.time_s[1]);
    (legs, sigma)
}
use crate::sim::{self, Observer, SimSettings, StateView, StepRecord};

/// Limits of the tow vessel.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// `[min, max]` speed, m/s.
    pub speed_m_s: [f64; 2],
    /// Largest turn rate, deg/s.
    pub turn_rate_deg_s: f64,
    /// Largest acceleration, m/s^2.
    pub accel_m_s2: f64,
    /// Largest rate of change of the turn rate, deg/s^2.
    pub turn_accel_deg_s2: f64,
}

/// Where the maneuver must end.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Goal {
    /// Final compass heading, degrees.
    pub heading_deg: f64,
    /// Final cross-track offset of the vessel, to starboard of the initial course, m.
    pub offset_m: f64,
    /// Final speed, m/s.
    pub speed_m_s: f64,
    /// Steady at the end: every cable unknown changes over the last step by at most this
    /// fraction of its reference size.
    pub steady_tol: f64,
}

/// Depth and tension bands.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bands {
    /// `[min, max]` depth of the constrained nodes, m.
    pub depth_m: [f64; 2],
    /// First and last node (inclusive) under the depth band, on the planning grid.
    pub depth_nodes: [usize; 2],
    /// Largest tension at the tow point, N.
    pub max_tow_tension_n: f64,
    /// Least tension on the constrained nodes, N.
    pub min_tension_n: f64,
}

/// SCP settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScpSettings {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Converged when the scaled dynamics defect is below this ...
    pub defect_tol: f64,
    /// ... and the total time changed by less than this fraction.
    pub step_tol: f64,
    /// Weight of the virtual controls (exact L1 penalty).
    pub penalty: f64,
    /// Initial weight of the trust-region penalty.
    pub trust_weight: f64,
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self { max_iterations: 40, defect_tol: 1e-4, step_tol: 1e-3, penalty: 1e4, trust_weight: 1.0 }
    }
}

/// A planning problem on its grid.
#[derive(Clone, Debug)]
pub struct PlanProblem {
    /// The cable model (reduced: tension and drag, optional added mass and extension).
    pub model: CableModel,
    /// Planning grid segments.
    pub segments: usize,
    /// Planning time steps `K`.
    pub steps: usize,
    /// `[min, max]` total time, s (equal for a fixed horizon).
    pub time_s: [f64; 2],
    /// Initial vessel state.
    pub start: VesselState,
    /// The goal.
    pub goal: Goal,
    /// Vessel limits.
    pub limits: Limits,
    /// Bands.
    pub bands: Bands,
    /// SCP settings.
    pub scp: ScpSettings,
}

/// How a plan ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Defect and step below tolerance.
    Converged,
    /// The subproblem stopped making progress.
    Stalled,
    /// The iteration limit was reached.
    IterationLimit,
    /// The constraints cannot all be met.
    Infeasible {
        /// The constraint that cannot be met.
        constraint: String,
        /// By how much (in its units) at the best iterate.
        by: f64,
    },
}

/// One SCP iteration, for progress and `iterations.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterRecord {
    /// Iteration, from 1.
    pub iteration: usize,
    /// Total time of the candidate, s.
    pub time_s: f64,
    /// Scaled dynamics defect of the candidate.
    pub defect: f64,
    /// Largest virtual control in the subproblem's solution.
    pub virtual_control: f64,
    /// Trust-region weight used.
    pub trust_weight: f64,
    /// Clarabel's status.
    pub subproblem: String,
    /// Subproblem solve time, s.
    pub solve_time_s: f64,
    /// Whether the candidate became the reference.
    pub accepted: bool,
}

impl std::fmt::Display for IterRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "iter {:2}  time {:8.1} s  defect {:8.2e}  virtual {:8.2e}  trust {:8.2e}  {} ({:.2} s){}",
            self.iteration,
            self.time_s,
            self.defect,
            self.virtual_control,
            self.trust_weight,
            self.subproblem,
            self.solve_time_s,
            if self.accepted { "" } else { "  rejected" }
        )
    }
}

/// Hooks into the SCP loop.
pub trait PlanObserver {
    /// After each iteration.
    fn on_iter(&mut self, _record: &IterRecord) {}
}

/// A plan: the vessel trajectory and the predicted cable states at the planning steps.
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    /// How it ended.
    pub status: PlanStatus,
    /// Times, s.
    pub t: Vec<f64>,
    /// Vessel `(x, y, heading_deg, speed)` at each time.
    pub vessel: Vec<[f64; 4]>,
    /// `(turn rate deg/s, acceleration m/s^2)` over each step.
    pub controls: Vec<[f64; 2]>,
    /// Predicted depth of the deepest and shallowest constrained node, m, at each time.
    pub depth_range: Vec<[f64; 2]>,
    /// Predicted tension at the tow point, N, at each time.
    pub tow_tension: Vec<f64>,
    /// The iterations.
    pub iterations: Vec<IterRecord>,
    /// Cable states at each time (planning grid).
    #[serde(skip)]
    pub states: Vec<Vec<f64>>,
}

/// Variable layout of the subproblem.
#[derive(Clone, Copy, Debug)]
struct Layout {
    ny: usize,
    k: usize,
}

impl Layout {
    fn y(&self, k: usize) -> usize {
        (k - 1) * self.ny
    }
    fn s(&self, k: usize) -> usize {
        self.k * self.ny + (k - 1) * 4
    }
    fn c(&self, k: usize) -> usize {
        self.k * self.ny + 4 * self.k + 2 * k
    }
    fn sigma(&self) -> usize {
        self.k * self.ny + 6 * self.k
    }
    fn nu(&self, k: usize, minus: bool) -> usize {
        self.sigma() + 1 + k * self.ny + if minus { self.k * self.ny } else { 0 }
    }
    fn n(&self) -> usize {
        self.sigma() + 1 + 2 * self.k * self.ny
    }
}

/// Records the cable state at every step of a simulation.
struct Capture(Vec<Vec<f64>>);

impl Observer for Capture {
    fn on_step(&mut self, _r: &StepRecord, s: &StateView<'_>) {
        self.0.push(s.y.to_vec());
    }
}

/// The reference: fixed start, and the decision variables.
#[derive(Clone, Debug)]
struct Reference {
    y0: Vec<f64>,
    s0: [f64; 4],
    x: Vec<f64>,
}

/// Linear rows collected for Clarabel: `A x + s = b`.
#[derive(Default)]
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    /// Adds a row `sum coef x <= / = rhs` (scaled later, with the columns); `_what` names the
    /// row for the reader.
    fn push(&mut self, coefs: &[(usize, f64)], rhs: f64, _what: &'static str) {
        let r = self.b.len();
        for &(j, v) in coefs {
            if v != 0.0 {
                self.i.push(r);
                self.j.push(j);
                self.v.push(v);
            }
        }
        self.b.push(rhs);
    }
}

fn vel(psi: f64, v: f64) -> Vector3<f64> {
    Vector3::new(v * psi.sin(), v * psi.cos(), 0.0)
}

/// The planner: owns the grid and the reference, does one SCP iteration at a time.
pub struct Planner<'a> {
    problem: &'a PlanProblem,
    disc: AnyDisc,
    lay: Layout,
    scale: Vec<f64>,
    reference: Reference,
    trust_weight: f64,
}

impl<'a> Planner<'a> {
    /// Sets up the planner from the naive maneuver: a constant-rate turn onto the goal heading,
    /// at the start speed, with the radius that meets the goal's offset, then straight for
    /// [`SETTLE_LENGTHS`] cable lengths ([`naive_time`]).
    pub fn new(problem: &'a PlanProblem) -> Result<Self, String> {
        if problem.model.is_full() {
            return Err("planning with the complete model is not available yet: plan with the reduced model".into());
        }
        let model = &problem.model;
        let disc = AnyDisc::new(model, Grid::new(model, problem.segments));
        let k = problem.steps;
        let ny = disc.n();
        let lay = Layout { ny, k };
        let start = problem.start;
        let v0 = start.speed.max(problem.limits.speed_m_s[0]);
        let (legs, sigma) = naive(problem);
        let motion = LegPath::new(VesselState { speed: v0, ..start }, &legs);
        let dt = sigma / k as f64;
        let settings = SimSettings {
            time_step: dt,
            duration: sigma,
            output_interval: sigma,
            rho_infinity: 1.0,
            ..Default::default()
        };
        let mut cap = Capture(Vec::new());
        let run = sim::simulate(model, &motion, &settings, problem.segments, &mut [&mut cap]);
        if run.status != sim::Status::Completed {
            return Err(format!("the naive maneuver could not be simulated: {:?}", run.failure));
        }
        let mut x = vec![0.0; lay.n()];
        for kk in 1..=k {
            x[lay.y(kk)..lay.y(kk) + ny].copy_from_slice(&cap.0[kk]);
            let s = motion.state(kk as f64 * dt);
            x[lay.s(kk)..lay.s(kk) + 4].copy_from_slice(&[s.x, s.y, s.heading_deg.to_radians(), s.speed]);
        }
        for kk in 0..k {
            let s = motion.state((kk as f64 + 0.5) * dt);
            x[lay.c(kk)] = s.turn_rate_deg_s.to_radians();
        }
        x[lay.sigma()] = sigma;
        let t_ref = cap.0[0]
            .iter()
            .enumerate()
            .filter(|(j, _)| disc.var_kind(*j) == VarKind::Force)
            .fold(1.0f64, |m, (_, v)| m.max(v.abs()));
        let mut scale = vec![1.0; lay.n()];
        for kk in 1..=k {
            for j in 0..ny {
                scale[lay.y(kk) + j] = match disc.var_kind(j) {
                    VarKind::Force => t_ref,
                    VarKind::Speed => 1.0,
                    VarKind::Length => model.length(),
                    _ => 1.0,
                };
            }
            scale[lay.s(kk)..lay.s(kk) + 4].copy_from_slice(&[100.0, 100.0, 0.1, 0.5]);
        }
        for kk in 0..k {
            scale[lay.c(kk)] = 0.005;
            scale[lay.c(kk) + 1] = 0.01;
        }
        scale[lay.sigma()] = 100.0;
        let s0 = [start.x, start.y, start.heading_deg.to_radians(), v0];
        Ok(Self {
            problem,
            disc,
            lay,
            scale,
            reference: Reference { y0: cap.0[0].clone(), s0, x },
            trust_weight: problem.scp.trust_weight,
        })
    }

    fn y<'b>(&self, r: &'b Reference, k: usize) -> &'b [f64] {
        if k == 0 {
            &r.y0
        } else {
            &r.x[self.lay.y(k)..self.lay.y(k) + self.lay.ny]
        }
    }

    fn s(&self, r: &Reference, k: usize) -> [f64; 4] {
        if k == 0 {
            r.s0
        } else {
            let o = self.lay.s(k);
            [r.x[o], r.x[o + 1], r.x[o + 2], r.x[o + 3]]
        }
    }

    fn boundary(&self, s: [f64; 4]) -> Boundary {
        Boundary::new(vel(s[2], s[3]), -self.problem.model.tow_depth)
    }

    /// Scaled nonlinear defect of a reference: cable dynamics (relative to each row's size) and
    /// vessel kinematics.
    fn defect(&self, r: &Reference) -> f64 {
        let (lay, k) = (self.lay, self.lay.k);
        let dt = r.x[lay.sigma()] / k as f64;
        let mut worst = 0.0f64;
        let mut res = vec![0.0; lay.ny];
        for kk in 0..k {
            let (y0, y1) = (self.y(r, kk), self.y(r, kk + 1));
            let ym: Vec<f64> = y0.iter().zip(y1).map(|(a, b)| 0.5 * (a + b)).collect();
            let yd: Vec<f64> = y0.iter().zip(y1).map(|(a, b)| (b - a) / dt).collect();
            self.disc.assemble(
                &self.problem.model,
                y1,
                &ym,
                &yd,
                self.boundary(self.s(r, kk + 1)),
                Levels { cy: 0.5, cd: 1.0 / dt },
                &mut res,
                None,
            );
            worst = worst.max(res.iter().fold(0.0f64, |m, v| m.max(v.abs())));
            let (a, b) = (self.s(r, kk), self.s(r, kk + 1));
            let c = [r.x[lay.c(kk)], r.x[lay.c(kk) + 1]];
            let kin = [
                b[0] - a[0] - 0.5 * dt * (a[3] * a[2].sin() + b[3] * b[2].sin()),
                b[1] - a[1] - 0.5 * dt * (a[3] * a[2].cos() + b[3] * b[2].cos()),
                b[2] - a[2] - dt * c[0],
                b[3] - a[3] - dt * c[1],
            ];
            worst = worst.max(kin[0].abs().max(kin[1].abs()) / 10.0).max(kin[2].abs() * 10.0).max(kin[3].abs());
        }
        worst
    }

    /// How far a reference leaves its bands (depth in units of 10 m, tension in units of 1 kN):
    /// the nonconvex constraints enter the merit with the defect, so a step that mends them is
    /// worth taking.
    fn band_violation(&self, r: &Reference) -> f64 {
        let p = self.problem;
        let AnyDisc::Reduced(d) = &self.disc else { unreachable!("reduced model only") };
        let mut worst = 0.0f64;
        for kk in 1..=self.lay.k {
            let y = self.y(r, kk);
            for j in p.bands.depth_nodes[0]..=p.bands.depth_nodes[1] {
                let (depth, _) = self.depth_and_gradient(y, j);
                worst = worst.max((depth - p.bands.depth_m[1]) / 10.0).max((p.bands.depth_m[0] - depth) / 10.0);
                worst = worst.max((p.bands.min_tension_n - d.tension(y, j)) / 1000.0);
            }
            worst = worst.max((d.tension(y, 0) - p.bands.max_tow_tension_n) / 1000.0);
        }
        worst.max(0.0)
    }

    /// Depth of every node of `y` and its gradient with respect to `y` for node `j`.
    fn depth_and_gradient(&self, y: &[f64], j: usize) -> (f64, Vec<(usize, f64)>) {
        let AnyDisc::Reduced(d) = &self.disc else { unreachable!("reduced model only") };
        let model = &self.problem.model;
        let mut depth = model.tow_depth;
        let mut grad: Vec<(usize, f64)> = Vec::new();
        for i in 0..j {
            let sec = &model.sections[d.grid.cell_section[i]];
            let h = d.grid.s[i + 1] - d.grid.s[i];
            for node in [i, i + 1] {
                let (e, de) = crate::model::reduced::stretch(sec, d.tension(y, node));
                let qz = d.q(y, node).z;
                depth -= 0.5 * h * e * qz;
                grad.push((node * d.nv + crate::disc::var::Q + 2, -0.5 * h * e));
                grad.push((node * d.nv + crate::disc::var::T, -0.5 * h * de * qz));
            }
        }
        (depth, grad)
    }

    /// Builds and solves the subproblem about the reference; returns the candidate.
    fn subproblem(&self) -> Result<(Reference, String, f64, f64), String> {
        let p = self.problem;
        let lay = self.lay;
        let (k, ny) = (lay.k, lay.ny);
        let r = &self.reference;
        let sigma = r.x[lay.sigma()];
        let dt = sigma / k as f64;
        let mut eq = Rows::default();
        let mut ineq = Rows::default();
        // Cable dynamics with virtual controls.
        for kk in 0..k {
            let (y0, y1) = (self.y(r, kk), self.y(r, kk + 1));
            let s1 = self.s(r, kk + 1);
            let step = self.disc.box_step(&p.model, y0, y1, dt, self.boundary(s1));
            let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ny];
            for (i, j, v) in step.d_new.triplets() {
                rows[i].push((lay.y(kk + 1) + j, v));
            }
            if kk > 0 {
                for (i, j, v) in step.d_old.triplets() {
                    rows[i].push((lay.y(kk) + j, v));
                }
            }
            for (i, row) in rows.iter_mut().enumerate() {
                row.push((lay.sigma(), step.d_dt[i] / k as f64));
            }
            // Tow-point velocity rows: R = u0 - v(heading, speed).
            let (psi, v) = (s1[2], s1[3]);
            let dpsi = [-v * psi.cos(), v * psi.sin(), 0.0];
            let dv = [-psi.sin(), -psi.cos(), 0.0];
            for c in 0..3 {
                rows[c].push((lay.s(kk + 1) + 2, dpsi[c]));
                rows[c].push((lay.s(kk + 1) + 3, dv[c]));
            }
            for (i, row) in rows.iter_mut().enumerate() {
                // Virtual controls in the row's own scale: after equilibration they enter with
                // coefficient one, so the penalty weighs every row alike.
                row.push((lay.nu(kk, false) + i, 1.0));
                row.push((lay.nu(kk, true) + i, -1.0));
                eq.push(row, -step.residual[i], "cable dynamics");
            }
        }
        // Vessel kinematics (trapezoidal), linearised.
        for kk in 0..k {
            let (a, b) = (self.s(r, kk), self.s(r, kk + 1));
            let c = [r.x[lay.c(kk)], r.x[lay.c(kk) + 1]];
            let sa = |o: usize| if kk == 0 { None } else { Some(lay.s(kk) + o) };
            let sb = |o: usize| lay.s(kk + 1) + o;
            let fx = b[0] - a[0] - 0.5 * dt * (a[3] * a[2].sin() + b[3] * b[2].sin());
            let fy = b[1] - a[1] - 0.5 * dt * (a[3] * a[2].cos() + b[3] * b[2].cos());
            let mut row = vec![(sb(0), 1.0), (sb(2), -0.5 * dt * b[3] * b[2].cos()), (sb(3), -0.5 * dt * b[2].sin())];
            row.push((lay.sigma(), -0.5 / k as f64 * (a[3] * a[2].sin() + b[3] * b[2].sin())));
            if let (Some(x), Some(h), Some(v)) = (sa(0), sa(2), sa(3)) {
                row.extend([(x, -1.0), (h, -0.5 * dt * a[3] * a[2].cos()), (v, -0.5 * dt * a[2].sin())]);
            }
            eq.push(&row, -fx, "vessel kinematics");
            let mut row = vec![(sb(1), 1.0), (sb(2), 0.5 * dt * b[3] * b[2].sin()), (sb(3), -0.5 * dt * b[2].cos())];
            row.push((lay.sigma(), -0.5 / k as f64 * (a[3] * a[2].cos() + b[3] * b[2].cos())));
            if let (Some(x), Some(h), Some(v)) = (sa(1), sa(2), sa(3)) {
                row.extend([(x, -1.0), (h, 0.5 * dt * a[3] * a[2].sin()), (v, -0.5 * dt * a[2].cos())]);
            }
            eq.push(&row, -fy, "vessel kinematics");
            for (o, ci) in [(2usize, 0usize), (3, 1)] {
                let f = b[o] - a[o] - dt * c[ci];
                let mut row = vec![(sb(o), 1.0), (lay.c(kk) + ci, -dt), (lay.sigma(), -c[ci] / k as f64)];
                if let Some(x) = sa(o) {
                    row.push((x, -1.0));
                }
                eq.push(&row, -f, "vessel kinematics");
            }
        }
        // Goal.
        let end = self.s(r, k);
        let h0 = p.start.heading_deg.to_radians();
        let (nx, nyv) = (h0.cos(), -h0.sin());
        let mut psi_goal = p.goal.heading_deg.to_radians();
        while psi_goal - end[2] > std::f64::consts::PI {
            psi_goal -= 2.0 * std::f64::consts::PI;
        }
        while end[2] - psi_goal > std::f64::consts::PI {
            psi_goal += 2.0 * std::f64::consts::PI;
        }
        eq.push(&[(lay.s(k) + 2, 1.0)], psi_goal - end[2], "final heading");
        eq.push(&[(lay.s(k) + 3, 1.0)], p.goal.speed_m_s - end[3], "final speed");
        let cross = (end[0] - r.s0[0]) * nx + (end[1] - r.s0[1]) * nyv;
        eq.push(&[(lay.s(k), nx), (lay.s(k) + 1, nyv)], p.goal.offset_m - cross, "final offset");
        eq.push(&[(lay.c(k - 1), 1.0)], -r.x[lay.c(k - 1)], "straight at the end");
        // Limits.
        let (vmin, vmax) = (p.limits.speed_m_s[0], p.limits.speed_m_s[1]);
        let rmax = p.limits.turn_rate_deg_s.to_radians();
        let jmax = p.limits.turn_accel_deg_s2.to_radians() * dt;
        for kk in 1..=k {
            let v = r.x[lay.s(kk) + 3];
            ineq.push(&[(lay.s(kk) + 3, 1.0)], vmax - v, "maximum speed");
            ineq.push(&[(lay.s(kk) + 3, -1.0)], v - vmin, "minimum speed");
        }
        for kk in 0..k {
            let (rr, a) = (r.x[lay.c(kk)], r.x[lay.c(kk) + 1]);
            ineq.push(&[(lay.c(kk), 1.0)], rmax - rr, "turn rate");
            ineq.push(&[(lay.c(kk), -1.0)], rmax + rr, "turn rate");
            ineq.push(&[(lay.c(kk) + 1, 1.0)], p.limits.accel_m_s2 - a, "acceleration");
            ineq.push(&[(lay.c(kk) + 1, -1.0)], p.limits.accel_m_s2 + a, "acceleration");
            if kk > 0 {
                let dr = rr - r.x[lay.c(kk - 1)];
                ineq.push(&[(lay.c(kk), 1.0), (lay.c(kk - 1), -1.0)], jmax - dr, "turn-rate change");
                ineq.push(&[(lay.c(kk), -1.0), (lay.c(kk - 1), 1.0)], jmax + dr, "turn-rate change");
            }
        }
        ineq.push(&[(lay.sigma(), 1.0)], p.time_s[1] - sigma, "horizon");
        ineq.push(&[(lay.sigma(), -1.0)], sigma - p.time_s[0], "horizon");
        // Bands, at every planning time.
        let AnyDisc::Reduced(d) = &self.disc else { unreachable!() };
        for kk in 1..=k {
            let y = self.y(r, kk);
            let o = lay.y(kk);
            for j in p.bands.depth_nodes[0]..=p.bands.depth_nodes[1] {
                let (depth, grad) = self.depth_and_gradient(y, j);
                let g: Vec<(usize, f64)> = grad.iter().map(|(c, v)| (o + c, *v)).collect();
                ineq.push(&g, p.bands.depth_m[1] - depth, "depth band (deepest)");
                let g: Vec<(usize, f64)> = grad.iter().map(|(c, v)| (o + c, -v)).collect();
                ineq.push(&g, depth - p.bands.depth_m[0], "depth band (shallowest)");
                let t = d.tension(y, j);
                ineq.push(&[(o + j * d.nv + crate::disc::var::T, -1.0)], t - p.bands.min_tension_n, "least tension");
            }
            let t0 = d.tension(y, 0);
            ineq.push(&[(o + crate::disc::var::T, 1.0)], p.bands.max_tow_tension_n - t0, "tow tension");
        }
        // Steady at the end.
        for j in 0..ny {
            let (a, b) = (self.y(r, k - 1)[j], self.y(r, k)[j]);
            let tol = p.goal.steady_tol * self.scale[lay.y(k) + j];
            ineq.push(&[(lay.y(k) + j, 1.0), (lay.y(k - 1) + j, -1.0)], tol - (b - a), "steady at the end");
            ineq.push(&[(lay.y(k) + j, -1.0), (lay.y(k - 1) + j, 1.0)], tol + (b - a), "steady at the end");
        }
        // Virtual controls are non-negative.
        for kk in 0..k {
            for i in 0..ny {
                ineq.push(&[(lay.nu(kk, false) + i, -1.0)], 0.0, "virtual control");
                ineq.push(&[(lay.nu(kk, true) + i, -1.0)], 0.0, "virtual control");
            }
        }
        // Objective: time, L1 penalty on the virtual controls, penalised trust region.
        let n = lay.n();
        let mut q = vec![0.0; n];
        q[lay.sigma()] = 1.0;
        for kk in 0..k {
            for i in 0..ny {
                q[lay.nu(kk, false) + i] = p.scp.penalty;
                q[lay.nu(kk, true) + i] = p.scp.penalty;
            }
        }
        // Solve in scaled deviations (each unknown in its reference size, so the trust penalty is
        // uniform), with every row equilibrated; virtual controls enter each row at unit size.
        let m_nu = lay.nu(0, false);
        let colscale = |c: usize| if c < m_nu { self.scale[c] } else { 1.0 };
        q[lay.sigma()] *= colscale(lay.sigma());
        let pdiag = vec![2.0 * self.trust_weight; m_nu];
        let colptr: Vec<usize> = (0..=n).map(|c| c.min(m_nu)).collect();
        let pm = CscMatrix::new(n, n, colptr, (0..m_nu).collect(), pdiag);
        let m_eq = eq.b.len();
        let (mut i, mut j, mut v) = (eq.i, eq.j, eq.v);
        i.extend(ineq.i.iter().map(|r| r + m_eq));
        j.extend(ineq.j);
        v.extend(ineq.v);
        let mut b = eq.b;
        b.extend(ineq.b);
        let mut rowmax = vec![0.0f64; b.len()];
        for t in 0..v.len() {
            if j[t] < m_nu {
                v[t] *= colscale(j[t]);
                rowmax[i[t]] = rowmax[i[t]].max(v[t].abs());
            }
        }
        for t in 0..v.len() {
            let m = if rowmax[i[t]] > 0.0 { rowmax[i[t]] } else { 1.0 };
            v[t] = if j[t] < m_nu { v[t] / m } else { v[t].signum() };
        }
        for (r, bb) in b.iter_mut().enumerate() {
            if rowmax[r] > 0.0 {
                *bb /= rowmax[r];
            }
        }
        let a = CscMatrix::new_from_triplets(b.len(), n, i, j, v);
        let cones = [SupportedConeT::ZeroConeT(m_eq), SupportedConeT::NonnegativeConeT(b.len() - m_eq)];
        let settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            direct_solve_method: "qdldl".into(),
            max_iter: 200,
            ..Default::default()
        };
        let start = Instant::now();
        let mut solver =
            DefaultSolver::new(&pm, &q, &a, &b, &cones, settings).map_err(|e| format!("subproblem setup: {e}"))?;
        solver.solve();
        let time = start.elapsed().as_secs_f64();
        let status = solver.solution.status;
        let name = format!("{status:?} in {} iterations", solver.solution.iterations);
        if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            return Err(name);
        }
        let delta = &solver.solution.x;
        let mut cand = r.clone();
        for jj in 0..lay.nu(0, false) {
            cand.x[jj] += delta[jj] * self.scale[jj];
        }
        let nu = (lay.nu(0, false)..n).fold(0.0f64, |m, jj| m.max(delta[jj].abs()));
        Ok((cand, name, time, nu))
    }

    /// Runs the SCP loop to a status.
    pub fn solve(mut self, observers: &mut [&mut dyn PlanObserver]) -> Plan {
        let p = self.problem;
        let mut records = Vec::new();
        let merit = |pl: &Planner<'_>, r: &Reference| {
            r.x[pl.lay.sigma()] + p.scp.penalty * (pl.defect(r) + pl.band_violation(r))
        };
        let mut best = merit(&self, &self.reference);
        let mut status = PlanStatus::IterationLimit;
        let mut stalls = 0;
        for it in 1..=p.scp.max_iterations {
            let rec = match self.subproblem() {
                Ok((cand, name, time, nu)) => {
                    let m = merit(&self, &cand);
                    let defect = self.defect(&cand);
                    let dsigma = (cand.x[self.lay.sigma()] - self.reference.x[self.lay.sigma()]).abs()
                        / self.reference.x[self.lay.sigma()];
                    // Ratio test: the subproblem predicts the change of time exactly (it is linear
                    // in sigma) and no defect; the merit says what happened.
                    let predicted = self.reference.x[self.lay.sigma()] - cand.x[self.lay.sigma()];
                    let actual = best - m;
                    let ratio = if predicted.abs() > 1e-9 {
                        actual / predicted
                    } else if actual >= 0.0 {
                        1.0
                    } else {
                        -1.0
                    };
                    let accepted = actual >= -1e-12 * best.abs();
                    let rec = IterRecord {
                        iteration: it,
                        time_s: cand.x[self.lay.sigma()],
                        defect,
                        virtual_control: nu,
                        trust_weight: self.trust_weight,
                        subproblem: name,
                        solve_time_s: time,
                        accepted,
                    };
                    if accepted {
                        best = m;
                        self.reference = cand;
                        if ratio > 0.75 {
                            self.trust_weight = (self.trust_weight / 2.0).max(1e-3);
                        } else if ratio < 0.25 {
                            self.trust_weight *= 2.0;
                        }
                        stalls = 0;
                        if defect < p.scp.defect_tol && dsigma < p.scp.step_tol {
                            status = PlanStatus::Converged;
                        }
                    } else {
                        self.trust_weight *= 4.0;
                        stalls += 1;
                    }
                    rec
                }
                Err(name) => {
                    self.trust_weight *= 4.0;
                    stalls += 1;
                    IterRecord {
                        iteration: it,
                        time_s: self.reference.x[self.lay.sigma()],
                        defect: self.defect(&self.reference),
                        virtual_control: f64::NAN,
                        trust_weight: self.trust_weight,
                        subproblem: name,
                        solve_time_s: 0.0,
                        accepted: false,
                    }
                }
            };
            for o in observers.iter_mut() {
                o.on_iter(&rec);
            }
            records.push(rec);
            if status == PlanStatus::Converged {
                break;
            }
            if stalls >= 6 {
                status = PlanStatus::Stalled;
                break;
            }
        }
        self.finish(status, records)
    }

    fn finish(self, mut status: PlanStatus, iterations: Vec<IterRecord>) -> Plan {
        let (lay, k) = (self.lay, self.lay.k);
        let r = &self.reference;
        let dt = r.x[lay.sigma()] / k as f64;
        let p = self.problem;
        let AnyDisc::Reduced(d) = &self.disc else { unreachable!() };
        let mut plan = Plan {
            status: PlanStatus::Stalled,
            t: Vec::new(),
            vessel: Vec::new(),
            controls: Vec::new(),
            depth_range: Vec::new(),
            tow_tension: Vec::new(),
            iterations,
            states: Vec::new(),
        };
        let mut worst_depth = 0.0f64;
        for kk in 0..=k {
            let y = self.y(r, kk).to_vec();
            let s = self.s(r, kk);
            plan.t.push(kk as f64 * dt);
            plan.vessel.push([s[0], s[1], s[2].to_degrees().rem_euclid(360.0), s[3]]);
            if kk < k {
                plan.controls.push([r.x[lay.c(kk)].to_degrees(), r.x[lay.c(kk) + 1]]);
            }
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for j in p.bands.depth_nodes[0]..=p.bands.depth_nodes[1] {
                let (depth, _) = self.depth_and_gradient(&y, j);
                lo = lo.min(depth);
                hi = hi.max(depth);
            }
            worst_depth = worst_depth.max(hi - p.bands.depth_m[1]).max(p.bands.depth_m[0] - lo);
            plan.depth_range.push([hi, lo]);
            plan.tow_tension.push(d.tension(&y, 0));
            plan.states.push(y);
        }
        let defect = self.defect(r);
        if status != PlanStatus::Converged && defect > 100.0 * p.scp.defect_tol {
            // The virtual controls could not be driven out: name what the dynamics could not meet.
            if worst_depth > 0.0 {
                status = PlanStatus::Infeasible { constraint: "depth band".into(), by: worst_depth };
            }
        }
        plan.status = status;
        plan
    }
}

/// The forward simulator's check of a plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// Every band held.
    pub passed: bool,
    /// How far the constrained nodes went outside the depth band (0 if inside), m.
    pub max_depth_violation_m: f64,
    /// How far the tensions went outside their bands (0 if inside), N.
    pub max_tension_violation_n: f64,
    /// Deepest constrained node, m.
    pub deepest_m: f64,
    /// Shallowest constrained node, m.
    pub shallowest_m: f64,
    /// Highest tension at the tow point, N.
    pub max_tow_tension_n: f64,
    /// Least tension on the constrained nodes, N.
    pub min_tension_n: f64,
    /// Final heading error, degrees.
    pub heading_error_deg: f64,
    /// Final cross-track error of the vessel, m.
    pub offset_error_m: f64,
    /// The simulator's status.
    pub simulation: String,
}

/// Extremes over the constrained arc lengths, recorded at every step.
struct BandWatch {
    s_range: [f64; 2],
    deepest: f64,
    shallowest: f64,
    min_tension: f64,
    max_tow: f64,
}

impl Observer for BandWatch {
    fn on_step(&mut self, r: &StepRecord, s: &StateView<'_>) {
        let g = s.disc.grid();
        for j in 0..g.nodes() {
            if g.s[j] >= self.s_range[0] - 1e-9 && g.s[j] <= self.s_range[1] + 1e-9 {
                let depth = -s.positions[j].z;
                self.deepest = self.deepest.max(depth);
                self.shallowest = self.shallowest.min(depth);
                self.min_tension = self.min_tension.min(s.disc.tension(s.y, j));
            }
        }
        self.max_tow = self.max_tow.max(r.tow_tension);
    }
}

/// Re-simulates a plan with the forward simulator on a grid of `segments` at time step `dt`
/// (the vessel follows the plan's positions and velocities), and measures the margins.
pub fn verify(plan: &Plan, problem: &PlanProblem, model: &CableModel, segments: usize, dt: f64) -> Verification {
    let samples: Vec<(f64, f64, f64)> = plan.t.iter().zip(&plan.vessel).map(|(t, v)| (*t, v[0], v[1])).collect();
    let vels: Vec<(f64, f64)> =
        plan.vessel.iter().map(|v| (v[3] * v[2].to_radians().sin(), v[3] * v[2].to_radians().cos())).collect();
    let motion = crate::motion::SeriesPath::with_velocities(&samples, &vels);
    let duration = *plan.t.last().unwrap_or(&0.0);
    let settings = SimSettings { time_step: dt, duration, output_interval: duration.max(dt), ..Default::default() };
    // The constrained nodes of the planning grid, as arc lengths.
    let plan_grid = Grid::new(&problem.model, problem.segments);
    let s_range = [plan_grid.s[problem.bands.depth_nodes[0]], plan_grid.s[problem.bands.depth_nodes[1]]];
    let mut watch = BandWatch {
        s_range,
        deepest: f64::NEG_INFINITY,
        shallowest: f64::INFINITY,
        min_tension: f64::INFINITY,
        max_tow: f64::NEG_INFINITY,
    };
    let run = sim::simulate(model, &motion, &settings, segments, &mut [&mut watch]);
    let b = &problem.bands;
    let depth_violation = (watch.deepest - b.depth_m[1]).max(b.depth_m[0] - watch.shallowest).max(0.0);
    let tension_violation = (watch.max_tow - b.max_tow_tension_n).max(b.min_tension_n - watch.min_tension).max(0.0);
    let end = motion.state(duration);
    let h0 = problem.start.heading_deg.to_radians();
    let cross = (end.x - problem.start.x) * h0.cos() - (end.y - problem.start.y) * h0.sin();
    let heading_error = ((end.heading_deg - problem.goal.heading_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
    let completed = run.status == sim::Status::Completed;
    Verification {
        passed: completed && depth_violation == 0.0 && tension_violation == 0.0,
        max_depth_violation_m: depth_violation,
        max_tension_violation_n: tension_violation,
        deepest_m: watch.deepest,
        shallowest_m: watch.shallowest,
        max_tow_tension_n: watch.max_tow,
        min_tension_n: watch.min_tension,
        heading_error_deg: heading_error,
        offset_error_m: (cross - problem.goal.offset_m).abs(),
        simulation: match &run.failure {
            None => "completed".into(),
            Some(f) => format!("failed {f}"),
        },
    }
}

impl Plan {
    /// Total time of the maneuver, s.
    pub fn duration(&self) -> f64 {
        *self.t.last().unwrap_or(&0.0)
    }
}
