//! The scene's current in depth and time: a steady profile, or a table of profiles at times,
//! plus a tidal stream of harmonic constituents; every value checked with its path and built
//! into the model's [`Current`] on the run's clock (its time 0 is the run's start).

use serde::{Deserialize, Serialize};
use time::OffsetDateTime;

use super::checks::{finite, invalid, non_negative};
use super::{CurrentPoint, Scene, SceneError};
use crate::model::{Current, CurrentProfile, TidalConstituent};

/// One row of a current table: a depth profile at a time.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CurrentTableRow {
    /// When, in s from the run's start (give this or `time_utc`, as every row does).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// When, RFC 3339 (e.g. `"2026-06-01T06:00:00Z"`; needs the run's `start_utc`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_utc: Option<String>,
    /// The profile by depth at that time.
    pub profile: Vec<CurrentPoint>,
}

/// A tidal stream as harmonic constituents, added to the current at every depth.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TideSpec {
    /// The time the phases are counted from, RFC 3339.
    pub epoch_utc: String,
    /// The constituents.
    pub constituents: Vec<ConstituentSpec>,
}

/// One constituent's ellipse and phase.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ConstituentSpec {
    /// Its name: `M2`, `S2`, `N2`, `K2`, `K1`, `O1`, `P1`, `Q1`, `M4`, `MS4`, `M6`, or any name
    /// with `speed_deg_h`.
    pub name: String,
    /// Angular speed, degrees per hour (default: the named constituent's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_deg_h: Option<f64>,
    /// Major-axis amplitude, m/s: the flood's greatest speed.
    pub major_m_s: f64,
    /// Minor-axis amplitude, m/s (default 0, a rectilinear stream; positive turns anticlockwise).
    #[serde(default)]
    pub minor_m_s: f64,
    /// Compass direction the flood runs toward, degrees true.
    pub direction_deg: f64,
    /// Phase lag, degrees: the greatest flood comes `phase_deg / speed_deg_h` hours after the
    /// epoch.
    pub phase_deg: f64,
}

/// The angular speeds of the common constituents, degrees per hour.
const CONSTITUENTS: [(&str, f64); 11] = [
    ("M2", 28.984_104_2),
    ("S2", 30.0),
    ("N2", 28.439_729_5),
    ("K2", 30.082_137_3),
    ("K1", 15.041_068_6),
    ("O1", 13.943_035_6),
    ("P1", 14.958_931_4),
    ("Q1", 13.398_660_9),
    ("M4", 57.968_208_4),
    ("MS4", 58.984_104_2),
    ("M6", 86.952_312_7),
];

/// A tidal stream faster than this is a typo (the fastest races run about 8 m/s).
const MAX_TIDE_M_S: f64 = 20.0;

/// An RFC 3339 time at `path`.
pub(crate) fn utc(path: &str, text: &str) -> Result<OffsetDateTime, SceneError> {
    OffsetDateTime::parse(text, &time::format_description::well_known::Rfc3339)
        .map_err(|e| invalid(path, format!("`{text}` is not an RFC 3339 time ({e})")))
}

/// Seconds from `a` to `b`.
fn seconds(a: OffsetDateTime, b: OffsetDateTime) -> f64 {
    (b - a).as_seconds_f64()
}

impl Scene {
    /// The run's start in UTC: `start` (a problem's `origin.time_utc`) or the scene's own.
    pub(super) fn start_utc(&self, start: Option<OffsetDateTime>) -> Result<Option<OffsetDateTime>, SceneError> {
        match (start, &self.start_utc) {
            (Some(t), _) => Ok(Some(t)),
            (None, Some(text)) => utc("start_utc", text).map(Some),
            (None, None) => Ok(None),
        }
    }

    /// The current on the run's clock, which starts at `start` (UTC, when known).
    pub(super) fn current(&self, start: Option<OffsetDateTime>) -> Result<Current, SceneError> {
        let water = &self.water;
        let needs_start = |path: &str| {
            invalid(
                path,
                "a time in UTC needs the run's start: give the scene's `start_utc` (or the problem's `origin.time_utc`)",
            )
        };
        let current = if water.current_table.is_empty() {
            Current::steady(profile("water.current", &water.current)?)
        } else {
            if !water.current.is_empty() {
                return Err(invalid("water.current", "give either a steady `current` or a `current_table`, not both"));
            }
            let mut rows = Vec::with_capacity(water.current_table.len());
            let in_utc = water.current_table[0].time_utc.is_some();
            for (k, row) in water.current_table.iter().enumerate() {
                let p = format!("water.current_table[{k}]");
                if k > 0 && row.time_utc.is_some() != in_utc {
                    let first = if in_utc { "`time_utc`" } else { "`time_s`" };
                    return Err(invalid(p, format!("every row gives its time as the first does, in {first}")));
                }
                let t = match (row.time_s, &row.time_utc) {
                    (Some(t), None) => {
                        finite(&format!("{p}.time_s"), t)?;
                        t
                    }
                    (None, Some(text)) => {
                        let at = utc(&format!("{p}.time_utc"), text)?;
                        seconds(start.ok_or_else(|| needs_start(&format!("{p}.time_utc")))?, at)
                    }
                    _ => return Err(invalid(p, "give the row's time as exactly one of `time_s` and `time_utc`")),
                };
                if let Some(&(before, _)) = rows.last() {
                    if t <= before {
                        return Err(invalid(
                            p,
                            format!("times must increase strictly down the table ({t} s after {before} s)"),
                        ));
                    }
                }
                rows.push((t, profile(&format!("{p}.profile"), &row.profile)?));
            }
            Current::in_time(rows)
        };
        let Some(tide) = &water.tide else { return Ok(current) };
        let epoch = utc("water.tide.epoch_utc", &tide.epoch_utc)?;
        let start = start.ok_or_else(|| needs_start("water.tide"))?;
        if tide.constituents.is_empty() {
            return Err(invalid("water.tide.constituents", "a tide needs at least one constituent"));
        }
        let mut list = Vec::with_capacity(tide.constituents.len());
        for (k, c) in tide.constituents.iter().enumerate() {
            let p = |f: &str| format!("water.tide.constituents[{k}].{f}");
            let speed = match (c.speed_deg_h, CONSTITUENTS.iter().find(|(n, _)| n.eq_ignore_ascii_case(&c.name))) {
                (Some(s), _) => {
                    finite(&p("speed_deg_h"), s)?;
                    if s <= 0.0 {
                        return Err(invalid(p("speed_deg_h"), format!("must be greater than zero (got {s})")));
                    }
                    s
                }
                (None, Some(&(_, s))) => s,
                (None, None) => {
                    let known: Vec<&str> = CONSTITUENTS.iter().map(|c| c.0).collect();
                    return Err(invalid(
                        p("name"),
                        format!("`{}` is not one of {}: give its `speed_deg_h`", c.name, known.join(", ")),
                    ));
                }
            };
            non_negative(&p("major_m_s"), c.major_m_s)?;
            finite(&p("minor_m_s"), c.minor_m_s)?;
            finite(&p("direction_deg"), c.direction_deg)?;
            finite(&p("phase_deg"), c.phase_deg)?;
            if c.major_m_s > MAX_TIDE_M_S {
                return Err(invalid(p("major_m_s"), format!("{} m/s is beyond any tidal stream", c.major_m_s)));
            }
            if c.minor_m_s.abs() > c.major_m_s {
                return Err(invalid(
                    p("minor_m_s"),
                    format!(
                        "the minor axis ({} m/s) is longer than the major ({} m/s)",
                        c.minor_m_s.abs(),
                        c.major_m_s
                    ),
                ));
            }
            list.push(TidalConstituent {
                omega_rad_s: speed.to_radians() / 3600.0,
                major_m_s: c.major_m_s,
                minor_m_s: c.minor_m_s,
                direction_rad: c.direction_deg.to_radians(),
                phase_rad: c.phase_deg.to_radians(),
            });
        }
        Ok(current.with_tide(list, seconds(epoch, start)))
    }
}

/// A profile's points checked at `path`: depths zero or more, increasing, velocities finite.
fn profile(path: &str, points: &[CurrentPoint]) -> Result<CurrentProfile, SceneError> {
    let mut last_depth = f64::NEG_INFINITY;
    let mut out = Vec::with_capacity(points.len());
    for (k, c) in points.iter().enumerate() {
        let p = format!("{path}[{k}].depth_m");
        non_negative(&p, c.depth_m)?;
        if c.depth_m <= last_depth {
            return Err(invalid(p, "depths must increase strictly down the profile"));
        }
        for (j, v) in c.velocity_m_s.iter().enumerate() {
            finite(&format!("{path}[{k}].velocity_m_s[{j}]"), *v)?;
        }
        last_depth = c.depth_m;
        out.push((c.depth_m, c.velocity_m_s));
    }
    Ok(CurrentProfile::new(out))
}
