//! The winch: a pay-out ends on the steady tow of the longer cable and a haul-in returns to the
//! shorter one (both models), the time scheme keeps its order with the drum running, the cable
//! out weighs what its length says at every step, a fast pay-out that slackens the cable runs
//! through with bending, a slow pay-out tends to the steady tows of its scopes (the steady
//! solver, with no moving map, as the independent reference), and every bad value is refused
//! with its path.

mod common;

use towcable::scene::*;
use towcable::sim::{self, SimResult, Status};

const COMPLETE: &[&str] = &["added_mass", "extension", "bending", "torsion", "rotary_inertia"];

fn run(scene: &Scene) -> SimResult {
    let setup = scene.build().unwrap();
    let r = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
    assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
    r
}

fn pay(to_m: f64, rate_m_s: f64, accel_m_s2: f64) -> WinchLegSpec {
    WinchLegSpec::Pay(PaySpec { to_m, rate_m_s, accel_m_s2 })
}

fn hold(duration_s: f64) -> WinchLegSpec {
    WinchLegSpec::Hold(HoldSpec { duration_s })
}

/// The reference tow at 3 m/s with a winch on `legs`, drum limits [900, 1400] m.
fn winched(segments: usize, effects: &[&str], legs: Vec<WinchLegSpec>, duration: f64) -> Scene {
    let mut s = common::reference_tow(3.0, segments, effects);
    s.tow_point.winch = Some(WinchSpec { scope_m: [900.0, 1400.0], legs, series: None });
    s.discretisation.duration_s = duration;
    s.discretisation.output_interval_s = Some(duration);
    s
}

/// The steady straight tow of the same cable with the tow cable `scope` long: (tail depth, tow
/// tension).
fn steady(segments: usize, effects: &[&str], scope: f64) -> (f64, f64) {
    let mut s = common::reference_tow(3.0, segments, effects);
    s.cable.sections[0].length_m = scope;
    s.discretisation.duration_s = 1.0;
    let r = run(&s);
    (r.records[0].tail_depth, r.records[0].tow_tension)
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Pay out 100 m at 1 m/s, then hold: the tow settles on the 1100 m cable's steady tow; haul the
/// 100 m back in and it returns to the 1000 m tow. The same for the complete model.
#[test]
fn a_pay_out_ends_on_the_longer_cables_steady_tow_and_a_haul_in_returns() {
    for (effects, segments) in [(&["added_mass", "extension"][..], 100), (COMPLETE, 50)] {
        let out = run(&winched(segments, effects, vec![hold(60.0), pay(1100.0, 1.0, 0.1)], 1200.0));
        let end = out.records.last().unwrap();
        let (depth, tension) = steady(segments, effects, 1100.0);
        let (start_depth, _) = steady(segments, effects, 1000.0);
        let (d, t) = (relative(end.tail_depth, depth), relative(end.tow_tension, tension));
        eprintln!(
            "{effects:?}: pay-out to 1100 m ends {:.2e} % (tail depth) and {:.2e} % (tow tension) from the steady tow; it sank the tail {:.1} m",
            100.0 * d,
            100.0 * t,
            end.tail_depth - start_depth
        );
        assert!(d < 1e-3 && t < 1e-3, "tail depth off by {d}, tow tension by {t}");
        assert!((end.scope.unwrap() - 1100.0).abs() < 1e-9, "{:?}", end.scope);
        // The pay-out did something the check can see: the tail is metres deeper.
        assert!(end.tail_depth - start_depth > 5.0, "{} -> {}", start_depth, end.tail_depth);

        let back = run(&winched(
            segments,
            effects,
            vec![hold(60.0), pay(1100.0, 1.0, 0.1), hold(60.0), pay(1000.0, 1.0, 0.1)],
            1400.0,
        ));
        let end = back.records.last().unwrap();
        let (depth, tension) = steady(segments, effects, 1000.0);
        let (d, t) = (relative(end.tail_depth, depth), relative(end.tow_tension, tension));
        eprintln!("{effects:?}: hauled back to 1000 m: {:.2e} % and {:.2e} %", 100.0 * d, 100.0 * t);
        assert!(d < 1e-3 && t < 1e-3, "tail depth off by {d}, tow tension by {t}");
    }
}

/// The final shape's positions and tensions (kN), node by node.
fn final_state(r: &SimResult) -> Vec<f64> {
    let shape = r.shapes.last().unwrap();
    let mut out = Vec::new();
    for j in 0..shape.s.len() {
        out.extend_from_slice(&shape.r[j]);
        out.push(shape.tension[j] / 1000.0);
    }
    out
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Straight north at 3 m/s while the winch pays out 40 m and hauls it back in smoothly,
/// `L = 1000 + 40 sin^3(w t)`: at rest with no acceleration at t = 0, so the steady tow is a
/// consistent start.
#[derive(Debug)]
struct SmoothReel {
    w: f64,
}

impl towcable::motion::TowMotion for SmoothReel {
    fn state(&self, t: f64) -> towcable::motion::VesselState {
        towcable::motion::VesselState {
            x: 0.0,
            y: 3.0 * t,
            vx: 0.0,
            vy: 3.0,
            heading_deg: 0.0,
            speed: 3.0,
            turn_rate_deg_s: 0.0,
            heave: 0.0,
            vz: 0.0,
        }
    }

    fn reel(&self, t: f64) -> Option<towcable::disc::Reel> {
        let (s, c) = (self.w * t).sin_cos();
        Some(towcable::disc::Reel { scope: 1000.0 + 40.0 * s.powi(3), rate: 120.0 * self.w * s * s * c })
    }
}

/// The final states at steps of 1, 0.5 and 0.25 s with the drum running (paying out, then
/// hauling in) converge at second order, on both models, undamped and damped. (A schedule of
/// legs jumps in acceleration: the jump rings the cable axially and the max-norm order over a
/// ringing cable is not the scheme's; a smooth schedule measures the scheme.)
#[test]
fn second_order_in_time_with_the_winch_running() {
    let motion = SmoothReel { w: 2.0 * std::f64::consts::PI / 200.0 };
    for (effects, segments) in
        [(&["added_mass", "extension"][..], 40), (&["added_mass", "extension", "bending"][..], 30)]
    {
        for rho in [1.0, 0.5] {
            let runs: Vec<_> = [1.0, 0.5, 0.25]
                .iter()
                .map(|&dt| {
                    let mut s = common::reference_tow(3.0, segments, effects);
                    s.discretisation.time_step_s = dt;
                    s.discretisation.duration_s = 100.0;
                    s.discretisation.output_interval_s = Some(50.0);
                    s.discretisation.rho_infinity = Some(rho);
                    s.solver.newton_tolerance = 1e-11;
                    let setup = s.build().unwrap();
                    let r = sim::simulate(&setup.model, &motion, &setup.settings, setup.segments, &mut []);
                    assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
                    // At 50 s the drum is at its fullest (1040 m) and turning from pay-out to haul-in.
                    assert!((r.records.iter().find(|x| x.t == 50.0).unwrap().scope.unwrap() - 1040.0).abs() < 1e-9);
                    final_state(&r)
                })
                .collect();
            let (d1, d2) = (max_diff(&runs[0], &runs[1]), max_diff(&runs[1], &runs[2]));
            let p = (d1 / d2).log2();
            eprintln!(
                "{effects:?}, rho_infinity {rho}: observed order in time with the winch running: {p:.3} ({d1:.3e}, {d2:.3e})"
            );
            assert!((1.8..2.3).contains(&p), "observed order {p}");
        }
    }
}

/// The same smooth pay-out and haul-in on 52, 104 and 208 segments, compared at the coarse
/// grid's nodes: second order in space with the grid's first section stretching.
#[test]
fn second_order_in_space_with_the_winch_running() {
    let motion = SmoothReel { w: 2.0 * std::f64::consts::PI / 200.0 };
    let runs: Vec<_> = [52, 104, 208]
        .iter()
        .map(|&n| {
            let mut s = common::reference_tow(3.0, n, &["added_mass", "extension"]);
            s.discretisation.duration_s = 60.0;
            s.discretisation.output_interval_s = Some(60.0);
            s.discretisation.rho_infinity = Some(0.8);
            s.solver.newton_tolerance = 1e-11;
            let setup = s.build().unwrap();
            let r = sim::simulate(&setup.model, &motion, &setup.settings, setup.segments, &mut []);
            assert_eq!(r.status, Status::Completed, "{:?}", r.failure);
            let all = final_state(&r);
            all.chunks(4).step_by(n / 52).flatten().copied().collect::<Vec<_>>()
        })
        .collect();
    let (d1, d2) = (max_diff(&runs[0], &runs[1]), max_diff(&runs[1], &runs[2]));
    let p = (d1 / d2).log2();
    eprintln!("observed order in space with the winch running: {p:.3} ({d1:.3e}, {d2:.3e})");
    assert!((1.8..2.3).contains(&p), "observed order in space {p}");
}

/// A cable hanging still, paid out slowly: its top tension is the weight of what is out (the
/// tow cable's weight per unstretched metre times the scope, plus the array's and the tail
/// weight's), less the drag of the water on the sinking cable and the force that accelerates it,
/// at every step. Those two are about 0.1 % of the weight here; the weight out grows 10 %.
#[test]
fn the_cable_out_weighs_what_its_length_says_at_every_step() {
    let legs = vec![hold(10.0), pay(1100.0, 0.1, 0.002)];
    let mut s = winched(40, &["added_mass", "extension"], legs.clone(), 1100.0);
    s.tow_point.start.as_mut().unwrap().speed_m_s = 0.0;
    // A weight at the tail keeps the hanging cable taut to its end.
    let (tail_weight, tail_mass, tail_area) = (200.0, 30.0, 0.05);
    s.tail =
        TailSpec::Drogue(DrogueSpec { drag_area_m2: tail_area, weight_in_water_n: tail_weight, mass_kg: tail_mass });
    s.discretisation.output_interval_s = Some(1.0);
    s.discretisation.time_step_s = 1.0;
    let r = run(&s);
    let path = towcable::winch::WinchPath::from_legs(
        1000.0,
        &[
            towcable::winch::WinchLeg::Hold { duration: 10.0 },
            towcable::winch::WinchLeg::Pay { to: 1100.0, rate: 0.1, accel: 0.002 },
        ],
    );
    let (tow, array) = (&s.cable.sections[0], &s.cable.sections[1]);
    let rho = 1025.0;
    let axial_drag = |d: f64, ct: f64| 0.5 * rho * ct * std::f64::consts::PI * d;
    let mut worst: f64 = 0.0;
    let mut worst_weight_only: f64 = 0.0;
    let mut worst_cruise: f64 = 0.0;
    for rec in &r.records {
        let scope = rec.scope.unwrap();
        let reel = path.at(rec.t);
        assert!((scope - reel.scope).abs() < 1e-9, "scope {scope} at t = {}", rec.t);
        let accel = (path.at(rec.t + 1e-3).rate - path.at(rec.t - 1e-3).rate) / 2e-3;
        let weight = tow.weight_in_water_n_m * scope + array.weight_in_water_n_m * array.length_m + tail_weight;
        let drag = reel.rate.abs()
            * reel.rate
            * (axial_drag(tow.diameter_m, tow.ct) * scope
                + axial_drag(array.diameter_m, array.ct) * array.length_m
                + 0.5 * rho * tail_area);
        let inertia = accel * (tow.mass_kg_m * scope + array.mass_kg_m * array.length_m + tail_mass);
        worst = worst.max(relative(rec.tow_tension, weight - drag - inertia));
        if rec.t >= 400.0 && rec.t <= 1000.0 {
            worst_cruise = worst_cruise.max(relative(rec.tow_tension, weight - drag - inertia));
        }
        worst_weight_only = worst_weight_only.max(relative(rec.tow_tension, weight));
    }
    let (first, last) = (r.records.first().unwrap(), r.records.last().unwrap());
    eprintln!(
        "the top tension is the weight out less drag and inertia within {:.2e} % at every one of {} steps ({:.2e} % from the weight alone), {:.2e} % at a steady rate far from the drum's kinks; it grew {:.1} % ({:.1} -> {:.1} m out)",
        100.0 * worst,
        r.records.len(),
        100.0 * worst_weight_only,
        100.0 * worst_cruise,
        100.0 * (last.tow_tension / first.tow_tension - 1.0),
        first.scope.unwrap(),
        last.scope.unwrap()
    );
    // A jump of the drum's acceleration rings the cable axially (a few newtons, decaying over
    // minutes, as a real cable would); between the jumps the balance is exact to the solver's
    // tolerance.
    assert!(worst < 1e-3, "the top tension left the weight out by {worst}");
    assert!(worst_cruise < 1e-5, "at a steady rate the top tension left the weight out by {worst_cruise}");
    assert!(last.tow_tension > 1.05 * first.tow_tension, "the weight out hardly changed");
    assert!((last.scope.unwrap() - 1100.0).abs() < 1e-9, "{:?}", last.scope);
}

/// Paying out faster than the vessel tows slackens the tow cable near the top; with bending the
/// run goes through it and settles on the longer tow.
#[test]
fn a_fast_pay_out_that_slackens_the_cable_runs_through_with_bending() {
    let effects = &["added_mass", "extension", "bending"];
    let mut s = winched(100, effects, vec![hold(10.0), pay(1300.0, 6.0, 1.0)], 900.0);
    s.discretisation.output_interval_s = Some(10.0);
    let r = run(&s);
    let least = r.records.iter().map(|x| x.min_tension).fold(f64::INFINITY, f64::min);
    let start = r.records[0].min_tension;
    for rec in &r.records {
        for v in [rec.tail_depth, rec.tow_tension, rec.min_tension, rec.tail[0], rec.tail[1]] {
            assert!(v.is_finite(), "non-finite value at t = {}", rec.t);
        }
    }
    let end = r.records.last().unwrap();
    let (depth, tension) = steady(100, effects, 1300.0);
    eprintln!(
        "fast pay-out (6 m/s against 3 m/s of tow): least tension {least:.1} N (from {start:.1} N); ends {:.2e} % and {:.2e} % from the 1300 m steady tow",
        100.0 * relative(end.tail_depth, depth),
        100.0 * relative(end.tow_tension, tension)
    );
    assert!(least < 0.05 * r.records[0].tow_tension, "the cable never slackened: least tension {least} N");
    assert!(relative(end.tail_depth, depth) < 1e-2, "{} against {depth}", end.tail_depth);
}

/// The scope is written beside every step and the last shape's arc is the cable's length out.
#[test]
fn the_timeseries_carries_the_scope_and_the_shape_its_length() {
    let s = winched(20, &["added_mass", "extension"], vec![pay(1100.0, 2.0, 0.5)], 120.0);
    let r = run(&s);
    let end = r.shapes.last().unwrap();
    assert!((end.s.last().unwrap() - 1400.0).abs() < 1e-9, "arc {}", end.s.last().unwrap());
    let dir = common::Scratch::new("winch-timeseries");
    towcable::output::write_timeseries(&dir.path().join("timeseries.csv"), &r).unwrap();
    let text = std::fs::read_to_string(dir.path().join("timeseries.csv")).unwrap();
    let header: Vec<_> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "scope_m").expect("a scope_m column");
    let last: Vec<_> = text.lines().last().unwrap().split(',').collect();
    assert!((last[col].parse::<f64>().unwrap() - 1100.0).abs() < 1e-9, "{}", last[col]);
    // The run's picture has the scope's panel; without a winch it has none.
    assert!(towcable::output::run_plot(&r).contains("Winch: the tow cable out"));
    // Without a winch there is no such column.
    let plain = run(&common::reference_tow(3.0, 20, &[]));
    towcable::output::write_timeseries(&dir.path().join("plain.csv"), &plain).unwrap();
    let text = std::fs::read_to_string(dir.path().join("plain.csv")).unwrap();
    assert!(!text.lines().next().unwrap().contains("scope_m"));
    assert!(!towcable::output::run_plot(&plain).contains("Winch"));
}

fn with_winch(winch: serde_json::Value) -> Result<Scene, SceneError> {
    let mut v = serde_json::to_value(common::reference_tow(3.0, 20, &[])).unwrap();
    v["tow_point"]["winch"] = winch;
    Scene::from_json(&v.to_string())
}

#[test]
fn every_bad_winch_value_is_named() {
    use serde_json::json;
    let pay = |to: f64, rate: f64, accel: f64| json!({"pay": {"to_m": to, "rate_m_s": rate, "accel_m_s2": accel}});
    let limits = json!([900, 1200]);
    let cases: Vec<(serde_json::Value, &str)> = vec![
        (json!({"scope_m": [-1, 1200], "legs": []}), "tow_point.winch.scope_m[0]"),
        (json!({"scope_m": [900, 0], "legs": []}), "tow_point.winch.scope_m[1]"),
        (json!({"scope_m": [1200, 900], "legs": []}), "tow_point.winch.scope_m"),
        (json!({"scope_m": [1100, 1200], "legs": []}), "tow_point.winch.scope_m"),
        (json!({"scope_m": limits, "legs": [pay(1300.0, 1.0, 0.1)]}), "tow_point.winch.legs[0].pay.to_m"),
        (json!({"scope_m": limits, "legs": [pay(1100.0, 0.0, 0.1)]}), "tow_point.winch.legs[0].pay.rate_m_s"),
        (json!({"scope_m": limits, "legs": [pay(1100.0, 30.0, 0.1)]}), "tow_point.winch.legs[0].pay.rate_m_s"),
        (
            json!({"scope_m": limits, "legs": [{"hold": {"duration_s": 5}}, pay(1100.0, 1.0, -0.1)]}),
            "tow_point.winch.legs[1].pay.accel_m_s2",
        ),
        (json!({"scope_m": limits, "legs": [{"hold": {"duration_s": 0}}]}), "tow_point.winch.legs[0].hold.duration_s"),
        (
            json!({"scope_m": limits, "legs": [pay(1100.0, 1.0, 0.1)], "series": [{"t_s": 0, "scope_m": 1000}, {"t_s": 60, "scope_m": 1100}]}),
            "tow_point.winch",
        ),
        (json!({"scope_m": limits, "series": [{"t_s": 0, "scope_m": 1000}]}), "tow_point.winch.series"),
        (
            json!({"scope_m": limits, "series": [{"t_s": 0, "scope_m": 1000}, {"t_s": 0, "scope_m": 1100}]}),
            "tow_point.winch.series[1].t_s",
        ),
        (
            json!({"scope_m": limits, "series": [{"t_s": 5, "scope_m": 1000}, {"t_s": 60, "scope_m": 1100}]}),
            "tow_point.winch.series[0].t_s",
        ),
        (
            json!({"scope_m": limits, "series": [{"t_s": 0, "scope_m": 950}, {"t_s": 60, "scope_m": 1100}]}),
            "tow_point.winch.series[0].scope_m",
        ),
        (
            json!({"scope_m": limits, "series": [{"t_s": 0, "scope_m": 1000}, {"t_s": 60, "scope_m": 1500}]}),
            "tow_point.winch.series[1].scope_m",
        ),
    ];
    for (winch, path) in cases {
        let err = match with_winch(winch.clone()) {
            Err(e) => e,
            Ok(scene) => scene.build().expect_err(&format!("{winch} should be refused")),
        };
        assert_eq!(err.path(), path, "{winch}: {err}");
    }
    // A field the winch does not know is refused by name.
    let err = with_winch(json!({"scope_m": limits, "legs": [], "speed": 1})).unwrap_err();
    assert!(err.to_string().contains("speed"), "{err}");

    // Knots: a scope on some knots only, or a scope without the drum's limits.
    let mut v = serde_json::to_value(common::reference_tow(3.0, 20, &[])).unwrap();
    v["tow_point"]["start"] = serde_json::Value::Null;
    v["tow_point"]["knots"] = json!([
        {"t_s": 0, "x_m": 0, "y_m": 0, "heading_deg": 0, "speed_m_s": 3, "turn_rate_deg_s": 0, "scope_m": 1000, "winch_m_s": 0},
        {"t_s": 60, "x_m": 0, "y_m": 180, "heading_deg": 0, "speed_m_s": 3, "turn_rate_deg_s": 0}
    ]);
    let err = Scene::from_json(&v.to_string()).and_then(|s| s.build()).unwrap_err();
    assert_eq!(err.path(), "tow_point.knots[1]", "{err}");
    v["tow_point"]["knots"][1]["scope_m"] = 1050.into();
    v["tow_point"]["knots"][1]["winch_m_s"] = 0.into();
    let err = Scene::from_json(&v.to_string()).and_then(|s| s.build()).unwrap_err();
    assert_eq!(err.path(), "tow_point.winch", "{err}");
    v["tow_point"]["winch"] = json!({"scope_m": limits});
    v["tow_point"]["knots"][1]["scope_m"] = 1300.into();
    v["tow_point"]["knots"][1]["winch_m_s"] = 0.into();
    let err = Scene::from_json(&v.to_string()).and_then(|s| s.build()).unwrap_err();
    assert_eq!(err.path(), "tow_point.knots[1].scope_m", "{err}");
    // Knots that carry the scope and fly it: the scope at the last knot.
    v["tow_point"]["knots"][1]["scope_m"] = 1050.into();
    v["discretisation"]["duration_s"] = 60.into();
    let scene = Scene::from_json(&v.to_string()).unwrap();
    let r = run(&scene);
    assert!((r.records.last().unwrap().scope.unwrap() - 1050.0).abs() < 1e-6);
}

fn problem_setup(name: &str) -> (towcable::scene::ProblemSpec, Scene) {
    let path = format!("{}/problems/{name}", env!("CARGO_MANIFEST_DIR"));
    towcable::scene::ProblemSpec::from_file(&path).unwrap()
}

/// The slow-down turn in shallow water, planned with the winch as a third control: verified by
/// the complete model flying the planned scope, the drum within its limits at every knot (its
/// rate and its rate's change too), at rest at the end on the goal's scope, and the plan shorter
/// than the same problem planned with speed and helm alone. helm.csv and the check's replayed
/// scene carry the scope.
#[test]
fn the_planner_commands_the_winch_within_its_limits_and_the_check_flies_it() {
    use towcable::plan::{plan_with_rounds, Quiet};
    let (spec, scene) = problem_setup("slow-down-turn-shallow-winch.json");
    let setup = spec.build(&scene).unwrap();
    let w = setup.problem.winch.clone().expect("a winch the planner commands");
    let out = plan_with_rounds(&setup, &mut Quiet).unwrap();
    assert!(out.verified(&setup), "{:?}", out.check);
    let plan = &out.plan;
    assert_eq!(plan.scope.len(), plan.t.len());
    let dt = plan.t[1] - plan.t[0];
    for (k, s) in plan.scope.iter().enumerate() {
        assert!(s[0] >= w.scope_m[0] - 1e-6 && s[0] <= w.scope_m[1] + 1e-6, "scope {} at knot {k}", s[0]);
        assert!(s[1].abs() <= w.rate_m_s + 1e-9, "winch rate {} at knot {k}", s[1]);
        if k > 0 {
            let accel = (s[1] - plan.scope[k - 1][1]) / dt;
            assert!(accel.abs() <= w.accel_m_s2 + 1e-9, "winch acceleration {accel} over step {k}");
        }
    }
    // The check flew the planned scope, and says how far it went.
    let [lo, hi] = out.check.scope_m.expect("the check reports the scope it flew");
    let planned = plan.scope.iter().fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], s| [a.min(s[0]), b.max(s[0])]);
    assert!(lo <= planned[0] + 1e-6 && hi >= planned[1] - 1e-6 && lo >= w.scope_m[0] - 1e-3, "{lo} {hi} {planned:?}");
    let end = plan.scope.last().unwrap();
    assert!((end[0] - 1000.0).abs() < 1e-3 && end[1].abs() < 1e-9, "{end:?}");
    // The winch was used: hauled in by tens of metres.
    let least = plan.scope.iter().map(|s| s[0]).fold(f64::INFINITY, f64::min);
    assert!(least < 950.0, "least scope {least}");
    // The flown motion is the planned one: the scope at every knot.
    let motion = plan.motion();
    for (t, s) in plan.t.iter().zip(&plan.scope) {
        let reel = motion.reel(*t).unwrap();
        assert!((reel.scope - s[0]).abs() < 1e-9 && (reel.rate - s[1]).abs() < 1e-9);
    }
    let helm = towcable::plan::export::helm_samples(plan, None);
    assert!(helm.iter().all(|h| h.scope_m.is_some() && h.winch_m_s.is_some()));
    let replay = spec.replay_scene(&scene, plan, out.check.time_step_s);
    let flown = run(&replay);
    assert!((flown.records.last().unwrap().scope.unwrap() - 1000.0).abs() < 1e-3);
    // Speed and helm alone take longer.
    let (spec0, scene0) = problem_setup("slow-down-turn-shallow.json");
    let setup0 = spec0.build(&scene0).unwrap();
    let without = plan_with_rounds(&setup0, &mut Quiet).unwrap();
    eprintln!(
        "slow-down turn in shallow water: {:.1} s with the winch, {:.1} s without",
        plan.duration(),
        without.plan.duration()
    );
    assert!(plan.duration() < without.plan.duration(), "{} against {}", plan.duration(), without.plan.duration());
}

/// Bad winch settings in a problem are refused by name.
#[test]
fn a_problems_bad_winch_settings_are_named() {
    let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems"));
    let text = std::fs::read_to_string(root.join("slow-down-turn-shallow-winch.json")).unwrap();
    let base: serde_json::Value = serde_json::from_str(&text).unwrap();
    let plain = std::fs::read_to_string(root.join("slow-down-turn-shallow.json")).unwrap();
    let plain: serde_json::Value = serde_json::from_str(&plain).unwrap();
    type Mutation = Box<dyn Fn(&mut serde_json::Value, &mut Scene)>;
    let cases: Vec<(serde_json::Value, Mutation, &str)> = vec![
        (plain.clone(), Box::new(|v, _| v["limits"]["winch_m_s"] = 1.0.into()), "limits.winch_m_s"),
        (plain.clone(), Box::new(|v, _| v["goal"]["scope_m"] = 1000.0.into()), "goal.scope_m"),
        (base.clone(), Box::new(|v, _| v["limits"]["winch_m_s"] = serde_json::Value::Null), "limits.winch_m_s"),
        (base.clone(), Box::new(|v, _| v["limits"]["winch_accel_m_s2"] = (-0.1).into()), "limits.winch_accel_m_s2"),
        (base.clone(), Box::new(|v, _| v["goal"]["scope_m"] = 1400.0.into()), "goal.scope_m"),
        (
            base.clone(),
            Box::new(|v, _| {
                v["goal"]["scope_m"] = serde_json::Value::Null;
                v["goal"]["steady_depth_m"] = 5.0.into();
            }),
            "goal.steady_depth_m",
        ),
        (
            base.clone(),
            Box::new(|_, s| s.tow_point.winch.as_mut().unwrap().legs = vec![hold(10.0)]),
            "scene.tow_point.winch",
        ),
        (
            base.clone(),
            Box::new(|_, s| s.tow_point.winch.as_mut().unwrap().scope_m = [1100.0, 1300.0]),
            "scene.tow_point.winch.scope_m",
        ),
    ];
    for (v, mutate, path) in cases {
        let mut v = v;
        let (_, mut scene) = towcable::scene::ProblemSpec::from_json(&v.to_string(), root).unwrap();
        mutate(&mut v, &mut scene);
        let spec = towcable::scene::ProblemSpec::from_json(&v.to_string(), root).unwrap().0;
        let Err(err) = spec.build(&scene) else { panic!("{path} should be refused") };
        assert_eq!(err.path(), path, "{err}");
    }
}

/// Against an independent computation, the steady solver on a grid built for each scope (no
/// moving map at all): a slow pay-out lags the steady tows of the scopes it passes by an amount
/// that halves as the rate halves (first order in the rate, the quasi-static limit), on both
/// models.
#[test]
fn a_slow_pay_out_tends_to_the_steady_tows_of_its_scopes() {
    for (effects, segments) in [(&["added_mass", "extension"][..], 100), (COMPLETE, 50)] {
        let (depth, _) = steady(segments, effects, 1100.0);
        let lags: Vec<f64> = [0.1, 0.05, 0.025]
            .iter()
            .map(|&rate| {
                // Out to 1100 m at `rate` (10 s to reach it and to stop), then the tail's depth
                // when the drum stops, against the 1100 m steady tow.
                let accel = rate / 10.0;
                let mut s = winched(segments, effects, vec![hold(10.0), pay(1100.0, rate, accel)], 30.0 + 100.0 / rate);
                s.discretisation.time_step_s = 2.0;
                let r = run(&s);
                let at = r.records.iter().find(|x| x.scope.unwrap() >= 1100.0 - 1e-6).expect("the drum reaches 1100 m");
                depth - at.tail_depth
            })
            .collect();
        eprintln!("{effects:?}: the tail's lag behind the steady tow at 0.1, 0.05, 0.025 m/s: {lags:?} m");
        // The array trails the scope: shallower than the steady tow, by less and less.
        assert!(lags.iter().all(|l| *l > 0.0), "{effects:?}: lags {lags:?}");
        for w in lags.windows(2) {
            let ratio = w[0] / w[1];
            assert!((1.7..2.3).contains(&ratio), "{effects:?}: lags {lags:?}, ratio {ratio}");
        }
    }
}
