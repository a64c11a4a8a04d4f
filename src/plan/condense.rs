//! Condensing: the rollout's sensitivities to the decision variables, so the subproblem has
//! only the total time and the controls as unknowns.
//!
//! Every reference is a rollout, so the box step holds exactly at each step; linearised,
//! `dR/dy1 dy(k+1) + dR/dy0 dy(k) + dR/d(dt) dsigma / K + dR/ds ds(k+1) = 0`, and since `dR/dy1`
//! is the simulator's Newton matrix (banded, factorised once per step) the states' deviations
//! are linear maps of the decision deviations: `dy(k) = S_k d`. Propagating `S_k` costs a
//! banded solve with `1 + 2k` right-hand sides per step; the subproblem then has `1 + 2K`
//! columns instead of `K` cable states, and its rows are the bands and the end conditions
//! only. Without this the KKT system of the sparse transcription is a two-dimensional grid
//! (nodes x steps) whose factorisation grew as `K ny^3`: 27 s per subproblem at 30 nodes and
//! 100 steps, against a fraction of a second condensed.

use super::decision::{control, width, SIGMA};
use super::rollout::Reference;
use super::LineFrame;
use crate::disc::AnyDisc;
use crate::model::CableModel;

/// The rollout's sensitivities, row-major with `ncol` columns (only the first `width(k)` of
/// step `k` can be non-zero).
pub(super) struct Sensitivities {
    pub ncol: usize,
    /// `d y_k / d(sigma, controls)`, `ny x ncol`, for k = 0..=K.
    pub y: Vec<Vec<f64>>,
    /// `d depth(node j) / d(...)` for nodes 1..=nz (row `j - 1`), for k = 0..=K.
    pub z: Vec<Vec<f64>>,
    /// `d cross_K / d(...)`: the vessel's final offset in the lines' frame.
    pub cross: Vec<f64>,
}

/// A failure to condense: the box step's Newton matrix was singular at this step.
#[derive(Debug)]
pub(super) struct SingularStep(pub usize);

/// Propagates the sensitivities along the rollout `r` (its track, controls and total time) of
/// one world's states `y` (the nominal `r.y` or a scenario's); `nz` is the deepest node whose
/// depth is constrained, `frame` the lines' (for the final offset).
pub(super) fn sensitivities(
    model: &CableModel,
    any: &AnyDisc,
    r: &Reference,
    y: &[Vec<f64>],
    nz: usize,
    frame: &LineFrame,
) -> Result<Sensitivities, SingularStep> {
    let Reference { s, controls, sigma, .. } = r;
    let sigma = *sigma;
    let k_steps = y.len() - 1;
    let ny = y[0].len();
    let ncol = width(k_steps);
    let dt = sigma / k_steps as f64;
    let start_rate = s[0][4];
    let mut sy = vec![vec![0.0; ny * ncol]];
    let mut pivots = Vec::new();
    for kk in 0..k_steps {
        let (y0, y1) = (&y[kk], &y[kk + 1]);
        let (psi, v) = (s[kk + 1][2], s[kk + 1][3]);
        // The current's change with the step's length is left out (the rollout has it exactly).
        let bc = any.tow_boundary(model, y0, psi, v).at_time((kk + 1) as f64 * dt);
        let step = any.box_step(model, y0, y1, dt, bc);
        let w = width(kk + 1);
        let mut rhs = vec![0.0; ny * ncol];
        step.d_old.mul_many_add(&sy[kk], &mut rhs, ncol, width(kk));
        for i in 0..ny {
            rhs[i * ncol + SIGMA] += step.d_dt[i] / k_steps as f64;
        }
        // The boundary rows' dependence on the tow point's heading and speed at step k+1: the
        // speed is the sum of the changes 0..=k, the heading psi_0 + sum (rho_j + rho_(j+1)) / 2,
        // so rho_1..rho_k count whole, rho_(k+1) (control k) half, and the start's
        // rho_0 = r_0 sigma / K half (through sigma).
        for (row, dpsi, dv) in any.tow_boundary_derivative(model, y1, psi, v) {
            rhs[row * ncol + SIGMA] += 0.5 * dpsi * start_rate / k_steps as f64;
            for j in 0..=kk {
                let half = if j == kk { 0.5 } else { 1.0 };
                rhs[row * ncol + control(j, 0)] += half * dpsi;
                rhs[row * ncol + control(j, 1)] += dv;
            }
        }
        let mut d_new = step.d_new;
        d_new.factorize(&mut pivots).map_err(|_| SingularStep(kk + 1))?;
        d_new.solve_many_in_place(&pivots, &mut rhs, ncol, w);
        rhs.iter_mut().for_each(|x| *x = -*x);
        sy.push(rhs);
    }
    let z = (0..=k_steps).map(|kk| depth_rows(model, any, &y[kk], &sy[kk], ncol, width(kk), nz)).collect();
    let (_, cross) = super::track::cross(frame, s, controls, sigma, ncol);
    Ok(Sensitivities { ncol, y: sy, z, cross })
}

/// Depth sensitivities by the chain of chords from the tow point (fixed):
/// `depth_j = depth_(j-1) - chord_(j-1).z`.
fn depth_rows(model: &CableModel, d: &AnyDisc, y: &[f64], sy: &[f64], ncol: usize, w: usize, nz: usize) -> Vec<f64> {
    let mut out = vec![0.0; nz * ncol];
    let mut row = vec![0.0; w];
    for j in 1..=nz {
        let i = j - 1;
        for (col, g) in d.chord(model, y, i).1 {
            if g.z != 0.0 {
                let s = &sy[col * ncol..col * ncol + w];
                row.iter_mut().zip(s).for_each(|(r, x)| *r -= g.z * x);
            }
        }
        out[i * ncol..i * ncol + w].copy_from_slice(&row);
    }
    out
}
