//! The plan read off the planner's reference: the vessel's knots and controls in degrees, the
//! predicted bands in every world, the worst miss of an infeasible plan.

use super::Planner;
use crate::disc::AnyDisc;
use crate::model::CableModel;
use crate::plan::constraints::{depths_on, Soft};
use crate::plan::track::{SCOPE, WINCH};
use crate::plan::{DepthRange, Infeasibility, IterRecord, Plan, PlanStatus, ScenarioPrediction, Smoothness};

impl Planner<'_> {
    /// One world's predicted depth range of the constrained nodes, tow tension and least
    /// tension at every step.
    #[allow(clippy::type_complexity)]
    fn predicted_bands(
        &self,
        d: &AnyDisc,
        model: &CableModel,
        y: &[Vec<f64>],
    ) -> (Vec<DepthRange>, Vec<f64>, Vec<f64>) {
        let b = &self.problem.bands;
        let (mut range, mut tow, mut least) = (Vec::new(), Vec::new(), Vec::new());
        let r = &self.reference;
        for (kk, yk) in y.iter().enumerate() {
            let scope = self.problem.winch.as_ref().map(|_| r.s[kk][SCOPE]);
            let depths = depths_on(d, model, yk, scope);
            let (mut lo, mut hi, mut tmin) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
            for j in b.depth_nodes[0]..=b.depth_nodes[1] {
                lo = lo.min(depths[j]);
                hi = hi.max(depths[j]);
                tmin = tmin.min(d.tension(yk, j));
            }
            range.push(DepthRange { deepest: hi, shallowest: lo });
            tow.push(d.tension(yk, 0));
            least.push(tmin);
        }
        (range, tow, least)
    }

    /// The constraint the reference misses by most (in penalty units), in its own units.
    fn worst_miss(&self) -> Option<Infeasibility> {
        let soft = self.rows.soft(&self.worlds, &self.reference);
        let worst = soft.iter().filter(|s| s.violation() > 0.0).max_by(|a, b| a.violation().total_cmp(&b.violation()));
        worst.map(|w| Infeasibility { constraint: w.kind, by: w.violation() * w.unit })
    }

    pub(super) fn finish(self, status: PlanStatus, iterations: Vec<IterRecord>) -> Plan {
        let violation = self.violation(&self.reference);
        let k = self.k();
        let r = &self.reference;
        let dt = r.sigma / k as f64;
        let p = self.problem;
        let turn_rate: Vec<f64> = r.s.iter().map(|s| s[4].to_degrees()).collect();
        let mut plan = Plan {
            status,
            t: Vec::new(),
            vessel: Vec::new(),
            scope: Vec::new(),
            controls: (0..k)
                .map(|kk| {
                    let rho0 = if kk > 0 { r.controls[kk - 1][0] } else { r.start_rho() };
                    [
                        (r.controls[kk][0] - rho0).to_degrees() / (dt * dt),
                        r.controls[kk][1] / dt,
                        r.controls[kk][2] / dt,
                    ]
                })
                .collect(),
            infeasible: if matches!(status, PlanStatus::Infeasible | PlanStatus::IterationLimit) {
                self.worst_miss()
            } else {
                None
            },
            smoothness: Smoothness::of(&turn_rate, &r.s.iter().map(|s| s[3]).collect::<Vec<_>>(), dt),
            least_time_s: self.least_time,
            slack: self.slack,
            turn_rate,
            depth_range: Vec::new(),
            tow_tension: Vec::new(),
            min_tension: Vec::new(),
            scenarios: Vec::new(),
            lines: self.rows.lines,
            iterations,
            violation,
            states: r.y.clone(),
        };
        // A re-plan's times are the maneuver's.
        let elapsed = p.restart.as_ref().map_or(0.0, |r| r.elapsed_s);
        plan.least_time_s = plan.least_time_s.map(|l| l + elapsed);
        if let Some(slack) = &mut plan.slack {
            slack.time_s += elapsed;
        }
        for kk in 0..=k {
            let s = r.s[kk];
            plan.t.push(elapsed + kk as f64 * dt);
            plan.vessel.push([s[0], s[1], crate::angle::heading_deg(s[2].to_degrees()), s[3]]);
            if p.winch.is_some() {
                plan.scope.push([s[SCOPE], s[WINCH]]);
            }
        }
        (plan.depth_range, plan.tow_tension, plan.min_tension) =
            self.predicted_bands(&self.worlds.nominal.disc, &p.model, &r.y);
        plan.scenarios = self.scenario_predictions();
        plan
    }

    /// Each scenario's predicted bands at the reference, and their violation.
    pub(super) fn scenario_predictions(&self) -> Vec<ScenarioPrediction> {
        let r = &self.reference;
        let mut soft = Vec::new();
        self.worlds
            .scenarios
            .iter()
            .enumerate()
            .map(|(w, world)| {
                let (depth_range, tow_tension, min_tension) =
                    self.predicted_bands(&world.disc, world.model, &r.worlds[w]);
                soft.clear();
                for kk in 1..=self.k() {
                    let scope = self.problem.winch.as_ref().map(|_| r.s[kk][SCOPE]);
                    self.rows.bands(&world.disc, world.model, &r.worlds[w][kk], Some(w), (kk, scope), &mut soft);
                }
                ScenarioPrediction {
                    name: self.problem.scenarios[w].name.clone(),
                    depth_range,
                    tow_tension,
                    min_tension,
                    band_violation: soft.iter().map(Soft::violation).sum(),
                }
            })
            .collect()
    }
}
