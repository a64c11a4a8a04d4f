//! The closed loop: plan, check with the forward simulator, tighten what the check found
//! violated, re-plan warm from the last plan, for a set number of rounds.

use rayon::prelude::*;

use super::guess::START_SETTLE_LENGTHS;
use super::verify::CheckKind;
use super::{verify_with, Plan, PlanError, PlanObserver, PlanProblem, PlanSetup, PlanStatus, Planner, Verification};

/// Hooks into the rounds (and, through [`PlanObserver`], the SCP iterations).
pub trait RoundObserver: PlanObserver {
    /// Before a round plans: the round (from 1) and the problem it plans (its bands and end
    /// tolerances tightened by the rounds before).
    fn on_round_start(&mut self, _round: usize, _problem: &PlanProblem) {}
    /// After a round's check.
    fn on_round_end(&mut self, _round: usize, _plan: &Plan, _check: &Verification) {}
    /// With several starting guesses (planned in parallel, silently): each one's outcome.
    fn on_start_end(&mut self, _settle_lengths: f64, _outcome: &Outcome, _verified: bool) {}
}

/// A silent observer.
pub struct Quiet;
impl PlanObserver for Quiet {}
impl RoundObserver for Quiet {}

/// What the rounds produced: the last plan, its check, and every round's iterations.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The last plan.
    pub plan: Plan,
    /// Its check on the verification grid.
    pub check: Verification,
    /// The iterations of each round.
    pub rounds: Vec<Vec<super::IterRecord>>,
    /// The bands the last round planned with (tightened from the problem's).
    pub planned_bands: super::Bands,
    /// The end conditions the last round planned with.
    pub planned_goal: super::Goal,
    /// The starting guess's straight run after the turn, cable lengths.
    pub settle_lengths: f64,
}

impl Outcome {
    /// A plan that meets every constraint on the planning grid and whose check passed.
    pub fn verified(&self, setup: &PlanSetup) -> bool {
        self.check.passed && self.plan.feasible(&setup.problem.scp)
    }
}

/// Plans, checks, and re-plans with every failed check's own row tightened by what the check
/// measured plus the margin (see [`tighten`]), warm from the last plan, until the check passes
/// or the rounds run out.
/// With `setup.starts` above 1, every starting guess runs its rounds in parallel (the observer
/// follows the first; each start's outcome is reported) and the fastest verified outcome (or,
/// if none verified, the one least in violation) is kept.
pub fn plan_with_rounds(setup: &PlanSetup, observer: &mut dyn RoundObserver) -> Result<Outcome, PlanError> {
    let starts = &START_SETTLE_LENGTHS[..setup.starts.clamp(1, START_SETTLE_LENGTHS.len())];
    if starts.len() == 1 {
        return rounds_from(setup, starts[0], observer);
    }
    // The first start runs here, with the observer (its progress is what a user sees); the
    // others run meanwhile on the thread pool, silently.
    let outcomes: Vec<Result<Outcome, PlanError>> = std::thread::scope(|scope| {
        let others =
            scope.spawn(|| starts[1..].par_iter().map(|&s| rounds_from(setup, s, &mut Quiet)).collect::<Vec<_>>());
        let first = rounds_from(setup, starts[0], observer);
        let mut all = vec![first];
        all.extend(others.join().unwrap_or_else(|_| vec![Err(PlanError::NoStart)]));
        all
    });
    let mut best: Option<Outcome> = None;
    let mut last_error = None;
    for o in outcomes {
        match o {
            Err(e) => last_error = Some(e),
            Ok(o) => {
                let verified = o.verified(setup);
                observer.on_start_end(o.settle_lengths, &o, verified);
                let better = match &best {
                    None => true,
                    Some(b) => match (verified, b.verified(setup)) {
                        (true, false) => true,
                        (false, true) => false,
                        (true, true) => o.plan.duration() < b.plan.duration(),
                        (false, false) => o.plan.violation < b.plan.violation,
                    },
                };
                if better {
                    best = Some(o);
                }
            }
        }
    }
    best.ok_or_else(|| last_error.unwrap_or(PlanError::NoStart))
}

/// The least a tightened end tolerance may shrink to, as a share of the problem's.
const LEAST_TOLERANCE_SHARE: f64 = 0.25;

/// Tightens, in `problem`, the row of every check that failed by the measured miss plus the
/// margin: metres for depths and distances, ten newtons per metre of margin for tensions.
/// The final heading and offset are exact in the plan and have no row to tighten.
pub fn tighten(problem: &mut PlanProblem, target: &PlanProblem, check: &Verification, margin_m: f64) {
    let margin_n = 10.0 * margin_m;
    let b = &mut problem.bands;
    let g = &mut problem.goal;
    for c in check.failed() {
        let miss = -c.margin;
        if !miss.is_finite() {
            continue;
        }
        match c.name {
            CheckKind::DepthDeep => b.depth_m[1] -= miss + margin_m,
            CheckKind::DepthShallow => b.depth_m[0] += miss + margin_m,
            CheckKind::TowTension => b.max_tow_tension_n -= miss + margin_n,
            CheckKind::LeastTension => b.min_tension_n += miss + margin_n,
            CheckKind::ArrayOnLine => {
                if let (Some(tol), Some(orig)) = (g.array_on_line_m.as_mut(), target.goal.array_on_line_m) {
                    *tol = (*tol - miss - margin_m).max(LEAST_TOLERANCE_SHARE * orig);
                }
            }
            CheckKind::SteadyTailDepth => {
                if let (Some(tol), Some(orig)) = (g.steady_depth_m.as_mut(), target.goal.steady_depth_m) {
                    *tol = (*tol - miss - margin_m).max(LEAST_TOLERANCE_SHARE * orig);
                }
            }
            CheckKind::FinalHeading | CheckKind::FinalOffset => {}
        }
    }
}

fn rounds_from(setup: &PlanSetup, settle: f64, observer: &mut dyn RoundObserver) -> Result<Outcome, PlanError> {
    let mut problem = setup.problem.clone();
    let mut rounds = Vec::new();
    let mut last: Option<(Plan, Verification)> = None;
    for round in 1..=setup.verification.rounds.max(1) {
        observer.on_round_start(round, &problem);
        let planner = match &last {
            Some((prev, _)) => Planner::warm(&problem, &prev.schedule())
                .map(|p| p.smoothing_from(prev.least_time_s))
                .or_else(|_| Planner::from_start(&problem, settle)),
            None => Planner::from_start(&problem, settle),
        }?;
        let plan = {
            let mut obs: [&mut dyn PlanObserver; 1] = [&mut Forward(observer)];
            planner.solve(&mut obs)
        };
        let dt = setup.check_dt.unwrap_or(plan.duration() / problem.steps as f64 / 4.0);
        let check =
            verify_with(&plan, &setup.problem, &setup.check_model, setup.check_segments, dt, setup.check_rho_infinity);
        observer.on_round_end(round, &plan, &check);
        rounds.push(plan.iterations.clone());
        let done = check.passed && plan.feasible(&problem.scp);
        let hopeless = plan.status == PlanStatus::Infeasible;
        last = Some((plan, check));
        if done || hopeless || round == setup.verification.rounds.max(1) {
            break;
        }
        if let Some((_, check)) = &last {
            tighten(&mut problem, &setup.problem, check, setup.verification.margin_m);
        }
        if problem.bands.depth_m[1] <= problem.bands.depth_m[0] {
            break;
        }
    }
    let (plan, check) = last.ok_or(PlanError::NoStart)?;
    Ok(Outcome {
        plan,
        check,
        rounds,
        planned_bands: problem.bands,
        planned_goal: problem.goal,
        settle_lengths: settle,
    })
}

/// Passes the SCP iterations on to the round observer.
struct Forward<'a>(&'a mut dyn RoundObserver);

impl PlanObserver for Forward<'_> {
    fn on_iter(&mut self, record: &super::IterRecord) {
        self.0.on_iter(record);
    }
}
