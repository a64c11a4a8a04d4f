//! Hydrodynamic drag: a small trait with the Morison cross-flow law as the default.
//!
//! The seed leaves the loads `D_n`, `D_t` generic (section 3.1). We write the load in vector form,
//! `-D_n U_n/|U_n| - D_t sign(U.t) t`, which is regular as the flow angle goes to zero, and let a
//! user plug in any law by implementing [`DragLaw`].

use nalgebra::{Matrix3, Vector3};

/// Hydrodynamic properties of one cable section that a drag or added-mass law may use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydroSection {
    /// Water density, kg/m^3.
    pub density: f64,
    /// Cable diameter, m.
    pub diameter: f64,
    /// Normal drag coefficient.
    pub cn: f64,
    /// Tangential (skin friction) drag coefficient.
    pub ct: f64,
    /// Normal added-mass coefficient.
    pub ca: f64,
}

/// A drag law and its derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DragEval {
    /// Load on the cable per unit stretched length, N/m (inertial components).
    pub force: Vector3<f64>,
    /// Derivative of `force` with respect to the relative velocity `U = u - u_c`.
    pub d_rel_velocity: Matrix3<f64>,
    /// Derivative of `force` with respect to the unit tangent (unconstrained directional form).
    pub d_tangent: Matrix3<f64>,
}

/// A hydrodynamic drag law for the cable.
///
/// Only [`DragLaw::force`] is required; [`DragLaw::eval`] defaults to central finite differences
/// so any law works in the Newton solver, and a law with known derivatives should override it.
pub trait DragLaw: Send + Sync + std::fmt::Debug {
    /// Load per unit stretched length on a cable element with unit tangent `tangent` moving at
    /// `rel_velocity` through the water.
    fn force(&self, sec: &HydroSection, rel_velocity: &Vector3<f64>, tangent: &Vector3<f64>) -> Vector3<f64>;

    /// The load and its derivatives. Default: central differences of [`DragLaw::force`].
    fn eval(&self, sec: &HydroSection, rel_velocity: &Vector3<f64>, tangent: &Vector3<f64>) -> DragEval {
        let force = self.force(sec, rel_velocity, tangent);
        let mut d_rel_velocity = Matrix3::zeros();
        let mut d_tangent = Matrix3::zeros();
        let scale = 1.0 + rel_velocity.norm();
        for k in 0..3 {
            let h = 1e-6 * scale;
            let mut up = *rel_velocity;
            let mut dn = *rel_velocity;
            up[k] += h;
            dn[k] -= h;
            let col = (self.force(sec, &up, tangent) - self.force(sec, &dn, tangent)) / (2.0 * h);
            d_rel_velocity.set_column(k, &col);
            let ht = 1e-6;
            let mut tp = *tangent;
            let mut tm = *tangent;
            tp[k] += ht;
            tm[k] -= ht;
            let col = (self.force(sec, rel_velocity, &tp) - self.force(sec, rel_velocity, &tm)) / (2.0 * ht);
            d_tangent.set_column(k, &col);
        }
        DragEval { force, d_rel_velocity, d_tangent }
    }
}

/// Morison cross-flow drag: normal `0.5 rho Cn d |U_n| U_n`, tangential `0.5 rho Ct pi d |U_t| U_t`,
/// both opposing the relative flow.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Morison;

/// `G(a) = d(|a| a)/da = |a| I + a a^T / |a|`, zero at `a = 0` (the map is C^1).
fn abs_times_jacobian(a: &Vector3<f64>) -> Matrix3<f64> {
    let n = a.norm();
    if n == 0.0 {
        Matrix3::zeros()
    } else {
        Matrix3::identity() * n + a * a.transpose() / n
    }
}

impl DragLaw for Morison {
    fn force(&self, sec: &HydroSection, rel: &Vector3<f64>, t: &Vector3<f64>) -> Vector3<f64> {
        let kn = 0.5 * sec.density * sec.cn * sec.diameter;
        let kt = 0.5 * sec.density * sec.ct * std::f64::consts::PI * sec.diameter;
        let a = rel.dot(t);
        let un = rel - t * a;
        -un * (kn * un.norm()) - t * (kt * a.abs() * a)
    }

    fn eval(&self, sec: &HydroSection, rel: &Vector3<f64>, t: &Vector3<f64>) -> DragEval {
        let kn = 0.5 * sec.density * sec.cn * sec.diameter;
        let kt = 0.5 * sec.density * sec.ct * std::f64::consts::PI * sec.diameter;
        let a = rel.dot(t);
        let un = rel - t * a;
        let g = abs_times_jacobian(&un);
        let proj = Matrix3::identity() - t * t.transpose();
        let force = -un * (kn * un.norm()) - t * (kt * a.abs() * a);
        // dU_n/dU = P; dU_n/dt = -(t U^T + a I).
        let d_rel_velocity = -(g * proj) * kn - (t * t.transpose()) * (2.0 * kt * a.abs());
        let d_tangent = (g * (t * rel.transpose() + Matrix3::identity() * a)) * kn
            - (t * rel.transpose() * (2.0 * a.abs()) + Matrix3::identity() * (a.abs() * a)) * kt;
        // The negative control of the seed-equation tests (tests/equations.rs): built with this
        // feature, the solver's drag pushes the wrong way and those tests must fail.
        #[cfg(feature = "negative-control")]
        let (force, d_rel_velocity, d_tangent) = (-force, -d_rel_velocity, -d_tangent);
        DragEval { force, d_rel_velocity, d_tangent }
    }
}

/// Added mass per unit unstretched length, split into the normal and tangential parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AddedMass {
    /// Added mass for acceleration normal to the cable, kg/m.
    pub normal: f64,
    /// Added mass for acceleration along the cable, kg/m.
    pub tangential: f64,
}

/// An added-mass law for the cable.
pub trait AddedMassLaw: Send + Sync + std::fmt::Debug {
    /// Added mass of a section per unit unstretched length.
    fn added_mass(&self, sec: &HydroSection) -> AddedMass;
}

impl AddedMassLaw for Morison {
    /// `Ca rho pi d^2 / 4` on the normal acceleration, none along the axis (seed section 4.2 remark).
    fn added_mass(&self, sec: &HydroSection) -> AddedMass {
        AddedMass { normal: sec.ca * sec.density * std::f64::consts::PI * sec.diameter.powi(2) / 4.0, tangential: 0.0 }
    }
}

/// The seed's literal form: `mu_a` on all three acceleration components (eqs 50-52, 66-68).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IsotropicAddedMass;

impl AddedMassLaw for IsotropicAddedMass {
    fn added_mass(&self, sec: &HydroSection) -> AddedMass {
        let m = sec.ca * sec.density * std::f64::consts::PI * sec.diameter.powi(2) / 4.0;
        AddedMass { normal: m, tangential: m }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct ByDifferences;
    impl DragLaw for ByDifferences {
        fn force(&self, sec: &HydroSection, rel: &Vector3<f64>, t: &Vector3<f64>) -> Vector3<f64> {
            Morison.force(sec, rel, t)
        }
    }

    #[test]
    fn morison_derivatives_match_differences() {
        let sec = HydroSection { density: 1025.0, diameter: 0.03, cn: 1.5, ct: 0.01, ca: 1.0 };
        let t = Vector3::new(0.3, -0.5, 0.4).normalize();
        for rel in [Vector3::new(2.0, 0.3, -0.4), Vector3::new(-0.1, 1.0, 0.7), t * 0.8 + Vector3::new(0.0, 0.0, 1e-3)]
        {
            let exact = Morison.eval(&sec, &rel, &t);
            let fd = ByDifferences.eval(&sec, &rel, &t);
            let scale = 1.0 + exact.d_rel_velocity.norm() + exact.d_tangent.norm();
            assert!((exact.force - fd.force).norm() < 1e-12);
            assert!((exact.d_rel_velocity - fd.d_rel_velocity).norm() < 1e-6 * scale);
            assert!((exact.d_tangent - fd.d_tangent).norm() < 1e-6 * scale);
        }
    }

    #[test]
    fn drag_opposes_flow_and_is_regular_for_axial_flow() {
        let sec = HydroSection { density: 1025.0, diameter: 0.03, cn: 1.5, ct: 0.01, ca: 1.0 };
        let t = Vector3::new(1.0, 0.0, 0.0);
        let rel = Vector3::new(2.0, 0.0, 0.0);
        let e = Morison.eval(&sec, &rel, &t);
        assert!(e.force.x < 0.0 && e.force.y == 0.0);
        assert!(e.d_rel_velocity.iter().all(|v| v.is_finite()));
    }
}
