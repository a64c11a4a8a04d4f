//! Closed-loop ensembles: every world flown by the problem's controller
//! ([`crate::control::fly`]), each run's row with the closed loop's own figures.

use serde::Serialize;

use super::{in_parallel, RunOutcome, Shard, Uncertainty};
use crate::plan::PlanSetup;

/// What a closed-loop run adds to its row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClosedLoopRun {
    /// Re-plans tried.
    pub replans: usize,
    /// Of them taken.
    pub replans_taken: usize,
    /// Of them not planned: the rest of the last plan still met every constraint, and was
    /// flown on. `None` in a row merged from a shard written before the column was.
    pub replans_kept: Option<usize>,
    /// The median re-plan's wall time, s (not reproducible).
    pub replan_wall_median_s: f64,
    /// The longest re-plan's wall time, s (not reproducible).
    pub replan_wall_max_s: f64,
    /// The largest error of the current's estimate from the maneuver's start, m/s.
    pub largest_current_error_m_s: f64,
    /// The largest error of the drag's estimate from the maneuver's start.
    pub largest_drag_error: f64,
    /// The maneuver's time as flown, as plan.json counts a plan's (the end of the last plan
    /// taken), s.
    pub maneuver_time_s: f64,
    /// When the truth's array settled on its line for good, s; NaN if it had not by the
    /// run's end.
    pub settled_s: f64,
}

impl ClosedLoopRun {
    /// The names of its columns in ensemble.csv, in the order of [`ClosedLoopRun::values`]
    /// (`replans_kept` last: the older columns keep their places).
    pub const NAMES: [&'static str; 9] = [
        "replans",
        "replans_taken",
        "replan_wall_median_s",
        "replan_wall_max_s",
        "largest_current_error_m_s",
        "largest_drag_error",
        "maneuver_time_s",
        "settled_s",
        "replans_kept",
    ];

    /// Its values (an unknown count as NaN).
    pub fn values(&self) -> [f64; 9] {
        [
            self.replans as f64,
            self.replans_taken as f64,
            self.replan_wall_median_s,
            self.replan_wall_max_s,
            self.largest_current_error_m_s,
            self.largest_drag_error,
            self.maneuver_time_s,
            self.settled_s,
            self.replans_kept.map_or(f64::NAN, |k| k as f64),
        ]
    }
}

/// The closed loop over an ensemble's runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClosedLoopSummary {
    /// Re-plans over every run.
    pub replans: usize,
    /// Of them taken.
    pub replans_taken: usize,
    /// Of them kept (the rest of the last plan flown on); `None` if some run's count is
    /// unknown (a shard written before the column was).
    pub replans_kept: Option<usize>,
    /// The median over the runs of each run's median re-plan wall time, s.
    pub replan_wall_median_s: f64,
    /// The longest re-plan of any run, s.
    pub replan_wall_max_s: f64,
    /// The median maneuver time (as plan.json counts it), s.
    pub median_maneuver_time_s: f64,
    /// The median time the truth's array settled on its line, over the runs where it did, s.
    pub median_settled_s: f64,
    /// Runs whose array had not settled on its line by the run's end.
    pub unsettled_runs: usize,
    /// The largest error of the current's estimate over the runs, m/s.
    pub largest_current_error_m_s: f64,
    /// The largest error of the drag's estimate over the runs.
    pub largest_drag_error: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

impl ClosedLoopSummary {
    /// Over the runs' figures (none: not a closed-loop ensemble).
    pub fn of(runs: &[ClosedLoopRun]) -> Option<Self> {
        if runs.is_empty() {
            return None;
        }
        let max = |f: fn(&ClosedLoopRun) -> f64| runs.iter().map(f).filter(|x| x.is_finite()).fold(0.0, f64::max);
        Some(Self {
            replans: runs.iter().map(|r| r.replans).sum(),
            replans_taken: runs.iter().map(|r| r.replans_taken).sum(),
            replans_kept: runs.iter().map(|r| r.replans_kept).sum(),
            replan_wall_median_s: median(runs.iter().map(|r| r.replan_wall_median_s).collect()),
            replan_wall_max_s: max(|r| r.replan_wall_max_s),
            median_maneuver_time_s: median(runs.iter().map(|r| r.maneuver_time_s).collect()),
            median_settled_s: median(runs.iter().map(|r| r.settled_s).collect()),
            unsettled_runs: runs.iter().filter(|r| !r.settled_s.is_finite()).count(),
            largest_current_error_m_s: max(|r| r.largest_current_error_m_s),
            largest_drag_error: max(|r| r.largest_drag_error),
        })
    }
}

/// Runs sample `run` of the ensemble closed loop: `plan` (planned to `planned_bands`) flown by
/// the problem's controller in that world ([`crate::control::fly`]), judged by the bands; a
/// world no line speed can hold straight is counted apart.
pub fn run_one_closed(
    setup: &PlanSetup,
    plan: &crate::plan::Plan,
    planned_bands: &crate::plan::Bands,
    uncertainty: &Uncertainty,
    seed: u64,
    run: usize,
) -> RunOutcome {
    let sample = uncertainty.sample(seed, run);
    let world = crate::control::FlyWorld { sample: sample.clone(), seed, run };
    let flown = crate::control::fly(setup, plan, planned_bands, &world, &|_| false);
    let o = match flown {
        Ok(o) => o,
        Err(reason) => {
            let failure = crate::sim::Failure { time_s: 0.0, node: 0, residual: f64::NAN, reason };
            return RunOutcome {
                run,
                sample,
                deepest_m: f64::NAN,
                shallowest_m: f64::NAN,
                max_tow_tension_n: f64::NAN,
                min_tension_n: f64::NAN,
                array_off_line_m: f64::NAN,
                tail_settle_m: f64::NAN,
                passed: false,
                failed: None,
                miss: f64::INFINITY,
                simulation: crate::sim::RunEnd::Failed(failure),
                straight_holds: true,
                straight_failed: None,
                straight_miss: 0.0,
                closed_loop: None,
                series: Default::default(),
            };
        }
    };
    let walls: Vec<f64> = o.replans.iter().filter(|r| r.wall_time_s > 0.0).map(|r| r.wall_time_s).collect();
    let series = crate::plan::verify::CheckSeries {
        t: o.series.iter().map(|s| s.t).collect(),
        shallowest_m: o.series.iter().map(|s| s.shallowest_m).collect(),
        deepest_m: o.series.iter().map(|s| s.deepest_m).collect(),
        tow_tension_n: o.series.iter().map(|s| s.tow_tension_n).collect(),
    };
    let tail_settle_m = match (o.series.last(), o.series.iter().rev().nth(60)) {
        (Some(a), Some(b)) => a.tail_depth_m - b.tail_depth_m,
        _ => f64::NAN,
    };
    RunOutcome {
        run,
        sample,
        deepest_m: o.deepest_m,
        shallowest_m: o.shallowest_m,
        max_tow_tension_n: o.max_tow_tension_n,
        min_tension_n: o.min_tension_n,
        array_off_line_m: o.array_off_line_m,
        tail_settle_m,
        passed: o.passed,
        failed: o.failed,
        miss: o.miss,
        simulation: o.simulation,
        straight_holds: o.straight_holds,
        straight_failed: o.straight_failed,
        straight_miss: o.straight_miss,
        closed_loop: Some(ClosedLoopRun {
            replans: o.replans.len(),
            replans_taken: o.replans.iter().filter(|r| r.status == crate::control::ReplanStatus::Taken).count(),
            replans_kept: Some(o.replans.iter().filter(|r| r.status == crate::control::ReplanStatus::Kept).count()),
            replan_wall_median_s: median(walls.clone()),
            replan_wall_max_s: walls.iter().copied().fold(0.0, f64::max),
            largest_current_error_m_s: o.largest_current_error_m_s,
            largest_drag_error: o.largest_drag_error,
            maneuver_time_s: o.maneuver_time_s,
            settled_s: o.settled_s.unwrap_or(f64::NAN),
        }),
        series,
    }
}

/// [`super::run_ensemble`] closed loop: this shard's share of `runs` worlds flown by the controller.
#[allow(clippy::too_many_arguments)]
pub fn run_closed_loop_ensemble(
    setup: &PlanSetup,
    plan: &crate::plan::Plan,
    planned_bands: &crate::plan::Bands,
    uncertainty: &Uncertainty,
    seed: u64,
    runs: usize,
    shard: Shard,
    progress: &(dyn Fn() -> bool + Sync),
) -> Vec<RunOutcome> {
    in_parallel(runs, shard, progress, |run| run_one_closed(setup, plan, planned_bands, uncertainty, seed, run))
}
