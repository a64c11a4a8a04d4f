//! Problem files for the planner: reading, validation with JSON paths, and the build into the
//! typed core values of a planning run, a [`PlanSetup`] (the file's serde types are in
//! [`super::problem`]). Documented in docs/problems.md.

use std::path::Path;

use super::checks::invalid;
use super::problem::{ObjectiveKind, PlanningEffects, PlanningScenarios, ProblemSpec, SceneRef};
use super::uncertainty::{ScenarioSpec, Uncertainty};
use super::{Overrides, Scene, SceneError};
use crate::disc::Grid;
use crate::model::{CableModel, Effect};
use crate::plan::{
    self, Bands, CornerWorld, DepthBand, Goal, Objective, PlanProblem, PlanSetup, ScpSettings, VesselLimits,
};

/// The objective's settings as the planner takes them (named: three of them are numbers).
struct ObjectiveSettings {
    objective: Objective,
    turn_accel_weight: f64,
    smoothing_budget: f64,
    speed_variation_weight: f64,
}

impl ProblemSpec {
    /// The check as a scene file: the check's cable, grid and effects, the vessel following the
    /// plan's positions and velocities, over the plan's duration at time step `dt`. Simulating
    /// it (`towcable simulate`, or any study) replays the check.
    pub fn replay_scene(&self, scene: &Scene, plan: &plan::Plan, dt: f64) -> Scene {
        let mut s = scene.clone();
        // Written elsewhere: a schema path relative to the problem would point nowhere.
        s.schema = None;
        if let Some(e) = &self.verification.effects {
            s.effects = e.clone();
        }
        s.name = Some(format!("{} (planned maneuver)", self.name.as_deref().unwrap_or("plan")));
        s.description = Some("The plan's check: written by towcable plan.".into());
        s.discretisation.segments = Some(self.check_segments());
        s.discretisation.nodes = None;
        s.discretisation.segment_length_m = None;
        s.discretisation.time_step_s = dt;
        // The check runs at fixed steps (docs/problems.md), and so does its replay.
        s.discretisation.adaptive = None;
        s.discretisation.duration_s = plan.duration();
        s.discretisation.output_interval_s = Some((plan.duration() / 20.0).max(dt));
        s.tow_point.start = None;
        // The replay starts when the maneuver does: the current's clock.
        if let Some(t) = self.origin.as_ref().and_then(|o| o.time_utc.clone()) {
            s.start_utc = Some(t);
        }
        s.tow_point.legs = Vec::new();
        s.tow_point.series = None;
        s.tow_point.knots = Some(
            plan.knots()
                .iter()
                .enumerate()
                .map(|(i, k)| super::KnotSpec {
                    t_s: k.t,
                    x_m: k.x,
                    y_m: k.y,
                    heading_deg: k.psi.to_degrees(),
                    speed_m_s: k.v,
                    turn_rate_deg_s: k.r.to_degrees(),
                    scope_m: plan.scope.get(i).map(|s| s[0]),
                    winch_m_s: plan.scope.get(i).map(|s| s[1]),
                })
                .collect(),
        );
        s
    }

    /// Reads and validates a problem file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<(ProblemSpec, Scene), SceneError> {
        let p = path.as_ref();
        Self::from_json(&super::read_capped(p)?, p.parent().unwrap_or(Path::new(".")))
    }

    /// Parses a problem from JSON text; a scene given by path is read relative to `base`.
    pub fn from_json(text: &str, base: &Path) -> Result<(ProblemSpec, Scene), SceneError> {
        let spec: ProblemSpec = super::parse_document(text)?;
        let scene = match &spec.scene {
            SceneRef::Inline(s) => (**s).clone(),
            SceneRef::Path(rel) => Scene::from_file(base.join(rel)).map_err(|e| invalid("scene", format!("{e}")))?,
        };
        Ok((spec, scene))
    }

    /// Builds the planning problem and the check: every field validated (naming its path in
    /// the problem file), the planning, check and scenario models built from the scene.
    pub fn build(&self, scene: &Scene) -> Result<PlanSetup, SceneError> {
        self.validate_settings()?;
        let winch = self.winch(scene)?;
        let origin = match &self.origin {
            None => None,
            Some(o) => {
                let mut origin = o.build().map_err(|(field, reason)| invalid(format!("origin.{field}"), reason))?;
                // Without its own time the maneuver starts when the scene's run does.
                if let (None, Some(start)) = (&o.time_utc, scene.start_utc(None).ok().flatten()) {
                    origin.start = start;
                }
                Some(origin)
            }
        };
        let planning = self.planning_overrides(scene);
        let setup = scene.build_with(&planning).map_err(|e| self.planning_error(e))?;
        let scenarios = self.worlds(self.planning.scenarios.listed(), &setup.model)?;
        let ObjectiveSettings { objective, turn_accel_weight, smoothing_budget, speed_variation_weight } =
            self.objective()?;
        self.validate_goal_and_limits()?;
        let bands = self.bands(&setup.model)?;
        let start = setup.motion.state(0.0);
        self.validate_start(&start)?;
        let scp_default = ScpSettings::default();
        let problem = PlanProblem {
            model: setup.model.clone(),
            segments: self.planning.segments,
            steps: self.planning.steps,
            time_s: [self.horizon.min_s, self.horizon.max_s],
            start,
            goal: Goal {
                heading_deg: self.goal.heading_deg,
                offset_m: self.goal.offset_m,
                speed_m_s: self.goal.speed_m_s,
                steady_tol: self.goal.steady_tol,
                array_on_line_m: self.goal.array_on_line_m,
                steady_depth_m: self.goal.steady_depth_m,
            },
            limits: VesselLimits {
                speed_m_s: self.limits.speed_m_s,
                turn_rate_deg_s: self.limits.turn_rate_deg_s,
                accel_m_s2: self.limits.accel_m_s2,
                turn_accel_deg_s2: self.limits.turn_accel_deg_s2,
            },
            bands,
            objective,
            turn_accel_weight,
            smoothing_budget,
            speed_variation_weight,
            scp: ScpSettings {
                max_iterations: self.scp.max_iterations.unwrap_or(scp_default.max_iterations),
                total_iterations: None,
                violation_tol: self.scp.violation_tol.unwrap_or(scp_default.violation_tol),
                step_tol: self.scp.step_tol.unwrap_or(scp_default.step_tol),
                penalty: self.scp.penalty.unwrap_or(scp_default.penalty),
                trust_weight: self.scp.trust_weight.unwrap_or(scp_default.trust_weight),
                trust_region: scp_default.trust_region.clone(),
            },
            scenarios,
            restart: None,
            winch,
        };
        problem.scp.validate().map_err(|(field, reason)| invalid(format!("scp.{field}"), reason))?;
        let checking = self.check_overrides();
        let check = scene.build_with(&checking).map_err(|e| self.check_error(e))?;
        let uncertainty = self.uncertainty.clone().unwrap_or_default().validate("uncertainty")?;
        let check_scenarios = self.worlds(self.planning.scenarios.listed(), &check.model)?;
        let worlds = [&problem.model, &check.model];
        let (corners, complete) =
            self.corners_and_complete(&uncertainty, &start, scene, planning, &checking, worlds)?;
        let control = self.control(&problem)?;
        Ok(PlanSetup {
            problem,
            check_model: check.model,
            check_segments: self.check_segments(),
            check_dt: self.verification.time_step_s,
            check_rho_infinity: check.settings.rho_infinity,
            starts: self.planning.starts.unwrap_or(1),
            rounds: self.verification.rounds,
            margin_m: self.verification.margin_m,
            origin,
            uncertainty,
            complete,
            check_scenarios,
            corners,
            control,
        })
    }

    /// The line speeds (`goal.line_speed_m_s`) and the `control` object.
    fn control(&self, problem: &PlanProblem) -> Result<Option<crate::control::Control>, SceneError> {
        let [min, max] = self.limits.speed_m_s;
        let line_speed_m_s = match self.goal.line_speed_m_s {
            None => [self.goal.speed_m_s; 2],
            Some([lo, hi]) if !(lo > 0.0 && lo <= hi && hi.is_finite()) => {
                return Err(invalid("goal.line_speed_m_s", format!("needs 0 < low <= high, finite; got [{lo}, {hi}]")))
            }
            Some([lo, hi]) if lo < min || hi > max => {
                return Err(invalid(
                    "goal.line_speed_m_s",
                    format!("[{lo}, {hi}] m/s leaves the vessel's speed limits, limits.speed_m_s = [{min}, {max}]"),
                ))
            }
            Some(range) => range,
        };
        let Some(spec) = &self.control else { return Ok(None) };
        if !problem.model.current.is_steady() {
            return Err(invalid(
                "control",
                "the closed loop flies a steady current only: this scene's current changes in time (water.tide or water.current_table)",
            ));
        }
        let grid = Grid::new(&problem.model, problem.segments);
        let [first, last] = problem.bands.depth_nodes;
        let cx = super::control::ControlContext { section_m: [grid.s[first], grid.s[last]], line_speed_m_s };
        spec.validate(&cx).map(Some)
    }

    /// The check grid's segments: `verification.segments`, by default four times the
    /// planning grid's.
    pub fn check_segments(&self) -> usize {
        self.verification.segments.unwrap_or(4 * self.planning.segments)
    }

    /// The planning grid and the planning model's effects.
    fn planning_overrides(&self, scene: &Scene) -> Overrides {
        let complete_only = [Effect::Bending, Effect::Torsion, Effect::RotaryInertia];
        let effects = match &self.planning.effects {
            None => None,
            Some(PlanningEffects::List(l)) => Some(l.clone()),
            Some(PlanningEffects::Auto) => {
                Some(scene.effects.iter().copied().filter(|e| !complete_only.contains(e)).collect())
            }
        };
        Overrides { segments: Some(self.planning.segments), effects, start_utc: self.start_utc(), ..Default::default() }
    }

    /// The maneuver's start in UTC, when `origin.time_utc` gives it (validated in `build`).
    fn start_utc(&self) -> Option<time::OffsetDateTime> {
        let text = self.origin.as_ref()?.time_utc.as_ref()?;
        super::current::utc("origin.time_utc", text).ok()
    }

    /// The check grid and the check's effects.
    fn check_overrides(&self) -> Overrides {
        Overrides {
            segments: Some(self.check_segments()),
            effects: self.verification.effects.clone(),
            start_utc: self.start_utc(),
            ..Default::default()
        }
    }

    /// A scene's error as a path of this file: inside an inline scene `scene.<path>`; in a
    /// scene file, `scene` with the file and its field named in the reason.
    fn scene_error(&self, e: SceneError) -> SceneError {
        match (e, &self.scene) {
            (SceneError::Invalid { path, reason }, SceneRef::Inline(_)) => {
                SceneError::Invalid { path: format!("scene.{path}"), reason }
            }
            (SceneError::Invalid { path, reason }, SceneRef::Path(rel)) => {
                SceneError::Invalid { path: "scene".into(), reason: format!("{rel}: field `{path}`: {reason}") }
            }
            (other, _) => other,
        }
    }

    /// An error building the planning scene: the grid and the effects are this file's
    /// `planning` settings, the rest the scene's.
    fn planning_error(&self, e: SceneError) -> SceneError {
        match e {
            SceneError::Invalid { path, reason } if path.starts_with("discretisation.segments") => {
                SceneError::Invalid { path: "planning.segments".into(), reason }
            }
            SceneError::Invalid { path, reason } if path.starts_with("effects") && self.planning.effects.is_some() => {
                SceneError::Invalid { path: format!("planning.{path}"), reason }
            }
            other => self.scene_error(other),
        }
    }

    /// An error building the check scene: the grid and the effects are this file's
    /// `verification` settings, the rest the scene's.
    fn check_error(&self, e: SceneError) -> SceneError {
        match e {
            SceneError::Invalid { path, reason } if path.starts_with("discretisation.segments") => {
                SceneError::Invalid { path: "verification.segments".into(), reason }
            }
            SceneError::Invalid { path, reason }
                if path.starts_with("effects") && self.verification.effects.is_some() =>
            {
                SceneError::Invalid { path: format!("verification.{path}"), reason }
            }
            other => self.scene_error(other),
        }
    }

    /// Robust planning's worlds, each `base` (the planning or the check model) with its
    /// scenario's changes.
    fn worlds(&self, specs: &[ScenarioSpec], base: &CableModel) -> Result<Vec<plan::Scenario>, SceneError> {
        let mut out = Vec::with_capacity(specs.len());
        for (i, sc) in specs.iter().enumerate() {
            sc.validate(&format!("planning.scenarios[{i}]"))?;
            let model = sc.sample().world(base);
            out.push(plan::Scenario { name: sc.name.clone().unwrap_or_else(|| format!("scenario {}", i + 1)), model });
        }
        Ok(out)
    }

    /// The objective with its weights and smoothing budget, each validated.
    fn objective(&self) -> Result<ObjectiveSettings, SceneError> {
        let objective = match self.objective.kind {
            ObjectiveKind::MinTime => Objective::MinTime,
            ObjectiveKind::LeastEffort if self.horizon.min_s == self.horizon.max_s => Objective::LeastEffort,
            ObjectiveKind::LeastEffort => {
                return Err(invalid("horizon", "least_effort needs a fixed horizon: min_s == max_s"));
            }
        };
        let turn_accel_weight = self.objective.turn_accel_weight.unwrap_or(plan::TURN_ACCEL_WEIGHT);
        if !(turn_accel_weight >= 0.0 && turn_accel_weight.is_finite()) {
            return Err(invalid("objective.turn_accel_weight", "must be a finite number, zero or more"));
        }
        let smoothing_budget = self.objective.smoothing_budget.unwrap_or(plan::SMOOTHING_BUDGET);
        if !(0.0..=0.5).contains(&smoothing_budget) {
            return Err(invalid("objective.smoothing_budget", "must be a share of the time from 0 to 0.5"));
        }
        let speed_variation_weight = self.objective.speed_variation_weight.unwrap_or(0.0);
        if !(speed_variation_weight >= 0.0 && speed_variation_weight.is_finite()) {
            return Err(invalid(
                "objective.speed_variation_weight",
                "must be a finite number of s per m/s, zero or more",
            ));
        }
        Ok(ObjectiveSettings { objective, turn_accel_weight, smoothing_budget, speed_variation_weight })
    }

    /// The planning, SCP and verification settings, each bounded so that a plan and its
    /// check take a bounded number of iterations and steps.
    fn validate_settings(&self) -> Result<(), SceneError> {
        let pl = &self.planning;
        if !(2..=MAX_PLANNING_SEGMENTS).contains(&pl.segments) {
            return Err(invalid(
                "planning.segments",
                format!("must be 2 to {MAX_PLANNING_SEGMENTS} (got {})", pl.segments),
            ));
        }
        if pl.steps < 4 {
            return Err(invalid("planning.steps", "needs at least 4 steps"));
        }
        if pl.steps > MAX_PLANNING_STEPS {
            return Err(invalid("planning.steps", format!("must be at most {MAX_PLANNING_STEPS} (got {})", pl.steps)));
        }
        if let Some(n) = pl.starts {
            if !(1..=plan::guess::START_SETTLE_LENGTHS.len()).contains(&n) {
                return Err(invalid("planning.starts", format!("must be 1 to 4 (got {n})")));
            }
        }
        if let Some(n) = self.scp.max_iterations {
            if n > MAX_SCP_ITERATIONS {
                return Err(invalid("scp.max_iterations", format!("must be at most {MAX_SCP_ITERATIONS} (got {n})")));
            }
        }
        let h = &self.horizon;
        if !(h.min_s > 0.0 && h.max_s >= h.min_s) {
            return Err(invalid("horizon", "needs 0 < min_s <= max_s"));
        }
        if h.max_s > MAX_HORIZON_S {
            return Err(invalid(
                "horizon.max_s",
                format!("must be at most {MAX_HORIZON_S} s, a day (got {})", h.max_s),
            ));
        }
        let v = &self.verification;
        if let Some(n) = v.segments {
            if n > MAX_CHECK_SEGMENTS {
                return Err(invalid(
                    "verification.segments",
                    format!("must be at most {MAX_CHECK_SEGMENTS} (got {n})"),
                ));
            }
        }
        if let Some(dt) = v.time_step_s {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(invalid(
                    "verification.time_step_s",
                    format!("must be a time step greater than zero, s (got {dt})"),
                ));
            }
            let steps = h.max_s / dt;
            if steps > super::MAX_STEPS {
                return Err(invalid(
                    "verification.time_step_s",
                    format!(
                        "{steps:.3e} check steps over horizon.max_s = {} s; at most {:.0e}",
                        h.max_s,
                        super::MAX_STEPS
                    ),
                ));
            }
        }
        if !(1..=MAX_ROUNDS).contains(&v.rounds) {
            return Err(invalid("verification.rounds", format!("must be 1 to {MAX_ROUNDS} (got {})", v.rounds)));
        }
        if !(v.margin_m >= 0.0 && v.margin_m.is_finite()) {
            return Err(invalid(
                "verification.margin_m",
                format!("must be a finite depth, zero or more, m (got {})", v.margin_m),
            ));
        }
        Ok(())
    }

    /// The goal's and the vessel limits' values.
    fn validate_goal_and_limits(&self) -> Result<(), SceneError> {
        for (field, v) in
            [("goal.array_on_line_m", self.goal.array_on_line_m), ("goal.steady_depth_m", self.goal.steady_depth_m)]
        {
            if let Some(tol) = v {
                if !(tol > 0.0 && tol.is_finite()) {
                    return Err(invalid(field, "must be greater than zero"));
                }
            }
        }
        if !(self.goal.steady_tol > 0.0 && self.goal.steady_tol.is_finite()) {
            return Err(invalid("goal.steady_tol", "must be greater than zero"));
        }
        let l = &self.limits;
        if !(l.speed_m_s[0] > 0.0 && l.speed_m_s[1] >= l.speed_m_s[0] && l.speed_m_s[1].is_finite()) {
            return Err(invalid("limits.speed_m_s", "needs 0 < min <= max, finite"));
        }
        for (field, v) in [("goal.heading_deg", self.goal.heading_deg), ("goal.offset_m", self.goal.offset_m)] {
            if !v.is_finite() {
                return Err(invalid(field, "must be a finite number"));
            }
        }
        let g = self.goal.speed_m_s;
        if !(g >= l.speed_m_s[0] && g <= l.speed_m_s[1]) {
            return Err(invalid(
                "goal.speed_m_s",
                format!(
                    "{g} m/s is outside the vessel's speed limits, limits.speed_m_s = [{}, {}]",
                    l.speed_m_s[0], l.speed_m_s[1]
                ),
            ));
        }
        for (path, v) in [
            ("limits.turn_rate_deg_s", l.turn_rate_deg_s),
            ("limits.accel_m_s2", l.accel_m_s2),
            ("limits.turn_accel_deg_s2", l.turn_accel_deg_s2),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(path, "must be greater than zero"));
            }
        }
        Ok(())
    }

    /// The depth and tension bands on the constrained section's nodes of the planning grid.
    fn bands(&self, model: &crate::model::CableModel) -> Result<Bands, SceneError> {
        let c = &self.constraints;
        // Written so that NaN fails too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(c.depth_band_m[1] > c.depth_band_m[0]) {
            return Err(invalid("constraints.depth_band_m", "needs min < max"));
        }
        let k = match &c.section {
            None => model.sections.len() - 1,
            Some(name) => model
                .sections
                .iter()
                .position(|s| &s.name == name)
                .ok_or_else(|| invalid("constraints.section", format!("no section named `{name}`")))?,
        };
        let grid = Grid::new(model, self.planning.segments);
        let (first, last) = match c.nodes {
            None => (
                grid.cell_section.iter().position(|&s| s == k).unwrap_or(0),
                grid.cell_section.iter().rposition(|&s| s == k).map(|c| c + 1).unwrap_or(grid.cells()),
            ),
            Some(_) if c.section.is_some() => {
                return Err(invalid("constraints.nodes", "give either `section` or `nodes`, not both"))
            }
            Some([a, b]) if a <= b && b <= grid.cells() => (a, b),
            Some([a, b]) => {
                return Err(invalid(
                    "constraints.nodes",
                    format!("needs first <= last <= {} (the planning grid's last node); got [{a}, {b}]", grid.cells()),
                ))
            }
        };
        Ok(Bands {
            depth_m: DepthBand { shallow: c.depth_band_m[0], deep: c.depth_band_m[1] },
            depth_nodes: [first, last],
            max_tow_tension_n: c.max_tow_tension_n,
            min_tension_n: c.min_tension_n.unwrap_or(f64::NEG_INFINITY),
        })
    }

    /// The start is straight, and the limits reach the goal's heading and speed within the
    /// horizon.
    fn validate_start(&self, start: &crate::motion::VesselState) -> Result<(), SceneError> {
        if start.turn_rate_deg_s.abs() > 1e-9 {
            return Err(invalid(
                "scene.tow_point",
                format!(
                    "the plan starts from a straight course; the scene turns at {} deg/s at t = 0",
                    start.turn_rate_deg_s
                ),
            ));
        }
        // The least time the vessel's limits allow for the heading and speed change: a
        // turn-rate profile that ramps at the largest rate change (trapezoid or triangle).
        let l = &self.limits;
        let turn = crate::angle::turn_deg(start.heading_deg, self.goal.heading_deg);
        let turn = turn.min(360.0 - turn);
        let (r, j) = (l.turn_rate_deg_s, l.turn_accel_deg_s2);
        let turn_time = if turn >= r * r / j { turn / r + r / j } else { 2.0 * (turn / j).sqrt() };
        let speed_time = (self.goal.speed_m_s - start.speed.max(l.speed_m_s[0])).abs() / l.accel_m_s2;
        let least = turn_time.max(speed_time);
        if least > self.horizon.max_s {
            return Err(invalid(
                "horizon.max_s",
                format!(
                    "the vessel's limits need at least {least:.0} s to reach the goal's heading and speed (turn {turn:.0} deg at {r} deg/s, rate changing at {j} deg/s^2; speed at {} m/s^2)",
                    l.accel_m_s2
                ),
            ));
        }
        Ok(())
    }

    /// With `planning.scenarios: "auto"`, every corner of the uncertainty on the planning and
    /// check grids; with `planning.effects: "auto"`, the complete model to fall back on (the
    /// check's, or failing that the reduced one with bending) and its scenarios.
    #[allow(clippy::type_complexity)]
    fn corners_and_complete(
        &self,
        uncertainty: &Uncertainty,
        start: &crate::motion::VesselState,
        scene: &Scene,
        mut planning: Overrides,
        checking: &Overrides,
        [planning_model, check_model]: [&CableModel; 2],
    ) -> Result<(Vec<CornerWorld>, Option<(CableModel, Vec<plan::Scenario>)>), SceneError> {
        let corner_specs = match self.planning.scenarios {
            PlanningScenarios::Auto => {
                let c = uncertainty.corners(start.speed.max(self.goal.speed_m_s))?;
                if c.is_empty() {
                    return Err(invalid(
                        "planning.scenarios",
                        "\"auto\" plans against the corners of `uncertainty`, which declares nothing a scenario can hold (a current, its error, a speed error, drag, added mass or weight)",
                    ));
                }
                c
            }
            PlanningScenarios::List(_) => Vec::new(),
        };
        let mut corners: Vec<CornerWorld> = self
            .worlds(&corner_specs, planning_model)?
            .into_iter()
            .zip(self.worlds(&corner_specs, check_model)?)
            .map(|(planning, check)| CornerWorld { planning, check, complete: None })
            .collect();
        let complete = match &self.planning.effects {
            Some(PlanningEffects::Auto) => {
                if check_model.is_full() {
                    planning.effects = Some(checking.effects.clone().unwrap_or_else(|| scene.effects.clone()));
                } else {
                    let mut effects = planning.effects.take().unwrap_or_else(|| scene.effects.clone());
                    effects.push(Effect::Bending);
                    planning.effects = Some(effects);
                }
                let model = scene.build_with(&planning).map_err(|e| self.planning_error(e))?.model;
                let complete_corners = self.worlds(&corner_specs, &model)?;
                for (c, w) in corners.iter_mut().zip(complete_corners) {
                    c.complete = Some(w);
                }
                let listed = self.planning.scenarios.listed();
                let scenarios = self.worlds(listed, &model)?;
                Some((model, scenarios))
            }
            _ => None,
        };
        Ok((corners, complete))
    }
}

/// The most segments a planning grid may have.
pub const MAX_PLANNING_SEGMENTS: usize = 200;
/// The most time steps a plan may have.
pub const MAX_PLANNING_STEPS: usize = 1000;
/// The most SCP iterations a run of the loop may take.
pub const MAX_SCP_ITERATIONS: usize = 1000;
/// The most segments a check grid may have.
pub const MAX_CHECK_SEGMENTS: usize = 20_000;
/// The longest horizon, s: a day.
pub const MAX_HORIZON_S: f64 = 86_400.0;
/// The most rounds of planning and checking.
pub const MAX_ROUNDS: usize = 20;
