//! The reduced (tension and drag) discretisation: unit tangent, velocity and tension (and the
//! height with a sheared current) at every node; per cell the box average of the momentum and
//! compatibility equations, built from the terms of `model::reduced`.

use nalgebra::{Matrix3, Vector3};

use super::{EvalPoint, Grid, ReelMap};
use crate::linalg::BandMatrix;
use crate::model::reduced::{
    compatibility, distributed_load, drogue_drag, inertia, momentum, stretch, stretched_tangent_rate,
};
use crate::model::{CableModel, TailModel};

/// Offsets of the unknowns within a node block.
pub mod var {
    /// Unit tangent `q` (3).
    pub(crate) const Q: usize = 0;
    /// Velocity `u` (3).
    pub const U: usize = 3;
    /// Tension `T`.
    pub const T: usize = 6;
    /// Height `z` (only when the current is sheared).
    pub(crate) const Z: usize = 7;
}

/// The discretised cable: grid, layout and band pattern.
#[derive(Clone, Debug)]
pub struct Discretisation {
    /// The grid.
    pub grid: Grid,
    /// Unknowns per node (7, or 8 with depth).
    pub nv: usize,
    /// Equations per cell (6, or 7 with depth).
    pub nc: usize,
    /// Top boundary equations (3, or 4 with depth).
    pub ntop: usize,
    /// Whether depth is carried.
    pub with_depth: bool,
    /// Whether the tail is free (its boundary rows reach back to node N-1).
    free_tail: bool,
    kl: usize,
    ku: usize,
}

impl Discretisation {
    /// Lays out the unknowns for `model` on `grid`.
    pub fn new(model: &CableModel, grid: Grid) -> Self {
        let with_depth = model.needs_depth();
        let nv = if with_depth { 8 } else { 7 };
        let free_tail = model.tail == TailModel::Free;
        let mut d = Self { grid, nv, nc: nv - 1, ntop: nv - 4, with_depth, free_tail, kl: 0, ku: 0 };
        let (mut kl, mut ku) = (0usize, 0usize);
        for row in 0..d.n() {
            let (lo, hi) = d.row_columns(row);
            kl = kl.max(row.saturating_sub(lo));
            ku = ku.max(hi.saturating_sub(row));
        }
        d.kl = kl;
        d.ku = ku;
        d
    }

    /// Lower and upper bandwidths of the Jacobian.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    /// Number of unknowns (= equations).
    pub fn n(&self) -> usize {
        self.nv * self.grid.nodes()
    }

    /// A Jacobian of the right band pattern.
    pub fn new_jacobian(&self) -> BandMatrix {
        BandMatrix::zeros(self.n(), self.kl, self.ku)
    }

    fn cell_row(&self, i: usize) -> usize {
        self.ntop + i * (1 + self.nc)
    }

    fn bottom_row(&self) -> usize {
        self.ntop + self.grid.cells() * (1 + self.nc)
    }

    /// First and last column a row can touch (the fixed pattern).
    pub(crate) fn row_columns(&self, row: usize) -> (usize, usize) {
        let nv = self.nv;
        let n_cells = self.grid.cells();
        if row < self.ntop {
            return (0, nv - 1);
        }
        if row >= self.bottom_row() {
            let first = if self.free_tail { n_cells - 1 } else { n_cells };
            return (first * nv, (n_cells + 1) * nv - 1);
        }
        let i = (row - self.ntop) / (1 + self.nc);
        let k = (row - self.ntop) % (1 + self.nc);
        if k == 0 {
            (i * nv, (i + 1) * nv - 1)
        } else {
            (i * nv, (i + 2) * nv - 1)
        }
    }

    /// The node an equation row belongs to (for failure reports): a cell row maps to its first node.
    pub fn row_node(&self, row: usize) -> usize {
        if row < self.ntop {
            0
        } else if row >= self.bottom_row() {
            self.grid.cells()
        } else {
            (row - self.ntop) / (1 + self.nc)
        }
    }

    /// Node `j`'s block of a state vector.
    pub fn node<'a>(&self, y: &'a [f64], j: usize) -> &'a [f64] {
        &y[j * self.nv..(j + 1) * self.nv]
    }

    /// Unit tangent at node `j`.
    pub fn q(&self, y: &[f64], j: usize) -> Vector3<f64> {
        let b = j * self.nv + var::Q;
        Vector3::new(y[b], y[b + 1], y[b + 2])
    }

    /// Velocity at node `j`.
    pub fn u(&self, y: &[f64], j: usize) -> Vector3<f64> {
        let b = j * self.nv + var::U;
        Vector3::new(y[b], y[b + 1], y[b + 2])
    }

    /// Tension at node `j`.
    pub fn tension(&self, y: &[f64], j: usize) -> f64 {
        y[j * self.nv + var::T]
    }

    fn z(&self, y: &[f64], j: usize, model: &CableModel) -> f64 {
        if self.with_depth {
            y[j * self.nv + var::Z]
        } else {
            -model.tow_depth
        }
    }

    /// Node positions from the tow point at `top`, every cell at its built length.
    pub fn positions(&self, model: &CableModel, y: &[f64], top: Vector3<f64>) -> Vec<Vector3<f64>> {
        self.positions_mapped(model, y, top, &super::ReelMap::new(&self.grid, None))
    }

    /// Positions of the nodes (trapezoidal integral of `e q` from the tow point at `top`), the
    /// first section's cells as long as `map` says.
    pub(crate) fn positions_mapped(
        &self,
        model: &CableModel,
        y: &[f64],
        top: Vector3<f64>,
        map: &ReelMap,
    ) -> Vec<Vector3<f64>> {
        let mut r = Vec::with_capacity(self.grid.nodes());
        r.push(top);
        for i in 0..self.grid.cells() {
            let sec = &model.sections[self.grid.cell_section[i]];
            let h = map.cell_length(&self.grid, i);
            let pa = self.q(y, i) * stretch(sec, self.tension(y, i)).0;
            let pb = self.q(y, i + 1) * stretch(sec, self.tension(y, i + 1)).0;
            let next = r[i] + (pa + pb) * (0.5 * h);
            r.push(next);
        }
        r
    }

    /// Cell `i`'s chord `r_(i+1) - r_i` (the trapezoid of `e q`) and its gradient: the columns it
    /// depends on with `d chord / d y_col`.
    pub fn chord(&self, model: &CableModel, y: &[f64], i: usize) -> (Vector3<f64>, Vec<(usize, Vector3<f64>)>) {
        let sec = &model.sections[self.grid.cell_section[i]];
        let half_h = 0.5 * (self.grid.s[i + 1] - self.grid.s[i]);
        let mut chord = Vector3::zeros();
        let mut grad = Vec::with_capacity(8);
        for node in [i, i + 1] {
            let (e, de) = stretch(sec, self.tension(y, node));
            let q = self.q(y, node);
            chord += q * (half_h * e);
            for c in 0..3 {
                grad.push((node * self.nv + var::Q + c, Vector3::ith(c, half_h * e)));
            }
            grad.push((node * self.nv + var::T, q * (half_h * de)));
        }
        (chord, grad)
    }

    /// Residual (and, if asked, Jacobian with respect to `at.y_new`) at `at`: the tow point's
    /// velocity (and height) at `n + 1`, per cell the unit-tangent constraint at `n + 1` and the
    /// box-averaged equations, and the tail's conditions.
    pub fn assemble(&self, model: &CableModel, at: &EvalPoint<'_>, res: &mut [f64], mut jac: Option<&mut BandMatrix>) {
        let EvalPoint { y_new, y_mid, ydot_mid, top, levels: lv, .. } = *at;
        let nv = self.nv;
        if let Some(j) = jac.as_deref_mut() {
            j.clear();
        }
        // Top: the tow point's velocity (and depth) at n+1; under a winch its material moves
        // along the tangent, u_0 = v + rate e q_0.
        let u0 = self.u(y_new, 0);
        for k in 0..3 {
            res[k] = u0[k] - top.velocity[k];
        }
        if let Some(j) = jac.as_deref_mut() {
            for k in 0..3 {
                j.add(k, var::U + k, 1.0);
            }
        }
        if let Some(reel) = top.reel.map(|r| r.end).filter(|r| r.rate != 0.0) {
            let (q0, t0) = (self.q(y_new, 0), self.tension(y_new, 0));
            let (e, de) = stretch(&model.sections[0], t0);
            for k in 0..3 {
                res[k] -= reel.rate * e * q0[k];
            }
            if let Some(j) = jac.as_deref_mut() {
                for k in 0..3 {
                    j.add(k, var::Q + k, -reel.rate * e);
                    j.add(k, var::T, -reel.rate * de * q0[k]);
                }
            }
        }
        if self.with_depth {
            res[3] = y_new[var::Z] - top.z;
            if let Some(j) = jac.as_deref_mut() {
                j.add(3, var::Z, 1.0);
            }
        }
        let n_cells = self.grid.cells();
        let map = ReelMap::new(&self.grid, at.reel);
        for i in 0..n_cells {
            let row = self.cell_row(i);
            // Node constraint |q|^2 = 1 at n+1.
            let qn = self.q(y_new, i);
            res[row] = 0.5 * (qn.norm_squared() - 1.0);
            if let Some(j) = jac.as_deref_mut() {
                for k in 0..3 {
                    j.add(row, i * nv + var::Q + k, qn[k]);
                }
            }
            self.cell(
                model,
                i,
                at,
                &map,
                &mut res[row + 1..row + 1 + self.nc],
                jac.as_deref_mut().map(|j| (j, row + 1)),
            );
        }
        let row = self.bottom_row();
        let nn = n_cells;
        let qn = self.q(y_new, nn);
        match model.tail {
            TailModel::Free => {
                let qm = self.q(y_new, nn - 1);
                res[row] = self.tension(y_new, nn);
                for k in 0..3 {
                    res[row + 1 + k] = qn[k] - qm[k];
                }
                if let Some(j) = jac.as_deref_mut() {
                    j.add(row, nn * nv + var::T, 1.0);
                    for k in 0..3 {
                        j.add(row + 1 + k, nn * nv + var::Q + k, 1.0);
                        j.add(row + 1 + k, (nn - 1) * nv + var::Q + k, -1.0);
                    }
                }
            }
            TailModel::Drogue { drag_area, weight, mass } => {
                let drag_factor = model.drogue_drag_factor(drag_area);
                res[row] = 0.5 * (qn.norm_squared() - 1.0);
                let q = self.q(y_mid, nn);
                let t = self.tension(y_mid, nn);
                let z = self.z(y_mid, nn, model);
                let (uc, duc) = model.current.at(at.time, z);
                let rel = self.u(y_mid, nn) - uc;
                let (drag, jd) = drogue_drag(drag_factor, &rel);
                let acc = self.u(ydot_mid, nn);
                let r = q * t - drag + Vector3::new(0.0, 0.0, weight) + acc * mass;
                for k in 0..3 {
                    res[row + 1 + k] = r[k];
                }
                if let Some(j) = jac {
                    let c0 = nn * nv;
                    for k in 0..3 {
                        j.add(row, c0 + var::Q + k, qn[k]);
                        j.add(row + 1 + k, c0 + var::Q + k, t * lv.cy);
                        j.add(row + 1 + k, c0 + var::T, q[k] * lv.cy);
                        j.add(row + 1 + k, c0 + var::U + k, mass * lv.cd);
                        for m in 0..3 {
                            j.add(row + 1 + k, c0 + var::U + m, -jd[(k, m)] * lv.cy);
                        }
                        if self.with_depth {
                            j.add(row + 1 + k, c0 + var::Z, (jd * duc)[k] * lv.cy);
                        }
                    }
                }
            }
        }
    }

    /// Cell `i`'s box-averaged momentum and compatibility (and height) equations, and their
    /// Jacobian rows from `row` when asked; `map` gives the cell's length and, under a winch,
    /// its nodes' speeds through the material.
    #[inline]
    fn cell(
        &self,
        model: &CableModel,
        i: usize,
        at: &EvalPoint<'_>,
        map: &ReelMap,
        res: &mut [f64],
        jac: Option<(&mut BandMatrix, usize)>,
    ) {
        let (y, yd, lv) = (at.y_mid, at.ydot_mid, at.levels);
        let sec = &model.sections[self.grid.cell_section[i]];
        let (a, b) = (i, i + 1);
        let h = map.cell_length(&self.grid, i);
        let (qa, qb) = (self.q(y, a), self.q(y, b));
        let (ua, ub) = (self.u(y, a), self.u(y, b));
        let (ta, tb) = (self.tension(y, a), self.tension(y, b));
        let (za, zb) = (self.z(y, a, model), self.z(y, b, model));
        let (mut qda, mut qdb) = (self.q(yd, a), self.q(yd, b));
        let (uda, udb) = (self.u(yd, a), self.u(yd, b));
        let (mut tda, mut tdb) = (self.tension(yd, a), self.tension(yd, b));
        let mut acc = (uda + udb) * 0.5;
        // Under a winch the nodes move through the material at speeds (sa, sb): the material
        // rates are the nodes' own less the convection, y_t|_sigma = y_t|_j - s_j y_sigma.
        let moving = map.moving() && i < self.grid.first_section_end();
        let (sa, sb) = if moving { (map.node_speed(&self.grid, a), map.node_speed(&self.grid, b)) } else { (0.0, 0.0) };
        if moving {
            let (dq, dt) = ((qb - qa) / h, (tb - ta) / h);
            qda -= dq * sa;
            qdb -= dq * sb;
            tda -= dt * sa;
            tdb -= dt * sb;
            acc -= (ub - ua) * (0.5 * (sa + sb) / h);
        }

        // The model's point terms at the box centre; the flux (q T)_s differenced across the
        // cell, the stretched tangent's rate averaged over its two nodes.
        let qm = (qa + qb) * 0.5;
        let um = (ua + ub) * 0.5;
        let load = distributed_load(model, sec, &qm, &um, 0.5 * (ta + tb), at.time, 0.5 * (za + zb));
        let inert = inertia(sec, &qm, &acc);
        let mom = momentum(&((qb * tb - qa * ta) / h), &load, &inert);
        let (ea, de) = stretch(sec, ta);
        let (eb, _) = stretch(sec, tb);
        let pda = stretched_tangent_rate(sec, &qa, &qda, ta, tda);
        let pdb = stretched_tangent_rate(sec, &qb, &qdb, tb, tdb);
        let comp = compatibility(&((ub - ua) / h), &((pda + pdb) * 0.5));
        for k in 0..3 {
            res[k] = mom[k];
            res[3 + k] = comp[k];
        }
        if self.with_depth {
            res[6] = (zb - za) / h - 0.5 * (ea * qa.z + eb * qb.z);
        }
        let Some((jac, row)) = jac else { return };
        let nv = self.nv;
        let (cy, cd) = (lv.cy, lv.cd);
        let put3 = |jac: &mut BandMatrix, r0: usize, c0: usize, m: &Matrix3<f64>| {
            for r in 0..3 {
                for c in 0..3 {
                    let v = m[(r, c)];
                    if v != 0.0 {
                        jac.add(r0 + r, c0 + c, v);
                    }
                }
            }
        };
        let dq_common = (load.d_q - inert.d_q) * (0.5 * cy);
        let du_common = load.d_u * (0.5 * cy) - inert.d_a * (0.5 * cd);
        let dt_common = load.d_t * (0.5 * cy);
        for (node, sign, qj, tj, qdj, tdj, ej) in [(a, -1.0, qa, ta, qda, tda, ea), (b, 1.0, qb, tb, qdb, tdb, eb)] {
            let c0 = node * nv;
            // Momentum.
            let dq = dq_common + Matrix3::identity() * (sign * tj / h * cy);
            put3(jac, row, c0 + var::Q, &dq);
            put3(jac, row, c0 + var::U, &du_common);
            let dt = dt_common + qj * (sign / h * cy);
            for k in 0..3 {
                jac.add(row + k, c0 + var::T, dt[k]);
            }
            if self.with_depth {
                let dz = load.d_z * (0.5 * cy);
                for k in 0..3 {
                    jac.add(row + k, c0 + var::Z, dz[k]);
                }
            }
            // Compatibility: (u_b - u_a)/h - mean(e q_dot + de T_dot q).
            for k in 0..3 {
                jac.add(row + 3 + k, c0 + var::U + k, sign / h * cy);
                jac.add(row + 3 + k, c0 + var::Q + k, -0.5 * (de * tdj * cy + ej * cd));
                jac.add(row + 3 + k, c0 + var::T, -0.5 * de * (qdj[k] * cy + qj[k] * cd));
            }
            if moving {
                // The convection's part: the difference across the cell in the rates.
                let c = sign * cy / h;
                put3(jac, row, c0 + var::U, &(inert.d_a * (0.5 * (sa + sb) * c)));
                let wq = 0.5 * c * (ea * sa + eb * sb);
                let wt = (qa * sa + qb * sb) * (0.5 * c * de);
                for k in 0..3 {
                    jac.add(row + 3 + k, c0 + var::Q + k, wq);
                    jac.add(row + 3 + k, c0 + var::T, wt[k]);
                }
            }
            if self.with_depth {
                jac.add(row + 6, c0 + var::Z, sign / h * cy);
                jac.add(row + 6, c0 + var::Q + 2, -0.5 * ej * cy);
                jac.add(row + 6, c0 + var::T, -0.5 * de * qj.z * cy);
            }
        }
    }
}
