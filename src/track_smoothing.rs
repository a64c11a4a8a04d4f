//! Noisy navigation fixes smoothed into a track a cable can be towed along, in three steps
//! (docs/scenes.md, `tow_point.log`):
//!
//! 1. [`smooth`]: at each fix, a local cubic in time fitted by weighted least squares to the
//!    fixes about it (LOESS of degree 3, tricube weights over a window), to their positions
//!    and, where the log has them, to their speeds and courses over ground, each weighed by
//!    its noise. A steady turn's path has no cubic bias.
//! 2. [`integrate`]: the positions made the integral of the smoothed velocities, moved to the
//!    positions smoothed over a longer window, so the path does not accelerate back and forth
//!    between fixes.
//! 3. [`opening_straight`] and [`hold_straight`]: the log's opening straight found and flown as
//!    one velocity, which the start's steady tow takes.

use nalgebra::{SMatrix, SVector};

/// One fix in the local frame: s, m east, m north, and what the log says of its velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observed {
    /// s.
    pub t: f64,
    /// East, m.
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// Speed over ground, m/s, where logged.
    pub speed: Option<f64>,
    /// Course over ground, rad from north towards east, where logged (used with a speed).
    pub course: Option<f64>,
}

/// The fixes' noise: it weighs positions against speeds (only the ratio matters, and only
/// where speeds are logged).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixNoise {
    /// A position's standard deviation per axis, m.
    pub position_m: f64,
    /// A speed's (and, with a course, each velocity component's) standard deviation, m/s.
    pub speed_m_s: f64,
}

/// The smoothed track at a fix: position, velocity and acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothed {
    /// s.
    pub t: f64,
    /// East, north, m.
    pub p: [f64; 2],
    /// Velocity, m/s.
    pub v: [f64; 2],
    /// Acceleration, m/s².
    pub a: [f64; 2],
}

/// The track smoothed at every fix over `window_s` (the tricube kernel's full width).
///
/// The unknowns are the east and north cubics' coefficients about the fix, `c(d) = c0 + c1 d +
/// c2 d² + c3 d³` with `d = (t_j - t_i) / (window_s / 2)`; each fix `j` in the window gives the
/// rows `c(d_j) = x_j` and `y_j` (weight `w_j / σp²`), and a speed `s_j` the row `u_j · c'(d_j)
/// = s_j` along its course `u_j` (weight `w_j / σv²`) plus, where the course is logged, `n_j ·
/// c'(d_j) = 0` across it. A speed without a course is taken along the course the positions
/// alone give (a first pass), whose error enters only at second order.
pub fn smooth(fixes: &[Observed], window_s: f64, noise: FixNoise) -> Vec<Smoothed> {
    // Speeds without a course are taken along the positions' own course: a first pass.
    let first = if fixes.iter().any(|f| f.speed.is_some() && f.course.is_none()) {
        fit(fixes, window_s, noise, &[])
    } else {
        Vec::new()
    };
    let directions: Vec<Option<(f64, [f64; 2])>> = fixes
        .iter()
        .enumerate()
        .map(|(j, f)| {
            let s = f.speed?;
            let u = match f.course {
                Some(c) => [c.sin(), c.cos()],
                None => {
                    let v = first[j].v;
                    let n = v[0].hypot(v[1]);
                    if n < 1e-9 {
                        return None;
                    }
                    [v[0] / n, v[1] / n]
                }
            };
            Some((s, u))
        })
        .collect();
    fit(fixes, window_s, noise, &directions)
}

/// The local fits; `along[j]` is fix `j`'s speed and the direction it is taken along, if any.
fn fit(fixes: &[Observed], window_s: f64, noise: FixNoise, along: &[Option<(f64, [f64; 2])>]) -> Vec<Smoothed> {
    (0..fixes.len()).map(|i| local_fit(fixes, i, window_s, noise, along)).collect()
}

/// The local cubic about fix `i` over `window_s`.
fn local_fit(
    fixes: &[Observed],
    i: usize,
    window_s: f64,
    noise: FixNoise,
    along: &[Option<(f64, [f64; 2])>],
) -> Smoothed {
    let (wp, wv) = (1.0 / (noise.position_m * noise.position_m), 1.0 / (noise.speed_m_s * noise.speed_m_s));
    let n = fixes.len();
    let (first, last) = (fixes[0].t, fixes[n - 1].t);
    let ti = fixes[i].t;
    // The window keeps its length near the log's ends, inside the log (the nearest
    // neighbours, as LOESS takes them), so an end is fitted from as many fixes as the middle.
    let start = (ti - 0.5 * window_s).min(last - window_s).max(first);
    let end = start + window_s;
    let half = (ti - start).max(end - ti);
    let (lo, hi) = (fixes.partition_point(|f| f.t < start), fixes.partition_point(|f| f.t <= end));
    let mut m = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    let mut add = |row: SVector<f64, 8>, value: f64, kernel: f64, weight: f64| {
        m += kernel * weight * row * row.transpose();
        b += kernel * weight * value * row;
    };
    let mut rows = 0;
    for j in lo..hi {
        let f = &fixes[j];
        // Scaled by the half-width, so the normal equations stay well conditioned.
        let d = (f.t - ti) / half;
        let u = d.abs().min(1.0);
        let w = (1.0 - u * u * u).powi(3);
        let phi = [1.0, d, d * d, d * d * d];
        let dphi = [0.0, 1.0, 2.0 * d, 3.0 * d * d];
        let mut px = SVector::<f64, 8>::zeros();
        let mut py = SVector::<f64, 8>::zeros();
        for k in 0..4 {
            px[k] = phi[k];
            py[4 + k] = phi[k];
        }
        add(px, f.x, w, wp);
        add(py, f.y, w, wp);
        rows += 1;
        if let Some(Some((s, dir))) = along.get(j) {
            // Velocity rows in the scaled time: c'(d) / half is m/s.
            let mut a = SVector::<f64, 8>::zeros();
            let mut c = SVector::<f64, 8>::zeros();
            for k in 0..4 {
                a[k] = dir[0] * dphi[k] / half;
                a[4 + k] = dir[1] * dphi[k] / half;
                c[k] = dir[1] * dphi[k] / half;
                c[4 + k] = -dir[0] * dphi[k] / half;
            }
            add(a, *s, w, wv);
            if f.course.is_some() {
                add(c, 0.0, w, wv);
            }
        }
    }
    match m.cholesky() {
        Some(ch) if rows >= 5 => {
            let c = ch.solve(&b);
            Smoothed {
                t: ti,
                p: [c[0], c[4]],
                v: [c[1] / half, c[5] / half],
                a: [2.0 * c[2] / (half * half), 2.0 * c[6] / (half * half)],
            }
        }
        // Too few fixes in the window for a cubic: the fix as it is, the slope to the next.
        _ => {
            let j = (i + 1).min(n - 1).max(1);
            let dt = fixes[j].t - fixes[j - 1].t;
            Smoothed {
                t: ti,
                p: [fixes[i].x, fixes[i].y],
                v: [(fixes[j].x - fixes[j - 1].x) / dt, (fixes[j].y - fixes[j - 1].y) / dt],
                a: [0.0, 0.0],
            }
        }
    }
}

/// The log's opening straight: one constant velocity from the first fix to `end_t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Straight {
    /// Where the straight ends, s.
    pub end_t: f64,
    /// The position at the first fix, m.
    pub p0: [f64; 2],
    /// The velocity, m/s.
    pub v: [f64; 2],
}

/// The shortest opening straight worth fitting, s.
const MIN_STRAIGHT_S: f64 = 20.0;
/// The longest opening straight fitted, s: the cable forgets its start in about 450 s, and
/// ten minutes of fixes give the straight's velocity to millimetres a second.
const MAX_STRAIGHT_S: f64 = 600.0;
/// The straight is tried this much longer each time, s.
const STRAIGHT_STEP_S: f64 = 10.0;

/// The log's opening straight, in two steps. First, how long it may be: the longest stretch
/// from the first fix (at least 20 s and at most 600 s, tried in 10 s steps) over which one
/// constant velocity
/// fits the positions and speeds as well as their noise allows (a χ² within three of its
/// standard deviations of its degrees of freedom). Such a test notices a gentle maneuver only
/// once it has grown out of the noise, so, second, where it starts: the time `τ` (in 1 s
/// steps, up to that length) that best fits, to 30 s past that length, one velocity before
/// `τ` and a quadratic in `t - τ` added after it (the start of a speed change or a turn of
/// changing rate). A crew's log starts on the line, and over a straight the one velocity of
/// all its fixes is far better known than a local cubic gives it at the log's end; `None`
/// where the log opens in a maneuver.
pub fn opening_straight(fixes: &[Observed], noise: FixNoise) -> Option<Straight> {
    let t0 = fixes.first()?.t;
    let t_end = fixes[fixes.len() - 1].t;
    let mut longest = None;
    let mut end = t0 + MIN_STRAIGHT_S;
    let mut broken = false;
    while end <= t_end.min(t0 + MAX_STRAIGHT_S) {
        let n = fixes.partition_point(|f| f.t <= end);
        match straight_fit(&fixes[..n], None, noise) {
            Some((fit, chi2, dof)) if chi2 <= dof + 3.0 * (2.0 * dof).sqrt() => longest = Some((end, fit)),
            _ => {
                broken = true;
                break;
            }
        }
        end += STRAIGHT_STEP_S;
    }
    let (longest, fit) = longest?;
    if !broken {
        // Straight as far as it is looked at: no maneuver to place.
        return Some(Straight { end_t: longest, ..fit });
    }
    let span = &fixes[..fixes.partition_point(|f| f.t <= (longest + MANEUVER_FIT_S).min(t_end))];
    // From the first fix on: where the maneuver fits best as starting before the shortest
    // straight, the log opens in it.
    let mut best: Option<(Straight, f64)> = None;
    let mut tau = t0;
    while tau <= longest + 1e-9 {
        if let Some((fit, chi2, _)) = straight_fit(span, Some(tau), noise) {
            if best.is_none_or(|(_, c)| chi2 <= c) {
                best = Some((Straight { end_t: tau, ..fit }, chi2));
            }
        }
        tau += 1.0;
    }
    best.map(|(s, _)| s).filter(|s| s.end_t >= t0 + MIN_STRAIGHT_S)
}

/// How far past the straight's longest the maneuver's start is fitted, s.
const MANEUVER_FIT_S: f64 = 30.0;

/// One constant velocity fitted to `fixes` (positions, then speeds along the course or along
/// the positions' own direction), after `maneuver` with a quadratic in velocity added, with
/// its χ² and degrees of freedom.
fn straight_fit(fixes: &[Observed], maneuver: Option<f64>, noise: FixNoise) -> Option<(Straight, f64, f64)> {
    let (t0, x0, y0) = (fixes[0].t, fixes[0].x, fixes[0].y);
    let unknowns = if maneuver.is_some() { 8 } else { 4 };
    let (wp, wv) = (1.0 / (noise.position_m * noise.position_m), 1.0 / (noise.speed_m_s * noise.speed_m_s));
    // Unknowns: x0, y0, vx, vy, then (after the maneuver's start) ax, ay, bx, by; positions
    // about the first fix. The normal equations are summed as the rows come, and the χ² is
    // `Σ w y² - c·b` at their solution.
    let solve = |dir: Option<[f64; 2]>| -> Option<(SVector<f64, 8>, f64, f64)> {
        let mut m = SMatrix::<f64, 8, 8>::zeros();
        let mut b = SVector::<f64, 8>::zeros();
        let (mut yy, mut rows) = (0.0, 0usize);
        let mut add = |r: SVector<f64, 8>, y: f64, w: f64| {
            m += w * r * r.transpose();
            b += w * y * r;
            yy += w * y * y;
            rows += 1;
        };
        for f in fixes {
            let dt = f.t - t0;
            let h = maneuver.map_or(0.0, |tau| (f.t - tau).max(0.0));
            let row = |pos: bool, ex: f64, ey: f64| {
                let (basis, lin, quad) = if pos { (dt, 0.5 * h * h, h * h * h / 3.0) } else { (1.0, h, h * h) };
                let (px, py) = if pos { (ex, ey) } else { (0.0, 0.0) };
                SVector::<f64, 8>::from([px, py, ex * basis, ey * basis, ex * lin, ey * lin, ex * quad, ey * quad])
            };
            add(row(true, 1.0, 0.0), f.x - x0, wp);
            add(row(true, 0.0, 1.0), f.y - y0, wp);
            if let Some(s) = f.speed {
                let u = match (f.course, dir) {
                    (Some(c), _) => [c.sin(), c.cos()],
                    (None, Some(u)) => u,
                    (None, None) => continue,
                };
                add(row(false, u[0], u[1]), s, wv);
                if f.course.is_some() {
                    add(row(false, u[1], -u[0]), 0.0, wv);
                }
            }
        }
        // Without a maneuver its columns are empty: held at zero.
        for k in unknowns..8 {
            m[(k, k)] = 1.0;
        }
        let c = m.cholesky()?.solve(&b);
        Some((c, (yy - c.dot(&b)).max(0.0), rows as f64 - unknowns as f64))
    };
    let (mut c, mut chi2, mut dof) = solve(None)?;
    if fixes.iter().any(|f| f.speed.is_some() && f.course.is_none()) {
        let norm = c[2].hypot(c[3]);
        if norm > 1e-9 {
            (c, chi2, dof) = solve(Some([c[2] / norm, c[3] / norm]))?;
        }
    }
    let straight = Straight { end_t: fixes[fixes.len() - 1].t, p0: [x0 + c[0], y0 + c[1]], v: [c[2], c[3]] };
    (dof > 0.0).then_some((straight, chi2, dof))
}

/// The smoothed track with its opening straight held: the straight's line up to half a window
/// before its end, then blended into the local fits (a smoothstep over that half window), so
/// the tow starts from the straight's velocity and the path joins the fits without a kink.
pub fn hold_straight(track: &mut [Smoothed], straight: &Straight, window_s: f64) {
    let t0 = track.first().map_or(0.0, |s| s.t);
    let blend_end = straight.end_t;
    let blend_start = (blend_end - 0.5 * window_s).max(t0);
    for s in track.iter_mut().filter(|s| s.t < blend_end) {
        let dt = s.t - t0;
        let line = ([straight.p0[0] + straight.v[0] * dt, straight.p0[1] + straight.v[1] * dt], straight.v);
        let (beta, dbeta) = if s.t <= blend_start {
            (0.0, 0.0)
        } else {
            let h = blend_end - blend_start;
            let u = (s.t - blend_start) / h;
            (u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u) / h)
        };
        for k in 0..2 {
            let (p, v) = (s.p[k], s.v[k]);
            s.p[k] = line.0[k] + beta * (p - line.0[k]);
            s.v[k] = line.1[k] + beta * (v - line.1[k]) + dbeta * (p - line.0[k]);
            s.a[k] *= beta;
        }
    }
}

/// The track made consistent, as a cable must be towed along it: the positions become the
/// integral of the smoothed velocities (each step the cubic Hermite's integral from the ends'
/// velocities and accelerations), plus their offset from the smoothed positions, itself
/// smoothed over `position_window_s` (positions only). Positions smoothed fix by fix carry
/// noise from one fix to the next that their velocities do not, and a path through both would
/// accelerate back and forth between every pair of fixes; integrated, the track's velocity is
/// the logged speeds' below periods of about `position_window_s` and the positions' above.
pub fn integrate(track: &mut [Smoothed], position_window_s: f64, noise: FixNoise) {
    let n = track.len();
    if n < 2 {
        return;
    }
    let mut q = vec![[0.0f64; 2]; n];
    for i in 1..n {
        let (a, b) = (&track[i - 1], &track[i]);
        let h = b.t - a.t;
        for k in 0..2 {
            q[i][k] = q[i - 1][k] + 0.5 * h * (a.v[k] + b.v[k]) + h * h * (a.a[k] - b.a[k]) / 12.0;
        }
    }
    let offsets: Vec<Observed> = track
        .iter()
        .zip(&q)
        .map(|(s, qi)| Observed { t: s.t, x: s.p[0] - qi[0], y: s.p[1] - qi[1], speed: None, course: None })
        .collect();
    let level = smooth(&offsets, position_window_s, noise);
    for ((s, qi), c) in track.iter_mut().zip(&q).zip(&level) {
        for k in 0..2 {
            s.p[k] = qi[k] + c.p[k];
            s.v[k] += c.v[k];
            s.a[k] += c.a[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(t: f64) -> (f64, f64, f64, f64) {
        // A 600 m turn at 3 m/s.
        let w = 3.0 / 600.0;
        (600.0 * (w * t).sin(), 600.0 * (1.0 - (w * t).cos()), 3.0 * (w * t).cos(), 3.0 * (w * t).sin())
    }

    #[test]
    fn a_noise_free_turn_is_kept_and_speeds_agree_with_positions() {
        let noise = FixNoise { position_m: 2.0, speed_m_s: 0.05 };
        let window = 60.0;
        for logged in [false, true] {
            let fixes: Vec<Observed> = (0..300)
                .map(|k| {
                    let t = k as f64;
                    let (x, y, vx, vy) = circle(t);
                    let (speed, course) = if logged { (Some(vx.hypot(vy)), Some(vx.atan2(vy))) } else { (None, None) };
                    Observed { t, x, y, speed, course }
                })
                .collect();
            let out = smooth(&fixes, window, noise);
            for s in &out[30..270] {
                let (x, y, vx, vy) = circle(s.t);
                assert!((s.p[0] - x).abs() < 1e-3 && (s.p[1] - y).abs() < 1e-3, "{s:?}");
                assert!((s.v[0] - vx).abs() < 1e-4 && (s.v[1] - vy).abs() < 1e-4, "{s:?}");
                // The centripetal acceleration, 3² / 600.
                assert!((s.a[0].hypot(s.a[1]) - 0.015).abs() < 1e-4, "{s:?}");
            }
        }
    }

    #[test]
    fn a_speed_without_a_course_is_taken_along_the_track() {
        let noise = FixNoise { position_m: 2.0, speed_m_s: 0.05 };
        // Positions say 3 m/s north; the logged speeds say 3.1: the fit follows the speeds.
        let fixes: Vec<Observed> = (0..200)
            .map(|k| Observed { t: k as f64, x: 0.0, y: 3.0 * k as f64, speed: Some(3.1), course: None })
            .collect();
        let out = smooth(&fixes, 60.0, noise);
        let v = out[100].v;
        // Along the track, and nearer the speeds than the positions (the weights as 2 m and
        // 0.05 m/s say).
        assert!(v[0].abs() < 1e-6 && v[1] > 3.08 && v[1] < 3.1, "{v:?}");
    }

    /// A 3 m/s straight north for `straight` s, then a speed change at 0.01 m/s² and a turn at
    /// a rate growing by 0.01 deg/s each second: positions and velocity at `t`.
    fn opening(t: f64, straight: f64) -> ([f64; 2], [f64; 2]) {
        let velocity = |s: f64| {
            let m = (s - straight).max(0.0);
            let (v, psi) = (3.0 + 0.01 * m, (0.005 * m * m).to_radians());
            [v * psi.sin(), v * psi.cos()]
        };
        let (mut p, h) = ([0.0, 0.0], 0.01);
        let steps = (t / h).round() as usize;
        for k in 0..steps {
            let v = velocity((k as f64 + 0.5) * h);
            p[0] += h * v[0];
            p[1] += h * v[1];
        }
        (p, velocity(t))
    }

    #[test]
    fn the_opening_straight_ends_where_the_maneuver_starts() {
        let noise = FixNoise { position_m: 2.0, speed_m_s: 0.05 };
        let fixes: Vec<Observed> = (0..300)
            .map(|k| {
                let t = k as f64;
                let (p, v) = opening(t, 100.0);
                Observed { t, x: p[0], y: p[1], speed: Some(v[0].hypot(v[1])), course: Some(v[0].atan2(v[1])) }
            })
            .collect();
        let s = opening_straight(&fixes, noise).unwrap();
        assert!((s.end_t - 100.0).abs() <= 3.0, "{s:?}");
        assert!(s.v[0].abs() < 1e-3 && (s.v[1] - 3.0).abs() < 1e-3, "{s:?}");
        // A log that opens in the maneuver has no straight.
        let late: Vec<Observed> = fixes[100..].iter().map(|f| Observed { t: f.t - 100.0, ..*f }).collect();
        assert_eq!(opening_straight(&late, noise), None);
    }

    #[test]
    fn the_integrated_track_keeps_a_turn_and_its_positions_follow_its_velocities() {
        let noise = FixNoise { position_m: 2.0, speed_m_s: 0.05 };
        let fixes: Vec<Observed> = (0..400)
            .map(|k| {
                let t = k as f64;
                let (x, y, vx, vy) = circle(t);
                Observed { t, x, y, speed: Some(vx.hypot(vy)), course: Some(vx.atan2(vy)) }
            })
            .collect();
        let mut track = smooth(&fixes, 30.0, noise);
        integrate(&mut track, 200.0, noise);
        for s in &track[20..380] {
            let (x, y, vx, vy) = circle(s.t);
            assert!((s.p[0] - x).abs() < 1e-3 && (s.p[1] - y).abs() < 1e-3, "{s:?}");
            assert!((s.v[0] - vx).abs() < 1e-4 && (s.v[1] - vy).abs() < 1e-4, "{s:?}");
        }
        // Noisy positions: each step's displacement is its velocities' trapezoid to within
        // the acceleration term and the level's slow drift, so the path between fixes does
        // not jerk.
        let mut state = 7u64;
        let mut gauss = || {
            let mut u = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (a, b) = (u(), u());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        let noisy: Vec<Observed> =
            fixes.iter().map(|f| Observed { x: f.x + 2.0 * gauss(), y: f.y + 2.0 * gauss(), ..*f }).collect();
        let raw = smooth(&noisy, 30.0, noise);
        let mut track = raw.clone();
        integrate(&mut track, 200.0, noise);
        let jerk = |t: &[Smoothed]| {
            t.windows(2)
                .map(|w| {
                    let h = w[1].t - w[0].t;
                    (0..2)
                        .map(|k| (w[1].p[k] - w[0].p[k] - 0.5 * h * (w[0].v[k] + w[1].v[k])).abs())
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max)
        };
        // Here 0.18 m fix by fix, 0.004 m integrated.
        assert!(jerk(&track) < 0.01, "{}", jerk(&track));
        assert!(jerk(&raw) > 10.0 * jerk(&track), "{} against {}", jerk(&raw), jerk(&track));
    }

    #[test]
    fn a_long_straight_is_fitted_to_its_first_ten_minutes() {
        let noise = FixNoise { position_m: 2.0, speed_m_s: 0.05 };
        let mut state = 3u64;
        let mut u = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64 - 0.5
        };
        // An hour north at 3 m/s, the fixes off by up to 3 m and the speeds by 0.05 m/s.
        let fixes: Vec<Observed> = (0..3600)
            .map(|k| {
                let t = k as f64;
                Observed {
                    t,
                    x: 6.0 * u(),
                    y: 3.0 * t + 6.0 * u(),
                    speed: Some(3.0 + 0.1 * u()),
                    course: Some(0.01 * u()),
                }
            })
            .collect();
        let s = opening_straight(&fixes, noise).unwrap();
        assert_eq!(s.end_t, 600.0);
        assert!(s.v[0].abs() < 0.01 && (s.v[1] - 3.0).abs() < 0.01, "{s:?}");
    }
}
