//! Criterion benchmarks: the u-turn of the reference tow, a run with the winch against the same
//! run without, and the parts of one Newton iteration.
//!
//! `cargo bench --bench uturn`. Figures and the command go to docs/performance.md.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use towcable::disc::{Boundary, Discretisation, EvalPoint, Grid, Levels};
use towcable::sim::{self, Stepper};
use towcable::Scene;

fn load(name: &str) -> towcable::Setup {
    let path = format!("{}/problems/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Scene::from_file(path).unwrap().build().unwrap()
}

fn uturn(c: &mut Criterion) {
    let mut g = c.benchmark_group("u-turn");
    g.sample_size(10);
    let sets: [(&str, &[&str]); 4] = [
        ("reduced", &[]),
        ("+ bending", &["bending"]),
        ("+ bending + torsion", &["bending", "torsion"]),
        ("everything", &["bending", "torsion", "rotary_inertia"]),
    ];
    for (name, extra) in sets {
        let path = format!("{}/problems/u-turn.json", env!("CARGO_MANIFEST_DIR"));
        let mut scene = Scene::from_file(path).unwrap();
        scene.effects.extend(extra.iter().map(|e| towcable::model::Effect::from_name(e).expect("a known effect")));
        let setup = scene.build().unwrap();
        g.bench_function(format!("{name}, 100 segments, 900 s, dt 0.5 s"), |b| {
            b.iter(|| {
                let r = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
                assert_eq!(r.status, sim::Status::Completed);
                r.steps
            })
        });
    }
    g.finish();
}

/// The u-turn with the winch paying out 100 m from t = 60 s (during the turn) against the
/// u-turn itself, on the reduced model and with bending and torsion: what the moving map costs
/// when both runs work. And pay-out.json against its drum held: there the run without the winch
/// is a steady straight tow, which costs next to nothing.
fn winch(c: &mut Criterion) {
    use towcable::scene::{HoldSpec, PaySpec, WinchLegSpec, WinchSpec};
    let pay_out = || WinchSpec {
        scope_m: [900.0, 1200.0],
        legs: vec![
            WinchLegSpec::Hold(HoldSpec { duration_s: 60.0 }),
            WinchLegSpec::Pay(PaySpec { to_m: 1100.0, rate_m_s: 1.0, accel_m_s2: 0.1 }),
        ],
        series: None,
    };
    let mut g = c.benchmark_group("winch");
    g.sample_size(10);
    let cases: [(&str, &str, &[&str]); 3] = [
        ("u-turn", "reduced", &[]),
        ("u-turn", "+ bending + torsion", &["bending", "torsion"]),
        ("pay-out", "reduced", &[]),
    ];
    for (file, name, extra) in cases {
        for with in [true, false] {
            let path = format!("{}/problems/{file}.json", env!("CARGO_MANIFEST_DIR"));
            let mut scene = Scene::from_file(path).unwrap();
            scene.effects.extend(extra.iter().map(|e| towcable::model::Effect::from_name(e).expect("a known effect")));
            scene.tow_point.winch = if with { Some(pay_out()) } else { None };
            let setup = scene.build().unwrap();
            let label = if with { "paying out 100 m" } else { "without the winch" };
            g.bench_function(format!("{file}, {name}, {label}"), |b| {
                b.iter(|| {
                    let r =
                        sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
                    assert_eq!(r.status, sim::Status::Completed);
                    r.steps
                })
            });
        }
    }
    g.finish();
}

fn newton_parts(c: &mut Criterion) {
    let setup = load("u-turn");
    let model = &setup.model;
    let disc = Discretisation::new(model, Grid::new(model, setup.segments));
    let mut st = Stepper::new(model, disc.clone(), 0.8, 1e-8, 8);
    let vel = Vector3::new(0.0, 3.0, 0.0);
    let y = sim::steady(&mut st, vel).unwrap();
    let zero = vec![0.0; y.len()];
    let top = Boundary::new(vel, 0.0);
    let lv = Levels { cy: 0.55, cd: 2.0 };
    let mut res = vec![0.0; y.len()];
    let mut jac = disc.new_jacobian();
    let at = EvalPoint { y_new: &y, y_mid: &y, ydot_mid: &zero, top, levels: lv, time: 0.0, reel: None };
    let mut g = c.benchmark_group("newton iteration, 100 segments");
    g.bench_function("residual only", |b| b.iter(|| disc.assemble(model, &at, &mut res, None)));
    g.bench_function("residual and Jacobian", |b| b.iter(|| disc.assemble(model, &at, &mut res, Some(&mut jac))));
    disc.assemble(model, &at, &mut res, Some(&mut jac));
    let mut piv = Vec::new();
    g.bench_function("banded LU factorisation", |b| {
        b.iter_batched_ref(|| jac.clone(), |m| m.factorize(&mut piv).unwrap(), criterion::BatchSize::SmallInput)
    });
    let mut lu = jac.clone();
    lu.factorize(&mut piv).unwrap();
    g.bench_function("banded LU solve", |b| b.iter(|| lu.solve_in_place(&piv, &mut res)));
    g.finish();
}

/// Adaptive steps against fixed ones: the u-turn on 50 segments at a 0.05 m tolerance, against
/// the largest fixed step whose error stays under 0.05 m (900/284 = 3.17 s: 0.0488 m at 72 output
/// times against a run 64 times finer) and the shipped 0.5 s; the complete crash stop adaptive
/// against the fixed steps that run through it (the shipped 0.5 s, and 1 s).
fn adaptive(c: &mut Criterion) {
    let mut g = c.benchmark_group("adaptive");
    g.sample_size(10);
    let scene = |name: &str, edit: &dyn Fn(&mut towcable::scene::DiscretisationSpec)| {
        let path = format!("{}/problems/{name}.json", env!("CARGO_MANIFEST_DIR"));
        let mut s = Scene::from_file(path).unwrap();
        edit(&mut s.discretisation);
        s.build().unwrap()
    };
    use towcable::scene::AdaptiveSpec;
    let cases: Vec<(&str, towcable::Setup)> = vec![
        (
            "u-turn 50 segments, adaptive to 0.05 m",
            scene("u-turn", &|d| {
                d.segments = Some(50);
                d.time_step_s = 1.0;
                d.adaptive = Some(AdaptiveSpec::positions(0.05));
            }),
        ),
        (
            "u-turn 50 segments, fixed 3.17 s",
            scene("u-turn", &|d| {
                d.segments = Some(50);
                d.time_step_s = 900.0 / 284.0;
            }),
        ),
        ("u-turn 50 segments, fixed 0.5 s", scene("u-turn", &|d| d.segments = Some(50))),
        (
            "stop-full, adaptive to 0.05 m and 100 N",
            scene("stop-full", &|d| {
                d.adaptive = Some(AdaptiveSpec { tension_tol_n: Some(100.0), ..AdaptiveSpec::positions(0.05) })
            }),
        ),
        ("stop-full, fixed 0.5 s", scene("stop-full", &|_| {})),
        ("stop-full, fixed 1 s", scene("stop-full", &|d| d.time_step_s = 1.0)),
    ];
    for (name, setup) in &cases {
        g.bench_function(*name, |b| {
            b.iter(|| {
                let r = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
                assert_eq!(r.status, sim::Status::Completed);
                r.steps
            })
        });
    }
    g.finish();
}

criterion_group!(benches, uturn, winch, newton_parts, adaptive);
criterion_main!(benches);
