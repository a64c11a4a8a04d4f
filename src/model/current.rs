//! The current: horizontal velocity as a function of depth and time.
//!
//! A [`CurrentProfile`] is one depth profile, piecewise linear between its depths and constant
//! beyond. A [`Current`] is what the cable feels: profiles at given times, linear in time between
//! them and held beyond (one profile is a steady current), plus a tidal stream of harmonic
//! constituents, uniform in depth:
//!
//! `u(t, d) = P(t, d) + sum_k [A_k cos(phi_k) e_k + B_k sin(phi_k) n_k]`,
//! `phi_k = omega_k (t + t_0) - g_k`,
//!
//! with `e_k` the major axis (toward the flood's compass direction), `n_k` the major axis turned
//! 90 degrees anticlockwise (a positive minor amplitude turns the stream anticlockwise), `t` the
//! run's time and `t_0` the run's start counted from the constituents' epoch. The current's own
//! acceleration is left out of the cable's inertia: a tide changes by about 1e-5 m/s^2, a
//! millionth of the loads' size.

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

    /// This profile with every velocity times `factor`.
    pub fn scaled(&self, factor: f64) -> Self {
        Self { points: self.points.iter().map(|&(d, v)| (d, v.map(|x| x * factor))).collect() }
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
    #[inline]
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

/// One harmonic constituent of a tidal stream: its ellipse and its phase.
#[derive(Clone, Debug, PartialEq)]
pub struct TidalConstituent {
    /// Angular speed, rad/s.
    pub omega_rad_s: f64,
    /// Major-axis amplitude (the flood's greatest speed), m/s.
    pub major_m_s: f64,
    /// Minor-axis amplitude, m/s (positive: the stream turns anticlockwise).
    pub minor_m_s: f64,
    /// Compass direction the flood runs toward along the major axis, rad.
    pub direction_rad: f64,
    /// Phase lag behind the epoch: the greatest flood comes `phase / omega` after it, rad.
    pub phase_rad: f64,
}

impl TidalConstituent {
    /// The stream `[east, north]` at `t` s after the epoch.
    #[inline]
    fn at(&self, t: f64) -> [f64; 2] {
        let (sp, cp) = (self.omega_rad_s * t - self.phase_rad).sin_cos();
        let (sd, cd) = self.direction_rad.sin_cos();
        let (a, b) = (self.major_m_s * cp, self.minor_m_s * sp);
        // Major axis (sin d, cos d); minor axis a quarter turn anticlockwise (-cos d, sin d).
        [a * sd - b * cd, a * cd + b * sd]
    }
}

/// The current in depth and time (see the module's docs): profiles at times, and a tide.
#[derive(Clone, Debug, PartialEq)]
pub struct Current {
    /// `(time_s, profile)` sorted by time, at least one.
    profiles: Vec<(f64, CurrentProfile)>,
    /// The tidal stream's constituents, uniform in depth.
    tide: Vec<TidalConstituent>,
    /// The run's start counted from the tide's epoch, s.
    tide_start_s: f64,
}

impl Default for Current {
    fn default() -> Self {
        Self::steady(CurrentProfile::default())
    }
}

impl From<CurrentProfile> for Current {
    fn from(p: CurrentProfile) -> Self {
        Self::steady(p)
    }
}

impl Current {
    /// A current that does not change in time.
    pub fn steady(profile: CurrentProfile) -> Self {
        Self { profiles: vec![(0.0, profile)], tide: Vec::new(), tide_start_s: 0.0 }
    }

    /// Profiles at run times, sorted by time (callers validate the order), linear between.
    pub fn in_time(profiles: Vec<(f64, CurrentProfile)>) -> Self {
        assert!(!profiles.is_empty(), "a current needs a profile");
        Self { profiles, tide: Vec::new(), tide_start_s: 0.0 }
    }

    /// This current with a tidal stream added; the run starts `start_s` after the tide's epoch.
    pub fn with_tide(mut self, tide: Vec<TidalConstituent>, start_s: f64) -> Self {
        self.tide = tide;
        self.tide_start_s = start_s;
        self
    }

    /// The profiles and their run times.
    pub fn profiles(&self) -> &[(f64, CurrentProfile)] {
        &self.profiles
    }

    /// The tide's constituents.
    pub fn tide(&self) -> &[TidalConstituent] {
        &self.tide
    }

    /// The profile of a steady current (`None` when it changes in time).
    pub fn as_steady(&self) -> Option<&CurrentProfile> {
        (self.is_steady()).then(|| &self.profiles[0].1)
    }

    /// True when the current does not change in time.
    pub fn is_steady(&self) -> bool {
        self.tide.iter().all(|c| c.major_m_s == 0.0 && c.minor_m_s == 0.0)
            && self.profiles.windows(2).all(|w| w[0].1 == w[1].1)
    }

    /// True when there is no current anywhere, ever.
    pub fn is_still(&self) -> bool {
        self.is_steady() && self.profiles[0].1.is_still()
    }

    /// True when the velocity varies with depth at some time (then depth is part of the state).
    pub fn is_sheared(&self) -> bool {
        self.profiles.iter().any(|(_, p)| p.is_sheared())
    }

    /// This current with `[east, north]` m/s more everywhere, always.
    pub fn plus(&self, v: [f64; 2]) -> Self {
        Self { profiles: self.profiles.iter().map(|(t, p)| (*t, p.plus(v))).collect(), ..self.clone() }
    }

    /// This current with every velocity, tide included, times `factor`.
    pub fn scaled(&self, factor: f64) -> Self {
        let tide = self
            .tide
            .iter()
            .map(|c| TidalConstituent { major_m_s: c.major_m_s * factor, minor_m_s: c.minor_m_s * factor, ..c.clone() })
            .collect();
        Self { profiles: self.profiles.iter().map(|(t, p)| (*t, p.scaled(factor))).collect(), tide, ..self.clone() }
    }

    /// The same current with its clock `dt` s on: its time 0 is this one's `dt` (a run that
    /// starts `dt` s later).
    pub fn shifted(&self, dt: f64) -> Self {
        Self {
            profiles: self.profiles.iter().map(|(t, p)| (*t - dt, p.clone())).collect(),
            tide: self.tide.clone(),
            tide_start_s: self.tide_start_s + dt,
        }
    }

    /// The current of time `t` held for ever (what a steady tow at `t` sees).
    pub fn frozen_at(&self, t: f64) -> Self {
        let profile = self.profile_at(t);
        Self::steady(profile)
    }

    /// The depth profile at time `t`, tide included.
    pub fn profile_at(&self, t: f64) -> CurrentProfile {
        let tide = self.tide_at(t);
        let (k, f) = self.bracket(t);
        let p =
            if f == 0.0 { self.profiles[k].1.clone() } else { blend(&self.profiles[k].1, &self.profiles[k + 1].1, f) };
        if tide == [0.0, 0.0] {
            p
        } else {
            p.plus(tide)
        }
    }

    /// The tidal stream at run time `t`, `[east, north]` m/s.
    pub fn tide_at(&self, t: f64) -> [f64; 2] {
        self.tide.iter().fold([0.0, 0.0], |acc, c| {
            let v = c.at(t + self.tide_start_s);
            [acc[0] + v[0], acc[1] + v[1]]
        })
    }

    /// The profile to the left of `t` and the weight of the next one.
    #[inline]
    fn bracket(&self, t: f64) -> (usize, f64) {
        let p = &self.profiles;
        if p.len() == 1 || t <= p[0].0 {
            return (0, 0.0);
        }
        if t >= p[p.len() - 1].0 {
            return (p.len() - 1, 0.0);
        }
        let k = p.partition_point(|x| x.0 <= t).max(1) - 1;
        (k, (t - p[k].0) / (p[k + 1].0 - p[k].0))
    }

    /// Velocity at time `t` and height `z` (z up) and its derivative with respect to `z`.
    #[inline]
    pub fn at(&self, t: f64, z: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (k, f) = self.bracket(t);
        let (mut v, mut dv) = self.profiles[k].1.at_height(z);
        if f != 0.0 {
            let (v1, dv1) = self.profiles[k + 1].1.at_height(z);
            v = v * (1.0 - f) + v1 * f;
            dv = dv * (1.0 - f) + dv1 * f;
        }
        if !self.tide.is_empty() {
            let w = self.tide_at(t);
            v += Vector3::new(w[0], w[1], 0.0);
        }
        (v, dv)
    }
}

/// The profile `(1 - f) a + f b` on the union of their depths.
fn blend(a: &CurrentProfile, b: &CurrentProfile, f: f64) -> CurrentProfile {
    let mut depths: Vec<f64> = a.points().iter().chain(b.points()).map(|p| p.0).collect();
    depths.sort_by(f64::total_cmp);
    depths.dedup();
    if depths.is_empty() {
        return CurrentProfile::default();
    }
    CurrentProfile::new(
        depths
            .into_iter()
            .map(|d| {
                let (va, vb) = (a.at_height(-d).0, b.at_height(-d).0);
                (d, [va.x * (1.0 - f) + vb.x * f, va.y * (1.0 - f) + vb.y * f])
            })
            .collect(),
    )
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

    #[test]
    fn profiles_in_time_blend_linearly_and_hold_beyond() {
        let a = CurrentProfile::new(vec![(0.0, [0.2, 0.0])]);
        let b = CurrentProfile::new(vec![(0.0, [0.0, 0.4]), (100.0, [0.0, 0.0])]);
        let c = Current::in_time(vec![(0.0, a), (600.0, b.clone())]);
        assert!(!c.is_steady() && c.is_sheared());
        let (v, dv) = c.at(150.0, -50.0);
        assert!((v.x - 0.15).abs() < 1e-12 && (v.y - 0.25 * 0.2).abs() < 1e-12);
        assert!((dv.y - 0.25 * 0.4 / 100.0).abs() < 1e-15);
        assert_eq!(c.at(900.0, -50.0), b.at_height(-50.0));
        assert_eq!(c.at(-10.0, -50.0).0.x, 0.2);
        // The profile at a time is the same function of depth as `at` at that time.
        let p = c.profile_at(150.0);
        for z in [0.0, -30.0, -50.0, -99.0, -400.0] {
            assert!((p.at_height(z).0 - c.at(150.0, z).0).norm() < 1e-12);
        }
        // Shifting the clock: the shifted current's 0 is the original's 150 s.
        assert!((c.shifted(150.0).at(0.0, -50.0).0 - v).norm() < 1e-15);
    }

    #[test]
    fn a_tidal_ellipse_turns_the_way_its_minor_amplitude_says() {
        let m2 = TidalConstituent {
            omega_rad_s: 28.984_104_2_f64.to_radians() / 3600.0,
            major_m_s: 0.3,
            minor_m_s: 0.1,
            direction_rad: 45f64.to_radians(),
            phase_rad: 90f64.to_radians(),
        };
        let period = 2.0 * std::f64::consts::PI / m2.omega_rad_s;
        let c = Current::default().with_tide(vec![m2], 0.0);
        assert!(!c.is_steady());
        // Greatest flood a quarter period after the epoch (phase 90), toward 045.
        let v = c.tide_at(period / 4.0);
        assert!((v[0] - 0.3 * 0.5f64.sqrt()).abs() < 1e-12 && (v[1] - 0.3 * 0.5f64.sqrt()).abs() < 1e-12);
        // A quarter period on: the minor axis, a quarter turn anticlockwise of 045 (toward 315).
        let w = c.tide_at(period / 2.0);
        assert!((w[0] + 0.1 * 0.5f64.sqrt()).abs() < 1e-12 && (w[1] - 0.1 * 0.5f64.sqrt()).abs() < 1e-12);
        // Ebb half a period after the flood, and a start offset moves the clock.
        let e = c.clone().with_tide(c.tide().to_vec(), period / 2.0).tide_at(period / 4.0);
        assert!((e[0] + v[0]).abs() < 1e-12 && (e[1] + v[1]).abs() < 1e-12);
        // Frozen, it is steady and equal to the stream at that time.
        let f = c.frozen_at(period / 4.0);
        assert!(f.is_steady());
        assert!((f.at(0.0, -300.0).0 - c.at(period / 4.0, -300.0).0).norm() < 1e-15);
    }
}
