//! One step of the box scheme in time as a transcription constraint, with its exact Jacobians:
//! the building block of the maneuver planner's linearisation.
//!
//! At `rho_infinity = 1` generalized-alpha is the box scheme in time, `Y = (y0 + y1)/2`,
//! `Ydot = (y1 - y0)/dt`, so a step's residual `R(y0, y1, dt, bc)` depends on the two states
//! only, not on the history of rates. The Jacobians come from the same assembly the simulator
//! uses: `dR/dy1` at levels `(1/2, 1/dt)`; `dR/dy0` is the part through `(Y, Ydot)` at levels
//! `(1/2, -1/dt)`, without the rows imposed at `n + 1`; `dR/d(dt)` is the `Ydot` part applied
//! to `-(y1 - y0)/dt^2`; three assemblies give the three (the Jacobian is linear in the
//! levels). The boundary is the one [`AnyDisc::tow_boundary`] gives from `y0`:
//! the complete model's roll gauge then depends on `y0` too, which `dR/dy0` includes.

use super::{AnyDisc, Boundary, EvalPoint, Levels};
use crate::linalg::BandMatrix;
use crate::model::CableModel;

/// A linearised box step.
#[derive(Clone, Debug)]
pub struct BoxStep {
    /// `R(y0, y1, dt, bc)`.
    pub residual: Vec<f64>,
    /// `dR/dy1`.
    pub d_new: BandMatrix,
    /// `dR/dy0`.
    pub d_old: BandMatrix,
    /// `dR/d(dt)`.
    pub d_dt: Vec<f64>,
}

impl AnyDisc {
    /// The residual of one box step from `y0` to `y1` over `dt`, and its exact Jacobians.
    pub fn box_step(&self, model: &CableModel, y0: &[f64], y1: &[f64], dt: f64, bc: Boundary) -> BoxStep {
        let n = self.n();
        let ym: Vec<f64> = y0.iter().zip(y1).map(|(a, b)| 0.5 * (a + b)).collect();
        let yd: Vec<f64> = y0.iter().zip(y1).map(|(a, b)| (b - a) / dt).collect();
        let mut residual = vec![0.0; n];
        let mut scratch = vec![0.0; n];
        let at = |cy: f64, cd: f64| EvalPoint {
            y_new: y1,
            y_mid: &ym,
            ydot_mid: &yd,
            top: bc,
            levels: Levels { cy, cd },
            time: bc.time - 0.5 * dt,
            reel: bc.reel.map(|r| r.at(0.5)),
        };
        // The assembly's Jacobian is linear in its levels, `J(cy, cd) = C + cy A + cd B` (`C`:
        // the rows imposed at n+1, constraints and boundary values, at every level), so three
        // assemblies give all three: `d_new = J(1/2, 1/dt)`, `C = J(0, 0)`, `B = J(0, 1) - C`,
        // and `dR/dy0 = A/2 - B/dt = d_new - 2 B/dt - C`.
        let mut d_new = self.new_jacobian();
        self.assemble(model, &at(0.5, 1.0 / dt), &mut residual, Some(&mut d_new));
        let mut at_new = self.new_jacobian();
        self.assemble(model, &at(0.0, 0.0), &mut scratch, Some(&mut at_new));
        let mut rate = self.new_jacobian();
        self.assemble(model, &at(0.0, 1.0), &mut scratch, Some(&mut rate));
        rate.add_scaled(-1.0, &at_new);
        let mut d_old = d_new.clone();
        d_old.add_scaled(-2.0 / dt, &rate);
        d_old.add_scaled(-1.0, &at_new);
        // The complete model's roll gauge follows the old step's tow-point frame.
        if let AnyDisc::Full(d) = self {
            let (row, g) = d.gauge_reference_derivative(y1, bc.frame_ref);
            for (k, v) in g.into_iter().enumerate() {
                d_old.add(row, d.node_offset(0) + super::full::P + k, v);
            }
        }
        let w: Vec<f64> = yd.iter().map(|v| -v / dt).collect();
        let mut d_dt = vec![0.0; n];
        rate.mul_vec(&w, &mut d_dt);
        BoxStep { residual, d_new, d_old, d_dt }
    }

    /// The box step's residual's derivatives with respect to the winch at the step's start
    /// and end, `dR/d(L_0, w_0, L_1, w_1)` (scope, m, and rate, m/s), by central differences
    /// of the residual (the map enters every first-section cell, smoothly): `None` without a
    /// winch in `bc`.
    pub fn box_step_reel_derivative(
        &self,
        model: &CableModel,
        y0: &[f64],
        y1: &[f64],
        dt: f64,
        bc: Boundary,
    ) -> Option<[Vec<f64>; 4]> {
        let reel = bc.reel?;
        let n = self.n();
        let ym: Vec<f64> = y0.iter().zip(y1).map(|(a, b)| 0.5 * (a + b)).collect();
        let yd: Vec<f64> = y0.iter().zip(y1).map(|(a, b)| (b - a) / dt).collect();
        let residual = |r: super::ReelStep| {
            let top = Boundary { reel: Some(r), ..bc };
            let at = EvalPoint {
                y_new: y1,
                y_mid: &ym,
                ydot_mid: &yd,
                top,
                levels: Levels { cy: 0.5, cd: 1.0 / dt },
                time: bc.time - 0.5 * dt,
                reel: Some(r.at(0.5)),
            };
            let mut out = vec![0.0; n];
            self.assemble(model, &at, &mut out, None);
            out
        };
        // The residual is linear in the rates (the convection and the tow point's pay-out).
        let scope_step = 1e-5 * reel.start.scope.abs().max(1.0);
        let rate_step = 1e-4;
        let derivative = |which: usize| {
            let h = if which.is_multiple_of(2) { scope_step } else { rate_step };
            let moved = |sgn: f64| {
                let mut r = reel;
                let end = if which < 2 { &mut r.start } else { &mut r.end };
                if which.is_multiple_of(2) {
                    end.scope += sgn * h;
                } else {
                    end.rate += sgn * h;
                }
                residual(r)
            };
            let (a, b) = (moved(1.0), moved(-1.0));
            a.iter().zip(&b).map(|(x, y)| (x - y) / (2.0 * h)).collect::<Vec<f64>>()
        };
        Some([derivative(0), derivative(1), derivative(2), derivative(3)])
    }
}
