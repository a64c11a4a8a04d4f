//! Motion of the tow point: maneuver legs in closed form, or an interpolated time series.
//!
//! Axes: x east, y north, z up. Heading is the compass course in degrees, clockwise from north,
//! so a positive turn rate is a turn to starboard.

/// Where the tow point is and how it moves at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VesselState {
    /// East position, m.
    pub x: f64,
    /// North position, m.
    pub y: f64,
    /// East velocity, m/s.
    pub vx: f64,
    /// North velocity, m/s.
    pub vy: f64,
    /// Compass heading, degrees.
    pub heading_deg: f64,
    /// Speed over ground, m/s.
    pub speed: f64,
    /// Rate of turn, deg/s (positive to starboard).
    pub turn_rate_deg_s: f64,
    /// Vertical displacement of the tow point above its mean depth (heave), m.
    pub heave: f64,
    /// Vertical velocity, m/s.
    pub vz: f64,
}

/// A prescribed tow-point motion.
pub trait TowMotion: Send + Sync + std::fmt::Debug {
    /// The tow point's state at time `t` (s).
    fn state(&self, t: f64) -> VesselState;

    /// Times (s, increasing) where the tow point's acceleration jumps: adaptive steps land on
    /// them (default: none).
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }

    /// The winch at time `t`: the tow cable's length out and its rate (default: no winch, the
    /// scope fixed at the first section's length).
    fn reel(&self, _t: f64) -> Option<crate::disc::Reel> {
        None
    }
}

/// One maneuver leg, already resolved to a duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Leg {
    /// Hold speed and heading.
    Hold {
        /// Duration, s.
        duration: f64,
    },
    /// Turn at a constant rate at constant speed.
    Turn {
        /// Signed rate, deg/s (positive to starboard).
        rate_deg_s: f64,
        /// Duration, s.
        duration: f64,
    },
    /// Change speed at a constant acceleration along the heading.
    Speed {
        /// Signed acceleration, m/s^2.
        accel: f64,
        /// Duration, s.
        duration: f64,
    },
}

impl Leg {
    fn duration(&self) -> f64 {
        match *self {
            Leg::Hold { duration } | Leg::Turn { duration, .. } | Leg::Speed { duration, .. } => duration,
        }
    }
}

/// A path of legs from an initial state; after the last leg the vessel holds course and speed.
#[derive(Clone, Debug)]
pub struct LegPath {
    starts: Vec<(f64, VesselState, Leg)>,
}

fn advance(s: &VesselState, leg: &Leg, tau: f64) -> VesselState {
    let h0 = s.heading_deg.to_radians();
    match *leg {
        Leg::Hold { .. } => VesselState {
            x: s.x + s.speed * h0.sin() * tau,
            y: s.y + s.speed * h0.cos() * tau,
            vx: s.speed * h0.sin(),
            vy: s.speed * h0.cos(),
            turn_rate_deg_s: 0.0,
            ..*s
        },
        Leg::Turn { rate_deg_s, .. } => {
            let w = rate_deg_s.to_radians();
            let h = h0 + w * tau;
            let (dx, dy) = if w.abs() * tau < 1e-9 {
                (s.speed * h0.sin() * tau, s.speed * h0.cos() * tau)
            } else {
                (s.speed / w * (h0.cos() - h.cos()), s.speed / w * (h.sin() - h0.sin()))
            };
            VesselState {
                x: s.x + dx,
                y: s.y + dy,
                vx: s.speed * h.sin(),
                vy: s.speed * h.cos(),
                heading_deg: h.to_degrees(),
                speed: s.speed,
                turn_rate_deg_s: rate_deg_s,
                ..*s
            }
        }
        Leg::Speed { accel, .. } => {
            let v = s.speed + accel * tau;
            let d = s.speed * tau + 0.5 * accel * tau * tau;
            VesselState {
                x: s.x + d * h0.sin(),
                y: s.y + d * h0.cos(),
                vx: v * h0.sin(),
                vy: v * h0.cos(),
                speed: v,
                turn_rate_deg_s: 0.0,
                ..*s
            }
        }
    }
}

impl LegPath {
    /// A path from `start` (position, heading and speed are used) through `legs`.
    pub fn new(start: VesselState, legs: &[Leg]) -> Self {
        let h0 = start.heading_deg.to_radians();
        let mut s =
            VesselState { vx: start.speed * h0.sin(), vy: start.speed * h0.cos(), turn_rate_deg_s: 0.0, ..start };
        let mut t = 0.0;
        let mut starts = Vec::with_capacity(legs.len() + 1);
        for leg in legs {
            starts.push((t, s, *leg));
            s = advance(&s, leg, leg.duration());
            t += leg.duration();
        }
        starts.push((t, s, Leg::Hold { duration: f64::INFINITY }));
        Self { starts }
    }

    /// Time at which the last leg ends, s.
    pub fn legs_end(&self) -> f64 {
        self.starts.last().map(|s| s.0).unwrap_or(0.0)
    }
}

impl TowMotion for LegPath {
    fn breakpoints(&self) -> Vec<f64> {
        self.starts.iter().map(|s| s.0).filter(|t| *t > 0.0 && t.is_finite()).collect()
    }

    fn state(&self, t: f64) -> VesselState {
        let k = self.starts.partition_point(|s| s.0 <= t).max(1) - 1;
        let (t0, s0, leg) = &self.starts[k];
        advance(s0, leg, (t - t0).max(0.0))
    }
}

/// A time series of positions, interpolated by cubic Hermite splines with Catmull-Rom slopes,
/// so the velocity is continuous.
#[derive(Clone, Debug)]
pub struct SeriesPath {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
}

impl SeriesPath {
    /// From samples `(t, x, y)`, strictly increasing in `t`, at least two. Callers validate.
    pub fn new(samples: &[(f64, f64, f64)]) -> Self {
        let n = samples.len();
        let t: Vec<f64> = samples.iter().map(|s| s.0).collect();
        let x: Vec<f64> = samples.iter().map(|s| s.1).collect();
        let y: Vec<f64> = samples.iter().map(|s| s.2).collect();
        let slope = |v: &[f64], i: usize| {
            let (a, b) = if i == 0 {
                (0, 1)
            } else if i == n - 1 {
                (n - 2, n - 1)
            } else {
                (i - 1, i + 1)
            };
            (v[b] - v[a]) / (t[b] - t[a])
        };
        let vx = (0..n).map(|i| slope(&x, i)).collect();
        let vy = (0..n).map(|i| slope(&y, i)).collect();
        Self { t, x, y, vx, vy }
    }

    /// From samples `(t, x, y)` with their velocities `(vx, vy)` (Hermite interpolation through
    /// both), e.g. a planned trajectory.
    pub fn with_velocities(samples: &[(f64, f64, f64)], velocities: &[(f64, f64)]) -> Self {
        let mut p = Self::new(samples);
        p.vx = velocities.iter().map(|v| v.0).collect();
        p.vy = velocities.iter().map(|v| v.1).collect();
        p
    }

    /// Last sample time, s.
    pub fn end(&self) -> f64 {
        *self.t.last().unwrap_or(&0.0)
    }
}

impl TowMotion for SeriesPath {
    fn breakpoints(&self) -> Vec<f64> {
        // A cubic Hermite's acceleration jumps at its samples.
        self.t.iter().copied().filter(|t| *t > 0.0).collect()
    }

    fn state(&self, t: f64) -> VesselState {
        let n = self.t.len();
        let tc = t.clamp(self.t[0], self.t[n - 1]);
        let k = (self.t.partition_point(|&ti| ti <= tc).max(1) - 1).min(n - 2);
        let h = self.t[k + 1] - self.t[k];
        let s = (tc - self.t[k]) / h;
        // Hermite basis and derivatives.
        let (h00, h10, h01, h11) = (
            2.0 * s.powi(3) - 3.0 * s * s + 1.0,
            s.powi(3) - 2.0 * s * s + s,
            -2.0 * s.powi(3) + 3.0 * s * s,
            s.powi(3) - s * s,
        );
        let (d00, d10, d01, d11) =
            (6.0 * s * s - 6.0 * s, 3.0 * s * s - 4.0 * s + 1.0, -6.0 * s * s + 6.0 * s, 3.0 * s * s - 2.0 * s);
        let (dd00, dd10, dd01, dd11) = (12.0 * s - 6.0, 6.0 * s - 4.0, -12.0 * s + 6.0, 6.0 * s - 2.0);
        let pos = |p: &[f64], v: &[f64]| h00 * p[k] + h10 * h * v[k] + h01 * p[k + 1] + h11 * h * v[k + 1];
        let vel = |p: &[f64], v: &[f64]| (d00 * p[k] + d10 * h * v[k] + d01 * p[k + 1] + d11 * h * v[k + 1]) / h;
        let acc =
            |p: &[f64], v: &[f64]| (dd00 * p[k] + dd10 * h * v[k] + dd01 * p[k + 1] + dd11 * h * v[k + 1]) / (h * h);
        let (vx, vy) = (vel(&self.x, &self.vx), vel(&self.y, &self.vy));
        let (ax, ay) = (acc(&self.x, &self.vx), acc(&self.y, &self.vy));
        let speed = vx.hypot(vy);
        let heading = crate::angle::heading_deg(vx.atan2(vy).to_degrees());
        let turn = if speed > 1e-9 { ((vy * ax - vx * ay) / (speed * speed)).to_degrees() } else { 0.0 };
        VesselState {
            x: pos(&self.x, &self.vx),
            y: pos(&self.y, &self.vy),
            vx,
            vy,
            heading_deg: heading,
            speed,
            turn_rate_deg_s: turn,
            heave: 0.0,
            vz: 0.0,
        }
    }
}

/// A knot of a planned track: the vessel's state at the start of a step. Between knots the
/// turn rate and the speed change linearly in time, the heading is their exact (quadratic)
/// integral and the position the integral of the velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knot {
    /// Time, s.
    pub t: f64,
    /// East, m.
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// Heading, rad (continuous, not wrapped).
    pub psi: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Turn rate, rad/s.
    pub r: f64,
}

/// Gauss-Legendre nodes and weights on `[0, 1]` (four points: exact to degree 7, so over a
/// planning step the position is exact to round-off for any turn a vessel can make).
const GAUSS: [(f64, f64); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
    (0.330_009_478_207_571_9, 0.326_072_577_431_273_07),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
];

/// Heading at fraction `s` of a step that starts at heading `psi0` with heading increments
/// `rho0 = r0 dt` and `rho1 = r1 dt` (the turn rates at its ends times its length).
pub(crate) fn step_heading(psi0: f64, rho0: f64, rho1: f64, s: f64) -> f64 {
    psi0 + rho0 * (s - 0.5 * s * s) + rho1 * 0.5 * s * s
}

/// The quadrature points of a step: `(fraction, weight)`, the weights summing to 1.
pub(crate) fn step_quadrature() -> &'static [(f64, f64)] {
    &GAUSS
}

/// The displacement `(east, north)` over the first fraction `s` of a step of length `dt` from
/// a knot at heading `psi0` and speed `v0`, turn-rate increments `rho0, rho1` and speed change
/// `dv` over the whole step.
pub(crate) fn step_displacement(psi0: f64, v0: f64, rho0: f64, rho1: f64, dv: f64, dt: f64, s: f64) -> (f64, f64) {
    let (mut dx, mut dy) = (0.0, 0.0);
    for &(q, w) in &GAUSS {
        let u = q * s;
        let psi = step_heading(psi0, rho0, rho1, u);
        let v = v0 + dv * u;
        dx += w * v * psi.sin();
        dy += w * v * psi.cos();
    }
    (dx * dt * s, dy * dt * s)
}

/// A planned track through knots: turn rate and speed linear between them (so both are
/// continuous), heading and position integrated exactly from each knot. What the planner
/// plans and the check flies.
#[derive(Clone, Debug)]
pub struct KnotPath {
    knots: Vec<Knot>,
}

impl KnotPath {
    /// From at least two knots, strictly increasing in time. Callers validate.
    pub fn new(knots: Vec<Knot>) -> Self {
        Self { knots }
    }

    /// The knots.
    pub fn knots(&self) -> &[Knot] {
        &self.knots
    }
}

impl TowMotion for KnotPath {
    fn state(&self, t: f64) -> VesselState {
        knot_state(&self.knots, t)
    }
}

/// The state at `t` on a track through `knots` (at least one; [`KnotPath`]'s motion).
pub fn knot_state(knots: &[Knot], t: f64) -> VesselState {
    let n = knots.len();
    let (first, last) = (knots[0], knots[n - 1]);
    let (psi, v, r, x, y) = if n == 1 || t < first.t || t > last.t {
        // Before the first knot and after the last the vessel holds course and speed.
        let a = if n > 1 && t > last.t { last } else { first };
        let tau = t - a.t;
        (a.psi, a.v, 0.0, a.x + a.v * a.psi.sin() * tau, a.y + a.v * a.psi.cos() * tau)
    } else {
        let k = (knots.partition_point(|kn| kn.t <= t).max(1) - 1).min(n - 2);
        let (a, b) = (knots[k], knots[k + 1]);
        let dt = b.t - a.t;
        let (rho0, rho1, dv, s) = (a.r * dt, b.r * dt, b.v - a.v, (t - a.t) / dt);
        let (dx, dy) = step_displacement(a.psi, a.v, rho0, rho1, dv, dt, s);
        (step_heading(a.psi, rho0, rho1, s), a.v + dv * s, a.r + (b.r - a.r) * s, a.x + dx, a.y + dy)
    };
    VesselState {
        x,
        y,
        vx: v * psi.sin(),
        vy: v * psi.cos(),
        heading_deg: crate::angle::heading_deg(psi.to_degrees()),
        speed: v,
        turn_rate_deg_s: r.to_degrees(),
        heave: 0.0,
        vz: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn u_turn_ends_reversed_and_offset_by_the_diameter() {
        let start = VesselState {
            x: 0.0,
            y: 0.0,
            vx: 0.0,
            vy: 0.0,
            heading_deg: 0.0,
            speed: 3.0,
            turn_rate_deg_s: 0.0,
            heave: 0.0,
            vz: 0.0,
        };
        let path = LegPath::new(start, &[Leg::Hold { duration: 60.0 }, Leg::Turn { rate_deg_s: 0.3, duration: 600.0 }]);
        let s = path.state(660.0);
        let r = 3.0 / 0.3f64.to_radians();
        assert!((s.heading_deg - 180.0).abs() < 1e-9);
        assert!((s.x - 2.0 * r).abs() < 1e-6 && (s.y - 180.0).abs() < 1e-6);
        assert!((s.vy + 3.0).abs() < 1e-9);
        // Continuity at the leg boundary.
        let a = path.state(60.0 - 1e-9);
        let b = path.state(60.0 + 1e-9);
        assert!((a.x - b.x).abs() < 1e-6 && (a.y - b.y).abs() < 1e-6);
    }

    #[test]
    fn series_reproduces_a_straight_line() {
        let samples: Vec<_> = (0..10).map(|i| (i as f64, 2.0 * i as f64, 0.0)).collect();
        let p = SeriesPath::new(&samples);
        let s = p.state(3.3);
        assert!((s.x - 6.6).abs() < 1e-12 && (s.vx - 2.0).abs() < 1e-12 && (s.heading_deg - 90.0).abs() < 1e-9);
    }

    #[test]
    fn knot_path_integrates_a_constant_turn_exactly_and_is_continuous() {
        // A constant rate, constant speed arc from knot to knot: the circle in closed form.
        let (v, r) = (3.0, 0.5f64.to_radians());
        let knots: Vec<Knot> = (0..=4)
            .map(|k| {
                let t = 40.0 * k as f64;
                let psi = r * t;
                Knot { t, x: v / r * (1.0 - psi.cos()), y: v / r * psi.sin(), psi, v, r }
            })
            .collect();
        let p = KnotPath::new(knots);
        for t in [0.0, 13.0, 40.0, 99.5, 160.0] {
            let s = p.state(t);
            let psi = r * t;
            assert!((s.x - v / r * (1.0 - psi.cos())).abs() < 1e-9, "x at {t}: {}", s.x);
            assert!((s.y - v / r * psi.sin()).abs() < 1e-9, "y at {t}: {}", s.y);
            assert!((s.turn_rate_deg_s - 0.5).abs() < 1e-12);
        }
        // A rate ramp: the position from the knot's integral meets the next knot's.
        let (rho0, rho1, dv, dt) = (0.0, 0.3, 0.5, 30.0);
        let (dx, dy) = step_displacement(0.2, 3.0, rho0, rho1, dv, dt, 1.0);
        let fine: (f64, f64) = (0..20000).fold((0.0, 0.0), |acc, i| {
            let u = (i as f64 + 0.5) / 20000.0;
            let psi = step_heading(0.2, rho0, rho1, u);
            let vv = 3.0 + dv * u;
            (acc.0 + vv * psi.sin() * dt / 20000.0, acc.1 + vv * psi.cos() * dt / 20000.0)
        });
        assert!((dx - fine.0).abs() < 1e-6 && (dy - fine.1).abs() < 1e-6, "{dx} {dy} vs {fine:?}");
    }
}
