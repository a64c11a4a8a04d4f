//! Criterion benchmarks of the planner: one SCP solve (one round, no check) of
//! `problems/line-turn.json` on its own grid (13 segments, 40 steps), on 30 segments and
//! 100 steps, and with the complete model (every effect) on its own grid. It prints each
//! solve's status, SCP iterations and subproblem size first.
//!
//! `cargo bench --bench plan`. Figures and the command go to docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use towcable::model::Effect;
use towcable::plan::{PlanProblem, PlanStatus, Planner};
use towcable::scene::{PlanningEffects, ProblemSpec};

fn line_turn(segments: Option<usize>, steps: Option<usize>, complete: bool) -> PlanProblem {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn.json");
    let (mut spec, scene) = ProblemSpec::from_file(path).unwrap();
    if let Some(s) = segments {
        spec.planning.segments = s;
    }
    if let Some(k) = steps {
        spec.planning.steps = k;
    }
    if complete {
        let all = vec![Effect::AddedMass, Effect::Extension, Effect::Bending, Effect::Torsion, Effect::RotaryInertia];
        spec.planning.effects = Some(PlanningEffects::List(all));
    }
    spec.build(&scene).unwrap().problem
}

fn plan(c: &mut Criterion) {
    let mut g = c.benchmark_group("plan line-turn.json");
    g.sample_size(10);
    for (name, segments, steps, complete) in [
        ("13 segments x 40 steps", None, None, false),
        ("30 segments x 100 steps", Some(30), Some(100), false),
        ("13 segments x 40 steps, complete model", None, None, true),
    ] {
        let problem = line_turn(segments, steps, complete);
        let once = Planner::new(&problem).unwrap().solve(&mut []);
        let subproblem = once.iterations.iter().map(|r| r.variables).max().unwrap_or(0);
        eprintln!(
            "{name}: {:?}, {:.1} s maneuver, {} SCP iterations, largest subproblem {subproblem} variables",
            once.status,
            once.duration(),
            once.iterations.len()
        );
        g.bench_function(name, |b| {
            b.iter(|| {
                let p = Planner::new(&problem).unwrap().solve(&mut []);
                assert!(matches!(p.status, PlanStatus::Converged | PlanStatus::Stalled | PlanStatus::IterationLimit));
                p.iterations.len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, plan);
criterion_main!(benches);
