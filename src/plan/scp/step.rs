//! One SCP iteration: the subproblem's step, its acceptance along the step (backtracking and
//! a second-order correction) and the trust region's weight.

use std::time::Instant;

use super::Planner;
use crate::plan::rollout::{Guess, Reference, RolloutFailure};
use crate::plan::subproblem::{Candidate, Effort, Failed, Subproblem};
use crate::plan::track::correct_offset;
use crate::plan::{IterRecord, Phase, StepControls};

impl Planner<'_> {
    /// One SCP iteration: solve the subproblem, then roll out its controls along the step,
    /// backtracking until the merit falls by a fair share of what the subproblem predicted.
    /// The trust weight follows: loosened when the full step did as predicted, tightened
    /// when it had to be shortened or was refused.
    pub fn iterate(&mut self, iteration: usize) -> IterRecord {
        let tr = &self.problem.scp.trust_region;
        let start = Instant::now();
        let lin =
            Subproblem::about(self.problem, &self.worlds, &self.rows, &self.cost, &self.reference, self.trust.weight);
        let proposal = lin.as_ref().map_err(|f| Failed(f.0)).and_then(|lin| {
            let values: Vec<f64> = lin.soft.iter().map(|c| c.value).collect();
            lin.solve(&self.reference, &self.cost, &values, &self.near)
        });
        let mut rec = IterRecord {
            iteration,
            phase: if self.cost.smoothing() { Phase::Smoothing } else { Phase::Objective },
            time_s: self.reference.sigma,
            cost: self.cost.of(&self.reference),
            violation: self.violation(&self.reference),
            predicted: 0.0,
            actual: 0.0,
            trust_weight: self.trust.weight,
            step: 0.0,
            subproblem: String::new(),
            subproblem_status: Default::default(),
            variables: 0,
            solve_time_s: start.elapsed().as_secs_f64(),
            accepted: false,
            qp_solves: 0,
            interior_point_iterations: 0,
        };
        let (lin, mut prop) = match (lin, proposal) {
            (Ok(lin), Ok(prop)) => (lin, prop),
            (Err(Failed(status)), _) | (_, Err(Failed(status))) => {
                rec.subproblem = status.to_string();
                rec.subproblem_status = status;
                self.trust.refused();
                return rec;
            }
        };
        rec.subproblem = prop.note.clone();
        count(&mut rec, prop.effort);
        self.near = std::mem::take(&mut prop.near);
        rec.subproblem_status = prop.status;
        rec.variables = prop.variables;
        rec.predicted = self.merit - prop.predicted;
        let mut last_failure = None;
        for &alpha in &tr.step_fractions {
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
                    if self.merit - m < tr.correct_below * rec.predicted {
                        let t0 = Instant::now();
                        let values: Vec<f64> = self
                            .rows
                            .soft(&self.worlds, t)
                            .iter()
                            .zip(&lin.grads)
                            .map(|(c, g)| c.value - g.iter().zip(&prop.d).map(|(a, b)| a * b).sum::<f64>())
                            .collect();
                        if let Ok(mut p2) = lin.solve(&self.reference, &self.cost, &values, &self.near) {
                            rec.solve_time_s += t0.elapsed().as_secs_f64();
                            count(&mut rec, p2.effort);
                            self.near = std::mem::take(&mut p2.near);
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
                Err(f) => {
                    self.slack = f.slack.or(self.slack);
                    last_failure = Some(f);
                }
                Ok((cand, m)) => {
                    let actual = self.merit - m;
                    if actual >= tr.accept_share * alpha * rec.predicted.max(0.0) && actual >= -1e-12 * self.merit.abs()
                    {
                        rec.time_s = cand.sigma;
                        rec.cost = self.cost.of(&cand);
                        rec.violation = self.violation(&cand);
                        rec.actual = actual;
                        rec.step = alpha;
                        rec.accepted = true;
                        let ratio = if rec.predicted > 0.0 { actual / rec.predicted } else { 1.0 };
                        self.trust.accepted(alpha, ratio);
                        self.merit = m;
                        self.reference = cand;
                        return rec;
                    }
                }
            }
        }
        if let Some(f) = last_failure {
            rec.subproblem = match f.slack {
                Some(s) => format!("{}; rollout went slack at step {} (node {})", rec.subproblem, f.step, s.node),
                None => format!("{}; rollout failed at step {} (residual {:.1e})", rec.subproblem, f.step, f.residual),
            };
        }
        self.trust.refused();
        rec
    }

    /// The rollout a fraction `alpha` of the way to a candidate, the vessel's final offset
    /// corrected (see [`correct_offset`]).
    fn trial(&mut self, cand: &Candidate, alpha: f64) -> Result<Reference, RolloutFailure> {
        let r = &self.reference;
        let mix = |a: f64, b: f64| a + alpha * (b - a);
        let controls: Vec<StepControls> =
            r.controls.iter().zip(&cand.controls).map(|(a, b)| std::array::from_fn(|i| mix(a[i], b[i]))).collect();
        let blend = |from: &[Vec<f64>], to: &[Vec<f64>]| -> Vec<Vec<f64>> {
            from.iter().zip(to).map(|(a, b)| a.iter().zip(b).map(|(x, y)| mix(*x, *y)).collect()).collect()
        };
        let y = blend(&r.y, &cand.y);
        let worlds: Vec<Vec<Vec<f64>>> = r.worlds.iter().zip(&cand.worlds).map(|(a, b)| blend(a, b)).collect();
        let sigma = mix(r.sigma, cand.sigma);
        let corrected = correct_offset(self.problem, r.s[0], self.rows.lines.vessel_offset_m, &controls, sigma);
        let controls = corrected.unwrap_or(controls);
        self.worlds.rollout(&controls, sigma, Some(&Guess { y: &y, worlds: &worlds }))
    }
}

/// Adds a solve's Clarabel work to the iteration's record.
fn count(rec: &mut IterRecord, effort: Effort) {
    rec.qp_solves += effort.solves;
    rec.interior_point_iterations += effort.iterations;
}
