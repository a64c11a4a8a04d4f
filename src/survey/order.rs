//! The `best` order: the lines' order and directions that make the survey shortest.
//!
//! A line change's time (maneuver and transit) depends above all on how far across the next
//! line lies. The turn times are planned, in still water, for the offsets the survey's lines
//! make (up to [`MAX_TABLE`] of them, linear between and beyond); the order is then searched on
//! that table: the lines in turn and every racetrack (each line paired with the one `m` across)
//! as starts, improved by reversing stretches of the order and moving single lines until no
//! move shortens it. Every order has one line change fewer than it has lines, each no faster
//! than the fastest in the table: `(lines - 1) x` that is the lower bound the choice is
//! measured against. The chosen order is then planned in the tide like any other.

use rayon::prelude::*;
use serde::Serialize;

use super::timeline::{turn_between, TurnVerdict};
use super::{axes, dot, Flown, Survey};

/// Most offsets whose turn is planned for the table.
pub const MAX_TABLE: usize = 10;
/// The widest racetrack tried as a start: its partner this many lines across.
const MAX_PARTNER: usize = 20;

/// The turn time (maneuver and transit, s) planned for an offset between lines (m).
#[derive(Clone, Debug, Serialize)]
pub struct TableEntry {
    /// Across from one line to the next, m.
    pub offset_m: f64,
    /// The planned line change, s (maneuver and transit).
    pub turn_s: f64,
    /// Whether its check passed.
    pub verified: bool,
}

/// What the search found.
#[derive(Clone, Debug, Serialize)]
pub struct OrderChoice {
    /// The order chosen.
    pub order: Vec<Flown>,
    /// The table it was chosen on.
    pub table: Vec<TableEntry>,
    /// Its line changes on the table, s.
    pub estimated_turn_s: f64,
    /// The given order's on the same table, s.
    pub given_estimated_turn_s: f64,
    /// No order's line changes take less on the table, s.
    pub lower_bound_turn_s: f64,
}

impl OrderChoice {
    /// How far the choice is above the lower bound, as a fraction of it.
    pub fn gap(&self) -> f64 {
        self.estimated_turn_s / self.lower_bound_turn_s.max(1e-9) - 1.0
    }
}

/// Each line's place across the survey: m to starboard of the first line's heading.
fn across(survey: &Survey) -> Vec<f64> {
    let (_, n) = axes(survey.lines[0].heading_deg());
    survey.lines.iter().map(|l| dot(n, l.a)).collect()
}

/// The table's time for an offset: linear between its entries, and on from the last two.
pub(super) fn time_at(table: &[TableEntry], offset: f64) -> f64 {
    let k = table.partition_point(|e| e.offset_m < offset);
    let (a, b) = match k {
        0 => return table[0].turn_s,
        k if k >= table.len() => match table.len() {
            1 => return table[0].turn_s,
            n => (&table[n - 2], &table[n - 1]),
        },
        k => (&table[k - 1], &table[k]),
    };
    a.turn_s + (b.turn_s - a.turn_s) * (offset - a.offset_m) / (b.offset_m - a.offset_m)
}

/// An order's line changes on the table, s.
fn cost(order: &[usize], x: &[f64], table: &[TableEntry]) -> f64 {
    order.windows(2).map(|w| time_at(table, (x[w[1]] - x[w[0]]).abs())).sum()
}

/// The racetrack with partner `m` lines across: in blocks of `2m`, each line of the first half
/// followed by its partner in the second.
fn racetrack(n: usize, by_place: &[usize], m: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    while start < n {
        let block = (2 * m).min(n - start);
        let half = block.div_ceil(2);
        for i in 0..half {
            out.push(by_place[start + i]);
            if start + half + i < start + block {
                out.push(by_place[start + half + i]);
            }
        }
        start += block;
    }
    out
}

/// Improves `order` by reversing stretches (the changes at their two ends) and moving single
/// lines, until no such move shortens it on `cost`.
pub(super) fn improve_on(mut order: Vec<usize>, cost: &dyn Fn(&[usize]) -> f64) -> Vec<usize> {
    let mut best = cost(&order);
    loop {
        let mut better = false;
        let n = order.len();
        for i in 0..n {
            for j in i + 1..n {
                let mut o = order.clone();
                o[i..=j].reverse();
                let c = cost(&o);
                if c < best - 1e-6 {
                    (order, best, better) = (o, c, true);
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    continue;
                }
                let mut o = order.clone();
                let line = o.remove(i);
                o.insert(j, line);
                let c = cost(&o);
                if c < best - 1e-6 {
                    (order, best, better) = (o, c, true);
                }
            }
        }
        if !better {
            return order;
        }
    }
}

/// [`improve_on`] the table's turn times.
fn improve(order: Vec<usize>, x: &[f64], table: &[TableEntry]) -> Vec<usize> {
    improve_on(order, &|o| cost(o, x, table))
}

/// The orders the searches start from: the lines as listed, by their place across, and every
/// racetrack.
pub(super) fn start_orders(survey: &Survey) -> Vec<Vec<usize>> {
    let x = across(survey);
    let n = x.len();
    let mut by_place: Vec<usize> = (0..n).collect();
    by_place.sort_by(|a, b| x[*a].total_cmp(&x[*b]));
    let mut candidates = vec![(0..n).collect(), by_place.clone()];
    candidates.extend((2..=(n / 2).min(MAX_PARTNER)).map(|m| racetrack(n, &by_place, m)));
    candidates
}

/// The order of `lines` (indices) flown: the first as listed, each after the other way.
pub(super) fn flown(survey: &Survey, lines: &[usize]) -> Vec<Flown> {
    let h0 = survey.lines[lines[0]].heading_deg();
    lines
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let along = crate::angle::signed_deg(survey.lines[i].heading_deg() - h0).abs() < 90.0;
            Flown { line: i, reversed: along == (k % 2 == 1) }
        })
        .collect()
}

/// Plans the table of turn times in still water and searches the order on it.
pub fn choose_order(survey: &Survey) -> Result<OrderChoice, String> {
    let x = across(survey);
    let n = x.len();
    let mut by_place: Vec<usize> = (0..n).collect();
    by_place.sort_by(|a, b| x[*a].total_cmp(&x[*b]));
    // The offsets the lines make, nearest first; at most MAX_TABLE of them, spread over all.
    let mut offsets: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let d = x[by_place[j]] - x[by_place[i]];
            if d > 1.0 && !offsets.iter().any(|o| (o.0 - d).abs() < 1.0) {
                offsets.push((d, by_place[i], by_place[j]));
            }
        }
    }
    offsets.sort_by(|a, b| a.0.total_cmp(&b.0));
    if offsets.len() > MAX_TABLE {
        let m = offsets.len() - 1;
        offsets = (0..MAX_TABLE).map(|k| offsets[k * m / (MAX_TABLE - 1)]).collect();
    }
    let still = {
        let mut s = survey.clone();
        s.scene.water.current = Vec::new();
        s.scene.water.current_table = Vec::new();
        s.scene.water.tide = None;
        s
    };
    let table: Vec<TableEntry> = offsets
        .par_iter()
        .map(|&(offset_m, from, to)| {
            // From the nearer line, flown as listed, to the farther one, the other way.
            let order = flown(&still, &[from, to]);
            let turn = turn_between(&still, order[0], order[1], 0.0)?;
            Ok(TableEntry {
                offset_m,
                turn_s: turn.end_s - turn.start_s,
                verified: turn.verdict == TurnVerdict::Verified,
            })
        })
        .collect::<Result<_, String>>()?;
    let given: Vec<usize> = (0..n).collect();
    let best = start_orders(survey)
        .into_iter()
        .map(|c| improve(c, &x, &table))
        .min_by(|a, b| cost(a, &x, &table).total_cmp(&cost(b, &x, &table)))
        .unwrap_or(given.clone());
    let fastest = table.iter().map(|e| e.turn_s).fold(f64::INFINITY, f64::min);
    Ok(OrderChoice {
        estimated_turn_s: cost(&best, &x, &table),
        given_estimated_turn_s: cost(&given, &x, &table),
        lower_bound_turn_s: (n - 1) as f64 * fastest,
        order: flown(survey, &best),
        table,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(times: &[(f64, f64)]) -> Vec<TableEntry> {
        times.iter().map(|&(offset_m, turn_s)| TableEntry { offset_m, turn_s, verified: true }).collect()
    }

    #[test]
    fn the_table_is_linear_between_and_beyond() {
        let t = table(&[(200.0, 1800.0), (400.0, 1000.0), (600.0, 1100.0)]);
        assert_eq!(time_at(&t, 100.0), 1800.0);
        assert!((time_at(&t, 300.0) - 1400.0).abs() < 1e-9);
        assert!((time_at(&t, 800.0) - 1200.0).abs() < 1e-9);
    }

    #[test]
    fn a_slow_turn_onto_the_next_line_makes_a_racetrack() {
        // Eight lines 200 m apart: onto the next one a turn takes 1800 s, three across 1000 s.
        let x: Vec<f64> = (0..8).map(|k| 200.0 * k as f64).collect();
        let t = table(&[
            (200.0, 1800.0),
            (400.0, 1300.0),
            (600.0, 1000.0),
            (800.0, 1050.0),
            (1000.0, 1100.0),
            (1400.0, 1300.0),
        ]);
        let given: Vec<usize> = (0..8).collect();
        let order: Vec<usize> = (0..8).collect();
        let best = improve(racetrack(8, &order, 3), &x, &t);
        assert!(cost(&best, &x, &t) < 0.75 * cost(&given, &x, &t), "{best:?}");
        // Every line once.
        let mut seen = best.clone();
        seen.sort();
        assert_eq!(seen, given);
        // No order beats (lines - 1) times the fastest turn.
        assert!(cost(&best, &x, &t) >= 7.0 * 1000.0);
        // Improving never makes an order worse.
        assert!(cost(&improve(given.clone(), &x, &t), &x, &t) <= cost(&given, &x, &t));
    }

    #[test]
    fn racetracks_visit_every_line_once() {
        for n in 2..12 {
            let by_place: Vec<usize> = (0..n).collect();
            for m in 1..=n {
                let mut r = racetrack(n, &by_place, m);
                r.sort();
                assert_eq!(r, by_place, "n {n}, m {m}");
            }
        }
    }
}
