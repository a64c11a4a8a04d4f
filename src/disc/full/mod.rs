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

mod equations;

use nalgebra::Vector3;

use equations::Group;

use super::Grid;
use crate::ad::{Dual, Quat, Real, V3};
use crate::linalg::BandMatrix;
use crate::model::full::{azimuth_twist, law_curvature, strain_and_rates};
use crate::model::{CableModel, Effect, SectionModel, TowEnd, TwistMeasure};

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
pub(crate) const F: usize = 7;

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
    pub(crate) fn cell_offset(&self, i: usize) -> usize {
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
    pub(crate) fn row_columns(&self, row: usize) -> (usize, usize) {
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
    pub(crate) fn cell_stretch(&self, sec: &SectionModel, y: &[f64], i: usize) -> f64 {
        let t = 0.5 * (self.tension(y, i) + self.tension(y, i + 1));
        1.0 + strain_and_rates(sec, t, self.cell_moment(y, i)[2]).0 .0
    }

    /// Curvature-twist `(kappa1, kappa2, kappa3)` of cell `i` from its constitutive laws.
    pub(crate) fn cell_curvature(&self, model: &CableModel, y: &[f64], i: usize) -> [f64; 3] {
        let sec = &model.sections[self.grid.cell_section[i]];
        let t = 0.5 * (self.tension(y, i) + self.tension(y, i + 1));
        let m = self.cell_moment(y, i);
        let ((eps, tau), _) = strain_and_rates(sec, t, m[2]);
        let h = self.grid.s[i + 1] - self.grid.s[i];
        let (qa, qb) = (V3(self.tangent(y, i).into()), V3(self.tangent(y, i + 1).into()));
        let az = azimuth_twist(qa.add(qb).scale(0.5), qb.sub(qa).scale(1.0 / h));
        law_curvature(sec, 1.0 + eps, m[0], m[1], tau, az, self.twist).0
    }

    /// Node positions from the tow point at `top`, every cell at its built length.
    pub fn positions(&self, model: &CableModel, y: &[f64], top: Vector3<f64>) -> Vec<Vector3<f64>> {
        self.positions_mapped(model, y, top, &super::ReelMap::new(&self.grid, None))
    }

    /// Node positions: trapezoidal integral of `e e3` from the tow point at `top`, the first
    /// section's cells as long as `map` says.
    pub(crate) fn positions_mapped(
        &self,
        model: &CableModel,
        y: &[f64],
        top: Vector3<f64>,
        map: &super::ReelMap,
    ) -> Vec<Vector3<f64>> {
        let mut r = Vec::with_capacity(self.grid.nodes());
        r.push(top);
        for i in 0..self.grid.cells() {
            let sec = &model.sections[self.grid.cell_section[i]];
            let h = map.cell_length(&self.grid, i);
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
    pub(crate) fn tangent_gradient(&self, y: &[f64], j: usize) -> ([f64; 3], [[f64; 4]; 3]) {
        let p = self.quaternion(y, j);
        let q = Quat(std::array::from_fn::<Dual<4>, 4, _>(|k| Dual::var(p[k], k, 1.0)));
        let e3 = q.axes()[2];
        (e3.val(), std::array::from_fn(|c| e3.0[c].d))
    }

    /// The column of the tension at node `j`.
    pub(crate) fn tension_index(&self, j: usize) -> usize {
        self.node_offset(j) + F + 2
    }

    /// The roll gauge's row (no spin about the tangent relative to the previous step's frame)
    /// and its derivatives with respect to that previous frame's quaternion `frame_ref`, at the
    /// tow point's new quaternion in `y_new`: the part of `dR/dy_n` the boundary carries.
    pub(crate) fn gauge_reference_derivative(&self, y_new: &[f64], frame_ref: [f64; 4]) -> (usize, [f64; 4]) {
        let row = 3 + self.lay.z.is_some() as usize;
        let pref = Quat(std::array::from_fn::<Dual<4>, 4, _>(|k| Dual::var(frame_ref[k], k, 1.0)));
        let pn = self.quaternion(y_new, 0).map(Dual::cst);
        let g = pref.conj().mul(Quat(pn)).0[3];
        (row, g.d)
    }

    /// The rows of a clamped tow point's held tangent, `e1 . t` and `e2 . t`, and their
    /// derivatives with respect to the heading the tangent is held at (`None` for a pinned end).
    pub(crate) fn clamp_heading_derivative(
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
}
