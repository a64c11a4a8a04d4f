//! Current profile: horizontal velocity as a piecewise-linear function of depth.

use nalgebra::Vector3;

/// Current velocity by depth, piecewise linear between the given depths and constant beyond.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CurrentProfile {
    /// `(depth_m, [east, north] m/s)`, sorted by depth (depth positive down).
    points: Vec<(f64, [f64; 2])>,
}

impl CurrentProfile {
    /// A profile from sorted `(depth, velocity)` points. Callers validate the order.
    pub fn new(points: Vec<(f64, [f64; 2])>) -> Self {
        Self { points }
    }

    /// This profile with `[east, north]` m/s more at every depth (still water: that alone).
    pub fn plus(&self, v: [f64; 2]) -> Self {
        let mut points = if self.points.is_empty() { vec![(0.0, [0.0, 0.0])] } else { self.points.clone() };
        for (_, p) in &mut points {
            *p = [p[0] + v[0], p[1] + v[1]];
        }
        Self { points }
    }

    /// The profile's `(depth, [east, north])` points.
    pub fn points(&self) -> &[(f64, [f64; 2])] {
        &self.points
    }

    /// True when there is no current anywhere.
    pub fn is_still(&self) -> bool {
        self.points.iter().all(|(_, v)| v[0] == 0.0 && v[1] == 0.0)
    }

    /// True when the velocity varies with depth (then depth must be part of the state).
    pub fn is_sheared(&self) -> bool {
        self.points.windows(2).any(|w| w[0].1 != w[1].1)
    }

    /// Velocity at height `z` (z up, so depth is `-z`) and its derivative with respect to `z`.
    pub fn at_height(&self, z: f64) -> (Vector3<f64>, Vector3<f64>) {
        let depth = -z;
        let pts = &self.points;
        if pts.is_empty() {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let v3 = |v: [f64; 2]| Vector3::new(v[0], v[1], 0.0);
        if depth <= pts[0].0 {
            return (v3(pts[0].1), Vector3::zeros());
        }
        let last = pts[pts.len() - 1];
        if depth >= last.0 {
            return (v3(last.1), Vector3::zeros());
        }
        let k = pts.partition_point(|p| p.0 <= depth).max(1) - 1;
        let (d0, v0) = pts[k];
        let (d1, v1) = pts[k + 1];
        let f = (depth - d0) / (d1 - d0);
        let vel = v3(v0) * (1.0 - f) + v3(v1) * f;
        // d/dz = -d/d(depth)
        let slope = -(v3(v1) - v3(v0)) / (d1 - d0);
        (vel, slope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_differentiates() {
        let c = CurrentProfile::new(vec![(0.0, [0.0, 0.0]), (200.0, [1.5, 0.0])]);
        let (v, dv) = c.at_height(-100.0);
        assert!((v.x - 0.75).abs() < 1e-12);
        assert!((dv.x + 1.5 / 200.0).abs() < 1e-15);
        let (v, dv) = c.at_height(-500.0);
        assert_eq!((v.x, dv.x), (1.5, 0.0));
        assert!(c.is_sheared() && !c.is_still());
    }
}
