//! Plans a survey-line turn through the library API (work in progress: the SCP core).
//!
//! `cargo run --release --example plan_turn`

use towcable::motion::VesselState;
use towcable::plan::*;
use towcable::Scene;

struct Print;
impl PlanObserver for Print {
    fn on_iter(&mut self, r: &IterRecord) {
        eprintln!(
            "iter {:2}  time {:8.1} s  defect {:9.2e}  virtual {:9.2e}  trust {:8.2e}  {} {:.2} s{}",
            r.iteration,
            r.time_s,
            r.defect,
            r.virtual_control,
            r.trust_weight,
            r.subproblem,
            r.solve_time_s,
            if r.accepted { "" } else { "  (rejected)" }
        );
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let segments: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(10);
    let steps: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(30);
    let offset: f64 = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(2000.0);
    let mut scene = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/steady-tow.json"))?;
    scene.discretisation.segments = Some(segments);
    let setup = scene.build()?;
    let n = segments;
    let problem = PlanProblem {
        model: setup.model.clone(),
        segments,
        steps,
        time_s: [300.0, 4000.0],
        start: VesselState {
            x: 0.0,
            y: 0.0,
            vx: 0.0,
            vy: 3.0,
            heading_deg: 0.0,
            speed: 3.0,
            turn_rate_deg_s: 0.0,
            heave: 0.0,
            vz: 0.0,
        },
        goal: Goal { heading_deg: 180.0, offset_m: offset, speed_m_s: 3.0, steady_tol: 0.05 },
        limits: Limits { speed_m_s: [1.5, 4.0], turn_rate_deg_s: 1.0, accel_m_s2: 0.05, turn_accel_deg_s2: 0.02 },
        bands: Bands {
            depth_m: [230.0, 297.0],
            depth_nodes: [n * 10 / 13, n],
            max_tow_tension_n: 15000.0,
            min_tension_n: 100.0,
        },
        scp: ScpSettings::default(),
    };
    let planner = Planner::new(&problem)?;
    let plan = planner.solve(&mut [&mut Print]);
    println!(
        "status {:?}; time {:.1} s; final vessel {:?}",
        plan.status,
        plan.t.last().unwrap(),
        plan.vessel.last().unwrap()
    );
    let deepest = plan.depth_range.iter().map(|d| d[0]).fold(0.0, f64::max);
    let shallowest = plan.depth_range.iter().map(|d| d[1]).fold(f64::INFINITY, f64::min);
    println!(
        "array depth {shallowest:.1} .. {deepest:.1} m; tow tension up to {:.0} N",
        plan.tow_tension.iter().cloned().fold(0.0, f64::max)
    );
    Ok(())
}
