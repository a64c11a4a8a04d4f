//! Shared helpers: scenes built in code, a small random generator.
#![allow(dead_code)]

pub mod mutate;

use towcable::scene::*;

pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

pub fn section(length: f64, d: f64, mass: f64, weight: f64, ea: f64, cn: f64, ct: f64) -> SectionSpec {
    SectionSpec {
        name: None,
        length_m: length,
        diameter_m: d,
        mass_kg_m: mass,
        weight_in_water_n_m: weight,
        ea_n: ea,
        ei_n_m2: 0.0,
        gj_n_m2: 0.0,
        cn,
        ct,
        ca: 1.0,
        a2_n_m: 0.0,
        a3_n_m: 0.0,
    }
}

/// The reference tow of the spine issue, straight at `speed`.
pub fn reference_tow(speed: f64, segments: usize, effects: &[&str]) -> Scene {
    Scene {
        schema: None,
        name: Some("reference tow".into()),
        description: None,
        cable: CableSpec {
            sections: vec![
                SectionSpec { ei_n_m2: 500.0, gj_n_m2: 200.0, ..section(1000.0, 0.03, 2.2, 14.5, 5e7, 1.5, 0.01) },
                SectionSpec { ei_n_m2: 50.0, gj_n_m2: 20.0, ..section(300.0, 0.08, 5.25, 1.0, 2e6, 1.5, 0.005) },
            ],
        },
        tail: TailSpec::Drogue(DrogueSpec { drag_area_m2: 0.05, weight_in_water_n: 0.0, mass_kg: 0.0 }),
        water: WaterSpec::default(),
        tow_point: TowPointSpec {
            depth_m: 0.0,
            start: Some(StartSpec { x_m: 0.0, y_m: 0.0, heading_deg: 0.0, speed_m_s: speed }),
            legs: vec![],
            series: None,
            knots: None,
            log: None,
            end: EndSpec::Pinned,
            winch: None,
        },
        discretisation: DiscretisationSpec {
            segments: Some(segments),
            nodes: None,
            segment_length_m: None,
            time_step_s: 0.5,
            duration_s: 100.0,
            output_interval_s: None,
            rho_infinity: None,
            adaptive: None,
        },
        effects: effects.iter().map(|s| towcable::model::Effect::from_name(s).expect("a known effect")).collect(),
        solver: SolverSpec::default(),
        twist_measure: None,
        start_utc: None,
    }
}

/// A scratch directory for one test, removed when dropped, so a test run leaves nothing behind
/// in the temporary directory.
pub struct Scratch(std::path::PathBuf);

impl Scratch {
    /// An empty directory named after the test binary's process and `name`.
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("towcable-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("a scratch directory");
        Self(d)
    }

    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}
