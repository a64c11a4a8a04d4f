//! `towcable study sweep`: the reduced model against the complete one over a grid of tow
//! speed and turn rate, as a map of where its depth error exceeds the tolerance.
//!
//! Each point replaces the scene's maneuver by a steady tow at the speed for 60 s, a 180
//! degree starboard turn at the rate, and a cable length's worth of straight tow after it,
//! and runs the reduced and the complete model on the scene's grid. A sweep too large for one
//! machine splits into shards (`--shard i/n`, i from 1: every n-th point from the i-th, see
//! [`Shard`]), each writing its own CSV into its own directory, and [`merge`] joins them: a
//! batch scheduler's job array can spread it.

use std::path::PathBuf;
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use super::reduced::{compare, record, Tolerance};
use super::{build, EffectSet};
use crate::model::Effect;
use crate::motion::{Leg, LegPath, VesselState};
use crate::scene::{Maneuver, Overrides, Scene, SceneError, Setup};
use crate::shard::Shard;

/// One point of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepPoint {
    /// Index in the full grid (speed-major).
    pub index: usize,
    /// Tow speed, m/s.
    pub speed_m_s: f64,
    /// Turn rate, deg/s.
    pub turn_rate_deg_s: f64,
    /// Largest depth difference, reduced against complete, m.
    pub depth_m: f64,
    /// Largest tension difference, % of the complete model's largest tension.
    pub tension_pct: f64,
    /// Wall time of the reduced run, s.
    pub reduced_wall_time_s: f64,
    /// Wall time of the complete run, s.
    pub full_wall_time_s: f64,
    /// Beyond a tolerance, or the reduced run did not complete.
    pub exceeds: bool,
    /// `completed`, or the failure of either run.
    pub status: String,
}

/// A sweep point's maneuver: from the scene's start (its position and heading) at `speed`,
/// a minute straight, a half turn to starboard at `rate` deg/s, then a straight as long as
/// the cable takes to pass the turn.
fn point_maneuver(scene: &Scene, speed: f64, rate: f64) -> Result<Maneuver, SceneError> {
    let (x, y, heading) = scene.tow_point.start.as_ref().map_or((0.0, 0.0, 0.0), |s| (s.x_m, s.y_m, s.heading_deg));
    for (path, v) in [("tow_point.start.x_m", x), ("tow_point.start.y_m", y), ("tow_point.start.heading_deg", heading)]
    {
        if !v.is_finite() {
            return Err(SceneError::Invalid { path: path.into(), reason: format!("must be finite (got {v})") });
        }
    }
    let length: f64 = scene.cable.sections.iter().map(|c| c.length_m).sum();
    let settle = length / speed;
    let start =
        VesselState { x, y, vx: 0.0, vy: 0.0, heading_deg: heading, speed, turn_rate_deg_s: 0.0, heave: 0.0, vz: 0.0 };
    let legs = [
        Leg::Hold { duration: 60.0 },
        Leg::Turn { rate_deg_s: rate, duration: 180.0 / rate },
        Leg::Hold { duration: settle },
    ];
    Ok(Maneuver { motion: Arc::new(LegPath::new(start, &legs)), duration_s: 60.0 + 180.0 / rate + settle })
}

/// A sweep point's run with `effects`.
fn point_setup(scene: &Scene, maneuver: &Maneuver, effects: &[Effect]) -> Result<Setup, SceneError> {
    build(scene, effects, Overrides { maneuver: Some(maneuver.clone()), ..Default::default() })
}

/// Runs the points of the grid that belong to `shard` (all for [`Shard::WHOLE`]), in parallel.
pub fn run_sweep(
    scene: &Scene,
    speeds: &[f64],
    rates: &[f64],
    tol: Tolerance,
    shard: Shard,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<SweepPoint>, SceneError> {
    tol.validate()?;
    let bad =
        |path: &str, v: f64| SceneError::Invalid { path: path.into(), reason: format!("must be positive (got {v})") };
    if let Some(v) = speeds.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(bad("speeds", *v));
    }
    if let Some(v) = rates.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(bad("rates", *v));
    }
    let mut points = Vec::new();
    for (a, &v) in speeds.iter().enumerate() {
        for (b, &r) in rates.iter().enumerate() {
            let index = a * rates.len() + b;
            if shard.owns(index) {
                points.push((index, v, r));
            }
        }
    }
    let (reduced, full) = (EffectSet::reduced(), EffectSet::all());
    // Every point is built before anything runs.
    let setups = points
        .iter()
        .map(|&(_, v, r)| {
            let m = point_maneuver(scene, v, r)?;
            Ok((point_setup(scene, &m, &reduced.effects)?, point_setup(scene, &m, &full.effects)?))
        })
        .collect::<Result<Vec<_>, SceneError>>()?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = points.len();
    Ok(points
        .par_iter()
        .zip(&setups)
        .map(|(&(index, v, r), (reduced_setup, full_setup))| {
            let a = record(reduced_setup);
            let b = record(full_setup);
            let c = compare("reduced vs all", &a, &b, tol, &[]);
            let status = match (&a.result.failure, &b.result.failure) {
                (None, None) => "completed".to_string(),
                (Some(f), _) => format!("reduced failed {f}"),
                (None, Some(f)) => format!("complete failed {f}"),
            };
            progress(done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1, total);
            SweepPoint {
                index,
                speed_m_s: v,
                turn_rate_deg_s: r,
                depth_m: c.depth.value,
                tension_pct: c.tension.value,
                reduced_wall_time_s: a.result.wall_time_s,
                full_wall_time_s: b.result.wall_time_s,
                // A reduced run that stops (slack) is no answer: beyond any tolerance.
                exceeds: c.exceeds || a.result.failure.is_some(),
                status,
            }
        })
        .collect())
}

const HEADER: &str =
    "index,speed_m_s,turn_rate_deg_s,depth_m,tension_pct,reduced_wall_time_s,full_wall_time_s,exceeds,status";

/// Points as CSV, in index order.
pub fn csv(points: &[SweepPoint]) -> String {
    let mut p = points.to_vec();
    p.sort_by_key(|x| x.index);
    let mut out = format!("{HEADER}\n");
    for x in &p {
        out.push_str(&format!(
            "{},{},{},{:.6e},{:.6e},{:.4},{:.4},{},\"{}\"\n",
            x.index,
            x.speed_m_s,
            x.turn_rate_deg_s,
            x.depth_m,
            x.tension_pct,
            x.reduced_wall_time_s,
            x.full_wall_time_s,
            x.exceeds,
            x.status.replace('"', "'")
        ));
    }
    out
}

/// Why sweep shards could not be read back or joined; each names the file and the fault.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// A file or directory that cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file or directory.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
    /// A CSV file whose header is not a sweep's.
    #[error("{file}: not a sweep shard (its header differs)")]
    NotShard {
        /// The file.
        file: String,
    },
    /// A row that is not a sweep point.
    #[error("{file} line {line}: {fault}")]
    Row {
        /// The file.
        file: String,
        /// The line, counted from 1 with the header.
        line: usize,
        /// What is wrong with it.
        fault: String,
    },
    /// A shard file of the old layout, counted from 0.
    #[error("{file}: shard 0 was written when the sweep counted shards from 0; shards now count from 1 (--shard 1/{count} to {count}/{count}): re-run the shards")]
    CountedFromZero {
        /// The file.
        file: String,
        /// Its split.
        count: usize,
    },
    /// No shard file at all.
    #[error("no sweep-i-of-n.csv shard files in {dirs}")]
    NoShards {
        /// The directories looked in.
        dirs: String,
    },
    /// Shards of different splits.
    #[error("shard files of different splits (n) in one sweep")]
    MixedSplits,
    /// A shard index beyond its split.
    #[error("{file}: shard {index} of {count} does not exist")]
    NoSuchShard {
        /// The file.
        file: String,
        /// Its index.
        index: usize,
        /// Its split.
        count: usize,
    },
    /// Shards not found.
    #[error("missing shards [{missing}] of {count}")]
    Missing {
        /// Their indices.
        missing: String,
        /// The split.
        count: usize,
    },
    /// A point in a shard that does not own it.
    #[error(
        "{file} holds point {point} of shard {owner} of {count}, not of shard {index}: a renamed or misplaced shard"
    )]
    Misplaced {
        /// The file.
        file: String,
        /// The point's index.
        point: usize,
        /// The shard that owns it.
        owner: usize,
        /// The split.
        count: usize,
        /// The shard the file claims to be.
        index: usize,
    },
    /// Shards of different grids (or settings).
    #[error("the shards hold {points} points with {speeds} speeds and {rates} rates: shards of different grids (or settings) do not make one sweep")]
    MixedGrids {
        /// Points found.
        points: usize,
        /// Distinct speeds among them.
        speeds: usize,
        /// Distinct turn rates among them.
        rates: usize,
    },
    /// A point off the grid of the others.
    #[error("point {point} is at {speed_m_s} m/s and {turn_rate_deg_s} deg/s, off the grid of the others: shards of different grids")]
    OffGrid {
        /// The point's index.
        point: usize,
        /// Its speed.
        speed_m_s: f64,
        /// Its turn rate.
        turn_rate_deg_s: f64,
    },
    /// A point in two files.
    #[error("point {point} is in both {first} and {second}: a duplicate shard")]
    Duplicate {
        /// The point's index.
        point: usize,
        /// The file read first.
        first: String,
        /// The file read second.
        second: String,
    },
}

/// Reads points back from [`csv()`].
pub fn parse_csv(text: &str, name: &str) -> Result<Vec<SweepPoint>, MergeError> {
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err(MergeError::NotShard { file: name.into() });
    }
    lines
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            let row = |fault: String| MergeError::Row { file: name.into(), line: i + 2, fault };
            let (head, status) = l.split_once(",\"").ok_or_else(|| row("no status".into()))?;
            let f: Vec<&str> = head.split(',').collect();
            let num = |k: usize| -> Result<f64, MergeError> {
                f.get(k).and_then(|v| v.parse().ok()).ok_or_else(|| row(format!("field {} is not a number", k + 1)))
            };
            if f.len() != 8 {
                return Err(row("expected 9 fields".into()));
            }
            Ok(SweepPoint {
                index: num(0)? as usize,
                speed_m_s: num(1)?,
                turn_rate_deg_s: num(2)?,
                depth_m: num(3)?,
                tension_pct: num(4)?,
                reduced_wall_time_s: num(5)?,
                full_wall_time_s: num(6)?,
                exceeds: f[7] == "true",
                status: status.trim_end_matches('"').to_string(),
            })
        })
        .collect()
}

/// The shard file name: `sweep-i-of-n.csv`, i from 1.
pub fn shard_file(shard: Shard) -> String {
    format!("sweep-{}-of-{}.csv", shard.index, shard.count)
}

/// Joins the shard files in `dirs` (each shard's own directory, or one holding them all; all
/// `n` shards must be there, each once) into one point list.
pub fn merge(dirs: &[PathBuf]) -> Result<Vec<SweepPoint>, MergeError> {
    let mut found: Vec<(usize, usize, PathBuf)> = Vec::new();
    for dir in dirs {
        let read = |source| MergeError::Read { path: dir.display().to_string(), source };
        let entries = std::fs::read_dir(dir).map_err(read)?;
        let mut names: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        names.sort();
        for path in names {
            let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            if let Some(rest) = name.strip_prefix("sweep-").and_then(|r| r.strip_suffix(".csv")) {
                if let Some((i, n)) = rest.split_once("-of-") {
                    if let (Ok(i), Ok(n)) = (i.parse::<usize>(), n.parse::<usize>()) {
                        if i == 0 {
                            return Err(MergeError::CountedFromZero { file: path.display().to_string(), count: n });
                        }
                        found.push((i, n, path));
                    }
                }
            }
        }
    }
    let Some(&(_, n, _)) = found.first() else {
        let list: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
        return Err(MergeError::NoShards { dirs: list.join(", ") });
    };
    if found.iter().any(|f| f.1 != n) {
        return Err(MergeError::MixedSplits);
    }
    if let Some(f) = found.iter().find(|f| f.0 > n) {
        return Err(MergeError::NoSuchShard { file: f.2.display().to_string(), index: f.0, count: n });
    }
    let missing: Vec<usize> = (1..=n).filter(|i| !found.iter().any(|f| f.0 == *i)).collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().map(|i| i.to_string()).collect();
        return Err(MergeError::Missing { missing: list.join(", "), count: n });
    }
    let mut points: Vec<SweepPoint> = Vec::new();
    let mut owner: std::collections::BTreeMap<usize, String> = Default::default();
    found.sort_by_key(|f| f.0);
    for (i, _, path) in &found {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| MergeError::Read { path: name.clone(), source })?;
        for p in parse_csv(&text, &name)? {
            // Shard i runs the points whose index is i modulo n: anything else is a renamed or
            // misplaced shard.
            let owns = Shard::of(p.index, n).index;
            if owns != *i {
                return Err(MergeError::Misplaced { file: name, point: p.index, owner: owns, count: n, index: *i });
            }
            if let Some(other) = owner.insert(p.index, name.clone()) {
                return Err(MergeError::Duplicate { point: p.index, first: other, second: name });
            }
            points.push(p);
        }
    }
    points.sort_by_key(|p| p.index);
    // One grid: the points are the speeds x rates of one sweep, index = speed row x rates + rate
    // column, each exactly once.
    let distinct = |f: &dyn Fn(&SweepPoint) -> f64| {
        let mut v: Vec<f64> = points.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    let (ns, nr) = (distinct(&|p| p.speed_m_s), distinct(&|p| p.turn_rate_deg_s));
    if points.len() != ns * nr || points.iter().enumerate().any(|(k, p)| p.index != k) {
        return Err(MergeError::MixedGrids { points: points.len(), speeds: ns, rates: nr });
    }
    for p in &points {
        let (row, col) = (&points[(p.index / nr) * nr], &points[p.index % nr]);
        if p.speed_m_s != row.speed_m_s || p.turn_rate_deg_s != col.turn_rate_deg_s {
            return Err(MergeError::OffGrid {
                point: p.index,
                speed_m_s: p.speed_m_s,
                turn_rate_deg_s: p.turn_rate_deg_s,
            });
        }
    }
    Ok(points)
}

/// The map: one cell per point (turn rate across, speed up), coloured by the depth error
/// against the tolerance (red beyond it), the value written in each cell.
pub fn svg(points: &[SweepPoint], tol: f64) -> String {
    let mut speeds: Vec<f64> = points.iter().map(|p| p.speed_m_s).collect();
    let mut rates: Vec<f64> = points.iter().map(|p| p.turn_rate_deg_s).collect();
    for v in [&mut speeds, &mut rates] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let (cw, ch, ml, mt) = (90.0, 50.0, 90.0, 60.0);
    let (w, h) = (ml + cw * rates.len() as f64 + 30.0, mt + ch * speeds.len() as f64 + 60.0);
    let mut out = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="{w}" height="{h}" fill="white"/>"#
    );
    out.push_str(&format!(
        r#"<text x="{ml}" y="24" font-size="14" font-weight="bold">Reduced model's largest depth error (m); red: beyond {tol} m; dark red: the reduced run stops (slack); grey: the complete run failed</text>"#
    ));
    for p in points {
        let (Some(i), Some(j)) =
            (rates.iter().position(|r| *r == p.turn_rate_deg_s), speeds.iter().position(|s| *s == p.speed_m_s))
        else {
            continue;
        };
        let x = ml + cw * i as f64;
        let y = mt + ch * (speeds.len() - 1 - j) as f64;
        // Shade by the error relative to the tolerance: pale within it, red beyond.
        let f = (p.depth_m / tol).clamp(0.0, 4.0) / 4.0;
        let reduced_stops = p.status.starts_with("reduced failed");
        let colour = if reduced_stops {
            "rgb(180,0,0)".to_string()
        } else if !p.status.starts_with("completed") {
            "#bbbbbb".to_string()
        } else if p.exceeds {
            format!("rgb(255,{},{})", (200.0 * (1.0 - f)) as u8, (200.0 * (1.0 - f)) as u8)
        } else {
            format!("rgb({},{},255)", (230.0 - 120.0 * f) as u8, (240.0 - 60.0 * f) as u8)
        };
        out.push_str(&format!(
            r##"<rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="{colour}" stroke="#fff"/><text x="{}" y="{}" text-anchor="middle"{}>{}</text>"##,
            x + cw / 2.0,
            y + ch / 2.0 + 4.0,
            if reduced_stops { r#" fill="white""# } else { "" },
            if reduced_stops { "slack: stops".to_string() } else { format!("{:.2}", p.depth_m) }
        ));
    }
    for (i, r) in rates.iter().enumerate() {
        out.push_str(&format!(
            r#"<text x="{}" y="{}" text-anchor="middle">{r}</text>"#,
            ml + cw * (i as f64 + 0.5),
            mt + ch * speeds.len() as f64 + 16.0
        ));
    }
    out.push_str(&format!(
        r#"<text x="{}" y="{}" text-anchor="middle">turn rate (deg/s)</text>"#,
        ml + cw * rates.len() as f64 / 2.0,
        mt + ch * speeds.len() as f64 + 40.0
    ));
    for (j, s) in speeds.iter().enumerate() {
        out.push_str(&format!(
            r#"<text x="{}" y="{}" text-anchor="end">{s}</text>"#,
            ml - 8.0,
            mt + ch * (speeds.len() - 1 - j) as f64 + ch / 2.0 + 4.0
        ));
    }
    out.push_str(&format!(
        r#"<text transform="translate(20,{}) rotate(-90)" text-anchor="middle">tow speed (m/s)</text></svg>"#,
        mt + ch * speeds.len() as f64 / 2.0
    ));
    out.push('\n');
    out
}
