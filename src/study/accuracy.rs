//! `towcable study accuracy`: every run of a grid of resolutions and effect sets against a
//! reference (the finest grid with every effect), with its wall time.
//!
//! Errors are taken against the reference interpolated in time (linear, between its steps)
//! for the tail depth and the tow tension (largest and RMS over the run), and in the cable's
//! shape at the end: the largest distance between a run's nodes and the reference's shape at
//! the same unstretched arc length.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{build, interpolate, run, EffectSet};
use crate::scene::{AdaptiveSpec, Overrides, Scene, SceneError, Setup, Stepping};
use crate::sim::{SimResult, Status};

/// The study's grid. Defaults: half, once and twice the scene's segments; twice, once and half
/// its time step; [`EffectSet::defaults`]; the reference is the finest segments and time step
/// of the grid with every effect (so it is a row of the table, with zero error).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracySettings {
    /// Segment counts.
    #[serde(default)]
    pub segments: Vec<usize>,
    /// Time steps, s.
    #[serde(default)]
    pub time_steps_s: Vec<f64>,
    /// Effect sets: `reduced`, `all`, or effects joined by `+`.
    #[serde(default)]
    pub effect_sets: Vec<String>,
    /// The reference's segments (default the largest of `segments`).
    #[serde(default)]
    pub reference_segments: Option<usize>,
    /// The reference's time step, s (default the smallest of `time_steps_s`).
    #[serde(default)]
    pub reference_time_step_s: Option<f64>,
    /// The reference's effect set (default `all`).
    #[serde(default)]
    pub reference_effects: Option<String>,
    /// Position tolerances of adaptive runs, m, each run for every effect set on the scene's
    /// own segments (or the study's finest, when `segments` leaves the scene's out) from its
    /// `time_step_s` (default 0.1 and 0.01; `[0]` for none).
    #[serde(default)]
    pub position_tols_m: Vec<f64>,
}

impl AccuracySettings {
    /// Fills the empty fields with the defaults for `scene`.
    pub fn with_defaults(mut self, scene: &Scene) -> Self {
        let n = scene.discretisation.segments.unwrap_or(100).max(2);
        let dt = scene.discretisation.time_step_s;
        if self.segments.is_empty() {
            self.segments = vec![(n / 2).max(2), n, 2 * n];
        }
        if self.time_steps_s.is_empty() {
            self.time_steps_s = vec![2.0 * dt, dt, 0.5 * dt];
        }
        if self.effect_sets.is_empty() {
            self.effect_sets = EffectSet::defaults().into_iter().map(|s| s.name).collect();
        }
        if self.position_tols_m.is_empty() {
            self.position_tols_m = vec![0.1, 0.01];
        }
        // `[0]` asks for no adaptive rows.
        if self.position_tols_m == [0.0] {
            self.position_tols_m.clear();
        }
        self
    }

    /// Checks every value; names the field and the reason.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |path: &str, reason: String| Err(SceneError::Invalid { path: path.into(), reason });
        if self.segments.is_empty() || self.time_steps_s.is_empty() || self.effect_sets.is_empty() {
            return bad("segments", "segments, time_steps_s and effect_sets each need at least one entry".into());
        }
        if let Some(n) = self.segments.iter().find(|&&n| n < 2) {
            return bad("segments", format!("needs at least 2 segments (got {n})"));
        }
        if let Some(dt) = self.time_steps_s.iter().find(|dt| !(dt.is_finite() && **dt > 0.0)) {
            return bad("time_steps_s", format!("time steps must be positive (got {dt})"));
        }
        if let Some(t) = self.position_tols_m.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return bad("position_tols_m", format!("tolerances must be positive (got {t})"));
        }
        for s in self.effect_sets.iter().chain(&self.reference_effects) {
            EffectSet::parse(s)?;
        }
        Ok(())
    }

    fn sets(&self) -> Vec<EffectSet> {
        self.effect_sets.iter().map(|s| EffectSet::parse(s).expect("validated")).collect()
    }

    /// The reference run: segments, time step and effect set.
    pub fn reference(&self) -> (usize, f64, EffectSet) {
        let n = self.reference_segments.unwrap_or_else(|| self.segments.iter().copied().max().unwrap_or(100));
        let dt = self
            .reference_time_step_s
            .unwrap_or_else(|| self.time_steps_s.iter().copied().fold(f64::INFINITY, f64::min));
        let e = self
            .reference_effects
            .as_deref()
            .map(|s| EffectSet::parse(s).expect("validated"))
            .unwrap_or_else(EffectSet::all);
        (n, dt, e)
    }
}

/// One run of the study.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AccuracyRow {
    /// Effect set.
    pub effects: String,
    /// Segments.
    pub segments: usize,
    /// Time step, s (with adaptive steps, the first).
    pub time_step_s: f64,
    /// Position tolerance of an adaptive run, m (`None`: fixed steps).
    pub position_tol_m: Option<f64>,
    /// Steps taken (accepted).
    pub steps: usize,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// `completed`, or where and why it failed.
    pub status: String,
    /// Largest tail-depth error, m.
    pub tail_depth_max_m: f64,
    /// RMS tail-depth error, m.
    pub tail_depth_rms_m: f64,
    /// Largest tow-tension error, N.
    pub tow_tension_max_n: f64,
    /// RMS tow-tension error, N.
    pub tow_tension_rms_n: f64,
    /// Largest tow-tension error as a percentage of the reference's largest tow tension.
    pub tow_tension_max_pct: f64,
    /// Largest distance from the reference's final shape, m.
    pub shape_end_m: f64,
    /// This run is the reference.
    pub reference: bool,
    /// On the Pareto front of wall time against tail-depth error.
    pub pareto: bool,
}

impl AccuracyRow {
    /// The row's grid and steps, as the summaries name it: `100x0.5 s` or `100, adaptive to 0.01 m`.
    pub fn grid_label(&self) -> String {
        match self.adaptive_label() {
            Some(a) => format!("{}, {a}", self.segments),
            None => format!("{}x{} s", self.segments, short(self.time_step_s)),
        }
    }

    /// How an adaptive row stepped, `adaptive to 0.01 m`; `None` for fixed steps.
    pub fn adaptive_label(&self) -> Option<String> {
        self.position_tol_m.map(|t| format!("adaptive to {} m", short(t)))
    }
}

/// The study's result.
#[derive(Clone, Debug, Serialize)]
pub struct AccuracyReport {
    /// Scene name.
    pub scene: String,
    /// The reference: segments, time step, effect set.
    pub reference: (usize, f64, String),
    /// The settings used.
    pub settings: AccuracySettings,
    /// Every run.
    pub rows: Vec<AccuracyRow>,
}

/// What a run keeps for the comparison.
struct Outcome {
    result: SimResult,
    s: Vec<f64>,
}

/// The grid of the adaptive rows: the scene's own, or the study's finest when the study's
/// segments leave the scene's out (a `--segments 25,50` study stays on its grids).
fn adaptive_segments(scene: &Scene, segments: &[usize]) -> usize {
    let own = scene.discretisation.segments.unwrap_or(100).max(2);
    if segments.is_empty() || segments.contains(&own) {
        own
    } else {
        segments.iter().copied().max().unwrap_or(own)
    }
}

/// One configuration of the study: effect set, segments, time step, adaptive tolerance.
type Config = (EffectSet, usize, f64, Option<f64>);

/// The run of a configuration: fixed steps, or adaptive ones to a position tolerance.
fn config_setup(scene: &Scene, (set, n, dt, tol): &Config) -> Result<Setup, SceneError> {
    let stepping = match tol {
        Some(t) => Stepping::Adaptive(AdaptiveSpec::positions(*t)),
        None => Stepping::Fixed,
    };
    build(scene, &set.effects, Overrides { segments: Some(*n), time_step_s: Some(*dt), stepping, ..Default::default() })
}

fn simulate(setup: &Setup) -> Outcome {
    let result = run(setup, None);
    let s = result.shapes.last().map(|sh| sh.s.clone()).unwrap_or_default();
    Outcome { result, s }
}

/// Errors of a run against the reference.
fn errors(run: &Outcome, reference: &Outcome) -> [f64; 6] {
    let (r, rr) = (&run.result, &reference.result);
    let rt: Vec<f64> = r.records.iter().map(|x| x.t).collect();
    let depth: Vec<f64> = r.records.iter().map(|x| x.tail_depth).collect();
    let tow: Vec<f64> = r.records.iter().map(|x| x.tow_tension).collect();
    let end = rt.last().copied().unwrap_or(0.0);
    let (mut dmax, mut dsq, mut tmax, mut tsq, mut n) = (0.0f64, 0.0, 0.0f64, 0.0, 0usize);
    // Over the reference's steps within the run's span: a failed run is measured while it ran.
    for rec in rr.records.iter().filter(|x| x.t <= end + 1e-9) {
        let dd = interpolate(&rt, &depth, rec.t) - rec.tail_depth;
        let dtn = interpolate(&rt, &tow, rec.t) - rec.tow_tension;
        dmax = dmax.max(dd.abs());
        tmax = tmax.max(dtn.abs());
        dsq += dd * dd;
        tsq += dtn * dtn;
        n += 1;
    }
    let n = n.max(1) as f64;
    let peak = rr.records.iter().map(|x| x.tow_tension.abs()).fold(0.0, f64::max).max(1e-12);
    let shape = match (r.shapes.last(), rr.shapes.last()) {
        (Some(a), Some(b)) if r.status == Status::Completed => {
            let components: Vec<Vec<f64>> = (0..3).map(|c| b.r.iter().map(|x| x[c]).collect()).collect();
            let mut worst = 0.0f64;
            for (j, p) in a.r.iter().enumerate() {
                let at = run.s[j];
                let q: Vec<f64> = components.iter().map(|v| interpolate(&reference.s, v, at)).collect();
                worst = worst.max(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
            }
            worst
        }
        _ => f64::NAN,
    };
    [dmax, (dsq / n).sqrt(), tmax, (tsq / n).sqrt(), 100.0 * tmax / peak, shape]
}

/// A time step for a table: four significant digits at most.
pub fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i64).clamp(0, 9) as usize;
    let t = format!("{x:.digits$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// Marks the rows on the Pareto front of (wall time, largest tail-depth error): no other
/// completed run is at least as fast and at least as accurate, and better in one.
fn mark_pareto(rows: &mut [AccuracyRow]) {
    let ok: Vec<bool> = rows.iter().map(|r| r.status == "completed" && r.tail_depth_max_m.is_finite()).collect();
    for i in 0..rows.len() {
        if !ok[i] {
            continue;
        }
        let (ti, ei) = (rows[i].wall_time_s, rows[i].tail_depth_max_m);
        let dominated = (0..rows.len()).any(|j| {
            j != i && ok[j] && {
                let (tj, ej) = (rows[j].wall_time_s, rows[j].tail_depth_max_m);
                tj <= ti && ej <= ei && (tj < ti || ej < ei)
            }
        });
        rows[i].pareto = !dominated;
    }
}

/// Every run of the study: each effect set on each grid and time step, then adaptive to each
/// position tolerance; the reference last unless it is one of them (its index then).
fn study_configs(scene: &Scene, settings: &AccuracySettings) -> (Vec<Config>, Option<usize>) {
    let (rn, rdt, rset) = settings.reference();
    let mut configs: Vec<Config> = Vec::new();
    for set in settings.sets() {
        for &n in &settings.segments {
            for &dt in &settings.time_steps_s {
                configs.push((set.clone(), n, dt, None));
            }
        }
        let own = adaptive_segments(scene, &settings.segments);
        for &tol in &settings.position_tols_m {
            configs.push((set.clone(), own, scene.discretisation.time_step_s, Some(tol)));
        }
    }
    let ref_index =
        configs.iter().position(|(s, n, dt, tol)| s.effects == rset.effects && *n == rn && *dt == rdt && tol.is_none());
    if ref_index.is_none() {
        configs.push((rset, rn, rdt, None));
    }
    (configs, ref_index)
}

/// Runs the study: every (effect set, segments, time step), in parallel; `progress` hears of
/// every finished run (done, total, the row's label).
pub fn run_accuracy(
    scene: &Scene,
    settings: &AccuracySettings,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<AccuracyReport, SceneError> {
    settings.validate()?;
    let (rn, rdt, rset) = settings.reference();
    let (configs, ref_index) = study_configs(scene, settings);
    // Every configuration is built before anything runs.
    let setups = configs
        .iter()
        .map(|c| {
            config_setup(scene, c).map_err(|e| match e {
                SceneError::Invalid { path, reason } => {
                    SceneError::Invalid { path: format!("{} ({path})", c.0.name), reason }
                }
                other => other,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let done = AtomicUsize::new(0);
    let total = configs.len();
    let outcomes: Vec<Outcome> = configs
        .par_iter()
        .zip(&setups)
        .map(|(c, setup)| {
            let o = simulate(setup);
            let k = done.fetch_add(1, Ordering::SeqCst) + 1;
            let (set, n, dt, tol) = c;
            let steps = match tol {
                Some(t) => format!("adaptive to {t} m"),
                None => format!("dt {dt} s"),
            };
            progress(k, total, &format!("{} {n} segments {steps}", set.name));
            o
        })
        .collect();
    let ri = ref_index.unwrap_or(configs.len() - 1);
    let reference = &outcomes[ri];
    let mut rows: Vec<AccuracyRow> = configs
        .iter()
        .zip(&outcomes)
        .enumerate()
        .filter(|(i, _)| ref_index.is_some() || *i != ri)
        .map(|(i, ((set, n, dt, tol), o))| {
            let e = errors(o, reference);
            AccuracyRow {
                effects: set.name.clone(),
                segments: *n,
                time_step_s: *dt,
                position_tol_m: *tol,
                steps: o.result.steps,
                wall_time_s: o.result.wall_time_s,
                status: match &o.result.failure {
                    None => "completed".into(),
                    Some(f) => format!("failed {f}"),
                },
                tail_depth_max_m: e[0],
                tail_depth_rms_m: e[1],
                tow_tension_max_n: e[2],
                tow_tension_rms_n: e[3],
                tow_tension_max_pct: e[4],
                shape_end_m: e[5],
                reference: i == ri,
                pareto: false,
            }
        })
        .collect();
    if ref_index.is_none() {
        // The reference is outside the grid: list it too, first.
        let o = reference;
        rows.insert(
            0,
            AccuracyRow {
                effects: rset.name.clone(),
                segments: rn,
                time_step_s: rdt,
                position_tol_m: None,
                steps: o.result.steps,
                wall_time_s: o.result.wall_time_s,
                status: "completed (reference)".into(),
                tail_depth_max_m: 0.0,
                tail_depth_rms_m: 0.0,
                tow_tension_max_n: 0.0,
                tow_tension_rms_n: 0.0,
                tow_tension_max_pct: 0.0,
                shape_end_m: 0.0,
                reference: true,
                pareto: false,
            },
        );
    }
    if reference.result.status != Status::Completed {
        return Err(SceneError::Invalid {
            path: "reference".into(),
            reason: format!(
                "the reference run ({} segments, dt {rdt} s, {}) did not complete: {}",
                rn,
                rset.name,
                reference.result.failure.as_ref().map(|f| f.to_string()).unwrap_or_default()
            ),
        });
    }
    mark_pareto(&mut rows);
    Ok(AccuracyReport {
        scene: scene.name.clone().unwrap_or_else(|| "scene".into()),
        reference: (rn, rdt, rset.name),
        settings: settings.clone(),
        rows,
    })
}

impl AccuracyReport {
    /// The table as CSV.
    pub fn csv(&self) -> String {
        let mut out = String::from("effects,segments,time_step_s,wall_time_s,status,tail_depth_max_m,tail_depth_rms_m,tow_tension_max_n,tow_tension_rms_n,tow_tension_max_pct,shape_end_m,reference,pareto,position_tol_m,steps\n");
        for r in &self.rows {
            out.push_str(&format!(
                "{},{},{},{:.4},\"{}\",{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{},{}\n",
                r.effects,
                r.segments,
                r.time_step_s,
                r.wall_time_s,
                r.status.replace('"', "'"),
                r.tail_depth_max_m,
                r.tail_depth_rms_m,
                r.tow_tension_max_n,
                r.tow_tension_rms_n,
                r.tow_tension_max_pct,
                r.shape_end_m,
                r.reference,
                r.pareto,
                r.position_tol_m.map(|t| t.to_string()).unwrap_or_default(),
                r.steps
            ));
        }
        out
    }

    /// The table for a person (Markdown), fastest first within each effect set.
    pub fn markdown(&self) -> String {
        let (rn, rdt, re) = &self.reference;
        let mut out = format!(
            "# Accuracy study: {}\n\nReference: {re}, {rn} segments, time step {} s. Errors against it over the run \
             (tail depth, tow tension) and at the end (shape: largest distance at equal arc length). \
             Wall times are single-threaded runs, {} at a time on this machine's {} threads. \
             `*` marks the Pareto front of wall time against the largest tail-depth error.\n\n",
            self.scene,
            short(*rdt),
            rayon::current_num_threads(),
            rayon::current_num_threads(),
        );
        out.push_str("| effects | segments | dt (s) | steps | wall (s) | tail depth max (m) | tail depth RMS (m) | tow tension max (N) | max (%) | tow tension RMS (N) | shape at end (m) | front |\n");
        out.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for r in &self.rows {
            let front = if r.reference {
                "reference"
            } else if r.pareto {
                "*"
            } else {
                ""
            };
            let dt = r.adaptive_label().unwrap_or_else(|| short(r.time_step_s));
            if r.status.starts_with("completed") {
                out.push_str(&format!(
                    "| {} | {} | {dt} | {} | {:.3} | {:.3} | {:.3} | {:.1} | {:.2} | {:.1} | {:.3} | {front} |\n",
                    r.effects,
                    r.segments,
                    r.steps,
                    r.wall_time_s,
                    r.tail_depth_max_m,
                    r.tail_depth_rms_m,
                    r.tow_tension_max_n,
                    r.tow_tension_max_pct,
                    r.tow_tension_rms_n,
                    r.shape_end_m
                ));
            } else {
                out.push_str(&format!(
                    "| {} | {} | {dt} | {} | {:.3} | {} | | | | | | |\n",
                    r.effects, r.segments, r.steps, r.wall_time_s, r.status
                ));
            }
        }
        out
    }

    /// Error against wall time, log-log, one colour per effect set, the front as a line.
    pub fn svg(&self) -> String {
        use crate::output::plot::{svg, Panel, Series};
        const COLOURS: [&str; 8] =
            ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
        let names: Vec<&str> = {
            let mut v: Vec<&str> = Vec::new();
            for r in &self.rows {
                if !v.contains(&r.effects.as_str()) {
                    v.push(&r.effects);
                }
            }
            v
        };
        let panel = |title: &str, y_label: &str, pick: &dyn Fn(&AccuracyRow) -> f64| {
            let markers = names
                .iter()
                .enumerate()
                .map(|(i, name)| Series {
                    label: name.to_string(),
                    points: self
                        .rows
                        .iter()
                        .filter(|r| r.effects == *name && !r.reference && r.status == "completed")
                        .map(|r| (r.wall_time_s, pick(r)))
                        .collect(),
                    color: COLOURS[i % COLOURS.len()],
                    dashed: false,
                })
                .chain(std::iter::once(Series {
                    label: "adaptive steps (any set)".into(),
                    points: self
                        .rows
                        .iter()
                        .filter(|r| r.position_tol_m.is_some() && r.status == "completed")
                        .map(|r| (r.wall_time_s, pick(r)))
                        .collect(),
                    color: "#000",
                    dashed: false,
                }))
                .collect();
            let mut front: Vec<(f64, f64)> =
                self.rows.iter().filter(|r| r.pareto && !r.reference).map(|r| (r.wall_time_s, pick(r))).collect();
            front.sort_by(|a, b| a.0.total_cmp(&b.0));
            Panel {
                title: title.into(),
                x_label: "wall time (s)".into(),
                y_label: y_label.into(),
                series: vec![Series {
                    label: "Pareto front (tail depth)".into(),
                    points: front,
                    color: "#444",
                    dashed: true,
                }],
                markers,
                log_x: true,
                log_y: true,
                ..Default::default()
            }
        };
        svg(
            &[
                panel("Tail depth error against wall time", "largest tail-depth error (m)", &|r| r.tail_depth_max_m),
                panel("Tow tension error against wall time", "largest tow-tension error (%)", &|r| {
                    r.tow_tension_max_pct
                }),
            ],
            2,
        )
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn short_time_steps() {
        assert_eq!(super::short(8.165227760087708), "8.165");
        assert_eq!(super::short(0.25), "0.25");
        assert_eq!(super::short(2.0), "2");
        assert_eq!(super::short(16.330455520175416), "16.33");
    }
}
