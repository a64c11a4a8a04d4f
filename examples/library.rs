//! The library API: build a scene in code, check it, simulate it, read the results.
//!
//! Run with `cargo run --release --example library`.

use towcable::scene::*;
use towcable::sim::{self, Observer, StateView, StepRecord};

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

fn section(name: &str, length: f64, d: f64, mass: f64, weight: f64, ea: f64, ct: f64) -> SectionSpec {
    SectionSpec {
        name: Some(name.into()),
        length_m: length,
        diameter_m: d,
        mass_kg_m: mass,
        weight_in_water_n_m: weight,
        ea_n: ea,
        ei_n_m2: 0.0,
        gj_n_m2: 0.0,
        cn: 1.5,
        ct,
        ca: 1.0,
        a2_n_m: 0.0,
        a3_n_m: 0.0,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A 600 m tow cable and a 200 m array, towed at 2.5 m/s, turning 90 degrees to port.
    let scene = Scene {
        schema: None,
        name: Some("library example".into()),
        description: None,
        cable: CableSpec {
            sections: vec![
                section("tow cable", 600.0, 0.03, 2.2, 14.5, 5e7, 0.01),
                section("array", 200.0, 0.08, 5.25, 1.0, 2e6, 0.005),
            ],
        },
        tail: TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.05, weight_in_water_n: 0.0, mass_kg: 0.0 }),
        water: WaterSpec::default(),
        tow_point: TowPointSpec {
            depth_m: 0.0,
            start: Some(StartSpec { x_m: 0.0, y_m: 0.0, heading_deg: 0.0, speed_m_s: 2.5 }),
            legs: vec![
                LegSpec::Hold(HoldSpec { duration_s: 30.0 }),
                LegSpec::Turn(TurnSpec {
                    by_deg: Some(90.0),
                    to_heading_deg: None,
                    direction: Some("port".into()),
                    rate_deg_s: Some(0.5),
                    radius_m: None,
                }),
            ],
            series: None,
            knots: None,
            end: EndSpec::Pinned,
        },
        discretisation: DiscretisationSpec {
            segments: Some(80),
            nodes: None,
            segment_length_m: None,
            time_step_s: 0.5,
            duration_s: 400.0,
            output_interval_s: Some(50.0),
            rho_infinity: None,
        },
        effects: vec!["added_mass".into(), "extension".into()],
        solver: SolverSpec::default(),
        twist_measure: None,
    };
    // Build once: validation happens here, and only the asked-for effects are bound.
    let setup = scene.build()?;
    let mut deepest = DeepestTail::default();
    let result =
        sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut [&mut deepest]);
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
