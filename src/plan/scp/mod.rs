//! The planner and its loop: set-up from a starting guess or a warm start, the SCP driver
//! with its statuses and phases, and the plan it returns. The planner owns its parts: the
//! worlds and their rollouts ([`super::rollout`]), the constraint rows
//! ([`super::constraints`]), the cost in its phase ([`super::objective`]) and the trust
//! region ([`super::trust`]); each iteration builds a Clarabel subproblem
//! ([`super::subproblem`]) about the reference ([`step`]), and [`finish`] reads the plan off.

mod finish;
mod step;

use super::constraints::Constraints;
use super::guess::{self, Naive, RADIUS_FACTORS, SETTLE_LENGTHS};
use super::objective::Cost;
use super::rollout::{Reference, World, Worlds};
use super::track::vel;
use super::trust::TrustRegion;
use super::{
    GoalLines, IterRecord, Objective, Plan, PlanError, PlanObserver, PlanProblem, PlanStatus, Schedule, Slack,
    StepControls,
};
use crate::disc::AnyDisc;
use crate::sim;

/// The constrained nodes' mean cross-track position relative to the tow point, to starboard
/// of the heading `psi0`, m: the section's feather in a cross current.
fn feather(d: &AnyDisc, problem: &PlanProblem, y: &[f64], psi0: f64) -> f64 {
    let top = nalgebra::Vector3::new(0.0, 0.0, -problem.model.tow_depth);
    let r = d.positions(&problem.model, y, top);
    let normal = nalgebra::Vector3::new(psi0.cos(), -psi0.sin(), 0.0);
    let [a, b] = problem.bands.depth_nodes;
    (a..=b).map(|j| (r[j] - top).dot(&normal)).sum::<f64>() / (b + 1 - a) as f64
}

/// The steady tow on the scope `to` from the steady tow `y` on `from`: the drum's length moved
/// in a few steps, each solved from the last.
fn steady_on_scope(
    stepper: &mut sim::Stepper<'_>,
    mut y: Vec<f64>,
    tow: nalgebra::Vector3<f64>,
    from: f64,
    to: f64,
) -> Result<Vec<f64>, String> {
    let top = stepper.disc.tow_boundary(stepper.model, &y, tow.x.atan2(tow.y), tow.norm());
    let top = crate::disc::Boundary { velocity: tow, ..top };
    const PARTS: usize = 4;
    for i in 1..=PARTS {
        let scope = from + (to - from) * i as f64 / PARTS as f64;
        let reel = crate::disc::Reel { scope, rate: 0.0 };
        let bc = top.with_reel(Some(crate::disc::ReelStep { start: reel, end: reel }));
        stepper
            .solve_steady(&mut y, bc)
            .map_err(|e| format!("on a scope of {scope:.1} m: {}", sim::SteadyError::from(e)))?;
    }
    Ok(y)
}

/// The new lines of `problem`'s goal ([`GoalLines`]): the steady tows at the start and at the
/// goal on the planning grid, as the planner sets them up (what an ensemble judges its runs'
/// array against).
pub fn goal_lines(problem: &PlanProblem) -> Result<GoalLines, PlanError> {
    // The lines are the nominal world's: the scenarios' steady starts are not needed.
    let nominal = PlanProblem { scenarios: Vec::new(), ..problem.clone() };
    Planner::bare(&nominal).map(|p| p.rows.lines)
}

/// The planner: owns the worlds, the constraints, the cost in its phase, the trust region and
/// the reference; does one SCP iteration at a time ([`Planner::iterate`]) and
/// [`Planner::solve`] drives the loop.
pub struct Planner<'a> {
    problem: &'a PlanProblem,
    /// The nominal world and the scenarios, each on its planning grid: the planner knows the
    /// states only through their discretisations (tensions, chords, boundary rows, box step).
    worlds: Worlds<'a>,
    /// The soft and hard rows and what they are measured against.
    rows: Constraints<'a>,
    /// The objective in its phase.
    cost: Cost<'a>,
    trust: TrustRegion<'a>,
    reference: Reference,
    merit: f64,
    /// The least time found (or, for a warm start, given), once smoothing started from it.
    least_time: Option<f64>,
    /// The last trial whose reduced-model rollout went slack (and was refused).
    slack: Option<Slack>,
    /// The soft rows near their bound at the last subproblem's solution: where the next starts.
    near: Vec<bool>,
}

impl<'a> Planner<'a> {
    /// Time steps of the plan.
    fn k(&self) -> usize {
        self.problem.steps
    }

    /// Sets up the planner from the best naive maneuver: a turn onto the goal (the plain arc,
    /// or for a reversal onto a close line a wider "bulb" turn: the smallest radius of
    /// [`RADIUS_FACTORS`] whose rollout keeps the depth band), then the speed change, then
    /// straight for [`SETTLE_LENGTHS`] cable lengths.
    pub fn new(problem: &'a PlanProblem) -> Result<Self, PlanError> {
        Self::from_start(problem, SETTLE_LENGTHS)
    }
    /// [`Planner::new`] with the straight run after the turn `settle` cable lengths long.
    pub fn from_start(problem: &'a PlanProblem, settle: f64) -> Result<Self, PlanError> {
        let mut planner = Self::bare(problem)?;
        let half = problem.goal.offset_m.abs() / 2.0;
        let mut best: Option<(f64, Reference)> = None;
        let mut failure = None;
        for f in RADIUS_FACTORS {
            let naive = guess::turn_onto_line(problem, f * half, settle);
            if naive.duration >= problem.time_s[1] && best.is_some() {
                break;
            }
            let r = match planner.rollout_naive(&naive) {
                Ok(r) => r,
                // A slack start says most about why none works: keep it.
                Err(e) => {
                    if !matches!(failure, Some(PlanError::Slack(_))) {
                        failure = Some(e);
                    }
                    continue;
                }
            };
            let v = planner.rows.band_violation(&planner.worlds, &r);
            if best.as_ref().is_none_or(|(bv, _)| v < *bv - 1e-9) {
                best = Some((v, r));
            }
            if v == 0.0 || naive.radius_m == 0.0 {
                break;
            }
        }
        let (_, r) = best.ok_or(failure.unwrap_or(PlanError::NoStart))?;
        planner.set_reference(r);
        Ok(planner)
    }

    /// Sets up the planner from a schedule (turn rate and speed at `steps + 1` knots, and the
    /// total time): a warm start from an earlier plan.
    pub fn warm(problem: &'a PlanProblem, schedule: &Schedule) -> Result<Self, PlanError> {
        let k = problem.steps;
        let (rates, speeds) = (&schedule.turn_rate_deg_s, &schedule.speed_m_s);
        if rates.len() != k + 1 || speeds.len() != k + 1 {
            return Err(PlanError::WarmStartLength { given: rates.len().min(speeds.len()), steps: k });
        }
        let mut planner = Self::bare(problem)?;
        planner.follow(schedule)?;
        Ok(planner)
    }

    /// Makes `schedule` (of the right length) the reference: its rollout from the steady
    /// starts, in the nominal world and every scenario.
    fn follow(&mut self, schedule: &Schedule) -> Result<(), PlanError> {
        let k = self.k();
        let (rates, speeds, winch) = (&schedule.turn_rate_deg_s, &schedule.speed_m_s, &schedule.winch_m_s);
        let dt = schedule.time_s / k as f64;
        let dw = |j: usize| if winch.len() == k + 1 { winch[j + 1] - winch[j] } else { 0.0 };
        let c: Vec<StepControls> =
            (0..k).map(|j| [rates[j + 1].to_radians() * dt, speeds[j + 1] - speeds[j], dw(j)]).collect();
        let r = self.worlds.rollout(&c, schedule.time_s, None)?;
        self.set_reference(r);
        Ok(())
    }

    /// Flies `schedule` in every world of this planner, its grids and steady starts kept (as
    /// [`Planner::warm`] would from scratch): each scenario's predicted bands.
    pub fn fly(&mut self, schedule: &Schedule) -> Result<Vec<super::ScenarioPrediction>, PlanError> {
        let k = self.k();
        if schedule.turn_rate_deg_s.len() != k + 1 || schedule.speed_m_s.len() != k + 1 {
            let given = schedule.turn_rate_deg_s.len().min(schedule.speed_m_s.len());
            return Err(PlanError::WarmStartLength { given, steps: k });
        }
        self.follow(schedule)?;
        Ok(self.scenario_predictions())
    }

    fn set_reference(&mut self, r: Reference) {
        self.merit = self.merit_of(&r);
        self.reference = r;
    }

    /// The worlds, their steady starts and the scales; the reference is the start.
    pub(super) fn bare(problem: &'a PlanProblem) -> Result<Self, PlanError> {
        let model = &problem.model;
        let start = guess::start_state(problem);
        let psi0 = start.heading_deg.to_radians();
        let (mut nominal, kind_scale) = World::new(problem, model, vel(psi0, start.speed))?;
        let goal_speed = problem.goal.speed_m_s.max(problem.limits.speed_m_s[0]);
        let goal_tow = vel(problem.goal.heading_rad(), goal_speed);
        let y_end = if model.current.is_steady() {
            sim::steady(&mut nominal.stepper, goal_tow)
        } else {
            // The goal's steady tow is in the current of the naive turn's end: the maneuver's
            // end is a decision, and over a turn a tide moves little.
            let at_end = model.frozen_at(guess::naive_time(problem));
            let mut stepper = crate::sim::Stepper::new(&at_end, nominal.disc.clone(), 1.0, 1e-11, 25);
            stepper.scale = nominal.stepper.scale.clone();
            sim::steady(&mut stepper, goal_tow)
        }
        .map_err(|e| PlanError::SteadyTow { which: "at the goal's speed", reason: format!("{e}") })?;
        let mut scenarios = Vec::with_capacity(problem.scenarios.len());
        for sc in &problem.scenarios {
            scenarios.push(World::new(problem, &sc.model, vel(psi0, start.speed))?.0);
        }
        // A re-plan's drum may be part-way out and running.
        let reel = problem.restart.as_ref().and_then(|r| r.winch);
        let (scope0, rate0) = reel.map_or((problem.start_scope_m(), 0.0), |r| (r.scope, r.rate));
        let s0 = [start.x, start.y, psi0, start.speed, problem.start_turn_rate_rad_s(), scope0, rate0];
        // With the winch the goal's steady tow is on the goal's scope (validation asks for one
        // where the array must settle at its steady depth).
        let end_scope = problem.winch.as_ref().and_then(|w| w.goal_scope_m);
        let y_end = match end_scope {
            Some(scope) => steady_on_scope(&mut nominal.stepper, y_end, goal_tow, problem.start_scope_m(), scope)
                .map_err(|e| PlanError::SteadyTow { which: "at the goal's speed and scope", reason: e })?,
            None => y_end,
        };
        let steady_depths = super::constraints::depths_on(&nominal.disc, model, &y_end, end_scope);
        let feather = |y: &[f64]| feather(&nominal.disc, problem, y, psi0);
        // A re-plan keeps its maneuver's lines.
        let lines = match &problem.restart {
            Some(restart) => restart.lines,
            None => GoalLines::new(problem.goal.offset_m, [feather(&nominal.y0), feather(&y_end)]),
        };
        let worlds = Worlds { nominal, scenarios, s0, winch: problem.winch.is_some() };
        Ok(Self {
            problem,
            reference: worlds.start(),
            rows: Constraints::new(problem, kind_scale, steady_depths, lines),
            cost: Cost::new(problem),
            trust: TrustRegion::new(problem.scp.trust_weight, &problem.scp.trust_region),
            merit: f64::INFINITY,
            least_time: None,
            slack: None,
            near: Vec::new(),
            worlds,
        })
    }

    fn rollout_naive(&mut self, naive: &Naive) -> Result<Reference, PlanError> {
        let controls = naive.controls(self.problem, self.k());
        Ok(self.worlds.rollout(&controls, naive.duration, None)?)
    }

    /// The merit of a reference: its cost plus the exact penalty on every violation.
    fn merit_of(&self, r: &Reference) -> f64 {
        self.cost.of(r) + self.problem.scp.penalty * self.violation(r)
    }

    /// Summed violation of every soft constraint at `r`, in penalty units.
    fn violation(&self, r: &Reference) -> f64 {
        self.rows.violation(&self.worlds, r)
    }

    /// Runs the SCP loop to a status; observers see every iteration. It stops when the
    /// subproblem, at no more than the initial trust weight, predicts almost no gain: a
    /// stationary point of the penalised problem. A converged least-time plan is then
    /// smoothed: a second run of the loop minimises the turn rate's total variation with the
    /// time held within the smoothing budget, and is kept if it still meets every constraint.
    ///
    /// A planner [`Planner::smoothing_from`] an earlier plan's least time smooths at once,
    /// within that plan's budget; only if that cannot meet the constraints does it look for
    /// the least time again.
    pub fn solve(mut self, observers: &mut [&mut dyn PlanObserver]) -> Plan {
        let mut records = Vec::new();
        if let Some(least) = self.least_time.filter(|_| self.smooths()) {
            let start = (self.reference.clone(), self.merit);
            if let Some(status) = self.smooth(least, observers, &mut records) {
                return self.finish(status, records);
            }
            if self.budget_spent(&records) {
                // Out of budget part-way (a re-plan in real time): where the smoothing got,
                // on the same base, for the next re-plan to carry on from.
                self.least_time = Some(least);
                return self.finish(PlanStatus::IterationLimit, records);
            }
            (self.reference, self.merit) = start;
        }
        self.least_time = None;
        let mut status = self.run(observers, &mut records);
        if matches!(status, PlanStatus::Converged | PlanStatus::Stalled) && self.smooths() {
            let least_time = (self.reference.clone(), self.merit);
            match self.smooth(self.reference.sigma, observers, &mut records) {
                Some(smoothed) => status = smoothed,
                None => (self.reference, self.merit) = least_time,
            }
        }
        self.finish(status, records)
    }

    /// Starts the smoothing from the least time `least_time_s` an earlier plan found (a warm
    /// round with tightened bands): its budget is measured from that time.
    pub fn smoothing_from(mut self, least_time_s: Option<f64>) -> Self {
        self.least_time = least_time_s;
        self
    }

    /// Whether the iterations a re-plan may take in all ([`super::ScpSettings::total_iterations`]) are spent.
    fn budget_spent(&self, records: &[IterRecord]) -> bool {
        self.problem.scp.total_iterations.is_some_and(|total| records.len() >= total)
    }

    fn smooths(&self) -> bool {
        self.problem.objective == Objective::MinTime && self.problem.smoothing_budget > 0.0
    }

    /// The smoothing phase from the reference, the time held within the budget of
    /// `least_time`: its status if it ended meeting every constraint (within
    /// [`super::FEASIBILITY_TOL`], as a plan is judged; the reference is then the smoothed
    /// plan, and `least_time` its base), `None` if not.
    fn smooth(
        &mut self,
        least_time: f64,
        observers: &mut [&mut dyn PlanObserver],
        records: &mut Vec<IterRecord>,
    ) -> Option<PlanStatus> {
        let p = self.problem;
        let cap = least_time * (1.0 + p.smoothing_budget);
        self.cost.time_cap = Some(cap);
        for o in observers.iter_mut() {
            o.on_smoothing(self.reference.sigma, least_time, cap);
        }
        self.merit = self.merit_of(&self.reference);
        self.trust.reset();
        let status = self.run(observers, records);
        let feasible = self.violation(&self.reference) <= super::FEASIBILITY_TOL.max(p.scp.violation_tol);
        let kept = status != PlanStatus::Infeasible && feasible;
        self.cost.time_cap = None;
        self.merit = self.merit_of(&self.reference);
        self.least_time = kept.then_some(least_time);
        kept.then_some(if status == PlanStatus::IterationLimit { PlanStatus::Stalled } else { status })
    }

    /// One run of the SCP loop (up to the iteration limit), its records appended.
    fn run(&mut self, observers: &mut [&mut dyn PlanObserver], records: &mut Vec<IterRecord>) -> PlanStatus {
        let p = self.problem;
        let max_refusals = p.scp.trust_region.max_refusals;
        let mut status = PlanStatus::IterationLimit;
        let mut rejections = 0;
        let mut looked_looser = false;
        let first = records.len() + 1;
        let budget = p
            .scp
            .total_iterations
            .map_or(p.scp.max_iterations, |total| total.saturating_sub(records.len()).min(p.scp.max_iterations));
        for it in first..first + budget {
            let rec = self.iterate(it);
            for o in observers.iter_mut() {
                o.on_iter(&rec);
            }
            let step_tol = if self.cost.smoothing() { super::settings::SMOOTHING_STEP_TOL } else { p.scp.step_tol };
            let stationary = rec.subproblem_status.solved() && rec.predicted <= step_tol * self.merit.abs().max(1.0);
            let weight_used = rec.trust_weight;
            let accepted = rec.accepted;
            records.push(rec);
            // Stationary at the initial weight, or the looser look after a stationary step
            // was refused (so the tighter region was needed): a stationary point.
            if (stationary && self.trust.at_initial(weight_used)) || (looked_looser && !accepted) {
                let v = self.violation(&self.reference);
                status = if v <= p.scp.violation_tol {
                    PlanStatus::Converged
                } else if v <= super::FEASIBILITY_TOL {
                    PlanStatus::Stalled
                } else {
                    PlanStatus::Infeasible
                };
                break;
            }
            looked_looser = false;
            if stationary {
                // Small perhaps only because the trust region is tight: loosen it and look again.
                self.trust.look_looser(weight_used);
                looked_looser = true;
                rejections = 0;
                continue;
            }
            if accepted {
                rejections = 0;
            } else {
                rejections += 1;
                if rejections >= max_refusals {
                    status = if self.violation(&self.reference) <= super::FEASIBILITY_TOL {
                        PlanStatus::Stalled
                    } else {
                        PlanStatus::Infeasible
                    };
                    break;
                }
            }
        }
        // Stopped at the limit still missing a constraint by more than a penalty unit (10 m of
        // depth, 1 kN of tension): the SCP could not bring it in.
        if status == PlanStatus::IterationLimit && self.violation(&self.reference) > 1.0 {
            status = PlanStatus::Infeasible;
        }
        status
    }

    /// The plan of the current reference, without iterating (status `iteration_limit`): the
    /// starting guess as a plan, or a warm start's rollout.
    pub fn into_plan(self) -> Plan {
        self.finish(PlanStatus::IterationLimit, Vec::new())
    }
}

#[cfg(test)]
mod tests;
