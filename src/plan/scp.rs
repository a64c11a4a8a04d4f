//! The SCP loop: rollout, convex subproblem (Clarabel), penalised trust region, statuses.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::Vector3;

use super::guess::{self, Naive, RADIUS_FACTORS, SETTLE_LENGTHS};
use super::{IterRecord, Objective, Plan, PlanObserver, PlanProblem, PlanStatus};
use crate::disc::{var, AnyDisc, Boundary, Discretisation, Grid, Levels, VarKind};
use crate::linalg::BandMatrix;
use crate::sim::{self, Stepper};

/// Variable layout of the subproblem: states `y_k` and `s_k` (k = 1..K), controls `c_k`
/// (k = 0..K-1: the heading and speed increments over step k, so the heading and speed are
/// linear in them), the total time, then one slack per soft constraint.
#[derive(Clone, Copy, Debug)]
struct Layout {
    ny: usize,
    k: usize,
    /// Depth unknowns per step: nodes 1..=nz, chained node to node so a depth row touches one
    /// unknown and the subproblem stays banded.
    nz: usize,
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
    /// Depth of node `j` (1..=nz) at step `k` (1..=K).
    fn z(&self, k: usize, j: usize) -> usize {
        self.sigma() + 1 + (k - 1) * self.nz + (j - 1)
    }
    /// Number of non-slack variables.
    fn base(&self) -> usize {
        self.sigma() + 1 + self.k * self.nz
    }
}

/// A reference: controls and total time, and the states they produce (`s`, `y` at k = 0..K).
/// Every reference is a rollout, so it meets the dynamics exactly.
#[derive(Clone, Debug)]
struct Reference {
    controls: Vec<[f64; 2]>,
    sigma: f64,
    s: Vec<[f64; 4]>,
    y: Vec<Vec<f64>>,
}

impl Reference {
    /// Packs the reference into the subproblem's variable vector (`depths` per step).
    fn pack(&self, lay: Layout, depths: &[Vec<f64>]) -> Vec<f64> {
        let mut x = vec![0.0; lay.base()];
        for k in 1..=lay.k {
            for j in 1..=lay.nz {
                x[lay.z(k, j)] = depths[k][j];
            }
        }
        for k in 1..=lay.k {
            x[lay.y(k)..lay.y(k) + lay.ny].copy_from_slice(&self.y[k]);
            x[lay.s(k)..lay.s(k) + 4].copy_from_slice(&self.s[k]);
        }
        for k in 0..lay.k {
            x[lay.c(k)..lay.c(k) + 2].copy_from_slice(&self.controls[k]);
        }
        x[lay.sigma()] = self.sigma;
        x
    }
}

/// A constraint the penalty keeps soft: `value <= 0` (or `= 0`), its gradient in subproblem
/// columns, and the unit it is counted in.
struct Soft {
    what: &'static str,
    value: f64,
    grad: Vec<(usize, f64)>,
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
#[derive(Default)]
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
    lay: Layout,
    scale: Vec<f64>,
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
    /// Sets up the planner from the best naive maneuver: a constant-rate turn onto the goal
    /// (the plain arc, or for a reversal onto a close line a wider "bulb" turn: the smallest
    /// radius of [`RADIUS_FACTORS`] whose rollout keeps the depth band), then the speed change,
    /// then straight for [`SETTLE_LENGTHS`] cable lengths.
    pub fn new(problem: &'a PlanProblem) -> Result<Self, String> {
        let mut planner = Self::bare(problem)?;
        let half = problem.goal.offset_m.abs() / 2.0;
        let mut best: Option<(f64, Reference)> = None;
        for f in RADIUS_FACTORS {
            let naive = guess::turn_onto_line(problem, f * half, SETTLE_LENGTHS);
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
        let (k, ny) = (problem.steps, disc.n());
        let lay = Layout { ny, k, nz: problem.bands.depth_nodes[1] };
        let t_ref = (0..disc.grid.nodes()).fold(1.0f64, |m, j| m.max(disc.tension(&y0, j).abs()));
        let mut scale = vec![1.0; lay.base()];
        for kk in 1..=k {
            for j in 0..ny {
                scale[lay.y(kk) + j] = match kinds[j] {
                    VarKind::Force => t_ref,
                    VarKind::Length => model.length(),
                    _ => 1.0,
                };
            }
            scale[lay.s(kk)..lay.s(kk) + 4].copy_from_slice(&[100.0, 100.0, 0.1, 0.5]);
        }
        for kk in 0..k {
            scale[lay.c(kk)] = 0.05;
            scale[lay.c(kk) + 1] = 0.05;
        }
        scale[lay.sigma()] = 100.0;
        for kk in 1..=k {
            for j in 1..=lay.nz {
                scale[lay.z(kk, j)] = 10.0;
            }
        }
        let s0 = [start.x, start.y, psi0, start.speed];
        let jac = disc.new_jacobian();
        Ok(Self {
            problem,
            lay,
            scale,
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
        let controls = naive.controls(self.problem, self.lay.k);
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
        let (k, ny) = (self.lay.k, self.lay.ny);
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
                        change = change.max(res[j].abs() / self.scale[self.lay.y(1) + j]);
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
        let k = self.lay.k;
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
        let (lay, k) = (self.lay, self.lay.k);
        let b = &p.bands;
        let d = &self.disc;
        let mut out = Vec::new();
        let shift = |g: &[(usize, f64)], o: usize, sgn: f64| g.iter().map(|(c, v)| (o + c, sgn * v)).collect();
        for kk in 1..=k {
            let y = &r.y[kk];
            let o = lay.y(kk);
            let depths = self.depths(y);
            for j in b.depth_nodes[0]..=b.depth_nodes[1] {
                let depth = depths[j];
                // The tow point (node 0) has no depth unknown: its depth is fixed.
                let col = |sgn: f64| if j == 0 { vec![] } else { vec![(lay.z(kk, j), sgn)] };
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
                    grad: vec![(o + j * d.nv + var::T, -1.0)],
                    unit: 1000.0,
                    equality: false,
                });
            }
            out.push(Soft {
                what: "tow tension",
                value: d.tension(y, 0) - b.max_tow_tension_n,
                grad: vec![(o + var::T, 1.0)],
                unit: 1000.0,
                equality: false,
            });
        }
        // Steady at the end: over the last step every unknown changes at a rate of at most
        // tol x its size per settling time (cable length / final speed). Linear in sigma.
        let settle = p.model.length() / p.goal.speed_m_s.max(p.limits.speed_m_s[0]);
        for j in 0..lay.ny {
            let change = r.y[k][j] - r.y[k - 1][j];
            let size = self.scale[lay.y(k) + j];
            let per_sigma = p.goal.steady_tol * size / (k as f64 * settle);
            for sgn in [1.0, -1.0] {
                out.push(Soft {
                    what: "steady at the end",
                    value: sgn * change - per_sigma * r.sigma,
                    grad: vec![(lay.y(k) + j, sgn), (lay.y(k - 1) + j, -sgn), (lay.sigma(), -per_sigma)],
                    unit: size,
                    equality: false,
                });
            }
        }
        // The goal: heading, speed, offset of the vessel, and the array on the new line.
        let end = r.s[k];
        let h0 = r.s[0][2];
        let normal = Vector3::new(h0.cos(), -h0.sin(), 0.0);
        let so = lay.s(k);
        let cross = (end[0] - r.s[0][0]) * normal.x + (end[1] - r.s[0][1]) * normal.y;
        let vessel_grad = [(so, normal.x), (so + 1, normal.y)];
        out.push(Soft {
            what: "final offset",
            value: cross - p.goal.offset_m,
            grad: vessel_grad.to_vec(),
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
                        grad: vec![(lay.z(k, j), sgn)],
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
                    let mut grad: Vec<(usize, f64)> = shift(&g, lay.y(k), sgn);
                    grad.extend(vessel_grad.iter().map(|(c, v)| (*c, sgn * v)));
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
        match self.problem.objective {
            Objective::MinTime => r.sigma,
            Objective::LeastEffort => {
                let (w_r, w_a) = self.effort_weights();
                let dt = r.sigma / self.lay.k as f64;
                r.controls.iter().map(|c| (w_r * c[0] * c[0] + w_a * c[1] * c[1]) / dt).sum()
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

    /// Builds and solves the subproblem about the reference. Returns the predicted candidate
    /// (controls, time and linear states), the predicted merit, Clarabel's status, the solve
    /// time and the number of variables.
    fn subproblem(&self) -> (Option<(Reference, f64)>, String, f64, usize) {
        let p = self.problem;
        let lay = self.lay;
        let (k, ny) = (lay.k, lay.ny);
        let r = &self.reference;
        let sigma = r.sigma;
        let dt = sigma / k as f64;
        let model = &p.model;
        let any = &self.any;
        let mut eq = Rows::default();
        let mut ineq = Rows::default();
        // Cable dynamics: the rollout meets them, so the linearisation is about a true solution.
        for kk in 0..k {
            let (y0, y1) = (&r.y[kk], &r.y[kk + 1]);
            let s1 = r.s[kk + 1];
            let bc = Boundary::new(vel(s1[2], s1[3]), -model.tow_depth);
            let step = any.box_step(model, y0, y1, dt, bc);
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
            for (i, row) in rows.iter().enumerate() {
                eq.push(row, -step.residual[i]);
            }
        }
        // Vessel kinematics (trapezoidal), linearised.
        for kk in 0..k {
            let (a, b) = (r.s[kk], r.s[kk + 1]);
            let c = r.controls[kk];
            let sa = |o: usize| if kk == 0 { None } else { Some(lay.s(kk) + o) };
            let sb = |o: usize| lay.s(kk + 1) + o;
            let fx = b[0] - a[0] - 0.5 * dt * (a[3] * a[2].sin() + b[3] * b[2].sin());
            let fy = b[1] - a[1] - 0.5 * dt * (a[3] * a[2].cos() + b[3] * b[2].cos());
            let mut row = vec![(sb(0), 1.0), (sb(2), -0.5 * dt * b[3] * b[2].cos()), (sb(3), -0.5 * dt * b[2].sin())];
            row.push((lay.sigma(), -0.5 / k as f64 * (a[3] * a[2].sin() + b[3] * b[2].sin())));
            if let (Some(x), Some(h), Some(v)) = (sa(0), sa(2), sa(3)) {
                row.extend([(x, -1.0), (h, -0.5 * dt * a[3] * a[2].cos()), (v, -0.5 * dt * a[2].sin())]);
            }
            eq.push(&row, -fx);
            let mut row = vec![(sb(1), 1.0), (sb(2), 0.5 * dt * b[3] * b[2].sin()), (sb(3), -0.5 * dt * b[2].cos())];
            row.push((lay.sigma(), -0.5 / k as f64 * (a[3] * a[2].cos() + b[3] * b[2].cos())));
            if let (Some(x), Some(h), Some(v)) = (sa(1), sa(2), sa(3)) {
                row.extend([(x, -1.0), (h, 0.5 * dt * a[3] * a[2].sin()), (v, -0.5 * dt * a[2].cos())]);
            }
            eq.push(&row, -fy);
            for (o, ci) in [(2usize, 0usize), (3, 1)] {
                let f = b[o] - a[o] - c[ci];
                let mut row = vec![(sb(o), 1.0), (lay.c(kk) + ci, -1.0)];
                if let Some(x) = sa(o) {
                    row.push((x, -1.0));
                }
                eq.push(&row, -f);
            }
        }
        // Depth chain: z_j - z_(j-1) + h/2 (e q_z at j-1 and j) = 0, linearised.
        for kk in 1..=k {
            let y = &r.y[kk];
            let depths = self.depths(y);
            let d = &self.disc;
            for j in 1..=lay.nz {
                let i = j - 1;
                let sec = &model.sections[d.grid.cell_section[i]];
                let h = d.grid.s[j] - d.grid.s[i];
                let mut row = vec![(lay.z(kk, j), 1.0)];
                if j > 1 {
                    row.push((lay.z(kk, j - 1), -1.0));
                }
                let mut f = depths[j] - depths[i];
                for node in [i, j] {
                    let (e, de) = crate::model::reduced::stretch(sec, d.tension(y, node));
                    let qz = d.q(y, node).z;
                    f += 0.5 * h * e * qz;
                    row.push((lay.y(kk) + node * d.nv + var::Q + 2, 0.5 * h * e));
                    row.push((lay.y(kk) + node * d.nv + var::T, 0.5 * h * de * qz));
                }
                eq.push(&row, -f);
            }
        }
        // Hard limits of the vessel and the heading and speed goal: linear in the unknowns (the
        // turn-rate change by a tangent that under-estimates sigma^2), so every candidate and
        // every rollout along the step meets them.
        let (vmin, vmax) = (p.limits.speed_m_s[0], p.limits.speed_m_s[1]);
        let kf = k as f64;
        let rmax = p.limits.turn_rate_deg_s.to_radians() / kf;
        let amax = p.limits.accel_m_s2 / kf;
        let jmax = p.limits.turn_accel_deg_s2.to_radians() / (kf * kf);
        for kk in 1..=k {
            let v = r.s[kk][3];
            ineq.push(&[(lay.s(kk) + 3, 1.0)], vmax - v);
            ineq.push(&[(lay.s(kk) + 3, -1.0)], v - vmin);
        }
        for kk in 0..k {
            let [dpsi, dv] = r.controls[kk];
            for sgn in [1.0, -1.0] {
                // |dpsi| <= r_max sigma / K and |dv| <= a_max sigma / K.
                ineq.push(&[(lay.c(kk), sgn), (lay.sigma(), -rmax)], rmax * sigma - sgn * dpsi);
                ineq.push(&[(lay.c(kk) + 1, sgn), (lay.sigma(), -amax)], amax * sigma - sgn * dv);
                if kk > 0 {
                    // |dpsi_k - dpsi_(k-1)| <= j_max (sigma / K)^2.
                    let d2 = dpsi - r.controls[kk - 1][0];
                    ineq.push(
                        &[(lay.c(kk), sgn), (lay.c(kk - 1), -sgn), (lay.sigma(), -2.0 * jmax * sigma)],
                        jmax * sigma * sigma - sgn * d2,
                    );
                }
            }
        }
        ineq.push(&[(lay.sigma(), 1.0)], p.time_s[1] - sigma);
        ineq.push(&[(lay.sigma(), -1.0)], sigma - p.time_s[0]);
        let end = r.s[k];
        eq.push(&[(lay.s(k) + 2, 1.0)], self.goal_heading(end[2]) - end[2]);
        eq.push(&[(lay.s(k) + 3, 1.0)], p.goal.speed_m_s - end[3]);
        eq.push(&[(lay.c(k - 1), 1.0)], -r.controls[k - 1][0]);
        // Soft constraints, each with its slack: g + grad d <= unit * slack (both signs for
        // an equality), slack >= 0.
        let soft = self.soft(r);
        let base = lay.base();
        let n = base + soft.len();
        for (i, c) in soft.iter().enumerate() {
            let slack = base + i;
            for sgn in if c.equality { &[1.0, -1.0][..] } else { &[1.0][..] } {
                let mut row: Vec<(usize, f64)> = c.grad.iter().map(|(j, v)| (*j, sgn * v / c.unit)).collect();
                row.push((slack, -1.0));
                ineq.push_row(&row, -sgn * c.value / c.unit, true);
            }
            ineq.push_row(&[(slack, -1.0)], 0.0, true);
        }
        // Objective and the penalised trust region, in scaled deviations.
        let colscale = |c: usize| if c < base { self.scale[c] } else { 1.0 };
        let mut q = vec![0.0; n];
        let mut pdiag = vec![2.0 * self.trust_weight; base];
        match p.objective {
            Objective::MinTime => q[lay.sigma()] = colscale(lay.sigma()),
            Objective::LeastEffort => {
                let (w_r, w_a) = self.effort_weights();
                for kk in 0..k {
                    for (ci, w) in [(0, w_r), (1, w_a)] {
                        let col = lay.c(kk) + ci;
                        let sc = colscale(col);
                        pdiag[col] += 2.0 * w * sc * sc / dt;
                        q[col] = 2.0 * w * sc * r.controls[kk][ci] / dt;
                    }
                }
            }
        }
        for qi in q.iter_mut().skip(base) {
            *qi = p.scp.penalty;
        }
        let colptr: Vec<usize> = (0..=n).map(|c| c.min(base)).collect();
        let pm = CscMatrix::new(n, n, colptr, (0..base).collect(), pdiag);
        let m_eq = eq.b.len();
        let (mut i, mut j, mut v) = (eq.i, eq.j, eq.v);
        i.extend(ineq.i.iter().map(|r| r + m_eq));
        j.extend(ineq.j);
        v.extend(ineq.v);
        let mut b = eq.b;
        b.extend(ineq.b);
        let mut unit_rows = eq.unit_rows;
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
        let start = Instant::now();
        let mut solver = match DefaultSolver::new(&pm, &q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(e) => return (None, format!("setup failed: {e}"), 0.0, n),
        };
        solver.solve();
        let time = start.elapsed().as_secs_f64();
        let status = solver.solution.status;
        let name = format!("{status:?} in {}", solver.solution.iterations);
        if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            return (None, name, time, n);
        }
        let delta = &solver.solution.x;
        let depths: Vec<Vec<f64>> = r.y.iter().map(|y| self.depths(y)).collect();
        let mut x = r.pack(lay, &depths);
        for (jj, xj) in x.iter_mut().enumerate() {
            *xj += delta[jj] * self.scale[jj];
        }
        let cand = Reference {
            controls: (0..k).map(|kk| [x[lay.c(kk)], x[lay.c(kk) + 1]]).collect(),
            sigma: x[lay.sigma()],
            s: std::iter::once(r.s[0])
                .chain((1..=k).map(|kk| [x[lay.s(kk)], x[lay.s(kk) + 1], x[lay.s(kk) + 2], x[lay.s(kk) + 3]]))
                .collect(),
            y: std::iter::once(r.y[0].clone()).chain((1..=k).map(|kk| x[lay.y(kk)..lay.y(kk) + ny].to_vec())).collect(),
        };
        let slack: f64 = delta[base..].iter().map(|s| s.max(0.0)).sum();
        let predicted = self.cost(&cand) + p.scp.penalty * slack;
        (Some((cand, predicted)), name, time, n)
    }

    /// One SCP iteration: solve the subproblem, then roll out its controls along the step,
    /// backtracking until the merit falls by a fair share of what the subproblem predicted.
    /// The trust weight follows: loosened when the full step did as predicted, tightened
    /// when it had to be shortened or was refused.
    pub fn iterate(&mut self, iteration: usize) -> IterRecord {
        let (solved, name, time, variables) = self.subproblem();
        let mut rec = IterRecord {
            iteration,
            time_s: self.reference.sigma,
            cost: self.cost(&self.reference),
            violation: self.violation(&self.reference),
            predicted: 0.0,
            actual: 0.0,
            trust_weight: self.trust_weight,
            step: 0.0,
            subproblem: name,
            variables,
            solve_time_s: time,
            accepted: false,
        };
        let Some((lin, predicted_merit)) = solved else {
            self.trust_weight *= 4.0;
            return rec;
        };
        rec.predicted = self.merit - predicted_merit;
        let y0 = self.reference.y[0].clone();
        let mut last_failure = None;
        for alpha in [1.0, 0.5, 0.25, 0.125] {
            let r = &self.reference;
            let mix = |a: f64, b: f64| a + alpha * (b - a);
            let controls: Vec<[f64; 2]> =
                r.controls.iter().zip(&lin.controls).map(|(a, b)| [mix(a[0], b[0]), mix(a[1], b[1])]).collect();
            let guess: Vec<Vec<f64>> =
                r.y.iter().zip(&lin.y).map(|(a, b)| a.iter().zip(b).map(|(x, y)| mix(*x, *y)).collect()).collect();
            let sigma = mix(r.sigma, lin.sigma);
            let controls = self.correct_offset(&controls, sigma).unwrap_or(controls);
            match self.rollout(&controls, sigma, &y0, Some(&guess)) {
                Err(f) => last_failure = Some(f),
                Ok(cand) => {
                    let m = self.merit_of(&cand);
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

    /// Runs the SCP loop to a status; observers see every iteration. It stops when the
    /// subproblem, at no more than the initial trust weight, predicts almost no gain: a
    /// stationary point of the penalised problem.
    pub fn solve(mut self, observers: &mut [&mut dyn PlanObserver]) -> Plan {
        let p = self.problem;
        let mut records = Vec::new();
        let mut status = PlanStatus::IterationLimit;
        let mut rejections = 0;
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
            if stationary {
                if weight_used <= p.scp.trust_weight * (1.0 + 1e-12) {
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
                // Small only because the trust region is tight: loosen it and look again.
                self.trust_weight = (weight_used / 8.0).max(p.scp.trust_weight);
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
        let k = self.lay.k;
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
