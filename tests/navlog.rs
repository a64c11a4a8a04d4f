//! Navigation logs as the tow point's motion: the shipped logs (line-turn.json's planned track
//! after a straight run-in on its line, at 1 Hz with GNSS noise of 2 m per axis in position and
//! 0.05 m/s in velocity, as GPX and as NMEA) replayed against the plan's own check, and bad
//! logs refused with the line named.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use towcable::sim::{self, Shape};
use towcable::Scene;

fn problems() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// The shipped logs' straight approach before the plan's start, s (two output intervals).
const RUN_IN_S: f64 = 129.99;

/// The shapes of a scene's run, by output time.
fn shapes(scene: &Scene) -> BTreeMap<u64, Shape> {
    let setup = scene.build().unwrap();
    let run = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
    assert_eq!(run.status, sim::Status::Completed, "{:?}", run.failure);
    run.shapes.into_iter().map(|s| ((s.t * 1000.0).round() as u64, s)).collect()
}

/// The plan's check: the log scene with the planned knots (the logs were made from them).
fn check(log_scene: &Scene) -> Scene {
    let mut s = log_scene.clone();
    s.tow_point.log = None;
    s.tow_point.knots =
        Some(Scene::from_file(problems().join("line-turn-log-check.json")).unwrap().tow_point.knots.unwrap());
    s
}

#[test]
fn the_shipped_logs_replay_the_plans_check() {
    for log in ["line-turn-log-gpx.json", "line-turn-log-nmea.json"] {
        let scene = Scene::from_file(problems().join(log)).unwrap();
        assert!(scene.build().unwrap().warnings.is_empty());
        let (flown, truth) = (shapes(&scene), shapes(&check(&scene)));
        assert_eq!(flown.len(), truth.len());
        let (mut depth, mut tension) = (0.0f64, 0.0f64);
        for ((t, a), b) in truth.iter().zip(flown.values()) {
            // The target: from the plan's first 60 s on, at every output time.
            if (*t as f64 / 1000.0) < RUN_IN_S + 60.0 {
                continue;
            }
            let array = (0..a.s.len()).filter(|&j| a.s[j] >= 1000.0 - 1e-6);
            depth = array.map(|j| (a.r[j][2] - b.r[j][2]).abs()).fold(depth, f64::max);
            tension = tension.max((a.tension[0] - b.tension[0]).abs() / a.tension[0]);
        }
        eprintln!("{log}: the array's depths within {depth:.2} m, the tow tension within {:.2} %", 100.0 * tension);
        assert!(depth < 1.0, "{log}: {depth} m");
        assert!(tension < 0.02, "{log}: {tension}");
    }
}

#[test]
fn a_bad_log_is_refused_with_its_line_and_a_bad_sentence_skipped_with_a_warning() {
    let dir = common::Scratch::new("navlog-bad");
    let text = std::fs::read_to_string(problems().join("logs/line-turn.nmea")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let scene_with = |file: &str| {
        let mut s = Scene::from_file(problems().join("line-turn-log-nmea.json")).unwrap();
        s.tow_point.log.as_mut().unwrap().file = dir.join(file).display().to_string();
        s
    };
    // A sentence's checksum broken: skipped, said with its line.
    let mut broken: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    // Four sentences a second (RMC, GGA, VTG, HDT): line 6 is the second second's GGA.
    assert!(lines[5].starts_with("$GPGGA"), "{}", lines[5]);
    broken[5] = broken[5].replacen("5729", "5728", 1);
    std::fs::write(dir.join("checksum.nmea"), broken.join("\n")).unwrap();
    let w = scene_with("checksum.nmea").build().unwrap().warnings;
    assert!(w.iter().any(|w| w.contains("line 6") && w.contains("checksum")), "{w:?}");
    // Two fixes swapped: refused, naming the line.
    let mut swapped: Vec<&str> = lines.clone();
    swapped.swap(4, 8);
    swapped.swap(5, 9);
    std::fs::write(dir.join("swapped.nmea"), swapped.join("\n")).unwrap();
    let e = scene_with("swapped.nmea").build().unwrap_err();
    assert_eq!(e.path(), "tow_point.log.file");
    assert!(e.to_string().contains("back in time"), "{e}");
    // A gap of five minutes.
    let gap: Vec<&str> = lines[..300].iter().chain(&lines[1200..]).copied().collect();
    std::fs::write(dir.join("gap.nmea"), gap.join("\n")).unwrap();
    let e = scene_with("gap.nmea").build().unwrap_err();
    assert!(e.to_string().contains("gap"), "{e}");
    // Shorter than the run.
    std::fs::write(dir.join("short.nmea"), lines[..600].join("\n")).unwrap();
    assert_eq!(scene_with("short.nmea").build().unwrap_err().path(), "discretisation.duration_s");
    // No format to go by.
    std::fs::write(dir.join("log.bin"), "").unwrap();
    assert_eq!(scene_with("log.bin").build().unwrap_err().path(), "tow_point.log.format");
}

/// A log's replay writes the array's track in latitude and longitude: the tow point starts at
/// the log's first fix (on the line, before the plan's start at the origin), the array trails
/// it by about a cable's length.
#[test]
fn a_replay_writes_the_arrays_track_on_the_chart() {
    let dir = common::Scratch::new("navlog-track");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_towcable"))
        .args(["-q", "simulate"])
        .arg(problems().join("line-turn-log-gpx.json"))
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.join("array_track.csv")).unwrap();
    let first: Vec<f64> = csv.lines().nth(1).unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    let origin = towcable::plan::export::Origin::at(57.5, 1.25);
    let (tx, ty) = origin.to_xy(first[1], first[2]);
    let (_, ay) = origin.to_xy(first[3], first[4]);
    let knots = Scene::from_file(problems().join("line-turn-log-check.json")).unwrap().tow_point.knots.unwrap();
    let start = (tx - knots[0].x_m).hypot(ty - knots[0].y_m);
    assert!(start < 10.0, "the tow point starts {start} m from the log's first fix");
    let behind = ty - ay;
    assert!(behind > 900.0 && behind < 1300.0, "the array {behind} m behind");
    let gj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("array_track.geojson")).unwrap()).unwrap();
    assert_eq!(gj["features"].as_array().unwrap().len(), 3);
    assert_eq!(csv.lines().count() - 1, 23, "a row per output time");
}

/// An antenna 20 m forward of the tow point and 5 m to starboard: its fixes and their
/// velocities (the offset turning with the vessel) taken off give the tow point's track back,
/// as near as the tow point's own fixes do; taken as the tow point's, the same fixes are
/// metres off.
#[test]
fn the_antennas_offset_is_taken_off_its_fixes_and_their_velocities() {
    use towcable::motion::TowMotion;
    let dir = common::Scratch::new("navlog-antenna");
    let check = Scene::from_file(problems().join("line-turn-log-check.json")).unwrap();
    let path = check.knot_path().unwrap();
    let origin = towcable::plan::export::Origin::at(57.5, 1.25);
    // Noise-free fixes at 1 Hz of a point `forward` and `starboard` of the tow point.
    let log = |name: &str, forward: f64, starboard: f64| {
        let mut csv = String::from("t_s,lat_deg,lon_deg,speed_m_s,course_deg\n");
        for k in 0..=1500 {
            let s = path.state(k as f64);
            let (h, r) = (s.heading_deg.to_radians(), s.turn_rate_deg_s.to_radians());
            let (d, n) = ([h.sin(), h.cos()], [h.cos(), -h.sin()]);
            let at = |i: usize| [s.x, s.y][i] + forward * d[i] + starboard * n[i];
            let v = |i: usize| [s.vx, s.vy][i] + forward * r * n[i] - starboard * r * d[i];
            let (lat, lon) = origin.to_lat_lon(at(0), at(1));
            let course = v(0).atan2(v(1)).to_degrees().rem_euclid(360.0);
            csv.push_str(&format!("{k},{lat:.9},{lon:.9},{:.4},{course:.3}\n", v(0).hypot(v(1))));
        }
        std::fs::write(dir.join(name), csv).unwrap();
    };
    log("tow.csv", 0.0, 0.0);
    log("antenna.csv", 20.0, 5.0);
    // The largest position and velocity differences from the planned track.
    let replay = |file: &str, offset: Option<[f64; 2]>| {
        let mut s = Scene::from_file(problems().join("line-turn-log-gpx.json")).unwrap();
        let log = s.tow_point.log.as_mut().unwrap();
        log.file = dir.join(file).display().to_string();
        log.antenna_offset_m = offset;
        let motion = s.build().unwrap().motion;
        let (mut position, mut velocity) = (0.0f64, 0.0f64);
        for k in 0..=1400 {
            let (a, b) = (motion.state(k as f64), path.state(k as f64));
            position = position.max((a.x - b.x).hypot(a.y - b.y));
            velocity = velocity.max((a.vx - b.vx).hypot(a.vy - b.vy));
        }
        (position, velocity)
    };
    let own = replay("tow.csv", None);
    let off = replay("antenna.csv", Some([20.0, 5.0]));
    eprintln!(
        "the tow point's own fixes: within {:.3} m and {:.4} m/s; the antenna's, taken off: {:.3} m and {:.4} m/s",
        own.0, own.1, off.0, off.1
    );
    assert!(off.0 < own.0 + 0.3 && off.1 < own.1 + 0.005, "{off:?} against {own:?}");
    let (position, _) = replay("antenna.csv", None);
    assert!(position > 15.0, "{position} m");
}
