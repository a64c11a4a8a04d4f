//! The speed a line is held at: of the line speeds the problem allows, the one nearest the
//! plan's whose steady tow keeps the array inside its band in the estimated world.

use crate::disc::Grid;
use crate::model::CableModel;
use crate::plan::{CablePredictor, PlanProblem};

/// A line speed keeps the array at least this far inside its depth band in the steady tow
/// (m; a tenth of a newton's worth per newton of tension band).
const LINE_MARGIN_M: f64 = 3.0;

/// Candidate line speeds across the range.
const LINE_SPEEDS: usize = 13;

/// The line speed for `heading_deg` in `model`: of the speeds in `range`, the one nearest
/// `prefer` whose steady tow keeps the array [`LINE_MARGIN_M`] inside its band and the tow
/// tension under its limit; if none does, the one that keeps the array farthest inside.
pub(crate) fn best_line_speed(
    problem: &PlanProblem,
    model: &CableModel,
    heading_deg: f64,
    prefer: f64,
    range: [f64; 2],
) -> f64 {
    let prefer = prefer.clamp(range[0], range[1]);
    if range[1] - range[0] < 1e-9 {
        return prefer;
    }
    let mut speeds: Vec<f64> =
        (0..LINE_SPEEDS).map(|i| range[0] + (range[1] - range[0]) * i as f64 / (LINE_SPEEDS - 1) as f64).collect();
    speeds.push(prefer);
    speeds.sort_by(|a, b| (a - prefer).abs().total_cmp(&(b - prefer).abs()).then(a.total_cmp(b)));
    let grid = Grid::new(model, problem.segments);
    let [first, last] = problem.bands.depth_nodes;
    let arcs: Vec<f64> = grid.s[first..=last].to_vec();
    let p = PlanProblem { model: model.clone(), restart: None, scenarios: Vec::new(), ..problem.clone() };
    let b = &problem.bands;
    let mut best = (f64::NEG_INFINITY, prefer);
    for v in speeds {
        let Ok(cable) = CablePredictor::steady(&p, heading_deg, v) else { continue };
        let depths = cable.depths(&arcs);
        let deep = depths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let shallow = depths.iter().copied().fold(f64::INFINITY, f64::min);
        let margin = (b.depth_m.deep - deep)
            .min(shallow - b.depth_m.shallow)
            .min(0.1 * (b.max_tow_tension_n - cable.tow_tension()));
        if margin >= LINE_MARGIN_M {
            return v;
        }
        if margin > best.0 {
            best = (margin, v);
        }
    }
    best.1
}
