//! The worlds and their rollouts: each world (the nominal one and every robust-planning
//! scenario) owns its model's planning grid, its steady start and the simulator's stepper on
//! it; a rollout is the states a set of controls produces in every world, by the vessel's
//! track and that stepper.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::track::{self, Knot};
use super::{PlanError, PlanProblem, Slack, StepControls};
use crate::disc::{AnyDisc, Grid, VarKind};
use crate::model::{CableModel, TailModel};
use crate::sim::stepper::NewtonError;
use crate::sim::{self, Stepper};

/// A reference: controls and total time, and the states they produce (`s`, `y` at k = 0..K,
/// and each scenario's states). Every reference is a rollout, so it meets the dynamics exactly.
#[derive(Clone, Debug)]
pub(super) struct Reference {
    /// `(rho_(k+1), dv_k)` per step (see [`super::track`]).
    pub controls: Vec<StepControls>,
    pub sigma: f64,
    pub s: Vec<Knot>,
    pub y: Vec<Vec<f64>>,
    /// Each scenario's states at k = 0..K.
    pub worlds: Vec<Vec<Vec<f64>>>,
}

impl Reference {
    /// The start's `rho_0 = r_0 sigma / K` (0 from a straight start): the turn rate the
    /// vessel starts at, per step.
    pub fn start_rho(&self) -> f64 {
        self.s[0][4] * self.sigma / self.controls.len().max(1) as f64
    }

    /// `d rho_0 / d sigma`: the start's turn rate moves with the step length.
    pub fn start_rho_per_sigma(&self) -> f64 {
        self.start_rho() / self.sigma
    }
}

/// Guesses of the states at every step, nominal and per scenario, for a rollout's Newton.
pub(super) struct Guess<'g> {
    pub y: &'g [Vec<f64>],
    pub worlds: &'g [Vec<Vec<f64>>],
}

/// One world's rollout along the track `s` from its start with its stepper (the winch's scope
/// and rate from the knots when `winch`), every step started at the
/// guess if given (its rate makes the stepper's first iterate the guess), else at the previous
/// state; a reduced model stops where it goes slack.
fn roll(
    world: &mut World<'_>,
    s: &[Knot],
    guess: Option<&[Vec<f64>]>,
    dt: f64,
    winch: bool,
) -> Result<Vec<Vec<f64>>, RolloutFailure> {
    let World { model, disc, stepper, y0 } = world;
    let (model, disc, y0) = (*model, &*disc, &y0[..]);
    let ny = y0.len();
    let mut y = vec![y0.to_vec()];
    let mut rate = vec![0.0; ny];
    let (mut y1, mut ydot) = (vec![0.0; ny], vec![0.0; ny]);
    for kk in 0..s.len() - 1 {
        let bc = disc.tow_boundary(model, &y[kk], s[kk + 1][2], s[kk + 1][3]).at_time((kk + 1) as f64 * dt);
        let bc = if winch { bc.with_reel(Some(track::reel_step(s, kk))) } else { bc };
        let mut last = f64::INFINITY;
        let mut converged = false;
        for start in [guess.map(|g| &g[kk + 1]), Some(&y[kk])].into_iter().flatten() {
            rate.iter_mut().zip(start.iter().zip(&y[kk])).for_each(|(r, (g, a))| *r = (g - a) / dt);
            match stepper.step(&y[kk], &rate, dt, bc, &mut y1, &mut ydot) {
                Ok(_) => {
                    converged = true;
                    break;
                }
                Err(e) => last = residual_of(&e),
            }
        }
        if !converged {
            return Err(RolloutFailure { step: kk + 1, residual: last, slack: None });
        }
        if let Some(slack) = slack(model, disc, &y1, (kk + 1) as f64 * dt, s[kk + 1][track::SCOPE]) {
            return Err(RolloutFailure { step: kk + 1, residual: 0.0, slack: Some(slack) });
        }
        y.push(y1.clone());
    }
    Ok(y)
}

/// Where the reduced model is slack in `y` at time `t` (the least tension, at or below
/// [`SLACK_TENSION_N`], but for a free tail's own zero), as the simulator stops there; the
/// complete model carries compression through its bending stiffness.
fn slack(model: &CableModel, disc: &AnyDisc, y: &[f64], t: f64, scope: f64) -> Option<Slack> {
    if model.is_full() {
        return None;
    }
    let nodes = disc.grid().nodes() - (model.tail == TailModel::Free) as usize;
    let (node, tension_n) = (0..nodes).map(|j| (j, disc.tension(y, j))).min_by(|a, b| a.1.total_cmp(&b.1))?;
    let reel = crate::disc::Reel { scope, rate: 0.0 };
    (tension_n <= SLACK_TENSION_N).then(|| Slack { time_s: t, node, tension_n, s_m: disc.arcs(Some(reel))[node] })
}

/// Why a rollout failed: the planning step (from 1) and the last residual, or where the
/// reduced model went slack.
#[derive(Clone, Debug)]
pub(super) struct RolloutFailure {
    pub step: usize,
    pub residual: f64,
    pub slack: Option<Slack>,
}

impl From<RolloutFailure> for PlanError {
    fn from(f: RolloutFailure) -> Self {
        match f.slack {
            Some(s) => PlanError::Slack(s),
            None => PlanError::Rollout { step: f.step, residual: f.residual },
        }
    }
}

/// The tension at or below which the reduced model is slack and its rollout stops, N (the
/// simulator's default `solver.slack_tension_n`): without tension the tension-and-drag model
/// loses its transverse stiffness and is ill-posed.
pub(crate) const SLACK_TENSION_N: f64 = 0.0;

fn residual_of(e: &NewtonError) -> f64 {
    match e {
        NewtonError::NoConvergence { residual, .. } => *residual,
        _ => f64::NAN,
    }
}

/// The reference size of each kind of quantity, for the Newton test and the steady end.
#[derive(Clone, Copy, Debug)]
pub(super) struct KindScale {
    force: f64,
    length: f64,
    moment: f64,
    strain: f64,
}

impl KindScale {
    pub(super) fn of(&self, kind: VarKind) -> f64 {
        match kind {
            VarKind::Force => self.force,
            VarKind::Length => self.length,
            // The complete model's moments and angular rates: the sizes its simulator's
            // Newton test uses.
            VarKind::Moment => self.moment,
            VarKind::Rate => 0.01,
            VarKind::Strain => self.strain,
            VarKind::Unit | VarKind::Speed => 1.0,
        }
    }
}

/// One world: its model on the planning grid, its steady start and its rollout's stepper.
pub(super) struct World<'a> {
    pub model: &'a CableModel,
    pub disc: AnyDisc,
    pub stepper: Stepper<'a>,
    /// The steady tow at the start.
    pub y0: Vec<f64>,
}

impl<'a> World<'a> {
    /// `model` on `problem`'s planning grid, its start (the steady tow towed at `tow`, or a
    /// re-plan's cable state) and the scales of its unknowns (a re-plan's are its maneuver's).
    pub(super) fn new(
        problem: &PlanProblem,
        model: &'a CableModel,
        tow: Vector3<f64>,
    ) -> Result<(Self, KindScale), PlanError> {
        match &problem.restart {
            Some(restart) => {
                Self::starting(problem, model, Start::State { y0: &restart.cable, sizes: &restart.sizes_from })
            }
            None => Self::starting(problem, model, Start::Steady(tow)),
        }
    }

    /// `model` on `problem`'s planning grid started from the cable state `y0`, its unknowns'
    /// sizes `y0`'s.
    pub(super) fn from_state(
        problem: &PlanProblem,
        model: &'a CableModel,
        y0: &[f64],
    ) -> Result<(Self, KindScale), PlanError> {
        Self::starting(problem, model, Start::State { y0, sizes: y0 })
    }

    /// The world from `start`. The rollout's Newton reuses its Jacobian while it contracts fast
    /// (as the simulator's does: the complete model's dual-number Jacobian was most of a
    /// complete-model plan's rollouts), converged to 1e-11 of every unknown's size.
    fn starting(
        problem: &PlanProblem,
        model: &'a CableModel,
        start: Start<'_>,
    ) -> Result<(Self, KindScale), PlanError> {
        let disc = AnyDisc::new(model, Grid::new(model, problem.segments));
        let mut stepper = Stepper::new(model, disc.clone(), 1.0, 1e-10, 30);
        let (y0, sizes) = match start {
            Start::State { y0, sizes } => {
                if let Some(bad) = [y0, sizes].into_iter().find(|y| y.len() != disc.n()) {
                    return Err(PlanError::RestartCable { given: bad.len(), unknowns: disc.n() });
                }
                (y0.to_vec(), Some(sizes))
            }
            Start::Steady(tow) => (
                sim::steady(&mut stepper, tow)
                    .map_err(|e| PlanError::SteadyTow { which: "at the start", reason: format!("{e}") })?,
                None,
            ),
        };
        let sizes = sizes.unwrap_or(&y0);
        let t_ref = (0..disc.grid().nodes()).fold(1.0f64, |m, j| m.max(disc.tension(sizes, j).abs()));
        let kind_scale = KindScale {
            force: t_ref,
            length: model.length(),
            moment: disc.moment_scale(sizes),
            strain: model.strain_scale(t_ref),
        };
        stepper.scale = (0..disc.n()).map(|j| kind_scale.of(disc.var_kind(j))).collect();
        stepper.tol = 1e-11;
        stepper.max_iter = 25;
        stepper.reuse_jacobian = true;
        Ok((Self { model, disc, stepper, y0 }, kind_scale))
    }
}

/// Where a world starts: the steady tow towed at a velocity, or a given cable state with the
/// state its unknowns' sizes are measured on (a re-plan: its maneuver's steady start).
enum Start<'s> {
    Steady(Vector3<f64>),
    State { y0: &'s [f64], sizes: &'s [f64] },
}

/// The nominal world and the scenarios' (robust planning), and the vessel's start: what a
/// set of controls is rolled out in.
pub(super) struct Worlds<'a> {
    pub nominal: World<'a>,
    pub scenarios: Vec<World<'a>>,
    /// The vessel's start.
    pub s0: Knot,
    /// Whether the boundary carries the winch (the knots' scope and rate).
    pub winch: bool,
}

impl Worlds<'_> {
    /// The reference of no steps: the start in every world.
    pub(super) fn start(&self) -> Reference {
        Reference {
            controls: Vec::new(),
            sigma: 0.0,
            s: vec![self.s0],
            y: vec![self.nominal.y0.clone()],
            worlds: self.scenarios.iter().map(|w| vec![w.y0.clone()]).collect(),
        }
    }

    /// The states the controls produce: the vessel's exact track, and the cable by the
    /// simulator's stepper (generalized-alpha at `rho_infinity = 1`: the box step) from
    /// the steady starts, in the nominal world and every scenario, each step started from
    /// `guess` (or the previous step).
    pub(super) fn rollout(
        &mut self,
        controls: &[StepControls],
        sigma: f64,
        guess: Option<&Guess<'_>>,
    ) -> Result<Reference, RolloutFailure> {
        let dt = sigma / controls.len() as f64;
        let s = track::integrate(self.s0, controls, sigma);
        let winch = self.winch;
        let n = &mut self.nominal;
        let mut nominal = || roll(n, &s, guess.map(|g| g.y), dt, winch);
        if self.scenarios.is_empty() {
            // No pool job: a thread outside rayon's pool (the first start) would wait for a
            // worker busy with another start.
            let y = nominal()?;
            return Ok(Reference { controls: controls.to_vec(), sigma, s, y, worlds: Vec::new() });
        }
        // The worlds are independent: rolled out in parallel (a robust plan's corners and
        // scenarios), each exactly as alone.
        let (y, worlds) = rayon::join(nominal, || {
            self.scenarios
                .par_iter_mut()
                .enumerate()
                .map(|(w, world)| {
                    let g = guess.map(|g| &g.worlds[w][..]);
                    roll(world, &s, g, dt, winch)
                })
                .collect::<Result<Vec<_>, _>>()
        });
        let y = y?;
        Ok(Reference { controls: controls.to_vec(), sigma, s, y, worlds: worlds? })
    }
}
