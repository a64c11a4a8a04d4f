//! towcable command line: `steady` and `simulate` a scene file, `plan` a maneuver, `study`
//! accuracy and the reduced model.

mod ensemble;
mod fly;
mod progress;
mod study;
mod survey;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use towcable::output::{self, RunInfo};
use towcable::sim::{self, Observer, SimResult, StepRecord};
use towcable::{Scene, Setup};

#[derive(Parser)]
#[command(name = "towcable", version, about = "Simulate and plan the maneuvers of a towed cable and array")]
struct Cli {
    /// No progress output on stderr.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The steady straight tow at the initial speed: DIR/summary.json and DIR/shape.csv.
    Steady {
        /// Scene file (JSON).
        scene: PathBuf,
        /// Output directory (default out/NAME-COMMAND, NAME the input file's).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Plan a maneuver (SCP), check it with the simulator: DIR/plan.json, DIR/verification.json,
    /// DIR/helm.csv, DIR/iterations.csv, DIR/plan.svg, DIR/check-scene.json, DIR/report.html, and with the
    /// problem's origin DIR/plan.gpx and DIR/plan.geojson. Exit code 0 only for a verified plan.
    Plan {
        /// Problem file (JSON), see docs/problems.md.
        problem: PathBuf,
        /// Output directory (default out/NAME-COMMAND, NAME the input file's).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also the check's shapes for ParaView: DIR/vtk/check_NNNN.vtu at every twentieth of
        /// the maneuver and DIR/check.pvd.
        #[arg(long)]
        vtk: bool,
    },
    /// Simulate the maneuver: DIR/summary.json, DIR/timeseries.csv, DIR/shapes.csv, DIR/plot.svg
    /// and DIR/report.html (the cable animated, in one self-contained page).
    Simulate {
        /// Scene file (JSON).
        scene: PathBuf,
        /// Output directory (default out/NAME-COMMAND, NAME the input file's).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also the shapes for ParaView: DIR/vtk/shapes_NNNN.vtu at every output time and
        /// DIR/shapes.pvd.
        #[arg(long)]
        vtk: bool,
    },
    /// Monte Carlo: fly a plan's check in N worlds sampled from the problem's `uncertainty`:
    /// DIR/ensemble.csv (one row per run), DIR/ensemble.json (the pass fraction, its 95 %
    /// Wilson interval, the worst run) and DIR/ensemble.svg (the depth and tension envelopes). Exit code 0 only if every run passed.
    /// `towcable ensemble merge DIR... --out DIR` joins shards.
    Ensemble(ensemble::Command),
    /// Fly a plan closed loop: the problem's `control` re-plans from what the vessel measures
    /// (in the nominal world, or in world N of the ensemble with `--world N --seed S`):
    /// DIR/summary.json (the bands' verdicts, the world, every re-plan), DIR/flight.csv (truth
    /// and estimate at every tick), DIR/replans.csv, DIR/helm.csv (ordered and flown), DIR/fly.svg,
    /// DIR/report.html and with the problem's origin DIR/flown.gpx and DIR/flown.geojson. Exit
    /// code 0 only if every band held.
    Fly(fly::Args),
    /// Plan a whole survey: every line change in the current of its hour, from the array's
    /// steady tow on its line, checked as `plan` checks: DIR/survey.json (each line and turn
    /// with its times, margins and verdict), DIR/route.rtz (RTZ 1.1 for the ECDIS),
    /// DIR/route.gpx, DIR/route.geojson, DIR/helm.csv, DIR/survey.svg and each turn's plan
    /// files under DIR/turns/. Exit code 0 only if every turn is verified.
    Survey(survey::Args),
    /// Studies: what accuracy costs in time, and when the reduced model is good enough.
    #[command(subcommand)]
    Study(study::Study),
    /// Print the JSON Schema (draft 2020-12) of scene, problem or survey files, for schema-aware editors
    /// (also shipped in docs/schema/).
    Schema {
        /// `scene`, `problem` or `survey`.
        #[arg(value_parser = ["scene", "problem", "survey"])]
        kind: String,
    },
}

/// The simulation's progress, in tenths of a simulated second.
struct SimProgress {
    bar: progress::Progress,
}

impl Observer for SimProgress {
    fn on_init(&mut self, duration: f64) {
        self.bar.set_length((duration * 10.0).round() as u64);
    }
    fn on_step(&mut self, r: &StepRecord, _: &sim::StateView<'_>) {
        self.bar.set_position((r.t * 10.0).round() as u64);
        self.bar.set_message(format!(
            "t {:>7.1} s  tail depth {:>6.1} m  tow tension {:>8.0} N",
            r.t, r.tail_depth, r.tow_tension
        ));
    }
    fn on_final(&mut self, _: &SimResult) {
        self.bar.finish();
    }
}

fn load(path: &Path) -> Result<(Scene, Setup), ExitCode> {
    let scene = Scene::from_file(path).and_then(|s| s.build().map(|b| (s, b)));
    let (scene, setup) = scene.map_err(|e| {
        eprintln!("error: {}: {e}", path.display());
        ExitCode::from(2)
    })?;
    // What building skipped (a navigation log's bad lines) is said, whatever --quiet says.
    for w in &setup.warnings {
        eprintln!("warning: {w}");
    }
    Ok((scene, setup))
}

/// Where a command writes: `--out`, or `out/NAME-COMMAND` beside the caller, NAME the input
/// file's stem, so runs of different files or commands never clear each other's files.
pub(crate) fn out_dir(out: &Option<PathBuf>, input: &Path, command: &str) -> PathBuf {
    out.clone().unwrap_or_else(|| {
        let name = input.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
        Path::new("out").join(format!("{name}-{command}"))
    })
}

fn ensure_dir(dir: &Path) -> Result<(), ExitCode> {
    std::fs::create_dir_all(dir).map_err(|e| {
        eprintln!("error: cannot create output directory {}: {e}", dir.display());
        ExitCode::from(2)
    })
}

/// The output directory of one run: created, and cleared of any earlier run's files; refused
/// if that would remove or overwrite one of the run's own `inputs`.
pub(crate) fn run_dir(dir: &Path, inputs: &[&Path], quiet: bool) -> Result<(), ExitCode> {
    if let Some(input) = output::input_in_the_way(dir, inputs) {
        eprintln!(
            "error: --out {}: the run writes {} there, which is its own input {}; give another --out",
            dir.display(),
            input.file_name().map(|n| n.to_string_lossy()).unwrap_or_default(),
            input.display()
        );
        return Err(ExitCode::from(2));
    }
    match output::prepare_dir(dir) {
        Ok(removed) => {
            if !quiet && !removed.is_empty() {
                eprintln!("{}: removed an earlier run's {}", dir.display(), removed.join(", "));
            }
            Ok(())
        }
        Err(e) => {
            eprintln!("error: cannot prepare output directory {}: {e}", dir.display());
            Err(ExitCode::from(2))
        }
    }
}

/// Set by SIGINT or SIGTERM: the run stops at the end of its current step and writes what it has.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

pub(crate) fn catch_interrupts() {
    // Failing to install the handler leaves the default (the run dies, with what it streamed).
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst));
}

fn io_fail(e: std::io::Error) -> ExitCode {
    eprintln!("error: writing results: {e}");
    ExitCode::from(1)
}

struct IterPrinter {
    quiet: bool,
}

impl towcable::plan::PlanObserver for IterPrinter {
    fn on_iter(&mut self, r: &towcable::plan::IterRecord) {
        if !self.quiet {
            eprintln!("  {r}");
        }
    }
    fn on_smoothing(&mut self, from_s: f64, least_time_s: f64, cap_s: f64) {
        if !self.quiet {
            eprintln!(
                "  smoothing from {from_s:.1} s: the turn rate's variation minimised, the time held within {cap_s:.1} s ({:.2} % over the least time {least_time_s:.1} s); the cost is now that variation",
                100.0 * (cap_s / least_time_s - 1.0)
            );
        }
    }
}

impl towcable::plan::RoundObserver for IterPrinter {
    fn on_round_start(&mut self, round: usize, p: &towcable::plan::PlanProblem) {
        if !self.quiet {
            let (b, g) = (&p.bands, &p.goal);
            let tol = |v: Option<f64>| v.map(|v| format!("{v:.2} m")).unwrap_or_else(|| "not asked".into());
            eprintln!(
                "round {round}: planning with depth band {:.1}..{:.1} m, tow tension at most {:.0} N, {}, array on the line within {}, steady depth within {}",
                b.depth_m.shallow,
                b.depth_m.deep,
                b.max_tow_tension_n,
                if b.min_tension_n.is_finite() {
                    format!("least tension {:.0} N", b.min_tension_n)
                } else {
                    "no least-tension floor".into()
                },
                tol(g.array_on_line_m),
                tol(g.steady_depth_m)
            );
        }
    }
    fn on_model_switch(&mut self, reason: &str) {
        if !self.quiet {
            eprintln!("re-planning with the complete model: {reason}");
        }
    }
    fn on_corners(&mut self, pass: usize, c: &towcable::plan::CornerChoice) {
        if !self.quiet {
            if pass == 1 && !c.unholdable.is_empty() {
                eprintln!(
                    "corners: {} of {} break a band on their straight start, left out: {}",
                    c.unholdable.len(),
                    c.candidates,
                    c.unholdable.join("; ")
                );
            }
            eprintln!(
                "corners, pass {pass}: the plan flown in {} corners; {} kept{}; the worst other misses by {:.3} penalty units",
                c.candidates,
                c.chosen.len(),
                if c.chosen.is_empty() { String::new() } else { format!(": {}", c.chosen.join("; ")) },
                c.worst_left
            );
        }
    }
    fn on_start_end(&mut self, settle: f64, o: &towcable::plan::Outcome, verified: bool) {
        if !self.quiet {
            eprintln!(
                "start settling {settle} cable lengths: {:.1} s ({} turn-rate sign changes, variation {:.1} x peak), {} after {} round(s), {} SCP iterations; {}",
                o.plan.duration(),
                o.plan.smoothness.turn_rate_sign_changes,
                o.plan.smoothness.turn_rate_variation_over_peak,
                o.plan.status,
                o.rounds.len(),
                o.rounds.iter().map(|r| r.len()).sum::<usize>(),
                if verified { "verified" } else { "not verified" }
            );
        }
    }
    fn on_round_end(&mut self, round: usize, p: &towcable::plan::Plan, c: &towcable::plan::Verification) {
        if !self.quiet {
            eprintln!(
                "round {round}: {}, {:.1} s; check on {} segments: {}",
                p.status,
                p.duration(),
                c.segments,
                if c.passed { "passed" } else { "failed" }
            );
            for ch in &c.checks {
                eprintln!("  {}", check_line(ch));
            }
        }
    }
}

fn check_line(c: &towcable::plan::Check) -> String {
    format!(
        "{:<18} {:>10.2} (limit {:>9.2}, margin {:>8.2}) {}",
        serde_json::to_value(c.name).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default(),
        c.value,
        c.limit,
        c.margin,
        if c.passed { "ok" } else { "MISSED" }
    )
}

fn plan(path: &Path, out: &Path, vtk: bool, quiet: bool) -> Result<ExitCode, ExitCode> {
    use towcable::scene::ProblemSpec;
    let fail = |e: towcable::SceneError| {
        eprintln!("error: {}: {e}", path.display());
        ExitCode::from(2)
    };
    let (spec, scene) = ProblemSpec::from_file(path).map_err(fail)?;
    let setup = spec.build(&scene).map_err(fail)?;
    let scene_file = spec.scene.file(path.parent().unwrap_or(Path::new(".")));
    let inputs: Vec<&Path> = std::iter::once(path).chain(scene_file.as_deref()).collect();
    run_dir(out, &inputs, quiet)?;
    let start = std::time::Instant::now();
    if !quiet && setup.starts > 1 {
        eprintln!("planning from {} starting guesses in parallel; showing the first", setup.starts);
    }
    let outcome = match towcable::plan::plan_with_rounds(&setup, &mut IterPrinter { quiet }) {
        Ok(o) => o,
        Err(e) => {
            // No plan to write, but the outcome still is one: plan.json says why.
            let failed = serde_json::json!({"status": "failed", "error": e.to_string(), "wall_time_s": start.elapsed().as_secs_f64()});
            output::write_json(&out.join("plan.json"), &failed).map_err(io_fail)?;
            eprintln!("planning failed: {e} (-> {})", out.join("plan.json").display());
            return Ok(ExitCode::from(1));
        }
    };
    let (p, check) = (&outcome.plan, &outcome.check);
    let wall = start.elapsed().as_secs_f64();
    output::write_plan(out, &outcome, &setup, &spec, &scene, wall).map_err(io_fail)?;
    if vtk {
        // The check flown again, as its replayed scene, with its shapes written for ParaView.
        let replay = spec.replay_scene(&scene, p, check.time_step_s);
        let run = replay.build().map_err(|e| {
            eprintln!("error: the check's scene: {e}");
            ExitCode::from(1)
        })?;
        let lengths: Vec<f64> = run.model.sections.iter().map(|s| s.length).collect();
        let mut writer = output::vtk::VtkWriter::new(out, "check", &lengths).map_err(io_fail)?;
        sim::simulate(&run.model, run.motion.as_ref(), &run.settings, run.segments, &mut [&mut writer]);
        writer.finish().map_err(io_fail)?;
    }
    let verified = outcome.verified(&setup);
    if !quiet || !verified {
        let s = &p.smoothness;
        eprintln!(
            "{}: maneuver {:.1} s ({} model), {}; turn rate up to {:.3} deg/s, {} sign change(s), variation {:.1} x its peak; check {}; planned and checked in {:.1} s -> {}",
            if verified { "verified plan" } else { "plan NOT verified" },
            p.duration(),
            outcome.model.planned_with,
            match &p.infeasible {
                Some(i) => format!("{} ({i})", p.status),
                None => p.status.to_string(),
            },
            s.peak_turn_rate_deg_s,
            s.turn_rate_sign_changes,
            s.turn_rate_variation_over_peak,
            if check.passed { "passed" } else { "failed" },
            wall,
            out.display()
        );
        for c in check.failed() {
            eprintln!("  missed: {}", check_line(c));
        }
    }
    Ok(if verified { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn run(cli: Cli) -> Result<ExitCode, ExitCode> {
    match cli.command {
        Command::Plan { problem, out, vtk } => plan(&problem, &out_dir(&out, &problem, "plan"), vtk, cli.quiet),
        Command::Study(s) => study::run(s, cli.quiet),
        Command::Ensemble(a) => Ok(ensemble::run(&a, cli.quiet)),
        Command::Fly(a) => Ok(fly::run(&a, cli.quiet)),
        Command::Survey(a) => Ok(survey::run(&a, cli.quiet)),
        Command::Schema { kind } => {
            let schema = match kind.as_str() {
                "scene" => towcable::scene::scene_schema(),
                "survey" => towcable::scene::survey_schema(),
                _ => towcable::scene::problem_schema(),
            };
            println!("{}", serde_json::to_string_pretty(&schema).unwrap_or_default());
            Ok(ExitCode::SUCCESS)
        }
        Command::Steady { scene, out } => {
            let out = out_dir(&out, &scene, "steady");
            let (_, setup) = load(&scene)?;
            run_dir(&out, &[&scene], cli.quiet)?;
            let model = &setup.model;
            let result = sim::steady_tow(model, setup.motion.as_ref(), &setup.settings, setup.segments);
            let info = RunInfo {
                command: "steady",
                scene: &scene.display().to_string(),
                effects: model.effects.iter().map(|e| e.name()).collect(),
                time_step_s: setup.settings.time_step,
            };
            output::write_json(&out.join("summary.json"), &output::summary(&info, &result)).map_err(io_fail)?;
            if let Some(sh) = result.shapes.first() {
                output::write_shapes(&out.join("shape.csv"), std::slice::from_ref(sh), false).map_err(io_fail)?;
                std::fs::write(out.join("shape.svg"), output::shape_plot(sh)).map_err(io_fail)?;
            }
            match &result.failure {
                None => {
                    let r = &result.records[0];
                    if !cli.quiet {
                        eprintln!(
                            "steady tow: tail depth {:.2} m, tow tension {:.1} N -> {}",
                            r.tail_depth,
                            r.tow_tension,
                            out.display()
                        );
                    }
                    Ok(ExitCode::SUCCESS)
                }
                Some(f) => {
                    eprintln!("steady solve failed {f}");
                    Ok(ExitCode::from(1))
                }
            }
        }
        Command::Simulate { scene, out, vtk } => {
            let out = out_dir(&out, &scene, "simulate");
            let (_, mut setup) = load(&scene)?;
            run_dir(&out, &[&scene], cli.quiet)?;
            catch_interrupts();
            let bar = progress::Progress::new(
                cli.quiet,
                "simulate",
                "s simulated",
                10.0,
                "{bar:30} {percent:>3}% {msg} [{elapsed_precise}]",
            );
            let mut progress = SimProgress { bar };
            // Streamed: rows and shapes go to disk as they are computed, flushed at each output
            // time, and memory does not grow with the run.
            setup.settings.keep_history = false;
            let steps = (setup.settings.duration / setup.settings.time_step).ceil() as usize;
            let mut stream = output::StreamWriter::create(&out, steps, Some(&INTERRUPTED)).map_err(io_fail)?;
            let lengths: Vec<f64> = setup.model.sections.iter().map(|s| s.length).collect();
            let mut shapes =
                if vtk { Some(output::vtk::VtkWriter::new(&out, "shapes", &lengths).map_err(io_fail)?) } else { None };
            let mut track = setup.origin.map(|o| output::track::ArrayTrack::new(o, &lengths));
            let mut frames = sim::Frames::new(setup.settings.duration, output::report::MAX_FRAMES);
            let mut observers: Vec<&mut dyn sim::Observer> = vec![&mut progress, &mut stream, &mut frames];
            if let Some(w) = shapes.as_mut() {
                observers.push(w);
            }
            if let Some(t) = track.as_mut() {
                observers.push(t);
            }
            let result =
                sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut observers);
            if let Some(w) = shapes.as_mut() {
                w.finish().map_err(io_fail)?;
            }
            if let Some(t) = &track {
                t.write(&out).map_err(io_fail)?;
            }
            let info = RunInfo {
                command: "simulate",
                scene: &scene.display().to_string(),
                effects: setup.model.effects.iter().map(|e| e.name()).collect(),
                time_step_s: setup.settings.time_step,
            };
            let streamed = stream.finish();
            output::write_json(&out.join("summary.json"), &output::summary(&info, &result)).map_err(io_fail)?;
            streamed.map_err(io_fail)?;
            let mut plotted = stream.plot_records.clone();
            if let Some(last) = result.records.last() {
                if plotted.last().map(|p| p.t) != Some(last.t) {
                    plotted.push(*last);
                }
            }
            std::fs::write(out.join("plot.svg"), output::run_plot_of(&plotted)).map_err(io_fail)?;
            let title = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let subtitle = format!(
                "simulate: {} s simulated, {}; effects {}",
                result.records.last().map_or("0".into(), |r| format!("{:.1}", r.t)),
                sim::RunEnd::of(&result),
                info.effects.join(", ")
            );
            let report = output::report::Report::simulate(&title, &subtitle, &frames.into_shapes(), &plotted, &lengths);
            output::report::write(&out, &report).map_err(io_fail)?;
            let reached = result.records.last().map(|r| r.t).unwrap_or(0.0);
            match (&result.failure, result.status) {
                (_, sim::Status::Interrupted) => {
                    eprintln!("interrupted at t = {reached:.2} s; results up to then are in {}", out.display());
                    Ok(ExitCode::from(130))
                }
                (None, _) => {
                    if !cli.quiet {
                        let last = result.records.last().expect("a completed run has records");
                        eprintln!(
                            "completed {:.0} s in {:.2} s ({:.0}x real time): tail depth {:.2} m, tow tension {:.1} N -> {}",
                            last.t, result.wall_time_s, last.t / result.wall_time_s.max(1e-9), last.tail_depth, last.tow_tension, out.display()
                        );
                    }
                    Ok(ExitCode::SUCCESS)
                }
                (Some(f), _) => {
                    eprintln!("failed {f}\nresults up to t = {reached:.2} s are in {}", out.display());
                    Ok(ExitCode::from(1))
                }
            }
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    run(cli).unwrap_or_else(|code| code)
}
