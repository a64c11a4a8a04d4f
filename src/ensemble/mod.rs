//! Monte Carlo forward simulation of a plan against the sea it will meet: the plan's check
//! scene flown in worlds sampled from the problem's `uncertainty` (current, speed through the
//! water, tracking error, drag, added mass, weight), each judged by the plan's bands.
//!
//! The generator is ChaCha8 (`rand_chacha`), one stream per run from the seed: run `i` draws
//! the same numbers on every machine, with any thread count and in any shard.

mod closed;
mod merge;

pub use crate::scene::uncertainty::{Sample, Spread, SpreadSpec, Uncertainty, UncertaintySpec};
pub use closed::{run_closed_loop_ensemble, run_one_closed, ClosedLoopRun, ClosedLoopSummary};
pub use merge::{merge, MergeError, Merged};

use rayon::prelude::*;
use serde::Serialize;

use crate::model::CableModel;
use crate::motion::KnotPath;
use crate::plan::verify::{straight_checks, verify_motion, CheckKind};
use crate::plan::GoalLines;
use crate::plan::PlanSetup;
use crate::scene::{Scene, SceneError};

/// One run of an ensemble: what was sampled and how the plan held.
#[derive(Clone, Debug, Serialize)]
pub struct RunOutcome {
    /// Run index in the whole ensemble.
    pub run: usize,
    /// The sampled values.
    pub sample: Sample,
    /// Deepest constrained node, m.
    pub deepest_m: f64,
    /// Shallowest constrained node, m.
    pub shallowest_m: f64,
    /// Largest tow-point tension, N.
    pub max_tow_tension_n: f64,
    /// Least tension on the constrained nodes, N.
    pub min_tension_n: f64,
    /// The array's distance from its new line at the end, m (reported, not judged).
    pub array_off_line_m: f64,
    /// The tail's depth at the end against this world's steady tow at the goal, m (reported,
    /// not judged).
    pub tail_settle_m: f64,
    /// Every constraint held and the simulation completed.
    pub passed: bool,
    /// The constraint missed by most (in its own units over its tolerance scale), if any.
    pub failed: Option<CheckKind>,
    /// By how much, in its units.
    pub miss: f64,
    /// The simulation's status ("completed" or why it stopped).
    pub simulation: crate::sim::RunEnd,
    /// This world's own straight steady tows, at the run's start and at its end (heading and
    /// speed), keep every band: if not, no plan could hold the run.
    pub straight_holds: bool,
    /// If not, where and which band: `start:depth_deep`, `end:depth_shallow`, ... (or
    /// `start:steady` when that steady tow failed): the first end that misses, its band
    /// missed by most.
    pub straight_failed: Option<StraightMiss>,
    /// By how much, in its units (the most it missed by at that end).
    pub straight_miss: f64,
    /// The closed loop's own figures, when the run was flown by the controller.
    pub closed_loop: Option<ClosedLoopRun>,
    /// The constrained section's depth range and the tow tension over time.
    #[serde(skip)]
    pub series: crate::plan::verify::CheckSeries,
}

pub use crate::shard::Shard;

/// What an ensemble found.
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleSummary {
    /// Runs in this result.
    pub runs: usize,
    /// Runs that held every constraint.
    pub passed: usize,
    /// `passed / runs`.
    pub pass_fraction: f64,
    /// The 95 % Wilson score interval of the pass fraction.
    pub pass_fraction_95: [f64; 2],
    /// Runs whose own straight steady tow at the start or at the end already breaks a band
    /// (no plan could hold them: the uncertainty is larger than the band's room).
    pub straight_breaks: usize,
    /// Runs that passed among those whose straight tows keep the bands.
    pub passed_where_straight_holds: usize,
    /// `passed_where_straight_holds / (runs - straight_breaks)`: what the plan itself decides.
    pub pass_fraction_where_straight_holds: f64,
    /// Its 95 % Wilson score interval.
    pub pass_fraction_where_straight_holds_95: [f64; 2],
    /// The run that missed by most, its constraint and its miss.
    pub worst_run: Option<usize>,
    /// Its constraint.
    pub worst_constraint: Option<CheckKind>,
    /// Its miss, in the constraint's units.
    pub worst_miss: Option<f64>,
    /// The closed loop's figures, for an ensemble flown closed loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<ClosedLoopSummary>,
}

/// The 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson_95(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959963984540054;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

impl EnsembleSummary {
    /// Summarises runs.
    pub fn of(outcomes: &[RunOutcome]) -> Self {
        let passed = outcomes.iter().filter(|o| o.passed).count();
        let worst = outcomes.iter().filter(|o| !o.passed).max_by(|a, b| a.miss.total_cmp(&b.miss));
        let holding = outcomes.iter().filter(|o| o.straight_holds).count();
        let passed_holding = outcomes.iter().filter(|o| o.straight_holds && o.passed).count();
        let closed: Vec<ClosedLoopRun> = outcomes.iter().filter_map(|o| o.closed_loop).collect();
        Self {
            closed_loop: ClosedLoopSummary::of(&closed),
            ..Self::new(
                outcomes.len(),
                passed,
                [holding, passed_holding],
                worst.map(|w| (w.run, w.failed, Some(w.miss))),
            )
        }
    }

    /// From the counts, `[runs whose straight tows hold, of those passed]` and the worst run
    /// `(run, constraint, miss)` (what a merge reads back).
    pub fn new(
        runs: usize,
        passed: usize,
        holding: [usize; 2],
        worst: Option<(usize, Option<CheckKind>, Option<f64>)>,
    ) -> Self {
        let fraction = |k: usize, n: usize| if n > 0 { k as f64 / n as f64 } else { f64::NAN };
        Self {
            runs,
            passed,
            pass_fraction: fraction(passed, runs),
            pass_fraction_95: wilson_95(passed, runs),
            straight_breaks: runs - holding[0],
            passed_where_straight_holds: holding[1],
            pass_fraction_where_straight_holds: fraction(holding[1], holding[0]),
            pass_fraction_where_straight_holds_95: wilson_95(holding[1], holding[0]),
            worst_run: worst.map(|w| w.0),
            worst_constraint: worst.and_then(|w| w.1),
            worst_miss: worst.and_then(|w| w.2),
            closed_loop: None,
        }
    }
}

/// The constraints an ensemble run is judged by: the bands. The end conditions (the array on
/// its line and settled, the vessel's heading and offset) are the bridge's to hold on the new
/// line: an error of the forecast across the track moves the steady array across by about
/// 3.5 m per 0.01 m/s on the reference tow, which no plan flown open loop can undo, so they
/// are reported (the array's distance from its line, the tail's from its steady depth), not
/// judged.
fn judged(kind: CheckKind) -> bool {
    matches!(kind, CheckKind::DepthDeep | CheckKind::DepthShallow | CheckKind::TowTension | CheckKind::LeastTension)
}

/// A miss's weight, to compare misses of different kinds: a metre of depth is ten newtons.
fn weight(k: CheckKind) -> f64 {
    match k {
        CheckKind::TowTension | CheckKind::LeastTension => 0.1,
        _ => 1.0,
    }
}

/// The plan's check as the ensemble flies it: the check's model, grid and steps, and the
/// planned track, each world's drawn from them (nothing is rebuilt from a file per run).
#[derive(Clone, Debug)]
pub struct CheckRun {
    /// The check's cable and water.
    pub model: CableModel,
    /// The planned track.
    pub track: KnotPath,
    /// The planned scope, when the plan commands the winch.
    pub winch: Option<crate::winch::WinchPath>,
    /// Grid segments.
    pub segments: usize,
    /// Fixed time step, s.
    pub time_step: f64,
    /// The time scheme's high-frequency damping.
    pub rho_infinity: f64,
    /// The planned duration, s.
    pub duration: f64,
}

impl CheckRun {
    /// The check of `plan` as `towcable plan` flies it: the problem's check model and grid, at
    /// time step `dt`.
    pub fn of_plan(setup: &PlanSetup, plan: &crate::plan::Plan, dt: f64) -> Self {
        Self {
            model: setup.check_model.clone(),
            track: KnotPath::new(plan.knots()),
            winch: plan.winch_path(),
            segments: setup.check_segments,
            time_step: dt,
            rho_infinity: setup.check_rho_infinity,
            duration: plan.duration(),
        }
    }

    /// The check a scene describes: a plan's check-scene.json (its knots are the track).
    pub fn from_scene(scene: &Scene) -> Result<Self, SceneError> {
        let built = scene.build()?;
        Ok(Self {
            track: scene.knot_path()?,
            winch: scene.winch_path()?,
            model: built.model,
            segments: built.segments,
            time_step: built.settings.time_step,
            rho_infinity: built.settings.rho_infinity,
            duration: built.settings.duration,
        })
    }
}

/// Runs sample `run` of the ensemble: the check in that world, judged by the plan's
/// checks, its array against the nominal world's new line (`lines`, [`crate::plan::goal_lines`]).
pub fn run_one(
    setup: &PlanSetup,
    nominal: &CheckRun,
    lines: &GoalLines,
    uncertainty: &Uncertainty,
    seed: u64,
    run: usize,
) -> RunOutcome {
    run_one_framed(setup, nominal, lines, uncertainty, seed, run, 0).0
}

/// [`run_one`], keeping at most `frames` of the run's shapes (for its report: the worst run
/// flown again).
pub fn run_one_framed(
    setup: &PlanSetup,
    nominal: &CheckRun,
    lines: &GoalLines,
    uncertainty: &Uncertainty,
    seed: u64,
    run: usize,
    frames: usize,
) -> (RunOutcome, Vec<crate::sim::Shape>) {
    let sample = uncertainty.sample(seed, run);
    let track = sample.fly(&nominal.track);
    // The drum flies its plan in every world: the uncertainty is the vessel's and the sea's.
    let winched =
        nominal.winch.clone().map(|winch| crate::winch::Winched { motion: std::sync::Arc::new(track.clone()), winch });
    let motion: &dyn crate::motion::TowMotion = match &winched {
        Some(w) => w,
        None => &track,
    };
    let world = World {
        model: sample.world(&nominal.model),
        duration: sample.flown_duration(nominal.duration),
        motion,
        segments: nominal.segments,
    };
    let (straight_failed, straight_miss) = straight(setup, &world);
    let check = verify_motion(
        world.motion,
        world.duration,
        &setup.problem,
        lines,
        &world.model,
        world.segments,
        nominal.time_step,
        nominal.rho_infinity,
        frames,
    );
    let missed: Vec<_> = check.checks.iter().filter(|c| judged(c.name) && !c.passed).collect();
    let worst = missed.iter().max_by(|a, b| (-a.margin * weight(a.name)).total_cmp(&(-b.margin * weight(b.name))));
    let completed = check.simulation.completed();
    let outcome = RunOutcome {
        run,
        sample,
        deepest_m: check.deepest_m,
        shallowest_m: check.shallowest_m,
        max_tow_tension_n: check.max_tow_tension_n,
        min_tension_n: check.min_tension_n,
        array_off_line_m: check.array_off_line_m,
        tail_settle_m: check.steady_tail_depth_error_m,
        passed: completed && missed.is_empty(),
        failed: worst.map(|w| w.name),
        miss: worst.map_or(if completed { 0.0 } else { f64::INFINITY }, |w| -w.margin),
        simulation: check.simulation,
        series: check.series,
        straight_holds: straight_failed.is_none(),
        straight_failed,
        straight_miss,
        closed_loop: None,
    };
    (outcome, check.frames)
}

/// The end of a run whose straight steady tow is judged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StraightEnd {
    /// The run's start.
    Start,
    /// The run's end.
    End,
}

/// Why a world's own straight tow cannot hold the bands, written `start:depth_deep` (the end,
/// then the band missed by most) or `start:steady` (no steady tow there).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StraightMiss {
    /// The steady tow could not be solved at this end.
    NoSteadyTow(StraightEnd),
    /// This end's steady tow misses this band by most.
    Band(StraightEnd, CheckKind),
}

impl std::fmt::Display for StraightMiss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let end = |e: &StraightEnd| match e {
            StraightEnd::Start => "start",
            StraightEnd::End => "end",
        };
        match self {
            Self::NoSteadyTow(e) => write!(f, "{}:steady", end(e)),
            Self::Band(e, c) => write!(f, "{}:{}", end(e), c.as_str()),
        }
    }
}

impl Serialize for StraightMiss {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One sampled world's check: its model, and the track as its vessel flies it.
struct World<'a> {
    model: CableModel,
    motion: &'a dyn crate::motion::TowMotion,
    duration: f64,
    segments: usize,
}

/// Whether a world's own straight steady tows at the run's start and end keep the bands: the
/// first end that does not, its band missed by most and the miss.
fn straight(setup: &PlanSetup, world: &World<'_>) -> (Option<StraightMiss>, f64) {
    let ends = [(StraightEnd::Start, world.motion.state(0.0)), (StraightEnd::End, world.motion.state(world.duration))];
    for (at, state) in ends {
        match straight_checks(&setup.problem, &world.model, world.segments, state) {
            Err(_) => return (Some(StraightMiss::NoSteadyTow(at)), f64::INFINITY),
            Ok(checks) => {
                let worst = checks
                    .iter()
                    .filter(|c| !c.passed)
                    .max_by(|a, b| (-a.margin * weight(a.name)).total_cmp(&(-b.margin * weight(b.name))));
                if let Some(w) = worst {
                    return (Some(StraightMiss::Band(at, w.name)), -w.margin);
                }
            }
        }
    }
    (None, 0.0)
}

/// The envelope of the runs on `n` common times from 0 to the longest run: at each, the
/// least and the greatest of `pick` over the runs that reach it (linear between steps).
pub fn envelope(
    outcomes: &[RunOutcome],
    pick: impl Fn(&crate::plan::verify::CheckSeries) -> &[f64],
    n: usize,
) -> Vec<(f64, f64, f64)> {
    let end = outcomes.iter().filter_map(|o| o.series.t.last().copied()).fold(0.0f64, f64::max);
    (0..n)
        .map(|i| {
            let t = end * i as f64 / (n.max(2) - 1) as f64;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for o in outcomes {
                let (ts, vs) = (&o.series.t, pick(&o.series));
                let k = ts.partition_point(|x| *x <= t);
                if k == 0 || (k == ts.len() && t > ts[k - 1]) {
                    continue;
                }
                let v = if k == ts.len() {
                    vs[k - 1]
                } else {
                    let w = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
                    vs[k - 1] + w * (vs[k] - vs[k - 1])
                };
                lo = lo.min(v);
                hi = hi.max(v);
            }
            (t, lo, hi)
        })
        .collect()
}

/// Runs this shard's share of `runs` samples in parallel (rayon); `progress` is called once per
/// finished run, and its `false` stops the runs not yet started (Ctrl-C: those under way
/// finish). The outcomes of the runs made are in run order.
#[allow(clippy::too_many_arguments)]
pub fn run_ensemble(
    setup: &PlanSetup,
    nominal: &CheckRun,
    lines: &GoalLines,
    uncertainty: &Uncertainty,
    seed: u64,
    runs: usize,
    shard: Shard,
    progress: &(dyn Fn() -> bool + Sync),
) -> Vec<RunOutcome> {
    in_parallel(runs, shard, progress, |run| run_one(setup, nominal, lines, uncertainty, seed, run))
}

/// This shard's share of `runs`, each by `one` in parallel (rayon), `progress` called once per
/// finished run (its `false` stops the runs not yet started); the runs made, in run order.
pub(crate) fn in_parallel(
    runs: usize,
    shard: Shard,
    progress: &(dyn Fn() -> bool + Sync),
    one: impl Fn(usize) -> RunOutcome + Sync,
) -> Vec<RunOutcome> {
    let stopped = std::sync::atomic::AtomicBool::new(false);
    let made: Vec<Option<RunOutcome>> = shard
        .runs(runs)
        .into_par_iter()
        .map(|run| {
            if stopped.load(std::sync::atomic::Ordering::SeqCst) {
                return None;
            }
            let o = one(run);
            if !progress() {
                stopped.store(true, std::sync::atomic::Ordering::SeqCst);
            }
            Some(o)
        })
        .collect();
    made.into_iter().flatten().collect()
}
