//! Surveys: a small one planned in a tidal stream (every turn verified, the times adding up, the
//! route as RTZ valid against the published schema, its ETAs those of helm.csv, the GPX
//! readable), Ctrl-C keeping what is planned, a turn that cannot be planned reported while the
//! rest is, and every bad value named.

mod common;

use std::path::Path;

use towcable::scene::survey::SurveySpec;
use towcable::survey::{plan_survey, write_survey, TurnVerdict};

fn problems() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// Three lines of 1.5 km, 500 m apart, in an M2 stream of 0.3 m/s, from 06:00 UTC.
fn small() -> serde_json::Value {
    serde_json::json!({
        "name": "three lines",
        "problem": problems().join("line-turn.json").to_string_lossy(),
        "start_utc": "2026-06-01T06:00:00Z",
        "lines": {"pattern": {"start": {"lat_deg": 57.5, "lon_deg": 1.25}, "heading_deg": 0,
                  "length_m": 1500, "spacing_m": 500, "count": 3, "side": "starboard"}},
        "run_in_m": 300,
        "run_out_m": 200,
        "cross_track_m": 10,
        "tide": {"epoch_utc": "2026-06-01T00:00:00Z", "constituents": [
            {"name": "M2", "major_m_s": 0.3, "direction_deg": 45, "phase_deg": 0}]}
    })
}

fn survey_of(v: &serde_json::Value) -> Result<towcable::survey::Survey, towcable::SceneError> {
    SurveySpec::from_json(&v.to_string(), Path::new("."))
}

fn xmllint() -> std::process::Command {
    // .ci/run installs it (Debian's libxml2-utils).
    std::process::Command::new("xmllint")
}

#[test]
fn a_small_survey_is_planned_verified_and_routed() {
    let survey = survey_of(&small()).unwrap();
    let order = survey.given_order();
    let o = plan_survey(&survey, &order, &mut (), &|| false).unwrap();
    assert_eq!((o.lines.len(), o.turns.len()), (3, 2));
    for t in &o.turns {
        assert_eq!(t.verdict, TurnVerdict::Verified, "{t:?}");
        assert!(t.smallest_depth_margin_m.unwrap() >= 0.0);
        // The array's next line lies 500 m across, to starboard of the first, port of the second.
        assert!((t.offset_m.abs() - 500.0).abs() < 1e-6, "{}", t.offset_m);
    }
    assert!(o.turns[0].offset_m > 0.0 && o.turns[1].offset_m < 0.0);
    // The times add up: each line at the line speed from its run-in to its run-out, each
    // turn its maneuver and its transit, one after the other.
    let v = survey.line_speed_m_s;
    for (k, l) in o.lines.iter().enumerate() {
        let short = if k == 0 { 0.0 } else { o.turns[k - 1].run_in_short_m };
        let expect = (300.0 + 1500.0 + 200.0 - short) / v;
        assert!((l.end_s - l.start_s - expect).abs() < 1e-6, "line {k}: {} s", l.end_s - l.start_s);
        if k > 0 {
            let t = &o.turns[k - 1];
            assert_eq!(t.start_s, o.lines[k - 1].end_s);
            assert!((t.end_s - (t.start_s + t.maneuver_s + t.transit_s)).abs() < 1e-9);
            assert_eq!(l.start_s, t.end_s);
        }
    }
    assert!((o.total_s() - o.line_time_s() - o.turn_time_s()).abs() < 1e-6);
    // The lines alternate, and the vessel sits off each by the feather, ahead by the layback.
    assert!(!o.lines[0].flown.reversed && o.lines[1].flown.reversed && !o.lines[2].flown.reversed);
    for l in &o.lines {
        let [behind, _] = l.section_offset_m[0];
        assert!(behind > 900.0 && behind < 1300.0, "layback {behind} m");
    }

    let dir = common::Scratch::new("survey-small");
    write_survey(&dir, &survey, &o).unwrap();
    for f in ["survey.json", "route.rtz", "route.gpx", "route.geojson", "helm.csv", "survey.svg", "report.html"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // The overview page lists every turn and links each to its own page, which exists.
    let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert_eq!(page.matches("<tr class=").count(), o.turns.len());
    let links: Vec<&str> = page.split("<a href=\"").skip(1).filter_map(|x| x.split('"').next()).collect();
    assert_eq!(links.len(), o.turns.len());
    for l in links {
        assert!(dir.join(l).is_file(), "{l}");
    }
    assert!(dir.join("turns/01-L1-L2/plan.json").is_file() && dir.join("turns/02-L2-L3/verification.json").is_file());
    // Each turn's problem.json is the problem it was planned as: read back, it builds the same.
    for (k, name) in ["01-L1-L2", "02-L2-L3"].iter().enumerate() {
        let (spec, scene) = towcable::scene::ProblemSpec::from_file(dir.join("turns").join(name).join("problem.json"))
            .unwrap_or_else(|e| panic!("{name}/problem.json: {e}"));
        let built = spec.build(&scene).unwrap();
        let planned = o.turns[k].planned.as_ref().unwrap();
        assert_eq!(format!("{:?}", built.problem), format!("{:?}", planned.setup.problem), "{name}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("survey.json")).unwrap()).unwrap();
    assert_eq!(summary["verified"], true);
    assert_eq!(summary["turns"][1]["from"], "L2");
    assert_eq!(summary["start_utc"], "2026-06-01T06:00:00Z");

    // route.rtz against RTZ 1.1's published schema.
    let xsd = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rtz-1.1.xsd");
    let out = xmllint()
        .arg("--noout")
        .arg("--schema")
        .arg(&xsd)
        .arg(dir.join("route.rtz"))
        .output()
        .expect("xmllint (Debian's libxml2-utils) runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // A broken route must not pass: the same check can fail.
    let rtz = std::fs::read_to_string(dir.join("route.rtz")).unwrap();
    std::fs::write(dir.join("broken.rtz"), rtz.replacen("geometryType=\"Loxodrome\"", "geometryType=\"Spiral\"", 1))
        .unwrap();
    let out = xmllint().arg("--noout").arg("--schema").arg(&xsd).arg(dir.join("broken.rtz")).output().unwrap();
    assert!(!out.status.success());

    // Each waypoint's ETA is the time helm.csv gives the vessel there, within a second.
    let helm = std::fs::read_to_string(dir.join("helm.csv")).unwrap();
    let mut rows = helm.lines();
    let head: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (ct, cx, cy) = (col("t_s"), col("lat_deg"), col("lon_deg"));
    let helm: Vec<[f64; 3]> = rows
        .map(|r| {
            let f: Vec<&str> = r.split(',').collect();
            [f[ct].parse().unwrap(), f[cx].parse().unwrap(), f[cy].parse().unwrap()]
        })
        .collect();
    let attr = |s: &str, name: &str| -> String {
        let k = s.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        s[k..k + s[k..].find('"').unwrap()].to_string()
    };
    let positions: Vec<(f64, f64)> = rtz
        .split("<position ")
        .skip(1)
        .map(|p| (attr(p, "lat").parse().unwrap(), attr(p, "lon").parse().unwrap()))
        .collect();
    let etas: Vec<f64> = rtz
        .split("<scheduleElement ")
        .skip(1)
        .map(|e| {
            let t =
                time::OffsetDateTime::parse(&attr(e, "eta"), &time::format_description::well_known::Rfc3339).unwrap();
            (t - survey.origin.start).as_seconds_f64()
        })
        .collect();
    assert_eq!(positions.len(), etas.len());
    assert!(positions.len() > 10);
    for (k, ((lat, lon), eta)) in positions.iter().zip(&etas).enumerate() {
        let near = helm
            .iter()
            .min_by(|a, b| ((a[1] - lat).hypot(a[2] - lon)).total_cmp(&(b[1] - lat).hypot(b[2] - lon)))
            .unwrap();
        let metres = (near[1] - lat).hypot((near[2] - lon) * lat.to_radians().cos()) * 111_000.0;
        assert!(metres < 1.0, "waypoint {k}: no helm row within a metre ({metres} m)");
        assert!((near[0] - eta).abs() <= 1.0, "waypoint {k}: ETA {eta} s, helm {} s", near[0]);
    }
    // route.gpx reads back with the gpx crate: the same waypoints.
    let gpx = gpx::read(std::fs::File::open(dir.join("route.gpx")).unwrap()).unwrap();
    assert_eq!(gpx.routes[0].points.len(), positions.len());
}

#[test]
fn an_interrupted_survey_keeps_what_is_planned() {
    let survey = survey_of(&small()).unwrap();
    let asked = std::cell::Cell::new(0);
    // Stop when asked the second time: one turn planned.
    let stop = || {
        asked.set(asked.get() + 1);
        asked.get() > 1
    };
    let o = plan_survey(&survey, &survey.given_order(), &mut (), &stop).unwrap();
    assert!(o.interrupted);
    assert_eq!((o.lines.len(), o.turns.len()), (2, 1));
    let dir = common::Scratch::new("survey-interrupted");
    write_survey(&dir, &survey, &o).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("survey.json")).unwrap()).unwrap();
    assert_eq!((summary["interrupted"].as_bool(), summary["verified"].as_bool()), (Some(true), Some(false)));
    assert_eq!(summary["lines"].as_array().unwrap().len(), 2);
}

#[test]
fn every_bad_survey_value_is_named() {
    let cases: Vec<(&str, serde_json::Value, &str)> = vec![
        ("start_utc", "six".into(), "start_utc"),
        ("run_in_m", (-1.0).into(), "run_in_m"),
        ("cross_track_m", 0.0.into(), "cross_track_m"),
        ("cross_track_m", 20000.0.into(), "cross_track_m"),
        ("line_speed_m_s", 9.0.into(), "line_speed_m_s"),
        ("problem", "no-such-problem.json".into(), "problem"),
        (
            "lines",
            serde_json::json!({"pattern": {"start": {"lat_deg": 95, "lon_deg": 0}, "heading_deg": 0, "length_m": 100, "spacing_m": 50, "count": 3, "side": "port"}}),
            "lines.pattern.start.lat_deg",
        ),
        (
            "lines",
            serde_json::json!({"pattern": {"start": {"lat_deg": 57, "lon_deg": 0}, "heading_deg": 0, "length_m": 100, "spacing_m": 50, "count": 1, "side": "port"}}),
            "lines.pattern.count",
        ),
        (
            "lines",
            serde_json::json!({"pattern": {"start": {"lat_deg": 57, "lon_deg": 0}, "heading_deg": 0, "length_m": -5, "spacing_m": 50, "count": 3, "side": "port"}}),
            "lines.pattern.length_m",
        ),
        (
            "lines",
            serde_json::json!({"list": [
            {"start": {"lat_deg": 57.0, "lon_deg": 0.0}, "end": {"lat_deg": 57.01, "lon_deg": 0.0}},
            {"start": {"lat_deg": 57.0, "lon_deg": 0.01}, "end": {"lat_deg": 57.01, "lon_deg": 0.02}}]}),
            "lines.list[1]",
        ),
        (
            "lines",
            serde_json::json!({"list": [
            {"start": {"lat_deg": 57.0, "lon_deg": 0.0}, "end": {"lat_deg": 57.0, "lon_deg": 0.0}},
            {"start": {"lat_deg": 57.0, "lon_deg": 0.01}, "end": {"lat_deg": 57.01, "lon_deg": 0.01}}]}),
            "lines.list[0]",
        ),
        (
            "tide",
            serde_json::json!({"epoch_utc": "2026-06-01T00:00:00Z", "constituents": [{"name": "Z0", "major_m_s": 0.3, "direction_deg": 0, "phase_deg": 0}]}),
            "tide.constituents[0].name",
        ),
        ("order", "random".into(), "order"),
    ];
    for (field, value, path) in cases {
        let mut v = small();
        v[field] = value.clone();
        let err = survey_of(&v).err().unwrap_or_else(|| panic!("{field} = {value} should be refused"));
        assert_eq!(err.path(), path, "{field} = {value}: {err}");
    }
}

/// The second line change is 3 km across but the problem allows 1100 s: it cannot be done, is
/// reported as such, and the last line is still flown after it.
#[test]
fn a_turn_that_cannot_be_made_is_reported_and_the_rest_is_planned() {
    let dir = common::Scratch::new("survey-one-fails");
    let mut p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(problems().join("line-turn.json")).unwrap()).unwrap();
    p["horizon"]["max_s"] = 1100.into();
    p["scene"] = problems().join("steady-tow.json").to_string_lossy().into();
    std::fs::write(dir.join("short.json"), p.to_string()).unwrap();
    let line = |lon: f64, north: bool| {
        let (a, b) = if north { (57.5, 57.5135) } else { (57.5135, 57.5) };
        serde_json::json!({"start": {"lat_deg": a, "lon_deg": lon}, "end": {"lat_deg": b, "lon_deg": lon}})
    };
    let mut v = small();
    v["problem"] = dir.join("short.json").to_string_lossy().into();
    v["lines"] = serde_json::json!({"list": [line(1.25, true), line(1.2584, false), line(1.31, true)]});
    v.as_object_mut().unwrap().remove("tide");
    let survey = survey_of(&v).unwrap();
    let o = plan_survey(&survey, &survey.given_order(), &mut (), &|| false).unwrap();
    assert_eq!((o.lines.len(), o.turns.len()), (3, 2));
    assert_eq!(o.turns[0].verdict, TurnVerdict::Verified);
    assert!(!matches!(o.turns[1].verdict, TurnVerdict::Verified), "{:?}", o.turns[1].verdict);
    assert!(!o.verified() && !o.interrupted);
    // The last line is flown after the failed change, its times carried on.
    assert_eq!(o.lines[2].start_s, o.turns[1].end_s);
    assert!(o.lines[2].end_s > o.lines[2].start_s);
}

/// Four lines 300 m apart: the order is searched on turn times planned in still water, the
/// survey planned in that order (and in the given one where it differs), searched again on the
/// line changes planned in the tide, the shortest kept, and the choice measured against the
/// lower bound.
#[test]
fn the_best_order_is_no_longer_than_the_given_one() {
    let mut v = small();
    v["lines"]["pattern"]["count"] = 4.into();
    v["lines"]["pattern"]["spacing_m"] = 300.into();
    v["lines"]["pattern"]["length_m"] = 1000.into();
    v["order"] = "best".into();
    let survey = survey_of(&v).unwrap();
    let o = towcable::survey::plan_best(&survey, &mut (), &|| false).unwrap();
    let s = o.search.as_ref().expect("the search's record");
    let c = &s.choice;
    // The table has the three offsets the lines make, each planned and verified.
    let offsets: Vec<f64> = c.table.iter().map(|e| e.offset_m.round()).collect();
    assert_eq!(offsets, vec![300.0, 600.0, 900.0]);
    assert!(c.table.iter().all(|e| e.verified && e.turn_s > 0.0));
    // Every line once, the directions alternating.
    let mut lines: Vec<usize> = c.order.iter().map(|f| f.line).collect();
    lines.sort();
    assert_eq!(lines, vec![0, 1, 2, 3]);
    assert!(c.order.windows(2).all(|w| w[0].reversed != w[1].reversed));
    // On the table: no worse than the given order, no better than the bound.
    assert!(c.estimated_turn_s <= c.given_estimated_turn_s + 1e-6);
    assert!(c.lower_bound_turn_s <= c.estimated_turn_s + 1e-6 && c.gap() >= 0.0);
    // Planned in the tide: the table's order, the given one, and the orders searched again on
    // the line changes planned before them, each new; the kept survey is the shortest.
    assert!(o.verified(), "{:?}", o.turns.iter().map(|t| &t.verdict).collect::<Vec<_>>());
    let given = survey.given_order();
    for (k, r) in s.tide_rounds.iter().enumerate() {
        assert!(r.order != c.order && r.order != given && s.tide_rounds[..k].iter().all(|q| q.order != r.order));
    }
    let mut totals = vec![s.chosen_total_s];
    totals.extend(s.given_total_s);
    totals.extend(s.tide_rounds.iter().filter(|r| r.verified).map(|r| r.total_s));
    assert!(totals.contains(&o.total_s()) && totals.iter().all(|t| o.total_s() <= *t), "{totals:?}");
    let json = towcable::survey::survey_json(&survey, &o);
    assert_eq!(json["order_policy"], "best");
    assert!(json["why"].as_str().unwrap().contains("no order's less than"), "{}", json["why"]);
}
