//! The paper's radius and contacts flows on recordings made by the engine
//! itself (other seeds than the flow's, so other packings) read through an
//! instrument written here, apart from `calib`:
//!
//! - the radius flow picks the radius that made the bulk-density recordings,
//!   whichever of two it was;
//! - the contacts flow says "within noise" on drip tests made by the same
//!   model, and "outside" on drip tests made with another paste–steel
//!   surface energy (none: the paste slides off).
//!
//! Small beds (4 g in the 50 ml beaker, 2 g on the plate) keep the runs to
//! seconds.

use rayon::prelude::*;
use remora::calib::flows::{Flow, Verdict};
use remora::calib::params;
use remora::calib::recordings::{parse_json, Recording};
use remora::dem::scenarios::{ScenarioSpec, SimResult};
use remora::dem::world::RunControl;
use remora::rng::Rng;
use serde_json::{json, Value};

fn normal(rng: &mut Rng) -> f64 {
    (-2.0 * rng.uniform().max(1e-300).ln()).sqrt() * (std::f64::consts::TAU * rng.uniform()).cos()
}

fn run(s: Value) -> SimResult {
    ScenarioSpec::from_value(s)
        .unwrap()
        .run(1, &mut RunControl::default())
        .unwrap()
}

/// Runs every run the flow asks for (side by side) and tells it.
fn drive(flow: &mut Flow) -> Vec<(usize, SimResult)> {
    let asks = flow.ask();
    let results: Vec<(usize, SimResult)> = asks
        .par_iter()
        .map(|a| (a.index, a.spec.run(1, &mut RunControl::default()).unwrap()))
        .collect();
    for (i, r) in &results {
        flow.tell(*i, Ok(r)).unwrap();
    }
    results
}

fn bulk_scenario() -> Value {
    json!({"kind": "bulk_density", "paste_mass_g": 4.0})
}

/// Bulk-density recordings at `radius` (seeds 900+): the balance reads the
/// mass and the level gauge the fill height, each with 0.5 % error, so the
/// recorded density carries about 0.7 %.
fn bulk_recordings(radius: f64, rng: &mut Rng) -> Vec<Recording> {
    (0..3)
        .into_par_iter()
        .map(|k| {
            let mut s = bulk_scenario();
            s["particle_radius_mm"] = json!(radius);
            s["seed"] = json!(900 + k);
            (k, run(s).scalars["bulk_density_kg_m3"])
        })
        .collect::<Vec<_>>()
        .into_iter()
        .map(|(k, rho)| {
            let v = rho * (1.0 + 0.005 * normal(rng)) / (1.0 + 0.005 * normal(rng));
            let text = json!({"format": "remora.recording/1", "id": format!("bulk-{radius}-{k}"),
                "scenario": bulk_scenario(), "scalars": {"bulk_density_kg_m3": v}})
            .to_string();
            parse_json("test", &text).unwrap().remove(0)
        })
        .collect()
}

#[test]
fn the_radius_flow_picks_the_radius_that_made_the_recordings() {
    let mut rng = Rng::new(77);
    let radii = [1.0, 1.5];
    let mut told: Option<Vec<(usize, SimResult)>> = None;
    for truth in radii {
        let recs = bulk_recordings(truth, &mut rng);
        let mut flow = Flow::radius(&recs, &radii, 3, 1, 0.05).unwrap();
        // The flow's runs do not depend on the recordings' values: run them once.
        match &told {
            None => told = Some(drive(&mut flow)),
            Some(t) => {
                for (i, r) in t {
                    flow.tell(*i, Ok(r)).unwrap();
                }
            }
        }
        let rep = flow.radius_report().unwrap();
        assert!(rep.finished);
        assert_eq!(rep.dem_runs, 6);
        assert_eq!(
            rep.chosen_mm,
            Some(truth),
            "{}\n{}",
            rep.reason,
            serde_json::to_string_pretty(&rep.radii).unwrap()
        );
        // A 4 g bed scatters by some 10 % from packing to packing, so at
        // three replicates no interval is inside ± 5 %: the choice is the
        // smallest error, and the reason says why.
        let other = rep.radii.iter().find(|r| r.radius_mm != truth).unwrap();
        assert!(!other.error_within_tolerance && !other.acceptable);
        assert!(
            other.error_pct.unwrap().abs() > 20.0,
            "{:?}",
            other.error_pct
        );
        let mine = rep.radii.iter().find(|r| r.radius_mm == truth).unwrap();
        let i = mine.interval90_pct.unwrap();
        assert!(
            i[0] < 0.0 && 0.0 < i[1],
            "the truth's interval holds 0: {i:?}"
        );
        assert!(
            rep.radii[0].particles > rep.radii[1].particles,
            "cost reported"
        );
    }
}

/// A drip test's recording: the engine's residual mass over the hold on the
/// recorded time base, read by a balance with 2 mg white noise.
fn drip_recording(id: &str, scenario: &Value, rng: &mut Rng) -> Recording {
    let res = run(scenario.clone());
    let m = &res.series["residual_mass_g"];
    // A balance reads no less than nothing.
    let values: Vec<f64> = m
        .values
        .iter()
        .map(|v| (v + 0.002 * normal(rng)).max(0.0))
        .collect();
    let mut sc = scenario.clone();
    if let Some(o) = sc.as_object_mut() {
        o.remove("seed");
    }
    let text = json!({"format": "remora.recording/1", "id": id, "scenario": sc,
        "channels": {"residual_mass_g": {"t_s": m.t_s, "values": values}},
        "scalars": {"residual_mass_g": values.last().unwrap()}})
    .to_string();
    parse_json("test", &text).unwrap().remove(0)
}

#[test]
fn the_contacts_flow_tells_the_same_model_from_another_surface_energy() {
    let base = json!({"kind": "drip_droop", "substrate": "galvanized_steel"});
    let mut rng = Rng::new(5);
    let same: Vec<Recording> = (0..2)
        .map(|k| {
            let mut s = base.clone();
            s["seed"] = json!(900 + k);
            drip_recording(&format!("steel-{k}"), &s, &mut rng)
        })
        .collect();
    let mut slick = base.clone();
    params::set_number(
        &mut slick,
        "pair.polymer/galvanized_steel.jkr_surface_energy_j_m2",
        0.0,
    )
    .unwrap();
    let other: Vec<Recording> = (0..2)
        .map(|k| {
            let mut s = slick.clone();
            s["seed"] = json!(900 + k);
            let mut r = drip_recording(&format!("slick-{k}"), &s, &mut rng);
            r.scenario = base.clone(); // the lab's scenario: steel, as given
            r
        })
        .collect();

    let mut flow = Flow::contacts(&same, 2, 1, Vec::new()).unwrap();
    let runs = drive(&mut flow);
    let rep = flow.contacts_report().unwrap();
    let row = &rep.substrates[0];
    assert_eq!(row.substrate, "galvanized_steel");
    assert_eq!(row.verdict, Verdict::WithinNoise, "{row:?}");
    assert!(
        row.measured.sd > 0.001 && row.measured.sd < 0.004,
        "the balance's noise read off the channels: {}",
        row.measured.sd
    );

    let mut flow = Flow::contacts(&other, 2, 1, Vec::new()).unwrap();
    for (i, r) in &runs {
        flow.tell(*i, Ok(r)).unwrap();
    }
    let rep = flow.contacts_report().unwrap();
    let row = &rep.substrates[0];
    assert_eq!(row.verdict, Verdict::Outside, "{row:?}");
    let d = row.difference.as_ref().unwrap();
    assert!(
        d.interval90[1] < 0.0,
        "less paste stays than the model says: {d:?}"
    );
}
