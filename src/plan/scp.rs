//! The SCP loop: rollout, convex subproblem (Clarabel), penalised trust region, statuses.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::Vector3;

use super::condense::{self, control, width, Sensitivities, SingularStep, SIGMA};
use super::guess::{self, Naive, RADIUS_FACTORS, SETTLE_LENGTHS};
use super::{IterRecord, Objective, Plan, PlanObserver, PlanProblem, PlanStatus};
use crate::disc::{var, AnyDisc, Boundary, Discretisation, Grid, Levels, VarKind};
use crate::linalg::BandMatrix;
use crate::sim::{self, Stepper};

/// A reference: controls and total time, and the states they produce (`s`, `y` at k = 0..K).
/// Every reference is a rollout, so it meets the dynamics exactly.
#[derive(Clone, Debug)]
struct Reference {
    controls: Vec<[f64; 2]>,
    sigma: f64,
    s: Vec<[f64; 4]>,
    y: Vec<Vec<f64>>,
}

/// What a soft constraint's gradient is taken in.
#[derive(Clone, Copy, Debug)]
enum Var {
    /// Cable unknown `i` at step `k`.
    Y(usize, usize),
    /// Depth of node `j` at step `k`.
    Z(usize, usize),
    /// The vessel's final cross-track offset.
    Cross,
    /// The total time.
    Sigma,
}

/// A constraint the penalty keeps soft: `value <= 0` (or `= 0`), its gradient, and the unit
/// it is counted in.
struct Soft {
    what: &'static str,
    value: f64,
    grad: Vec<(Var, f64)>,
    unit: f64,
    equality: bool,
}

impl Soft {
    fn violation(&self) -> f64 {
        if self.equality {
            self.value.abs() / self.unit
        } else {
            self.value.max(0.0) / self.unit
        }
    }
}

/// Linear rows collected for Clarabel: `A x + s = b`.
#[derive(Clone, Default)]
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
    /// Rows already in their units (soft constraints): not equilibrated.
    unit_rows: Vec<bool>,
}

impl Rows {
    fn push(&mut self, coefs: &[(usize, f64)], rhs: f64) {
        self.push_row(coefs, rhs, false);
    }

    fn push_row(&mut self, coefs: &[(usize, f64)], rhs: f64, in_units: bool) {
        let r = self.b.len();
        for &(j, v) in coefs.iter().filter(|c| c.1 != 0.0) {
            self.i.push(r);
            self.j.push(j);
            self.v.push(v);
        }
        self.b.push(rhs);
        self.unit_rows.push(in_units);
    }
}

fn vel(psi: f64, v: f64) -> Vector3<f64> {
    Vector3::new(v * psi.sin(), v * psi.cos(), 0.0)
}

/// A subproblem's answer: the controls and time it proposes, and the states it predicts
/// (the starting point of the rollout's Newton iterations).
struct Candidate {
    controls: Vec<[f64; 2]>,
    sigma: f64,
    y: Vec<Vec<f64>>,
}

/// A linearisation about the reference: the condensed subproblem's data.
struct Linear {
    sens: Sensitivities,
    soft: Vec<Soft>,
    /// Gradient of every soft constraint in the subproblem's columns (natural units).
    grads: Vec<Vec<f64>>,
    eq: Rows,
    hard: Rows,
    colscale: Vec<f64>,
    pdiag: Vec<f64>,
    q: Vec<f64>,
}

/// A solved subproblem.
struct Proposal {
    cand: Candidate,
    /// The deviation in the subproblem's columns, natural units.
    d: Vec<f64>,
    predicted: f64,
    name: String,
    variables: usize,
}

/// The unit the least-tension rows are counted in, N.
const LEAST_TENSION_UNIT: f64 = 10.0;

/// Soft rows more than this many units inside their bounds start out of the subproblem.
const SCREEN_UNITS: f64 = 0.1;

/// Why a rollout failed.
#[derive(Clone, Debug)]
struct RolloutFailure {
    step: usize,
    residual: f64,
}

/// The planner: owns the planning grid, the reference and the trust region; does one SCP
/// iteration at a time ([`Planner::iterate`]) and [`Planner::solve`] drives the loop.
pub struct Planner<'a> {
    problem: &'a PlanProblem,
    disc: Discretisation,
    /// The same grid behind the simulator's interface, for its box step.
    any: AnyDisc,
    /// Reference size of every cable unknown (tension, length or 1).
    y_scale: Vec<f64>,
    reference: Reference,
    /// Depth of every node in the steady tow at the goal's speed and heading.
    steady_depths: Vec<f64>,
    merit: f64,
    trust_weight: f64,
    /// Newton workspace of the rollout, reused across steps and iterations.
    jac: BandMatrix,
    pivots: Vec<usize>,
}

impl<'a> Planner<'a> {
    /// Time steps of the plan.
    fn k(&self) -> usize {
        self.problem.steps
    }

    /// Cable unknowns per step.
    fn ny(&self) -> usize {
        self.disc.n()
    }

    /// The deepest node with a depth constraint.
    fn nz(&self) -> usize {
        self.problem.bands.depth_nodes[1]
    }

    /// Sets up the planner from the best naive maneuver: a constant-rate turn onto the goal
    /// (the plain arc, or for a reversal onto a close line a wider "bulb" turn: the smallest
    /// radius of [`RADIUS_FACTORS`] whose rollout keeps the depth band), then the speed change,
    /// then straight for [`SETTLE_LENGTHS`] cable lengths.
    pub fn new(problem: &'a PlanProblem) -> Result<Self, String> {
        Self::from_start(problem, SETTLE_LENGTHS)
    }

    /// [`Planner::new`] with the straight run after the turn `settle` cable lengths long.
    pub fn from_start(problem: &'a PlanProblem, settle: f64) -> Result<Self, String> {
        let mut planner = Self::bare(problem)?;
        let half = problem.goal.offset_m.abs() / 2.0;
        let mut best: Option<(f64, Reference)> = None;
        for f in RADIUS_FACTORS {
            let naive = guess::turn_onto_line(problem, f * half, settle);
            if naive.duration >= problem.time_s[1] && best.is_some() {
                break;
            }
            let Ok(r) = planner.rollout_naive(&naive) else { continue };
            let v = planner.band_violation(&r);
            if best.as_ref().is_none_or(|(bv, _)| v < *bv - 1e-9) {
                best = Some((v, r));
            }
            if v == 0.0 || naive.radius_m == 0.0 {
                break;
            }
        }
        let (_, r) = best.ok_or("no naive maneuver could be rolled out on the planning grid")?;
        planner.set_reference(r);
        Ok(planner)
    }

    /// Sets up the planner from given controls (`(turn rate deg/s, acceleration m/s^2)` per
    /// step) and total time: a warm start from an earlier plan.
    pub fn warm(problem: &'a PlanProblem, controls: &[[f64; 2]], time_s: f64) -> Result<Self, String> {
        if controls.len() != problem.steps {
            return Err(format!("warm start: {} controls for {} steps", controls.len(), problem.steps));
        }
        let mut planner = Self::bare(problem)?;
        let dt = time_s / problem.steps as f64;
        let c: Vec<[f64; 2]> = controls.iter().map(|c| [c[0].to_radians() * dt, c[1] * dt]).collect();
        let y0 = planner.reference.y[0].clone();
        let r = planner
            .rollout(&c, time_s, &y0, None)
            .map_err(|f| format!("warm start: rollout failed at step {} (residual {:.2e})", f.step, f.residual))?;
        planner.set_reference(r);
        Ok(planner)
    }

    fn set_reference(&mut self, r: Reference) {
        self.merit = self.merit_of(&r);
        self.reference = r;
    }

    /// The grid, the steady start and the scales; the reference is still empty.
    fn bare(problem: &'a PlanProblem) -> Result<Self, String> {
        if problem.model.is_full() {
            return Err("the planner uses the reduced model: verify with the complete one".into());
        }
        let model = &problem.model;
        let any = AnyDisc::new(model, Grid::new(model, problem.segments));
        let start = guess::start_state(problem);
        let psi0 = start.heading_deg.to_radians();
        let mut stepper = Stepper::new(model, any.clone(), 1.0, 1e-10, 30);
        let y0 = sim::steady(&mut stepper, vel(psi0, start.speed))
            .map_err(|e| format!("the steady tow at the start: {e:?}"))?;
        let goal_speed = problem.goal.speed_m_s.max(problem.limits.speed_m_s[0]);
        let y_end = sim::steady(&mut stepper, vel(problem.goal.heading_deg.to_radians(), goal_speed))
            .map_err(|e| format!("the steady tow at the goal's speed: {e:?}"))?;
        let kinds: Vec<VarKind> = (0..any.n()).map(|j| any.var_kind(j)).collect();
        let AnyDisc::Reduced(disc) = any else { unreachable!("checked above") };
        let t_ref = (0..disc.grid.nodes()).fold(1.0f64, |m, j| m.max(disc.tension(&y0, j).abs()));
        let y_scale: Vec<f64> = kinds
            .iter()
            .map(|kind| match kind {
                VarKind::Force => t_ref,
                VarKind::Length => model.length(),
                _ => 1.0,
            })
            .collect();
        let s0 = [start.x, start.y, psi0, start.speed];
        let jac = disc.new_jacobian();
        Ok(Self {
            problem,
            y_scale,
            reference: Reference { controls: Vec::new(), sigma: 0.0, s: vec![s0], y: vec![y0] },
            steady_depths: Vec::new(),
            merit: f64::INFINITY,
            trust_weight: problem.scp.trust_weight,
            jac,
            pivots: Vec::new(),
            any: AnyDisc::Reduced(disc.clone()),
            disc,
        })
        .map(|mut p| {
            p.steady_depths = p.depths(&y_end);
            p
        })
    }

    fn rollout_naive(&mut self, naive: &Naive) -> Result<Reference, RolloutFailure> {
        let controls = naive.controls(self.problem, self.k());
        let y0 = self.reference.y[0].clone();
        self.rollout(&controls, naive.duration, &y0, None)
    }

    /// The states the controls produce: exact trapezoidal vessel kinematics, and the cable by
    /// Newton on the simulator's box step from `guess` (or the previous step).
    fn rollout(
        &mut self,
        controls: &[[f64; 2]],
        sigma: f64,
        y0: &[f64],
        guess: Option<&[Vec<f64>]>,
    ) -> Result<Reference, RolloutFailure> {
        let (k, ny) = (self.k(), self.ny());
        let dt = sigma / k as f64;
        let mut s = vec![self.reference.s[0]];
        for c in controls {
            let a = *s.last().expect("start");
            let (psi, v) = (a[2] + c[0], a[3] + c[1]);
            s.push([
                a[0] + 0.5 * dt * (a[3] * a[2].sin() + v * psi.sin()),
                a[1] + 0.5 * dt * (a[3] * a[2].cos() + v * psi.cos()),
                psi,
                v,
            ]);
        }
        let model = &self.problem.model;
        let mut y = vec![y0.to_vec()];
        let mut res = vec![0.0; ny];
        let (mut ym, mut yd) = (vec![0.0; ny], vec![0.0; ny]);
        for kk in 0..k {
            let bc = Boundary::new(vel(s[kk + 1][2], s[kk + 1][3]), -model.tow_depth);
            let mut converged = false;
            let mut last = f64::INFINITY;
            // From the guess, and failing that from the previous step's state.
            let starts: Vec<&[f64]> = match guess {
                Some(g) => vec![&g[kk + 1], &y[kk]],
                None => vec![&y[kk]],
            };
            let mut y1 = Vec::new();
            for start in starts {
                if converged {
                    break;
                }
                y1 = start.to_vec();
                for _ in 0..25 {
                    for j in 0..ny {
                        ym[j] = 0.5 * (y[kk][j] + y1[j]);
                        yd[j] = (y1[j] - y[kk][j]) / dt;
                    }
                    self.jac.clear();
                    self.disc.assemble(
                        model,
                        &y1,
                        &ym,
                        &yd,
                        bc,
                        Levels { cy: 0.5, cd: 1.0 / dt },
                        &mut res,
                        Some(&mut self.jac),
                    );
                    last = res.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    if self.jac.factorize(&mut self.pivots).is_err() {
                        break;
                    }
                    self.jac.solve_in_place(&self.pivots, &mut res);
                    let mut change = 0.0f64;
                    for j in 0..ny {
                        y1[j] -= res[j];
                        change = change.max(res[j].abs() / self.y_scale[j]);
                    }
                    if !change.is_finite() {
                        break;
                    }
                    if change < 1e-11 {
                        converged = true;
                        break;
                    }
                }
            }
            if !converged {
                return Err(RolloutFailure { step: kk + 1, residual: last });
            }
            y.push(y1);
        }
        Ok(Reference { controls: controls.to_vec(), sigma, s, y })
    }

    /// A second-order correction: the step's linearisation misses the vessel's final offset
    /// (positions are nonlinear in the headings) by a little, which an exact penalty would
    /// punish and reject (the Maratos effect). Newton on the offset alone, moving the heading
    /// and speed increments orthogonally to their sums and the final turn (so the heading and
    /// speed goal hold) restores it. Kept only if every vessel limit still holds.
    fn correct_offset(&self, controls: &[[f64; 2]], sigma: f64) -> Option<Vec<[f64; 2]>> {
        let p = self.problem;
        let k = self.k();
        let dt = sigma / k as f64;
        let s0 = self.reference.s[0];
        let normal = (s0[2].cos(), -s0[2].sin());
        let g = |psi: f64| normal.0 * psi.sin() + normal.1 * psi.cos();
        let dg = |psi: f64| normal.0 * psi.cos() - normal.1 * psi.sin();
        let mut c = controls.to_vec();
        for _ in 0..4 {
            let (mut psi, mut v) = (vec![s0[2]], vec![s0[3]]);
            for ck in &c {
                psi.push(psi.last().copied().unwrap_or(0.0) + ck[0]);
                v.push(v.last().copied().unwrap_or(0.0) + ck[1]);
            }
            let w = |kk: usize| if kk == 0 || kk == k { 0.5 * dt } else { dt };
            let cross: f64 = (0..=k).map(|kk| w(kk) * v[kk] * g(psi[kk])).sum();
            let e = cross - p.goal.offset_m;
            if e.abs() < 1e-6 {
                break;
            }
            // d cross / d dpsi_j and d dv_j: every later step feels them.
            let (mut gp, mut gv) = (vec![0.0; k], vec![0.0; k]);
            let (mut acc_p, mut acc_v) = (0.0, 0.0);
            for j in (0..k).rev() {
                acc_p += w(j + 1) * v[j + 1] * dg(psi[j + 1]);
                acc_v += w(j + 1) * g(psi[j + 1]);
                gp[j] = acc_p;
                gv[j] = acc_v;
            }
            gp[k - 1] = 0.0;
            let mean_p = gp[..k - 1].iter().sum::<f64>() / (k - 1) as f64;
            gp[..k - 1].iter_mut().for_each(|x| *x -= mean_p);
            let mean_v = gv.iter().sum::<f64>() / k as f64;
            gv.iter_mut().for_each(|x| *x -= mean_v);
            let norm2: f64 = gp.iter().chain(&gv).map(|x| x * x).sum();
            if norm2 <= 0.0 {
                return None;
            }
            for j in 0..k {
                c[j][0] -= e * gp[j] / norm2;
                c[j][1] -= e * gv[j] / norm2;
            }
        }
        // Every vessel limit must still hold.
        let l = &p.limits;
        let (rmax, amax) = (l.turn_rate_deg_s.to_radians() * dt, l.accel_m_s2 * dt);
        let jmax = l.turn_accel_deg_s2.to_radians() * dt * dt;
        let mut v = s0[3];
        for j in 0..k {
            v += c[j][1];
            let jump = if j > 0 { (c[j][0] - c[j - 1][0]).abs() } else { 0.0 };
            let before = if j > 0 { (controls[j][0] - controls[j - 1][0]).abs() } else { 0.0 };
            if c[j][0].abs() > rmax.max(controls[j][0].abs()) + 1e-12
                || c[j][1].abs() > amax.max(controls[j][1].abs()) + 1e-12
                || jump > jmax.max(before) + 1e-12
                || v > l.speed_m_s[1] + 1e-9
                || v < l.speed_m_s[0] - 1e-9
            {
                return None;
            }
        }
        Some(c)
    }

    /// Depth of every node, m (the discretisation's own positions from the tow point).
    fn depths(&self, y: &[f64]) -> Vec<f64> {
        let model = &self.problem.model;
        let top = Vector3::new(0.0, 0.0, -model.tow_depth);
        self.disc.positions(model, y, top).iter().map(|r| -r.z).collect()
    }

    /// Position of node `j` along `dir` relative to the tow point, and its gradient with
    /// respect to the cable state (columns of `y`).
    fn along(&self, y: &[f64], j: usize, dir: Vector3<f64>) -> (f64, Vec<(usize, f64)>) {
        let d = &self.disc;
        let model = &self.problem.model;
        let mut value = 0.0;
        let mut grad = Vec::with_capacity(8 * j);
        for i in 0..j {
            let sec = &model.sections[d.grid.cell_section[i]];
            let h = d.grid.s[i + 1] - d.grid.s[i];
            for node in [i, i + 1] {
                let (e, de) = crate::model::reduced::stretch(sec, d.tension(y, node));
                let q = d.q(y, node);
                value += 0.5 * h * e * q.dot(&dir);
                for c in 0..3 {
                    if dir[c] != 0.0 {
                        grad.push((node * d.nv + var::Q + c, 0.5 * h * e * dir[c]));
                    }
                }
                grad.push((node * d.nv + var::T, 0.5 * h * de * q.dot(&dir)));
            }
        }
        (value, grad)
    }

    /// The soft constraints at a reference, with their gradients: the bands at every step, the
    /// goal and the steady, on-the-line end.
    fn soft(&self, r: &Reference) -> Vec<Soft> {
        let p = self.problem;
        let k = self.k();
        let b = &p.bands;
        let d = &self.disc;
        let mut out = Vec::new();
        for kk in 1..=k {
            let y = &r.y[kk];
            let depths = self.depths(y);
            for j in b.depth_nodes[0]..=b.depth_nodes[1] {
                let depth = depths[j];
                // The tow point (node 0) is held at its depth: no gradient.
                let col = |sgn: f64| if j == 0 { vec![] } else { vec![(Var::Z(kk, j), sgn)] };
                out.push(Soft {
                    what: "depth band",
                    value: depth - b.depth_m[1],
                    grad: col(1.0),
                    unit: 10.0,
                    equality: false,
                });
                out.push(Soft {
                    what: "depth band",
                    value: b.depth_m[0] - depth,
                    grad: col(-1.0),
                    unit: 10.0,
                    equality: false,
                });
                out.push(Soft {
                    what: "least tension",
                    value: b.min_tension_n - d.tension(y, j),
                    grad: vec![(Var::Y(kk, j * d.nv + var::T), -1.0)],
                    // Floors are a few hundred newtons: 10 N is what a metre of depth is.
                    unit: LEAST_TENSION_UNIT,
                    equality: false,
                });
            }
            out.push(Soft {
                what: "tow tension",
                value: d.tension(y, 0) - b.max_tow_tension_n,
                grad: vec![(Var::Y(kk, var::T), 1.0)],
                unit: 1000.0,
                equality: false,
            });
        }
        // Steady at the end: over the last step every unknown changes at a rate of at most
        // tol x its size per settling time (cable length / final speed). Linear in sigma.
        let settle = p.model.length() / p.goal.speed_m_s.max(p.limits.speed_m_s[0]);
        for j in 0..self.ny() {
            let change = r.y[k][j] - r.y[k - 1][j];
            let size = self.y_scale[j];
            let per_sigma = p.goal.steady_tol * size / (k as f64 * settle);
            for sgn in [1.0, -1.0] {
                out.push(Soft {
                    what: "steady at the end",
                    value: sgn * change - per_sigma * r.sigma,
                    grad: vec![(Var::Y(k, j), sgn), (Var::Y(k - 1, j), -sgn), (Var::Sigma, -per_sigma)],
                    unit: size,
                    equality: false,
                });
            }
        }
        // The goal: heading, speed, offset of the vessel, and the array on the new line.
        let end = r.s[k];
        let h0 = r.s[0][2];
        let normal = Vector3::new(h0.cos(), -h0.sin(), 0.0);
        let cross = (end[0] - r.s[0][0]) * normal.x + (end[1] - r.s[0][1]) * normal.y;
        out.push(Soft {
            what: "final offset",
            value: cross - p.goal.offset_m,
            grad: vec![(Var::Cross, 1.0)],
            unit: 10.0,
            equality: true,
        });
        if let Some(tol) = p.goal.steady_depth_m {
            let depths = self.depths(&r.y[k]);
            for j in b.depth_nodes[0].max(1)..=b.depth_nodes[1] {
                let off = depths[j] - self.steady_depths[j];
                for sgn in [1.0, -1.0] {
                    out.push(Soft {
                        what: "steady at the end",
                        value: sgn * off - tol,
                        grad: vec![(Var::Z(k, j), sgn)],
                        unit: 10.0,
                        equality: false,
                    });
                }
            }
        }
        if let Some(tol) = p.goal.array_on_line_m {
            for j in b.depth_nodes[0]..=b.depth_nodes[1] {
                let (side, g) = self.along(&r.y[k], j, normal);
                let off = cross + side - p.goal.offset_m;
                for sgn in [1.0, -1.0] {
                    let mut grad: Vec<(Var, f64)> = g.iter().map(|(i, v)| (Var::Y(k, *i), sgn * v)).collect();
                    grad.push((Var::Cross, sgn));
                    out.push(Soft {
                        what: "array on the line",
                        value: sgn * off - tol,
                        grad,
                        unit: 10.0,
                        equality: false,
                    });
                }
            }
        }
        out
    }

    /// The goal heading, rad, in the turn nearest to `psi`.
    fn goal_heading(&self, psi: f64) -> f64 {
        let tau = 2.0 * std::f64::consts::PI;
        let g = self.problem.goal.heading_deg.to_radians();
        g + ((psi - g) / tau).round() * tau
    }

    /// Violation of the depth and tension bands only, in penalty units: how the start is chosen.
    fn band_violation(&self, r: &Reference) -> f64 {
        self.soft(r)
            .iter()
            .filter(|s| matches!(s.what, "depth band" | "least tension" | "tow tension"))
            .map(Soft::violation)
            .sum()
    }

    fn violation(&self, r: &Reference) -> f64 {
        self.soft(r).iter().map(Soft::violation).sum()
    }

    /// The cost: total time, or the control effort.
    fn cost(&self, r: &Reference) -> f64 {
        self.cost_of(&r.controls, r.sigma)
    }

    fn cost_of(&self, controls: &[[f64; 2]], sigma: f64) -> f64 {
        match self.problem.objective {
            Objective::MinTime => sigma,
            Objective::LeastEffort => {
                let (w_r, w_a) = self.effort_weights();
                let dt = sigma / self.k() as f64;
                controls.iter().map(|c| (w_r * c[0] * c[0] + w_a * c[1] * c[1]) / dt).sum()
            }
        }
    }

    fn effort_weights(&self) -> (f64, f64) {
        let l = &self.problem.limits;
        (1.0 / l.turn_rate_deg_s.to_radians().powi(2), 1.0 / l.accel_m_s2.powi(2))
    }

    fn merit_of(&self, r: &Reference) -> f64 {
        self.cost(r) + self.problem.scp.penalty * self.violation(r)
    }

    /// A soft constraint's gradient in the subproblem's columns (natural units).
    fn dense_grad(&self, sens: &Sensitivities, grad: &[(Var, f64)]) -> Vec<f64> {
        let n = sens.ncol;
        let mut g = vec![0.0; n];
        for &(v, c) in grad {
            let row = match v {
                Var::Y(k, i) => &sens.y[k][i * n..i * n + width(k)],
                Var::Z(k, j) => &sens.z[k][(j - 1) * n..(j - 1) * n + width(k)],
                Var::Cross => &sens.cross[..],
                Var::Sigma => {
                    g[SIGMA] += c;
                    continue;
                }
            };
            g.iter_mut().zip(row).for_each(|(gi, ri)| *gi += c * ri);
        }
        g
    }

    /// The vessel limits and the heading and speed goal, linear in the decision deviations
    /// (natural units): every candidate and every rollout along the step meets them.
    fn hard_rows(&self) -> (Rows, Rows) {
        let p = self.problem;
        let k = self.k();
        let r = &self.reference;
        let sigma = r.sigma;
        let (mut eq, mut ineq) = (Rows::default(), Rows::default());
        let (vmin, vmax) = (p.limits.speed_m_s[0], p.limits.speed_m_s[1]);
        let kf = k as f64;
        let rmax = p.limits.turn_rate_deg_s.to_radians() / kf;
        let amax = p.limits.accel_m_s2 / kf;
        let jmax = p.limits.turn_accel_deg_s2.to_radians() / (kf * kf);
        let mut speed_row = Vec::with_capacity(k);
        for kk in 1..=k {
            // The speed at step kk is the sum of the increments before it.
            speed_row.push((control(kk - 1, 1), 1.0));
            let v = r.s[kk][3];
            ineq.push(&speed_row, vmax - v);
            let neg: Vec<(usize, f64)> = speed_row.iter().map(|(c, x)| (*c, -x)).collect();
            ineq.push(&neg, v - vmin);
        }
        for kk in 0..k {
            let [dpsi, dv] = r.controls[kk];
            for sgn in [1.0, -1.0] {
                // |dpsi| <= r_max sigma / K and |dv| <= a_max sigma / K.
                ineq.push(&[(control(kk, 0), sgn), (SIGMA, -rmax)], rmax * sigma - sgn * dpsi);
                ineq.push(&[(control(kk, 1), sgn), (SIGMA, -amax)], amax * sigma - sgn * dv);
                if kk > 0 {
                    // |dpsi_k - dpsi_(k-1)| <= j_max (sigma / K)^2, by a tangent that
                    // under-estimates sigma^2.
                    let d2 = dpsi - r.controls[kk - 1][0];
                    ineq.push(
                        &[(control(kk, 0), sgn), (control(kk - 1, 0), -sgn), (SIGMA, -2.0 * jmax * sigma)],
                        jmax * sigma * sigma - sgn * d2,
                    );
                }
            }
        }
        ineq.push(&[(SIGMA, 1.0)], p.time_s[1] - sigma);
        ineq.push(&[(SIGMA, -1.0)], sigma - p.time_s[0]);
        let end = r.s[k];
        let heading: Vec<(usize, f64)> = (0..k).map(|j| (control(j, 0), 1.0)).collect();
        let speed: Vec<(usize, f64)> = (0..k).map(|j| (control(j, 1), 1.0)).collect();
        eq.push(&heading, self.goal_heading(end[2]) - end[2]);
        eq.push(&speed, p.goal.speed_m_s - end[3]);
        eq.push(&[(control(k - 1, 0), 1.0)], -r.controls[k - 1][0]);
        (eq, ineq)
    }

    /// The condensed subproblem about the reference (see the module docs): sensitivities,
    /// hard rows, soft rows with dense gradients, objective and trust region.
    fn linearise(&self) -> Result<Linear, String> {
        let p = self.problem;
        let k = self.k();
        let r = &self.reference;
        let dt = r.sigma / k as f64;
        let sens = condense::sensitivities(&p.model, &self.any, &self.disc, &r.s, &r.y, r.sigma, self.nz())
            .map_err(|SingularStep(step)| format!("singular box step at step {step}"))?;
        let ncol = sens.ncol;
        let colscale: Vec<f64> = (0..ncol).map(|c| if c == SIGMA { 100.0 } else { 0.05 }).collect();
        let (eq, hard) = self.hard_rows();
        let soft = self.soft(r);
        let grads: Vec<Vec<f64>> = soft.iter().map(|c| self.dense_grad(&sens, &c.grad)).collect();
        // Objective and trust region (diagonal, in scaled deviations).
        let mut pdiag = vec![2.0 * self.trust_weight; ncol];
        let mut q = vec![0.0; ncol];
        match p.objective {
            Objective::MinTime => q[SIGMA] = colscale[SIGMA],
            Objective::LeastEffort => {
                let (w_r, w_a) = self.effort_weights();
                for kk in 0..k {
                    for (ci, w) in [(0, w_r), (1, w_a)] {
                        let col = control(kk, ci);
                        let sc = colscale[col];
                        pdiag[col] += 2.0 * w * sc * sc / dt;
                        q[col] = 2.0 * w * sc * r.controls[kk][ci] / dt;
                    }
                }
            }
        }
        Ok(Linear { sens, soft, grads, eq, hard, colscale, pdiag, q })
    }

    /// Solves the subproblem with the soft constraints' values `values` (the reference's, or
    /// a second-order correction's). The soft rows far inside their bounds are left out, and
    /// any the solution would break are added and the subproblem solved again, so the answer
    /// is the full subproblem's. Returns the candidate, its deviation (natural units), the
    /// predicted merit, Clarabel's status and the number of variables.
    fn solve_linear(&self, lin: &Linear, values: &[f64]) -> Result<Proposal, String> {
        let p = self.problem;
        let k = self.k();
        let r = &self.reference;
        let (soft, grads, colscale) = (&lin.soft, &lin.grads, &lin.colscale);
        let ncol = colscale.len();
        let mut included: Vec<bool> =
            soft.iter().zip(values).map(|(c, v)| c.equality || v / c.unit > -SCREEN_UNITS).collect();
        let mut passes = 0;
        let (x, name, n) = loop {
            passes += 1;
            let rows: Vec<usize> = (0..soft.len()).filter(|&i| included[i]).collect();
            let (x, name, n) = self.solve_qp(lin, values, &rows)?;
            // A left-out row the step would break joins, and the subproblem is solved again.
            let mut added = 0;
            for i in 0..soft.len() {
                if included[i] {
                    continue;
                }
                let pred = values[i] + (0..ncol).map(|c| grads[i][c] * colscale[c] * x[c]).sum::<f64>();
                if pred > 1e-9 * soft[i].unit {
                    included[i] = true;
                    added += 1;
                }
            }
            if added == 0 {
                let name = format!("{name}; {}/{} soft rows; {passes} pass(es)", rows.len(), soft.len());
                break (x, name, n);
            }
        };
        let d: Vec<f64> = (0..ncol).map(|c| x[c] * colscale[c]).collect();
        let sens = &lin.sens;
        let y =
            r.y.iter()
                .enumerate()
                .map(|(kk, yk)| {
                    let w = width(kk);
                    yk.iter()
                        .enumerate()
                        .map(|(i, v)| {
                            v + sens.y[kk][i * ncol..i * ncol + w].iter().zip(&d).map(|(a, b)| a * b).sum::<f64>()
                        })
                        .collect()
                })
                .collect();
        let cand = Candidate {
            controls: (0..k)
                .map(|kk| [r.controls[kk][0] + d[control(kk, 0)], r.controls[kk][1] + d[control(kk, 1)]])
                .collect(),
            sigma: r.sigma + d[SIGMA],
            y,
        };
        let slack: f64 = x[ncol..].iter().map(|s| s.max(0.0)).sum();
        let predicted = self.cost_of(&cand.controls, cand.sigma) + p.scp.penalty * slack;
        Ok(Proposal { cand, d, predicted, name, variables: n })
    }

    /// One Clarabel solve of the subproblem with the soft rows `rows`: returns the scaled
    /// deviations (then the slacks), the status line and the number of variables.
    fn solve_qp(&self, lin: &Linear, values: &[f64], rows: &[usize]) -> Result<(Vec<f64>, String, usize), String> {
        let Linear { soft, grads, eq, hard, colscale, pdiag, q, .. } = lin;
        let ncol = colscale.len();
        let n = ncol + rows.len();
        let mut ineq = hard.clone();
        // Soft rows, each with its slack: g + grad d <= unit * slack (both signs for an
        // equality), slack >= 0.
        for (s, &i) in rows.iter().enumerate() {
            let c = &soft[i];
            let slack = ncol + s;
            for sgn in if c.equality { &[1.0, -1.0][..] } else { &[1.0][..] } {
                let mut row: Vec<(usize, f64)> =
                    grads[i].iter().enumerate().map(|(j, v)| (j, sgn * v / c.unit)).collect();
                row.push((slack, -1.0));
                ineq.push_row(&row, -sgn * values[i] / c.unit, true);
            }
            ineq.push_row(&[(slack, -1.0)], 0.0, true);
        }
        let colscale = |c: usize| if c < ncol { colscale[c] } else { 1.0 };
        let mut qq = q.to_vec();
        qq.resize(n, self.problem.scp.penalty);
        let colptr: Vec<usize> = (0..=n).map(|c| c.min(ncol)).collect();
        let pm = CscMatrix::new(n, n, colptr, (0..ncol).collect(), pdiag.to_vec());
        let m_eq = eq.b.len();
        let (mut i, mut j, mut v) = (eq.i.clone(), eq.j.clone(), eq.v.clone());
        i.extend(ineq.i.iter().map(|r| r + m_eq));
        j.extend(ineq.j);
        v.extend(ineq.v);
        let mut b = eq.b.clone();
        b.extend(ineq.b);
        let mut unit_rows = eq.unit_rows.clone();
        unit_rows.extend(ineq.unit_rows);
        // Equilibrate the hard rows by their largest scaled coefficient; soft rows are in units.
        let mut rowmax = vec![0.0f64; b.len()];
        for t in 0..v.len() {
            v[t] *= colscale(j[t]);
            if !unit_rows[i[t]] {
                rowmax[i[t]] = rowmax[i[t]].max(v[t].abs());
            }
        }
        for t in 0..v.len() {
            if rowmax[i[t]] > 0.0 {
                v[t] /= rowmax[i[t]];
            }
        }
        for (row, bb) in b.iter_mut().enumerate() {
            if rowmax[row] > 0.0 {
                *bb /= rowmax[row];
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
        let mut solver =
            DefaultSolver::new(&pm, &qq, &a, &b, &cones, settings).map_err(|e| format!("setup failed: {e}"))?;
        solver.solve();
        let status = solver.solution.status;
        let name = format!("{status:?} in {}", solver.solution.iterations);
        if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            return Err(name);
        }
        Ok((solver.solution.x.clone(), name, n))
    }

    /// One SCP iteration: solve the subproblem, then roll out its controls along the step,
    /// backtracking until the merit falls by a fair share of what the subproblem predicted.
    /// The trust weight follows: loosened when the full step did as predicted, tightened
    /// when it had to be shortened or was refused.
    pub fn iterate(&mut self, iteration: usize) -> IterRecord {
        let start = Instant::now();
        let lin = self.linearise();
        let proposal = lin.as_ref().map_err(Clone::clone).and_then(|lin| {
            let values: Vec<f64> = lin.soft.iter().map(|c| c.value).collect();
            self.solve_linear(lin, &values)
        });
        let mut rec = IterRecord {
            iteration,
            time_s: self.reference.sigma,
            cost: self.cost(&self.reference),
            violation: self.violation(&self.reference),
            predicted: 0.0,
            actual: 0.0,
            trust_weight: self.trust_weight,
            step: 0.0,
            subproblem: String::new(),
            variables: 0,
            solve_time_s: start.elapsed().as_secs_f64(),
            accepted: false,
        };
        let (lin, prop) = match (lin, proposal) {
            (Ok(lin), Ok(prop)) => (lin, prop),
            (Err(name), _) | (_, Err(name)) => {
                rec.subproblem = name;
                self.trust_weight *= 4.0;
                return rec;
            }
        };
        rec.subproblem = prop.name.clone();
        rec.variables = prop.variables;
        rec.predicted = self.merit - prop.predicted;
        let mut last_failure = None;
        for alpha in [1.0, 0.5, 0.25, 0.125] {
            // Each trial with its merit, evaluated once.
            let mut trial = self.trial(&prop.cand, alpha).map(|t| {
                let m = self.merit_of(&t);
                (t, m)
            });
            if alpha == 1.0 {
                // The full step fell short of its prediction: a second-order correction
                // re-solves with the constraints' curvature seen at the trial point
                // (values g(x + d) - grad g . d), which restores the fast local convergence
                // an exact penalty otherwise loses (the Maratos effect).
                if let Ok((t, m)) = &trial {
                    if self.merit - m < 0.75 * rec.predicted {
                        let t0 = Instant::now();
                        let values: Vec<f64> = self
                            .soft(t)
                            .iter()
                            .zip(&lin.grads)
                            .map(|(c, g)| c.value - g.iter().zip(&prop.d).map(|(a, b)| a * b).sum::<f64>())
                            .collect();
                        if let Ok(p2) = self.solve_linear(&lin, &values) {
                            rec.solve_time_s += t0.elapsed().as_secs_f64();
                            if let Ok(t2) = self.trial(&p2.cand, 1.0) {
                                let m2 = self.merit_of(&t2);
                                if m2 < *m {
                                    trial = Ok((t2, m2));
                                    rec.subproblem.push_str("; corrected");
                                }
                            }
                        }
                    }
                }
            }
            match trial {
                Err(f) => last_failure = Some(f),
                Ok((cand, m)) => {
                    let actual = self.merit - m;
                    if actual >= 0.1 * alpha * rec.predicted.max(0.0) && actual >= -1e-12 * self.merit.abs() {
                        rec.time_s = cand.sigma;
                        rec.cost = self.cost(&cand);
                        rec.violation = self.violation(&cand);
                        rec.actual = actual;
                        rec.step = alpha;
                        rec.accepted = true;
                        let ratio = if rec.predicted > 0.0 { actual / rec.predicted } else { 1.0 };
                        if alpha < 1.0 || ratio < 0.1 {
                            self.trust_weight *= 2.0;
                        } else if ratio > 0.4 {
                            self.trust_weight = (self.trust_weight / 2.0).max(1e-3);
                        }
                        self.merit = m;
                        self.reference = cand;
                        return rec;
                    }
                }
            }
        }
        if let Some(f) = last_failure {
            rec.subproblem =
                format!("{}; rollout failed at step {} (residual {:.1e})", rec.subproblem, f.step, f.residual);
        }
        self.trust_weight *= 4.0;
        rec
    }

    /// The rollout a fraction `alpha` of the way to a candidate, the vessel's final offset
    /// corrected (see [`Planner::correct_offset`]).
    fn trial(&mut self, cand: &Candidate, alpha: f64) -> Result<Reference, RolloutFailure> {
        let r = &self.reference;
        let mix = |a: f64, b: f64| a + alpha * (b - a);
        let controls: Vec<[f64; 2]> =
            r.controls.iter().zip(&cand.controls).map(|(a, b)| [mix(a[0], b[0]), mix(a[1], b[1])]).collect();
        let guess: Vec<Vec<f64>> =
            r.y.iter().zip(&cand.y).map(|(a, b)| a.iter().zip(b).map(|(x, y)| mix(*x, *y)).collect()).collect();
        let sigma = mix(r.sigma, cand.sigma);
        let controls = self.correct_offset(&controls, sigma).unwrap_or(controls);
        let y0 = r.y[0].clone();
        self.rollout(&controls, sigma, &y0, Some(&guess))
    }

    /// Runs the SCP loop to a status; observers see every iteration. It stops when the
    /// subproblem, at no more than the initial trust weight, predicts almost no gain: a
    /// stationary point of the penalised problem.
    pub fn solve(mut self, observers: &mut [&mut dyn PlanObserver]) -> Plan {
        let p = self.problem;
        let mut records = Vec::new();
        let mut status = PlanStatus::IterationLimit;
        let mut rejections = 0;
        let mut looked_looser = false;
        for it in 1..=p.scp.max_iterations {
            let rec = self.iterate(it);
            for o in observers.iter_mut() {
                o.on_iter(&rec);
            }
            let stationary =
                rec.subproblem.starts_with("Solved") && rec.predicted <= p.scp.step_tol * self.merit.abs().max(1.0);
            let weight_used = rec.trust_weight;
            let accepted = rec.accepted;
            records.push(rec);
            // Stationary at the initial weight, or the looser look after a stationary step
            // was refused (so the tighter region was needed): a stationary point.
            if (stationary && weight_used <= p.scp.trust_weight * (1.0 + 1e-12)) || (looked_looser && !accepted) {
                let v = self.violation(&self.reference);
                status = if v <= p.scp.violation_tol {
                    PlanStatus::Converged
                } else if v <= super::FEASIBILITY_TOL {
                    PlanStatus::Stalled
                } else {
                    self.infeasible()
                };
                break;
            }
            looked_looser = false;
            if stationary {
                // Small perhaps only because the trust region is tight: loosen it and look again.
                self.trust_weight = (weight_used / 8.0).max(p.scp.trust_weight);
                looked_looser = true;
                rejections = 0;
                continue;
            }
            if accepted {
                rejections = 0;
            } else {
                rejections += 1;
                if rejections >= 6 {
                    status = if self.violation(&self.reference) <= super::FEASIBILITY_TOL {
                        PlanStatus::Stalled
                    } else {
                        self.infeasible()
                    };
                    break;
                }
            }
        }
        // Stopped at the limit still missing a constraint by more than a penalty unit (10 m of
        // depth, 1 kN of tension): the SCP could not bring it in; say which, and by how much.
        if status == PlanStatus::IterationLimit && self.violation(&self.reference) > 1.0 {
            status = self.infeasible();
        }
        self.finish(status, records)
    }

    /// The constraint the reference misses by most (in penalty units), in its own units.
    fn infeasible(&self) -> PlanStatus {
        let soft = self.soft(&self.reference);
        let worst = soft.iter().max_by(|a, b| a.violation().total_cmp(&b.violation()));
        match worst {
            Some(w) => PlanStatus::Infeasible { constraint: w.what.into(), by: w.violation() * w.unit },
            None => PlanStatus::Stalled,
        }
    }

    fn finish(self, status: PlanStatus, iterations: Vec<IterRecord>) -> Plan {
        let violation = self.violation(&self.reference);
        let k = self.k();
        let r = &self.reference;
        let dt = r.sigma / k as f64;
        let p = self.problem;
        let d = &self.disc;
        let b = &p.bands;
        let mut plan = Plan {
            status,
            t: Vec::new(),
            vessel: Vec::new(),
            controls: r.controls.iter().map(|c| [c[0].to_degrees() / dt, c[1] / dt]).collect(),
            depth_range: Vec::new(),
            tow_tension: Vec::new(),
            min_tension: Vec::new(),
            iterations,
            violation,
            states: r.y.clone(),
        };
        for kk in 0..=k {
            let y = &r.y[kk];
            let s = r.s[kk];
            plan.t.push(kk as f64 * dt);
            plan.vessel.push([s[0], s[1], s[2].to_degrees().rem_euclid(360.0), s[3]]);
            let (mut lo, mut hi, mut tmin) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
            let depths = self.depths(y);
            for j in b.depth_nodes[0]..=b.depth_nodes[1] {
                let depth = depths[j];
                lo = lo.min(depth);
                hi = hi.max(depth);
                tmin = tmin.min(d.tension(y, j));
            }
            plan.depth_range.push([hi, lo]);
            plan.tow_tension.push(d.tension(y, 0));
            plan.min_tension.push(tmin);
        }
        plan
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The condensed linearisation (states, depths and the final offset as linear maps of the
    /// time and the controls) matches central differences of rollouts, column by column.
    #[test]
    fn sensitivities_match_finite_differences_of_rollouts() {
        let p = crate::plan::reference::small_line_turn(8, 12);
        let mut planner = Planner::new(&p).unwrap();
        let r = planner.reference.clone();
        let sens =
            condense::sensitivities(&p.model, &planner.any, &planner.disc, &r.s, &r.y, r.sigma, planner.nz()).unwrap();
        let k = planner.k();
        let cross = |rr: &Reference| {
            let h0 = rr.s[0][2];
            (rr.s[k][0] - rr.s[0][0]) * h0.cos() - (rr.s[k][1] - rr.s[0][1]) * h0.sin()
        };
        let mut worst = 0.0f64;
        for col in [SIGMA, control(0, 0), control(0, 1), control(5, 0), control(7, 1), control(k - 1, 0)] {
            let eps = if col == SIGMA { 1e-3 } else { 1e-6 };
            let mut runs = Vec::new();
            for sgn in [1.0, -1.0] {
                let mut c = r.controls.clone();
                let mut sigma = r.sigma;
                if col == SIGMA {
                    sigma += sgn * eps;
                } else {
                    c[(col - 1) / 2][(col - 1) % 2] += sgn * eps;
                }
                let y0 = r.y[0].clone();
                runs.push(planner.rollout(&c, sigma, &y0, Some(&r.y)).unwrap());
            }
            let n = sens.ncol;
            for kk in [k / 2, k] {
                for i in 0..planner.ny() {
                    let fd = (runs[0].y[kk][i] - runs[1].y[kk][i]) / (2.0 * eps);
                    let an = sens.y[kk][i * n + col];
                    let scale = planner.y_scale[i] / if col == SIGMA { 100.0 } else { 0.05 };
                    let err = (fd - an).abs() / scale.max(fd.abs());
                    assert!(err < 1e-5, "dy[{kk}][{i}]/d col {col}: fd {fd:e} analytic {an:e}");
                    worst = worst.max(err);
                }
                let (d0, d1) = (planner.depths(&runs[0].y[kk]), planner.depths(&runs[1].y[kk]));
                for j in 1..=planner.nz() {
                    let fd = (d0[j] - d1[j]) / (2.0 * eps);
                    let an = sens.z[kk][(j - 1) * n + col];
                    assert!((fd - an).abs() < 1e-5 * (1.0 + fd.abs()), "depth {j} at {kk}: fd {fd:e} analytic {an:e}");
                }
            }
            let fd = (cross(&runs[0]) - cross(&runs[1])) / (2.0 * eps);
            assert!(
                (fd - sens.cross[col]).abs() < 1e-5 * (1.0 + fd.abs()),
                "cross: fd {fd:e} analytic {:e}",
                sens.cross[col]
            );
        }
        eprintln!("largest scaled difference {worst:e}");
    }
}
