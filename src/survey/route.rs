//! The survey's route for the bridge: the vessel's waypoints with their ETAs (the lines' ends,
//! every knot of every turn, the transits' ends), helm.csv for the whole survey, and the route
//! as RTZ 1.1 (IEC 61174's route exchange format), GPX 1.1 and GeoJSON. The route is the
//! vessel's line: it lies off the array's lines by the layback and the feather.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use super::timeline::{SurveyOutcome, TurnLeg};
use super::Survey;
use crate::plan::export::Origin;

/// Metres in a nautical mile.
const NM: f64 = 1852.0;
/// Metres per second in a knot.
const KNOT: f64 = NM / 3600.0;
/// The largest turn radius an RTZ waypoint may carry, m (5 nautical miles).
const MAX_RADIUS_M: f64 = 5.0 * NM;
/// helm.csv's straight legs are sampled at least this often, s.
const HELM_STEP_S: f64 = 10.0;

/// What a leg is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LegKind {
    /// Along a survey line.
    Line,
    /// A line change.
    Turn,
    /// On along the new line to its run-in point.
    Transit,
}

/// One waypoint of the vessel's route, with the leg that reaches it.
#[derive(Clone, Debug, Serialize)]
pub struct Waypoint {
    /// Its name.
    pub name: String,
    /// m east and north in the survey's frame.
    pub x_m: f64,
    /// m north.
    pub y_m: f64,
    /// When the vessel is there, s from the survey's start.
    pub t_s: f64,
    /// The speed there, m/s.
    pub speed_m_s: f64,
    /// The leg from the waypoint before (`None` for the first).
    pub leg: Option<LegKind>,
    /// The leg's least and greatest planned speed, m/s.
    pub leg_speed_m_s: [f64; 2],
    /// The leg's cross-track limit, m.
    pub leg_cross_track_m: f64,
    /// The turn radius at the waypoint where an arc fits between its legs, m.
    pub radius_m: Option<f64>,
    /// Which part of the survey: `L3`, `L3-L4`.
    pub part: String,
}

/// One row of the survey's helm.csv.
#[derive(Clone, Debug, Serialize)]
pub struct HelmRow {
    /// s from the survey's start.
    pub t_s: f64,
    /// UTC.
    pub time_utc: String,
    /// Which part: `L3` (a line), `L3-L4` (the change between).
    pub part: String,
    /// m east.
    pub x_m: f64,
    /// m north.
    pub y_m: f64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Compass heading, degrees.
    pub heading_deg: f64,
    /// Speed over ground, m/s.
    pub speed_m_s: f64,
    /// Turn rate, deg/s (positive to starboard).
    pub turn_rate_deg_s: f64,
}

/// The route and the helm: the waypoints, and the helm's rows (every waypoint among them).
#[derive(Clone, Debug)]
pub struct Route {
    /// The vessel's waypoints in order.
    pub waypoints: Vec<Waypoint>,
    /// The helm's rows in time.
    pub helm: Vec<HelmRow>,
}

fn utc_text(survey: &Survey, t: f64) -> String {
    survey.utc_text(t)
}

/// A straight leg's helm rows from `a` to `b` over `[t0, t1]` (the end left to the next part).
fn straight(survey: &Survey, part: &str, a: [f64; 2], b: [f64; 2], t0: f64, t1: f64, out: &mut Vec<HelmRow>) {
    let heading = crate::angle::heading_deg((b[0] - a[0]).atan2(b[1] - a[1]).to_degrees());
    let speed = if t1 > t0 { (b[0] - a[0]).hypot(b[1] - a[1]) / (t1 - t0) } else { survey.line_speed_m_s };
    let n = ((t1 - t0) / HELM_STEP_S).ceil().max(1.0) as usize;
    for i in 0..n {
        let f = i as f64 / n as f64;
        out.push(row(
            survey,
            part,
            [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])],
            t0 + f * (t1 - t0),
            heading,
            speed,
            0.0,
        ));
    }
}

fn row(
    survey: &Survey,
    part: &str,
    p: [f64; 2],
    t: f64,
    heading_deg: f64,
    speed_m_s: f64,
    turn_rate_deg_s: f64,
) -> HelmRow {
    let (lat_deg, lon_deg) = survey.origin.to_lat_lon(p[0], p[1]);
    HelmRow {
        t_s: t,
        time_utc: utc_text(survey, t),
        part: part.to_string(),
        x_m: p[0],
        y_m: p[1],
        lat_deg,
        lon_deg,
        heading_deg,
        speed_m_s,
        turn_rate_deg_s,
    }
}

impl Route {
    /// The route of a planned survey.
    pub fn of(survey: &Survey, o: &SurveyOutcome) -> Self {
        let (v, xtd) = (survey.line_speed_m_s, survey.cross_track_m);
        let mut wps: Vec<Waypoint> = Vec::new();
        let mut helm = Vec::new();
        let wp = |name: String, p: [f64; 2], t: f64, speed: f64, leg, leg_speed, leg_xtd, part: &str| Waypoint {
            name,
            x_m: p[0],
            y_m: p[1],
            t_s: t,
            speed_m_s: speed,
            leg,
            leg_speed_m_s: leg_speed,
            leg_cross_track_m: leg_xtd,
            radius_m: None,
            part: part.to_string(),
        };
        for (k, line) in o.lines.iter().enumerate() {
            let part = line.name.clone();
            let start_name = format!("{} start", line.name);
            // The line's start: reached by the transit (or, run in short, the turn's last knot).
            match wps.last() {
                Some(last) if (last.x_m - line.vessel_start[0]).hypot(last.y_m - line.vessel_start[1]) < 1.0 => {
                    wps.last_mut().unwrap().name = start_name;
                }
                Some(_) => wps.push(wp(
                    start_name,
                    line.vessel_start,
                    line.start_s,
                    v,
                    Some(LegKind::Transit),
                    [v, v],
                    xtd,
                    &part,
                )),
                None => wps.push(wp(start_name, line.vessel_start, line.start_s, v, None, [v, v], xtd, &part)),
            }
            if k > 0 {
                // The transit's helm rows, from the turn's end to the line's start (a turn
                // without a plan: the whole change, as a straight leg).
                let turn = &o.turns[k - 1];
                let (a, t_a) = match turn_end_point(turn) {
                    Some(p) => (p, turn.start_s + turn.maneuver_s),
                    None => (o.lines[k - 1].vessel_end, turn.start_s),
                };
                if line.start_s > t_a + 1e-9 {
                    let part = format!("{}-{}", o.lines[k - 1].name, line.name);
                    straight(survey, &part, a, line.vessel_start, t_a, line.start_s, &mut helm);
                }
            }
            wps.push(wp(
                format!("{} end", line.name),
                line.vessel_end,
                line.end_s,
                v,
                Some(LegKind::Line),
                [v, v],
                xtd,
                &part,
            ));
            straight(survey, &part, line.vessel_start, line.vessel_end, line.start_s, line.end_s, &mut helm);
            let Some(turn) = o.turns.get(k) else { continue };
            let next = o.lines.get(k + 1).map_or("?".to_string(), |l| l.name.clone());
            let part = format!("{}-{}", line.name, next);
            turn_points(survey, turn, &part, &mut wps, &mut helm);
        }
        if let Some(last) = o.lines.last() {
            helm.push(row(survey, &last.name, last.vessel_end, last.end_s, last.heading_deg, v, 0.0));
        }
        fit_radii(&mut wps);
        Self { waypoints: wps, helm }
    }
}

/// Where a planned turn's vessel ends.
fn turn_end_point(turn: &TurnLeg) -> Option<[f64; 2]> {
    let p = &turn.planned.as_ref()?.outcome.plan;
    p.vessel.last().map(|v| [v[0], v[1]])
}

/// A turn's waypoints (every knot after the first) and helm rows.
fn turn_points(survey: &Survey, turn: &TurnLeg, part: &str, wps: &mut Vec<Waypoint>, helm: &mut Vec<HelmRow>) {
    let xtd = survey.turn_cross_track_m;
    let Some(planned) = &turn.planned else { return };
    let p = &planned.outcome.plan;
    let knots = p.knots();
    for (i, k) in knots.iter().enumerate().skip(1) {
        let before = &knots[i - 1];
        wps.push(Waypoint {
            name: format!("{part} {i:02}"),
            x_m: k.x,
            y_m: k.y,
            t_s: turn.start_s + k.t,
            speed_m_s: k.v,
            leg: Some(LegKind::Turn),
            leg_speed_m_s: [before.v.min(k.v), before.v.max(k.v)],
            leg_cross_track_m: xtd,
            // The turn rate's radius, if an arc fits (see `fit_radii`).
            radius_m: (k.r.abs() > 1e-6).then(|| k.v / k.r.abs()),
            part: part.to_string(),
        });
    }
    for s in crate::plan::export::helm_samples(p, None) {
        helm.push(row(
            survey,
            part,
            [s.x_m, s.y_m],
            turn.start_s + s.t_s,
            s.heading_deg,
            s.speed_m_s,
            s.turn_rate_deg_s,
        ));
    }
    // The turn's last sample is the transit's (or the line's) first.
    helm.pop();
}

/// Keeps a waypoint's radius only where its arc fits: its tangents no longer than half of
/// either leg, and at most the 5 nautical miles RTZ allows.
fn fit_radii(wps: &mut [Waypoint]) {
    let bearing = |a: &Waypoint, b: &Waypoint| (b.x_m - a.x_m).atan2(b.y_m - a.y_m);
    let len = |a: &Waypoint, b: &Waypoint| (b.x_m - a.x_m).hypot(b.y_m - a.y_m);
    for i in 0..wps.len() {
        let Some(r) = wps[i].radius_m else { continue };
        if i == 0 || i + 1 == wps.len() {
            wps[i].radius_m = None;
            continue;
        }
        let (a, b, c) = (&wps[i - 1], &wps[i], &wps[i + 1]);
        let turn = crate::angle::signed_deg((bearing(b, c) - bearing(a, b)).to_degrees()).abs().to_radians();
        let tangent = r * (0.5 * turn).tan();
        let fits = turn > 1e-4 && r <= MAX_RADIUS_M && tangent <= 0.5 * len(a, b).min(len(b, c));
        if !fits {
            wps[i].radius_m = None;
        }
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&apos;")
}

impl Route {
    /// The route as RTZ 1.1: routeInfo (name, validity from the survey's start to its end),
    /// the waypoints (WGS84, a turn radius in nautical miles where an arc fits; each leg's
    /// planned speeds in knots, its cross-track limits in nautical miles, loxodromes), and a
    /// calculated schedule with each waypoint's ETA and speed.
    pub fn rtz(&self, survey: &Survey, origin: &Origin) -> String {
        let mut s = String::new();
        let end = self.waypoints.last().map_or(0.0, |w| w.t_s);
        s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        s.push_str("<route xmlns=\"http://www.cirm.org/RTZ/1/1\" version=\"1.1\">\n");
        s.push_str(&format!(
            "  <routeInfo routeName=\"{}\" routeAuthor=\"towcable\" routeStatus=\"planned\" validityPeriodStart=\"{}\" validityPeriodStop=\"{}\" optimizationMethod=\"least time holding the array's depth and tension bands\"/>\n",
            xml_escape(&survey.name),
            utc_text(survey, 0.0),
            utc_text(survey, end)
        ));
        s.push_str("  <waypoints>\n");
        for (i, w) in self.waypoints.iter().enumerate() {
            let (lat, lon) = origin.to_lat_lon(w.x_m, w.y_m);
            let radius = w.radius_m.map_or(String::new(), |r| format!(" radius=\"{:.4}\"", r / NM));
            s.push_str(&format!("    <waypoint id=\"{}\" name=\"{}\"{radius}>\n", i + 1, xml_escape(&w.name)));
            s.push_str(&format!("      <position lat=\"{lat:.7}\" lon=\"{lon:.7}\"/>\n"));
            if let Some(kind) = w.leg {
                let xtd = (w.leg_cross_track_m / NM).min(9.999);
                s.push_str(&format!(
                    "      <leg starboardXTD=\"{xtd:.4}\" portsideXTD=\"{xtd:.4}\" geometryType=\"Loxodrome\" speedMin=\"{:.2}\" speedMax=\"{:.2}\" legInfo=\"{} {}\"/>\n",
                    w.leg_speed_m_s[0] / KNOT,
                    w.leg_speed_m_s[1] / KNOT,
                    match kind {
                        LegKind::Line => "line",
                        LegKind::Turn => "turn",
                        LegKind::Transit => "transit",
                    },
                    xml_escape(&w.part)
                ));
            }
            s.push_str("    </waypoint>\n");
        }
        s.push_str("  </waypoints>\n  <schedules>\n    <schedule id=\"1\" name=\"towcable\">\n      <calculated>\n");
        for (i, w) in self.waypoints.iter().enumerate() {
            s.push_str(&format!(
                "        <scheduleElement waypointId=\"{}\" eta=\"{}\" speed=\"{:.2}\"/>\n",
                i + 1,
                utc_text(survey, w.t_s),
                w.speed_m_s / KNOT
            ));
        }
        s.push_str("      </calculated>\n    </schedule>\n  </schedules>\n</route>\n");
        s
    }

    /// The route as GPX 1.1: a route of the waypoints (their ETAs as times) and a track of the
    /// helm's rows.
    pub fn gpx(&self, survey: &Survey) -> gpx::Gpx {
        let point = |x: f64, y: f64, t: f64| {
            let (lat, lon) = survey.origin.to_lat_lon(x, y);
            let mut w = gpx::Waypoint::new(geo_types::Point::new(lon, lat));
            w.time = Some(gpx::Time::from(survey.utc(t)));
            w
        };
        let mut route = gpx::Route::new();
        route.name = Some(survey.name.clone());
        route.points = self
            .waypoints
            .iter()
            .map(|w| {
                let mut p = point(w.x_m, w.y_m, w.t_s.round());
                p.name = Some(w.name.clone());
                p.speed = Some(w.speed_m_s);
                p
            })
            .collect();
        let mut segment = gpx::TrackSegment::new();
        segment.points = self.helm.iter().map(|r| point(r.x_m, r.y_m, r.t_s)).collect();
        let mut track = gpx::Track::new();
        track.name = Some(survey.name.clone());
        track.segments.push(segment);
        gpx::Gpx {
            version: gpx::GpxVersion::Gpx11,
            creator: Some("towcable".into()),
            routes: vec![route],
            tracks: vec![track],
            ..Default::default()
        }
    }

    /// The route as GeoJSON: the vessel's route and every array line as line strings, every
    /// waypoint as a point with its ETA.
    pub fn geojson(&self, survey: &Survey) -> geojson::FeatureCollection {
        use geojson::{Feature, Geometry, JsonObject, Value};
        let pos = |x: f64, y: f64| {
            let (lat, lon) = survey.origin.to_lat_lon(x, y);
            vec![lon, lat]
        };
        let feature = |g: Value, props: JsonObject| Feature {
            geometry: Some(Geometry::new(g)),
            properties: Some(props),
            ..Default::default()
        };
        let mut features = Vec::new();
        let mut p = JsonObject::new();
        p.insert("name".into(), survey.name.clone().into());
        p.insert("kind".into(), "vessel route".into());
        features.push(feature(Value::LineString(self.helm.iter().map(|r| pos(r.x_m, r.y_m)).collect()), p));
        for l in &survey.lines {
            let mut p = JsonObject::new();
            p.insert("name".into(), l.name.clone().into());
            p.insert("kind".into(), "array line".into());
            features.push(feature(Value::LineString(vec![pos(l.a[0], l.a[1]), pos(l.b[0], l.b[1])]), p));
        }
        for w in &self.waypoints {
            let mut p = JsonObject::new();
            p.insert("name".into(), w.name.clone().into());
            p.insert("kind".into(), "waypoint".into());
            p.insert("eta_utc".into(), utc_text(survey, w.t_s).into());
            p.insert("speed_m_s".into(), w.speed_m_s.into());
            features.push(feature(Value::Point(pos(w.x_m, w.y_m)), p));
        }
        geojson::FeatureCollection { bbox: None, features, foreign_members: None }
    }

    /// Writes route.rtz, route.gpx, route.geojson and helm.csv into `dir`.
    pub fn write(&self, dir: &Path, survey: &Survey) -> std::io::Result<()> {
        std::fs::write(dir.join("route.rtz"), self.rtz(survey, &survey.origin))?;
        let file = std::fs::File::create(dir.join("route.gpx"))?;
        gpx::write(&self.gpx(survey), std::io::BufWriter::new(file)).map_err(std::io::Error::other)?;
        let mut f = std::fs::File::create(dir.join("route.geojson"))?;
        writeln!(f, "{}", geojson::GeoJson::from(self.geojson(survey)))?;
        let mut w = csv::Writer::from_path(dir.join("helm.csv"))?;
        for r in &self.helm {
            w.serialize(r)?;
        }
        w.flush()
    }
}
