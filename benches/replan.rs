//! Criterion benchmark of a warm re-plan, the closed loop's step: `problems/line-turn.json`
//! planned once (one round, no check), flown on its planning grid to t = 300 s in a world
//! whose current has changed by 0.05 m/s across the first line, then the rest of the turn
//! re-planned from that state in that world, warm from the rest of the plan
//! ([`towcable::plan::Remainder`]). It prints the re-plan's status, SCP iterations and
//! duration against the plan's first. Two more: the same re-plan on the closed loop's budget
//! of SCP iterations, and the heaviest the closed loop meets, the whole maneuver re-planned
//! from its start after 0.1 m/s of current and 10 % of drag, on that budget.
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

/// The problem with `speed` m/s more current to starboard of the first line, at every depth.
fn with_changed_current(p: &PlanProblem, speed: f64) -> PlanProblem {
    let mut changed = p.clone();
    let h = p.start.heading_deg.to_radians();
    changed.model.current = p.model.current.plus([speed * h.cos(), -speed * h.sin()]);
    changed
}

/// `r` on the closed loop's budget of SCP iterations for a re-plan, all phases together.
fn on_budget(mut r: Remainder) -> Remainder {
    let budget = towcable::scene::control::DEFAULT_REPLAN_ITERATIONS;
    r.problem.scp.max_iterations = budget;
    r.problem.scp.total_iterations = Some(budget);
    r
}

fn replan(c: &mut Criterion) {
    let problem = line_turn();
    let plan = Planner::new(&problem).unwrap().solve(&mut []);
    let world = with_changed_current(&problem, 0.05);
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
    let budgeted = on_budget(remainder.clone());
    g.bench_function("from 300 s, current changed by 0.05 m/s, the closed loop's budget", |b| {
        b.iter(|| budgeted.plan(&mut []).unwrap().iterations.len())
    });
    // The heaviest: the whole maneuver from its start, in a world far from the plan's.
    let mut far = with_changed_current(&problem, 0.1);
    far.model =
        towcable::uncertainty::Sample { drag_scale: 1.1, ..towcable::uncertainty::Sample::nominal() }.world(&far.model);
    let first = on_budget(Remainder::new(&far, &plan, fly_to(&far, &plan, 0.0).unwrap()).unwrap());
    let p = first.plan(&mut []).unwrap();
    eprintln!(
        "first re-plan, 0.1 m/s and drag 1.1: {:?}, violation {:.3} (the rest of the plan's {:.3}), {} SCP iterations on {} steps",
        p.status,
        p.violation,
        first.warm_plan().unwrap().violation,
        p.iterations.len(),
        first.problem.steps
    );
    g.bench_function("from 0 s, current changed by 0.1 m/s and drag by 10 %, the closed loop's budget", |b| {
        b.iter(|| first.plan(&mut []).unwrap().iterations.len())
    });
    g.finish();
}

criterion_group!(benches, replan);
criterion_main!(benches);
