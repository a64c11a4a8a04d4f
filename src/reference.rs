//! A small reference problem, for tests, examples and quick looks: the reference tow cut to
//! 400 m of tow cable and 100 m of array, turning onto the reciprocal line 800 m to starboard
//! on 10 segments and 30 steps (converges in seconds).

use crate::model::Effect;
use crate::motion::VesselState;
use crate::plan::{Bands, DepthBand, Goal, Objective, PlanProblem, ScpSettings, VesselLimits};
use crate::scene::Scene;

/// The small line turn (see the module docs), on `segments` and `steps`.
pub fn small_line_turn(segments: usize, steps: usize) -> PlanProblem {
    small_line_turn_with(segments, steps, None)
}

/// The small line turn planned with the model of `effects` (the scene's, added mass and
/// extension, if `None`).
pub fn small_line_turn_with(segments: usize, steps: usize, effects: Option<&[Effect]>) -> PlanProblem {
    let mut scene = Scene::from_json(include_str!("../problems/steady-tow.json")).expect("shipped scene");
    if let Some(e) = effects {
        scene.effects = e.to_vec();
    }
    scene.cable.sections[0].length_m = 400.0;
    scene.cable.sections[1].length_m = 100.0;
    scene.discretisation.segments = Some(segments);
    let setup = scene.build().expect("shipped scene");
    // The array is the last fifth of the cable.
    let first_array_node = (segments * 4).div_ceil(5);
    PlanProblem {
        model: setup.model,
        segments,
        steps,
        time_s: [200.0, 3000.0],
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
        goal: Goal {
            heading_deg: 180.0,
            offset_m: 800.0,
            speed_m_s: 3.0,
            steady_tol: 0.05,
            array_on_line_m: Some(10.0),
            steady_depth_m: Some(2.0),
        },
        limits: VesselLimits { speed_m_s: [1.5, 4.0], turn_rate_deg_s: 1.0, accel_m_s2: 0.05, turn_accel_deg_s2: 0.02 },
        bands: Bands {
            depth_m: DepthBand { shallow: 60.0, deep: 140.0 },
            depth_nodes: [first_array_node, segments],
            max_tow_tension_n: 15000.0,
            min_tension_n: 100.0,
        },
        objective: Objective::MinTime,
        turn_accel_weight: crate::plan::TURN_ACCEL_WEIGHT,
        smoothing_budget: crate::plan::SMOOTHING_BUDGET,
        speed_variation_weight: 0.0,
        scp: ScpSettings::default(),
        scenarios: Vec::new(),
        restart: None,
        winch: None,
    }
}
