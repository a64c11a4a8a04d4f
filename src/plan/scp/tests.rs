//! The planner against differences of its own rollouts: sensitivities and hard rows.
use super::*;
use crate::plan::condense;
use crate::plan::constraints::depths_on;
use crate::plan::decision::{column_scale, SIGMA};
use crate::plan::rollout::Guess;

/// The condensed linearisation (states, depths and the final offset as linear maps of the
/// time and the controls) matches central differences of rollouts, column by column.
#[test]
fn sensitivities_match_finite_differences_of_rollouts() {
    check_sensitivities(&crate::reference::small_line_turn(8, 12));
}

/// The same for the complete model, with every effect and a clamped tow point (whose held
/// tangent follows the heading).
#[test]
fn complete_model_sensitivities_match_finite_differences_of_rollouts() {
    use crate::model::{Effect, TowEnd};
    let all = [Effect::AddedMass, Effect::Extension, Effect::Bending, Effect::Torsion, Effect::RotaryInertia];
    let mut p = crate::reference::small_line_turn_with(8, 12, Some(&all));
    check_sensitivities(&p);
    p.model.tow_end = TowEnd::Clamped { pitch_deg: 20.0 };
    check_sensitivities(&p);
}

/// With the winch as a third control, about a reference that pays out and hauls in (the
/// scope stretches the first section's cells, and the depths move with it), on both
/// models.
#[test]
fn winch_sensitivities_match_finite_differences_of_rollouts() {
    use crate::model::Effect;
    for effects in [None, Some(&[Effect::AddedMass, Effect::Extension, Effect::Bending][..])] {
        let mut p = crate::reference::small_line_turn_with(8, 12, effects);
        let first = p.start_scope_m();
        p.winch = Some(crate::plan::PlanWinch {
            scope_m: [0.5 * first, 1.5 * first],
            rate_m_s: 2.0,
            accel_m_s2: 0.1,
            goal_scope_m: None,
        });
        p.goal.steady_depth_m = None;
        check_sensitivities_about(&p, |planner| {
            let k = planner.k();
            let winch: Vec<f64> = (0..=k).map(|j| 0.8 * (std::f64::consts::PI * j as f64 / k as f64).sin()).collect();
            let mut schedule = crate::plan::Schedule {
                turn_rate_deg_s: vec![0.0; k + 1],
                speed_m_s: vec![3.0; k + 1],
                winch_m_s: winch,
                time_s: 600.0,
            };
            schedule.turn_rate_deg_s[3] = 0.3;
            planner.follow(&schedule).unwrap();
        });
    }
}

/// And each robust-planning scenario's (here a current across the track and less drag).
#[test]
fn scenario_sensitivities_match_finite_differences_of_rollouts() {
    let mut p = crate::reference::small_line_turn(8, 12);
    let mut model = p.model.clone();
    model.current = crate::model::CurrentProfile::new(vec![(0.0, [0.2, -0.1])]).into();
    for s in &mut model.sections {
        s.weight *= 0.9;
    }
    p.scenarios = vec![crate::plan::Scenario { name: "current".into(), model }];
    check_sensitivities(&p);
}

/// A re-plan's problem part-way through the turn of a small line turn, from the plan's own
/// state a knot before the one turning fastest (the remainder takes over there).
fn mid_turn_remainder() -> PlanProblem {
    let p = crate::reference::small_line_turn(8, 12);
    let plan = Planner::new(&p).unwrap().solve(&mut []);
    let last = plan.t.len() - 1 - crate::plan::replan::MIN_REMAINDER_STEPS;
    let k = (1..=last).max_by(|a, b| plan.turn_rate[*a].abs().total_cmp(&plan.turn_rate[*b].abs())).unwrap();
    let t = plan.t[k - 1];
    let vessel = crate::motion::TowMotion::state(&crate::motion::KnotPath::new(plan.knots()), t);
    let now = crate::plan::Measured { elapsed_s: t, vessel, cable: plan.states[k - 1].clone(), winch: None };
    let remainder = crate::plan::Remainder::new(&p, &plan, now).unwrap().problem;
    assert!(remainder.start.turn_rate_deg_s.abs() > 0.05, "{}", remainder.start.turn_rate_deg_s);
    remainder
}

/// The same from a re-plan's start: a turning vessel (the start's `rho_0 = r_0 sigma / K`
/// moves with the time), a cable that is not the steady tow, the lines in the maneuver's
/// frame.
#[test]
fn restart_sensitivities_match_finite_differences_of_rollouts() {
    check_sensitivities(&mid_turn_remainder());
}

/// The hard rows (speed and turn rate at every knot, acceleration and turn acceleration
/// over every step, horizon, heading goal, straight end) are the linearisation of what
/// they bound, column by column, from a turning start.
#[test]
fn hard_rows_match_central_differences_from_a_turning_start() {
    check_hard_rows(&mid_turn_remainder(), |_| {});
}

/// And the winch's (its rate, its rate's change, the drum's limits on the scope, at rest
/// at the end, on the goal's scope), about a reference that pays out and hauls in.
#[test]
fn winch_hard_rows_match_central_differences() {
    let mut p = crate::reference::small_line_turn(8, 12);
    let first = p.start_scope_m();
    p.winch = Some(crate::plan::PlanWinch {
        scope_m: [0.5 * first, 1.5 * first],
        rate_m_s: 2.0,
        accel_m_s2: 0.1,
        goal_scope_m: Some(1.1 * first),
    });
    check_hard_rows(&p, |planner| {
        let k = planner.k();
        let winch: Vec<f64> = (0..=k).map(|j| 0.8 * (std::f64::consts::PI * j as f64 / k as f64).sin()).collect();
        // Turning a little: a straight reference is half a turn from the goal's heading,
        // where the nearest turn flips.
        let mut turn_rate_deg_s = vec![0.0; k + 1];
        turn_rate_deg_s[3] = 0.3;
        let schedule =
            crate::plan::Schedule { turn_rate_deg_s, speed_m_s: vec![3.0; k + 1], winch_m_s: winch, time_s: 600.0 };
        planner.follow(&schedule).unwrap();
    });
}

fn check_hard_rows(p: &PlanProblem, about: impl FnOnce(&mut Planner<'_>)) {
    let mut planner = Planner::new(p).unwrap();
    about(&mut planner);
    let r = planner.reference.clone();
    let k = planner.k();
    let layout = p.layout();
    let control = |k: usize, i: usize| layout.control(k, i);
    let (eq, ineq) = planner.rows.hard_rows(&r, None);
    let mut columns = vec![SIGMA, control(0, 0), control(0, 1), control(1, 0), control(k / 2, 1), control(k - 1, 0)];
    if p.winch.is_some() {
        columns.extend([control(0, 2), control(k / 2, 2), control(k - 1, 2)]);
    }
    for col in columns {
        let eps = if col == SIGMA { 1e-3 } else { 1e-6 };
        let mut rows = Vec::new();
        for sgn in [1.0, -1.0] {
            let (mut c, mut sigma) = (r.controls.clone(), r.sigma);
            if col == SIGMA {
                sigma += sgn * eps;
            } else {
                let (step, i) = layout.of_column(col);
                c[step][i] += sgn * eps;
            }
            let guess = Guess { y: &r.y, worlds: &r.worlds };
            let moved = planner.worlds.rollout(&c, sigma, Some(&guess)).unwrap();
            rows.push(planner.rows.hard_rows(&moved, None));
        }
        for (at, plus, minus, what) in
            [(&eq, &rows[0].0, &rows[1].0, "equality"), (&ineq, &rows[0].1, &rows[1].1, "inequality")]
        {
            let mut a = vec![0.0; at.b.len()];
            for t in 0..at.v.len() {
                if at.j[t] == col {
                    a[at.i[t]] += at.v[t];
                }
            }
            for row in 0..at.b.len() {
                // A d = b(r) - b(r + d): the rows' right-hand sides are limit - value.
                let fd = (minus.b[row] - plus.b[row]) / (2.0 * eps);
                assert!(
                    (fd - a[row]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{what} row {row}, column {col}: fd {fd:e} row {:e}",
                    a[row]
                );
            }
        }
    }
}

fn check_sensitivities(p: &PlanProblem) {
    check_sensitivities_about(p, |_| {});
}

/// [`check_sensitivities`] about the reference `about` makes.
fn check_sensitivities_about(p: &PlanProblem, about: impl FnOnce(&mut Planner<'_>)) {
    let mut planner = Planner::new(p).unwrap();
    about(&mut planner);
    // Differences of rollouts converged to round-off (full Newton): a reused Jacobian
    // stops within the tolerance, which a difference over 1e-6 would magnify.
    planner.worlds.nominal.stepper.reuse_jacobian = false;
    planner.worlds.scenarios.iter_mut().for_each(|w| w.stepper.reuse_jacobian = false);
    let r = planner.reference.clone();
    let nz = p.bands.depth_nodes[1];
    let frame = p.line_frame();
    let layout = p.layout();
    let control = |k: usize, i: usize| layout.control(k, i);
    let sens = condense::sensitivities(layout, &p.model, &planner.worlds.nominal.disc, &r, &r.y, nz, &frame).unwrap();
    let k = planner.k();
    let cross = |rr: &Reference| frame.cross(rr.s[k][0], rr.s[k][1]);
    let mut worst = 0.0f64;
    let mut columns = vec![SIGMA, control(0, 0), control(0, 1), control(5, 0), control(7, 1), control(k - 1, 0)];
    if p.winch.is_some() {
        columns.extend([control(0, 2), control(4, 2), control(k - 1, 2)]);
    }
    for col in columns {
        let eps = if col == SIGMA { 1e-3 } else { 1e-6 };
        let mut runs = Vec::new();
        for sgn in [1.0, -1.0] {
            let mut c = r.controls.clone();
            let mut sigma = r.sigma;
            if col == SIGMA {
                sigma += sgn * eps;
            } else {
                let (step, i) = layout.of_column(col);
                c[step][i] += sgn * eps;
            }
            let guess = Guess { y: &r.y, worlds: &r.worlds };
            runs.push(planner.worlds.rollout(&c, sigma, Some(&guess)).unwrap());
        }
        let n = sens.ncol;
        for kk in [k / 2, k] {
            for i in 0..planner.worlds.nominal.disc.n() {
                let fd = (runs[0].y[kk][i] - runs[1].y[kk][i]) / (2.0 * eps);
                let an = sens.y[kk][i * n + col];
                let scale = planner.worlds.nominal.stepper.scale[i] / column_scale(col);
                let err = (fd - an).abs() / scale.max(fd.abs());
                assert!(err < 1e-5, "dy[{kk}][{i}]/d col {col}: fd {fd:e} analytic {an:e}");
                worst = worst.max(err);
            }
            let scope = |rr: &Reference| p.winch.as_ref().map(|_| rr.s[kk][crate::plan::track::SCOPE]);
            let depths = |rr: &Reference| depths_on(&planner.worlds.nominal.disc, &p.model, &rr.y[kk], scope(rr));
            let (d0, d1) = (depths(&runs[0]), depths(&runs[1]));
            for j in 1..=nz {
                let fd = (d0[j] - d1[j]) / (2.0 * eps);
                let an = sens.z[kk][(j - 1) * n + col];
                assert!((fd - an).abs() < 1e-5 * (1.0 + fd.abs()), "depth {j} at {kk}: fd {fd:e} analytic {an:e}");
            }
            // Each scenario's states, from its own sensitivities.
            for (w, world) in planner.worlds.scenarios.iter().enumerate() {
                let ws =
                    condense::sensitivities(layout, world.model, &world.disc, &r, &r.worlds[w], nz, &frame).unwrap();
                for i in 0..world.disc.n() {
                    let fd = (runs[0].worlds[w][kk][i] - runs[1].worlds[w][kk][i]) / (2.0 * eps);
                    let an = ws.y[kk][i * n + col];
                    let scale = world.stepper.scale[i] / column_scale(col);
                    let err = (fd - an).abs() / scale.max(fd.abs());
                    assert!(err < 1e-5, "scenario {w}: dy[{kk}][{i}]/d col {col}: fd {fd:e} analytic {an:e}");
                    worst = worst.max(err);
                }
            }
        }
        let fd = (cross(&runs[0]) - cross(&runs[1])) / (2.0 * eps);
        assert!(
            (fd - sens.cross[col]).abs() < 1e-5 * (1.0 + fd.abs()),
            "cross: fd {fd:e} analytic {:e}",
            sens.cross[col]
        );
    }
    eprintln!("largest scaled difference {worst:e}");
}

/// The subproblem with each mirror pair of soft rows through one shared column (both sides
/// of the steady end, of the steady depth and of the array's line) is the subproblem with
/// every row written out: the same step, to Clarabel's tolerance.
#[test]
fn mirror_pairs_through_a_shared_column_give_the_same_step() {
    use crate::plan::subproblem::Subproblem;
    let p = crate::reference::small_line_turn(8, 12);
    let planner = Planner::new(&p).unwrap();
    let r = &planner.reference;
    let lin = Subproblem::about(&p, &planner.worlds, &planner.rows, &planner.cost, r, 1.0).ok().unwrap();
    let pairs = lin.mirror_count();
    assert!(pairs >= 10, "only {pairs} mirror pairs");
    let values: Vec<f64> = lin.soft.iter().map(|c| c.value).collect();
    let lifted = lin.solve(r, &planner.cost, &values, &[]).ok().unwrap();
    let plain = lin.without_mirrors().solve(r, &planner.cost, &values, &[]).ok().unwrap();
    eprintln!(
        "{pairs} pairs; lifted: {} ({} variables); plain: {} ({} variables)",
        lifted.note, lifted.variables, plain.note, plain.variables
    );
    // The same rows, each pair with both rows in through one more column.
    assert_eq!(lifted.note, plain.note);
    assert!(lifted.variables > plain.variables && lifted.variables <= plain.variables + pairs);
    let scale = plain.d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (c, (a, b)) in lifted.d.iter().zip(&plain.d).enumerate() {
        assert!((a - b).abs() <= 1e-6 * scale, "column {c}: {a} against {b}");
    }
    assert!((lifted.predicted - plain.predicted).abs() <= 1e-6 * plain.predicted.abs().max(1.0));
}
