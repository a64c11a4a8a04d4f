//! The closed loop at sea: what the vessel measures, the filter that turns measurements into
//! the planner's model of the world, and the controller that re-plans the rest of a maneuver
//! from it and keeps the vessel on its lines.
//!
//! The controller sees nothing of the world but its measurements: [`Controller::tick`] takes
//! a slice of [`Measurement`]s and the time, and returns a [`Command`]; the sampled world, the
//! truth's cable and the actuators' errors live in [`fly`]'s loop only, which turns the truth
//! into measurements by [`Sensors`] and flies the commands through the actuators.
//!
//! What the filter estimates, and why (docs/problems.md, "Flying the plan closed loop"):
//! - the vessel's position, heading and speed over ground: its own orders dead-reckoned and
//!   corrected by GNSS and the compass (through a GNSS gap the dead reckoning goes on alone);
//!   the ratio of the speed made good to the speed ordered (the engine's error);
//! - the current at the surface, from GNSS's velocity over ground against the dual-axis log's
//!   velocity through the water: the forecast's error, added at every depth as the
//!   uncertainty draws it;
//! - the drag's scale, from the array's depth sensors and the load cell against the planner's
//!   steady tow, fitted while the vessel runs straight and steady (on a line the array's
//!   depth is the steady tow's; in a turn it is not, and the fit is held);
//! - the cable's state on the planning grid: the planner's own model flown along the
//!   estimated track ([`crate::plan::CablePredictor`]), restarted from the steady tow of the
//!   re-estimated model while the vessel is straight and steady.

mod controller;
mod estimate;
mod flown;
mod fly;
mod line_speed;
mod measure;

pub use controller::{Command, Controller, Phase, ReplanRecord, ReplanStatus};
pub use estimate::{Estimate, Estimator};
pub use fly::{fly, straight_speeds_hold, FlyOutcome, FlyWorld, Sample as FlownSample};
pub use measure::{Measurement, Reading, Sensors, Truth};

use serde::Serialize;

/// The sensors the controller listens to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Position and velocity over ground.
    Gnss,
    /// The dual-axis log: velocity through the water, along and across the heading.
    Log,
    /// The gyro compass.
    Heading,
    /// The array's depth sensors.
    Depth,
    /// The load cell at the winch.
    Tension,
}

impl SensorKind {
    /// Every sensor, in the order measurements of one instant come.
    pub const ALL: [SensorKind; 5] = [Self::Gnss, Self::Log, Self::Heading, Self::Depth, Self::Tension];

    /// Its name in a problem file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Gnss => "gnss",
            Self::Log => "log",
            Self::Heading => "heading",
            Self::Depth => "depth",
            Self::Tension => "tension",
        }
    }
}

/// A sensor's noise (one standard deviation, in its units) and its rate, Hz.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Noise {
    /// Standard deviation: m/s for the log (per axis), degrees for the compass, a fraction of
    /// the reading for the load cell.
    pub std: f64,
    /// Readings per second.
    pub rate_hz: f64,
}

/// GNSS: position and velocity over ground.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gnss {
    /// Per axis, m.
    pub position_std_m: f64,
    /// Per axis, m/s.
    pub velocity_std_m_s: f64,
    /// Readings per second.
    pub rate_hz: f64,
}

/// The array's depth sensors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DepthSensors {
    /// Arc length of each sensor from the tow point, m.
    pub positions_m: Vec<f64>,
    /// Standard deviation, m.
    pub std_m: f64,
    /// Readings per second.
    pub rate_hz: f64,
}

/// What the vessel measures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorSet {
    /// Position and velocity over ground.
    pub gnss: Gnss,
    /// Velocity through the water, per axis.
    pub log: Noise,
    /// The compass, degrees.
    pub heading: Noise,
    /// Depth along the array (none: the drag is not fitted).
    pub depth: Option<DepthSensors>,
    /// The load cell (none: not used).
    pub tension: Option<Noise>,
}

/// A sensor silent from `from_s` to `until_s` (maneuver time, s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Dropout {
    /// Which.
    pub sensor: SensorKind,
    /// From, s.
    pub from_s: f64,
    /// Until, s.
    pub until_s: f64,
}

/// The validated `control` object of a problem file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Control {
    /// Re-plan the rest of the maneuver every this many seconds of it, s.
    pub replan_interval_s: f64,
    /// The most SCP iterations a re-plan may take, its phases and its check's rounds
    /// together: its time budget, counted, not timed (so a run is the same on any machine).
    /// Out of budget it is taken if nearer the constraints than the rest of the last plan (a
    /// real-time iteration: the next re-plan carries on from it); else the last plan is flown.
    pub replan_max_iterations: usize,
    /// A re-plan keeps the array this much inside the depth band, m, and the tensions ten
    /// newtons per metre inside theirs: room for the planning grid's error against the
    /// truth's and for the estimate's.
    pub band_margin_m: f64,
    /// On the first line before the maneuver, s: the filter's first look.
    pub run_in_s: f64,
    /// On the new line after the plan's end, s.
    pub hold_after_s: f64,
    /// The truth's time step and the controller's tick, s.
    pub time_step_s: f64,
    /// The speeds the controller may hold on a line, m/s.
    pub line_speed_m_s: [f64; 2],
    /// What it measures.
    pub sensors: SensorSet,
    /// Sensors that drop out, and when.
    pub dropouts: Vec<Dropout>,
}

impl Control {
    /// Whether `sensor` is silent at maneuver time `t`.
    pub fn silent(&self, sensor: SensorKind, t: f64) -> bool {
        self.dropouts.iter().any(|d| d.sensor == sensor && t >= d.from_s && t < d.until_s)
    }
}
