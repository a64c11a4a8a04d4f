//! A plan for the helm and the chart: helm.csv (the schedule every few seconds and at every
//! knot), and with an origin on the earth plan.gpx (GPX 1.1: a route of the knots and a track
//! of the samples) and plan.geojson.
//!
//! Positions on the earth: the plan's `x` east and `y` north, in metres from the origin, are
//! the azimuthal equidistant projection centred there, computed on the WGS84 ellipsoid by
//! geodesics (GeographicLib): a point is the geodesic of length `hypot(x, y)` at azimuth
//! `atan2(x, y)` from the origin, and back.

use std::io::Write;
use std::path::Path;

use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use serde::Serialize;
use time::OffsetDateTime;

use super::Plan;

/// Largest interval between helm.csv's samples, s.
pub const HELM_INTERVAL_S: f64 = 5.0;

/// The start point on the earth and the start time.
#[derive(Clone, Debug, PartialEq)]
pub struct Origin {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// When the maneuver starts.
    pub start: OffsetDateTime,
}

impl Origin {
    /// At `lat_deg`, `lon_deg` (WGS84) from the start of the Unix epoch.
    pub fn at(lat_deg: f64, lon_deg: f64) -> Self {
        Self { lat_deg, lon_deg, start: OffsetDateTime::UNIX_EPOCH }
    }

    /// Latitude and longitude, degrees, of the point `x` m east and `y` m north.
    pub fn to_lat_lon(&self, x: f64, y: f64) -> (f64, f64) {
        if x == 0.0 && y == 0.0 {
            return (self.lat_deg, self.lon_deg);
        }
        let azimuth = x.atan2(y).to_degrees();
        Geodesic::wgs84().direct(self.lat_deg, self.lon_deg, azimuth, x.hypot(y))
    }

    /// `(x east, y north)`, m, of a latitude and longitude.
    pub fn to_xy(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let (s12, azi1, _, _): (f64, f64, f64, f64) =
            Geodesic::wgs84().inverse(self.lat_deg, self.lon_deg, lat_deg, lon_deg);
        let a = azi1.to_radians();
        (s12 * a.sin(), s12 * a.cos())
    }
}

/// One row of helm.csv.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HelmSample {
    /// Time from the start, s.
    pub t_s: f64,
    /// East, m.
    pub x_m: f64,
    /// North, m.
    pub y_m: f64,
    /// Compass heading, degrees.
    pub heading_deg: f64,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// Turn rate, deg/s (positive to starboard).
    pub turn_rate_deg_s: f64,
    /// Latitude, degrees (with an origin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    /// Longitude, degrees (with an origin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
    /// The winch's scope, m (when the plan commands it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scope_m: Option<f64>,
    /// The winch's rate, m/s, paying out positive (when the plan commands it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub winch_m_s: Option<f64>,
}

/// The plan's schedule at every knot and at most [`HELM_INTERVAL_S`] apart between them, from
/// the track the plan flies.
pub fn helm_samples(plan: &Plan, origin: Option<&Origin>) -> Vec<HelmSample> {
    let path = plan.motion();
    let mut times = Vec::new();
    for w in plan.t.windows(2) {
        let n = ((w[1] - w[0]) / HELM_INTERVAL_S).ceil().max(1.0) as usize;
        times.extend((0..n).map(|i| w[0] + (w[1] - w[0]) * i as f64 / n as f64));
    }
    times.extend(plan.t.last());
    times
        .into_iter()
        .map(|t| {
            let s = path.state(t);
            let reel = path.reel(t);
            let ll = origin.map(|o| o.to_lat_lon(s.x, s.y));
            HelmSample {
                t_s: t,
                x_m: s.x,
                y_m: s.y,
                heading_deg: s.heading_deg,
                speed_m_s: s.speed,
                turn_rate_deg_s: s.turn_rate_deg_s,
                lat_deg: ll.map(|l| l.0),
                lon_deg: ll.map(|l| l.1),
                scope_m: reel.map(|r| r.scope),
                winch_m_s: reel.map(|r| r.rate),
            }
        })
        .collect()
}

/// The samples at the plan's knots (helm.csv holds them all, among the others).
fn at_knots<'a>(plan: &'a Plan, samples: &'a [HelmSample]) -> impl Iterator<Item = &'a HelmSample> {
    samples.iter().filter(|s| plan.t.iter().any(|t| (t - s.t_s).abs() < 1e-9))
}

/// Writes helm.csv.
pub fn write_helm(path: &Path, samples: &[HelmSample]) -> std::io::Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    for s in samples {
        w.serialize(s)?;
    }
    w.flush()
}

fn gpx_time(origin: &Origin, t: f64) -> gpx::Time {
    gpx::Time::from(origin.start + time::Duration::seconds_f64(t))
}

fn waypoint(origin: &Origin, s: &HelmSample) -> gpx::Waypoint {
    let (lat, lon) = (s.lat_deg.unwrap_or(origin.lat_deg), s.lon_deg.unwrap_or(origin.lon_deg));
    let mut w = gpx::Waypoint::new(geo_types::Point::new(lon, lat));
    w.time = Some(gpx_time(origin, s.t_s));
    w.speed = Some(s.speed_m_s);
    let mut comment = format!(
        "t {:.1} s, heading {:.1} deg, speed {:.2} m/s, turn rate {:.3} deg/s",
        s.t_s, s.heading_deg, s.speed_m_s, s.turn_rate_deg_s
    );
    if let (Some(scope), Some(rate)) = (s.scope_m, s.winch_m_s) {
        comment.push_str(&format!(", scope {scope:.1} m, winch {rate:.2} m/s"));
    }
    w.comment = Some(comment);
    w
}

/// The plan as GPX 1.1: a route with a waypoint at each knot (time, and speed and turn rate
/// in its comment: GPX 1.1 has no speed element) and a track of the helm samples.
pub fn gpx_of(plan: &Plan, origin: &Origin, name: &str) -> gpx::Gpx {
    let samples = helm_samples(plan, Some(origin));
    let mut route = gpx::Route::new();
    route.name = Some(name.to_string());
    route.points = at_knots(plan, &samples)
        .enumerate()
        .map(|(i, s)| {
            let mut w = waypoint(origin, s);
            w.name = Some(format!("K{i:03}"));
            w
        })
        .collect();
    let mut segment = gpx::TrackSegment::new();
    segment.points = samples.iter().map(|s| waypoint(origin, s)).collect();
    let mut track = gpx::Track::new();
    track.name = Some(name.to_string());
    track.segments.push(segment);
    gpx::Gpx {
        version: gpx::GpxVersion::Gpx11,
        creator: Some("towcable".into()),
        routes: vec![route],
        tracks: vec![track],
        ..Default::default()
    }
}

/// Writes plan.gpx.
pub fn write_gpx(path: &Path, plan: &Plan, origin: &Origin, name: &str) -> std::io::Result<()> {
    let file = std::fs::File::create(path)?;
    gpx::write(&gpx_of(plan, origin, name), std::io::BufWriter::new(file)).map_err(std::io::Error::other)
}

/// The plan as GeoJSON: the track as a line string, and a point at each knot with its time,
/// heading, speed and turn rate.
pub fn geojson_of(plan: &Plan, origin: &Origin, name: &str) -> geojson::FeatureCollection {
    use geojson::{Feature, Geometry, JsonObject, Value};
    let samples = helm_samples(plan, Some(origin));
    let pos = |s: &HelmSample| vec![s.lon_deg.unwrap_or(origin.lon_deg), s.lat_deg.unwrap_or(origin.lat_deg)];
    let mut props = JsonObject::new();
    props.insert("name".into(), name.into());
    props.insert("time_s".into(), plan.duration().into());
    let mut features = vec![Feature {
        geometry: Some(Geometry::new(Value::LineString(samples.iter().map(pos).collect()))),
        properties: Some(props),
        ..Default::default()
    }];
    for s in at_knots(plan, &samples) {
        let mut p = JsonObject::new();
        p.insert("t_s".into(), s.t_s.into());
        let time = (origin.start + time::Duration::seconds_f64(s.t_s))
            .format(&time::format_description::well_known::Rfc3339)
            .unwrap_or_default();
        p.insert("time_utc".into(), time.into());
        p.insert("heading_deg".into(), s.heading_deg.into());
        p.insert("speed_m_s".into(), s.speed_m_s.into());
        p.insert("turn_rate_deg_s".into(), s.turn_rate_deg_s.into());
        if let (Some(scope), Some(rate)) = (s.scope_m, s.winch_m_s) {
            p.insert("scope_m".into(), scope.into());
            p.insert("winch_m_s".into(), rate.into());
        }
        features.push(Feature {
            geometry: Some(Geometry::new(Value::Point(pos(s)))),
            properties: Some(p),
            ..Default::default()
        });
    }
    geojson::FeatureCollection { bbox: None, features, foreign_members: None }
}

/// Writes plan.geojson.
pub fn write_geojson(path: &Path, plan: &Plan, origin: &Origin, name: &str) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    writeln!(f, "{}", geojson::GeoJson::from(geojson_of(plan, origin, name)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// lat/lon -> x/y -> lat/lon, and x/y -> lat/lon -> x/y, within a millimetre over a survey
    /// area (and across the date line and near a pole).
    #[test]
    fn geodesic_round_trip_within_a_millimetre() {
        for (lat0, lon0) in [(57.5, 1.25), (-33.9, 179.99), (84.0, -45.0)] {
            let o = Origin::at(lat0, lon0);
            assert_eq!(o.to_lat_lon(0.0, 0.0), (lat0, lon0));
            for (x, y) in [(2000.0, -150.0), (-3500.0, 4200.0), (0.0, 12_000.0), (0.3, 0.0)] {
                let (lat, lon) = o.to_lat_lon(x, y);
                let (x2, y2) = o.to_xy(lat, lon);
                assert!((x2 - x).abs() < 1e-3 && (y2 - y).abs() < 1e-3, "({x}, {y}) -> ({x2}, {y2})");
            }
        }
        // North is north: 1000 m north of 57.5 N is about 0.00898 degrees of latitude.
        let o = Origin::at(57.5, 1.25);
        let (lat, lon) = o.to_lat_lon(0.0, 1000.0);
        assert!((lat - 57.5 - 0.008_98).abs() < 2e-5 && (lon - 1.25).abs() < 1e-12, "{lat} {lon}");
    }
}
