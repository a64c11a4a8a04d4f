//! The vessel's planned motion: turn rate and speed piecewise linear in time, heading and
//! position their exact integrals ([`crate::motion::KnotPath`] flies the same track).
//!
//! The controls of step `k` are `(rho_(k+1), dv_k)`: the turn rate at its end times the step
//! length (rad) and the speed change (m/s). With `rho` counted per step the heading
//! `psi_(k+1) = psi_k + (rho_k + rho_(k+1)) / 2` does not depend on the total time, so the heading
//! goal, the turn-rate limit `|rho_k| <= r_max sigma / K` and the speed rows are linear in the
//! decision variables. The turn acceleration over step `k` is `(rho_(k+1) - rho_k) / dt^2`.
//! The vessel starts at its start's turn rate `r_0` (`rho_0 = r_0 sigma / K`: 0 from a straight
//! start, not for a re-plan part-way through a turn) and the last control ends straight
//! (`rho_K = 0`).

use nalgebra::Vector3;

use super::decision::{Layout, SIGMA};
use super::{LineFrame, PlanProblem, StepControls};
use crate::disc::{Reel, ReelStep};
use crate::motion::{step_displacement, step_heading, step_quadrature};

/// A knot of the track: `(x, y, psi, v, r, L, w)` (m, m, rad, m/s, rad/s, and the winch's
/// scope, m, and rate, m/s).
pub(super) type Knot = [f64; 7];

/// Index of the scope in a [`Knot`].
pub(super) const SCOPE: usize = 5;
/// Index of the winch's rate in a [`Knot`].
pub(super) const WINCH: usize = 6;

/// The knots the controls produce from `s0` over total time `sigma`. The winch's rate changes
/// linearly over a step by its control, `w_(k+1) = w_k + dw_k`, and the scope is its integral,
/// `L_(k+1) = L_k + dt (w_k + w_(k+1)) / 2`.
pub(super) fn integrate(s0: Knot, controls: &[StepControls], sigma: f64) -> Vec<Knot> {
    let dt = sigma / controls.len() as f64;
    let mut s = Vec::with_capacity(controls.len() + 1);
    s.push(s0);
    let mut rho0 = s0[4] * dt;
    for c in controls {
        let a = *s.last().expect("start");
        let (rho1, dv, dw) = (c[0], c[1], c[2]);
        let (dx, dy) = step_displacement(a[2], a[3], rho0, rho1, dv, dt, 1.0);
        let w1 = a[WINCH] + dw;
        s.push([
            a[0] + dx,
            a[1] + dy,
            a[2] + 0.5 * (rho0 + rho1),
            a[3] + dv,
            rho1 / dt,
            a[SCOPE] + 0.5 * dt * (a[WINCH] + w1),
            w1,
        ]);
        rho0 = rho1;
    }
    s
}

/// The winch over step `kk` (knots `kk` and `kk + 1`), for the box step's boundary.
pub(super) fn reel_step(s: &[Knot], kk: usize) -> ReelStep {
    let at = |k: &Knot| Reel { scope: k[SCOPE], rate: k[WINCH] };
    ReelStep { start: at(&s[kk]), end: at(&s[kk + 1]) }
}

/// The gradient of the scope at knot `kk` in the subproblem's columns (`ncol` of them):
/// `L_kk = L_0 + (sigma / K) (kk w_0 + sum_(i < kk) (kk - i - 1/2) dw_i)`.
pub(super) fn scope_gradient(
    layout: Layout,
    s: &[Knot],
    controls: &[StepControls],
    sigma: f64,
    kk: usize,
    ncol: usize,
) -> Vec<f64> {
    let dt = sigma / controls.len() as f64;
    let mut grad = vec![0.0; ncol];
    grad[SIGMA] = (s[kk][SCOPE] - s[0][SCOPE]) / sigma;
    for i in 0..kk {
        grad[layout.control(i, 2)] = dt * (kk as f64 - i as f64 - 0.5);
    }
    grad
}

/// The final cross-track offset in the lines' `frame` (positive to starboard of its course)
/// of the track `s` made by `controls` over `sigma`, and its gradient in the subproblem's
/// columns (`ncol` of them).
pub(super) fn cross(
    layout: Layout,
    frame: &LineFrame,
    s: &[Knot],
    controls: &[StepControls],
    sigma: f64,
    ncol: usize,
) -> (f64, Vec<f64>) {
    let k_steps = controls.len();
    let dt = sigma / k_steps as f64;
    let h0 = frame.heading_rad;
    let g = |psi: f64| h0.cos() * psi.sin() - h0.sin() * psi.cos();
    let dg = |psi: f64| h0.cos() * psi.cos() + h0.sin() * psi.sin();
    // Per step: the value, the heading weight G_k = dt sum w v g'(psi) (what a shift of the
    // whole step's heading moves the offset by), the speed weight H_k = dt sum w g(psi), and
    // the parts of those seen by the step's own rho_k, rho_(k+1) and dv_k.
    let mut value = 0.0;
    let (mut heading_w, mut speed_w) = (vec![0.0; k_steps], vec![0.0; k_steps]);
    let (mut own_rho0, mut own_rho1, mut own_dv) = (vec![0.0; k_steps], vec![0.0; k_steps], vec![0.0; k_steps]);
    let start_rho = s[0][4] * dt;
    for k in 0..k_steps {
        let rho0 = if k == 0 { start_rho } else { controls[k - 1][0] };
        let (rho1, dv) = (controls[k][0], controls[k][1]);
        for &(q, w) in step_quadrature() {
            let psi = step_heading(s[k][2], rho0, rho1, q);
            let v = s[k][3] + dv * q;
            let (gv, dgv) = (g(psi), dg(psi));
            value += dt * w * v * gv;
            heading_w[k] += dt * w * v * dgv;
            speed_w[k] += dt * w * gv;
            own_rho0[k] += dt * w * v * dgv * (q - 0.5 * q * q);
            own_rho1[k] += dt * w * v * dgv * 0.5 * q * q;
            own_dv[k] += dt * w * gv * q;
        }
    }
    let mut grad = vec![0.0; ncol];
    // The start's rho_0 = r_0 sigma / K turns step 0 by its profile and every later step by 1/2.
    let by_start_rho = own_rho0[0] + 0.5 * heading_w[1..].iter().sum::<f64>();
    grad[SIGMA] = value / sigma + by_start_rho * s[0][4] / k_steps as f64;
    let value = value + frame.cross(s[0][0], s[0][1]);
    // rho_j (column control(j - 1, 0)) turns the heading of every later step by 1, of step j
    // by 1/2 plus its own profile, and of step j - 1 by its profile; dv_j speeds up every
    // later step by 1 and step j by its profile.
    let (mut later_h, mut later_s) = (0.0, 0.0);
    for j in (0..k_steps).rev() {
        grad[layout.control(j, 1)] = later_s + own_dv[j];
        let rho = j + 1;
        let mut d = own_rho1[j];
        if rho < k_steps {
            d += later_h - heading_w[rho] + 0.5 * heading_w[rho] + own_rho0[rho];
        }
        grad[layout.control(j, 0)] = d;
        later_h += heading_w[j];
        later_s += speed_w[j];
    }
    (value, grad)
}

/// The velocity over ground of heading `psi` (rad from north) at speed `v`.
pub(super) fn vel(psi: f64, v: f64) -> Vector3<f64> {
    Vector3::new(v * psi.sin(), v * psi.cos(), 0.0)
}

/// A second-order correction: the step's linearisation misses the vessel's final offset
/// (positions are nonlinear in the headings) by a little, which an exact penalty would
/// punish and reject (the Maratos effect). Newton on the offset alone, moving the controls
/// orthogonally to the heading and speed goals and the straight end, restores it. Kept only
/// if no vessel limit gets worse.
pub(super) fn correct_offset(
    p: &PlanProblem,
    s0: Knot,
    vessel_offset_m: f64,
    controls: &[StepControls],
    sigma: f64,
) -> Option<Vec<StepControls>> {
    let k = p.steps;
    let dt = sigma / k as f64;
    let layout = p.layout();
    let ncol = layout.width(k);
    let frame = p.line_frame();
    let mut c = controls.to_vec();
    for _ in 0..4 {
        let s = integrate(s0, &c, sigma);
        let (offset, grad) = cross(layout, &frame, &s, &c, sigma, ncol);
        let e = offset - vessel_offset_m;
        if e.abs() < 1e-6 {
            break;
        }
        let mut gp: Vec<f64> = (0..k).map(|j| grad[layout.control(j, 0)]).collect();
        let mut gv: Vec<f64> = (0..k).map(|j| grad[layout.control(j, 1)]).collect();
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
    let (rmax, amax) = (l.turn_rate_rad_s() * dt, l.accel_m_s2 * dt);
    let jmax = l.turn_accel_rad_s2() * dt * dt;
    let mut v = s0[3];
    for j in 0..k {
        v += c[j][1];
        let prev = |cc: &[StepControls]| if j > 0 { cc[j - 1][0] } else { s0[4] * dt };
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The central difference of `f` by column `col` (the time, or a control).
    fn central(
        layout: Layout,
        controls: &[StepControls],
        sigma: f64,
        col: usize,
        f: impl Fn(&[StepControls], f64) -> f64,
    ) -> f64 {
        let eps = if col == SIGMA { 1e-3 } else { 1e-6 };
        let run = |sgn: f64| {
            let (mut c, mut sg) = (controls.to_vec(), sigma);
            if col == SIGMA {
                sg += sgn * eps;
            } else {
                let (step, i) = layout.of_column(col);
                c[step][i] += sgn * eps;
            }
            f(&c, sg)
        };
        (run(1.0) - run(-1.0)) / (2.0 * eps)
    }

    /// The offset's gradient against central differences, every column.
    #[test]
    fn cross_gradient_matches_central_differences() {
        let k = 7;
        let controls: Vec<StepControls> = (0..k)
            .map(|i| [0.1 * ((i as f64) * 0.9).sin() * if i == k - 1 { 0.0 } else { 1.0 }, 0.02 * i as f64 - 0.05, 0.0])
            .collect();
        // A start part-way through a turn, measured in another start's frame.
        let s0 = [10.0, -5.0, 0.3, 3.0, 0.002, 1000.0, 0.0];
        let frame = LineFrame { x: -40.0, y: 25.0, heading_rad: 0.1 };
        let sigma = 500.0;
        let layout = Layout::new(false);
        let ncol = layout.width(k);
        let s = integrate(s0, &controls, sigma);
        let (value, grad) = cross(layout, &frame, &s, &controls, sigma, ncol);
        let h0 = frame.heading_rad;
        let direct = (s[k][0] - frame.x) * h0.cos() - (s[k][1] - frame.y) * h0.sin();
        assert!((value - direct).abs() < 1e-9, "{value} vs {direct}");
        for col in 0..ncol {
            let fd = central(layout, &controls, sigma, col, |c, sg| {
                cross(layout, &frame, &integrate(s0, c, sg), c, sg, ncol).0
            });
            assert!((fd - grad[col]).abs() < 1e-5 * (1.0 + fd.abs()), "column {col}: fd {fd} analytic {}", grad[col]);
        }
    }

    /// The scope's gradient against central differences, every column, the drum starting at a
    /// rate (a re-plan's start).
    #[test]
    fn scope_gradient_matches_central_differences() {
        let k = 6;
        let controls: Vec<StepControls> = (0..k).map(|i| [0.01, 0.0, 0.3 * ((i as f64) * 1.3).cos() - 0.1]).collect();
        let s0 = [0.0, 0.0, 0.0, 3.0, 0.0, 1000.0, 0.4];
        let (sigma, layout) = (300.0, Layout::new(true));
        let ncol = layout.width(k);
        let s = integrate(s0, &controls, sigma);
        for kk in 0..=k {
            let grad = scope_gradient(layout, &s, &controls, sigma, kk, ncol);
            for col in 0..ncol {
                let fd = central(layout, &controls, sigma, col, |c, sg| integrate(s0, c, sg)[kk][SCOPE]);
                assert!(
                    (fd - grad[col]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "knot {kk} column {col}: fd {fd} analytic {}",
                    grad[col]
                );
            }
        }
    }
}
