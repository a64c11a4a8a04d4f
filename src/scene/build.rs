//! Constructors for building a scene in code: the reference tow takes a few lines, every field
//! the file format has stays reachable, and the result is checked by [`Scene::build`] as a file
//! would be.

use super::TurnDirection;
use super::{
    CableSpec, DiscretisationSpec, DrogueSpec, EndSpec, HoldSpec, LegSpec, Scene, SectionSpec, SolverSpec, SpeedSpec,
    StartSpec, TailSpec, TowPointSpec, TurnSpec, WaterSpec,
};
use crate::model::Effect;

impl SectionSpec {
    /// A section of `length_m` with its diameter, mass and weight in water per metre and axial
    /// stiffness `EA`; Morison drag `Cn = 1.5`, `Ct = 0.01`, `Ca = 1`, no bending or torsional
    /// stiffness (see [`SectionSpec::with_bending`]).
    pub fn new(
        name: &str,
        length_m: f64,
        diameter_m: f64,
        mass_kg_m: f64,
        weight_in_water_n_m: f64,
        ea_n: f64,
    ) -> Self {
        Self {
            name: Some(name.to_string()),
            length_m,
            diameter_m,
            mass_kg_m,
            weight_in_water_n_m,
            ea_n,
            ei_n_m2: 0.0,
            gj_n_m2: 0.0,
            cn: 1.5,
            ct: 0.01,
            ca: 1.0,
            a2_n_m: 0.0,
            a3_n_m: 0.0,
        }
    }

    /// With the normal and tangential drag coefficients.
    pub fn with_drag(mut self, cn: f64, ct: f64) -> Self {
        self.cn = cn;
        self.ct = ct;
        self
    }

    /// With bending stiffness `EI` and torsional stiffness `GJ` (for the complete model).
    pub fn with_bending(mut self, ei_n_m2: f64, gj_n_m2: f64) -> Self {
        self.ei_n_m2 = ei_n_m2;
        self.gj_n_m2 = gj_n_m2;
        self
    }
}

impl DrogueSpec {
    /// A drogue of drag area `Cd A` (m^2), weightless and massless.
    pub fn new(drag_area_m2: f64) -> Self {
        Self { drag_area_m2, weight_in_water_n: 0.0, mass_kg: 0.0 }
    }
}

impl LegSpec {
    /// Hold course and speed for `duration_s`.
    pub fn hold(duration_s: f64) -> Self {
        LegSpec::Hold(HoldSpec { duration_s })
    }

    /// Turn through `by_deg` (positive to starboard, negative to port) at `rate_deg_s`.
    pub fn turn(by_deg: f64, rate_deg_s: f64) -> Self {
        LegSpec::Turn(TurnSpec {
            by_deg: Some(by_deg.abs()),
            to_heading_deg: None,
            direction: Some(if by_deg < 0.0 { TurnDirection::Port } else { TurnDirection::Starboard }),
            rate_deg_s: Some(rate_deg_s),
            radius_m: None,
        })
    }

    /// Change speed to `to_m_s` at `accel_m_s2`.
    pub fn speed(to_m_s: f64, accel_m_s2: f64) -> Self {
        LegSpec::Speed(SpeedSpec { to_m_s, accel_m_s2 })
    }
}

impl DiscretisationSpec {
    /// `segments` cells, a `time_step_s` step, `duration_s` simulated; 20 shapes and the default
    /// damping.
    pub fn new(segments: usize, time_step_s: f64, duration_s: f64) -> Self {
        Self {
            segments: Some(segments),
            nodes: None,
            segment_length_m: None,
            time_step_s,
            duration_s,
            output_interval_s: None,
            rho_infinity: None,
            adaptive: None,
        }
    }
}

impl Default for DiscretisationSpec {
    /// 50 segments at 0.5 s for 600 s.
    fn default() -> Self {
        DiscretisationSpec::new(50, 0.5, 600.0)
    }
}

impl Default for TowPointSpec {
    /// At the surface, from the origin heading north at rest, pinned, no legs.
    fn default() -> Self {
        TowPointSpec {
            depth_m: 0.0,
            start: Some(StartSpec { x_m: 0.0, y_m: 0.0, heading_deg: 0.0, speed_m_s: 0.0 }),
            legs: Vec::new(),
            series: None,
            knots: None,
            log: None,
            end: EndSpec::Pinned,
            winch: None,
        }
    }
}

impl Scene {
    /// The cable `sections` (from the tow point) towed at the surface from the origin, heading
    /// north at `speed_m_s`, with a free tail, on 50 segments at 0.5 s for 600 s, the reduced
    /// model (tension and drag). Change any part with the `with_` methods or the fields.
    pub fn towed(sections: Vec<SectionSpec>, speed_m_s: f64) -> Self {
        Scene {
            schema: None,
            name: None,
            description: None,
            cable: CableSpec { sections },
            tail: TailSpec::Free,
            water: WaterSpec::default(),
            tow_point: TowPointSpec {
                start: Some(StartSpec { x_m: 0.0, y_m: 0.0, heading_deg: 0.0, speed_m_s }),
                ..TowPointSpec::default()
            },
            discretisation: DiscretisationSpec::default(),
            effects: Vec::new(),
            solver: SolverSpec::default(),
            twist_measure: None,
            start_utc: None,
        }
    }

    /// The reference tow of the docs and the shipped problems (problems/steady-tow.json): 1000 m
    /// of tow cable and a 300 m array with a drogue, at 3 m/s, on 100 segments.
    pub fn reference_tow() -> Self {
        Scene::towed(
            vec![
                SectionSpec::new("tow cable", 1000.0, 0.03, 2.2, 14.5, 5e7)
                    .with_drag(1.5, 0.01)
                    .with_bending(500.0, 200.0),
                SectionSpec::new("array", 300.0, 0.08, 5.25, 1.0, 2e6).with_drag(1.5, 0.005).with_bending(50.0, 20.0),
            ],
            3.0,
        )
        .with_tail(TailSpec::Drogue(DrogueSpec::new(0.05)))
        .with_effects(&[Effect::AddedMass, Effect::Extension])
        .with_grid(100, 0.5, 600.0)
    }

    /// With a tail.
    pub fn with_tail(mut self, tail: TailSpec) -> Self {
        self.tail = tail;
        self
    }

    /// With maneuver legs.
    pub fn with_legs(mut self, legs: Vec<LegSpec>) -> Self {
        self.tow_point.legs = legs;
        self
    }

    /// With effects on top of tension and drag.
    pub fn with_effects(mut self, effects: &[Effect]) -> Self {
        self.effects = effects.to_vec();
        self
    }

    /// With a grid, a time step and a duration.
    pub fn with_grid(mut self, segments: usize, time_step_s: f64, duration_s: f64) -> Self {
        self.discretisation = DiscretisationSpec {
            output_interval_s: self.discretisation.output_interval_s,
            ..DiscretisationSpec::new(segments, time_step_s, duration_s)
        };
        self
    }
}
