//! The scene's grid, time stepping and solver settings: every value checked with its path,
//! and bounded so that a run takes a bounded number of steps and writes a bounded output.

use super::checks::{finite, invalid, non_negative, positive};
use super::AdaptiveSpec;
use super::{Overrides, Scene, SceneError, Stepping, MAX_OUTPUT_VALUES, MAX_SHAPES, MAX_STEPS};
use crate::settings::{default_rho_infinity, AdaptiveSettings, SimSettings};

impl Scene {
    /// The grid's segments for a cable of `total` metres in `sections` sections, and the
    /// simulator's settings.
    pub(super) fn run_settings(
        &self,
        total: f64,
        sections: usize,
        bending_on: bool,
        o: &Overrides,
    ) -> Result<(usize, SimSettings), SceneError> {
        let d = &self.discretisation;
        // The field the grid came from names any error about its size.
        let grid = match o.segments {
            Some(n) => (Some(n), None, None),
            None => (d.segments, d.nodes, d.segment_length_m),
        };
        let (segments, grid_field) = match grid {
            (Some(n), None, None) => (n, "discretisation.segments"),
            (None, Some(n), None) => (n.saturating_sub(1), "discretisation.nodes"),
            (None, None, Some(h)) => {
                positive("discretisation.segment_length_m", h)?;
                ((total / h).round().min(1e9) as usize, "discretisation.segment_length_m")
            }
            (None, None, None) => {
                return Err(invalid("discretisation", "give one of `segments`, `nodes` or `segment_length_m`"))
            }
            _ => return Err(invalid("discretisation", "give only one of `segments`, `nodes` or `segment_length_m`")),
        };
        if segments < sections || segments < 2 {
            return Err(invalid(
                grid_field,
                format!("needs at least 2 segments and one per section (this gives {segments} segments)"),
            ));
        }
        if segments > 200_000 {
            return Err(invalid(grid_field, format!("{segments} segments: more than 200000 is not supported")));
        }
        let time_step = o.time_step_s.unwrap_or(d.time_step_s);
        positive("discretisation.time_step_s", time_step)?;
        let (duration, output_interval) = match &o.maneuver {
            Some(m) => (m.duration_s, None),
            None => (d.duration_s, d.output_interval_s),
        };
        non_negative("discretisation.duration_s", duration)?;
        let output_interval = output_interval.unwrap_or_else(|| (duration / 20.0).max(time_step));
        positive("discretisation.output_interval_s", output_interval)?;
        if output_interval < time_step * (1.0 - 1e-9) {
            return Err(invalid(
                "discretisation.output_interval_s",
                format!("shapes are taken at the ends of steps: the interval must be at least time_step_s = {time_step} s (got {output_interval} s)"),
            ));
        }
        let rho_infinity = d.rho_infinity.unwrap_or(default_rho_infinity(bending_on));
        if !(0.0..=1.0).contains(&rho_infinity) {
            return Err(invalid("discretisation.rho_infinity", "high-frequency spectral radius must lie in [0, 1]"));
        }
        let adaptive_spec = match &o.stepping {
            Stepping::AsScene => d.adaptive.as_ref(),
            Stepping::Fixed => None,
            Stepping::Adaptive(a) => Some(a),
        };
        let adaptive = adaptive_settings(adaptive_spec, time_step, output_interval)?;
        // Bounds on what a run may ask for: steps, shapes and values written (with adaptive
        // steps, as many as the least step allows).
        let least_step = adaptive.as_ref().map_or(time_step, |a| a.min_step.min(time_step));
        let steps = (duration / least_step).ceil();
        if steps > MAX_STEPS {
            return Err(invalid(
                if adaptive.is_some() { "discretisation.adaptive.min_step_s" } else { "discretisation.time_step_s" },
                format!("{steps:.3e} steps over duration_s = {duration} s; at most {MAX_STEPS:.0e} (take a longer step or a shorter run)"),
            ));
        }
        let shapes = (duration / output_interval).floor().min(steps) + 2.0;
        if shapes > MAX_SHAPES {
            return Err(invalid(
                "discretisation.output_interval_s",
                format!("{shapes:.3e} shapes over duration_s = {duration} s; at most {MAX_SHAPES:.0e}"),
            ));
        }
        let values = shapes * (segments as f64 + 1.0) * 6.0 + (steps + 1.0) * 15.0;
        if values > MAX_OUTPUT_VALUES {
            return Err(invalid(
                "discretisation",
                format!(
                    "the run would write about {values:.2e} numbers (at most {MAX_OUTPUT_VALUES:.0e}): fewer shapes (output_interval_s), segments or steps"
                ),
            ));
        }
        let sv = &self.solver;
        positive("solver.newton_tolerance", sv.newton_tolerance)?;
        if sv.max_newton_iterations == 0 {
            return Err(invalid("solver.max_newton_iterations", "must be at least 1"));
        }
        finite("solver.slack_tension_n", sv.slack_tension_n)?;
        let settings = SimSettings {
            time_step,
            duration,
            output_interval,
            rho_infinity,
            newton_tolerance: sv.newton_tolerance,
            max_newton_iterations: sv.max_newton_iterations,
            max_step_cuts: sv.max_step_cuts,
            slack_tension: sv.slack_tension_n,
            keep_history: true,
            adaptive,
        };
        Ok((segments, settings))
    }
}

/// Adaptive steps as `spec` asks for them (none without one), their defaults from the first
/// step and the output interval.
fn adaptive_settings(
    spec: Option<&AdaptiveSpec>,
    time_step: f64,
    output_interval: f64,
) -> Result<Option<AdaptiveSettings>, SceneError> {
    Ok(match spec {
        None => None,
        Some(a) => {
            positive("discretisation.adaptive.position_tol_m", a.position_tol_m)?;
            if let Some(t) = a.tension_tol_n {
                positive("discretisation.adaptive.tension_tol_n", t)?;
            }
            let min_step = a.min_step_s.unwrap_or(time_step / 8.0);
            positive("discretisation.adaptive.min_step_s", min_step)?;
            let max_step = a.max_step_s.unwrap_or(output_interval);
            positive("discretisation.adaptive.max_step_s", max_step)?;
            if max_step < min_step {
                return Err(invalid(
                    "discretisation.adaptive.max_step_s",
                    format!("must be at least min_step_s = {min_step} s (got {max_step} s)"),
                ));
            }
            Some(AdaptiveSettings {
                position_tol: a.position_tol_m,
                tension_tol: a.tension_tol_n.unwrap_or(f64::INFINITY),
                min_step,
                max_step,
            })
        }
    })
}
