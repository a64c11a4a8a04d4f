//! `towcable ensemble`: a plan's check flown in sampled worlds.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use towcable::ensemble::{run_ensemble, EnsembleSummary, RunOutcome, Sample, Shard};
use towcable::output;
use towcable::plan::ProblemSpec;
use towcable::Scene;

/// Arguments of `towcable ensemble`.
#[derive(clap::Args)]
pub struct Args {
    /// Problem file (JSON) with its `uncertainty`, see docs/problems.md.
    problem: PathBuf,
    /// The plan's output directory (its check-scene.json is flown).
    #[arg(long)]
    plan: PathBuf,
    /// Runs in the whole ensemble.
    #[arg(long, default_value_t = 100)]
    runs: usize,
    /// Seed of the generator: the same seed gives the same runs everywhere.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// This machine's share `i/n` of the runs (runs i-1, i-1+n, ...), e.g. a Slurm job array.
    #[arg(long, default_value = "1/1")]
    shard: String,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

fn fail(what: &Path, e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}: {e}", what.display());
    ExitCode::from(2)
}

/// Runs the command.
pub fn run(a: &Args, quiet: bool) -> ExitCode {
    let shard = match Shard::parse(&a.shard) {
        Ok(s) => s,
        Err(e) => return fail(Path::new("--shard"), e),
    };
    if a.runs == 0 || a.runs > 1_000_000 {
        return fail(Path::new("--runs"), "must be from 1 to 1000000");
    }
    let (spec, scene) = match ProblemSpec::from_file(&a.problem) {
        Ok(x) => x,
        Err(e) => return fail(&a.problem, e),
    };
    let setup = match spec.build(&scene) {
        Ok(s) => s,
        Err(e) => return fail(&a.problem, e),
    };
    let check_path = a.plan.join("check-scene.json");
    let check = match Scene::from_file(&check_path) {
        Ok(s) => s,
        Err(e) => return fail(&check_path, e),
    };
    if let Err(e) = output::prepare_dir(&a.out) {
        return fail(&a.out, e);
    }
    let mine = shard.runs(a.runs).len();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(Some(mine as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} runs [{elapsed_precise}]")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    };
    let outcomes = run_ensemble(&setup, &check, &setup.uncertainty, a.seed, a.runs, shard, &|| bar.inc(1));
    bar.finish_and_clear();
    let summary = EnsembleSummary::of(&outcomes);
    if let Err(e) = write_csv(&a.out.join("ensemble.csv"), &outcomes) {
        return fail(&a.out, e);
    }
    let json = serde_json::json!({
        "problem": a.problem.display().to_string(),
        "plan": a.plan.display().to_string(),
        "seed": a.seed,
        "ensemble_runs": a.runs,
        "shard": shard,
        "uncertainty": spec.uncertainty,
        "runs": summary.runs,
        "passed": summary.passed,
        "pass_fraction": summary.pass_fraction,
        "pass_fraction_95": summary.pass_fraction_95,
        "worst_run": summary.worst_run,
        "worst_constraint": summary.worst_constraint,
        "worst_miss": summary.worst_miss,
    });
    if let Err(e) = output::write_json(&a.out.join("ensemble.json"), &json) {
        return fail(&a.out, e);
    }
    if !quiet {
        let [lo, hi] = summary.pass_fraction_95;
        eprintln!(
            "{} of {} runs held every constraint ({:.1} %, 95 % interval {:.1} to {:.1} %){} -> {}",
            summary.passed,
            summary.runs,
            100.0 * summary.pass_fraction,
            100.0 * lo,
            100.0 * hi,
            match (summary.worst_run, summary.worst_constraint) {
                (Some(r), Some(c)) => format!("; worst: run {r}, {} by {:.2}", c.as_str(), summary.worst_miss.unwrap_or(0.0)),
                (Some(r), None) => format!("; worst: run {r}, the simulation stopped"),
                _ => String::new(),
            },
            a.out.display()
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
        ["deepest_m", "shallowest_m", "max_tow_tension_n", "min_tension_n", "array_off_line_m", "passed", "failed", "miss", "simulation"]
            .iter()
            .map(|s| s.to_string()),
    );
    w.write_record(&head)?;
    for o in outcomes {
        let mut row = vec![o.run.to_string()];
        row.extend(o.sample.values().iter().map(|v| v.to_string()));
        row.extend([o.deepest_m, o.shallowest_m, o.max_tow_tension_n, o.min_tension_n, o.array_off_line_m].iter().map(|v| v.to_string()));
        row.push(o.passed.to_string());
        row.push(o.failed.map(|c| c.as_str().to_string()).unwrap_or_default());
        row.push(o.miss.to_string());
        row.push(o.simulation.clone());
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}
