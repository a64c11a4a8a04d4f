//! What a planning run needs, as typed core values: the planning problem, the check's model,
//! grid and step, the rounds, the uncertainty and the robust plan's worlds (built from a
//! problem file by [`crate::scene::ProblemSpec::build`]).

use super::{verify_with, Plan, PlanProblem, Verification};

/// Everything a planning run needs.
#[derive(Clone, Debug)]
pub struct PlanSetup {
    /// The planning problem.
    pub problem: PlanProblem,
    /// The model of the check.
    pub check_model: crate::model::CableModel,
    /// Check grid.
    pub check_segments: usize,
    /// The check's time step, s (`verification.time_step_s`; by default a quarter of the
    /// planning step).
    pub check_dt: Option<f64>,
    /// The check scene's generalized-alpha damping.
    pub check_rho_infinity: f64,
    /// Starting guesses to plan from.
    pub starts: usize,
    /// Rounds of planning and checking at most (`verification.rounds`).
    pub rounds: usize,
    /// How far past a missed check a re-plan tightens its band, m (`verification.margin_m`).
    pub margin_m: f64,
    /// Where the start point is on the earth, and when the maneuver starts.
    pub origin: Option<super::export::Origin>,
    /// The declared uncertainty (exact where the problem says nothing).
    pub uncertainty: crate::uncertainty::Uncertainty,
    /// With `planning.effects: "auto"`, the complete model (on the planning grid) to re-plan
    /// with where the reduced one cannot plan or check, and its scenarios' models.
    pub complete: Option<(crate::model::CableModel, Vec<super::Scenario>)>,
    /// The robust plan's scenarios on the check grid, with the check's effects.
    pub check_scenarios: Vec<super::Scenario>,
    /// With `planning.scenarios: "auto"`, every corner of the uncertainty: the candidates the
    /// rounds keep the binding ones of (empty otherwise).
    pub corners: Vec<CornerWorld>,
    /// The closed-loop controller and its sensors (`control`), if the problem has one.
    pub control: Option<crate::control::Control>,
}

impl PlanSetup {
    /// The check's time step for `plan`, s: `verification.time_step_s`, or a quarter of its
    /// planning step.
    pub fn check_step_s(&self, plan: &Plan) -> f64 {
        self.check_dt.unwrap_or(plan.duration() / self.problem.steps as f64 / 4.0)
    }

    /// `plan` flown in `model` (the check's own, or a scenario's on the check's grid) on the
    /// check's grid and step, and judged against the problem's bands.
    pub fn check_in(&self, plan: &Plan, model: &crate::model::CableModel) -> Verification {
        verify_with(plan, &self.problem, model, self.check_segments, self.check_step_s(plan), self.check_rho_infinity)
    }
}

/// A corner of the uncertainty, a candidate scenario: its world on the planning grid, on the
/// check grid, and with `planning.effects: "auto"` with the complete planning model.
#[derive(Clone, Debug)]
pub struct CornerWorld {
    /// On the planning grid, with the planning model's effects.
    pub planning: super::Scenario,
    /// On the check grid, with the check's effects.
    pub check: super::Scenario,
    /// With the complete planning model.
    pub complete: Option<super::Scenario>,
}
