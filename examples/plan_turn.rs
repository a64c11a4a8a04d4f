//! Plans a survey-line turn through the library API and checks it with the simulator, as
//! `towcable plan` does: the SCP from its starting guesses, re-planned in rounds until the
//! check on the finer grid holds every band and end condition.
//!
//! `cargo run --release --example plan_turn [PROBLEM]` (default problems/line-turn.json).

use towcable::plan::*;
use towcable::scene::ProblemSpec;

/// Prints each SCP iteration and each round's check, as the command line does.
struct Print;

impl PlanObserver for Print {
    fn on_iter(&mut self, r: &IterRecord) {
        eprintln!("  {r}");
    }
}

impl RoundObserver for Print {
    fn on_round_end(&mut self, round: usize, p: &Plan, c: &Verification) {
        eprintln!("round {round}: {:.1} s, check {}", p.duration(), if c.passed { "passed" } else { "failed" });
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json").into());
    // Read and build: the planning problem on its grid, and the model and grid of the check.
    let (spec, scene) = ProblemSpec::from_file(&path)?;
    let setup = spec.build(&scene)?;
    let outcome = plan_with_rounds(&setup, &mut Print)?;
    let (plan, check) = (&outcome.plan, &outcome.check);
    println!(
        "status {}: the maneuver takes {:.1} s (the naive start took {:.1} s)",
        plan.status,
        plan.duration(),
        naive_time(&setup.problem)
    );
    let end = plan.vessel.last().expect("a plan has states");
    println!("ends at x {:.1} m, y {:.1} m, heading {:.1} deg, speed {:.2} m/s", end[0], end[1], end[2], end[3]);
    println!(
        "check on {} segments: array {:.1} .. {:.1} m (band {:?}), tow tension up to {:.0} N",
        check.segments, check.shallowest_m, check.deepest_m, setup.problem.bands.depth_m, check.max_tow_tension_n
    );
    for c in &check.checks {
        let name = serde_json::to_value(c.name)?;
        println!(
            "  {:<18} {:>10.2} (limit {:>9.2}, margin {:>8.2}) {}",
            name.as_str().unwrap_or_default(),
            c.value,
            c.limit,
            c.margin,
            if c.passed { "ok" } else { "MISSED" }
        );
    }
    if outcome.verified(&setup) {
        println!("verified plan");
    } else {
        // Each missed check is listed above with its limit, value and margin.
        println!("plan NOT verified: {} check(s) missed", check.failed().count());
    }
    Ok(())
}
