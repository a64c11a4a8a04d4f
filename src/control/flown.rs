//! The filter's cable predictors: the planner's model flown along a track and flown again
//! in a re-estimated model, and the estimated world itself.

use crate::disc::{Reel, ReelStep};
use crate::model::CableModel;
use crate::motion::VesselState;
use crate::plan::{CablePredictor, PlanProblem};
use crate::uncertainty::Sample;

/// A cable predictor and the tow point's `(t, heading deg, speed)` at each of its steps from
/// the start (with the winch's scope and rate there, when the drum moves), to fly it again in
/// a re-estimated model.
#[derive(Clone, Debug)]
pub(super) struct Flown {
    pub(super) cable: CablePredictor,
    pub(super) track: Vec<(f64, f64, f64)>,
    pub(super) reels: Vec<Option<Reel>>,
}

impl Flown {
    /// A predictor at its start `(t, heading deg, speed)`, the drum at `reel`.
    pub(super) fn new(cable: CablePredictor, start: (f64, f64, f64), reel: Option<Reel>) -> Self {
        Self { cable, track: vec![start], reels: vec![reel] }
    }

    pub(super) fn last_t(&self) -> f64 {
        self.track.last().map_or(f64::NEG_INFINITY, |k| k.0)
    }

    /// One step to `t`, the drum at `reel` then.
    pub(super) fn step_to(
        &mut self,
        t: f64,
        heading_deg: f64,
        speed: f64,
        reel: Option<Reel>,
    ) -> Result<(), crate::plan::PlanError> {
        let step = reel_step(self.reels.last().copied().flatten(), reel);
        self.cable.step_reeled(&towed(heading_deg, speed), t - self.last_t(), step)?;
        self.track.push((t, heading_deg, speed));
        self.reels.push(reel);
        Ok(())
    }

    /// Flown again in `problem`'s model (none if a step fails: the old one is kept).
    pub(super) fn replayed(&self, problem: &PlanProblem) -> Option<Self> {
        let (t0, h0, v0) = self.track[0];
        let mut cable = CablePredictor::steady(problem, h0, v0).ok()?;
        let mut t = t0;
        for (k, &(tk, h, v)) in self.track.iter().enumerate().skip(1) {
            cable.step_reeled(&towed(h, v), tk - t, reel_step(self.reels[k - 1], self.reels[k])).ok()?;
            t = tk;
        }
        Some(Self { cable, track: self.track.clone(), reels: self.reels.clone() })
    }
}

/// The winch over a step from its two ends, when the drum is known at both.
pub(super) fn reel_step(start: Option<Reel>, end: Option<Reel>) -> Option<ReelStep> {
    Some(ReelStep { start: start?, end: end? })
}

/// A tow point heading `h` degrees at `v` m/s (all the predictor's step reads).
pub(super) fn towed(h: f64, v: f64) -> VesselState {
    VesselState {
        x: 0.0,
        y: 0.0,
        vx: 0.0,
        vy: 0.0,
        heading_deg: h,
        speed: v,
        turn_rate_deg_s: 0.0,
        heave: 0.0,
        vz: 0.0,
    }
}

/// `model` with its drag scaled by `drag_scale` and `error` (m/s, east and north) added to
/// its current at every depth: a world as the uncertainty draws one.
pub fn with_estimate(model: &CableModel, drag_scale: f64, error: [f64; 2]) -> CableModel {
    let speed = error[0].hypot(error[1]);
    let sample = Sample {
        drag_scale,
        current_error_m_s: speed,
        current_error_direction_deg: error[0].atan2(error[1]).to_degrees(),
        ..Sample::nominal()
    };
    sample.world(model)
}
