//! The command line end to end on the shipped problems.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::Scratch;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_towcable"))
}

fn problem(name: &str) -> String {
    format!("{}/problems/{name}.json", env!("CARGO_MANIFEST_DIR"))
}

/// An output directory for one test, removed with it (the command creates the directory).
fn out_dir(name: &str) -> Scratch {
    let d = Scratch::new(&format!("cli-{name}"));
    let _ = std::fs::remove_dir(d.path());
    d
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn steady_writes_summary_and_shape() {
    let dir = out_dir("steady");
    let o = bin().args(["steady", &problem("steady-tow"), "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&dir);
    assert_eq!(s["status"], "completed");
    for key in ["effects", "nodes", "time_step_s", "steps", "wall_time_s"] {
        assert!(!s[key].is_null(), "summary lacks {key}");
    }
    let depth = s["final"]["tail_depth_m"].as_f64().unwrap();
    let tension = s["final"]["tow_tension_n"].as_f64().unwrap();
    assert!(depth > 100.0 && depth < 500.0 && tension > 1000.0 && tension < 30000.0, "{depth} {tension}");
    let shape = std::fs::read_to_string(dir.join("shape.csv")).unwrap();
    assert!(shape.starts_with("s_m,x_m,y_m,depth_m,tension_n\n"));
    assert_eq!(shape.lines().count(), 1 + s["nodes"].as_u64().unwrap() as usize);
    assert!(std::fs::read_to_string(dir.join("shape.svg")).unwrap().starts_with("<svg"));
}

#[test]
fn simulate_u_turn_writes_results_quietly() {
    let dir = out_dir("uturn");
    let o = bin().args(["simulate", &problem("u-turn"), "--quiet", "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stderr.is_empty(), "--quiet printed: {}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&dir);
    assert_eq!(s["status"], "completed");
    assert_eq!(s["nodes"], 101);
    assert_eq!(s["time_step_s"], 0.5);
    let ex = &s["extremes"];
    let (dmin, dmax) = (ex["tail_depth_m"][0].as_f64().unwrap(), ex["tail_depth_m"][1].as_f64().unwrap());
    assert!(dmax > dmin + 5.0, "the turn moves the array: {dmin} .. {dmax}");
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let header: Vec<&str> = ts.lines().next().unwrap().split(',').collect();
    for col in ["t_s", "tow_x_m", "tow_y_m", "tail_x_m", "tail_y_m", "tail_depth_m", "tow_tension_n", "min_tension_n"] {
        assert!(header.contains(&col), "timeseries lacks {col}");
    }
    assert_eq!(ts.lines().count(), 1 + 1801);
    let last: Vec<f64> = ts.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(last[0], 900.0);
    // After the 180 degree turn the vessel heads south, displaced east by the turn's diameter.
    let r = 3.0 / 0.3f64.to_radians();
    assert!((last[1] - 2.0 * r).abs() < 1e-3, "tow x {}", last[1]);
    assert!(dir.join("shapes.csv").exists());
    let plot = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(
        plot.starts_with("<svg") && plot.matches("<path").count() >= 4,
        "a plot with the track, depth and tensions"
    );
}

#[test]
fn crash_stop_fails_as_slack_and_keeps_its_results() {
    let dir = out_dir("stop");
    let o = bin().args(["simulate", &problem("stop"), "--quiet", "--out"]).arg(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let s = summary(&dir);
    assert_eq!(s["status"], "failed");
    let f = &s["failure"];
    let t = f["time_s"].as_f64().unwrap();
    assert!(t > 60.0 && t < 80.0, "fails during the stop: {t}");
    assert!(f["node"].as_u64().is_some());
    assert!(f["reason"].as_str().unwrap().contains("bending"));
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let last_t: f64 = ts.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert!(last_t >= 60.0, "results up to the failure are kept: {last_t}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("slack"));
    // A slack step converged and was refused: there is no residual to report.
    assert!(!err.contains("residual"), "{err}");
    assert!(f["residual"].is_null());
}

#[test]
fn without_out_each_file_and_command_writes_its_own_directory() {
    let cwd = Scratch::new("cli-default-out");
    let run = |args: &[&str]| {
        let o = bin().args(args).arg("--quiet").current_dir(cwd.path()).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["steady", &problem("steady-tow")]);
    run(&["steady", &problem("u-turn")]);
    assert!(cwd.join("out/steady-tow-steady/summary.json").exists());
    assert!(cwd.join("out/u-turn-steady/summary.json").exists(), "the second run cleared the first's");
}

#[test]
fn progress_into_a_log_is_plain_lines() {
    // stderr is a pipe here, as in a batch job's log: the bar becomes lines, the last at 100 %.
    let dir = out_dir("progress");
    let o = bin().args(["simulate", &problem("u-turn"), "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("simulate: ")).collect();
    assert!(lines.len() >= 2, "{err}");
    assert!(lines.last().unwrap().contains("100% (900/900 s simulated)"), "{err}");
    assert!(!err.contains('\r') && !err.contains('\u{1b}'), "no terminal control in a log: {err:?}");
    let o = bin().args(["simulate", &problem("u-turn"), "--quiet", "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success() && o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn plan_announces_its_smoothing_phase_and_says_what_its_time_covers() {
    let dir = out_dir("plan-progress");
    let o = bin().args(["plan", &problem("line-turn-on-line"), "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("smoothing from ") && err.contains("over the least time"), "{err}");
    let last = err.lines().last().unwrap();
    assert!(last.starts_with("verified plan: ") && last.contains("planned and checked in "), "{last}");
}

#[test]
fn bad_scene_exits_2_naming_the_field() {
    let dir = out_dir("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(problem("u-turn")).unwrap()).unwrap();
    v["cable"]["sections"][0]["ea_n"] = (-1.0).into();
    let path = dir.join("bad.json");
    std::fs::write(&path, v.to_string()).unwrap();
    let o = bin().arg("simulate").arg(&path).arg("--out").arg(dir.join("out")).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("cable.sections[0].ea_n"), "{err}");
}

#[test]
fn plan_reports_an_impossible_band_and_writes_its_files() {
    let dir = out_dir("plan-impossible");
    let o = bin().args(["plan", &problem("impossible"), "--quiet", "--out"]).arg(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["status"], "infeasible");
    let which = plan["infeasible_constraint"].as_str().unwrap();
    assert!(which == "depth_deep" || which == "depth_shallow", "{which}");
    assert!(plan["infeasible_by"].as_f64().unwrap() > 30.0);
    let check: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("verification.json")).unwrap()).unwrap();
    assert_eq!(check["passed"], false);
    assert!(check["max_depth_violation_m"].as_f64().unwrap() > 0.0);
    assert!(std::fs::read_to_string(dir.join("iterations.csv")).unwrap().lines().count() > 1);
    assert!(std::fs::read_to_string(dir.join("plan.svg")).unwrap().starts_with("<svg"));
}

#[test]
fn plan_writes_a_check_scene_that_replays_the_check() {
    let dir = out_dir("plan-replay");
    let o = bin().args(["plan", &problem("line-turn"), "--quiet", "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let check: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("verification.json")).unwrap()).unwrap();
    let replay = dir.join("replay");
    let o =
        bin().args(["simulate", "--quiet", "--out"]).arg(&replay).arg(dir.join("check-scene.json")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&replay);
    let (a, b) = (check["max_tow_tension_n"].as_f64().unwrap(), s["extremes"]["tow_tension_n"][1].as_f64().unwrap());
    assert!((a - b).abs() < 1e-6 * a, "the replay is the check: {a} vs {b}");
    // Every check is listed, and passed is their conjunction.
    let checks = check["checks"].as_array().unwrap();
    assert!(checks.len() >= 6);
    assert_eq!(check["passed"].as_bool().unwrap(), checks.iter().all(|c| c["passed"].as_bool().unwrap()));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["status"], "converged");
    assert!(plan["smoothness"]["turn_rate_variation_over_peak"].as_f64().unwrap() > 0.0);
    // iterations.csv names each iteration's phase: the least time, then the smoothing.
    let mut rd = csv::Reader::from_path(dir.join("iterations.csv")).unwrap();
    let phase = rd.headers().unwrap().iter().position(|h| h == "phase").expect("a phase column");
    let phases: Vec<String> = rd.records().map(|r| r.unwrap()[phase].to_string()).collect();
    assert!(phases.iter().all(|p| p == "objective" || p == "smoothing"), "{phases:?}");
    let first_smoothing = phases.iter().position(|p| p == "smoothing").expect("line-turn.json smooths");
    assert_eq!(phases[0], "objective");
    assert!(first_smoothing > 0);
    // Each iteration's Clarabel work: at least the passes its note names (one solve each), at
    // least one interior-point iteration per solve; plan.json sums them over the rounds.
    let mut rd = csv::Reader::from_path(dir.join("iterations.csv")).unwrap();
    let headers = rd.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).expect(name);
    let (note, solves, ipm) = (col("subproblem"), col("qp_solves"), col("interior_point_iterations"));
    let (mut total_solves, mut total_ipm) = (0, 0);
    for r in rd.records() {
        let r = r.unwrap();
        let passes: usize = r[note].split(" pass(es)").next().unwrap().rsplit(' ').next().unwrap().parse().unwrap();
        let (s, i): (usize, usize) = (r[solves].parse().unwrap(), r[ipm].parse().unwrap());
        assert!(s >= passes && i >= s, "{:?}", r);
        total_solves += s;
        total_ipm += i;
    }
    assert_eq!(plan["qp_solves"].as_u64().unwrap() as usize, total_solves);
    assert_eq!(plan["interior_point_iterations"].as_u64().unwrap() as usize, total_ipm);
    // helm.csv: every knot and no gap over 5 s; with the problem's origin, its first point is
    // the origin, in helm.csv, plan.gpx and plan.geojson.
    let spec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(problem("line-turn")).unwrap()).unwrap();
    let (lat0, lon0) = (spec["origin"]["lat_deg"].as_f64().unwrap(), spec["origin"]["lon_deg"].as_f64().unwrap());
    let mut rd = csv::Reader::from_path(dir.join("helm.csv")).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header, ["t_s", "x_m", "y_m", "heading_deg", "speed_m_s", "turn_rate_deg_s", "lat_deg", "lon_deg"]);
    let rows: Vec<Vec<f64>> =
        rd.records().map(|r| r.unwrap().iter().map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    assert!(rows.windows(2).all(|w| w[1][0] - w[0][0] <= 5.0 + 1e-9 && w[1][0] > w[0][0]));
    let knots = plan["t_s"].as_array().unwrap();
    for t in knots {
        let t = t.as_f64().unwrap();
        assert!(rows.iter().any(|r| (r[0] - t).abs() < 1e-9), "knot {t} in helm.csv");
    }
    assert!(rows[0][0] == 0.0 && rows[0][6] == lat0 && rows[0][7] == lon0, "{:?}", rows[0]);
    let gpx = gpx::read(std::io::BufReader::new(std::fs::File::open(dir.join("plan.gpx")).unwrap())).unwrap();
    assert_eq!(gpx.version, gpx::GpxVersion::Gpx11);
    assert_eq!(gpx.routes[0].points.len(), knots.len());
    let first = gpx.routes[0].points[0].point();
    assert!((first.y() - lat0).abs() < 1e-9 && (first.x() - lon0).abs() < 1e-9);
    assert_eq!(gpx.tracks[0].segments[0].points.len(), rows.len());
    let geo: geojson::GeoJson = std::fs::read_to_string(dir.join("plan.geojson")).unwrap().parse().unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = geo else { panic!("a feature collection") };
    assert_eq!(fc.features.len(), 1 + knots.len());
    // The ensemble of a problem without uncertainty: every run is the verified check, passed.
    let ens = dir.join("ensemble");
    let o = bin()
        .args(["ensemble", &problem("line-turn"), "--runs", "3", "--seed", "5", "--quiet", "--plan"])
        .arg(&dir)
        .arg("--out")
        .arg(&ens)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ens.join("ensemble.json")).unwrap()).unwrap();
    assert_eq!((e["runs"].as_u64(), e["passed"].as_u64(), e["pass_fraction"].as_f64()), (Some(3), Some(3), Some(1.0)));
    let mut rd = csv::Reader::from_path(ens.join("ensemble.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 3);
    assert!(std::fs::read_to_string(ens.join("ensemble.svg")).unwrap().starts_with("<svg"));
    let deepest = rd.headers().unwrap().iter().position(|h| h == "deepest_m").unwrap();
    let d: f64 = rows[0][deepest].parse().unwrap();
    assert!((d - check["deepest_m"].as_f64().unwrap()).abs() < 1e-9, "the exact world is the check: {d}");
    // With uncertainty, two shards merged are the whole ensemble, row for row; a missing shard
    // and a shard of another seed are refused.
    let mut spec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(problem("line-turn")).unwrap()).unwrap();
    spec["scene"] = serde_json::json!(format!("{}/problems/steady-tow.json", env!("CARGO_MANIFEST_DIR")));
    spec["uncertainty"] =
        serde_json::json!({"current_speed_m_s": {"range": [0, 0.2]}, "drag_scale": {"mean": 1, "std": 0.05}});
    let uncertain = dir.join("uncertain.json");
    std::fs::write(&uncertain, spec.to_string()).unwrap();
    let ensemble = |shard: &str, seed: &str, out: &std::path::Path| {
        bin()
            .args(["ensemble", "--runs", "4", "--seed", seed, "--shard", shard, "--quiet", "--plan"])
            .arg(&dir)
            .arg("--out")
            .arg(out)
            .arg(&uncertain)
            .output()
            .unwrap()
    };
    let (whole, s1, s2, other) = (dir.join("whole"), dir.join("s1"), dir.join("s2"), dir.join("other"));
    ensemble("1/1", "11", &whole);
    ensemble("1/2", "11", &s1);
    ensemble("2/2", "11", &s2);
    ensemble("2/2", "12", &other);
    let merged = dir.join("merged");
    let o = bin().args(["ensemble", "merge", "--quiet"]).arg(&s2).arg(&s1).arg("--out").arg(&merged).output().unwrap();
    assert!(o.status.code().unwrap() <= 1, "{}", String::from_utf8_lossy(&o.stderr));
    let read = |d: &std::path::Path| std::fs::read_to_string(d.join("ensemble.csv")).unwrap();
    assert_eq!(read(&merged), read(&whole));
    let js = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("ensemble.json")).unwrap()).unwrap()
    };
    for k in [
        "runs",
        "passed",
        "pass_fraction",
        "pass_fraction_95",
        "straight_breaks",
        "pass_fraction_where_straight_holds",
        "worst_run",
        "worst_constraint",
    ] {
        assert_eq!(js(&merged)[k], js(&whole)[k], "{k}");
    }
    // The same seed gives the same file byte for byte with one thread and with two.
    for threads in ["1", "2"] {
        let out = dir.join(format!("threads{threads}"));
        let o = bin()
            .env("RAYON_NUM_THREADS", threads)
            .args(["ensemble", "--runs", "4", "--seed", "11", "--quiet", "--plan"])
            .arg(&dir)
            .arg("--out")
            .arg(&out)
            .arg(&uncertain)
            .output()
            .unwrap();
        assert!(o.status.code().unwrap() <= 1, "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(read(&out).as_bytes(), read(&whole).as_bytes(), "{threads} thread(s)");
    }
    let o = bin().args(["ensemble", "merge", "--quiet"]).arg(&s1).arg("--out").arg(dir.join("m2")).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("missing shard(s) 2/2"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = bin()
        .args(["ensemble", "merge", "--quiet"])
        .arg(&s1)
        .arg(&other)
        .arg("--out")
        .arg(dir.join("m3"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("seed"), "{}", String::from_utf8_lossy(&o.stderr));
    // A shard of another problem (the same path, other contents) is refused too.
    let moved = dir.join("moved");
    spec["uncertainty"]["drag_scale"] = serde_json::json!({"mean": 1, "std": 0.1});
    std::fs::write(&uncertain, spec.to_string()).unwrap();
    ensemble("2/2", "11", &moved);
    let o = bin()
        .args(["ensemble", "merge", "--quiet"])
        .arg(&s1)
        .arg(&moved)
        .arg("--out")
        .arg(dir.join("m4"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("problem_digest"), "{}", String::from_utf8_lossy(&o.stderr));
    // A bad shard is named.
    let o = bin()
        .args(["ensemble", &problem("line-turn"), "--shard", "3/2", "--quiet", "--plan"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A small turn as a scene file in its own scratch directory, for the studies.
fn small_scene(name: &str) -> (Scratch, PathBuf) {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(problem("u-turn")).unwrap()).unwrap();
    v["cable"]["sections"][0]["length_m"] = 300.0.into();
    v["cable"]["sections"][1]["length_m"] = 100.0.into();
    v["discretisation"]["segments"] = 16.into();
    v["discretisation"]["time_step_s"] = 1.0.into();
    v["discretisation"]["duration_s"] = 120.0.into();
    let dir = Scratch::new(&format!("cli-scene-{name}"));
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, v.to_string()).unwrap();
    (dir, path)
}

#[test]
fn study_commands_write_their_tables_and_name_bad_input() {
    let (_scene_dir, scene) = small_scene("study");
    let dir = out_dir("study-accuracy");
    let o = bin()
        .args([
            "study",
            "accuracy",
            "--quiet",
            "--segments",
            "8,16",
            "--time-steps",
            "1",
            "--effects",
            "reduced,all",
            "--out",
        ])
        .arg(&dir)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stderr.is_empty(), "quiet: {}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.join("accuracy.csv")).unwrap();
    // Four fixed-step rows (2 grids x 2 effect sets), and per effect set one adaptive row for
    // each default tolerance (0.1 and 0.01 m) on the scene's own grid.
    assert_eq!(csv.lines().count(), 1 + 4 + 4);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let tol_col = header.iter().position(|h| *h == "position_tol_m").unwrap();
    let tols: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').nth(tol_col).unwrap()).collect();
    assert_eq!(tols.iter().filter(|t| t.is_empty()).count(), 4, "{csv}");
    assert_eq!(tols.iter().filter(|t| **t == "0.1" || **t == "0.01").count(), 4, "{csv}");
    for f in ["accuracy.md", "accuracy.svg", "accuracy.json"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let o = bin()
        .args(["study", "accuracy", "--effects", "bending+twist", "--out"])
        .arg(&dir)
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("twist"));

    let dir = out_dir("study-reduced");
    let o = bin().args(["study", "reduced", "--quiet", "--out"]).arg(&dir).arg(&scene).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(dir.join("reduced.md")).unwrap();
    assert!(md.contains("reduced vs all") && md.contains("+bending vs reduced"), "{md}");

    let dir = out_dir("study-sweep");
    for i in 1..=2 {
        let shard = format!("{i}/2");
        let o = bin()
            .args(["study", "sweep", "--quiet", "--speeds", "2,3", "--rates", "1,2", "--shard", &shard, "--out"])
            .arg(dir.join(format!("shard-{i}")))
            .arg(&scene)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let o = bin()
        .args(["study", "merge", "--quiet"])
        .args([dir.join("shard-1"), dir.join("shard-2")])
        .arg("--out")
        .arg(dir.join("merged"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(dir.join("merged/sweep.csv")).unwrap().lines().count(), 1 + 4);
    assert!(std::fs::read_to_string(dir.join("merged/sweep.svg")).unwrap().starts_with("<svg"));
    // The sweep's old first shard, 0/n, is refused naming the new form; so is a shard past n.
    let o = bin().args(["study", "sweep", "--shard", "0/2", "--out"]).arg(&dir).arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--shard `0/2`: shards count from 1: use 1/2 to 2/2"), "{err}");
    let o = bin().args(["study", "sweep", "--shard", "3/2", "--out"]).arg(&dir).arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// `--vtk`: a shape per output time (and per twentieth of a plan's check) as .vtu, their
/// collection as .pvd with the times, an earlier run's shapes cleared; without it, none.
#[test]
fn vtk_writes_a_shape_per_output_time_and_their_collection() {
    let dir = out_dir("vtk");
    let o = bin().args(["-q", "simulate", &problem("u-turn"), "--vtk", "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pvd = std::fs::read_to_string(dir.join("shapes.pvd")).unwrap();
    let times: Vec<f64> =
        pvd.split("timestep=\"").skip(1).map(|s| s[..s.find('"').unwrap()].parse().unwrap()).collect();
    // u-turn.json: 900 s with an output every 30 s, the first and last included.
    assert_eq!(times.len(), 31);
    assert_eq!((times[0], times[30]), (0.0, 900.0));
    let shape = std::fs::read_to_string(dir.join("vtk/shapes_0030.vtu")).unwrap();
    assert!(shape.contains("NumberOfPoints=\"101\" NumberOfCells=\"100\""));
    for name in ["tension_n", "depth_m", "s_m", "curvature_1_m", "section"] {
        assert!(shape.contains(&format!("Name=\"{name}\"")), "{name}");
    }
    // Run again without --vtk: the earlier shapes go.
    let o = bin().args(["-q", "simulate", &problem("u-turn"), "--out"]).arg(&dir).output().unwrap();
    assert!(o.status.success());
    assert!(!dir.join("vtk").exists() && !dir.join("shapes.pvd").exists());
    // A plan's check.
    let plan = out_dir("vtk-plan");
    let o = bin().args(["-q", "plan", &problem("line-turn-on-line"), "--vtk", "--out"]).arg(&plan).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pvd = std::fs::read_to_string(plan.join("check.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 21, "{pvd}");
    assert!(plan.join("vtk/check_0020.vtu").is_file());
}
