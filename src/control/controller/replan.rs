//! The controller's re-plans: the rest of the maneuver planned from the estimate, checked on
//! the check's grid from the filter's state there, tightened where the check misses, and
//! taken or refused.

use std::time::Instant;

use super::{Controller, ReplanRecord, ReplanStatus};
use crate::disc::Grid;
use crate::motion::TowMotion;
use crate::plan::{goal_lines, Measured, Plan, PlanProblem, Remainder};

/// Extra rounds a re-plan may take when its check on the check's grid misses a band.
const CHECK_ROUNDS: usize = 2;

/// A missed side is tightened this far past the miss, m (ten newtons per metre of tension).
const CHECK_MARGIN_M: f64 = 0.5;

/// A re-plan that ran out of budget is taken if its violation is below this share of the
/// rest of the last plan's (flown from the same state in the same world).
const PART_WAY_GAIN: f64 = 0.9;

/// The room a re-plan's check asks for inside each band, m (ten newtons per metre of
/// tension): the check's box steps along the planned track are not the truth's.
pub(super) const CHECK_ROOM_M: f64 = 2.5;

impl Controller {
    /// By how much `plan` (the remainder's) misses each band on the check's grid, flown from
    /// the filter's state there: `[deep m, shallow m, tow tension N, least tension N]`.
    fn check_misses(&self, remainder: &Remainder, plan: &Plan) -> Option<[f64; 4]> {
        let est = self.estimator.as_ref()?;
        let (_, _, bands) = self.reference.as_ref()?;
        let grid = Grid::new(&self.problem.model, self.problem.segments);
        let [first, last] = self.problem.bands.depth_nodes;
        let (a, b) = (grid.s[first], grid.s[last]);
        let arcs: Vec<f64> = (0..=16).map(|i| a + (b - a) * i as f64 / 16.0).collect();
        let w = est.check_flight(
            self.plan.motion().as_ref(),
            plan.motion().as_ref(),
            remainder.start_s(),
            plan.duration(),
            &arcs,
        )?;
        // The check asks for room: its grid is the truth's, its steps and its track are not.
        let room = CHECK_ROOM_M;
        Some([
            w[0] - (bands.depth_m.deep - room),
            (bands.depth_m.shallow + room) - w[1],
            w[2] - (bands.max_tow_tension_n - 10.0 * room),
            (bands.min_tension_n + 10.0 * room) - w[3],
        ])
    }

    /// Whether the rest of the last plan, flown from the remainder's start in the estimated
    /// world, holds every band on the planning grid and, with the check's room, on the check's.
    fn rest_holds(&self, remainder: &Remainder) -> bool {
        let Ok(rest) = remainder.warm_plan() else { return false };
        band_margins(&rest, &self.problem.bands).2
            && self.check_misses(remainder, &rest).is_some_and(|m| m.iter().all(|x| *x <= 0.0))
    }

    /// The rest of the last plan, if it still meets every constraint in the estimated world:
    /// then there is nothing to mend. It is flown from the estimated cable along the plan's own
    /// track (the vessel's track loop, not a re-plan, corrects the vessel's own errors) and
    /// judged on the lines it was planned to (the array's line is the same; the vessel's moves
    /// with each estimate of the feather, and the array's end on its line is asked either way),
    /// its bands eased into the room the plan's own check had, never past the problem's bands.
    fn rest_that_holds(&self, problem: &PlanProblem, measured: Measured) -> Option<Plan> {
        let (_, _, own) = self.reference.as_ref()?;
        let on_track = Measured { vessel: self.path.state(measured.elapsed_s), ..measured };
        let mut rest = Remainder::new(problem, &self.plan, on_track).ok()?;
        let (b, room) = (&mut rest.problem.bands, self.plan_room);
        b.depth_m.deep = (b.depth_m.deep + room[0]).min(own.depth_m.deep.max(b.depth_m.deep));
        b.depth_m.shallow = (b.depth_m.shallow - room[1]).max(own.depth_m.shallow.min(b.depth_m.shallow));
        b.max_tow_tension_n = (b.max_tow_tension_n + room[2]).min(own.max_tow_tension_n.max(b.max_tow_tension_n));
        b.min_tension_n = (b.min_tension_n - room[3]).max(own.min_tension_n.min(b.min_tension_n));
        rest.warm_plan().ok().filter(|plan| plan.feasible(&problem.scp))
    }

    /// Takes round `round`'s plan, whose check missed by `miss`, because round `round + 1`
    /// could not be (`why`).
    fn take_earlier_round(
        &mut self,
        record: &mut ReplanRecord,
        (plan, bands, miss): (Plan, crate::plan::Bands, f64),
        round: usize,
        why: &str,
    ) {
        record.status = ReplanStatus::Taken;
        record.reason =
            format!("taken from round {round}, its check missing a band by {miss:.2} (round {} {why})", round + 1);
        self.take(plan, bands);
    }

    /// Re-plans the rest of the maneuver from the estimate at `t`.
    pub(super) fn replan(&mut self, t: f64) {
        let Some(est) = &self.estimator else { return };
        let e = *est.estimate();
        let mut problem = PlanProblem { model: est.model().clone(), scenarios: Vec::new(), ..self.problem.clone() };
        problem.goal.speed_m_s = self.line_speeds[1];
        let budget = self.control.replan_max_iterations;
        problem.scp.max_iterations = budget;
        problem.scp.total_iterations = Some(budget);
        let margin = Margin::of(&problem.bands, self.control.band_margin_m);
        margin.apply(&mut problem.bands);
        let mut record = ReplanRecord {
            t_s: t,
            takes_over_s: None,
            status: ReplanStatus::Failed,
            reason: String::new(),
            plan_status: None,
            iterations: 0,
            qp_solves: 0,
            wall_time_s: 0.0,
            planned_end_s: None,
            predicted_depth_margins_m: None,
            predicted_tension_margin_n: None,
            goal_speed_m_s: problem.goal.speed_m_s,
            rounds: 0,
            checked_misses: None,
            drag_scale: e.drag_scale,
            current_error_m_s: e.current_error_m_s,
        };
        let measured = est.measured(self.drum.as_ref());
        let mut remainder = match Remainder::new(&problem, &self.plan, measured.clone()) {
            Ok(r) => r,
            Err(why) => {
                // Too close to the end (or past it): the rest of the plan is flown as it is.
                self.replanning = false;
                record.status = ReplanStatus::Refused;
                record.reason = format!("{why}");
                self.replans.push(record);
                return;
            }
        };
        record.takes_over_s = Some(remainder.start_s());
        let clock = Instant::now();
        if let Some(rest) = self.rest_that_holds(&problem, measured) {
            record.status = ReplanStatus::Kept;
            record.reason = format!("the rest of the last plan holds (violation {:.1e}): flying it", rest.violation);
            record.predicted(&rest, &self.problem.bands);
            record.wall_time_s = clock.elapsed().as_secs_f64();
            self.replans.push(record);
            return;
        }
        // The array's line stays where it was sent; the vessel's moves with the feather the
        // estimated current gives it there (its steady tows solved only for a re-plan planned).
        if let (Ok(lines), Some(restart)) = (goal_lines(&problem), remainder.problem.restart.as_mut()) {
            let l = &mut restart.lines;
            l.feather_m[1] = lines.feather_m[1];
            l.vessel_offset_m = l.array_offset_m - lines.feather_m[1];
        }
        // The last round's plan whose check missed, and the bands it was planned to: taken
        // if a tighter round cannot be (it is the estimated world's, the last plan is not).
        let mut fallback: Option<(Plan, crate::plan::Bands, f64)> = None;
        for round in 0..=CHECK_ROUNDS {
            if round > 0 {
                // A tighter round starts from a plan near the answer: at most half the budget,
                // and never past what is left of it.
                let left = budget.saturating_sub(record.iterations).min((budget / 2).max(1));
                if left == 0 {
                    if let Some((plan, _, miss)) = fallback.take() {
                        // The tightening stays for the next re-plan, which has the budget to plan it.
                        let tightened = margin.undone(&remainder.problem.bands);
                        let why = "had no budget left; its tightening kept for the next re-plan";
                        self.take_earlier_round(&mut record, (plan, tightened, miss), round, why);
                    }
                    break;
                }
                remainder.problem.scp.total_iterations = Some(left);
            }
            let planned = remainder.plan(&mut []);
            record.wall_time_s = clock.elapsed().as_secs_f64();
            let plan = match planned {
                Err(why) => {
                    record.reason = format!("{why}: flying the last plan");
                    break;
                }
                Ok(plan) => plan,
            };
            record.rounds = round + 1;
            record.iterations += plan.iterations.len();
            record.qp_solves += plan.iterations.iter().map(|r| r.qp_solves).sum::<usize>();
            let (_, _, bands_held) = band_margins(&plan, &self.problem.bands);
            // An end condition missed while every band holds: the new line's keeping
            // settles the array, and the plan is still the best one for the bands.
            let end_only = plan.infeasible.as_ref().filter(|i| !i.constraint.is_band() && bands_held).cloned();
            if !(plan.feasible(&remainder.problem.scp) || end_only.is_some()) {
                // Out of budget part-way, but nearer every constraint than the rest of the last
                // plan: a real-time iteration's step, taken; the next re-plan carries on from it.
                let part_way = round == 0 && record.iterations >= budget;
                let rest = part_way.then(|| remainder.warm_plan().ok()).flatten().map(|rest| rest.violation);
                if let Some(rest) = rest.filter(|rest| plan.violation < PART_WAY_GAIN * rest) {
                    record.status = ReplanStatus::Taken;
                    record.reason = format!(
                        "taken part-way: violation {:.3} against the rest of the last plan's {rest:.3}",
                        plan.violation
                    );
                    record.plan_status = Some(plan.status);
                    record.predicted(&plan, &self.problem.bands);
                    self.take(plan, margin.undone(&remainder.problem.bands));
                    break;
                }
                let why =
                    plan.infeasible.as_ref().map_or(format!("violation {:.3}", plan.violation), |i| format!("{i}"));
                if let Some(earlier) = fallback.take() {
                    self.take_earlier_round(&mut record, earlier, round, &why);
                } else {
                    record.status = ReplanStatus::Rejected;
                    record.reason = format!("{} ({why}): flying the last plan", plan.status.as_str());
                }
                break;
            }
            record.plan_status = Some(plan.status);
            record.predicted(&plan, &self.problem.bands);
            // Judged on the check's grid, from the filter's own state on it.
            let misses = self.check_misses(&remainder, &plan);
            record.checked_misses = misses;
            let miss = misses.map_or(0.0, |m| m.iter().copied().fold(0.0, f64::max));
            if miss > 0.0 && round < CHECK_ROUNDS {
                // As the planner's rounds do: the missed sides tightened past the miss.
                let m = misses.unwrap_or_default();
                let before = remainder.problem.bands.clone();
                let bands = &mut remainder.problem.bands;
                let past = |x: f64, scale: f64| if x > 0.0 { x + scale * CHECK_MARGIN_M } else { 0.0 };
                bands.depth_m.deep -= past(m[0], 1.0);
                bands.depth_m.shallow += past(m[1], 1.0);
                bands.max_tow_tension_n -= past(m[2], 10.0);
                bands.min_tension_n += past(m[3], 10.0);
                if bands.depth_m.shallow < bands.depth_m.deep {
                    fallback = Some((plan, margin.undone(&before), miss));
                    continue;
                }
                remainder.problem.bands = before;
            }
            // A plan that only ends later, still missing its end, buys nothing while the rest of
            // the last plan holds every band: the vessel keeps that plan and its end.
            if let Some(i) = end_only.as_ref().filter(|_| plan.duration() > self.plan.duration()) {
                if self.rest_holds(&remainder) {
                    record.status = ReplanStatus::Rejected;
                    record.reason = format!(
                        "ends {:.1} s later and still misses its end ({i}), while the rest of the last plan holds \
                         every band: flying the last plan",
                        plan.duration() - self.plan.duration()
                    );
                    break;
                }
            }
            record.status = ReplanStatus::Taken;
            record.reason = match (end_only, miss > 0.0) {
                (_, true) => format!("taken, its check still missing a band by {miss:.2}"),
                (Some(i), false) => format!("taken: every band held, {i}"),
                (None, false) => format!("taken ({})", plan.status.as_str()),
            };
            self.take(plan, margin.undone(&remainder.problem.bands));
            break;
        }
        self.replans.push(record);
    }
}

impl ReplanRecord {
    /// `plan`'s end and its predicted margins to `bands` on the planning grid.
    fn predicted(&mut self, plan: &Plan, bands: &crate::plan::Bands) {
        let (margins, tow, _) = band_margins(plan, bands);
        self.planned_end_s = Some(plan.duration());
        self.predicted_depth_margins_m = Some(margins);
        self.predicted_tension_margin_n = Some(bands.max_tow_tension_n - tow);
    }
}

/// `control.band_margin_m` as a re-plan applies it: the depth band narrowed on both sides (if
/// it is wide enough), the tensions ten newtons per metre inside their limits.
#[derive(Clone, Copy, Debug)]
struct Margin {
    depth_m: f64,
    tension_n: f64,
}

impl Margin {
    fn of(bands: &crate::plan::Bands, margin_m: f64) -> Self {
        let wide = bands.depth_m.deep - bands.depth_m.shallow > 2.0 * margin_m;
        Self { depth_m: if wide { margin_m } else { 0.0 }, tension_n: 10.0 * margin_m }
    }

    fn apply(&self, b: &mut crate::plan::Bands) {
        self.shift(b, 1.0);
    }

    /// `b` without the margin: the bands a taken re-plan keeps for the next, which applies
    /// the margin again (kept with it, the margins piled up re-plan after re-plan).
    fn undone(&self, b: &crate::plan::Bands) -> crate::plan::Bands {
        let mut b = b.clone();
        self.shift(&mut b, -1.0);
        b
    }

    fn shift(&self, b: &mut crate::plan::Bands, sign: f64) {
        b.depth_m.deep -= sign * self.depth_m;
        b.depth_m.shallow += sign * self.depth_m;
        b.max_tow_tension_n -= sign * self.tension_n;
        b.min_tension_n += sign * self.tension_n;
    }
}

/// A plan's depth margins to the deep and the shallow edge (m), its greatest tow tension (N),
/// and whether it holds every band of `b` on its grid.
fn band_margins(plan: &Plan, b: &crate::plan::Bands) -> ([f64; 2], f64, bool) {
    let deep = plan.depth_range.iter().map(|d| d.deepest).fold(f64::NEG_INFINITY, f64::max);
    let shallow = plan.depth_range.iter().map(|d| d.shallowest).fold(f64::INFINITY, f64::min);
    let tow = plan.tow_tension.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let least = plan.min_tension.iter().copied().fold(f64::INFINITY, f64::min);
    let margins = [b.depth_m.deep - deep, shallow - b.depth_m.shallow];
    let held = margins[0] >= 0.0
        && margins[1] >= 0.0
        && tow <= b.max_tow_tension_n
        && least.partial_cmp(&b.min_tension_n) != Some(std::cmp::Ordering::Less);
    (margins, tow, held)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Bands, DepthBand};

    fn bands(deep: f64, shallow: f64) -> Bands {
        Bands {
            depth_m: DepthBand { deep, shallow },
            depth_nodes: [3, 9],
            max_tow_tension_n: 15000.0,
            min_tension_n: 100.0,
        }
    }

    #[test]
    fn a_margin_is_applied_to_each_re_plan_and_not_kept() {
        let b = bands(292.0, 232.0);
        let m = Margin::of(&b, 1.5);
        let mut planned = b.clone();
        m.apply(&mut planned);
        assert_eq!((planned.depth_m.deep, planned.depth_m.shallow), (290.5, 233.5));
        assert_eq!((planned.max_tow_tension_n, planned.min_tension_n), (14985.0, 115.0));
        // A check's round tightened the deep side by 2 m more: the kept bands keep that alone.
        planned.depth_m.deep -= 2.0;
        let kept = m.undone(&planned);
        assert_eq!((kept.depth_m.deep, kept.depth_m.shallow), (290.0, 232.0));
        assert_eq!((kept.max_tow_tension_n, kept.min_tension_n), (15000.0, 100.0));
        // A band narrower than twice the margin keeps its depths.
        let narrow = bands(235.0, 232.0);
        let mut n = narrow.clone();
        Margin::of(&narrow, 1.5).apply(&mut n);
        assert_eq!((n.depth_m.deep, n.depth_m.shallow), (235.0, 232.0));
    }
}
