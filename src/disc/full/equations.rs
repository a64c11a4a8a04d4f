//! The complete model's discrete equations: each cell's balance of moments and compatibility,
//! each node's balance of forces and kinematics, the boundary rows, and their assembly into
//! the residual and the banded Jacobian (forward-mode dual numbers, one group of rows at a
//! time).

use nalgebra::Vector3;

use super::FullDiscretisation;
use crate::ad::{rotate_by, Dual, Quat, Real, V3};
use crate::disc::{Boundary, EvalPoint, ReelMap};
use crate::linalg::BandMatrix;
use crate::model::full::{self, azimuth_twist, body_rate, d_tangent, law_curvature, rotary_torque, strain_and_rates};
use crate::model::reduced::drogue_drag;
use crate::model::{CableModel, TailModel, TwistMeasure};

impl FullDiscretisation {
    /// Cell `i`'s equations on its window `[node i | cell i | node i+1]` at the `(Y, Ydot)` levels.
    // Kept out of line: inlined into the group dispatch it crowds out the inlining of its own
    // vector arithmetic (measured: 2.5 % more instructions on stop-full.json).
    #[inline(never)]
    fn cell<S: Real>(&self, model: &CableModel, i: usize, w: Window<'_, S>, out: &mut [S]) {
        let Window { mid: y, rate: yd, time, map, .. } = w;
        let l = &self.lay;
        let sec = &model.sections[self.grid.cell_section[i]];
        let h = map.cell_length(&self.grid, i);
        let (a, b) = (self.node(&y[..l.nv], model), self.node(&y[l.nb..], model));
        let (mut da, mut db) = (self.node(&yd[..l.nv], model), self.node(&yd[l.nb..], model));
        let (m, dm) = (self.moment(&y[l.nv..]), self.moment(&yd[l.nv..]));
        let half = S::cst(0.5);
        let inv_h = 1.0 / h;
        let (ra, rb) = (a.p.axes(), b.p.axes());
        let tension = (a.f.at(2) + b.f.at(2)) * half;
        let ((eps, tau), (de_dt, de_dmt)) = strain_and_rates(sec, tension, m.at(2));
        // Under a winch the nodes move through the material at (sa, sb): the material rates are
        // the nodes' own less the convection `s y_sigma`, differenced across the cell.
        let moving = map.moving() && i < self.grid.first_section_end();
        let (sa, sb) =
            if moving { (map.node_speed(&self.grid, i), map.node_speed(&self.grid, i + 1)) } else { (0.0, 0.0) };
        if moving {
            for (d, s) in [(&mut da, sa), (&mut db, sb)] {
                let c = s * inv_h;
                d.p = Quat(std::array::from_fn(|k| d.p.0[k] - (b.p.0[k] - a.p.0[k]).scale(c)));
                d.u = d.u.sub(b.u.sub(a.u).scale(c));
                d.f = d.f.sub(b.f.sub(a.f).scale(c));
            }
        }
        // With extension the strain is an unknown whose rate the time scheme integrates: the
        // chain rule `eps'(T) dT/dt` at the scheme's mid level folds the step (no solution)
        // when the tension sweeps through the slack law's transition within it.
        let (e, edot) = match l.eps {
            Some(o) if moving => {
                // The strain's gradient along the cell from its law at the two nodes' tensions.
                let strain_at = |t: S| strain_and_rates(sec, t, m.at(2)).0 .0;
                let grad = (strain_at(b.f.at(2)) - strain_at(a.f.at(2))).scale(inv_h);
                (S::cst(1.0) + y[l.nv + o], yd[l.nv + o] - grad.scale(0.5 * (sa + sb)))
            }
            Some(o) => (S::cst(1.0) + y[l.nv + o], yd[l.nv + o]),
            None => (S::cst(1.0) + eps, (da.f.at(2) + db.f.at(2)) * half * de_dt + dm.at(2) * de_dmt),
        };
        let fa = rotate_by(&ra, a.f);
        let fb = rotate_by(&rb, b.f);
        let qm = ra[2].add(rb[2]).mul(half);
        let um = a.u.add(b.u).mul(half);
        let zm = (a.z + b.z) * half;
        // Momentum (50)-(52): the model's terms, the internal force's flux differenced across
        // the cell, load and inertia at its centre.
        let load = full::load(model, sec, qm, um, e, time, zm, self.gravity_scale);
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
        let Window { new: yn, mid: ym, rate: yd, map, .. } = w;
        let l = &self.lay;
        let n_cells = self.grid.cells();
        let at = if j == 0 { l.nx } else { l.ncv };
        let pn = Quat([yn[at + super::P], yn[at + super::P + 1], yn[at + super::P + 2], yn[at + super::P + 3]]);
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
        let hprev = if j > 0 { map.cell_length(&self.grid, j - 1) } else { 0.0 };
        let hnext = if j < n_cells { map.cell_length(&self.grid, j) } else { 0.0 };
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
        // The node's rates, with rotary inertia (its torque and its kinematics need them).
        let rates = l.w.map(|_| self.node(&yd[at..], model));
        if let (Some(i0), Some(d)) = (model.sections[self.grid.cell_section[j.min(n_cells - 1)]].rotary_inertia, &rates)
        {
            g = g.sub(rotary_torque(i0, node.w, d.w, self.torsion));
        }
        out[1] = g.at(0);
        out[2] = g.at(1);
        let mut k = 3;
        if self.torsion {
            out[3] = g.at(2);
            k = 4;
        }
        if let Some(d) = rates {
            let mut rate = body_rate(node.p, d.p).sub(node.w);
            if map.moving() {
                // A node moving through the material at s turns with it at s kappa less.
                rate = rate.sub(kappa.scale(map.node_speed(&self.grid, j)));
            }
            out[k..k + 3].copy_from_slice(&rate.0);
        }
    }

    fn top_eqs<S: Real>(&self, model: &CableModel, yn: &[S], top: &Boundary, out: &mut [S]) {
        let n = self.node(&yn[self.lay.nx..], model);
        for c in 0..3 {
            out[c] = n.u.at(c) - S::cst(top.velocity[c]);
        }
        if let Some(reel) = top.reel.map(|r| r.end).filter(|r| r.rate != 0.0) {
            // Under a winch the tow point's material moves along the tangent, u_0 = v + rate e e3
            // (the strain from the law at the node's tension, without the twist's coupling).
            let e = S::cst(1.0) + strain_and_rates(&model.sections[0], n.f.at(2), S::cst(0.0)).0 .0;
            let e3 = n.p.axes()[2];
            for c in 0..3 {
                out[c] = out[c] - e3.at(c) * e.scale(reel.rate);
            }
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
        let Window { new: yn, mid: ym, rate: yd, time, .. } = w;
        match model.tail {
            TailModel::Free => {
                let n = self.node(yn, model);
                out[..3].copy_from_slice(&n.f.0);
            }
            TailModel::Drogue { drag_area, weight, mass } => {
                let drag_factor = model.drogue_drag_factor(drag_area);
                let (m, d) = (self.node(ym, model), self.node(yd, model));
                let force = m.p.rotate(m.f);
                let (uc, duc) = model.current.at(time, m.z.val());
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
    pub(super) fn build_groups(&self) -> Vec<(usize, usize, usize, Group)> {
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
        let Window { new: yn, .. } = w;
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
                self.cell(model, i, w, &mut out[..l.nce]);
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
        let map = ReelMap::new(&self.grid, at.reel);
        match jac {
            None => {
                for &(row, lo, hi, g) in &self.groups {
                    self.eval_group(
                        model,
                        g,
                        Window {
                            new: &y_new[lo..hi],
                            mid: &y_mid[lo..hi],
                            rate: &ydot_mid[lo..hi],
                            time: at.time,
                            map,
                        },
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
        // Seeds live in three buffers (the levels) reused across groups: unknown `lo + k` seeds
        // direction `k` at its level in every group, so the seeds are set once and only the
        // values change from group to group.
        let width = self.lay.nb + self.lay.nv;
        let mut bufs =
            [1.0, lv.cy, lv.cd].map(|level| (0..width).map(|k| Dual::<N>::var(0.0, k, level)).collect::<Vec<_>>());
        let mut out = vec![Dual::<N>::cst(0.0); self.lay.nb.max(self.lay.ntop)];
        let map = ReelMap::new(&self.grid, at.reel);
        for &(row, lo, hi, g) in &self.groups {
            let w = hi - lo;
            for (buf, y) in bufs.iter_mut().zip([y_new, y_mid, ydot_mid]) {
                for (d, v) in buf[..w].iter_mut().zip(&y[lo..hi]) {
                    d.v = *v;
                }
            }
            let [yn, ym, yd] = &bufs;
            let rows = self.eval_group(
                model,
                g,
                Window { new: &yn[..w], mid: &ym[..w], rate: &yd[..w], time: at.time, map },
                top,
                &mut out,
            );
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
    /// Time of the loads (the mid level's), s.
    time: f64,
    /// The first section's map under a winch (the identity without one).
    map: ReelMap,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Group {
    Top,
    Node(usize),
    Cell(usize),
    Bottom,
}
