//! Nothing lost, nothing silently wrong: results stream to disk, an interrupted run keeps them
//! and says so, an output directory holds one run, and runaway or malformed input is refused
//! with a named error.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::Scratch;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_towcable"))
}

fn dir(name: &str) -> Scratch {
    Scratch::new(&format!("lost-{name}"))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The shipped u-turn with its scene's duration (and its output interval) set, written to `d`.
fn u_turn(d: &Path, duration: f64, interval: Option<f64>) -> PathBuf {
    let mut v = json(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json")));
    v["discretisation"]["duration_s"] = duration.into();
    if let Some(i) = interval {
        v["discretisation"]["output_interval_s"] = i.into();
    }
    let p = d.join("scene.json");
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

fn lines(p: &Path) -> usize {
    std::fs::read_to_string(p).unwrap().lines().count()
}

/// Runs the command to its end; its exit code and peak resident memory, KiB (its own, by
/// wait4: the other tests' children running meanwhile do not count).
// Reaped by wait4 below, which also gives its resource usage.
#[allow(clippy::zombie_processes)]
fn run_measured(cmd: &mut Command) -> (i32, i64) {
    let child = cmd.spawn().unwrap();
    let mut status = 0;
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t);
    (libc::WEXITSTATUS(status), usage.ru_maxrss)
}

#[test]
fn memory_does_not_grow_with_the_run() {
    let d = dir("memory");
    let short = u_turn(&d, 900.0, None);
    let (code, peak_short) =
        run_measured(bin().args(["simulate", "--quiet", "--out"]).arg(d.join("short")).arg(&short));
    assert_eq!(code, 0);
    let long = u_turn(&d, 18_000.0, None);
    let (code, peak_long) = run_measured(bin().args(["simulate", "--quiet", "--out"]).arg(d.join("long")).arg(&long));
    assert_eq!(code, 0);
    eprintln!("peak memory: 900 s run {peak_short} KiB, 18000 s run {peak_long} KiB");
    assert!((peak_long as f64) < 1.5 * peak_short as f64, "{peak_long} KiB against {peak_short} KiB");
    // Everything was still written: a row per step and the shapes.
    assert_eq!(lines(&d.join("long/timeseries.csv")), 1 + 36_001);
    let s = json(&d.join("long/summary.json"));
    assert_eq!(s["status"], "completed");
    assert_eq!(s["simulated_time_s"], 18_000.0);
}

#[test]
fn an_interrupted_run_keeps_its_results_and_says_so() {
    let d = dir("interrupt");
    let scene = u_turn(&d, 200_000.0, Some(10.0));
    let out = d.join("out");
    let child = bin()
        .args(["simulate", "--quiet", "--out"])
        .arg(&out)
        .arg(&scene)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let done = child.wait_with_output().unwrap();
    assert_eq!(done.status.code(), Some(130), "SIGTERM stops the run with exit 130");
    // Even with --quiet, an interrupt is said, with where the results are.
    let said = String::from_utf8_lossy(&done.stderr);
    assert!(said.starts_with("interrupted at t = ") && said.contains(&out.display().to_string()), "{said}");
    let s = json(&out.join("summary.json"));
    let reached = s["simulated_time_s"].as_f64().unwrap();
    assert_eq!(s["status"], "interrupted");
    assert!(reached > 10.0 && reached < 200_000.0, "{reached}");
    assert!(s["extremes"]["tail_depth_m"][1].as_f64().unwrap() > 200.0, "the extremes so far");
    // The time series up to the stop, a row per 0.5 s step, and its shapes.
    let rows = lines(&out.join("timeseries.csv")) - 1;
    assert_eq!(rows as f64, reached / 0.5 + 1.0, "{rows} rows for {reached} s");
    let last_shape: f64 = std::fs::read_to_string(out.join("shapes.csv"))
        .unwrap()
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(last_shape, reached, "the last shape is the state reached");
}

#[test]
fn an_output_directory_holds_one_run() {
    let d = dir("one-run");
    let scene = u_turn(&d, 60.0, None);
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    assert!(bin().args(["simulate", "--quiet", "--out"]).arg(&out).arg(&scene).status().unwrap().success());
    assert!(out.join("timeseries.csv").exists());
    assert!(bin().args(["steady", "--quiet", "--out"]).arg(&out).arg(&scene).status().unwrap().success());
    // The steady run's files only, and the user's own file untouched.
    for gone in ["timeseries.csv", "shapes.csv", "plot.svg"] {
        assert!(!out.join(gone).exists(), "{gone} of the earlier run is gone");
    }
    assert_eq!(json(&out.join("summary.json"))["command"], "steady");
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
}

#[test]
fn no_run_removes_or_overwrites_its_own_input() {
    // A scene named as a file the run writes, in the output directory: refused, untouched.
    let d = dir("own-input");
    let scene = u_turn(&d, 60.0, None);
    let summary = d.join("summary.json");
    std::fs::copy(&scene, &summary).unwrap();
    let before = std::fs::read(&summary).unwrap();
    let o = bin().args(["simulate", "--quiet", "--out"]).arg(d.path()).arg(&summary).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("its own input") && err.contains("summary.json"), "{err}");
    assert_eq!(std::fs::read(&summary).unwrap(), before);
    // A problem file called plan.json planned into its own directory, and the plan's check
    // scene flown into the plan's directory: refused, untouched.
    let mut problem = json(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json")));
    problem["scene"] = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json").into();
    let plan = d.join("plan.json");
    std::fs::write(&plan, problem.to_string()).unwrap();
    let o = bin().args(["plan", "--quiet", "--out"]).arg(d.path()).arg(&plan).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(json(&plan), problem);
    let check = d.join("check-scene.json");
    std::fs::copy(&scene, &check).unwrap();
    let o = bin().args(["simulate", "--quiet", "--out"]).arg(d.path()).arg(&check).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(check.exists());
    // The same input into another directory runs.
    assert!(bin().args(["simulate", "--quiet", "--out"]).arg(d.join("out")).arg(&check).status().unwrap().success());
}

fn exit2_naming(scene: &Path, field: &str) {
    let o = bin().args(["simulate", "--quiet", "--out"]).arg(scene.with_extension("out")).arg(scene).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(field), "names `{field}`: {err}");
}

#[test]
fn runaway_requests_are_refused_with_a_named_error() {
    let d = dir("runaway");
    // A tiny output interval used to spin forever.
    exit2_naming(&u_turn(&d, 900.0, Some(1e-300)), "discretisation.output_interval_s");
    // 2e7 steps.
    let mut v = json(&u_turn(&d, 1e7, None));
    v["discretisation"]["time_step_s"] = 0.5.into();
    let p = d.join("steps.json");
    std::fs::write(&p, v.to_string()).unwrap();
    exit2_naming(&p, "discretisation.time_step_s");
    // Reading a device that never ends is refused, not read until memory runs out.
    let o = bin().args(["steady", "--quiet", "--out"]).arg(d.join("zero")).arg("/dev/zero").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("MiB"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn one_document_per_file_a_byte_order_mark_allowed() {
    let d = dir("document");
    let text = std::fs::read_to_string(u_turn(&d, 60.0, None)).unwrap();
    let p = d.join("trailing.json");
    std::fs::write(&p, format!("{text} {{\"more\": 1}}")).unwrap();
    let o = bin().args(["steady", "--quiet", "--out"]).arg(d.join("t")).arg(&p).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "trailing characters after the document are refused");
    assert!(String::from_utf8_lossy(&o.stderr).contains("trailing"), "{}", String::from_utf8_lossy(&o.stderr));
    let p = d.join("bom.json");
    std::fs::write(&p, format!("\u{feff}{text}")).unwrap();
    let o = bin().args(["steady", "--quiet", "--out"]).arg(d.join("b")).arg(&p).output().unwrap();
    assert!(o.status.success(), "a UTF-8 byte-order mark is skipped: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_run_pushed_into_compression_says_so() {
    // The shipped crash stop with bending, stopping at 2 m/s^2 instead of 1, runs through its
    // slack phase and pushes the cable to about -170 N (the shipped one reaches about -7 N).
    let d = dir("compression");
    let out = d.join("out");
    let mut scene: serde_json::Value =
        serde_json::from_str(include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/stop-full.json"))).unwrap();
    scene["tow_point"]["legs"][1]["speed"]["accel_m_s2"] = 2.0.into();
    scene["discretisation"]["duration_s"] = 120.0.into();
    scene.as_object_mut().unwrap().remove("$schema");
    let hard = d.join("hard-stop.json");
    std::fs::write(&hard, scene.to_string()).unwrap();
    let o = bin().args(["simulate", "--quiet", "--out"]).arg(&out).arg(&hard).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&out.join("summary.json"));
    let least = s["least_tension_n"].as_f64().unwrap();
    assert!(least < -10.0, "{least}");
    assert_eq!(s["compression_beyond_slack_law"], true);
    assert!(s["warnings"][0].as_str().unwrap().contains("compression"));
    // The straight tow does not.
    let calm = u_turn(&d, 60.0, None);
    assert!(bin().args(["simulate", "--quiet", "--out"]).arg(d.join("calm")).arg(&calm).status().unwrap().success());
    let s = json(&d.join("calm/summary.json"));
    assert_eq!(s["compression_beyond_slack_law"], false);
    assert_eq!(s["warnings"].as_array().unwrap().len(), 0);
}

#[test]
fn a_goal_outside_the_vessel_limits_is_refused() {
    let d = dir("goal");
    let mut v = json(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json")));
    v["scene"] = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json").into();
    for bad in [5.0, -1.0, 1e300] {
        v["goal"]["speed_m_s"] = bad.into();
        let p = d.join("goal.json");
        std::fs::write(&p, v.to_string()).unwrap();
        let o = bin().args(["plan", "--quiet", "--out"]).arg(d.join("out")).arg(&p).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("goal.speed_m_s") && err.contains("limits.speed_m_s"), "{err}");
    }
}

/// Starts `args`, sends SIGTERM after `after_ms`, and gives its exit code and stderr.
fn interrupted(args: &[&str], out: &Path, after_ms: u64) -> (Option<i32>, String) {
    let child = bin().args(args).arg("--out").arg(out).stderr(std::process::Stdio::piped()).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(after_ms));
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let done = child.wait_with_output().unwrap();
    (done.status.code(), String::from_utf8_lossy(&done.stderr).to_string())
}

#[test]
fn an_interrupted_ensemble_and_survey_keep_what_they_made() {
    let d = dir("interrupt-many");
    let problems = format!("{}/problems", env!("CARGO_MANIFEST_DIR"));
    // An ensemble: the runs under way finish, the rest are not started, the files say so.
    let plan = d.join("plan");
    let o =
        bin().args(["-q", "plan", &format!("{problems}/line-turn-on-line.json"), "--out"]).arg(&plan).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ens = d.join("ens");
    let problem = format!("{problems}/line-turn-on-line.json");
    let args = ["-q", "ensemble", &problem, "--plan", plan.to_str().unwrap(), "--runs", "5000"];
    let (code, said) = interrupted(&args, &ens, 2000);
    assert_eq!(code, Some(130), "{said}");
    assert!(said.contains("interrupted: kept the"), "{said}");
    let j = json(&ens.join("ensemble.json"));
    assert_eq!(j["interrupted"], true);
    let made = j["runs"].as_u64().unwrap() as usize;
    assert!(made > 0 && made < 5000, "{made} runs");
    assert_eq!(lines(&ens.join("ensemble.csv")), 1 + made);
    // An interrupted shard is not merged as if whole.
    let m = bin().args(["ensemble", "merge"]).arg(&ens).arg("--out").arg(d.join("merged")).output().unwrap();
    assert_eq!(m.status.code(), Some(2), "{}", String::from_utf8_lossy(&m.stderr));
    assert!(String::from_utf8_lossy(&m.stderr).contains("interrupted"));
    // A survey: the turn under way finishes, the files written for what is planned.
    let survey = d.join("survey");
    let (code, said) = interrupted(&["-q", "survey", &format!("{problems}/survey-12.json")], &survey, 3000);
    assert_eq!(code, Some(130), "{said}");
    let s = json(&survey.join("survey.json"));
    assert_eq!(s["interrupted"], true);
    let turns = s["turns"].as_array().unwrap().len();
    assert!((1..11).contains(&turns), "{turns} turns");
    assert!(survey.join("route.rtz").is_file());
}
