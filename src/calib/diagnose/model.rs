//! The model a diagnosis leaves (`remora diagnose --save-model FILE`, the
//! `augmented_model` of its JSON): the base model's scenario keys with the
//! recalibrated parameters written in, in the shape `--model` takes and a
//! study's `scenario` carries, and, said beside it, what the diagnosis found
//! that the file does not carry and why.
//!
//! The found physics is named and fitted in its reduced-order form
//! (`library`). Where it has a DEM counterpart fitted by DEM runs
//! ([`super::refit`]: the paste's creep for `viscous_creep` and
//! `bond_rupture`) and that refit improves the fit, the counterpart is
//! written too (the creep's contact families with the fitted τ, and the
//! hold's `creep_speedup` it was run with); every other found name is left
//! out, and `not_written` says why per name.

use super::refit::{creep_contact_model, DemRefit};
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
        "viscous_creep" | "bond_rupture" => {
            "its DEM counterpart (the paste's creep: neck viscous_creep and tangential maxwell_creep) was not fitted: the budget left no runs for it"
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
/// `refit` is the DEM refit of the found loss if one ran: written when it
/// improves the fit. Fails when the scenario with the model written no longer reads.
pub fn augmented_model(
    scenario: &Value,
    user_keys: &[String],
    calibrated: &BTreeMap<String, CalibratedParameter>,
    found: &[String],
    refit: Option<&DemRefit>,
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
    let mut user_keys = user_keys.to_vec();
    if let Some(r) = refit.filter(|r| r.improves) {
        let tau = r.parameters["relaxation_time_s"];
        s["contact_model"] = creep_contact_model(&s, tau);
        s["creep_speedup"] = serde_json::json!(r.creep_speedup);
        for k in ["neck", "tangential"] {
            written.insert(format!("contact_model.{k}.relaxation_time_s"), tau);
        }
        written.insert("creep_speedup".into(), r.creep_speedup);
        user_keys.push("creep_speedup".into());
    }
    for n in found {
        let reason = match refit.filter(|r| r.explains.contains(n)) {
            Some(r) if r.improves => continue,
            Some(r) => format!(
                "its DEM counterpart (the paste's creep, dem_refit) was fitted by DEM runs but does not improve the fit (LRT {:.2}, held-out RMSE {:.4} g vs the base's {:.4} g); its reduced-order parameters are in missing_physics",
                r.lrt, r.fit.heldout_rmse, r.fit_base.heldout_rmse
            ),
            None => why_not(n),
        };
        not_written.push(NotWritten {
            name: n.clone(),
            reason,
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
            None,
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
        assert!(m.not_written[1].reason.contains("neck viscous_creep"));
    }

    #[test]
    fn an_unphysical_recalibration_is_left_at_its_base_value() {
        let base_pp = params::get_number(&drip(), PP).unwrap();
        let calibrated = BTreeMap::from([(PP.to_string(), cal(-0.2, base_pp, true))]);
        let m = augmented_model(&drip(), &[], &calibrated, &[], None).unwrap();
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
        let m = augmented_model(&drip(), &[], &calibrated, &[], None).unwrap();
        assert!(
            m.not_written[0].reason.contains("no pair polymer/glass"),
            "{m:?}"
        );
        let mut bad = drip();
        bad["contact_model"] = json!({"normal": "nonsense"});
        let e = augmented_model(&bad, &[], &BTreeMap::new(), &[], None).unwrap_err();
        assert!(e.contains("contact_model"), "{e}");
    }

    fn refit(improves: bool) -> DemRefit {
        let fit = |rmse: f64| super::super::FitSummary {
            rmse,
            heldout_rmse: rmse,
            nll: 0.0,
        };
        DemRefit {
            explains: vec!["bond_rupture".into()],
            family: super::super::refit::FAMILY,
            parameters: BTreeMap::from([("relaxation_time_s".into(), 0.02)]),
            interval90: BTreeMap::from([("relaxation_time_s".into(), [0.015, 0.03])]),
            at_grid_edge: false,
            creep_speedup: 192.0,
            runs: Vec::new(),
            fit_base: fit(0.9),
            fit: fit(if improves { 0.1 } else { 0.95 }),
            lrt: if improves { 500.0 } else { -3.0 },
            improves,
            rescaling_check: None,
            dem_runs: 19,
            replicates: 2,
        }
    }

    #[test]
    fn a_creep_that_improves_the_fit_is_written_with_its_speedup_and_one_that_does_not_is_said() {
        let mut scenario = drip();
        scenario["contact_model"] = json!({"rolling": "spring_dashpot"});
        let found = ["bond_rupture".to_string(), "moisture".to_string()];
        let m =
            augmented_model(&scenario, &[], &BTreeMap::new(), &found, Some(&refit(true))).unwrap();
        let cm = &m.model["contact_model"];
        for k in ["neck", "tangential"] {
            assert_eq!(cm[k]["relaxation_time_s"], 0.02, "{cm}");
        }
        assert_eq!(cm["neck"]["type"], "viscous_creep");
        assert_eq!(cm["tangential"]["type"], "maxwell_creep");
        // the scenario's other families are kept
        assert_eq!(cm["rolling"], scenario["contact_model"]["rolling"]);
        assert_eq!(m.model["creep_speedup"], 192.0);
        assert_eq!(m.written["creep_speedup"], 192.0);
        assert_eq!(m.written["contact_model.neck.relaxation_time_s"], 0.02);
        // the model reads back onto the scenario
        let mut again = drip();
        for (k, v) in m.model.as_object().unwrap() {
            again[k] = v.clone();
        }
        ScenarioSpec::from_value(again).unwrap();
        let names: Vec<&str> = m.not_written.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(names, ["moisture"], "what the creep explains is written");

        let m = augmented_model(
            &scenario,
            &[],
            &BTreeMap::new(),
            &found,
            Some(&refit(false)),
        )
        .unwrap();
        assert!(m.model.get("creep_speedup").is_none() && m.written.is_empty());
        assert!(
            m.not_written[0].reason.contains("does not improve the fit"),
            "{m:?}"
        );
    }
}
