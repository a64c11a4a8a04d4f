//! Monte Carlo forward simulation of a plan against the sea it will meet: the plan's check
//! scene flown in worlds sampled from the problem's `uncertainty` (current, speed through the
//! water, tracking error, drag, added mass, weight), each judged by the plan's own checks.
//!
//! The generator is ChaCha8 (`rand_chacha`), one stream per run from the seed: run `i` draws
//! the same numbers on every machine, with any thread count and in any shard.

mod sample;

pub use sample::{Sample, Spread, SpreadSpec, Uncertainty, UncertaintySpec};

use rayon::prelude::*;
use serde::Serialize;

use crate::plan::verify::{verify_motion, CheckKind};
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
    /// The array's distance from the new line at the end, m.
    pub array_off_line_m: f64,
    /// Every constraint held and the simulation completed.
    pub passed: bool,
    /// The constraint missed by most (in its own units over its tolerance scale), if any.
    pub failed: Option<CheckKind>,
    /// By how much, in its units.
    pub miss: f64,
    /// The simulation's status ("completed" or why it stopped).
    pub simulation: String,
    /// The constrained section's depth range and the tow tension over time.
    #[serde(skip)]
    pub series: crate::plan::verify::CheckSeries,
}

/// Which share of the runs one machine takes: runs `index - 1, index - 1 + count, ...`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Shard {
    /// From 1.
    pub index: usize,
    /// Shards in all.
    pub count: usize,
}

impl Shard {
    /// The whole ensemble.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `i/n` (1 <= i <= n).
    pub fn parse(s: &str) -> Result<Self, SceneError> {
        let bad = || SceneError::Invalid {
            path: "--shard".into(),
            reason: format!("expected i/n with 1 <= i <= n, got `{s}`"),
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// The run indices of this shard out of `runs`.
    pub fn runs(&self, runs: usize) -> Vec<usize> {
        (self.index - 1..runs).step_by(self.count).collect()
    }
}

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
    /// The run that missed by most, its constraint and its miss.
    pub worst_run: Option<usize>,
    /// Its constraint.
    pub worst_constraint: Option<CheckKind>,
    /// Its miss, in the constraint's units.
    pub worst_miss: Option<f64>,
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
        Self::new(outcomes.len(), passed, worst.map(|w| (w.run, w.failed, Some(w.miss))))
    }

    /// From the counts and the worst run `(run, constraint, miss)` (what a merge reads back).
    pub fn new(runs: usize, passed: usize, worst: Option<(usize, Option<CheckKind>, Option<f64>)>) -> Self {
        Self {
            runs,
            passed,
            pass_fraction: if runs > 0 { passed as f64 / runs as f64 } else { f64::NAN },
            pass_fraction_95: wilson_95(passed, runs),
            worst_run: worst.map(|w| w.0),
            worst_constraint: worst.and_then(|w| w.1),
            worst_miss: worst.and_then(|w| w.2),
        }
    }
}

/// The constraints an ensemble run is judged by: the bands and the array's end conditions,
/// not the vessel's own final heading and offset (a tracking error moves those by design).
fn judged(kind: CheckKind) -> bool {
    !matches!(kind, CheckKind::FinalHeading | CheckKind::FinalOffset)
}

/// Runs sample `run` of the ensemble: the check scene in that world, judged by the plan's
/// checks.
pub fn run_one(setup: &PlanSetup, check_scene: &Scene, uncertainty: &Uncertainty, seed: u64, run: usize) -> RunOutcome {
    let sample = uncertainty.sample(seed, run);
    let scene = sample.apply(check_scene);
    let fail = |why: String| RunOutcome {
        run,
        sample: sample.clone(),
        deepest_m: f64::NAN,
        shallowest_m: f64::NAN,
        max_tow_tension_n: f64::NAN,
        min_tension_n: f64::NAN,
        array_off_line_m: f64::NAN,
        passed: false,
        failed: None,
        miss: f64::INFINITY,
        simulation: why,
        series: Default::default(),
    };
    let built = match scene.build() {
        Ok(b) => b,
        Err(e) => return fail(format!("the sampled scene is invalid: {e}")),
    };
    let check = verify_motion(
        built.motion.as_ref(),
        built.settings.duration,
        &setup.problem,
        &built.model,
        built.segments,
        built.settings.time_step,
        built.settings.rho_infinity,
    );
    let missed: Vec<_> = check.checks.iter().filter(|c| judged(c.name) && !c.passed).collect();
    // The worst miss, each in units of its kind (a metre of depth is ten newtons).
    let weight = |k: CheckKind| match k {
        CheckKind::TowTension | CheckKind::LeastTension => 0.1,
        _ => 1.0,
    };
    let worst = missed.iter().max_by(|a, b| (-a.margin * weight(a.name)).total_cmp(&(-b.margin * weight(b.name))));
    let completed = check.simulation == "completed";
    RunOutcome {
        run,
        sample,
        deepest_m: check.deepest_m,
        shallowest_m: check.shallowest_m,
        max_tow_tension_n: check.max_tow_tension_n,
        min_tension_n: check.min_tension_n,
        array_off_line_m: check.array_off_line_m,
        passed: completed && missed.is_empty(),
        failed: worst.map(|w| w.name),
        miss: worst.map_or(if completed { 0.0 } else { f64::INFINITY }, |w| -w.margin),
        simulation: check.simulation,
        series: check.series,
    }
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
/// finished run. The outcomes are in run order.
pub fn run_ensemble(
    setup: &PlanSetup,
    check_scene: &Scene,
    uncertainty: &Uncertainty,
    seed: u64,
    runs: usize,
    shard: Shard,
    progress: &(dyn Fn() + Sync),
) -> Vec<RunOutcome> {
    shard
        .runs(runs)
        .into_par_iter()
        .map(|run| {
            let o = run_one(setup, check_scene, uncertainty, seed, run);
            progress();
            o
        })
        .collect()
}
