//! Results on disk: `summary.json`, `timeseries.csv`, `shapes.csv` (simulate) and `shape.csv`
//! (steady). Depth is positive down in every file; positions are x east, y north.

mod figures;
mod plan_files;
pub mod plot;
pub mod report;
pub mod track;
pub mod vtk;

use std::io::Write;
use std::path::Path;

use serde_json::json;

use serde::Serialize;

use crate::sim::{Failure, Shape, SimResult, StepRecord};

pub use crate::sim::Extremes;
pub use figures::{ensemble_plot, fly_plot, plan_plot, run_plot, run_plot_of, shape_plot};
pub use plan_files::{
    plan_from_json, planned_bands_from_json, read_plan, read_planned_bands, write_plan, ORIGIN_FILES, PLAN_FILES,
};

/// The extremes over a run (kept by the driver as it runs).
pub fn extremes(result: &SimResult) -> Extremes {
    result.extremes
}

/// Common header fields of a summary.
#[derive(Clone, Debug)]
pub struct RunInfo<'a> {
    /// `steady` or `simulate`.
    pub command: &'a str,
    /// Scene file or name.
    pub scene: &'a str,
    /// Effect names.
    pub effects: Vec<&'static str>,
    /// Time step, s.
    pub time_step_s: f64,
}

fn failure_json(f: &Option<Failure>) -> serde_json::Value {
    match f {
        Some(f) => {
            json!({"time_s": f.time_s, "node": f.node, "reason": f.reason, "residual": if f.residual.is_finite() { json!(f.residual) } else { json!(null) }})
        }
        None => serde_json::Value::Null,
    }
}

/// The summary of a simulation as JSON.
pub fn summary(info: &RunInfo<'_>, result: &SimResult) -> serde_json::Value {
    let last = result.records.last();
    let ex = extremes(result);
    let mut v = json!({
        "command": info.command,
        "scene": info.scene,
        "status": result.status.as_str(),
        "effects": info.effects,
        "nodes": result.nodes,
        "segments": result.nodes.saturating_sub(1),
        "time_step_s": info.time_step_s,
        "steps": result.steps,
        "newton_iterations": result.newton_iterations,
        "step_cuts": result.step_cuts,
        "rejected_steps": result.rejected_steps,
        "least_step_s": result.least_step_s,
        "largest_step_s": result.largest_step_s,
        "factorizations": result.factorizations,
        "wall_time_s": result.wall_time_s,
        "simulated_time_s": last.map(|r| r.t).unwrap_or(0.0),
        "real_time_factor": last.map(|r| r.t / result.wall_time_s.max(1e-12)).unwrap_or(0.0),
        "final": {
            "time_s": last.map(|r| r.t),
            "tail_depth_m": last.map(|r| r.tail_depth),
            "tow_tension_n": last.map(|r| r.tow_tension),
            "min_tension_n": last.map(|r| r.min_tension),
            "tail_position_m": last.map(|r| r.tail),
        },
        "extremes": ex,
    });
    if result.failure.is_some() {
        v["failure"] = failure_json(&result.failure);
    }
    v["least_tension_n"] = json!(ex.tension_n[0]);
    let mut warnings = Vec::new();
    let scale = crate::model::full::SLACK_TRANSITION_N;
    if ex.tension_n[0] < -scale {
        warnings.push(format!(
            "the tension fell to {:.1} N, beyond the slack law's {scale} N scale: the cable was pushed in compression; a finer grid or time step shows whether that is real",
            ex.tension_n[0]
        ));
    }
    v["compression_beyond_slack_law"] = json!(ex.tension_n[0] < -scale);
    v["warnings"] = json!(warnings);
    v
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json(path: &Path, value: &serde_json::Value) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    serde_json::to_writer_pretty(&mut f, value)?;
    writeln!(f)
}

/// One row of timeseries.csv.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TimeseriesRow {
    /// Time, s.
    pub t_s: f64,
    /// Tow point east, m.
    pub tow_x_m: f64,
    /// Tow point north, m.
    pub tow_y_m: f64,
    /// Tow point depth, m.
    pub tow_depth_m: f64,
    /// Tail east, m.
    pub tail_x_m: f64,
    /// Tail north, m.
    pub tail_y_m: f64,
    /// Tail depth, m.
    pub tail_depth_m: f64,
    /// Tension at the tow point, N.
    pub tow_tension_n: f64,
    /// Least tension, N.
    pub min_tension_n: f64,
    /// Node of the least tension.
    pub min_tension_node: usize,
    /// Greatest tension, N.
    pub max_tension_n: f64,
    /// Largest bending moment, N m.
    pub max_bending_moment_n_m: f64,
    /// Largest curvature, 1/m.
    pub max_curvature_1_m: f64,
    /// Largest twist, rad/m.
    pub max_twist_rad_m: f64,
    /// Newton iterations of the step.
    pub newton_iterations: usize,
    /// Length of the step that ended here, s.
    pub time_step_s: f64,
    /// The tow cable's length out, m (only with a winch).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scope_m: Option<f64>,
}

impl From<&StepRecord> for TimeseriesRow {
    fn from(r: &StepRecord) -> Self {
        Self {
            t_s: r.t,
            tow_x_m: r.tow[0],
            tow_y_m: r.tow[1],
            // + 0.0 writes a tow point at the surface as 0, not -0.
            tow_depth_m: -r.tow[2] + 0.0,
            tail_x_m: r.tail[0],
            tail_y_m: r.tail[1],
            tail_depth_m: r.tail_depth,
            tow_tension_n: r.tow_tension,
            min_tension_n: r.min_tension,
            min_tension_node: r.min_tension_node,
            max_tension_n: r.max_tension,
            max_bending_moment_n_m: r.max_bending_moment,
            max_curvature_1_m: r.max_curvature,
            max_twist_rad_m: r.max_twist,
            newton_iterations: r.newton_iterations,
            time_step_s: r.time_step_s,
            scope_m: r.scope,
        }
    }
}

/// One row of shapes.csv (`t_s` set) or shape.csv (without).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ShapeRow {
    /// Time, s (shapes.csv only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_s: Option<f64>,
    /// Unstretched arc length, m.
    pub s_m: f64,
    /// East, m.
    pub x_m: f64,
    /// North, m.
    pub y_m: f64,
    /// Depth, m.
    pub depth_m: f64,
    /// Tension, N.
    pub tension_n: f64,
}

fn shape_rows(sh: &Shape, with_time: bool) -> impl Iterator<Item = ShapeRow> + '_ {
    (0..sh.s.len()).map(move |j| ShapeRow {
        t_s: with_time.then_some(sh.t),
        s_m: sh.s[j],
        x_m: sh.r[j][0],
        y_m: sh.r[j][1],
        depth_m: -sh.r[j][2] + 0.0,
        tension_n: sh.tension[j],
    })
}

/// Writes the time series of a run held in memory.
pub fn write_timeseries(path: &Path, result: &SimResult) -> std::io::Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    for r in &result.records {
        w.serialize(TimeseriesRow::from(r))?;
    }
    w.flush()
}

/// Writes shapes, one row per node and time (`t_s` first), or a single shape without `t_s`.
pub fn write_shapes(path: &Path, shapes: &[Shape], with_time: bool) -> std::io::Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    for sh in shapes {
        for row in shape_rows(sh, with_time) {
            w.serialize(row)?;
        }
    }
    w.flush()
}

/// The files a towcable run writes into its output directory. A new run removes any of them
/// first, so a directory never mixes two runs' results.
pub const RUN_FILES: &[&str] = &[
    "summary.json",
    "timeseries.csv",
    "shapes.csv",
    "plot.svg",
    "shape.csv",
    "shape.svg",
    "plan.json",
    "verification.json",
    "iterations.csv",
    "plan.svg",
    "check-scene.json",
    "helm.csv",
    "plan.gpx",
    "plan.geojson",
    "accuracy.csv",
    "accuracy.md",
    "accuracy.svg",
    "accuracy.json",
    "reduced.csv",
    "reduced.md",
    "reduced.svg",
    "reduced.json",
    "sweep.csv",
    "sweep.svg",
    "ensemble.csv",
    "ensemble.json",
    "ensemble.svg",
    "flight.csv",
    "replans.csv",
    "fly.svg",
    "flown.gpx",
    "flown.geojson",
    "survey.json",
    "survey.svg",
    "route.rtz",
    "route.gpx",
    "route.geojson",
    "shapes.pvd",
    "check.pvd",
    "array_track.csv",
    "array_track.geojson",
    "report.html",
];

/// The first of `inputs` that a run into `dir` would remove or write over (an input inside
/// `dir` named as a file the run writes), so the run can refuse before it touches anything.
pub fn input_in_the_way(dir: &Path, inputs: &[&Path]) -> Option<std::path::PathBuf> {
    let dir = std::fs::canonicalize(dir).ok()?;
    inputs.iter().find_map(|input| {
        let name = input.file_name()?.to_str()?;
        let parent = std::fs::canonicalize(input).ok()?.parent()?.to_path_buf();
        (RUN_FILES.contains(&name) && parent == dir).then(|| input.to_path_buf())
    })
}

/// Creates the output directory and removes every file of [`RUN_FILES`] in it, and an earlier
/// run's `vtk/` shapes (other files are left alone); returns the names it removed.
pub fn prepare_dir(dir: &Path) -> std::io::Result<Vec<&'static str>> {
    std::fs::create_dir_all(dir)?;
    let mut removed = Vec::new();
    if dir.join("vtk").is_dir() {
        std::fs::remove_dir_all(dir.join("vtk"))?;
        removed.push("vtk/");
    }
    for name in RUN_FILES {
        match std::fs::remove_file(dir.join(name)) {
            Ok(()) => removed.push(*name),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(removed)
}

/// Largest number of points a plot keeps of a streamed run.
const PLOT_POINTS: usize = 4000;

/// Streams a run to disk as it is computed: timeseries.csv a row per step and shapes.csv a
/// block per output time, flushed at each output time, so an interrupted or killed run keeps
/// what it computed and memory does not grow with the run. Keeps a thinned copy of the time
/// series for the plot. An interrupt (`stop`) stops the run at the end of the step.
pub struct StreamWriter {
    timeseries: csv::Writer<std::fs::File>,
    shapes: csv::Writer<std::fs::File>,
    /// Thinned records for the plot (every `stride`-th).
    pub plot_records: Vec<StepRecord>,
    stride: usize,
    seen: usize,
    error: Option<std::io::Error>,
    stop: Option<&'static std::sync::atomic::AtomicBool>,
}

impl StreamWriter {
    /// Opens DIR/timeseries.csv and DIR/shapes.csv for a run of about `steps` steps; `stop`, when
    /// set, asks the run to stop.
    pub fn create(
        dir: &Path,
        steps: usize,
        stop: Option<&'static std::sync::atomic::AtomicBool>,
    ) -> std::io::Result<Self> {
        Ok(Self {
            timeseries: csv::Writer::from_path(dir.join("timeseries.csv"))?,
            shapes: csv::Writer::from_path(dir.join("shapes.csv"))?,
            plot_records: Vec::new(),
            stride: steps.div_ceil(PLOT_POINTS).max(1),
            seen: 0,
            error: None,
            stop,
        })
    }

    /// Flushes both files; the first write error of the run, if any.
    pub fn finish(&mut self) -> std::io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.timeseries.flush()?;
        self.shapes.flush()
    }

    fn keep(&mut self, r: std::io::Result<()>) {
        if let (Err(e), None) = (r, &self.error) {
            self.error = Some(e);
        }
    }
}

impl crate::sim::Observer for StreamWriter {
    fn on_step(&mut self, record: &StepRecord, _: &crate::sim::StateView<'_>) {
        let r = self.timeseries.serialize(TimeseriesRow::from(record)).map_err(std::io::Error::from);
        self.keep(r);
        if self.seen.is_multiple_of(self.stride) {
            self.plot_records.push(*record);
        }
        self.seen += 1;
    }

    fn on_shape(&mut self, shape: &Shape) {
        for row in shape_rows(shape, true) {
            let r = self.shapes.serialize(row).map_err(std::io::Error::from);
            self.keep(r);
        }
        let r = self.shapes.flush();
        self.keep(r);
        let r = self.timeseries.flush();
        self.keep(r);
    }

    fn should_stop(&self) -> bool {
        self.stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
    }
}

/// Writes the SCP iterations.
pub fn write_iterations(path: &Path, rounds: &[Vec<crate::plan::IterRecord>]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        w,
        "round,iteration,phase,time_s,cost,violation,predicted,actual,trust_weight,step,subproblem,variables,solve_time_s,accepted,qp_solves,interior_point_iterations"
    )?;
    for (k, round) in rounds.iter().enumerate() {
        for r in round {
            writeln!(
                w,
                "{},{},{},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{},{:.6},{},{},{}",
                k + 1,
                r.iteration,
                r.phase,
                r.time_s,
                r.cost,
                r.violation,
                r.predicted,
                r.actual,
                r.trust_weight,
                r.step,
                r.subproblem.replace(',', ";"),
                r.variables,
                r.solve_time_s,
                r.accepted,
                r.qp_solves,
                r.interior_point_iterations
            )?;
        }
    }
    w.flush()
}

/// plan.json: the plan's status (a plain string, the detail in its own fields), time,
/// smoothness, schedule and prediction.
pub fn plan_json(
    outcome: &crate::plan::Outcome,
    setup: &crate::plan::PlanSetup,
    wall_time_s: f64,
) -> serde_json::Value {
    let p = &outcome.plan;
    serde_json::json!({
        "status": p.status.as_str(),
        "infeasible_constraint": p.infeasible.as_ref().map(|i| i.constraint),
        "infeasible_by": p.infeasible.as_ref().map(|i| i.by),
        "feasible": p.feasible(&setup.problem.scp),
        "verified": outcome.verified(setup),
        "violation": p.violation,
        "time_s": p.duration(),
        "wall_time_s": wall_time_s,
        "rounds": outcome.rounds.len(),
        "iterations": outcome.rounds.iter().map(|r| r.len()).sum::<usize>(),
        "qp_solves": outcome.rounds.iter().flatten().map(|r| r.qp_solves).sum::<usize>(),
        "interior_point_iterations": outcome.rounds.iter().flatten().map(|r| r.interior_point_iterations).sum::<usize>(),
        "start_settle_lengths": outcome.settle_lengths,
        "smoothness": p.smoothness,
        "turn_accel_weight_s": setup.problem.turn_accel_weight,
        "smoothing_budget": setup.problem.smoothing_budget,
        "speed_variation_weight": setup.problem.speed_variation_weight,
        "least_time_s": p.least_time_s,
        "smoothing_price": p.least_time_s.map(|t| p.duration() / t - 1.0),
        "t_s": p.t,
        "vessel": p.vessel.iter().zip(&p.turn_rate).enumerate().map(|(k, (v, r))| {
            let mut knot = serde_json::json!({"x_m": v[0], "y_m": v[1], "heading_deg": v[2], "speed_m_s": v[3], "turn_rate_deg_s": r});
            if let Some(s) = p.scope.get(k) {
                knot["scope_m"] = s[0].into();
                knot["winch_m_s"] = s[1].into();
            }
            knot
        }).collect::<Vec<_>>(),
        "controls": p.controls.iter().map(|c| {
            let mut step = serde_json::json!({"turn_accel_deg_s2": c[0], "accel_m_s2": c[1]});
            if !p.scope.is_empty() {
                step["winch_accel_m_s2"] = c[2].into();
            }
            step
        }).collect::<Vec<_>>(),
        "predicted": {"depth_deepest_m": p.depth_range.iter().map(|d| d.deepest).collect::<Vec<_>>(), "depth_shallowest_m": p.depth_range.iter().map(|d| d.shallowest).collect::<Vec<_>>(), "tow_tension_n": p.tow_tension, "least_tension_n": p.min_tension},
        "planned_bands": outcome.planned_bands,
        "planned_goal": outcome.planned_goal,
        "lines": p.lines,
        "model": outcome.model,
        "corners": outcome.corners,
        "scenarios": p.scenarios.iter().map(|s| serde_json::json!({"name": s.name, "band_violation": s.band_violation, "depth_deepest_m": s.depth_range.iter().map(|d| d.deepest).collect::<Vec<_>>(), "depth_shallowest_m": s.depth_range.iter().map(|d| d.shallowest).collect::<Vec<_>>(), "tow_tension_n": s.tow_tension, "least_tension_n": s.min_tension})).collect::<Vec<_>>(),
        "slack_refused": p.slack,
    })
}
