//! Naive maneuvers: the planner's starting guesses and the baseline a plan must beat.

use super::{PlanProblem, StepControls};
use crate::motion::{Leg, LegPath, TowMotion, VesselState};

/// A starting guess holds straight after its turn for this many cable lengths: long enough for
/// the array to settle behind the vessel, short enough to leave the SCP little to take back.
pub const SETTLE_LENGTHS: f64 = 1.5;

/// The settling lengths of the starting guesses `planning.starts` picks from, in order: the SCP
/// is local, and from these it lands in different turns (a few per cent apart).
pub(crate) const START_SETTLE_LENGTHS: [f64; 4] = [SETTLE_LENGTHS, 1.0, 2.0, 0.75];

/// A naive maneuver: legs from the start, and the time it is given.
#[derive(Clone, Debug, PartialEq)]
pub struct Naive {
    /// The legs (after them the vessel holds course and speed).
    pub legs: Vec<Leg>,
    /// Total time, s.
    pub duration: f64,
    /// Turn radius, m (0 without a turn).
    pub radius_m: f64,
}

impl Naive {
    /// The vessel's path.
    pub fn path(&self, problem: &PlanProblem) -> LegPath {
        LegPath::new(start_state(problem), &self.legs)
    }

    /// The planner's controls (see the module docs of [`super`]) over `steps` equal steps: the speed at
    /// every knot as the path's, and a continuous turn rate, the average of the path's over
    /// the steps either side of each knot, straight at both ends and scaled so the heading
    /// changes by the path's turn exactly.
    pub fn controls(&self, problem: &PlanProblem, steps: usize) -> Vec<StepControls> {
        let path = self.path(problem);
        let dt = self.duration / steps as f64;
        let states: Vec<_> = (0..=steps).map(|k| path.state(k as f64 * dt)).collect();
        let turn: Vec<f64> = states
            .windows(2)
            .map(|w| crate::angle::signed_deg(w[1].heading_deg - w[0].heading_deg).to_radians())
            .collect();
        let total: f64 = turn.iter().sum();
        let mut rho: Vec<f64> = (1..steps).map(|k| 0.5 * (turn[k - 1] + turn[k])).collect();
        let sum: f64 = rho.iter().sum();
        if sum.abs() > 1e-12 {
            rho.iter_mut().for_each(|r| *r *= total / sum);
        }
        rho.push(0.0);
        (0..steps).map(|k| [rho[k], states[k + 1].speed - states[k].speed, 0.0]).collect()
    }
}

/// The vessel at the start, at no less than the least speed.
pub(crate) fn start_state(problem: &PlanProblem) -> VesselState {
    VesselState { speed: problem.start.speed.max(problem.limits.speed_m_s[0]), ..problem.start }
}

/// The signed turn (degrees, positive to starboard) from the start heading to the goal's;
/// a reversal turns towards the new line (to port for a negative offset), so a problem and its
/// mirror image start from mirrored guesses.
fn turn_angle(problem: &PlanProblem) -> f64 {
    let turn = crate::angle::turn_deg(problem.start.heading_deg, problem.goal.heading_deg);
    if (turn - 180.0).abs() < 1e-9 && problem.goal.offset_m < 0.0 {
        -180.0
    } else if turn > 180.0 {
        turn - 360.0
    } else {
        turn
    }
}

/// A turn onto the goal at radius `radius` (at least half the offset) and the start speed:
/// a plain arc when the radius is half the offset; for a reversal onto a closer line, first
/// away from the new line by `acos(offset / 2R)` and then round onto it (a "bulb" turn). Then
/// the speed change at the largest acceleration, then straight for `settle` cable lengths.
pub fn turn_onto_line(problem: &PlanProblem, radius: f64, settle: f64) -> Naive {
    let v0 = start_state(problem).speed;
    let turn = turn_angle(problem);
    let mut legs = Vec::new();
    let mut time = 0.0;
    let mut radius_m = 0.0;
    if turn.abs() > 1e-9 {
        let sign = turn.signum();
        let half = (problem.goal.offset_m.abs() / 2.0).max(1.0);
        let rate = (v0 / radius.max(half)).to_degrees().min(problem.limits.turn_rate_deg_s);
        radius_m = v0 / rate.to_radians();
        // Only a reversal onto a line closer than the diameter turns away first.
        let away = if (turn.abs() - 180.0).abs() < 1e-6 && radius_m > half * (1.0 + 1e-9) {
            (half / radius_m).acos().to_degrees()
        } else {
            0.0
        };
        if away > 0.0 {
            legs.push(Leg::Turn { rate_deg_s: -sign * rate, duration: away / rate });
            time += away / rate;
        }
        let toward = turn.abs() + away;
        legs.push(Leg::Turn { rate_deg_s: sign * rate, duration: toward / rate });
        time += toward / rate;
    }
    let dv = problem.goal.speed_m_s - v0;
    if dv.abs() > 1e-9 {
        let a = problem.limits.accel_m_s2;
        legs.push(Leg::Speed { accel: a * dv.signum(), duration: dv.abs() / a });
        time += dv.abs() / a;
    }
    let v_end = problem.goal.speed_m_s.max(problem.limits.speed_m_s[0]);
    let duration = (time + settle * problem.model.length() / v_end.max(v0)).clamp(problem.time_s[0], problem.time_s[1]);
    Naive { legs, duration, radius_m }
}

/// The radii, as multiples of half the goal's offset, the planner tries for its start.
pub const RADIUS_FACTORS: [f64; 8] = [1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0];

/// The plain semicircle (or arc) onto the new line: the planner's first starting guess and the
/// time reported as the naive maneuver's.
pub fn naive_time(problem: &PlanProblem) -> f64 {
    turn_onto_line(problem, 0.0, SETTLE_LENGTHS).duration
}
