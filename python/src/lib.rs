//! Python bindings: the same JSON in, the same results out as the command line. The heavy work
//! runs with the GIL released, so Python threads run simulations in parallel.

use std::path::Path;

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde_json::{json, Value};

use towcable::output::report::{self, Report};
use towcable::output::{self, RunInfo, TimeseriesRow};
use towcable::plan::export;
use towcable::scene::ProblemSpec;
use towcable::sim::SimResult;
use towcable::{Scene, SceneError as RustSceneError};

create_exception!(
    _towcable,
    SceneError,
    PyValueError,
    "A scene or problem that cannot be used: the message names the field (its JSON path) and the reason."
);

fn scene_error(e: RustSceneError) -> PyErr {
    let path = match &e {
        RustSceneError::Schema { path, .. } | RustSceneError::Invalid { path, .. } => Some(path.clone()),
        _ => None,
    };
    let err = SceneError::new_err(e.to_string());
    Python::with_gil(|py| {
        let _ = err.value(py).setattr("path", path);
    });
    err
}

/// Rows turned into columns keyed by the rows' field names (as the CSV files' headers).
fn columns<T: serde::Serialize>(rows: impl IntoIterator<Item = T>) -> Value {
    let mut cols = serde_json::Map::new();
    for r in rows {
        if let Value::Object(row) = serde_json::to_value(r).unwrap_or_default() {
            for (k, v) in row {
                if let Value::Array(a) = cols.entry(k).or_insert_with(|| Value::Array(Vec::new())) {
                    a.push(v);
                }
            }
        }
    }
    Value::Object(cols)
}

fn shapes(result: &SimResult) -> Value {
    Value::Array(
        result
            .shapes
            .iter()
            .map(|sh| {
                json!({
                    "t_s": sh.t,
                    "s_m": sh.s,
                    "x_m": sh.r.iter().map(|p| p[0]).collect::<Vec<_>>(),
                    "y_m": sh.r.iter().map(|p| p[1]).collect::<Vec<_>>(),
                    "depth_m": sh.r.iter().map(|p| -p[2] + 0.0).collect::<Vec<_>>(),
                    "tension_n": sh.tension,
                })
            })
            .collect(),
    )
}

fn run_scene(py: Python<'_>, text: &str, name: &str, command: &'static str) -> PyResult<String> {
    let scene = Scene::from_json(text).map_err(scene_error)?;
    let setup = scene.build().map_err(scene_error)?;
    let name = name.to_string();
    let out = py.allow_threads(move || {
        let mut frames = towcable::sim::Frames::new(setup.settings.duration, report::MAX_FRAMES);
        let result = if command == "steady" { setup.steady() } else { setup.simulate(&mut [&mut frames]) };
        let info = RunInfo {
            command,
            scene: &name,
            effects: setup.model.effects.iter().map(|e| e.name()).collect(),
            time_step_s: setup.settings.time_step,
        };
        let mut v = json!({
            "summary": output::summary(&info, &result),
            "timeseries": columns(result.records.iter().map(TimeseriesRow::from)),
            "shapes": shapes(&result),
        });
        if command == "simulate" {
            let lengths: Vec<f64> = setup.model.sections.iter().map(|s| s.length).collect();
            let subtitle = format!(
                "simulate: {:.1} s simulated, {}; effects {}",
                result.records.last().map_or(0.0, |r| r.t),
                towcable::sim::RunEnd::of(&result),
                info.effects.join(", ")
            );
            let title = Path::new(&name).file_stem().map_or(name.clone(), |s| s.to_string_lossy().into_owned());
            let page = Report::simulate(&title, &subtitle, &frames.into_shapes(), &result.records, &lengths);
            v["report_html"] = report::html(&page).into();
        }
        v
    });
    Ok(out.to_string())
}

/// The steady tow of a scene given as JSON text: summary, time series columns and shape.
#[pyfunction]
fn steady(py: Python<'_>, scene_json: &str, name: &str) -> PyResult<String> {
    run_scene(py, scene_json, name, "steady")
}

/// A simulation of a scene given as JSON text.
#[pyfunction]
fn simulate(py: Python<'_>, scene_json: &str, name: &str) -> PyResult<String> {
    run_scene(py, scene_json, name, "simulate")
}

/// Plans a problem given as JSON text (a scene path in it is read relative to `base_dir`):
/// plan.json, verification.json and helm.csv's columns.
#[pyfunction]
fn plan(py: Python<'_>, problem_json: &str, base_dir: &str) -> PyResult<String> {
    let (spec, scene) = ProblemSpec::from_json(problem_json, Path::new(base_dir)).map_err(scene_error)?;
    let setup = spec.build(&scene).map_err(scene_error)?;
    let out = py.allow_threads(move || {
        let start = std::time::Instant::now();
        match towcable::plan::plan_with_rounds(&setup, &mut towcable::plan::Quiet) {
            Err(e) => json!({"plan": {"status": "failed", "error": e.to_string()}, "verification": null, "helm": null}),
            Ok(outcome) => {
                let helm = export::helm_samples(&outcome.plan, setup.origin.as_ref());
                let check_scene = spec.replay_scene(&scene, &outcome.plan, outcome.check.time_step_s);
                let title = spec.name.as_deref().unwrap_or("towcable plan");
                let page = Report::plan(title, &outcome.plan, &outcome.check, &setup.problem.bands);
                json!({
                    "report_html": report::html(&page),
                    "plan": output::plan_json(&outcome, &setup, start.elapsed().as_secs_f64()),
                    "verification": serde_json::to_value(&outcome.check).unwrap_or_default(),
                    "helm": columns(&helm),
                    "check_scene": serde_json::to_value(&check_scene).unwrap_or_default(),
                })
            }
        }
    });
    Ok(out.to_string())
}

/// Monte Carlo: the check scene flown in `runs` worlds sampled from the problem's
/// `uncertainty` with `seed` (as `towcable ensemble`): the summary and one row per run.
#[pyfunction]
fn ensemble(
    py: Python<'_>,
    problem_json: &str,
    base_dir: &str,
    check_scene_json: &str,
    runs: usize,
    seed: u64,
) -> PyResult<String> {
    let (spec, scene) = ProblemSpec::from_json(problem_json, Path::new(base_dir)).map_err(scene_error)?;
    let setup = spec.build(&scene).map_err(scene_error)?;
    let check = Scene::from_json(check_scene_json)
        .and_then(|s| towcable::ensemble::CheckRun::from_scene(&s))
        .map_err(scene_error)?;
    if runs == 0 {
        return Err(scene_error(RustSceneError::Invalid { path: "runs".into(), reason: "must be at least 1".into() }));
    }
    // The runs' array is judged against the nominal world's new line, as the plan's check.
    let lines = towcable::plan::goal_lines(&setup.problem)
        .map_err(|e| PyValueError::new_err(format!("the problem's steady tows: {e}")))?;
    let out = py.allow_threads(move || {
        let outcomes = towcable::ensemble::run_ensemble(
            &setup,
            &check,
            &lines,
            &setup.uncertainty,
            seed,
            runs,
            towcable::ensemble::Shard::WHOLE,
            &|| true,
        );
        let summary = towcable::ensemble::EnsembleSummary::of(&outcomes);
        let title = spec.name.clone().unwrap_or_else(|| "towcable ensemble".into());
        let flight = report::EnsembleFlight { setup: &setup, check: &check, lines: &lines, seed };
        let page = Report::ensemble_flown(&title, &outcomes, &summary, &flight);
        json!({"summary": summary, "runs": outcomes, "report_html": report::html(&page)})
    });
    Ok(out.to_string())
}

/// The problem built, and the plan (plan.json's content) with the bands it was planned to.
fn closed_loop_inputs(
    problem_json: &str,
    base_dir: &str,
    plan_json: &str,
) -> PyResult<(towcable::plan::PlanSetup, towcable::plan::Plan, towcable::plan::Bands)> {
    let (spec, scene) = ProblemSpec::from_json(problem_json, Path::new(base_dir)).map_err(scene_error)?;
    let setup = spec.build(&scene).map_err(scene_error)?;
    if setup.control.is_none() {
        return Err(scene_error(RustSceneError::Invalid {
            path: "control".into(),
            reason: "the problem has no `control` object: nothing to fly closed loop".into(),
        }));
    }
    let v: serde_json::Value =
        serde_json::from_str(plan_json).map_err(|e| PyValueError::new_err(format!("plan: not JSON: {e}")))?;
    let plan = output::plan_from_json(&v).map_err(|e| PyValueError::new_err(format!("plan: {e}")))?;
    let bands =
        output::planned_bands_from_json(&v, &setup.problem).map_err(|e| PyValueError::new_err(format!("plan: {e}")))?;
    Ok((setup, plan, bands))
}

/// One closed-loop run (as `towcable fly`): the plan (plan.json's content) flown by the
/// problem's controller in the nominal world, or in world `world` of the ensemble with `seed`.
#[pyfunction]
#[pyo3(signature = (problem_json, base_dir, plan_json, world, seed))]
fn fly(
    py: Python<'_>,
    problem_json: &str,
    base_dir: &str,
    plan_json: &str,
    world: Option<usize>,
    seed: u64,
) -> PyResult<String> {
    let (setup, plan, bands) = closed_loop_inputs(problem_json, base_dir, plan_json)?;
    let sample = match world {
        Some(n) => setup.uncertainty.sample(seed, n),
        None => towcable::uncertainty::Sample::nominal(),
    };
    let flying = towcable::control::FlyWorld { sample, seed, run: world.unwrap_or(0) };
    let title = serde_json::from_str::<Value>(problem_json)
        .ok()
        .and_then(|v| v["name"].as_str().map(str::to_owned))
        .unwrap_or_else(|| "towcable fly".into());
    let out = py.allow_threads(move || {
        towcable::control::fly(&setup, &plan, &bands, &flying, &|_| false).map(|o| {
            let s = &o.series;
            let col = |f: &dyn Fn(&towcable::control::FlownSample) -> f64| s.iter().map(f).collect::<Vec<_>>();
            let series = json!({
                "t_s": col(&|x| x.t),
                "x_m": col(&|x| x.x),
                "y_m": col(&|x| x.y),
                "heading_deg": col(&|x| x.heading_deg),
                "speed_m_s": col(&|x| x.speed_m_s),
                "est_x_m": col(&|x| x.est_x),
                "est_y_m": col(&|x| x.est_y),
                "est_drag_scale": col(&|x| x.est_drag_scale),
                "ordered_speed_m_s": col(&|x| x.ordered.speed_m_s),
                "ordered_turn_rate_deg_s": col(&|x| x.ordered.turn_rate_deg_s),
                "deepest_m": col(&|x| x.deepest_m),
                "shallowest_m": col(&|x| x.shallowest_m),
                "tow_tension_n": col(&|x| x.tow_tension_n),
            });
            let mut series = series;
            if s.first().is_some_and(|x| x.scope_m.is_some()) {
                series["scope_m"] = col(&|x| x.scope_m.unwrap_or(f64::NAN)).into();
                series["ordered_winch_m_s"] = col(&|x| x.ordered.winch_m_s.unwrap_or(f64::NAN)).into();
            }
            let page = Report::fly(&title, &o, &setup.problem);
            json!({"summary": o, "series": series, "report_html": report::html(&page)})
        })
    });
    out.map(|v| v.to_string()).map_err(PyValueError::new_err)
}

/// A survey (as `towcable survey`): every line change planned in the current of its hour and
/// checked; survey.json's content, the route's waypoints and the helm's columns; with `out_dir`
/// every file `towcable survey` writes, written there too.
#[pyfunction]
#[pyo3(signature = (survey_json, base_dir, out_dir))]
fn survey(py: Python<'_>, survey_json: &str, base_dir: &str, out_dir: Option<String>) -> PyResult<String> {
    use towcable::survey::{plan_best, plan_survey, route::Route, survey_json as summary, write_survey, Order};
    let s = towcable::scene::survey::SurveySpec::from_json(survey_json, Path::new(base_dir)).map_err(scene_error)?;
    let out = py.allow_threads(move || -> Result<Value, String> {
        let o = match s.order {
            Order::Given => plan_survey(&s, &s.given_order(), &mut (), &|| false)?,
            Order::Best => plan_best(&s, &mut (), &|| false)?,
        };
        if let Some(dir) = out_dir {
            let dir = Path::new(&dir);
            std::fs::create_dir_all(dir).and_then(|_| write_survey(dir, &s, &o)).map_err(|e| format!("writing {}: {e}", dir.display()))?;
        }
        let route = Route::of(&s, &o);
        Ok(json!({"summary": summary(&s, &o), "waypoints": route.waypoints, "helm": columns(&route.helm)}))
    });
    out.map(|v| v.to_string()).map_err(PyValueError::new_err)
}

/// A closed-loop ensemble (as `towcable ensemble --closed-loop`): this shard's runs.
#[pyfunction]
#[pyo3(signature = (problem_json, base_dir, plan_json, runs, seed, shard_index, shard_count))]
#[allow(clippy::too_many_arguments)]
fn ensemble_closed_loop(
    py: Python<'_>,
    problem_json: &str,
    base_dir: &str,
    plan_json: &str,
    runs: usize,
    seed: u64,
    shard_index: usize,
    shard_count: usize,
) -> PyResult<String> {
    let (setup, plan, bands) = closed_loop_inputs(problem_json, base_dir, plan_json)?;
    if runs == 0 {
        return Err(scene_error(RustSceneError::Invalid { path: "runs".into(), reason: "must be at least 1".into() }));
    }
    let shard = towcable::ensemble::Shard::parse(&format!("{shard_index}/{shard_count}"))
        .map_err(|e| PyValueError::new_err(format!("shard: {e}")))?;
    let out = py.allow_threads(move || {
        let outcomes = towcable::ensemble::run_closed_loop_ensemble(
            &setup,
            &plan,
            &bands,
            &setup.uncertainty,
            seed,
            runs,
            shard,
            &|| true,
        );
        let summary = towcable::ensemble::EnsembleSummary::of(&outcomes);
        // A closed-loop run is the controller's: the page shows the envelopes, no run flown again.
        let page = Report::ensemble("towcable closed-loop ensemble", &outcomes, &summary, &setup.problem, None);
        json!({"summary": summary, "runs": outcomes, "report_html": report::html(&page)})
    });
    Ok(out.to_string())
}

/// The Rust core of the towcable package.
#[pymodule]
fn _towcable(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add_function(wrap_pyfunction!(steady, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(ensemble, m)?)?;
    m.add_function(wrap_pyfunction!(fly, m)?)?;
    m.add_function(wrap_pyfunction!(ensemble_closed_loop, m)?)?;
    m.add_function(wrap_pyfunction!(survey, m)?)?;
    Ok(())
}
