//! A navigation log's replay against the check it was made from: the largest differences in the
//! array's depths and in the tow tension between the two runs, at every output time from a
//! given one.
//!
//!     cargo run --release --example log_replay -- LOG_SCENE CHECK_SCENE FROM_S [LOG_FILE]
//!
//! LOG_FILE, if given, replaces the log scene's `tow_point.log.file` (e.g. a log made by
//! `nav_log` with another `--seed`).

use towcable::sim::{self, Shape};
use towcable::Scene;

fn shapes(scene: &Scene) -> Result<Vec<Shape>, Box<dyn std::error::Error>> {
    let setup = scene.build()?;
    let run = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
    if run.status != sim::Status::Completed {
        return Err(
            format!("the run did not complete: {}", run.failure.map_or(String::new(), |f| f.to_string())).into()
        );
    }
    Ok(run.shapes)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (log_scene, check_scene, from) = match args.as_slice() {
        [a, b, c] | [a, b, c, _] => (a, b, c.parse::<f64>()?),
        _ => return Err("usage: log_replay LOG_SCENE CHECK_SCENE FROM_S [LOG_FILE]".into()),
    };
    let mut log = Scene::from_file(log_scene)?;
    if let (Some(file), Some(spec)) = (args.get(3), log.tow_point.log.as_mut()) {
        spec.file = std::fs::canonicalize(file)?.display().to_string();
    }
    let (flown, truth) = (shapes(&log)?, shapes(&Scene::from_file(check_scene)?)?);
    let array_start: f64 = log.cable.sections.iter().rev().skip(1).map(|s| s.length_m).sum();
    let (mut depth, mut tension) = (0.0f64, 0.0f64);
    for (a, b) in truth.iter().zip(&flown).filter(|(a, _)| a.t >= from - 1e-6) {
        let array = (0..a.s.len()).filter(|&j| a.s[j] >= array_start - 1e-6);
        depth = array.map(|j| (a.r[j][2] - b.r[j][2]).abs()).fold(depth, f64::max);
        tension = tension.max((a.tension[0] - b.tension[0]).abs() / a.tension[0]);
    }
    println!("from {from} s: the array's depths within {depth:.2} m, the tow tension within {:.2} %", 100.0 * tension);
    Ok(())
}
