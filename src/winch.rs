//! The winch: the tow cable's length out (its scope) in time, the tow point's third motion.
//!
//! Material enters and leaves at the tow point. The first section's unstretched length out is
//! the scope `L(t)`; the sections behind it keep their lengths and their material. The grid is
//! fixed when it is built, so the first section's cells keep their share of it and stretch
//! with `L(t)` (a moving map, see [`crate::disc`]'s `ReelMap`): a node of it moves through the
//! material, and the rates the equations need are the material ones,
//! `dy/dt|_sigma = dy_j/dt - dsigma_j/dt y_sigma`, the convective terms. At the tow point the
//! material moves with the vessel and along the tangent at the winch's rate,
//! `u(0) = v + dL/dt e q(0)`. Inserted nodes would change the Jacobian's pattern at every new
//! node and interpolate the state; the map keeps both, and what was paid out first stays
//! deepest because the material coordinate is kept.

use std::sync::Arc;

use crate::disc::Reel;
use crate::motion::{TowMotion, VesselState};

/// One leg of a winch's schedule, resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WinchLeg {
    /// The drum stopped.
    Hold {
        /// Duration, s.
        duration: f64,
    },
    /// Pay out (or haul in, to a shorter length) from rest to rest.
    Pay {
        /// The scope at the leg's end, m.
        to: f64,
        /// The rate's magnitude when it is reached, m/s.
        rate: f64,
        /// The acceleration's magnitude, m/s^2.
        accel: f64,
    },
}

/// A stretch of constant acceleration of the scope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    t0: f64,
    scope: f64,
    rate: f64,
    accel: f64,
}

/// The scope in time: legs of constant acceleration, or a cubic Hermite through samples.
#[derive(Clone, Debug, PartialEq)]
pub enum WinchPath {
    /// Legs from t = 0, each a run of constant accelerations; held after the last.
    Legs(Vec<Piece>, f64),
    /// `(t, scope, rate)` samples, a cubic Hermite between them, held beyond the last.
    Hermite(Vec<(f64, f64, f64)>),
}

impl WinchPath {
    /// Legs from `scope0` at rest at t = 0 (callers validate).
    pub fn from_legs(scope0: f64, legs: &[WinchLeg]) -> Self {
        let mut pieces = Vec::new();
        let (mut t, mut s) = (0.0, scope0);
        for leg in legs {
            match *leg {
                WinchLeg::Hold { duration } => {
                    pieces.push(Piece { t0: t, scope: s, rate: 0.0, accel: 0.0 });
                    t += duration;
                }
                WinchLeg::Pay { to, rate, accel } => {
                    let d = (to - s).abs();
                    if d == 0.0 {
                        continue;
                    }
                    let sign = (to - s).signum();
                    // Trapezoidal rate, or a triangle when the leg is too short to reach `rate`.
                    let peak = rate.min((d * accel).sqrt());
                    let ramp = peak / accel;
                    let cruise = (d - peak * ramp) / peak;
                    pieces.push(Piece { t0: t, scope: s, rate: 0.0, accel: sign * accel });
                    t += ramp;
                    s += sign * 0.5 * peak * ramp;
                    if cruise > 0.0 {
                        pieces.push(Piece { t0: t, scope: s, rate: sign * peak, accel: 0.0 });
                        t += cruise;
                        s += sign * peak * cruise;
                    }
                    pieces.push(Piece { t0: t, scope: s, rate: sign * peak, accel: -sign * accel });
                    t += ramp;
                    s = to;
                }
            }
        }
        pieces.push(Piece { t0: t, scope: s, rate: 0.0, accel: 0.0 });
        WinchPath::Legs(pieces, t)
    }

    /// Samples `(t, scope)` joined by a monotone cubic (Fritsch and Carlson's slopes, so the
    /// scope never overshoots a sample), at rest at the first and last (callers validate).
    pub fn from_series(samples: &[(f64, f64)]) -> Self {
        let n = samples.len();
        let secant: Vec<f64> = samples.windows(2).map(|w| (w[1].1 - w[0].1) / (w[1].0 - w[0].0)).collect();
        let slope = |i: usize| {
            if i == 0 || i == n - 1 {
                return 0.0;
            }
            let (a, b) = (secant[i - 1], secant[i]);
            if a * b <= 0.0 {
                0.0
            } else {
                // The weighted harmonic mean keeps the cubic monotone between samples.
                let (ha, hb) = (samples[i].0 - samples[i - 1].0, samples[i + 1].0 - samples[i].0);
                let (wa, wb) = (2.0 * hb + ha, hb + 2.0 * ha);
                (wa + wb) / (wa / a + wb / b)
            }
        };
        WinchPath::Hermite((0..n).map(|i| (samples[i].0, samples[i].1, slope(i))).collect())
    }

    /// Knots `(t, scope, rate)` as a planned track carries them.
    pub fn from_knots(knots: Vec<(f64, f64, f64)>) -> Self {
        WinchPath::Hermite(knots)
    }

    /// The scope and its rate at `t`.
    pub fn at(&self, t: f64) -> Reel {
        match self {
            WinchPath::Legs(pieces, _) => {
                let k = pieces.partition_point(|p| p.t0 <= t).max(1) - 1;
                let p = pieces[k];
                let tau = (t - p.t0).max(0.0);
                Reel { scope: p.scope + p.rate * tau + 0.5 * p.accel * tau * tau, rate: p.rate + p.accel * tau }
            }
            WinchPath::Hermite(knots) => knots_at(knots, t),
        }
    }

    /// Times where the scope's acceleration jumps.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            WinchPath::Legs(pieces, _) => pieces.iter().map(|p| p.t0).filter(|t| *t > 0.0).collect(),
            WinchPath::Hermite(knots) => knots.iter().map(|k| k.0).filter(|t| *t > 0.0).collect(),
        }
    }

    /// The least and greatest scope it reaches, m (at the ends of its pieces, where the
    /// legs' extremes are; between samples a monotone cubic stays within them).
    pub fn range(&self) -> (f64, f64) {
        let values: Vec<f64> = match self {
            WinchPath::Legs(pieces, _) => pieces.iter().map(|p| p.scope).collect(),
            WinchPath::Hermite(knots) => knots.iter().map(|k| k.1).collect(),
        };
        values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)))
    }
}

/// Knots `(t, scope, rate)` at `t`: the cubic Hermite between the two about it, and before the
/// first or after the last, its rate held.
fn knots_at(knots: &[(f64, f64, f64)], t: f64) -> Reel {
    let (first, last) = (knots[0], knots[knots.len() - 1]);
    if t <= first.0 {
        return Reel { scope: first.1 + first.2 * (t - first.0), rate: first.2 };
    }
    if t >= last.0 {
        return Reel { scope: last.1 + last.2 * (t - last.0), rate: last.2 };
    }
    let k = knots.partition_point(|p| p.0 <= t) - 1;
    hermite(knots[k], knots[k + 1], t)
}

/// The cubic Hermite between knots `(t, scope, rate)` `a` and `b`, at `t`.
fn hermite((t0, s0, v0): (f64, f64, f64), (t1, s1, v1): (f64, f64, f64), t: f64) -> Reel {
    let h = t1 - t0;
    let x = (t - t0) / h;
    let (h00, h10, h01, h11) = (
        2.0 * x.powi(3) - 3.0 * x * x + 1.0,
        x.powi(3) - 2.0 * x * x + x,
        3.0 * x * x - 2.0 * x.powi(3),
        x.powi(3) - x * x,
    );
    let (d00, d10, d01, d11) =
        (6.0 * x * x - 6.0 * x, 3.0 * x * x - 4.0 * x + 1.0, 6.0 * x - 6.0 * x * x, 3.0 * x * x - 2.0 * x);
    Reel {
        scope: h00 * s0 + h10 * h * v0 + h01 * s1 + h11 * h * v1,
        rate: (d00 * s0 + d01 * s1) / h + d10 * v0 + d11 * v1,
    }
}

/// The drum as a closed loop's orders fly it: each order's rate is reached at the next tick,
/// linearly (as the actuators fly the speed), and the scope is its integral, so that the
/// truth and the filter, given the same orders, have the same drum.
#[derive(Clone, Debug, PartialEq)]
pub struct OrderedDrum {
    knots: Vec<(f64, f64, f64)>,
}

impl OrderedDrum {
    /// At rest at `scope` m at `t`.
    pub fn new(t: f64, scope: f64) -> Self {
        Self { knots: vec![(t, scope, 0.0)] }
    }

    /// The rate `rate` m/s ordered, reached at `t` (ignored unless after the last order).
    pub fn order(&mut self, t: f64, rate: f64) {
        let (t0, s0, r0) = self.knots[self.knots.len() - 1];
        if t > t0 + 1e-12 {
            self.knots.push((t, s0 + 0.5 * (r0 + rate) * (t - t0), rate));
        }
    }

    /// The scope and rate at `t` (before the first order, the start, at rest; after the last,
    /// its rate held).
    pub fn at(&self, t: f64) -> Reel {
        knots_at(&self.knots, t)
    }

    /// The last order's time, scope and rate.
    pub fn last(&self) -> (f64, f64, f64) {
        self.knots[self.knots.len() - 1]
    }
}

/// A tow point's motion with a winch on it.
#[derive(Clone, Debug)]
pub struct Winched {
    /// The vessel's motion.
    pub motion: Arc<dyn TowMotion>,
    /// The scope in time.
    pub winch: WinchPath,
}

impl TowMotion for Winched {
    fn state(&self, t: f64) -> VesselState {
        self.motion.state(t)
    }

    fn breakpoints(&self) -> Vec<f64> {
        let mut b = self.motion.breakpoints();
        b.extend(self.winch.breakpoints());
        b.sort_by(f64::total_cmp);
        b.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        b
    }

    fn reel(&self, t: f64) -> Option<Reel> {
        Some(self.winch.at(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The drum flies each order as the actuators fly the speed: the rate linear over the
    /// tick to the order, the scope its integral, continuous at every tick.
    #[test]
    fn an_ordered_drum_ramps_to_each_order_and_integrates_it() {
        let mut d = OrderedDrum::new(-5.0, 1000.0);
        assert_eq!(d.at(-10.0), Reel { scope: 1000.0, rate: 0.0 });
        let orders = [-0.05, -0.1, -0.12, 0.0, 0.3];
        for (k, r) in orders.iter().enumerate() {
            d.order(-4.0 + k as f64, *r);
        }
        d.order(-4.0, 9.0); // not after the last order: ignored
        let mut scope = 1000.0;
        let mut last = 0.0;
        for (k, r) in orders.iter().enumerate() {
            let t = -4.0 + k as f64;
            let mid = d.at(t - 0.5);
            assert!((mid.rate - 0.5 * (last + r)).abs() < 1e-12, "rate half way to {t} s");
            scope += 0.5 * (last + r);
            let at = d.at(t);
            assert!((at.scope - scope).abs() < 1e-12 && (at.rate - r).abs() < 1e-12, "at {t} s: {at:?}");
            last = *r;
        }
        assert_eq!(d.last(), (0.0, scope, 0.3));
        let after = d.at(2.0);
        assert!((after.scope - (scope + 0.6)).abs() < 1e-12 && after.rate == 0.3);
    }

    #[test]
    fn a_pay_out_reaches_its_length_at_rest_with_a_continuous_rate() {
        let w = WinchPath::from_legs(
            1000.0,
            &[WinchLeg::Hold { duration: 60.0 }, WinchLeg::Pay { to: 1100.0, rate: 1.0, accel: 0.1 }],
        );
        // 10 s up to 1 m/s (5 m), 90 s at it, 10 s down (5 m): 100 m in 110 s.
        let end = w.at(170.0);
        assert!((end.scope - 1100.0).abs() < 1e-9 && end.rate.abs() < 1e-12);
        assert!((w.at(120.0).rate - 1.0).abs() < 1e-12);
        assert!((w.at(65.0).scope - 1001.25).abs() < 1e-9);
        for t in w.breakpoints() {
            let (a, b) = (w.at(t - 1e-9), w.at(t + 1e-9));
            assert!((a.rate - b.rate).abs() < 1e-6 && (a.scope - b.scope).abs() < 1e-6);
        }
        // A short haul-in never reaches its rate: a triangle.
        let w = WinchPath::from_legs(1000.0, &[WinchLeg::Pay { to: 995.0, rate: 1.0, accel: 0.1 }]);
        let peak = w.at(50f64.sqrt());
        assert!((peak.rate + 50f64.sqrt() * 0.1).abs() < 1e-9, "{peak:?}");
        assert!((w.at(1e3).scope - 995.0).abs() < 1e-9);
    }

    #[test]
    fn a_series_is_monotone_and_its_rate_is_the_scopes_derivative() {
        let w = WinchPath::from_series(&[(0.0, 1000.0), (50.0, 1000.0), (150.0, 1100.0), (200.0, 1120.0)]);
        let mut last = 1000.0;
        for k in 0..=400 {
            let t = k as f64 * 0.5;
            let r = w.at(t);
            assert!(r.scope >= last - 1e-9 && r.scope <= 1120.0 + 1e-9);
            last = r.scope;
            let fd = (w.at(t + 1e-5).scope - w.at(t - 1e-5).scope) / 2e-5;
            assert!((fd - r.rate).abs() < 1e-5, "t {t}: {fd} vs {}", r.rate);
        }
        assert_eq!(w.at(0.0).rate, 0.0);
        assert_eq!(w.at(300.0).scope, 1120.0);
    }
}
