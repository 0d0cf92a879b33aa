//! `POST /api/v1/diagnoses`: the discrepancy engine as a job of the service,
//! on stored and posted recordings; its diagnosis equals `remora diagnose
//! --json` on the same recordings and options; bad requests are refused
//! naming the field and store nothing; a queued diagnosis is cancelled.

mod common;

use common::{drips, remora_ok, Server, TempDir};
use serde_json::{json, Value};
use std::time::Duration;

#[test]
fn a_diagnosis_runs_as_a_job_and_equals_the_cli() {
    let dir = TempDir::new("diagnoses");
    let srv = Server::start(&dir.path().join("r.db"), &[], &[]);
    // two recordings stored, the third posted with the request
    let r = srv.post(
        "/api/v1/recordings",
        &json!([drips(0), drips(1)]).to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let body = json!({"recordings": ["drips-0", "drips-1", drips(2)],
                      "bootstrap": 49, "budget_runs": 1, "share_noise": true});
    let r = srv.post("/api/v1/diagnoses", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    assert_eq!(
        r.header("location").unwrap(),
        format!("/api/v1/diagnoses/{id}")
    );
    // the job is listed with the others, of its own kind
    let job = srv.get(&format!("/api/v1/jobs/{id}")).json();
    assert_eq!(job["kind"], "diagnose", "{job}");
    assert_eq!(srv.get(&format!("/api/v1/jobs/{id}/spec")).status, 409);

    let v = srv.wait_final(&format!("/api/v1/diagnoses/{id}"), Duration::from_secs(300));
    assert_eq!(v["status"], "succeeded", "{v}");
    assert_eq!(v["progress"], 1.0);
    let d = &v["diagnosis"];
    assert_eq!(d["verdict"], "identified", "{d:#}");
    assert_eq!(d["missing_physics"][0]["name"], "bond_rupture");
    assert_eq!(d["dem_runs"], 1);
    // the slow noise's sharing was decided over the three recordings
    assert_eq!(d["noise_sharing"]["df"], 4, "{}", d["noise_sharing"]);
    // its DEM run ran as a simulate job of its own (on any worker)
    assert_eq!(v["runs"]["total"], 1, "{v}");
    assert_eq!(v["runs"]["succeeded"], 1, "{v}");
    let run = v["runs"]["job_ids"][0].as_str().unwrap();
    let rj = srv.get(&format!("/api/v1/jobs/{run}")).json();
    assert_eq!(
        (rj["kind"].as_str(), rj["status"].as_str()),
        (Some("simulate"), Some("succeeded")),
        "{rj}"
    );
    assert_eq!(srv.get(&format!("/api/v1/jobs/{run}/spec")).status, 200);

    // the same recordings and options through the CLI
    let mut files = Vec::new();
    for k in 0..3 {
        let p = dir.path().join(format!("drips-{k}.json"));
        std::fs::write(&p, drips(k).to_string()).unwrap();
        files.push(p.display().to_string());
    }
    let mut args = vec![
        "diagnose",
        "--json",
        "--bootstrap",
        "49",
        "--budget-runs",
        "1",
        "--share-noise",
        "--recordings",
    ];
    args.extend(files.iter().map(String::as_str));
    let cli: Value = serde_json::from_slice(&remora_ok(&args)).unwrap();
    for key in [
        "verdict",
        "mismatch",
        "missing_physics",
        "confounded_with",
        "calibrated_parameters",
        "fit_before",
        "fit_after",
        "candidates",
        "dem_runs",
        "augmented_model",
        "noise_sharing",
    ] {
        assert!(d.get(key).is_some(), "no `{key}` in {d}");
        assert_eq!(d[key], cli[key], "`{key}` differs from the CLI's");
    }
}

#[test]
fn a_bad_diagnosis_request_is_refused_naming_the_field_and_stores_nothing() {
    let dir = TempDir::new("diagnoses-bad");
    let srv = Server::start(&dir.path().join("r.db"), &["--workers", "0"], &[]);
    let rec = drips(0);
    let mut pulloff: Value =
        serde_json::from_str(include_str!("../examples/recordings/plates-r1.json")).unwrap();
    pulloff["id"] = "plates".into();
    let mut short = drips(1);
    short["channels"]["residual_mass_g"]["t_s"] = json!([0.0, 1.0, 2.0]);
    short["channels"]["residual_mass_g"]["values"] = json!([2.0, 2.0, 2.0]);
    for (body, field) in [
        (json!({"recordings": [rec], "extra": 1}), "extra"),
        (json!({"recordings": []}), "recordings"),
        (json!({"recordings": ["nope"]}), "recordings[0]"),
        (json!({"recordings": [rec], "alpha": 0.7}), "alpha"),
        (json!({"recordings": [rec], "bootstrap": 5}), "bootstrap"),
        (
            json!({"recordings": [rec], "budget_runs": 0}),
            "budget_runs",
        ),
        (json!({"recordings": [rec], "model": [1]}), "model"),
        (
            json!({"recordings": [rec], "share_noise": "yes"}),
            "share_noise",
        ),
        (
            json!({"recordings": [rec], "model": {"tilt_deg": "ninety"}}),
            "model",
        ),
        (json!({"recordings": [pulloff]}), "recordings"),
        (json!({"recordings": [short]}), "recordings"),
    ] {
        let r = srv.post("/api/v1/diagnoses", &body.to_string(), &[]);
        assert_eq!(
            (r.status, r.json()["field"].as_str()),
            (422, Some(field)),
            "{body}: {}",
            r.body
        );
    }
    assert_eq!(srv.get("/api/v1/jobs").json()["total"], 0);
    let r = srv.post("/api/v1/diagnoses", "{\"recordings\":", &[]);
    assert_eq!(r.status, 400, "{}", r.body);
    assert_eq!(srv.get("/api/v1/diagnoses/nope").status, 404);

    // a queued diagnosis (no worker here) is cancelled; a simulation is no diagnosis
    let r = srv.post(
        "/api/v1/diagnoses",
        &json!({"recordings": [rec]}).to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    let v = srv.get(&format!("/api/v1/diagnoses/{id}")).json();
    assert_eq!(
        (v["status"].as_str(), &v["diagnosis"]),
        (Some("queued"), &Value::Null)
    );
    let runs = v["runs"]["job_ids"].as_array().unwrap().clone();
    assert!(!runs.is_empty(), "{v}");
    let r = srv.delete(&format!("/api/v1/diagnoses/{id}"));
    assert_eq!(r.status, 200, "{}", r.body);
    assert_eq!(r.json()["status"], "cancelled", "{}", r.body);
    // its DEM runs are cancelled with it
    assert_eq!(r.json()["runs"]["cancelled"], runs.len(), "{}", r.body);
    for j in &runs {
        let j = srv
            .get(&format!("/api/v1/jobs/{}", j.as_str().unwrap()))
            .json();
        assert_eq!(j["status"], "cancelled", "{j}");
    }
    let r = srv.post(
        "/api/v1/simulations",
        r#"{"kind":"pulloff","series_points":50}"#,
        &[],
    );
    let sim = r.json()["id"].as_str().unwrap().to_string();
    assert_eq!(srv.get(&format!("/api/v1/diagnoses/{sim}")).status, 404);
}

#[test]
fn a_diagnosis_whose_run_failed_names_it_and_a_retry_runs_it_again() {
    let dir = TempDir::new("diagnoses-retry");
    let db = dir.path().join("r.db");
    let body = json!({"recordings": [drips(0), drips(1), drips(2)],
                      "bootstrap": 49, "budget_runs": 1})
    .to_string();
    // every run past a 10 ms time limit: the DEM run fails, then the diagnosis
    let id = {
        let srv = Server::start(&db, &["--job-timeout-s", "0.01"], &[]);
        let r = srv.post("/api/v1/diagnoses", &body, &[]);
        assert_eq!(r.status, 201, "{}", r.body);
        let id = r.json()["id"].as_str().unwrap().to_string();
        let v = srv.wait_final(&format!("/api/v1/diagnoses/{id}"), Duration::from_secs(120));
        assert_eq!(v["status"], "failed", "{v}");
        assert_eq!(v["runs"]["failed"], 1, "{v}");
        let err = v["error"].as_str().unwrap();
        assert!(
            err.contains("DEM run 1 of 1") && err.contains("timed out"),
            "{err}"
        );
        id
    };
    // the same database without the limit: retrying the diagnosis re-runs its run
    let srv = Server::start(&db, &[], &[]);
    let r = srv.post(&format!("/api/v1/jobs/{id}/retry"), "", &[]);
    assert_eq!(r.status, 200, "{}", r.body);
    let v = srv.wait_final(&format!("/api/v1/diagnoses/{id}"), Duration::from_secs(300));
    assert_eq!(v["status"], "succeeded", "{v}");
    assert_eq!(v["runs"]["succeeded"], 1, "{v}");
    assert_eq!(v["diagnosis"]["verdict"], "identified", "{v}");
}

/// The service's DEM refit: three drip tests of a paste that really creeps
/// (`common::creep_recordings`: DEM runs of the creep's families, τ = 20 ms,
/// through a load cell's noise) posted as a diagnosis with the default
/// budget. The diagnose job names the loss, fits the paste's creep by DEM
/// runs of its own (`dem_refit`): τ comes back inside its 90 % interval, the
/// rescaling check passes, the fit improves on held-out recordings, and the
/// augmented model it returns carries the refitted creep, as `--save-model`
/// writes it. About 4 minutes on 2 cores.
#[test]
#[ignore]
fn a_diagnosis_job_refits_a_concealed_creep_in_the_dem() {
    let dir = TempDir::new("diagnoses-creep");
    let truth = 0.02;
    let recs = common::creep_recordings(dir.path(), truth);
    let srv = Server::start(&dir.path().join("r.db"), &[], &[]);
    let body = json!({"recordings": recs, "bootstrap": 49});
    let r = srv.post("/api/v1/diagnoses", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    let v = srv.wait_final(
        &format!("/api/v1/diagnoses/{id}"),
        Duration::from_secs(1200),
    );
    assert_eq!(v["status"], "succeeded", "{v}");
    let d = &v["diagnosis"];
    assert_eq!(d["verdict"], "identified", "{d:#}");
    let named = d["missing_physics"][0]["name"].as_str().unwrap();
    assert!(matches!(named, "viscous_creep" | "bond_rupture"), "{named}");
    let tau = common::check_creep_refit(d, truth);
    let r = &d["dem_refit"];
    // the base runs were simulate jobs, the refit's runs the diagnose job's own
    let base_runs = v["runs"]["total"].as_u64().unwrap();
    let refit_runs = r["dem_runs"].as_u64().unwrap();
    assert!(refit_runs > 0);
    assert_eq!(d["dem_runs"].as_u64().unwrap(), base_runs + refit_runs);
    assert!(d["dem_runs"].as_u64().unwrap() <= 150);
    // the augmented model: the refitted creep with its speedup
    let m = &d["augmented_model"]["model"];
    assert_eq!(
        m["contact_model"]["neck"]["relaxation_time_s"], tau,
        "{m:#}"
    );
    assert_eq!(m["creep_speedup"], r["creep_speedup"], "{m:#}");
}
