//! Studies: what accuracy costs in time ([`accuracy`]), and when the reduced model is good
//! enough ([`reduced`], and over tow speed and turn rate, [`sweep`]).
//!
//! Every study is a set of independent simulations of one scene with its grid, time step or
//! effects changed, run in parallel (rayon), then compared: tail depth and tow tension over
//! time, and the cable's shape. A run is built from the scene exactly as `towcable simulate`
//! builds it, so a study row is the run a user would get with those settings.

pub mod accuracy;
pub mod plan;
pub mod reduced;
pub mod sweep;

use serde::Serialize;

use crate::model::Effect;

use crate::plan::PlanError;
use crate::scene::{Overrides, Scene, SceneError, Setup};
use crate::sim::{self, Observer, SimResult, StateView, StepRecord};

/// Why a study could not run: its input, or the plan it studies.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A scene, problem or tolerance that does not validate.
    #[error(transparent)]
    Spec(#[from] SceneError),
    /// The plan under study could not be made.
    #[error(transparent)]
    Plan(#[from] PlanError),
}

/// A named set of effects on top of tension and drag.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EffectSet {
    /// Label in tables and plots.
    pub name: String,
    /// The effects on top of tension and drag.
    pub effects: Vec<Effect>,
}

/// Names joined by `+` (`bending+torsion`).
pub fn joined(effects: &[Effect]) -> String {
    effects.iter().map(|e| e.name()).collect::<Vec<_>>().join("+")
}

impl EffectSet {
    /// Parses `reduced`, `all`, or effects joined by `+` (`bending+torsion`, `+extension`).
    pub fn parse(text: &str) -> Result<Self, SceneError> {
        let text = text.trim();
        let names: Vec<&str> = match text {
            "reduced" => Vec::new(),
            "all" => Effect::OPTIONAL.iter().map(|e| e.name()).collect(),
            _ => text.trim_start_matches('+').split('+').map(str::trim).collect(),
        };
        let mut effects = Vec::with_capacity(names.len());
        for name in names {
            match Effect::from_name(name).filter(|e| Effect::OPTIONAL.contains(e)) {
                Some(e) => effects.push(e),
                None => {
                    let known: Vec<&str> = Effect::OPTIONAL.iter().map(|e| e.name()).collect();
                    return Err(SceneError::Invalid {
                        path: "effect_sets".into(),
                        reason: format!(
                            "unknown effect `{name}` in `{text}` (known: reduced, all, {})",
                            known.join(", ")
                        ),
                    });
                }
            }
        }
        Ok(Self { name: text.into(), effects })
    }

    /// Tension and drag only.
    pub fn reduced() -> Self {
        Self { name: "reduced".into(), effects: Vec::new() }
    }

    /// Every effect.
    pub fn all() -> Self {
        Self { name: "all".into(), effects: Effect::OPTIONAL.to_vec() }
    }

    /// The reduced model with one effect added (with `bending` for the effects that act on
    /// the cable's frame).
    pub fn with_one(effect: Effect) -> Self {
        let effects = match effect {
            Effect::Torsion | Effect::RotaryInertia => vec![Effect::Bending, effect],
            _ => vec![effect],
        };
        Self { name: format!("+{}", joined(&effects)), effects }
    }

    /// reduced; the reduced model plus each effect; all.
    pub fn defaults() -> Vec<Self> {
        let mut sets = vec![Self::reduced()];
        sets.extend(Effect::OPTIONAL.iter().map(|&e| Self::with_one(e)));
        sets.push(Self::all());
        sets
    }
}

/// The scene built with `effects` (a study's row) in place of its own, the rest as `o` says.
pub fn build(scene: &Scene, effects: &[Effect], o: Overrides) -> Result<Setup, SceneError> {
    scene.build_with(&Overrides { effects: Some(effects.to_vec()), ..o })
}

/// Node by node, step by step: depth and tension of every node, and its position.
#[derive(Clone, Debug, Default)]
pub struct NodeHistory {
    /// Times, s.
    pub t: Vec<f64>,
    /// Depth of every node (positive down), m, per step.
    pub depth: Vec<Vec<f64>>,
    /// Tension at every node, N, per step.
    pub tension: Vec<Vec<f64>>,
    /// Position of every node, m, per step.
    pub position: Vec<Vec<[f64; 3]>>,
}

impl Observer for NodeHistory {
    fn on_step(&mut self, record: &StepRecord, state: &StateView<'_>) {
        self.t.push(record.t);
        self.depth.push(state.positions.iter().map(|p| -p.z).collect());
        self.tension.push((0..state.positions.len()).map(|j| state.disc.tension(state.y, j)).collect());
        self.position.push(state.positions.iter().map(|p| [p.x, p.y, p.z]).collect());
    }
}

/// Runs a built scene, optionally recording every node.
pub fn run(setup: &Setup, history: Option<&mut NodeHistory>) -> SimResult {
    let mut observers: Vec<&mut dyn Observer> = Vec::new();
    if let Some(h) = history {
        observers.push(h);
    }
    sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut observers)
}

/// Linear interpolation of `(t, v)` at `at` (clamped to the ends).
pub(crate) fn interpolate(t: &[f64], v: &[f64], at: f64) -> f64 {
    match t.len() {
        0 => f64::NAN,
        1 => v[0],
        n => {
            let k = t.partition_point(|&x| x <= at).clamp(1, n - 1);
            let (t0, t1) = (t[k - 1], t[k]);
            let w = if t1 > t0 { ((at - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 0.0 };
            v[k - 1] + w * (v[k] - v[k - 1])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effect_sets_parse_and_name_bad_effects() {
        let (bending, torsion) = (Effect::Bending, Effect::Torsion);
        assert_eq!(EffectSet::parse("reduced").unwrap().effects, Vec::<Effect>::new());
        assert_eq!(EffectSet::parse("all").unwrap(), EffectSet::all());
        assert_eq!(EffectSet::parse("bending+torsion").unwrap().effects, vec![bending, torsion]);
        let e = EffectSet::parse("bending+twist").unwrap_err().to_string();
        assert!(e.contains("twist"), "{e}");
        // Drag is always on: not an effect a set adds.
        assert!(EffectSet::parse("drag").is_err());
        assert_eq!(EffectSet::with_one(torsion).effects, vec![bending, torsion]);
        assert_eq!(EffectSet::parse("+bending+torsion").unwrap().effects, vec![bending, torsion]);
        assert_eq!(EffectSet::defaults().len(), 7);
    }

    #[test]
    fn interpolation() {
        let t = [0.0, 1.0, 2.0];
        let v = [0.0, 10.0, 0.0];
        assert_eq!(interpolate(&t, &v, 0.5), 5.0);
        assert_eq!(interpolate(&t, &v, 1.5), 5.0);
        assert_eq!(interpolate(&t, &v, 3.0), 0.0);
    }
}
