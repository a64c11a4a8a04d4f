//! The figures of a run, a steady shape, a plan and its check, and an ensemble, drawn as SVG
//! with [`super::plot`].

use crate::sim::{Shape, SimResult, StepRecord};

/// A picture of a run: the track, the array's depth and the tensions over time (and the largest
/// bending moment when the complete model ran).
pub fn run_plot(result: &SimResult) -> String {
    run_plot_of(&result.records)
}

/// [`run_plot`] of a run's records (all of them, or a streamed run's thinned copy).
pub fn run_plot_of(records: &[StepRecord]) -> String {
    use crate::output::plot::{svg, Panel, Series};
    let r = records;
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
    if r.iter().any(|x| x.scope.is_some()) {
        panels.push(scope_panel("winch", r.iter().filter_map(|x| Some((x.t, x.scope?))).collect()));
    }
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

/// The depth band's edges, as drawn on the depth panels.
fn depth_band_lines(bands: &crate::plan::Bands) -> Vec<crate::output::plot::Band> {
    use crate::output::plot::Band;
    [bands.depth_m.shallow, bands.depth_m.deep]
        .into_iter()
        .map(|value| Band { value, label: "band".into(), color: "#555" })
        .collect()
}

/// The tow-tension limit, as drawn on the tension panels.
fn tow_limit_line(bands: &crate::plan::Bands) -> crate::output::plot::Band {
    crate::output::plot::Band { value: bands.max_tow_tension_n, label: "limit".into(), color: "#d62728" }
}

/// A picture of an ensemble: the envelopes over the runs of the constrained section's depth
/// range and of the tow tension, with the bands.
pub fn ensemble_plot(outcomes: &[crate::ensemble::RunOutcome], bands: &crate::plan::Bands) -> String {
    use crate::ensemble::envelope;
    use crate::output::plot::{svg, Panel, Series};
    let deep = envelope(outcomes, |s| &s.deepest_m, 300);
    let shallow = envelope(outcomes, |s| &s.shallowest_m, 300);
    let tow = envelope(outcomes, |s| &s.tow_tension_n, 300);
    let line = |label: &str, pts: Vec<(f64, f64)>, color: &'static str, dashed: bool| Series {
        label: label.into(),
        points: pts,
        color,
        dashed,
    };
    svg(
        &[
            Panel {
                title: format!("Depth of the constrained section over {} runs", outcomes.len()),
                x_label: "time (s)".into(),
                y_label: "depth (m)".into(),
                series: vec![
                    line("deepest, deepest run", deep.iter().map(|p| (p.0, p.2)).collect(), "#d62728", false),
                    line("deepest, shallowest run", deep.iter().map(|p| (p.0, p.1)).collect(), "#d62728", true),
                    line("shallowest, shallowest run", shallow.iter().map(|p| (p.0, p.1)).collect(), "#ff7f0e", false),
                    line("shallowest, deepest run", shallow.iter().map(|p| (p.0, p.2)).collect(), "#ff7f0e", true),
                ],
                bands: depth_band_lines(bands),
                y_down: true,
                ..Default::default()
            },
            Panel {
                title: "Tension at the tow point".into(),
                x_label: "time (s)".into(),
                y_label: "tension (N)".into(),
                series: vec![
                    line("highest run", tow.iter().map(|p| (p.0, p.2)).collect(), "#1f77b4", false),
                    line("lowest run", tow.iter().map(|p| (p.0, p.1)).collect(), "#1f77b4", true),
                ],
                bands: vec![tow_limit_line(bands)],
                ..Default::default()
            },
        ],
        2,
    )
}

/// A picture of a plan: the vessel track, the predicted depth range of the constrained section
/// and the tow tension, with the bands drawn.
pub fn plan_plot(plan: &crate::plan::Plan, check: &crate::plan::Verification, bands: &crate::plan::Bands) -> String {
    use crate::output::plot::{svg, Panel, Series};
    let mut panels = vec![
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
                    points: plan.t.iter().zip(&plan.depth_range).map(|(t, d)| (*t, d.deepest)).collect(),
                    color: "#d62728",
                    dashed: false,
                },
                Series {
                    label: "shallowest".into(),
                    points: plan.t.iter().zip(&plan.depth_range).map(|(t, d)| (*t, d.shallowest)).collect(),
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
            bands: depth_band_lines(bands),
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
            bands: vec![tow_limit_line(bands)],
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
    ];
    if !plan.scope.is_empty() {
        panels.push(scope_panel("planned", plan.t.iter().zip(&plan.scope).map(|(t, s)| (*t, s[0])).collect()));
    }
    svg(&panels, 2)
}

/// The winch's scope against time.
fn scope_panel(label: &str, points: Vec<(f64, f64)>) -> crate::output::plot::Panel {
    use crate::output::plot::{Panel, Series};
    Panel {
        title: "Winch: the tow cable out".into(),
        x_label: "time (s)".into(),
        y_label: "scope (m)".into(),
        series: vec![Series { label: label.into(), points, color: "#8c564b", dashed: false }],
        ..Default::default()
    }
}

/// A picture of a closed-loop run: the array's depth range against its band, the tow
/// tension against its limit, and the drag's and the current's estimates against the truth.
pub fn fly_plot(o: &crate::control::FlyOutcome, bands: &crate::plan::Bands) -> String {
    use crate::output::plot::{svg, Panel, Series};
    let line = |label: &str, pts: Vec<(f64, f64)>, color: &'static str, dashed: bool| Series {
        label: label.into(),
        points: pts,
        color,
        dashed,
    };
    let s = &o.series;
    let w = &o.world.sample;
    let truth_drag =
        vec![(s.first().map_or(0.0, |x| x.t), w.drag_scale), (s.last().map_or(0.0, |x| x.t), w.drag_scale)];
    svg(
        &[
            Panel {
                title: "Depth of the constrained section, flown closed loop".into(),
                x_label: "time from the maneuver's start (s)".into(),
                y_label: "depth (m)".into(),
                series: vec![
                    line("deepest", s.iter().map(|x| (x.t, x.deepest_m)).collect(), "#d62728", false),
                    line("shallowest", s.iter().map(|x| (x.t, x.shallowest_m)).collect(), "#ff7f0e", false),
                ],
                bands: depth_band_lines(bands),
                y_down: true,
                ..Default::default()
            },
            Panel {
                title: "Tension at the tow point".into(),
                x_label: "time (s)".into(),
                y_label: "tension (N)".into(),
                series: vec![line("tow tension", s.iter().map(|x| (x.t, x.tow_tension_n)).collect(), "#1f77b4", false)],
                bands: vec![tow_limit_line(bands)],
                ..Default::default()
            },
            Panel {
                title: "Speed: ordered and made good".into(),
                x_label: "time (s)".into(),
                y_label: "speed (m/s)".into(),
                series: vec![
                    line("ordered", s.iter().map(|x| (x.t, x.ordered.speed_m_s)).collect(), "#7f7f7f", true),
                    line("made good", s.iter().map(|x| (x.t, x.speed_m_s)).collect(), "#2ca02c", false),
                ],
                ..Default::default()
            },
            Panel {
                title: "The drag's scale: estimated and true".into(),
                x_label: "time (s)".into(),
                y_label: "drag scale".into(),
                series: vec![
                    line(
                        "estimate",
                        s.iter().filter(|x| x.est_drag_scale.is_finite()).map(|x| (x.t, x.est_drag_scale)).collect(),
                        "#9467bd",
                        false,
                    ),
                    line("truth", truth_drag, "#000000", true),
                ],
                ..Default::default()
            },
        ],
        2,
    )
}
