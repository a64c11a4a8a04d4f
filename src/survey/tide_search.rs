//! The `best` order in the tide: the order chosen on the still-water table is planned, and the
//! given order too; then the search runs again on what planning learned.
//!
//! A line change's time in the tide depends on the stream as much as on the offset
//! (survey-tight's line change 1000 m to starboard took 1717 s at 06:38 UTC and 970 s at
//! 14:20), which a still-water table cannot see. Every line change planned is remembered by
//! what decides it: its signed offset and the stream relative to its heading (at its start and
//! [`AHEAD_S`] on). An order is then predicted through time, each line change at the time of
//! a remembered one in the same stream (within [`STREAM_MATCH_M_S`]), else at the table's, and
//! searched as on the table. The order found is planned if it is new and predicted shorter
//! than the best planned so far, up to [`TIDE_ROUNDS`] times.

use serde::Serialize;

use super::order::{flown, improve_on, start_orders, time_at, OrderChoice, TableEntry};
use super::{axes, Flown, Survey, SurveyObserver, SurveyOutcome};

/// At most this many orders planned after the table's and the given one.
pub const TIDE_ROUNDS: usize = 3;

/// What a line change that was planned but not verified costs the search, beyond its time, s.
const UNVERIFIED_S: f64 = 3600.0;

/// The `best` survey: the order chosen on the table, planned in the tide, the given order
/// planned too where it differs, and the orders searched on the line changes planned so far
/// (the best planned kept, so `best` is never longer than `given`).
#[derive(Clone, Debug, Serialize)]
pub struct OrderSearch {
    /// The search on the table.
    pub choice: OrderChoice,
    /// The chosen order planned: its total, s.
    pub chosen_total_s: f64,
    /// The given order planned, where it differs: its total, s.
    pub given_total_s: Option<f64>,
    /// Each order searched on the line changes planned before it, and planned.
    pub tide_rounds: Vec<TideRound>,
    /// Which was kept: `"best"` (the table's), `"given"` or `"tide"` (a round's).
    pub kept: &'static str,
}

/// One order found on the line changes planned so far, and planned.
#[derive(Clone, Debug, Serialize)]
pub struct TideRound {
    /// The order.
    pub order: Vec<Flown>,
    /// Its line changes as the search predicted them, s.
    pub predicted_turn_s: f64,
    /// And as planned, s.
    pub turn_s: f64,
    /// Its total as planned, s.
    pub total_s: f64,
    /// Every line change verified.
    pub verified: bool,
}

/// A line change planned: what decides its time, and the time.
#[derive(Clone, Copy, Debug)]
struct Learned {
    /// The new line's offset, m to starboard of the heading left.
    offset_m: f64,
    /// The stream it starts in and the stream [`AHEAD_S`] on, ahead and to starboard, m/s.
    stream: [f64; 4],
    turn_s: f64,
    verified: bool,
}

/// The stream is read this far into a line change as well as at its start, s.
pub const AHEAD_S: f64 = 900.0;

/// A planned line change stands for one of the same offset whose stream (ahead and to
/// starboard, at its start and [`AHEAD_S`] on) differs by no more than this in any part, m/s
/// (the nearest of them, if several): the physics turns with the heading, so a line change
/// learned heading north in a north-going stream stands for one heading south in a
/// south-going stream. A quarter of survey-tight's M2 amplitude (with 0.02 m/s its search kept
/// a slower order: docs/survey.md).
pub const STREAM_MATCH_M_S: f64 = 0.08;

/// The survey's stream, on the survey's clock, at the depth band's middle.
struct Stream {
    current: crate::model::Current,
    z: f64,
}

impl Stream {
    fn of(survey: &Survey) -> Result<Self, String> {
        let setup = survey.check_problem().map_err(|e| e.to_string())?;
        let d = &setup.problem.bands.depth_m;
        Ok(Self { current: setup.problem.model.current.clone(), z: -0.5 * (d.deep + d.shallow) })
    }

    /// At `t` on heading `h`, and [`AHEAD_S`] on: `[ahead, starboard]` twice, m/s.
    fn relative(&self, t: f64, h: f64) -> [f64; 4] {
        let (d, n) = axes(h);
        let at = |t: f64| {
            let v = self.current.profile_at(t).at_height(self.z).0;
            [v[0] * d[0] + v[1] * d[1], v[0] * n[0] + v[1] * n[1]]
        };
        let (a, b) = (at(t), at(t + AHEAD_S));
        [a[0], a[1], b[0], b[1]]
    }
}

/// Every line change planned so far.
#[derive(Default)]
struct Memory(Vec<Learned>);

impl Memory {
    /// The still-water table, each offset to either side.
    fn still(table: &[TableEntry]) -> Self {
        let entry = |e: &TableEntry, side: f64| Learned {
            offset_m: side * e.offset_m,
            stream: [0.0; 4],
            turn_s: e.turn_s,
            verified: e.verified,
        };
        Self(table.iter().flat_map(|e| [entry(e, 1.0), entry(e, -1.0)]).collect())
    }

    fn add(&mut self, o: &SurveyOutcome, stream: &Stream) {
        self.0.extend(o.turns.iter().map(|t| Learned {
            offset_m: t.offset_m,
            stream: stream.relative(t.start_s, o.lines[t.from].heading_deg),
            turn_s: t.end_s - t.start_s,
            verified: t.verdict == super::TurnVerdict::Verified,
        }));
    }

    /// The line change onto a line `offset` to starboard in `stream`: the nearest of those
    /// planned within [`STREAM_MATCH_M_S`], if any.
    fn recall(&self, offset: f64, stream: [f64; 4]) -> Option<Learned> {
        let apart = |l: &Learned| l.stream.iter().zip(&stream).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        self.0
            .iter()
            .filter(|l| (l.offset_m - offset).abs() < 1.0 && apart(l) <= STREAM_MATCH_M_S)
            .min_by(|a, b| apart(a).total_cmp(&apart(b)))
            .copied()
    }
}

/// `order`'s line changes predicted through time: `(their time, s; the search's cost, s)`.
fn predict(survey: &Survey, order: &[Flown], table: &[TableEntry], memory: &Memory, stream: &Stream) -> (f64, f64) {
    let v = survey.line_speed_m_s;
    let (mut t, mut turns, mut cost) = (0.0, 0.0, 0.0);
    for k in 0..order.len() {
        t += (survey.lines[order[k].line].length() + survey.run_in_m + survey.run_out_m) / v;
        let Some(&next) = order.get(k + 1) else { break };
        let (_, _, h) = survey.ends(order[k]);
        let offset = survey.offset_m(order[k], next);
        let (dt, extra) = match memory.recall(offset, stream.relative(t, h)) {
            Some(l) => (l.turn_s, if l.verified { 0.0 } else { UNVERIFIED_S }),
            None => (time_at(table, offset.abs()), 0.0),
        };
        t += dt;
        turns += dt;
        cost += dt + extra;
    }
    (turns, cost)
}

/// A verified survey over one that is not, then the shorter.
fn better(a: &SurveyOutcome, b: &SurveyOutcome) -> bool {
    !a.interrupted && (a.verified(), -a.total_s()) > (b.verified(), -b.total_s())
}

/// Chooses the order on the table, plans it (and the given order where it differs), then
/// searches again on the line changes planned so far (see the module's docs); keeps the best.
pub fn plan_best(
    survey: &Survey,
    observer: &mut dyn SurveyObserver,
    stop: &dyn Fn() -> bool,
) -> Result<SurveyOutcome, String> {
    let choice = super::choose_order(survey)?;
    let given = survey.given_order();
    let mut kept = super::plan_survey(survey, &choice.order, observer, stop)?;
    let stream = Stream::of(survey)?;
    let mut memory = Memory::still(&choice.table);
    memory.add(&kept, &stream);
    let mut tried = vec![choice.order.clone()];
    let mut search = OrderSearch {
        chosen_total_s: kept.total_s(),
        given_total_s: None,
        tide_rounds: Vec::new(),
        kept: "best",
        choice,
    };
    if search.choice.order != given && !kept.interrupted {
        let other = super::plan_survey(survey, &given, observer, stop)?;
        search.given_total_s = Some(other.total_s());
        memory.add(&other, &stream);
        tried.push(given);
        if better(&other, &kept) {
            search.kept = "given";
            kept = other;
        }
    }
    let table = search.choice.table.clone();
    for _ in 0..TIDE_ROUNDS {
        if kept.interrupted || stop() {
            break;
        }
        let cost = |lines: &[usize]| predict(survey, &flown(survey, lines), &table, &memory, &stream).1;
        let mut starts = start_orders(survey);
        starts.push(kept.lines.iter().map(|l| l.flown.line).collect());
        let Some(lines) = starts.into_iter().map(|c| improve_on(c, &cost)).min_by(|a, b| cost(a).total_cmp(&cost(b)))
        else {
            break;
        };
        let order = flown(survey, &lines);
        let (predicted_turn_s, predicted_cost) = predict(survey, &order, &table, &memory, &stream);
        // Nothing new to learn, or nothing to gain by what is known.
        if tried.contains(&order) || predicted_cost >= kept.turn_time_s() - 1.0 {
            break;
        }
        let o = super::plan_survey(survey, &order, observer, stop)?;
        memory.add(&o, &stream);
        tried.push(order.clone());
        search.tide_rounds.push(TideRound {
            order,
            predicted_turn_s,
            turn_s: o.turn_time_s(),
            total_s: o.total_s(),
            verified: o.verified(),
        });
        if better(&o, &kept) {
            search.kept = "tide";
            kept = o;
        }
    }
    kept.search = Some(search);
    Ok(kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three lines of 1.5 km, 500 m apart, stepping east, run northward first, in an M2 stream
    /// of 0.3 m/s along 045.
    fn survey() -> Survey {
        let problem = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/line-turn.json");
        let v = serde_json::json!({
            "name": "three lines",
            "problem": problem.to_string_lossy(),
            "start_utc": "2026-06-01T06:00:00Z",
            "lines": {"pattern": {"start": {"lat_deg": 57.5, "lon_deg": 1.25}, "heading_deg": 0,
                      "length_m": 1500, "spacing_m": 500, "count": 3, "side": "starboard"}},
            "run_in_m": 300,
            "run_out_m": 200,
            "cross_track_m": 10,
            "tide": {"epoch_utc": "2026-06-01T00:00:00Z", "constituents": [
                {"name": "M2", "major_m_s": 0.3, "direction_deg": 45, "phase_deg": 0}]}
        });
        crate::scene::survey::SurveySpec::from_json(&v.to_string(), std::path::Path::new(".")).unwrap()
    }

    fn learned(offset_m: f64, stream: [f64; 4], turn_s: f64) -> Learned {
        Learned { offset_m, stream, turn_s, verified: true }
    }

    #[test]
    fn the_stream_is_read_relative_to_the_heading() {
        let s = Stream::of(&survey()).unwrap();
        let (north, south) = (s.relative(3000.0, 0.0), s.relative(3000.0, 180.0));
        for i in 0..4 {
            assert!((north[i] + south[i]).abs() < 1e-12, "{north:?} {south:?}");
        }
        // An M2 stream of 0.3 m/s along 045: as much ahead as to starboard heading north.
        assert!((north[0] - north[1]).abs() < 1e-12 && north[0].hypot(north[1]) <= 0.3 + 1e-12);
        assert!(north[0].abs() > 0.01, "{north:?}");
    }

    #[test]
    fn a_planned_line_change_stands_for_its_offset_in_the_same_stream() {
        let a = [0.2, 0.1, 0.15, 0.05];
        let m = Memory(vec![learned(500.0, a, 1700.0), learned(500.0, [0.0; 4], 900.0)]);
        assert_eq!(m.recall(500.0, a).map(|l| l.turn_s), Some(1700.0));
        let near = [0.2 + 0.99 * STREAM_MATCH_M_S, 0.1, 0.15, 0.05 - 0.99 * STREAM_MATCH_M_S];
        assert_eq!(m.recall(500.4, near).map(|l| l.turn_s), Some(1700.0));
        assert_eq!(m.recall(500.0, [0.01, -0.01, 0.0, 0.0]).map(|l| l.turn_s), Some(900.0));
        assert!(m.recall(500.0, [0.2, 0.1, 0.15, 0.05 + 2.0 * STREAM_MATCH_M_S]).is_none());
        // The other side is another line change.
        assert!(m.recall(-500.0, a).is_none());
        // The still-water table stands for either side in slack water.
        let still = Memory::still(&[TableEntry { offset_m: 300.0, turn_s: 1200.0, verified: true }]);
        for side in [-300.0, 300.0] {
            assert_eq!(still.recall(side, [0.05, -0.05, 0.0, 0.0]).map(|l| l.turn_s), Some(1200.0));
            assert!(still.recall(side, [0.1, 0.0, 0.0, 0.0]).is_none());
        }
    }

    #[test]
    fn an_order_is_predicted_through_time_from_what_was_planned() {
        let s = survey();
        let stream = Stream::of(&s).unwrap();
        let table = vec![TableEntry { offset_m: 500.0, turn_s: 1000.0, verified: true }];
        let order = s.given_order();
        let line_s = (1500.0 + 300.0 + 200.0) / s.line_speed_m_s;
        // Nothing planned: both line changes at the table's time.
        assert!((predict(&s, &order, &table, &Memory::default(), &stream).0 - 2000.0).abs() < 1e-9);
        // The first line change planned at 1700 s: the second starts later, and is still the
        // table's; one that was not verified costs the search more than its time.
        let mut m = Memory(vec![learned(500.0, stream.relative(line_s, 0.0), 1700.0)]);
        assert!((predict(&s, &order, &table, &m, &stream).0 - 2700.0).abs() < 1e-9);
        let second = stream.relative(2.0 * line_s + 1700.0, 180.0);
        m.0.push(Learned { verified: false, ..learned(-500.0, second, 800.0) });
        let (turns, cost) = predict(&s, &order, &table, &m, &stream);
        assert!((turns - 2500.0).abs() < 1e-9 && (cost - turns - UNVERIFIED_S).abs() < 1e-9, "{turns} {cost}");
    }
}
