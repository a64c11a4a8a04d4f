//! The condensed convex subproblem about a reference, and its solution with Clarabel (the
//! only file that touches Clarabel).

use std::collections::BTreeMap;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use rayon::prelude::*;

use super::condense::{self, Sensitivities, SingularStep};
use super::constraints::{Constraints, Soft, Var};
use super::decision::{column_scale, Rows, SIGMA};
use super::objective::Cost;
use super::rollout::{Reference, Worlds};
use super::StepControls;
use super::{Objective, PlanProblem};

/// Soft rows more than this many units inside their bounds start out of the subproblem.
const SCREEN_UNITS: f64 = 0.1;

/// A side of a two-sided bound (a mirror pair) starts out of the subproblem when it is more
/// than this share of the bound's width inside, at the reference and at the last solution:
/// such a bound's width can be far below its unit (the steady end's is 0.15 % of a size).
const SCREEN_WIDTH_SHARE: f64 = 0.05;

/// How a subproblem ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SubproblemStatus {
    /// Not solved (the iteration failed before it, or nothing ran yet).
    #[default]
    NotRun,
    /// The box step's Newton matrix was singular at this planning step: no linearisation.
    SingularStep(usize),
    /// Clarabel could not be set up.
    SetupFailed,
    /// Clarabel's status.
    Clarabel(SolverStatus),
}

impl SubproblemStatus {
    /// Clarabel solved it (to full or reduced accuracy).
    pub fn solved(self) -> bool {
        matches!(self, Self::Clarabel(SolverStatus::Solved | SolverStatus::AlmostSolved))
    }
}

impl std::fmt::Display for SubproblemStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotRun => f.write_str("not run"),
            Self::SingularStep(k) => write!(f, "singular box step at step {k}"),
            Self::SetupFailed => f.write_str("subproblem setup failed"),
            Self::Clarabel(s) => f.write_str(match s {
                SolverStatus::Unsolved => "not solved",
                SolverStatus::Solved => "solved",
                SolverStatus::AlmostSolved => "solved to reduced accuracy",
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => "infeasible",
                SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => "unbounded",
                SolverStatus::MaxIterations => "stopped at Clarabel's iteration limit",
                SolverStatus::MaxTime => "stopped at Clarabel's time limit",
                SolverStatus::NumericalError => "numerical error in Clarabel",
                SolverStatus::InsufficientProgress => "Clarabel made insufficient progress",
                SolverStatus::CallbackTerminated => "stopped by a callback",
            }),
        }
    }
}

/// A subproblem's answer: the controls and time it proposes, and the states it predicts
/// (the starting point of the rollout's Newton iterations).
pub(super) struct Candidate {
    pub controls: Vec<StepControls>,
    pub sigma: f64,
    pub y: Vec<Vec<f64>>,
    /// Each scenario's predicted states.
    pub worlds: Vec<Vec<Vec<f64>>>,
}

/// The condensed subproblem about a reference: its linearisation, rows and objective.
pub(super) struct Subproblem<'a> {
    problem: &'a PlanProblem,
    pub soft: Vec<Soft>,
    /// Gradient of every soft constraint in the subproblem's columns (natural units).
    pub grads: Vec<Vec<f64>>,
    sens: Sensitivities,
    /// Each scenario's sensitivities.
    world_sens: Vec<Sensitivities>,
    eq: Rows,
    hard: Rows,
    /// Mirror pairs of soft rows: `mirrors[i]` for the second of two rows whose gradients are
    /// opposite apart from the time's column (the two sides of one two-sided bound).
    mirrors: Vec<bool>,
    /// Whether a mirror pair shares a lifted column (off only to test that it changes nothing).
    share_columns: bool,
    colscale: Vec<f64>,
    /// The objective's Hessian (upper triangle, scaled columns) and gradient; the columns are
    /// the decisions, then one auxiliary column per step for the regularisation.
    hessian: BTreeMap<(usize, usize), f64>,
    q: Vec<f64>,
}

/// A solved subproblem.
pub(super) struct Proposal {
    pub cand: Candidate,
    /// The deviation in the subproblem's columns, natural units.
    pub d: Vec<f64>,
    pub predicted: f64,
    pub status: SubproblemStatus,
    /// Clarabel's status, rows and passes, for people.
    pub note: String,
    pub variables: usize,
    /// The soft rows (equalities aside, always in) near their bound at the solution, as the
    /// screen judges them: where the next subproblem starts ([`Subproblem::solve`]'s `near`).
    pub near: Vec<bool>,
    /// What the answer cost Clarabel: its solves (one per pass) and their iterations.
    pub effort: Effort,
}

/// Clarabel's work: solves and interior-point iterations (each one a factorisation of the
/// KKT system; the factorisations are half of a reduced-model plan's time).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Effort {
    /// Clarabel solves.
    pub solves: usize,
    /// Their interior-point iterations, summed.
    pub iterations: usize,
}

/// A soft constraint's gradient in the subproblem's columns (natural units), from the
/// nominal world's sensitivities and each scenario's.
fn dense_grad(sens: &Sensitivities, worlds: &[Sensitivities], grad: &[(Var, f64)]) -> Vec<f64> {
    let n = sens.ncol;
    let width = |k: usize| sens.layout.width(k);
    let mut g = vec![0.0; n];
    for &(v, c) in grad {
        let row = match v {
            Var::Y(k, i) => &sens.y[k][i * n..i * n + width(k)],
            Var::Z(k, j) => &sens.z[k][(j - 1) * n..(j - 1) * n + width(k)],
            Var::WorldY(w, k, i) => &worlds[w].y[k][i * n..i * n + width(k)],
            Var::WorldZ(w, k, j) => &worlds[w].z[k][(j - 1) * n..(j - 1) * n + width(k)],
            Var::Cross => &sens.cross[..],
            Var::Scope(k) => &sens.scope[k][..],
            Var::Sigma => {
                g[SIGMA] += c;
                continue;
            }
        };
        g.iter_mut().zip(row).for_each(|(gi, ri)| *gi += c * ri);
    }
    g
}

/// The states a linearisation predicts at the deviation `d`: `y + S d` at every step.
fn predicted(y: &[Vec<f64>], sens: &Sensitivities, d: &[f64]) -> Vec<Vec<f64>> {
    let n = sens.ncol;
    y.iter()
        .enumerate()
        .map(|(kk, yk)| {
            let w = sens.layout.width(kk);
            yk.iter()
                .enumerate()
                .map(|(i, v)| v + sens.y[kk][i * n..i * n + w].iter().zip(d).map(|(a, b)| a * b).sum::<f64>())
                .collect()
        })
        .collect()
}

/// Rows at least this dense in the decisions are worth a lifted column when they pair up.
const LIFT_FROM_NONZEROS: usize = 8;

/// Which soft rows are the mirror of the row before them: the same kind, and a gradient that
/// is exactly the other's negated in every column but the time's (both sides of a two-sided
/// bound, `|q| <= tol`), dense enough that one shared column `w = grad . d` for the pair
/// costs less in Clarabel's factorisation than two dense rows.
fn mirror_pairs(soft: &[Soft], grads: &[Vec<f64>]) -> Vec<bool> {
    let mut mirrors = vec![false; soft.len()];
    for i in 1..soft.len() {
        let (a, b) = (&grads[i - 1], &grads[i]);
        let dense = a.iter().filter(|g| **g != 0.0).count() >= LIFT_FROM_NONZEROS;
        let opposite = a.iter().zip(b).enumerate().all(|(c, (x, y))| c == SIGMA || *x == -*y);
        mirrors[i] = !mirrors[i - 1]
            && soft[i].kind == soft[i - 1].kind
            && !soft[i].equality
            && !soft[i - 1].equality
            && dense
            && opposite;
    }
    mirrors
}

/// A subproblem that did not give a proposal.
pub(super) struct Failed(pub SubproblemStatus);

impl<'a> Subproblem<'a> {
    /// The condensed subproblem about the reference `r` in `worlds` (see the module docs):
    /// sensitivities, hard rows, soft rows with dense gradients, objective and the trust
    /// region's `trust_weight`.
    pub(super) fn about(
        problem: &'a PlanProblem,
        worlds: &Worlds,
        rows: &Constraints,
        cost: &Cost,
        r: &Reference,
        trust_weight: f64,
    ) -> Result<Self, Failed> {
        let p = problem;
        let k = p.steps;
        let dt = r.sigma / k as f64;
        let nz = p.bands.depth_nodes[1];
        let singular = |SingularStep(step)| Failed(SubproblemStatus::SingularStep(step));
        let frame = p.line_frame();
        // Each world's sensitivities are its own: computed in parallel where there are several
        // (no pool job otherwise: see `Worlds::rollout`).
        let layout = p.layout();
        let nominal = || condense::sensitivities(layout, &p.model, &worlds.nominal.disc, r, &r.y, nz, &frame);
        let (sens, world_sens) = if worlds.scenarios.is_empty() {
            (nominal(), Ok(Vec::new()))
        } else {
            rayon::join(nominal, || {
                worlds
                    .scenarios
                    .par_iter()
                    .zip(&r.worlds)
                    .map(|(w, y)| condense::sensitivities(layout, w.model, &w.disc, r, y, nz, &frame))
                    .collect::<Result<Vec<_>, _>>()
            })
        };
        let (sens, world_sens) = (sens.map_err(singular)?, world_sens.map_err(singular)?);
        let ncol = sens.ncol;
        let colscale: Vec<f64> = (0..ncol).map(column_scale).collect();
        let (eq, hard) = rows.hard_rows(r, cost.time_cap);
        let soft = rows.soft(worlds, r);
        let grads: Vec<Vec<f64>> = soft.iter().map(|c| dense_grad(&sens, &world_sens, &c.grad)).collect();
        let mirrors = mirror_pairs(&soft, &grads);
        // Objective and trust region (in scaled deviations).
        let mut hessian = BTreeMap::new();
        let mut add = |a: usize, b: usize, v: f64| *hessian.entry((a.min(b), a.max(b))).or_insert(0.0) += v;
        for c in 0..ncol {
            add(c, c, 2.0 * trust_weight);
        }
        let mut q = vec![0.0; ncol];
        if p.objective == Objective::MinTime && !cost.smoothing() {
            q[SIGMA] = colscale[SIGMA];
        }
        if p.objective == Objective::LeastEffort {
            let (w_r, w_a) = cost.effort_weights();
            for kk in 0..k {
                for (ci, w) in [(0, w_r), (1, w_a)] {
                    let col = layout.control(kk, ci);
                    let sc = colscale[col];
                    add(col, col, 2.0 * w * sc * sc / dt);
                    q[col] = 2.0 * w * sc * r.controls[kk][ci] / dt;
                }
            }
        }
        // The turn-acceleration regularisation c sum |rho_(k+1) - rho_k| (c = w / (r_max dt)):
        // an auxiliary column t_k >= |rho_(k+1) - rho_k| per step, costing c t_k; its
        // dependence on sigma (as 1 / sigma) enters the time's gradient.
        let mut colscale = colscale;
        let mut hard = hard;
        let c = cost.regularisation_scale(r.sigma);
        if c > 0.0 {
            for kk in 0..k {
                let aux = ncol + kk;
                colscale.push(colscale[layout.control(0, 0)]);
                q.push(c * colscale[aux]);
                let diff = r.controls[kk][0] - if kk > 0 { r.controls[kk - 1][0] } else { r.start_rho() };
                for sgn in [1.0, -1.0] {
                    let mut row = vec![(layout.control(kk, 0), sgn), (aux, -1.0)];
                    if kk > 0 {
                        row.push((layout.control(kk - 1, 0), -sgn));
                    } else {
                        row.push((SIGMA, -sgn * r.start_rho_per_sigma()));
                    }
                    hard.push(&row, -sgn * diff);
                }
            }
            q[SIGMA] -= cost.regularisation(&r.controls, r.sigma) / r.sigma * colscale[SIGMA];
        }
        // The heading turned and the speed's total variation: an auxiliary column per step,
        // `t_k >= |control_k|`, costing the weight times `t_k`.
        for (ci, weight) in [(0, cost.heading_weight()), (1, cost.speed_weight())] {
            if weight > 0.0 {
                for kk in 0..k {
                    let aux = colscale.len();
                    colscale.push(colscale[layout.control(0, ci)]);
                    q.push(weight * colscale[aux]);
                    for sgn in [1.0, -1.0] {
                        hard.push(&[(layout.control(kk, ci), sgn), (aux, -1.0)], -sgn * r.controls[kk][ci]);
                    }
                }
            }
        }
        Ok(Self {
            problem,
            sens,
            world_sens,
            soft,
            grads,
            eq,
            hard,
            mirrors,
            share_columns: true,
            colscale,
            hessian,
            q,
        })
    }

    /// The mirror pairs that share a column.
    #[cfg(test)]
    pub(super) fn mirror_count(&self) -> usize {
        self.mirrors.iter().filter(|m| **m).count()
    }

    /// The same subproblem with every mirror pair written out as two rows.
    #[cfg(test)]
    pub(super) fn without_mirrors(mut self) -> Self {
        self.share_columns = false;
        self
    }

    /// Solves the subproblem about `r` (the reference it was built about) with the soft
    /// constraints' values `values` (the reference's, or a second-order correction's), the
    /// candidate's cost by `cost`. The soft rows far inside
    /// their bounds are left out, and any the solution would break are added and the
    /// subproblem solved again, so the answer is the full subproblem's. A side of a two-sided
    /// bound counts as far inside by its bound's width, not its unit; a row `near` its bound
    /// at the last solution starts in (the active set changes little from one iteration to
    /// the next).
    pub(super) fn solve(&self, r: &Reference, cost: &Cost, values: &[f64], near: &[bool]) -> Result<Proposal, Failed> {
        let lin = self;
        let p = self.problem;
        let k = p.steps;
        let layout = p.layout();
        let (soft, colscale) = (&lin.soft, &lin.colscale);
        let ncol = colscale.len();
        let widths = self.pair_widths(values);
        let mut included: Vec<bool> = (0..soft.len())
            .map(|i| near.get(i).copied().unwrap_or(false) || self.within_screen(i, values[i], widths[i]))
            .collect();
        let mut passes = 0;
        let mut effort = Effort::default();
        let (x, at, status, note, n) = loop {
            passes += 1;
            let rows: Vec<usize> = (0..soft.len()).filter(|&i| included[i]).collect();
            let (x, status, iterations, n) = self.solve_qp(values, &rows)?;
            effort.solves += 1;
            effort.iterations += iterations as usize;
            let at = self.values_at(values, &x);
            // A left-out row the step would break joins, and the subproblem is solved again.
            let mut added = 0;
            for i in 0..soft.len() {
                if !included[i] && at[i] > 1e-9 * soft[i].unit {
                    included[i] = true;
                    added += 1;
                }
            }
            if added == 0 {
                let note =
                    format!("{status} in {iterations}; {}/{} soft rows; {passes} pass(es)", rows.len(), soft.len());
                break (x, at, status, note, n);
            }
        };
        let near: Vec<bool> =
            (0..soft.len()).map(|i| !soft[i].equality && self.within_screen(i, at[i], widths[i])).collect();
        let d: Vec<f64> = (0..ncol).map(|c| x[c] * colscale[c]).collect();
        let y = predicted(&r.y, &lin.sens, &d);
        let worlds = r.worlds.iter().zip(&lin.world_sens).map(|(y, s)| predicted(y, s, &d)).collect();
        let cand = Candidate {
            controls: (0..k)
                .map(|kk| {
                    std::array::from_fn(|i| {
                        r.controls[kk][i] + if i < layout.stride { d[layout.control(kk, i)] } else { 0.0 }
                    })
                })
                .collect(),
            sigma: r.sigma + d[SIGMA],
            y,
            worlds,
        };
        let slack: f64 = x[ncol..].iter().map(|s| s.max(0.0)).sum();
        let predicted = cost.of_controls(&cand.controls, cand.sigma) + p.scp.penalty * slack;
        Ok(Proposal { cand, d, predicted, status, note, variables: n, near, effort })
    }

    /// Whether soft row `i` at `value` is near enough its bound to be in the subproblem: within
    /// [`SCREEN_WIDTH_SHARE`] of its bound's width for a side of a two-sided bound, within
    /// [`SCREEN_UNITS`] of its unit otherwise (an equality always).
    fn within_screen(&self, i: usize, value: f64, width: Option<f64>) -> bool {
        let c = &self.soft[i];
        match width {
            Some(w) => value > -SCREEN_WIDTH_SHARE * w,
            None => c.equality || value / c.unit > -SCREEN_UNITS,
        }
    }

    /// Every soft row's value the linearisation predicts at the solution `x` (scaled columns).
    fn values_at(&self, values: &[f64], x: &[f64]) -> Vec<f64> {
        let colscale = &self.colscale;
        values
            .iter()
            .zip(&self.grads)
            .map(|(v, g)| v + g.iter().enumerate().map(|(c, gc)| gc * colscale[c] * x[c]).sum::<f64>())
            .collect()
    }

    /// The width of the two-sided bound each row is a side of (the sum of both sides' values
    /// is minus twice the half-width), `None` for a row that is no side of one.
    fn pair_widths(&self, values: &[f64]) -> Vec<Option<f64>> {
        let m = &self.mirrors;
        (0..values.len())
            .map(|i| {
                let other = if m[i] { Some(i - 1) } else { (i + 1 < m.len() && m[i + 1]).then_some(i + 1) };
                other.map(|o| -(values[i] + values[o])).filter(|w| *w > 0.0)
            })
            .collect()
    }

    /// The equality and inequality rows of a solve with the soft rows `rows`, and the number
    /// of variables: the decisions, a slack per soft row, then a lifted column per shared
    /// mirror pair. Each soft row `g + grad d <= unit * slack` (both signs for an equality),
    /// `slack >= 0`; the two rows of a shared pair through their column `w = grad d`.
    fn rows_with(&self, values: &[f64], rows: &[usize]) -> (Rows, Rows, usize) {
        let Subproblem { soft, grads, eq, hard, mirrors, colscale, .. } = self;
        let ncol = colscale.len();
        let shared: Vec<bool> =
            rows.windows(2).map(|w| self.share_columns && w[1] == w[0] + 1 && mirrors[w[1]]).collect();
        let lifted = shared.iter().filter(|s| **s).count();
        let n = ncol + rows.len() + lifted;
        let mut ineq = hard.clone();
        let mut eq = eq.clone();
        let mut column = ncol + rows.len();
        for (s, &i) in rows.iter().enumerate() {
            let c = &soft[i];
            let slack = ncol + s;
            let pair_first = shared.get(s).copied().unwrap_or(false);
            let pair_second = s > 0 && shared[s - 1];
            if pair_first {
                // w = grad d over every column but the time's, in the row's unit.
                let mut def: Vec<(usize, f64)> =
                    grads[i].iter().enumerate().filter(|(j, _)| *j != SIGMA).map(|(j, v)| (j, v / c.unit)).collect();
                def.push((column, -1.0));
                eq.push_row(&def, 0.0, true);
            }
            for sgn in if c.equality { &[1.0, -1.0][..] } else { &[1.0][..] } {
                let mut row: Vec<(usize, f64)> = if pair_first || pair_second {
                    let w = if pair_first { column } else { column - 1 };
                    // The mirror's part is -w in the first row's unit.
                    let k = if pair_first { 1.0 } else { -soft[i - 1].unit / c.unit };
                    vec![(SIGMA, sgn * grads[i][SIGMA] / c.unit), (w, sgn * k)]
                } else {
                    grads[i].iter().enumerate().map(|(j, v)| (j, sgn * v / c.unit)).collect()
                };
                row.push((slack, -1.0));
                ineq.push_row(&row, -sgn * values[i] / c.unit, true);
            }
            if pair_first {
                column += 1;
            }
            ineq.push_row(&[(slack, -1.0)], 0.0, true);
        }
        (eq, ineq, n)
    }

    /// One Clarabel solve of the subproblem with the soft rows `rows`: the scaled deviations
    /// (then the slacks), the status, Clarabel's iterations and the number of variables.
    fn solve_qp(&self, values: &[f64], rows: &[usize]) -> Result<(Vec<f64>, SubproblemStatus, u32, usize), Failed> {
        let Subproblem { colscale, hessian, q, .. } = self;
        let ncol = colscale.len();
        let (eq, ineq, n) = self.rows_with(values, rows);
        let colscale = |c: usize| if c < ncol { colscale[c] } else { 1.0 };
        let mut qq = q.to_vec();
        qq.resize(ncol + rows.len(), self.problem.scp.penalty);
        qq.resize(n, 0.0);
        let (pi, pj, pv): (Vec<usize>, Vec<usize>, Vec<f64>) = {
            let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
            for (&(i, j), &v) in hessian {
                a.push(i);
                b.push(j);
                c.push(v);
            }
            (a, b, c)
        };
        let pm = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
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
        // Without iterative refinement first (a third of Clarabel's time on these dense rows,
        // the same solution to 1e-9); with it if that does not solve, as before.
        let mut last = SubproblemStatus::SetupFailed;
        let mut solved = None;
        for refine in [false, true] {
            let settings = DefaultSettings {
                verbose: false,
                presolve_enable: false,
                direct_solve_method: "qdldl".into(),
                max_iter: 200,
                iterative_refinement_enable: refine,
                ..Default::default()
            };
            let Ok(mut solver) = DefaultSolver::new(&pm, &qq, &a, &b, &cones, settings) else {
                continue;
            };
            solver.solve();
            last = SubproblemStatus::Clarabel(solver.solution.status);
            if matches!(solver.solution.status, SolverStatus::Solved) || (refine && last.solved()) {
                solved = Some(solver.solution);
                break;
            }
        }
        let Some(solution) = solved else {
            return Err(Failed(last));
        };
        let status = SubproblemStatus::Clarabel(solution.status);
        // The lifted columns are the subproblem's own: the caller sees decisions and slacks.
        Ok((solution.x[..ncol + rows.len()].to_vec(), status, solution.iterations, n))
    }
}
