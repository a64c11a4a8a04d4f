//! One closed-loop run: the truth (the check's model and grid in a sampled world) flown by the
//! controller's orders through the actuators, the controller fed by the sensors alone.
//!
//! Under feedback the uncertainty's vessel errors are the actuators' and the sensors':
//! - `speed_error` `e`: the engine makes good `1 + e` times the speed ordered (the filter
//!   learns the ratio from GNSS and the speed loop orders through it);
//! - `heading_error_deg`: the compass's bias (the autopilot steers by it; GNSS's cross-track
//!   error steers the vessel back to its line);
//! - `cross_track_m`: the vessel starts that far to starboard of its first line.

use std::sync::Mutex;

use nalgebra::Vector3;
use serde::Serialize;

use super::controller::Phase;
use super::{Command, Controller, Measurement, ReplanRecord, Sensors, Truth};
use crate::ensemble::{StraightEnd, StraightMiss};
use crate::model::CableModel;
use crate::motion::{knot_state, step_displacement, step_heading, Knot, LegPath, TowMotion, VesselState};
use crate::plan::verify::{BandWatch, Check, CheckKind};
use crate::plan::{Plan, PlanSetup};
use crate::settings::SimSettings;
use crate::sim::{self, Observer, RunEnd, StateView, StepRecord};
use crate::uncertainty::Sample as World;
use crate::winch::OrderedDrum;

/// The controller's first look, s: its readings of the world's steady tow at the plan's start
/// speed before the run starts, at the speed it chooses from them.
pub const FIRST_LOOK_S: f64 = 60.0;

/// The world a run flies in: the sampled values, and the seed and run its sensors' noise is
/// drawn from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FlyWorld {
    /// The world's values.
    pub sample: World,
    /// The seed of the ensemble (and of the sensors' noise).
    pub seed: u64,
    /// The run's index.
    pub run: usize,
}

/// The truth and the estimate at one tick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Time, s of the maneuver.
    pub t: f64,
    /// What the controller was doing.
    pub phase: Phase,
    /// The vessel's true position (east, north), m.
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// Its true heading, degrees.
    pub heading_deg: f64,
    /// Its speed over ground, m/s.
    pub speed_m_s: f64,
    /// Its turn rate, deg/s.
    pub turn_rate_deg_s: f64,
    /// The estimate: east, m.
    pub est_x: f64,
    /// North, m.
    pub est_y: f64,
    /// Heading, degrees.
    pub est_heading_deg: f64,
    /// Speed over ground, m/s.
    pub est_speed_m_s: f64,
    /// The drag's scale.
    pub est_drag_scale: f64,
    /// The current at the surface (east, north), m/s.
    pub est_current_m_s: [f64; 2],
    /// The orders.
    pub ordered: Command,
    /// The array's deepest node, m.
    pub deepest_m: f64,
    /// Its shallowest, m.
    pub shallowest_m: f64,
    /// The tow tension, N.
    pub tow_tension_n: f64,
    /// The tail's depth, m.
    pub tail_depth_m: f64,
    /// The tow cable's length out, m, when the plan commands the winch.
    pub scope_m: Option<f64>,
}

/// What a closed-loop run found.
#[derive(Clone, Debug, Serialize)]
pub struct FlyOutcome {
    /// The world.
    pub world: FlyWorld,
    /// Every band held and the run completed.
    pub passed: bool,
    /// The bands: limit, value, margin.
    pub checks: Vec<Check>,
    /// The band missed by most, if any.
    pub failed: Option<CheckKind>,
    /// By how much, in its units.
    pub miss: f64,
    /// Deepest constrained node, m.
    pub deepest_m: f64,
    /// Shallowest, m.
    pub shallowest_m: f64,
    /// Largest tow tension, N.
    pub max_tow_tension_n: f64,
    /// Least tension on the constrained nodes, N.
    pub min_tension_n: f64,
    /// The plan it started from: its time, s.
    pub planned_time_s: f64,
    /// The maneuver's time as flown, counted as plan.json counts a plan's: the end of the
    /// last plan taken (where its array is on its new line and settled, on the planning
    /// grid), s.
    pub maneuver_time_s: f64,
    /// When the truth's array settled for good: on its new line (`goal.array_on_line_m`)
    /// and its tail within `goal.steady_depth_m` of its depth at the run's end, s; `None`
    /// if it had not by the run's end.
    pub settled_s: Option<f64>,
    /// The line speeds the controller held at the end: first line, new line, m/s.
    pub line_speeds_m_s: [f64; 2],
    /// Every re-plan.
    pub replans: Vec<ReplanRecord>,
    /// The largest error of the current's estimate from the maneuver's start on, m/s.
    pub largest_current_error_m_s: f64,
    /// The largest error of the drag's estimate from the maneuver's start on.
    pub largest_drag_error: f64,
    /// The drag's estimate at the end.
    pub final_drag_scale: f64,
    /// The array's farthest node from its new line at the end, m (reported).
    pub array_off_line_m: f64,
    /// How the truth's simulation ended.
    pub simulation: RunEnd,
    /// Why the filter stopped, if it did (the vessel then flew its last plan).
    pub filter_failure: Option<String>,
    /// Some line speed holds this world's straight tows at both ends.
    pub straight_holds: bool,
    /// If not: where and which band.
    pub straight_failed: Option<StraightMiss>,
    /// By how much.
    pub straight_miss: f64,
    /// Truth and estimate at every tick.
    #[serde(skip)]
    pub series: Vec<Sample>,
    /// The truth's cable at evenly spaced times (at most
    /// [`crate::plan::verify::CHECK_FRAMES`]), times counted from the maneuver's start as
    /// `series`' are, for the report.
    #[serde(skip)]
    pub frames: Vec<crate::sim::Shape>,
}

/// The vessel's track as it is flown: knots appended tick by tick from the orders, and the
/// drum as ordered, when the plan commands the winch.
#[derive(Debug)]
struct FlownPath(Mutex<Vec<Knot>>, Option<Mutex<OrderedDrum>>);

impl TowMotion for FlownPath {
    fn state(&self, t: f64) -> VesselState {
        knot_state(&self.0.lock().unwrap_or_else(|p| p.into_inner()), t)
    }

    fn reel(&self, t: f64) -> Option<crate::disc::Reel> {
        self.1.as_ref().map(|d| d.lock().unwrap_or_else(|p| p.into_inner()).at(t))
    }
}

impl FlownPath {
    fn last(&self) -> Knot {
        *self.0.lock().unwrap_or_else(|p| p.into_inner()).last().expect("a first knot")
    }

    fn push(&self, k: Knot) {
        self.0.lock().unwrap_or_else(|p| p.into_inner()).push(k);
    }

    /// The winch's order `rate`, reached at `t`.
    fn order_winch(&self, t: f64, rate: f64) {
        if let Some(d) = &self.1 {
            d.lock().unwrap_or_else(|p| p.into_inner()).order(t, rate);
        }
    }
}

/// The truth's side of the loop: the sensors read it, the controller orders, the actuators fly.
struct Bridge<'a> {
    controller: Controller,
    sensors: Sensors,
    path: &'a FlownPath,
    model: &'a CableModel,
    depth_arcs: Vec<f64>,
    s_range: [f64; 2],
    run_in: f64,
    dt: f64,
    speed_factor: f64,
    series: Vec<Sample>,
    /// The world's drag scale, to measure the estimate's error.
    drag_scale: f64,
    largest: [f64; 2],
    finished: bool,
    stop: &'a (dyn Fn(f64) -> bool + Sync),
    last_t: f64,
}

fn interpolate(s: &[f64], v: impl Fn(usize) -> f64, x: f64) -> f64 {
    let k = (s.partition_point(|a| *a <= x).max(1) - 1).min(s.len() - 2);
    let w = ((x - s[k]) / (s[k + 1] - s[k])).clamp(0.0, 1.0);
    v(k) + w * (v(k + 1) - v(k))
}

impl Bridge<'_> {
    fn truth(&self, t: f64, rec: &StepRecord, positions: &[Vector3<f64>], s: &[f64]) -> Truth {
        let v = self.path.state(t + self.run_in);
        let c = self.model.current.at(0.0, 0.0).0;
        Truth {
            t,
            position: [v.x, v.y],
            velocity: [v.vx, v.vy],
            heading_deg: v.heading_deg,
            surface_current: [c.x, c.y],
            sensor_depths: self.depth_arcs.iter().map(|&a| interpolate(s, |j| -positions[j].z, a)).collect(),
            tow_tension_n: rec.tow_tension,
        }
    }

    fn command(&mut self, t: f64, readings: &[Measurement]) -> Command {
        let cmd = self.controller.tick(t, readings);
        let a = self.path.last();
        let tau = t + self.run_in;
        if tau + 1e-9 >= a.t {
            // The actuators: the turn rate as ordered, the speed made good `1 + e` times it.
            let dt = tau + self.dt - a.t;
            let (r1, v1) = (cmd.turn_rate_deg_s.to_radians(), cmd.speed_m_s * self.speed_factor);
            let (rho0, rho1) = (a.r * dt, r1 * dt);
            let (dx, dy) = step_displacement(a.psi, a.v, rho0, rho1, v1 - a.v, dt, 1.0);
            let psi = step_heading(a.psi, rho0, rho1, 1.0);
            self.path.push(Knot { t: a.t + dt, x: a.x + dx, y: a.y + dy, psi, v: v1, r: r1 });
            // The drum does as it is ordered.
            self.path.order_winch(a.t + dt, cmd.winch_m_s.unwrap_or(0.0));
        }
        cmd
    }
}

impl Observer for Bridge<'_> {
    fn on_step(&mut self, rec: &StepRecord, state: &StateView<'_>) {
        let t = rec.t - self.run_in;
        let s = &state.disc.grid().s;
        let truth = self.truth(t, rec, state.positions, s);
        let readings = self.sensors.read(&truth);
        let cmd = self.command(t, &readings);
        let (mut deep, mut shallow) = (f64::NEG_INFINITY, f64::INFINITY);
        for (j, p) in state.positions.iter().enumerate() {
            if s[j] >= self.s_range[0] - 1e-9 && s[j] <= self.s_range[1] + 1e-9 {
                deep = deep.max(-p.z);
                shallow = shallow.min(-p.z);
            }
        }
        let v = self.path.state(rec.t);
        let est = self.controller.estimator().map(|e| *e.estimate());
        if let (Some(e), true) = (est, t >= 0.0) {
            let c = self.model.current.at(0.0, 0.0).0;
            let dc = (e.current_m_s[0] - c.x).hypot(e.current_m_s[1] - c.y);
            self.largest[0] = self.largest[0].max(dc);
            self.largest[1] = self.largest[1].max((e.drag_scale - self.drag_scale).abs());
        }
        self.series.push(Sample {
            t,
            phase: self.controller.phase(t),
            x: v.x,
            y: v.y,
            heading_deg: v.heading_deg,
            speed_m_s: v.speed,
            turn_rate_deg_s: v.turn_rate_deg_s,
            est_x: est.map_or(f64::NAN, |e| e.x),
            est_y: est.map_or(f64::NAN, |e| e.y),
            est_heading_deg: est.map_or(f64::NAN, |e| crate::angle::heading_deg(e.heading_rad.to_degrees())),
            est_speed_m_s: est.map_or(f64::NAN, |e| e.speed_m_s),
            est_drag_scale: est.map_or(f64::NAN, |e| e.drag_scale),
            est_current_m_s: est.map_or([f64::NAN; 2], |e| e.current_m_s),
            ordered: cmd,
            deepest_m: deep,
            shallowest_m: shallow,
            tow_tension_n: rec.tow_tension,
            tail_depth_m: rec.tail_depth,
            scope_m: rec.scope,
        });
        self.finished = self.controller.finished(t);
        self.last_t = t;
    }

    fn should_stop(&self) -> bool {
        self.finished || (self.stop)(self.last_t)
    }
}

/// The truth's steady tow at `state` on `segments`: its depths at `arcs` and its tow tension.
fn steady_truth(model: &CableModel, segments: usize, state: VesselState, arcs: &[f64]) -> Result<Truth, String> {
    struct Grab(Option<(Vec<f64>, f64)>, Vec<f64>);
    impl Observer for Grab {
        fn on_step(&mut self, rec: &StepRecord, s: &StateView<'_>) {
            let g = &s.disc.grid().s;
            let d = self.1.iter().map(|&a| interpolate(g, |j| -s.positions[j].z, a)).collect();
            self.0 = Some((d, rec.tow_tension));
        }
    }
    let mut grab = Grab(None, arcs.to_vec());
    let settings = SimSettings { duration: 0.0, output_interval: 1.0, ..Default::default() };
    let run = sim::simulate(model, &LegPath::new(state, &[]), &settings, segments, &mut [&mut grab]);
    if let Some(f) = run.failure {
        return Err(format!("the world's steady tow at the start: {}", f.reason));
    }
    let (depths, tension) = grab.0.ok_or("the world's steady tow gave no state")?;
    let c = model.current.at(0.0, 0.0).0;
    Ok(Truth {
        t: 0.0,
        position: [state.x, state.y],
        velocity: [state.vx, state.vy],
        heading_deg: state.heading_deg,
        surface_current: [c.x, c.y],
        sensor_depths: depths,
        tow_tension_n: tension,
    })
}

/// When the array settled for good: on its new line (the band watch's distances, at sim
/// times `run_in` ahead of the maneuver's) and its tail at its final depth, from the
/// maneuver's start on; `None` if it was still moving at the end.
fn settled_from(series: &[Sample], off_line: &[(f64, f64)], run_in: f64, goal: &crate::plan::Goal) -> Option<f64> {
    let last = series.last()?;
    let depth_tol = goal.steady_depth_m.unwrap_or(2.0);
    let unsettled_depth = series.iter().rposition(|s| (s.tail_depth_m - last.tail_depth_m).abs() > depth_tol);
    let unsettled_line = goal.array_on_line_m.and_then(|tol| off_line.iter().rposition(|(_, d)| *d > tol));
    let after = |i: Option<usize>, times: &dyn Fn(usize) -> Option<f64>| match i {
        None => Some(0.0),
        Some(i) => times(i + 1),
    };
    let a = after(unsettled_depth, &|i| series.get(i).map(|s| s.t))?;
    let b = after(unsettled_line, &|i| off_line.get(i).map(|x| x.0 - run_in))?;
    // Settled only once the last sample is not the first settled one: a run cut short has
    // not shown it stays.
    let t = a.max(b).max(0.0);
    (t < last.t).then_some(t)
}

/// Whether some line speed holds `model`'s straight steady tow inside the bands at the
/// maneuver's first heading and at its goal's: the first end where none does, its band
/// missed by most and by how much (of the speed that missed least).
pub fn straight_speeds_hold(setup: &PlanSetup, model: &CableModel, range: [f64; 2]) -> (Option<StraightMiss>, f64) {
    let p = &setup.problem;
    let speeds: Vec<f64> = if range[1] > range[0] {
        (0..13).map(|i| range[0] + (range[1] - range[0]) * i as f64 / 12.0).collect()
    } else {
        vec![range[0]]
    };
    for (end, heading) in [(StraightEnd::Start, p.start.heading_deg), (StraightEnd::End, p.goal.heading_deg)] {
        let mut least: Option<(CheckKind, f64)> = None;
        let mut held = false;
        for &v in &speeds {
            let h = heading.to_radians();
            let state = VesselState { vx: v * h.sin(), vy: v * h.cos(), heading_deg: heading, speed: v, ..p.start };
            match crate::plan::verify::straight_checks(p, model, setup.check_segments, state) {
                Err(_) => continue,
                Ok(checks) => {
                    let worst = checks.iter().filter(|c| !c.passed).max_by(|a, b| (-a.margin).total_cmp(&-b.margin));
                    match worst {
                        None => {
                            held = true;
                            break;
                        }
                        Some(w) if least.is_none_or(|l| -w.margin < l.1) => least = Some((w.name, -w.margin)),
                        Some(_) => {}
                    }
                }
            }
        }
        if !held {
            return match least {
                Some((kind, miss)) => (Some(StraightMiss::Band(end, kind)), miss),
                None => (Some(StraightMiss::NoSteadyTow(end)), f64::INFINITY),
            };
        }
    }
    (None, 0.0)
}

/// Flies `plan` closed loop in `world`: the check's model and grid with the world applied,
/// the controller of the problem's `control` (`setup.control`) re-planning to `planned_bands`
/// (the bands the plan was planned to: plan.json's), from the run-in on the first line to the
/// hold on the new one. The bands judged are the problem's. `stop` is told the time (s of the maneuver) after every
/// tick and asked whether to stop (Ctrl-C): the run then ends there, interrupted, and keeps
/// what it flew.
pub fn fly(
    setup: &PlanSetup,
    plan: &Plan,
    planned_bands: &crate::plan::Bands,
    world: &FlyWorld,
    stop: &(dyn Fn(f64) -> bool + Sync),
) -> Result<FlyOutcome, String> {
    let control = setup.control.as_ref().ok_or("the problem has no `control` object: nothing to fly closed loop")?;
    if !setup.check_model.current.is_steady() {
        return Err("the closed loop flies a steady current only: this scene's current changes in time (water.tide or water.current_table)".into());
    }
    let problem = &setup.problem;
    let sample = &world.sample;
    let model = sample.world(&setup.check_model);
    let (run_in, dt) = (control.run_in_s, control.time_step_s);
    let start = problem.start;
    let h0 = start.heading_deg.to_radians();
    let depth_arcs = control.sensors.depth.as_ref().map_or(Vec::new(), |d| d.positions_m.clone());
    let grid = crate::disc::Grid::new(&problem.model, problem.segments);
    let s_range = [grid.s[problem.bands.depth_nodes[0]], grid.s[problem.bands.depth_nodes[1]]];
    let replanned = crate::plan::PlanProblem { bands: planned_bands.clone(), ..problem.clone() };
    // The plan's own check, as `towcable plan` ran it: the room it had is the most a re-plan asks.
    let own_check = setup.check_in(plan, &setup.check_model);
    let mut controller = Controller::new(&replanned, plan, control)
        .with_reference(setup.check_model.clone(), setup.check_segments, problem.bands.clone())
        .with_plan_check(&own_check);
    let mut sensors = Sensors::new(control, sample.heading_error_deg, world.seed, world.run, -run_in - FIRST_LOOK_S);
    // The first look: the world's steady tow at the plan's start speed, where the vessel is.
    let speed_factor = 1.0 + sample.speed_error;
    let place = |v: f64| {
        let back = run_in * v;
        let (x, y) = (
            start.x - back * h0.sin() + sample.cross_track_m * h0.cos(),
            start.y - back * h0.cos() - sample.cross_track_m * h0.sin(),
        );
        VesselState { x, y, vx: v * h0.sin(), vy: v * h0.cos(), speed: v, turn_rate_deg_s: 0.0, ..start }
    };
    let look = place(start.speed * speed_factor);
    let probe = steady_truth(&model, setup.check_segments, look, &depth_arcs)?;
    let mut first = Vec::new();
    let ticks = (FIRST_LOOK_S / dt).round() as usize;
    for k in 0..=ticks {
        let t = -run_in - (ticks - k) as f64 * dt;
        let back = -run_in - t;
        let position = [look.x - look.vx * back, look.y - look.vy * back];
        first.extend(sensors.read(&Truth { t, position, ..probe.clone() }));
    }
    let cmd = controller.tick(-run_in, &first);
    // The run starts steady at the speed the controller chose from that look.
    let v0 = cmd.speed_m_s * speed_factor;
    let s0 = place(v0);
    // The drum at rest at the start's scope (the model's tow cable).
    let drum = problem.winch.as_ref().map(|_| Mutex::new(OrderedDrum::new(0.0, model.sections[0].length)));
    let path = FlownPath(Mutex::new(vec![Knot { t: 0.0, x: s0.x, y: s0.y, psi: h0, v: v0, r: 0.0 }]), drum);
    let (straight_failed, straight_miss) = straight_speeds_hold(setup, &model, control.line_speed_m_s);
    let mut bridge = Bridge {
        controller,
        sensors,
        path: &path,
        model: &model,
        depth_arcs,
        s_range,
        run_in,
        dt,
        speed_factor,
        series: Vec::new(),
        drag_scale: sample.drag_scale,
        largest: [0.0; 2],
        finished: false,
        stop,
        last_t: -run_in,
    };
    let lines = plan.lines;
    let mut watch = BandWatch::new(problem, &lines);
    let duration = run_in + problem.time_s[1] + control.hold_after_s;
    let settings = SimSettings {
        time_step: dt,
        duration,
        output_interval: duration,
        rho_infinity: setup.check_rho_infinity,
        ..Default::default()
    };
    let mut frames = sim::Frames::new(duration, crate::plan::verify::CHECK_FRAMES);
    let run =
        sim::simulate(&model, &path, &settings, setup.check_segments, &mut [&mut bridge, &mut watch, &mut frames]);
    let simulation = match RunEnd::of(&run) {
        RunEnd::Interrupted if bridge.finished => RunEnd::Completed,
        other => other,
    };
    let mut checks = watch.band_checks(problem);
    checks.iter_mut().for_each(|c| c.passed = c.passed && c.value.is_finite());
    let worst = checks.iter().filter(|c| !c.passed).max_by(|a, b| {
        let w = |k: CheckKind| if matches!(k, CheckKind::TowTension | CheckKind::LeastTension) { 0.1 } else { 1.0 };
        (-a.margin * w(a.name)).total_cmp(&(-b.margin * w(b.name)))
    });
    let completed = simulation.completed();
    let c = &bridge.controller;
    Ok(FlyOutcome {
        world: world.clone(),
        passed: completed && checks.iter().all(|c| c.passed),
        failed: worst.map(|w| w.name),
        miss: worst.map_or(if completed { 0.0 } else { f64::INFINITY }, |w| -w.margin),
        checks,
        deepest_m: watch.deepest,
        shallowest_m: watch.shallowest,
        max_tow_tension_n: watch.max_tow,
        min_tension_n: watch.min_tension,
        planned_time_s: plan.duration(),
        maneuver_time_s: c.plan().duration(),
        settled_s: settled_from(&bridge.series, &watch.off_line, run_in, &problem.goal),
        line_speeds_m_s: c.line_speeds(),
        replans: c.replans().to_vec(),
        largest_current_error_m_s: bridge.largest[0],
        largest_drag_error: bridge.largest[1],
        final_drag_scale: c.estimator().map_or(f64::NAN, |e| e.estimate().drag_scale),
        array_off_line_m: watch.off_line.last().map_or(f64::NAN, |x| x.1),
        simulation,
        filter_failure: c.filter_failure().map(str::to_owned),
        straight_holds: straight_failed.is_none(),
        straight_failed,
        straight_miss,
        series: bridge.series,
        frames: frames.into_shapes().into_iter().map(|sh| crate::sim::Shape { t: sh.t - run_in, ..sh }).collect(),
    })
}
