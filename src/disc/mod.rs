//! Discretisation: the shared vocabulary (grid, time levels, boundary data, evaluation point,
//! kinds of unknowns) and the two discretisations behind one interface, [`AnyDisc`]: the reduced
//! model's ([`reduced`]) and the complete model's ([`full`]). Each gives the box-scheme residual
//! with its exact sparse Jacobian (a band whose pattern is fixed when the grid is built).
//!
//! Nodes `0..=N` run from the tow point to the tail; cell `i` joins nodes `i` and `i+1` and lies
//! inside one section. Each cell contributes the box average of the continuous residual: fluxes
//! differenced across the cell, loads and inertia at the cell centre, built from the model's own
//! point terms (`model::reduced`, `model::full`). The time levels are supplied by the stepper:
//! nodal states `Y` (at `n + alpha_f`), rates `Ydot` (at `n + alpha_m`), new states `y` (at
//! `n + 1`), with `dY/dy = cy`, `dYdot/dy = cd` ([`EvalPoint`] carries them). The steady problem
//! is the same residual with `Ydot = 0`, `cy = 1`, `cd = 0`.

pub mod full;
pub mod linear;
pub mod reduced;

use nalgebra::Vector3;

pub use reduced::Discretisation;

use crate::linalg::BandMatrix;
use crate::model::{CableModel, TowEnd};

pub use reduced::var;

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

    /// The last node of the first section (the tow cable a winch pays out and hauls in).
    pub fn first_section_end(&self) -> usize {
        self.cell_section.iter().take_while(|&&k| k == 0).count()
    }
}

/// The winch at one time level: the first section's unstretched length out and its rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reel {
    /// Length of the first section out, m.
    pub scope: f64,
    /// Its rate, m/s (positive paying out).
    pub rate: f64,
}

/// The winch over one step: at its start (`n`) and its end (`n + 1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReelStep {
    /// At `n`.
    pub start: Reel,
    /// At `n + 1`.
    pub end: Reel,
}

impl ReelStep {
    /// The winch at the share `alpha` of the step (the scheme's mid level): linear between
    /// the ends, which is second order like the states' own levels.
    pub fn at(&self, alpha: f64) -> Reel {
        let mix = |a: f64, b: f64| a + alpha * (b - a);
        Reel { scope: mix(self.start.scope, self.end.scope), rate: mix(self.start.rate, self.end.rate) }
    }

    /// A winch held at `reel` over the step (a steady solve).
    pub fn held(reel: Reel) -> Self {
        Self { start: reel, end: reel }
    }
}

/// The moving map of the first section under a winch. Its cells keep their share of the
/// section while the section's length out changes, so node `j` of it sits at the material
/// coordinate `sigma_j = L0 - (L0 - s_j) scope / L0` (the section's end, where the second
/// section starts, is fixed in the material) and moves through the material at
/// `dsigma_j/dt = -(L0 - s_j) rate / L0`. A rate at a node is then the material rate plus the
/// convection `dy/dt|_sigma = dy_j/dt - dsigma_j/dt y_sigma`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ReelMap {
    /// The first section's built length `L0`, m.
    length: f64,
    /// Its last node.
    end: usize,
    /// `scope / L0`.
    scale: f64,
    /// `rate / L0`, 1/s.
    scale_rate: f64,
}

impl ReelMap {
    /// The map for `reel` on `grid` (the identity without a winch).
    pub(crate) fn new(grid: &Grid, reel: Option<Reel>) -> Self {
        let end = grid.first_section_end();
        let length = grid.s[end];
        match reel {
            Some(r) => Self { length, end, scale: r.scope / length, scale_rate: r.rate / length },
            None => Self { length, end, scale: 1.0, scale_rate: 0.0 },
        }
    }

    /// Whether the section moves through its nodes (the convective terms are on).
    #[inline]
    pub(crate) fn moving(&self) -> bool {
        self.scale_rate != 0.0
    }

    /// Cell `i`'s unstretched length now, m.
    #[inline]
    pub(crate) fn cell_length(&self, grid: &Grid, i: usize) -> f64 {
        let h = grid.s[i + 1] - grid.s[i];
        if i < self.end {
            h * self.scale
        } else {
            h
        }
    }

    /// Node `j`'s speed through the material, `dsigma_j/dt`, m/s (0 from the first section's
    /// end on).
    #[inline]
    pub(crate) fn node_speed(&self, grid: &Grid, j: usize) -> f64 {
        if j < self.end {
            -(self.length - grid.s[j]) * self.scale_rate
        } else {
            0.0
        }
    }

    /// Node `j`'s unstretched arc length from the tow point now, m.
    pub(crate) fn arc(&self, grid: &Grid, j: usize) -> f64 {
        let s = grid.s[j];
        if j <= self.end {
            s * self.scale
        } else {
            s + self.length * (self.scale - 1.0)
        }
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

/// Where a residual is evaluated: the states at their time levels, the boundary values at
/// `n + 1` and the level coefficients (what one Newton iteration hands the discretisation).
#[derive(Clone, Copy, Debug)]
pub struct EvalPoint<'a> {
    /// States at `n + 1`.
    pub y_new: &'a [f64],
    /// States at `n + alpha_f` (`Y`).
    pub y_mid: &'a [f64],
    /// Rates at `n + alpha_m` (`Ydot`).
    pub ydot_mid: &'a [f64],
    /// The tow point's motion (and frame, tail torque) at `n + 1`.
    pub top: Boundary,
    /// `dY/dy` and `dYdot/dy`.
    pub levels: Levels,
    /// Time of the loads (`n + alpha_f`; a steady solve's own time), s: the current's clock.
    pub time: f64,
    /// The winch at the loads' level, if the scene has one.
    pub reel: Option<Reel>,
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
    /// Time at `n + 1`, s (the current's clock).
    pub time: f64,
    /// The winch over the step, if the scene has one: the tow point's material then moves
    /// along the tangent, `u_0 = v + rate e q_0`, and the first section's cells stretch with
    /// the scope.
    pub reel: Option<ReelStep>,
}

impl Boundary {
    /// Velocity and height only (the reduced model needs no more).
    pub fn new(velocity: Vector3<f64>, z: f64) -> Self {
        Self { velocity, z, frame_ref: [1.0, 0.0, 0.0, 0.0], clamp: None, tail_torque: 0.0, time: 0.0, reel: None }
    }

    /// These values with the winch `reel` over the step.
    pub fn with_reel(self, reel: Option<ReelStep>) -> Self {
        Self { reel, ..self }
    }

    /// These values at time `t` s.
    pub fn at_time(self, t: f64) -> Self {
        Self { time: t, ..self }
    }

    /// The tangent a clamped tow point holds at heading `heading_deg`: aft of the heading,
    /// `pitch_deg` below the horizontal (`None` for a pinned end).
    pub(crate) fn clamped_tangent(model: &CableModel, heading_deg: f64) -> Option<Vector3<f64>> {
        match model.tow_end {
            TowEnd::Pinned => None,
            TowEnd::Clamped { pitch_deg } => {
                let (h, p) = (heading_deg.to_radians(), pitch_deg.to_radians());
                Some(Vector3::new(-h.sin() * p.cos(), -h.cos() * p.cos(), -p.sin()))
            }
        }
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
    /// Axial strain.
    Strain,
}

/// A quantity a steady cable holds still (see [`AnyDisc::steady_quantities`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SteadyQuantity {
    /// Its value.
    pub value: f64,
    /// What it measures.
    pub kind: VarKind,
    /// `(column, d value / d y_column)`.
    pub grad: Vec<(usize, f64)>,
}

/// A discretisation of either model: the reduced path runs its own code, untouched by the
/// complete model's unknowns.
#[derive(Clone, Debug)]
pub enum AnyDisc {
    /// Tension and drag: the classical model's 6 unknowns carried as 7 per node (a unit-vector
    /// tangent held to `|q| = 1`, velocity, tension; 8 with a sheared current's height).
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
    pub(crate) fn col_node(&self, k: usize) -> usize {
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

    /// Residual and, if asked, Jacobian with respect to `y_new` at `at`.
    #[inline]
    pub fn assemble(&self, model: &CableModel, at: &EvalPoint<'_>, res: &mut [f64], jac: Option<&mut BandMatrix>) {
        match self {
            AnyDisc::Reduced(d) => d.assemble(model, at, res, jac),
            AnyDisc::Full(d) => d.assemble(model, at, res, jac),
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
        self.positions_reeled(model, y, top, None)
    }

    /// Node positions from the tow point at `top` with the winch at `reel` (the first
    /// section's cells stretched to its scope).
    pub fn positions_reeled(
        &self,
        model: &CableModel,
        y: &[f64],
        top: Vector3<f64>,
        reel: Option<Reel>,
    ) -> Vec<Vector3<f64>> {
        let map = ReelMap::new(self.grid(), reel);
        match self {
            AnyDisc::Reduced(d) => d.positions_mapped(model, y, top, &map),
            AnyDisc::Full(d) => d.positions_mapped(model, y, top, &map),
        }
    }

    /// The nodes' unstretched arc lengths from the tow point with the winch at `reel`, m.
    pub fn arcs(&self, reel: Option<Reel>) -> Vec<f64> {
        let grid = self.grid();
        let map = ReelMap::new(grid, reel);
        (0..grid.nodes()).map(|j| map.arc(grid, j)).collect()
    }

    /// The column of the tension at node `j` (an unknown of both models).
    pub(crate) fn tension_index(&self, j: usize) -> usize {
        match self {
            AnyDisc::Reduced(d) => j * d.nv + var::T,
            AnyDisc::Full(d) => d.tension_index(j),
        }
    }

    /// Cell `i`'s chord `r_(i+1) - r_i` (the positions are their sums from the tow point) and
    /// its exact gradient, as `(column, d chord / d y_column)`.
    pub fn chord(&self, model: &CableModel, y: &[f64], i: usize) -> (Vector3<f64>, Vec<(usize, Vector3<f64>)>) {
        match self {
            AnyDisc::Reduced(d) => d.chord(model, y, i),
            AnyDisc::Full(d) => d.chord(model, y, i),
        }
    }

    /// The quantities a steady cable holds still, node by node, with their gradients: the unit
    /// tangent, the velocity, the tension (and a sheared current's height). The reduced
    /// model's unknowns are these; the complete model's tangent comes from its quaternion,
    /// whose roll about the tangent (a gauge) and whose body-axis forces and moments are left
    /// out.
    pub fn steady_quantities(&self, y: &[f64]) -> Vec<SteadyQuantity> {
        let q = |value, kind, grad| SteadyQuantity { value, kind, grad };
        match self {
            AnyDisc::Reduced(d) => (0..d.n())
                .map(|k| q(y[k], self.var_kind(k), vec![(k, 1.0)]))
                .filter(|s| !matches!(s.kind, VarKind::Moment | VarKind::Rate))
                .collect(),
            AnyDisc::Full(d) => {
                let mut out = Vec::with_capacity(8 * d.grid.nodes());
                for j in 0..d.grid.nodes() {
                    let b = d.node_offset(j);
                    let (e3, grad) = d.tangent_gradient(y, j);
                    for c in 0..3 {
                        out.push(q(e3[c], VarKind::Unit, (0..4).map(|k| (b + full::P + k, grad[c][k])).collect()));
                    }
                    for c in 0..3 {
                        out.push(q(y[b + full::U + c], VarKind::Speed, vec![(b + full::U + c, 1.0)]));
                    }
                    let t = d.tension_index(j);
                    out.push(q(y[t], VarKind::Force, vec![(t, 1.0)]));
                    if let Some(o) = d.lay.z {
                        out.push(q(y[b + o], VarKind::Length, vec![(b + o, 1.0)]));
                    }
                }
                out
            }
        }
    }

    /// The boundary values of a step to a tow point moving on heading `heading` (rad, from
    /// north) at `speed`, at its depth, from the state `y_old`: the frame the complete model's
    /// roll gauge follows, and a clamped end's tangent, as the simulator sets them.
    pub fn tow_boundary(&self, model: &CableModel, y_old: &[f64], heading: f64, speed: f64) -> Boundary {
        let velocity = Vector3::new(speed * heading.sin(), speed * heading.cos(), 0.0);
        Boundary {
            frame_ref: self.top_frame(y_old),
            clamp: Boundary::clamped_tangent(model, heading.to_degrees()),
            ..Boundary::new(velocity, -model.tow_depth)
        }
    }

    /// The derivatives of the residual at `y_new` with respect to the tow point's heading and
    /// speed in [`AnyDisc::tow_boundary`]: `(row, dR/dheading, dR/dspeed)`.
    pub(crate) fn tow_boundary_derivative(
        &self,
        model: &CableModel,
        y_new: &[f64],
        heading: f64,
        speed: f64,
    ) -> Vec<(usize, f64, f64)> {
        // The velocity rows R = u_0 - v (sin psi, cos psi, 0) come first in both models.
        let (s, c) = heading.sin_cos();
        let mut rows = vec![(0, -speed * c, -s), (1, speed * s, -c), (2, 0.0, 0.0)];
        if let AnyDisc::Full(d) = self {
            if let Some(clamp) = d.clamp_heading_derivative(model, y_new, heading) {
                rows.extend(clamp.map(|(row, dpsi)| (row, dpsi, 0.0)));
            }
        }
        rows
    }

    /// The size of the moments in `y` (the largest, at least 1 N m; 1 for the reduced model),
    /// for Newton's scaled test.
    pub fn moment_scale(&self, y: &[f64]) -> f64 {
        match self {
            AnyDisc::Reduced(_) => 1.0,
            AnyDisc::Full(d) => (0..d.grid.cells())
                .map(|i| d.cell_moment(y, i).iter().fold(0.0f64, |m, v| m.max(v.abs())))
                .fold(1.0, f64::max),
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
    pub(crate) fn var_kind(&self, k: usize) -> VarKind {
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
