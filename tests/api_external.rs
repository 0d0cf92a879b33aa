//! Results computed elsewhere (another machine's `remora simulate`, LAMMPS via
//! `remora export lammps` / `import lammps`): a server started with
//! `--workers 0` only queues; `GET /api/v1/jobs/{id}/spec` gives what to run
//! and `POST /api/v1/jobs/{id}/result` stores the run as the job's result, so
//! a study goes on to its analysis as if its own workers had run it.

mod common;

use common::{pulloff_study, Server, TempDir};
use serde_json::Value;
use std::process::Command;
use std::time::{Duration, Instant};

/// Runs `spec` with `remora simulate --json` (the "other machine").
fn simulate_elsewhere(dir: &TempDir, spec: &Value) -> Value {
    let path = dir.path().join("spec.json");
    std::fs::write(&path, spec.to_string()).unwrap();
    serde_json::from_slice(&common::remora_ok(&[
        "simulate",
        path.to_str().unwrap(),
        "--json",
        "--threads",
        "1",
    ]))
    .unwrap()
}

fn queued_jobs(srv: &Server, study: &str) -> Vec<String> {
    let r = srv.get(&format!(
        "/api/v1/jobs?study_id={study}&status=queued&limit=100"
    ));
    assert_eq!(r.status, 200, "{}", r.body);
    r.json()["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_queue_only_server_takes_a_result_computed_elsewhere() {
    let dir = TempDir::new("external");
    let srv = Server::start(&dir.path().join("r.db"), &["--workers", "0"], &[]);
    let r = srv.post(
        "/api/v1/simulations",
        r#"{"kind":"pulloff","speed_m_s":0.002,"series_points":50}"#,
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    // nothing runs it here
    std::thread::sleep(Duration::from_millis(800));
    let job = srv.get(&format!("/api/v1/jobs/{id}")).json();
    assert_eq!(job["status"], "queued", "{job}");
    assert_eq!(srv.get(&format!("/api/v1/jobs/{id}/result")).status, 409);

    let r = srv.get(&format!("/api/v1/jobs/{id}/spec"));
    assert_eq!(r.status, 200, "{}", r.body);
    let spec = r.json();
    assert_eq!(spec["kind"], "pulloff");
    assert_eq!(spec["speed_m_s"], 0.002);
    let result = simulate_elsewhere(&dir, &spec);
    let path = format!("/api/v1/jobs/{id}/result");

    // what is not this job's result is refused, naming the field, and stores nothing
    let r = srv.post(&path, "{\"kind\":", &[]);
    assert_eq!((r.status, r.json()["field"].as_str()), (422, Some("body")));
    let mut other = result.clone();
    other["kind"] = "drip_droop".into();
    let r = srv.post(&path, &other.to_string(), &[]);
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (422, Some("kind")),
        "{}",
        r.body
    );
    let mut other = result.clone();
    other["manifest"]["spec"]["speed_m_s"] = 0.003.into();
    let r = srv.post(&path, &other.to_string(), &[]);
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (422, Some("manifest.spec.speed_m_s")),
        "{}",
        r.body
    );
    assert!(r.json()["detail"].as_str().unwrap().contains("0.002"));
    let r = request_text_plain(&srv, &path, &result.to_string());
    assert_eq!(r.status, 415, "{}", r.body);
    assert_eq!(
        srv.get(&format!("/api/v1/jobs/{id}")).json()["status"],
        "queued"
    );

    // the job's own result is stored as a worker's would be
    let r = srv.post(&path, &result.to_string(), &[]);
    assert_eq!(r.status, 200, "{}", r.body);
    assert_eq!(r.json()["status"], "succeeded", "{}", r.body);
    let stored = srv.get(&path).json();
    assert_eq!(stored["scalars"], result["scalars"]);
    assert_eq!(stored["manifest"]["spec"], result["manifest"]["spec"]);
    // one result per job
    let r = srv.post(&path, &result.to_string(), &[]);
    assert_eq!(r.status, 409, "{}", r.body);
    assert!(r.json()["detail"].as_str().unwrap().contains("already"));
    let r = srv.post("/api/v1/jobs/nope/result", &result.to_string(), &[]);
    assert_eq!(r.status, 404);
    // a cancelled job takes none (it is not queued any more)
    let r = srv.post(
        "/api/v1/simulations",
        r#"{"kind":"pulloff","speed_m_s":0.002,"series_points":50}"#,
        &[],
    );
    let id2 = r.json()["id"].as_str().unwrap().to_string();
    assert_eq!(srv.delete(&format!("/api/v1/jobs/{id2}")).status / 100, 2);
    let r = srv.post(
        &format!("/api/v1/jobs/{id2}/result"),
        &result.to_string(),
        &[],
    );
    assert_eq!(r.status, 409, "{}", r.body);
}

#[test]
fn a_study_whose_runs_are_all_computed_elsewhere_gets_its_analysis() {
    let dir = TempDir::new("external-study");
    let srv = Server::start(&dir.path().join("r.db"), &["--workers", "0"], &[]);
    let r = srv.post(
        "/api/v1/studies",
        &pulloff_study(0.001, 0.003).to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let study = r.json()["id"].as_str().unwrap().to_string();
    let t0 = Instant::now();
    let mut posted = 0;
    loop {
        let v = srv.get(&format!("/api/v1/studies/{study}")).json();
        if matches!(v["status"].as_str(), Some("succeeded" | "failed")) {
            assert_eq!(v["status"], "succeeded", "{v}");
            break;
        }
        for id in queued_jobs(&srv, &study) {
            let spec = srv.get(&format!("/api/v1/jobs/{id}/spec")).json();
            let result = simulate_elsewhere(&dir, &spec);
            let r = srv.post(
                &format!("/api/v1/jobs/{id}/result"),
                &result.to_string(),
                &[],
            );
            assert_eq!(r.status, 200, "{}", r.body);
            posted += 1;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "study still {}",
            v["status"]
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(posted >= 15, "{posted} results posted");
    let a = srv.get(&format!("/api/v1/studies/{study}/analysis"));
    assert_eq!(a.status, 200, "{}", a.body);
    let a = a.json();
    assert!(a.to_string().contains("peak_force_n"), "{a}");
    let o = srv.get(&format!("/api/v1/studies/{study}/optimum"));
    assert_eq!(o.status, 200, "{}", o.body);
}

#[test]
fn only_the_server_may_run_no_workers() {
    let dir = TempDir::new("external-cli");
    let spec = dir.path().join("s.json");
    std::fs::write(&spec, pulloff_study(0.001, 0.003).to_string()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(["study", "run", spec.to_str().unwrap(), "--workers", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--workers"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn request_text_plain(srv: &Server, path: &str, body: &str) -> common::Resp {
    common::request(
        &srv.addr,
        "POST",
        path,
        &[("Content-Type", "text/plain")],
        Some(body.as_bytes()),
    )
}
