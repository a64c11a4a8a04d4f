//! The constraint catalogue: the soft rows (bands and end conditions, penalised) with their
//! gradients, and the hard rows (vessel limits and the heading and speed goal, linear in the
//! decision deviations), each a function of a reference.

use nalgebra::Vector3;
use serde::Serialize;

use super::decision::{Rows, SIGMA};
use super::rollout::{KindScale, Reference, Worlds};
use super::track::{SCOPE, WINCH};
use super::{GoalLines, PlanProblem};
use crate::disc::AnyDisc;
use crate::model::CableModel;

/// What a soft constraint is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SoftKind {
    /// The depth band, deep side.
    DepthDeep,
    /// The depth band, shallow side.
    DepthShallow,
    /// The least tension on the constrained nodes.
    LeastTension,
    /// The largest tension at the tow point.
    TowTension,
    /// The cable's tangent, velocity and tension steady over the last step.
    SteadyEnd,
    /// The array at its steady depth at the end.
    SteadyDepth,
    /// The vessel's final cross-track offset.
    FinalOffset,
    /// The array on the new line at the end.
    ArrayOnLine,
}

impl SoftKind {
    /// The unit the constraint is measured in, for people.
    pub(crate) fn unit_name(self) -> &'static str {
        match self {
            Self::LeastTension | Self::TowTension => "N",
            Self::SteadyEnd => "of its size",
            _ => "m",
        }
    }

    /// Whether it is one of the depth and tension bands (not an end condition).
    pub(crate) fn is_band(self) -> bool {
        matches!(self, Self::DepthDeep | Self::DepthShallow | Self::LeastTension | Self::TowTension)
    }
}

impl std::fmt::Display for SoftKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::DepthDeep => "depth band (deep side)",
            Self::DepthShallow => "depth band (shallow side)",
            Self::LeastTension => "least tension",
            Self::TowTension => "tow tension",
            Self::SteadyEnd => "steady at the end",
            Self::SteadyDepth => "array at its steady depth at the end",
            Self::FinalOffset => "final offset",
            Self::ArrayOnLine => "array on the line",
        })
    }
}

/// What a soft constraint's gradient is taken in.
#[derive(Clone, Copy, Debug)]
pub(super) enum Var {
    /// Cable unknown `i` at step `k`.
    Y(usize, usize),
    /// Depth of node `j` at step `k`.
    Z(usize, usize),
    /// Cable unknown `i` at step `k` in scenario `w`.
    WorldY(usize, usize, usize),
    /// Depth of node `j` at step `k` in scenario `w`.
    WorldZ(usize, usize, usize),
    /// The vessel's final cross-track offset.
    Cross,
    /// The winch's scope at step `k`.
    Scope(usize),
    /// The total time.
    Sigma,
}

/// A constraint the penalty keeps soft: `value <= 0` (or `= 0`), its gradient, and the unit
/// it is counted in.
pub(super) struct Soft {
    pub kind: SoftKind,
    pub value: f64,
    pub grad: Vec<(Var, f64)>,
    pub unit: f64,
    pub equality: bool,
}

impl Soft {
    pub fn violation(&self) -> f64 {
        if self.equality {
            self.value.abs() / self.unit
        } else {
            self.value.max(0.0) / self.unit
        }
    }
}

/// Depth of every node of `y` on `d` with the first section `scope` long (`None`: as built), m.
pub(super) fn depths_on(d: &AnyDisc, model: &CableModel, y: &[f64], scope: Option<f64>) -> Vec<f64> {
    let top = Vector3::new(0.0, 0.0, -model.tow_depth);
    let reel = scope.map(|scope| crate::disc::Reel { scope, rate: 0.0 });
    d.positions_reeled(model, y, top, reel).iter().map(|r| -r.z).collect()
}

/// The penalty units, what one unit of violation is in each constraint's measure: a metre of
/// depth weighs a tenth, so 10 m of depth, 10 N of least tension (floors are a few hundred
/// newtons), 1 kN of tow tension (peaks are some kilonewtons) and 10 m of offset count alike.
pub(super) const DEPTH_UNIT_M: f64 = 10.0;
/// See [`DEPTH_UNIT_M`].
pub(super) const LEAST_TENSION_UNIT_N: f64 = 10.0;
/// See [`DEPTH_UNIT_M`].
pub(super) const TOW_TENSION_UNIT_N: f64 = 1000.0;
/// See [`DEPTH_UNIT_M`].
pub(super) const OFFSET_UNIT_M: f64 = 10.0;

/// Position of node `j` of `y` on `d` along `dir` relative to the tow point, and its gradient
/// with respect to the cable state (columns of `y`): the sum of the chords above it. With the
/// first section `scope` long its chords are stretched to it, and the last value is the
/// position's derivative by the scope (0 without).
fn along(
    d: &AnyDisc,
    model: &CableModel,
    y: &[f64],
    j: usize,
    dir: Vector3<f64>,
    scope: Option<f64>,
) -> (f64, Vec<(usize, f64)>, f64) {
    let grid = d.grid();
    let (first, built) = (grid.first_section_end(), grid.s[grid.first_section_end()]);
    let mut value = 0.0;
    let mut by_scope = 0.0;
    let mut grad = Vec::new();
    for i in 0..j {
        let (chord, g) = d.chord(model, y, i);
        let factor = match scope {
            Some(l) if i < first => {
                by_scope += chord.dot(&dir) / built;
                l / built
            }
            _ => 1.0,
        };
        value += factor * chord.dot(&dir);
        grad.extend(g.into_iter().map(|(col, d)| (col, factor * d.dot(&dir))).filter(|(_, v)| *v != 0.0));
    }
    (value, grad, by_scope)
}

/// The constraints of a problem: what its rows are measured against (the unknowns' scales,
/// the steady tow at the goal, the new lines).
pub(super) struct Constraints<'a> {
    problem: &'a PlanProblem,
    /// Reference size of each kind of quantity.
    pub kind_scale: KindScale,
    /// Depth of every node in the steady tow at the goal's speed and heading.
    pub steady_depths: Vec<f64>,
    /// The vessel's and the array's new lines (the feathers of the steady tows).
    pub lines: GoalLines,
}

impl<'a> Constraints<'a> {
    /// The constraints of `problem` measured against these.
    pub(super) fn new(
        problem: &'a PlanProblem,
        kind_scale: KindScale,
        steady_depths: Vec<f64>,
        lines: GoalLines,
    ) -> Self {
        Self { problem, kind_scale, steady_depths, lines }
    }

    fn k(&self) -> usize {
        self.problem.steps
    }

    /// The depth and tension bands at step `kk` of one world's states `y` (`world`: a
    /// scenario's index, `None` for the nominal world).
    pub(super) fn bands(
        &self,
        d: &AnyDisc,
        model: &CableModel,
        y: &[f64],
        world: Option<usize>,
        (kk, scope): (usize, Option<f64>),
        out: &mut Vec<Soft>,
    ) {
        let b = &self.problem.bands;
        let var_y = |i: usize| world.map_or(Var::Y(kk, i), |w| Var::WorldY(w, kk, i));
        let var_z = |j: usize| world.map_or(Var::Z(kk, j), |w| Var::WorldZ(w, kk, j));
        let depths = depths_on(d, model, y, scope);
        for j in b.depth_nodes[0]..=b.depth_nodes[1] {
            let depth = depths[j];
            // The tow point (node 0) is held at its depth: no gradient.
            let col = |sgn: f64| if j == 0 { vec![] } else { vec![(var_z(j), sgn)] };
            out.push(Soft {
                kind: SoftKind::DepthDeep,
                value: depth - b.depth_m.deep,
                grad: col(1.0),
                unit: DEPTH_UNIT_M,
                equality: false,
            });
            out.push(Soft {
                kind: SoftKind::DepthShallow,
                value: b.depth_m.shallow - depth,
                grad: col(-1.0),
                unit: DEPTH_UNIT_M,
                equality: false,
            });
            if b.min_tension_n.is_finite() {
                out.push(Soft {
                    kind: SoftKind::LeastTension,
                    value: b.min_tension_n - d.tension(y, j),
                    grad: vec![(var_y(d.tension_index(j)), -1.0)],
                    unit: LEAST_TENSION_UNIT_N,
                    equality: false,
                });
            }
        }
        out.push(Soft {
            kind: SoftKind::TowTension,
            value: d.tension(y, 0) - b.max_tow_tension_n,
            grad: vec![(var_y(d.tension_index(0)), 1.0)],
            unit: TOW_TENSION_UNIT_N,
            equality: false,
        });
    }

    /// The soft constraints at a reference, with their gradients: the bands at every step, the
    /// goal and the steady, on-the-line end.
    pub(super) fn soft(&self, worlds: &Worlds, r: &Reference) -> Vec<Soft> {
        let p = self.problem;
        let k = self.k();
        let b = &p.bands;
        let d = &worlds.nominal.disc;
        let mut out = Vec::new();
        let scope = |kk: usize| p.winch.as_ref().map(|_| r.s[kk][SCOPE]);
        // The bands at every step, in the nominal world and in every scenario.
        for kk in 1..=k {
            self.bands(d, &p.model, &r.y[kk], None, (kk, scope(kk)), &mut out);
            for (w, world) in worlds.scenarios.iter().enumerate() {
                self.bands(&world.disc, world.model, &r.worlds[w][kk], Some(w), (kk, scope(kk)), &mut out);
            }
        }
        // Steady at the end: over the last step every steady quantity (tangent, velocity,
        // tension; see `AnyDisc::steady_quantities`) changes at a rate of at most tol x its size
        // per settling time (cable length / final speed). Linear in sigma.
        let settle = p.model.length() / p.goal.speed_m_s.max(p.limits.speed_m_s[0]);
        let (now, before) = (d.steady_quantities(&r.y[k]), d.steady_quantities(&r.y[k - 1]));
        for (q1, q0) in now.into_iter().zip(before) {
            let size = self.kind_scale.of(q1.kind);
            let per_sigma = p.goal.steady_tol * size / (k as f64 * settle);
            for sgn in [1.0, -1.0] {
                let mut grad: Vec<(Var, f64)> = q1.grad.iter().map(|&(c, x)| (Var::Y(k, c), sgn * x)).collect();
                grad.extend(q0.grad.iter().map(|&(c, x)| (Var::Y(k - 1, c), -sgn * x)));
                grad.push((Var::Sigma, -per_sigma));
                out.push(Soft {
                    kind: SoftKind::SteadyEnd,
                    value: sgn * (q1.value - q0.value) - per_sigma * r.sigma,
                    grad,
                    unit: size,
                    equality: false,
                });
            }
        }
        // The goal: the vessel's offset, and the array settled and on the new line.
        let end = r.s[k];
        let frame = p.line_frame();
        let h0 = frame.heading_rad;
        let normal = Vector3::new(h0.cos(), -h0.sin(), 0.0);
        let cross = frame.cross(end[0], end[1]);
        out.push(Soft {
            kind: SoftKind::FinalOffset,
            value: cross - self.lines.vessel_offset_m,
            grad: vec![(Var::Cross, 1.0)],
            unit: OFFSET_UNIT_M,
            equality: true,
        });
        if let Some(tol) = p.goal.steady_depth_m {
            let depths = depths_on(d, &p.model, &r.y[k], scope(k));
            for j in b.depth_nodes[0].max(1)..=b.depth_nodes[1] {
                let off = depths[j] - self.steady_depths[j];
                for sgn in [1.0, -1.0] {
                    out.push(Soft {
                        kind: SoftKind::SteadyDepth,
                        value: sgn * off - tol,
                        grad: vec![(Var::Z(k, j), sgn)],
                        unit: DEPTH_UNIT_M,
                        equality: false,
                    });
                }
            }
        }
        if let Some(tol) = p.goal.array_on_line_m {
            for j in b.depth_nodes[0]..=b.depth_nodes[1] {
                let (side, g, by_scope) = along(d, &p.model, &r.y[k], j, normal, scope(k));
                let off = cross + side - self.lines.array_offset_m;
                for sgn in [1.0, -1.0] {
                    let mut grad: Vec<(Var, f64)> = g.iter().map(|(i, v)| (Var::Y(k, *i), sgn * v)).collect();
                    grad.push((Var::Cross, sgn));
                    if by_scope != 0.0 {
                        grad.push((Var::Scope(k), sgn * by_scope));
                    }
                    out.push(Soft {
                        kind: SoftKind::ArrayOnLine,
                        value: sgn * off - tol,
                        grad,
                        unit: OFFSET_UNIT_M,
                        equality: false,
                    });
                }
            }
        }
        out
    }

    /// The goal heading, rad, in the turn nearest to `psi`.
    pub(super) fn goal_heading(&self, psi: f64) -> f64 {
        crate::angle::nearest_turn(self.problem.goal.heading_rad(), psi)
    }

    /// Violation of the depth and tension bands only, in penalty units: how the start is chosen.
    pub(super) fn band_violation(&self, worlds: &Worlds, r: &Reference) -> f64 {
        self.soft(worlds, r).iter().filter(|s| s.kind.is_band()).map(Soft::violation).sum()
    }

    /// Summed violation of every soft constraint, in penalty units.
    pub(super) fn violation(&self, worlds: &Worlds, r: &Reference) -> f64 {
        self.soft(worlds, r).iter().map(Soft::violation).sum()
    }

    /// The vessel limits at every knot and step, and the heading and speed goal and the
    /// straight end, linear in the decision deviations (natural units): every candidate and
    /// every rollout along the step meets them; `time_cap` caps the time (smoothing).
    pub(super) fn hard_rows(&self, r: &Reference, time_cap: Option<f64>) -> (Rows, Rows) {
        let p = self.problem;
        let k = self.k();
        let sigma = r.sigma;
        let layout = p.layout();
        let control = |kk: usize, i: usize| layout.control(kk, i);
        let (mut eq, mut ineq) = (Rows::default(), Rows::default());
        let (vmin, vmax) = (p.limits.speed_m_s[0], p.limits.speed_m_s[1]);
        let kf = k as f64;
        let rmax = p.limits.turn_rate_rad_s() / kf;
        let amax = p.limits.accel_m_s2 / kf;
        let jmax = p.limits.turn_accel_rad_s2() / (kf * kf);
        let mut speed_row = Vec::with_capacity(k);
        for kk in 1..=k {
            // The speed at knot kk is the sum of the changes before it.
            speed_row.push((control(kk - 1, 1), 1.0));
            let v = r.s[kk][3];
            ineq.push(&speed_row, vmax - v);
            let neg: Vec<(usize, f64)> = speed_row.iter().map(|(c, x)| (*c, -x)).collect();
            ineq.push(&neg, v - vmin);
        }
        let start_rho_per_sigma = r.start_rho_per_sigma();
        for kk in 0..k {
            let [rho1, dv, _] = r.controls[kk];
            let rho0 = if kk > 0 { r.controls[kk - 1][0] } else { r.start_rho() };
            for sgn in [1.0, -1.0] {
                // The turn rate at knot kk + 1, |rho| <= r_max sigma / K, and the acceleration,
                // |dv| <= a_max sigma / K.
                ineq.push(&[(control(kk, 0), sgn), (SIGMA, -rmax)], rmax * sigma - sgn * rho1);
                ineq.push(&[(control(kk, 1), sgn), (SIGMA, -amax)], amax * sigma - sgn * dv);
                // The turn acceleration over the step, the first (from straight) and the last
                // (to straight) included: |rho_(k+1) - rho_k| <= j_max (sigma / K)^2, by a
                // tangent that under-estimates sigma^2.
                let mut row = vec![(control(kk, 0), sgn), (SIGMA, -2.0 * jmax * sigma)];
                if kk > 0 {
                    row.push((control(kk - 1, 0), -sgn));
                } else {
                    row[1].1 -= sgn * start_rho_per_sigma;
                }
                ineq.push(&row, jmax * sigma * sigma - sgn * (rho1 - rho0));
            }
        }
        let longest = time_cap.map_or(p.time_s[1], |cap| cap.min(p.time_s[1]));
        ineq.push(&[(SIGMA, 1.0)], longest - sigma);
        ineq.push(&[(SIGMA, -1.0)], sigma - p.time_s[0]);
        let end = r.s[k];
        // psi_K = psi_0 + rho_0 / 2 + rho_1 + ... + rho_(K-1) + rho_K / 2 (rho_0 = r_0 sigma / K).
        let mut heading: Vec<(usize, f64)> =
            (0..k).map(|j| (control(j, 0), if j + 1 == k { 0.5 } else { 1.0 })).collect();
        heading.push((SIGMA, 0.5 * start_rho_per_sigma));
        let speed: Vec<(usize, f64)> = (0..k).map(|j| (control(j, 1), 1.0)).collect();
        eq.push(&heading, self.goal_heading(end[2]) - end[2]);
        eq.push(&speed, p.goal.speed_m_s - end[3]);
        // Straight at the end.
        eq.push(&[(control(k - 1, 0), 1.0)], -r.controls[k - 1][0]);
        if let Some(w) = &p.winch {
            self.winch_rows(w, r, &mut eq, &mut ineq);
        }
        (eq, ineq)
    }

    /// The winch's rows: its rate within its limit at every knot, `|w_k| <= w_max` with
    /// `w_k = w_0 + sum_(i < k) dw_i`; its rate's change over every step,
    /// `|dw_k| <= a_max sigma / K`; the scope within the drum's limits at every knot (the scope
    /// is bilinear in the time and the controls: linearised, exact at convergence); at rest at
    /// the end, and on the goal's scope if there is one.
    fn winch_rows(&self, w: &super::PlanWinch, r: &Reference, eq: &mut Rows, ineq: &mut Rows) {
        let p = self.problem;
        let k = self.k();
        let layout = p.layout();
        let ncol = layout.width(k);
        let amax = w.accel_m_s2 / k as f64;
        let mut rate_row = Vec::with_capacity(k);
        for kk in 0..k {
            let dw = r.controls[kk][2];
            for sgn in [1.0, -1.0] {
                ineq.push(&[(layout.control(kk, 2), sgn), (SIGMA, -amax)], amax * r.sigma - sgn * dw);
            }
            rate_row.push((layout.control(kk, 2), 1.0));
            let rate = r.s[kk + 1][WINCH];
            ineq.push(&rate_row, w.rate_m_s - rate);
            let neg: Vec<(usize, f64)> = rate_row.iter().map(|(c, x)| (*c, -x)).collect();
            ineq.push(&neg, w.rate_m_s + rate);
            let grad = super::track::scope_gradient(layout, &r.s, &r.controls, r.sigma, kk + 1, ncol);
            let row: Vec<(usize, f64)> = grad.iter().enumerate().map(|(c, g)| (c, *g)).filter(|x| x.1 != 0.0).collect();
            let scope = r.s[kk + 1][SCOPE];
            ineq.push(&row, w.scope_m[1] - scope);
            let neg: Vec<(usize, f64)> = row.iter().map(|(c, x)| (*c, -x)).collect();
            ineq.push(&neg, scope - w.scope_m[0]);
            if kk + 1 == k {
                if let Some(goal) = w.goal_scope_m {
                    eq.push(&row, goal - scope);
                }
            }
        }
        eq.push(&rate_row, -r.s[k][WINCH]);
    }
}
