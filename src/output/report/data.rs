//! What a report shows, as the page's script reads it (serialised once into the page), and
//! how each command's results become it.

use serde::Serialize;

use super::{MAX_FRAMES, MAX_NODES, MAX_POINTS};
use crate::sim::{Shape, StepRecord};

/// Everything the page draws.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Report {
    /// `simulate`, `plan`, `ensemble` or `fly`.
    pub kind: &'static str,
    /// The scene's or problem's name.
    pub title: String,
    /// One line: what ran and how it ended.
    pub subtitle: String,
    /// Passed or failed, where the run is judged (plans, ensembles, flights).
    pub verdict: Option<bool>,
    /// The cable's shapes over time.
    pub frames: FrameData,
    /// What the colour scale marks: the nodes this far from the tail, m `[nearest, farthest]`.
    pub highlight_from_tail_m: Option<[f64; 2]>,
    /// Its name (`array`, `constrained section`).
    pub highlight_label: String,
    /// The depth band of the highlighted nodes, m `[shallow, deep]`.
    pub depth_band_m: Option<[f64; 2]>,
    /// The vessel's (tow point's) track: time, east, north.
    pub track: TrackData,
    /// The time-series panels (depth, tension).
    pub panels: Vec<Panel>,
    /// The worst moments, one click away.
    pub worst: Vec<Worst>,
    /// A plan's checks, as verification.json lists them.
    pub checks: Vec<CheckRow>,
    /// An ensemble's pass fraction and worst runs.
    pub ensemble: Option<EnsembleData>,
    /// Label and value lines shown under the title.
    pub facts: Vec<[String; 2]>,
}

/// Shapes as parallel arrays: frame `k` has `s[k]`, `x[k]`, `y[k]`, `depth[k]` (one per node).
#[derive(Clone, Debug, Default, Serialize)]
pub struct FrameData {
    /// Time of each frame, s.
    pub t: Vec<f64>,
    /// Unstretched arc length from the tow point, m.
    pub s: Vec<Vec<f64>>,
    /// East, m.
    pub x: Vec<Vec<f64>>,
    /// North, m.
    pub y: Vec<Vec<f64>>,
    /// Depth (positive down), m.
    pub depth: Vec<Vec<f64>>,
}

/// A track over time.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TrackData {
    /// Time, s.
    pub t: Vec<f64>,
    /// East, m.
    pub x: Vec<f64>,
    /// North, m.
    pub y: Vec<f64>,
}

/// One panel against time.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Panel {
    /// Element id (`depth`, `tension`).
    pub id: &'static str,
    /// Title.
    pub title: String,
    /// The value axis's label.
    pub y_label: String,
    /// Depth panels grow downwards.
    pub y_down: bool,
    /// Its lines.
    pub lines: Vec<Line>,
    /// Horizontal limits.
    pub bands: Vec<Band>,
}

/// A line of a panel.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Line {
    /// Legend.
    pub label: String,
    /// CSS colour.
    pub color: &'static str,
    /// Dashed (an envelope's inner edge).
    pub dashed: bool,
    /// Times, s.
    pub t: Vec<f64>,
    /// Values.
    pub v: Vec<f64>,
}

/// A horizontal limit of a panel.
#[derive(Clone, Debug, Serialize)]
pub struct Band {
    /// Legend.
    pub label: String,
    /// Value.
    pub value: f64,
}

/// A moment worth a look.
#[derive(Clone, Debug, Serialize)]
pub struct Worst {
    /// What happened, with its value.
    pub label: String,
    /// When, s.
    pub t: f64,
}

/// A row of a plan's checks table.
#[derive(Clone, Debug, Serialize)]
pub struct CheckRow {
    /// The check's name, as verification.json writes it.
    pub name: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// The limit.
    pub limit: f64,
    /// The value measured.
    pub value: f64,
    /// How far inside the limit (negative: missed).
    pub margin: f64,
    /// Passed.
    pub passed: bool,
}

/// An ensemble's figures.
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleData {
    /// Runs.
    pub runs: usize,
    /// Runs that held every band.
    pub passed: usize,
    /// The pass fraction's 95 % Wilson interval.
    pub interval_95: [f64; 2],
    /// Runs whose own straight tow breaks a band.
    pub straight_breaks: usize,
    /// The run the page animates.
    pub shown_run: Option<usize>,
    /// The runs that missed by most (at most ten): run, the band missed, by how much.
    pub worst_runs: Vec<(usize, String, f64)>,
}

/// Rounds to `decimals` places, as the shortest decimal that reads back to it.
fn rounded(v: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    if v.is_finite() {
        (v * scale).round() / scale
    } else {
        v
    }
}

/// Every `k`-th of `n` indices and the last, at most about `most`.
fn thinned(n: usize, most: usize) -> Vec<usize> {
    let k = n.div_ceil(most.max(1)).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(k).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

impl FrameData {
    /// The frames of `shapes`, thinned to [`MAX_FRAMES`] and [`MAX_NODES`].
    pub fn of(shapes: &[Shape]) -> Self {
        let mut f = Self::default();
        for k in thinned(shapes.len(), MAX_FRAMES) {
            let sh = &shapes[k];
            let nodes = thinned(sh.s.len(), MAX_NODES);
            f.t.push(rounded(sh.t, 2));
            f.s.push(nodes.iter().map(|&j| rounded(sh.s[j], 1)).collect());
            f.x.push(nodes.iter().map(|&j| rounded(sh.r[j][0], 1)).collect());
            f.y.push(nodes.iter().map(|&j| rounded(sh.r[j][1], 1)).collect());
            f.depth.push(nodes.iter().map(|&j| rounded(-sh.r[j][2] + 0.0, 2)).collect());
        }
        f
    }
}

impl TrackData {
    /// The track of `(t, x, y)` points, thinned to [`MAX_POINTS`].
    pub fn of(points: &[(f64, f64, f64)]) -> Self {
        let mut tr = Self::default();
        for k in thinned(points.len(), MAX_POINTS) {
            let (t, x, y) = points[k];
            tr.t.push(rounded(t, 2));
            tr.x.push(rounded(x, 1));
            tr.y.push(rounded(y, 1));
        }
        tr
    }
}

impl Line {
    /// A solid line of `(t, value)` points, thinned to [`MAX_POINTS`], values to `decimals`.
    pub fn new(label: &str, color: &'static str, t: &[f64], v: &[f64], decimals: i32) -> Self {
        let n = t.len().min(v.len());
        let idx = thinned(n, MAX_POINTS);
        Self {
            label: label.into(),
            color,
            dashed: false,
            t: idx.iter().map(|&k| rounded(t[k], 2)).collect(),
            v: idx.iter().map(|&k| rounded(v[k], decimals)).collect(),
        }
    }

    /// The same line, dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// The time of the greatest `value` (of the least with `least`), if any is finite.
fn time_of_extreme(t: &[f64], v: &[f64], least: bool) -> Option<(f64, f64)> {
    let sign = if least { -1.0 } else { 1.0 };
    t.iter()
        .zip(v)
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| (sign * a.1).total_cmp(&(sign * b.1)))
        .map(|(t, v)| (*t, *v))
}

impl Report {
    /// An empty report of `kind` titled `title`.
    pub fn new(kind: &'static str, title: &str) -> Self {
        Self { kind, title: title.into(), highlight_label: "array".into(), ..Default::default() }
    }

    /// A simulation's report: its frames, its records (every one or a thinned copy) and the
    /// array (the last of `section_lengths`, when there are two sections or more).
    pub fn simulate(title: &str, subtitle: &str, shapes: &[Shape], records: &[StepRecord], sections: &[f64]) -> Self {
        let mut r = Self::new("simulate", title);
        r.subtitle = subtitle.into();
        r.frames = FrameData::of(shapes);
        if let (true, Some(&array)) = (sections.len() > 1, sections.last()) {
            r.highlight_from_tail_m = Some([0.0, array]);
        } else {
            r.highlight_label = "cable".into();
        }
        r.track = TrackData::of(&records.iter().map(|x| (x.t, x.tow[0], x.tow[1])).collect::<Vec<_>>());
        let t: Vec<f64> = records.iter().map(|x| x.t).collect();
        let col = |f: fn(&StepRecord) -> f64| records.iter().map(f).collect::<Vec<f64>>();
        let (tail, tow, least) = (col(|x| x.tail_depth), col(|x| x.tow_tension), col(|x| x.min_tension));
        r.panels = vec![
            Panel {
                id: "depth",
                title: "Tail depth".into(),
                y_label: "depth (m)".into(),
                y_down: true,
                lines: vec![Line::new("tail", "#d62728", &t, &tail, 2)],
                bands: Vec::new(),
            },
            Panel {
                id: "tension",
                title: "Tension".into(),
                y_label: "tension (N)".into(),
                y_down: false,
                lines: vec![
                    Line::new("at the tow point", "#1f77b4", &t, &tow, 0),
                    Line::new("least on the cable", "#2ca02c", &t, &least, 0),
                ],
                bands: Vec::new(),
            },
        ];
        if records.iter().any(|x| x.scope.is_some()) {
            r.panels.push(scope_panel(&t, &records.iter().map(|x| x.scope.unwrap_or(f64::NAN)).collect::<Vec<_>>()));
        }
        let mut worst = Vec::new();
        if let Some((t, v)) = time_of_extreme(&t, &tail, false) {
            worst.push(Worst { label: format!("deepest tail, {v:.1} m"), t });
        }
        if let Some((t, v)) = time_of_extreme(&t, &tow, false) {
            worst.push(Worst { label: format!("peak tow tension, {v:.0} N"), t });
        }
        if let Some((t, v)) = time_of_extreme(&t, &least, true) {
            worst.push(Worst { label: format!("least tension, {v:.0} N"), t });
        }
        r.worst = worst;
        r
    }

    /// A plan's report: the check's frames and series against the bands, and the checks.
    pub fn plan(
        title: &str,
        plan: &crate::plan::Plan,
        check: &crate::plan::Verification,
        bands: &crate::plan::Bands,
    ) -> Self {
        let mut r = Self::new("plan", title);
        r.verdict = Some(check.passed);
        r.subtitle = format!(
            "plan: maneuver {:.1} s, {}; checked on {} segments at {:.3} s steps:",
            plan.duration(),
            plan.status,
            check.segments,
            check.time_step_s,
        );
        r.facts = vec![
            ["maneuver".into(), format!("{:.1} s", plan.duration())],
            ["deepest".into(), format!("{:.2} m", check.deepest_m)],
            ["shallowest".into(), format!("{:.2} m", check.shallowest_m)],
            ["peak tow tension".into(), format!("{:.0} N", check.max_tow_tension_n)],
        ];
        if !check.simulation.completed() {
            r.facts.push(["check's simulation".into(), check.simulation.to_string()]);
        }
        r.frames = FrameData::of(&check.frames);
        r.highlight_from_tail_m = Some(check.constrained_from_tail_m);
        r.highlight_label = "constrained section".into();
        r.depth_band_m = Some([bands.depth_m.shallow, bands.depth_m.deep]);
        r.track = TrackData::of(&plan.t.iter().zip(&plan.vessel).map(|(t, v)| (*t, v[0], v[1])).collect::<Vec<_>>());
        let s = &check.series;
        r.panels = band_panels(
            vec![
                Line::new("deepest", "#d62728", &s.t, &s.deepest_m, 2),
                Line::new("shallowest", "#ff7f0e", &s.t, &s.shallowest_m, 2),
            ],
            vec![Line::new("at the tow point", "#1f77b4", &s.t, &s.tow_tension_n, 0)],
            bands,
        );
        if !plan.scope.is_empty() {
            r.panels.push(scope_panel(&plan.t, &plan.scope.iter().map(|s| s[0]).collect::<Vec<_>>()));
        }
        r.worst = band_worst(s, bands);
        r.checks = check.checks.iter().map(CheckRow::of).collect();
        r
    }

    /// An ensemble's report: the envelopes of `outcomes`, its figures, and the run `shown`
    /// (flown again for its `frames`) animated.
    pub fn ensemble(
        title: &str,
        outcomes: &[crate::ensemble::RunOutcome],
        summary: &crate::ensemble::EnsembleSummary,
        problem: &crate::plan::PlanProblem,
        shown: Option<(&crate::ensemble::RunOutcome, &[Shape])>,
    ) -> Self {
        use crate::ensemble::envelope;
        let bands = &problem.bands;
        let mut r = Self::new("ensemble", title);
        r.highlight_from_tail_m = Some(crate::plan::verify::constrained_from_tail_m(problem));
        r.verdict = Some(summary.passed == summary.runs);
        let [lo, hi] = summary.pass_fraction_95;
        r.subtitle = format!(
            "{} of {} runs held every band ({:.1} %, 95 % interval {:.1} to {:.1} %)",
            summary.passed,
            summary.runs,
            100.0 * summary.pass_fraction,
            100.0 * lo,
            100.0 * hi
        );
        let edges = |pick: fn(&crate::plan::verify::CheckSeries) -> &[f64]| {
            let e = envelope(outcomes, pick, 300);
            let t: Vec<f64> = e.iter().map(|p| p.0).collect();
            (t, e.iter().map(|p| p.1).collect::<Vec<_>>(), e.iter().map(|p| p.2).collect::<Vec<_>>())
        };
        let (t, deep_lo, deep_hi) = edges(|s| &s.deepest_m);
        let (_, shallow_lo, shallow_hi) = edges(|s| &s.shallowest_m);
        let (_, tow_lo, tow_hi) = edges(|s| &s.tow_tension_n);
        let mut depth = vec![
            Line::new("deepest, deepest run", "#d62728", &t, &deep_hi, 2),
            Line::new("deepest, shallowest run", "#d62728", &t, &deep_lo, 2).dashed(),
            Line::new("shallowest, shallowest run", "#ff7f0e", &t, &shallow_lo, 2),
            Line::new("shallowest, deepest run", "#ff7f0e", &t, &shallow_hi, 2).dashed(),
        ];
        let mut tension = vec![
            Line::new("highest run", "#1f77b4", &t, &tow_hi, 0),
            Line::new("lowest run", "#1f77b4", &t, &tow_lo, 0).dashed(),
        ];
        if let Some((o, shapes)) = shown {
            let s = &o.series;
            let label = format!("run {}", o.run);
            depth.push(Line::new(&format!("{label}, deepest"), "#7b3294", &s.t, &s.deepest_m, 2));
            tension.push(Line::new(&label, "#7b3294", &s.t, &s.tow_tension_n, 0));
            r.frames = FrameData::of(shapes);
            r.track = TrackData::of(&shapes.iter().map(|sh| (sh.t, sh.r[0][0], sh.r[0][1])).collect::<Vec<_>>());
            r.worst = band_worst(s, bands);
            for w in &mut r.worst {
                w.label = format!("{label}: {}", w.label);
            }
        }
        r.panels = band_panels(depth, tension, bands);
        r.depth_band_m = Some([bands.depth_m.shallow, bands.depth_m.deep]);
        r.highlight_label = "constrained section".into();
        let mut failed: Vec<&crate::ensemble::RunOutcome> = outcomes.iter().filter(|o| !o.passed).collect();
        failed.sort_by(|a, b| b.miss.total_cmp(&a.miss));
        r.ensemble = Some(EnsembleData {
            runs: summary.runs,
            passed: summary.passed,
            interval_95: summary.pass_fraction_95,
            straight_breaks: summary.straight_breaks,
            shown_run: shown.map(|(o, _)| o.run),
            worst_runs: failed
                .iter()
                .take(10)
                .map(|o| (o.run, o.failed.map_or("simulation".to_string(), |c| c.as_str().to_string()), o.miss))
                .collect(),
        });
        r
    }
}

impl Report {
    /// A closed-loop flight's report: the truth's cable, its depth and tension against the
    /// bands judged, and its checks.
    pub fn fly(title: &str, o: &crate::control::FlyOutcome, problem: &crate::plan::PlanProblem) -> Self {
        let bands = &problem.bands;
        let mut r = Self::new("fly", title);
        r.verdict = Some(o.passed);
        let taken = o.replans.iter().filter(|p| p.status == crate::control::ReplanStatus::Taken).count();
        r.subtitle = format!(
            "fly: closed loop, maneuver {:.1} s as flown (planned {:.1} s), {taken} of {} re-plans taken; the truth's simulation {}:",
            o.maneuver_time_s,
            o.planned_time_s,
            o.replans.len(),
            o.simulation
        );
        r.facts = vec![
            ["deepest".into(), format!("{:.2} m", o.deepest_m)],
            ["shallowest".into(), format!("{:.2} m", o.shallowest_m)],
            ["peak tow tension".into(), format!("{:.0} N", o.max_tow_tension_n)],
            ["settled".into(), o.settled_s.map_or("not by the end".into(), |t| format!("at {t:.0} s"))],
        ];
        r.frames = FrameData::of(&o.frames);
        r.highlight_from_tail_m = Some(crate::plan::verify::constrained_from_tail_m(problem));
        r.highlight_label = "constrained section".into();
        r.depth_band_m = Some([bands.depth_m.shallow, bands.depth_m.deep]);
        r.track = TrackData::of(&o.series.iter().map(|s| (s.t, s.x, s.y)).collect::<Vec<_>>());
        let series = crate::plan::verify::CheckSeries {
            t: o.series.iter().map(|s| s.t).collect(),
            shallowest_m: o.series.iter().map(|s| s.shallowest_m).collect(),
            deepest_m: o.series.iter().map(|s| s.deepest_m).collect(),
            tow_tension_n: o.series.iter().map(|s| s.tow_tension_n).collect(),
        };
        r.panels = band_panels(
            vec![
                Line::new("deepest", "#d62728", &series.t, &series.deepest_m, 2),
                Line::new("shallowest", "#ff7f0e", &series.t, &series.shallowest_m, 2),
            ],
            vec![Line::new("at the tow point", "#1f77b4", &series.t, &series.tow_tension_n, 0)],
            bands,
        );
        if o.series.iter().any(|s| s.scope_m.is_some()) {
            let scope: Vec<f64> = o.series.iter().map(|s| s.scope_m.unwrap_or(f64::NAN)).collect();
            r.panels.push(scope_panel(&series.t, &scope));
        }
        r.worst = band_worst(&series, bands);
        r.checks = o.checks.iter().map(CheckRow::of).collect();
        r
    }
}

impl CheckRow {
    fn of(c: &crate::plan::Check) -> Self {
        Self {
            name: c.name.as_str(),
            unit: c.name.unit(),
            limit: c.limit,
            value: c.value,
            margin: c.margin,
            passed: c.passed,
        }
    }
}

/// How an open-loop ensemble was flown, so that its report can fly one run again.
pub struct EnsembleFlight<'a> {
    /// The problem as built.
    pub setup: &'a crate::plan::PlanSetup,
    /// The check the runs flew.
    pub check: &'a crate::ensemble::CheckRun,
    /// The lines the runs were judged against.
    pub lines: &'a crate::plan::GoalLines,
    /// The seed of the worlds.
    pub seed: u64,
}

impl Report {
    /// An open-loop ensemble's report: the envelopes and figures of [`Report::ensemble`], with
    /// the worst run (the deepest if every run held) flown again for its shapes and animated.
    pub fn ensemble_flown(
        title: &str,
        outcomes: &[crate::ensemble::RunOutcome],
        summary: &crate::ensemble::EnsembleSummary,
        flight: &EnsembleFlight<'_>,
    ) -> Self {
        let shown = shown_run(outcomes, summary);
        let frames = shown.map(|o| {
            let f = &flight;
            crate::ensemble::run_one_framed(f.setup, f.check, f.lines, &f.setup.uncertainty, f.seed, o.run, MAX_FRAMES)
                .1
        });
        let shown = shown.zip(frames.as_deref());
        Self::ensemble(title, outcomes, summary, &flight.setup.problem, shown)
    }
}

/// The run an ensemble's page animates: the worst (the band missed by most), else the deepest.
pub fn shown_run<'a>(
    outcomes: &'a [crate::ensemble::RunOutcome],
    summary: &crate::ensemble::EnsembleSummary,
) -> Option<&'a crate::ensemble::RunOutcome> {
    summary
        .worst_run
        .and_then(|w| outcomes.iter().find(|o| o.run == w))
        .or_else(|| outcomes.iter().max_by(|x, y| x.deepest_m.total_cmp(&y.deepest_m)))
}

/// The winch's panel: the tow cable's length out against time.
fn scope_panel(t: &[f64], scope: &[f64]) -> Panel {
    Panel {
        id: "scope",
        title: "The winch: tow cable out".into(),
        y_label: "scope (m)".into(),
        y_down: false,
        lines: vec![Line::new("scope", "#8c564b", t, scope, 1)],
        bands: Vec::new(),
    }
}

/// The depth and tension panels of a check, with the bands.
fn band_panels(depth: Vec<Line>, tension: Vec<Line>, bands: &crate::plan::Bands) -> Vec<Panel> {
    vec![
        Panel {
            id: "depth",
            title: "Depth of the constrained section".into(),
            y_label: "depth (m)".into(),
            y_down: true,
            lines: depth,
            bands: vec![
                Band { label: "shallow limit".into(), value: bands.depth_m.shallow },
                Band { label: "deep limit".into(), value: bands.depth_m.deep },
            ],
        },
        Panel {
            id: "tension",
            title: "Tension at the tow point".into(),
            y_label: "tension (N)".into(),
            y_down: false,
            lines: tension,
            bands: vec![Band { label: "limit".into(), value: bands.max_tow_tension_n }],
        },
    ]
}

/// The moments of a check's extremes, the smallest margin (against the band's room) first.
fn band_worst(s: &crate::plan::verify::CheckSeries, bands: &crate::plan::Bands) -> Vec<Worst> {
    let room = (bands.depth_m.deep - bands.depth_m.shallow).max(1e-9);
    let mut worst: Vec<(f64, Worst)> = Vec::new();
    if let Some((t, v)) = time_of_extreme(&s.t, &s.deepest_m, false) {
        let m = bands.depth_m.deep - v;
        worst.push((m / room, Worst { label: format!("deepest {v:.1} m (margin {m:.1} m)"), t }));
    }
    if let Some((t, v)) = time_of_extreme(&s.t, &s.shallowest_m, true) {
        let m = v - bands.depth_m.shallow;
        worst.push((m / room, Worst { label: format!("shallowest {v:.1} m (margin {m:.1} m)"), t }));
    }
    if let Some((t, v)) = time_of_extreme(&s.t, &s.tow_tension_n, false) {
        let m = bands.max_tow_tension_n - v;
        let scale = bands.max_tow_tension_n.abs().max(1.0);
        worst.push((m / scale, Worst { label: format!("peak tow tension {v:.0} N (margin {m:.0} N)"), t }));
    }
    worst.sort_by(|a, b| a.0.total_cmp(&b.0));
    worst.into_iter().map(|(_, w)| w).collect()
}
