//! `/api/v1/calibrations` through the real server: a calibration against a
//! stored recording runs as jobs with progress and ends with the CLI's
//! report; a bad request is a problem naming its field and stores nothing;
//! a server killed mid-calibration resumes it on restart, each run once.

mod common;

use common::{pair_recording, Server, TempDir};
use remora::dem::scenarios::ScenarioSpec;
use remora::dem::world::RunControl;
use serde_json::{json, Value};
use std::time::{Duration, Instant};

const GAMMA: &str = common::PAIR_GAMMA;

/// `remora calibrate ARGS --json`, which must succeed: its JSON.
fn calibrate_json(args: &[&std::ffi::OsStr]) -> Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_remora"))
        .arg("calibrate")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn wait_calibration(srv: &Server, id: &str, timeout: Duration) -> Value {
    let t0 = Instant::now();
    loop {
        let v = srv.get(&format!("/api/v1/calibrations/{id}")).json();
        if v["status"] != "running" {
            return v;
        }
        assert!(t0.elapsed() < timeout, "still running: {v}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn a_calibration_runs_as_jobs_with_progress_and_ends_with_its_report() {
    let dir = TempDir::new("cal-api");
    let srv = Server::start(&dir.path().join("c.db"), &["--workers", "2"], &[]);
    let r = srv.post(
        "/api/v1/recordings",
        &pair_recording("pair-1").to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let body =
        json!({"recordings": ["pair-1"], "free": [format!("{GAMMA}=1:12")], "budget_runs": 10});
    let r = srv.post("/api/v1/calibrations", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    assert_eq!(
        r.header("location"),
        Some(format!("/api/v1/calibrations/{id}").as_str())
    );
    let v = wait_calibration(&srv, &id, Duration::from_secs(180));
    assert_eq!(v["status"], "succeeded", "{v}");
    assert_eq!(v["flow"], "general");
    let rep = &v["report"];
    let p = &rep["parameters"][0];
    assert_eq!(p["name"], GAMMA);
    let (lo, hi) = (
        p["interval90"][0].as_f64().unwrap(),
        p["interval90"][1].as_f64().unwrap(),
    );
    assert!(
        lo < hi && (p["estimate"].as_f64().unwrap() - 2.5).abs() < 0.25,
        "{p}"
    );
    // the same loop as the CLI's: the same answer from the same recording
    let file = dir.path().join("pair-1.json");
    std::fs::write(&file, pair_recording("pair-1").to_string()).unwrap();
    let report_dir = dir.path().join("cli-report");
    let free = format!("{GAMMA}=1:12");
    let cli = calibrate_json(&[
        "--recordings".as_ref(),
        file.as_os_str(),
        "--free".as_ref(),
        free.as_ref(),
        "--budget-runs".as_ref(),
        "10".as_ref(),
        "--report".as_ref(),
        report_dir.as_os_str(),
    ]);
    let c = &cli["parameters"][0];
    for k in 0..2 {
        let (a, b) = (
            p["interval90"][k].as_f64().unwrap(),
            c["interval90"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-6 * b, "service {p} vs CLI {c}");
    }
    assert_eq!(cli["dem_runs"], rep["dem_runs"]);
    // the service draws the CLI's report: the same files, the plots as SVG
    let files = srv.get(&format!("/api/v1/calibrations/{id}/report")).json();
    let mut names: Vec<String> = files["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    names.sort();
    let mut cli_names: Vec<String> = std::fs::read_dir(dir.path().join("cli-report"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    cli_names.sort();
    assert_eq!(names, cli_names);
    assert!(names.iter().any(|n| n.contains("force_n")), "{names:?}");
    for n in &names {
        let r = srv.get(&format!("/api/v1/calibrations/{id}/report/{n}"));
        assert_eq!(r.status, 200, "{n}: {}", r.body);
        if n.ends_with(".svg") {
            assert_eq!(r.header("content-type"), Some("image/svg+xml"));
            assert!(r.body.starts_with("<svg"), "{n}");
        } else {
            assert!(r.body.contains(GAMMA), "{n}: {}", r.body);
        }
    }
    let r = srv.get(&format!("/api/v1/calibrations/{id}/report/nope.svg"));
    assert_eq!(r.status, 404);
    assert_eq!(r.header("content-type"), Some("application/problem+json"));
    assert_eq!(v["progress"]["dem_runs"], rep["dem_runs"]);
    assert_eq!(v["progress"]["planned_runs"], 10);
    // every run was an ordinary job, succeeded, once per key
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len() as u64, rep["dem_runs"].as_u64().unwrap());
    let mut keys: Vec<&str> = runs.iter().map(|r| r["key"].as_str().unwrap()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), runs.len());
    for r in runs {
        assert_eq!(r["status"], "succeeded", "{r}");
        let job = srv.get(&format!("/api/v1/jobs/{}", r["job_id"].as_str().unwrap()));
        assert_eq!(job.status, 200);
        assert_eq!(job.json()["status"], "succeeded");
    }
    let list = srv.get("/api/v1/calibrations").json();
    assert_eq!(list["total"], 1);
    assert_eq!(list["items"][0]["id"], id.as_str());
}

#[test]
fn a_bad_calibration_request_names_its_field_and_stores_nothing() {
    let dir = TempDir::new("cal-api-bad");
    let srv = Server::start(&dir.path().join("c.db"), &["--workers", "1"], &[]);
    let rec = pair_recording("pair-1");
    assert_eq!(
        srv.post("/api/v1/recordings", &rec.to_string(), &[]).status,
        201
    );
    let free = format!("{GAMMA}=1:12");
    for (body, field, says) in [
        (
            json!({"recordings": ["nope"], "free": [free]}),
            "recordings[0]",
            "no stored recording `nope`",
        ),
        (
            json!({"recordings": [], "free": [free]}),
            "recordings",
            "at least one",
        ),
        (
            json!({"recordings": ["pair-1"], "free": ["gamma"]}),
            "free",
            "NAME=LOW:HIGH",
        ),
        (
            json!({"recordings": ["pair-1"]}),
            "free",
            "name the free parameters",
        ),
        (
            json!({"recordings": ["pair-1"], "flow": "radius"}),
            "recordings",
            "bulk-density",
        ),
        (
            json!({"recordings": ["pair-1"], "flow": "radius", "free": [free]}),
            "free",
            "does not apply to the radius flow",
        ),
        (
            json!({"recordings": ["pair-1"], "flow": "contacts", "replicates": 0}),
            "recordings",
            "drip-test",
        ),
        (
            json!({"recordings": ["pair-1"], "free": [free], "budget_runs": 2}),
            "budget_runs",
            "too small",
        ),
        (
            json!({"recordings": ["pair-1"], "free": [free], "priors": [format!("{GAMMA}=lognormal:40:0.3")]}),
            "priors",
            "outside the free range",
        ),
        (
            json!({"recordings": ["pair-1"], "free": [free], "colour": "red"}),
            "colour",
            "unknown field",
        ),
        (
            json!({"recordings": ["pair-1", "pair-1"], "free": [free]}),
            "recordings[1]",
            "given twice",
        ),
        (
            json!({"recordings": ["pair-1"], "free": [free], "beds": 2}),
            "beds",
            "no settled bed",
        ),
        (
            json!({"recordings": ["pair-1"], "flow": "radius", "beds": 2}),
            "beds",
            "does not apply to the radius flow",
        ),
    ] {
        let r = srv.post("/api/v1/calibrations", &body.to_string(), &[]);
        assert_eq!(r.status, 422, "{body}: {}", r.body);
        assert_eq!(
            r.header("content-type"),
            Some("application/problem+json"),
            "{body}"
        );
        let p = r.json();
        assert_eq!(p["field"], field, "{body}: {p}");
        assert!(p["detail"].as_str().unwrap().contains(says), "{body}: {p}");
    }
    assert_eq!(srv.get("/api/v1/calibrations").json()["total"], 0);
    assert_eq!(srv.get("/api/v1/jobs").json()["total"], 0);
    assert_eq!(srv.get("/healthz").status, 200);
    assert_eq!(srv.get("/api/v1/calibrations/nope").status, 404);
}

/// Two drip tests on steel (seeds 901, 902) with a 2 mg balance.
fn drip_recordings() -> Value {
    let mut out = Vec::new();
    for k in 1..=2u64 {
        let s = json!({"kind": "drip_droop", "substrate": "galvanized_steel", "seed": 900 + k});
        let res = ScenarioSpec::from_value(s)
            .unwrap()
            .run(1, &mut RunControl::default())
            .unwrap();
        let m = &res.series["residual_mass_g"];
        let v: Vec<f64> = m
            .values
            .iter()
            .enumerate()
            .map(|(i, x)| (x + 0.002 * (((i as f64 + k as f64) * 2.7).sin())).max(0.0))
            .collect();
        out.push(json!({
            "format": "remora.recording/1", "id": format!("droop-{k}"),
            "scenario": {"kind": "drip_droop", "substrate": "galvanized_steel"},
            "channels": {"residual_mass_g": {"t_s": m.t_s, "values": v}},
            "scalars": {"residual_mass_g": v.last().unwrap()}
        }));
    }
    Value::Array(out)
}

#[test]
fn a_calibration_killed_mid_way_resumes_on_restart_each_run_once() {
    let dir = TempDir::new("cal-api-kill");
    let db = dir.path().join("c.db");
    let mut srv = Server::start(&db, &["--workers", "1", "--threads", "1"], &[]);
    // the recordings inline this time
    let body = json!({"flow": "contacts", "recordings": drip_recordings(), "replicates": 3});
    let r = srv.post("/api/v1/calibrations", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    // kill it once the first run has ended and the others wait
    let t0 = Instant::now();
    loop {
        let v = srv.get(&format!("/api/v1/calibrations/{id}")).json();
        let runs = v["runs"].as_array().cloned().unwrap_or_default();
        if runs.iter().any(|r| r["status"] == "succeeded") {
            assert!(runs.iter().any(|r| r["status"] != "succeeded"), "{v}");
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "{v}");
        std::thread::sleep(Duration::from_millis(100));
    }
    srv.kill9();
    let srv = Server::start(&db, &["--workers", "2", "--threads", "1"], &[]);
    let v = wait_calibration(&srv, &id, Duration::from_secs(180));
    assert_eq!(v["status"], "succeeded", "{v}");
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3, "one job per planned run: {v}");
    let rep = &v["report"];
    assert_eq!(rep["dem_runs"], 3);
    let row = &rep["substrates"][0];
    assert_eq!(row["substrate"], "galvanized_steel");
    assert!(
        ["within_noise", "outside"].contains(&row["verdict"].as_str().unwrap()),
        "{row}"
    );
    assert_eq!(row["simulated"]["n"], 3);
}

const STEEL_GAMMA: &str = "pair.polymer/galvanized_steel.jkr_surface_energy_j_m2";

#[test]
fn a_calibration_on_shared_beds_settles_each_once_and_branches_its_runs() {
    let dir = TempDir::new("cal-beds");
    let srv = Server::start(&dir.path().join("c.db"), &["--workers", "2"], &[]);
    let recs = drip_recordings();
    let free = format!("{STEEL_GAMMA}=1:8");
    let body = json!({"recordings": recs, "free": [free], "budget_runs": 6, "beds": 2});
    let r = srv.post("/api/v1/calibrations", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    // no report before it has succeeded
    let early = srv.get(&format!("/api/v1/calibrations/{id}/report"));
    assert_eq!(early.status, 409, "{}", early.body);
    let v = wait_calibration(&srv, &id, Duration::from_secs(300));
    assert_eq!(v["status"], "succeeded", "{v}");
    let rep = &v["report"];
    assert_eq!(
        (rep["beds"].as_u64(), rep["bed_settles"].as_u64()),
        (Some(2), Some(2))
    );
    let runs = v["runs"].as_array().unwrap();
    let (beds, dem): (Vec<&Value>, Vec<&Value>) = runs
        .iter()
        .partition(|r| r["key"].as_str().unwrap().starts_with("bed."));
    let mut keys: Vec<&str> = beds.iter().map(|r| r["key"].as_str().unwrap()).collect();
    keys.sort();
    assert_eq!(keys, ["bed.0.0", "bed.0.1"], "each bed settled once");
    for b in &beds {
        assert_eq!(b["status"], "succeeded", "{b}");
        let res = srv.get(&format!(
            "/api/v1/jobs/{}/result",
            b["job_id"].as_str().unwrap()
        ));
        assert_eq!(res.status, 200, "{}", res.body);
        assert!(res.json()["settled_bed"]["particles"].as_u64().unwrap() > 100);
    }
    assert_eq!(dem.len() as u64, rep["dem_runs"].as_u64().unwrap());
    let points = rep["points"].as_array().unwrap();
    for r in &dem {
        let key = r["key"].as_str().unwrap();
        let point: usize = key.split('.').next().unwrap().parse().unwrap();
        let res = srv
            .get(&format!(
                "/api/v1/jobs/{}/result",
                r["job_id"].as_str().unwrap()
            ))
            .json();
        let from = &res["manifest"]["started_from"];
        if points[point]["confirm"] == true {
            assert!(from.is_null(), "the confirmation settles its own: {from}");
        } else {
            assert!(
                from.as_str().unwrap().contains("settled `drip_droop` bed"),
                "run {key} branched: {from}"
            );
        }
    }
    // the CLI branches the same runs from the same beds: the same answer
    let mut files = Vec::new();
    for (k, rec) in recs.as_array().unwrap().iter().enumerate() {
        let f = dir.path().join(format!("droop-{k}.json"));
        std::fs::write(&f, rec.to_string()).unwrap();
        files.push(f);
    }
    let mut args: Vec<&std::ffi::OsStr> = vec!["--recordings".as_ref()];
    args.extend(files.iter().map(|f| f.as_os_str()));
    for a in ["--free", &free, "--budget-runs", "6", "--beds", "2"] {
        args.push(a.as_ref());
    }
    let cli = calibrate_json(&args);
    assert_eq!(cli["beds"], 2);
    let cp = cli["points"].as_array().unwrap();
    assert_eq!(cp.len(), points.len());
    for (a, b) in points.iter().zip(cp) {
        assert_eq!(a["values"], b["values"]);
        let (x, y) = (
            a["deviance"].as_f64().unwrap(),
            b["deviance"].as_f64().unwrap(),
        );
        assert!(
            (x - y).abs() <= 1e-6 * y.abs().max(1.0),
            "service {a} vs CLI {b}"
        );
    }
}
