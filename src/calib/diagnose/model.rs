//! The model a diagnosis leaves (`remora diagnose --save-model FILE`, the
//! `augmented_model` of its JSON): the base model's scenario keys with the
//! recalibrated parameters written in, in the shape `--model` takes and a
//! study's `scenario` carries, and, said beside it, what the diagnosis found
//! that the file does not carry and why.
//!
//! The found physics is named and fitted in its reduced-order form only
//! (`library`); no DEM contact family is fitted to its signature by DEM runs
//! yet (`viscous_creep` has its counterpart, the `neck` family, with a τ
//! the reduced form does not give), so none is written as one. The file is the recalibrated base model,
//! not a model that reproduces the found loss: `not_written` says so per name.

use super::CalibratedParameter;
use crate::calib::params;
use crate::dem::scenarios::ScenarioSpec;
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// The keys of a scenario that make its model (the material set, the contact
/// laws, the dashpots' integration); a `--model` file's own keys are kept too.
pub const PHYSICS_KEYS: [&str; 3] = ["material_set", "contact_model", "damping_integration"];

/// Something the diagnosis found or estimated that the saved model leaves
/// out, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotWritten {
    pub name: String,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AugmentedModel {
    /// A JSON object of scenario keys, as `--model` takes them.
    pub model: Value,
    /// The recalibrated parameters written into it (name → value).
    pub written: BTreeMap<String, f64>,
    pub not_written: Vec<NotWritten>,
}

/// Why a found candidate is not in the saved model.
fn why_not(name: &str) -> String {
    let what = match name {
        "viscous_creep" => {
            "its DEM counterpart, the neck family's viscous_creep, is not fitted to these recordings by DEM runs yet (the reduced form's drainage time is not the contact's relaxation time)"
        }
        "rolling_resistance" => {
            "its signature (an extra loss in the turn) is fitted in reduced form; the DEM's rolling friction that would give it is not fitted by DEM runs yet"
        }
        "wall_adhesion" => {
            "a release from the substrate that grows in time has no DEM family (the pair's JKR energy is its static part)"
        }
        _ => "the DEM has no contact family for it yet",
    };
    format!("{what}; its reduced-order parameters are in missing_physics")
}

/// The saved model of a diagnosis whose recordings ran `scenario` (the
/// first recording's, with the base model's keys on top): `user_keys` are
/// the `--model` file's keys (kept beside [`PHYSICS_KEYS`]), `calibrated`
/// the diagnosis's recalibrated parameters, `found` the names of its
/// missing physics. A recalibrated parameter is written when the
/// recordings move with it and its value is a physical one (finite, > 0).
/// Fails when the scenario with the model written no longer reads.
pub fn augmented_model(
    scenario: &Value,
    user_keys: &[String],
    calibrated: &BTreeMap<String, CalibratedParameter>,
    found: &[String],
) -> Result<AugmentedModel, String> {
    let mut s = scenario.clone();
    let mut written = BTreeMap::new();
    let mut not_written = Vec::new();
    for (name, p) in calibrated {
        let skip = |reason: String| NotWritten {
            name: name.clone(),
            reason,
        };
        if !p.sensitive {
            not_written.push(skip(format!(
                "the recordings do not move with it: left at its base value {}",
                p.base
            )));
        } else if !(p.value.is_finite() && p.value > 0.0) {
            not_written.push(skip(format!(
                "recalibrated to {}, not a physical value: left at its base value {}",
                p.value, p.base
            )));
        } else {
            match params::set_number(&mut s, name, p.value) {
                Ok(()) => {
                    written.insert(name.clone(), p.value);
                }
                Err(e) => not_written.push(skip(e)),
            }
        }
    }
    for n in found {
        not_written.push(NotWritten {
            name: n.clone(),
            reason: why_not(n),
        });
    }
    ScenarioSpec::from_value(s.clone()).map_err(|e| format!("the saved model: {e}"))?;
    let mut model = serde_json::Map::new();
    let keys = PHYSICS_KEYS
        .iter()
        .map(|k| k.to_string())
        .chain(user_keys.iter().cloned());
    for k in keys {
        if let Some(v) = s.get(&k) {
            model.insert(k, v.clone());
        }
    }
    Ok(AugmentedModel {
        model: Value::Object(model),
        written,
        not_written,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const PP: &str = "pair.polymer/polymer.jkr_surface_energy_j_m2";
    const PS: &str = "pair.polymer/galvanized_steel.jkr_surface_energy_j_m2";

    fn drip() -> Value {
        json!({"kind": "drip_droop", "substrate": "galvanized_steel", "paste_mass_g": 2.0,
               "hold_s": 300, "fidelity": "quick"})
    }

    fn cal(value: f64, base: f64, sensitive: bool) -> CalibratedParameter {
        CalibratedParameter {
            value,
            base,
            sensitive,
        }
    }

    #[test]
    fn the_recalibrated_energies_are_written_into_the_material_set_and_the_rest_said() {
        let base_pp = params::get_number(&drip(), PP).unwrap();
        let base_ps = params::get_number(&drip(), PS).unwrap();
        let calibrated = BTreeMap::from([
            (PP.to_string(), cal(0.5 * base_pp, base_pp, true)),
            (PS.to_string(), cal(2.0 * base_ps, base_ps, false)),
        ]);
        let m = augmented_model(
            &drip(),
            &["fidelity".into()],
            &calibrated,
            &["viscous_creep".into()],
        )
        .unwrap();
        // the set is written inline, the one parameter the recordings move
        // with changed, the other at its base; the file's own keys kept
        let keys: Vec<&String> = m.model.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["fidelity", "material_set"]);
        let mut again = drip();
        for (k, v) in m.model.as_object().unwrap() {
            again[k] = v.clone();
        }
        assert_eq!(params::get_number(&again, PP), Some(0.5 * base_pp));
        assert_eq!(params::get_number(&again, PS), Some(base_ps));
        assert_eq!(m.written, BTreeMap::from([(PP.to_string(), 0.5 * base_pp)]));
        let names: Vec<&str> = m.not_written.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(names, [PS, "viscous_creep"]);
        assert!(m.not_written[0].reason.contains("do not move with it"));
        assert!(m.not_written[1].reason.contains("neck family"));
    }

    #[test]
    fn an_unphysical_recalibration_is_left_at_its_base_value() {
        let base_pp = params::get_number(&drip(), PP).unwrap();
        let calibrated = BTreeMap::from([(PP.to_string(), cal(-0.2, base_pp, true))]);
        let m = augmented_model(&drip(), &[], &calibrated, &[]).unwrap();
        // nothing written: the default set stays implicit
        assert_eq!(m.model, json!({}));
        assert!(m.written.is_empty());
        assert!(m.not_written[0].reason.contains("not a physical value"));
    }

    #[test]
    fn a_parameter_the_set_lacks_is_said_and_a_spec_that_no_longer_reads_refused() {
        let calibrated = BTreeMap::from([(
            "pair.polymer/glass.jkr_surface_energy_j_m2".to_string(),
            cal(1.0, 2.0, true),
        )]);
        let m = augmented_model(&drip(), &[], &calibrated, &[]).unwrap();
        assert!(
            m.not_written[0].reason.contains("no pair polymer/glass"),
            "{m:?}"
        );
        let mut bad = drip();
        bad["contact_model"] = json!({"normal": "nonsense"});
        let e = augmented_model(&bad, &[], &BTreeMap::new(), &[]).unwrap_err();
        assert!(e.contains("contact_model"), "{e}");
    }
}
