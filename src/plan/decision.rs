//! The subproblem's decision columns (the total time, then two controls per step) and the
//! linear rows over them that Clarabel receives.

/// Column of the total time.
pub(super) const SIGMA: usize = 0;

/// Controls per step: 0, the turn rate at the step's end times the step length, rad; 1, the
/// speed change over the step, m/s (the track they fly: `plan/track.rs`). A third lever (the
/// winch's rate) is one more here and in [`StepControls`].
pub const CONTROLS: usize = 2;

/// One step's controls, in the order of [`CONTROLS`].
pub type StepControls = [f64; CONTROLS];

/// Column of control `i` of step `k`.
pub(super) fn control(k: usize, i: usize) -> usize {
    1 + CONTROLS * k + i
}

/// The subproblem's unit of the total time, s: its deviations are counted in these.
pub(super) const TIME_SCALE_S: f64 = 100.0;

/// The subproblem's unit of a control (rad of turn per step, m/s of speed change).
pub(super) const CONTROL_SCALE: f64 = 0.05;

/// The unit of column `c` (see [`TIME_SCALE_S`], [`CONTROL_SCALE`]).
pub(super) fn column_scale(c: usize) -> f64 {
    if c == SIGMA {
        TIME_SCALE_S
    } else {
        CONTROL_SCALE
    }
}

/// Number of columns the state at step `k` depends on: the time and the controls before it.
pub(super) fn width(k: usize) -> usize {
    1 + CONTROLS * k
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
