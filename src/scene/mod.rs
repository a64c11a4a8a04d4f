//! Scene files: serde types, validation with JSON paths, and the build into a model.
//!
//! A scene is read once and built once: [`Scene::build`] binds only the effects it asks for into a
//! [`CableModel`], resolves the maneuver into a [`TowMotion`], and checks every value, so that bad
//! input fails here with the field and the reason, never later in the solver.

mod build;
mod cable;
mod checks;
pub mod control;
pub mod current;
mod grid;
mod motion;
pub mod navlog;
mod origin;
pub mod problem;
mod problem_build;
mod strict;
pub mod survey;
mod types;
pub mod uncertainty;
mod winch;

use std::path::Path;
use std::sync::Arc;

use checks::{invalid, non_negative, positive};

pub use problem::{PlanningEffects, PlanningScenarios, ProblemSpec, SceneRef};
pub use problem_build::{
    MAX_CHECK_SEGMENTS, MAX_HORIZON_S, MAX_PLANNING_SEGMENTS, MAX_PLANNING_STEPS, MAX_ROUNDS, MAX_SCP_ITERATIONS,
};
pub use types::{
    AdaptiveSpec, CableSpec, ClampedSpec, CurrentPoint, DiscretisationSpec, DrogueSpec, EndSpec, HoldSpec, KnotSpec,
    LegSpec, SampleSpec, Scene, SectionSpec, SolverSpec, SpeedSpec, StartSpec, TailSpec, TowPointSpec, TurnDirection,
    TurnSpec, WaterSpec,
};
pub use winch::{PaySpec, ScopeSampleSpec, WinchLegSpec, WinchSpec};

use crate::model::{CableModel, Effect, Morison};
use crate::motion::TowMotion;
use crate::settings::SimSettings;

/// Why a scene could not be read or built. Every variant names where the problem is.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid JSON.
    #[error("scene is not valid JSON at line {line}, column {column}: {message}")]
    Syntax {
        /// Line, from 1.
        line: usize,
        /// Column, from 1.
        column: usize,
        /// Parser message.
        message: String,
    },
    /// Valid JSON, but a field is unknown, missing, or of the wrong type.
    #[error("field `{path}`: {message}")]
    Schema {
        /// JSON path of the field.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A value is out of range or inconsistent.
    #[error("field `{path}`: {reason}")]
    Invalid {
        /// JSON path of the field.
        path: String,
        /// Why the value is rejected.
        reason: String,
    },
}

impl SceneError {
    /// The JSON path the error refers to (empty for I/O and syntax errors).
    pub fn path(&self) -> &str {
        match self {
            SceneError::Schema { path, .. } | SceneError::Invalid { path, .. } => path,
            _ => "",
        }
    }
}

/// Everything a run needs, built from a scene.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The cable model with its bound effects.
    pub model: CableModel,
    /// The tow-point motion.
    pub motion: Arc<dyn TowMotion>,
    /// Time stepping and solver settings.
    pub settings: SimSettings,
    /// Requested number of segments.
    pub segments: usize,
    /// What building skipped or doubted (a navigation log's bad lines), for the user to see.
    pub warnings: Vec<String>,
    /// Where x east and y north are measured from, when the scene says (a navigation log's
    /// origin): the array's track is then written in latitude and longitude too.
    pub origin: Option<crate::plan::export::Origin>,
}

impl Scene {
    /// Parses a scene from JSON text.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        parse_document(text)
    }

    /// Reads a scene file (at most [`MAX_FILE_BYTES`]); a navigation log's file is then
    /// relative to the scene file's directory.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let mut scene = Scene::from_json(&read_capped(path.as_ref())?)?;
        if let (Some(log), Some(dir)) = (scene.tow_point.log.as_mut(), path.as_ref().parent()) {
            if Path::new(&log.file).is_relative() {
                log.file = dir.join(&log.file).display().to_string();
            }
        }
        Ok(scene)
    }

    /// Validates every value and builds the model, motion and settings.
    pub fn build(&self) -> Result<Setup, SceneError> {
        self.build_with(&Overrides::default())
    }

    /// [`Scene::build`] with the grid or the effects taken from elsewhere (a plan's planning
    /// or check model, a study's row), the scene itself left as it is. An error about them
    /// names the scene's field they stand for (`discretisation.segments`, `effects[k]`).
    pub fn build_with(&self, o: &Overrides) -> Result<Setup, SceneError> {
        let water = &self.water;
        positive("water.density_kg_m3", water.density_kg_m3)?;
        positive("water.gravity_m_s2", water.gravity_m_s2)?;
        let listed = o.effects.as_deref().unwrap_or(&self.effects);
        let effects = effect_set(listed)?;
        let bending_on = effects.contains(&Effect::Bending);
        let torsion_on = effects.contains(&Effect::Torsion);
        let rotary_on = effects.contains(&Effect::RotaryInertia);
        if (torsion_on || rotary_on) && !bending_on {
            let k = listed.iter().position(|e| matches!(e, Effect::Torsion | Effect::RotaryInertia)).unwrap_or(0);
            return Err(invalid(
                format!("effects[{k}]"),
                "torsion and rotary_inertia need `bending` (they act on the cable's frame)",
            ));
        }
        if self.twist_measure.is_some() && !torsion_on {
            return Err(invalid(
                "twist_measure",
                "applies only with the `torsion` effect (without it there is no twist)",
            ));
        }
        let twist_measure = self.twist_measure.unwrap_or_default();
        let sections = self.sections(&effects)?;
        let tail = self.tail()?;
        let current = self.current(self.start_utc(o.start_utc)?)?;
        let tp = &self.tow_point;
        non_negative("tow_point.depth_m", tp.depth_m)?;
        let (motion, warnings) = match &o.maneuver {
            Some(m) => (m.motion.clone(), Vec::new()),
            None => self.build_motion()?,
        };
        let motion: Arc<dyn crate::motion::TowMotion> = match self.winch_path()? {
            Some(winch) if o.maneuver.is_none() => Arc::new(crate::winch::Winched { motion, winch }),
            _ => motion,
        };
        let tow_end = self.tow_end(bending_on)?;
        let total: f64 = sections.iter().map(|s| s.length).sum();
        let (segments, settings) = self.run_settings(total, sections.len(), bending_on, o)?;
        let model = CableModel {
            sections,
            drag: Arc::new(Morison),
            current,
            tail,
            tow_depth: tp.depth_m,
            density: water.density_kg_m3,
            effects,
            twist_measure,
            tow_end,
        };
        let origin =
            self.tow_point.log.as_ref().map(|l| crate::plan::export::Origin::at(l.origin.lat_deg, l.origin.lon_deg));
        Ok(Setup { model, motion, settings, segments, warnings, origin })
    }

    /// The effects the scene asks for, sorted, drag always included.
    pub fn effects(&self) -> Result<Vec<Effect>, SceneError> {
        effect_set(&self.effects)
    }
}

/// What a run built from a scene takes from elsewhere: each given one replaces the scene's.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Segments of the grid (in place of `discretisation.segments`, `nodes` or
    /// `segment_length_m`).
    pub segments: Option<usize>,
    /// The effects (in place of `effects`).
    pub effects: Option<Vec<Effect>>,
    /// The time step, s (in place of `discretisation.time_step_s`).
    pub time_step_s: Option<f64>,
    /// Fixed or adaptive steps (in place of `discretisation.adaptive`).
    pub stepping: Stepping,
    /// The tow point's motion and the run's length (in place of `tow_point` and
    /// `discretisation.duration_s`; shapes then every twentieth of it, as by default).
    pub maneuver: Option<Maneuver>,
    /// When the run starts, UTC (in place of `start_utc`): the current's clock.
    pub start_utc: Option<time::OffsetDateTime>,
}

/// How a run built with [`Overrides`] steps in time.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Stepping {
    /// As the scene says.
    #[default]
    AsScene,
    /// Fixed steps.
    Fixed,
    /// Adaptive steps under these tolerances.
    Adaptive(AdaptiveSpec),
}

/// A tow-point motion and how long to fly it.
#[derive(Clone, Debug)]
pub struct Maneuver {
    /// The motion.
    pub motion: Arc<dyn TowMotion>,
    /// The run's duration, s.
    pub duration_s: f64,
}

/// The effects `listed` (a scene's `effects`), sorted, drag always included.
fn effect_set(listed: &[Effect]) -> Result<Vec<Effect>, SceneError> {
    let mut out = vec![Effect::Drag];
    for (k, e) in listed.iter().enumerate() {
        if let Some(first) = listed[..k].iter().position(|n| n == e) {
            return Err(invalid(
                format!("effects[{k}]"),
                format!("`{}` is listed twice (also effects[{first}])", e.name()),
            ));
        }
        if !out.contains(e) {
            out.push(*e);
        }
    }
    out.sort();
    Ok(out)
}

fn strip_position(msg: &str) -> String {
    match msg.find(" at line ") {
        Some(k) => msg[..k].to_string(),
        None => msg.to_string(),
    }
}

/// The JSON Schema (draft 2020-12) of scene files, generated from these types (so it cannot
/// drift); shipped as docs/schema/scene.schema.json.
pub fn scene_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(Scene)).unwrap_or_default()
}

/// The JSON Schema (draft 2020-12) of planning problem files; shipped as
/// docs/schema/problem.schema.json.
pub fn problem_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(problem::ProblemSpec)).unwrap_or_default()
}

/// The JSON Schema (draft 2020-12) of survey files; shipped as docs/schema/survey.schema.json.
pub fn survey_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(survey::SurveySpec)).unwrap_or_default()
}

/// Most steps a run may take.
pub const MAX_STEPS: f64 = 1e7;
/// Most shapes a run may write.
pub const MAX_SHAPES: f64 = 1e5;
/// Most numbers a run may write (shapes and time series together; about 2 GB of CSV).
pub const MAX_OUTPUT_VALUES: f64 = 1e8;
/// Largest scene or problem file read, bytes.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// Reads a file of at most [`MAX_FILE_BYTES`] (a device or a runaway file is refused, not read
/// until memory runs out).
pub(crate) fn read_capped(p: &Path) -> Result<String, SceneError> {
    use std::io::Read;
    let io = |source| SceneError::Io { path: p.display().to_string(), source };
    let mut text = String::new();
    std::fs::File::open(p).map_err(io)?.take(MAX_FILE_BYTES + 1).read_to_string(&mut text).map_err(io)?;
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(SceneError::Io {
            path: p.display().to_string(),
            source: std::io::Error::other(format!(
                "larger than {} MiB: not a scene or problem file",
                MAX_FILE_BYTES >> 20
            )),
        });
    }
    Ok(text)
}

/// Parses one JSON document into `T` with the path of any error: a leading byte-order mark is
/// skipped, anything after the document is refused, and a struct accepts only an object (not
/// the positional array serde would take).
pub(crate) fn parse_document<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SceneError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let de = &mut serde_json::Deserializer::from_str(text);
    // serde_json reports some shape errors in valid JSON as syntax errors (an enum given null,
    // a number, an array or an object of two keys: "expected value"; an array longer than its
    // tuple: "trailing characters"). Valid JSON is never a syntax error here: those are named by
    // their path and said in words.
    let valid_json = || serde_json::from_str::<serde::de::IgnoredAny>(text).is_ok();
    let classify = |path: String, inner: serde_json::Error| match inner.classify() {
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof if !valid_json() => {
            SceneError::Syntax { line: inner.line(), column: inner.column(), message: inner.to_string() }
        }
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof => {
            let raw = strip_position(&inner.to_string());
            let message = match raw.as_str() {
                "expected value" => "not of the expected form: a choice is written as its name (\"free\") or as an object with exactly one key, the choice's name ({\"drogue\": {...}}); see docs/scenes.md".to_string(),
                "trailing characters" => "more elements than this field takes".to_string(),
                _ => raw,
            };
            SceneError::Schema { path, message }
        }
        _ => SceneError::Schema { path, message: strip_position(&inner.to_string()) },
    };
    let value: T = serde_path_to_error::deserialize(strict::Strict(&mut *de)).map_err(|e| {
        let path = match e.path().to_string() {
            p if p == "." => "(the document)".to_string(),
            p => p,
        };
        classify(path, e.into_inner())
    })?;
    de.end().map_err(|e| classify(String::new(), e))?;
    Ok(value)
}
