//! The closed loop: plan, check with the forward simulator, tighten what the check found
//! violated, re-plan warm from the last plan, for a set number of rounds.

use rayon::prelude::*;
use serde::Serialize;

use super::guess::START_SETTLE_LENGTHS;
use super::verify::CheckKind;
use super::{Plan, PlanError, PlanObserver, PlanProblem, PlanSetup, PlanStatus, Planner, Verification};

/// Hooks into the rounds (and, through [`PlanObserver`], the SCP iterations).
pub trait RoundObserver: PlanObserver {
    /// Before a round plans: the round (from 1) and the problem it plans (its bands and end
    /// tolerances tightened by the rounds before).
    fn on_round_start(&mut self, _round: usize, _problem: &PlanProblem) {}
    /// After a round's check.
    fn on_round_end(&mut self, _round: usize, _plan: &Plan, _check: &Verification) {}
    /// With several starting guesses (planned in parallel, silently): each one's outcome.
    fn on_start_end(&mut self, _settle_lengths: f64, _outcome: &Outcome, _verified: bool) {}
    /// With `planning.effects: "auto"`, before re-planning with the complete model: why.
    fn on_model_switch(&mut self, _reason: &str) {}
    /// With `planning.scenarios: "auto"`, after each pass over the corners: the plan flown in
    /// every corner, the scenarios kept so far.
    fn on_corners(&mut self, _pass: usize, _choice: &CornerChoice) {}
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
    /// Which model made the plan, and why.
    pub model: ModelChoice,
    /// With `planning.scenarios: "auto"`: the corners flown and the ones kept.
    pub corners: Option<CornerChoice>,
}

/// With `planning.scenarios: "auto"`, what the corners gave (plan.json's `corners`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CornerChoice {
    /// The corners of the uncertainty flown.
    pub candidates: usize,
    /// The ones kept as scenarios, in the order they were found to bind.
    pub chosen: Vec<String>,
    /// Corners left out because their own straight start already breaks a band (no plan
    /// could hold them).
    pub unholdable: Vec<String>,
    /// Passes: plan, fly every corner, keep the worst of each band.
    pub passes: usize,
    /// After the last pass, the largest band violation of a corner not kept, in penalty units
    /// on the planning grid (0: the kept ones bind for all).
    pub worst_left: f64,
}

/// Which model made a plan, and why (plan.json's `model`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelChoice {
    /// `"reduced"` (tension and drag) or `"complete"` (with bending).
    pub planned_with: &'static str,
    /// The planning model's effects.
    pub effects: Vec<&'static str>,
    /// Why this model: as `planning.effects` asked, or what `"auto"` found.
    pub reason: String,
    /// With `"auto"` and a re-plan: the reduced model's plan time, s, if it made one.
    pub reduced_time_s: Option<f64>,
    /// With `"auto"` and a re-plan: the complete model's plan time, s, if it made one.
    pub complete_time_s: Option<f64>,
}

impl ModelChoice {
    fn of(model: &crate::model::CableModel, reason: impl Into<String>) -> Self {
        Self {
            planned_with: if model.is_full() { "complete" } else { "reduced" },
            effects: model.effects.iter().map(|e| e.name()).collect(),
            reason: reason.into(),
            reduced_time_s: None,
            complete_time_s: None,
        }
    }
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
    if setup.corners.is_empty() {
        return plan_setup(setup, None, observer);
    }
    // Each start binds its own corners and plans its rounds.
    let robust = |settle: f64, observer: &mut dyn RoundObserver| {
        let (bound, warm, choice) = bind_corners(setup, settle, observer)?;
        // The corners' last plan was planned for the bound problem itself: its least time holds.
        plan_setup(&bound, Some(Warm { plan: &warm, same_problem: true }), observer).map(|o| Outcome {
            corners: Some(choice),
            settle_lengths: settle,
            ..o
        })
    };
    best_of_starts(setup, starts_of(setup), observer, robust)
}

/// The starting guesses `planning.starts` asks for (see [`START_SETTLE_LENGTHS`]).
fn starts_of(setup: &PlanSetup) -> &'static [f64] {
    &START_SETTLE_LENGTHS[..setup.starts.clamp(1, START_SETTLE_LENGTHS.len())]
}

/// Plans from every start with `plan`: the first here, with the observer (its progress is what
/// a user sees), the others meanwhile on the thread pool, silently. The best stands: a
/// verified plan over one that is not, then the shorter (or, neither verified, the less
/// violating); each reported to the observer.
fn best_of_starts(
    setup: &PlanSetup,
    starts: &[f64],
    observer: &mut dyn RoundObserver,
    plan: impl Fn(f64, &mut dyn RoundObserver) -> Result<Outcome, PlanError> + Sync,
) -> Result<Outcome, PlanError> {
    let outcomes: Vec<Result<Outcome, PlanError>> = std::thread::scope(|scope| {
        let others = scope.spawn(|| starts[1..].par_iter().map(|&s| plan(s, &mut Quiet)).collect::<Vec<_>>());
        let mut all = vec![plan(starts[0], observer)];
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

/// The most passes over the corners.
const CORNER_PASSES: usize = 4;

/// A band missed by at least this, in its units (metres of depth, [`TENSION_MISS_UNIT_N`] of
/// tension), binds.
const CORNER_MISS: f64 = 0.01;

/// The unit a corner's tension misses are counted in, N: 10 N weighs as a metre of depth.
const TENSION_MISS_UNIT_N: f64 = 10.0;

/// `planning.scenarios: "auto"`: plans for the nominal world, flies the plan in every corner
/// on the planning grid, keeps as scenarios each band's worst corner that it breaks, re-plans
/// warm with them, and repeats until no corner breaks a band (or [`CORNER_PASSES`]). Returns
/// the setup with the kept corners as its scenarios, the last plan and the report.
fn bind_corners(
    setup: &PlanSetup,
    settle: f64,
    observer: &mut dyn RoundObserver,
) -> Result<(PlanSetup, Plan, CornerChoice), PlanError> {
    let corners = &setup.corners;
    let mut all = setup.problem.clone();
    all.scenarios = corners.iter().map(|c| c.planning.clone()).collect();
    let b = &setup.problem.bands;
    // Each band's miss over the steps `k` (metres of depth, 10 N of tension; negative: held).
    let misses = |p: &super::ScenarioPrediction, k: std::ops::Range<usize>| {
        let most = |v: &[f64], sign: f64| v.iter().fold(f64::NEG_INFINITY, |m, x| m.max(sign * x));
        let (deep, shallow): (Vec<f64>, Vec<f64>) =
            p.depth_range[k.clone()].iter().map(|d| (d.deepest, d.shallowest)).unzip();
        [
            most(&deep, 1.0) - b.depth_m.deep,
            b.depth_m.shallow + most(&shallow, -1.0),
            (most(&p.tow_tension[k.clone()], 1.0) - b.max_tow_tension_n) / TENSION_MISS_UNIT_N,
            (b.min_tension_n + most(&p.min_tension[k], -1.0)) / TENSION_MISS_UNIT_N,
        ]
    };
    let mut plan = {
        let mut obs: [&mut dyn PlanObserver; 1] = [&mut Forward(observer)];
        Planner::from_start(&setup.problem, settle)?.solve(&mut obs)
    };
    let mut choice = CornerChoice {
        candidates: corners.len(),
        chosen: Vec::new(),
        unholdable: Vec::new(),
        passes: 0,
        worst_left: 0.0,
    };
    let mut chosen: Vec<usize> = Vec::new();
    let mut unholdable: Vec<usize> = Vec::new();
    // Every corner's world, its steady start solved once, flies each pass's plan.
    let mut fleet = Planner::bare(&all)?;
    for pass in 1..=CORNER_PASSES {
        let flown = fleet.fly(&plan.schedule())?;
        if pass == 1 {
            // A corner whose straight start breaks a band can be held by no plan.
            unholdable =
                (0..corners.len()).filter(|&i| misses(&flown[i], 0..1).iter().any(|m| *m > CORNER_MISS)).collect();
            choice.unholdable = unholdable.iter().map(|&i| corners[i].planning.name.clone()).collect();
        }
        let mut new = Vec::new();
        for side in 0..4 {
            let worst = (0..corners.len())
                .filter(|i| !unholdable.contains(i))
                .map(|i| {
                    let p = &flown[i];
                    (i, misses(p, 1..p.depth_range.len())[side])
                })
                .filter(|(_, m)| *m > CORNER_MISS)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, _)) = worst {
                if !chosen.contains(&i) && !new.contains(&i) {
                    new.push(i);
                }
            }
        }
        choice.worst_left = (0..corners.len())
            .filter(|i| !chosen.contains(i) && !new.contains(i) && !unholdable.contains(i))
            .map(|i| flown[i].band_violation)
            .fold(0.0, f64::max);
        choice.passes = pass;
        if new.is_empty() {
            observer.on_corners(pass, &choice);
            break;
        }
        chosen.extend(new);
        choice.chosen = chosen.iter().map(|&i| corners[i].planning.name.clone()).collect();
        observer.on_corners(pass, &choice);
        if pass == CORNER_PASSES {
            break;
        }
        let mut robust = setup.problem.clone();
        robust.scenarios = chosen.iter().map(|&i| corners[i].planning.clone()).collect();
        let mut obs: [&mut dyn PlanObserver; 1] = [&mut Forward(observer)];
        plan =
            Planner::warm(&robust, &plan.schedule()).or_else(|_| Planner::from_start(&robust, settle))?.solve(&mut obs);
    }
    let mut bound = setup.clone();
    bound.corners = Vec::new();
    bound.problem.scenarios = chosen.iter().map(|&i| corners[i].planning.clone()).collect();
    bound.check_scenarios = chosen.iter().map(|&i| corners[i].check.clone()).collect();
    if let Some((_, complete)) = &mut bound.complete {
        *complete = chosen.iter().filter_map(|&i| corners[i].complete.clone()).collect();
    }
    Ok((bound, plan, choice))
}

/// A plan to start the rounds from: one planned for the same problem (its least time is the
/// smoothing's base), or for another (another model's: it gives the schedule only).
#[derive(Clone, Copy)]
struct Warm<'p> {
    plan: &'p Plan,
    same_problem: bool,
}

/// [`plan_with_rounds`] with the setup's scenarios as they are, warm from `warm` if given.
fn plan_setup(
    setup: &PlanSetup,
    warm: Option<Warm<'_>>,
    observer: &mut dyn RoundObserver,
) -> Result<Outcome, PlanError> {
    let first = plan_model(setup, &setup.problem, warm, observer);
    let Some((complete, complete_scenarios)) = &setup.complete else {
        return first
            .map(|o| Outcome { model: ModelChoice::of(&setup.problem.model, "as planning.effects asks"), ..o });
    };
    // "auto": the reduced model's plan stands unless it went slack or its check missed a band.
    let reason = match &first {
        Ok(o) => match needs_complete(o, setup) {
            None => {
                let why = if o.verified(setup) {
                    "auto: the reduced model's plan verified"
                } else {
                    "auto: the reduced model's plan went slack nowhere and its check missed no band by more than the margin"
                };
                return first.map(|o| Outcome { model: ModelChoice::of(&setup.problem.model, why), ..o });
            }
            Some(why) => why,
        },
        Err(e) => format!("the reduced model could not plan: {e}"),
    };
    observer.on_model_switch(&reason);
    let mut problem = setup.problem.clone();
    problem.model = complete.clone();
    problem.scenarios = complete_scenarios.clone();
    let warm = first.as_ref().ok().map(|o| Warm { plan: &o.plan, same_problem: false });
    let reduced_time_s = warm.map(|w| w.plan.duration());
    let second = plan_model(setup, &problem, warm, observer);
    let choice = |model, why: String, complete_time_s| ModelChoice {
        reduced_time_s,
        complete_time_s,
        ..ModelChoice::of(model, format!("auto: {why}"))
    };
    match (second, first) {
        // Both verified: the faster plan stands.
        (Ok(c), Ok(r)) if r.verified(setup) && (!c.verified(setup) || r.plan.duration() <= c.plan.duration()) => {
            let why = format!(
                "{reason}; the complete model's plan ({:.1} s, {}) is no better, the reduced model's stands",
                c.plan.duration(),
                if c.verified(setup) { "verified" } else { "not verified" }
            );
            let t = Some(c.plan.duration());
            Ok(Outcome { model: choice(&setup.problem.model, why, t), ..r })
        }
        (Ok(c), _) => {
            let t = Some(c.plan.duration());
            Ok(Outcome { model: choice(complete, reason, t), ..c })
        }
        (Err(e), Ok(r)) => {
            let why = format!("{reason}; the complete model could not plan ({e}), the reduced model's plan stands");
            Ok(Outcome { model: choice(&setup.problem.model, why, None), ..r })
        }
        (Err(e), Err(_)) => Err(e),
    }
}

/// Why the reduced model's outcome needs the complete model: a trial rollout went slack, or
/// the check missed a depth or tension band by more than the margin (`None`: neither).
fn needs_complete(o: &Outcome, setup: &PlanSetup) -> Option<String> {
    if let Some(s) = &o.plan.slack {
        return Some(format!(
            "the reduced model's rollout went slack at t = {:.0} s, node {} ({:.0} m from the tow point)",
            s.time_s, s.node, s.s_m
        ));
    }
    let margin = setup.margin_m;
    o.check
        .failed()
        .filter(|c| match c.name {
            CheckKind::DepthDeep | CheckKind::DepthShallow => -c.margin > margin,
            CheckKind::TowTension | CheckKind::LeastTension => -c.margin > 10.0 * margin,
            _ => false,
        })
        .map(|c| format!("the reduced model's check missed {} by {:.2}", c.name.as_str(), -c.margin))
        .next()
}

/// The rounds with one model: warm from `warm`'s schedule if given, else from every starting
/// guess of `setup.starts` (see [`plan_with_rounds`]).
fn plan_model(
    setup: &PlanSetup,
    problem: &PlanProblem,
    warm: Option<Warm<'_>>,
    observer: &mut dyn RoundObserver,
) -> Result<Outcome, PlanError> {
    let starts = starts_of(setup);
    if warm.is_some() || starts.len() == 1 {
        return rounds_from(setup, problem, starts[0], warm, observer);
    }
    best_of_starts(setup, starts, observer, |s, o| rounds_from(setup, problem, s, None, o))
}

/// The nominal check with each band check (depth, tow and least tension) replaced by the
/// scenarios' worst where one is worse, and passed only if every scenario's simulation
/// completed too: what a robust plan is judged by (the end conditions are the nominal
/// world's).
pub(crate) fn with_worst_bands(mut check: Verification, scenarios: &[Verification]) -> Verification {
    for s in scenarios {
        check.passed &= s.simulation.completed();
        for c in s.checks.iter().filter(|c| {
            matches!(
                c.name,
                CheckKind::DepthDeep | CheckKind::DepthShallow | CheckKind::TowTension | CheckKind::LeastTension
            )
        }) {
            if let Some(n) = check.checks.iter_mut().find(|n| n.name == c.name) {
                if c.margin < n.margin || !c.margin.is_finite() {
                    *n = c.clone();
                }
            }
        }
    }
    check.passed &= check.checks.iter().all(|c| c.passed);
    check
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
            CheckKind::DepthDeep => b.depth_m.deep -= miss + margin_m,
            CheckKind::DepthShallow => b.depth_m.shallow += miss + margin_m,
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

fn rounds_from(
    setup: &PlanSetup,
    target: &PlanProblem,
    settle: f64,
    warm: Option<Warm<'_>>,
    observer: &mut dyn RoundObserver,
) -> Result<Outcome, PlanError> {
    let mut problem = target.clone();
    let mut rounds = Vec::new();
    let mut last: Option<(Plan, Verification)> = None;
    for round in 1..=setup.rounds.max(1) {
        observer.on_round_start(round, &problem);
        // The last round's plan, else the given warm start: a plan of this problem (bands
        // tightened or not) keeps its least time; another model's time is no least time of
        // this one's.
        let from = last.as_ref().map(|(plan, _)| Warm { plan, same_problem: true }).or(warm);
        let planner = match from {
            Some(Warm { plan: prev, same_problem }) => Planner::warm(&problem, &prev.schedule())
                .map(|p| if same_problem { p.smoothing_from(prev.least_time_s) } else { p })
                .or_else(|_| Planner::from_start(&problem, settle)),
            None => Planner::from_start(&problem, settle),
        }?;
        let plan = {
            let mut obs: [&mut dyn PlanObserver; 1] = [&mut Forward(observer)];
            planner.solve(&mut obs)
        };
        let check = setup.check_in(&plan, &setup.check_model);
        // A robust plan: every scenario's bands on the check grid too, the worst of each kept.
        let worlds: Vec<Verification> =
            setup.check_scenarios.iter().map(|sc| setup.check_in(&plan, &sc.model)).collect();
        let check = with_worst_bands(check, &worlds);
        observer.on_round_end(round, &plan, &check);
        rounds.push(plan.iterations.clone());
        let done = check.passed && plan.feasible(&problem.scp);
        let hopeless = plan.status == PlanStatus::Infeasible;
        last = Some((plan, check));
        if done || hopeless || round == setup.rounds.max(1) {
            break;
        }
        if let Some((_, check)) = &last {
            tighten(&mut problem, target, check, setup.margin_m);
        }
        if problem.bands.depth_m.deep <= problem.bands.depth_m.shallow {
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
        model: ModelChoice::of(&target.model, ""),
        corners: None,
    })
}

/// Passes the SCP iterations on to the round observer.
struct Forward<'a>(&'a mut dyn RoundObserver);

impl PlanObserver for Forward<'_> {
    fn on_iter(&mut self, record: &super::IterRecord) {
        self.0.on_iter(record);
    }
    fn on_smoothing(&mut self, from_s: f64, least_time_s: f64, cap_s: f64) {
        self.0.on_smoothing(from_s, least_time_s, cap_s);
    }
}
