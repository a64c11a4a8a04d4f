//! The planning problem on its grid: goal, lines, bands, limits and the scenarios' worlds.

use serde::Serialize;

use crate::model::CableModel;
use crate::motion::VesselState;

use super::{Objective, ScpSettings};

/// Where the maneuver must end.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Goal {
    /// Final compass heading, degrees.
    pub heading_deg: f64,
    /// The line spacing, to starboard of the initial course, m: the constrained section's
    /// (the array's) mean cross-track position moves by this; the vessel's line differs by the
    /// change of the section's feather in a cross current ([`GoalLines`]; 0 in still water).
    pub offset_m: f64,
    /// Final speed, m/s.
    pub speed_m_s: f64,
    /// Steady at the end: every cable unknown changes over the last step by at most this
    /// fraction of its reference size.
    pub steady_tol: f64,
    /// The array on the new line at the end: every constrained node within this distance of
    /// it, m (`None`: not asked).
    pub array_on_line_m: Option<f64>,
    /// The array settled at the end: every constrained node within this distance of its depth
    /// in the steady tow at the final speed, m (`None`: not asked).
    pub steady_depth_m: Option<f64>,
}

impl Goal {
    /// The heading to end on, rad.
    pub fn heading_rad(&self) -> f64 {
        self.heading_deg.to_radians()
    }
}

/// The new lines, cross-track from the vessel's start to starboard of the initial course, m.
/// In a cross current the array trails downstream of the vessel's track (its feather), by a
/// different amount on each heading: the array's new line is `goal.offset_m` beyond its own
/// steady line at the start, and the vessel flies the line that puts it there in the steady
/// tow at the goal. In still water both are `goal.offset_m`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GoalLines {
    /// The vessel's final line: `offset_m + feather[0] - feather[1]`.
    pub vessel_offset_m: f64,
    /// The constrained section's new line: `offset_m + feather[0]`.
    pub array_offset_m: f64,
    /// The constrained nodes' mean cross-track position relative to the vessel in the steady
    /// tow at the start and at the goal's heading and speed, on the planning grid.
    pub feather_m: [f64; 2],
}

impl GoalLines {
    /// The lines for a goal offset and the feathers at the start and at the goal.
    pub fn new(offset_m: f64, feather_m: [f64; 2]) -> Self {
        Self {
            vessel_offset_m: offset_m + feather_m[0] - feather_m[1],
            array_offset_m: offset_m + feather_m[0],
            feather_m,
        }
    }
}

/// The tow vessel's limits, as the planner holds them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VesselLimits {
    /// `[min, max]` speed, m/s.
    pub speed_m_s: [f64; 2],
    /// Largest turn rate, deg/s.
    pub turn_rate_deg_s: f64,
    /// Largest acceleration, m/s^2.
    pub accel_m_s2: f64,
    /// Largest rate of change of the turn rate, deg/s^2.
    pub turn_accel_deg_s2: f64,
}

impl VesselLimits {
    /// Largest turn rate, rad/s.
    pub fn turn_rate_rad_s(&self) -> f64 {
        self.turn_rate_deg_s.to_radians()
    }

    /// Largest rate of change of the turn rate, rad/s^2.
    pub fn turn_accel_rad_s2(&self) -> f64 {
        self.turn_accel_deg_s2.to_radians()
    }
}

/// The winch as the planner commands it: the drum's limits and the rate's. The scope starts
/// at the first section's length, the drum at rest, and ends at rest.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanWinch {
    /// `[least, greatest]` length of the first section out, m.
    pub scope_m: [f64; 2],
    /// Largest rate, paying out or hauling in, m/s.
    pub rate_m_s: f64,
    /// Largest change of the rate, m/s^2.
    pub accel_m_s2: f64,
    /// The scope to end at, m (`None`: anywhere within the drum's limits).
    pub goal_scope_m: Option<f64>,
}

/// A depth band, m, positive down: the constrained nodes stay between `shallow` and `deep`.
/// Written as `[shallow, deep]`, as problem files give it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthBand {
    /// The shallow edge, m.
    pub shallow: f64,
    /// The deep edge, m.
    pub deep: f64,
}

impl Serialize for DepthBand {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        [self.shallow, self.deep].serialize(s)
    }
}

/// The deepest and shallowest depth of the constrained nodes at one time, m. Written as
/// `[deepest, shallowest]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthRange {
    /// The deepest node's depth, m.
    pub deepest: f64,
    /// The shallowest node's depth, m.
    pub shallowest: f64,
}

impl Serialize for DepthRange {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        [self.deepest, self.shallowest].serialize(s)
    }
}

/// Depth and tension bands.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bands {
    /// The depth band of the constrained nodes, m.
    pub depth_m: DepthBand,
    /// First and last node (inclusive) under the depth band, on the planning grid.
    pub depth_nodes: [usize; 2],
    /// Largest tension at the tow point, N.
    pub max_tow_tension_n: f64,
    /// Least tension on the constrained nodes, N (`-inf`: no floor, written as null).
    pub min_tension_n: f64,
}

/// A planning problem on its grid.
#[derive(Clone, Debug)]
pub struct PlanProblem {
    /// The cable model (reduced: tension and drag, optional added mass and extension).
    pub model: CableModel,
    /// Planning grid segments.
    pub segments: usize,
    /// Planning time steps `K`.
    pub steps: usize,
    /// `[min, max]` total time, s (equal for a fixed horizon).
    pub time_s: [f64; 2],
    /// Initial vessel state.
    pub start: VesselState,
    /// The goal.
    pub goal: Goal,
    /// Vessel limits.
    pub limits: VesselLimits,
    /// The winch, when the plan commands it (`None`: the scope stays at the first section's
    /// length).
    pub winch: Option<PlanWinch>,
    /// Bands.
    pub bands: Bands,
    /// What to minimise.
    pub objective: Objective,
    /// Weight of the turn-acceleration regularisation, s (see [`super::TURN_ACCEL_WEIGHT`]).
    pub turn_accel_weight: f64,
    /// Share of the least time a min-time plan may give up to be smoothed (see
    /// [`super::SMOOTHING_BUDGET`]; 0 skips the smoothing).
    pub smoothing_budget: f64,
    /// Weight of the speed's total variation in the smoothing phase, s per m/s (0: the speed
    /// is not smoothed). Every reversal of the speed's change is an engine order.
    pub speed_variation_weight: f64,
    /// SCP settings.
    pub scp: ScpSettings,
    /// Other worlds the plan must hold its bands in (robust planning; empty: the nominal one
    /// alone). They share the controls; each has its own rollout and bands.
    pub scenarios: Vec<Scenario>,
    /// Part-way through a maneuver (a re-plan, see [`super::Remainder`]): the cable's state,
    /// and the lines and their frame kept from the maneuver's start. `None`: the plan starts
    /// from the steady tow at `start`.
    pub restart: Option<Restart>,
}

impl PlanProblem {
    /// The vessel's turn rate at the start, rad/s (0 but for a re-plan part-way through a turn).
    pub fn start_turn_rate_rad_s(&self) -> f64 {
        self.start.turn_rate_deg_s.to_radians()
    }

    /// The decision columns: two per step, three with a winch.
    pub(super) fn layout(&self) -> super::decision::Layout {
        super::decision::Layout::new(self.winch.is_some())
    }

    /// The scope at the start, m: the first section's length.
    pub fn start_scope_m(&self) -> f64 {
        self.model.sections.first().map_or(0.0, |s| s.length)
    }

    /// The frame the lines are measured in: the maneuver's start (the restart's, for a re-plan).
    pub fn line_frame(&self) -> LineFrame {
        match &self.restart {
            Some(r) => r.frame,
            None => LineFrame { x: self.start.x, y: self.start.y, heading_rad: self.start.heading_deg.to_radians() },
        }
    }
}

/// Where the lines are measured from: the maneuver's start point and its initial course
/// (cross-track positive to starboard of it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LineFrame {
    /// East, m.
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// The initial course, rad from north.
    pub heading_rad: f64,
}

impl LineFrame {
    /// The cross-track position of `(x, y)`, m, to starboard of the initial course.
    pub fn cross(&self, x: f64, y: f64) -> f64 {
        let h = self.heading_rad;
        (x - self.x) * h.cos() - (y - self.y) * h.sin()
    }
}

/// A planning problem's start part-way through a maneuver: what a re-plan starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Restart {
    /// Time since the maneuver began, s: a re-plan's times are counted from the maneuver's
    /// start, as the plan it replaces.
    pub elapsed_s: f64,
    /// The cable's unknowns on the planning grid (in every world).
    pub cable: Vec<f64>,
    /// The maneuver's steady start on the planning grid: the sizes of the unknowns (which the
    /// steady end and the Newton test are measured in) are the maneuver's, not the moment's.
    pub sizes_from: Vec<f64>,
    /// The lines the maneuver ends on, kept from its plan.
    pub lines: GoalLines,
    /// The frame they are measured in (the maneuver's start).
    pub frame: LineFrame,
    /// The winch's scope and rate at the restart, when the plan commands it.
    pub winch: Option<crate::disc::Reel>,
}

/// A world besides the nominal one that a robust plan must hold its bands in: the cable and
/// water of a corner of the declared uncertainty, on the planning grid.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Its name, for reports.
    pub name: String,
    /// Its model.
    pub model: CableModel,
}
