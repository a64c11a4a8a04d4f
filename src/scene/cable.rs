//! The scene's cable, tail, water and tow end: every value checked with its path, then built
//! into the model's sections and boundary conditions.

use super::checks::{at_most, finite, invalid, non_negative, positive};
use super::{EndSpec, Scene, SceneError, TailSpec};
use crate::model::{AddedMassLaw, Effect, HydroSection, Morison, SectionModel, TailModel, TorsionModel, TowEnd};

/// Bounds no real tow reaches, on the values whose products overflow (a typo's guard).
const MAX_MASS_KG_M: f64 = 1e4;
const MAX_WEIGHT_N_M: f64 = 1e5;
const MAX_DIAMETER_M: f64 = 10.0;
const MAX_LENGTH_M: f64 = 1e5;
const MAX_STIFFNESS: f64 = 1e13;
const MAX_COEFFICIENT: f64 = 100.0;
const MAX_DROGUE_AREA_M2: f64 = 1e4;
const MAX_DROGUE_N: f64 = 1e9;
const MAX_DROGUE_KG: f64 = 1e9;

impl Scene {
    /// The cable's sections with the effects' laws bound (only those `effects` ask for).
    pub(super) fn sections(&self, effects: &[Effect]) -> Result<Vec<SectionModel>, SceneError> {
        let water = &self.water;
        let added_mass_on = effects.contains(&Effect::AddedMass);
        let extension_on = effects.contains(&Effect::Extension);
        let bending_on = effects.contains(&Effect::Bending);
        let torsion_on = effects.contains(&Effect::Torsion);
        let rotary_on = effects.contains(&Effect::RotaryInertia);
        if self.cable.sections.is_empty() {
            return Err(invalid("cable.sections", "the cable needs at least one section"));
        }
        let mut sections = Vec::new();
        for (k, s) in self.cable.sections.iter().enumerate() {
            let p = |f: &str| format!("cable.sections[{k}].{f}");
            positive(&p("length_m"), s.length_m)?;
            positive(&p("diameter_m"), s.diameter_m)?;
            positive(&p("mass_kg_m"), s.mass_kg_m)?;
            finite(&p("weight_in_water_n_m"), s.weight_in_water_n_m)?;
            positive(&p("ea_n"), s.ea_n)?;
            non_negative(&p("ei_n_m2"), s.ei_n_m2)?;
            non_negative(&p("gj_n_m2"), s.gj_n_m2)?;
            non_negative(&p("cn"), s.cn)?;
            non_negative(&p("ct"), s.ct)?;
            non_negative(&p("ca"), s.ca)?;
            finite(&p("a2_n_m"), s.a2_n_m)?;
            finite(&p("a3_n_m"), s.a3_n_m)?;
            at_most(&p("length_m"), s.length_m, MAX_LENGTH_M)?;
            at_most(&p("diameter_m"), s.diameter_m, MAX_DIAMETER_M)?;
            at_most(&p("mass_kg_m"), s.mass_kg_m, MAX_MASS_KG_M)?;
            at_most(&p("weight_in_water_n_m"), s.weight_in_water_n_m.abs(), MAX_WEIGHT_N_M)?;
            for (f, v) in [("ea_n", s.ea_n), ("ei_n_m2", s.ei_n_m2), ("gj_n_m2", s.gj_n_m2)] {
                at_most(&p(f), v, MAX_STIFFNESS)?;
            }
            for (f, v) in [("a2_n_m", s.a2_n_m.abs()), ("a3_n_m", s.a3_n_m.abs())] {
                at_most(&p(f), v, MAX_STIFFNESS)?;
            }
            for (f, v) in [("cn", s.cn), ("ct", s.ct), ("ca", s.ca)] {
                at_most(&p(f), v, MAX_COEFFICIENT)?;
            }
            if bending_on && s.ei_n_m2 <= 0.0 {
                return Err(invalid(p("ei_n_m2"), "the `bending` effect needs a bending stiffness greater than zero"));
            }
            if torsion_on && s.gj_n_m2 <= 0.0 {
                return Err(invalid(
                    p("gj_n_m2"),
                    "the `torsion` effect needs a torsional stiffness greater than zero",
                ));
            }
            if torsion_on && extension_on && s.ea_n * s.gj_n_m2 <= s.a2_n_m * s.a3_n_m {
                return Err(invalid(p("a2_n_m"), "the extension-twist laws must be positive definite: EA GJ > A2 A3"));
            }
            let hydro =
                HydroSection { density: water.density_kg_m3, diameter: s.diameter_m, cn: s.cn, ct: s.ct, ca: s.ca };
            sections.push(SectionModel {
                name: s.name.clone().unwrap_or_else(|| format!("section {}", k + 1)),
                length: s.length_m,
                mass: s.mass_kg_m,
                weight: s.weight_in_water_n_m,
                compliance: extension_on.then(|| 1.0 / s.ea_n),
                added_mass: added_mass_on.then(|| Morison.added_mass(&hydro)),
                hydro,
                bending: bending_on.then_some(s.ei_n_m2),
                torsion: torsion_on.then_some(TorsionModel { a4: s.gj_n_m2, a2: s.a2_n_m, a3: s.a3_n_m }),
                rotary_inertia: rotary_on.then(|| s.mass_kg_m * (0.5 * s.diameter_m).powi(2) / 4.0),
            });
        }
        Ok(sections)
    }

    /// The tail: free, or a drogue.
    pub(super) fn tail(&self) -> Result<TailModel, SceneError> {
        Ok(match &self.tail {
            TailSpec::Free => TailModel::Free,
            TailSpec::Drogue(d) => {
                non_negative("tail.drogue.drag_area_m2", d.drag_area_m2)?;
                finite("tail.drogue.weight_in_water_n", d.weight_in_water_n)?;
                non_negative("tail.drogue.mass_kg", d.mass_kg)?;
                at_most("tail.drogue.drag_area_m2", d.drag_area_m2, MAX_DROGUE_AREA_M2)?;
                at_most("tail.drogue.weight_in_water_n", d.weight_in_water_n.abs(), MAX_DROGUE_N)?;
                at_most("tail.drogue.mass_kg", d.mass_kg, MAX_DROGUE_KG)?;
                TailModel::Drogue { drag_area: d.drag_area_m2, weight: d.weight_in_water_n, mass: d.mass_kg }
            }
        })
    }

    /// The tow point's end condition.
    pub(super) fn tow_end(&self, bending_on: bool) -> Result<TowEnd, SceneError> {
        let tp = &self.tow_point;
        Ok(match &tp.end {
            EndSpec::Pinned => TowEnd::Pinned,
            EndSpec::Clamped(c) => {
                finite("tow_point.end.clamped.pitch_deg", c.pitch_deg)?;
                if !(-90.0..=90.0).contains(&c.pitch_deg) {
                    return Err(invalid(
                        "tow_point.end.clamped.pitch_deg",
                        format!("the held tangent points aft, between 90 deg up and 90 deg down (got {})", c.pitch_deg),
                    ));
                }
                if !bending_on {
                    return Err(invalid("tow_point.end", "a clamped end needs the `bending` effect"));
                }
                TowEnd::Clamped { pitch_deg: c.pitch_deg }
            }
        })
    }
}
