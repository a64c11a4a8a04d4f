//! The planner and its loop: set-up from a starting guess or a warm start, the SCP driver
//! with its statuses, and the plan it returns. One iteration is in `step`, the subproblem in
//! `subproblem`, the constraints in `constraints`, the rollout in `rollout`.

use super::guess::{self, Naive, RADIUS_FACTORS, SETTLE_LENGTHS};
use super::rollout::{vel, Reference};
use super::{
    GoalLines, Infeasibility, IterRecord, Objective, Plan, PlanError, PlanObserver, PlanProblem, PlanStatus, Schedule,
    Smoothness,
};
use crate::disc::{AnyDisc, Grid, VarKind};
use crate::sim::{self, Stepper};

/// The constrained nodes' mean cross-track position relative to the tow point, to starboard
/// of the heading `psi0`, m: the section's feather in a cross current.
fn feather(d: &AnyDisc, problem: &PlanProblem, y: &[f64], psi0: f64) -> f64 {
    let top = nalgebra::Vector3::new(0.0, 0.0, -problem.model.tow_depth);
    let r = d.positions(&problem.model, y, top);
    let normal = nalgebra::Vector3::new(psi0.cos(), -psi0.sin(), 0.0);
    let [a, b] = problem.bands.depth_nodes;
    (a..=b).map(|j| (r[j] - top).dot(&normal)).sum::<f64>() / (b + 1 - a) as f64
}

/// The new lines of `problem`'s goal ([`GoalLines`]): the steady tows at the start and at the
/// goal on the planning grid, as the planner sets them up (what an ensemble judges its runs'
/// array against).
pub fn goal_lines(problem: &PlanProblem) -> Result<GoalLines, PlanError> {
    // The lines are the nominal world's: the scenarios' steady starts are not needed.
    let nominal = PlanProblem { scenarios: Vec::new(), ..problem.clone() };
    Planner::bare(&nominal).map(|p| p.lines)
}

/// The planner: owns the planning grid, the reference and the trust region; does one SCP
/// iteration at a time ([`Planner::iterate`]) and [`Planner::solve`] drives the loop.
pub struct Planner<'a> {
    pub(super) problem: &'a PlanProblem,
    /// The planning grid with the problem's model: the planner knows its states only through
    /// this interface (tensions, chords, boundary rows, box step).
    pub(super) disc: AnyDisc,
    /// Reference size of each kind of quantity.
    pub(super) kind_scale: KindScale,
    pub(super) reference: Reference,
    /// Depth of every node in the steady tow at the goal's speed and heading.
    pub(super) steady_depths: Vec<f64>,
    /// The vessel's and the array's new lines (the feathers of the steady tows).
    pub(super) lines: GoalLines,
    pub(super) merit: f64,
    pub(super) trust_weight: f64,
    /// The simulator's stepper on the planning grid (the rollout's Newton), reused.
    pub(super) stepper: Stepper<'a>,
    /// In the smoothing phase, the time the plan may take: the objective is then the turn
    /// rate's total variation alone.
    pub(super) time_cap: Option<f64>,
    /// The least time found (or, for a warm start, given), once smoothing started from it.
    least_time: Option<f64>,
    /// The last trial whose reduced-model rollout went slack (and was refused).
    pub(super) slack: Option<super::Slack>,
    /// The problem's scenarios, each with its own grid and stepper (robust planning).
    pub(super) worlds: Vec<World<'a>>,
}

/// A scenario's world: its model on the planning grid and its rollout's stepper.
pub(super) struct World<'a> {
    pub model: &'a crate::model::CableModel,
    pub disc: AnyDisc,
    pub stepper: Stepper<'a>,
}

/// The rollout's Newton on `model`'s planning grid: full Newton, converged to 1e-11 of every
/// unknown's size; with the steady tow at the start.
fn rollout_stepper<'a>(
    problem: &PlanProblem,
    model: &'a crate::model::CableModel,
    tow: nalgebra::Vector3<f64>,
) -> Result<(AnyDisc, Stepper<'a>, Vec<f64>, KindScale), PlanError> {
    let disc = AnyDisc::new(model, Grid::new(model, problem.segments));
    let mut stepper = Stepper::new(model, disc.clone(), 1.0, 1e-10, 30);
    let y0 = sim::steady(&mut stepper, tow)
        .map_err(|e| PlanError::SteadyTow { which: "at the start", reason: format!("{e}") })?;
    let t_ref = (0..disc.grid().nodes()).fold(1.0f64, |m, j| m.max(disc.tension(&y0, j).abs()));
    let kind_scale = KindScale {
        force: t_ref,
        length: model.length(),
        moment: disc.moment_scale(&y0),
        strain: model.strain_scale(t_ref),
    };
    stepper.scale = (0..disc.n()).map(|j| kind_scale.of(disc.var_kind(j))).collect();
    stepper.tol = 1e-11;
    stepper.max_iter = 25;
    stepper.reuse_jacobian = false;
    Ok((disc, stepper, y0, kind_scale))
}

/// The reference size of each kind of quantity, for the Newton test and the steady end.
#[derive(Clone, Copy, Debug)]
pub(super) struct KindScale {
    force: f64,
    length: f64,
    moment: f64,
    strain: f64,
}

impl KindScale {
    pub(super) fn of(&self, kind: VarKind) -> f64 {
        match kind {
            VarKind::Force => self.force,
            VarKind::Length => self.length,
            // The complete model's moments and angular rates: the sizes its simulator's
            // Newton test uses.
            VarKind::Moment => self.moment,
            VarKind::Rate => 0.01,
            VarKind::Strain => self.strain,
            VarKind::Unit | VarKind::Speed => 1.0,
        }
    }
}

impl<'a> Planner<'a> {
    /// Time steps of the plan.
    pub(super) fn k(&self) -> usize {
        self.problem.steps
    }

    /// The deepest node with a depth constraint.
    pub(super) fn nz(&self) -> usize {
        self.problem.bands.depth_nodes[1]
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
            let v = planner.band_violation(&r);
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
        let (rates, speeds) = (&schedule.turn_rate_deg_s, &schedule.speed_m_s);
        let dt = schedule.time_s / k as f64;
        let c: Vec<[f64; 2]> = (0..k).map(|j| [rates[j + 1].to_radians() * dt, speeds[j + 1] - speeds[j]]).collect();
        let r = self.rollout(&c, schedule.time_s, None)?;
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

    /// The grid, the steady start and the scales; the reference is still empty.
    pub(super) fn bare(problem: &'a PlanProblem) -> Result<Self, PlanError> {
        let model = &problem.model;
        let start = guess::start_state(problem);
        let psi0 = start.heading_deg.to_radians();
        let (disc, mut stepper, y0, kind_scale) = rollout_stepper(problem, model, vel(psi0, start.speed))?;
        let goal_speed = problem.goal.speed_m_s.max(problem.limits.speed_m_s[0]);
        let y_end = sim::steady(&mut stepper, vel(problem.goal.heading_deg.to_radians(), goal_speed))
            .map_err(|e| PlanError::SteadyTow { which: "at the goal's speed", reason: format!("{e}") })?;
        let mut worlds = Vec::with_capacity(problem.scenarios.len());
        let mut starts = Vec::with_capacity(problem.scenarios.len());
        for sc in &problem.scenarios {
            let (disc, stepper, y0, _) = rollout_stepper(problem, &sc.model, vel(psi0, start.speed))?;
            worlds.push(World { model: &sc.model, disc, stepper });
            starts.push(vec![y0]);
        }
        let s0 = [start.x, start.y, psi0, start.speed, 0.0];
        let mut planner = Self {
            problem,
            kind_scale,
            reference: Reference { controls: Vec::new(), sigma: 0.0, s: vec![s0], y: vec![y0], worlds: starts },
            steady_depths: Vec::new(),
            lines: GoalLines::default(),
            merit: f64::INFINITY,
            trust_weight: problem.scp.trust_weight,
            stepper,
            time_cap: None,
            least_time: None,
            slack: None,
            disc,
            worlds,
        };
        planner.steady_depths = planner.depths(&y_end);
        let feather = |y: &[f64]| feather(&planner.disc, problem, y, psi0);
        planner.lines = GoalLines::new(problem.goal.offset_m, [feather(&planner.reference.y[0]), feather(&y_end)]);
        Ok(planner)
    }

    fn rollout_naive(&mut self, naive: &Naive) -> Result<Reference, PlanError> {
        let controls = naive.controls(self.problem, self.k());
        Ok(self.rollout(&controls, naive.duration, None)?)
    }

    /// The cost: total time, or the control effort, plus the turn-acceleration regularisation.
    pub(super) fn cost(&self, r: &Reference) -> f64 {
        self.cost_of(&r.controls, r.sigma)
    }

    pub(super) fn cost_of(&self, controls: &[[f64; 2]], sigma: f64) -> f64 {
        if self.time_cap.is_some() {
            let turned: f64 = controls.iter().map(|c| c[0].abs()).sum();
            return self.regularisation(controls, sigma) + self.heading_weight() * turned;
        }
        let base = match self.problem.objective {
            Objective::MinTime => sigma,
            Objective::LeastEffort => {
                let (w_r, w_a) = self.effort_weights();
                let dt = sigma / self.k() as f64;
                controls.iter().map(|c| (w_r * c[0] * c[0] + w_a * c[1] * c[1]) / dt).sum()
            }
        };
        base + self.regularisation(controls, sigma)
    }

    pub(super) fn effort_weights(&self) -> (f64, f64) {
        let l = &self.problem.limits;
        (1.0 / l.turn_rate_deg_s.to_radians().powi(2), 1.0 / l.accel_m_s2.powi(2))
    }

    /// `c` of the regularisation `c sum |rho_(k+1) - rho_k|` at total time `sigma`: it is
    /// `w * integral |turn acceleration| dt / r_max`, the turn rate's total variation over its
    /// limit, times the weight `w` (s). An exact (L1) penalty: a wiggle that buys less time
    /// than it costs goes entirely, where a quadratic one would only shrink it.
    /// In the smoothing phase the weight is [`super::SMOOTHING_WEIGHT`].
    pub(super) fn regularisation_scale(&self, sigma: f64) -> f64 {
        let dt = sigma / self.k() as f64;
        self.regularisation_weight() / (self.problem.limits.turn_rate_deg_s.to_radians() * dt)
    }

    /// The smoothing phase's weight of the heading turned in total, per radian.
    pub(super) fn heading_weight(&self) -> f64 {
        if self.time_cap.is_some() {
            super::SMOOTHING_HEADING_WEIGHT
        } else {
            0.0
        }
    }

    fn regularisation_weight(&self) -> f64 {
        if self.time_cap.is_some() {
            super::SMOOTHING_WEIGHT
        } else {
            self.problem.turn_accel_weight
        }
    }

    pub(super) fn regularisation(&self, controls: &[[f64; 2]], sigma: f64) -> f64 {
        if self.regularisation_weight() == 0.0 {
            return 0.0;
        }
        let mut prev = 0.0;
        let sum: f64 = controls
            .iter()
            .map(|c| {
                let d = (c[0] - prev).abs();
                prev = c[0];
                d
            })
            .sum();
        self.regularisation_scale(sigma) * sum
    }

    pub(super) fn merit_of(&self, r: &Reference) -> f64 {
        self.cost(r) + self.problem.scp.penalty * self.violation(r)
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
        self.time_cap = Some(cap);
        for o in observers.iter_mut() {
            o.on_smoothing(self.reference.sigma, least_time, cap);
        }
        self.merit = self.merit_of(&self.reference);
        self.trust_weight = p.scp.trust_weight;
        let status = self.run(observers, records);
        let feasible = self.violation(&self.reference) <= super::FEASIBILITY_TOL.max(p.scp.violation_tol);
        let kept = status != PlanStatus::Infeasible && feasible;
        self.time_cap = None;
        self.merit = self.merit_of(&self.reference);
        self.least_time = kept.then_some(least_time);
        kept.then_some(if status == PlanStatus::IterationLimit { PlanStatus::Stalled } else { status })
    }

    /// One run of the SCP loop (up to the iteration limit), its records appended.
    fn run(&mut self, observers: &mut [&mut dyn PlanObserver], records: &mut Vec<IterRecord>) -> PlanStatus {
        let p = self.problem;
        let tr = p.scp.trust_region.clone();
        let mut status = PlanStatus::IterationLimit;
        let mut rejections = 0;
        let mut looked_looser = false;
        let first = records.len() + 1;
        for it in first..first + p.scp.max_iterations {
            let rec = self.iterate(it);
            for o in observers.iter_mut() {
                o.on_iter(&rec);
            }
            let step_tol = if self.time_cap.is_some() { super::types::SMOOTHING_STEP_TOL } else { p.scp.step_tol };
            let stationary = rec.subproblem_status.solved() && rec.predicted <= step_tol * self.merit.abs().max(1.0);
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
                    PlanStatus::Infeasible
                };
                break;
            }
            looked_looser = false;
            if stationary {
                // Small perhaps only because the trust region is tight: loosen it and look again.
                self.trust_weight = (weight_used / tr.look_looser).max(p.scp.trust_weight);
                looked_looser = true;
                rejections = 0;
                continue;
            }
            if accepted {
                rejections = 0;
            } else {
                rejections += 1;
                if rejections >= tr.max_refusals {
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

    /// One world's predicted depth range of the constrained nodes, tow tension and least
    /// tension at every step.
    #[allow(clippy::type_complexity)]
    fn predicted_bands(
        &self,
        d: &AnyDisc,
        model: &crate::model::CableModel,
        y: &[Vec<f64>],
    ) -> (Vec<[f64; 2]>, Vec<f64>, Vec<f64>) {
        let b = &self.problem.bands;
        let (mut range, mut tow, mut least) = (Vec::new(), Vec::new(), Vec::new());
        for yk in y {
            let depths = super::constraints::depths_in(d, model, yk);
            let (mut lo, mut hi, mut tmin) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
            for j in b.depth_nodes[0]..=b.depth_nodes[1] {
                lo = lo.min(depths[j]);
                hi = hi.max(depths[j]);
                tmin = tmin.min(d.tension(yk, j));
            }
            range.push([hi, lo]);
            tow.push(d.tension(yk, 0));
            least.push(tmin);
        }
        (range, tow, least)
    }

    /// The constraint the reference misses by most (in penalty units), in its own units.
    fn worst_miss(&self) -> Option<Infeasibility> {
        let soft = self.soft(&self.reference);
        let worst = soft.iter().filter(|s| s.violation() > 0.0).max_by(|a, b| a.violation().total_cmp(&b.violation()));
        worst.map(|w| Infeasibility { constraint: w.kind, by: w.violation() * w.unit })
    }

    fn finish(self, status: PlanStatus, iterations: Vec<IterRecord>) -> Plan {
        let violation = self.violation(&self.reference);
        let k = self.k();
        let r = &self.reference;
        let dt = r.sigma / k as f64;
        let p = self.problem;
        let turn_rate: Vec<f64> = r.s.iter().map(|s| s[4].to_degrees()).collect();
        let mut plan = Plan {
            status,
            t: Vec::new(),
            vessel: Vec::new(),
            controls: (0..k)
                .map(|kk| {
                    let rho0 = if kk > 0 { r.controls[kk - 1][0] } else { 0.0 };
                    [(r.controls[kk][0] - rho0).to_degrees() / (dt * dt), r.controls[kk][1] / dt]
                })
                .collect(),
            infeasible: if status == PlanStatus::Infeasible { self.worst_miss() } else { None },
            smoothness: Smoothness::of(&turn_rate, dt),
            least_time_s: self.least_time,
            slack: self.slack,
            turn_rate,
            depth_range: Vec::new(),
            tow_tension: Vec::new(),
            min_tension: Vec::new(),
            scenarios: Vec::new(),
            lines: self.lines,
            iterations,
            violation,
            states: r.y.clone(),
        };
        for kk in 0..=k {
            let s = r.s[kk];
            plan.t.push(kk as f64 * dt);
            plan.vessel.push([s[0], s[1], s[2].to_degrees().rem_euclid(360.0), s[3]]);
        }
        (plan.depth_range, plan.tow_tension, plan.min_tension) = self.predicted_bands(&self.disc, &p.model, &r.y);
        plan.scenarios = self.scenario_predictions();
        plan
    }

    /// Each scenario's predicted bands at the reference, and their violation.
    fn scenario_predictions(&self) -> Vec<super::ScenarioPrediction> {
        let r = &self.reference;
        let mut soft = Vec::new();
        self.worlds
            .iter()
            .enumerate()
            .map(|(w, world)| {
                let (depth_range, tow_tension, min_tension) =
                    self.predicted_bands(&world.disc, world.model, &r.worlds[w]);
                soft.clear();
                for kk in 1..=self.k() {
                    self.bands(&world.disc, world.model, &r.worlds[w][kk], Some(w), kk, &mut soft);
                }
                super::ScenarioPrediction {
                    name: self.problem.scenarios[w].name.clone(),
                    depth_range,
                    tow_tension,
                    min_tension,
                    band_violation: soft.iter().map(super::constraints::Soft::violation).sum(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::condense::{self, control, SIGMA};
    use crate::plan::rollout::Guess;

    /// The condensed linearisation (states, depths and the final offset as linear maps of the
    /// time and the controls) matches central differences of rollouts, column by column.
    #[test]
    fn sensitivities_match_finite_differences_of_rollouts() {
        check_sensitivities(&crate::plan::reference::small_line_turn(8, 12));
    }

    /// The same for the complete model, with every effect and a clamped tow point (whose held
    /// tangent follows the heading).
    #[test]
    fn complete_model_sensitivities_match_finite_differences_of_rollouts() {
        use crate::model::{Effect, TowEnd};
        let all = [Effect::AddedMass, Effect::Extension, Effect::Bending, Effect::Torsion, Effect::RotaryInertia];
        let mut p = crate::plan::reference::small_line_turn_with(8, 12, Some(&all));
        check_sensitivities(&p);
        p.model.tow_end = TowEnd::Clamped { pitch_deg: 20.0 };
        check_sensitivities(&p);
    }

    /// And each robust-planning scenario's (here a current across the track and less drag).
    #[test]
    fn scenario_sensitivities_match_finite_differences_of_rollouts() {
        let mut p = crate::plan::reference::small_line_turn(8, 12);
        let mut model = p.model.clone();
        model.current = crate::model::CurrentProfile::new(vec![(0.0, [0.2, -0.1])]);
        for s in &mut model.sections {
            s.weight *= 0.9;
        }
        p.scenarios = vec![crate::plan::Scenario { name: "current".into(), model }];
        check_sensitivities(&p);
    }

    fn check_sensitivities(p: &PlanProblem) {
        let mut planner = Planner::new(p).unwrap();
        let r = planner.reference.clone();
        let sens = condense::sensitivities(&p.model, &planner.disc, &r, &r.y, planner.nz()).unwrap();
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
                let guess = Guess { y: &r.y, worlds: &r.worlds };
                runs.push(planner.rollout(&c, sigma, Some(&guess)).unwrap());
            }
            let n = sens.ncol;
            for kk in [k / 2, k] {
                for i in 0..planner.disc.n() {
                    let fd = (runs[0].y[kk][i] - runs[1].y[kk][i]) / (2.0 * eps);
                    let an = sens.y[kk][i * n + col];
                    let scale = planner.stepper.scale[i] / if col == SIGMA { 100.0 } else { 0.05 };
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
                // Each scenario's states, from its own sensitivities.
                for (w, world) in planner.worlds.iter().enumerate() {
                    let ws = condense::sensitivities(world.model, &world.disc, &r, &r.worlds[w], planner.nz()).unwrap();
                    for i in 0..world.disc.n() {
                        let fd = (runs[0].worlds[w][kk][i] - runs[1].worlds[w][kk][i]) / (2.0 * eps);
                        let an = ws.y[kk][i * n + col];
                        let scale = world.stepper.scale[i] / if col == SIGMA { 100.0 } else { 0.05 };
                        let err = (fd - an).abs() / scale.max(fd.abs());
                        assert!(err < 1e-5, "scenario {w}: dy[{kk}][{i}]/d col {col}: fd {fd:e} analytic {an:e}");
                        worst = worst.max(err);
                    }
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
