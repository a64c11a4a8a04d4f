//! The complete field equations on a staggered box grid, with the unknowns of the effects asked for.
//!
//! Forces live at nodes and moments at cell centres, as in a finite-volume beam: a centred box
//! with both at nodes lets the shear and the moment alternate from node to node (its
//! checkerboard mode) wherever the bending boundary layer `sqrt(EI/T)` is thinner than a cell,
//! which on a towed cable is almost everywhere. Staggering removes that mode.
//!
//! Node unknowns: quaternion `p` (4), velocity `u` (3), body force `(V1, V2, T)` (3); with
//! `rotary_inertia` the body angular velocity `omega` (3); with a sheared current the height `z`.
//! Cell unknowns: the body moment `(M1, M2)`, with `torsion` also `Mt`; with `extension` the axial
//! strain `e - 1`. Tow-point unknowns: the reaction moment of a clamped end (2) and, with torsion,
//! the twisting moment held there (1).
//!
//! Cell equations: momentum (3), compatibility (3), the frame relation with the bending and twist
//! laws in Cayley form `vec(p_a* p_b) = (h/2) scal(p_a* p_b) kappa(M)` (3), `z`, and with
//! `extension` the extension law with the slack law, `e - 1 = eps(T, Mt)`. The strain is an
//! unknown so that compatibility's `de/dt` is the time scheme's rate of the strain itself: the
//! chain rule `eps'(T) dT/dt` at the scheme's mid level is not monotone in the new tension where
//! the compliance changes 100-fold over 10 N, and a step through the slack law's transition then
//! had no solution (Newton stalled there with the step cut to its limit).
//! Node equations: `|p| = 1` at `n+1`; the moment balance `M' + kappa x M + e z^ x F = tau_rot`
//! in the node's body axes (two bending components, three with torsion) from the two adjacent
//! cells (half cells at the ends, with the end moments); with rotary inertia
//! `omega = 2 vec(p* dp/dt)`. Tow point: velocity (3), height, the tangent held (clamped), and no
//! spin about the tangent from one step to the next (the roll gauge). Tail: free (force zero) or a
//! drogue (force balance); its moments are zero but for an applied twisting moment.
//!
//! The Jacobian comes from forward-mode dual numbers over each equation's contiguous window of
//! unknowns, seeded with the generalized-alpha level coefficients, so it is exact for every term.

use nalgebra::Vector3;

use super::{Boundary, EvalPoint, Grid};
use crate::ad::{Dual, Quat, Real, V3};
use crate::linalg::BandMatrix;
use crate::model::full::{self, azimuth_twist, body_rate, d_tangent, law_curvature, rotary_torque, strain_and_rates};
use crate::model::reduced::drogue_drag;
use crate::model::{CableModel, Effect, SectionModel, TailModel, TowEnd, TwistMeasure};

/// Where each unknown and equation sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FullLayout {
    /// Unknowns per node.
    pub nv: usize,
    /// Offset of the angular velocity in a node block, with rotary inertia.
    pub w: Option<usize>,
    /// Offset of the height in a node block, with a sheared current.
    pub z: Option<usize>,
    /// Offset of the axial strain in a cell block, with extension.
    pub eps: Option<usize>,
    /// Unknowns per cell: the moment (2, or 3 with torsion) and, with extension, the strain.
    pub ncv: usize,
    /// Node and following cell: `nv + ncv`.
    pub nb: usize,
    /// Tow-point unknowns ahead of node 0.
    pub nx: usize,
    /// Equations per node.
    pub nne: usize,
    /// Equations per cell.
    pub nce: usize,
    /// Tow-point equations.
    pub ntop: usize,
    /// Tail equations.
    pub nbot: usize,
}

/// Offset of the quaternion in a node block.
pub const P: usize = 0;
/// Offset of the velocity.
pub const U: usize = 4;
/// Offset of the body force `(V1, V2, T)`.
pub const F: usize = 7;

/// The complete model laid on a grid.
#[derive(Clone, Debug)]
pub struct FullDiscretisation {
    /// The grid.
    pub grid: Grid,
    /// Layout of unknowns and equations.
    pub lay: FullLayout,
    /// Scale of the weights (1; smaller during the steady solve's load continuation).
    pub gravity_scale: f64,
    twist: TwistMeasure,
    clamped: bool,
    torsion: bool,
    kl: usize,
    ku: usize,
    /// Equation groups `(first row, column window, group)`, fixed with the pattern.
    groups: Vec<(usize, usize, usize, Group)>,
}

#[derive(Clone, Copy)]
struct Node<S> {
    p: Quat<S>,
    u: V3<S>,
    f: V3<S>,
    w: V3<S>,
    z: S,
}

impl FullDiscretisation {
    /// Lays out the complete model on `grid`.
    pub fn new(model: &CableModel, grid: Grid) -> Self {
        let torsion = model.has(Effect::Torsion);
        let rotary = model.has(Effect::RotaryInertia);
        let depth = model.needs_depth();
        let clamped = matches!(model.tow_end, TowEnd::Clamped { .. });
        let mut nv = 10;
        let w = rotary.then(|| {
            nv += 3;
            nv - 3
        });
        let z = depth.then(|| {
            nv += 1;
            nv - 1
        });
        let extension = model.has(Effect::Extension);
        let ncv = 2 + torsion as usize + extension as usize;
        let lay = FullLayout {
            nv,
            w,
            z,
            eps: extension.then_some(2 + torsion as usize),
            ncv,
            nb: nv + ncv,
            nx: 2 * clamped as usize + torsion as usize,
            nne: 3 + torsion as usize + 3 * rotary as usize,
            nce: 9 + depth as usize + extension as usize,
            ntop: 4 + depth as usize + 2 * clamped as usize,
            nbot: 3,
        };
        debug_assert_eq!(lay.nne + lay.nce, lay.nb);
        debug_assert_eq!(lay.nx + lay.nv, lay.ntop + lay.nne + lay.nbot);
        let mut d = Self {
            grid,
            lay,
            gravity_scale: 1.0,
            twist: model.twist_measure,
            clamped,
            torsion,
            kl: 0,
            ku: 0,
            groups: Vec::new(),
        };
        d.groups = d.build_groups();
        let (mut kl, mut ku) = (0usize, 0usize);
        for row in 0..d.n() {
            let (lo, hi) = d.row_columns(row);
            kl = kl.max(row.saturating_sub(lo));
            ku = ku.max((hi - 1).saturating_sub(row));
        }
        d.kl = kl;
        d.ku = ku;
        d
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.lay.nx + self.grid.cells() * self.lay.nb + self.lay.nv
    }

    /// A Jacobian of the right band pattern.
    pub fn new_jacobian(&self) -> BandMatrix {
        BandMatrix::zeros(self.n(), self.kl, self.ku)
    }

    /// Lower and upper bandwidths.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    /// Offset of node `j`'s block.
    pub fn node_offset(&self, j: usize) -> usize {
        self.lay.nx + j * self.lay.nb
    }

    /// Offset of cell `i`'s moment unknowns.
    pub fn cell_offset(&self, i: usize) -> usize {
        self.node_offset(i) + self.lay.nv
    }

    fn node_row(&self, j: usize) -> usize {
        self.lay.ntop + j * self.lay.nb
    }

    fn cell_row(&self, i: usize) -> usize {
        self.node_row(i) + self.lay.nne
    }

    fn bottom_row(&self) -> usize {
        self.node_row(self.grid.cells()) + self.lay.nne
    }

    /// The column window `[lo, hi)` of node `j`'s equations.
    fn node_window(&self, j: usize) -> (usize, usize) {
        let lo = if j == 0 { 0 } else { self.cell_offset(j - 1) };
        let hi =
            if j == self.grid.cells() { self.node_offset(j) + self.lay.nv } else { self.cell_offset(j) + self.lay.ncv };
        (lo, hi)
    }

    /// The column window of cell `i`'s equations: node `i`, cell `i`, node `i+1`.
    fn cell_window(&self, i: usize) -> (usize, usize) {
        (self.node_offset(i), self.node_offset(i + 1) + self.lay.nv)
    }

    /// Column window `[lo, hi)` a row can touch (the fixed pattern).
    pub fn row_columns(&self, row: usize) -> (usize, usize) {
        let n = self.grid.cells();
        if row < self.lay.ntop {
            return (0, self.lay.nx + self.lay.nv);
        }
        if row >= self.bottom_row() {
            return (self.node_offset(n), self.node_offset(n) + self.lay.nv);
        }
        let j = (row - self.lay.ntop) / self.lay.nb;
        if (row - self.lay.ntop) % self.lay.nb < self.lay.nne {
            self.node_window(j)
        } else {
            self.cell_window(j)
        }
    }

    /// The node an equation row belongs to.
    pub fn row_node(&self, row: usize) -> usize {
        if row < self.lay.ntop {
            0
        } else {
            ((row - self.lay.ntop) / self.lay.nb).min(self.grid.cells())
        }
    }

    fn node<S: Real>(&self, y: &[S], model: &CableModel) -> Node<S> {
        let l = &self.lay;
        Node {
            p: Quat([y[P], y[P + 1], y[P + 2], y[P + 3]]),
            u: V3([y[U], y[U + 1], y[U + 2]]),
            f: V3([y[F], y[F + 1], y[F + 2]]),
            w: l.w.map(|o| V3([y[o], y[o + 1], y[o + 2]])).unwrap_or(V3::zero()),
            z: l.z.map(|o| y[o]).unwrap_or(S::cst(-model.tow_depth)),
        }
    }

    fn moment<S: Real>(&self, y: &[S]) -> V3<S> {
        V3([y[0], y[1], if self.torsion { y[2] } else { S::cst(0.0) }])
    }

    /// Body frame quaternion at node `j`.
    pub fn quaternion(&self, y: &[f64], j: usize) -> [f64; 4] {
        let b = self.node_offset(j);
        [y[b], y[b + 1], y[b + 2], y[b + 3]]
    }

    /// Unit tangent at node `j`.
    pub fn tangent(&self, y: &[f64], j: usize) -> Vector3<f64> {
        let [_, _, e3] = Quat(self.quaternion(y, j)).axes();
        Vector3::from(e3.0)
    }

    /// Velocity at node `j`.
    pub fn u(&self, y: &[f64], j: usize) -> Vector3<f64> {
        let b = self.node_offset(j) + U;
        Vector3::new(y[b], y[b + 1], y[b + 2])
    }

    /// Tension at node `j`.
    pub fn tension(&self, y: &[f64], j: usize) -> f64 {
        y[self.node_offset(j) + F + 2]
    }

    /// Body force `(V1, V2, T)` at node `j`.
    pub fn force(&self, y: &[f64], j: usize) -> [f64; 3] {
        let b = self.node_offset(j) + F;
        [y[b], y[b + 1], y[b + 2]]
    }

    /// Body moment `(M1, M2, Mt)` of cell `i`.
    pub fn cell_moment(&self, y: &[f64], i: usize) -> [f64; 3] {
        self.moment(&y[self.cell_offset(i)..]).0
    }

    /// Stretch of cell `i`.
    pub fn cell_stretch(&self, sec: &SectionModel, y: &[f64], i: usize) -> f64 {
        let t = 0.5 * (self.tension(y, i) + self.tension(y, i + 1));
        1.0 + strain_and_rates(sec, t, self.cell_moment(y, i)[2]).0 .0
    }

    /// Curvature-twist `(kappa1, kappa2, kappa3)` of cell `i` from its constitutive laws.
    pub fn cell_curvature(&self, model: &CableModel, y: &[f64], i: usize) -> [f64; 3] {
        let sec = &model.sections[self.grid.cell_section[i]];
        let t = 0.5 * (self.tension(y, i) + self.tension(y, i + 1));
        let m = self.cell_moment(y, i);
        let ((eps, tau), _) = strain_and_rates(sec, t, m[2]);
        let h = self.grid.s[i + 1] - self.grid.s[i];
        let (qa, qb) = (V3(self.tangent(y, i).into()), V3(self.tangent(y, i + 1).into()));
        let az = azimuth_twist(qa.add(qb).scale(0.5), qb.sub(qa).scale(1.0 / h));
        law_curvature(sec, 1.0 + eps, m[0], m[1], tau, az, self.twist).0
    }

    /// Node positions: trapezoidal integral of `e e3` from the tow point at `top`.
    pub fn positions(&self, model: &CableModel, y: &[f64], top: Vector3<f64>) -> Vec<Vector3<f64>> {
        let mut r = Vec::with_capacity(self.grid.nodes());
        r.push(top);
        for i in 0..self.grid.cells() {
            let sec = &model.sections[self.grid.cell_section[i]];
            let h = self.grid.s[i + 1] - self.grid.s[i];
            let e = self.cell_stretch(sec, y, i);
            let next = r[i] + (self.tangent(y, i) + self.tangent(y, i + 1)) * (0.5 * h * e);
            r.push(next);
        }
        r
    }

    /// Cell `i`'s chord `r_(i+1) - r_i` (as [`FullDiscretisation::positions`] integrates it) and
    /// its exact gradient: the columns it depends on with `d chord / d y_col`.
    pub fn chord(&self, model: &CableModel, y: &[f64], i: usize) -> (Vector3<f64>, Vec<(usize, Vector3<f64>)>) {
        // Directions: the two quaternions, the two tensions and, with torsion, the twisting moment.
        let (a, b, mt) = (self.node_offset(i), self.node_offset(i + 1), self.cell_offset(i) + 2);
        let mut cols: Vec<usize> = (0..4).map(|k| a + P + k).chain([a + F + 2]).collect();
        cols.extend((0..4).map(|k| b + P + k).chain([b + F + 2]));
        if self.torsion {
            cols.push(mt);
        }
        let x: Vec<Dual<11>> = cols.iter().enumerate().map(|(k, &c)| Dual::var(y[c], k, 1.0)).collect();
        let quat = |o: usize| Quat([x[o], x[o + 1], x[o + 2], x[o + 3]]);
        let sec = &model.sections[self.grid.cell_section[i]];
        let tension = (x[4] + x[9]).scale(0.5);
        let twist = if self.torsion { x[10] } else { Dual::cst(0.0) };
        let e = Dual::cst(1.0) + strain_and_rates(sec, tension, twist).0 .0;
        let h = self.grid.s[i + 1] - self.grid.s[i];
        let chord = quat(0).axes()[2].add(quat(5).axes()[2]).mul(e.scale(0.5 * h));
        let grad = cols
            .iter()
            .enumerate()
            .map(|(k, &c)| (c, Vector3::new(chord.0[0].d[k], chord.0[1].d[k], chord.0[2].d[k])))
            .collect();
        (Vector3::from(chord.val()), grad)
    }

    /// Unit tangent at node `j` and its derivatives with respect to the node's quaternion,
    /// `grad[c][k] = d e3_c / d p_k`.
    pub fn tangent_gradient(&self, y: &[f64], j: usize) -> ([f64; 3], [[f64; 4]; 3]) {
        let p = self.quaternion(y, j);
        let q = Quat(std::array::from_fn::<Dual<4>, 4, _>(|k| Dual::var(p[k], k, 1.0)));
        let e3 = q.axes()[2];
        (e3.val(), std::array::from_fn(|c| e3.0[c].d))
    }

    /// The column of the tension at node `j`.
    pub fn tension_index(&self, j: usize) -> usize {
        self.node_offset(j) + F + 2
    }

    /// The roll gauge's row (no spin about the tangent relative to the previous step's frame)
    /// and its derivatives with respect to that previous frame's quaternion `frame_ref`, at the
    /// tow point's new quaternion in `y_new`: the part of `dR/dy_n` the boundary carries.
    pub fn gauge_reference_derivative(&self, y_new: &[f64], frame_ref: [f64; 4]) -> (usize, [f64; 4]) {
        let row = 3 + self.lay.z.is_some() as usize;
        let pref = Quat(std::array::from_fn::<Dual<4>, 4, _>(|k| Dual::var(frame_ref[k], k, 1.0)));
        let pn = self.quaternion(y_new, 0).map(Dual::cst);
        let g = pref.conj().mul(Quat(pn)).0[3];
        (row, g.d)
    }

    /// The rows of a clamped tow point's held tangent, `e1 . t` and `e2 . t`, and their
    /// derivatives with respect to the heading the tangent is held at (`None` for a pinned end).
    pub fn clamp_heading_derivative(
        &self,
        model: &CableModel,
        y_new: &[f64],
        heading: f64,
    ) -> Option<[(usize, f64); 2]> {
        let TowEnd::Clamped { pitch_deg } = model.tow_end else { return None };
        let row = 4 + self.lay.z.is_some() as usize;
        let p = pitch_deg.to_radians();
        let dt = Vector3::new(-heading.cos() * p.cos(), heading.sin() * p.cos(), 0.0);
        let [e1, e2, _] = Quat(self.quaternion(y_new, 0)).axes();
        Some([(row, Vector3::from(e1.0).dot(&dt)), (row + 1, Vector3::from(e2.0).dot(&dt))])
    }

    /// What kind of quantity unknown `k` (a global index) measures, for Newton's scaled test.
    pub fn var_kind_at(&self, k: usize) -> super::VarKind {
        use super::VarKind::*;
        if k < self.lay.nx {
            return Moment;
        }
        let r = (k - self.lay.nx) % self.lay.nb;
        match r {
            0..=3 => Unit,
            4..=6 => Speed,
            7..=9 => Force,
            _ if Some(r) == self.lay.z => Length,
            _ if self.lay.eps.is_some_and(|o| r == self.lay.nv + o) => Strain,
            _ if r >= self.lay.nv => Moment,
            _ => Rate,
        }
    }

    /// Cell `i`'s equations on its window `[node i | cell i | node i+1]` at the `(Y, Ydot)` levels.
    // Kept out of line: inlined into the group dispatch it crowds out the inlining of its own
    // vector arithmetic (measured: 2.5 % more instructions on stop-full.json).
    #[inline(never)]
    fn cell<S: Real>(&self, model: &CableModel, i: usize, y: &[S], yd: &[S], out: &mut [S]) {
        let l = &self.lay;
        let sec = &model.sections[self.grid.cell_section[i]];
        let h = self.grid.s[i + 1] - self.grid.s[i];
        let (a, b) = (self.node(&y[..l.nv], model), self.node(&y[l.nb..], model));
        let (da, db) = (self.node(&yd[..l.nv], model), self.node(&yd[l.nb..], model));
        let (m, dm) = (self.moment(&y[l.nv..]), self.moment(&yd[l.nv..]));
        let half = S::cst(0.5);
        let inv_h = 1.0 / h;
        let (ra, rb) = (a.p.axes(), b.p.axes());
        let tension = (a.f.at(2) + b.f.at(2)) * half;
        let ((eps, tau), (de_dt, de_dmt)) = strain_and_rates(sec, tension, m.at(2));
        // With extension the strain is an unknown whose rate the time scheme integrates: the
        // chain rule `eps'(T) dT/dt` at the scheme's mid level folds the step (no solution)
        // when the tension sweeps through the slack law's transition within it.
        let (e, edot) = match l.eps {
            Some(o) => (S::cst(1.0) + y[l.nv + o], yd[l.nv + o]),
            None => (S::cst(1.0) + eps, (da.f.at(2) + db.f.at(2)) * half * de_dt + dm.at(2) * de_dmt),
        };
        let fa = a.p.rotate(a.f);
        let fb = b.p.rotate(b.f);
        let qm = ra[2].add(rb[2]).mul(half);
        let um = a.u.add(b.u).mul(half);
        let zm = (a.z + b.z) * half;
        // Momentum (50)-(52): the model's terms, the internal force's flux differenced across
        // the cell, load and inertia at its centre.
        let load = full::load(model, sec, qm, um, e, zm, self.gravity_scale);
        let acc = da.u.add(db.u).mul(half);
        let mom = full::momentum(fb.sub(fa).scale(inv_h), load, full::inertia(sec, qm, acc));
        // Compatibility (60)-(62): u' = d(e e3)/dt, the rates averaged over the cell.
        let e3dot = d_tangent(a.p, da.p).add(d_tangent(b.p, db.p)).mul(half);
        let comp = full::compatibility(b.u.sub(a.u).scale(inv_h), qm, edot, e3dot, e);
        // Frame (13) with the bending and twist laws (56)-(59), Cayley form.
        let r = a.p.conj().mul(b.p);
        let azimuth = match (sec.torsion, self.twist) {
            (Some(_), TwistMeasure::Report) => azimuth_twist(qm, rb[2].sub(ra[2]).scale(inv_h)),
            _ => S::cst(0.0),
        };
        let kappa = law_curvature(sec, e, m.at(0), m.at(1), tau, azimuth, self.twist);
        let frame = r.vec().sub(kappa.mul(r.0[0]).scale(0.5 * h));
        out[..3].copy_from_slice(&mom.0);
        out[3..6].copy_from_slice(&comp.0);
        out[6..9].copy_from_slice(&frame.0);
        if l.z.is_some() {
            out[9] = (b.z - a.z).scale(inv_h) - e * qm.at(2);
        }
        if let Some(o) = l.eps {
            // The extension law (56)-(57) with the slack law, for the strain unknown.
            out[l.nce - 1] = y[l.nv + o] - eps;
        }
    }

    /// The curvature law of a cell's moment, for the node moment balance.
    fn cell_kappa<S: Real>(&self, model: &CableModel, i: usize, m: V3<S>, tension: S) -> (V3<S>, S) {
        let sec = &model.sections[self.grid.cell_section[i]];
        let ((eps, tau), _) = strain_and_rates(sec, tension, m.at(2));
        let e = S::cst(1.0) + eps;
        // The report's azimuth term needs the neighbours' tangents; the node balance uses the
        // geometric part, the difference being O(h) on a term of O(kappa M).
        (law_curvature(sec, e, m.at(0), m.at(1), tau, S::cst(0.0), TwistMeasure::Geometric), e)
    }

    /// Node `j`'s equations on its window `[cell j-1 | node j | cell j]` (with the tow-point
    /// unknowns ahead of node 0).
    fn node_eqs<S: Real>(&self, model: &CableModel, j: usize, w: Window<'_, S>, bc: &Boundary, out: &mut [S]) {
        let Window { new: yn, mid: ym, rate: yd } = w;
        let l = &self.lay;
        let n_cells = self.grid.cells();
        let at = if j == 0 { l.nx } else { l.ncv };
        let pn = self.node(&yn[at..], model).p;
        out[0] = (pn.norm2() - S::cst(1.0)).scale(0.5);
        let node = self.node(&ym[at..], model);
        let zero = S::cst(0.0);
        // End moments: pinned or clamped reaction at the tow point, the applied torque at the tail.
        let top_moment = || {
            let mut m = V3::zero();
            if self.clamped {
                m.0[0] = ym[0];
                m.0[1] = ym[1];
            }
            if self.torsion {
                m.0[2] = ym[l.nx - 1];
            }
            m
        };
        let hprev = if j > 0 { self.grid.s[j] - self.grid.s[j - 1] } else { 0.0 };
        let hnext = if j < n_cells { self.grid.s[j + 1] - self.grid.s[j] } else { 0.0 };
        let t = node.f.at(2);
        let (m_prev, k_prev, e_prev) = if j > 0 {
            let m = self.moment(ym);
            let (k, e) = self.cell_kappa(model, j - 1, m, t);
            (m, Some(k), e)
        } else {
            (top_moment(), None, S::cst(1.0))
        };
        let (m_next, k_next, e_next) = if j < n_cells {
            let m = self.moment(&ym[at + l.nv..]);
            let (k, e) = self.cell_kappa(model, j, m, t);
            (m, Some(k), e)
        } else {
            (V3([zero, zero, S::cst(if self.torsion { bc.tail_torque } else { 0.0 })]), None, S::cst(1.0))
        };
        let (kappa, e) = match (k_prev, k_next) {
            (Some(a), Some(b)) => (a.add(b).scale(0.5), (e_prev + e_next).scale(0.5)),
            (Some(a), None) => (a, e_prev),
            (None, Some(b)) => (b, e_next),
            (None, None) => unreachable!("a cable has at least one cell"),
        };
        let dual_h = 0.5 * (hprev + hnext);
        let mbar = m_prev.add(m_next).scale(0.5);
        let z = V3([zero, zero, S::cst(1.0)]);
        let mut g = m_next.sub(m_prev).scale(1.0 / dual_h).add(kappa.cross(mbar)).add(z.cross(node.f).mul(e));
        if let Some(i0) = model.sections[self.grid.cell_section[j.min(n_cells - 1)]].rotary_inertia {
            let d = self.node(&yd[at..], model);
            g = g.sub(rotary_torque(i0, node.w, d.w, self.torsion));
        }
        out[1] = g.at(0);
        out[2] = g.at(1);
        let mut k = 3;
        if self.torsion {
            out[3] = g.at(2);
            k = 4;
        }
        if l.w.is_some() {
            let d = self.node(&yd[at..], model);
            let rate = body_rate(node.p, d.p).sub(node.w);
            out[k..k + 3].copy_from_slice(&rate.0);
        }
    }

    fn top_eqs<S: Real>(&self, model: &CableModel, yn: &[S], top: &Boundary, out: &mut [S]) {
        let n = self.node(&yn[self.lay.nx..], model);
        for c in 0..3 {
            out[c] = n.u.at(c) - S::cst(top.velocity[c]);
        }
        let mut k = 3;
        if let Some(o) = self.lay.z {
            out[k] = yn[self.lay.nx + o] - S::cst(top.z);
            k += 1;
        }
        // Roll gauge: no spin about the tangent relative to the previous frame.
        let r = top.frame_ref;
        let pref = Quat([S::cst(r[0]), S::cst(r[1]), S::cst(r[2]), S::cst(r[3])]);
        out[k] = pref.conj().mul(n.p).0[3];
        if self.clamped {
            let t = top.clamp.unwrap_or(Vector3::new(0.0, 0.0, -1.0));
            let [e1, e2, _] = n.p.axes();
            let t = V3::cst([t.x, t.y, t.z]);
            out[k + 1] = e1.dot(t);
            out[k + 2] = e2.dot(t);
        }
    }

    fn bottom_eqs<S: Real>(&self, model: &CableModel, w: Window<'_, S>, out: &mut [S]) {
        let Window { new: yn, mid: ym, rate: yd } = w;
        match model.tail {
            TailModel::Free => {
                let n = self.node(yn, model);
                out[..3].copy_from_slice(&n.f.0);
            }
            TailModel::Drogue { drag_factor, weight, mass } => {
                let (m, d) = (self.node(ym, model), self.node(yd, model));
                let force = m.p.rotate(m.f);
                let (uc, duc) = model.current.at_height(m.z.val());
                let rel = Vector3::from(m.u.val()) - uc;
                let (drag, jd) = drogue_drag(drag_factor, &rel);
                let du = m.u.sub(V3::cst(m.u.val()));
                let dz = m.z - S::cst(m.z.val());
                for c in 0..3 {
                    let mut dr = S::cst(drag[c]);
                    for j in 0..3 {
                        dr += du.at(j).scale(jd[(c, j)]) - dz.scale(jd[(c, j)] * duc[j]);
                    }
                    let w = if c == 2 { weight * self.gravity_scale } else { 0.0 };
                    out[c] = force.at(c) - dr + S::cst(w) + d.u.at(c).scale(mass);
                }
            }
        }
    }

    /// The equation groups with their first row and column window.
    fn build_groups(&self) -> Vec<(usize, usize, usize, Group)> {
        let n = self.grid.cells();
        let l = &self.lay;
        let mut g = Vec::with_capacity(2 * n + 3);
        g.push((0, 0, l.nx + l.nv, Group::Top));
        for j in 0..=n {
            let (lo, hi) = self.node_window(j);
            g.push((self.node_row(j), lo, hi, Group::Node(j)));
            if j < n {
                let (lo, hi) = self.cell_window(j);
                g.push((self.cell_row(j), lo, hi, Group::Cell(j)));
            }
        }
        g.push((self.bottom_row(), self.node_offset(n), self.node_offset(n) + l.nv, Group::Bottom));
        g
    }

    fn eval_group<S: Real>(
        &self,
        model: &CableModel,
        group: Group,
        w: Window<'_, S>,
        bc: &Boundary,
        out: &mut [S],
    ) -> usize {
        let Window { new: yn, mid: ym, rate: yd } = w;
        let l = &self.lay;
        match group {
            Group::Top => {
                self.top_eqs(model, yn, bc, &mut out[..l.ntop]);
                l.ntop
            }
            Group::Node(j) => {
                self.node_eqs(model, j, w, bc, &mut out[..l.nne]);
                l.nne
            }
            Group::Cell(i) => {
                self.cell(model, i, ym, yd, &mut out[..l.nce]);
                l.nce
            }
            Group::Bottom => {
                self.bottom_eqs(model, w, &mut out[..l.nbot]);
                l.nbot
            }
        }
    }

    /// Residual and, if asked, the exact Jacobian with respect to `at.y_new`.
    pub fn assemble(&self, model: &CableModel, at: &EvalPoint<'_>, res: &mut [f64], jac: Option<&mut BandMatrix>) {
        let EvalPoint { y_new, y_mid, ydot_mid, top, .. } = *at;
        let width = self.lay.nb + self.lay.nv;
        match jac {
            None => {
                for &(row, lo, hi, g) in &self.groups {
                    self.eval_group(
                        model,
                        g,
                        Window { new: &y_new[lo..hi], mid: &y_mid[lo..hi], rate: &ydot_mid[lo..hi] },
                        &top,
                        &mut res[row..],
                    );
                }
            }
            Some(j) => match width {
                0..=24 => self.assemble_dual::<24>(model, at, res, j),
                25..=28 => self.assemble_dual::<28>(model, at, res, j),
                29..=32 => self.assemble_dual::<32>(model, at, res, j),
                _ => self.assemble_dual::<40>(model, at, res, j),
            },
        }
    }

    fn assemble_dual<const N: usize>(
        &self,
        model: &CableModel,
        at: &EvalPoint<'_>,
        res: &mut [f64],
        jac: &mut BandMatrix,
    ) {
        let EvalPoint { y_new, y_mid, ydot_mid, levels: lv, .. } = *at;
        let top = &at.top;
        jac.clear();
        // Seeds live in three buffers reused across groups: unknown `lo + k` in direction `k`.
        let width = self.lay.nb + self.lay.nv;
        let mut bufs =
            [vec![Dual::<N>::cst(0.0); width], vec![Dual::<N>::cst(0.0); width], vec![Dual::<N>::cst(0.0); width]];
        let mut out = vec![Dual::<N>::cst(0.0); self.lay.nb.max(self.lay.ntop)];
        for &(row, lo, hi, g) in &self.groups {
            let w = hi - lo;
            for (buf, (y, level)) in bufs.iter_mut().zip([(y_new, 1.0), (y_mid, lv.cy), (ydot_mid, lv.cd)]) {
                for (k, d) in buf[..w].iter_mut().enumerate() {
                    d.v = y[lo + k];
                    d.d.iter_mut().for_each(|x| *x = 0.0);
                    d.d[k] = level;
                }
            }
            let [yn, ym, yd] = &bufs;
            let rows =
                self.eval_group(model, g, Window { new: &yn[..w], mid: &ym[..w], rate: &yd[..w] }, top, &mut out);
            for (r, o) in out[..rows].iter().enumerate() {
                res[row + r] = o.v;
                for k in 0..w {
                    if o.d[k] != 0.0 {
                        jac.add(row + r, lo + k, o.d[k]);
                    }
                }
            }
        }
    }
}

/// A group's window of the states at the three levels: new (`n + 1`), mid (`Y`) and rates
/// (`Ydot`).
#[derive(Clone, Copy, Debug)]
struct Window<'a, S> {
    new: &'a [S],
    mid: &'a [S],
    rate: &'a [S],
}

#[derive(Clone, Copy, Debug)]
enum Group {
    Top,
    Node(usize),
    Cell(usize),
    Bottom,
}
