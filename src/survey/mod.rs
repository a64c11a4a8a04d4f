//! A whole survey: every line change planned in the current of its hour, from the array's
//! steady tow on its line, and verified as `towcable plan` verifies; the lines flown in an order
//! ([`Order`]); the route for the bridge (route.rtz, route.gpx, route.geojson, helm.csv) and a
//! chart. The survey file is read by [`crate::scene::survey`]; see docs/survey.md.
//!
//! The lines are the array's: the array runs steady along each from `run_in_m` before its start
//! to `run_out_m` past its end. The vessel's route is offset from them by the layback and the
//! feather of the steady tow in the current of that moment. A turn starts when the array passes
//! the run-out point, and ends when the plan has the array steady on the next line; the vessel
//! then runs on along the line until the array reaches the run-in point (the transit).

mod chart;
pub mod order;
pub mod route;
mod tide_search;
mod timeline;

pub use chart::survey_plot;
pub use order::{choose_order, OrderChoice};
pub use tide_search::{plan_best, OrderSearch, TideRound};
pub use timeline::{plan_survey, LineLeg, SurveyObserver, SurveyOutcome, TurnLeg, TurnVerdict};

use time::OffsetDateTime;

use crate::plan::export::Origin;
use crate::plan::{CablePredictor, PlanSetup};
use crate::scene::problem::OriginSpec;
use crate::scene::{ProblemSpec, Scene, SceneError, SceneRef, StartSpec};

/// One survey line, the array's: from `a` to `b` in the survey's frame (m east, m north of the
/// first line's start).
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Its name.
    pub name: String,
    /// Where it starts, as listed.
    pub a: [f64; 2],
    /// Where it ends, as listed.
    pub b: [f64; 2],
}

impl Line {
    /// Its length, m.
    pub fn length(&self) -> f64 {
        (self.b[0] - self.a[0]).hypot(self.b[1] - self.a[1])
    }

    /// Its compass heading from `a` to `b`, degrees.
    pub fn heading_deg(&self) -> f64 {
        crate::angle::heading_deg((self.b[0] - self.a[0]).atan2(self.b[1] - self.a[1]).to_degrees())
    }
}

/// How the lines are ordered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// As listed; a pattern's lines one after the other, each the other way.
    Given,
    /// The order and directions that make the survey shortest.
    Best,
}

/// A survey: its lines, its clock, the line change's problem and how the lines are flown.
#[derive(Clone, Debug)]
pub struct Survey {
    /// Its name.
    pub name: String,
    /// The survey's frame: the first line's start, and the survey's start in UTC.
    pub origin: Origin,
    /// The lines.
    pub lines: Vec<Line>,
    /// Distance the array runs steady before a line's start, m.
    pub run_in_m: f64,
    /// Distance past a line's end before the turn, m.
    pub run_out_m: f64,
    /// Speed over ground on the lines, m/s.
    pub line_speed_m_s: f64,
    /// The lines' cross-track limit, m.
    pub cross_track_m: f64,
    /// The turns' cross-track limit in the route, m.
    pub turn_cross_track_m: f64,
    /// The order policy.
    pub order: Order,
    /// The line change's problem (its goal and origin are set per turn).
    pub problem: ProblemSpec,
    /// Its scene, with the survey's tide and clock.
    pub scene: Scene,
}

/// A line as flown: which, and whether against its listed direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Flown {
    /// The line's index in the survey's list.
    pub line: usize,
    /// Flown from its end to its start.
    pub reversed: bool,
}

/// A unit vector along compass heading `deg` and the one to its starboard, `[east, north]`.
pub(crate) fn axes(deg: f64) -> ([f64; 2], [f64; 2]) {
    let h = deg.to_radians();
    ([h.sin(), h.cos()], [h.cos(), -h.sin()])
}

pub(crate) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl Survey {
    /// A flown line's start, end and heading.
    pub fn ends(&self, f: Flown) -> ([f64; 2], [f64; 2], f64) {
        let l = &self.lines[f.line];
        if f.reversed {
            (l.b, l.a, crate::angle::heading_deg(l.heading_deg() + 180.0))
        } else {
            (l.a, l.b, l.heading_deg())
        }
    }

    /// How far `to`'s line lies across from `from`'s, m to starboard of `from`'s heading (the
    /// array's lines, not the vessel's: the feather sets the vessel off its array's line).
    pub fn offset_m(&self, from: Flown, to: Flown) -> f64 {
        let (a, _, h) = self.ends(from);
        let (b, _, _) = self.ends(to);
        dot(axes(h).1, [b[0] - a[0], b[1] - a[1]])
    }

    /// The lines in the order listed, each flown the other way from the one before (the `given`
    /// policy).
    pub fn given_order(&self) -> Vec<Flown> {
        // Each line the other way from the one before: the turns are line changes.
        let h0 = self.lines[0].heading_deg();
        let mut out = Vec::with_capacity(self.lines.len());
        for (k, l) in self.lines.iter().enumerate() {
            let along = crate::angle::signed_deg(l.heading_deg() - h0).abs() < 90.0;
            out.push(Flown { line: k, reversed: along == (k % 2 == 1) });
        }
        out
    }

    /// UTC at `t` s from the survey's start.
    pub fn utc(&self, t: f64) -> OffsetDateTime {
        self.origin.start + time::Duration::seconds_f64(t)
    }

    /// UTC at `t` s from the survey's start, to the second, RFC 3339.
    pub fn utc_text(&self, t: f64) -> String {
        self.utc(t.round()).format(&time::format_description::well_known::Rfc3339).unwrap_or_default()
    }

    /// The line change's problem with the vessel at `vessel` on `heading_deg` at `t` s, turning
    /// onto `goal_heading_deg` with the array's new line `offset_m` to starboard.
    pub fn turn_problem(
        &self,
        t: f64,
        vessel: [f64; 2],
        heading_deg: f64,
        goal_heading_deg: f64,
        offset_m: f64,
    ) -> (ProblemSpec, Scene) {
        let mut scene = self.scene.clone();
        scene.start_utc = None;
        scene.tow_point.start =
            Some(StartSpec { x_m: vessel[0], y_m: vessel[1], heading_deg, speed_m_s: self.line_speed_m_s });
        scene.tow_point.legs = Vec::new();
        scene.tow_point.series = None;
        scene.tow_point.knots = None;
        let mut spec = self.problem.clone();
        spec.goal.heading_deg = goal_heading_deg;
        spec.goal.offset_m = offset_m;
        spec.goal.speed_m_s = self.line_speed_m_s;
        let when = self.utc(t).format(&time::format_description::well_known::Rfc3339).unwrap_or_default();
        spec.origin =
            Some(OriginSpec { lat_deg: self.origin.lat_deg, lon_deg: self.origin.lon_deg, time_utc: Some(when) });
        spec.scene = SceneRef::Inline(Box::new(scene.clone()));
        (spec, scene)
    }

    /// The steady tow's section offset `[behind, starboard]` (m) on `heading_deg` at `t`.
    pub fn section_offset(&self, t: f64, heading_deg: f64) -> Result<[f64; 2], String> {
        let (spec, scene) = self.turn_problem(t, [0.0, 0.0], heading_deg, heading_deg + 180.0, 100.0);
        let setup = spec.build(&scene).map_err(|e| e.to_string())?;
        let cable =
            CablePredictor::steady(&setup.problem, heading_deg, self.line_speed_m_s).map_err(|e| e.to_string())?;
        Ok(cable.section_offset(heading_deg))
    }

    /// Builds the problem as the first turn will, so that a bad problem is refused up front.
    pub(crate) fn check_problem(&self) -> Result<PlanSetup, SceneError> {
        let order = self.given_order();
        let (_, end, h) = self.ends(order[0]);
        let (start_b, _, hb) = self.ends(order[1]);
        let (_, n) = axes(h);
        let offset = dot(n, [start_b[0] - end[0], start_b[1] - end[1]]);
        let (spec, scene) = self.turn_problem(0.0, end, h, hb, offset);
        spec.build(&scene).map_err(|e| match e {
            SceneError::Invalid { path, reason } => SceneError::Invalid {
                path: "problem".into(),
                reason: format!("{}: field `{path}`: {reason}", self.problem_name()),
            },
            other => other,
        })
    }

    fn problem_name(&self) -> String {
        self.problem.name.clone().unwrap_or_else(|| "the problem".into())
    }
}

/// Where turn `k`'s plan files go under a survey's output directory.
fn turn_dir(o: &SurveyOutcome, k: usize) -> String {
    let t = &o.turns[k];
    format!("turns/{:02}-{}-{}", k + 1, o.lines[t.from].name, o.lines[t.to].name)
}

/// Writes a planned survey into `dir`: survey.json, route.rtz, route.gpx, route.geojson,
/// helm.csv, survey.svg, report.html (the chart and every turn, linked to the turn's own
/// page), and each planned turn's own plan files under `turns/`.
pub fn write_survey(dir: &std::path::Path, survey: &Survey, o: &SurveyOutcome) -> std::io::Result<()> {
    let route = route::Route::of(survey, o);
    route.write(dir, survey)?;
    let chart = survey_plot(survey, o, &route);
    std::fs::write(dir.join("survey.svg"), &chart)?;
    let mut rows = Vec::new();
    for (k, t) in o.turns.iter().enumerate() {
        if let Some(p) = &t.planned {
            let d = dir.join(turn_dir(o, k));
            std::fs::create_dir_all(&d)?;
            crate::output::write_plan(&d, &p.outcome, &p.setup, &p.spec, &p.scene, 0.0)?;
            // The turn's own problem (its scene inline, in the current of its hour): planned,
            // flown or ensembled again from here.
            crate::output::write_json(&d.join("problem.json"), &serde_json::to_value(&p.spec).unwrap_or_default())?;
        }
        let verdict = match &t.verdict {
            TurnVerdict::Verified => "verified".to_string(),
            TurnVerdict::NotVerified { missed } => format!("not verified: missed {}", missed.join(", ")),
            TurnVerdict::Failed { reason } => format!("failed: {reason}"),
        };
        rows.push(crate::output::report::SurveyTurnRow {
            name: format!("{} to {}", o.lines[t.from].name, o.lines[t.to].name),
            utc: [survey.utc_text(t.start_s), survey.utc_text(t.end_s)],
            maneuver_s: t.maneuver_s,
            passed: t.verdict == TurnVerdict::Verified,
            verdict,
            smallest_depth_margin_m: t.smallest_depth_margin_m,
            page: t.planned.as_ref().map(|_| format!("{}/report.html", turn_dir(o, k))),
        });
    }
    let subtitle = format!(
        "survey: {} lines from {} to {}, {:.0} s on the lines and {:.0} s in the line changes; {}",
        o.lines.len(),
        survey.utc_text(0.0),
        survey.utc_text(o.total_s()),
        o.line_time_s(),
        o.turn_time_s(),
        if o.verified() { "every turn verified" } else { "NOT every turn verified" }
    );
    let page = crate::output::report::survey_html(&survey.name, &subtitle, &chart, &rows);
    std::fs::write(dir.join("report.html"), page)?;
    crate::output::write_json(&dir.join("survey.json"), &survey_json(survey, o))
}

/// survey.json's content: each line and turn with its times, margins and verdict, the order
/// and why.
pub fn survey_json(survey: &Survey, o: &SurveyOutcome) -> serde_json::Value {
    use serde_json::json;
    let utc = |t: f64| survey.utc_text(t);
    let ll = |p: [f64; 2]| {
        let (lat, lon) = survey.origin.to_lat_lon(p[0], p[1]);
        json!({"lat_deg": lat, "lon_deg": lon})
    };
    let lines: Vec<_> = o
        .lines
        .iter()
        .map(|l| {
            json!({
                "name": l.name,
                "direction": if l.flown.reversed { "reversed" } else { "as listed" },
                "heading_deg": l.heading_deg,
                "start_s": l.start_s, "end_s": l.end_s,
                "start_utc": utc(l.start_s), "end_utc": utc(l.end_s),
                "vessel_start": ll(l.vessel_start), "vessel_end": ll(l.vessel_end),
                "layback_m": [l.section_offset_m[0][0], l.section_offset_m[1][0]],
                "feather_m": [l.section_offset_m[0][1], l.section_offset_m[1][1]],
            })
        })
        .collect();
    let turns: Vec<_> = o
        .turns
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let mut v = serde_json::to_value(t).unwrap_or_default();
            v["from"] = o.lines[t.from].name.clone().into();
            v["to"] = o.lines[t.to].name.clone().into();
            v["start_utc"] = utc(t.start_s).into();
            v["end_utc"] = utc(t.end_s).into();
            v["plan_dir"] = t.planned.as_ref().map(|_| turn_dir(o, k)).into();
            v
        })
        .collect();
    let why = match &o.search {
        None => "given: the lines in the order listed, each flown the other way from the one before".to_string(),
        Some(s) => {
            let c = &s.choice;
            let given = match s.given_total_s {
                Some(g) => format!("; the given order planned so: {g:.0} s"),
                None => "; it is the given order".to_string(),
            };
            let rounds = if s.tide_rounds.is_empty() {
                "; searched again on the line changes planned in the tide: no new order predicted shorter".to_string()
            } else {
                let each: Vec<String> = s
                    .tide_rounds
                    .iter()
                    .map(|r| {
                        format!(
                            "{:.0} s in all, its line changes {:.0} s predicted and {:.0} s planned",
                            r.total_s, r.predicted_turn_s, r.turn_s
                        )
                    })
                    .collect();
                format!(
                    "; searched again on the line changes planned in the tide, {} more order(s) planned: {}",
                    each.len(),
                    each.join("; ")
                )
            };
            format!(
                "best: on turn times planned in still water for {} offsets, this order's line changes take {:.0} s, the given order's {:.0} s, and no order's less than {:.0} s (gap {:.1} %); planned in the tide: {:.0} s in all{given}{rounds}; kept: {} ({:.0} s in the line changes)",
                c.table.len(),
                c.estimated_turn_s,
                c.given_estimated_turn_s,
                c.lower_bound_turn_s,
                100.0 * c.gap(),
                s.chosen_total_s,
                s.kept,
                o.turn_time_s()
            )
        }
    };
    let order: Vec<_> = o
        .lines
        .iter()
        .map(|l| json!({"line": l.name, "direction": if l.flown.reversed { "reversed" } else { "as listed" }}))
        .collect();
    json!({
        "name": survey.name,
        "start_utc": utc(0.0),
        "end_utc": utc(o.total_s()),
        "total_s": o.total_s(),
        "line_time_s": o.line_time_s(),
        "turn_time_s": o.turn_time_s(),
        "verified": o.verified(),
        "interrupted": o.interrupted,
        "order_policy": match survey.order { Order::Given => "given", Order::Best => "best" },
        "why": why,
        "order": order,
        "order_search": o.search,
        "route_follows": "the vessel: its waypoints lie off the array's lines by the steady tow's layback and feather",
        "line_speed_m_s": survey.line_speed_m_s,
        "lines": lines,
        "turns": turns,
    })
}
