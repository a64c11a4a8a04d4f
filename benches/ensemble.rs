//! Criterion benchmark of the Monte Carlo ensemble: 200 runs of the shipped robust line turn
//! (`problems/line-turn-robust.json`: its check, 52 segments at the plan's check step, in
//! worlds sampled from its `uncertainty`), in parallel on every core, as `towcable ensemble`
//! runs them. The plan is one SCP solve of the problem (no rounds), made once before timing.
//!
//! `cargo bench --bench ensemble`. Figures and the command go to docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use towcable::ensemble::{run_ensemble, CheckRun, EnsembleSummary, Shard};
use towcable::plan::{goal_lines, Planner};
use towcable::scene::ProblemSpec;

fn ensemble(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn-robust.json");
    let (spec, scene) = ProblemSpec::from_file(path).unwrap();
    let setup = spec.build(&scene).unwrap();
    let plan = Planner::new(&setup.problem).unwrap().solve(&mut []);
    let dt = plan.duration() / setup.problem.steps as f64 / 4.0;
    let check = CheckRun::of_plan(&setup, &plan, dt);
    let lines = goal_lines(&setup.problem).unwrap();
    let runs = || run_ensemble(&setup, &check, &lines, &setup.uncertainty, 1, 200, Shard::WHOLE, &|| true);
    let s = EnsembleSummary::of(&runs());
    eprintln!(
        "plan {:.1} s ({:?}), check step {dt:.2} s: {} of {} runs passed, {} break a band on their straight tow",
        plan.duration(),
        plan.status,
        s.passed,
        s.runs,
        s.straight_breaks
    );
    let mut g = c.benchmark_group("ensemble line-turn-robust.json");
    g.sample_size(10);
    g.bench_function("200 runs", |b| b.iter(|| runs().len()));
    g.finish();
}

criterion_group!(benches, ensemble);
criterion_main!(benches);
