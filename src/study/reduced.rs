//! `towcable study reduced`: is the tension-and-drag model good enough for this scene?
//!
//! On the scene's own grid and time step, the reduced model, the complete model and the
//! reduced model with each effect added alone are run (in parallel) and compared node by node
//! and step by step: depth, tension (as a percentage of the comparison run's largest tension)
//! and position. Each comparison reports its largest difference with the node and the time
//! where it occurs. An effect *matters* when adding it alone moves the depth by more than the
//! depth tolerance or the tension by more than the tension tolerance; the reduced model is
//! *good enough* when it stays within both tolerances of the complete model.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{build, joined, run, EffectSet, NodeHistory};
use crate::model::Effect;
use crate::scene::{Overrides, Scene, SceneError, Setup};
use crate::sim::SimResult;

/// Tolerances: 1 m of depth and 2 % of tension by default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Depth, m.
    pub depth_m: f64,
    /// Tension, percent of the largest tension of the run compared against.
    pub tension_pct: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Self { depth_m: 1.0, tension_pct: 2.0 }
    }
}

impl Tolerance {
    /// Both tolerances positive and finite.
    pub fn validate(&self) -> Result<(), SceneError> {
        for (path, v) in [("tolerance.depth_m", self.depth_m), ("tolerance.tension_pct", self.tension_pct)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SceneError::Invalid { path: path.into(), reason: format!("must be positive (got {v})") });
            }
        }
        Ok(())
    }
}

/// The largest difference of one quantity, and where and when it occurs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Largest {
    /// The difference (m, or % of tension).
    pub value: f64,
    /// Node (0 = tow point).
    pub node: usize,
    /// Time, s.
    pub time_s: f64,
}

/// One comparison: a run against the run it is measured from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// What is compared, e.g. `reduced vs all` or `+bending vs reduced`.
    pub label: String,
    /// The effects of the run.
    pub effects: Vec<Effect>,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// `completed`, or where and why it failed.
    pub status: String,
    /// Largest depth difference, m.
    pub depth: Largest,
    /// Largest tension difference, % of the base run's largest tension.
    pub tension: Largest,
    /// Largest distance between node positions, m.
    pub shape: Largest,
    /// Beyond a tolerance.
    pub exceeds: bool,
}

/// The study's result.
#[derive(Clone, Debug, Serialize)]
pub struct ReducedReport {
    /// Scene name.
    pub scene: String,
    /// Segments and time step of every run.
    pub segments: usize,
    /// Time step, s.
    pub time_step_s: f64,
    /// Tolerances.
    pub tolerance: Tolerance,
    /// Wall time of the reduced run, s.
    pub reduced_wall_time_s: f64,
    /// The reduced model against the complete one.
    pub reduced_vs_full: Comparison,
    /// Each effect added alone, against the reduced model.
    pub effects: Vec<Comparison>,
    /// The reduced model stays within the tolerances of the complete one.
    pub reduced_good_enough: bool,
    /// The effects that matter at the tolerances.
    pub effects_that_matter: Vec<String>,
}

/// A run's history and result.
pub struct Recorded {
    /// Every node, every step.
    pub history: NodeHistory,
    /// The run.
    pub result: SimResult,
}

/// Runs a built scene, recording every node.
pub fn record(setup: &Setup) -> Recorded {
    let mut history = NodeHistory::default();
    let result = run(setup, Some(&mut history));
    Recorded { history, result }
}

/// Compares `a` against `base` over their common steps.
pub fn compare(label: &str, a: &Recorded, base: &Recorded, tol: Tolerance, effects: &[Effect]) -> Comparison {
    let (ha, hb) = (&a.history, &base.history);
    let steps = ha.t.len().min(hb.t.len());
    let peak = hb.tension.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
    let zero = Largest { value: 0.0, node: 0, time_s: 0.0 };
    let (mut depth, mut tension, mut shape) = (zero, zero, zero);
    for k in 0..steps {
        let nodes = ha.depth[k].len().min(hb.depth[k].len());
        for j in 0..nodes {
            let t = hb.t[k];
            let dd = (ha.depth[k][j] - hb.depth[k][j]).abs();
            if dd > depth.value {
                depth = Largest { value: dd, node: j, time_s: t };
            }
            let dt = 100.0 * (ha.tension[k][j] - hb.tension[k][j]).abs() / peak;
            if dt > tension.value {
                tension = Largest { value: dt, node: j, time_s: t };
            }
            let (p, q) = (ha.position[k][j], hb.position[k][j]);
            let ds = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            if ds > shape.value {
                shape = Largest { value: ds, node: j, time_s: t };
            }
        }
    }
    Comparison {
        label: label.into(),
        effects: effects.to_vec(),
        wall_time_s: a.result.wall_time_s,
        status: match &a.result.failure {
            None => "completed".into(),
            Some(f) => format!("failed {f}"),
        },
        depth,
        tension,
        shape,
        exceeds: depth.value > tol.depth_m || tension.value > tol.tension_pct,
    }
}

/// Runs the study on the scene's own grid.
pub fn run_reduced(scene: &Scene, tol: Tolerance) -> Result<ReducedReport, SceneError> {
    tol.validate()?;
    let mut sets = vec![EffectSet::reduced(), EffectSet::all()];
    sets.extend(Effect::OPTIONAL.iter().map(|&e| EffectSet::with_one(e)));
    let setups = sets.iter().map(|s| build(scene, &s.effects, Overrides::default())).collect::<Result<Vec<_>, _>>()?;
    let runs: Vec<Recorded> = setups.par_iter().map(record).collect();
    let reduced = &runs[0];
    let full = &runs[1];
    let reduced_vs_full = compare("reduced vs all", reduced, full, tol, &[]);
    let effects: Vec<Comparison> = sets[2..]
        .iter()
        .zip(&runs[2..])
        .map(|(s, r)| compare(&format!("{} vs reduced", s.name), r, reduced, tol, &s.effects))
        .collect();
    let effects_that_matter =
        effects.iter().filter(|c| c.exceeds).map(|c| c.label.replace(" vs reduced", "")).collect();
    let setup = scene.build()?;
    Ok(ReducedReport {
        scene: scene.name.clone().unwrap_or_else(|| "scene".into()),
        segments: setup.segments,
        time_step_s: setup.settings.time_step,
        tolerance: tol,
        reduced_wall_time_s: reduced.result.wall_time_s,
        reduced_good_enough: !reduced_vs_full.exceeds && reduced.result.failure.is_none(),
        reduced_vs_full,
        effects,
        effects_that_matter,
    })
}

fn row(c: &Comparison) -> String {
    format!(
        "| {} | {:.3} | {:.3} m at node {}, {:.1} s | {:.2} % at node {}, {:.1} s | {:.3} m at node {}, {:.1} s | {} | {} |\n",
        c.label,
        c.wall_time_s,
        c.depth.value,
        c.depth.node,
        c.depth.time_s,
        c.tension.value,
        c.tension.node,
        c.tension.time_s,
        c.shape.value,
        c.shape.node,
        c.shape.time_s,
        if c.exceeds { "yes" } else { "no" },
        c.status
    )
}

impl ReducedReport {
    /// The comparisons as CSV.
    pub fn csv(&self) -> String {
        let mut out = String::from("comparison,effects,wall_time_s,status,depth_m,depth_node,depth_time_s,tension_pct,tension_node,tension_time_s,shape_m,shape_node,shape_time_s,exceeds\n");
        for c in std::iter::once(&self.reduced_vs_full).chain(&self.effects) {
            out.push_str(&format!(
                "{},{},{:.4},\"{}\",{:.6e},{},{},{:.6e},{},{},{:.6e},{},{},{}\n",
                c.label,
                joined(&c.effects),
                c.wall_time_s,
                c.status.replace('"', "'"),
                c.depth.value,
                c.depth.node,
                c.depth.time_s,
                c.tension.value,
                c.tension.node,
                c.tension.time_s,
                c.shape.value,
                c.shape.node,
                c.shape.time_s,
                c.exceeds
            ));
        }
        out
    }

    /// The report for a person.
    pub fn markdown(&self) -> String {
        let t = &self.tolerance;
        let mut out = format!(
            "# Is the reduced model good enough? {}\n\n{} segments, time step {} s; tolerance {} m of depth, {} % of tension. \
             The reduced run took {:.3} s.\n\n**The reduced model is {}good enough for this scene** \
             (largest depth difference from the complete model {:.3} m, tension {:.2} %).\n\n",
            self.scene,
            self.segments,
            self.time_step_s,
            t.depth_m,
            t.tension_pct,
            self.reduced_wall_time_s,
            if self.reduced_good_enough { "" } else { "not " },
            self.reduced_vs_full.depth.value,
            self.reduced_vs_full.tension.value
        );
        out.push_str(&if self.effects_that_matter.is_empty() {
            "No effect alone moves the result beyond the tolerance.\n\n".to_string()
        } else {
            format!("Effects that matter alone: {}.\n\n", self.effects_that_matter.join(", "))
        });
        out.push_str("| comparison | wall (s) | largest depth difference | largest tension difference | largest shape difference | beyond tolerance | run |\n|---|---|---|---|---|---|---|\n");
        out.push_str(&row(&self.reduced_vs_full));
        for c in &self.effects {
            out.push_str(&row(c));
        }
        out
    }

    /// Bars of the largest depth and tension differences, one per comparison, with the
    /// tolerances drawn.
    pub fn svg(&self) -> String {
        use crate::output::plot::{svg, Band, Panel, Series};
        let all: Vec<&Comparison> = std::iter::once(&self.reduced_vs_full).chain(&self.effects).collect();
        let bars = |pick: &dyn Fn(&Comparison) -> f64| -> Vec<Series> {
            all.iter()
                .enumerate()
                .map(|(i, c)| Series {
                    label: format!("{}: {}", i, c.label),
                    points: vec![(i as f64, 0.0), (i as f64, pick(c))],
                    color: if c.exceeds { "#d62728" } else { "#1f77b4" },
                    dashed: false,
                })
                .collect()
        };
        svg(
            &[
                Panel {
                    title: "Largest depth difference".into(),
                    x_label: "comparison".into(),
                    y_label: "m".into(),
                    series: bars(&|c| c.depth.value),
                    bands: vec![Band { value: self.tolerance.depth_m, label: "tolerance".into(), color: "#444" }],
                    ..Default::default()
                },
                Panel {
                    title: "Largest tension difference".into(),
                    x_label: "comparison".into(),
                    y_label: "% of largest tension".into(),
                    series: bars(&|c| c.tension.value),
                    bands: vec![Band { value: self.tolerance.tension_pct, label: "tolerance".into(), color: "#444" }],
                    ..Default::default()
                },
            ],
            2,
        )
    }
}
