//! The scene's tow-point motion: knots, a series of fixes, or a start and legs; every value
//! checked with its path.

use std::sync::Arc;

use super::checks::{finite, invalid, non_negative, positive};
use super::{KnotSpec, LegSpec, SampleSpec, Scene, SceneError, StartSpec, TurnDirection};
use crate::motion::{KnotPath, Leg, LegPath, SeriesPath, TowMotion, VesselState};
use crate::track_smoothing::{FixNoise, Observed};

/// A navigation log's smoothing window by default, s: of positions alone.
pub const DEFAULT_SMOOTHING_S: f64 = 60.0;
/// The same for a log with speeds over ground, s.
pub const DEFAULT_SMOOTHING_WITH_SPEEDS_S: f64 = 30.0;
/// The window over which a log's positions set the track's level, s.
pub const DEFAULT_POSITION_SMOOTHING_S: f64 = 200.0;
/// A logged fix's default position error per axis, m.
pub const DEFAULT_POSITION_SIGMA_M: f64 = 2.0;
/// A logged speed over ground's default error, m/s.
pub const DEFAULT_SPEED_SIGMA_M_S: f64 = 0.05;

impl Scene {
    /// The planned track the scene flies (`tow_point.knots`, what `plan` writes in its
    /// check-scene.json), validated as [`Scene::build`] does.
    pub fn knot_path(&self) -> Result<KnotPath, SceneError> {
        match &self.tow_point.knots {
            Some(knots) => self.knot_path_of(knots),
            None => Err(invalid("tow_point.knots", "a planned track is needed here (a plan's check-scene.json)")),
        }
    }

    /// The tow point's motion, and what reading it skipped (a navigation log's bad lines).
    pub(super) fn build_motion(&self) -> Result<(Arc<dyn TowMotion>, Vec<String>), SceneError> {
        let tp = &self.tow_point;
        if let Some(knots) = &tp.knots {
            return Ok((Arc::new(self.knot_path_of(knots)?), Vec::new()));
        }
        if let Some(log) = &tp.log {
            if tp.start.is_some() || tp.series.is_some() || !tp.legs.is_empty() {
                return Err(invalid("tow_point", "give `log` alone (not with `start`, `legs` or `series`)"));
            }
            return self.log_path(log);
        }
        let motion = match (&tp.start, &tp.series) {
            (Some(_), Some(_)) => Err(invalid("tow_point", "give either `start` with `legs`, or `series`, not both")),
            (None, None) => Err(invalid("tow_point", "give `start` (with optional `legs`) or `series`")),
            (None, Some(series)) => self.series_path(series),
            (Some(start), None) => self.leg_path(start),
        }?;
        Ok((motion, Vec::new()))
    }

    /// Knots: position, heading, speed and turn rate at given times (what `plan` writes).
    fn knot_path_of(&self, knots: &[KnotSpec]) -> Result<KnotPath, SceneError> {
        let tp = &self.tow_point;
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
                return Err(invalid(format!("tow_point.knots[{k}].t_s"), "times must be finite and increase strictly"));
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
        Ok(KnotPath::new(out))
    }

    /// A series of fixes (a navigation log), with or without velocities.
    fn series_path(&self, series: &[SampleSpec]) -> Result<Arc<dyn TowMotion>, SceneError> {
        let tp = &self.tow_point;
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

    /// A navigation log: its fixes about its origin, the antenna's offset taken off along the
    /// heading (the log's, else the smoothed course), smoothed ([`crate::track_smoothing::smooth`])
    /// and flown as a cubic Hermite through the smoothed positions and velocities.
    fn log_path(&self, log: &super::navlog::LogSpec) -> Result<(Arc<dyn TowMotion>, Vec<String>), SceneError> {
        if let Some(w) = log.smoothing_s {
            positive("tow_point.log.smoothing_s", w)?;
        }
        let position_window = log.position_smoothing_s.unwrap_or(DEFAULT_POSITION_SMOOTHING_S);
        positive("tow_point.log.position_smoothing_s", position_window)?;
        let noise = FixNoise {
            position_m: log.position_sigma_m.unwrap_or(DEFAULT_POSITION_SIGMA_M),
            speed_m_s: log.speed_sigma_m_s.unwrap_or(DEFAULT_SPEED_SIGMA_M_S),
        };
        positive("tow_point.log.position_sigma_m", noise.position_m)?;
        positive("tow_point.log.speed_sigma_m_s", noise.speed_m_s)?;
        let o = &log.origin;
        if !(o.lat_deg.is_finite() && o.lat_deg.abs() < 89.0 && o.lon_deg.is_finite() && o.lon_deg.abs() <= 180.0) {
            return Err(invalid(
                "tow_point.log.origin",
                format!("({}, {}) is not a latitude and longitude", o.lat_deg, o.lon_deg),
            ));
        }
        let offset = log.antenna_offset_m.unwrap_or([0.0, 0.0]);
        for (k, v) in offset.iter().enumerate() {
            finite(&format!("tow_point.log.antenna_offset_m[{k}]"), *v)?;
        }
        let read = super::navlog::read_log(std::path::Path::new(&log.file), log.format)?;
        let fixes = &read.fixes;
        let window = log.smoothing_s.unwrap_or(if fixes.iter().any(|f| f.speed_m_s.is_some()) {
            DEFAULT_SMOOTHING_WITH_SPEEDS_S
        } else {
            DEFAULT_SMOOTHING_S
        });
        if let Some(k) = fixes.windows(2).position(|w| w[1].t - w[0].t > window) {
            return Err(invalid(
                "tow_point.log.file",
                format!(
                    "{}: a gap of {:.0} s after t = {:.0} s (fix {}), longer than the smoothing window of {window} s",
                    log.file,
                    fixes[k + 1].t - fixes[k].t,
                    fixes[k].t,
                    k + 1
                ),
            ));
        }
        let end = fixes[fixes.len() - 1].t;
        if end < self.discretisation.duration_s {
            return Err(invalid(
                "discretisation.duration_s",
                format!(
                    "{} s is longer than the log ({end:.0} s from its first fix to its last)",
                    self.discretisation.duration_s
                ),
            ));
        }
        let origin = crate::plan::export::Origin::at(o.lat_deg, o.lon_deg);
        let antenna: Vec<Observed> = fixes
            .iter()
            .map(|f| {
                let (x, y) = origin.to_xy(f.lat, f.lon);
                Observed { t: f.t, x, y, speed: f.speed_m_s, course: f.course_deg.map(f64::to_radians) }
            })
            .collect();
        let smooth = crate::track_smoothing::smooth(&antenna, window, noise);
        let (mut smooth, tow) = if offset == [0.0, 0.0] {
            (smooth, antenna)
        } else {
            // The fixes moved to the tow point along the antenna's smoothed track, then again
            // along the tow point's (whose course and turn rate are the vessel's), and smoothed.
            let headings: Vec<Option<f64>> = fixes.iter().map(|f| f.heading.map(f64::to_radians)).collect();
            let first = off_antenna(&antenna, &smooth, &headings, offset, Reference::Antenna);
            let first = crate::track_smoothing::smooth(&first, window, noise);
            let tow = off_antenna(&antenna, &first, &headings, offset, Reference::TowPoint);
            (crate::track_smoothing::smooth(&tow, window, noise), tow)
        };
        let straight = crate::track_smoothing::opening_straight(&tow, noise);
        if let Some(line) = &straight {
            crate::track_smoothing::hold_straight(&mut smooth, line, window);
        }
        crate::track_smoothing::integrate(&mut smooth, position_window, noise);
        let samples: Vec<(f64, f64, f64)> = smooth.iter().map(|s| (s.t, s.p[0], s.p[1])).collect();
        let velocities: Vec<(f64, f64)> = smooth.iter().map(|s| (s.v[0], s.v[1])).collect();
        Ok((Arc::new(SeriesPath::with_velocities(&samples, &velocities)), read.warnings))
    }

    /// A start and legs.
    fn leg_path(&self, start: &StartSpec) -> Result<Arc<dyn TowMotion>, SceneError> {
        let tp = &self.tow_point;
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
                            let a = crate::angle::heading_deg(sign * (to - heading));
                            if a == 0.0 {
                                return Err(invalid(p("turn.to_heading_deg"), "already on that heading"));
                            }
                            a
                        }
                        (None, None) => return Err(invalid(p("turn"), "a turn needs `by_deg` or `to_heading_deg`")),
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
                        (None, None) => return Err(invalid(p("turn"), "a turn needs `rate_deg_s` or `radius_m`")),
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

/// Whose smoothed track [`off_antenna`] takes the heading and turn rate from.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Reference {
    /// The antenna's: its course swings out in a turn by the offset's turning.
    Antenna,
    /// The tow point's: its course is the heading (the vessel does not crab).
    TowPoint,
}

/// Each fix and its velocity moved from the antenna to the tow point, `offset` `[forward,
/// starboard]` m: along the logged heading (else the reference's course, the antenna's
/// corrected for the offset's turning), turning at the reference's rate.
fn off_antenna(
    antenna: &[Observed],
    reference: &[crate::track_smoothing::Smoothed],
    headings: &[Option<f64>],
    offset: [f64; 2],
    whose: Reference,
) -> Vec<Observed> {
    antenna
        .iter()
        .zip(reference)
        .zip(headings)
        .map(|((a, c), logged)| {
            let speed2 = c.v[0] * c.v[0] + c.v[1] * c.v[1];
            let r = if speed2 > 1e-12 { (c.v[1] * c.a[0] - c.v[0] * c.a[1]) / speed2 } else { 0.0 };
            // The tow point's velocity is the antenna's less the offset's turning.
            let turning = |h: f64| {
                let (d, n) = ([h.sin(), h.cos()], [h.cos(), -h.sin()]);
                [-offset[0] * r * n[0] + offset[1] * r * d[0], -offset[0] * r * n[1] + offset[1] * r * d[1]]
            };
            let h = logged.unwrap_or_else(|| {
                let mut h = c.v[0].atan2(c.v[1]);
                if whose == Reference::Antenna {
                    // A few fixed-point steps: the tow point's course from the antenna's.
                    for _ in 0..4 {
                        let dv = turning(h);
                        h = (c.v[0] + dv[0]).atan2(c.v[1] + dv[1]);
                    }
                }
                h
            });
            let (d, n) = ([h.sin(), h.cos()], [h.cos(), -h.sin()]);
            let dv = turning(h);
            let (speed, course) = match (a.speed, a.course) {
                (Some(s), Some(cog)) => {
                    let v = [s * cog.sin() + dv[0], s * cog.cos() + dv[1]];
                    (Some(v[0].hypot(v[1])), Some(v[0].atan2(v[1])))
                }
                (Some(s), None) => {
                    let u = [h.sin(), h.cos()];
                    (Some(s + u[0] * dv[0] + u[1] * dv[1]), None)
                }
                _ => (None, None),
            };
            Observed {
                t: a.t,
                x: a.x - offset[0] * d[0] - offset[1] * n[0],
                y: a.y - offset[0] * d[1] - offset[1] * n[1],
                speed,
                course,
            }
        })
        .collect()
}
