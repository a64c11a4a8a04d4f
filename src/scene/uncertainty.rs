//! The declared uncertainty of a problem (`uncertainty` in problem files) and its validation
//! into the core's [`Uncertainty`]; a sampled world applied to a scene; robust planning's
//! scenarios and the corners of the uncertainty as scenarios.

use serde::{Deserialize, Serialize};

use super::SceneError;
pub use crate::uncertainty::{Sample, Spread, Uncertainty};

/// One uncertain quantity: `{"range": [low, high]}` (uniform) or `{"mean": m, "std": s}`
/// (normal, truncated at three standard deviations).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpreadSpec {
    /// Uniform between these.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[f64; 2]>,
    /// Normal: its mean.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
    /// Normal: its standard deviation (truncated at 3 of them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<f64>,
}

/// What is uncertain, each optional (left out: exact). Documented in docs/problems.md.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// A uniform current's speed, m/s (at every depth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_speed_m_s: Option<SpreadSpec>,
    /// The direction the current flows toward, compass degrees (default 0 with a speed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_direction_deg: Option<SpreadSpec>,
    /// Scale of the scene's own current profile (instead of a uniform current).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_scale: Option<SpreadSpec>,
    /// Speed-through-water error `e`: the vessel flies the planned track at `1 + e` times the
    /// planned speed (and turn rate), so in `1 / (1 + e)` of the time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_error: Option<SpreadSpec>,
    /// Cross-track error, m: the whole track offset to starboard of the start heading.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cross_track_m: Option<SpreadSpec>,
    /// Heading error, degrees: the whole track rotated about its start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_error_deg: Option<SpreadSpec>,
    /// Scale of every drag coefficient (`cn`, `ct`) and the drogue's drag area.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_scale: Option<SpreadSpec>,
    /// Scale of every added-mass coefficient `ca`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub added_mass_scale: Option<SpreadSpec>,
    /// Scale of every section's weight in water (and the drogue's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_scale: Option<SpreadSpec>,
    /// A forecast's error: a uniform current of this speed, m/s, added at every depth to the
    /// scene's current (the forecast) after any scaling or replacing above.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_error_m_s: Option<SpreadSpec>,
    /// The direction the forecast's error flows toward, compass degrees (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_error_direction_deg: Option<SpreadSpec>,
}

impl SpreadSpec {
    fn validate(&self, path: &str, exact: f64, range_ok: impl Fn(f64) -> bool) -> Result<Spread, SceneError> {
        let bad = |reason: String| Err(SceneError::Invalid { path: path.into(), reason });
        let spread = match (self.range, self.mean, self.std) {
            (Some([a, b]), None, None) => {
                if !(a.is_finite() && b.is_finite() && a <= b) {
                    return bad(format!("range must be two finite numbers, low <= high (got [{a}, {b}])"));
                }
                Spread::Uniform(a, b)
            }
            (None, Some(m), Some(s)) => {
                if !(m.is_finite() && s.is_finite() && s >= 0.0) {
                    return bad(format!("mean must be finite and std finite, zero or more (got {m}, {s})"));
                }
                Spread::Normal(m, s)
            }
            (None, None, None) => Spread::Exact(exact),
            _ => return bad("give either `range` or both `mean` and `std`".into()),
        };
        let (lo, hi) = spread.bounds();
        if !(range_ok(lo) && range_ok(hi)) {
            return bad(format!("reaches {lo}..{hi}, outside what this quantity allows"));
        }
        Ok(spread)
    }
}

impl UncertaintySpec {
    /// Checks every field, named from `prefix` (e.g. `uncertainty`).
    pub fn validate(&self, prefix: &str) -> Result<Uncertainty, SceneError> {
        let f = |name: &str, s: &Option<SpreadSpec>, exact: f64, ok: &dyn Fn(f64) -> bool| {
            s.clone().unwrap_or_default().validate(&format!("{prefix}.{name}"), exact, ok)
        };
        let positive = |v: f64| v > 0.0 && v < 100.0;
        Ok(Uncertainty {
            current_speed_m_s: f("current_speed_m_s", &self.current_speed_m_s, 0.0, &|v| (0.0..=20.0).contains(&v))?,
            current_direction_deg: f("current_direction_deg", &self.current_direction_deg, 0.0, &|v| v.abs() <= 720.0)?,
            current_scale: f("current_scale", &self.current_scale, 1.0, &|v| (0.0..100.0).contains(&v))?,
            speed_error: f("speed_error", &self.speed_error, 0.0, &|v| v > -0.9 && v < 10.0)?,
            cross_track_m: f("cross_track_m", &self.cross_track_m, 0.0, &|v| v.abs() <= 1e5)?,
            heading_error_deg: f("heading_error_deg", &self.heading_error_deg, 0.0, &|v| v.abs() <= 180.0)?,
            drag_scale: f("drag_scale", &self.drag_scale, 1.0, &positive)?,
            added_mass_scale: f("added_mass_scale", &self.added_mass_scale, 1.0, &|v| (0.0..100.0).contains(&v))?,
            weight_scale: f("weight_scale", &self.weight_scale, 1.0, &|v| (0.0..100.0).contains(&v))?,
            current_error_m_s: f("current_error_m_s", &self.current_error_m_s, 0.0, &|v| (0.0..=20.0).contains(&v))?,
            current_error_direction_deg: f(
                "current_error_direction_deg",
                &self.current_error_direction_deg,
                0.0,
                &|v| v.abs() <= 720.0,
            )?,
        })
    }
}

/// One robust-planning scenario: the nominal scene with these changes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Its name, for reports (default: `scenario N`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// A uniform current of this speed, m/s, in place of the scene's (default: the scene's).
    #[serde(default)]
    pub current_speed_m_s: f64,
    /// Its direction (toward), degrees from north.
    #[serde(default)]
    pub current_direction_deg: f64,
    /// The scene's current profile scaled by this (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_scale: Option<f64>,
    /// Cn, Ct and the drogue's drag area scaled by this (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_scale: Option<f64>,
    /// Added mass scaled by this (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub added_mass_scale: Option<f64>,
    /// Weights in water scaled by this (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_scale: Option<f64>,
    /// A forecast's error: a uniform current of this speed, m/s, added to the scene's.
    #[serde(default)]
    pub current_error_m_s: f64,
    /// Its direction (toward), degrees from north.
    #[serde(default)]
    pub current_error_direction_deg: f64,
}

impl ScenarioSpec {
    /// The world it describes, as a sample of the uncertainty (the vessel flies exactly).
    pub fn sample(&self) -> Sample {
        Sample {
            current_speed_m_s: self.current_speed_m_s,
            current_direction_deg: self.current_direction_deg,
            current_scale: self.current_scale.unwrap_or(1.0),
            speed_error: 0.0,
            cross_track_m: 0.0,
            heading_error_deg: 0.0,
            drag_scale: self.drag_scale.unwrap_or(1.0),
            added_mass_scale: self.added_mass_scale.unwrap_or(1.0),
            weight_scale: self.weight_scale.unwrap_or(1.0),
            current_error_m_s: self.current_error_m_s,
            current_error_direction_deg: self.current_error_direction_deg,
        }
    }

    /// Checks every value, naming the field (`at` is the scenario's path).
    pub fn validate(&self, at: &str) -> Result<(), SceneError> {
        let bad =
            |field: &str, reason: &str| SceneError::Invalid { path: format!("{at}.{field}"), reason: reason.into() };
        if !(self.current_speed_m_s >= 0.0 && self.current_speed_m_s.is_finite()) {
            return Err(bad("current_speed_m_s", "must be a finite speed, zero or more"));
        }
        if !self.current_direction_deg.is_finite() {
            return Err(bad("current_direction_deg", "must be a finite number"));
        }
        if !(self.current_error_m_s >= 0.0 && self.current_error_m_s.is_finite()) {
            return Err(bad("current_error_m_s", "must be a finite speed, zero or more"));
        }
        if !self.current_error_direction_deg.is_finite() {
            return Err(bad("current_error_direction_deg", "must be a finite number"));
        }
        if let Some(c) = self.current_scale {
            if !(c >= 0.0 && c.is_finite()) {
                return Err(bad("current_scale", "must be finite, zero or more"));
            }
        }
        for (field, v) in [
            ("drag_scale", self.drag_scale),
            ("added_mass_scale", self.added_mass_scale),
            ("weight_scale", self.weight_scale),
        ] {
            if let Some(v) = v {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(bad(field, "must be a finite number greater than zero"));
                }
            }
        }
        Ok(())
    }
}

/// One value of one corner dimension: how it changes a scenario, and its name.
type CornerOption = (Box<dyn Fn(&mut ScenarioSpec)>, String);

/// More corners than this and `planning.scenarios: "auto"` asks the user to fix some
/// quantities or list the scenarios.
pub const MAX_CORNERS: usize = 256;

impl Uncertainty {
    /// The corners of the uncertainty a robust-planning scenario can hold, each a scenario:
    /// every combination of the corner values of the uniform current (speed, and direction),
    /// the current's scale, the forecast's error (at its largest, in every corner direction),
    /// drag, added mass and weight. A speed error through the water cannot be a scenario (it
    /// changes the time the worlds share); it stands in as an error of the forecast of
    /// `|e| speed_m_s`, added to the forecast error's largest (or, with none declared, in
    /// eight directions). Cross-track and heading errors change no band over a uniform
    /// current and give none. The nominal world is left out. `Err`: more than `MAX_CORNERS` (256) corners.
    pub fn corners(&self, speed_m_s: f64) -> Result<Vec<ScenarioSpec>, SceneError> {
        let mut out = vec![(ScenarioSpec::default(), Vec::<String>::new())];
        let mut times = |opts: Vec<CornerOption>| {
            if opts.is_empty() {
                return;
            }
            let mut next = Vec::with_capacity(out.len() * opts.len());
            for (spec, names) in &out {
                for (set, name) in &opts {
                    let mut s = spec.clone();
                    set(&mut s);
                    let mut n = names.clone();
                    if !name.is_empty() {
                        n.push(name.clone());
                    }
                    next.push((s, n));
                }
            }
            out = next;
        };
        if !(self.current_speed_m_s.is_exact() && self.current_speed_m_s.corner_values()[0] == 0.0) {
            let mut opts: Vec<CornerOption> = Vec::new();
            for v in self.current_speed_m_s.corner_values() {
                if v == 0.0 {
                    opts.push((Box::new(|_| {}), String::new()));
                    continue;
                }
                for d in self.current_direction_deg.corner_directions() {
                    opts.push((
                        Box::new(move |s| {
                            s.current_speed_m_s = v;
                            s.current_direction_deg = d;
                        }),
                        format!("current {v} m/s toward {:03.0}", crate::angle::heading_deg(d)),
                    ));
                }
            }
            times(opts);
        }
        let scale = |values: Vec<f64>, label: &'static str, set: fn(&mut ScenarioSpec, f64)| {
            values
                .into_iter()
                .map(|v| {
                    let name = if v == 1.0 { String::new() } else { format!("{label} x{v}") };
                    (Box::new(move |s: &mut ScenarioSpec| set(s, v)) as Box<dyn Fn(&mut ScenarioSpec)>, name)
                })
                .collect::<Vec<_>>()
        };
        if !self.current_scale.is_exact() {
            times(scale(self.current_scale.corner_values(), "current", |s, v| s.current_scale = Some(v)));
        }
        let stand_in = if self.speed_error.is_exact() {
            0.0
        } else {
            self.speed_error.corner_values().iter().fold(0.0f64, |m, e| m.max(e.abs())) * speed_m_s
        };
        let error = self.current_error_m_s.corner_values().iter().fold(0.0f64, |m, e| m.max(e.abs())) + stand_in;
        if error > 0.0 {
            let dirs = if self.current_error_m_s.is_exact() && self.current_error_m_s.corner_values()[0] == 0.0 {
                Spread::Uniform(0.0, 360.0).corner_directions()
            } else {
                self.current_error_direction_deg.corner_directions()
            };
            let error = (error * 1e6).round() / 1e6;
            times(
                dirs.into_iter()
                    .map(|d| {
                        (
                            Box::new(move |s: &mut ScenarioSpec| {
                                s.current_error_m_s = error;
                                s.current_error_direction_deg = d;
                            }) as Box<dyn Fn(&mut ScenarioSpec)>,
                            format!("forecast {error} m/s off toward {:03.0}", crate::angle::heading_deg(d)),
                        )
                    })
                    .collect(),
            );
        }
        for (spread, label, set) in [
            (&self.drag_scale, "drag", (|s, v| s.drag_scale = Some(v)) as fn(&mut ScenarioSpec, f64)),
            (&self.added_mass_scale, "added mass", |s, v| s.added_mass_scale = Some(v)),
            (&self.weight_scale, "weight", |s, v| s.weight_scale = Some(v)),
        ] {
            if !spread.is_exact() {
                times(scale(spread.corner_values(), label, set));
            }
        }
        let corners: Vec<ScenarioSpec> = out
            .into_iter()
            .filter(|(_, names)| !names.is_empty())
            .map(|(mut s, names)| {
                s.name = Some(names.join(", "));
                s
            })
            .collect();
        if corners.len() > MAX_CORNERS {
            return Err(SceneError::Invalid {
                path: "planning.scenarios".into(),
                reason: format!(
                    "the uncertainty has {} corners, more than {MAX_CORNERS}: fix some quantities or list planning.scenarios",
                    corners.len()
                ),
            });
        }
        Ok(corners)
    }
}
