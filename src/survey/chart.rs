//! survey.svg: the chart (the array's lines, the vessel's route, every turn coloured by its
//! smallest depth margin) and the surface current over the survey's hours.

use super::route::Route;
use super::timeline::{SurveyOutcome, TurnVerdict};
use super::Survey;
use crate::output::plot::{svg, Panel, Series};

/// A turn's colour by its verdict and smallest depth margin: green with 5 m or more to spare,
/// amber inside 5 m, red when its check missed or there is no plan.
fn colour(verdict: &TurnVerdict, margin: Option<f64>) -> (&'static str, &'static str) {
    match (verdict, margin) {
        (TurnVerdict::Verified, Some(m)) if m >= 5.0 => ("#2ca02c", "turn: 5 m or more to spare"),
        (TurnVerdict::Verified, _) => ("#ff7f0e", "turn: inside 5 m of a band"),
        _ => ("#d62728", "turn: not verified"),
    }
}

/// The survey's chart and its current.
pub fn survey_plot(survey: &Survey, o: &SurveyOutcome, route: &Route) -> String {
    let mut series = Vec::new();
    for (k, l) in survey.lines.iter().enumerate() {
        series.push(Series {
            label: if k == 0 { "array lines".into() } else { String::new() },
            points: vec![(l.a[0], l.a[1]), (l.b[0], l.b[1])],
            color: "#7f7f7f",
            dashed: true,
        });
    }
    let on_lines: Vec<(f64, f64)> = o
        .lines
        .iter()
        .flat_map(|l| {
            [(l.vessel_start[0], l.vessel_start[1]), (l.vessel_end[0], l.vessel_end[1]), (f64::NAN, f64::NAN)]
        })
        .collect();
    series.push(Series { label: "vessel on the lines".into(), points: on_lines, color: "#1f77b4", dashed: false });
    let mut labelled = Vec::new();
    for (k, t) in o.turns.iter().enumerate() {
        let (color, what) = colour(&t.verdict, t.smallest_depth_margin_m);
        let part = format!("{}-{}", o.lines[k].name, o.lines.get(k + 1).map_or("?", |l| l.name.as_str()));
        let points: Vec<(f64, f64)> = route.helm.iter().filter(|r| r.part == part).map(|r| (r.x_m, r.y_m)).collect();
        let label = if labelled.contains(&what) { String::new() } else { what.to_string() };
        labelled.push(what);
        series.push(Series { label, points, color, dashed: false });
    }
    let chart = Panel {
        title: format!("{}: {} lines, turns by their smallest depth margin", survey.name, o.lines.len()),
        x_label: "east (m)".into(),
        y_label: "north (m)".into(),
        series,
        equal_aspect: true,
        ..Default::default()
    };
    let end = o.total_s().max(1.0);
    let times: Vec<f64> = (0..=200).map(|i| end * i as f64 / 200.0).collect();
    let current = survey.scene.build().ok().map(|s| s.model.current);
    let speed = |f: &dyn Fn([f64; 2]) -> f64| -> Vec<(f64, f64)> {
        times
            .iter()
            .filter_map(|&t| {
                current.as_ref().map(|c| (t / 3600.0, f(c.profile_at(t).points().first().map_or([0.0, 0.0], |p| p.1))))
            })
            .collect()
    };
    let stream = Panel {
        title: "Current at the surface".into(),
        x_label: "hours from the survey's start".into(),
        y_label: "m/s".into(),
        series: vec![
            Series { label: "east".into(), points: speed(&|v| v[0]), color: "#1f77b4", dashed: false },
            Series { label: "north".into(), points: speed(&|v| v[1]), color: "#d62728", dashed: false },
        ],
        ..Default::default()
    };
    svg(&[chart, stream], 2)
}
