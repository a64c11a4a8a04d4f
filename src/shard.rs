//! One machine's share of a job split over many: `--shard i/n` for the ensemble and the sweep
//! alike, i counted from 1 (as a Slurm job array's `--array=1-n` numbers its tasks).
//!
//! Shard i of n takes the items `i - 1, i - 1 + n, i - 1 + 2n, ...`, so shards stay balanced
//! whatever the items cost in order. Each shard writes a directory of its own (a task of a job
//! array never shares one), and the command's `merge` joins the directories.

use serde::Serialize;

/// Which share of the items one machine takes: items `index - 1, index - 1 + count, ...`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Shard {
    /// From 1.
    pub index: usize,
    /// Shards in all.
    pub count: usize,
}

/// A `--shard` that is not `i/n` with `1 <= i <= n`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--shard `{given}`: {reason}")]
pub struct ShardError {
    /// What was given.
    pub given: String,
    /// Why it was refused, and the form to use.
    pub reason: String,
}

impl Shard {
    /// The whole job, unsplit.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `i/n` (1 <= i <= n). `0/n`, the sweep's form before shards counted from 1, is
    /// refused naming the new one.
    pub fn parse(s: &str) -> Result<Self, ShardError> {
        let bad = |reason: String| ShardError { given: s.to_string(), reason };
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected i/n, the i-th of n shares counted from 1, as 1/4 to 4/4".into()))?;
        let whole =
            |w: &str| w.trim().parse::<usize>().map_err(|_| bad(format!("`{}` is not a whole number", w.trim())));
        let (index, count) = (whole(i)?, whole(n)?);
        if count == 0 {
            return Err(bad("there must be at least one shard (n >= 1)".into()));
        }
        if index == 0 {
            return Err(bad(format!(
                "shards count from 1: use 1/{count} to {count}/{count} (`study sweep` counted from 0 before; its 0/{count} is now 1/{count})"
            )));
        }
        if index > count {
            return Err(bad(format!("shard {index} of {count} does not exist: i runs from 1 to {count}")));
        }
        Ok(Self { index, count })
    }

    /// Whether item `k` (from 0) belongs to this shard.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }

    /// The shard that owns item `k` (from 0), in a split into `count`.
    pub fn of(k: usize, count: usize) -> Self {
        Self { index: k % count + 1, count }
    }

    /// This shard's item indices out of `items`.
    pub fn runs(&self, items: usize) -> Vec<usize> {
        (self.index - 1..items).step_by(self.count).collect()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::Shard;

    #[test]
    fn shards_count_from_one_and_split_the_items_between_them() {
        assert_eq!(Shard::parse("2/5"), Ok(Shard { index: 2, count: 5 }));
        assert_eq!(Shard::parse(" 1 / 1 "), Ok(Shard::WHOLE));
        for bad in ["0/3", "4/3", "x", "1/0", "1/x", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let zero = Shard::parse("0/4").unwrap_err().to_string();
        assert!(zero.contains("1/4 to 4/4") && zero.starts_with("--shard `0/4`"), "{zero}");
        let mut all: Vec<usize> = (1..=3).flat_map(|i| Shard { index: i, count: 3 }.runs(10)).collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        for k in 0..10 {
            assert!(Shard::of(k, 3).owns(k));
            assert_eq!((1..=3).filter(|&i| Shard { index: i, count: 3 }.owns(k)).count(), 1);
        }
    }
}
