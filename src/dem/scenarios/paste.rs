//! What every paste scenario sets up the same way: the material set (with the
//! contact-model override), the paste material, the substrate pair, the time
//! step from the paste particle's Rayleigh time, and the particle count of a
//! paste mass. One place for these checks, so every kind names the same fields.

use super::super::contact::ContactModelSpec;
use super::super::materials::{Material, MaterialSet, PASTE};
use super::super::timestep::TimeStep;
use super::{positive, MaterialSetRef, ScenarioError};

/// The most particles one scenario may hold.
pub const MAX_PARTICLES: f64 = 2.0e6;

pub(crate) struct Paste {
    pub set: MaterialSet,
    pub index: u16,
    pub material: Material,
    /// Particle radius (m).
    pub radius: f64,
    pub ts: TimeStep,
    /// Mass of one particle (kg).
    pub particle_mass: f64,
    /// Particles making up the requested paste mass.
    pub count: usize,
}

impl Paste {
    /// Resolves and checks everything; `substrate` is (field, material name)
    /// of the wall the paste meets.
    pub fn prepare(
        set: &MaterialSetRef,
        model: Option<&ContactModelSpec>,
        radius_mm: f64,
        time_step_fraction: f64,
        mass_g: f64,
        substrate: (&str, &str),
    ) -> Result<Paste, ScenarioError> {
        positive("particle_radius_mm", radius_mm)?;
        positive("time_step_fraction", time_step_fraction)?;
        if time_step_fraction > 1.0 {
            return Err(ScenarioError::field(
                "time_step_fraction",
                "must be at most 1",
            ));
        }
        positive("paste_mass_g", mass_g)?;
        let set = set.resolve(model)?;
        let index = set.material_index(PASTE).map_err(|_| {
            ScenarioError::field("material_set", "has no `polymer` (paste) material")
        })?;
        let (field, name) = substrate;
        set.interaction(PASTE, name)
            .map_err(|_| ScenarioError::field(field, format!("unknown material `{name}`")))?;
        let material = set.materials[index].clone();
        let radius = radius_mm * 1e-3;
        let ts = TimeStep::rayleigh([(&material, radius)], time_step_fraction)
            .ok_or_else(|| ScenarioError::field("time_step_fraction", "gives no time step"))?;
        let particle_mass =
            material.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let n = (mass_g * 1e-3 / particle_mass).round();
        if n < 1.0 {
            return Err(ScenarioError::field(
                "paste_mass_g",
                "is less than one particle",
            ));
        }
        if n > MAX_PARTICLES {
            return Err(ScenarioError::field(
                "paste_mass_g",
                format!("needs {n} particles (at most 2,000,000)"),
            ));
        }
        Ok(Paste {
            set,
            index: index as u16,
            material,
            radius,
            ts,
            particle_mass,
            count: n as usize,
        })
    }
}
