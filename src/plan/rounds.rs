//! The closed loop: plan, check with the forward simulator, tighten what the check found
//! violated, re-plan warm from the last plan, for a set number of rounds.

use rayon::prelude::*;

use super::guess::START_SETTLE_LENGTHS;
use super::{verify_with, Plan, PlanObserver, PlanSetup, PlanStatus, Planner, Verification};

/// Hooks into the rounds (and, through [`PlanObserver`], the SCP iterations).
pub trait RoundObserver: PlanObserver {
    /// Before a round plans: the round (from 1) and its bands.
    fn on_round_start(&mut self, _round: usize, _bands: &super::Bands) {}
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
    /// The starting guess's straight run after the turn, cable lengths.
    pub settle_lengths: f64,
}

impl Outcome {
    /// A plan that meets every constraint on the planning grid and whose check passed.
    pub fn verified(&self, setup: &PlanSetup) -> bool {
        self.check.passed && self.plan.feasible(&setup.problem.scp)
    }
}

/// Plans, checks, and re-plans with the violated bands tightened by what the check measured
/// plus the margin (depth by `margin_m`, least tension by ten times that in newtons), warm
/// from the last plan, until the check passes or the rounds run out.
/// With `setup.starts` above 1, every starting guess runs its rounds in parallel (the observer
/// follows the first; each start's outcome is reported) and the fastest verified outcome (or,
/// if none verified, the one least in violation) is kept.
pub fn plan_with_rounds(setup: &PlanSetup, observer: &mut dyn RoundObserver) -> Result<Outcome, String> {
    let starts = &START_SETTLE_LENGTHS[..setup.starts.clamp(1, START_SETTLE_LENGTHS.len())];
    if starts.len() == 1 {
        return rounds_from(setup, starts[0], observer);
    }
    // The first start runs here, with the observer (its progress is what a user sees); the
    // others run meanwhile on the thread pool, silently.
    let outcomes: Vec<Result<Outcome, String>> = std::thread::scope(|scope| {
        let others =
            scope.spawn(|| starts[1..].par_iter().map(|&s| rounds_from(setup, s, &mut Quiet)).collect::<Vec<_>>());
        let first = rounds_from(setup, starts[0], observer);
        let mut all = vec![first];
        all.extend(others.join().unwrap_or_else(|_| vec![Err("a starting guess's thread panicked".into())]));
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
    best.ok_or_else(|| last_error.unwrap_or_else(|| "no start planned".into()))
}

fn rounds_from(setup: &PlanSetup, settle: f64, observer: &mut dyn RoundObserver) -> Result<Outcome, String> {
    let mut problem = setup.problem.clone();
    let target = &setup.problem.bands;
    let mut rounds = Vec::new();
    let mut last: Option<(Plan, Verification)> = None;
    for round in 1..=setup.verification.rounds.max(1) {
        observer.on_round_start(round, &problem.bands);
        let planner = match &last {
            Some((prev, _)) => {
                let (controls, time) = prev.controls_and_time();
                Planner::warm(&problem, &controls, time).or_else(|_| Planner::from_start(&problem, settle))
            }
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
        let hopeless = matches!(plan.status, PlanStatus::Infeasible { .. });
        let (deep, shallow, least) = (check.deepest_m, check.shallowest_m, check.min_tension_n);
        last = Some((plan, check));
        if done || hopeless || round == setup.verification.rounds.max(1) {
            break;
        }
        let b = &mut problem.bands;
        let m = setup.verification.margin_m;
        if deep > target.depth_m[1] {
            b.depth_m[1] -= deep - target.depth_m[1] + m;
        }
        if shallow < target.depth_m[0] {
            b.depth_m[0] += target.depth_m[0] - shallow + m;
        }
        if least < target.min_tension_n {
            b.min_tension_n += target.min_tension_n - least + 10.0 * m;
        }
        if b.depth_m[1] <= b.depth_m[0] {
            break;
        }
    }
    let (plan, check) = last.ok_or("no round ran")?;
    Ok(Outcome { plan, check, rounds, planned_bands: problem.bands, settle_lengths: settle })
}

/// Passes the SCP iterations on to the round observer.
struct Forward<'a>(&'a mut dyn RoundObserver);

impl PlanObserver for Forward<'_> {
    fn on_iter(&mut self, record: &super::IterRecord) {
        self.0.on_iter(record);
    }
}
