//! Currents that change in time: the time scheme keeps its order under a changing current, a
//! slowly turning current is followed quasi-steadily, the scene's table and tide are built on
//! the run's clock, and every bad value is refused with its path.

mod common;

use towcable::model::{Current, CurrentProfile, TidalConstituent};
use towcable::motion::{TowMotion, VesselState};
use towcable::scene::{Overrides, Scene};
use towcable::sim::{self, SimSettings};

/// Straight north at `speed`.
#[derive(Debug)]
struct Straight(f64);

impl TowMotion for Straight {
    fn state(&self, t: f64) -> VesselState {
        VesselState {
            x: 0.0,
            y: self.0 * t,
            vx: 0.0,
            vy: self.0,
            heading_deg: 0.0,
            speed: self.0,
            turn_rate_deg_s: 0.0,
            heave: 0.0,
            vz: 0.0,
        }
    }
}

/// A fast artificial stream (period 200 s, 0.4 m/s across the tow) so that the time scheme's
/// error in it is measurable over 100 s.
fn fast_stream() -> Current {
    let c = TidalConstituent {
        omega_rad_s: 2.0 * std::f64::consts::PI / 200.0,
        major_m_s: 0.4,
        minor_m_s: 0.1,
        direction_rad: 90f64.to_radians(),
        phase_rad: 90f64.to_radians(),
    };
    Current::steady(CurrentProfile::new(vec![(0.0, [0.0, 0.0]), (300.0, [0.1, 0.0])])).with_tide(vec![c], 0.0)
}

/// Final node positions and tensions (kN) of a straight tow in `current`.
fn run(current: &Current, segments: usize, dt: f64, rho: f64, duration: f64) -> (Vec<f64>, sim::SimResult) {
    let scene = common::reference_tow(2.5, segments, &["added_mass", "extension"]);
    let mut model = scene.build().unwrap().model;
    model.current = current.clone();
    let settings = SimSettings {
        time_step: dt,
        duration,
        output_interval: duration / 4.0,
        rho_infinity: rho,
        newton_tolerance: 1e-11,
        max_newton_iterations: 12,
        ..Default::default()
    };
    let res = sim::simulate(&model, &Straight(2.5), &settings, segments, &mut []);
    assert_eq!(res.status, sim::Status::Completed, "{:?}", res.failure);
    let shape = res.shapes.last().unwrap();
    let mut out = Vec::new();
    for j in 0..shape.s.len() {
        out.extend_from_slice(&shape.r[j]);
        out.push(shape.tension[j] / 1000.0);
    }
    (out, res)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// The loads act at the scheme's mid level, where its states are: evaluated anywhere else the
/// changing current would cost the order (at `n + 1` it falls to one at rho_infinity = 1).
#[test]
fn second_order_in_time_in_a_changing_current() {
    let current = fast_stream();
    for rho in [1.0, 0.5] {
        let runs: Vec<_> = [2.0, 1.0, 0.5].iter().map(|&dt| run(&current, 40, dt, rho, 100.0).0).collect();
        let (d1, d2) = (max_diff(&runs[0], &runs[1]), max_diff(&runs[1], &runs[2]));
        let p = (d1 / d2).log2();
        eprintln!("observed order in time in a changing current (rho_infinity {rho}): {p:.3} ({d1:.3e}, {d2:.3e})");
        assert!((1.8..2.3).contains(&p), "observed order {p} at rho_infinity {rho}");
    }
    // And the stream matters: the same run in still water ends elsewhere by metres.
    let still = run(&Current::default(), 40, 1.0, 1.0, 100.0).0;
    let moving = run(&current, 40, 1.0, 1.0, 100.0).0;
    assert!(max_diff(&still, &moving) > 5.0, "{}", max_diff(&still, &moving));
}

/// The tail's offset from the tow point in a shape.
fn tail_offset(res: &sim::SimResult, k: usize) -> [f64; 3] {
    let s = &res.shapes[k];
    let (a, b) = (s.r[0], s.r[s.r.len() - 1]);
    [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A cross current that builds from nothing to 0.3 m/s over 20 minutes and then holds: the
/// tail lags the steady tow of each moment's current (a kilometre of cable answers in minutes)
/// but moves toward it, and ends on the steady tow of the last current.
#[test]
fn a_current_that_builds_and_holds_ends_on_its_steady_tow() {
    let table = vec![
        (0.0, CurrentProfile::new(vec![(0.0, [0.0, 0.0])])),
        (1200.0, CurrentProfile::new(vec![(0.0, [0.3, 0.0])])),
    ];
    let current = Current::in_time(table);
    // Shapes every 900 s; the steady tows in the current frozen at 0, 900 s and the end.
    let (_, res) = run(&current, 40, 2.0, 1.0, 3600.0);
    let steady_at = |t: f64| {
        let (_, r) = run(&current.frozen_at(t), 40, 2.0, 1.0, 4.0);
        tail_offset(&r, 0)
    };
    let (start, mid, end) = (steady_at(0.0), steady_at(900.0), steady_at(3600.0));
    let moved = distance(start, end);
    assert!(moved > 50.0, "the current moves the tail {moved} m");
    let at_mid = tail_offset(&res, 1);
    let (gone, to_go) = (distance(at_mid, start), distance(start, mid));
    let lag_end = distance(tail_offset(&res, 4), end);
    eprintln!("tail moved {moved:.1} m; at 900 s {gone:.1} m of the steady tow's {to_go:.1} m; {lag_end:.2e} m off it at the end");
    assert!(gone > 0.25 * to_go && gone < to_go, "at 900 s the tail moved {gone} m of {to_go} m");
    assert!(lag_end < 1e-3, "{lag_end} m off the steady tow 40 minutes after the current held");
}

fn scene_with_water(water: serde_json::Value, start_utc: Option<&str>) -> Result<Scene, towcable::scene::SceneError> {
    let mut v = serde_json::to_value(common::reference_tow(3.0, 20, &[])).unwrap();
    v["water"] = water;
    if let Some(t) = start_utc {
        v["start_utc"] = t.into();
    }
    Scene::from_json(&v.to_string())
}

#[test]
fn a_table_and_a_tide_are_built_on_the_runs_clock() {
    let water = serde_json::json!({
        "current_table": [
            {"time_utc": "2026-06-01T06:00:00Z", "profile": [{"depth_m": 0, "velocity_m_s": [0.2, 0.0]}]},
            {"time_utc": "2026-06-01T07:00:00Z", "profile": [{"depth_m": 0, "velocity_m_s": [0.0, 0.2]}, {"depth_m": 200, "velocity_m_s": [0.0, 0.0]}]}
        ],
        "tide": {"epoch_utc": "2026-06-01T00:00:00Z", "constituents": [
            {"name": "M2", "major_m_s": 0.3, "direction_deg": 45, "phase_deg": 30}
        ]}
    });
    let scene = scene_with_water(water, Some("2026-06-01T05:30:00Z")).unwrap();
    let current = scene.build().unwrap().model.current;
    assert!(!current.is_steady() && current.is_sheared());
    let m2 = 28.984_104_2_f64.to_radians() / 3600.0;
    let tide = |t_from_epoch: f64| {
        let a = 0.3 * (m2 * t_from_epoch - 30f64.to_radians()).cos();
        [a * 45f64.to_radians().sin(), a * 45f64.to_radians().cos()]
    };
    // 05:30 start: the table's first row (06:00) is at 1800 s and holds before it.
    let start = 5.5 * 3600.0;
    let (v, _) = current.at(0.0, -10.0);
    assert!((v.x - (0.2 + tide(start)[0])).abs() < 1e-12 && (v.y - tide(start)[1]).abs() < 1e-12);
    // Halfway between the rows (06:30), 100 m down.
    let (v, _) = current.at(3600.0, -100.0);
    let w = tide(start + 3600.0);
    assert!((v.x - (0.1 + w[0])).abs() < 1e-12 && (v.y - (0.05 + w[1])).abs() < 1e-12, "{v:?}");
    // A problem's start (origin.time_utc) replaces the scene's: the clock moves with it.
    let later =
        time::OffsetDateTime::parse("2026-06-01T06:30:00Z", &time::format_description::well_known::Rfc3339).unwrap();
    let moved = scene.build_with(&Overrides { start_utc: Some(later), ..Default::default() }).unwrap().model.current;
    assert!((moved.at(0.0, -100.0).0 - current.at(3600.0, -100.0).0).norm() < 1e-12);
}

#[test]
fn every_bad_current_value_is_named() {
    let row = |t: serde_json::Value| serde_json::json!({"time_s": t, "profile": [{"depth_m": 0, "velocity_m_s": [0.1, 0.0]}]});
    let tide = |c: serde_json::Value| serde_json::json!({"epoch_utc": "2026-06-01T00:00:00Z", "constituents": [c]});
    let m2 = serde_json::json!({"name": "M2", "major_m_s": 0.3, "direction_deg": 45, "phase_deg": 0});
    let with = |k: &str, v: serde_json::Value| {
        let mut c = m2.clone();
        c[k] = v;
        c
    };
    let start = Some("2026-06-01T06:00:00Z");
    let cases: Vec<(serde_json::Value, Option<&str>, &str)> = vec![
        (
            serde_json::json!({"current": [{"depth_m": 0, "velocity_m_s": [0.1, 0]}], "current_table": [row(0.into())]}),
            None,
            "water.current",
        ),
        (serde_json::json!({"current_table": [row(0.into()), row(0.into())]}), None, "water.current_table[1]"),
        (serde_json::json!({"current_table": [{"profile": []}]}), None, "water.current_table[0]"),
        (
            serde_json::json!({"current_table": [{"time_s": 0, "time_utc": "2026-06-01T06:00:00Z", "profile": []}]}),
            None,
            "water.current_table[0]",
        ),
        (
            serde_json::json!({"current_table": [{"time_utc": "2026-06-01T06:00:00Z", "profile": []}]}),
            None,
            "water.current_table[0].time_utc",
        ),
        (
            serde_json::json!({"current_table": [{"time_utc": "at six", "profile": []}]}),
            start,
            "water.current_table[0].time_utc",
        ),
        (
            serde_json::json!({"current_table": [row(0.into()), {"time_utc": "2026-06-01T06:00:00Z", "profile": []}]}),
            start,
            "water.current_table[1]",
        ),
        (
            serde_json::json!({"current_table": [row(0.into()), {"time_s": 60, "profile": [{"depth_m": 10, "velocity_m_s": [0, 0]}, {"depth_m": 5, "velocity_m_s": [0, 0]}]}]}),
            None,
            "water.current_table[1].profile[1].depth_m",
        ),
        (serde_json::json!({"tide": tide(m2.clone())}), None, "water.tide"),
        (
            serde_json::json!({"tide": {"epoch_utc": "noon", "constituents": [m2.clone()]}}),
            start,
            "water.tide.epoch_utc",
        ),
        (
            serde_json::json!({"tide": {"epoch_utc": "2026-06-01T00:00:00Z", "constituents": []}}),
            start,
            "water.tide.constituents",
        ),
        (serde_json::json!({"tide": tide(with("name", "X9".into()))}), start, "water.tide.constituents[0].name"),
        (
            serde_json::json!({"tide": tide(with("speed_deg_h", (-1.0).into()))}),
            start,
            "water.tide.constituents[0].speed_deg_h",
        ),
        (
            serde_json::json!({"tide": tide(with("major_m_s", (-0.1).into()))}),
            start,
            "water.tide.constituents[0].major_m_s",
        ),
        (
            serde_json::json!({"tide": tide(with("minor_m_s", 0.5.into()))}),
            start,
            "water.tide.constituents[0].minor_m_s",
        ),
        (
            serde_json::json!({"tide": tide(with("major_m_s", 90.0.into()))}),
            start,
            "water.tide.constituents[0].major_m_s",
        ),
    ];
    for (water, start, path) in cases {
        let err = match scene_with_water(water.clone(), start) {
            Err(e) => e,
            Ok(scene) => scene.build().expect_err(&format!("{water} should be refused")),
        };
        assert_eq!(err.path(), path, "{water}: {err}");
    }
    // The scene's own start must be a time too.
    let err = scene_with_water(serde_json::json!({"tide": tide(m2)}), Some("dawn")).unwrap().build().unwrap_err();
    assert_eq!(err.path(), "start_utc", "{err}");
}
