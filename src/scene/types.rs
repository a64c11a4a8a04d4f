//! Serde types of a scene file. Units are SI and in the field names. See docs/scenes.md.

use serde::{Deserialize, Serialize};

/// A scene: the cable, its tail, the water, the tow point's motion, the grid and the effects.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The JSON Schema this file follows, for schema-aware editors (ignored by towcable).
    #[serde(rename = "$schema", default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// Free-text name.
    #[serde(default)]
    pub name: Option<String>,
    /// Free-text description.
    #[serde(default)]
    pub description: Option<String>,
    /// The cable, tow point to tail.
    pub cable: CableSpec,
    /// What is at the tail.
    pub tail: TailSpec,
    /// Sea water and current.
    #[serde(default)]
    pub water: WaterSpec,
    /// Tow-point depth and motion.
    pub tow_point: TowPointSpec,
    /// Grid and time stepping.
    pub discretisation: DiscretisationSpec,
    /// Effects to include besides drag: `added_mass`, `extension`.
    #[serde(default)]
    pub effects: Vec<crate::model::Effect>,
    /// Newton solver settings.
    #[serde(default)]
    pub solver: SolverSpec,
    /// Twist measure of the torsion laws: `"geometric"` (default) or `"report"` (psi' alone).
    #[serde(default)]
    pub twist_measure: Option<crate::model::TwistMeasure>,
    /// When the run starts (its time 0), RFC 3339, e.g. `"2026-06-01T06:00:00Z"`: needed by a
    /// tide and by a current table with times in UTC (a problem's `origin.time_utc` replaces it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_utc: Option<String>,
}

/// The cable as ordered sections.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CableSpec {
    /// Sections from the tow point to the tail.
    pub sections: Vec<SectionSpec>,
}

/// One uniform cable section.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SectionSpec {
    /// Name ("tow cable", "array").
    #[serde(default)]
    pub name: Option<String>,
    /// Unstretched length, m.
    pub length_m: f64,
    /// Hydrodynamic diameter, m.
    pub diameter_m: f64,
    /// Mass per unit length in air, kg/m.
    pub mass_kg_m: f64,
    /// Weight in water per unit length (negative: buoyant), N/m.
    pub weight_in_water_n_m: f64,
    /// Axial stiffness, N.
    pub ea_n: f64,
    /// Bending stiffness, N m^2 (used by the complete model).
    #[serde(default)]
    pub ei_n_m2: f64,
    /// Torsional stiffness, N m^2 (used by the complete model).
    #[serde(default)]
    pub gj_n_m2: f64,
    /// Normal drag coefficient.
    pub cn: f64,
    /// Tangential drag coefficient.
    pub ct: f64,
    /// Normal added-mass coefficient.
    #[serde(default = "one")]
    pub ca: f64,
    /// Tension-twist coupling `A2`, N m (torsion; default 0, torque balanced).
    #[serde(default)]
    pub a2_n_m: f64,
    /// Torque-strain coupling `A3`, N m (torsion; default 0, torque balanced).
    #[serde(default)]
    pub a3_n_m: f64,
}

fn one() -> f64 {
    1.0
}

/// The tail termination: `"free"` or `{"drogue": {...}}`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TailSpec {
    /// A free end.
    Free,
    /// A drogue or tow body.
    Drogue(DrogueSpec),
}

/// A drogue at the tail.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DrogueSpec {
    /// Drag area `Cd A`, m^2.
    pub drag_area_m2: f64,
    /// Weight in water, N.
    #[serde(default)]
    pub weight_in_water_n: f64,
    /// Mass including added mass, kg.
    #[serde(default)]
    pub mass_kg: f64,
}

/// Water properties.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WaterSpec {
    /// Density, kg/m^3 (default 1025).
    #[serde(default = "sea_density")]
    pub density_kg_m3: f64,
    /// Gravity, m/s^2 (default 9.81).
    #[serde(default = "gravity")]
    pub gravity_m_s2: f64,
    /// Current profile by depth, steady (default: none).
    #[serde(default)]
    pub current: Vec<CurrentPoint>,
    /// Or: profiles at times, linear in time between rows and held beyond the first and last.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub current_table: Vec<super::current::CurrentTableRow>,
    /// A tidal stream of harmonic constituents, added at every depth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tide: Option<super::current::TideSpec>,
}

fn sea_density() -> f64 {
    1025.0
}
fn gravity() -> f64 {
    9.81
}

impl Default for WaterSpec {
    fn default() -> Self {
        Self {
            density_kg_m3: sea_density(),
            gravity_m_s2: gravity(),
            current: Vec::new(),
            current_table: Vec::new(),
            tide: None,
        }
    }
}

/// One point of the current profile.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CurrentPoint {
    /// Depth, m (positive down).
    pub depth_m: f64,
    /// Horizontal velocity `[east, north]`, m/s.
    pub velocity_m_s: [f64; 2],
}

/// Tow point: depth and motion.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TowPointSpec {
    /// Depth below the surface, m (default 0).
    #[serde(default)]
    pub depth_m: f64,
    /// Initial position, heading and speed (with legs).
    #[serde(default)]
    pub start: Option<StartSpec>,
    /// Maneuver legs, in order.
    #[serde(default)]
    pub legs: Vec<LegSpec>,
    /// Or: a time series of positions.
    #[serde(default)]
    pub series: Option<Vec<SampleSpec>>,
    /// Or: a navigation log (GPX, NMEA 0183 or CSV), its first fix at t = 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<super::navlog::LogSpec>,
    /// Or: a planned track's knots (turn rate and speed linear between them, heading and
    /// position their exact integral from each knot), as `towcable plan` writes them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knots: Option<Vec<KnotSpec>>,
    /// The cable's end at the tow point, with bending: `"pinned"` (default) or
    /// `{"clamped": {"pitch_deg": 20}}` (tangent held aft, that far below the horizontal).
    #[serde(default)]
    pub end: EndSpec,
    /// A winch that pays out and hauls in the first section (the tow cable) on its own
    /// schedule from t = 0, independent of the vessel's legs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch: Option<super::winch::WinchSpec>,
}

/// End condition at the tow point.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EndSpec {
    /// Free to rotate.
    #[default]
    Pinned,
    /// Tangent held.
    Clamped(ClampedSpec),
}

/// A clamped end.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClampedSpec {
    /// Angle of the tangent below the horizontal, pointing aft, degrees.
    pub pitch_deg: f64,
}

/// Initial vessel state.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// East, m.
    #[serde(default)]
    pub x_m: f64,
    /// North, m.
    #[serde(default)]
    pub y_m: f64,
    /// Compass heading, degrees clockwise from north.
    #[serde(default)]
    pub heading_deg: f64,
    /// Speed, m/s.
    pub speed_m_s: f64,
}

/// A maneuver leg.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LegSpec {
    /// Hold speed and heading.
    Hold(HoldSpec),
    /// Turn at a rate or radius.
    Turn(TurnSpec),
    /// Change speed.
    Speed(SpeedSpec),
}

/// Which way a turn goes.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TurnDirection {
    /// To starboard (clockwise seen from above): the heading increases.
    Starboard,
    /// To port.
    Port,
}

/// Hold for a time.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HoldSpec {
    /// Duration, s.
    pub duration_s: f64,
}

/// A turn.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TurnSpec {
    /// Turn through this angle, degrees (positive).
    #[serde(default)]
    pub by_deg: Option<f64>,
    /// Or turn to this heading, degrees.
    #[serde(default)]
    pub to_heading_deg: Option<f64>,
    /// `"starboard"` (default) or `"port"`.
    #[serde(default)]
    pub direction: Option<TurnDirection>,
    /// Turn rate, deg/s.
    #[serde(default)]
    pub rate_deg_s: Option<f64>,
    /// Or turn radius, m.
    #[serde(default)]
    pub radius_m: Option<f64>,
}

/// A speed change.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpeedSpec {
    /// Target speed, m/s.
    pub to_m_s: f64,
    /// Magnitude of the acceleration, m/s^2.
    pub accel_m_s2: f64,
}

/// One knot of a planned track.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KnotSpec {
    /// Time, s.
    pub t_s: f64,
    /// East, m.
    pub x_m: f64,
    /// North, m.
    pub y_m: f64,
    /// Compass heading, degrees.
    pub heading_deg: f64,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// Turn rate, deg/s (positive to starboard).
    pub turn_rate_deg_s: f64,
    /// The first section's length out, m, when the track commands the winch (with
    /// `winch_m_s`, on every knot; the drum's limits in `tow_point.winch`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scope_m: Option<f64>,
    /// The winch's rate, m/s (positive paying out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch_m_s: Option<f64>,
}

/// One sample of a position series.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SampleSpec {
    /// Time, s.
    pub t_s: f64,
    /// East, m.
    pub x_m: f64,
    /// North, m.
    pub y_m: f64,
    /// East velocity, m/s (with `vy_m_s`, on every sample or none: the path then follows the
    /// velocities exactly, as a cubic Hermite; without, they come from the positions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vx_m_s: Option<f64>,
    /// North velocity, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vy_m_s: Option<f64>,
}

/// Grid and time stepping.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiscretisationSpec {
    /// Number of segments (cells).
    #[serde(default)]
    pub segments: Option<usize>,
    /// Or number of nodes (segments + 1).
    #[serde(default)]
    pub nodes: Option<usize>,
    /// Or target segment length, m.
    #[serde(default)]
    pub segment_length_m: Option<f64>,
    /// Time step, s.
    pub time_step_s: f64,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Interval between saved cable shapes, s (default: duration / 20).
    #[serde(default)]
    pub output_interval_s: Option<f64>,
    /// High-frequency spectral radius of the generalized-alpha scheme, in [0, 1]: 1 is the
    /// undamped box (trapezoidal) scheme, smaller damps high frequencies more (default 0.8 for
    /// the reduced model, 0.3 for the complete one, whose slack-taut snaps ring otherwise).
    #[serde(default)]
    pub rho_infinity: Option<f64>,
    /// Adaptive time stepping: the step follows a local error estimate held within these
    /// tolerances, and `time_step_s` is the first step (default: fixed steps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<AdaptiveSpec>,
}

/// Adaptive time stepping: the step follows an estimate of the error the run carries (each
/// step's local error, summed per node and decaying over the settling time, cable length over
/// tow speed), held under these tolerances; `time_step_s` is then the first step.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// Tolerance on every node's position, m.
    pub position_tol_m: f64,
    /// Tolerance on every node's tension, N (default: none, positions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_tol_n: Option<f64>,
    /// Least step, s (default time_step_s / 8): a step this short is taken whatever its error
    /// (a step cut for Newton's sake may be shorter still).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_step_s: Option<f64>,
    /// Largest step, s (default: the output interval).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_step_s: Option<f64>,
}

impl AdaptiveSpec {
    /// Adaptive steps to `position_tol_m` of node position, every other field at its default.
    pub fn positions(position_tol_m: f64) -> Self {
        Self { position_tol_m, tension_tol_n: None, min_step_s: None, max_step_s: None }
    }
}

/// Newton solver settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Converged when every scaled Newton update is below this (default 1e-8).
    #[serde(default = "tol_default")]
    pub newton_tolerance: f64,
    /// Newton iterations before the step is cut (default 12).
    #[serde(default = "iters_default")]
    pub max_newton_iterations: usize,
    /// Halvings of a failed step before the run stops (default 6).
    #[serde(default = "cuts_default")]
    pub max_step_cuts: usize,
    /// The run stops as slack when the tension at any node falls to this, N (default 0).
    #[serde(default)]
    pub slack_tension_n: f64,
}

fn tol_default() -> f64 {
    1e-8
}
fn iters_default() -> usize {
    12
}
fn cuts_default() -> usize {
    6
}

impl Default for SolverSpec {
    fn default() -> Self {
        Self {
            newton_tolerance: tol_default(),
            max_newton_iterations: iters_default(),
            max_step_cuts: cuts_default(),
            slack_tension_n: 0.0,
        }
    }
}
