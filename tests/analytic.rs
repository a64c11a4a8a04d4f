//! The solver against analytic solutions: critical tow angle, hanging cable, wave speeds, and the
//! steady tow as the long-time limit of the simulation.

mod common;

use nalgebra::Vector3;
use towcable::disc::{Discretisation, Grid};
use towcable::motion::{TowMotion, VesselState};
use towcable::scene::*;
use towcable::sim::{self, Observer, StateView, StepRecord, Stepper};

fn steady_of(scene: &Scene) -> (towcable::Setup, Discretisation, Vec<f64>) {
    let setup = scene.build().unwrap();
    let disc = Discretisation::new(&setup.model, Grid::new(&setup.model, setup.segments));
    let mut st = Stepper::new(&setup.model, disc.clone(), 0.8, 1e-10, 30);
    let v = setup.motion.state(0.0);
    let y = sim::steady(&mut st, Vector3::new(v.vx, v.vy, 0.0)).unwrap();
    (setup, disc, y)
}

#[test]
fn critical_angle_of_a_long_heavy_cable() {
    let scene = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/critical-angle.json")).unwrap();
    let (setup, disc, y) = steady_of(&scene);
    let sec = &setup.model.sections[0];
    let speed = setup.motion.state(0.0).speed;
    let r = 0.5 * sec.hydro.density * sec.hydro.cn * sec.hydro.diameter * speed * speed;
    // w0 cos(phi) = R sin^2(phi), by bisection.
    let (mut lo, mut hi) = (1e-6f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if sec.weight * mid.cos() > r * mid.sin().powi(2) {
            lo = mid
        } else {
            hi = mid
        }
    }
    let phi_c = 0.5 * (lo + hi);
    let v = setup.motion.state(0.0);
    let flow = Vector3::new(v.vx, v.vy, 0.0).normalize();
    let n = disc.grid.nodes();
    for j in 0..n - 5 {
        let q = disc.q(&y, j);
        let phi = q.dot(&flow).abs().acos();
        assert!(
            (phi - phi_c).abs().to_degrees() < 0.1,
            "node {j}: angle {} deg, critical {} deg",
            phi.to_degrees(),
            phi_c.to_degrees()
        );
    }
    assert!(phi_c.to_degrees() > 20.0 && phi_c.to_degrees() < 70.0);
}

#[test]
fn vertical_hang_tension_is_the_weight_below_and_stretch_is_t_over_ea() {
    let mut scene = common::reference_tow(0.0, 65, &["extension", "added_mass"]);
    let tail_weight = 750.0;
    scene.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.05, weight_in_water_n: tail_weight, mass_kg: 100.0 });
    let (setup, disc, y) = steady_of(&scene);
    let model = &setup.model;
    let secs = &model.sections;
    let total = model.length();
    // Weight below arc length s (unstretched).
    let below = |s: f64| {
        let l0 = secs[0].length;
        let w_array = secs[1].weight * (total - s.max(l0));
        let w_tow = secs[0].weight * (l0 - s).max(0.0);
        tail_weight + w_array + w_tow
    };
    let r = disc.positions(model, &y, Vector3::zeros());
    let mut z_exact = 0.0;
    for j in 0..disc.grid.nodes() {
        let s = disc.grid.s[j];
        let t = disc.tension(&y, j);
        assert!((t - below(s)).abs() <= 1e-6 * below(s), "node {j}: T {t} expected {}", below(s));
        let q = disc.q(&y, j);
        assert!((q - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12, "node {j} not vertical: {q:?}");
        if j > 0 {
            // Exact stretched length of the cell: integral of 1 + T/EA with T linear in s.
            let c = &secs[disc.grid.cell_section[j - 1]];
            let h = s - disc.grid.s[j - 1];
            let tm = 0.5 * (below(s) + below(disc.grid.s[j - 1]));
            z_exact -= h * (1.0 + c.compliance.unwrap() * tm);
        }
        assert!((r[j].z - z_exact).abs() < 1e-9 * (1.0 + z_exact.abs()), "node {j}: z {} expected {z_exact}", r[j].z);
        assert!(r[j].x.abs() < 1e-9 && r[j].y.abs() < 1e-9);
    }
    // The stretch is visible: the hanging cable is longer than its unstretched length.
    assert!(-r[disc.grid.nodes() - 1].z > total + 0.1);
}

/// Tow-point motion with a smooth velocity pulse along `axis`, starting from rest.
#[derive(Debug)]
struct Pulse {
    axis: usize,
    peak: f64,
    width: f64,
}

impl TowMotion for Pulse {
    fn state(&self, t: f64) -> VesselState {
        let w = 2.0 * std::f64::consts::PI / self.width;
        let (d, v) = if t < self.width {
            (self.peak * 0.5 * (t - (w * t).sin() / w), self.peak * 0.5 * (1.0 - (w * t).cos()))
        } else {
            (self.peak * 0.5 * self.width, 0.0)
        };
        let mut s = VesselState {
            x: 0.0,
            y: 0.0,
            vx: 0.0,
            vy: 0.0,
            heading_deg: 0.0,
            speed: 0.0,
            turn_rate_deg_s: 0.0,
            heave: 0.0,
            vz: 0.0,
        };
        match self.axis {
            0 => {
                s.x = d;
                s.vx = v;
            }
            _ => {
                s.heave = d;
                s.vz = v;
            }
        }
        s
    }
}

/// Records the time at which the velocity component `axis` peaks at two nodes.
struct PeakTimes {
    nodes: [usize; 2],
    axis: usize,
    samples: Vec<(f64, [f64; 2])>,
}

impl Observer for PeakTimes {
    fn on_step(&mut self, r: &StepRecord, s: &StateView<'_>) {
        let v = |j| s.disc.u(s.y, j)[self.axis].abs();
        self.samples.push((r.t, [v(self.nodes[0]), v(self.nodes[1])]));
    }
}

impl PeakTimes {
    fn peak(&self, k: usize) -> f64 {
        let i =
            (1..self.samples.len() - 1).max_by(|&a, &b| self.samples[a].1[k].total_cmp(&self.samples[b].1[k])).unwrap();
        // Parabola through the three samples around the largest.
        let (t0, y0) = (self.samples[i - 1].0, self.samples[i - 1].1[k]);
        let (t1, y1) = (self.samples[i].0, self.samples[i].1[k]);
        let y2 = self.samples[i + 1].1[k];
        let h = t1 - t0;
        t1 + 0.5 * h * (y0 - y2) / (y0 - 2.0 * y1 + y2)
    }
}

fn taut_vertical(extension: bool) -> Scene {
    let mut scene =
        common::reference_tow(0.0, 400, if extension { &["extension", "added_mass"] } else { &["added_mass"] });
    scene.cable.sections = vec![common::section(200.0, 0.03, 2.0, 0.0, 1e7, 0.0, 0.0)];
    scene.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.0, weight_in_water_n: 1e4, mass_kg: 1e4 / 9.81 });
    scene
}

#[test]
fn transverse_wave_speed_is_sqrt_t_over_m_plus_ma() {
    let scene = taut_vertical(false);
    let setup = scene.build().unwrap();
    let motion = Pulse { axis: 0, peak: 0.01, width: 0.5 };
    let settings = sim::SimSettings { time_step: 0.004, duration: 3.5, output_interval: 10.0, ..Default::default() };
    let mut obs = PeakTimes { nodes: [100, 300], axis: 0, samples: vec![] };
    let res = sim::simulate(&setup.model, &motion, &settings, 400, &mut [&mut obs]);
    assert_eq!(res.status, sim::Status::Completed, "{:?}", res.failure);
    let sec = &setup.model.sections[0];
    let m = sec.mass + sec.added_mass.unwrap().normal;
    let c_exact = (1e4f64 / m).sqrt();
    let c = 100.0 / (obs.peak(1) - obs.peak(0));
    eprintln!("transverse wave speed {c:.3} m/s, exact {c_exact:.3} m/s");
    assert!((c / c_exact - 1.0).abs() < 0.02, "transverse speed {c} m/s, expected {c_exact}");
}

#[test]
fn axial_wave_speed_is_sqrt_ea_over_m() {
    let scene = taut_vertical(true);
    let setup = scene.build().unwrap();
    let motion = Pulse { axis: 2, peak: 0.01, width: 0.01 };
    let settings = sim::SimSettings { time_step: 1e-4, duration: 0.085, output_interval: 10.0, ..Default::default() };
    let mut obs = PeakTimes { nodes: [100, 300], axis: 2, samples: vec![] };
    let res = sim::simulate(&setup.model, &motion, &settings, 400, &mut [&mut obs]);
    assert_eq!(res.status, sim::Status::Completed, "{:?}", res.failure);
    let c_exact = (1e7f64 / 2.0).sqrt();
    let c = 100.0 / (obs.peak(1) - obs.peak(0));
    eprintln!("axial wave speed {c:.1} m/s, exact {c_exact:.1} m/s");
    assert!((c / c_exact - 1.0).abs() < 0.02, "axial speed {c} m/s, expected {c_exact}");
}

#[test]
fn steady_is_the_long_time_limit_of_simulate() {
    // Start at 2 m/s, speed up to 3 m/s, hold; compare with the steady tow at 3 m/s.
    let mut scene = common::reference_tow(2.0, 52, &["added_mass", "extension"]);
    scene.tow_point.legs = vec![LegSpec::Speed(SpeedSpec { to_m_s: 3.0, accel_m_s2: 0.05 })];
    scene.discretisation.time_step_s = 2.0;
    scene.discretisation.duration_s = 3000.0;
    let setup = scene.build().unwrap();
    let res = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
    assert_eq!(res.status, sim::Status::Completed, "{:?}", res.failure);
    let last = res.records.last().unwrap();
    let (_, disc, y) = steady_of(&common::reference_tow(3.0, 52, &["added_mass", "extension"]));
    let r = disc.positions(&setup.model, &y, Vector3::zeros());
    let depth = -r[r.len() - 1].z;
    let tension = disc.tension(&y, 0);
    eprintln!(
        "long-time tail depth {:.4} m vs steady {depth:.4} m; tow tension {:.3} N vs {tension:.3} N",
        last.tail_depth, last.tow_tension
    );
    assert!((last.tail_depth / depth - 1.0).abs() < 1e-3, "tail depth {} vs steady {depth}", last.tail_depth);
    assert!((last.tow_tension / tension - 1.0).abs() < 1e-3, "tow tension {} vs steady {tension}", last.tow_tension);
    // And it really moved: at 2 m/s the array is much deeper.
    assert!(res.records[0].tail_depth > depth * 1.2);
}

#[test]
fn starts_from_a_vertical_hang_and_tows_away() {
    let mut scene = common::reference_tow(0.0, 52, &["added_mass", "extension"]);
    scene.tail = TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.05, weight_in_water_n: 200.0, mass_kg: 20.0 });
    scene.tow_point.legs = vec![LegSpec::Speed(SpeedSpec { to_m_s: 1.0, accel_m_s2: 0.01 })];
    scene.discretisation.time_step_s = 1.0;
    scene.discretisation.duration_s = 300.0;
    let setup = scene.build().unwrap();
    let res = sim::simulate(&setup.model, setup.motion.as_ref(), &setup.settings, setup.segments, &mut []);
    assert_eq!(res.status, sim::Status::Completed, "{:?}", res.failure);
    let first = res.records[0];
    let last = res.records.last().unwrap();
    assert!((first.tail_depth - 1300.0).abs() < 5.0, "hangs vertically first: {}", first.tail_depth);
    assert!(
        last.tail_depth < first.tail_depth && last.tail[1] < last.tow[1] - 10.0,
        "the tail trails behind: {last:?}"
    );
    assert!(res.records.iter().all(|r| r.tail_depth.is_finite() && r.min_tension > 0.0));
}
