//! A plan's files: plan.json, verification.json, iterations.csv, plan.svg, check-scene.json,
//! helm.csv, report.html, and with the problem's origin plan.gpx and plan.geojson.

use std::path::Path;

use crate::plan::{export, Outcome, PlanSetup};
use crate::scene::ProblemSpec;
use crate::scene::Scene;

/// The files every plan writes (with an origin, also [`ORIGIN_FILES`]).
pub const PLAN_FILES: [&str; 7] =
    ["plan.json", "verification.json", "iterations.csv", "plan.svg", "check-scene.json", "helm.csv", "report.html"];

/// The files a plan writes when its problem has an origin.
pub const ORIGIN_FILES: [&str; 2] = ["plan.gpx", "plan.geojson"];

/// Writes the plan of `outcome` (of `spec` and its `scene`, set up as `setup`) into `dir`;
/// `wall_time_s` is what planning and checking took.
pub fn write_plan(
    dir: &Path,
    outcome: &Outcome,
    setup: &PlanSetup,
    spec: &ProblemSpec,
    scene: &Scene,
    wall_time_s: f64,
) -> std::io::Result<()> {
    let (p, check) = (&outcome.plan, &outcome.check);
    super::write_json(&dir.join("plan.json"), &super::plan_json(outcome, setup, wall_time_s))?;
    super::write_json(&dir.join("verification.json"), &serde_json::to_value(check).unwrap_or_default())?;
    super::write_iterations(&dir.join("iterations.csv"), &outcome.rounds)?;
    std::fs::write(dir.join("plan.svg"), super::plan_plot(p, check, &setup.problem.bands))?;
    let replay = spec.replay_scene(scene, p, check.time_step_s);
    super::write_json(&dir.join("check-scene.json"), &serde_json::to_value(&replay).unwrap_or_default())?;
    export::write_helm(&dir.join("helm.csv"), &export::helm_samples(p, setup.origin.as_ref()))?;
    let title = spec.name.as_deref().unwrap_or("towcable plan");
    super::report::write(dir, &super::report::Report::plan(title, p, check, &setup.problem.bands))?;
    if let Some(origin) = &setup.origin {
        let name = spec.name.as_deref().unwrap_or("towcable plan");
        export::write_gpx(&dir.join("plan.gpx"), p, origin, name)?;
        export::write_geojson(&dir.join("plan.geojson"), p, origin, name)?;
    }
    Ok(())
}

/// The bands a plan was planned to (plan.json's `planned_bands`: the problem's, tightened by
/// the rounds where a check missed), on `problem`'s nodes; the problem's if the file has none.
pub fn read_planned_bands(path: &Path, problem: &crate::plan::PlanProblem) -> Result<crate::plan::Bands, String> {
    planned_bands_from_json(&read_json(path)?, problem).map_err(|e| format!("{}: {e}", path.display()))
}

fn read_json(path: &Path) -> Result<serde_json::Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))
}

/// [`read_planned_bands`] of plan.json's content.
pub fn planned_bands_from_json(
    v: &serde_json::Value,
    problem: &crate::plan::PlanProblem,
) -> Result<crate::plan::Bands, String> {
    let b = &v["planned_bands"];
    let mut bands = problem.bands.clone();
    if let (Some(shallow), Some(deep)) = (b["depth_m"][0].as_f64(), b["depth_m"][1].as_f64()) {
        if shallow.partial_cmp(&deep) != Some(std::cmp::Ordering::Less) {
            return Err("`planned_bands.depth_m` needs shallow < deep".into());
        }
        bands.depth_m = crate::plan::DepthBand { shallow, deep };
    }
    if let Some(t) = b["max_tow_tension_n"].as_f64() {
        bands.max_tow_tension_n = t;
    }
    if let Some(t) = b["min_tension_n"].as_f64() {
        bands.min_tension_n = t;
    }
    Ok(bands)
}

/// A plan read back from its plan.json (what `towcable fly` and a closed-loop ensemble
/// start from): its status, knots, schedule, lines and prediction. Refused, naming the
/// field, if a field is missing or the knots do not line up.
pub fn read_plan(path: &Path) -> Result<crate::plan::Plan, String> {
    plan_from_json(&read_json(path)?).map_err(|e| format!("{}: {e}", path.display()))
}

/// [`read_plan`] of plan.json's content.
pub fn plan_from_json(v: &serde_json::Value) -> Result<crate::plan::Plan, String> {
    use crate::plan::{DepthRange, GoalLines, Plan, PlanStatus, Smoothness};
    let bad = |field: &str, why: &str| format!("`{field}` {why}");
    let numbers = |field: &str, v: &serde_json::Value| -> Result<Vec<f64>, String> {
        v.as_array()
            .ok_or_else(|| bad(field, "must be an array of numbers"))?
            .iter()
            .map(|x| x.as_f64().ok_or_else(|| bad(field, "must be an array of numbers")))
            .collect()
    };
    let status = match v["status"].as_str() {
        Some("converged") => PlanStatus::Converged,
        Some("stalled") => PlanStatus::Stalled,
        Some("iteration_limit") => PlanStatus::IterationLimit,
        Some("infeasible") => PlanStatus::Infeasible,
        _ => return Err(bad("status", "must be converged, stalled, iteration_limit or infeasible")),
    };
    let t = numbers("t_s", &v["t_s"])?;
    let knots = v["vessel"].as_array().ok_or_else(|| bad("vessel", "must be an array of knots"))?;
    if t.len() < 2
        || knots.len() != t.len()
        || t.windows(2).any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(bad("t_s", "needs at least two increasing times, one per knot of `vessel`"));
    }
    let mut vessel = Vec::with_capacity(t.len());
    let mut turn_rate = Vec::with_capacity(t.len());
    // The winch's scope and rate, on every knot when the plan commands it.
    let mut scope = Vec::new();
    for (k, knot) in knots.iter().enumerate() {
        let f = |name: &str| {
            knot[name]
                .as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(&format!("vessel[{k}].{name}"), "must be a number"))
        };
        vessel.push([f("x_m")?, f("y_m")?, f("heading_deg")?, f("speed_m_s")?]);
        turn_rate.push(f("turn_rate_deg_s")?);
        if !knot["scope_m"].is_null() || !scope.is_empty() {
            scope.push([f("scope_m")?, f("winch_m_s")?]);
        }
    }
    let controls = match v["controls"].as_array() {
        Some(c) => c
            .iter()
            .map(|c| {
                let f = |name: &str| c[name].as_f64().unwrap_or(0.0);
                [f("turn_accel_deg_s2"), f("accel_m_s2"), f("winch_accel_m_s2")]
            })
            .collect(),
        None => Vec::new(),
    };
    let l = &v["lines"];
    let num = |x: &serde_json::Value, field: &str| x.as_f64().ok_or_else(|| bad(field, "must be a number"));
    let lines = GoalLines {
        vessel_offset_m: num(&l["vessel_offset_m"], "lines.vessel_offset_m")?,
        array_offset_m: num(&l["array_offset_m"], "lines.array_offset_m")?,
        feather_m: [num(&l["feather_m"][0], "lines.feather_m")?, num(&l["feather_m"][1], "lines.feather_m")?],
    };
    let p = &v["predicted"];
    let deep = numbers("predicted.depth_deepest_m", &p["depth_deepest_m"]).unwrap_or_default();
    let shallow = numbers("predicted.depth_shallowest_m", &p["depth_shallowest_m"]).unwrap_or_default();
    let speeds: Vec<f64> = vessel.iter().map(|v| v[3]).collect();
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    Ok(Plan {
        status,
        smoothness: Smoothness::of(&turn_rate, &speeds, dt),
        t,
        vessel,
        turn_rate,
        controls,
        scope,
        infeasible: None,
        least_time_s: v["least_time_s"].as_f64(),
        slack: None,
        depth_range: deep.iter().zip(&shallow).map(|(d, s)| DepthRange { deepest: *d, shallowest: *s }).collect(),
        tow_tension: numbers("predicted.tow_tension_n", &p["tow_tension_n"]).unwrap_or_default(),
        min_tension: Vec::new(),
        scenarios: Vec::new(),
        lines,
        iterations: Vec::new(),
        violation: v["violation"].as_f64().unwrap_or(0.0),
        states: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plan's files are among the files a new run clears, so a directory never mixes two
    /// plans' results.
    #[test]
    fn a_plans_files_are_cleared_by_a_new_run() {
        for f in PLAN_FILES.iter().chain(&ORIGIN_FILES) {
            assert!(super::super::RUN_FILES.contains(f), "{f} is not in RUN_FILES");
        }
    }
}
