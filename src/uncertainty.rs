//! Uncertainty as the core holds it: each quantity's validated spread, the worlds drawn from
//! them (ChaCha8, one stream per run from the seed: run `i` draws the same numbers on every
//! machine, with any thread count and in any shard), and the corners robust planning takes.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::model::{AddedMassLaw, CableModel, CurrentProfile, Morison, TailModel};
use crate::motion::{Knot, KnotPath};

/// A validated spread.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Spread {
    /// Exact.
    Exact(f64),
    /// Uniform on `[low, high]`.
    Uniform(f64, f64),
    /// Normal `(mean, std)`, truncated at 3 std.
    Normal(f64, f64),
}

impl Spread {
    /// The values it can take.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Spread::Exact(v) => (v, v),
            Spread::Uniform(a, b) => (a, b),
            Spread::Normal(m, s) => (m - 3.0 * s, m + 3.0 * s),
        }
    }

    fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Spread::Exact(v) => v,
            Spread::Uniform(a, b) => a + (b - a) * unit(rng),
            Spread::Normal(m, s) => loop {
                // Box-Muller on the portable unit draws; truncated by rejection.
                let (u1, u2) = (unit(rng).max(f64::MIN_POSITIVE), unit(rng));
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                if z.abs() <= 3.0 {
                    break m + s * z;
                }
            },
        }
    }
}

/// A uniform draw on [0, 1) from the top 53 bits: the same on every machine.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The validated uncertainty.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Uncertainty {
    /// Current speed, m/s.
    pub current_speed_m_s: Spread,
    /// Current direction, degrees.
    pub current_direction_deg: Spread,
    /// Scale of the scene's current profile.
    pub current_scale: Spread,
    /// Speed error.
    pub speed_error: Spread,
    /// Cross-track error, m.
    pub cross_track_m: Spread,
    /// Heading error, degrees.
    pub heading_error_deg: Spread,
    /// Drag scale.
    pub drag_scale: Spread,
    /// Added-mass scale.
    pub added_mass_scale: Spread,
    /// Weight scale.
    pub weight_scale: Spread,
    /// The forecast's error, m/s.
    pub current_error_m_s: Spread,
    /// Its direction, degrees.
    pub current_error_direction_deg: Spread,
}

/// One sampled world.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Current speed, m/s.
    pub current_speed_m_s: f64,
    /// Current direction (toward), degrees.
    pub current_direction_deg: f64,
    /// Scale of the scene's current profile.
    pub current_scale: f64,
    /// Speed error.
    pub speed_error: f64,
    /// Cross-track error, m.
    pub cross_track_m: f64,
    /// Heading error, degrees.
    pub heading_error_deg: f64,
    /// Drag scale.
    pub drag_scale: f64,
    /// Added-mass scale.
    pub added_mass_scale: f64,
    /// Weight scale.
    pub weight_scale: f64,
    /// The forecast's error, m/s.
    pub current_error_m_s: f64,
    /// Its direction (toward), degrees.
    pub current_error_direction_deg: f64,
}

impl Uncertainty {
    /// Run `run`'s world from `seed`: ChaCha8 seeded from `seed`, stream `run`, drawn in a
    /// fixed order (an exact quantity draws nothing).
    pub fn sample(&self, seed: u64, run: usize) -> Sample {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(run as u64);
        Sample {
            current_speed_m_s: self.current_speed_m_s.draw(&mut rng),
            current_direction_deg: self.current_direction_deg.draw(&mut rng),
            current_scale: self.current_scale.draw(&mut rng),
            speed_error: self.speed_error.draw(&mut rng),
            cross_track_m: self.cross_track_m.draw(&mut rng),
            heading_error_deg: self.heading_error_deg.draw(&mut rng),
            drag_scale: self.drag_scale.draw(&mut rng),
            added_mass_scale: self.added_mass_scale.draw(&mut rng),
            weight_scale: self.weight_scale.draw(&mut rng),
            // Drawn last: a file without them keeps every earlier draw.
            current_error_m_s: self.current_error_m_s.draw(&mut rng),
            current_error_direction_deg: self.current_error_direction_deg.draw(&mut rng),
        }
    }
}

impl Sample {
    /// The nominal world: nothing scaled, moved or replaced.
    pub fn nominal() -> Self {
        Self {
            current_speed_m_s: 0.0,
            current_direction_deg: 0.0,
            current_scale: 1.0,
            speed_error: 0.0,
            cross_track_m: 0.0,
            heading_error_deg: 0.0,
            drag_scale: 1.0,
            added_mass_scale: 1.0,
            weight_scale: 1.0,
            current_error_m_s: 0.0,
            current_error_direction_deg: 0.0,
        }
    }

    /// A planned track as this world's vessel flies it: rotated about its first knot by the
    /// heading error, offset to starboard of the first heading by the cross-track error, and
    /// flown `1 + speed_error` times as fast (so it ends at [`Sample::flown_duration`]).
    pub fn fly(&self, path: &KnotPath) -> KnotPath {
        let knots = path.knots();
        let Some(first) = knots.first().copied() else {
            return path.clone();
        };
        let k = 1.0 + self.speed_error;
        let turn = self.heading_error_deg.to_radians();
        let (c, s) = (turn.cos(), turn.sin());
        let shift = [self.cross_track_m * first.psi.cos(), -self.cross_track_m * first.psi.sin()];
        let flown = knots
            .iter()
            .map(|kn| {
                let (dx, dy) = (kn.x - first.x, kn.y - first.y);
                Knot {
                    t: kn.t / k,
                    x: first.x + dx * c + dy * s + shift[0],
                    y: first.y - dx * s + dy * c + shift[1],
                    psi: kn.psi + turn,
                    v: kn.v * k,
                    r: kn.r * k,
                }
            })
            .collect();
        KnotPath::new(flown)
    }

    /// How long this world's vessel takes over a planned track of `duration` s.
    pub fn flown_duration(&self, duration: f64) -> f64 {
        duration / (1.0 + self.speed_error)
    }

    /// The names of the sampled values, in the order of [`Sample::values`].
    pub const NAMES: [&'static str; 11] = [
        "current_speed_m_s",
        "current_direction_deg",
        "current_scale",
        "speed_error",
        "cross_track_m",
        "heading_error_deg",
        "drag_scale",
        "added_mass_scale",
        "weight_scale",
        "current_error_m_s",
        "current_error_direction_deg",
    ];

    /// The sampled values.
    pub fn values(&self) -> [f64; 11] {
        [
            self.current_speed_m_s,
            self.current_direction_deg,
            self.current_scale,
            self.speed_error,
            self.cross_track_m,
            self.heading_error_deg,
            self.drag_scale,
            self.added_mass_scale,
            self.weight_scale,
            self.current_error_m_s,
            self.current_error_direction_deg,
        ]
    }
}

impl Spread {
    /// The values a corner takes: a range's ends, a normal's mean +- 2 std (what 95 % of its
    /// draws keep inside), an exact value alone.
    pub fn corner_values(&self) -> Vec<f64> {
        match *self {
            Spread::Exact(v) => vec![v],
            Spread::Uniform(a, b) if a == b => vec![a],
            Spread::Uniform(a, b) => vec![a, b],
            Spread::Normal(m, 0.0) => vec![m],
            Spread::Normal(m, s) => vec![m - 2.0 * s, m + 2.0 * s],
        }
    }

    /// The directions a corner takes, degrees: eight around the circle for a full turn, five
    /// from end to end of a narrower range.
    pub(crate) fn corner_directions(&self) -> Vec<f64> {
        let v = self.corner_values();
        let (lo, hi) = (v[0], v[v.len() - 1]);
        if hi - lo >= 360.0 - 1e-9 {
            (0..8).map(|i| lo + 45.0 * i as f64).collect()
        } else if hi > lo {
            (0..5).map(|i| lo + (hi - lo) * i as f64 / 4.0).collect()
        } else {
            vec![lo]
        }
    }

    pub(crate) fn is_exact(&self) -> bool {
        self.corner_values().len() == 1
    }
}

impl Sample {
    /// The world this sample describes, from `model`'s: drag, added mass and weight scaled,
    /// the current scaled, replaced by a uniform one or with the forecast's error added. The
    /// vessel's errors (speed, cross track, heading) are the motion's, not the model's: a
    /// robust plan's scenarios have none. The same numbers, operation for operation, as the
    /// scene with the sample applied, built again.
    pub fn world(&self, model: &CableModel) -> CableModel {
        let mut m = model.clone();
        for sec in &mut m.sections {
            sec.hydro.cn *= self.drag_scale;
            sec.hydro.ct *= self.drag_scale;
            sec.hydro.ca *= self.added_mass_scale;
            sec.weight *= self.weight_scale;
            if sec.added_mass.is_some() {
                sec.added_mass = Some(Morison.added_mass(&sec.hydro));
            }
        }
        if let TailModel::Drogue { drag_area, weight, .. } = &mut m.tail {
            *drag_area *= self.drag_scale;
            *weight *= self.weight_scale;
        }
        m.current = m.current.scaled(self.current_scale);
        if self.current_speed_m_s != 0.0 {
            // A drawn current replaces the scene's, tide and all: uniform and steady.
            let th = self.current_direction_deg.to_radians();
            let v = [self.current_speed_m_s * th.sin(), self.current_speed_m_s * th.cos()];
            m.current = CurrentProfile::new(vec![(0.0, v)]).into();
        }
        if self.current_error_m_s != 0.0 {
            let th = self.current_error_direction_deg.to_radians();
            m.current = m.current.plus([self.current_error_m_s * th.sin(), self.current_error_m_s * th.cos()]);
        }
        m
    }
}
