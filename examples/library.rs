//! The library API: build a scene in code, check it, simulate it, read the results.
//!
//! Run with `cargo run --release --example library`.

use towcable::model::Effect;
use towcable::scene::*;
use towcable::sim::{Observer, StateView, StepRecord};

/// An observer that remembers the deepest point the array reached.
#[derive(Default)]
struct DeepestTail {
    depth: f64,
    time: f64,
}

impl Observer for DeepestTail {
    fn on_step(&mut self, r: &StepRecord, _state: &StateView<'_>) {
        if r.tail_depth > self.depth {
            self.depth = r.tail_depth;
            self.time = r.t;
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A 600 m tow cable and a 200 m array behind a drogue, towed at 2.5 m/s, turning 90 degrees
    // to port after 30 s; the reduced model with added mass and extension, 80 segments.
    let scene = Scene::towed(
        vec![
            SectionSpec::new("tow cable", 600.0, 0.03, 2.2, 14.5, 5e7),
            SectionSpec::new("array", 200.0, 0.08, 5.25, 1.0, 2e6).with_drag(1.5, 0.005),
        ],
        2.5,
    )
    .with_tail(TailSpec::Drogue(DrogueSpec::new(0.05)))
    .with_legs(vec![LegSpec::hold(30.0), LegSpec::turn(-90.0, 0.5)])
    .with_effects(&[Effect::AddedMass, Effect::Extension])
    .with_grid(80, 0.5, 400.0);
    // Build once: validation happens here, and only the asked-for effects are bound.
    let setup = scene.build()?;
    let mut deepest = DeepestTail::default();
    let result = setup.simulate(&mut [&mut deepest]);
    if let Some(f) = &result.failure {
        eprintln!("run failed {f}");
    }
    let first = result.records.first().expect("the steady tow is always recorded");
    let last = result.records.last().expect("records");
    println!(
        "status: {:?}, {} steps in {:.3} s ({:.0}x real time)",
        result.status,
        result.steps,
        result.wall_time_s,
        last.t / result.wall_time_s
    );
    println!("steady tow: tail depth {:.1} m, tow tension {:.0} N", first.tail_depth, first.tow_tension);
    println!("deepest tail: {:.1} m at t = {:.0} s", deepest.depth, deepest.time);
    println!(
        "at t = {:.0} s: tail depth {:.1} m, tow tension {:.0} N, least tension {:.0} N",
        last.t, last.tail_depth, last.tow_tension, last.min_tension
    );
    let shape = result.shapes.last().expect("shapes");
    println!("final shape: {} nodes; the tail is {:.0} m behind the tow point", shape.s.len(), {
        let (a, b) = (shape.r[0], shape.r[shape.r.len() - 1]);
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    });
    Ok(())
}
