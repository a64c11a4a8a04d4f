//! Results on disk: `summary.json`, `timeseries.csv`, `shapes.csv` (simulate) and `shape.csv`
//! (steady). Depth is positive down in every file; positions are x east, y north.

pub mod plot;

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use serde_json::json;

use crate::sim::{Failure, Shape, SimResult, Status};

/// Extremes of a run's time series.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Extremes {
    /// `[min, max]` tail depth, m.
    pub tail_depth_m: [f64; 2],
    /// `[min, max]` tow-point tension, N.
    pub tow_tension_n: [f64; 2],
    /// `[min, max]` tension anywhere on the cable, N.
    pub tension_n: [f64; 2],
    /// Largest bending moment anywhere, any time, N m.
    pub max_bending_moment_n_m: f64,
    /// Largest curvature, 1/m.
    pub max_curvature_1_m: f64,
    /// Largest twist, rad/m.
    pub max_twist_rad_m: f64,
}

/// The extremes over a run's records.
pub fn extremes(result: &SimResult) -> Extremes {
    let mut e = Extremes {
        tail_depth_m: [f64::INFINITY, f64::NEG_INFINITY],
        tow_tension_n: [f64::INFINITY, f64::NEG_INFINITY],
        tension_n: [f64::INFINITY, f64::NEG_INFINITY],
        max_bending_moment_n_m: 0.0,
        max_curvature_1_m: 0.0,
        max_twist_rad_m: 0.0,
    };
    for r in &result.records {
        e.tail_depth_m = [e.tail_depth_m[0].min(r.tail_depth), e.tail_depth_m[1].max(r.tail_depth)];
        e.tow_tension_n = [e.tow_tension_n[0].min(r.tow_tension), e.tow_tension_n[1].max(r.tow_tension)];
        e.tension_n = [e.tension_n[0].min(r.min_tension), e.tension_n[1].max(r.max_tension)];
        e.max_bending_moment_n_m = e.max_bending_moment_n_m.max(r.max_bending_moment);
        e.max_curvature_1_m = e.max_curvature_1_m.max(r.max_curvature);
        e.max_twist_rad_m = e.max_twist_rad_m.max(r.max_twist);
    }
    e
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
        "status": match result.status { Status::Completed => "completed", Status::Failed => "failed" },
        "effects": info.effects,
        "nodes": result.nodes,
        "segments": result.nodes.saturating_sub(1),
        "time_step_s": info.time_step_s,
        "steps": result.steps,
        "newton_iterations": result.newton_iterations,
        "step_cuts": result.step_cuts,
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
    v
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json(path: &Path, value: &serde_json::Value) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    serde_json::to_writer_pretty(&mut f, value)?;
    writeln!(f)
}

/// Writes the time series.
pub fn write_timeseries(path: &Path, result: &SimResult) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "t_s,tow_x_m,tow_y_m,tow_depth_m,tail_x_m,tail_y_m,tail_depth_m,tow_tension_n,min_tension_n,min_tension_node,max_tension_n,max_bending_moment_n_m,max_curvature_1_m,max_twist_rad_m,newton_iterations")?;
    for r in &result.records {
        writeln!(
            w,
            "{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{:.6},{:.6},{:.8},{:.8},{}",
            r.t,
            r.tow[0],
            r.tow[1],
            -r.tow[2],
            r.tail[0],
            r.tail[1],
            r.tail_depth,
            r.tow_tension,
            r.min_tension,
            r.min_tension_node,
            r.max_tension,
            r.max_bending_moment,
            r.max_curvature,
            r.max_twist,
            r.newton_iterations
        )?;
    }
    w.flush()
}

/// Writes shapes, one row per node and time (`t_s` first), or a single shape without `t_s`.
pub fn write_shapes(path: &Path, shapes: &[Shape], with_time: bool) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    if with_time {
        write!(w, "t_s,")?;
    }
    writeln!(w, "s_m,x_m,y_m,depth_m,tension_n")?;
    for sh in shapes {
        for j in 0..sh.s.len() {
            if with_time {
                write!(w, "{},", sh.t)?;
            }
            writeln!(w, "{:.6},{:.6},{:.6},{:.6},{:.6}", sh.s[j], sh.r[j][0], sh.r[j][1], -sh.r[j][2], sh.tension[j])?;
        }
    }
    w.flush()
}

/// A picture of a run: the track, the array's depth and the tensions over time (and the largest
/// bending moment when the complete model ran).
pub fn run_plot(result: &SimResult) -> String {
    use crate::output::plot::{svg, Panel, Series};
    let r = &result.records;
    let pts = |f: &dyn Fn(&crate::sim::StepRecord) -> (f64, f64)| r.iter().map(f).collect::<Vec<_>>();
    let mut panels = vec![
        Panel {
            title: "Track".into(),
            x_label: "east (m)".into(),
            y_label: "north (m)".into(),
            series: vec![
                Series {
                    label: "tow point".into(),
                    points: pts(&|x| (x.tow[0], x.tow[1])),
                    color: "#1f77b4",
                    dashed: false,
                },
                Series {
                    label: "tail".into(),
                    points: pts(&|x| (x.tail[0], x.tail[1])),
                    color: "#d62728",
                    dashed: false,
                },
            ],
            equal_aspect: true,
            ..Default::default()
        },
        Panel {
            title: "Tail depth".into(),
            x_label: "time (s)".into(),
            y_label: "depth (m)".into(),
            series: vec![Series {
                label: "tail".into(),
                points: pts(&|x| (x.t, x.tail_depth)),
                color: "#d62728",
                dashed: false,
            }],
            y_down: true,
            ..Default::default()
        },
        Panel {
            title: "Tension".into(),
            x_label: "time (s)".into(),
            y_label: "tension (N)".into(),
            series: vec![
                Series {
                    label: "at the tow point".into(),
                    points: pts(&|x| (x.t, x.tow_tension)),
                    color: "#1f77b4",
                    dashed: false,
                },
                Series {
                    label: "least on the cable".into(),
                    points: pts(&|x| (x.t, x.min_tension)),
                    color: "#2ca02c",
                    dashed: true,
                },
            ],
            ..Default::default()
        },
    ];
    if r.iter().any(|x| x.max_bending_moment > 0.0) {
        panels.push(Panel {
            title: "Largest bending moment".into(),
            x_label: "time (s)".into(),
            y_label: "moment (N m)".into(),
            series: vec![Series {
                label: "over the cable".into(),
                points: pts(&|x| (x.t, x.max_bending_moment)),
                color: "#9467bd",
                dashed: false,
            }],
            ..Default::default()
        });
    }
    svg(&panels, 2)
}

/// A picture of a cable shape: depth against horizontal distance from the tow point, and the
/// tension along the cable.
pub fn shape_plot(shape: &Shape) -> String {
    use crate::output::plot::{svg, Panel, Series};
    let (x0, y0) = (shape.r[0][0], shape.r[0][1]);
    let horizontal: Vec<(f64, f64)> =
        shape.r.iter().map(|p| (((p[0] - x0).powi(2) + (p[1] - y0).powi(2)).sqrt(), -p[2])).collect();
    let tension: Vec<(f64, f64)> = shape.s.iter().zip(&shape.tension).map(|(s, t)| (*s, *t)).collect();
    svg(
        &[
            Panel {
                title: format!("Cable shape at t = {} s", shape.t),
                x_label: "horizontal distance from the tow point (m)".into(),
                y_label: "depth (m)".into(),
                series: vec![Series { label: "cable".into(), points: horizontal, color: "#1f77b4", dashed: false }],
                y_down: true,
                ..Default::default()
            },
            Panel {
                title: "Tension along the cable".into(),
                x_label: "arc length from the tow point (m)".into(),
                y_label: "tension (N)".into(),
                series: vec![Series { label: "tension".into(), points: tension, color: "#d62728", dashed: false }],
                ..Default::default()
            },
        ],
        2,
    )
}

/// Writes the SCP iterations.
pub fn write_iterations(path: &Path, rounds: &[Vec<crate::plan::IterRecord>]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        w,
        "round,iteration,time_s,cost,violation,predicted,actual,trust_weight,step,subproblem,variables,solve_time_s,accepted"
    )?;
    for (k, round) in rounds.iter().enumerate() {
        for r in round {
            writeln!(
                w,
                "{},{},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{},{},{},{:.6},{}",
                k + 1,
                r.iteration,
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
                r.accepted
            )?;
        }
    }
    w.flush()
}

/// A picture of a plan: the vessel track, the predicted depth range of the constrained section
/// and the tow tension, with the bands drawn.
pub fn plan_plot(plan: &crate::plan::Plan, check: &crate::plan::Verification, bands: &crate::plan::Bands) -> String {
    use crate::output::plot::{svg, Band, Panel, Series};
    svg(
        &[
            Panel {
                title: "Vessel track".into(),
                x_label: "east (m)".into(),
                y_label: "north (m)".into(),
                series: vec![Series {
                    label: "planned".into(),
                    points: plan.vessel.iter().map(|v| (v[0], v[1])).collect(),
                    color: "#1f77b4",
                    dashed: false,
                }],
                equal_aspect: true,
                ..Default::default()
            },
            Panel {
                title: "Depth of the constrained section".into(),
                x_label: "time (s)".into(),
                y_label: "depth (m)".into(),
                series: vec![
                    Series {
                        label: "deepest".into(),
                        points: plan.t.iter().zip(&plan.depth_range).map(|(t, d)| (*t, d[0])).collect(),
                        color: "#d62728",
                        dashed: false,
                    },
                    Series {
                        label: "shallowest".into(),
                        points: plan.t.iter().zip(&plan.depth_range).map(|(t, d)| (*t, d[1])).collect(),
                        color: "#ff7f0e",
                        dashed: false,
                    },
                    Series {
                        label: format!("check ({} segments)", check.segments),
                        points: check.series.t.iter().zip(&check.series.deepest_m).map(|(t, d)| (*t, *d)).collect(),
                        color: "#d62728",
                        dashed: true,
                    },
                    Series {
                        label: String::new(),
                        points: check.series.t.iter().zip(&check.series.shallowest_m).map(|(t, d)| (*t, *d)).collect(),
                        color: "#ff7f0e",
                        dashed: true,
                    },
                ],
                bands: vec![
                    Band { value: bands.depth_m[0], label: "band".into(), color: "#555" },
                    Band { value: bands.depth_m[1], label: "band".into(), color: "#555" },
                ],
                y_down: true,
                ..Default::default()
            },
            Panel {
                title: "Tension at the tow point".into(),
                x_label: "time (s)".into(),
                y_label: "tension (N)".into(),
                series: vec![
                    Series {
                        label: "planned".into(),
                        points: plan.t.iter().zip(&plan.tow_tension).map(|(t, v)| (*t, *v)).collect(),
                        color: "#1f77b4",
                        dashed: false,
                    },
                    Series {
                        label: "check".into(),
                        points: check.series.t.iter().zip(&check.series.tow_tension_n).map(|(t, v)| (*t, *v)).collect(),
                        color: "#1f77b4",
                        dashed: true,
                    },
                ],
                bands: vec![Band { value: bands.max_tow_tension_n, label: "limit".into(), color: "#d62728" }],
                ..Default::default()
            },
            Panel {
                title: "Speed and turn rate".into(),
                x_label: "time (s)".into(),
                y_label: "m/s, deg/s x 10".into(),
                series: vec![
                    Series {
                        label: "speed".into(),
                        points: plan.t.iter().zip(&plan.vessel).map(|(t, v)| (*t, v[3])).collect(),
                        color: "#2ca02c",
                        dashed: false,
                    },
                    Series {
                        label: "turn rate x 10".into(),
                        points: plan.t.iter().zip(&plan.turn_rate).map(|(t, r)| (*t, 10.0 * r)).collect(),
                        color: "#9467bd",
                        dashed: true,
                    },
                ],
                ..Default::default()
            },
        ],
        2,
    )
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
        "start_settle_lengths": outcome.settle_lengths,
        "smoothness": p.smoothness,
        "turn_accel_weight_s": setup.problem.turn_accel_weight,
        "t_s": p.t,
        "vessel": p.vessel.iter().zip(&p.turn_rate).map(|(v, r)| serde_json::json!({"x_m": v[0], "y_m": v[1], "heading_deg": v[2], "speed_m_s": v[3], "turn_rate_deg_s": r})).collect::<Vec<_>>(),
        "controls": p.controls.iter().map(|c| serde_json::json!({"turn_accel_deg_s2": c[0], "accel_m_s2": c[1]})).collect::<Vec<_>>(),
        "predicted": {"depth_deepest_m": p.depth_range.iter().map(|d| d[0]).collect::<Vec<_>>(), "depth_shallowest_m": p.depth_range.iter().map(|d| d[1]).collect::<Vec<_>>(), "tow_tension_n": p.tow_tension, "least_tension_n": p.min_tension},
        "planned_bands": outcome.planned_bands,
        "planned_goal": outcome.planned_goal,
    })
}
