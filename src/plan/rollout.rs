//! Rollouts: the states a set of controls produces, by the vessel's track and the simulator's
//! own stepper on the planning grid; and the second-order correction of the final offset.

use nalgebra::Vector3;

use super::condense::{control, width};
use super::scp::Planner;
use super::track::{self, Knot};
use super::{PlanError, Slack};
use crate::disc::AnyDisc;
use crate::model::{CableModel, TailModel};
use crate::sim::stepper::NewtonError;
use crate::sim::Stepper;

/// A reference: controls and total time, and the states they produce (`s`, `y` at k = 0..K,
/// and each scenario's states). Every reference is a rollout, so it meets the dynamics exactly.
#[derive(Clone, Debug)]
pub(super) struct Reference {
    /// `(rho_(k+1), dv_k)` per step (see [`super::track`]).
    pub controls: Vec<[f64; 2]>,
    pub sigma: f64,
    pub s: Vec<Knot>,
    pub y: Vec<Vec<f64>>,
    /// Each scenario's states at k = 0..K.
    pub worlds: Vec<Vec<Vec<f64>>>,
}

/// Guesses of the states at every step, nominal and per scenario, for a rollout's Newton.
pub(super) struct Guess<'g> {
    pub y: &'g [Vec<f64>],
    pub worlds: &'g [Vec<Vec<f64>>],
}

/// One world's rollout along the track `s` from `y0` with `stepper`, every step started at the
/// guess if given (its rate makes the stepper's first iterate the guess), else at the previous
/// state; a reduced model stops where it goes slack.
fn roll(
    stepper: &mut Stepper<'_>,
    disc: &AnyDisc,
    model: &CableModel,
    s: &[Knot],
    y0: &[f64],
    guess: Option<&[Vec<f64>]>,
    dt: f64,
) -> Result<Vec<Vec<f64>>, RolloutFailure> {
    let ny = y0.len();
    let mut y = vec![y0.to_vec()];
    let mut rate = vec![0.0; ny];
    let (mut y1, mut ydot) = (vec![0.0; ny], vec![0.0; ny]);
    for kk in 0..s.len() - 1 {
        let bc = disc.tow_boundary(model, &y[kk], s[kk + 1][2], s[kk + 1][3]);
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
        if let Some(slack) = slack(model, disc, &y1, (kk + 1) as f64 * dt) {
            return Err(RolloutFailure { step: kk + 1, residual: 0.0, slack: Some(slack) });
        }
        y.push(y1.clone());
    }
    Ok(y)
}

/// Where the reduced model is slack in `y` at time `t` (the least tension, at or below
/// [`SLACK_TENSION_N`], but for a free tail's own zero), as the simulator stops there; the
/// complete model carries compression through its bending stiffness.
fn slack(model: &CableModel, disc: &AnyDisc, y: &[f64], t: f64) -> Option<Slack> {
    if model.is_full() {
        return None;
    }
    let nodes = disc.grid().nodes() - (model.tail == TailModel::Free) as usize;
    let (node, tension_n) = (0..nodes).map(|j| (j, disc.tension(y, j))).min_by(|a, b| a.1.total_cmp(&b.1))?;
    (tension_n <= SLACK_TENSION_N).then(|| Slack { time_s: t, node, tension_n, s_m: disc.grid().s[node] })
}

pub(super) fn vel(psi: f64, v: f64) -> Vector3<f64> {
    Vector3::new(v * psi.sin(), v * psi.cos(), 0.0)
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
pub const SLACK_TENSION_N: f64 = 0.0;

fn residual_of(e: &NewtonError) -> f64 {
    match e {
        NewtonError::NoConvergence { residual, .. } => *residual,
        _ => f64::NAN,
    }
}

impl Planner<'_> {
    /// The states the controls produce: the vessel's exact track, and the cable by the
    /// simulator's stepper (generalized-alpha at `rho_infinity = 1`: the box step) from
    /// the reference's initial states, in the nominal world and every scenario, each step
    /// started from `guess` (or the previous step).
    pub(super) fn rollout(
        &mut self,
        controls: &[[f64; 2]],
        sigma: f64,
        guess: Option<&Guess<'_>>,
    ) -> Result<Reference, RolloutFailure> {
        let dt = sigma / self.k() as f64;
        let s = track::integrate(self.reference.s[0], controls, sigma);
        let y0 = self.reference.y[0].clone();
        let model = &self.problem.model;
        let y = roll(&mut self.stepper, &self.disc, model, &s, &y0, guess.map(|g| g.y), dt)?;
        let mut worlds = Vec::with_capacity(self.worlds.len());
        for (w, world) in self.worlds.iter_mut().enumerate() {
            let y0 = &self.reference.worlds[w][0];
            let g = guess.map(|g| &g.worlds[w][..]);
            worlds.push(roll(&mut world.stepper, &world.disc, world.model, &s, y0, g, dt)?);
        }
        Ok(Reference { controls: controls.to_vec(), sigma, s, y, worlds })
    }

    /// A second-order correction: the step's linearisation misses the vessel's final offset
    /// (positions are nonlinear in the headings) by a little, which an exact penalty would
    /// punish and reject (the Maratos effect). Newton on the offset alone, moving the controls
    /// orthogonally to the heading and speed goals and the straight end, restores it. Kept only
    /// if no vessel limit gets worse.
    pub(super) fn correct_offset(&self, controls: &[[f64; 2]], sigma: f64) -> Option<Vec<[f64; 2]>> {
        let p = self.problem;
        let k = self.k();
        let dt = sigma / k as f64;
        let s0 = self.reference.s[0];
        let ncol = width(k);
        let mut c = controls.to_vec();
        for _ in 0..4 {
            let s = track::integrate(s0, &c, sigma);
            let (cross, grad) = track::cross(&s, &c, sigma, ncol);
            let e = cross - self.lines.vessel_offset_m;
            if e.abs() < 1e-6 {
                break;
            }
            let mut gp: Vec<f64> = (0..k).map(|j| grad[control(j, 0)]).collect();
            let mut gv: Vec<f64> = (0..k).map(|j| grad[control(j, 1)]).collect();
            // The straight end holds rho_K; the heading goal fixes the sum of the others.
            gp[k - 1] = 0.0;
            let mean_p = gp[..k - 1].iter().sum::<f64>() / (k - 1) as f64;
            gp[..k - 1].iter_mut().for_each(|x| *x -= mean_p);
            let mean_v = gv.iter().sum::<f64>() / k as f64;
            gv.iter_mut().for_each(|x| *x -= mean_v);
            let norm2: f64 = gp.iter().chain(&gv).map(|x| x * x).sum();
            if norm2 <= 0.0 {
                return None;
            }
            for j in 0..k {
                c[j][0] -= e * gp[j] / norm2;
                c[j][1] -= e * gv[j] / norm2;
            }
        }
        // No vessel limit may get worse than it was.
        let l = &p.limits;
        let (rmax, amax) = (l.turn_rate_deg_s.to_radians() * dt, l.accel_m_s2 * dt);
        let jmax = l.turn_accel_deg_s2.to_radians() * dt * dt;
        let mut v = s0[3];
        for j in 0..k {
            v += c[j][1];
            let prev = |cc: &[[f64; 2]]| if j > 0 { cc[j - 1][0] } else { 0.0 };
            let jump = (c[j][0] - prev(&c)).abs();
            let before = (controls[j][0] - prev(controls)).abs();
            if c[j][0].abs() > rmax.max(controls[j][0].abs()) + 1e-12
                || c[j][1].abs() > amax.max(controls[j][1].abs()) + 1e-12
                || jump > jmax.max(before) + 1e-12
                || v > l.speed_m_s[1] + 1e-9
                || v < l.speed_m_s[0] - 1e-9
            {
                return None;
            }
        }
        Some(c)
    }
}
