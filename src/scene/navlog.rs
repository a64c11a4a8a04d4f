//! A navigation log as the tow point's motion (`tow_point.log`): GPX tracks, NMEA 0183 sentences
//! or CSV read into timed fixes, each bad line named by its number, then taken to the scene's
//! frame about the log's origin and smoothed (see [`crate::track_smoothing::smooth`]).
//!
//! NMEA: GGA or RMC give position and time, RMC the date (without one, times of day, a day
//! added where they wrap past midnight), RMC or VTG the speed and course over ground, HDT the
//! heading; a sentence whose checksum fails is skipped with a warning, as is a fix marked
//! invalid. GPX: track points with their times, and their speed and course where given (GPX
//! 1.0's elements, or the same names in a point's extensions). CSV: a header naming `lat_deg`,
//! `lon_deg` and `t_s` (s) or `time_utc` (RFC 3339), and optionally `speed_m_s` and
//! `course_deg`. A log whose times go back or repeat, that
//! jumps (faster than 25 m/s between fixes) or that has a gap longer than the smoothing window
//! is refused with the line (or point) named.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::checks::invalid;
use super::SceneError;

/// Where the tow point's motion comes from: a navigation log.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LogSpec {
    /// The log file (relative to the scene file).
    pub file: String,
    /// The scene frame's origin: x east and y north are metres along the geodesics from it.
    pub origin: super::survey::LatLon,
    /// `"gpx"`, `"nmea"` or `"csv"` (default: from the file's extension; `.txt` and `.log` are
    /// NMEA).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<LogFormat>,
    /// The antenna's place from the tow point, `[forward, starboard]` m (default `[0, 0]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub antenna_offset_m: Option<[f64; 2]>,
    /// The smoothing window, s (default 30 where the log has speeds over ground, 60 where it
    /// has positions alone): each fix's velocity is a weighted local cubic's, fitted over this
    /// long a window of fixes about it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smoothing_s: Option<f64>,
    /// The window over which the positions set the track's level, s (default 200): the track
    /// is the smoothed velocities' integral, moved to the positions smoothed over this window.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_smoothing_s: Option<f64>,
    /// A fix's position error, standard deviation per axis, m (default 2): weighs the
    /// positions against the logged speeds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_sigma_m: Option<f64>,
    /// A logged speed over ground's error, standard deviation, m/s (default 0.05; with a
    /// course, each velocity component's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_sigma_m_s: Option<f64>,
}

/// A log's format.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LogFormat {
    /// GPX 1.0 or 1.1 tracks.
    Gpx,
    /// NMEA 0183 sentences.
    Nmea,
    /// CSV with a header.
    Csv,
}

/// One fix: s from the log's first, latitude and longitude, and the heading, speed and course
/// over ground where the log has them.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Fix {
    /// s from the first fix.
    pub t: f64,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Heading, degrees true, where logged.
    pub heading: Option<f64>,
    /// Speed over ground, m/s, where logged.
    pub speed_m_s: Option<f64>,
    /// Course over ground, degrees true, where logged.
    pub course_deg: Option<f64>,
}

/// One knot in m/s.
const KNOT_M_S: f64 = 1852.0 / 3600.0;

/// The fixes of a log and what was skipped, in the words a warning needs.
#[derive(Clone, Debug, Default)]
pub struct Fixes {
    /// The fixes, in time.
    pub fixes: Vec<Fix>,
    /// What was skipped, with its line.
    pub warnings: Vec<String>,
}

/// Fastest credible speed between fixes, m/s: a jump beyond it is a bad fix.
const MAX_SPEED_M_S: f64 = 25.0;

fn bad(file: &str, line: usize, reason: impl std::fmt::Display) -> SceneError {
    invalid("tow_point.log.file", format!("{file}: line {line}: {reason}"))
}

/// Reads `path` in `format` (or as its extension says).
pub fn read_log(path: &Path, format: Option<LogFormat>) -> Result<Fixes, SceneError> {
    let name = path.display().to_string();
    let format = match format {
        Some(f) => f,
        None => match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("gpx") => LogFormat::Gpx,
            Some("nmea" | "txt" | "log") => LogFormat::Nmea,
            Some("csv") => LogFormat::Csv,
            _ => {
                return Err(invalid(
                    "tow_point.log.format",
                    format!("{name}: say the format (`gpx`, `nmea` or `csv`): the extension does not"),
                ))
            }
        },
    };
    let text = super::read_capped(path).map_err(|e| invalid("tow_point.log.file", e.to_string()))?;
    let mut out = match format {
        LogFormat::Gpx => gpx_fixes(&text, &name)?,
        LogFormat::Nmea => nmea_fixes(&text, &name)?,
        LogFormat::Csv => csv_fixes(&text, &name)?,
    };
    if out.fixes.len() < 2 {
        return Err(invalid(
            "tow_point.log.file",
            format!("{name}: needs at least two fixes, has {}", out.fixes.len()),
        ));
    }
    let t0 = out.fixes[0].t;
    out.fixes.iter_mut().for_each(|f| f.t -= t0);
    Ok(out)
}

/// Every fix after the first later than the one before, and no jump faster than
/// [`MAX_SPEED_M_S`]; `lines` names each fix's line (or point).
pub(crate) fn check_sequence(fixes: &[Fix], lines: &[usize], name: &str, what: &str) -> Result<(), SceneError> {
    for k in 1..fixes.len() {
        let (a, b) = (fixes[k - 1], fixes[k]);
        if b.t <= a.t {
            let how = if b.t == a.t { "repeats the time of" } else { "goes back in time from" };
            return Err(invalid(
                "tow_point.log.file",
                format!("{name}: {what} {}: the fix {how} {what} {}", lines[k], lines[k - 1]),
            ));
        }
        let (d, _, _, _): (f64, f64, f64, f64) = geographiclib_rs::InverseGeodesic::inverse(
            &geographiclib_rs::Geodesic::wgs84(),
            a.lat,
            a.lon,
            b.lat,
            b.lon,
        );
        if d / (b.t - a.t) > MAX_SPEED_M_S {
            return Err(invalid(
                "tow_point.log.file",
                format!("{name}: {what} {}: the fix jumps {d:.0} m in {:.1} s from {what} {} (faster than {MAX_SPEED_M_S} m/s)", lines[k], b.t - a.t, lines[k - 1]),
            ));
        }
    }
    Ok(())
}

/// GPX 1.0 or 1.1 track points: `lat` and `lon`, `<time>`, and the speed (m/s) and course
/// (degrees true) over ground where present: GPX 1.0's `<speed>` and `<course>`, or the same
/// names inside a point's `<extensions>` (Garmin's TrackPointExtension v2 in GPX 1.1).
fn gpx_fixes(text: &str, name: &str) -> Result<Fixes, SceneError> {
    use xml::reader::{EventReader, XmlEvent};
    let not_gpx = |e: String| invalid("tow_point.log.file", format!("{name}: not a GPX file: {e}"));
    let mut fixes = Vec::new();
    let mut points = Vec::new();
    let (mut root, mut k) = (false, 0);
    // The point being read, and whether it has had its time.
    let mut point: Option<(Fix, bool)> = None;
    let mut field: Option<String> = None;
    for event in EventReader::new(text.as_bytes()) {
        match event.map_err(|e| not_gpx(e.to_string()))? {
            XmlEvent::StartElement { name: tag, attributes, .. } => {
                let tag = tag.local_name;
                if !root {
                    if tag != "gpx" {
                        return Err(not_gpx(format!("its root element is `{tag}`, not `gpx`")));
                    }
                    root = true;
                }
                if tag == "trkpt" {
                    k += 1;
                    let attr = |a: &str| {
                        attributes
                            .iter()
                            .find(|x| x.name.local_name == a)
                            .and_then(|x| x.value.trim().parse::<f64>().ok())
                            .filter(|v| v.is_finite())
                    };
                    let (Some(lat), Some(lon)) = (attr("lat"), attr("lon")) else {
                        return Err(invalid(
                            "tow_point.log.file",
                            format!("{name}: track point {k}: its `lat` or `lon` does not read"),
                        ));
                    };
                    if lat.abs() > 90.0 || lon.abs() > 180.0 {
                        return Err(invalid(
                            "tow_point.log.file",
                            format!("{name}: track point {k}: ({lat}, {lon}) is not a latitude and longitude"),
                        ));
                    }
                    point = Some((Fix { lat, lon, ..Fix::default() }, false));
                }
                field = point.is_some().then_some(tag);
            }
            XmlEvent::Characters(v) => {
                let (Some(p), Some(f)) = (point.as_mut(), field.as_deref()) else { continue };
                let number = || {
                    v.trim().parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                        invalid("tow_point.log.file", format!("{name}: track point {k}: its `{f}` `{v}` does not read"))
                    })
                };
                match f {
                    "time" => {
                        let at = time::OffsetDateTime::parse(v.trim(), &time::format_description::well_known::Rfc3339)
                            .map_err(|_| {
                                invalid(
                                    "tow_point.log.file",
                                    format!("{name}: track point {k}: `{v}` is not an RFC 3339 time"),
                                )
                            })?;
                        (p.0.t, p.1) = (at.unix_timestamp_nanos() as f64 * 1e-9, true);
                    }
                    "speed" => p.0.speed_m_s = Some(number()?).filter(|s| *s >= 0.0),
                    "course" => p.0.course_deg = Some(number()?),
                    _ => {}
                }
            }
            XmlEvent::EndElement { name: tag } => {
                field = None;
                if tag.local_name == "trkpt" {
                    let Some((fix, timed)) = point.take() else { continue };
                    if !timed {
                        return Err(invalid("tow_point.log.file", format!("{name}: track point {k} has no time")));
                    }
                    fixes.push(fix);
                    points.push(k);
                }
            }
            _ => {}
        }
    }
    check_sequence(&fixes, &points, name, "track point")?;
    Ok(Fixes { fixes, warnings: Vec::new() })
}

/// `ddmm.mmmm` and its hemisphere as degrees.
fn nmea_angle(v: &str, hemi: &str, degree_digits: usize) -> Option<f64> {
    if v.len() < degree_digits + 2 {
        return None;
    }
    let deg: f64 = v[..degree_digits].parse().ok()?;
    let min: f64 = v[degree_digits..].parse().ok()?;
    let a = deg + min / 60.0;
    match hemi {
        "N" | "E" => Some(a),
        "S" | "W" => Some(-a),
        _ => None,
    }
}

/// `hhmmss.ss` as s of the day.
fn nmea_time(v: &str) -> Option<f64> {
    if v.len() < 6 {
        return None;
    }
    let h: f64 = v[..2].parse().ok()?;
    let m: f64 = v[2..4].parse().ok()?;
    let s: f64 = v[4..].parse().ok()?;
    (h < 24.0 && m < 60.0 && s < 61.0).then_some(h * 3600.0 + m * 60.0 + s)
}

/// `ddmmyy` as days since 1970-01-01.
fn nmea_date(v: &str) -> Option<f64> {
    if v.len() != 6 {
        return None;
    }
    let d: u8 = v[..2].parse().ok()?;
    let m: u8 = v[2..4].parse().ok()?;
    let y: i32 = 2000 + v[4..].parse::<i32>().ok()?;
    let date = time::Date::from_calendar_date(y, time::Month::try_from(m).ok()?, d).ok()?;
    Some((date - time::Date::from_calendar_date(1970, time::Month::January, 1).ok()?).whole_days() as f64)
}

fn nmea_fixes(text: &str, name: &str) -> Result<Fixes, SceneError> {
    let mut out = Fixes::default();
    let mut lines = Vec::new();
    let (mut day, mut last_tod): (Option<f64>, Option<f64>) = (None, None);
    let mut rollover = 0.0;
    let mut heading: Option<f64> = None;
    let mut pending: (Option<f64>, Option<f64>) = (None, None);
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.trim();
        if s.is_empty() {
            continue;
        }
        let Some(body) = s.strip_prefix('$').or_else(|| s.strip_prefix('!')) else {
            out.warnings.push(format!("{name}: line {line}: not an NMEA sentence, skipped"));
            continue;
        };
        let (body, sum) = match body.split_once('*') {
            Some((b, c)) => (b, Some(c)),
            None => (body, None),
        };
        if let Some(c) = sum {
            let want =
                u8::from_str_radix(c.trim(), 16).map_err(|_| bad(name, line, format!("`{c}` is not a checksum")))?;
            let got = body.bytes().fold(0u8, |a, b| a ^ b);
            if got != want {
                out.warnings
                    .push(format!("{name}: line {line}: checksum {got:02X} is not the sentence's {want:02X}, skipped"));
                continue;
            }
        }
        let f: Vec<&str> = body.split(',').collect();
        let kind = f[0].get(2..).unwrap_or("");
        // Speed (knots) and course over ground, where the sentence's fields read.
        let velocity = |speed: Option<&&str>, course: Option<&&str>| {
            let speed = speed.and_then(|v| v.trim().parse::<f64>().ok()).filter(|v| v.is_finite() && *v >= 0.0);
            let course = course.and_then(|v| v.trim().parse::<f64>().ok()).filter(|v| v.is_finite());
            (speed.map(|v| v * KNOT_M_S), course)
        };
        let (position, over_ground) = match kind {
            "HDT" => {
                heading = f.get(1).and_then(|v| v.parse().ok());
                (None, (None, None))
            }
            "VTG" => {
                // Course true, then speed in knots; it belongs to its epoch's fix, which may
                // come before it or after.
                let v = velocity(f.get(5), f.get(1));
                match out.fixes.last_mut() {
                    Some(last) if last.speed_m_s.is_none() && v.0.is_some() => {
                        (last.speed_m_s, last.course_deg) = v;
                    }
                    _ => pending = v,
                }
                (None, (None, None))
            }
            "GGA" if f.len() >= 7 => {
                if f[6] == "0" {
                    out.warnings.push(format!("{name}: line {line}: GGA without a fix, skipped"));
                    (None, (None, None))
                } else {
                    (Some((nmea_time(f[1]), nmea_angle(f[2], f[3], 2), nmea_angle(f[4], f[5], 3))), (None, None))
                }
            }
            "RMC" if f.len() >= 10 => {
                if let Some(d) = nmea_date(f[9]) {
                    day = Some(d);
                }
                if f[2] != "A" {
                    out.warnings.push(format!("{name}: line {line}: RMC marked void, skipped"));
                    (None, (None, None))
                } else {
                    (
                        Some((nmea_time(f[1]), nmea_angle(f[3], f[4], 2), nmea_angle(f[5], f[6], 3))),
                        velocity(f.get(7), f.get(8)),
                    )
                }
            }
            _ => (None, (None, None)),
        };
        let Some((tod, lat, lon)) = position else { continue };
        let (Some(tod), Some(lat), Some(lon)) = (tod, lat, lon) else {
            return Err(bad(name, line, "its time, latitude or longitude does not read"));
        };
        if let Some(prev) = last_tod {
            if tod < prev - 43_200.0 && day.is_none() {
                rollover += 86_400.0;
            }
        }
        last_tod = Some(tod);
        let t = day.map_or(tod + rollover, |d| d * 86_400.0 + tod);
        // A GGA and an RMC of the same second are one fix.
        if let Some(last) = out.fixes.last_mut() {
            if (t - last.t).abs() < 1e-6 && (lat - last.lat).abs() < 1e-7 && (lon - last.lon).abs() < 1e-7 {
                if last.speed_m_s.is_none() {
                    (last.speed_m_s, last.course_deg) = over_ground;
                }
                continue;
            }
        }
        let waiting = std::mem::take(&mut pending);
        let (speed_m_s, course_deg) = if over_ground.0.is_some() { over_ground } else { waiting };
        out.fixes.push(Fix { t, lat, lon, heading, speed_m_s, course_deg });
        lines.push(line);
    }
    check_sequence(&out.fixes, &lines, name, "line")?;
    Ok(out)
}

fn csv_fixes(text: &str, name: &str) -> Result<Fixes, SceneError> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let head = r.headers().map_err(|e| bad(name, 1, e))?.clone();
    let col = |n: &str| head.iter().position(|h| h.trim() == n);
    let (lat, lon) = match (col("lat_deg"), col("lon_deg")) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(bad(name, 1, "the header needs `lat_deg` and `lon_deg`")),
    };
    let (t_s, t_utc) = (col("t_s"), col("time_utc"));
    let (speed, course) = (col("speed_m_s"), col("course_deg"));
    if t_s.is_none() && t_utc.is_none() {
        return Err(bad(name, 1, "the header needs `t_s` or `time_utc`"));
    }
    let mut fixes = Vec::new();
    let mut lines = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| bad(name, line, e))?;
        let num = |c: usize, what: &str| -> Result<f64, SceneError> {
            rec.get(c)
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(name, line, format!("`{what}` is not a number")))
        };
        let t = match (t_s, t_utc) {
            (Some(c), _) => num(c, "t_s")?,
            (None, Some(c)) => {
                let v = rec.get(c).unwrap_or("");
                let at = time::OffsetDateTime::parse(v.trim(), &time::format_description::well_known::Rfc3339)
                    .map_err(|_| bad(name, line, format!("`{v}` is not an RFC 3339 time")))?;
                at.unix_timestamp_nanos() as f64 * 1e-9
            }
            _ => unreachable!(),
        };
        let (la, lo) = (num(lat, "lat_deg")?, num(lon, "lon_deg")?);
        if la.abs() > 90.0 || lo.abs() > 180.0 {
            return Err(bad(name, line, format!("({la}, {lo}) is not a latitude and longitude")));
        }
        let optional = |c: Option<usize>, what: &str| -> Result<Option<f64>, SceneError> {
            match c.and_then(|c| rec.get(c)).map(str::trim).filter(|v| !v.is_empty()) {
                None => Ok(None),
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(Some)
                    .ok_or_else(|| bad(name, line, format!("`{what}` `{v}` is not a number"))),
            }
        };
        let speed_m_s = optional(speed, "speed_m_s")?;
        if speed_m_s.is_some_and(|v| v < 0.0) {
            return Err(bad(name, line, "`speed_m_s` is negative"));
        }
        let course_deg = optional(course, "course_deg")?;
        fixes.push(Fix { t, lat: la, lon: lo, heading: None, speed_m_s, course_deg });
        lines.push(line);
    }
    check_sequence(&fixes, &lines, name, "line")?;
    Ok(Fixes { fixes, warnings: Vec::new() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sentence(body: &str) -> String {
        format!("${body}*{:02X}", body.bytes().fold(0u8, |a, b| a ^ b))
    }

    #[test]
    fn nmea_reads_gga_rmc_and_hdt_and_names_bad_lines() {
        let text = [
            sentence("GPRMC,080000.00,A,5730.0000,N,00115.0000,E,5.8,0.0,010626,,,A"),
            sentence("GPGGA,080000.00,5730.0000,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,"),
            sentence("GPHDT,2.5,T"),
            "$GPGGA,080001.00,5730.0016,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,*00".to_string(),
            sentence("GPGGA,080002.00,5730.0032,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,"),
        ]
        .join("\n");
        let f = nmea_fixes(&text, "log").unwrap();
        assert_eq!(f.fixes.len(), 2, "{:?}", f.fixes);
        assert!((f.fixes[1].t - f.fixes[0].t - 2.0).abs() < 1e-6);
        assert_eq!(f.fixes[1].heading, Some(2.5));
        assert!((f.fixes[0].lat - 57.5).abs() < 1e-12 && (f.fixes[0].lon - 1.25).abs() < 1e-12);
        assert!(f.warnings.iter().any(|w| w.contains("line 4") && w.contains("checksum")), "{:?}", f.warnings);
        // Back in time: refused at its line.
        let back = [
            sentence("GPGGA,080002.00,5730.0000,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,"),
            sentence("GPGGA,080001.00,5730.0016,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,"),
        ]
        .join("\n");
        let e = nmea_fixes(&back, "log").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("back in time"), "{e}");
        // A jump of a kilometre in a second.
        let jump = [
            sentence("GPGGA,080000.00,5730.0000,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,"),
            sentence("GPGGA,080001.00,5730.6000,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,"),
        ]
        .join("\n");
        let e = nmea_fixes(&jump, "log").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("jumps"), "{e}");
    }

    #[test]
    fn speeds_and_courses_are_read_from_rmc_vtg_and_gpx() {
        // RMC's speed (knots) and course; a VTG after a GGA belongs to that GGA's fix.
        let text = [
            sentence("GPRMC,080000.00,A,5730.0000,N,00115.0000,E,5.83,10.0,010626,,,A"),
            sentence("GPGGA,080001.00,5730.0016,N,00115.0000,E,1,12,0.8,0.0,M,0.0,M,,"),
            sentence("GPVTG,12.5,T,,M,6.00,N,11.11,K,A"),
        ]
        .join("\n");
        let f = nmea_fixes(&text, "log").unwrap();
        assert!((f.fixes[0].speed_m_s.unwrap() - 5.83 * KNOT_M_S).abs() < 1e-12);
        assert_eq!(f.fixes[0].course_deg, Some(10.0));
        assert!((f.fixes[1].speed_m_s.unwrap() - 6.0 * KNOT_M_S).abs() < 1e-12);
        assert_eq!(f.fixes[1].course_deg, Some(12.5));
        // GPX 1.0's speed and course; GPX 1.1 with Garmin's TrackPointExtension; none at all.
        let gpx10 = r#"<gpx version="1.0" xmlns="http://www.topografix.com/GPX/1/0"><trk><trkseg>
            <trkpt lat="57.5" lon="1.25"><time>2026-06-01T08:00:00Z</time><course>359.5</course><speed>3.01</speed></trkpt>
            <trkpt lat="57.50003" lon="1.25"><time>2026-06-01T08:00:01Z</time></trkpt></trkseg></trk></gpx>"#;
        let f = gpx_fixes(gpx10, "log.gpx").unwrap();
        assert_eq!((f.fixes[0].speed_m_s, f.fixes[0].course_deg), (Some(3.01), Some(359.5)));
        assert_eq!((f.fixes[1].speed_m_s, f.fixes[1].course_deg), (None, None));
        assert!((f.fixes[1].t - f.fixes[0].t - 1.0).abs() < 1e-9);
        let gpx11 = r#"<gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1"
            xmlns:gpxtpx="http://www.garmin.com/xmlschemas/TrackPointExtension/v2"><trk><trkseg>
            <trkpt lat="57.5" lon="1.25"><ele>0</ele><time>2026-06-01T08:00:00.5Z</time><extensions>
            <gpxtpx:TrackPointExtension><gpxtpx:speed>2.9</gpxtpx:speed><gpxtpx:course>90</gpxtpx:course>
            </gpxtpx:TrackPointExtension></extensions></trkpt></trkseg></trk></gpx>"#;
        let f = gpx_fixes(gpx11, "log.gpx").unwrap();
        assert_eq!((f.fixes[0].speed_m_s, f.fixes[0].course_deg), (Some(2.9), Some(90.0)));
        // Bad points are named.
        let e = gpx_fixes(&gpx10.replace("<speed>3.01", "<speed>fast"), "log.gpx").unwrap_err().to_string();
        assert!(e.contains("track point 1") && e.contains("speed"), "{e}");
        let e =
            gpx_fixes(&gpx10.replace(r#"<time>2026-06-01T08:00:01Z</time>"#, ""), "log.gpx").unwrap_err().to_string();
        assert!(e.contains("track point 2 has no time"), "{e}");
        let e = gpx_fixes("<kml></kml>", "log.gpx").unwrap_err().to_string();
        assert!(e.contains("not a GPX file") && e.contains("kml"), "{e}");
    }

    #[test]
    fn csv_names_its_bad_lines() {
        let e = csv_fixes("t_s,lat_deg,lon_deg\n0,57.5,1.25\n1,57.5,x\n", "log.csv").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("lon_deg"), "{e}");
        let e = csv_fixes("t_s,lat_deg,lon_deg\n0,57.5,1.25\n0,57.5,1.25\n", "log.csv").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("repeats"), "{e}");
        let ok = csv_fixes(
            "time_utc,lat_deg,lon_deg\n2026-06-01T08:00:00Z,57.5,1.25\n2026-06-01T08:00:01Z,57.50001,1.25\n",
            "log.csv",
        )
        .unwrap();
        assert!((ok.fixes[1].t - ok.fixes[0].t - 1.0).abs() < 1e-9);
        let with =
            csv_fixes("t_s,lat_deg,lon_deg,speed_m_s,course_deg\n0,57.5,1.25,3.0,90\n1,57.5,1.25005,,\n", "log.csv")
                .unwrap();
        assert_eq!((with.fixes[0].speed_m_s, with.fixes[0].course_deg), (Some(3.0), Some(90.0)));
        assert_eq!((with.fixes[1].speed_m_s, with.fixes[1].course_deg), (None, None));
        let e = csv_fixes("t_s,lat_deg,lon_deg,speed_m_s\n0,57.5,1.25,-1\n", "log.csv").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("negative"), "{e}");
    }
}
