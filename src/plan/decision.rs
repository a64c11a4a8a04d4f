//! The subproblem's decision columns (the total time, then two or three controls per step) and the
//! linear rows over them that Clarabel receives.

/// Column of the total time.
pub(super) const SIGMA: usize = 0;

/// Controls per step: 0, the turn rate at the step's end times the step length, rad; 1, the
/// speed change over the step, m/s (the track they fly: `plan/track.rs`); 2, the winch rate's
/// change over the step, m/s (0, and no column, without a winch: the layout then keeps two
/// columns per step).
pub const CONTROLS: usize = 3;

/// One step's controls, in the order of [`CONTROLS`].
pub type StepControls = [f64; CONTROLS];

/// Where the decision columns are: the total time, then per step the vessel's two controls
/// and, with a winch, its third. A problem without a winch keeps the two-control layout, so
/// its subproblems are what they were column for column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Layout {
    /// Columns per step: 2, or 3 with a winch.
    pub stride: usize,
}

impl Layout {
    /// The layout with or without the winch's column.
    pub fn new(winch: bool) -> Self {
        Self { stride: if winch { 3 } else { 2 } }
    }

    /// Column of control `i` of step `k`.
    pub fn control(self, k: usize, i: usize) -> usize {
        debug_assert!(i < self.stride);
        1 + self.stride * k + i
    }

    /// Number of columns the state at step `k` depends on: the time and the controls before it.
    pub fn width(self, k: usize) -> usize {
        1 + self.stride * k
    }

    /// The step and control of column `c` (not the time's).
    #[cfg(test)]
    pub fn of_column(self, c: usize) -> (usize, usize) {
        ((c - 1) / self.stride, (c - 1) % self.stride)
    }
}

/// The subproblem's unit of the total time, s: its deviations are counted in these.
pub(super) const TIME_SCALE_S: f64 = 100.0;

/// The subproblem's unit of a control (rad of turn per step, m/s of speed change, m/s of
/// winch-rate change).
pub(super) const CONTROL_SCALE: f64 = 0.05;

/// The unit of column `c` (see [`TIME_SCALE_S`], [`CONTROL_SCALE`]).
pub(super) fn column_scale(c: usize) -> f64 {
    if c == SIGMA {
        TIME_SCALE_S
    } else {
        CONTROL_SCALE
    }
}

/// Linear rows collected for Clarabel: `A x + s = b`, triplets by row.
#[derive(Clone, Default)]
pub(super) struct Rows {
    pub i: Vec<usize>,
    pub j: Vec<usize>,
    pub v: Vec<f64>,
    pub b: Vec<f64>,
    /// Rows already in their units (soft constraints): not equilibrated.
    pub unit_rows: Vec<bool>,
}

impl Rows {
    /// A row in natural units (equilibrated before the solve).
    pub fn push(&mut self, coefs: &[(usize, f64)], rhs: f64) {
        self.push_row(coefs, rhs, false);
    }

    /// A row, `in_units` if it is already scaled to its unit.
    pub(crate) fn push_row(&mut self, coefs: &[(usize, f64)], rhs: f64, in_units: bool) {
        let r = self.b.len();
        for &(j, v) in coefs.iter().filter(|c| c.1 != 0.0) {
            self.i.push(r);
            self.j.push(j);
            self.v.push(v);
        }
        self.b.push(rhs);
        self.unit_rows.push(in_units);
    }
}
