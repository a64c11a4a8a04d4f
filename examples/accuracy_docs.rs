//! Regenerates docs/accuracy.md and its figures (docs/figures/): the accuracy study and the
//! reduced-model study on the shipped u-turn and crash stop, and on the line turn's planned
//! maneuver (its check scene), the line turn planned reduced and checked with every effect,
//! and the speed x turn-rate sweep of the reference tow.
//!
//! `cargo run --release --example accuracy_docs` (about five minutes on two cores).

use std::fmt::Write;
use std::path::Path;

use towcable::plan::{plan_with_rounds, Quiet};
use towcable::scene::ProblemSpec;
use towcable::study::accuracy::{run_accuracy, short, AccuracyReport, AccuracySettings};
use towcable::study::plan::run_plan_study;
use towcable::study::reduced::{run_reduced, ReducedReport, Tolerance};
use towcable::study::sweep;
use towcable::Scene;

fn root(p: &str) -> String {
    format!("{}/{p}", env!("CARGO_MANIFEST_DIR"))
}

/// What the accuracy table says, in sentences computed from it.
fn accuracy_summary(r: &AccuracyReport, scene: &Scene) -> String {
    let n0 = scene.discretisation.segments.unwrap_or(100);
    let dt0 = scene.discretisation.time_step_s;
    // The fixed-step row of an effect set on the scene's own grid (adaptive rows start there too).
    let fixed_own = |x: &&towcable::study::accuracy::AccuracyRow| {
        x.segments == n0 && x.time_step_s == dt0 && x.position_tol_m.is_none()
    };
    let at = |set: &str| r.rows.iter().filter(fixed_own).find(|x| x.effects == set);
    let mut out = String::new();
    if let Some(base) = at("reduced") {
        let dt0s = short(dt0);
        let completed = base.status == "completed";
        if completed {
            let _ = writeln!(
                out,
                "- On the scene's own grid ({n0} segments, {dt0s} s) the reduced model runs in {:.3} s and misses the reference's tail depth by up to {:.2} m and its tow tension by up to {:.2} %.",
                base.wall_time_s, base.tail_depth_max_m, base.tow_tension_max_pct
            );
        } else {
            let _ = writeln!(
                out,
                "- On the scene's own grid ({n0} segments, {dt0s} s) the reduced model does not run through: {}.",
                base.status
            );
        }
        for x in r.rows.iter().filter(fixed_own).filter(|x| x.effects != "reduced") {
            let _ = writeln!(
                out,
                "- {}: {}; tail depth error {:.2} m, tow tension {:.2} %{}.",
                x.effects,
                if completed {
                    format!("{:.1}x the reduced model's time", x.wall_time_s / base.wall_time_s.max(1e-9))
                } else {
                    format!("{:.3} s", x.wall_time_s)
                },
                x.tail_depth_max_m,
                x.tow_tension_max_pct,
                if x.status == "completed" { String::new() } else { format!(" ({})", x.status) }
            );
        }
    }
    for (tol, label) in [(1.0, "1 m"), (0.1, "0.1 m")] {
        let best = r
            .rows
            .iter()
            .filter(|x| x.status == "completed" && !x.reference && x.tail_depth_max_m <= tol)
            .min_by(|a, b| a.wall_time_s.total_cmp(&b.wall_time_s));
        let _ = writeln!(
            out,
            "- The cheapest run within {label} of the reference's tail depth: {}.",
            match best {
                Some(x) => format!("{}, {} segments, {} ({:.3} s)", x.effects, x.segments, steps_of(x), x.wall_time_s),
                None => "none in the grid".into(),
            }
        );
    }
    let failed: Vec<String> = r
        .rows
        .iter()
        .filter(|x| !x.status.starts_with("completed"))
        .map(|x| format!("{} {} segments, {}", x.effects, x.segments, steps_of(x)))
        .collect();
    if !failed.is_empty() {
        let _ = writeln!(out, "- Runs that did not complete: {} (errors measured while they ran).", failed.join(", "));
    }
    // Adaptive steps against the fixed steps of the same effects and grid.
    for x in r.rows.iter().filter(|x| x.position_tol_m.is_some() && x.status == "completed") {
        let fixed = r
            .rows
            .iter()
            .filter(|y| {
                y.effects == x.effects
                    && y.segments == x.segments
                    && y.position_tol_m.is_none()
                    && y.status == "completed"
                    && !y.reference
            })
            .filter(|y| y.tail_depth_max_m <= x.tail_depth_max_m)
            .min_by(|a, b| a.wall_time_s.total_cmp(&b.wall_time_s));
        let _ = writeln!(
            out,
            "- {}, {} segments, {}: {} steps, {:.3} s, tail depth error {:.3} m; {}.",
            x.effects,
            x.segments,
            steps_of(x),
            x.steps,
            x.wall_time_s,
            x.tail_depth_max_m,
            match fixed {
                Some(y) => format!(
                    "the cheapest fixed step as accurate on that grid is {} s ({} steps, {:.3} s, {:.2}x the time)",
                    short(y.time_step_s),
                    y.steps,
                    y.wall_time_s,
                    y.wall_time_s / x.wall_time_s.max(1e-9)
                ),
                None => "no fixed step of the study on that grid is as accurate".into(),
            }
        );
    }
    out
}

/// How a row stepped: its tolerance, or its fixed step.
fn steps_of(x: &towcable::study::accuracy::AccuracyRow) -> String {
    x.adaptive_label().unwrap_or_else(|| format!("{} s", short(x.time_step_s)))
}

fn reduced_summary(r: &ReducedReport) -> String {
    let c = &r.reduced_vs_full;
    if c.status != "completed" {
        return format!(
            "- The reduced model is **not good enough**: it does not run through this scene ({}). Until it stops it is within {:.2} m of depth and {:.2} % of tension of the complete model.\n",
            c.status, c.depth.value, c.tension.value
        );
    }
    format!(
        "- The reduced model is **{}good enough** at {} m and {} %: it differs from the complete model by up to {:.2} m of depth (node {}, t = {:.0} s) and {:.2} % of tension (node {}, t = {:.0} s). Effects that matter alone: {}.\n",
        if r.reduced_good_enough { "" } else { "not " },
        r.tolerance.depth_m,
        r.tolerance.tension_pct,
        c.depth.value,
        c.depth.node,
        c.depth.time_s,
        c.tension.value,
        c.tension.node,
        c.tension.time_s,
        if r.effects_that_matter.is_empty() { "none".to_string() } else { r.effects_that_matter.join(", ") }
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let figures = Path::new(&root("docs/figures")).to_path_buf();
    std::fs::create_dir_all(&figures)?;
    let mut doc = String::new();
    let date = std::process::Command::new("date")
        .arg("+%Y-%m-%d")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    // The commit the figures were measured at, marked when the tree differs from it.
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default()
    };
    let dirty = !git(&["status", "--porcelain", "--untracked-files=no"]).is_empty();
    let commit = format!("{}{}", git(&["rev-parse", "--short=7", "HEAD"]), if dirty { " with changes" } else { "" });
    let _ = writeln!(
        doc,
        "## The figures\n\nGenerated by `cargo run --release --example accuracy_docs` on {date} at commit {commit} (2 cores; the runs of a study go two at a time, so each wall time is a single-threaded run sharing the machine). \
         The same studies run from the command line: `towcable study accuracy SCENE`, `towcable study reduced SCENE|PROBLEM`, `towcable study sweep SCENE`.\n"
    );
    let _ = writeln!(
        doc,
        "How to read it: every accuracy row is a complete run of the scene with that grid, time step and effect set, compared with the reference (the finest grid and step of the study, every effect). \
         The tail-depth and tow-tension errors are over the whole run; the shape error is the largest distance between the cable's nodes at the end. \
         The reduced-model study runs on the scene's own grid and compares node by node.\n"
    );

    // The line turn: plan it, then its check as a scene.
    let (spec, lt_scene) = ProblemSpec::from_file(root("problems/line-turn.json"))?;
    let setup = spec.build(&lt_scene)?;
    let outcome = plan_with_rounds(&setup, &mut Quiet)?;
    let dt = outcome.check.time_step_s;
    let mut replay = spec.replay_scene(&lt_scene, &outcome.plan, dt);
    replay.name = Some("line-turn (the planned maneuver, replayed)".into());

    let scenes: Vec<(&str, Scene)> = vec![
        ("u-turn", Scene::from_file(root("problems/u-turn.json"))?),
        ("stop", Scene::from_file(root("problems/stop.json"))?),
        ("line-turn", replay),
    ];
    for (name, scene) in &scenes {
        eprintln!("{name}: accuracy study");
        let settings = AccuracySettings::default().with_defaults(scene);
        let report = run_accuracy(scene, &settings, &|k, n, what| eprint!("\r  {k}/{n} {what}                    "))?;
        eprintln!();
        std::fs::write(figures.join(format!("{name}-accuracy.svg")), report.svg())?;
        std::fs::write(figures.join(format!("{name}-accuracy.csv")), report.csv())?;
        eprintln!("{name}: reduced-model study");
        let red = run_reduced(scene, Tolerance::default())?;
        std::fs::write(figures.join(format!("{name}-reduced.svg")), red.svg())?;
        let _ = writeln!(doc, "## {name}\n");
        let _ = writeln!(doc, "### What accuracy costs\n\n{}", accuracy_summary(&report, scene));
        let _ = writeln!(doc, "![error against wall time](figures/{name}-accuracy.svg)\n");
        let table = report.markdown();
        let body = table.split_once("\n\n").map(|x| x.1).unwrap_or(&table);
        let _ = writeln!(doc, "<details><summary>The whole table ({} runs; figures/{name}-accuracy.csv)</summary>\n\n{body}\n</details>\n", report.rows.len());
        let _ = writeln!(doc, "### Is the reduced model good enough?\n\n{}", reduced_summary(&red));
        let rt = red.markdown();
        let table = rt.rsplit_once("\n\n").map(|x| x.1).unwrap_or(&rt);
        let _ = writeln!(doc, "{table}\n");
    }

    eprintln!("line-turn: planned reduced, checked with every effect");
    let ps = run_plan_study(&spec, &lt_scene, &mut Quiet)?;
    std::fs::write(figures.join("line-turn-plan-check.svg"), ps.svg())?;
    let md = ps.markdown();
    let _ = writeln!(
        doc,
        "## line-turn: planned with the reduced model, checked with the complete one\n\n{}\n![both checks](figures/line-turn-plan-check.svg)\n",
        md.split_once("\n\n").map(|x| x.1).unwrap_or(&md)
    );

    eprintln!("sweep: reference tow, speed x turn rate");
    let base = Scene::from_file(root("problems/steady-tow.json"))?;
    let (speeds, rates) = ([1.5, 2.0, 3.0, 4.0], [0.1, 0.3, 0.5, 1.0, 2.0]);
    let points =
        sweep::run_sweep(&base, &speeds, &rates, Tolerance::default(), towcable::shard::Shard::WHOLE, &|k, n| {
            eprint!("\r  {k}/{n}   ")
        })?;
    eprintln!();
    std::fs::write(figures.join("sweep.svg"), sweep::svg(&points, 1.0))?;
    std::fs::write(figures.join("sweep.csv"), sweep::csv(&points))?;
    let over: Vec<String> = points
        .iter()
        .filter(|p| p.exceeds)
        .map(|p| format!("{} m/s at {} deg/s", p.speed_m_s, p.turn_rate_deg_s))
        .collect();
    let failed: Vec<String> = points
        .iter()
        .filter(|p| p.status != "completed")
        .map(|p| {
            format!("{} m/s at {} deg/s ({})", p.speed_m_s, p.turn_rate_deg_s, p.status.split(';').next().unwrap_or(""))
        })
        .collect();
    let _ = writeln!(
        doc,
        "## Where the reduced model's depth error exceeds 1 m: speed x turn rate\n\nThe reference tow (`problems/steady-tow.json`, {} segments) at each speed, a 180 degree turn at each rate, then a cable length of straight tow; reduced against every effect. \
         `towcable study sweep SCENE --speeds 1.5,2,3,4 --rates 0.1,0.3,0.5,1,2` on that scene (or `--shard i/n` per machine, each into its own directory, then `towcable study merge DIR...`).\n\n![map](figures/sweep.svg)\n\nBeyond the tolerance (or the reduced run stops): {}. The runs that stop: {}.\n",
        base.discretisation.segments.unwrap_or(0),
        if over.is_empty() { "nowhere in the grid".to_string() } else { over.join("; ") },
        if failed.is_empty() { "none".to_string() } else { failed.join("; ") }
    );
    let _ = writeln!(doc, "| speed (m/s) | turn rate (deg/s) | largest depth difference (m) | tension (%) | reduced (s) | complete (s) | runs |\n|---|---|---|---|---|---|---|");
    for p in &points {
        let _ = writeln!(
            doc,
            "| {} | {} | {:.3} | {:.2} | {:.2} | {:.2} | {} |",
            p.speed_m_s,
            p.turn_rate_deg_s,
            p.depth_m,
            p.tension_pct,
            p.reduced_wall_time_s,
            p.full_wall_time_s,
            if p.status == "completed" {
                "completed".to_string()
            } else {
                p.status.chars().take(60).collect::<String>() + "..."
            }
        );
    }
    let path = root("docs/accuracy.md");
    // Keep the hand-written reading of the figures, if there is one, at the top.
    let reading = std::fs::read_to_string(&path)
        .ok()
        .and_then(|old| old.split_once("<!-- generated -->").map(|x| x.0.to_string()))
        .unwrap_or_default();
    std::fs::write(&path, format!("{reading}<!-- generated -->\n{doc}"))?;
    eprintln!("wrote {path}");
    Ok(())
}
