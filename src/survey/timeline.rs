//! The survey flown in order: each line at the line speed, each line change planned and
//! checked in the current of its hour, the times carried from one to the next.

use serde::Serialize;

use super::{axes, dot, Flown, Survey};
use crate::plan::{Check, Outcome, PlanSetup};
use crate::scene::{ProblemSpec, Scene};

/// One line as flown: when the array starts its run-in and passes its run-out point, and where
/// the vessel is then.
#[derive(Clone, Debug, Serialize)]
pub struct LineLeg {
    /// Which line, which way.
    pub flown: Flown,
    /// Its name.
    pub name: String,
    /// The heading along it, degrees.
    pub heading_deg: f64,
    /// The array at its run-in point (or where its turn left it steady), s from the start.
    pub start_s: f64,
    /// The array at its run-out point: the next turn starts, s.
    pub end_s: f64,
    /// The vessel then, m east and north.
    pub vessel_start: [f64; 2],
    /// And at the end.
    pub vessel_end: [f64; 2],
    /// The steady tow's layback and feather at the start and at the end, `[behind, starboard]`.
    pub section_offset_m: [[f64; 2]; 2],
}

/// What became of a line change.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "verdict")]
pub enum TurnVerdict {
    /// Planned, and its check passed.
    Verified,
    /// Planned, but the check missed these.
    NotVerified {
        /// The checks that failed.
        missed: Vec<String>,
    },
    /// No plan: why. The survey's times go on from the first guess's turn.
    Failed {
        /// Why.
        reason: String,
    },
}

/// One line change: from the array at one line's run-out point to the array at the next one's
/// run-in point.
#[derive(Clone, Debug, Serialize)]
pub struct TurnLeg {
    /// From which line (index in the order flown).
    pub from: usize,
    /// To which.
    pub to: usize,
    /// Starts, s from the survey's start.
    pub start_s: f64,
    /// The plan's maneuver, s (the first guess's when there is no plan).
    pub maneuver_s: f64,
    /// The vessel on along the new line until the array reaches its run-in point, s.
    pub transit_s: f64,
    /// How far past its run-in point the array was when it became steady, m (0: not past).
    pub run_in_short_m: f64,
    /// The array at the new line's run-in point, s.
    pub end_s: f64,
    /// The new line's cross-track offset from the old, m to starboard of the old heading.
    pub offset_m: f64,
    /// The verdict.
    #[serde(flatten)]
    pub verdict: TurnVerdict,
    /// The check's values and margins.
    pub checks: Vec<Check>,
    /// The smallest depth margin the check measured, m (`None` without a plan).
    pub smallest_depth_margin_m: Option<f64>,
    /// The plan and what it was planned from (for its own files).
    #[serde(skip)]
    pub planned: Option<Box<PlannedTurn>>,
}

/// A planned line change with its problem.
#[derive(Clone, Debug)]
pub struct PlannedTurn {
    /// The rounds' outcome.
    pub outcome: Outcome,
    /// The problem as built.
    pub setup: PlanSetup,
    /// The problem's file and its scene.
    pub spec: ProblemSpec,
    /// The scene.
    pub scene: Scene,
}

/// The survey as planned.
#[derive(Clone, Debug, Serialize)]
pub struct SurveyOutcome {
    /// The lines in the order flown.
    pub lines: Vec<LineLeg>,
    /// The line changes between them.
    pub turns: Vec<TurnLeg>,
    /// Stopped before the last line (Ctrl-C): what is here is what was planned.
    pub interrupted: bool,
    /// How the `best` order was found (`None` for `given`).
    pub search: Option<super::OrderSearch>,
}

impl SurveyOutcome {
    /// From the first line's run-in to the last line's run-out, s.
    pub fn total_s(&self) -> f64 {
        self.lines.last().map_or(0.0, |l| l.end_s)
    }

    /// Time on the lines, s.
    pub fn line_time_s(&self) -> f64 {
        self.lines.iter().map(|l| l.end_s - l.start_s).sum()
    }

    /// Time in the line changes, s.
    pub fn turn_time_s(&self) -> f64 {
        self.turns.iter().map(|t| t.end_s - t.start_s).sum()
    }

    /// Every turn verified.
    pub fn verified(&self) -> bool {
        !self.interrupted && self.turns.iter().all(|t| t.verdict == TurnVerdict::Verified)
    }
}

/// What a survey tells as it plans.
pub trait SurveyObserver {
    /// Before turn `k` of `n` (from 0), from line `from` to line `to` (names).
    fn turn_start(&mut self, _k: usize, _n: usize, _from: &str, _to: &str) {}
    /// After it.
    fn turn_end(&mut self, _k: usize, _n: usize, _turn: &TurnLeg) {}
}

/// No word.
impl SurveyObserver for () {}

/// Plans `survey` in `order`: every line change from the array's steady tow on its line, in the
/// current of its hour, checked as `towcable plan` checks. `stop` is asked before each turn (a
/// true answer keeps what is planned and marks the outcome interrupted). Errors only where the
/// survey cannot go on at all (the steady tow of a line does not solve).
pub fn plan_survey(
    survey: &Survey,
    order: &[Flown],
    observer: &mut dyn SurveyObserver,
    stop: &dyn Fn() -> bool,
) -> Result<SurveyOutcome, String> {
    let v = survey.line_speed_m_s;
    let mut out = SurveyOutcome { lines: Vec::new(), turns: Vec::new(), interrupted: false, search: None };
    // The first line: the array at its run-in point at the survey's start.
    let (a0, _, h0) = survey.ends(order[0]);
    let (d0, _) = axes(h0);
    let mut start = (0.0, [a0[0] - survey.run_in_m * d0[0], a0[1] - survey.run_in_m * d0[1]]);
    for k in 0..order.len() {
        let (a, b, h) = survey.ends(order[k]);
        let (d, n) = axes(h);
        let (t0, array0) = start;
        let along0 = dot(d, [array0[0] - a[0], array0[1] - a[1]]);
        let end_along = survey.lines[order[k].line].length() + survey.run_out_m;
        let t1 = t0 + (end_along - along0).max(0.0) / v;
        let array1 = [b[0] + survey.run_out_m * d[0], b[1] + survey.run_out_m * d[1]];
        let off0 =
            survey.section_offset(t0, h).map_err(|e| format!("line {}: the steady tow at its start: {e}", k + 1))?;
        let off1 =
            survey.section_offset(t1, h).map_err(|e| format!("line {}: the steady tow at its end: {e}", k + 1))?;
        let vessel = |p: [f64; 2], o: [f64; 2]| [p[0] + o[0] * d[0] - o[1] * n[0], p[1] + o[0] * d[1] - o[1] * n[1]];
        out.lines.push(LineLeg {
            flown: order[k],
            name: survey.lines[order[k].line].name.clone(),
            heading_deg: h,
            start_s: t0,
            end_s: t1,
            vessel_start: vessel(array0, off0),
            vessel_end: vessel(array1, off1),
            section_offset_m: [off0, off1],
        });
        if k + 1 == order.len() {
            break;
        }
        if stop() {
            out.interrupted = true;
            break;
        }
        let (from, to) = (&survey.lines[order[k].line].name, &survey.lines[order[k + 1].line].name);
        observer.turn_start(k, order.len() - 1, from, to);
        let turn = plan_turn(survey, order, k, t1, vessel(array1, off1), h)?;
        observer.turn_end(k, order.len() - 1, &turn);
        let (ab, _, hb) = survey.ends(order[k + 1]);
        let (db, _) = axes(hb);
        let run_in = [ab[0] - survey.run_in_m * db[0], ab[1] - survey.run_in_m * db[1]];
        // Past the run-in point already: the line starts where the array became steady.
        let array = if turn.run_in_short_m > 0.0 {
            [run_in[0] + turn.run_in_short_m * db[0], run_in[1] + turn.run_in_short_m * db[1]]
        } else {
            run_in
        };
        start = (turn.end_s, array);
        out.turns.push(turn);
    }
    Ok(out)
}

/// The line change from the end of line `from` to line `to` at `t` s, the array steady at the
/// run-out point of `from`: what the best order's table of turn times plans.
pub(crate) fn turn_between(survey: &Survey, from: Flown, to: Flown, t: f64) -> Result<TurnLeg, String> {
    let (_, b, h) = survey.ends(from);
    let (d, n) = axes(h);
    let array = [b[0] + survey.run_out_m * d[0], b[1] + survey.run_out_m * d[1]];
    let o = survey.section_offset(t, h)?;
    let vessel = [array[0] + o[0] * d[0] - o[1] * n[0], array[1] + o[0] * d[1] - o[1] * n[1]];
    plan_turn(survey, &[from, to], 0, t, vessel, h)
}

/// Plans the line change after line `k` of `order`, starting at `t` with the vessel at
/// `vessel` on heading `h`.
fn plan_turn(survey: &Survey, order: &[Flown], k: usize, t: f64, vessel: [f64; 2], h: f64) -> Result<TurnLeg, String> {
    let v = survey.line_speed_m_s;
    let (ab, _, hb) = survey.ends(order[k + 1]);
    let (db, nb) = axes(hb);
    let offset_m = survey.offset_m(order[k], order[k + 1]);
    let (spec, scene) = survey.turn_problem(t, vessel, h, hb, offset_m);
    let leg = |maneuver_s: f64, array_end: [f64; 2], verdict, checks: Vec<Check>, planned| {
        // The array's along-track place on the new line when steady, from the line's start.
        let along = dot(db, [array_end[0] - ab[0], array_end[1] - ab[1]]);
        let transit_m = -survey.run_in_m - along;
        let smallest_depth_margin_m = checks
            .iter()
            .filter(|c: &&Check| {
                matches!(
                    c.name,
                    crate::plan::verify::CheckKind::DepthDeep | crate::plan::verify::CheckKind::DepthShallow
                )
            })
            .map(|c| c.margin)
            .reduce(f64::min);
        TurnLeg {
            from: k,
            to: k + 1,
            start_s: t,
            maneuver_s,
            transit_s: transit_m.max(0.0) / v,
            run_in_short_m: (-transit_m).max(0.0),
            end_s: t + maneuver_s + transit_m.max(0.0) / v,
            offset_m,
            verdict,
            checks,
            smallest_depth_margin_m,
            planned,
        }
    };
    let setup = match spec.build(&scene) {
        Ok(s) => s,
        Err(e) => {
            let run_in = [ab[0] - survey.run_in_m * db[0], ab[1] - survey.run_in_m * db[1]];
            return Ok(leg(
                0.0,
                run_in,
                TurnVerdict::Failed { reason: format!("the turn's problem: {e}") },
                Vec::new(),
                None,
            ));
        }
    };
    match crate::plan::plan_with_rounds(&setup, &mut crate::plan::Quiet) {
        Ok(outcome) => {
            let p = &outcome.plan;
            let end = p.vessel.last().copied().unwrap_or([vessel[0], vessel[1], 0.0, v]);
            let off = survey.section_offset(t + p.duration(), hb)?;
            let array_end = [end[0] - off[0] * db[0] + off[1] * nb[0], end[1] - off[0] * db[1] + off[1] * nb[1]];
            let verdict = if outcome.verified(&setup) {
                TurnVerdict::Verified
            } else {
                let mut missed: Vec<String> = outcome.check.failed().map(|c| c.name.as_str().to_string()).collect();
                if !p.feasible(&setup.problem.scp) {
                    missed.push(format!("the plan itself ({})", p.status));
                }
                TurnVerdict::NotVerified { missed }
            };
            let checks = outcome.check.checks.clone();
            let planned = Box::new(PlannedTurn { outcome, setup, spec, scene });
            Ok(leg(planned.outcome.plan.duration(), array_end, verdict, checks, Some(planned)))
        }
        Err(e) => {
            // No plan: the first guess's time, the array on the new line's run-in point.
            let guess = crate::plan::naive_time(&setup.problem);
            let run_in = [ab[0] - survey.run_in_m * db[0], ab[1] - survey.run_in_m * db[1]];
            Ok(leg(guess, run_in, TurnVerdict::Failed { reason: e.to_string() }, Vec::new(), None))
        }
    }
}
