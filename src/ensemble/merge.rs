//! Joining an ensemble's shards (each `towcable ensemble --shard i/n` directory) into the whole
//! ensemble: the same problem, plan, seed and size, every shard present once, the rows in run
//! order and the summary recomputed from them.

use std::path::{Path, PathBuf};

use super::EnsembleSummary;

/// Why shards could not be joined; each names the directory or file at fault.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// A shard's file that cannot be read or parsed.
    #[error("{path}: {reason}")]
    Unreadable {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// A shard of another ensemble.
    #[error("{dir}: another ensemble: its {field} is {theirs}, {first} has {ours}")]
    OtherEnsemble {
        /// The shard's directory.
        dir: String,
        /// The field that differs.
        field: &'static str,
        /// Its value there.
        theirs: String,
        /// The first shard's directory.
        first: String,
        /// Its value in the first shard.
        ours: String,
    },
    /// A shard of another split.
    #[error("{dir}: a shard of {count}, the others are of {others}")]
    OtherSplit {
        /// The shard's directory.
        dir: String,
        /// Its split.
        count: usize,
        /// The others' split.
        others: usize,
    },
    /// A shard given twice.
    #[error("{dir}: shard {index}/{count} again (also {other})")]
    Twice {
        /// The second directory.
        dir: String,
        /// The shard's index.
        index: usize,
        /// Its split.
        count: usize,
        /// The first directory.
        other: String,
    },
    /// Shards not given.
    #[error("merge: missing shard(s) {0}")]
    Missing(String),
    /// No shard given.
    #[error("merge: no shards")]
    NoShards,
    /// Rows missing or doubled.
    #[error("merge: the shards hold {held} runs, not each of the ensemble's {want} once")]
    Runs {
        /// Rows found.
        held: usize,
        /// Runs in the ensemble.
        want: usize,
    },
    /// An ensemble.csv of another layout.
    #[error("merge: ensemble.csv lacks passed, failed, miss or straight_holds")]
    Columns,
}

/// The whole ensemble joined from its shards.
pub struct Merged {
    /// ensemble.csv's header.
    pub header: csv::StringRecord,
    /// Its rows in run order, each with its run number.
    pub rows: Rows,
    /// The first shard's ensemble.json (problem, plan, seed, size, uncertainty).
    pub meta: serde_json::Value,
    /// Shards joined.
    pub count: usize,
    /// The summary of all the rows.
    pub summary: EnsembleSummary,
}

/// The fields every shard of one ensemble shares.
const SAME: [&str; 5] = ["problem_digest", "plan_digest", "seed", "ensemble_runs", "closed_loop"];

/// Rows of ensemble.csv, each with its run number.
type Rows = Vec<(usize, csv::StringRecord)>;

/// Reads one shard directory: its ensemble.json, its CSV header and its rows.
fn read_shard(dir: &Path) -> Result<(serde_json::Value, csv::StringRecord, Rows), MergeError> {
    let path = dir.join("ensemble.json");
    let unreadable = |p: &Path, reason: String| MergeError::Unreadable { path: p.display().to_string(), reason };
    let meta: serde_json::Value = std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        .map_err(|e| unreadable(&path, e))?;
    let csv_path = dir.join("ensemble.csv");
    let mut rd = csv::Reader::from_path(&csv_path).map_err(|e| unreadable(&csv_path, e.to_string()))?;
    let header = rd.headers().map_err(|e| unreadable(&csv_path, e.to_string()))?.clone();
    let mut rows = Vec::new();
    for r in rd.records() {
        let r = r.map_err(|e| unreadable(&csv_path, e.to_string()))?;
        rows.push((r.get(0).and_then(|v| v.parse().ok()).unwrap_or(usize::MAX), r));
    }
    Ok((meta, header, rows))
}

/// Joins the shard directories `shards` (in any order).
pub fn merge(shards: &[PathBuf]) -> Result<Merged, MergeError> {
    let mut origin: Option<(PathBuf, serde_json::Value)> = None;
    let mut seen: Vec<(usize, PathBuf)> = Vec::new();
    let mut count = 0;
    let mut header: Option<csv::StringRecord> = None;
    let mut rows: Rows = Vec::new();
    for dir in shards {
        let (meta, h, shard_rows) = read_shard(dir)?;
        if meta["interrupted"] == true {
            return Err(MergeError::Unreadable {
                path: dir.join("ensemble.json").display().to_string(),
                reason: "the shard was interrupted before all its runs were made: run it again".into(),
            });
        }
        // The files' contents decide, not their paths (shards may run from other directories).
        if let Some((first, m)) = &origin {
            for field in SAME {
                if m[field] != meta[field] {
                    return Err(MergeError::OtherEnsemble {
                        dir: dir.display().to_string(),
                        field,
                        theirs: meta[field].to_string(),
                        first: first.display().to_string(),
                        ours: m[field].to_string(),
                    });
                }
            }
        }
        let (index, n) = (
            meta["shard"]["index"].as_u64().unwrap_or(0) as usize,
            meta["shard"]["count"].as_u64().unwrap_or(0) as usize,
        );
        if count != 0 && n != count {
            return Err(MergeError::OtherSplit { dir: dir.display().to_string(), count: n, others: count });
        }
        count = n;
        if let Some((_, other)) = seen.iter().find(|(i, _)| *i == index) {
            let other = other.display().to_string();
            return Err(MergeError::Twice { dir: dir.display().to_string(), index, count: n, other });
        }
        seen.push((index, dir.clone()));
        rows.extend(shard_rows);
        header.get_or_insert(h);
        origin.get_or_insert((dir.clone(), meta));
    }
    let missing: Vec<String> =
        (1..=count).filter(|i| !seen.iter().any(|(s, _)| s == i)).map(|i| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing(missing.join(", ")));
    }
    let (Some((_, meta)), Some(header)) = (origin, header) else {
        return Err(MergeError::NoShards);
    };
    rows.sort_by_key(|r| r.0);
    let want = meta["ensemble_runs"].as_u64().unwrap_or(0) as usize;
    if rows.len() != want || rows.windows(2).any(|w| w[0].0 == w[1].0) {
        return Err(MergeError::Runs { held: rows.len(), want });
    }
    let summary = summary_of(&header, &rows)?;
    Ok(Merged { header, rows, meta, count, summary })
}

/// The summary of an ensemble's rows, from their pass, failure and miss columns.
fn summary_of(header: &csv::StringRecord, rows: &[(usize, csv::StringRecord)]) -> Result<EnsembleSummary, MergeError> {
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(cp), Some(cf), Some(cm), Some(cs)) = (col("passed"), col("failed"), col("miss"), col("straight_holds"))
    else {
        return Err(MergeError::Columns);
    };
    let passed = rows.iter().filter(|(_, r)| r.get(cp) == Some("true")).count();
    let holds = |r: &csv::StringRecord| r.get(cs) == Some("true");
    let holding = rows.iter().filter(|(_, r)| holds(r)).count();
    let passed_holding = rows.iter().filter(|(_, r)| holds(r) && r.get(cp) == Some("true")).count();
    let worst = rows.iter().filter(|(_, r)| r.get(cp) != Some("true")).max_by(|a, b| {
        let m = |r: &csv::StringRecord| r.get(cm).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::INFINITY);
        m(&a.1).total_cmp(&m(&b.1))
    });
    // A closed-loop ensemble's own columns; `replans_kept` may be missing (a shard written
    // before it was a column), its count then unknown.
    let [a, b, c, d, e, f, g, h, kept] = super::ClosedLoopRun::NAMES.map(col);
    let closed: Vec<super::ClosedLoopRun> = match [a, b, c, d, e, f, g, h] {
        [Some(a), Some(b), Some(c), Some(d), Some(e), Some(f), Some(g), Some(h)] => rows
            .iter()
            .map(|(_, r)| {
                let v = |i: usize| r.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(f64::NAN);
                super::ClosedLoopRun {
                    replans: v(a) as usize,
                    replans_taken: v(b) as usize,
                    replans_kept: kept.map(v).filter(|k| k.is_finite()).map(|k| k as usize),
                    replan_wall_median_s: v(c),
                    replan_wall_max_s: v(d),
                    largest_current_error_m_s: v(e),
                    largest_drag_error: v(f),
                    maneuver_time_s: v(g),
                    settled_s: v(h),
                }
            })
            .collect(),
        _ => Vec::new(),
    };
    let summary = EnsembleSummary::new(
        rows.len(),
        passed,
        [holding, passed_holding],
        worst.map(|w| {
            let constraint = w.1.get(cf).and_then(|c| serde_json::from_value(serde_json::Value::String(c.into())).ok());
            (w.0, constraint, w.1.get(cm).and_then(|m| m.parse().ok()))
        }),
    );
    Ok(EnsembleSummary { closed_loop: super::ClosedLoopSummary::of(&closed), ..summary })
}

impl Merged {
    /// Writes the joined ensemble.csv.
    pub fn write_csv(&self, path: &Path) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_path(path)?;
        w.write_record(&self.header)?;
        for (_, r) in &self.rows {
            w.write_record(r)?;
        }
        w.flush()?;
        Ok(())
    }

    /// Where the joined runs came from, for ensemble.json: the first shard's problem, plan,
    /// seed, size and uncertainty, as one shard of one.
    pub fn origin(&self) -> serde_json::Value {
        let meta = &self.meta;
        serde_json::json!({
            "problem": meta["problem"],
            "plan": meta["plan"],
            "problem_digest": meta["problem_digest"],
            "plan_digest": meta["plan_digest"],
            "seed": meta["seed"],
            "ensemble_runs": meta["ensemble_runs"],
            "shard": {"index": 1, "count": 1},
            "merged_shards": self.count,
            "uncertainty": meta["uncertainty"],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two closed-loop rows under `names` (the closed loop's columns after the judged ones).
    fn summary(names: &[&str], closed: [&[&str]; 2]) -> EnsembleSummary {
        let mut head = vec!["passed", "failed", "miss", "straight_holds"];
        head.extend(names);
        let header = csv::StringRecord::from(head);
        let rows: Vec<(usize, csv::StringRecord)> = closed
            .iter()
            .enumerate()
            .map(|(run, c)| {
                let mut r = vec!["true", "", "-1", "true"];
                r.extend(c.iter());
                (run, csv::StringRecord::from(r))
            })
            .collect();
        summary_of(&header, &rows).unwrap()
    }

    #[test]
    fn kept_replans_are_summed_and_unknown_in_a_shard_without_their_column() {
        let names = super::super::ClosedLoopRun::NAMES;
        let row_a: [&str; 9] = ["10", "4", "0.05", "0.9", "0.01", "0.02", "1200", "1500", "5"];
        let row_b: [&str; 9] = ["8", "2", "0.05", "0.8", "0.01", "0.02", "1210", "", "6"];
        let now = summary(&names, [&row_a, &row_b]).closed_loop.unwrap();
        assert_eq!((now.replans, now.replans_taken, now.replans_kept), (18, 6, Some(11)));
        assert_eq!(now.unsettled_runs, 1);
        // A shard written before `replans_kept` was a column: the rest as before, its count unknown.
        let old = summary(&names[..8], [&row_a[..8], &row_b[..8]]).closed_loop.unwrap();
        assert_eq!((old.replans, old.replans_taken, old.replans_kept), (18, 6, None));
        assert_eq!(old.median_maneuver_time_s, now.median_maneuver_time_s);
    }
}
