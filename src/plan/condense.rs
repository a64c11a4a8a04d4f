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

use super::decision::{Layout, SIGMA};
use super::rollout::Reference;
use super::track::{self, SCOPE};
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
    /// `d L_k / d(...)`: the winch's scope at every knot (empty without a winch).
    pub scope: Vec<Vec<f64>>,
    /// Where the columns are.
    pub layout: Layout,
}

/// A failure to condense: the box step's Newton matrix was singular at this step.
#[derive(Debug)]
pub(super) struct SingularStep(pub usize);

/// Propagates the sensitivities along the rollout `r` (its track, controls and total time) of
/// one world's states `y` (the nominal `r.y` or a scenario's); `nz` is the deepest node whose
/// depth is constrained, `frame` the lines' (for the final offset).
pub(super) fn sensitivities(
    layout: Layout,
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
    let winch = layout.stride > 2;
    let ncol = layout.width(k_steps);
    let dt = sigma / k_steps as f64;
    let start_rate = s[0][4];
    // The scope at every knot as a row of the columns (with the winch).
    let scope_rows: Vec<Vec<f64>> = if winch {
        (0..=k_steps).map(|kk| track::scope_gradient(layout, s, controls, sigma, kk, ncol)).collect()
    } else {
        Vec::new()
    };
    let mut sy = vec![vec![0.0; ny * ncol]];
    let mut pivots = Vec::new();
    for kk in 0..k_steps {
        let (y0, y1) = (&y[kk], &y[kk + 1]);
        let (psi, v) = (s[kk + 1][2], s[kk + 1][3]);
        // The current's change with the step's length is left out (the rollout has it exactly).
        let bc = any.tow_boundary(model, y0, psi, v).at_time((kk + 1) as f64 * dt);
        let bc = if winch { bc.with_reel(Some(track::reel_step(s, kk))) } else { bc };
        let step = any.box_step(model, y0, y1, dt, bc);
        let w = layout.width(kk + 1);
        let mut rhs = vec![0.0; ny * ncol];
        step.d_old.mul_many_add(&sy[kk], &mut rhs, ncol, layout.width(kk));
        // The winch's scope and rate at both knots: the scope's rows, and the rate
        // `w_j = w_0 + sum_(i < j) dw_i`.
        if let Some(d_reel) = any.box_step_reel_derivative(model, y0, y1, dt, bc) {
            let [d_l0, d_w0, d_l1, d_w1] = &d_reel;
            for i in 0..ny {
                for (c, (a, b)) in scope_rows[kk].iter().zip(&scope_rows[kk + 1]).enumerate().take(w) {
                    rhs[i * ncol + c] += d_l0[i] * a + d_l1[i] * b;
                }
                for j in 0..=kk {
                    let by_rate = if j < kk { d_w0[i] + d_w1[i] } else { d_w1[i] };
                    rhs[i * ncol + layout.control(j, 2)] += by_rate;
                }
            }
        }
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
                rhs[row * ncol + layout.control(j, 0)] += half * dpsi;
                rhs[row * ncol + layout.control(j, 1)] += dv;
            }
        }
        let mut d_new = step.d_new;
        d_new.factorize(&mut pivots).map_err(|_| SingularStep(kk + 1))?;
        d_new.solve_many_in_place(&pivots, &mut rhs, ncol, w);
        rhs.iter_mut().for_each(|x| *x = -*x);
        sy.push(rhs);
    }
    let z = (0..=k_steps)
        .map(|kk| {
            let scope = winch.then(|| (s[kk][SCOPE], &scope_rows[kk][..]));
            depth_rows(model, any, &y[kk], &sy[kk], ncol, layout.width(kk), nz, scope)
        })
        .collect();
    let (_, cross) = super::track::cross(layout, frame, s, controls, sigma, ncol);
    Ok(Sensitivities { ncol, y: sy, z, cross, scope: scope_rows, layout })
}

/// Depth sensitivities by the chain of chords from the tow point (fixed):
/// `depth_j = depth_(j-1) - chord_(j-1).z`. With the winch (`scope`: the scope and its row of
/// the columns) the first section's chords are as long as the scope makes them,
/// `chord_i (L / L_0)`, and move with it.
#[allow(clippy::too_many_arguments)]
fn depth_rows(
    model: &CableModel,
    d: &AnyDisc,
    y: &[f64],
    sy: &[f64],
    ncol: usize,
    w: usize,
    nz: usize,
    scope: Option<(f64, &[f64])>,
) -> Vec<f64> {
    let mut out = vec![0.0; nz * ncol];
    let mut row = vec![0.0; w];
    let grid = d.grid();
    let (first, built) = (grid.first_section_end(), grid.s[grid.first_section_end()]);
    for j in 1..=nz {
        let i = j - 1;
        let (chord, grads) = d.chord(model, y, i);
        let stretched = scope.filter(|_| i < first);
        let factor = stretched.map_or(1.0, |(l, _)| l / built);
        for (col, g) in grads {
            if g.z != 0.0 {
                let s = &sy[col * ncol..col * ncol + w];
                row.iter_mut().zip(s).for_each(|(r, x)| *r -= factor * g.z * x);
            }
        }
        if let Some((_, by_scope)) = stretched {
            let c = chord.z / built;
            row.iter_mut().zip(by_scope).for_each(|(r, x)| *r -= c * x);
        }
        out[i * ncol..i * ncol + w].copy_from_slice(&row);
    }
    out
}
