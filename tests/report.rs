//! report.html's content: self-contained, bounded in size however long the run, and holding
//! what the run computed (its shapes, its checks). The page drawn in a browser is tested in
//! python/tests/test_report.py (headless Chromium).

mod common;

use std::process::Command;

use common::Scratch;
use towcable::output::report::{MAX_FRAMES, MAX_NODES};
use towcable::sim::Frames;
use towcable::Scene;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_towcable"))
}

fn problem(name: &str) -> String {
    format!("{}/problems/{name}.json", env!("CARGO_MANIFEST_DIR"))
}

/// The page's data, parsed back from its script element.
fn page_data(page: &str) -> serde_json::Value {
    let start = page.find("id=\"report-data\">").expect("the data element") + "id=\"report-data\">".len();
    let end = start + page[start..].find("</script>").expect("its end");
    serde_json::from_str(&page[start..end]).expect("the data is JSON")
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// Nothing on the page is fetched: no external script, style, image or font.
fn assert_self_contained(page: &str) {
    for needle in ["src=\"", "href=\"http", "<link", "@import", "url(", "fetch(", "XMLHttpRequest"] {
        assert!(!page.contains(needle), "the page refers outside itself: {needle}");
    }
}

#[test]
fn the_u_turns_report_is_small_self_contained_and_holds_its_shapes() {
    let dir = Scratch::new("report-u-turn");
    let o = bin().args(["simulate", &problem("u-turn"), "--quiet", "--out"]).arg(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(page.len() < 2_000_000, "{} bytes", page.len());
    assert_self_contained(&page);
    let d = page_data(&page);
    assert_eq!(d["kind"], "simulate");
    let t = numbers(&d["frames"]["t"]);
    assert!(t.len() > 100 && t.len() <= MAX_FRAMES, "{} frames", t.len());
    assert_eq!((t[0], *t.last().unwrap()), (0.0, 900.0));
    // More frames than the scene's output times (every 30 s), evenly spaced.
    let gaps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(gaps.iter().all(|g| (g - gaps[0]).abs() < 0.6), "uneven frames {gaps:?}");
    // The array (the last 300 m) is what the colour scale marks.
    assert_eq!(numbers(&d["highlight_from_tail_m"]), vec![0.0, 300.0]);
    // The last frame is the run's last shape: shapes.csv's at 900 s, to the page's rounding.
    let csv = std::fs::read_to_string(dir.join("shapes.csv")).unwrap();
    let last: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect::<Vec<f64>>())
        .filter(|r| r[0] == 900.0)
        .collect();
    let k = t.len() - 1;
    let depth = numbers(&d["frames"]["depth"][k]);
    let x = numbers(&d["frames"]["x"][k]);
    assert_eq!(depth.len(), last.len());
    for (j, row) in last.iter().enumerate() {
        assert!((depth[j] - row[4]).abs() <= 0.005 + 1e-9 && (x[j] - row[2]).abs() <= 0.05 + 1e-9, "node {j}");
    }
    // The tail depth panel ends at the summary's final tail depth.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let tail = numbers(&d["panels"][0]["lines"][0]["v"]);
    assert!((tail.last().unwrap() - summary["final"]["tail_depth_m"].as_f64().unwrap()).abs() < 0.006);
}

#[test]
fn a_winch_runs_page_has_the_scopes_panel_and_the_cable_paid_out() {
    let dir = Scratch::new("report-pay-out");
    let o = bin().args(["simulate", &problem("pay-out"), "--quiet", "--out"]).arg(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = page_data(&std::fs::read_to_string(dir.join("report.html")).unwrap());
    let scope = d["panels"].as_array().unwrap().iter().find(|p| p["id"] == "scope").expect("a scope panel");
    let v = numbers(&scope["lines"][0]["v"]);
    assert_eq!((v[0], *v.last().unwrap()), (1000.0, 1100.0));
    // The shapes run over the cable as it is out: 1300 m, then 1400 m.
    let s = |k: usize| *numbers(&d["frames"]["s"][k]).last().unwrap();
    let last = d["frames"]["s"].as_array().unwrap().len() - 1;
    assert_eq!((s(0), s(last)), (1300.0, 1400.0));
    // The array is still the last 300 m.
    assert_eq!(numbers(&d["highlight_from_tail_m"]), vec![0.0, 300.0]);
    // Without a winch there is no such panel.
    let u = Scratch::new("report-no-winch");
    let o = bin().args(["simulate", &problem("u-turn"), "--quiet", "--out"]).arg(u.path()).output().unwrap();
    assert!(o.status.success());
    let d = page_data(&std::fs::read_to_string(u.join("report.html")).unwrap());
    assert!(d["panels"].as_array().unwrap().iter().all(|p| p["id"] != "scope"));
}

#[test]
fn a_long_fine_run_keeps_its_page_bounded() {
    // 3600 s on 400 segments, shapes at every 2 s step: 1801 output times of 401 nodes.
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(problem("u-turn")).unwrap()).unwrap();
    v["discretisation"]["segments"] = 400.into();
    v["discretisation"]["time_step_s"] = 2.0.into();
    v["discretisation"]["duration_s"] = 3600.into();
    v["discretisation"]["output_interval_s"] = 2.0.into();
    v["effects"] = serde_json::json!([]);
    let setup = Scene::from_json(&v.to_string()).unwrap().build().unwrap();
    let mut frames = Frames::new(setup.settings.duration, MAX_FRAMES);
    let result = setup.simulate(&mut [&mut frames]);
    assert_eq!(result.status, towcable::sim::Status::Completed);
    let shapes = frames.into_shapes();
    let lengths: Vec<f64> = setup.model.sections.iter().map(|s| s.length).collect();
    let page = towcable::output::report::html(&towcable::output::report::Report::simulate(
        "long",
        "",
        &shapes,
        &result.records,
        &lengths,
    ));
    assert!(page.len() < 2_000_000, "{} bytes", page.len());
    let d = page_data(&page);
    let frames = d["frames"]["x"].as_array().unwrap();
    assert!(frames.len() <= MAX_FRAMES);
    assert!(frames.iter().all(|f| f.as_array().unwrap().len() <= MAX_NODES + 1));
    // The thinned nodes keep the tow point and the tail.
    let s = numbers(&d["frames"]["s"][0]);
    assert_eq!((s[0], *s.last().unwrap()), (0.0, 1300.0));
}

/// Frames told a shorter run than they get stay within their cap, evenly spaced, first and last
/// kept.
#[test]
fn frames_stay_bounded_when_the_run_is_longer_than_told() {
    let setup = Scene::from_file(std::path::Path::new(&problem("u-turn"))).unwrap().build().unwrap();
    for (told, cap) in [(900.0, 20), (90.0, 20), (10.0, 7)] {
        let mut frames = Frames::new(told, cap);
        setup.simulate(&mut [&mut frames]);
        let t: Vec<f64> = frames.into_shapes().iter().map(|s| s.t).collect();
        assert!(t.len() <= cap && t.len() >= cap / 2 - 1, "told {told} s: {} frames", t.len());
        assert_eq!((t[0], *t.last().unwrap()), (0.0, 900.0), "told {told} s");
        let gaps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let body = &gaps[..gaps.len() - 1];
        assert!(body.iter().all(|g| (g - body[0]).abs() < 0.51), "told {told} s: uneven {t:?}");
    }
}

#[test]
fn a_plans_report_lists_its_checks_and_its_ensembles_its_worst_runs() {
    let dir = Scratch::new("report-plan");
    let o = bin().args(["plan", &problem("line-turn"), "--quiet", "--out"]).arg(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert_self_contained(&page);
    let d = page_data(&page);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("verification.json")).unwrap()).unwrap();
    let checks = v["checks"].as_array().unwrap();
    let rows = d["checks"].as_array().unwrap();
    assert_eq!(rows.len(), checks.len());
    for (r, c) in rows.iter().zip(checks) {
        for key in ["name", "limit", "value", "margin", "passed"] {
            assert_eq!(r[key], c[key], "{key} of {}", c["name"]);
        }
    }
    assert_eq!(d["verdict"], v["passed"]);
    // The deepest frame's constrained nodes reach the check's deepest within the frames'
    // sampling, and never past it.
    let band = numbers(&d["depth_band_m"]);
    assert_eq!(band, vec![232.0, 292.0]);
    let [near, far] = <[f64; 2]>::try_from(numbers(&d["highlight_from_tail_m"])).unwrap();
    let mut deepest = f64::NEG_INFINITY;
    for (s, depth) in d["frames"]["s"].as_array().unwrap().iter().zip(d["frames"]["depth"].as_array().unwrap()) {
        let (s, depth) = (numbers(s), numbers(depth));
        let tail = *s.last().unwrap();
        for (sj, dj) in s.iter().zip(&depth) {
            if tail - sj >= near - 1e-6 && tail - sj <= far + 1e-6 {
                deepest = deepest.max(*dj);
            }
        }
    }
    let checked = v["deepest_m"].as_f64().unwrap();
    assert!(deepest <= checked + 0.01 && deepest > checked - 1.0, "frames {deepest} m, check {checked} m");
    // The worst moment is the smallest margin's: line-turn's is the shallow edge.
    assert!(d["worst"][0]["label"].as_str().unwrap().starts_with("shallowest"));

    // That plan flown in a few worlds of the robust problem's uncertainty: some runs miss.
    let ens = Scratch::new("report-ensemble");
    let o = bin()
        .args(["ensemble", &problem("line-turn-robust"), "--runs", "6", "--seed", "3", "--quiet", "--plan"])
        .arg(dir.path())
        .arg("--out")
        .arg(ens.path())
        .output()
        .unwrap();
    assert!(o.status.code().is_some(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ens.join("ensemble.json")).unwrap()).unwrap();
    let d = page_data(&std::fs::read_to_string(ens.join("report.html")).unwrap());
    let e = &d["ensemble"];
    for key in ["runs", "passed", "straight_breaks"] {
        assert_eq!(e[key], summary[key], "{key}");
    }
    assert_eq!(e["interval_95"], summary["pass_fraction_95"]);
    assert!(summary["worst_run"].is_u64(), "no run missed: the test needs one that does");
    // The worst run is the one animated, flown again over the whole maneuver, and the first of
    // the worst runs, which come by their miss.
    assert_eq!(e["shown_run"], summary["worst_run"]);
    assert_eq!(e["worst_runs"][0][0], summary["worst_run"]);
    let misses: Vec<f64> = e["worst_runs"].as_array().unwrap().iter().map(|r| r[2].as_f64().unwrap()).collect();
    assert!(
        misses.windows(2).all(|w| w[0] >= w[1]) && misses.len() == 6 - summary["passed"].as_u64().unwrap() as usize
    );
    let t = numbers(&d["frames"]["t"]);
    assert!(t.len() > 100 && t[0] == 0.0);
    assert!(d["worst"][0]["label"].as_str().unwrap().starts_with(&format!("run {}:", summary["worst_run"])));
}
