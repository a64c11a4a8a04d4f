//! Observed order of convergence in space and in time on a smooth maneuver.
//!
//! The observed order from three runs at h, h/2, h/4 is `log2(|y_h - y_h/2| / |y_h/2 - y_h/4|)`;
//! the runs compare node positions and tensions at the arc lengths of the coarsest grid.

mod common;

use towcable::motion::{TowMotion, VesselState};
use towcable::sim::{self, SimSettings};

/// Straight at `speed` along +y with a smooth sway `x = A sin^3(w t)`: at t = 0 velocity is
/// along y and the acceleration is zero, so the steady tow is a consistent start.
#[derive(Debug)]
struct Sway {
    speed: f64,
    amp: f64,
    w: f64,
}

impl TowMotion for Sway {
    fn state(&self, t: f64) -> VesselState {
        let s = (self.w * t).sin();
        let c = (self.w * t).cos();
        let (x, vx) = (self.amp * s.powi(3), 3.0 * self.amp * self.w * s * s * c);
        let vy = self.speed;
        VesselState {
            x,
            y: self.speed * t,
            vx,
            vy,
            heading_deg: vx.atan2(vy).to_degrees(),
            speed: vx.hypot(vy),
            turn_rate_deg_s: 0.0,
            heave: 0.0,
            vz: 0.0,
        }
    }
}

/// Final positions and tensions at the arc lengths of a grid of `coarse` segments.
fn run(segments: usize, coarse: usize, dt: f64, rho: f64) -> Vec<f64> {
    let scene = common::reference_tow(2.5, segments, &["added_mass", "extension"]);
    let setup = scene.build().unwrap();
    let motion = Sway { speed: 2.5, amp: 60.0, w: 2.0 * std::f64::consts::PI / 200.0 };
    let settings = SimSettings {
        time_step: dt,
        duration: 100.0,
        output_interval: 100.0,
        rho_infinity: rho,
        newton_tolerance: 1e-11,
        max_newton_iterations: 12,
        ..Default::default()
    };
    let res = sim::simulate(&setup.model, &motion, &settings, segments, &mut []);
    assert_eq!(res.status, sim::Status::Completed, "{:?}", res.failure);
    let shape = res.shapes.last().unwrap();
    assert!((shape.t - 100.0).abs() < 1e-9);
    let stride = segments / coarse;
    let mut out = Vec::new();
    for j in (0..shape.s.len()).step_by(stride) {
        out.extend_from_slice(&shape.r[j]);
        out.push(shape.tension[j] / 1000.0);
    }
    out
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn order(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    (max_diff(a, b) / max_diff(b, c)).log2()
}

#[test]
fn second_order_in_space() {
    let dt = 0.5;
    let runs: Vec<_> = [52, 104, 208].iter().map(|&n| run(n, 52, dt, 0.8)).collect();
    let p = order(&runs[0], &runs[1], &runs[2]);
    eprintln!(
        "observed order in space: {p:.3} (differences {:.3e}, {:.3e})",
        max_diff(&runs[0], &runs[1]),
        max_diff(&runs[1], &runs[2])
    );
    assert!((1.8..2.3).contains(&p), "observed order in space {p}");
}

#[test]
fn second_order_in_time() {
    for rho in [0.8, 1.0, 0.3] {
        let runs: Vec<_> = [2.0, 1.0, 0.5].iter().map(|&dt| run(52, 52, dt, rho)).collect();
        let p = order(&runs[0], &runs[1], &runs[2]);
        eprintln!(
            "observed order in time (rho_infinity {rho}): {p:.3} (differences {:.3e}, {:.3e})",
            max_diff(&runs[0], &runs[1]),
            max_diff(&runs[1], &runs[2])
        );
        assert!((1.8..2.3).contains(&p), "observed order in time {p} at rho_infinity {rho}");
    }
}
