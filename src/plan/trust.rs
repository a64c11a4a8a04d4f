//! The penalised trust region: a weight on the step's scaled length, loosened when a full step
//! did as predicted and tightened when it had to be shortened or was refused (as in PTR).

use super::TrustRegionSettings;

/// The trust region's weight and the rules that move it.
pub(super) struct TrustRegion<'a> {
    /// The weight `w_tr` on `|d / scale|^2`.
    pub weight: f64,
    /// The weight each run of the loop starts from, and the least a stationary point is
    /// judged at.
    initial: f64,
    settings: &'a TrustRegionSettings,
}

impl<'a> TrustRegion<'a> {
    /// A trust region at `initial` weight, moved by `settings`.
    pub(super) fn new(initial: f64, settings: &'a TrustRegionSettings) -> Self {
        Self { weight: initial, initial, settings }
    }

    /// Back to the initial weight (a new run of the loop).
    pub(super) fn reset(&mut self) {
        self.weight = self.initial;
    }

    /// Whether `weight` is no more than the initial weight: where a stationary point counts.
    pub(super) fn at_initial(&self, weight: f64) -> bool {
        weight <= self.initial * (1.0 + 1e-12)
    }

    /// A step refused (or no subproblem): tighter.
    pub(super) fn refused(&mut self) {
        self.weight *= self.settings.refuse;
    }

    /// A step accepted at fraction `alpha` that achieved `ratio` of its predicted gain.
    pub(super) fn accepted(&mut self, alpha: f64, ratio: f64) {
        let tr = self.settings;
        if alpha < 1.0 || ratio < tr.poor_ratio {
            self.weight *= tr.tighten;
        } else if ratio > tr.good_ratio {
            self.weight = (self.weight / tr.loosen).max(tr.min_weight);
        }
    }

    /// A stationary step at `weight_used` that may be small only because the region is tight:
    /// looser, for another look.
    pub(super) fn look_looser(&mut self, weight_used: f64) {
        self.weight = (weight_used / self.settings.look_looser).max(self.initial);
    }
}
