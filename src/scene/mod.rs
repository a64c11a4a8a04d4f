//! Scene files: serde types, validation with JSON paths, and the build into a model.
//!
//! A scene is read once and built once: [`Scene::build`] binds only the effects it asks for into a
//! [`CableModel`], resolves the maneuver into a [`TowMotion`], and checks every value, so that bad
//! input fails here with the field and the reason, never later in the solver.

mod build;
pub mod problem;
mod strict;
mod types;
pub mod uncertainty;

use std::path::Path;
use std::sync::Arc;

pub use types::{
    AdaptiveSpec, CableSpec, ClampedSpec, CurrentPoint, DiscretisationSpec, DrogueSpec, EndSpec, HoldSpec, KnotSpec,
    LegSpec, SampleSpec, Scene, SectionSpec, SolverSpec, SpeedSpec, StartSpec, TailSpec, TowPointSpec, TurnDirection,
    TurnSpec, WaterSpec,
};

use crate::model::{
    AddedMassLaw, CableModel, CurrentProfile, Effect, HydroSection, Morison, SectionModel, TailModel, TorsionModel,
    TowEnd,
};
use crate::motion::{Leg, LegPath, SeriesPath, TowMotion, VesselState};
use crate::settings::{default_rho_infinity, SimSettings};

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

fn invalid(path: impl Into<String>, reason: impl Into<String>) -> SceneError {
    SceneError::Invalid { path: path.into(), reason: reason.into() }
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
}

impl Scene {
    /// Parses a scene from JSON text.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        parse_document(text)
    }

    /// Reads a scene file (at most [`MAX_FILE_BYTES`]).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        Scene::from_json(&read_capped(path.as_ref())?)
    }

    /// Validates every value and builds the model, motion and settings.
    pub fn build(&self) -> Result<Setup, SceneError> {
        let water = &self.water;
        positive("water.density_kg_m3", water.density_kg_m3)?;
        positive("water.gravity_m_s2", water.gravity_m_s2)?;
        let effects = self.effects()?;
        let added_mass_on = effects.contains(&Effect::AddedMass);
        let extension_on = effects.contains(&Effect::Extension);
        let bending_on = effects.contains(&Effect::Bending);
        let torsion_on = effects.contains(&Effect::Torsion);
        let rotary_on = effects.contains(&Effect::RotaryInertia);
        if (torsion_on || rotary_on) && !bending_on {
            let k = self.effects.iter().position(|e| matches!(e, Effect::Torsion | Effect::RotaryInertia)).unwrap_or(0);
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

        if self.cable.sections.is_empty() {
            return Err(invalid("cable.sections", "the cable needs at least one section"));
        }
        let mut sections = Vec::new();
        for (k, s) in self.cable.sections.iter().enumerate() {
            let p = |f: &str| format!("cable.sections[{k}].{f}");
            positive(&p("length_m"), s.length_m)?;
            positive(&p("diameter_m"), s.diameter_m)?;
            positive(&p("mass_kg_m"), s.mass_kg_m)?;
            finite(&p("weight_in_water_n_m"), s.weight_in_water_n_m)?;
            positive(&p("ea_n"), s.ea_n)?;
            non_negative(&p("ei_n_m2"), s.ei_n_m2)?;
            non_negative(&p("gj_n_m2"), s.gj_n_m2)?;
            non_negative(&p("cn"), s.cn)?;
            non_negative(&p("ct"), s.ct)?;
            non_negative(&p("ca"), s.ca)?;
            finite(&p("a2_n_m"), s.a2_n_m)?;
            finite(&p("a3_n_m"), s.a3_n_m)?;
            if bending_on && s.ei_n_m2 <= 0.0 {
                return Err(invalid(p("ei_n_m2"), "the `bending` effect needs a bending stiffness greater than zero"));
            }
            if torsion_on && s.gj_n_m2 <= 0.0 {
                return Err(invalid(
                    p("gj_n_m2"),
                    "the `torsion` effect needs a torsional stiffness greater than zero",
                ));
            }
            if torsion_on && extension_on && s.ea_n * s.gj_n_m2 <= s.a2_n_m * s.a3_n_m {
                return Err(invalid(p("a2_n_m"), "the extension-twist laws must be positive definite: EA GJ > A2 A3"));
            }
            let hydro =
                HydroSection { density: water.density_kg_m3, diameter: s.diameter_m, cn: s.cn, ct: s.ct, ca: s.ca };
            sections.push(SectionModel {
                name: s.name.clone().unwrap_or_else(|| format!("section {}", k + 1)),
                length: s.length_m,
                mass: s.mass_kg_m,
                weight: s.weight_in_water_n_m,
                compliance: extension_on.then(|| 1.0 / s.ea_n),
                added_mass: added_mass_on.then(|| Morison.added_mass(&hydro)),
                hydro,
                bending: bending_on.then_some(s.ei_n_m2),
                torsion: torsion_on.then_some(TorsionModel { a4: s.gj_n_m2, a2: s.a2_n_m, a3: s.a3_n_m }),
                rotary_inertia: rotary_on.then(|| s.mass_kg_m * (0.5 * s.diameter_m).powi(2) / 4.0),
            });
        }

        let tail = match &self.tail {
            TailSpec::Free => TailModel::Free,
            TailSpec::Drogue(d) => {
                non_negative("tail.drogue.drag_area_m2", d.drag_area_m2)?;
                finite("tail.drogue.weight_in_water_n", d.weight_in_water_n)?;
                non_negative("tail.drogue.mass_kg", d.mass_kg)?;
                TailModel::Drogue {
                    drag_factor: 0.5 * water.density_kg_m3 * d.drag_area_m2,
                    weight: d.weight_in_water_n,
                    mass: d.mass_kg,
                }
            }
        };

        let mut last_depth = f64::NEG_INFINITY;
        let mut points = Vec::new();
        for (k, c) in water.current.iter().enumerate() {
            let p = format!("water.current[{k}].depth_m");
            non_negative(&p, c.depth_m)?;
            if c.depth_m <= last_depth {
                return Err(invalid(p, "depths must increase strictly down the profile"));
            }
            for (j, v) in c.velocity_m_s.iter().enumerate() {
                finite(&format!("water.current[{k}].velocity_m_s[{j}]"), *v)?;
            }
            last_depth = c.depth_m;
            points.push((c.depth_m, c.velocity_m_s));
        }

        let tp = &self.tow_point;
        non_negative("tow_point.depth_m", tp.depth_m)?;
        let motion = self.build_motion()?;
        let tow_end = match &tp.end {
            EndSpec::Pinned => TowEnd::Pinned,
            EndSpec::Clamped(c) => {
                finite("tow_point.end.clamped.pitch_deg", c.pitch_deg)?;
                if !(-90.0..=90.0).contains(&c.pitch_deg) {
                    return Err(invalid(
                        "tow_point.end.clamped.pitch_deg",
                        format!("the held tangent points aft, between 90 deg up and 90 deg down (got {})", c.pitch_deg),
                    ));
                }
                if !bending_on {
                    return Err(invalid("tow_point.end", "a clamped end needs the `bending` effect"));
                }
                TowEnd::Clamped { pitch_deg: c.pitch_deg }
            }
        };

        let d = &self.discretisation;
        let total: f64 = sections.iter().map(|s| s.length).sum();
        // The field the grid came from names any error about its size.
        let (segments, grid_field) = match (d.segments, d.nodes, d.segment_length_m) {
            (Some(n), None, None) => (n, "discretisation.segments"),
            (None, Some(n), None) => (n.saturating_sub(1), "discretisation.nodes"),
            (None, None, Some(h)) => {
                positive("discretisation.segment_length_m", h)?;
                ((total / h).round().min(1e9) as usize, "discretisation.segment_length_m")
            }
            (None, None, None) => {
                return Err(invalid("discretisation", "give one of `segments`, `nodes` or `segment_length_m`"))
            }
            _ => return Err(invalid("discretisation", "give only one of `segments`, `nodes` or `segment_length_m`")),
        };
        if segments < sections.len() || segments < 2 {
            return Err(invalid(
                grid_field,
                format!("needs at least 2 segments and one per section (this gives {segments} segments)"),
            ));
        }
        if segments > 200_000 {
            return Err(invalid(grid_field, format!("{segments} segments: more than 200000 is not supported")));
        }
        positive("discretisation.time_step_s", d.time_step_s)?;
        non_negative("discretisation.duration_s", d.duration_s)?;
        let output_interval = d.output_interval_s.unwrap_or_else(|| (d.duration_s / 20.0).max(d.time_step_s));
        positive("discretisation.output_interval_s", output_interval)?;
        if output_interval < d.time_step_s * (1.0 - 1e-9) {
            return Err(invalid(
                "discretisation.output_interval_s",
                format!("shapes are taken at the ends of steps: the interval must be at least time_step_s = {} s (got {output_interval} s)", d.time_step_s),
            ));
        }
        let rho_infinity = d.rho_infinity.unwrap_or(default_rho_infinity(bending_on));
        if !(0.0..=1.0).contains(&rho_infinity) {
            return Err(invalid("discretisation.rho_infinity", "high-frequency spectral radius must lie in [0, 1]"));
        }
        let adaptive = match &d.adaptive {
            None => None,
            Some(a) => {
                positive("discretisation.adaptive.position_tol_m", a.position_tol_m)?;
                if let Some(t) = a.tension_tol_n {
                    positive("discretisation.adaptive.tension_tol_n", t)?;
                }
                let min_step = a.min_step_s.unwrap_or(d.time_step_s / 8.0);
                positive("discretisation.adaptive.min_step_s", min_step)?;
                let max_step = a.max_step_s.unwrap_or(output_interval);
                positive("discretisation.adaptive.max_step_s", max_step)?;
                if max_step < min_step {
                    return Err(invalid(
                        "discretisation.adaptive.max_step_s",
                        format!("must be at least min_step_s = {min_step} s (got {max_step} s)"),
                    ));
                }
                Some(crate::settings::AdaptiveSettings {
                    position_tol: a.position_tol_m,
                    tension_tol: a.tension_tol_n.unwrap_or(f64::INFINITY),
                    min_step,
                    max_step,
                })
            }
        };
        // Bounds on what a run may ask for: steps, shapes and values written (with adaptive
        // steps, as many as the least step allows).
        let least_step = adaptive.as_ref().map_or(d.time_step_s, |a| a.min_step.min(d.time_step_s));
        let steps = (d.duration_s / least_step).ceil();
        if steps > MAX_STEPS {
            return Err(invalid(
                if adaptive.is_some() { "discretisation.adaptive.min_step_s" } else { "discretisation.time_step_s" },
                format!("{steps:.3e} steps over duration_s = {} s; at most {MAX_STEPS:.0e} (take a longer step or a shorter run)", d.duration_s),
            ));
        }
        let shapes = (d.duration_s / output_interval).floor().min(steps) + 2.0;
        if shapes > MAX_SHAPES {
            return Err(invalid(
                "discretisation.output_interval_s",
                format!("{shapes:.3e} shapes over duration_s = {} s; at most {MAX_SHAPES:.0e}", d.duration_s),
            ));
        }
        let values = shapes * (segments as f64 + 1.0) * 6.0 + (steps + 1.0) * 15.0;
        if values > MAX_OUTPUT_VALUES {
            return Err(invalid(
                "discretisation",
                format!(
                    "the run would write about {values:.2e} numbers (at most {MAX_OUTPUT_VALUES:.0e}): fewer shapes (output_interval_s), segments or steps"
                ),
            ));
        }
        let sv = &self.solver;
        positive("solver.newton_tolerance", sv.newton_tolerance)?;
        if sv.max_newton_iterations == 0 {
            return Err(invalid("solver.max_newton_iterations", "must be at least 1"));
        }
        finite("solver.slack_tension_n", sv.slack_tension_n)?;

        let model = CableModel {
            sections,
            drag: Arc::new(Morison),
            current: CurrentProfile::new(points),
            tail,
            tow_depth: tp.depth_m,
            density: water.density_kg_m3,
            effects,
            twist_measure,
            tow_end,
        };
        let settings = SimSettings {
            time_step: d.time_step_s,
            duration: d.duration_s,
            output_interval,
            rho_infinity,
            newton_tolerance: sv.newton_tolerance,
            max_newton_iterations: sv.max_newton_iterations,
            max_step_cuts: sv.max_step_cuts,
            slack_tension: sv.slack_tension_n,
            keep_history: true,
            adaptive,
        };
        Ok(Setup { model, motion, settings, segments })
    }

    /// The effects the scene asks for, sorted, drag always included.
    pub fn effects(&self) -> Result<Vec<Effect>, SceneError> {
        let mut out = vec![Effect::Drag];
        for (k, e) in self.effects.iter().enumerate() {
            if let Some(first) = self.effects[..k].iter().position(|n| n == e) {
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

    fn build_motion(&self) -> Result<Arc<dyn TowMotion>, SceneError> {
        let tp = &self.tow_point;
        if let Some(knots) = &tp.knots {
            if tp.start.is_some() || tp.series.is_some() || !tp.legs.is_empty() {
                return Err(invalid("tow_point", "give `knots` alone (not with `start`, `legs` or `series`)"));
            }
            if knots.len() < 2 {
                return Err(invalid("tow_point.knots", "needs at least two knots"));
            }
            let mut last = f64::NEG_INFINITY;
            let mut out = Vec::with_capacity(knots.len());
            for (k, kn) in knots.iter().enumerate() {
                for (f, v) in [
                    ("x_m", kn.x_m),
                    ("y_m", kn.y_m),
                    ("heading_deg", kn.heading_deg),
                    ("speed_m_s", kn.speed_m_s),
                    ("turn_rate_deg_s", kn.turn_rate_deg_s),
                ] {
                    finite(&format!("tow_point.knots[{k}].{f}"), v)?;
                }
                if !kn.t_s.is_finite() || kn.t_s <= last {
                    return Err(invalid(
                        format!("tow_point.knots[{k}].t_s"),
                        "times must be finite and increase strictly",
                    ));
                }
                last = kn.t_s;
                out.push(crate::motion::Knot {
                    t: kn.t_s,
                    x: kn.x_m,
                    y: kn.y_m,
                    psi: kn.heading_deg.to_radians(),
                    v: kn.speed_m_s,
                    r: kn.turn_rate_deg_s.to_radians(),
                });
            }
            if knots[0].t_s > 0.0 {
                return Err(invalid("tow_point.knots[0].t_s", "the knots must start at or before t = 0"));
            }
            return Ok(Arc::new(crate::motion::KnotPath::new(out)));
        }
        match (&tp.start, &tp.series) {
            (Some(_), Some(_)) => Err(invalid("tow_point", "give either `start` with `legs`, or `series`, not both")),
            (None, None) => Err(invalid("tow_point", "give `start` (with optional `legs`) or `series`")),
            (None, Some(series)) => {
                if !tp.legs.is_empty() {
                    return Err(invalid("tow_point.legs", "legs need `start`, not `series`"));
                }
                if series.len() < 2 {
                    return Err(invalid("tow_point.series", "needs at least two samples"));
                }
                let mut last = f64::NEG_INFINITY;
                for (k, s) in series.iter().enumerate() {
                    finite(&format!("tow_point.series[{k}].x_m"), s.x_m)?;
                    finite(&format!("tow_point.series[{k}].y_m"), s.y_m)?;
                    if !s.t_s.is_finite() || s.t_s <= last {
                        return Err(invalid(
                            format!("tow_point.series[{k}].t_s"),
                            "times must be finite and increase strictly",
                        ));
                    }
                    last = s.t_s;
                }
                if series[0].t_s > 0.0 {
                    return Err(invalid("tow_point.series[0].t_s", "the series must start at or before t = 0"));
                }
                if last < self.discretisation.duration_s {
                    return Err(invalid(
                        "tow_point.series",
                        format!("ends at t = {last} s, before duration_s = {}", self.discretisation.duration_s),
                    ));
                }
                let samples: Vec<_> = series.iter().map(|s| (s.t_s, s.x_m, s.y_m)).collect();
                let with = series.iter().filter(|s| s.vx_m_s.is_some() && s.vy_m_s.is_some()).count();
                let any = series.iter().filter(|s| s.vx_m_s.is_some() || s.vy_m_s.is_some()).count();
                if with == series.len() {
                    let mut vels = Vec::with_capacity(series.len());
                    for (k, s) in series.iter().enumerate() {
                        let (vx, vy) = (s.vx_m_s.unwrap_or(0.0), s.vy_m_s.unwrap_or(0.0));
                        finite(&format!("tow_point.series[{k}].vx_m_s"), vx)?;
                        finite(&format!("tow_point.series[{k}].vy_m_s"), vy)?;
                        vels.push((vx, vy));
                    }
                    Ok(Arc::new(SeriesPath::with_velocities(&samples, &vels)))
                } else if any > 0 {
                    let k = series.iter().position(|s| s.vx_m_s.is_none() || s.vy_m_s.is_none()).unwrap_or(0);
                    Err(invalid(format!("tow_point.series[{k}]"), "give vx_m_s and vy_m_s on every sample, or on none"))
                } else {
                    Ok(Arc::new(SeriesPath::new(&samples)))
                }
            }
            (Some(start), None) => {
                non_negative("tow_point.start.speed_m_s", start.speed_m_s)?;
                finite("tow_point.start.heading_deg", start.heading_deg)?;
                finite("tow_point.start.x_m", start.x_m)?;
                finite("tow_point.start.y_m", start.y_m)?;
                let mut speed = start.speed_m_s;
                let mut heading = start.heading_deg;
                let mut legs = Vec::new();
                for (k, leg) in tp.legs.iter().enumerate() {
                    let p = |f: &str| format!("tow_point.legs[{k}].{f}");
                    legs.push(match leg {
                        LegSpec::Hold(h) => {
                            non_negative(&p("hold.duration_s"), h.duration_s)?;
                            Leg::Hold { duration: h.duration_s }
                        }
                        LegSpec::Speed(s) => {
                            non_negative(&p("speed.to_m_s"), s.to_m_s)?;
                            positive(&p("speed.accel_m_s2"), s.accel_m_s2)?;
                            let dv = s.to_m_s - speed;
                            speed = s.to_m_s;
                            Leg::Speed { accel: s.accel_m_s2 * dv.signum(), duration: dv.abs() / s.accel_m_s2 }
                        }
                        LegSpec::Turn(t) => {
                            let sign = match t.direction {
                                None | Some(TurnDirection::Starboard) => 1.0,
                                Some(TurnDirection::Port) => -1.0,
                            };
                            let angle = match (t.by_deg, t.to_heading_deg) {
                                (Some(by), None) => {
                                    positive(&p("turn.by_deg"), by)?;
                                    by
                                }
                                (None, Some(to)) => {
                                    finite(&p("turn.to_heading_deg"), to)?;
                                    let a = (sign * (to - heading)).rem_euclid(360.0);
                                    if a == 0.0 {
                                        return Err(invalid(p("turn.to_heading_deg"), "already on that heading"));
                                    }
                                    a
                                }
                                (None, None) => {
                                    return Err(invalid(p("turn"), "a turn needs `by_deg` or `to_heading_deg`"))
                                }
                                _ => return Err(invalid(p("turn"), "give only one of `by_deg` and `to_heading_deg`")),
                            };
                            let rate = match (t.rate_deg_s, t.radius_m) {
                                (Some(r), None) => {
                                    positive(&p("turn.rate_deg_s"), r)?;
                                    r
                                }
                                (None, Some(radius)) => {
                                    positive(&p("turn.radius_m"), radius)?;
                                    if speed <= 0.0 {
                                        return Err(invalid(
                                            p("turn.radius_m"),
                                            "a turn of given radius needs a moving vessel",
                                        ));
                                    }
                                    (speed / radius).to_degrees()
                                }
                                (None, None) => {
                                    return Err(invalid(p("turn"), "a turn needs `rate_deg_s` or `radius_m`"))
                                }
                                _ => return Err(invalid(p("turn"), "give only one of `rate_deg_s` and `radius_m`")),
                            };
                            heading += sign * angle;
                            Leg::Turn { rate_deg_s: sign * rate, duration: angle / rate }
                        }
                    });
                }
                let st = VesselState {
                    x: start.x_m,
                    y: start.y_m,
                    vx: 0.0,
                    vy: 0.0,
                    heading_deg: start.heading_deg,
                    speed: start.speed_m_s,
                    turn_rate_deg_s: 0.0,
                    heave: 0.0,
                    vz: 0.0,
                };
                Ok(Arc::new(LegPath::new(st, &legs)))
            }
        }
    }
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
pub fn read_capped(p: &Path) -> Result<String, SceneError> {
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
pub fn parse_document<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SceneError> {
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

fn finite(path: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(path, "must be a finite number"))
    }
}

fn positive(path: &str, v: f64) -> Result<(), SceneError> {
    finite(path, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(invalid(path, format!("must be greater than zero (got {v})")))
    }
}

fn non_negative(path: &str, v: f64) -> Result<(), SceneError> {
    finite(path, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(path, format!("must not be negative (got {v})")))
    }
}
