//! Discretisation: the grid, the layout of unknowns and equations, and the box-scheme residual
//! with its exact sparse Jacobian (a band whose pattern is fixed when the grid is built).
//!
//! Nodes `0..=N` run from the tow point to the tail; cell `i` joins nodes `i` and `i+1` and lies
//! inside one section. Each cell contributes the box average of the continuous residual
//! (`model::reduced::point_residual`): fluxes differenced across the cell, loads and inertia at the
//! cell centre. The time levels are supplied by the stepper: nodal states `Y` (at `n + alpha_f`),
//! rates `Ydot` (at `n + alpha_m`), new states `y` (at `n + 1`), with `dY/dy = cy`, `dYdot/dy = cd`.
//! The steady problem is the same residual with `Ydot = 0`, `cy = 1`, `cd = 0`.

pub mod full;
pub mod linear;

use nalgebra::{Matrix3, Vector3};

use crate::linalg::BandMatrix;
use crate::model::reduced::{distributed_load, drogue_drag, inertia, stretch};
use crate::model::{CableModel, SectionModel, TailModel};

/// Offsets of the unknowns within a node block.
pub mod var {
    /// Unit tangent `q` (3).
    pub const Q: usize = 0;
    /// Velocity `u` (3).
    pub const U: usize = 3;
    /// Tension `T`.
    pub const T: usize = 6;
    /// Height `z` (only when the current is sheared).
    pub const Z: usize = 7;
}

/// The spatial grid: node arc lengths and the section of each cell.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Unstretched arc length of each node from the tow point, m.
    pub s: Vec<f64>,
    /// Section index of each cell.
    pub cell_section: Vec<usize>,
}

impl Grid {
    /// Splits the cable into about `segments` cells, at least one per section, with nodes at
    /// section joints (each cell lies in one section).
    pub fn new(model: &CableModel, segments: usize) -> Self {
        let total = model.length();
        let mut s = vec![0.0];
        let mut cell_section = Vec::new();
        let mut s0 = 0.0;
        for (k, sec) in model.sections.iter().enumerate() {
            let n = ((segments as f64) * sec.length / total).round().max(1.0) as usize;
            for j in 1..=n {
                s.push(s0 + sec.length * j as f64 / n as f64);
                cell_section.push(k);
            }
            s0 += sec.length;
        }
        Self { s, cell_section }
    }

    /// Number of cells `N`.
    pub fn cells(&self) -> usize {
        self.cell_section.len()
    }

    /// Number of nodes `N + 1`.
    pub fn nodes(&self) -> usize {
        self.s.len()
    }
}

/// Time-level coefficients of one residual evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Levels {
    /// `dY/dy_{n+1}` (alpha_f; 1 for steady).
    pub cy: f64,
    /// `dYdot/dy_{n+1}` (alpha_m / (gamma dt); 0 for steady).
    pub cd: f64,
}

/// Boundary values at `n + 1`: the tow point's motion and frame, and any torque on the tail.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boundary {
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Height (z up), m: minus the tow depth, plus any heave.
    pub z: f64,
    /// Complete model: the tow-point frame of the previous step, for the roll gauge.
    pub frame_ref: [f64; 4],
    /// Complete model with a clamped end: the held tangent.
    pub clamp: Option<Vector3<f64>>,
    /// Complete model with torsion: twisting moment applied at the tail, N m.
    pub tail_torque: f64,
}

impl Boundary {
    /// Velocity and height only (the reduced model needs no more).
    pub fn new(velocity: Vector3<f64>, z: f64) -> Self {
        Self { velocity, z, frame_ref: [1.0, 0.0, 0.0, 0.0], clamp: None, tail_torque: 0.0 }
    }
}

/// What an unknown measures, for scaling Newton's convergence test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// Direction (tangent or quaternion component): scale 1.
    Unit,
    /// Velocity.
    Speed,
    /// Force.
    Force,
    /// Moment.
    Moment,
    /// Length.
    Length,
    /// Angular rate.
    Rate,
}

/// A discretisation of either model: the reduced path runs its own code, untouched by the
/// complete model's unknowns.
#[derive(Clone, Debug)]
pub enum AnyDisc {
    /// Tension and drag (6 unknowns, unit-vector tangent).
    Reduced(Discretisation),
    /// The complete field equations (quaternion frame).
    Full(full::FullDiscretisation),
}

impl From<Discretisation> for AnyDisc {
    fn from(d: Discretisation) -> Self {
        AnyDisc::Reduced(d)
    }
}

impl From<full::FullDiscretisation> for AnyDisc {
    fn from(d: full::FullDiscretisation) -> Self {
        AnyDisc::Full(d)
    }
}

impl AnyDisc {
    /// The discretisation the model needs.
    pub fn new(model: &CableModel, grid: Grid) -> Self {
        if model.is_full() {
            AnyDisc::Full(full::FullDiscretisation::new(model, grid))
        } else {
            AnyDisc::Reduced(Discretisation::new(model, grid))
        }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        match self {
            AnyDisc::Reduced(d) => &d.grid,
            AnyDisc::Full(d) => &d.grid,
        }
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        match self {
            AnyDisc::Reduced(d) => d.n(),
            AnyDisc::Full(d) => d.n(),
        }
    }

    /// The node nearest unknown `k` (for failure reports).
    pub fn col_node(&self, k: usize) -> usize {
        match self {
            AnyDisc::Reduced(d) => k / d.nv,
            AnyDisc::Full(d) => (k.saturating_sub(d.lay.nx) / d.lay.nb).min(d.grid.cells()),
        }
    }

    /// A Jacobian of the right band pattern.
    pub fn new_jacobian(&self) -> BandMatrix {
        match self {
            AnyDisc::Reduced(d) => d.new_jacobian(),
            AnyDisc::Full(d) => d.new_jacobian(),
        }
    }

    /// Residual and, if asked, Jacobian (see [`Discretisation::assemble`]).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn assemble(
        &self,
        model: &CableModel,
        y_new: &[f64],
        y_mid: &[f64],
        ydot_mid: &[f64],
        top: Boundary,
        lv: Levels,
        res: &mut [f64],
        jac: Option<&mut BandMatrix>,
    ) {
        match self {
            AnyDisc::Reduced(d) => d.assemble(model, y_new, y_mid, ydot_mid, top, lv, res, jac),
            AnyDisc::Full(d) => d.assemble(model, y_new, y_mid, ydot_mid, top, lv, res, jac),
        }
    }

    /// The node of an equation row.
    pub fn row_node(&self, row: usize) -> usize {
        match self {
            AnyDisc::Reduced(d) => d.row_node(row),
            AnyDisc::Full(d) => d.row_node(row),
        }
    }

    /// Tension at node `j`.
    pub fn tension(&self, y: &[f64], j: usize) -> f64 {
        match self {
            AnyDisc::Reduced(d) => d.tension(y, j),
            AnyDisc::Full(d) => d.tension(y, j),
        }
    }

    /// Velocity at node `j`.
    pub fn u(&self, y: &[f64], j: usize) -> Vector3<f64> {
        match self {
            AnyDisc::Reduced(d) => d.u(y, j),
            AnyDisc::Full(d) => d.u(y, j),
        }
    }

    /// Unit tangent at node `j`.
    pub fn tangent(&self, y: &[f64], j: usize) -> Vector3<f64> {
        match self {
            AnyDisc::Reduced(d) => d.q(y, j),
            AnyDisc::Full(d) => d.tangent(y, j),
        }
    }

    /// Node positions from the tow point at `top`.
    pub fn positions(&self, model: &CableModel, y: &[f64], top: Vector3<f64>) -> Vec<Vector3<f64>> {
        match self {
            AnyDisc::Reduced(d) => d.positions(model, y, top),
            AnyDisc::Full(d) => d.positions(model, y, top),
        }
    }

    /// The tow-point frame (complete model), for the next step's roll gauge.
    pub fn top_frame(&self, y: &[f64]) -> [f64; 4] {
        match self {
            AnyDisc::Reduced(_) => [1.0, 0.0, 0.0, 0.0],
            AnyDisc::Full(d) => d.quaternion(y, 0),
        }
    }

    /// What unknown `k` (global index) measures.
    pub fn var_kind(&self, k: usize) -> VarKind {
        match self {
            AnyDisc::Reduced(d) => match k % d.nv {
                var::T => VarKind::Force,
                3..=5 => VarKind::Speed,
                var::Z => VarKind::Length,
                _ => VarKind::Unit,
            },
            AnyDisc::Full(d) => d.var_kind_at(k),
        }
    }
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
    pub fn row_columns(&self, row: usize) -> (usize, usize) {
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

    /// Positions of the nodes (trapezoidal integral of `e q` from the tow point at `top`).
    pub fn positions(&self, model: &CableModel, y: &[f64], top: Vector3<f64>) -> Vec<Vector3<f64>> {
        let mut r = Vec::with_capacity(self.grid.nodes());
        r.push(top);
        for i in 0..self.grid.cells() {
            let sec = &model.sections[self.grid.cell_section[i]];
            let h = self.grid.s[i + 1] - self.grid.s[i];
            let pa = self.q(y, i) * stretch(sec, self.tension(y, i)).0;
            let pb = self.q(y, i + 1) * stretch(sec, self.tension(y, i + 1)).0;
            let next = r[i] + (pa + pb) * (0.5 * h);
            r.push(next);
        }
        r
    }

    /// Residual (and, if asked, Jacobian with respect to `y_new`).
    ///
    /// `y_new`: states at `n + 1`; `y_mid`: at `n + alpha_f`; `ydot_mid`: rates at `n + alpha_m`;
    /// `top`: the tow point's velocity and height at `n + 1`.
    #[allow(clippy::too_many_arguments)]
    pub fn assemble(
        &self,
        model: &CableModel,
        y_new: &[f64],
        y_mid: &[f64],
        ydot_mid: &[f64],
        top: Boundary,
        lv: Levels,
        res: &mut [f64],
        mut jac: Option<&mut BandMatrix>,
    ) {
        let nv = self.nv;
        if let Some(j) = jac.as_deref_mut() {
            j.clear();
        }
        // Top: the tow point's velocity (and depth) at n+1.
        let u0 = self.u(y_new, 0);
        for k in 0..3 {
            res[k] = u0[k] - top.velocity[k];
        }
        if let Some(j) = jac.as_deref_mut() {
            for k in 0..3 {
                j.add(k, var::U + k, 1.0);
            }
        }
        if self.with_depth {
            res[3] = y_new[var::Z] - top.z;
            if let Some(j) = jac.as_deref_mut() {
                j.add(3, var::Z, 1.0);
            }
        }
        let n_cells = self.grid.cells();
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
            let sec = &model.sections[self.grid.cell_section[i]];
            self.cell(
                model,
                sec,
                i,
                y_mid,
                ydot_mid,
                lv,
                &mut res[row + 1..row + 1 + self.nc],
                jac.as_deref_mut(),
                row + 1,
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
            TailModel::Drogue { drag_factor, weight, mass } => {
                res[row] = 0.5 * (qn.norm_squared() - 1.0);
                let q = self.q(y_mid, nn);
                let t = self.tension(y_mid, nn);
                let z = self.z(y_mid, nn, model);
                let (uc, duc) = model.current.at_height(z);
                let rel = self.u(y_mid, nn) - uc;
                let (drag, jd) = drogue_drag(drag_factor, &rel);
                let acc = self.u(ydot_mid, nn);
                let r = q * t - drag + Vector3::new(0.0, 0.0, weight) + acc * mass;
                for k in 0..3 {
                    res[row + 1 + k] = r[k];
                }
                if let Some(j) = jac.as_deref_mut() {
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

    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn cell(
        &self,
        model: &CableModel,
        sec: &SectionModel,
        i: usize,
        y: &[f64],
        yd: &[f64],
        lv: Levels,
        res: &mut [f64],
        jac: Option<&mut BandMatrix>,
        row: usize,
    ) {
        let (a, b) = (i, i + 1);
        let h = self.grid.s[b] - self.grid.s[a];
        let (qa, qb) = (self.q(y, a), self.q(y, b));
        let (ua, ub) = (self.u(y, a), self.u(y, b));
        let (ta, tb) = (self.tension(y, a), self.tension(y, b));
        let (za, zb) = (self.z(y, a, model), self.z(y, b, model));
        let (qda, qdb) = (self.q(yd, a), self.q(yd, b));
        let (uda, udb) = (self.u(yd, a), self.u(yd, b));
        let (tda, tdb) = (self.tension(yd, a), self.tension(yd, b));

        let qm = (qa + qb) * 0.5;
        let um = (ua + ub) * 0.5;
        let load = distributed_load(model, sec, &qm, &um, 0.5 * (ta + tb), 0.5 * (za + zb));
        let acc = (uda + udb) * 0.5;
        let inert = inertia(sec, &qm, &acc);
        let mom = (qb * tb - qa * ta) / h + load.force - inert.force;
        let (ea, de) = stretch(sec, ta);
        let (eb, _) = stretch(sec, tb);
        let pda = qda * ea + qa * (de * tda);
        let pdb = qdb * eb + qb * (de * tdb);
        let comp = (ub - ua) / h - (pda + pdb) * 0.5;
        for k in 0..3 {
            res[k] = mom[k];
            res[3 + k] = comp[k];
        }
        if self.with_depth {
            res[6] = (zb - za) / h - 0.5 * (ea * qa.z + eb * qb.z);
        }
        let Some(jac) = jac else { return };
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
            if self.with_depth {
                jac.add(row + 6, c0 + var::Z, sign / h * cy);
                jac.add(row + 6, c0 + var::Q + 2, -0.5 * ej * cy);
                jac.add(row + 6, c0 + var::T, -0.5 * de * qj.z * cy);
            }
        }
    }
}
