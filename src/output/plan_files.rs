//! A plan's files: plan.json, verification.json, iterations.csv, plan.svg, check-scene.json,
//! helm.csv, and with the problem's origin plan.gpx and plan.geojson.

use std::path::Path;

use crate::plan::{export, Outcome, PlanSetup};
use crate::scene::ProblemSpec;
use crate::scene::Scene;

/// The files every plan writes (with an origin, also [`ORIGIN_FILES`]).
pub const PLAN_FILES: [&str; 6] =
    ["plan.json", "verification.json", "iterations.csv", "plan.svg", "check-scene.json", "helm.csv"];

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
    if let Some(origin) = &setup.origin {
        let name = spec.name.as_deref().unwrap_or("towcable plan");
        export::write_gpx(&dir.join("plan.gpx"), p, origin, name)?;
        export::write_geojson(&dir.join("plan.geojson"), p, origin, name)?;
    }
    Ok(())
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
