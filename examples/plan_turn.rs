//! Plans a survey-line turn through the library API and checks it with the simulator.
//!
//! `cargo run --release --example plan_turn [PROBLEM]` (default problems/line-turn.json).

use towcable::plan::*;

struct Print;

impl PlanObserver for Print {
    fn on_iter(&mut self, r: &IterRecord) {
        eprintln!("{r}");
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json").into());
    // Read and build: the planning problem on its grid, and the model and grid of the check.
    let (spec, scene) = ProblemSpec::from_file(&path)?;
    let setup = spec.build(&scene)?;
    let problem = &setup.problem;
    let plan = Planner::new(problem)?.solve(&mut [&mut Print]);
    println!(
        "status {:?}: the maneuver takes {:.1} s (the naive start took {:.1} s)",
        plan.status,
        plan.duration(),
        naive_time(problem)
    );
    let end = plan.vessel.last().expect("a plan has states");
    println!("ends at x {:.1} m, y {:.1} m, heading {:.1} deg, speed {:.2} m/s", end[0], end[1], end[2], end[3]);
    // Re-simulate on the finer grid and a quarter of the planning step.
    let dt = plan.duration() / problem.steps as f64 / 4.0;
    let check = verify_with(&plan, problem, &setup.check_model, setup.check_segments, dt, setup.check_rho_infinity);
    println!(
        "check on {} segments: passed {}, array {:.1} .. {:.1} m (band {:?}), tow tension up to {:.0} N",
        setup.check_segments,
        check.passed,
        check.shallowest_m,
        check.deepest_m,
        problem.bands.depth_m,
        check.max_tow_tension_n
    );
    Ok(())
}
