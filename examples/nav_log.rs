//! Makes the shipped navigation logs: a plan's track (its check-scene.json's knots) flown at
//! 1 Hz, with GNSS noise of `SIGMA_M` standard deviation per axis in position and
//! `SIGMA_M_S` per axis in velocity (north and east, white; ChaCha8 of seed 1, Box-Muller),
//! written as GPX 1.0 (each point's speed and course) and as NMEA 0183 (RMC with speed and
//! course over ground, GGA, VTG and HDT each second).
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
/// A receiver's velocity over ground (from the carrier's Doppler shift), per axis.
const SIGMA_M_S: f64 = 0.05;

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
    let usage = "usage: nav_log CHECK_SCENE LAT LON START_UTC OUTSTEM [--seed N] [--run-in S --check-out SCENE]";
    let (positional, flags) = args.split_at(args.len().min(5));
    let [scene_file, lat, lon, start, stem] = positional else {
        return Err(usage.into());
    };
    let (mut seed, mut run_in, mut check_out) = (1u64, 0.0f64, None);
    let mut it = flags.iter();
    while let Some(flag) = it.next() {
        let value = it.next().ok_or(usage)?;
        match flag.as_str() {
            "--seed" => seed = value.parse()?,
            "--run-in" => run_in = value.parse()?,
            "--check-out" => check_out = Some(value.clone()),
            _ => return Err(usage.into()),
        }
    }
    let mut scene = towcable::Scene::from_file(scene_file)?;
    let path = scene.knot_path()?;
    let origin = Origin {
        start: time::OffsetDateTime::parse(start, &time::format_description::well_known::Rfc3339)?,
        ..Origin::at(lat.parse()?, lon.parse()?)
    };
    // The log's time t is the plan's t - run_in; before the plan's start the vessel holds the
    // start's course and speed on its line, as the plan's steady start says it did.
    let at = |t: f64| {
        let mut s = path.state(t - run_in);
        if t < run_in {
            let back = run_in - t;
            let s0 = path.state(0.0);
            s = towcable::motion::VesselState { x: s0.x - s0.vx * back, y: s0.y - s0.vy * back, ..s0 };
        }
        s
    };
    let duration = scene.discretisation.duration_s;
    if let Some(out) = check_out {
        // The check with the same run-in: its knots later by run_in, after one on the line.
        let knots = scene.tow_point.knots.as_mut().ok_or("the check scene has no knots")?;
        let first = knots[0].clone();
        let s0 = at(0.0);
        knots.iter_mut().for_each(|k| k.t_s += run_in);
        knots.insert(0, towcable::scene::KnotSpec { t_s: 0.0, x_m: s0.x, y_m: s0.y, ..first });
        scene.discretisation.duration_s += run_in;
        scene.name = std::path::Path::new(&out).file_stem().map(|s| s.to_string_lossy().into_owned());
        scene.description = Some(format!(
            "The check a log made with a run-in of {run_in:.2} s replays: {}'s planned track after {run_in:.2} s on its line at the start's course and speed (examples/nav_log.rs).",
            std::path::Path::new(scene_file).file_name().map_or(String::new(), |f| f.to_string_lossy().into_owned())
        ));
        std::fs::write(&out, serde_json::to_string_pretty(&scene)? + "\n")?;
    }
    // Two minutes past the check's end, so that its end is smoothed from both sides.
    let end = duration + run_in + 120.0;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut gpx = std::io::BufWriter::new(std::fs::File::create(format!("{stem}.gpx"))?);
    writeln!(gpx, r#"<?xml version="1.0" encoding="UTF-8"?>"#)?;
    writeln!(gpx, r#"<gpx version="1.0" creator="towcable" xmlns="http://www.topografix.com/GPX/1/0">"#)?;
    writeln!(gpx, "<trk><name>towcable: a plan's track with GNSS noise</name><trkseg>")?;
    let mut nmea = std::io::BufWriter::new(std::fs::File::create(format!("{stem}.nmea"))?);
    let mut t = 0.0;
    while t <= end + 1e-9 {
        let s = at(t);
        let (x, y) = (s.x + SIGMA_M * normal(&mut rng), s.y + SIGMA_M * normal(&mut rng));
        let (vx, vy) = (s.vx + SIGMA_M_S * normal(&mut rng), s.vy + SIGMA_M_S * normal(&mut rng));
        let (speed, course) = (vx.hypot(vy), vx.atan2(vy).to_degrees().rem_euclid(360.0));
        let (la, lo) = origin.to_lat_lon(x, y);
        let when = origin.start + time::Duration::seconds_f64(t);
        let stamp = when.format(&time::format_description::well_known::Rfc3339)?;
        writeln!(
            gpx,
            r#"<trkpt lat="{la:.8}" lon="{lo:.8}"><time>{stamp}</time><course>{course:.2}</course><speed>{speed:.3}</speed></trkpt>"#
        )?;
        let hms = format!("{:02}{:02}{:02}.00", when.hour(), when.minute(), when.second());
        let dmy = format!("{:02}{:02}{:02}", when.day(), u8::from(when.month()), when.year() % 100);
        let (lat_s, lon_s) = (angle(la, 2, 'N', 'S'), angle(lo, 3, 'E', 'W'));
        let knots = speed / (1852.0 / 3600.0);
        let heading = s.heading_deg.rem_euclid(360.0);
        writeln!(nmea, "{}", checksum(&format!("GPRMC,{hms},A,{lat_s},{lon_s},{knots:.2},{course:.1},{dmy},,,A")))?;
        writeln!(nmea, "{}", checksum(&format!("GPGGA,{hms},{lat_s},{lon_s},1,12,0.8,0.0,M,0.0,M,,")))?;
        writeln!(nmea, "{}", checksum(&format!("GPVTG,{course:.1},T,,M,{knots:.2},N,{:.2},K,A", speed * 3.6)))?;
        writeln!(nmea, "{}", checksum(&format!("GPHDT,{heading:.1},T")))?;
        t += 1.0;
    }
    writeln!(gpx, "</trkseg></trk>\n</gpx>")?;
    Ok(())
}
