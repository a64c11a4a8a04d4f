//! Angles: headings in degrees clockwise from north, wrapped one way everywhere.

use std::f64::consts::TAU;

/// A heading (or direction) in degrees, wrapped into `[0, 360)`.
pub fn heading_deg(deg: f64) -> f64 {
    deg.rem_euclid(360.0)
}

/// The turn from heading `from` to heading `to`, degrees, clockwise (to starboard), in `[0, 360)`.
pub fn turn_deg(from: f64, to: f64) -> f64 {
    (to - from).rem_euclid(360.0)
}

/// An angle difference in degrees, wrapped into `[-180, 180)`: the shorter way round.
pub fn signed_deg(deg: f64) -> f64 {
    (deg + 540.0).rem_euclid(360.0) - 180.0
}

/// The angle `target` (rad) plus the whole turns that bring it nearest to `near`.
pub fn nearest_turn(target: f64, near: f64) -> f64 {
    target + ((near - target) / TAU).round() * TAU
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_as_documented() {
        assert_eq!(heading_deg(-90.0), 270.0);
        assert_eq!(heading_deg(360.0), 0.0);
        assert_eq!(turn_deg(350.0, 10.0), 20.0);
        assert_eq!(turn_deg(10.0, 350.0), 340.0);
        assert_eq!(signed_deg(190.0), -170.0);
        assert_eq!(signed_deg(-190.0), 170.0);
        assert_eq!(signed_deg(180.0), -180.0);
        let g = nearest_turn(std::f64::consts::PI, 3.0 * TAU);
        assert!(
            (g - (std::f64::consts::PI + 3.0 * TAU)).abs() < 1e-12
                || (g - (std::f64::consts::PI + 2.0 * TAU)).abs() < 1e-12
        );
        assert!((nearest_turn(0.1, TAU + 0.2) - (TAU + 0.1)).abs() < 1e-12);
    }
}
