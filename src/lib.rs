//! # towcable
//!
//! Plans and checks the maneuvers of a vessel towing a long underwater cable and array.
//!
//! ## The equations
//! The reduced (tension-and-drag) model of Ruffa and Toplosky (NUWC TR 10,231, eqs 66-71), in a
//! singularity-free vector form. With `s0` the unstretched arc length from the tow point, `q`
//! the unit tangent, `u` the velocity, `T` the tension and `e = 1 + T/EA` the stretch:
//!
//! ```text
//!   (T q)' - w0 z^ + e D(u - u_c, q) = mu0 du/dt + m_n (I - q q^T) du/dt + m_t q q^T du/dt
//!   u' = d(e q)/dt,      |q| = 1
//! ```
//!
//! `D` is the drag law ([`model::DragLaw`]; Morison by default,
//! `-0.5 rho Cn d |U_n| U_n - 0.5 rho Ct pi d |U_t| U_t`), and `m_n = Ca rho pi d^2/4` the normal
//! added mass. The current `u_c(t, z)` ([`model::Current`]) is a depth profile, or profiles
//! at times linear between them, plus a tidal stream of harmonic constituents; the loads take
//! it at the time level of the scheme's states. In Euler angles
//! `q = (sin phi sin theta, -cos phi sin theta, cos theta)` these are exactly (66)-(71) (tested);
//! the unit vector has no singularity at a vertical tangent, where the angles have one.
//!
//! Boundary conditions: the tow point moves with the vessel (`u(0) = u_vessel`); at the tail
//! either a free end (`T = 0`, tangent continued) or a drogue (`T q = D_drogue - W z^ - m a`).
//!
//! ## The complete field equations
//! With `bending` (and optionally `torsion`, `rotary_inertia`) the body frame is a unit
//! quaternion `p` (`R(p)` maps body to inertial components, `e3` is the tangent), the internal
//! force and moment are carried in body components `F_b = (V1, V2, T)`, `M_b = (M1, M2, Mt)`,
//! and the Darboux vector is `kappa = 2 vec(p* p')`:
//!
//! ```text
//!   (R F_b)' - w0 z^ + e D = M(e3) du/dt                                  (50)-(52)
//!   M_b' + kappa x M_b + e z^ x F_b = I0 (...)                            (53)-(55)
//!   kappa1 = e M1 / EI,  kappa2 = e M2 / EI                               (58)-(59)
//!   Mt = A4 tau + A3 (e - 1),  T = A1 (e - 1) + A2 tau                    (56)-(57)
//!   u' = d(e e3)/dt,  omega = 2 vec(p* dp/dt)                             (60)-(62), (33)
//! ```
//!
//! with `tau = kappa3` (the geometric twist) or the report's `psi'`. In Euler angles these are
//! exactly the seed's (50)-(62) (tested at random states); the quaternion has no singularity.
//!
//! ## The discretisation
//! The box scheme of Ablow and Schechter in space (fluxes differenced across a cell, loads at the
//! cell centre: second order), generalized-alpha in time (second order, A-stable, with the
//! high-frequency damping `rho_infinity` exposed; its rates stand for the derivative at
//! `t_n + (alpha_f - alpha_m) h`, so a changed step starts from rates shifted to its length, which
//! keeps variable steps second order). The complete model is staggered: forces at
//! nodes, moments at cell centres, which removes the centred box's checkerboard mode where the
//! bending boundary layer `sqrt(EI/T)` is thinner than a cell. Each step is solved by Newton with
//! the exact Jacobian (hand-coded for the reduced model, forward-mode dual numbers for the
//! complete one), banded with a pattern fixed when the grid is built ([`disc`]), equilibrated
//! and factored by a banded LU ([`linalg`]); large steps are damped by a line search, a failed
//! step is halved and retried.
//!
//! ## The planner
//! [`plan`] plans the vessel's controls (the turn acceleration and the acceleration over each
//! step, so turn rate and speed are continuous and piecewise linear, and the total time
//! `sigma`) by sequential convex programming, with the reduced or the complete model (the
//! problem's `planning.effects`; it sees the states only through [`disc::AnyDisc`]). Every
//! reference is a rollout through the simulator's box step, so its states `y_k` meet the
//! dynamics exactly; linearised, the states
//! are linear maps of the decision deviations, `dy_k = S_k d`, and each iteration solves with
//! Clarabel the condensed subproblem
//!
//! ```text
//!   min  J(d) + w_pen sum(v) + w_tr |d / scale|^2
//!   s.t. vessel limits, final heading and speed          (hard, linear in d)
//!        g_i(y_k) + grad g_i S_k d <= unit_i v_i, v >= 0  (depth and tension bands, end conditions)
//! ```
//!
//! with a merit-based step (second-order correction, then halving) and a penalised trust
//! region. Every plan is re-simulated on a finer grid (at the fidelity the problem asks for).
//!
//! ## Layers
//! From the bottom: [`ad`] (dual numbers, quaternions), [`linalg`] (the banded LU), [`angle`],
//! [`model`] (the continuous physics, one module per effect), [`motion`] (the tow point's
//! paths), [`disc`] (the residuals and their banded Jacobians on a grid: the reduced path or
//! the complete one, each with only the unknowns its effects need), [`sim`] (the steady tow and
//! time stepping: a [`sim::Stepper`] does one step, the driver owns the loop and its observers),
//! [`plan`] (the SCP as parts that own their state: the worlds and their rollouts, the
//! constraint rows, the cost in its phase, the trust region, the Clarabel subproblem, and the
//! loop with its rounds and check), [`control`] (the closed loop: measurements, the filter over
//! the planner's model, the controller that re-plans, and the loop that flies it against a
//! simulated truth), [`survey`] (every line change of a survey in the tide of its hour, and
//! the route for the bridge), [`ensemble`] and [`study`] (many runs, in parallel). The
//! spec layer [`scene`] holds the files' serde types, their schema and their validation, and
//! turns a file into typed core values once ([`Scene::build`] gives a [`Setup`]; a problem file
//! gives a [`plan::PlanSetup`]); it imports no solver, and [`run`] puts the simulator behind a
//! [`Setup`]. [`output`] writes JSON, CSV and SVG ([`output::plot`]); [`shard`] splits runs for
//! job arrays; the CLI (`src/bin`) only parses flags and prints.
//!
//! ## The public API, by task
//!
//! **Simulate a scene** ([`Scene`] from a file or built in code, [`Scene::build`] checks every
//! value and binds only the effects it asks for, [`Setup::simulate`] runs it from its steady
//! tow; the result keeps what it computed even when it fails):
//!
//! ```
//! use towcable::{Scene, Status};
//! let mut scene = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/u-turn.json"))?;
//! // Any field of the file can be changed in code: here a coarser grid and a short run.
//! scene.discretisation.segments = Some(20);
//! scene.discretisation.duration_s = 60.0;
//! let result = scene.build()?.simulate(&mut []);
//! assert_eq!(result.status, Status::Completed);
//! assert!(result.extremes.tail_depth_m[1] > 100.0, "the array trails deep");
//! # Ok::<(), towcable::SceneError>(())
//! ```
//!
//! **The steady tow** ([`Setup::steady`]), here of the reference tow built in code:
//!
//! ```
//! let steady = towcable::Scene::reference_tow().build()?.steady();
//! let tail = steady.records[0].tail_depth;
//! assert!(tail > 200.0 && tail < 320.0, "the drogue's depth at 3 m/s: {tail} m");
//! # Ok::<(), towcable::SceneError>(())
//! ```
//!
//! **Plan a maneuver** ([`scene::ProblemSpec`] reads a problem file and builds a
//! [`plan::PlanSetup`]; [`plan::plan_with_rounds`] plans, checks on the finer grid and re-plans
//! until the check passes; [`plan::Planner`] is the SCP itself, on a [`plan::PlanProblem`]):
//!
//! ```
//! use towcable::plan::{PlanStatus, Planner};
//! use towcable::reference::small_line_turn;
//! // A small line turn: 400 m of tow cable and 100 m of array onto the reciprocal line.
//! let problem = small_line_turn(8, 12);
//! let plan = Planner::new(&problem)?.solve(&mut []);
//! assert!(matches!(plan.status, PlanStatus::Converged | PlanStatus::Stalled), "{}", plan.status);
//! assert!(plan.duration() <= problem.time_s[1]);
//! # Ok::<(), towcable::plan::PlanError>(())
//! ```
//!
//! **Re-plan part-way through** ([`plan::Remainder`]: the rest of a maneuver from a measured
//! state, taken over at the last plan's next knot, warm from the rest of the plan):
//!
//! ```
//! use towcable::motion::{KnotPath, TowMotion};
//! use towcable::plan::{Measured, Planner, Remainder};
//! let problem = towcable::reference::small_line_turn(8, 12);
//! let plan = Planner::new(&problem)?.solve(&mut []);
//! // Measured at the plan's fourth knot (here: its own prediction there).
//! let t = plan.t[3];
//! let vessel = KnotPath::new(plan.knots()).state(t);
//! let now = Measured { elapsed_s: t, vessel, cable: plan.states[3].clone(), winch: None };
//! let rest = Remainder::new(&problem, &plan, now)?;
//! let replanned = rest.plan(&mut [])?;
//! assert_eq!(replanned.t[0], plan.t[4], "it takes over at the next knot");
//! assert!(replanned.feasible(&problem.scp));
//! # Ok::<(), towcable::plan::PlanError>(())
//! ```
//!
//! **Fly a plan in sampled worlds** ([`ensemble::run_ensemble`], one ChaCha8 stream per run, so
//! a [`shard::Shard`] of the runs draws what the whole would):
//!
//! ```
//! use towcable::shard::Shard;
//! let half = Shard::parse("2/2")?;
//! assert_eq!(half.runs(5), vec![1, 3]);
//! assert!(Shard::parse("0/2").is_err(), "shards count from 1");
//! # Ok::<(), towcable::shard::ShardError>(())
//! ```
//!
//! **Fly it closed loop** ([`control::fly`]: the problem's `control` re-plans from what the
//! vessel measures, in one sampled world; [`control::Controller`] alone takes measurements and
//! gives orders; [`ensemble::run_closed_loop_ensemble`] flies every world so). A run flies
//! about 1700 s of truth in seconds, so this example is compiled, not run (tests/closed_loop.rs
//! runs it):
//!
//! ```no_run
//! use towcable::control::{fly, FlyWorld};
//! use towcable::plan::{plan_with_rounds, Quiet};
//! use towcable::uncertainty::Sample;
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/line-turn-sea.json");
//! let (spec, scene) = towcable::scene::ProblemSpec::from_file(path)?;
//! let setup = spec.build(&scene)?;
//! let outcome = plan_with_rounds(&setup, &mut Quiet).expect("a plan");
//! let world = FlyWorld { sample: Sample { drag_scale: 1.1, ..Sample::nominal() }, seed: 1, run: 0 };
//! let flown = fly(&setup, &outcome.plan, &outcome.planned_bands, &world, &|_| false).expect("a run");
//! println!("held every band: {}, drag found {:.3}", flown.passed, flown.final_drag_scale);
//! # Ok::<(), towcable::SceneError>(())
//! ```
//!
//! **Plan a whole survey** ([`scene::survey::SurveySpec`] reads a survey file into a
//! [`survey::Survey`]; [`survey::plan_survey`] plans every line change in the current of its
//! hour; [`survey::write_survey`] writes the route as RTZ, GPX, GeoJSON and helm.csv). Each turn
//! is a plan of seconds, so this example is compiled, not run (tests/survey.rs runs one):
//!
//! ```no_run
//! use towcable::scene::survey::SurveySpec;
//! let survey = SurveySpec::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/survey-12.json"))?;
//! let planned = towcable::survey::plan_survey(&survey, &survey.given_order(), &mut (), &|| false).expect("the lines' steady tows");
//! println!("{:.2} h, every turn verified: {}", planned.total_s() / 3600.0, planned.verified());
//! # Ok::<(), towcable::SceneError>(())
//! ```
//!
//! **Study what accuracy costs** ([`study::accuracy::run_accuracy`]) and when the reduced model
//! is good enough ([`study::reduced::run_reduced`], [`study::sweep::run_sweep`]), over effect
//! sets named as on the command line:
//!
//! ```
//! use towcable::{model::Effect, study::EffectSet};
//! let set = EffectSet::parse("bending+torsion")?;
//! assert_eq!(set.effects, vec![Effect::Bending, Effect::Torsion]);
//! assert!(EffectSet::parse("bending+twist").is_err());
//! # Ok::<(), towcable::SceneError>(())
//! ```
//!
//! **Headings** are degrees clockwise from north, wrapped one way ([`angle`]):
//!
//! ```
//! use towcable::angle::{signed_deg, turn_deg};
//! assert_eq!(turn_deg(350.0, 10.0), 20.0);
//! assert_eq!(signed_deg(190.0), -170.0);
//! ```
//!
//! The lower layers are public for those who verify or extend the numerics: [`disc`] (the
//! residuals and their banded Jacobians, which the tests check against finite differences),
//! [`linalg`] (the banded LU) and [`ad`] (dual numbers and quaternions).

#![deny(missing_docs)]
// Index loops over several arrays at once read like the equations they discretise.
#![allow(clippy::needless_range_loop)]

pub mod ad;
pub mod angle;
pub mod control;
pub mod disc;
pub mod ensemble;
pub mod linalg;
pub mod model;
pub mod motion;
pub mod output;
pub mod plan;
pub mod reference;
pub mod run;
pub mod scene;
pub mod settings;
pub mod shard;
pub mod sim;
pub mod study;
pub mod survey;
pub mod track_smoothing;
pub mod uncertainty;
pub mod winch;

pub use scene::{Scene, SceneError, Setup};
pub use sim::{simulate, SimResult, SimSettings, Status};
