//! Criterion benchmark of a warm re-plan, the closed loop's step: `problems/line-turn.json`
//! planned once (one round, no check), flown on its planning grid to t = 300 s in a world
//! whose current has changed by 0.05 m/s across the first line, then the rest of the turn
//! re-planned from that state in that world, warm from the rest of the plan
//! ([`towcable::plan::Remainder`]). It prints the re-plan's status, SCP iterations and
//! duration against the plan's first.
//!
//! `cargo bench --bench replan`. Figures and the command go to docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use towcable::plan::{fly_to, PlanProblem, Planner, Remainder};
use towcable::scene::ProblemSpec;

fn line_turn() -> PlanProblem {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json");
    let (spec, scene) = ProblemSpec::from_file(path).unwrap();
    spec.build(&scene).unwrap().problem
}

/// The problem with 0.05 m/s more current to starboard of the first line, at every depth.
fn with_changed_current(p: &PlanProblem) -> PlanProblem {
    let mut changed = p.clone();
    let h = p.start.heading_deg.to_radians();
    changed.model.current = p.model.current.plus([0.05 * h.cos(), -0.05 * h.sin()]);
    changed
}

fn replan(c: &mut Criterion) {
    let problem = line_turn();
    let plan = Planner::new(&problem).unwrap().solve(&mut []);
    let world = with_changed_current(&problem);
    let now = fly_to(&world, &plan, 300.0).unwrap();
    let remainder = Remainder::new(&world, &plan, now).unwrap();
    let once = remainder.plan(&mut []).unwrap();
    eprintln!(
        "plan: {:?}, {:.1} s, {} SCP iterations; re-plan from 300 s: {:?}, ends at {:.1} s, {} SCP iterations on {} steps",
        plan.status,
        plan.duration(),
        plan.iterations.len(),
        once.status,
        once.duration(),
        once.iterations.len(),
        remainder.problem.steps
    );
    let mut g = c.benchmark_group("replan line-turn.json");
    g.sample_size(10);
    g.bench_function("from 300 s, current changed by 0.05 m/s", |b| {
        b.iter(|| remainder.plan(&mut []).unwrap().iterations.len())
    });
    g.finish();
}

criterion_group!(benches, replan);
criterion_main!(benches);
