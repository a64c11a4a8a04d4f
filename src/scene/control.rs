//! The `control` object of a problem file (documented in docs/problems.md): what the vessel
//! measures and how the controller re-plans, validated into the core's [`Control`].

use serde::{Deserialize, Serialize};

use super::checks::invalid;
use super::SceneError;
use crate::control::{Control, DepthSensors, Dropout, Gnss, Noise, SensorKind, SensorSet};

/// A re-plan's iterations by default: under a second on one core in the line turn's first
/// re-plans (docs/problems.md), real time with room on a minute's interval.
pub const DEFAULT_REPLAN_ITERATIONS: usize = 4;

/// The closed-loop controller: `towcable fly` and `towcable ensemble --closed-loop`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    /// Re-plan the rest of the maneuver every this many seconds of it.
    pub replan_interval_s: f64,
    /// The most SCP iterations one re-plan may take (default 4): its time budget, counted so
    /// that a run is the same on any machine. A re-plan out of budget is taken if it is nearer
    /// the constraints than the rest of the last plan, and the next carries on from it;
    /// otherwise the vessel flies the last plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replan_max_iterations: Option<usize>,
    /// A re-plan keeps the array this much inside its depth band, m, and the tensions ten
    /// newtons per metre inside theirs, beyond the bands the plan was planned to (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band_margin_m: Option<f64>,
    /// Seconds on the first line before the maneuver starts (default 120).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_in_s: Option<f64>,
    /// Seconds on the new line after the plan ends (default 120).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold_after_s: Option<f64>,
    /// The simulated truth's time step and the controller's tick, s (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_s: Option<f64>,
    /// What the vessel measures.
    pub sensors: SensorsSpec,
    /// Sensors that fall silent for a while.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dropouts: Vec<DropoutSpec>,
}

/// The sensors; GNSS, the log and the compass are needed, depth and tension are optional.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorsSpec {
    /// Position and velocity over ground.
    pub gnss: GnssSpec,
    /// The dual-axis log: velocity through the water along and across the heading.
    pub log: LogSpec,
    /// The gyro compass.
    pub heading: HeadingSpec,
    /// Depth sensors along the constrained section (the array).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<DepthSpec>,
    /// The load cell at the winch: the tow tension.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension: Option<TensionSpec>,
}

/// GNSS.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GnssSpec {
    /// Position noise per axis (one standard deviation), m.
    pub position_std_m: f64,
    /// Velocity noise per axis, m/s.
    pub velocity_std_m_s: f64,
    /// Readings per second (default 1).
    #[serde(default = "one_hz")]
    pub rate_hz: f64,
}

/// The log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LogSpec {
    /// Noise per axis, m/s.
    pub std_m_s: f64,
    /// Readings per second (default 1).
    #[serde(default = "one_hz")]
    pub rate_hz: f64,
}

/// The compass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HeadingSpec {
    /// Noise, degrees.
    pub std_deg: f64,
    /// Readings per second (default 1).
    #[serde(default = "one_hz")]
    pub rate_hz: f64,
}

/// Depth sensors: every `spacing_m` along the constrained section from its head (both ends
/// included where the spacing reaches them), or at `positions_m` from the section's head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DepthSpec {
    /// Spacing along the section, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing_m: Option<f64>,
    /// Positions from the section's head, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions_m: Option<Vec<f64>>,
    /// Noise, m.
    pub std_m: f64,
    /// Readings per second (default 1).
    #[serde(default = "one_hz")]
    pub rate_hz: f64,
}

/// The load cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TensionSpec {
    /// Noise as a fraction of the reading (0.01: 1 %).
    pub std_fraction: f64,
    /// Readings per second (default 1).
    #[serde(default = "one_hz")]
    pub rate_hz: f64,
}

/// A sensor silent for a while.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DropoutSpec {
    /// `gnss`, `log`, `heading`, `depth` or `tension`.
    pub sensor: String,
    /// From this time of the maneuver, s (negative: in the run-in).
    pub from_s: f64,
    /// For this long, s.
    pub duration_s: f64,
}

fn one_hz() -> f64 {
    1.0
}

/// What the control's validation needs from the rest of the problem.
pub(crate) struct ControlContext {
    /// The constrained section's arc lengths from the tow point, m.
    pub section_m: [f64; 2],
    /// The line speeds, validated (`goal.line_speed_m_s`, or the goal's speed alone).
    pub line_speed_m_s: [f64; 2],
}

fn positive(path: &str, v: f64) -> Result<f64, SceneError> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(path, format!("must be greater than zero and finite (got {v})")))
    }
}

fn non_negative(path: &str, v: f64) -> Result<f64, SceneError> {
    if v >= 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(path, format!("must be zero or more and finite (got {v})")))
    }
}

impl ControlSpec {
    /// The core's [`Control`], every field checked and named by its path under `control`.
    pub(crate) fn validate(&self, cx: &ControlContext) -> Result<Control, SceneError> {
        let time_step_s = positive("control.time_step_s", self.time_step_s.unwrap_or(1.0))?;
        let rate = |path: &str, hz: f64| -> Result<f64, SceneError> {
            let hz = positive(path, hz)?;
            if hz > 1.0 / time_step_s + 1e-12 {
                return Err(invalid(
                    path,
                    format!("{hz} Hz is faster than the controller's tick (control.time_step_s = {time_step_s} s)"),
                ));
            }
            Ok(hz)
        };
        let s = &self.sensors;
        let gnss = Gnss {
            position_std_m: non_negative("control.sensors.gnss.position_std_m", s.gnss.position_std_m)?,
            velocity_std_m_s: non_negative("control.sensors.gnss.velocity_std_m_s", s.gnss.velocity_std_m_s)?,
            rate_hz: rate("control.sensors.gnss.rate_hz", s.gnss.rate_hz)?,
        };
        let log = Noise {
            std: non_negative("control.sensors.log.std_m_s", s.log.std_m_s)?,
            rate_hz: rate("control.sensors.log.rate_hz", s.log.rate_hz)?,
        };
        let heading = Noise {
            std: non_negative("control.sensors.heading.std_deg", s.heading.std_deg)?,
            rate_hz: rate("control.sensors.heading.rate_hz", s.heading.rate_hz)?,
        };
        let depth = match &s.depth {
            None => None,
            Some(d) => Some(self.depth_sensors(d, cx, &rate)?),
        };
        let tension = match &s.tension {
            None => None,
            Some(t) => Some(Noise {
                std: non_negative("control.sensors.tension.std_fraction", t.std_fraction)?,
                rate_hz: rate("control.sensors.tension.rate_hz", t.rate_hz)?,
            }),
        };
        let mut dropouts = Vec::new();
        for (i, d) in self.dropouts.iter().enumerate() {
            let path = |f: &str| format!("control.dropouts[{i}].{f}");
            let sensor = SensorKind::ALL.into_iter().find(|k| k.as_str() == d.sensor).ok_or_else(|| {
                invalid(path("sensor"), format!("`{}` is not a sensor (gnss, log, heading, depth, tension)", d.sensor))
            })?;
            if !d.from_s.is_finite() {
                return Err(invalid(path("from_s"), "must be a finite number"));
            }
            let duration = positive(&path("duration_s"), d.duration_s)?;
            dropouts.push(Dropout { sensor, from_s: d.from_s, until_s: d.from_s + duration });
        }
        let replan_max_iterations = self.replan_max_iterations.unwrap_or(DEFAULT_REPLAN_ITERATIONS);
        if !(1..=super::MAX_SCP_ITERATIONS).contains(&replan_max_iterations) {
            return Err(invalid(
                "control.replan_max_iterations",
                format!("must be 1 to {} (got {replan_max_iterations})", super::MAX_SCP_ITERATIONS),
            ));
        }
        Ok(Control {
            replan_interval_s: positive("control.replan_interval_s", self.replan_interval_s)?,
            replan_max_iterations,
            band_margin_m: non_negative("control.band_margin_m", self.band_margin_m.unwrap_or(0.0))?,
            run_in_s: non_negative("control.run_in_s", self.run_in_s.unwrap_or(120.0))?,
            hold_after_s: non_negative("control.hold_after_s", self.hold_after_s.unwrap_or(120.0))?,
            time_step_s,
            line_speed_m_s: cx.line_speed_m_s,
            sensors: SensorSet { gnss, log, heading, depth, tension },
            dropouts,
        })
    }

    fn depth_sensors(
        &self,
        d: &DepthSpec,
        cx: &ControlContext,
        rate: &dyn Fn(&str, f64) -> Result<f64, SceneError>,
    ) -> Result<DepthSensors, SceneError> {
        let [head, tail] = cx.section_m;
        let length = tail - head;
        let along = match (d.spacing_m, &d.positions_m) {
            (Some(spacing), None) => {
                let spacing = positive("control.sensors.depth.spacing_m", spacing)?;
                let n = (length / spacing + 1e-9).floor() as usize;
                (0..=n).map(|i| i as f64 * spacing).collect::<Vec<_>>()
            }
            (None, Some(p)) => {
                if p.is_empty() {
                    return Err(invalid("control.sensors.depth.positions_m", "needs at least one sensor"));
                }
                for (i, &x) in p.iter().enumerate() {
                    if !(x >= 0.0 && x <= length + 1e-9) {
                        return Err(invalid(
                            format!("control.sensors.depth.positions_m[{i}]"),
                            format!("{x} m is not on the constrained section (0 to {length} m from its head)"),
                        ));
                    }
                }
                p.clone()
            }
            _ => return Err(invalid("control.sensors.depth", "give either `spacing_m` or `positions_m`")),
        };
        Ok(DepthSensors {
            positions_m: along.iter().map(|x| head + x).collect(),
            std_m: non_negative("control.sensors.depth.std_m", d.std_m)?,
            rate_hz: rate("control.sensors.depth.rate_hz", d.rate_hz)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::{ProblemSpec, SceneError};

    /// problems/line-turn-sea.json with `edit` applied, built: the error's path and reason.
    fn refused(edit: impl Fn(&mut serde_json::Value)) -> (String, String) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("line-turn-sea.json")).unwrap()).unwrap();
        edit(&mut v);
        let (spec, scene) = ProblemSpec::from_json(&v.to_string(), &dir).unwrap();
        match spec.build(&scene) {
            Err(SceneError::Invalid { path, reason }) => (path, reason),
            other => panic!("not refused: {:?}", other.map(|s| s.control)),
        }
    }

    /// A field's path and the edit that makes it bad.
    type Case = (&'static str, Box<dyn Fn(&mut serde_json::Value)>);

    #[test]
    fn bad_control_values_are_refused_naming_their_field() {
        let cases: Vec<Case> = vec![
            ("control.replan_interval_s", Box::new(|v| v["control"]["replan_interval_s"] = (-1.0).into())),
            ("control.sensors.gnss.rate_hz", Box::new(|v| v["control"]["sensors"]["gnss"]["rate_hz"] = 5.0.into())),
            ("control.sensors.log.std_m_s", Box::new(|v| v["control"]["sensors"]["log"]["std_m_s"] = (-0.1).into())),
            ("control.dropouts[0].sensor", Box::new(|v| v["control"]["dropouts"][0]["sensor"] = "sonar".into())),
            ("control.dropouts[0].duration_s", Box::new(|v| v["control"]["dropouts"][0]["duration_s"] = 0.0.into())),
            (
                "control.sensors.depth",
                Box::new(|v| v["control"]["sensors"]["depth"]["positions_m"] = serde_json::json!([0.0])),
            ),
            (
                "control.sensors.depth.positions_m[1]",
                Box::new(|v| {
                    let d = &mut v["control"]["sensors"]["depth"];
                    d.as_object_mut().unwrap().remove("spacing_m");
                    d["positions_m"] = serde_json::json!([0.0, 5000.0]);
                }),
            ),
            ("goal.line_speed_m_s", Box::new(|v| v["goal"]["line_speed_m_s"] = serde_json::json!([2.7, 9.0]))),
            ("goal.line_speed_m_s", Box::new(|v| v["goal"]["line_speed_m_s"] = serde_json::json!([3.3, 2.7]))),
            ("control.replan_max_iterations", Box::new(|v| v["control"]["replan_max_iterations"] = 0.into())),
        ];
        for (field, edit) in cases {
            let (path, reason) = refused(edit);
            assert_eq!(path, field, "{reason}");
            assert!(!reason.is_empty());
        }
    }
}
