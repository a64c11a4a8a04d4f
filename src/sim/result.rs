//! What a run computes and who watches it: the time series, the shapes, the extremes, the
//! status and failure, and the observer hooks.

use nalgebra::Vector3;
use serde::Serialize;

use super::Failure;
use crate::disc::AnyDisc;

/// One row of the time series, at the end of a nominal step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// Time, s.
    pub t: f64,
    /// Tow point position (x east, y north, z up), m.
    pub tow: [f64; 3],
    /// Tail position, m.
    pub tail: [f64; 3],
    /// Tail depth (positive down), m.
    pub tail_depth: f64,
    /// Tension at the tow point, N.
    pub tow_tension: f64,
    /// Least tension over the nodes, N.
    pub min_tension: f64,
    /// Node of the least tension.
    pub min_tension_node: usize,
    /// Greatest tension over the nodes, N.
    pub max_tension: f64,
    /// Largest bending moment `|(M1, M2)|` over the cells, N m (0 without bending).
    pub max_bending_moment: f64,
    /// Largest curvature `|(kappa1, kappa2)|` over the cells, 1/m (0 without bending).
    pub max_curvature: f64,
    /// Largest twist `|kappa3|` over the cells, rad/m (0 without torsion).
    pub max_twist: f64,
    /// Newton iterations spent on this step (all sub-steps).
    pub newton_iterations: usize,
    /// Length of the step that ended here, s (0 at the start).
    pub time_step_s: f64,
    /// The tow cable's length out, m, when the scene has a winch.
    pub scope: Option<f64>,
}

/// The cable's shape at one output time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Shape {
    /// Time, s.
    pub t: f64,
    /// Unstretched arc length of each node, m.
    pub s: Vec<f64>,
    /// Node positions (x, y, z up), m.
    pub r: Vec<[f64; 3]>,
    /// Node tensions, N.
    pub tension: Vec<f64>,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Reached the end time.
    Completed,
    /// Stopped early; see the failure.
    Failed,
    /// Stopped at the end of a step because an observer asked (an interrupt).
    Interrupted,
}

impl Status {
    /// As written in summary.json.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
        }
    }
}

/// Extremes of a run's time series, kept as it runs (so they survive without the history).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Extremes {
    /// `[min, max]` tail depth, m.
    pub tail_depth_m: [f64; 2],
    /// `[min, max]` tow-point tension, N.
    pub tow_tension_n: [f64; 2],
    /// `[min, max]` tension anywhere on the cable, N.
    pub tension_n: [f64; 2],
    /// Largest bending moment anywhere, any time, N m.
    pub max_bending_moment_n_m: f64,
    /// Largest curvature, 1/m.
    pub max_curvature_1_m: f64,
    /// Largest twist, rad/m.
    pub max_twist_rad_m: f64,
}

impl Default for Extremes {
    fn default() -> Self {
        Self {
            tail_depth_m: [f64::INFINITY, f64::NEG_INFINITY],
            tow_tension_n: [f64::INFINITY, f64::NEG_INFINITY],
            tension_n: [f64::INFINITY, f64::NEG_INFINITY],
            max_bending_moment_n_m: 0.0,
            max_curvature_1_m: 0.0,
            max_twist_rad_m: 0.0,
        }
    }
}

impl Extremes {
    /// Takes one record in.
    pub fn add(&mut self, r: &StepRecord) {
        self.tail_depth_m = [self.tail_depth_m[0].min(r.tail_depth), self.tail_depth_m[1].max(r.tail_depth)];
        self.tow_tension_n = [self.tow_tension_n[0].min(r.tow_tension), self.tow_tension_n[1].max(r.tow_tension)];
        self.tension_n = [self.tension_n[0].min(r.min_tension), self.tension_n[1].max(r.max_tension)];
        self.max_bending_moment_n_m = self.max_bending_moment_n_m.max(r.max_bending_moment);
        self.max_curvature_1_m = self.max_curvature_1_m.max(r.max_curvature);
        self.max_twist_rad_m = self.max_twist_rad_m.max(r.max_twist);
    }
}

/// Everything a run computed, kept even when it fails.
#[derive(Clone, Debug, Serialize)]
pub struct SimResult {
    /// Completed or failed.
    pub status: Status,
    /// Where and why it failed.
    pub failure: Option<Failure>,
    /// Time series, one row per nominal step, from t = 0 (only the first and the last without
    /// `keep_history`).
    pub records: Vec<StepRecord>,
    /// Shapes at output times (only the first and the last without `keep_history`).
    pub shapes: Vec<Shape>,
    /// Extremes over every step.
    pub extremes: Extremes,
    /// Accepted steps (sub-steps included).
    pub steps: usize,
    /// Newton iterations in all.
    pub newton_iterations: usize,
    /// Step halvings.
    pub step_cuts: usize,
    /// Adaptive steps refused for their error estimate (and taken again shorter).
    pub rejected_steps: usize,
    /// Shortest accepted step, s.
    pub least_step_s: f64,
    /// Longest accepted step, s.
    pub largest_step_s: f64,
    /// LU factorisations of the Newton matrix.
    pub factorizations: usize,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// Nodes of the grid.
    pub nodes: usize,
    /// Last state reached (unknowns in node order).
    #[serde(skip)]
    pub final_state: Vec<f64>,
}

impl SimResult {
    /// The largest distance between the nodes of this run and of `other` (a run of the same
    /// grid) at the output times both saved, m: a run's error against a finer one.
    pub fn position_gap(&self, other: &SimResult) -> f64 {
        let mut worst = 0.0f64;
        for a in &self.shapes {
            if let Some(b) = other.shapes.iter().find(|b| (b.t - a.t).abs() < 1e-6) {
                for (p, q) in a.r.iter().zip(&b.r) {
                    worst = worst.max(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
                }
            }
        }
        worst
    }
}

/// The state at the end of a step, for observers that need more than the record.
#[derive(Clone, Copy, Debug)]
pub struct StateView<'a> {
    /// The discretisation (layout of `y`).
    pub disc: &'a AnyDisc,
    /// Unknowns in node order.
    pub y: &'a [f64],
    /// Their rates, as the time scheme carries them (zero at the steady start).
    pub ydot: &'a [f64],
    /// Node positions, m.
    pub positions: &'a [Vector3<f64>],
    /// The winch's scope and rate at this time, when the motion has a winch.
    pub reel: Option<crate::disc::Reel>,
}

impl StateView<'_> {
    /// The cable's shape at time `t` (this state's).
    pub fn shape(&self, t: f64) -> Shape {
        super::driver::shape(self.disc, self.y, t, self.reel, self.positions)
    }
}

/// Hooks into a run: the CLI's progress bar, a test's recorder.
pub trait Observer {
    /// Before the first step.
    fn on_init(&mut self, _duration: f64) {}
    /// After each nominal step, with the state reached.
    fn on_step(&mut self, _record: &StepRecord, _state: &StateView<'_>) {}
    /// At each output time (the first and the last included), with the shape.
    fn on_shape(&mut self, _shape: &Shape) {}
    /// Asked after each step: `true` stops the run there, as interrupted.
    fn should_stop(&self) -> bool {
        false
    }
    /// After the run.
    fn on_final(&mut self, _result: &SimResult) {}
}

/// How a run ended, as a check or an ensemble reports it; written `completed`, `failed` with
/// where and why, or `interrupted`.
#[derive(Clone, Debug, PartialEq)]
pub enum RunEnd {
    /// The run reached its end.
    Completed,
    /// The run stopped: where and why.
    Failed(Failure),
    /// An observer stopped the run before its end.
    Interrupted,
}

impl RunEnd {
    /// How `result` ended.
    pub fn of(result: &SimResult) -> Self {
        match &result.failure {
            None if result.status == Status::Interrupted => Self::Interrupted,
            None => Self::Completed,
            Some(f) => Self::Failed(f.clone()),
        }
    }

    /// Whether the run reached its end.
    pub fn completed(&self) -> bool {
        *self == Self::Completed
    }
}

impl std::fmt::Display for RunEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Completed => f.write_str("completed"),
            Self::Failed(failure) => write!(f, "failed {failure}"),
            Self::Interrupted => f.write_str("interrupted"),
        }
    }
}

impl Serialize for RunEnd {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// A failed run's result before its first step: nothing computed yet.
pub(super) fn empty_result(nodes: usize) -> SimResult {
    SimResult {
        status: Status::Failed,
        failure: None,
        records: Vec::new(),
        shapes: Vec::new(),
        extremes: Extremes::default(),
        steps: 0,
        newton_iterations: 0,
        step_cuts: 0,
        rejected_steps: 0,
        least_step_s: 0.0,
        largest_step_s: 0.0,
        factorizations: 0,
        wall_time_s: 0.0,
        nodes,
        final_state: Vec::new(),
    }
}
