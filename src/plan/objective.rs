//! The objective and its phase: least time or least effort, the turn-acceleration
//! regularisation, and in the smoothing phase the turn rate's total variation with the time
//! capped, with the heading turned and, if asked, the speed's total variation (see the module
//! docs of [`super`]).

use super::rollout::Reference;
use super::{Objective, PlanProblem, StepControls};

/// The cost of a reference in the current phase.
pub(super) struct Cost<'a> {
    problem: &'a PlanProblem,
    /// In the smoothing phase, the time the plan may take: the objective is then the turn
    /// rate's total variation, the heading turned and, if asked, the speed's total variation.
    pub time_cap: Option<f64>,
}

impl<'a> Cost<'a> {
    /// The problem's own objective (not smoothing).
    pub(super) fn new(problem: &'a PlanProblem) -> Self {
        Self { problem, time_cap: None }
    }

    /// Whether this is the smoothing phase.
    pub(super) fn smoothing(&self) -> bool {
        self.time_cap.is_some()
    }

    /// The cost: total time, or the control effort, plus the turn-acceleration regularisation.
    pub(super) fn of(&self, r: &Reference) -> f64 {
        self.of_controls(&r.controls, r.sigma)
    }

    /// [`Cost::of`] for controls and a total time.
    pub(super) fn of_controls(&self, controls: &[StepControls], sigma: f64) -> f64 {
        if self.time_cap.is_some() {
            let turned: f64 = controls.iter().map(|c| c[0].abs()).sum();
            let speed_swing: f64 = controls.iter().map(|c| c[1].abs()).sum();
            return self.regularisation(controls, sigma)
                + self.heading_weight() * turned
                + self.speed_weight() * speed_swing;
        }
        let base = match self.problem.objective {
            Objective::MinTime => sigma,
            Objective::LeastEffort => {
                let (w_r, w_a) = self.effort_weights();
                let dt = sigma / self.problem.steps as f64;
                controls.iter().map(|c| (w_r * c[0] * c[0] + w_a * c[1] * c[1]) / dt).sum()
            }
        };
        base + self.regularisation(controls, sigma)
    }

    /// The least-effort weights of the turn rate and the acceleration: their limits' inverse
    /// squares.
    pub(super) fn effort_weights(&self) -> (f64, f64) {
        let l = &self.problem.limits;
        (1.0 / l.turn_rate_rad_s().powi(2), 1.0 / l.accel_m_s2.powi(2))
    }

    /// `c` of the regularisation `c sum |rho_(k+1) - rho_k|` at total time `sigma`: it is
    /// `w * integral |turn acceleration| dt / r_max`, the turn rate's total variation over its
    /// limit, times the weight `w` (s). An exact (L1) penalty: a wiggle that buys less time
    /// than it costs goes entirely, where a quadratic one would only shrink it.
    /// In the smoothing phase the weight is [`super::SMOOTHING_WEIGHT`].
    pub(super) fn regularisation_scale(&self, sigma: f64) -> f64 {
        let dt = sigma / self.problem.steps as f64;
        self.regularisation_weight() / (self.problem.limits.turn_rate_rad_s() * dt)
    }

    /// The smoothing phase's weight of the heading turned in total, per radian.
    pub(super) fn heading_weight(&self) -> f64 {
        if self.time_cap.is_some() {
            super::SMOOTHING_HEADING_WEIGHT
        } else {
            0.0
        }
    }

    /// The smoothing phase's weight of the speed's total variation, per m/s (the problem's).
    pub(super) fn speed_weight(&self) -> f64 {
        if self.time_cap.is_some() {
            self.problem.speed_variation_weight
        } else {
            0.0
        }
    }

    fn regularisation_weight(&self) -> f64 {
        if self.time_cap.is_some() {
            super::SMOOTHING_WEIGHT
        } else {
            self.problem.turn_accel_weight
        }
    }

    /// The regularisation's value for controls and a total time.
    pub(super) fn regularisation(&self, controls: &[StepControls], sigma: f64) -> f64 {
        if self.regularisation_weight() == 0.0 {
            return 0.0;
        }
        // The start's rho_0 = r_0 sigma / K.
        let mut prev = self.problem.start_turn_rate_rad_s() * sigma / self.problem.steps as f64;
        let sum: f64 = controls
            .iter()
            .map(|c| {
                let d = (c[0] - prev).abs();
                prev = c[0];
                d
            })
            .sum();
        self.regularisation_scale(sigma) * sum
    }
}
