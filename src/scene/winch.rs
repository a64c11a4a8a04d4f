//! The tow point's winch in a scene file (`tow_point.winch`): the drum's limits and the
//! scope's schedule, legs or a series; the scope a planned track's knots carry; and the winch a
//! problem's planner commands. Every value is checked with its path.

use serde::{Deserialize, Serialize};

use super::checks::{at_most, finite, invalid, positive};
use super::{HoldSpec, KnotSpec, Scene, SceneError};
use crate::winch::{WinchLeg, WinchPath};

/// The fastest winch rate a scene may ask for, m/s (deck winches run at about 1-2 m/s).
const MAX_RATE_M_S: f64 = 20.0;

/// A winch at the tow point: the drum's limits and the scope's schedule from t = 0.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WinchSpec {
    /// The least and greatest length of the first section (the tow cable) the drum can have
    /// out, m. The first section's `length_m` is the scope at t = 0.
    pub scope_m: [f64; 2],
    /// The scope's legs in order from t = 0, e.g. `{"hold": {"duration_s": 60}}`,
    /// `{"pay": {"to_m": 1100, "rate_m_s": 1.0, "accel_m_s2": 0.1}}`; held after the last.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub legs: Vec<WinchLegSpec>,
    /// Or: the scope at times, joined by a monotone cubic, at rest at the first and the last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Vec<ScopeSampleSpec>>,
}

/// One leg of the winch's schedule.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum WinchLegSpec {
    /// The drum stopped.
    Hold(HoldSpec),
    /// Pay out to a longer scope, or haul in to a shorter one, from rest to rest.
    Pay(PaySpec),
}

/// Pay out or haul in.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PaySpec {
    /// The scope at the leg's end, m.
    pub to_m: f64,
    /// The drum's rate once reached, m/s (a magnitude; a short leg may not reach it).
    pub rate_m_s: f64,
    /// The rate's acceleration and deceleration, m/s^2 (a magnitude).
    pub accel_m_s2: f64,
}

/// One sample of the scope's series.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScopeSampleSpec {
    /// Time, s.
    pub t_s: f64,
    /// The first section's length out, m.
    pub scope_m: f64,
}

impl Scene {
    /// The winch's scope in time, if the scene has a winch (`tow_point.winch`) or its knots
    /// carry a scope, validated.
    pub fn winch_path(&self) -> Result<Option<WinchPath>, SceneError> {
        let tp = &self.tow_point;
        let first = self.cable.sections.first().map(|s| s.length_m).unwrap_or(0.0);
        let knots = tp.knots.as_deref().map(knot_scope).transpose()?.flatten();
        let Some(w) = &tp.winch else {
            return match knots {
                Some(_) => Err(invalid(
                    "tow_point.winch",
                    "knots that carry `scope_m` need the drum's limits (`winch.scope_m`)",
                )),
                None => Ok(None),
            };
        };
        let [lo, hi] = w.scope_m;
        positive("tow_point.winch.scope_m[0]", lo)?;
        positive("tow_point.winch.scope_m[1]", hi)?;
        if lo > hi {
            return Err(invalid("tow_point.winch.scope_m", format!("needs [least, greatest]; got [{lo}, {hi}]")));
        }
        if first < lo || first > hi {
            return Err(invalid(
                "tow_point.winch.scope_m",
                format!(
                    "the first section's length ({first} m) is the scope at t = 0 and must lie within [{lo}, {hi}]"
                ),
            ));
        }
        let within = |path: String, v: f64| {
            finite(&path, v)?;
            if v < lo || v > hi {
                return Err(invalid(path, format!("{v} m is outside the drum's limits [{lo}, {hi}] m")));
            }
            Ok(())
        };
        let path = match (&knots, w.series.as_deref(), w.legs.is_empty()) {
            (Some(_), Some(_), _) | (Some(_), _, false) => {
                return Err(invalid(
                    "tow_point.winch",
                    "the knots carry the scope: give the drum's limits alone (no `legs` or `series`)",
                ))
            }
            (None, Some(_), false) => {
                return Err(invalid("tow_point.winch", "give either `legs` or `series`, not both"))
            }
            (Some(k), None, true) => {
                for (i, &(_, s, rate)) in k.iter().enumerate() {
                    within(format!("tow_point.knots[{i}].scope_m"), s)?;
                    finite(&format!("tow_point.knots[{i}].winch_m_s"), rate)?;
                }
                WinchPath::from_knots(k.clone())
            }
            (None, Some(series), true) => {
                if series.len() < 2 {
                    return Err(invalid("tow_point.winch.series", "needs at least two samples"));
                }
                let mut last = f64::NEG_INFINITY;
                for (i, s) in series.iter().enumerate() {
                    if !s.t_s.is_finite() || s.t_s <= last {
                        return Err(invalid(
                            format!("tow_point.winch.series[{i}].t_s"),
                            "times must be finite and increase strictly",
                        ));
                    }
                    last = s.t_s;
                    within(format!("tow_point.winch.series[{i}].scope_m"), s.scope_m)?;
                }
                if series[0].t_s != 0.0 {
                    return Err(invalid("tow_point.winch.series[0].t_s", "the series starts at t = 0"));
                }
                if (series[0].scope_m - first).abs() > 1e-9 * first {
                    return Err(invalid(
                        "tow_point.winch.series[0].scope_m",
                        format!("the scope at t = 0 is the first section's length ({first} m)"),
                    ));
                }
                WinchPath::from_series(&series.iter().map(|s| (s.t_s, s.scope_m)).collect::<Vec<_>>())
            }
            (None, None, _) => {
                let mut legs = Vec::with_capacity(w.legs.len());
                for (k, leg) in w.legs.iter().enumerate() {
                    legs.push(match leg {
                        WinchLegSpec::Hold(h) => {
                            positive(&format!("tow_point.winch.legs[{k}].hold.duration_s"), h.duration_s)?;
                            WinchLeg::Hold { duration: h.duration_s }
                        }
                        WinchLegSpec::Pay(p) => {
                            let at = |f: &str| format!("tow_point.winch.legs[{k}].pay.{f}");
                            within(at("to_m"), p.to_m)?;
                            positive(&at("rate_m_s"), p.rate_m_s)?;
                            at_most(&at("rate_m_s"), p.rate_m_s, MAX_RATE_M_S)?;
                            positive(&at("accel_m_s2"), p.accel_m_s2)?;
                            WinchLeg::Pay { to: p.to_m, rate: p.rate_m_s, accel: p.accel_m_s2 }
                        }
                    });
                }
                WinchPath::from_legs(first, &legs)
            }
        };
        // A run starts from a steady tow: the drum at rest at the first section's length.
        let start = path.at(0.0);
        if (start.scope - first).abs() > 1e-6 * first || start.rate.abs() > 1e-9 {
            return Err(invalid(
                "tow_point.knots[0].scope_m",
                format!(
                    "a run starts from a steady tow: at t = 0 the scope must be the first section's length ({first} m) with the drum at rest (got {:.3} m at {:.3} m/s)",
                    start.scope, start.rate
                ),
            ));
        }
        Ok(Some(path))
    }
}

/// A knot's time, scope and winch rate.
type ScopeKnot = (f64, f64, f64);

/// The knots' `(t, scope, rate)`, if they carry a scope (on every knot or on none).
fn knot_scope(knots: &[KnotSpec]) -> Result<Option<Vec<ScopeKnot>>, SceneError> {
    let carried = knots.iter().filter(|k| k.scope_m.is_some() || k.winch_m_s.is_some()).count();
    if carried == 0 {
        return Ok(None);
    }
    let mut out = Vec::with_capacity(knots.len());
    for (i, k) in knots.iter().enumerate() {
        match (k.scope_m, k.winch_m_s) {
            (Some(s), Some(r)) => out.push((k.t_s, s, r)),
            _ => {
                return Err(invalid(
                    format!("tow_point.knots[{i}]"),
                    "give `scope_m` and `winch_m_s` on every knot or on none",
                ))
            }
        }
    }
    Ok(Some(out))
}

impl super::ProblemSpec {
    /// The winch the planner commands: the scene's drum limits (`tow_point.winch` with no
    /// schedule of its own) and the problem's `limits.winch_m_s` and `limits.winch_accel_m_s2`.
    pub(super) fn winch(&self, scene: &Scene) -> Result<Option<crate::plan::PlanWinch>, SceneError> {
        let (rate, accel) = (self.limits.winch_m_s, self.limits.winch_accel_m_s2);
        let Some(w) = &scene.tow_point.winch else {
            if rate.is_some() || accel.is_some() || self.goal.scope_m.is_some() {
                let field = if rate.is_some() {
                    "limits.winch_m_s"
                } else if accel.is_some() {
                    "limits.winch_accel_m_s2"
                } else {
                    "goal.scope_m"
                };
                return Err(invalid(field, "needs a winch in the scene: `tow_point.winch` with the drum's `scope_m`"));
            }
            return Ok(None);
        };
        if !w.legs.is_empty() || w.series.is_some() {
            // The planner commands the scope: a schedule of the scene's own would be flown by
            // nobody. Refused, not dropped.
            return Err(invalid(
                "scene.tow_point.winch",
                "the planner commands the winch: give the drum's limits alone (`{\"scope_m\": [least, greatest]}`), no `legs` or `series`",
            ));
        }
        let positive = |path: &str, v: Option<f64>| match v {
            Some(v) if v > 0.0 && v.is_finite() => Ok(v),
            Some(_) => Err(invalid(path, "must be greater than zero")),
            None => Err(invalid(path, "the scene has a winch: give its largest rate (and its acceleration)")),
        };
        let rate = positive("limits.winch_m_s", rate)?;
        let accel = positive("limits.winch_accel_m_s2", accel)?;
        let [lo, hi] = w.scope_m;
        let first = scene.cable.sections.first().map_or(0.0, |s| s.length_m);
        if !(lo > 0.0 && lo <= first && first <= hi && hi.is_finite()) {
            return Err(invalid(
                "scene.tow_point.winch.scope_m",
                format!("needs 0 < least <= the first section's length ({first} m) <= greatest; got [{lo}, {hi}]"),
            ));
        }
        if let Some(goal) = self.goal.scope_m {
            if !(goal >= lo && goal <= hi) {
                return Err(invalid("goal.scope_m", format!("{goal} m is outside the drum's limits [{lo}, {hi}] m")));
            }
        } else if self.goal.steady_depth_m.is_some() {
            return Err(invalid(
                "goal.steady_depth_m",
                "with the winch the end's scope is free: give `goal.scope_m` to settle the array at its steady depth on it, or set `steady_depth_m` to null",
            ));
        }
        Ok(Some(crate::plan::PlanWinch {
            scope_m: [lo, hi],
            rate_m_s: rate,
            accel_m_s2: accel,
            goal_scope_m: self.goal.scope_m,
        }))
    }
}
