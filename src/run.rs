//! Running what a scene builds: the simulator behind [`Setup`], a convenience above both the
//! spec layer (which knows no solver) and the simulator (which knows no file).

use crate::scene::Setup;
use crate::sim::{self, Observer, SimResult};

impl Setup {
    /// Simulates the scene from its steady tow, the observers watching every step.
    pub fn simulate(&self, observers: &mut [&mut dyn Observer]) -> SimResult {
        sim::simulate(&self.model, self.motion.as_ref(), &self.settings, self.segments, observers)
    }

    /// The steady straight tow at the start's velocity.
    pub fn steady(&self) -> SimResult {
        sim::steady_tow(&self.model, self.motion.as_ref(), &self.settings, self.segments)
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::Scene;

    /// The constructors give the shipped reference tow, field for field (but its name and
    /// output interval).
    #[test]
    fn the_reference_tow_is_the_shipped_one() {
        let shipped = Scene::from_json(include_str!("../problems/steady-tow.json")).unwrap();
        let mut built = Scene::reference_tow();
        built.schema = shipped.schema.clone();
        built.name = shipped.name.clone();
        built.description = shipped.description.clone();
        built.discretisation.output_interval_s = shipped.discretisation.output_interval_s;
        assert_eq!(built, shipped);
        let steady = built.build().unwrap().steady();
        assert_eq!(steady.status, crate::sim::Status::Completed);
    }
}
