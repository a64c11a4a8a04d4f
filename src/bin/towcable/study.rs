//! `towcable study ...`: the accuracy and reduced-model studies, the speed x turn-rate sweep
//! and its merge step.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Subcommand;

use towcable::study::{accuracy, plan as plan_study, reduced, sweep};
use towcable::Scene;

use super::progress::Progress;
use super::{ensure_dir, io_fail, out_dir, run_dir, IterPrinter};

#[derive(Subcommand)]
pub enum Study {
    /// Accuracy against wall time over a grid of resolutions and effect sets:
    /// DIR/accuracy.csv, DIR/accuracy.md, DIR/accuracy.svg, DIR/accuracy.json.
    Accuracy(AccuracyArgs),
    /// Is the reduced model good enough? For a SCENE: reduced, complete and each effect alone
    /// (DIR/reduced.csv, .md, .svg, .json). For a PROBLEM: plan reduced, check with both; and
    /// plan with each model, each checked with the complete one (DIR/plan-check.csv, .md, .svg,
    /// .json).
    Reduced(ReducedArgs),
    /// The reduced model against the complete one over tow speed x turn rate: DIR/sweep.csv and
    /// DIR/sweep.svg, or with --shard i/n only every n-th point into DIR/sweep-i-of-n.csv.
    Sweep(SweepArgs),
    /// Joins the shards of a sweep (their sweep-i-of-n.csv, in the shards' own directories or
    /// all in one) into OUT/sweep.csv and OUT/sweep.svg.
    Merge(MergeArgs),
}

/// The arguments of `study accuracy`.
#[derive(clap::Args)]
pub struct AccuracyArgs {
    /// Scene file (JSON).
    pub scene: PathBuf,
    /// Output directory (default out/NAME-STUDY, NAME the input file's).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Settings file (JSON, see docs/accuracy.md); flags override it.
    #[arg(long)]
    pub settings: Option<PathBuf>,
    /// Segment counts, comma-separated (default: half, once and twice the scene's).
    #[arg(long, value_delimiter = ',')]
    pub segments: Vec<usize>,
    /// Time steps in s, comma-separated (default: twice, once and half the scene's).
    #[arg(long, value_delimiter = ',')]
    pub time_steps: Vec<f64>,
    /// Effect sets, comma-separated: reduced, all, or effects joined by + (default: reduced,
    /// the reduced model plus each effect, all).
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// The reference's segments (default: the most in the grid).
    #[arg(long)]
    pub reference_segments: Option<usize>,
    /// The reference's time step, s (default: the smallest in the grid).
    #[arg(long)]
    pub reference_time_step: Option<f64>,
    /// The reference's effect set (default: all).
    #[arg(long)]
    pub reference_effects: Option<String>,
    /// Position tolerances of adaptive runs in m, comma-separated, each run for every effect
    /// set on the scene's own segments (default: 0.1,0.01; 0 for none).
    #[arg(long, value_delimiter = ',')]
    pub position_tols: Vec<f64>,
}

/// The arguments of `study reduced`.
#[derive(clap::Args)]
pub struct ReducedArgs {
    /// Scene or problem file (JSON).
    pub file: PathBuf,
    /// Output directory (default out/NAME-STUDY, NAME the input file's).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Depth tolerance, m.
    #[arg(long, default_value_t = 1.0)]
    pub depth_tol: f64,
    /// Tension tolerance, % of the largest tension.
    #[arg(long, default_value_t = 2.0)]
    pub tension_tol: f64,
}

/// The arguments of `study sweep`.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scene file (JSON): its cable, tail, water and grid.
    pub scene: PathBuf,
    /// Output directory (default out/NAME-STUDY, NAME the input file's).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Tow speeds, m/s, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "2,3,4")]
    pub speeds: Vec<f64>,
    /// Turn rates, deg/s, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.2,0.3,0.5")]
    pub rates: Vec<f64>,
    /// Depth tolerance, m.
    #[arg(long, default_value_t = 1.0)]
    pub depth_tol: f64,
    /// Tension tolerance, % of the largest tension.
    #[arg(long, default_value_t = 2.0)]
    pub tension_tol: f64,
    /// This machine's share i/n of the points, i from 1 (points i-1, i-1+n, ...), e.g. a
    /// Slurm job array's task; each shard into its own directory, joined by `study merge`.
    #[arg(long)]
    pub shard: Option<String>,
}

/// The arguments of `study merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The shards' directories (or one directory holding every shard's file).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory (default: the one directory given, or out/merged-sweep).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Depth tolerance the map marks, m.
    #[arg(long, default_value_t = 1.0)]
    pub depth_tol: f64,
}

fn bar(quiet: bool, total: u64) -> Progress {
    let bar = Progress::new(quiet, "study", "runs", 1.0, "{bar:30} {pos}/{len} runs {msg} [{elapsed_precise}]");
    bar.set_length(total);
    bar
}

fn bad_input(path: &Path, e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}: {e}", path.display());
    ExitCode::from(2)
}

fn write(out: &Path, name: &str, text: &str) -> Result<(), ExitCode> {
    std::fs::write(out.join(name), text).map_err(io_fail)
}

fn json(out: &Path, name: &str, v: &impl serde::Serialize) -> Result<(), ExitCode> {
    towcable::output::write_json(&out.join(name), &serde_json::to_value(v).unwrap_or_default()).map_err(io_fail)
}

pub fn run(study: Study, quiet: bool) -> Result<ExitCode, ExitCode> {
    match study {
        Study::Accuracy(a) => accuracy_study(a, quiet),
        Study::Reduced(a) => reduced_study(a, quiet),
        Study::Sweep(a) => sweep_study(a, quiet),
        Study::Merge(a) => merge_sweep(a, quiet),
    }
}

fn accuracy_study(a: AccuracyArgs, quiet: bool) -> Result<ExitCode, ExitCode> {
    let AccuracyArgs {
        scene,
        out,
        settings,
        segments,
        time_steps,
        effects,
        reference_segments,
        reference_time_step,
        reference_effects,
        position_tols,
    } = a;
    let sc = Scene::from_file(&scene).map_err(|e| bad_input(&scene, e))?;
    let mut s: accuracy::AccuracySettings = match &settings {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| bad_input(p, e))?;
            let de = &mut serde_json::Deserializer::from_str(&text);
            serde_path_to_error::deserialize(de).map_err(|e| bad_input(p, format!("at {}: {}", e.path(), e.inner())))?
        }
        None => accuracy::AccuracySettings::default(),
    };
    if !segments.is_empty() {
        s.segments = segments;
    }
    if !time_steps.is_empty() {
        s.time_steps_s = time_steps;
    }
    if !effects.is_empty() {
        s.effect_sets = effects;
    }
    if !position_tols.is_empty() {
        s.position_tols_m = position_tols;
    }
    s.reference_segments = reference_segments.or(s.reference_segments);
    s.reference_time_step_s = reference_time_step.or(s.reference_time_step_s);
    s.reference_effects = reference_effects.or(s.reference_effects);
    let s = s.with_defaults(&sc);
    s.validate().map_err(|e| bad_input(&scene, e))?;
    let out = out_dir(&out, &scene, "accuracy");
    let inputs: Vec<&Path> = std::iter::once(scene.as_path()).chain(settings.as_deref()).collect();
    run_dir(&out, &inputs, quiet)?;
    let total = s.segments.len() * s.time_steps_s.len() * s.effect_sets.len();
    let pb = bar(quiet, total as u64);
    let report = accuracy::run_accuracy(&sc, &s, &|done, total, what| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
        pb.set_message(what.to_string());
    })
    .map_err(|e| bad_input(&scene, e))?;
    pb.finish();
    write(&out, "accuracy.csv", &report.csv())?;
    write(&out, "accuracy.md", &report.markdown())?;
    write(&out, "accuracy.svg", &report.svg())?;
    json(&out, "accuracy.json", &report)?;
    if !quiet {
        let front: Vec<String> = report
            .rows
            .iter()
            .filter(|r| r.pareto)
            .map(|r| format!("{} {} ({:.2} s, {:.3} m)", r.effects, r.grid_label(), r.wall_time_s, r.tail_depth_max_m))
            .collect();
        let (rn, rdt, re) = &report.reference;
        eprintln!(
            "{} runs against the reference ({re}, {rn} segments, time step {rdt} s); Pareto front: {} -> {}",
            report.rows.len(),
            front.join("; "),
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn reduced_study(a: ReducedArgs, quiet: bool) -> Result<ExitCode, ExitCode> {
    let ReducedArgs { file, out, depth_tol, tension_tol } = a;
    let out = out_dir(&out, &file, "reduced");
    let tol = reduced::Tolerance { depth_m: depth_tol, tension_pct: tension_tol };
    tol.validate().map_err(|e| bad_input(&file, e))?;
    let text = std::fs::read_to_string(&file).map_err(|e| bad_input(&file, e))?;
    let is_problem = serde_json::from_str::<serde_json::Value>(&text).map(|v| v.get("goal").is_some()).unwrap_or(false);
    run_dir(&out, &[&file], quiet)?;
    if is_problem {
        let (spec, scene) = towcable::scene::ProblemSpec::from_file(&file).map_err(|e| bad_input(&file, e))?;
        let r = plan_study::run_plan_study(&spec, &scene, &mut IterPrinter { quiet }).map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(1)
        })?;
        write(&out, "plan-check.csv", &r.csv())?;
        write(&out, "plan-check.md", &r.markdown())?;
        write(&out, "plan-check.svg", &r.svg())?;
        json(&out, "plan-check.json", &r)?;
        if !quiet {
            eprintln!(
                "plan {:.1} s: reduced check passed {}, complete check passed {}; margins lost: deep {:.2} m, shallow {:.2} m, least tension {:.1} N -> {}",
                r.time_s, r.reduced.passed, r.full.passed, r.lost.deep_m, r.lost.shallow_m, r.lost.least_tension_n, out.display()
            );
            for m in &r.models {
                eprintln!(
                    "  planned with the {} model: {}, {} in {:.1} s of planning{}",
                    m.model,
                    m.time_s.map(|t| format!("{t:.1} s")).unwrap_or_else(|| "no plan".into()),
                    m.status,
                    m.planning_time_s,
                    if m.verified { ", verified" } else { ", not verified" }
                );
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    let sc = Scene::from_json(&text).map_err(|e| bad_input(&file, e))?;
    let pb = bar(quiet, 7);
    pb.set_message("reduced, complete and each effect alone, in parallel".into());
    let r = reduced::run_reduced(&sc, tol).map_err(|e| bad_input(&file, e))?;
    pb.finish();
    write(&out, "reduced.csv", &r.csv())?;
    write(&out, "reduced.md", &r.markdown())?;
    write(&out, "reduced.svg", &r.svg())?;
    json(&out, "reduced.json", &r)?;
    if !quiet {
        eprintln!(
            "reduced model {} (depth {:.3} m, tension {:.2} % from the complete one); effects that matter: {} -> {}",
            if r.reduced_good_enough { "good enough" } else { "NOT good enough" },
            r.reduced_vs_full.depth.value,
            r.reduced_vs_full.tension.value,
            if r.effects_that_matter.is_empty() { "none".to_string() } else { r.effects_that_matter.join(", ") },
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn sweep_study(a: SweepArgs, quiet: bool) -> Result<ExitCode, ExitCode> {
    let SweepArgs { scene, out, speeds, rates, depth_tol, tension_tol, shard } = a;
    let tol = reduced::Tolerance { depth_m: depth_tol, tension_pct: tension_tol };
    let sc = Scene::from_file(&scene).map_err(|e| bad_input(&scene, e))?;
    let sh = match &shard {
        Some(s) => towcable::shard::Shard::parse(s).map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(2)
        })?,
        None => towcable::shard::Shard::WHOLE,
    };
    let out = out_dir(&out, &scene, if shard.is_some() { "sweep-shard" } else { "sweep" });
    // A shard only adds its own file, so shards may share a directory (the layout before
    // a directory per shard); a whole sweep owns its directory.
    if shard.is_some() {
        ensure_dir(&out)?;
    } else {
        run_dir(&out, &[&scene], quiet)?;
    }
    let pb = bar(quiet, 0);
    let points = sweep::run_sweep(&sc, &speeds, &rates, tol, sh, &|done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })
    .map_err(|e| bad_input(&scene, e))?;
    pb.finish();
    if shard.is_some() {
        write(&out, &sweep::shard_file(sh), &sweep::csv(&points))?;
    } else {
        write(&out, "sweep.csv", &sweep::csv(&points))?;
        write(&out, "sweep.svg", &sweep::svg(&points, depth_tol))?;
    }
    if !quiet {
        let over = points.iter().filter(|p| p.exceeds).count();
        eprintln!("{} points, {over} beyond the tolerance -> {}", points.len(), out.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn merge_sweep(a: MergeArgs, quiet: bool) -> Result<ExitCode, ExitCode> {
    let MergeArgs { dirs, out, depth_tol } = a;
    let out = out.unwrap_or_else(|| match dirs.as_slice() {
        [one] => one.clone(),
        _ => PathBuf::from("out/merged-sweep"),
    });
    let points = sweep::merge(&dirs).map_err(|e| bad_input(Path::new("study merge"), e))?;
    ensure_dir(&out)?;
    write(&out, "sweep.csv", &sweep::csv(&points))?;
    write(&out, "sweep.svg", &sweep::svg(&points, depth_tol))?;
    if !quiet {
        eprintln!("merged {} points -> {}", points.len(), out.display());
    }
    Ok(ExitCode::SUCCESS)
}
