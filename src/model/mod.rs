//! Continuous physics of the towed cable: one module per effect, no grid.
//!
//! The state at a point of the cable is the unit tangent `q = e3`, the velocity `u`, the
//! tension `T` and, when the current is sheared, the height `z`. With the stretch
//! `e = 1 + T/EA` (or `e = 1` without the `extension` effect) the reduced model is
//!
//! ```text
//!   (T q)' - w0 z^ + e D(u - u_c(z), q) - M(q) du/dt = 0          momentum (66)-(68)
//!   u' - d(e q)/dt = 0                                             compatibility (69)-(71)
//!   |q| = 1,  z' = e q_z
//! ```
//!
//! where `'` is `d/ds0`, `D` is the drag law and `M(q) = mu0 I + m_n (I - q q^T) + m_t q q^T` the
//! mass with added mass. A unit vector has no chart, so a vertical tangent is an ordinary state.

pub mod current;
pub mod drag;
pub mod full;
pub mod reduced;

use std::sync::Arc;

pub use current::{Current, CurrentProfile, TidalConstituent};
pub use drag::{AddedMass, AddedMassLaw, DragEval, DragLaw, HydroSection, IsotropicAddedMass, Morison};

/// An effect a scene can ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Effect {
    /// Hydrodynamic drag (always on).
    Drag,
    /// Added mass of the entrained water.
    AddedMass,
    /// Axial stretch `e = 1 + T/EA`.
    Extension,
    /// Bending moments and the shear forces they imply (58)-(59).
    Bending,
    /// Twisting moment and roll, with the extension-twist coupling (56)-(57).
    Torsion,
    /// Rotary inertia of the cross-section (the `I0` terms of (53)-(55)).
    RotaryInertia,
}

impl Effect {
    /// The name used in scene files and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Effect::Drag => "drag",
            Effect::AddedMass => "added_mass",
            Effect::Extension => "extension",
            Effect::Bending => "bending",
            Effect::Torsion => "torsion",
            Effect::RotaryInertia => "rotary_inertia",
        }
    }

    /// Every effect this build knows.
    pub const ALL: [Effect; 6] =
        [Effect::Drag, Effect::AddedMass, Effect::Extension, Effect::Bending, Effect::Torsion, Effect::RotaryInertia];

    /// The effects on top of tension and drag, in the order the studies list them.
    pub const OPTIONAL: [Effect; 5] =
        [Effect::AddedMass, Effect::Extension, Effect::Bending, Effect::Torsion, Effect::RotaryInertia];

    /// Parses a scene-file name.
    pub fn from_name(name: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == name)
    }
}

// In files an effect is its name; by hand so that a misnamed one gets a hint.
impl serde::Serialize for Effect {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Effect {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let name = String::deserialize(d)?;
        match Effect::from_name(&name) {
            Some(e) => Ok(e),
            None if name == "shear" => {
                Err(D::Error::custom("shear forces come with `bending` (they are the moments' reaction)"))
            }
            None => Err(D::Error::custom(format!(
                "unknown effect `{name}` (known: drag, added_mass, extension, bending, torsion, rotary_inertia)"
            ))),
        }
    }
}

impl schemars::JsonSchema for Effect {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Effect".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "An effect on top of tension and drag.",
            "type": "string",
            "enum": ["drag", "added_mass", "extension", "bending", "torsion", "rotary_inertia"]
        })
    }
}

/// The physical properties of one cable section, with the optional effects already bound.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionModel {
    /// Section name, for reports.
    pub name: String,
    /// Unstretched length, m.
    pub length: f64,
    /// Mass per unit unstretched length `mu0`, kg/m.
    pub mass: f64,
    /// Weight in water per unit unstretched length `w0`, N/m.
    pub weight: f64,
    /// Axial compliance `1/EA`, 1/N, when `extension` is on.
    pub compliance: Option<f64>,
    /// Added mass, when `added_mass` is on.
    pub added_mass: Option<AddedMass>,
    /// Drag inputs.
    pub hydro: HydroSection,
    /// Bending stiffness `EI`, N m^2, when `bending` is on.
    pub bending: Option<f64>,
    /// Torsion constants, when `torsion` is on.
    pub torsion: Option<TorsionModel>,
    /// Rotary inertia `I0 = mu0 r^2 / 4` per unit length, kg m, when `rotary_inertia` is on.
    pub rotary_inertia: Option<f64>,
}

/// Constants of the extension-twist laws `T = A1 (e-1) + A2 tau`, `Mt = A4 tau + A3 (e-1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorsionModel {
    /// Torsional stiffness `A4 ~ G Ip`, N m^2.
    pub a4: f64,
    /// Tension-twist coupling `A2`, N m (0 for a torque-balanced cable).
    pub a2: f64,
    /// Torque-strain coupling `A3`, N m (0 for a torque-balanced cable).
    pub a3: f64,
}

/// The twist measure `tau` in the torsion laws; in files `"geometric"` or `"report"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TwistMeasure {
    /// The geometric twist `kappa3 = phi' cos(theta) + psi'` (recommended; frame-indifferent).
    #[default]
    Geometric,
    /// The report's `psi'` alone (eqs 56-57 as printed); singular at a vertical tangent.
    Report,
}

/// The cable's end at the tow point (complete model).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum TowEnd {
    /// Free to rotate: no bending moment.
    #[default]
    Pinned,
    /// The tangent is held, pointing aft of the vessel's heading and `pitch_deg` below the horizontal.
    Clamped {
        /// Angle below the horizontal, degrees.
        pitch_deg: f64,
    },
}

/// What is at the tail of the cable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TailModel {
    /// A free end: zero tension, and the tangent continues the last segment's.
    Free,
    /// A drogue or tow body: a point with quadratic drag, weight in water and mass.
    Drogue {
        /// `Cd A`, m^2: drag force is `-k |U| U` with `k = 0.5 rho Cd A` (see
        /// [`CableModel::drogue_drag_factor`]).
        drag_area: f64,
        /// Weight in water, N.
        weight: f64,
        /// Mass including any added mass, kg.
        mass: f64,
    },
}

/// A cable system built from a scene: only the effects the scene asked for are bound.
#[derive(Clone, Debug)]
pub struct CableModel {
    /// Sections from the tow point to the tail.
    pub sections: Vec<SectionModel>,
    /// Drag law for the cable.
    pub drag: Arc<dyn DragLaw>,
    /// Current by depth and time.
    pub current: Current,
    /// Tail termination.
    pub tail: TailModel,
    /// Depth of the tow point below the surface, m.
    pub tow_depth: f64,
    /// Water density, kg/m^3.
    pub density: f64,
    /// Effects that are on, sorted.
    pub effects: Vec<Effect>,
    /// Twist measure of the torsion laws.
    pub twist_measure: TwistMeasure,
    /// The cable's end at the tow point (used with bending).
    pub tow_end: TowEnd,
}

impl CableModel {
    /// A drogue's `k = 0.5 rho Cd A`, kg/m, for its drag area `Cd A`.
    pub fn drogue_drag_factor(&self, drag_area: f64) -> f64 {
        0.5 * self.density * drag_area
    }

    /// Total unstretched length, m.
    pub fn length(&self) -> f64 {
        self.sections.iter().map(|s| s.length).sum()
    }

    /// The strain a tension of `force` N makes in the most compliant section (1e-12 when the
    /// cable is inextensible): the size of the complete model's strain unknowns.
    pub(crate) fn strain_scale(&self, force: f64) -> f64 {
        let c = self.sections.iter().filter_map(|s| s.compliance).fold(0.0f64, f64::max);
        (force.max(1.0) * c).max(1e-12)
    }

    /// Whether the depth must be carried in the state (a sheared current).
    pub(crate) fn needs_depth(&self) -> bool {
        self.current.is_sheared()
    }

    /// Whether the scene needs the complete field equations (bending and what builds on it).
    pub fn is_full(&self) -> bool {
        self.has(Effect::Bending)
    }

    /// Whether an effect is on.
    pub fn has(&self, effect: Effect) -> bool {
        self.effects.contains(&effect)
    }

    /// This model with its current's clock `dt` s on: its time 0 is this one's `dt` (a run that
    /// starts `dt` s later).
    pub fn later(&self, dt: f64) -> Self {
        Self { current: self.current.shifted(dt), ..self.clone() }
    }

    /// This model in the current of time `t` held for ever (a steady tow at `t`).
    pub fn frozen_at(&self, t: f64) -> Self {
        Self { current: self.current.frozen_at(t), ..self.clone() }
    }
}
