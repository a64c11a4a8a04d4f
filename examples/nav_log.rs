//! Makes the shipped navigation logs: a plan's track (its check-scene.json's knots) flown at
//! 1 Hz, with GNSS noise of `SIGMA_M` standard deviation per axis (north and east; ChaCha8 of
//! seed 1, Box-Muller), written as GPX 1.1 and as NMEA 0183 (GGA, RMC and HDT each second).
//!
//!     cargo run --release --example nav_log -- PLANDIR/check-scene.json LAT LON START_UTC OUTSTEM
//!
//! writes OUTSTEM.gpx and OUTSTEM.nmea (problems/logs/ has line-turn.json's, from 57.5 N 1.25 E
//! at 2026-06-01T08:00:00Z).

use std::io::Write;

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use towcable::motion::TowMotion;
use towcable::plan::export::Origin;

const SIGMA_M: f64 = 2.0;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u = |r: &mut ChaCha8Rng| ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let (a, b) = (u(rng), u(rng));
    (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}

fn checksum(body: &str) -> String {
    format!("${body}*{:02X}", body.bytes().fold(0u8, |a, b| a ^ b))
}

fn angle(v: f64, degree_digits: usize, pos: char, neg: char) -> String {
    let a = v.abs();
    let d = a.floor();
    format!("{:0w$}{:07.4},{}", d as u32, (a - d) * 60.0, if v >= 0.0 { pos } else { neg }, w = degree_digits)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, lat, lon, start, stem] = args.as_slice() else {
        return Err("usage: nav_log CHECK_SCENE LAT LON START_UTC OUTSTEM".into());
    };
    let scene = towcable::Scene::from_file(scene)?;
    let path = scene.knot_path()?;
    let origin = Origin {
        start: time::OffsetDateTime::parse(start, &time::format_description::well_known::Rfc3339)?,
        ..Origin::at(lat.parse()?, lon.parse()?)
    };
    // Two minutes past the check's end, so that its end is smoothed from both sides.
    let end = scene.discretisation.duration_s + 120.0;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut gpx_points = Vec::new();
    let mut nmea = std::io::BufWriter::new(std::fs::File::create(format!("{stem}.nmea"))?);
    let mut t = 0.0;
    while t <= end + 1e-9 {
        let s = path.state(t);
        let (x, y) = (s.x + SIGMA_M * normal(&mut rng), s.y + SIGMA_M * normal(&mut rng));
        let (la, lo) = origin.to_lat_lon(x, y);
        let when = origin.start + time::Duration::seconds_f64(t);
        let mut p = gpx::Waypoint::new(geo_types::Point::new(lo, la));
        p.time = Some(gpx::Time::from(when));
        gpx_points.push(p);
        let hms = format!("{:02}{:02}{:02}.00", when.hour(), when.minute(), when.second());
        let dmy = format!("{:02}{:02}{:02}", when.day(), u8::from(when.month()), when.year() % 100);
        let (lat_s, lon_s) = (angle(la, 2, 'N', 'S'), angle(lo, 3, 'E', 'W'));
        let knots = s.speed / (1852.0 / 3600.0);
        let course = s.heading_deg.rem_euclid(360.0);
        writeln!(nmea, "{}", checksum(&format!("GPRMC,{hms},A,{lat_s},{lon_s},{knots:.2},{course:.1},{dmy},,,A")))?;
        writeln!(nmea, "{}", checksum(&format!("GPGGA,{hms},{lat_s},{lon_s},1,12,0.8,0.0,M,0.0,M,,")))?;
        writeln!(nmea, "{}", checksum(&format!("GPHDT,{course:.1},T")))?;
        t += 1.0;
    }
    let mut seg = gpx::TrackSegment::new();
    seg.points = gpx_points;
    let mut track = gpx::Track::new();
    track.name = Some("towcable: a plan's track with GNSS noise".into());
    track.segments.push(seg);
    let g = gpx::Gpx {
        version: gpx::GpxVersion::Gpx11,
        creator: Some("towcable".into()),
        tracks: vec![track],
        ..Default::default()
    };
    gpx::write(&g, std::fs::File::create(format!("{stem}.gpx"))?)?;
    Ok(())
}
