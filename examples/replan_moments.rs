//! Warm re-plans of problems/line-turn.json (planned once from its first start, one round, no
//! check) at several moments and changes of current: where each takes over, how it ends, and
//! its wall time (one run each; `cargo bench --bench replan` times the first case properly).
//! The table in docs/performance.md ("Warm re-plans") is its output.
//!
//! Run with `cargo run --release --example replan_moments`.

use std::time::Instant;

use towcable::plan::{fly_to, PlanProblem, Planner, Remainder};
use towcable::scene::ProblemSpec;

/// The problem with `change` m/s more current to starboard of the first line, at every depth.
fn with_changed_current(p: &PlanProblem, change: f64) -> PlanProblem {
    let mut changed = p.clone();
    let h = p.start.heading_deg.to_radians();
    changed.model.current = p.model.current.plus([change * h.cos(), -change * h.sin()]);
    changed
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json");
    let (spec, scene) = ProblemSpec::from_file(path)?;
    let problem = spec.build(&scene)?.problem;
    let plan = Planner::new(&problem)?.solve(&mut []);
    println!("plan: {}, {:.1} s, {} SCP iterations", plan.status, plan.duration(), plan.iterations.len());
    println!("| measured at | current change | takes over at | status | violation | ends at | iterations | time |");
    println!("|---|---|---|---|---|---|---|---|");
    for (t, change) in [(300.0, 0.0), (300.0, 0.05), (600.0, 0.05), (800.0, 0.05), (700.0, 0.1)] {
        let world = with_changed_current(&problem, change);
        let now = fly_to(&world, &plan, t)?;
        let setup = Instant::now();
        let remainder = Remainder::new(&world, &plan, now)?;
        let setup_s = setup.elapsed().as_secs_f64();
        let start = Instant::now();
        let replanned = remainder.plan(&mut [])?;
        let wall = start.elapsed().as_secs_f64();
        println!(
            "| {t:.0} s | {change} m/s | {:.1} s | {} | {:.1e} | {:.1} s | {} | {wall:.3} s (set-up {:.2} ms) |",
            remainder.start_s(),
            replanned.status,
            replanned.violation,
            replanned.duration(),
            replanned.iterations.len(),
            setup_s * 1e3
        );
    }
    Ok(())
}
