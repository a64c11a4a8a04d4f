//! `towcable ensemble`: a plan's check flown in sampled worlds.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use towcable::ensemble::{
    run_closed_loop_ensemble, run_ensemble, CheckRun, ClosedLoopRun, EnsembleSummary, RunOutcome, Sample, Shard,
};
use towcable::output;
use towcable::scene::ProblemSpec;
use towcable::Scene;

/// `towcable ensemble PROBLEM --plan DIR ...`, or `towcable ensemble merge DIR... --out DIR`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Command {
    #[command(subcommand)]
    merge: Option<Merge>,
    #[command(flatten)]
    args: Option<Args>,
}

#[derive(clap::Subcommand)]
enum Merge {
    /// Join the shards of one ensemble (each a directory of ensemble.csv and ensemble.json):
    /// refuses shards of another problem, plan, seed or size, and names missing shards.
    Merge {
        /// Shard directories.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output directory (default out/merged-ensemble).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Arguments of a run.
#[derive(clap::Args)]
pub struct Args {
    /// Problem file (JSON) with its `uncertainty`, see docs/problems.md.
    #[arg(required = true)]
    problem: Option<PathBuf>,
    /// The plan's output directory (its check-scene.json is flown).
    #[arg(long, required = true)]
    plan: Option<PathBuf>,
    /// Runs in the whole ensemble.
    #[arg(long, default_value_t = 100)]
    runs: usize,
    /// Seed of the generator: the same seed gives the same runs everywhere.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// This machine's share `i/n` of the runs, i from 1 (runs i-1, i-1+n, ...), e.g. a Slurm
    /// job array's task; each shard into its own directory, joined by `ensemble merge`.
    #[arg(long, default_value = "1/1")]
    shard: String,
    /// Output directory (default out/NAME-ensemble, NAME the problem file's).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Fly every world closed loop: the problem's `control` re-plans from what the vessel
    /// measures (the plan directory's plan.json is flown), as `towcable fly --world N` does.
    #[arg(long, conflicts_with = "open_loop")]
    closed_loop: bool,
    /// Fly the plan's check in every world as it was planned (the default).
    #[arg(long)]
    open_loop: bool,
}

fn fail(what: &Path, e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}: {e}", what.display());
    ExitCode::from(2)
}

/// Runs the command.
pub fn run(c: &Command, quiet: bool) -> ExitCode {
    match (&c.merge, &c.args) {
        (Some(Merge::Merge { shards, out }), _) => {
            merge(shards, &out.clone().unwrap_or_else(|| PathBuf::from("out/merged-ensemble")), quiet)
        }
        (None, Some(a)) => run_shard(a, quiet),
        (None, None) => fail(Path::new("ensemble"), "give a problem and --plan, or `merge`"),
    }
}

fn run_shard(a: &Args, quiet: bool) -> ExitCode {
    let (Some(problem), Some(plan)) = (&a.problem, &a.plan) else {
        return fail(Path::new("ensemble"), "give a problem and --plan");
    };
    let shard = match Shard::parse(&a.shard) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if a.runs == 0 || a.runs > 1_000_000 {
        return fail(Path::new("--runs"), "must be from 1 to 1000000");
    }
    let (spec, scene) = match ProblemSpec::from_file(problem) {
        Ok(x) => x,
        Err(e) => return fail(problem, e),
    };
    let setup = match spec.build(&scene) {
        Ok(s) => s,
        Err(e) => return fail(problem, e),
    };
    // The runs' array is judged against the nominal world's new line, as the plan's check.
    let lines = match towcable::plan::goal_lines(&setup.problem) {
        Ok(l) => l,
        Err(e) => return fail(problem, e),
    };
    let check_path = plan.join("check-scene.json");
    let check = match Scene::from_file(&check_path).and_then(|s| CheckRun::from_scene(&s)) {
        Ok(c) => c,
        Err(e) => return fail(&check_path, e),
    };
    // Closed loop: the plan itself and the bands it was planned to.
    let plan_json = plan.join("plan.json");
    let flown = if a.closed_loop {
        if setup.control.is_none() {
            return fail(problem, "has no `control` object: --closed-loop needs one (docs/problems.md)");
        }
        match towcable::output::read_plan(&plan_json)
            .and_then(|p| towcable::output::read_planned_bands(&plan_json, &setup.problem).map(|b| (p, b)))
        {
            Ok(f) => f,
            Err(e) => return fail(&plan_json, e),
        }
    } else {
        (towcable::plan::Plan::of_track(Vec::new(), Vec::new(), Vec::new(), lines), setup.problem.bands.clone())
    };
    let out = crate::out_dir(&a.out, problem, "ensemble");
    if let Err(code) = crate::run_dir(&out, &[problem, &check_path], true) {
        return code;
    }
    let mine = shard.runs(a.runs).len();
    let bar =
        crate::progress::Progress::new(quiet, "ensemble", "runs", 1.0, "{bar:30} {pos}/{len} runs [{elapsed_precise}]");
    bar.set_length(mine as u64);
    // Ctrl-C: the runs under way finish, the rest are not started, and what was run is written.
    crate::catch_interrupts();
    let interrupted = || crate::INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst);
    let tick = || {
        bar.inc(1);
        !interrupted()
    };
    let outcomes = if a.closed_loop {
        run_closed_loop_ensemble(&setup, &flown.0, &flown.1, &setup.uncertainty, a.seed, a.runs, shard, &tick)
    } else {
        run_ensemble(&setup, &check, &lines, &setup.uncertainty, a.seed, a.runs, shard, &tick)
    };
    bar.finish();
    let stopped = outcomes.len() < mine;
    let summary = EnsembleSummary::of(&outcomes);
    if let Err(e) = write_csv(&out.join("ensemble.csv"), &outcomes) {
        return fail(&out, e);
    }
    let picture = output::ensemble_plot(&outcomes, &setup.problem.bands);
    if let Err(e) = std::fs::write(out.join("ensemble.svg"), picture) {
        return fail(&out, e);
    }
    // The page animates the worst run, flown again (closed loop, as `fly --world N` flies it)
    // for its shapes.
    let title = spec.name.clone().unwrap_or_else(|| problem.display().to_string());
    let page = if a.closed_loop {
        let shown = output::report::shown_run(&outcomes, &summary);
        let frames = shown.and_then(|o| {
            let world = towcable::control::FlyWorld {
                sample: setup.uncertainty.sample(a.seed, o.run),
                seed: a.seed,
                run: o.run,
            };
            towcable::control::fly(&setup, &flown.0, &flown.1, &world, &|_| interrupted()).ok().map(|f| f.frames)
        });
        let shown = shown.zip(frames.as_deref()).filter(|(_, f)| !f.is_empty());
        output::report::Report::ensemble(&title, &outcomes, &summary, &setup.problem, shown)
    } else {
        let flight = output::report::EnsembleFlight { setup: &setup, check: &check, lines: &lines, seed: a.seed };
        output::report::Report::ensemble_flown(&title, &outcomes, &summary, &flight)
    };
    if let Err(e) = output::report::write(&out, &page) {
        return fail(&out, e);
    }
    let json = summary_json(
        &summary,
        serde_json::json!({
            "problem": problem.display().to_string(),
            "plan": plan.display().to_string(),
            "problem_digest": digest(problem),
            "plan_digest": digest(&plan.join("check-scene.json")),
            "seed": a.seed,
            "ensemble_runs": a.runs,
            "shard": shard,
            "uncertainty": spec.uncertainty,
            "closed_loop": a.closed_loop,
            "interrupted": stopped,
        }),
    );
    if let Err(e) = output::write_json(&out.join("ensemble.json"), &json) {
        return fail(&out, e);
    }
    if stopped {
        eprintln!("interrupted: kept the {} of {mine} runs made in {}", outcomes.len(), out.display());
        return ExitCode::from(130);
    }
    report(&summary, &out, quiet)
}

/// ensemble.json: where the runs came from, then what they found.
fn summary_json(summary: &EnsembleSummary, origin: serde_json::Value) -> serde_json::Value {
    let mut v = origin;
    let found = serde_json::to_value(summary).unwrap_or_default();
    if let (Some(o), Some(f)) = (v.as_object_mut(), found.as_object()) {
        o.extend(f.clone());
    }
    v
}

fn report(summary: &EnsembleSummary, out: &Path, quiet: bool) -> ExitCode {
    if !quiet {
        let [lo, hi] = summary.pass_fraction_95;
        eprintln!(
            "{} of {} runs held every constraint ({:.1} %, 95 % interval {:.1} to {:.1} %){}{} -> {}",
            summary.passed,
            summary.runs,
            100.0 * summary.pass_fraction,
            100.0 * lo,
            100.0 * hi,
            if summary.straight_breaks > 0 {
                let [a, b] = summary.pass_fraction_where_straight_holds_95;
                format!(
                    "; {} run(s) break a band on their own straight tow (no plan could hold them); of the others {} of {} held ({:.1} %, {:.1} to {:.1} %)",
                    summary.straight_breaks,
                    summary.passed_where_straight_holds,
                    summary.runs - summary.straight_breaks,
                    100.0 * summary.pass_fraction_where_straight_holds,
                    100.0 * a,
                    100.0 * b
                )
            } else {
                String::new()
            },
            match (summary.worst_run, summary.worst_constraint) {
                (Some(r), Some(c)) =>
                    format!("; worst: run {r}, {} by {:.2}", c.as_str(), summary.worst_miss.unwrap_or(0.0)),
                (Some(r), None) => format!("; worst: run {r}, the simulation stopped"),
                _ => String::new(),
            },
            out.display()
        );
    }
    if summary.passed == summary.runs {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn write_csv(path: &Path, outcomes: &[RunOutcome]) -> Result<(), Box<dyn std::error::Error>> {
    let mut w = csv::Writer::from_path(path)?;
    let mut head = vec!["run".to_string()];
    head.extend(Sample::NAMES.iter().map(|s| s.to_string()));
    head.extend(
        [
            "deepest_m",
            "shallowest_m",
            "max_tow_tension_n",
            "min_tension_n",
            "array_off_line_m",
            "tail_settle_m",
            "passed",
            "failed",
            "miss",
            "simulation",
            "straight_holds",
            "straight_failed",
            "straight_miss",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let closed = outcomes.iter().any(|o| o.closed_loop.is_some());
    if closed {
        head.extend(ClosedLoopRun::NAMES.iter().map(|s| s.to_string()));
    }
    w.write_record(&head)?;
    for o in outcomes {
        let mut row = vec![o.run.to_string()];
        row.extend(o.sample.values().iter().map(|v| v.to_string()));
        row.extend(
            [o.deepest_m, o.shallowest_m, o.max_tow_tension_n, o.min_tension_n, o.array_off_line_m, o.tail_settle_m]
                .iter()
                .map(|v| v.to_string()),
        );
        row.push(o.passed.to_string());
        row.push(o.failed.map(|c| c.as_str().to_string()).unwrap_or_default());
        row.push(o.miss.to_string());
        row.push(o.simulation.to_string());
        row.push(o.straight_holds.to_string());
        row.push(o.straight_failed.map(|m| m.to_string()).unwrap_or_default());
        row.push(o.straight_miss.to_string());
        if closed {
            match &o.closed_loop {
                Some(c) => row.extend(c.values().iter().map(|v| v.to_string())),
                None => row.extend(ClosedLoopRun::NAMES.iter().map(|_| String::new())),
            }
        }
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// Joins shard directories into one ensemble (see [`towcable::ensemble::merge`]) and writes
/// its files.
fn merge(shards: &[PathBuf], out: &Path, quiet: bool) -> ExitCode {
    let merged = match towcable::ensemble::merge(shards) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let inputs: Vec<PathBuf> = shards.iter().flat_map(|d| [d.join("ensemble.csv"), d.join("ensemble.json")]).collect();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    if let Err(code) = crate::run_dir(out, &inputs, true) {
        return code;
    }
    if let Err(e) = merged.write_csv(&out.join("ensemble.csv")) {
        return fail(out, e);
    }
    if let Err(e) = output::write_json(&out.join("ensemble.json"), &summary_json(&merged.summary, merged.origin())) {
        return fail(out, e);
    }
    report(&merged.summary, out, quiet)
}

/// FNV-1a (64 bit) of a file's bytes, as hex: the same on every machine and Rust version.
fn digest(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_default();
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3));
    format!("{h:016x}")
}
