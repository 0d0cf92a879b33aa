//! End-to-end tests of `remora serve`: the real binary on an ephemeral port with
//! a fresh database file. Pulloff runs are milliseconds at speed ~1e-3 m/s.

mod common;

use common::{pulloff_study, small_rib_study, with_store, Server, TempDir};
use serde_json::Value;
use std::collections::BTreeSet;
use std::process::Command;
use std::time::{Duration, Instant};

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// Compares ANOVA rows and coefficients of two `remora fit --json` shaped objects.
fn assert_same_fit(api: &Value, cli: &Value) {
    let (ra, rc) = (
        api["anova"].as_array().unwrap(),
        cli["anova"].as_array().unwrap(),
    );
    assert_eq!(ra.len(), rc.len());
    for (a, c) in ra.iter().zip(rc) {
        assert_eq!(a["source"], c["source"]);
        for k in ["sum_of_squares", "f_value", "p_value"] {
            match (a[k].as_f64(), c[k].as_f64()) {
                (Some(x), Some(y)) => {
                    assert!(rel_close(x, y, 1e-6), "{} {k}: {x} vs {y}", a["source"])
                }
                (x, y) => assert_eq!(x.is_some(), y.is_some(), "{} {k}", a["source"]),
            }
        }
    }
    let (ca, cc) = (
        api["coefficients"].as_array().unwrap(),
        cli["coefficients"].as_array().unwrap(),
    );
    assert_eq!(ca.len(), cc.len());
    for (a, c) in ca.iter().zip(cc) {
        assert_eq!(a["term"], c["term"]);
        let (x, y) = (
            a["estimate"].as_f64().unwrap(),
            c["estimate"].as_f64().unwrap(),
        );
        assert!(rel_close(x, y, 1e-6), "{}: {x} vs {y}", a["term"]);
    }
    for k in ["r_squared", "adj_r_squared", "pred_r_squared"] {
        if let (Some(x), Some(y)) = (
            api["fit_statistics"][k].as_f64(),
            cli["fit_statistics"][k].as_f64(),
        ) {
            assert!(rel_close(x, y, 1e-6), "{k}: {x} vs {y}");
        }
    }
}

#[test]
fn study_end_to_end_agrees_with_remora_fit() {
    let dir = TempDir::new("e2e");
    let srv = Server::start(
        &dir.path().join("db/remora.db"),
        &["--workers", "2", "--threads", "1"],
        &[],
    );
    assert_eq!(srv.get("/healthz").status, 200);
    assert_eq!(srv.get("/readyz").status, 200);
    let body = include_str!("../examples/pulloff-study.json");
    let r = srv.post("/api/v1/studies", body, &[("Idempotency-Key", "e2e-1")]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    assert_eq!(
        r.header("location"),
        Some(format!("/api/v1/studies/{id}").as_str())
    );
    // the same key and body: the same answer, no second study
    let again = srv.post("/api/v1/studies", body, &[("Idempotency-Key", "e2e-1")]);
    assert_eq!(again.status, 201);
    assert_eq!(again.json()["id"], id.as_str());
    assert_eq!(again.header("idempotent-replayed"), Some("true"));
    let other = srv.post(
        "/api/v1/studies",
        "{\"name\":\"x\"}",
        &[("Idempotency-Key", "e2e-1")],
    );
    assert_eq!(other.status, 422, "{}", other.body);
    assert_eq!(srv.get("/api/v1/studies").json()["total"], 1);

    let done = srv.wait_study(&id, Duration::from_secs(60));
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["progress"], 1.0);
    let runs = done["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 15);
    for r in runs {
        assert_eq!(r["status"], "succeeded");
        assert!(r["results"]["peak_force_n"].as_f64().unwrap() > 0.0);
        assert_eq!(r["factors"].as_object().unwrap().len(), 3);
    }
    // every run ran with a placement seed of its own (replicate_seeds defaults to on)
    let mut seeds: Vec<u64> = runs.iter().map(|r| r["seed"].as_u64().unwrap()).collect();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), 15, "{runs:?}");
    // pagination
    let p = srv
        .get(&format!("/api/v1/studies/{id}/runs?limit=4&offset=12"))
        .json();
    assert_eq!(p["items"].as_array().unwrap().len(), 3);
    assert_eq!(p["total"], 15);
    assert!(p["next"].is_null());

    // the analysis agrees with `remora fit --json` on the exported CSV
    let csv = srv.get(&format!("/api/v1/studies/{id}/runs.csv"));
    assert_eq!(csv.status, 200);
    let csv_path = dir.path().join("runs.csv");
    std::fs::write(&csv_path, &csv.body).unwrap();
    for response in ["peak_force_n", "break_separation_m"] {
        let api = srv.get(&format!(
            "/api/v1/studies/{id}/analysis?response={response}"
        ));
        assert_eq!(api.status, 200, "{}", api.body);
        let out = Command::new(env!("CARGO_BIN_EXE_remora"))
            .args([
                "fit",
                "--data",
                csv_path.to_str().unwrap(),
                "--response",
                response,
                "--factors",
                "Speed,Radius,Preload",
                "--json",
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cli: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_same_fit(&api.json(), &cli);
    }
    let reduced = srv.get(&format!(
        "/api/v1/studies/{id}/analysis?response=peak_force_n&reduce=0.1"
    ));
    assert_eq!(reduced.status, 200);
    assert!(reduced.json()["reduction"].is_object());

    // optimum: ranked solutions over the factors; the confirmation run is queued and checked
    let t0 = Instant::now();
    let opt = loop {
        let o = srv.get(&format!("/api/v1/studies/{id}/optimum"));
        assert_eq!(o.status, 200, "{}", o.body);
        let o = o.json();
        if o["confirmation"]["status"] == "succeeded" {
            break o;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "{o}");
        std::thread::sleep(Duration::from_millis(100));
    };
    let sols = opt["solutions"].as_array().unwrap();
    assert!(!sols.is_empty());
    let names: BTreeSet<_> = sols[0]["factors"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(
        names,
        ["Preload", "Radius", "Speed"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    );
    assert!(sols[0]["desirability"].as_f64().unwrap() > 0.0);
    assert!(sols[0]["predicted"]["peak_force_n"].as_f64().is_some());
    assert!(opt["confirmation"]["inside_prediction_interval"].is_boolean());
    // the peak force at the optimum is predicted within 1 % by the quadratic
    let obs = opt["confirmation"]["observed"]["peak_force_n"]
        .as_f64()
        .unwrap();
    let pred = sols[0]["predicted"]["peak_force_n"].as_f64().unwrap();
    assert!(rel_close(obs, pred, 0.01), "{obs} vs {pred}");

    // the text report, as `remora study run` prints it, from the same numbers
    let rep = srv.get(&format!("/api/v1/studies/{id}/report"));
    assert_eq!(rep.status, 200, "{}", rep.body);
    assert_eq!(
        rep.header("content-type"),
        Some("text/plain; charset=utf-8")
    );
    assert!(rep.body.contains("== peak_force_n =="), "{}", rep.body);
    assert!(rep.body.contains("Lack of Fit") && rep.body.contains("== Optimum =="));
    assert!(
        rep.body.contains("Confirmation run: succeeded"),
        "{}",
        rep.body
    );
    // the pull-off has no default baseline: the study runs no comparison and says why
    assert!(
        rep.body.contains("== Comparison ==\nnone: "),
        "{}",
        rep.body
    );
    let c = srv.get(&format!("/api/v1/studies/{id}/comparison"));
    assert_eq!(c.status, 200, "{}", c.body);
    assert_eq!(c.json()["status"], "not_configured");
    assert!(c.json()["reason"].as_str().unwrap().contains("baseline"));
    let missing = srv.get("/api/v1/studies/nope/report");
    assert_eq!(missing.status, 404);
    assert_eq!(srv.get("/api/v1/studies/nope/comparison").status, 404);

    // SSE: a finished study streams its final state and ends
    let ev = srv.get(&format!("/api/v1/studies/{id}/events"));
    assert_eq!(ev.status, 200);
    assert!(ev.body.contains("event: done"), "{}", ev.body);

    // metrics and jobs
    let m = srv.get("/metrics").body;
    assert!(m.contains("remora_jobs{state=\"succeeded\"} 16"), "{m}");
    assert!(m.contains("remora_http_request_duration_seconds_bucket"));
    let jobs = srv
        .get(&format!("/api/v1/jobs?study_id={id}&limit=100"))
        .json();
    assert_eq!(jobs["total"], 16);
    for j in jobs["items"].as_array().unwrap() {
        assert_eq!(j["attempts"], 1, "{j}");
        assert_eq!(j["kind"], "simulate");
    }
    let jid = runs[0]["job_id"].as_str().unwrap();
    let res = srv.get(&format!("/api/v1/jobs/{jid}/result")).json();
    assert_eq!(res["kind"], "pulloff");
    assert_eq!(srv.get("/openapi.yaml").status, 200);
}

#[test]
fn a_studys_optimum_is_compared_with_the_flat_tape_over_replicate_seeds() {
    let dir = TempDir::new("cmp");
    let srv = Server::start(
        &dir.path().join("remora.db"),
        &["--workers", "2", "--threads", "1"],
        &[],
    );
    let r = srv.post(
        "/api/v1/studies",
        &small_rib_study(Some(serde_json::json!({"replicates": 3}))).to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    // nothing to compare before the design has run
    let early = srv.get(&format!("/api/v1/studies/{id}/comparison"));
    assert_eq!(early.status, 409, "{}", early.body);
    assert_eq!(
        srv.wait_study(&id, Duration::from_secs(120))["status"],
        "succeeded"
    );
    let t0 = Instant::now();
    let c = loop {
        let c = srv.get(&format!("/api/v1/studies/{id}/comparison"));
        assert_eq!(c.status, 200, "{}", c.body);
        let c = c.json();
        if c["status"] == "succeeded" {
            break c;
        }
        assert!(
            ["queued", "running"].contains(&c["status"].as_str().unwrap()),
            "{c}"
        );
        assert!(t0.elapsed() < Duration::from_secs(60), "{c}");
        std::thread::sleep(Duration::from_millis(200));
    };
    assert_eq!(c["baseline"]["name"], "flat tape (no ribs)");
    assert_eq!(c["baseline"]["set"]["ribs.transverse_frequency"], 0.0);
    let runs = c["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 6, "{c}");
    // every replicate has its own seed, none of them a design run's
    let design = srv.get(&format!("/api/v1/studies/{id}")).json();
    let mut seeds: Vec<u64> = runs.iter().map(|r| r["seed"].as_u64().unwrap()).collect();
    seeds.extend(
        design["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["seed"].as_u64().unwrap()),
    );
    let n = seeds.len();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), n, "{c}");
    // the optimum arm runs at the confirmed optimum, the baseline on the flat tape
    let opt = srv.get(&format!("/api/v1/studies/{id}/optimum")).json();
    assert_eq!(c["optimum_factors"], opt["confirmation"]["factors"]);
    for r in runs {
        let res = srv
            .get(&format!(
                "/api/v1/jobs/{}/result",
                r["job_id"].as_str().unwrap()
            ))
            .json();
        let ran = &res["manifest"]["spec"];
        let ribs = &ran["ribs"];
        let flat = ribs["transverse_frequency"] == 0.0 && ribs["longitudinal_frequency"] == 0.0;
        assert_eq!(flat, r["arm"] == "baseline", "{ran}");
        assert_eq!(ran["seed"], r["seed"]);
        if r["arm"] == "optimum" {
            let f = &c["optimum_factors"];
            assert!(rel_close(
                ribs["strip_depth_mm"].as_f64().unwrap(),
                f["Strip depth"].as_f64().unwrap(),
                1e-12
            ));
        }
    }
    // the statistics are those of the replicates' results, as `remora compare` has them
    let arm = |a: &str| -> Vec<f64> {
        runs.iter()
            .filter(|r| r["arm"] == a)
            .map(|r| r["results"]["thickness_cv"].as_f64().unwrap())
            .collect()
    };
    let (a, b) = (arm("baseline"), arm("optimum"));
    let cv = &c["responses"]["thickness_cv"];
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(rel_close(
        cv["baseline"]["mean"].as_f64().unwrap(),
        mean(&a),
        1e-12
    ));
    assert!(rel_close(
        cv["optimum"]["mean"].as_f64().unwrap(),
        mean(&b),
        1e-12
    ));
    let imp = cv["improvement_percent"].as_f64().unwrap();
    assert!(
        rel_close(imp, 100.0 * (1.0 - mean(&b) / mean(&a)), 1e-9),
        "{cv}"
    );
    let ci = cv["improvement_ci"].as_array().unwrap();
    assert!(
        ci[0].as_f64().unwrap() < imp && imp < ci[1].as_f64().unwrap(),
        "{cv}"
    );
    assert!(cv["comparison"]["welch_t"]["p_value"].as_f64().is_some());
    // the text report ends with it
    let rep = srv.get(&format!("/api/v1/studies/{id}/report")).body;
    assert!(
        rep.contains("the optimum against flat tape (no ribs): 3 replicates each, succeeded"),
        "{rep}"
    );
    // the comparison's jobs belong to the study: 13 design runs, 1 confirmation, 6 replicates
    assert_eq!(
        srv.get(&format!("/api/v1/jobs?study_id={id}&limit=100"))
            .json()["total"],
        20
    );
}

#[test]
fn bad_input_is_a_problem_naming_the_field_and_the_server_stays_up() {
    let dir = TempDir::new("bad");
    let db = dir.path().join("remora.db");
    let srv = Server::start(&db, &["--body-limit", "65536"], &[]);
    let good = pulloff_study(1e-3, 3e-3);
    let with = |f: &dyn Fn(&mut Value)| {
        let mut v = good.clone();
        f(&mut v);
        v.to_string()
    };
    let big = format!("{{\"name\":\"{}\"}}", "x".repeat(100_000));
    let cases: Vec<(&str, String, u16, &str)> = vec![
        ("malformed JSON", "{\"name\": \"x\", ".into(), 400, ""),
        ("empty body", "".into(), 400, "body"),
        (
            "NaN",
            with(&|v| v["factors"][0]["low"] = Value::Null).replace("null", "NaN"),
            400,
            "factors[0].low",
        ),
        (
            "unknown field",
            with(&|v| v["colour"] = "red".into()),
            422,
            "colour",
        ),
        (
            "unknown factor field",
            with(&|v| v["factors"][1]["step"] = 1.into()),
            422,
            "factors[1].step",
        ),
        (
            "missing field",
            with(&|v| {
                v.as_object_mut().unwrap().remove("design");
            }),
            422,
            "design",
        ),
        (
            "wrong type",
            with(&|v| v["factors"][0]["low"] = "slow".into()),
            422,
            "factors[0].low",
        ),
        (
            "a response the scenario does not give",
            with(&|v| {
                v["responses"]
                    .as_array_mut()
                    .unwrap()
                    .push("no_such_scalar".into())
            }),
            422,
            "responses[2]",
        ),
        (
            "low above high",
            with(&|v| v["factors"][2]["low"] = 40.into()),
            422,
            "factors[2].high",
        ),
        (
            "level outside the scenario's range",
            with(&|v| v["factors"][0]["high"] = 5.0.into()),
            422,
            "factors[0].high",
        ),
        (
            "parameter not in the scenario",
            with(&|v| v["factors"][1]["parameter"] = "ribs.strip_depth_mm".into()),
            422,
            "factors[1].parameter",
        ),
        (
            "too few runs for the model",
            with(&|v| {
                v["design"]["model"] = "cubic".into();
                v["design"]["center_points"] = 0.into();
            }),
            422,
            "design.model",
        ),
        (
            "unknown design",
            with(&|v| v["design"]["type"] = "latin".into()),
            422,
            "design.type",
        ),
        (
            "goal on a non-response",
            with(&|v| v["goals"][0]["response"] = "mass".into()),
            422,
            "goals[0].response",
        ),
        (
            "bad scenario value",
            with(&|v| v["scenario"]["series_points"] = 1.into()),
            422,
            "scenario.series_points",
        ),
        (
            "unknown scenario kind",
            with(&|v| v["scenario"]["kind"] = "teleport".into()),
            422,
            "scenario",
        ),
        (
            "a comparison without a baseline on a scenario that has no default one",
            with(&|v| v["comparison"] = serde_json::json!({"replicates": 5})),
            422,
            "comparison.baseline",
        ),
        (
            "a comparison of one replicate",
            with(
                &|v| v["comparison"] = serde_json::json!({"replicates": 1, "baseline": {"set": {"preload_overlap_um": 5}}}),
            ),
            422,
            "comparison.replicates",
        ),
        (
            "a baseline that is not a valid scenario",
            with(&|v| {
                v["comparison"] = serde_json::json!({"baseline": {"set": {"series_points": 1}}})
            }),
            422,
            "comparison.baseline.set.series_points",
        ),
        ("body too large", big, 413, "body"),
    ];
    for (what, body, status, field) in &cases {
        let r = srv.post("/api/v1/studies", body, &[]);
        assert_eq!(r.status, *status, "{what}: {}", r.body);
        assert_eq!(
            r.header("content-type"),
            Some("application/problem+json"),
            "{what}: {:?}",
            r.headers
        );
        let p = r.json();
        assert_eq!(p["status"], *status, "{what}");
        if !field.is_empty() {
            assert_eq!(p["field"], *field, "{what}: {p}");
        }
    }
    // an STL substrate by path: the service reads no files, and says what to send
    let r = srv.post(
        "/api/v1/simulations",
        r#"{"kind":"drip_droop","surface":{"type":"stl","path":"/etc/scan.stl"}}"#,
        &[],
    );
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (422, Some("scenario.surface.path")),
        "{}",
        r.body
    );
    assert!(r.json()["detail"].as_str().unwrap().contains("data_base64"));
    let r = srv.post(
        "/api/v1/simulations",
        r#"{"kind":"rib_drop","surface":{"type":"stl","data_base64":"c29saWQgeAplbmRzb2xpZCB4Cg=="}}"#,
        &[],
    );
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (422, Some("scenario.surface.data_base64")),
        "an STL without triangles: {}",
        r.body
    );
    // other bad requests
    let r = srv.post(
        "/api/v1/simulations",
        "{\"kind\":\"pulloff\",\"speed_m_s\":-1}",
        &[],
    );
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (422, Some("scenario.speed_m_s")),
        "{}",
        r.body
    );
    let r = srv.get("/api/v1/studies/nope");
    assert_eq!((r.status, r.json()["field"].as_str()), (404, Some("id")));
    let r = srv.get("/api/v1/jobs?limit=0");
    assert_eq!((r.status, r.json()["field"].as_str()), (400, Some("limit")));
    let r = srv.get("/api/v1/nowhere");
    assert_eq!(r.status, 404);
    assert_eq!(r.header("content-type"), Some("application/problem+json"));
    let r = request_text_plain(&srv);
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (415, Some("Content-Type"))
    );
    // a study that is not finished has no analysis yet (409), and bad queries are named
    let slow = pulloff_study(1e-6, 2e-6);
    let id = srv.post("/api/v1/studies", &slow.to_string(), &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let r = srv.get(&format!("/api/v1/studies/{id}/analysis"));
    assert_eq!(r.status, 409, "{}", r.body);
    assert_eq!(
        srv.delete(&format!("/api/v1/studies/{id}")).json()["status"],
        "cancelled"
    );

    // the server is still healthy and nothing was stored for the bad requests
    assert_eq!(srv.get("/healthz").status, 200);
    assert_eq!(srv.get("/api/v1/studies").json()["total"], 1);
    with_store(&srv.db, |s, rt| {
        assert_eq!(rt.block_on(s.integrity_check()).unwrap(), "ok");
    });
}

fn request_text_plain(srv: &Server) -> common::Resp {
    common::request(
        &srv.addr,
        "POST",
        "/api/v1/studies",
        &[("Content-Type", "text/plain")],
        Some(b"{}"),
    )
}

#[test]
fn kill_9_mid_study_then_restart_completes_with_each_result_once() {
    let dir = TempDir::new("crash");
    let db = dir.path().join("remora.db");
    let args = ["--workers", "1", "--threads", "1", "--lease-s", "1"];
    // runs of ~0.1-0.3 s each
    let study = pulloff_study(2e-5, 6e-5).to_string();
    let mut srv = Server::start(&db, &args, &[]);
    let id = srv.post("/api/v1/studies", &study, &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let t0 = Instant::now();
    loop {
        let v = srv.get(&format!("/api/v1/studies/{id}")).json();
        let ok = v["counts"]["succeeded"].as_u64().unwrap();
        if ok >= 2 && v["counts"]["running"] == 1 {
            break;
        }
        assert!(ok < 14, "the study ran too fast to be interrupted: {v}");
        assert!(t0.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(20));
    }
    srv.kill9();
    let srv = Server::start(&db, &args, &[]);
    let done = srv.wait_study(&id, Duration::from_secs(90));
    assert_eq!(done["status"], "succeeded", "{done}");
    let runs = done["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 15);
    // the interrupted run ran again, and the crash cost it no attempt
    assert!(runs.iter().all(|r| r["attempts"] == 1), "{done}");
    let run_jobs: BTreeSet<String> = runs
        .iter()
        .map(|r| r["job_id"].as_str().unwrap().to_string())
        .collect();
    with_store(&srv.db, |s, rt| {
        let n: i64 = rt
            .block_on(
                sqlx::query_scalar(
                    "SELECT COUNT(*) FROM results WHERE job_id IN (SELECT job_id FROM runs WHERE study_id = ?)",
                )
                .bind(&id)
                .fetch_one(&s.read),
            )
            .unwrap();
        assert_eq!(n, 15);
        let interrupted: i64 = rt
            .block_on(
                sqlx::query_scalar("SELECT SUM(interruptions) FROM jobs WHERE study_id = ?")
                    .bind(&id)
                    .fetch_one(&s.read),
            )
            .unwrap();
        assert_eq!(interrupted, 1, "the interrupted run was not run again");
        assert_eq!(rt.block_on(s.integrity_check()).unwrap(), "ok");
    });
    assert_eq!(run_jobs.len(), 15);
}

#[test]
fn ten_kill_9s_during_a_study_cost_no_run_its_attempts_and_lose_nothing() {
    let dir = TempDir::new("crashloop");
    let db = dir.path().join("remora.db");
    // the default --max-attempts 3; runs of 1.5 to 2.5 s
    let args = ["--workers", "1", "--threads", "1", "--lease-s", "0.5"];
    let study = pulloff_study(2e-6, 4e-6).to_string();
    let mut srv = Server::start(&db, &args, &[]);
    let id = srv.post("/api/v1/studies", &study, &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    // a fixed, irregular schedule of kills (deterministic, no RNG crate)
    let waits_ms = [700u64, 1100, 900, 1300, 800, 1200, 1000, 750, 1250, 950];
    let mut kills = 0;
    for w in waits_ms {
        std::thread::sleep(Duration::from_millis(w));
        let v = srv.get(&format!("/api/v1/studies/{id}")).json();
        if v["status"] == "succeeded" {
            break;
        }
        srv.kill9();
        kills += 1;
        srv = Server::start(&db, &args, &[]);
    }
    let done = srv.wait_study(&id, Duration::from_secs(120));
    assert_eq!(done["status"], "succeeded", "after {kills} kills: {done}");
    assert!(
        kills >= 5,
        "the study finished before it was hit: {kills} kills"
    );
    let runs = done["runs"].as_array().unwrap();
    assert!(runs.iter().all(|r| r["attempts"] == 1), "{done}");
    with_store(&srv.db, |s, rt| {
        let n: i64 = rt
            .block_on(
                sqlx::query_scalar(
                    "SELECT COUNT(*) FROM results WHERE job_id IN (SELECT job_id FROM runs WHERE study_id = ?)",
                )
                .bind(&id)
                .fetch_one(&s.read),
            )
            .unwrap();
        assert_eq!(n, 15);
        assert_eq!(rt.block_on(s.integrity_check()).unwrap(), "ok");
    });
    // the confirmation run was queued even if a kill fell between the last
    // run and it (the start-up recovery)
    let o = srv.get(&format!("/api/v1/studies/{id}/optimum")).json();
    assert!(o["confirmation"]["job_id"].is_string(), "{o}");
}

#[test]
fn a_run_past_the_job_time_limit_fails_with_that_reason_and_frees_the_worker() {
    let dir = TempDir::new("timeout");
    let srv = Server::start(
        &dir.path().join("remora.db"),
        &["--threads", "1", "--job-timeout-s", "1"],
        &[],
    );
    // ~1e4 s of DEM: only the limit ends it
    let r = srv.post(
        "/api/v1/simulations",
        "{\"kind\":\"pulloff\",\"speed_m_s\":1e-9}",
        &[],
    );
    let job = r.json()["id"].as_str().unwrap().to_string();
    let t0 = Instant::now();
    let j = loop {
        let j = srv.get(&format!("/api/v1/jobs/{job}")).json();
        if j["status"] == "failed" {
            break j;
        }
        assert!(t0.elapsed() < Duration::from_secs(10), "{j}");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(j["error"].as_str().unwrap().contains("timed out"), "{j}");
    assert_eq!(j["attempts"], 1, "a timeout is not retried: {j}");
    assert!(t0.elapsed() < Duration::from_secs(4));
}

#[test]
fn studies_list_by_status_and_name_and_give_their_definition_back() {
    let dir = TempDir::new("filter");
    let srv = Server::start(&dir.path().join("remora.db"), &["--threads", "1"], &[]);
    let mut a = pulloff_study(1e-3, 3e-3);
    a["name"] = "Alpha pull-off".into();
    a["goals"] = serde_json::json!([]);
    let mut b = a.clone();
    b["name"] = "beta & more".into();
    let ida = srv.post("/api/v1/studies", &a.to_string(), &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    srv.wait_study(&ida, Duration::from_secs(60));
    let idb = srv.post("/api/v1/studies", &b.to_string(), &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    srv.delete(&format!("/api/v1/studies/{idb}"));
    let ids = |path: &str| -> Vec<String> {
        let r = srv.get(path);
        assert_eq!(r.status, 200, "{path}: {}", r.body);
        r.json()["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["id"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(ids("/api/v1/studies?status=succeeded"), vec![ida.clone()]);
    assert_eq!(ids("/api/v1/studies?status=cancelled"), vec![idb.clone()]);
    assert_eq!(ids("/api/v1/studies?name=ALPHA"), vec![ida.clone()]);
    assert_eq!(ids("/api/v1/studies?name=%26%20more"), vec![idb.clone()]);
    assert_eq!(ids("/api/v1/studies?status=failed"), Vec::<String>::new());
    let r = srv.get("/api/v1/studies?status=done");
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (400, Some("status"))
    );
    let p = srv.get("/api/v1/studies?name=a&limit=1").json();
    assert_eq!(p["total"], 2, "{p}");
    assert_eq!(p["next"], "/api/v1/studies?limit=1&offset=1&name=a");
    // the definition back, ready to post again
    let r = srv.get(&format!("/api/v1/studies/{ida}/spec"));
    assert_eq!(r.status, 200, "{}", r.body);
    let spec = r.json();
    assert_eq!(spec["name"], "Alpha pull-off");
    assert_eq!(spec["design"]["center_points"], 3);
    assert_eq!(
        srv.post("/api/v1/studies", &spec.to_string(), &[]).status,
        201
    );
    assert_eq!(srv.get("/api/v1/studies/nope/spec").status, 404);
    // purged: gone with its runs, jobs and results
    let r = srv.delete(&format!("/api/v1/studies/{ida}?purge=true"));
    assert_eq!(r.status, 204, "{}", r.body);
    assert_eq!(srv.get(&format!("/api/v1/studies/{ida}")).status, 404);
    assert_eq!(
        srv.delete(&format!("/api/v1/studies/{ida}?purge=true"))
            .status,
        404
    );
    let jobs = srv.get(&format!("/api/v1/jobs?study_id={ida}")).json();
    assert_eq!(jobs["total"], 0, "{jobs}");
    with_store(&srv.db, |s, rt| {
        assert_eq!(rt.block_on(s.integrity_check()).unwrap(), "ok");
    });
}

#[test]
fn failed_runs_can_be_retried_through_the_api() {
    let dir = TempDir::new("retry");
    let srv = Server::start(&dir.path().join("remora.db"), &["--threads", "1"], &[]);
    let id = finished_study_without_goals(&srv);
    assert_eq!(
        srv.post(&format!("/api/v1/studies/{id}/retry"), "", &[])
            .status,
        409
    );
    // two runs failed out of their attempts (as after a panic), behind the server's back
    let failed: Vec<String> = with_store(&srv.db, |s, rt| {
        rt.block_on(async {
            let ids: Vec<String> = sqlx::query_scalar(
                "SELECT job_id FROM runs WHERE study_id = ? ORDER BY std_order LIMIT 2",
            )
            .bind(&id)
            .fetch_all(&s.read)
            .await
            .unwrap();
            for j in &ids {
                sqlx::query("DELETE FROM results WHERE job_id = ?")
                    .bind(j)
                    .execute(&s.write)
                    .await
                    .unwrap();
                sqlx::query(
                    "UPDATE jobs SET state = 'failed', attempts = 3, error = 'panicked' WHERE id = ?",
                )
                .bind(j)
                .execute(&s.write)
                .await
                .unwrap();
            }
            ids
        })
    });
    let v = srv.get(&format!("/api/v1/studies/{id}")).json();
    assert_eq!(v["status"], "failed", "{v}");
    assert_eq!(
        srv.get(&format!("/api/v1/studies/{id}/analysis")).status,
        409
    );
    // what did succeed can be analysed, marked partial, with the runs left out
    let r = srv.get(&format!(
        "/api/v1/studies/{id}/analysis?response=peak_force_n&partial=true"
    ));
    assert_eq!(r.status, 200, "{}", r.body);
    let a = r.json();
    assert_eq!(a["partial"], true);
    assert_eq!(a["runs_used"], 13);
    assert_eq!(a["runs_left_out"], serde_json::json!([1, 2]));
    assert!(a["anova"].is_array(), "{a}");
    let r = srv.get(&format!("/api/v1/studies/{id}/analysis?partial=maybe"));
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (400, Some("partial"))
    );
    // one job by itself, then the rest of the study
    let r = srv.post(&format!("/api/v1/jobs/{}/retry", failed[0]), "", &[]);
    assert_eq!(r.status, 200, "{}", r.body);
    assert_eq!(r.json()["attempts"], 0);
    let r = srv.post(&format!("/api/v1/studies/{id}/retry"), "", &[]);
    assert_eq!(r.status, 200, "{}", r.body);
    let done = srv.wait_study(&id, Duration::from_secs(60));
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(
        srv.get(&format!("/api/v1/studies/{id}/analysis")).status,
        200
    );
    let r = srv.post(&format!("/api/v1/jobs/{}/retry", failed[0]), "", &[]);
    assert_eq!(r.status, 409, "{}", r.body);
    assert_eq!(srv.post("/api/v1/jobs/nope/retry", "", &[]).status, 404);
}

/// Cancels `spec` once it has run `after` and checks the worker is free for
/// the next job within a second.
fn cancel_frees_the_worker_within_a_second(spec: &str, after: Duration) {
    let dir = TempDir::new("cancel");
    let srv = Server::start(
        &dir.path().join("remora.db"),
        &["--workers", "1", "--threads", "1"],
        &[],
    );
    let r = srv.post("/api/v1/simulations", spec, &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let job = r.json()["id"].as_str().unwrap().to_string();
    let t0 = Instant::now();
    while srv.get(&format!("/api/v1/jobs/{job}")).json()["status"] != "running" {
        assert!(t0.elapsed() < Duration::from_secs(10));
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(after);
    let t_cancel = Instant::now();
    let r = srv.delete(&format!("/api/v1/jobs/{job}"));
    assert_eq!(r.json()["status"], "cancelled", "{}", r.body);
    // the worker is free again: a quick job behind it runs at once
    let quick = srv.post(
        "/api/v1/simulations",
        "{\"kind\":\"pulloff\",\"speed_m_s\":3e-3}",
        &[],
    );
    let quick = quick.json()["id"].as_str().unwrap().to_string();
    loop {
        if srv.get(&format!("/api/v1/jobs/{quick}")).json()["status"] == "succeeded" {
            break;
        }
        assert!(
            t_cancel.elapsed() < Duration::from_secs(1),
            "{spec}: worker still busy after 1 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(srv.get(&format!("/api/v1/jobs/{job}/result")).status, 409);
    assert!(srv.get("/metrics").body.contains("remora_workers_busy 0"));
}

#[test]
fn cancellation_stops_a_running_job_within_a_second() {
    // ~1e4 s of DEM at this speed: only cancellation ends it
    cancel_frees_the_worker_within_a_second(
        "{\"kind\":\"pulloff\",\"speed_m_s\":1e-9}",
        Duration::from_millis(300),
    );
}

#[test]
fn cancellation_stops_the_turn_and_hold_of_the_paste_scenarios_within_a_second() {
    // a short settle, then the turn and a long full hold: the phases that run
    // in chunks shorter than the cancel poll (they ran on after a cancel)
    for kind in ["drip_droop", "rib_drop"] {
        cancel_frees_the_worker_within_a_second(
            &format!(
                "{{\"kind\":\"{kind}\",\"settle_s\":0.02,\"hold_s\":600,\"steady\":{{\"full_hold\":true}}}}"
            ),
            Duration::from_secs(4),
        );
    }
}

#[test]
fn token_guards_mutations_and_non_loopback_needs_one() {
    let dir = TempDir::new("auth");
    let srv = Server::start(
        &dir.path().join("remora.db"),
        &["--cors-origin", "http://dash.local"],
        &[("REMORA_API_TOKEN", "s3cret")],
    );
    let r = common::request(
        &srv.addr,
        "GET",
        "/healthz",
        &[("Origin", "http://dash.local")],
        None,
    );
    assert_eq!(
        r.header("access-control-allow-origin"),
        Some("http://dash.local")
    );
    let r = common::request(
        &srv.addr,
        "GET",
        "/healthz",
        &[("Origin", "http://evil.local")],
        None,
    );
    assert_eq!(r.header("access-control-allow-origin"), None);
    let sim = "{\"kind\":\"pulloff\",\"speed_m_s\":3e-3}";
    let r = srv.post("/api/v1/simulations", sim, &[]);
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (401, Some("Authorization"))
    );
    let r = srv.post(
        "/api/v1/simulations",
        sim,
        &[("Authorization", "Bearer wrong")],
    );
    assert_eq!(r.status, 401);
    let r = srv.post(
        "/api/v1/simulations",
        sim,
        &[("Authorization", "Bearer s3cret")],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    // the scheme name is case-insensitive (RFC 7235)
    for scheme in ["bearer", "BEARER"] {
        let r = srv.post(
            "/api/v1/simulations",
            sim,
            &[("Authorization", &format!("{scheme} s3cret"))],
        );
        assert_eq!(r.status, 201, "{scheme}: {}", r.body);
    }
    assert_eq!(srv.get("/api/v1/jobs").status, 200);
    // a blank token would authorise nothing: refused at start
    let out = Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(["serve", "--bind", "0.0.0.0:0", "--db"])
        .arg(format!(
            "sqlite://{}",
            dir.path().join("blank.db").display()
        ))
        .env("REMORA_API_TOKEN", "   ")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("REMORA_API_TOKEN") && e.contains("blank"), "{e}");
    let out = Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(["serve", "--bind", "0.0.0.0:0", "--db"])
        .arg(format!(
            "sqlite://{}",
            dir.path().join("other.db").display()
        ))
        .env_remove("REMORA_API_TOKEN")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("REMORA_API_TOKEN"));
}

#[test]
fn many_studies_posted_in_parallel_run_every_job_once() {
    let dir = TempDir::new("many");
    let srv = Server::start(
        &dir.path().join("remora.db"),
        &["--workers", "2", "--threads", "1"],
        &[],
    );
    // 3^2 factorial, 9 runs each, no goals (no confirmation runs)
    let study = serde_json::json!({
        "name": "small",
        "factors": [
            {"name": "Speed", "low": 0.002, "high": 0.004, "parameter": "speed_m_s"},
            {"name": "Radius", "low": 0.3, "high": 0.5, "parameter": "particle_radius_mm"}
        ],
        "design": {"type": "factorial", "center_points": 0},
        "scenario": {"kind": "pulloff", "series_points": 50},
        "responses": ["peak_force_n"]
    })
    .to_string();
    let n_studies = 100;
    let ids: Vec<String> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..10)
            .map(|_| {
                s.spawn(|| {
                    (0..n_studies / 10)
                        .map(|_| {
                            let r = srv.post("/api/v1/studies", &study, &[]);
                            assert_eq!(r.status, 201, "{}", r.body);
                            r.json()["id"].as_str().unwrap().to_string()
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(ids.len(), n_studies);
    for id in &ids {
        assert_eq!(
            srv.wait_study(id, Duration::from_secs(90))["status"],
            "succeeded"
        );
    }
    with_store(&srv.db, |s, rt| {
        let (jobs, once, results): (i64, i64, i64) = rt
            .block_on(
                sqlx::query_as(
                    "SELECT COUNT(*), SUM(attempts = 1 AND state = 'succeeded'), \
                       (SELECT COUNT(*) FROM results) FROM jobs",
                )
                .fetch_one(&s.read),
            )
            .unwrap();
        assert_eq!(jobs, 9 * n_studies as i64);
        assert_eq!(once, jobs);
        assert_eq!(results, jobs);
    });
}

#[test]
fn backpressure_refuses_over_the_queue_and_particle_limits() {
    let dir = TempDir::new("limits");
    let srv = Server::start(
        &dir.path().join("remora.db"),
        &["--max-queued", "10", "--max-particles", "1"],
        &[],
    );
    // 15 design points do not fit a queue of 10
    let mut study = pulloff_study(1e-3, 3e-3);
    study["scenario"]["geometry"] = "sphere_wall".into();
    let r = srv.post("/api/v1/studies", &study.to_string(), &[]);
    assert_eq!(r.status, 429, "{}", r.body);
    assert_eq!(r.header("content-type"), Some("application/problem+json"));
    // two particles exceed a limit of one
    let r = srv.post(
        "/api/v1/simulations",
        "{\"kind\":\"pulloff\",\"geometry\":\"sphere_pair\"}",
        &[],
    );
    assert_eq!(
        (r.status, r.json()["field"].as_str()),
        (422, Some("scenario")),
        "{}",
        r.body
    );
    let r = srv.post(
        "/api/v1/simulations",
        "{\"kind\":\"pulloff\",\"geometry\":\"sphere_wall\",\"speed_m_s\":3e-3}",
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    assert_eq!(srv.get("/api/v1/studies").json()["total"], 0);
}

#[test]
fn endless_and_absurd_specs_are_refused_with_the_field_and_the_estimate() {
    let dir = TempDir::new("work-limits");
    let srv = Server::start(&dir.path().join("remora.db"), &[], &[]);
    let post = |body: &str| srv.post("/api/v1/simulations", body, &[]);
    // outside the documented plausible range: the range is in the message
    for (body, field, range) in [
        (
            r#"{"kind":"bulk_density","beaker_ml":1e9}"#,
            "scenario.beaker_ml",
            "1–5000 mL",
        ),
        (
            r#"{"kind":"pulloff","particle_radius_mm":1e9}"#,
            "scenario.particle_radius_mm",
            "0.01–20 mm",
        ),
        (
            r#"{"kind":"pulloff","time_step_fraction":1e-12}"#,
            "scenario.time_step_fraction",
            "plausible range",
        ),
    ] {
        let r = post(body);
        assert_eq!(r.status, 422, "{body}: {}", r.body);
        assert_eq!(r.json()["field"], field, "{}", r.body);
        assert!(
            r.json()["detail"].as_str().unwrap().contains(range),
            "{}",
            r.body
        );
    }
    assert_eq!(srv.get("/api/v1/jobs").json()["total"], 0);
    drop(srv);

    // research may allow extreme inputs; the planned work still has a limit
    let srv = Server::start(
        &dir.path().join("remora.db"),
        &["--allow-extreme", "--max-particle-steps", "1e9"],
        &[],
    );
    let post = |body: &str| srv.post("/api/v1/simulations", body, &[]);
    let r = post(r#"{"kind":"bulk_density","beaker_ml":1e4}"#);
    assert_eq!(r.status, 201, "{}", r.body);
    for (body, field) in [
        (
            r#"{"kind":"pulloff","time_step_fraction":1e-12}"#,
            "scenario.time_step_fraction",
        ),
        (
            r#"{"kind":"pulloff","speed_m_s":1e-300}"#,
            "scenario.speed_m_s",
        ),
        (r#"{"kind":"rib_drop","hold_s":1e7}"#, "scenario.hold_s"),
    ] {
        let r = post(body);
        assert_eq!(r.status, 422, "{body}: {}", r.body);
        assert_eq!(r.json()["field"], field, "{}", r.body);
        let detail = r.json()["detail"].as_str().unwrap().to_string();
        assert!(
            detail.contains("particle-steps") && detail.contains("--max-particle-steps"),
            "{detail}"
        );
    }
    // a study whose factor level makes a point too long names the level
    let mut study = pulloff_study(1e-3, 3e-3);
    study["factors"][0]["low"] = 1e-12.into();
    let r = srv.post("/api/v1/studies", &study.to_string(), &[]);
    assert_eq!(r.status, 422, "{}", r.body);
    assert_eq!(r.json()["field"], "factors[0].low", "{}", r.body);
    assert_eq!(srv.get("/api/v1/studies").json()["total"], 0);
}

#[test]
fn sigterm_hands_the_running_job_back_uncounted() {
    let dir = TempDir::new("term");
    let mut srv = Server::start(&dir.path().join("remora.db"), &["--workers", "1"], &[]);
    let r = srv.post(
        "/api/v1/simulations",
        "{\"kind\":\"pulloff\",\"speed_m_s\":1e-9}",
        &[],
    );
    let job = r.json()["id"].as_str().unwrap().to_string();
    let t0 = Instant::now();
    while srv.get(&format!("/api/v1/jobs/{job}")).json()["status"] != "running" {
        assert!(t0.elapsed() < Duration::from_secs(10));
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-TERM", &srv.child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let t0 = Instant::now();
    loop {
        if let Some(status) = srv.child.try_wait().unwrap() {
            assert!(status.success(), "{status:?}");
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "serve did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    with_store(&srv.db, |s, rt| {
        let j = rt.block_on(s.get_job(&job)).unwrap().unwrap();
        assert_eq!((j.state.as_str(), j.attempts), ("queued", 0), "{j:?}");
    });
}

#[test]
fn events_stream_progress_live_and_end_when_the_study_is_cancelled() {
    use std::io::{Read, Write};
    let dir = TempDir::new("sse");
    let srv = Server::start(&dir.path().join("remora.db"), &["--workers", "1"], &[]);
    let slow = pulloff_study(1e-8, 2e-8).to_string();
    let id = srv.post("/api/v1/studies", &slow, &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let mut s = std::net::TcpStream::connect(&srv.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(
        s,
        "GET /api/v1/studies/{id}/events HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut seen = String::new();
    let mut buf = [0u8; 4096];
    let mut cancelled = false;
    let t0 = Instant::now();
    while !seen.contains("event: done") {
        let n = s.read(&mut buf).expect("the stream stalled");
        assert!(n > 0, "the stream closed before `done`: {seen}");
        seen.push_str(&String::from_utf8_lossy(&buf[..n]));
        if !cancelled && seen.contains("event: progress") && seen.contains("\"running\"") {
            let r = srv.delete(&format!("/api/v1/studies/{id}"));
            assert_eq!(r.json()["status"], "cancelled", "{}", r.body);
            cancelled = true;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "{seen}");
    }
    assert!(cancelled, "{seen}");
    assert!(seen.contains("text/event-stream"), "{seen}");
    let last = seen.rsplit("event: done").next().unwrap();
    assert!(last.contains("\"status\":\"cancelled\""), "{last}");
    let v = srv.get(&format!("/api/v1/studies/{id}")).json();
    assert_eq!(v["counts"]["cancelled"], 15, "{v}");
}

#[test]
fn events_carry_ids_and_a_reconnect_with_last_event_id_skips_what_it_saw() {
    use std::io::{Read, Write};
    let dir = TempDir::new("sse-id");
    let srv = Server::start(&dir.path().join("remora.db"), &["--workers", "1"], &[]);
    // a study stuck behind a job that only a cancel ends: its state stays put
    let blocker = srv.post(
        "/api/v1/simulations",
        "{\"kind\":\"pulloff\",\"speed_m_s\":1e-9}",
        &[],
    );
    let blocker = blocker.json()["id"].as_str().unwrap().to_string();
    let id = srv
        .post(
            "/api/v1/studies",
            &pulloff_study(1e-3, 3e-3).to_string(),
            &[],
        )
        .json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let read_for = |last: Option<&str>, wait: Duration| -> String {
        let mut s = std::net::TcpStream::connect(&srv.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let extra = last.map_or(String::new(), |l| format!("Last-Event-ID: {l}\r\n"));
        write!(
            s,
            "GET /api/v1/studies/{id}/events HTTP/1.1\r\nHost: x\r\n{extra}Connection: close\r\n\r\n"
        )
        .unwrap();
        let mut seen = String::new();
        let mut buf = [0u8; 4096];
        let t0 = Instant::now();
        while t0.elapsed() < wait {
            if let Ok(n) = s.read(&mut buf) {
                seen.push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        }
        seen
    };
    let first = read_for(None, Duration::from_millis(1500));
    assert!(first.contains("event: progress"), "{first}");
    let tag = first
        .lines()
        .find_map(|l| l.strip_prefix("id: "))
        .unwrap_or_else(|| panic!("no event id in {first}"))
        .trim()
        .to_string();
    let again = read_for(Some(&tag), Duration::from_millis(1500));
    assert!(!again.contains("event: progress"), "{again}");
    // once the state changes, the stream speaks again
    srv.delete(&format!("/api/v1/studies/{id}"));
    let done = read_for(Some(&tag), Duration::from_millis(1500));
    assert!(done.contains("event: done"), "{done}");
    srv.delete(&format!("/api/v1/jobs/{blocker}"));
}

#[test]
fn study_run_offline_prints_the_analysis_and_the_optimum() {
    let out = Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(["study", "run", "examples/pulloff-study.json", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    for r in ["peak_force_n", "break_separation_m"] {
        assert!(v["analysis"][r]["anova"].is_array(), "{r}");
    }
    assert!(!v["optimum"]["solutions"].as_array().unwrap().is_empty());
    assert_eq!(v["optimum"]["confirmation"]["status"], "succeeded");
    let text = Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(["study", "run", "examples/pulloff-study.json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&text.stdout);
    assert!(s.contains("ANOVA") && s.contains("Solution 1"), "{s}");
}

/// Posts the example pull-off study without goals (no confirmation run) and
/// waits until every run succeeded; returns its id.
fn finished_study_without_goals(srv: &Server) -> String {
    let mut study = pulloff_study(1e-3, 3e-3);
    study["goals"] = serde_json::json!([]);
    let id = srv.post("/api/v1/studies", &study.to_string(), &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    assert_eq!(
        srv.wait_study(&id, Duration::from_secs(60))["status"],
        "succeeded"
    );
    id
}

#[test]
fn cancelling_a_finished_study_keeps_its_results_usable() {
    let dir = TempDir::new("cancel-done");
    let srv = Server::start(&dir.path().join("remora.db"), &["--threads", "1"], &[]);
    let id = finished_study_without_goals(&srv);
    let r = srv.delete(&format!("/api/v1/studies/{id}"));
    assert_eq!(r.status, 200, "{}", r.body);
    assert_eq!(r.json()["status"], "succeeded", "{}", r.body);
    let r = srv.get(&format!(
        "/api/v1/studies/{id}/analysis?response=peak_force_n"
    ));
    assert_eq!(r.status, 200, "{}", r.body);
    assert!(r.json()["anova"].is_array());
}

#[test]
fn constant_responses_get_an_analysis_that_says_so_and_an_optimum_without_them() {
    let dir = TempDir::new("const");
    let srv = Server::start(&dir.path().join("remora.db"), &["--threads", "1"], &[]);
    let mut study = pulloff_study(1e-3, 3e-3);
    study["responses"] = serde_json::json!(["peak_force_n", "surface_energy_j_m2"]);
    study["goals"] = serde_json::json!([
        {"response": "surface_energy_j_m2", "goal": "maximize", "importance": 5},
        {"response": "peak_force_n", "goal": "maximize"}
    ]);
    let id = srv.post("/api/v1/studies", &study.to_string(), &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let done = srv.wait_study(&id, Duration::from_secs(120));
    assert_eq!(done["status"], "succeeded", "{done}");
    let r = srv.get(&format!(
        "/api/v1/studies/{id}/analysis?response=surface_energy_j_m2"
    ));
    assert_eq!(r.status, 200, "{}", r.body);
    let a = r.json();
    assert_eq!(a["constant"], true, "{a}");
    assert_eq!(a["value"], 4.57);
    assert!(a["reason"].as_str().unwrap().contains("no ANOVA"), "{a}");
    let r = srv.get(&format!(
        "/api/v1/studies/{id}/analysis?response=peak_force_n"
    ));
    assert_eq!(r.status, 200, "{}", r.body);
    assert_eq!(r.json()["constant"], false);
    let r = srv.get(&format!("/api/v1/studies/{id}/optimum"));
    assert_eq!(r.status, 200, "{}", r.body);
    let o = r.json();
    assert!(!o["solutions"].as_array().unwrap().is_empty(), "{o}");
    assert_eq!(o["skipped_goals"][0]["response"], "surface_energy_j_m2");
    let warnings = o["warnings"].as_array().unwrap();
    assert!(
        warnings.iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("the goal on `surface_energy_j_m2` is left out")),
        "{o}"
    );
    assert!(o["reason"].is_null());

    // every goal on a constant response: 200, no solutions, the reason
    study["goals"] = serde_json::json!([
        {"response": "surface_energy_j_m2", "goal": "maximize"}
    ]);
    let id = srv.post("/api/v1/studies", &study.to_string(), &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    assert_eq!(
        srv.wait_study(&id, Duration::from_secs(120))["status"],
        "succeeded"
    );
    let r = srv.get(&format!("/api/v1/studies/{id}/optimum"));
    assert_eq!(r.status, 200, "{}", r.body);
    let o = r.json();
    assert_eq!(o["solutions"], serde_json::json!([]));
    assert!(
        o["reason"].as_str().unwrap().contains("no goal is left"),
        "{o}"
    );
    assert_eq!(o["confirmation"]["status"], "not_queued");
    // a model the runs cannot support, asked for explicitly, is still a bad query
    let r = srv.get(&format!(
        "/api/v1/studies/{id}/analysis?response=peak_force_n&model=cubic"
    ));
    assert_eq!(r.status, 422, "{}", r.body);

    // every response constant: each analysis and the optimum answer 200
    study["responses"] = serde_json::json!(["surface_energy_j_m2", "effective_modulus_pa"]);
    study["goals"] = serde_json::json!([
        {"response": "surface_energy_j_m2", "goal": "maximize"},
        {"response": "effective_modulus_pa", "goal": "minimize"}
    ]);
    let id = srv.post("/api/v1/studies", &study.to_string(), &[]).json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    assert_eq!(
        srv.wait_study(&id, Duration::from_secs(120))["status"],
        "succeeded"
    );
    for resp in ["surface_energy_j_m2", "effective_modulus_pa"] {
        let r = srv.get(&format!("/api/v1/studies/{id}/analysis?response={resp}"));
        assert_eq!(r.status, 200, "{}", r.body);
        assert_eq!(r.json()["constant"], true, "{}", r.body);
    }
    let r = srv.get(&format!("/api/v1/studies/{id}/optimum"));
    assert_eq!(r.status, 200, "{}", r.body);
    let o = r.json();
    assert_eq!(o["solutions"], serde_json::json!([]));
    assert!(
        o["reason"].as_str().unwrap().contains("no goal is left"),
        "{o}"
    );
    assert_eq!(o["skipped_goals"].as_array().unwrap().len(), 2);
}
