//! `towcable study reduced PROBLEM`: plan with the reduced model, then check the plan with the
//! reduced model and with the complete one on the same check grid, and report the margins the
//! complete model takes away; and plan with each model, each plan checked with the complete
//! model, to say what each costs (maneuver time, planning time, margins).

use crate::model::Effect;
use serde::Serialize;

use super::StudyError;
use crate::plan::verify::CheckSeries;
use crate::plan::{plan_with_rounds, RoundObserver, Verification};
use crate::scene::{PlanningEffects, ProblemSpec};
use crate::scene::{Scene, SceneError};

/// Margins of one check: positive means inside the band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Margins {
    /// Band bottom minus the deepest depth, m.
    pub deep_m: f64,
    /// Shallowest depth minus the band top, m.
    pub shallow_m: f64,
    /// Least tension minus the floor, N.
    pub least_tension_n: f64,
    /// Tow-tension limit minus the highest tow tension, N.
    pub tow_tension_n: f64,
}

impl Margins {
    fn of(v: &Verification, spec: &ProblemSpec) -> Self {
        Self {
            deep_m: v.depth_margin_deep_m,
            shallow_m: v.depth_margin_shallow_m,
            least_tension_n: v.min_tension_n - spec.constraints.min_tension_n.unwrap_or(f64::NAN),
            tow_tension_n: spec.constraints.max_tow_tension_n - v.max_tow_tension_n,
        }
    }
}

/// The plan one model made, checked with the complete model.
#[derive(Clone, Debug, Serialize)]
pub struct ModelPlan {
    /// `"reduced"` or `"complete"`.
    pub model: &'static str,
    /// The planning model's effects.
    pub effects: Vec<String>,
    /// How the plan ended (or why planning failed).
    pub status: String,
    /// Maneuver time, s (`None` if it made no plan).
    pub time_s: Option<f64>,
    /// Wall time of the planning with its rounds and checks, s.
    pub planning_time_s: f64,
    /// Whether the plan verified (its own rounds' complete check).
    pub verified: bool,
    /// Margins on the complete check.
    pub margins: Option<Margins>,
}

/// The plan study's result.
#[derive(Clone, Debug, Serialize)]
pub struct PlanStudy {
    /// Problem name.
    pub problem: String,
    /// The plan's status and maneuver time, s.
    pub status: String,
    /// Maneuver time, s.
    pub time_s: f64,
    /// Check grid.
    pub check_segments: usize,
    /// The planning model's effects (tension and drag, and the scene's added mass and extension).
    pub planning_effects: Vec<String>,
    /// The check with the planning (reduced) model.
    pub reduced: Verification,
    /// The check with every effect.
    pub full: Verification,
    /// Margins with the reduced model.
    pub reduced_margins: Margins,
    /// Margins with the complete model.
    pub full_margins: Margins,
    /// Reduced minus complete: what the complete model takes away (negative: it gives).
    pub lost: Margins,
    /// The reduced check over time.
    pub reduced_series: CheckSeries,
    /// The complete check over time.
    pub full_series: CheckSeries,
    /// Depth band, m.
    pub depth_band_m: [f64; 2],
    /// Tow-tension limit, N.
    pub max_tow_tension_n: f64,
    /// The plan of each model, each checked with the complete model.
    pub models: Vec<ModelPlan>,
}

/// Plans `spec` with the complete model of `complete`, and checks it (in its rounds) with the
/// same model.
fn plan_complete(
    spec: &ProblemSpec,
    scene: &Scene,
    complete: Vec<Effect>,
    observer: &mut dyn RoundObserver,
) -> Result<ModelPlan, StudyError> {
    let mut s = spec.clone();
    s.planning.effects = Some(PlanningEffects::List(complete.clone()));
    s.verification.effects = Some(complete);
    let setup = s.build(scene)?;
    let model = if setup.problem.model.is_full() { "complete" } else { "reduced" };
    let effects = setup.problem.model.effects.iter().map(|e| e.name().to_string()).collect();
    let start = std::time::Instant::now();
    let outcome = plan_with_rounds(&setup, observer);
    let planning_time_s = start.elapsed().as_secs_f64();
    Ok(match outcome {
        Ok(o) => ModelPlan {
            model,
            effects,
            status: o.plan.status.to_string(),
            time_s: Some(o.plan.duration()),
            planning_time_s,
            verified: o.verified(&setup),
            margins: Some(Margins::of(&o.check, spec)),
        },
        Err(e) => ModelPlan {
            model,
            effects,
            status: format!("failed: {e}"),
            time_s: None,
            planning_time_s,
            verified: false,
            margins: None,
        },
    })
}

/// Plans `spec` (with its own rounds and check), then checks the plan with the reduced and the
/// complete model on the problem's check grid.
pub fn run_plan_study(
    spec: &ProblemSpec,
    scene: &Scene,
    observer: &mut dyn RoundObserver,
) -> Result<PlanStudy, StudyError> {
    // The planning model: the scene's effects that the reduced path carries.
    let planning: Vec<Effect> =
        scene.effects.iter().filter(|e| matches!(e, Effect::AddedMass | Effect::Extension)).copied().collect();
    let complete: Vec<Effect> = Effect::OPTIONAL.to_vec();
    let mut reduced_spec = spec.clone();
    reduced_spec.planning.effects = Some(PlanningEffects::List(planning.clone()));
    let setup = reduced_spec.build(scene)?;
    let started = std::time::Instant::now();
    let outcome = plan_with_rounds(&setup, observer)?;
    let reduced_time = started.elapsed().as_secs_f64();
    let plan = &outcome.plan;
    let check = |effects: Vec<Effect>| -> Result<Verification, SceneError> {
        let mut s = spec.clone();
        s.verification.effects = Some(effects);
        let su = s.build(scene)?;
        Ok(su.check_in(plan, &su.check_model))
    };
    let reduced = check(planning.clone())?;
    let full = check(complete.clone())?;
    let (reduced_series, full_series) = (reduced.series.clone(), full.series.clone());
    let (rm, fm) = (Margins::of(&reduced, spec), Margins::of(&full, spec));
    let reduced_plan = ModelPlan {
        model: "reduced",
        effects: setup.problem.model.effects.iter().map(|e| e.name().to_string()).collect(),
        status: plan.status.to_string(),
        time_s: Some(plan.duration()),
        planning_time_s: reduced_time,
        verified: full.passed && plan.feasible(&setup.problem.scp),
        margins: Some(fm),
    };
    let models = vec![reduced_plan, plan_complete(spec, scene, complete, observer)?];
    Ok(PlanStudy {
        problem: spec.name.clone().unwrap_or_else(|| "problem".into()),
        status: match &plan.infeasible {
            Some(miss) => format!("{} ({miss})", plan.status),
            None => plan.status.to_string(),
        },
        time_s: plan.duration(),
        check_segments: setup.check_segments,
        planning_effects: planning.iter().map(|e| e.name().to_string()).collect(),
        lost: Margins {
            deep_m: rm.deep_m - fm.deep_m,
            shallow_m: rm.shallow_m - fm.shallow_m,
            least_tension_n: rm.least_tension_n - fm.least_tension_n,
            tow_tension_n: rm.tow_tension_n - fm.tow_tension_n,
        },
        reduced,
        full,
        reduced_margins: rm,
        full_margins: fm,
        reduced_series,
        full_series,
        depth_band_m: spec.constraints.depth_band_m,
        max_tow_tension_n: spec.constraints.max_tow_tension_n,
        models,
    })
}

impl PlanStudy {
    /// The margins as CSV: one row per check, and the difference.
    pub fn csv(&self) -> String {
        let mut out = String::from("check,passed,deep_margin_m,shallow_margin_m,least_tension_margin_n,tow_tension_margin_n,array_off_line_m\n");
        for (name, m, v) in [
            ("reduced", &self.reduced_margins, Some(&self.reduced)),
            ("all effects", &self.full_margins, Some(&self.full)),
            ("lost", &self.lost, None),
        ] {
            out.push_str(&format!(
                "{name},{},{:.4},{:.4},{:.3},{:.3},{}\n",
                v.map(|v| v.passed.to_string()).unwrap_or_default(),
                m.deep_m,
                m.shallow_m,
                m.least_tension_n,
                m.tow_tension_n,
                v.map(|v| format!("{:.3}", v.array_off_line_m)).unwrap_or_default()
            ));
        }
        out
    }

    /// The report for a person.
    pub fn markdown(&self) -> String {
        let row = |name: &str, m: &Margins, v: Option<&Verification>| {
            // No floor: no least-tension margin.
            let floor = if m.least_tension_n.is_finite() { format!("{:.1}", m.least_tension_n) } else { "-".into() };
            format!(
                "| {name} | {} | {:.2} | {:.2} | {floor} | {:.0} | {} |\n",
                v.map(|v| if v.passed { "yes" } else { "no" }).unwrap_or(""),
                m.deep_m,
                m.shallow_m,
                m.tow_tension_n,
                v.map(|v| format!("{:.2}", v.array_off_line_m)).unwrap_or_default()
            )
        };
        let mut out = format!(
            "# Planned with the reduced model, checked with both: {}\n\nPlan: {}, {:.1} s. Checks on {} segments; \
             the reduced model is tension and drag{}. Margins are positive inside the bands.\n\n| check | passed | deep margin (m) | shallow margin (m) | least-tension margin (N) | tow-tension margin (N) | array off the line (m) |\n|---|---|---|---|---|---|---|\n",
            self.problem,
            self.status,
            self.time_s,
            self.check_segments,
            if self.planning_effects.is_empty() { String::new() } else { format!(" with {}", self.planning_effects.join(", ")) }
        );
        out.push_str(&row("reduced model", &self.reduced_margins, Some(&self.reduced)));
        out.push_str(&row("every effect", &self.full_margins, Some(&self.full)));
        out.push_str(&row("lost to the complete model", &self.lost, None));
        out.push_str(
            "\n## Planned with each model, checked with the complete model\n\n| planning model | status | maneuver (s) | planning (s) | verified | deep margin (m) | shallow margin (m) | tow-tension margin (N) |\n|---|---|---|---|---|---|---|---|\n",
        );
        for m in &self.models {
            let g = |f: fn(&Margins) -> f64, digits: usize| {
                m.margins.as_ref().map(|x| format!("{:.*}", digits, f(x))).unwrap_or_else(|| "-".into())
            };
            out.push_str(&format!(
                "| {} ({}) | {} | {} | {:.1} | {} | {} | {} | {} |\n",
                m.model,
                m.effects.join(", "),
                m.status,
                m.time_s.map(|t| format!("{t:.1}")).unwrap_or_else(|| "-".into()),
                m.planning_time_s,
                if m.verified { "yes" } else { "no" },
                g(|x| x.deep_m, 2),
                g(|x| x.shallow_m, 2),
                g(|x| x.tow_tension_n, 0),
            ));
        }
        out
    }

    /// The section's shallowest and deepest node and the tow tension through the maneuver, both
    /// checks, with the bands.
    pub fn svg(&self) -> String {
        use crate::output::plot::{svg, Band, Panel, Series};
        let pts = |c: &CheckSeries, v: &[f64]| c.t.iter().copied().zip(v.iter().copied()).collect::<Vec<_>>();
        let line = |label: &str, c: &CheckSeries, v: &[f64], color: &'static str, dashed: bool| Series {
            label: label.into(),
            points: pts(c, v),
            color,
            dashed,
        };
        svg(
            &[
                Panel {
                    title: "The section's depth range through the planned maneuver".into(),
                    x_label: "time (s)".into(),
                    y_label: "depth (m)".into(),
                    series: vec![
                        line(
                            "reduced model",
                            &self.reduced_series,
                            &self.reduced_series.shallowest_m,
                            "#1f77b4",
                            false,
                        ),
                        line("every effect", &self.full_series, &self.full_series.shallowest_m, "#d62728", true),
                        line("", &self.reduced_series, &self.reduced_series.deepest_m, "#1f77b4", false),
                        line("", &self.full_series, &self.full_series.deepest_m, "#d62728", true),
                    ],
                    bands: vec![
                        Band { value: self.depth_band_m[0], label: "band top".into(), color: "#444" },
                        Band { value: self.depth_band_m[1], label: "band bottom".into(), color: "#444" },
                    ],
                    y_down: true,
                    ..Default::default()
                },
                Panel {
                    title: "Tow tension".into(),
                    x_label: "time (s)".into(),
                    y_label: "tension (N)".into(),
                    series: vec![
                        line(
                            "reduced model",
                            &self.reduced_series,
                            &self.reduced_series.tow_tension_n,
                            "#1f77b4",
                            false,
                        ),
                        line("every effect", &self.full_series, &self.full_series.tow_tension_n, "#d62728", true),
                    ],
                    bands: vec![Band { value: self.max_tow_tension_n, label: "limit".into(), color: "#444" }],
                    ..Default::default()
                },
            ],
            2,
        )
    }
}
