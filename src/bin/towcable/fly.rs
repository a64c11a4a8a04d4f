//! `towcable fly`: one closed-loop run of a plan, in the nominal world or in one of the
//! ensemble's.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use towcable::control::{fly, FlyOutcome, FlyWorld};
use towcable::ensemble::Sample;
use towcable::output;
use towcable::plan::export;
use towcable::scene::ProblemSpec;

/// `towcable fly PROBLEM --plan DIR [--world N --seed S] [--out DIR]`.
#[derive(clap::Args)]
pub struct Args {
    /// Problem file (JSON) with its `control` object, see docs/problems.md.
    problem: PathBuf,
    /// The plan's output directory (its plan.json is flown).
    #[arg(long)]
    plan: PathBuf,
    /// Fly in world N of the ensemble with `--seed` (counted as ensemble.csv counts runs,
    /// from 0); without it, the nominal world (the sensors' noise still drawn from the seed).
    #[arg(long)]
    world: Option<usize>,
    /// Seed of the worlds and of the sensors' noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory (default out/NAME-fly, NAME the problem file's).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn fail(what: &Path, e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}: {e}", what.display());
    ExitCode::from(2)
}

/// Runs the command.
pub fn run(a: &Args, quiet: bool) -> ExitCode {
    let (spec, scene) = match ProblemSpec::from_file(&a.problem) {
        Ok(x) => x,
        Err(e) => return fail(&a.problem, e),
    };
    let setup = match spec.build(&scene) {
        Ok(s) => s,
        Err(e) => return fail(&a.problem, e),
    };
    if setup.control.is_none() {
        return fail(&a.problem, "has no `control` object: nothing to fly closed loop (docs/problems.md)");
    }
    let plan_path = a.plan.join("plan.json");
    let plan = match output::read_plan(&plan_path) {
        Ok(p) => p,
        Err(e) => return fail(&plan_path, e),
    };
    let planned_bands = match output::read_planned_bands(&plan_path, &setup.problem) {
        Ok(b) => b,
        Err(e) => return fail(&plan_path, e),
    };
    let sample = match a.world {
        Some(n) => setup.uncertainty.sample(a.seed, n),
        None => Sample::nominal(),
    };
    let world = FlyWorld { sample, seed: a.seed, run: a.world.unwrap_or(0) };
    let out = crate::out_dir(&a.out, &a.problem, "fly");
    if let Err(code) = crate::run_dir(&out, &[&a.problem, &plan_path], quiet) {
        return code;
    }
    let bar =
        crate::progress::Progress::new(quiet, "fly", "s", 1.0, "{bar:30} {pos}/{len} s {msg} [{elapsed_precise}]");
    let control = setup.control.as_ref().map_or((0.0, 0.0), |c| (c.run_in_s, c.hold_after_s));
    bar.set_length((control.0 + plan.duration() + control.1).round() as u64);
    crate::catch_interrupts();
    let interrupted = || crate::INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst);
    let stop = |t: f64| {
        bar.set_position((t + control.0).max(0.0).round() as u64);
        interrupted()
    };
    let outcome = match fly(&setup, &plan, &planned_bands, &world, &stop) {
        Ok(o) => o,
        Err(e) => return fail(&a.problem, e),
    };
    bar.finish();
    if let Err(e) = write(&out, &outcome, &setup, a, &plan_path) {
        return fail(&out, e);
    }
    if !quiet {
        let taken = outcome.replans.iter().filter(|r| r.status == towcable::control::ReplanStatus::Taken).count();
        let settled = match outcome.settled_s {
            Some(t) => format!("settled at {t:.0} s"),
            None => "not settled on its line by the end".to_string(),
        };
        let missed = match outcome.failed {
            Some(k) => format!("; {} missed by {:.2}", k.as_str(), outcome.miss),
            None => String::new(),
        };
        eprintln!(
            "{}: {} re-plans ({taken} taken), maneuver {:.1} s, the array {settled} (planned {:.1} s), deepest {:.1} m, shallowest {:.1} m, tow tension {:.0} N{missed} -> {}",
            if outcome.passed { "held every band" } else { "missed a band" },
            outcome.replans.len(),
            outcome.maneuver_time_s,
            outcome.planned_time_s,
            outcome.deepest_m,
            outcome.shallowest_m,
            outcome.max_tow_tension_n,
            out.display()
        );
    }
    if interrupted() {
        eprintln!("interrupted: kept what was flown in {}", out.display());
        return ExitCode::from(130);
    }
    if outcome.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn write(
    out: &Path,
    o: &FlyOutcome,
    setup: &towcable::plan::PlanSetup,
    a: &Args,
    plan_path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut summary = serde_json::to_value(o)?;
    if let Some(m) = summary.as_object_mut() {
        m.insert("problem".into(), a.problem.display().to_string().into());
        m.insert("plan".into(), plan_path.display().to_string().into());
        m.insert("world_index".into(), serde_json::json!(a.world));
    }
    output::write_json(&out.join("summary.json"), &summary)?;
    // With the winch commanded: the scope flown and the rate ordered, last.
    let winch = o.series.first().is_some_and(|s| s.scope_m.is_some());
    let mut w = csv::Writer::from_path(out.join("flight.csv"))?;
    let mut head = vec![
        "t_s",
        "phase",
        "x_m",
        "y_m",
        "heading_deg",
        "speed_m_s",
        "turn_rate_deg_s",
        "est_x_m",
        "est_y_m",
        "est_heading_deg",
        "est_speed_m_s",
        "est_drag_scale",
        "est_current_east_m_s",
        "est_current_north_m_s",
        "ordered_speed_m_s",
        "ordered_turn_rate_deg_s",
        "deepest_m",
        "shallowest_m",
        "tow_tension_n",
        "tail_depth_m",
    ];
    if winch {
        head.extend(["scope_m", "ordered_winch_m_s"]);
    }
    w.write_record(&head)?;
    for s in &o.series {
        let phase = serde_json::to_value(s.phase)?.as_str().unwrap_or_default().to_string();
        let mut row = vec![format!("{}", s.t), phase];
        row.extend(
            [
                s.x,
                s.y,
                s.heading_deg,
                s.speed_m_s,
                s.turn_rate_deg_s,
                s.est_x,
                s.est_y,
                s.est_heading_deg,
                s.est_speed_m_s,
                s.est_drag_scale,
                s.est_current_m_s[0],
                s.est_current_m_s[1],
                s.ordered.speed_m_s,
                s.ordered.turn_rate_deg_s,
                s.deepest_m,
                s.shallowest_m,
                s.tow_tension_n,
                s.tail_depth_m,
            ]
            .iter()
            .map(|v| format!("{v}")),
        );
        if winch {
            row.extend([s.scope_m, s.ordered.winch_m_s].map(|v| format!("{}", v.unwrap_or(f64::NAN))));
        }
        w.write_record(&row)?;
    }
    w.flush()?;
    let mut w = csv::Writer::from_path(out.join("replans.csv"))?;
    w.write_record([
        "t_s",
        "takes_over_s",
        "status",
        "plan_status",
        "iterations",
        "wall_time_s",
        "planned_end_s",
        "predicted_deep_margin_m",
        "predicted_shallow_margin_m",
        "predicted_tension_margin_n",
        "goal_speed_m_s",
        "drag_scale",
        "current_error_east_m_s",
        "current_error_north_m_s",
        "qp_solves",
        "reason",
    ])?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
    for r in &o.replans {
        w.write_record([
            format!("{}", r.t_s),
            opt(r.takes_over_s),
            serde_json::to_value(&r.status)?.as_str().unwrap_or_default().to_string(),
            r.plan_status.map_or(String::new(), |s| s.as_str().to_string()),
            format!("{}", r.iterations),
            format!("{}", r.wall_time_s),
            opt(r.planned_end_s),
            opt(r.predicted_depth_margins_m.map(|m| m[0])),
            opt(r.predicted_depth_margins_m.map(|m| m[1])),
            opt(r.predicted_tension_margin_n),
            format!("{}", r.goal_speed_m_s),
            format!("{}", r.drag_scale),
            format!("{}", r.current_error_m_s[0]),
            format!("{}", r.current_error_m_s[1]),
            format!("{}", r.qp_solves),
            r.reason.clone(),
        ])?;
    }
    w.flush()?;
    // The helm: ordered and flown, at every tick.
    let origin = setup.origin.as_ref();
    let mut w = csv::Writer::from_path(out.join("helm.csv"))?;
    let mut head = vec![
        "t_s",
        "ordered_speed_m_s",
        "ordered_turn_rate_deg_s",
        "x_m",
        "y_m",
        "heading_deg",
        "speed_m_s",
        "turn_rate_deg_s",
    ];
    if origin.is_some() {
        head.extend(["lat_deg", "lon_deg"]);
    }
    if winch {
        head.extend(["ordered_winch_m_s", "scope_m"]);
    }
    w.write_record(&head)?;
    for s in &o.series {
        let mut row: Vec<String> = [
            s.t,
            s.ordered.speed_m_s,
            s.ordered.turn_rate_deg_s,
            s.x,
            s.y,
            s.heading_deg,
            s.speed_m_s,
            s.turn_rate_deg_s,
        ]
        .iter()
        .map(|v| format!("{v}"))
        .collect();
        if let Some(org) = origin {
            let (lat, lon) = org.to_lat_lon(s.x, s.y);
            row.extend([format!("{lat}"), format!("{lon}")]);
        }
        if winch {
            row.extend([s.ordered.winch_m_s, s.scope_m].map(|v| format!("{}", v.unwrap_or(f64::NAN))));
        }
        w.write_record(&row)?;
    }
    w.flush()?;
    if let Some(org) = origin {
        // The flown track every 10 s as a track-only plan, for the GPX and GeoJSON writers.
        let every: Vec<_> = o.series.iter().filter(|s| s.t >= 0.0).step_by(10).collect();
        if every.len() >= 2 {
            let flown = towcable::plan::Plan::of_track(
                every.iter().map(|s| s.t).collect(),
                every.iter().map(|s| [s.x, s.y, s.heading_deg, s.speed_m_s]).collect(),
                every.iter().map(|s| s.turn_rate_deg_s).collect(),
                towcable::plan::GoalLines::default(),
            );
            export::write_gpx(&out.join("flown.gpx"), &flown, org, "flown")?;
            export::write_geojson(&out.join("flown.geojson"), &flown, org, "flown")?;
        }
    }
    std::fs::write(out.join("fly.svg"), output::fly_plot(o, &setup.problem.bands))?;
    let title = a.problem.file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
    output::report::write(out, &output::report::Report::fly(&title, o, &setup.problem))?;
    Ok(())
}
