//! Re-planning part-way through a maneuver: the rest of it from the vessel's and the cable's
//! state as measured (or as a filter estimates it), warm from the rest of the last plan.
//!
//! The remainder starts at the last plan's first knot from the measured moment on: the state
//! is predicted to it (the vessel flies what it is ordered meanwhile, so the new plan takes
//! over from a state it will really be in), and the remainder keeps the last plan's knots, so
//! its warm start is the rest of the last plan exactly. It is a planning problem of its own
//! ([`Remainder::problem`]): the same goal, limits and bands, starting from the predicted
//! state (the vessel may be turning: its turn rate is the first knot's,
//! `rho_0 = r_0 sigma / K`), measuring the lines in the maneuver's frame, the lines themselves
//! kept from the last plan (a re-estimated current would otherwise move the line the array was
//! sent to). Its times are counted from the maneuver's start. A smoothed plan's remainder
//! starts smoothing at once, its time cap the same absolute time as the last plan's; only if
//! that cannot meet the constraints does it look for the least time again.

use super::rollout::World;
use super::{Plan, PlanError, PlanObserver, PlanProblem, Planner, Restart, Schedule};
use crate::disc::{Reel, ReelStep};
use crate::motion::{Knot, KnotPath, TowMotion, VesselState};
use crate::sim::stepper::NewtonError;

/// The fewest steps a remainder is planned on: closer to the end the vessel flies the rest of
/// its plan.
pub const MIN_REMAINDER_STEPS: usize = 4;

/// The vessel and the cable at a moment of a maneuver, as the planner's model has them: what
/// a re-plan starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// Time since the maneuver began, s.
    pub elapsed_s: f64,
    /// The vessel: position, heading, speed over ground and turn rate.
    pub vessel: VesselState,
    /// The cable's unknowns on the planning grid.
    pub cable: Vec<f64>,
    /// The winch's scope and rate (its drum's encoder), when the plan commands the winch.
    pub winch: Option<Reel>,
}

/// The rest of a maneuver, ready to plan.
#[derive(Clone, Debug)]
pub struct Remainder {
    /// The remainder's planning problem (see the module docs).
    pub problem: PlanProblem,
    /// The rest of the last plan from the remainder's first knot: the warm start.
    pub warm: Schedule,
    /// The last plan's least time, counted from the remainder's start (the smoothing's base).
    least_time_s: Option<f64>,
}

impl Remainder {
    /// The rest of `problem`'s maneuver (the maneuver's own problem, perhaps with a
    /// re-estimated model) from the state measured `now`, warm from `last` (its plan, or an
    /// earlier re-plan).
    pub fn new(problem: &PlanProblem, last: &Plan, now: Measured) -> Result<Self, PlanError> {
        let refuse = |field: &'static str, reason: String| Err(PlanError::Replan { field, reason });
        if problem.restart.is_some() {
            return refuse("problem", "is already a remainder: re-plan from the maneuver's own problem".into());
        }
        if problem.winch.is_some() != now.winch.is_some() {
            let reason = if now.winch.is_none() {
                "the problem commands the winch: give its scope and rate as measured"
            } else {
                "the problem has no winch to command: leave it out"
            };
            return refuse("winch", reason.into());
        }
        if let Some(w) = now.winch.filter(|w| !(w.scope.is_finite() && w.scope > 0.0 && w.rate.is_finite())) {
            return refuse(
                "winch",
                format!("needs a positive finite scope and a finite rate; got {} m, {} m/s", w.scope, w.rate),
            );
        }
        let (start, end) = (last.t.first().copied().unwrap_or(0.0), last.duration());
        let t_m = now.elapsed_s;
        if !(t_m.is_finite() && t_m >= start && t_m < end) {
            return refuse("elapsed_s", format!("must lie within the last plan, [{start}, {end}) s; got {t_m}"));
        }
        let v = &now.vessel;
        for (field, x) in [
            ("vessel.x", v.x),
            ("vessel.y", v.y),
            ("vessel.heading_deg", v.heading_deg),
            ("vessel.speed", v.speed),
            ("vessel.turn_rate_deg_s", v.turn_rate_deg_s),
        ] {
            if !x.is_finite() {
                return refuse(field, format!("must be a finite number, not {x}"));
            }
        }
        if let Some(bad) = now.cable.iter().position(|x| !x.is_finite()) {
            return refuse("cable", format!("unknown {bad} is {}", now.cable[bad]));
        }
        // The remainder takes over at the first knot at least a tenth of a step ahead, to
        // which the state is predicted.
        let lead = 0.1 * (end - start) / (last.t.len() - 1).max(1) as f64;
        let k = last.t.partition_point(|t| *t < t_m + lead);
        let steps = last.t.len() - 1 - k;
        if steps < MIN_REMAINDER_STEPS {
            return refuse(
                "elapsed_s",
                format!(
                    "{t_m} s leaves {steps} of the last plan's steps, fewer than a re-plan needs \
                     ({MIN_REMAINDER_STEPS}): fly the rest of the plan"
                ),
            );
        }
        let (vessel, cable, winch) = predict(problem, last, &now, k)?;
        // The unknowns' sizes are the maneuver's: its steady start's, in this model.
        let first = super::guess::start_state(problem);
        let tow = super::track::vel(first.heading_deg.to_radians(), first.speed);
        let sizes_from = World::new(problem, &problem.model, tow)?.0.y0;
        let t0 = last.t[k];
        let least_time_s = last.least_time_s.filter(|l| *l > t0).map(|l| l - t0);
        // The smoothing's cap stays the absolute time the last plan's was.
        let smoothing_budget = match (least_time_s, last.least_time_s) {
            (Some(least), Some(was)) => (was * (1.0 + problem.smoothing_budget) - t0) / least - 1.0,
            _ => problem.smoothing_budget,
        };
        // The remainder's clock starts at its first knot.
        let later = |m: &crate::model::CableModel| m.later(t0);
        let remainder = PlanProblem {
            model: later(&problem.model),
            scenarios: problem
                .scenarios
                .iter()
                .map(|s| super::Scenario { model: later(&s.model), ..s.clone() })
                .collect(),
            steps,
            time_s: [(problem.time_s[0] - t0).max(0.0), problem.time_s[1] - t0],
            start: vessel,
            smoothing_budget,
            restart: Some(Restart {
                elapsed_s: t0,
                cable,
                sizes_from,
                lines: last.lines,
                frame: problem.line_frame(),
                winch,
            }),
            ..problem.clone()
        };
        let warm = Schedule {
            turn_rate_deg_s: last.turn_rate[k..].to_vec(),
            speed_m_s: last.vessel[k..].iter().map(|v| v[3]).collect(),
            winch_m_s: last.scope.get(k..).map_or(Vec::new(), |s| s.iter().map(|s| s[1]).collect()),
            time_s: end - t0,
        };
        Ok(Self { problem: remainder, warm, least_time_s })
    }

    /// When the remainder starts, s from the maneuver's start (the last plan's knot it takes
    /// over at).
    pub fn start_s(&self) -> f64 {
        self.problem.restart.as_ref().map_or(0.0, |r| r.elapsed_s)
    }

    /// Plans the remainder: the SCP from the warm start, smoothing at once where the last
    /// plan was smoothed. Its times are counted from the maneuver's start.
    pub fn plan(&self, observers: &mut [&mut dyn PlanObserver]) -> Result<Plan, PlanError> {
        Ok(Planner::warm(&self.problem, &self.warm)?.smoothing_from(self.least_time_s).solve(observers))
    }

    /// The rest of the last plan as a plan of the remainder, not iterated (status
    /// `iteration_limit`): its warm start flown from the measured state, to judge whether it
    /// still holds the bands.
    pub fn warm_plan(&self) -> Result<Plan, PlanError> {
        Ok(Planner::warm(&self.problem, &self.warm)?.into_plan())
    }
}

/// The vessel and the cable predicted from the moment measured `now` to the last plan's knot
/// `k` (ahead of it): the vessel flies the last plan's turn rate and speed (what it is ordered)
/// from its measured position and heading, and reaches the knot at the plan's turn rate and
/// speed; the drum runs the last plan's rate from its measured scope; the cable takes one box
/// step in `problem`'s model.
fn predict(
    problem: &PlanProblem,
    last: &Plan,
    now: &Measured,
    k: usize,
) -> Result<(VesselState, Vec<f64>, Option<Reel>), PlanError> {
    let knots = last.knots();
    let (t_m, t0) = (now.elapsed_s, last.t[k]);
    let (knot, m) = (knots[k], &now.vessel);
    let ordered = KnotPath::new(knots).state(t_m);
    let from = Knot {
        t: t_m,
        x: m.x,
        y: m.y,
        psi: m.heading_deg.to_radians(),
        v: ordered.speed,
        r: ordered.turn_rate_deg_s.to_radians(),
    };
    let vessel = KnotPath::new(vec![from, Knot { t: t0, ..knot }]).state(t0);
    // The drum is ordered the plan's rate: its scope moves by what the plan's does.
    let reel = match (now.winch, last.winch_path()) {
        (Some(at), Some(path)) => {
            let (from, to) = (path.at(t_m), path.at(t0));
            Some(ReelStep { start: at, end: Reel { scope: at.scope + to.scope - from.scope, rate: to.rate } })
        }
        _ => None,
    };
    let (mut world, _) = World::from_state(problem, &problem.model, &now.cable)?;
    let cable = step_to(&mut world, problem, &now.cable, (&vessel, reel), t0, t0 - t_m, 1)?;
    let vessel = VesselState { speed: knot.v, turn_rate_deg_s: knot.r.to_degrees(), ..vessel };
    Ok((vessel, cable, reel.map(|r| r.end)))
}

/// One step of `world` from `y` over `dt` to the tow point's state `to` at time `t`, with the
/// winch over the step if there is one (`step`: which, for the error).
fn step_to(
    world: &mut World<'_>,
    problem: &PlanProblem,
    y: &[f64],
    (to, reel): (&VesselState, Option<ReelStep>),
    t: f64,
    dt: f64,
    step: usize,
) -> Result<Vec<f64>, PlanError> {
    let n = y.len();
    let (mut y1, mut ydot, rate) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let bc = world.disc.tow_boundary(&problem.model, y, to.heading_deg.to_radians(), to.speed).at_time(t);
    let bc = bc.with_reel(reel);
    world.stepper.step(y, &rate, dt, bc, &mut y1, &mut ydot).map_err(|e| PlanError::Rollout {
        step,
        residual: match e {
            NewtonError::NoConvergence { residual, .. } => residual,
            _ => f64::NAN,
        },
    })?;
    Ok(y1)
}

/// Steps per planning step [`fly_to`] takes.
pub const FLY_SUBSTEPS: usize = 8;

/// Flies `plan` in `problem`'s model on its planning grid, from the plan's start (the steady
/// tow, or a re-plan's cable) to `t` (s, from the maneuver's start), [`FLY_SUBSTEPS`] box steps
/// per planning step: the state a re-plan at `t` would see if the world were `problem`'s, close
/// to the physical one (the planning step's own box steps carry a step-to-step oscillation of
/// the stiff unknowns, the axial tension's, that a measured state does not have), and how tests
/// and benchmarks make one.
pub fn fly_to(problem: &PlanProblem, plan: &Plan, t: f64) -> Result<Measured, PlanError> {
    let (start, end) = (plan.t.first().copied().unwrap_or(0.0), plan.duration());
    if !(t.is_finite() && t >= start && t <= end) {
        return Err(PlanError::Replan { field: "t", reason: format!("must lie within the plan, [{start}, {end}] s") });
    }
    let path = KnotPath::new(plan.knots());
    let winch = plan.winch_path();
    let first = path.state(start);
    let tow = super::track::vel(first.heading_deg.to_radians(), first.speed);
    let (mut world, _) = World::new(problem, &problem.model, tow)?;
    let mut y = world.y0.clone();
    let h = (end - start) / ((plan.t.len() - 1).max(1) * FLY_SUBSTEPS) as f64;
    let steps = ((t - start) / h).ceil() as usize;
    for step in 1..=steps {
        let (from, to) = (start + (step - 1) as f64 * h, (start + step as f64 * h).min(t));
        if to > from {
            let reel = winch.as_ref().map(|w| ReelStep { start: w.at(from), end: w.at(to) });
            y = step_to(&mut world, problem, &y, (&path.state(to), reel), to, to - from, step)?;
        }
    }
    Ok(Measured { elapsed_s: t, vessel: path.state(t), cable: y, winch: winch.map(|w| w.at(t)) })
}

/// The planner's own model flown from a cable state, step by step along a track: what a
/// closed loop's filter predicts the cable to be between measurements and hands a re-plan
/// ([`Measured::cable`]). Each step is the rollouts' box step on the planning grid.
#[derive(Clone, Debug)]
pub struct CablePredictor {
    problem: PlanProblem,
    /// The model on the grid, for the depths and tensions read off a state.
    disc: crate::disc::AnyDisc,
    y: Vec<f64>,
    /// The state's time on the model's clock, s.
    t: f64,
    /// The winch at the state's time, once a step has moved it (the positions stretch the
    /// first section to its scope).
    reel: Option<Reel>,
}

impl CablePredictor {
    /// The steady straight tow of `problem`'s model at `heading_deg` and `speed` (m/s over
    /// ground).
    pub fn steady(problem: &PlanProblem, heading_deg: f64, speed: f64) -> Result<Self, PlanError> {
        let problem = PlanProblem { restart: None, ..problem.clone() };
        let tow = super::track::vel(heading_deg.to_radians(), speed);
        let (world, _) = World::new(&problem, &problem.model, tow)?;
        Ok(Self { disc: world.disc, y: world.y0, problem, t: 0.0, reel: None })
    }

    /// One box step of `dt` s to the tow point's state `to`.
    pub fn step(&mut self, to: &VesselState, dt: f64) -> Result<(), PlanError> {
        self.step_reeled(to, dt, None)
    }

    /// [`CablePredictor::step`] with the winch over the step (its scope and rate at both ends),
    /// when the drum moves.
    pub fn step_reeled(&mut self, to: &VesselState, dt: f64, reel: Option<ReelStep>) -> Result<(), PlanError> {
        let (mut world, _) = World::from_state(&self.problem, &self.problem.model, &self.y)?;
        self.y = step_to(&mut world, &self.problem, &self.y, (to, reel), self.t + dt, dt, 1)?;
        self.t += dt;
        self.reel = reel.map(|r| r.end);
        Ok(())
    }

    /// Goes on in another model (a re-estimated one) from the state reached.
    pub fn set_model(&mut self, model: crate::model::CableModel) {
        self.disc = crate::disc::AnyDisc::new(&model, crate::disc::Grid::new(&model, self.problem.segments));
        self.problem.model = model;
    }

    /// The model it flies.
    pub fn model(&self) -> &crate::model::CableModel {
        &self.problem.model
    }

    /// The cable's unknowns on the planning grid.
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// Depths at arc lengths `s_m` from the tow point of the cable as built, m (linear between
    /// the grid's nodes; material points: with a winch the first section's cells stretch to the
    /// scope, and `s_m` on the sections behind it stays on the same material).
    pub fn depths(&self, s_m: &[f64]) -> Vec<f64> {
        let (model, disc) = (&self.problem.model, &self.disc);
        let r = disc.positions_reeled(model, &self.y, nalgebra::Vector3::new(0.0, 0.0, -model.tow_depth), self.reel);
        let s = &disc.grid().s;
        s_m.iter()
            .map(|&x| {
                let k = (s.partition_point(|v| *v <= x).max(1) - 1).min(s.len() - 2);
                let w = ((x - s[k]) / (s[k + 1] - s[k])).clamp(0.0, 1.0);
                -(r[k].z + w * (r[k + 1].z - r[k].z))
            })
            .collect()
    }

    /// The least tension on the nodes between arc lengths `from_m` and `to_m`, N.
    pub fn least_tension_between(&self, from_m: f64, to_m: f64) -> f64 {
        let s = &self.disc.grid().s;
        (0..s.len())
            .filter(|&j| s[j] >= from_m - 1e-9 && s[j] <= to_m + 1e-9)
            .map(|j| self.disc.tension(&self.y, j))
            .fold(f64::INFINITY, f64::min)
    }

    /// The tension at the tow point, N.
    pub fn tow_tension(&self) -> f64 {
        self.disc.tension(&self.y, 0)
    }

    /// Where the constrained section's nodes lie on average from the tow point, towed on
    /// `heading_deg`: `[behind, to starboard]`, m (the layback and the feather).
    pub fn section_offset(&self, heading_deg: f64) -> [f64; 2] {
        let (model, disc) = (&self.problem.model, &self.disc);
        let r = disc.positions_reeled(model, &self.y, nalgebra::Vector3::new(0.0, 0.0, -model.tow_depth), self.reel);
        let [a, b] = self.problem.bands.depth_nodes;
        let n = (b + 1 - a) as f64;
        let (x, y) = (r[a..=b].iter().map(|p| p.x).sum::<f64>() / n, r[a..=b].iter().map(|p| p.y).sum::<f64>() / n);
        let h = heading_deg.to_radians();
        [-(x * h.sin() + y * h.cos()), x * h.cos() - y * h.sin()]
    }
}
