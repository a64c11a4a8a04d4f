//! Measurements: what the controller is given, and the sensors that make them from the truth
//! (with their noise, their rates and their dropouts). Only [`super::fly`]'s loop builds a
//! [`Truth`]; the controller's input is [`Measurement`]s alone.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{Control, SensorKind};

/// One reading.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "sensor", rename_all = "snake_case")]
pub enum Reading {
    /// Position (east, north, m) and velocity over ground (m/s).
    Gnss {
        /// East, m.
        x: f64,
        /// North, m.
        y: f64,
        /// East velocity, m/s.
        vx: f64,
        /// North velocity, m/s.
        vy: f64,
    },
    /// Velocity through the water: along the heading and across it (to starboard), m/s.
    Log {
        /// Along the heading, m/s.
        along_m_s: f64,
        /// Across it, to starboard, m/s.
        across_m_s: f64,
    },
    /// The compass, degrees.
    Heading {
        /// Heading, degrees.
        deg: f64,
    },
    /// The array's depth sensors, m, in the order of their positions.
    Depth {
        /// Depths, m.
        m: Vec<f64>,
    },
    /// The load cell: the tow tension, N.
    Tension {
        /// Tension, N.
        n: f64,
    },
}

/// A reading and when it was taken (s of the maneuver).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measurement {
    /// Time, s from the maneuver's start (negative in the run-in).
    pub t: f64,
    /// What was read.
    pub reading: Reading,
}

/// The truth at one instant, as the sensors see it.
#[derive(Clone, Debug, PartialEq)]
pub struct Truth {
    /// Time, s from the maneuver's start.
    pub t: f64,
    /// The vessel's position (east, north), m.
    pub position: [f64; 2],
    /// Its velocity over ground, m/s.
    pub velocity: [f64; 2],
    /// Its true heading, degrees.
    pub heading_deg: f64,
    /// The current at the surface, m/s.
    pub surface_current: [f64; 2],
    /// The true depth at each depth sensor, m.
    pub sensor_depths: Vec<f64>,
    /// The tow tension, N.
    pub tow_tension_n: f64,
}

/// The vessel's sensors: each reads at its rate from its first reading on, with its noise
/// (normal, from its own ChaCha8 stream), and is silent through its dropouts.
#[derive(Clone, Debug)]
pub struct Sensors {
    control: Control,
    /// The compass's bias, degrees (the uncertainty's heading error, under feedback).
    compass_bias_deg: f64,
    rng: ChaCha8Rng,
    /// The next reading time of each sensor, in [`SensorKind::ALL`]'s order.
    next: [f64; 5],
}

/// The generator stream of run `run`'s sensors: apart from the world's own draws (stream
/// `run`), so adding sensors changes no world.
fn stream(run: usize) -> u64 {
    (1u64 << 40) | run as u64
}

impl Sensors {
    /// The sensors `control` declares, first reading at `t0`, their noise from `seed`'s
    /// stream for run `run`, the compass off by `compass_bias_deg`.
    pub fn new(control: &Control, compass_bias_deg: f64, seed: u64, run: usize, t0: f64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream(run));
        Self { control: control.clone(), compass_bias_deg, rng, next: [t0; 5] }
    }

    fn normal(&mut self, std: f64) -> f64 {
        if std == 0.0 {
            return 0.0;
        }
        let unit = |rng: &mut ChaCha8Rng| (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let (u1, u2) = (unit(&mut self.rng).max(f64::MIN_POSITIVE), unit(&mut self.rng));
        std * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The readings due at `truth.t`.
    pub fn read(&mut self, truth: &Truth) -> Vec<Measurement> {
        let mut out = Vec::new();
        let s = self.control.sensors.clone();
        for (i, kind) in SensorKind::ALL.into_iter().enumerate() {
            let rate = match kind {
                SensorKind::Gnss => s.gnss.rate_hz,
                SensorKind::Log => s.log.rate_hz,
                SensorKind::Heading => s.heading.rate_hz,
                SensorKind::Depth => match &s.depth {
                    Some(d) => d.rate_hz,
                    None => continue,
                },
                SensorKind::Tension => match &s.tension {
                    Some(n) => n.rate_hz,
                    None => continue,
                },
            };
            // Due: a reading at every multiple of its period, taken at the tick that reaches it.
            if truth.t < self.next[i] - 1e-9 {
                continue;
            }
            while self.next[i] <= truth.t + 1e-9 {
                self.next[i] += 1.0 / rate;
            }
            if self.control.silent(kind, truth.t) {
                continue;
            }
            let reading = match kind {
                SensorKind::Gnss => Reading::Gnss {
                    x: truth.position[0] + self.normal(s.gnss.position_std_m),
                    y: truth.position[1] + self.normal(s.gnss.position_std_m),
                    vx: truth.velocity[0] + self.normal(s.gnss.velocity_std_m_s),
                    vy: truth.velocity[1] + self.normal(s.gnss.velocity_std_m_s),
                },
                SensorKind::Log => {
                    let h = truth.heading_deg.to_radians();
                    let w =
                        [truth.velocity[0] - truth.surface_current[0], truth.velocity[1] - truth.surface_current[1]];
                    Reading::Log {
                        along_m_s: w[0] * h.sin() + w[1] * h.cos() + self.normal(s.log.std),
                        across_m_s: w[0] * h.cos() - w[1] * h.sin() + self.normal(s.log.std),
                    }
                }
                SensorKind::Heading => Reading::Heading {
                    deg: crate::angle::heading_deg(
                        truth.heading_deg + self.compass_bias_deg + self.normal(s.heading.std),
                    ),
                },
                SensorKind::Depth => {
                    let std = s.depth.as_ref().map_or(0.0, |d| d.std_m);
                    Reading::Depth { m: truth.sensor_depths.iter().map(|d| d + self.normal(std)).collect() }
                }
                SensorKind::Tension => {
                    let std = s.tension.as_ref().map_or(0.0, |n| n.std);
                    Reading::Tension { n: truth.tow_tension_n * (1.0 + self.normal(std)) }
                }
            };
            out.push(Measurement { t: truth.t, reading });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Dropout, Gnss, Noise, SensorSet};

    fn control(noise: f64) -> Control {
        let n = Noise { std: noise, rate_hz: 1.0 };
        Control {
            replan_interval_s: 60.0,
            replan_max_iterations: 30,
            band_margin_m: 0.0,
            run_in_s: 0.0,
            hold_after_s: 0.0,
            time_step_s: 0.5,
            line_speed_m_s: [3.0, 3.0],
            sensors: SensorSet {
                gnss: Gnss { position_std_m: 2.0 * noise, velocity_std_m_s: noise, rate_hz: 1.0 },
                log: n,
                heading: Noise { std: noise, rate_hz: 0.5 },
                depth: None,
                tension: Some(n),
            },
            dropouts: vec![Dropout { sensor: SensorKind::Gnss, from_s: 3.0, until_s: 5.0 }],
        }
    }

    fn truth(t: f64) -> Truth {
        Truth {
            t,
            position: [10.0, 20.0],
            velocity: [0.0, 3.0],
            heading_deg: 0.0,
            surface_current: [0.2, 0.1],
            sensor_depths: Vec::new(),
            tow_tension_n: 1000.0,
        }
    }

    #[test]
    fn sensors_read_at_their_rates_exactly_without_noise_and_fall_silent_in_a_dropout() {
        let mut s = Sensors::new(&control(0.0), 1.5, 1, 0, 0.0);
        let mut gnss = Vec::new();
        let mut headings = 0;
        for k in 0..16 {
            let t = 0.5 * k as f64;
            for m in s.read(&truth(t)) {
                match m.reading {
                    Reading::Gnss { x, .. } => {
                        assert_eq!(x, 10.0);
                        gnss.push(m.t);
                    }
                    Reading::Log { along_m_s, across_m_s } => {
                        // Through the water: the velocity over ground less the current, in
                        // the vessel's axes (heading north: along is north, across is east).
                        assert!((along_m_s - 2.9).abs() < 1e-12 && (across_m_s + 0.2).abs() < 1e-12);
                    }
                    Reading::Heading { deg } => {
                        assert!((deg - 1.5).abs() < 1e-12, "the compass's bias");
                        headings += 1;
                    }
                    Reading::Tension { n } => assert_eq!(n, 1000.0),
                    Reading::Depth { .. } => panic!("no depth sensors declared"),
                }
            }
        }
        assert_eq!(gnss, vec![0.0, 1.0, 2.0, 5.0, 6.0, 7.0], "1 Hz, silent from 3 s to 5 s");
        assert_eq!(headings, 4, "0.5 Hz over 8 s");
    }

    #[test]
    fn noise_is_drawn_from_the_seed_and_the_run_alone() {
        let read = |seed, run| {
            let mut s = Sensors::new(&control(0.1), 0.0, seed, run, 0.0);
            (0..10).flat_map(|k| s.read(&truth(k as f64))).collect::<Vec<_>>()
        };
        assert_eq!(read(3, 4), read(3, 4));
        assert_ne!(read(3, 4), read(3, 5));
        assert_ne!(read(3, 4), read(2, 4));
    }
}
