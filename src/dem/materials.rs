//! Materials and the pair-interaction table.
//!
//! Per material: density, Poisson ratio, shear modulus. Per material pair:
//! restitution, static friction, rolling friction, JKR surface energy γ and the
//! contact model (sub-models chosen by name). Table 1 of the seed paper is built
//! in as the material set `paper-table-1`; users can supply their own set in JSON
//! with the same shape.

use super::contact::{ContactModelSpec, PairCoeffs, PairProperties};
use serde::{Deserialize, Serialize};

/// Names of the built-in materials of Table 1.
pub const PASTE: &str = "polymer";
pub const GALVANIZED_STEEL: &str = "galvanized_steel";
pub const FIBERBOARD_TAPE: &str = "fiberboard_tape";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub name: String,
    pub density_kg_m3: f64,
    pub poisson_ratio: f64,
    pub shear_modulus_pa: f64,
}

impl Material {
    /// Young's modulus E = 2G(1+ν).
    pub fn youngs_modulus(&self) -> f64 {
        2.0 * self.shear_modulus_pa * (1.0 + self.poisson_ratio)
    }
}

/// Interaction parameters of one (unordered) material pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PairInteraction {
    pub materials: [String; 2],
    pub restitution: f64,
    pub static_friction: f64,
    pub rolling_friction: f64,
    /// JKR surface energy γ (J/m²) in EDEM's convention: work of adhesion 2γ,
    /// pull-off force 3πγR*. Zero switches adhesion off.
    pub jkr_surface_energy_j_m2: f64,
    /// Contact sub-models for this pair; `None` takes the set's default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ContactModelSpec>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MaterialSet {
    pub name: String,
    pub materials: Vec<Material>,
    pub interactions: Vec<PairInteraction>,
    /// Default contact sub-models for every pair that names none.
    #[serde(default)]
    pub default_model: ContactModelSpec,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    #[error("material_set: unknown material set `{0}` (built in: paper-table-1)")]
    UnknownSet(String),
    #[error("materials: unknown material `{0}`")]
    UnknownMaterial(String),
    #[error("interactions: no interaction given for the pair {0}–{1}")]
    MissingPair(String, String),
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
}

impl MaterialSet {
    /// Table 1 of the seed paper (EDEM 2020 calibration of the solvent-free epoxy paste).
    pub fn paper_table_1() -> MaterialSet {
        let m = |name: &str, rho: f64, nu: f64, g: f64| Material {
            name: name.into(),
            density_kg_m3: rho,
            poisson_ratio: nu,
            shear_modulus_pa: g,
        };
        let p = |b: &str, e: f64, mu: f64, mur: f64, gamma: f64| PairInteraction {
            materials: [PASTE.into(), b.into()],
            restitution: e,
            static_friction: mu,
            rolling_friction: mur,
            jkr_surface_energy_j_m2: gamma,
            model: None,
        };
        MaterialSet {
            name: "paper-table-1".into(),
            materials: vec![
                m(PASTE, 1677.0, 0.31, 1.773e6),
                m(GALVANIZED_STEEL, 7865.0, 0.30, 7.900e10),
                m(FIBERBOARD_TAPE, 1073.0, 0.41, 1.210e8),
            ],
            interactions: vec![
                p(PASTE, 0.030, 0.947, 0.477, 4.57),
                p(GALVANIZED_STEEL, 0.020, 0.976, 0.498, 3.81),
                p(FIBERBOARD_TAPE, 0.050, 0.903, 0.406, 2.11),
            ],
            default_model: ContactModelSpec::default(),
        }
    }

    /// A built-in set by name.
    pub fn builtin(name: &str) -> Result<MaterialSet, MaterialError> {
        match name {
            "paper-table-1" => Ok(Self::paper_table_1()),
            other => Err(MaterialError::UnknownSet(other.to_string())),
        }
    }

    pub fn material_index(&self, name: &str) -> Result<usize, MaterialError> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .ok_or_else(|| MaterialError::UnknownMaterial(name.to_string()))
    }

    pub fn material(&self, name: &str) -> Result<&Material, MaterialError> {
        Ok(&self.materials[self.material_index(name)?])
    }

    pub fn interaction(&self, a: &str, b: &str) -> Result<&PairInteraction, MaterialError> {
        self.interactions
            .iter()
            .find(|p| {
                (p.materials[0] == a && p.materials[1] == b)
                    || (p.materials[0] == b && p.materials[1] == a)
            })
            .ok_or_else(|| MaterialError::MissingPair(a.to_string(), b.to_string()))
    }

    pub fn interaction_mut(
        &mut self,
        a: &str,
        b: &str,
    ) -> Result<&mut PairInteraction, MaterialError> {
        self.interactions
            .iter_mut()
            .find(|p| {
                (p.materials[0] == a && p.materials[1] == b)
                    || (p.materials[0] == b && p.materials[1] == a)
            })
            .ok_or_else(|| MaterialError::MissingPair(a.to_string(), b.to_string()))
    }

    /// The contact coefficients of materials `a` and `b` (indices into
    /// `materials`): their interaction, with its own sub-models or else the
    /// set's default.
    pub fn pair_coeffs(&self, a: usize, b: usize) -> Result<PairCoeffs, MaterialError> {
        let (ma, mb) = (&self.materials[a], &self.materials[b]);
        let p = self.interaction(&ma.name, &mb.name)?;
        let eff = EffectiveElastic::mix(ma, mb);
        let props = PairProperties {
            e_star: eff.e_star,
            g_star: eff.g_star,
            restitution: p.restitution,
            static_friction: p.static_friction,
            rolling_friction: p.rolling_friction,
            surface_energy_j_m2: p.jkr_surface_energy_j_m2,
        };
        Ok(PairCoeffs::new(
            &props,
            p.model.unwrap_or(self.default_model),
        ))
    }

    /// One line per deprecated key the set's contact models were read with.
    pub fn deprecations(&self) -> Vec<String> {
        let mut out = self.default_model.deprecations();
        for p in &self.interactions {
            if let Some(m) = &p.model {
                for d in m.deprecations() {
                    if !out.contains(&d) {
                        out.push(d);
                    }
                }
            }
        }
        out
    }

    /// Checks every value is physical; the error names the offending field.
    pub fn validate(&self) -> Result<(), MaterialError> {
        let bad = |field: String, reason: &str| MaterialError::Invalid {
            field,
            reason: reason.to_string(),
        };
        if self.materials.is_empty() {
            return Err(bad("materials".into(), "at least one material is needed"));
        }
        for (k, m) in self.materials.iter().enumerate() {
            let f = |n: &str| format!("materials[{k}].{n}");
            if !(m.density_kg_m3.is_finite() && m.density_kg_m3 > 0.0) {
                return Err(bad(f("density_kg_m3"), "must be a finite number > 0"));
            }
            if !(m.poisson_ratio.is_finite() && m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
                return Err(bad(f("poisson_ratio"), "must lie in (-1, 0.5)"));
            }
            if !(m.shear_modulus_pa.is_finite() && m.shear_modulus_pa > 0.0) {
                return Err(bad(f("shear_modulus_pa"), "must be a finite number > 0"));
            }
        }
        for (k, p) in self.interactions.iter().enumerate() {
            let f = |n: &str| format!("interactions[{k}].{n}");
            for name in &p.materials {
                self.material_index(name)
                    .map_err(|_| bad(f("materials"), &format!("unknown material `{name}`")))?;
            }
            if !(p.restitution.is_finite() && p.restitution > 0.0 && p.restitution <= 1.0) {
                return Err(bad(f("restitution"), "must lie in (0, 1]"));
            }
            if !(p.static_friction.is_finite() && p.static_friction >= 0.0) {
                return Err(bad(f("static_friction"), "must be a finite number >= 0"));
            }
            if !(p.rolling_friction.is_finite() && p.rolling_friction >= 0.0) {
                return Err(bad(f("rolling_friction"), "must be a finite number >= 0"));
            }
            if !(p.jkr_surface_energy_j_m2.is_finite() && p.jkr_surface_energy_j_m2 >= 0.0) {
                return Err(bad(
                    f("jkr_surface_energy_j_m2"),
                    "must be a finite number >= 0",
                ));
            }
            if let Some(m) = &p.model {
                m.validate()
                    .map_err(|(field, reason)| bad(f(&format!("model.{field}")), &reason))?;
            }
        }
        self.default_model
            .validate()
            .map_err(|(field, reason)| bad(format!("default_model.{field}"), &reason))?;
        Ok(())
    }
}

/// Effective (mixed) elastic constants of a contact between two materials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectiveElastic {
    /// E* = 1 / ((1-ν₁²)/E₁ + (1-ν₂²)/E₂)
    pub e_star: f64,
    /// G* = 1 / ((2-ν₁)/G₁ + (2-ν₂)/G₂)
    pub g_star: f64,
}

impl EffectiveElastic {
    pub fn mix(a: &Material, b: &Material) -> Self {
        let (ea, eb) = (a.youngs_modulus(), b.youngs_modulus());
        let e_star = 1.0
            / ((1.0 - a.poisson_ratio * a.poisson_ratio) / ea
                + (1.0 - b.poisson_ratio * b.poisson_ratio) / eb);
        let g_star = 1.0
            / ((2.0 - a.poisson_ratio) / a.shear_modulus_pa
                + (2.0 - b.poisson_ratio) / b.shear_modulus_pa);
        EffectiveElastic { e_star, g_star }
    }
}

/// Rayleigh time T_R = πR√(ρ/G)/(0.1631ν + 0.8766) of a particle of radius `r`.
pub fn rayleigh_time(m: &Material, radius_m: f64) -> f64 {
    std::f64::consts::PI * radius_m * (m.density_kg_m3 / m.shear_modulus_pa).sqrt()
        / (0.1631 * m.poisson_ratio + 0.8766)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table_moduli_match_lammps_readme() {
        let set = MaterialSet::paper_table_1();
        set.validate().unwrap();
        let p = set.material(PASTE).unwrap();
        assert!((p.youngs_modulus() - 4.64526e6).abs() < 1.0);
        let eff = EffectiveElastic::mix(p, p);
        assert!((eff.e_star - 2.569565e6).abs() / 2.569565e6 < 1e-6);
        let tr = rayleigh_time(p, 0.0008);
        assert!((tr - 8.3368e-5).abs() / 8.3368e-5 < 1e-4, "{tr}");
    }

    #[test]
    fn json_round_trip_and_unknown_field_is_named() {
        let set = MaterialSet::paper_table_1();
        let s = serde_json::to_string(&set).unwrap();
        let back: MaterialSet = serde_json::from_str(&s).unwrap();
        assert_eq!(set, back);
        let bad = s.replacen("\"density_kg_m3\"", "\"densty\"", 1);
        let err = serde_json::from_str::<MaterialSet>(&bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("densty"), "{err}");
    }

    #[test]
    fn invalid_values_name_the_field() {
        let mut set = MaterialSet::paper_table_1();
        set.interactions[1].restitution = 0.0;
        let e = set.validate().unwrap_err().to_string();
        assert!(e.starts_with("interactions[1].restitution"), "{e}");
    }
}
