//! Planning problem files: the serde types beside the scene's (documented in docs/problems.md).
//! `crate::plan` builds them into a planning problem and validates them, naming the field.

use serde::{Deserialize, Serialize};

use super::uncertainty::ScenarioSpec;
use super::Scene;

/// Limits of the tow vessel.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// `[min, max]` speed, m/s.
    pub speed_m_s: [f64; 2],
    /// Largest turn rate, deg/s.
    pub turn_rate_deg_s: f64,
    /// Largest acceleration, m/s^2.
    pub accel_m_s2: f64,
    /// Largest rate of change of the turn rate, deg/s^2.
    pub turn_accel_deg_s2: f64,
    /// With a winch in the scene (`tow_point.winch`, the drum's limits alone): its largest
    /// rate, paying out or hauling in, m/s. The planner then commands the scope.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch_m_s: Option<f64>,
    /// With a winch: the largest change of its rate, m/s^2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch_accel_m_s2: Option<f64>,
}

/// A planning problem file.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProblemSpec {
    /// The JSON Schema this file follows, for schema-aware editors (ignored by towcable).
    #[serde(rename = "$schema", default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// Free-text name.
    #[serde(default)]
    pub name: Option<String>,
    /// Free-text description.
    #[serde(default)]
    pub description: Option<String>,
    /// The scene: a path relative to the problem file, or the scene inline.
    pub scene: SceneRef,
    /// The maneuver's goal.
    pub goal: GoalSpec,
    /// Bounds on the total time, s.
    pub horizon: HorizonSpec,
    /// Vessel limits.
    pub limits: Limits,
    /// Depth and tension bands.
    pub constraints: ConstraintSpec,
    /// `"min_time"` (default), or `"least_effort"` for a fixed horizon (`min_s == max_s`); or
    /// `{"kind": "min_time", "turn_accel_weight": 0.05}` to set the turn-acceleration
    /// regularisation's weight (s; 0 turns it off).
    #[serde(default)]
    pub objective: ObjectiveSpec,
    /// Where the start point is on the earth (x east and y north are then metres along the
    /// geodesics from it): helm.csv gains latitude and longitude, and plan.gpx and
    /// plan.geojson are written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<OriginSpec>,
    /// Planning grid.
    pub planning: PlanningSpec,
    /// SCP settings.
    #[serde(default)]
    pub scp: ScpSpec,
    /// Verification settings.
    #[serde(default)]
    pub verification: VerificationSpec,
    /// What is uncertain at sea, for `towcable ensemble` (docs/problems.md; default: nothing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<super::uncertainty::UncertaintySpec>,
    /// The closed-loop controller and what the vessel measures, for `towcable fly` and
    /// `towcable ensemble --closed-loop` (docs/problems.md; default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<super::control::ControlSpec>,
}

/// What a plan minimises, as a problem file names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectiveKind {
    /// `"min_time"`: the total time.
    MinTime,
    /// `"least_effort"`: the control effort over a fixed horizon.
    LeastEffort,
}

impl ObjectiveKind {
    /// From its name in a file; the error says which names there are.
    fn parse<E: serde::de::Error>(name: &str) -> Result<Self, E> {
        match name {
            "min_time" => Ok(Self::MinTime),
            "least_effort" => Ok(Self::LeastEffort),
            other => Err(E::custom(format!("`{other}` is not known (min_time, least_effort)"))),
        }
    }
}

/// The objective: a name, or a name with settings.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ObjectiveSpec {
    /// `"min_time"` or `"least_effort"`.
    pub kind: ObjectiveKind,
    /// Weight of the turn-acceleration regularisation, s (default
    /// [`crate::plan::TURN_ACCEL_WEIGHT`]).
    pub turn_accel_weight: Option<f64>,
    /// Share of the least time a min-time plan may give up to smooth its turn rate (default
    /// [`crate::plan::SMOOTHING_BUDGET`]; 0 skips the smoothing).
    pub smoothing_budget: Option<f64>,
    /// Weight of the speed's total variation in the smoothing phase, s per m/s (default 0:
    /// the speed is not smoothed; 100 takes line-turn.json's speed orders from 13 to 4).
    pub speed_variation_weight: Option<f64>,
}

impl Default for ObjectiveSpec {
    fn default() -> Self {
        Self {
            kind: ObjectiveKind::MinTime,
            turn_accel_weight: None,
            smoothing_budget: None,
            speed_variation_weight: None,
        }
    }
}

#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct ObjectiveObject {
    #[serde(default = "min_time")]
    kind: String,
    #[serde(default)]
    turn_accel_weight: Option<f64>,
    #[serde(default)]
    smoothing_budget: Option<f64>,
    #[serde(default)]
    speed_variation_weight: Option<f64>,
}

fn min_time() -> String {
    "min_time".into()
}

impl<'de> Deserialize<'de> for ObjectiveSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::String(kind) => {
                let kind = ObjectiveKind::parse(&kind)?;
                Ok(Self { kind, turn_accel_weight: None, smoothing_budget: None, speed_variation_weight: None })
            }
            v @ serde_json::Value::Object(_) => {
                let o: ObjectiveObject = serde_json::from_value(v).map_err(D::Error::custom)?;
                let kind = ObjectiveKind::parse(&o.kind)?;
                Ok(Self {
                    kind,
                    turn_accel_weight: o.turn_accel_weight,
                    smoothing_budget: o.smoothing_budget,
                    speed_variation_weight: o.speed_variation_weight,
                })
            }
            _ => Err(D::Error::custom(
                "expected \"min_time\", \"least_effort\" or an object {\"kind\", \"turn_accel_weight\", \"smoothing_budget\", \"speed_variation_weight\"}",
            )),
        }
    }
}

/// The start point on the earth.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OriginSpec {
    /// Latitude, degrees north (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees east (WGS84).
    pub lon_deg: f64,
    /// When the maneuver starts, RFC 3339 (e.g. `"2026-12-14T08:00:00Z"`; default the Unix
    /// epoch, so the times in plan.gpx are the plan's seconds from its start).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_utc: Option<String>,
}

/// A scene by path or inline.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum SceneRef {
    /// Path relative to the problem file.
    Path(String),
    /// Inline scene.
    Inline(Box<Scene>),
}

impl SceneRef {
    /// The scene's file, for a problem file in `base`; `None` for an inline scene.
    pub fn file(&self, base: &std::path::Path) -> Option<std::path::PathBuf> {
        match self {
            SceneRef::Path(rel) => Some(base.join(rel)),
            SceneRef::Inline(_) => None,
        }
    }
}

// By hand rather than untagged: an error inside an inline scene keeps its path
// (`scene.cable.sections[0].diameter_m`), where an untagged enum reports only that no variant
// matched.
impl<'de> Deserialize<'de> for SceneRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = SceneRef;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a path to a scene file, or a scene object")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SceneRef, E> {
                Ok(SceneRef::Path(v.to_string()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<SceneRef, A::Error> {
                Scene::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(|s| SceneRef::Inline(Box::new(s)))
            }
        }
        d.deserialize_any(V)
    }
}

/// The goal.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// Final compass heading, degrees.
    pub heading_deg: f64,
    /// The line spacing, to starboard of the initial course, m: the constrained section (the
    /// array) ends this far across from its own steady line at the start, and the vessel on
    /// the line that holds it there (in a cross current the array trails downstream of the
    /// vessel, by a different amount on each heading; in still water both lines are this).
    pub offset_m: f64,
    /// Final speed, m/s.
    pub speed_m_s: f64,
    /// Steady at the end: largest change of any cable unknown over the last step, as a
    /// fraction of its reference size (default 0.05).
    #[serde(default = "steady_tol")]
    pub steady_tol: f64,
    /// The array on the new line at the end: every node of the constrained section within
    /// this distance of the line, m (default: not asked).
    #[serde(default)]
    pub array_on_line_m: Option<f64>,
    /// The array settled at the end: every node of the constrained section within this
    /// distance of its steady depth at the final speed, m (default 2; `null` to drop).
    #[serde(default = "steady_depth")]
    pub steady_depth_m: Option<f64>,
    /// The speeds a closed-loop controller may hold on a line to keep the array in its band,
    /// `[low, high]` m/s, within `limits.speed_m_s` (default: `speed_m_s` alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_speed_m_s: Option<[f64; 2]>,
    /// With a winch: the scope to end at, m, within the drum's limits (default: anywhere
    /// within them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scope_m: Option<f64>,
}

fn steady_depth() -> Option<f64> {
    Some(2.0)
}

fn steady_tol() -> f64 {
    0.05
}

/// Bounds on the total time.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HorizonSpec {
    /// Least total time, s.
    pub min_s: f64,
    /// Greatest total time, s.
    pub max_s: f64,
}

/// Bands.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ConstraintSpec {
    /// `[min, max]` depth of the named section, m.
    pub depth_band_m: [f64; 2],
    /// Name of the section under the depth and least-tension bands (default: the last).
    #[serde(default)]
    pub section: Option<String>,
    /// Or a range of planning-grid nodes `[first, last]` (0 = tow point) under the bands; the
    /// check covers the same stretch of cable on its own grid.
    #[serde(default)]
    pub nodes: Option<[usize; 2]>,
    /// Largest tension at the tow point, N.
    pub max_tow_tension_n: f64,
    /// Least tension along the section, N (default: no floor; a survey may accept a brief
    /// slack stretch of cable while the array holds its band).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_tension_n: Option<f64>,
}

/// Planning grid.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanningSpec {
    /// Cable segments.
    pub segments: usize,
    /// Time steps.
    pub steps: usize,
    /// Starting guesses (1 to 4, default 1), each planned with its rounds in parallel; the
    /// fastest verified plan is kept.
    #[serde(default)]
    pub starts: Option<usize>,
    /// The model the planner linearises: a list of effects (as in a scene; with `bending` the
    /// complete model), or `"auto"`: plan with the reduced model and, if its rollout goes slack
    /// or its check misses a band by more than the margin, re-plan from that plan with the
    /// complete model. Default: the scene's effects.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effects: Option<PlanningEffects>,
    /// Robust planning: other worlds the plan must hold its bands in, each a corner of the
    /// uncertainty (a current, scaled drag, added mass or weight); they share the controls
    /// and each has its own rollout and bands in every subproblem. A list, or `"auto"`: the
    /// corners of the problem's `uncertainty` that bind, found by flying the plan in every
    /// corner. Default: none.
    #[serde(default, skip_serializing_if = "PlanningScenarios::is_empty")]
    pub scenarios: PlanningScenarios,
}

/// `planning.effects`: the planning model's effects, or `"auto"`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PlanningEffects {
    /// The reduced model first, the complete one where it cannot plan or check.
    Auto,
    /// These effects.
    List(Vec<crate::model::Effect>),
}

impl Serialize for PlanningEffects {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PlanningEffects::Auto => s.serialize_str("auto"),
            PlanningEffects::List(l) => l.serialize(s),
        }
    }
}

// By hand rather than untagged: an unknown effect in the list keeps its message and path.
impl<'de> Deserialize<'de> for PlanningEffects {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PlanningEffects;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"auto\" or a list of effects")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<PlanningEffects, E> {
                match v {
                    "auto" => Ok(PlanningEffects::Auto),
                    other => Err(E::custom(format!("`{other}`: give \"auto\" or a list of effects"))),
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<PlanningEffects, A::Error> {
                Vec::deserialize(serde::de::value::SeqAccessDeserializer::new(seq)).map(PlanningEffects::List)
            }
        }
        d.deserialize_any(V)
    }
}

impl schemars::JsonSchema for PlanningEffects {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "PlanningEffects".into()
    }

    fn json_schema(g: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let list = g.subschema_for::<Vec<crate::model::Effect>>();
        schemars::json_schema!({
            "description": "The planning model's effects, or \"auto\": the reduced model, the complete one where it cannot plan or check.",
            "oneOf": [{ "const": "auto" }, list]
        })
    }
}

/// `planning.scenarios`: the robust plan's worlds, or `"auto"`.
#[derive(Clone, Debug, PartialEq)]
pub enum PlanningScenarios {
    /// The corners of the uncertainty that bind: every corner flown, the worst kept.
    Auto,
    /// These worlds.
    List(Vec<ScenarioSpec>),
}

impl Default for PlanningScenarios {
    fn default() -> Self {
        PlanningScenarios::List(Vec::new())
    }
}

impl PlanningScenarios {
    /// No scenarios: a nominal plan.
    pub fn is_empty(&self) -> bool {
        matches!(self, PlanningScenarios::List(l) if l.is_empty())
    }

    /// The listed scenarios (none for `"auto"`, whose corners are found when planning).
    pub fn listed(&self) -> &[ScenarioSpec] {
        match self {
            PlanningScenarios::List(l) => l,
            PlanningScenarios::Auto => &[],
        }
    }
}

impl Serialize for PlanningScenarios {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PlanningScenarios::Auto => s.serialize_str("auto"),
            PlanningScenarios::List(l) => l.serialize(s),
        }
    }
}

// By hand rather than untagged: an error inside a scenario keeps its message and path.
impl<'de> Deserialize<'de> for PlanningScenarios {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PlanningScenarios;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"auto\" or a list of scenarios")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<PlanningScenarios, E> {
                match v {
                    "auto" => Ok(PlanningScenarios::Auto),
                    other => Err(E::custom(format!("`{other}`: give \"auto\" or a list of scenarios"))),
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<PlanningScenarios, A::Error> {
                Vec::deserialize(serde::de::value::SeqAccessDeserializer::new(seq)).map(PlanningScenarios::List)
            }
        }
        d.deserialize_any(V)
    }
}

impl schemars::JsonSchema for PlanningScenarios {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "PlanningScenarios".into()
    }

    fn json_schema(g: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let list = g.subschema_for::<Vec<ScenarioSpec>>();
        schemars::json_schema!({
            "description": "The robust plan's worlds, or \"auto\": the corners of the problem's uncertainty that bind.",
            "oneOf": [{ "const": "auto" }, list]
        })
    }
}

/// SCP settings (defaults in [`crate::plan::ScpSettings`]).
#[derive(Clone, Debug, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScpSpec {
    /// Iteration limit (100).
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// Tolerance on the summed constraint violation, in penalty units (1e-4).
    #[serde(default)]
    pub violation_tol: Option<f64>,
    /// Relative change of the merit below which the SCP stops (1e-3).
    #[serde(default)]
    pub step_tol: Option<f64>,
    /// Weight of the constraint violations, per penalty unit (1e4).
    #[serde(default)]
    pub penalty: Option<f64>,
    /// Initial trust-region weight (1).
    #[serde(default)]
    pub trust_weight: Option<f64>,
}

/// Verification settings.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VerificationSpec {
    /// Cable segments of the check (default: 4 times the planning grid).
    #[serde(default)]
    pub segments: Option<usize>,
    /// Time step of the check, s (default: a quarter of the planning step).
    #[serde(default)]
    pub time_step_s: Option<f64>,
    /// Effects of the check (default: the scene's).
    #[serde(default)]
    pub effects: Option<Vec<crate::model::Effect>>,
    /// Re-planning rounds with the bands tightened by what the check measured (default 3).
    #[serde(default = "rounds")]
    pub rounds: usize,
    /// Extra margin added when tightening, m (default 1).
    #[serde(default = "margin")]
    pub margin_m: f64,
}

fn rounds() -> usize {
    3
}
fn margin() -> f64 {
    1.0
}

impl Default for VerificationSpec {
    fn default() -> Self {
        Self { segments: None, time_step_s: None, effects: None, rounds: rounds(), margin_m: margin() }
    }
}

impl schemars::JsonSchema for ObjectiveSpec {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "ObjectiveSpec".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "What the plan minimises: `min_time` (default) or `least_effort` (a fixed horizon), or an object naming it, the turn-acceleration regularisation's weight (s; 0 turns it off) and the smoothing budget (the share of the least time a min-time plan may give up to smooth its turn rate; 0 skips the smoothing) and the smoothing phase's weight of the speed's total variation (s per m/s; default 0, the speed not smoothed).",
            "oneOf": [
                { "type": "string", "enum": ["min_time", "least_effort"] },
                {
                    "type": "object",
                    "properties": {
                        "kind": { "type": "string", "enum": ["min_time", "least_effort"] },
                        "turn_accel_weight": { "type": "number", "minimum": 0 },
                        "smoothing_budget": { "type": "number", "minimum": 0, "maximum": 0.5 },
                        "speed_variation_weight": { "type": "number", "minimum": 0 }
                    },
                    "additionalProperties": false
                }
            ]
        })
    }
}

impl schemars::JsonSchema for SceneRef {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "SceneRef".into()
    }

    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let scene = generator.subschema_for::<Scene>();
        schemars::json_schema!({
            "description": "The scene: a path relative to the problem file, or the scene inline.",
            "oneOf": [ { "type": "string" }, scene ]
        })
    }
}
