//! What the web dashboard needs from `remora serve`: the page and its assets
//! from the binary, the templates, the all-studies event stream fed by the
//! in-process broadcast, and each run's final state. The page itself is
//! tested in Chromium by tests/browser (run by .ci/run).

mod common;

use common::{pulloff_study, Server, TempDir};
use std::io::{Read, Write};
use std::time::{Duration, Instant};

#[test]
fn the_dashboard_and_its_assets_come_from_the_binary() {
    let dir = TempDir::new("dash-assets");
    let srv = Server::start(&dir.path().join("remora.db"), &[], &[]);
    let page = srv.get("/");
    assert_eq!(page.status, 200);
    assert!(page
        .header("content-type")
        .unwrap()
        .starts_with("text/html"));
    assert!(page.body.contains("/assets/app.js") && page.body.contains("/assets/plotly.min.js"));
    assert!(
        !page.body.contains("http://") && !page.body.contains("https://"),
        "no CDN"
    );
    for (name, ctype) in [
        ("app.js", "text/javascript"),
        ("app.css", "text/css"),
        ("plotly.min.js", "text/javascript"),
        ("LICENSE-plotly.js.txt", "text/plain"),
    ] {
        let r = srv.get(&format!("/assets/{name}"));
        assert_eq!(r.status, 200, "{name}");
        assert!(
            r.header("content-type").unwrap().starts_with(ctype),
            "{name}"
        );
        assert!(r.header("etag").is_some(), "{name}");
    }
    assert!(srv.get("/assets/plotly.min.js").body.len() > 1_000_000);
    assert!(srv
        .get("/assets/LICENSE-plotly.js.txt")
        .body
        .contains("MIT License"));
    let missing = srv.get("/assets/nope.js");
    assert_eq!(missing.status, 404);
    assert!(missing
        .header("content-type")
        .unwrap()
        .starts_with("application/problem+json"));
    assert_eq!(missing.json()["field"], "name");
}

#[test]
fn templates_offer_the_example_studies_and_every_scenario_kind() {
    let dir = TempDir::new("dash-templates");
    let srv = Server::start(&dir.path().join("remora.db"), &[], &[]);
    let t = srv.get("/api/v1/templates").json();
    let files: Vec<&str> = t["studies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["file"].as_str().unwrap())
        .collect();
    assert!(
        files.contains(&"pulloff-study.json") && files.contains(&"remora-bbd.json"),
        "{files:?}"
    );
    // a template posts as it is
    let spec = &t["studies"][0]["spec"];
    let r = srv.post("/api/v1/studies", &spec.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let kinds: Vec<&str> = t["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["pulloff", "drip_droop", "rib_drop", "bulk_density"]);
    for s in t["scenarios"].as_array().unwrap() {
        assert_eq!(s["spec"]["kind"], s["kind"]);
    }
}

/// Opens `GET /api/v1/events` (reads time out after 100 ms, so a test can
/// poll) and gives the server a moment to subscribe.
fn open_events(addr: &str) -> std::net::TcpStream {
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    write!(
        s,
        "GET /api/v1/events HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(200));
    s
}

/// Posts the pull-off study with these speed levels; its id.
fn post_study(srv: &Server, speed_low: f64, speed_high: f64) -> String {
    let r = srv.post(
        "/api/v1/studies",
        &pulloff_study(speed_low, speed_high).to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    r.json()["id"].as_str().unwrap().to_string()
}

#[test]
fn the_all_studies_stream_follows_a_study_from_creation_to_its_end() {
    let dir = TempDir::new("dash-events");
    let srv = Server::start(&dir.path().join("remora.db"), &["--workers", "1"], &[]);
    let mut s = open_events(&srv.addr);
    // runs of seconds each: the study is seen queued or running, then cancelled
    let id = post_study(&srv, 1e-6, 3e-6);
    let t0 = Instant::now();
    let mut seen = String::new();
    let mut buf = [0u8; 8192];
    let mut cancelled_at = None;
    while !seen.contains("\"status\":\"cancelled\"") {
        assert!(t0.elapsed() < Duration::from_secs(30), "{seen}");
        if let Ok(n) = s.read(&mut buf) {
            seen.push_str(&String::from_utf8_lossy(&buf[..n]));
        }
        if cancelled_at.is_none() && seen.contains("\"status\":\"running\"") {
            assert_eq!(srv.delete(&format!("/api/v1/studies/{id}")).status, 200);
            cancelled_at = Some(Instant::now());
        }
    }
    // pushed by the broadcast as it happened, not by the fallback read every 5 s
    let lag = cancelled_at.unwrap().elapsed();
    assert!(lag < Duration::from_secs(3), "{lag:?}");
    assert!(seen.contains("text/event-stream"), "{seen}");
    let events: Vec<serde_json::Value> = seen
        .split("event: study")
        .skip(1)
        .filter_map(|e| e.lines().find_map(|l| l.strip_prefix("data: ")))
        .map(|d| serde_json::from_str(d).unwrap())
        .collect();
    assert!(events.iter().all(|e| e["id"] == id.as_str()), "{seen}");
    assert!(
        events.iter().all(|e| e.get("runs").is_none()),
        "lists carry no runs"
    );
    let statuses: Vec<&str> = events
        .iter()
        .map(|e| e["status"].as_str().unwrap())
        .collect();
    assert!(matches!(statuses[0], "queued" | "running"), "{statuses:?}");
    assert_eq!(*statuses.last().unwrap(), "cancelled", "{statuses:?}");
    assert_eq!(events.last().unwrap()["counts"]["cancelled"], 15);
}

#[test]
fn a_run_result_keeps_its_final_particles_and_walls() {
    let dir = TempDir::new("dash-frame");
    let srv = Server::start(&dir.path().join("remora.db"), &[], &[]);
    let job = srv
        .post(
            "/api/v1/simulations",
            r#"{"scenario":{"kind":"pulloff","geometry":"sphere_wall"}}"#,
            &[],
        )
        .json()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let t0 = Instant::now();
    let r = loop {
        let r = srv.get(&format!("/api/v1/jobs/{job}/result"));
        if r.status == 200 {
            break r.json();
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "{}", r.body);
        std::thread::sleep(Duration::from_millis(100));
    };
    let f = &r["final_state"];
    assert_eq!(f["particle_count"], r["performance"]["particles"], "{f}");
    assert_eq!(f["x_mm"].as_array().unwrap().len(), 1);
    assert_eq!(f["walls"].as_array().unwrap().len(), 1);
    assert_eq!(f["walls"][0]["shape"], "plane");
    // millimetres: the sphere's radius is the spec's particle_radius_mm
    let radius = f["radius_mm"][0].as_f64().unwrap();
    let spec_r = r["manifest"]["spec"]["particle_radius_mm"]
        .as_f64()
        .unwrap();
    assert!(
        (radius - spec_r).abs() < 1e-5 * spec_r,
        "{radius} vs {spec_r}"
    );
}

#[test]
fn the_all_studies_stream_tells_when_the_confirmation_run_ends() {
    // the study's summary does not change when its confirmation run ends, but
    // a dashboard showing the optimum must hear of it (runs of a few hundred
    // ms, so the end is well after the start)
    let dir = TempDir::new("dash-confirm");
    let srv = Server::start(&dir.path().join("remora.db"), &["--workers", "1"], &[]);
    let mut s = open_events(&srv.addr);
    let id = post_study(&srv, 1e-5, 3e-5);
    let now_ms = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_millis() as i64
    };
    let t0 = Instant::now();
    let mut arrivals: Vec<i64> = Vec::new();
    let mut buf = [0u8; 8192];
    let mut finished_ms = None;
    loop {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "no event after the confirmation run ended"
        );
        if let Ok(n) = s.read(&mut buf) {
            let chunk = String::from_utf8_lossy(&buf[..n]);
            for _ in chunk.matches("event: study") {
                arrivals.push(now_ms());
            }
        }
        if finished_ms.is_none() {
            let v = srv.get(&format!("/api/v1/studies/{id}")).json();
            if let Some(job) = v["confirmation_job_id"].as_str() {
                let j = srv.get(&format!("/api/v1/jobs/{job}")).json();
                if j["status"] == "succeeded" {
                    finished_ms = j["finished_ms"].as_i64();
                }
            }
        }
        if let Some(f) = finished_ms {
            if arrivals.iter().any(|&a| a >= f) {
                break;
            }
        }
    }
}
