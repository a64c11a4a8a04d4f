//! The box scheme for the complete field equations, with the unknowns of the effects asked for.
//!
//! Node unknowns: quaternion `p` (4), velocity `u` (3), body force `(V1, V2, T)` (3), bending
//! moments `(M1, M2)` (2), and with `torsion` the twisting moment `Mt`, with `rotary_inertia` the
//! body angular velocity `omega` (3), with a sheared current the height `z`.
//!
//! Node equations: `|p| = 1` at `n+1`; with rotary inertia `omega = 2 vec(p* dp/dt)`.
//! Cell equations (box average, as in the reduced scheme): momentum (3), compatibility (3),
//! moment balance (the two bending components in the cell's body axes, all three with torsion),
//! the frame relation in Cayley form `vec(p_a* p_b) = (h/2) scal(p_a* p_b) kappa` (3), and `z`.
//! Tow point: velocity (3), height, bending moments zero (pinned) or tangent held (clamped), and
//! no spin about the tangent from one step to the next (the roll gauge). Tail: free (force and
//! moments zero) or a drogue (force balance, moments zero).
//!
//! The Jacobian comes from forward-mode dual numbers over each block, seeded with the
//! generalized-alpha level coefficients, so it is exact for every term.

use nalgebra::Vector3;

use super::{Boundary, Grid, Levels};
use crate::ad::{Dual, Quat, Real, V3};
use crate::linalg::BandMatrix;
use crate::model::full::{azimuth_twist, body_rate, d_tangent, law_curvature, rotary_torque, strain, strain_and_rates};
use crate::model::reduced::{drogue_drag, load_with_stretch};
use crate::model::{CableModel, SectionModel, TailModel, TowEnd, TwistMeasure};

/// Where each unknown sits in a node block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FullLayout {
    /// Unknowns per node.
    pub nv: usize,
    /// Offset of the twisting moment, with torsion.
    pub mt: Option<usize>,
    /// Offset of the angular velocity, with rotary inertia.
    pub w: Option<usize>,
    /// Offset of the height, with a sheared current.
    pub z: Option<usize>,
    /// Equations per node (1, or 4 with rotary inertia).
    pub nn: usize,
    /// Equations per cell.
    pub nc: usize,
    /// Tow-point equations.
    pub ntop: usize,
    /// Tail equations.
    pub nbot: usize,
}

/// Offset of the quaternion.
pub const P: usize = 0;
/// Offset of the velocity.
pub const U: usize = 4;
/// Offset of the body force `(V1, V2, T)`.
pub const F: usize = 7;
/// Offset of the bending moments `(M1, M2)`.
pub const M: usize = 10;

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
    tow_end: TowEnd,
    kl: usize,
    ku: usize,
}

#[derive(Clone, Copy)]
struct Node<S> {
    p: Quat<S>,
    u: V3<S>,
    f: V3<S>,
    m: V3<S>,
    w: V3<S>,
    z: S,
}

impl FullDiscretisation {
    /// Lays out the complete model on `grid`.
    pub fn new(model: &CableModel, grid: Grid) -> Self {
        use crate::model::Effect;
        let torsion = model.has(Effect::Torsion);
        let rotary = model.has(Effect::RotaryInertia);
        let depth = model.needs_depth();
        let mut nv = 12;
        let mt = torsion.then(|| {
            nv += 1;
            nv - 1
        });
        let w = rotary.then(|| {
            nv += 3;
            nv - 3
        });
        let z = depth.then(|| {
            nv += 1;
            nv - 1
        });
        let nn = if rotary { 4 } else { 1 };
        let nc = 11 + torsion as usize + depth as usize;
        let lay = FullLayout { nv, mt, w, z, nn, nc, ntop: 6 + depth as usize, nbot: 5 + torsion as usize };
        debug_assert_eq!(lay.ntop + lay.nbot, lay.nc);
        let mut d =
            Self { grid, lay, gravity_scale: 1.0, twist: model.twist_measure, tow_end: model.tow_end, kl: 0, ku: 0 };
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

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.lay.nv * self.grid.nodes()
    }

    /// A Jacobian of the right band pattern.
    pub fn new_jacobian(&self) -> BandMatrix {
        BandMatrix::zeros(self.n(), self.kl, self.ku)
    }

    /// Lower and upper bandwidths.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    fn node_row(&self, j: usize) -> usize {
        self.lay.ntop + j * (self.lay.nn + self.lay.nc)
    }

    fn cell_row(&self, i: usize) -> usize {
        self.node_row(i) + self.lay.nn
    }

    fn bottom_row(&self) -> usize {
        self.node_row(self.grid.cells()) + self.lay.nn
    }

    /// First and last column a row can touch.
    pub fn row_columns(&self, row: usize) -> (usize, usize) {
        let nv = self.lay.nv;
        if row < self.lay.ntop {
            return (0, nv - 1);
        }
        if row >= self.bottom_row() {
            let n = self.grid.cells();
            return (n * nv, (n + 1) * nv - 1);
        }
        let j = (row - self.lay.ntop) / (self.lay.nn + self.lay.nc);
        let k = (row - self.lay.ntop) % (self.lay.nn + self.lay.nc);
        if k < self.lay.nn {
            (j * nv, (j + 1) * nv - 1)
        } else {
            (j * nv, (j + 2) * nv - 1)
        }
    }

    /// The node an equation row belongs to.
    pub fn row_node(&self, row: usize) -> usize {
        if row < self.lay.ntop {
            0
        } else if row >= self.bottom_row() {
            self.grid.cells()
        } else {
            (row - self.lay.ntop) / (self.lay.nn + self.lay.nc)
        }
    }

    fn node<S: Real>(&self, y: &[S], model: &CableModel) -> Node<S> {
        let l = &self.lay;
        let zero = S::cst(0.0);
        Node {
            p: Quat([y[P], y[P + 1], y[P + 2], y[P + 3]]),
            u: V3([y[U], y[U + 1], y[U + 2]]),
            f: V3([y[F], y[F + 1], y[F + 2]]),
            m: V3([y[M], y[M + 1], l.mt.map(|o| y[o]).unwrap_or(zero)]),
            w: l.w.map(|o| V3([y[o], y[o + 1], y[o + 2]])).unwrap_or(V3::zero()),
            z: l.z.map(|o| y[o]).unwrap_or(S::cst(-model.tow_depth)),
        }
    }

    /// Body frame quaternion at node `j`.
    pub fn quaternion(&self, y: &[f64], j: usize) -> [f64; 4] {
        let b = j * self.lay.nv;
        [y[b], y[b + 1], y[b + 2], y[b + 3]]
    }

    /// Unit tangent at node `j`.
    pub fn tangent(&self, y: &[f64], j: usize) -> Vector3<f64> {
        let [_, _, e3] = Quat(self.quaternion(y, j)).axes();
        Vector3::from(e3.0)
    }

    /// Velocity at node `j`.
    pub fn u(&self, y: &[f64], j: usize) -> Vector3<f64> {
        let b = j * self.lay.nv + U;
        Vector3::new(y[b], y[b + 1], y[b + 2])
    }

    /// Tension at node `j`.
    pub fn tension(&self, y: &[f64], j: usize) -> f64 {
        y[j * self.lay.nv + F + 2]
    }

    /// Body force `(V1, V2, T)` and moment `(M1, M2, Mt)` at node `j`.
    pub fn force_moment(&self, y: &[f64], j: usize) -> ([f64; 3], [f64; 3]) {
        let b = j * self.lay.nv;
        ([y[b + F], y[b + F + 1], y[b + F + 2]], [y[b + M], y[b + M + 1], self.lay.mt.map(|o| y[b + o]).unwrap_or(0.0)])
    }

    /// Stretch at node `j` as seen from section `sec`.
    pub fn stretch(&self, sec: &SectionModel, y: &[f64], j: usize) -> f64 {
        let (f, m) = self.force_moment(y, j);
        1.0 + strain(sec, f[2], m[2]).0
    }

    /// Node positions: trapezoidal integral of `e e3` from the tow point at `top`.
    pub fn positions(&self, model: &CableModel, y: &[f64], top: Vector3<f64>) -> Vec<Vector3<f64>> {
        let mut r = Vec::with_capacity(self.grid.nodes());
        r.push(top);
        for i in 0..self.grid.cells() {
            let sec = &model.sections[self.grid.cell_section[i]];
            let h = self.grid.s[i + 1] - self.grid.s[i];
            let pa = self.tangent(y, i) * self.stretch(sec, y, i);
            let pb = self.tangent(y, i + 1) * self.stretch(sec, y, i + 1);
            let next = r[i] + (pa + pb) * (0.5 * h);
            r.push(next);
        }
        r
    }

    /// What kind of quantity unknown `k` of a node block is (for Newton's scaled test).
    pub fn var_kind(&self, k: usize) -> super::VarKind {
        use super::VarKind::*;
        match k {
            0..=3 => Unit,
            4..=6 => Speed,
            7..=9 => Force,
            10 | 11 => Moment,
            _ if Some(k) == self.lay.mt => Moment,
            _ if Some(k) == self.lay.z => Length,
            _ => Rate,
        }
    }

    /// Distributed load with a given stretch, lifted to dual numbers through its f64 Jacobian.
    fn load<S: Real>(&self, model: &CableModel, sec: &SectionModel, q: V3<S>, u: V3<S>, e: S, z: S) -> V3<S> {
        let qv = Vector3::from(q.val());
        let uv = Vector3::from(u.val());
        let ev = e.val();
        let l = load_with_stretch(model, sec, &qv, &uv, ev, z.val(), self.gravity_scale);
        let (force, d_q, d_u, d_e, d_z) = (l.force, l.d_q, l.d_u, l.d_t, l.d_z);
        let dq = [q.0[0] - S::cst(qv.x), q.0[1] - S::cst(qv.y), q.0[2] - S::cst(qv.z)];
        let du = [u.0[0] - S::cst(uv.x), u.0[1] - S::cst(uv.y), u.0[2] - S::cst(uv.z)];
        let de = e - S::cst(ev);
        let dz = z - S::cst(z.val());
        let mut out = [S::cst(0.0); 3];
        for (i, o) in out.iter_mut().enumerate() {
            let mut acc = S::cst(force[i]) + de.scale(d_e[i]) + dz.scale(d_z[i]);
            for m in 0..3 {
                acc += dq[m].scale(d_q[(i, m)]) + du[m].scale(d_u[(i, m)]);
            }
            *o = acc;
        }
        V3(out)
    }

    /// Residuals of cell `i` from its two nodes at the `(Y, Ydot)` levels.
    #[allow(clippy::too_many_arguments)]
    fn cell<S: Real>(&self, model: &CableModel, i: usize, ya: &[S], yb: &[S], yda: &[S], ydb: &[S], out: &mut [S]) {
        let sec = &model.sections[self.grid.cell_section[i]];
        let h = self.grid.s[i + 1] - self.grid.s[i];
        let (a, b) = (self.node(ya, model), self.node(yb, model));
        let (da, db) = (self.node(yda, model), self.node(ydb, model));
        let half = S::cst(0.5);
        let inv_h = 1.0 / h;
        let (ra, rb) = (a.p.axes(), b.p.axes());
        let ((sa, ta), ra_rates) = strain_and_rates(sec, a.f.at(2), a.m.at(2));
        let ((sb, tb), rb_rates) = strain_and_rates(sec, b.f.at(2), b.m.at(2));
        let one = S::cst(1.0);
        let (ea, eb) = (one + sa, one + sb);
        let fa = ra[0].mul(a.f.at(0)).add(ra[1].mul(a.f.at(1))).add(ra[2].mul(a.f.at(2)));
        let fb = rb[0].mul(b.f.at(0)).add(rb[1].mul(b.f.at(1))).add(rb[2].mul(b.f.at(2)));
        let ma = ra[0].mul(a.m.at(0)).add(ra[1].mul(a.m.at(1))).add(ra[2].mul(a.m.at(2)));
        let mb = rb[0].mul(b.m.at(0)).add(rb[1].mul(b.m.at(1))).add(rb[2].mul(b.m.at(2)));
        let qm = ra[2].add(rb[2]).mul(half);
        let um = a.u.add(b.u).mul(half);
        let em = (ea + eb) * half;
        let zm = (a.z + b.z) * half;
        // Momentum (50)-(52): flux of the internal force, load and inertia at the centre.
        let load = self.load(model, sec, qm, um, em, zm);
        let acc = da.u.add(db.u).mul(half);
        let inertia = match sec.added_mass {
            None => acc.scale(sec.mass),
            Some(am) => {
                let t = qm.mul(one / qm.norm());
                acc.scale(sec.mass + am.normal).add(t.mul(acc.dot(t).scale(am.tangential - am.normal)))
            }
        };
        let mom = fb.sub(fa).scale(inv_h).add(load).sub(inertia);
        // Compatibility (60)-(62): u' = d(e e3)/dt.
        let rate = |n: &Node<S>, d: &Node<S>, e3: V3<S>, e: S, (de_dt, de_dmt): (S, S)| {
            let edot = d.f.at(2) * de_dt + d.m.at(2) * de_dmt;
            e3.mul(edot).add(d_tangent(n.p, d.p).mul(e))
        };
        let comp =
            b.u.sub(a.u)
                .scale(inv_h)
                .sub(rate(&a, &da, ra[2], ea, ra_rates).add(rate(&b, &db, rb[2], eb, rb_rates)).mul(half));
        // Moment balance (53)-(55) in the cell's body axes.
        let pm = Quat([
            (a.p.0[0] + b.p.0[0]) * half,
            (a.p.0[1] + b.p.0[1]) * half,
            (a.p.0[2] + b.p.0[2]) * half,
            (a.p.0[3] + b.p.0[3]) * half,
        ]);
        let rc = pm.axes();
        let fm = fa.add(fb).mul(half);
        let mut g = mb.sub(ma).scale(inv_h).add(qm.cross(fm).mul(em));
        if let Some(i0) = sec.rotary_inertia {
            let w = a.w.add(b.w).mul(half);
            let wd = da.w.add(db.w).mul(half);
            let tau = rotary_torque(i0, w, wd, sec.torsion.is_some());
            g = g.sub(rc[0].mul(tau.at(0)).add(rc[1].mul(tau.at(1))).add(rc[2].mul(tau.at(2))));
        }
        // Frame (13) with the bending and twist laws (56)-(59), Cayley form.
        let r = a.p.conj().mul(b.p);
        let mbar = a.m.add(b.m).mul(half);
        let azimuth = match (sec.torsion, self.twist) {
            (Some(_), TwistMeasure::Report) => azimuth_twist(qm, rb[2].sub(ra[2]).scale(inv_h)),
            _ => S::cst(0.0),
        };
        let kappa = law_curvature(sec, em, mbar.at(0), mbar.at(1), (ta + tb) * half, azimuth, self.twist);
        let frame = r.vec().sub(kappa.mul(r.0[0]).scale(0.5 * h));
        let mut k = 0;
        for v in [mom, comp] {
            for c in 0..3 {
                out[k] = v.at(c);
                k += 1;
            }
        }
        out[k] = rc[0].dot(g);
        out[k + 1] = rc[1].dot(g);
        k += 2;
        if sec.torsion.is_some() {
            out[k] = rc[2].dot(g);
            k += 1;
        }
        for c in 0..3 {
            out[k] = frame.at(c);
            k += 1;
        }
        if self.lay.z.is_some() {
            out[k] = (b.z - a.z).scale(inv_h) - (ea * ra[2].at(2) + eb * rb[2].at(2)) * half;
        }
    }

    /// Node equations: unit quaternion at n+1, and the angular velocity's definition.
    fn node_eqs<S: Real>(&self, model: &CableModel, yn: &[S], ym: &[S], yd: &[S], out: &mut [S]) {
        let pn = self.node(yn, model).p;
        out[0] = (pn.norm2() - S::cst(1.0)).scale(0.5);
        if self.lay.w.is_some() {
            let (n, d) = (self.node(ym, model), self.node(yd, model));
            let rate = body_rate(n.p, d.p).sub(n.w);
            for c in 0..3 {
                out[1 + c] = rate.at(c);
            }
        }
    }

    fn top_eqs<S: Real>(&self, model: &CableModel, yn: &[S], top: &Boundary, out: &mut [S]) {
        let n = self.node(yn, model);
        for c in 0..3 {
            out[c] = n.u.at(c) - S::cst(top.velocity[c]);
        }
        let mut k = 3;
        if let Some(o) = self.lay.z {
            out[k] = yn[o] - S::cst(top.z);
            k += 1;
        }
        match (self.tow_end, top.clamp) {
            (TowEnd::Clamped { .. }, Some(t)) => {
                let [e1, e2, _] = n.p.axes();
                let t = V3::cst([t.x, t.y, t.z]);
                out[k] = e1.dot(t);
                out[k + 1] = e2.dot(t);
            }
            _ => {
                out[k] = n.m.at(0);
                out[k + 1] = n.m.at(1);
            }
        }
        // Roll gauge: no spin about the tangent relative to the previous frame.
        let pref = Quat([
            S::cst(top.frame_ref[0]),
            S::cst(top.frame_ref[1]),
            S::cst(top.frame_ref[2]),
            S::cst(top.frame_ref[3]),
        ]);
        out[k + 2] = pref.conj().mul(n.p).0[3];
    }

    fn bottom_eqs<S: Real>(&self, model: &CableModel, yn: &[S], ym: &[S], yd: &[S], bc: &Boundary, out: &mut [S]) {
        let n = self.node(yn, model);
        match model.tail {
            TailModel::Free => {
                for c in 0..3 {
                    out[c] = n.f.at(c);
                }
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
        out[3] = n.m.at(0);
        out[4] = n.m.at(1);
        if let Some(o) = self.lay.mt {
            out[5] = yn[o] - S::cst(bc.tail_torque);
        }
    }

    /// Residual and, if asked, the exact Jacobian with respect to `y_new`.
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
        jac: Option<&mut BandMatrix>,
    ) {
        match jac {
            None => self.assemble_values(model, y_new, y_mid, ydot_mid, &top, res),
            Some(j) => match 2 * self.lay.nv {
                0..=24 => self.assemble_dual::<24>(model, y_new, y_mid, ydot_mid, &top, lv, res, j),
                25..=26 => self.assemble_dual::<26>(model, y_new, y_mid, ydot_mid, &top, lv, res, j),
                27..=28 => self.assemble_dual::<28>(model, y_new, y_mid, ydot_mid, &top, lv, res, j),
                29..=30 => self.assemble_dual::<30>(model, y_new, y_mid, ydot_mid, &top, lv, res, j),
                31..=32 => self.assemble_dual::<32>(model, y_new, y_mid, ydot_mid, &top, lv, res, j),
                _ => self.assemble_dual::<34>(model, y_new, y_mid, ydot_mid, &top, lv, res, j),
            },
        }
    }

    fn assemble_values(
        &self,
        model: &CableModel,
        y_new: &[f64],
        y_mid: &[f64],
        ydot_mid: &[f64],
        top: &Boundary,
        res: &mut [f64],
    ) {
        let nv = self.lay.nv;
        self.top_eqs(model, &y_new[..nv], top, &mut res[..self.lay.ntop]);
        let n_cells = self.grid.cells();
        for j in 0..=n_cells {
            let r = j * nv..(j + 1) * nv;
            let row = self.node_row(j);
            self.node_eqs(model, &y_new[r.clone()], &y_mid[r.clone()], &ydot_mid[r], &mut res[row..row + self.lay.nn]);
            if j < n_cells {
                let row = self.cell_row(j);
                let (a, b) = (j * nv..(j + 1) * nv, (j + 1) * nv..(j + 2) * nv);
                self.cell(
                    model,
                    j,
                    &y_mid[a.clone()],
                    &y_mid[b.clone()],
                    &ydot_mid[a],
                    &ydot_mid[b],
                    &mut res[row..row + self.lay.nc],
                );
            }
        }
        let r = n_cells * nv..(n_cells + 1) * nv;
        let row = self.bottom_row();
        self.bottom_eqs(
            model,
            &y_new[r.clone()],
            &y_mid[r.clone()],
            &ydot_mid[r],
            top,
            &mut res[row..row + self.lay.nbot],
        );
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble_dual<const N: usize>(
        &self,
        model: &CableModel,
        y_new: &[f64],
        y_mid: &[f64],
        ydot_mid: &[f64],
        top: &Boundary,
        lv: Levels,
        res: &mut [f64],
        jac: &mut BandMatrix,
    ) {
        let nv = self.lay.nv;
        jac.clear();
        // Seeds: node block j's unknown k in direction `offset + k`, weighted by its level.
        let seed = |y: &[f64], j: usize, offset: usize, w: f64| -> Vec<Dual<N>> {
            (0..nv).map(|k| Dual::var(y[j * nv + k], offset + k, w)).collect()
        };
        let scatter = |jac: &mut BandMatrix, res: &mut [f64], row: usize, out: &[Dual<N>], cols: &[(usize, usize)]| {
            for (r, o) in out.iter().enumerate() {
                res[row + r] = o.v;
                for &(node, offset) in cols {
                    for k in 0..nv {
                        let d = o.d[offset + k];
                        if d != 0.0 {
                            jac.add(row + r, node * nv + k, d);
                        }
                    }
                }
            }
        };
        let mut out = vec![Dual::<N>::cst(0.0); self.lay.nc.max(self.lay.ntop).max(self.lay.nbot).max(self.lay.nn)];
        let yn0 = seed(y_new, 0, 0, 1.0);
        self.top_eqs(model, &yn0, top, &mut out[..self.lay.ntop]);
        scatter(jac, res, 0, &out[..self.lay.ntop], &[(0, 0)]);
        let n_cells = self.grid.cells();
        for j in 0..=n_cells {
            let (yn, ym, yd) = (seed(y_new, j, 0, 1.0), seed(y_mid, j, 0, lv.cy), seed(ydot_mid, j, 0, lv.cd));
            let row = self.node_row(j);
            self.node_eqs(model, &yn, &ym, &yd, &mut out[..self.lay.nn]);
            scatter(jac, res, row, &out[..self.lay.nn], &[(j, 0)]);
            if j < n_cells {
                let (ymb, ydb) = (seed(y_mid, j + 1, nv, lv.cy), seed(ydot_mid, j + 1, nv, lv.cd));
                let row = self.cell_row(j);
                self.cell(model, j, &ym, &ymb, &yd, &ydb, &mut out[..self.lay.nc]);
                scatter(jac, res, row, &out[..self.lay.nc], &[(j, 0), (j + 1, nv)]);
            }
        }
        let j = n_cells;
        let (yn, ym, yd) = (seed(y_new, j, 0, 1.0), seed(y_mid, j, 0, lv.cy), seed(ydot_mid, j, 0, lv.cd));
        let row = self.bottom_row();
        self.bottom_eqs(model, &yn, &ym, &yd, top, &mut out[..self.lay.nbot]);
        scatter(jac, res, row, &out[..self.lay.nbot], &[(j, 0)]);
    }
}
