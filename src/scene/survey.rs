//! The survey file: the lines (listed, or a pattern), when the survey starts, the line change's
//! problem (its scene, limits, bands, planning and check), the run-in and run-out, the lines'
//! cross-track limit, the order policy and the tide; every value checked with its path and built
//! into the core's [`crate::survey::Survey`] once. See docs/survey.md.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::checks::{finite, invalid, positive};
use super::current::{utc, TideSpec};
use super::{ProblemSpec, SceneError};
use crate::plan::export::Origin;
use crate::survey::{Line, Order, Survey};

/// A survey file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SurveySpec {
    /// The JSON Schema this file follows (ignored by towcable).
    #[serde(rename = "$schema", default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// Free-text name (the route's name in route.rtz).
    #[serde(default)]
    pub name: Option<String>,
    /// Free-text description.
    #[serde(default)]
    pub description: Option<String>,
    /// The line change's problem file, relative to this file: its scene (the tow, the water),
    /// limits, bands, planning and check. Each turn sets its goal's heading, offset and speed and
    /// its origin; the rest holds for every turn.
    pub problem: String,
    /// When the array starts its first line's run-in, RFC 3339.
    pub start_utc: String,
    /// The survey lines the array runs along.
    pub lines: LinesSpec,
    /// Distance the array runs steady on a line before its start, m.
    pub run_in_m: f64,
    /// Distance the array runs on past a line's end before the turn, m.
    pub run_out_m: f64,
    /// Speed over ground on the lines, m/s (default: the problem's `goal.speed_m_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_speed_m_s: Option<f64>,
    /// The lines' cross-track limit, m (route.rtz's XTD on the lines).
    pub cross_track_m: f64,
    /// The turns' cross-track limit in route.rtz, m (default 50).
    #[serde(default = "turn_cross_track")]
    pub turn_cross_track_m: f64,
    /// `"given"` (as listed; a pattern's lines one after the other, each the other way) or
    /// `"best"` (the order and direction that make the survey shortest).
    #[serde(default)]
    pub order: OrderSpec,
    /// The tidal stream (in place of the scene's `water.tide`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tide: Option<TideSpec>,
}

fn turn_cross_track() -> f64 {
    50.0
}

/// The lines: listed, or a pattern of parallel lines.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum LinesSpec {
    /// Each line's start and end.
    List(Vec<LineSpec>),
    /// Parallel lines of one length at one spacing.
    Pattern(PatternSpec),
}

/// One listed line.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LineSpec {
    /// Its name (default `L1`, `L2`, ... in the order listed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Where it starts.
    pub start: LatLon,
    /// Where it ends.
    pub end: LatLon,
}

/// A point on the WGS84 ellipsoid.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LatLon {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
}

/// Parallel lines: the first's start, heading and length, and how many at what spacing on
/// which side.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PatternSpec {
    /// The first line's start.
    pub start: LatLon,
    /// The first line's compass heading, degrees.
    pub heading_deg: f64,
    /// Each line's length, m.
    pub length_m: f64,
    /// Between neighbouring lines, m.
    pub spacing_m: f64,
    /// How many lines (2 to 200).
    pub count: usize,
    /// Where the next lines lie, seen along the first: `"starboard"` or `"port"`.
    pub side: SideSpec,
}

/// A side, seen along a heading.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SideSpec {
    /// To the right.
    Starboard,
    /// To the left.
    Port,
}

/// The order policy.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OrderSpec {
    /// As listed (a pattern's lines in turn, each the other way).
    #[default]
    Given,
    /// The order and directions that make the survey shortest.
    Best,
}

/// Lines more than this far from parallel (or antiparallel) are refused.
const PARALLEL_DEG: f64 = 0.5;
const MAX_LINES: usize = 200;
const MAX_LENGTH_M: f64 = 1e6;

impl SurveySpec {
    /// Reads and validates a survey file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Survey, SceneError> {
        let p = path.as_ref();
        Self::from_json(&super::read_capped(p)?, p.parent().unwrap_or(Path::new(".")))
    }

    /// Parses a survey from JSON text; its problem file is read relative to `base`.
    pub fn from_json(text: &str, base: &Path) -> Result<Survey, SceneError> {
        let spec: SurveySpec = super::parse_document(text)?;
        spec.build(base)
    }

    /// Validates every value and builds the survey.
    pub fn build(&self, base: &Path) -> Result<Survey, SceneError> {
        let start = utc("start_utc", &self.start_utc)?;
        let (problem, mut scene) = ProblemSpec::from_file(base.join(&self.problem))
            .map_err(|e| invalid("problem", format!("{}: {e}", self.problem)))?;
        if let Some(tide) = &self.tide {
            scene.water.tide = Some(tide.clone());
        }
        // A survey's clock is its own: the scene's and the problem's starts give way to it.
        scene.start_utc = Some(self.start_utc.clone());
        let line_speed_m_s = self.line_speed_m_s.unwrap_or(problem.goal.speed_m_s);
        positive("line_speed_m_s", line_speed_m_s)?;
        let [lo, hi] = problem.limits.speed_m_s;
        if line_speed_m_s < lo || line_speed_m_s > hi {
            return Err(invalid(
                "line_speed_m_s",
                format!("{line_speed_m_s} m/s is outside the problem's limits.speed_m_s [{lo}, {hi}]"),
            ));
        }
        for (field, v) in [("run_in_m", self.run_in_m), ("run_out_m", self.run_out_m)] {
            finite(field, v)?;
            if v < 0.0 {
                return Err(invalid(field, format!("must not be negative (got {v})")));
            }
        }
        positive("cross_track_m", self.cross_track_m)?;
        positive("turn_cross_track_m", self.turn_cross_track_m)?;
        // route.rtz's XTD is below 10 nautical miles.
        for (field, v) in [("cross_track_m", self.cross_track_m), ("turn_cross_track_m", self.turn_cross_track_m)] {
            if v >= 18_520.0 {
                return Err(invalid(field, format!("{v} m is beyond the 10 nautical miles a route's XTD may be")));
            }
        }
        let (first, named) = self.endpoints()?;
        let origin = Origin { start, ..Origin::at(first.lat_deg, first.lon_deg) };
        let lines: Vec<Line> = named
            .into_iter()
            .map(|(name, a, b)| {
                let (xa, ya) = origin.to_xy(a.lat_deg, a.lon_deg);
                let (xb, yb) = origin.to_xy(b.lat_deg, b.lon_deg);
                Line { name, a: [xa, ya], b: [xb, yb] }
            })
            .collect();
        let path = |k: usize| match &self.lines {
            LinesSpec::List(_) => format!("lines.list[{k}]"),
            LinesSpec::Pattern(_) => "lines.pattern".to_string(),
        };
        for (k, l) in lines.iter().enumerate() {
            if l.length() < 1.0 {
                return Err(invalid(path(k), "a line needs its start and end apart (at least 1 m)"));
            }
            let off = crate::angle::signed_deg(l.heading_deg() - lines[0].heading_deg());
            let from_parallel = off.abs().min(180.0 - off.abs());
            if from_parallel > PARALLEL_DEG {
                return Err(invalid(
                    path(k),
                    format!(
                        "runs {:.1} deg, {from_parallel:.1} deg off the first line's {:.1} (or its reciprocal): survey lines must be parallel",
                        crate::angle::heading_deg(l.heading_deg()),
                        crate::angle::heading_deg(lines[0].heading_deg())
                    ),
                ));
            }
        }
        let survey = Survey {
            name: self.name.clone().unwrap_or_else(|| "towcable survey".into()),
            origin,
            lines,
            run_in_m: self.run_in_m,
            run_out_m: self.run_out_m,
            line_speed_m_s,
            cross_track_m: self.cross_track_m,
            turn_cross_track_m: self.turn_cross_track_m,
            order: match self.order {
                OrderSpec::Given => Order::Given,
                OrderSpec::Best => Order::Best,
            },
            problem,
            scene,
        };
        // A bad tide of the survey's own is named as the survey's field.
        if self.tide.is_some() {
            if let Err(SceneError::Invalid { path, reason }) = survey.scene.build() {
                if let Some(rest) = path.strip_prefix("water.tide") {
                    return Err(invalid(format!("tide{rest}"), reason));
                }
            }
        }
        // The line change's problem must build as each turn will: at the first line's end.
        survey.check_problem()?;
        Ok(survey)
    }

    /// The first point and each line's name, start and end.
    #[allow(clippy::type_complexity)]
    fn endpoints(&self) -> Result<(LatLon, Vec<(String, LatLon, LatLon)>), SceneError> {
        let check = |path: &str, p: &LatLon| -> Result<(), SceneError> {
            if !(p.lat_deg.is_finite() && p.lat_deg.abs() < 89.0) {
                return Err(invalid(
                    format!("{path}.lat_deg"),
                    format!("must be within -89..89 degrees, not {}", p.lat_deg),
                ));
            }
            if !(p.lon_deg.is_finite() && p.lon_deg.abs() <= 180.0) {
                return Err(invalid(
                    format!("{path}.lon_deg"),
                    format!("must be within -180..180 degrees, not {}", p.lon_deg),
                ));
            }
            Ok(())
        };
        match &self.lines {
            LinesSpec::List(list) => {
                if list.len() < 2 || list.len() > MAX_LINES {
                    return Err(invalid(
                        "lines.list",
                        format!("a survey needs 2 to {MAX_LINES} lines, not {}", list.len()),
                    ));
                }
                let mut out = Vec::with_capacity(list.len());
                for (k, l) in list.iter().enumerate() {
                    check(&format!("lines.list[{k}].start"), &l.start)?;
                    check(&format!("lines.list[{k}].end"), &l.end)?;
                    out.push((l.name.clone().unwrap_or_else(|| format!("L{}", k + 1)), l.start, l.end));
                }
                Ok((list[0].start, out))
            }
            LinesSpec::Pattern(p) => {
                check("lines.pattern.start", &p.start)?;
                finite("lines.pattern.heading_deg", p.heading_deg)?;
                positive("lines.pattern.length_m", p.length_m)?;
                positive("lines.pattern.spacing_m", p.spacing_m)?;
                for (field, v) in [("lines.pattern.length_m", p.length_m), ("lines.pattern.spacing_m", p.spacing_m)] {
                    if v > MAX_LENGTH_M {
                        return Err(invalid(field, format!("{v} m is beyond any survey")));
                    }
                }
                if p.count < 2 || p.count > MAX_LINES {
                    return Err(invalid(
                        "lines.pattern.count",
                        format!("a survey needs 2 to {MAX_LINES} lines, not {}", p.count),
                    ));
                }
                let origin = Origin::at(p.start.lat_deg, p.start.lon_deg);
                let h = p.heading_deg.to_radians();
                let along = [h.sin(), h.cos()];
                let sign = if p.side == SideSpec::Starboard { 1.0 } else { -1.0 };
                let across = [sign * h.cos(), -sign * h.sin()];
                let at = |x: f64, y: f64| {
                    let (lat_deg, lon_deg) = origin.to_lat_lon(x, y);
                    LatLon { lat_deg, lon_deg }
                };
                let out = (0..p.count)
                    .map(|k| {
                        let d = k as f64 * p.spacing_m;
                        let (x0, y0) = (across[0] * d, across[1] * d);
                        let (x1, y1) = (x0 + along[0] * p.length_m, y0 + along[1] * p.length_m);
                        (format!("L{}", k + 1), at(x0, y0), at(x1, y1))
                    })
                    .collect();
                Ok((p.start, out))
            }
        }
    }
}
