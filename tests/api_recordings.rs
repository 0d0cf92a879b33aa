//! `/api/v1/recordings`: importing lab recordings (`remora.recording/1`)
//! through the real server; a refused import stores nothing.

mod common;

use common::{Server, TempDir};
use serde_json::{json, Value};

fn droop(id: &str) -> Value {
    json!({
        "format": "remora.recording/1",
        "id": id,
        "scenario": {"kind": "drip_droop", "substrate": "galvanized_steel", "paste_mass_g": 2.0,
                     "plate_mm": [30, 30], "tilt_deg": 90, "tilt_duration_s": 1.0, "hold_s": 300},
        "conditions": {"temperature_c": 23.0, "relative_humidity": 0.45, "open_time_min": 10,
                       "batch": "B1", "operator": "jd"},
        "channels": {"residual_mass_g": {"t_s": [0.0, 0.5, 1.0], "values": [2.0, 1.998, 1.991], "sigma": 0.002}},
        "scalars": {"residual_mass_g": 1.62}
    })
}

fn total(srv: &Server) -> i64 {
    srv.get("/api/v1/recordings").json()["total"]
        .as_i64()
        .unwrap()
}

#[test]
fn recordings_are_stored_read_back_listed_and_deleted() {
    let dir = TempDir::new("rec-api");
    let srv = Server::start(&dir.path().join("r.db"), &["--workers", "1"], &[]);
    let r = srv.post(
        "/api/v1/recordings",
        &droop("droop-steel-r1").to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    assert_eq!(
        r.header("location"),
        Some("/api/v1/recordings/droop-steel-r1")
    );
    let s = &r.json()["recordings"][0];
    assert_eq!(s["kind"], "drip_droop");
    assert_eq!(s["channels"]["residual_mass_g"]["points"], 3);
    assert_eq!(s["unknown_conditions"], json!(["operator"]));
    // read back: the same recording, in its format
    let back = srv.get("/api/v1/recordings/droop-steel-r1");
    assert_eq!(back.status, 200);
    assert_eq!(back.json(), droop("droop-steel-r1"));
    // an array goes in at once
    let batch = json!([droop("a-1"), {
        "format": "remora.recording/1", "id": "bulk-1",
        "scenario": {"kind": "bulk_density", "particle_radius_mm": 0.8},
        "scalars": {"bulk_density_kg_m3": 612.0}
    }]);
    let r = srv.post("/api/v1/recordings", &batch.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    assert_eq!(total(&srv), 3);
    let bulk = srv.get("/api/v1/recordings?kind=bulk_density").json();
    assert_eq!(bulk["total"], 1);
    assert_eq!(bulk["items"][0]["id"], "bulk-1");
    assert_eq!(srv.get("/api/v1/recordings?kind=peel").status, 400);
    // delete
    assert_eq!(srv.delete("/api/v1/recordings/a-1").status, 204);
    assert_eq!(srv.get("/api/v1/recordings/a-1").status, 404);
    assert_eq!(srv.delete("/api/v1/recordings/a-1").status, 404);
    assert_eq!(total(&srv), 2);
}

#[test]
fn a_refused_import_names_the_field_and_stores_nothing() {
    let dir = TempDir::new("rec-bad");
    let srv = Server::start(&dir.path().join("r.db"), &["--workers", "1"], &[]);
    // the second of two recordings has a bad point: neither is stored
    let mut bad = droop("b-2");
    bad["channels"]["residual_mass_g"]["t_s"] = json!([0.0, 1.0, 1.0]);
    let text = serde_json::to_string_pretty(&json!([droop("b-1"), bad])).unwrap();
    let r = srv.post("/api/v1/recordings", &text, &[]);
    assert_eq!(r.status, 422, "{}", r.body);
    assert!(r
        .header("content-type")
        .unwrap()
        .starts_with("application/problem+json"));
    let p = r.json();
    assert_eq!(p["field"], "[1].channels.residual_mass_g.t_s[2]");
    let detail = p["detail"].as_str().unwrap();
    assert!(
        detail.contains("time must increase") && detail.starts_with("body:"),
        "{detail}"
    );
    assert_eq!(total(&srv), 0);
    // an unknown scenario key, a bad format tag: named
    let mut k = droop("c-1");
    k["scenario"]["tilt_degrees"] = json!(90);
    let p = srv.post("/api/v1/recordings", &k.to_string(), &[]).json();
    assert_eq!(p["field"], "scenario.tilt_degrees", "{p}");
    let mut f = droop("c-1");
    f["format"] = json!("remora.recording/9");
    assert_eq!(
        srv.post("/api/v1/recordings", &f.to_string(), &[]).json()["field"],
        "format"
    );
    // malformed JSON is a 400
    assert_eq!(
        srv.post("/api/v1/recordings", "{\"format\": ", &[]).status,
        400
    );
    assert_eq!(total(&srv), 0);
    // an id stored already: 409, and the batch with it stores nothing
    assert_eq!(
        srv.post("/api/v1/recordings", &droop("d-1").to_string(), &[])
            .status,
        201
    );
    let r = srv.post(
        "/api/v1/recordings",
        &json!([droop("d-2"), droop("d-1")]).to_string(),
        &[],
    );
    assert_eq!(r.status, 409, "{}", r.body);
    assert!(r.json()["detail"].as_str().unwrap().contains("d-1"));
    assert_eq!(srv.get("/api/v1/recordings/d-2").status, 404);
    assert_eq!(total(&srv), 1);
    // an id twice in one body: 422 naming the second
    let r = srv.post(
        "/api/v1/recordings",
        &json!([droop("e-1"), droop("e-1")]).to_string(),
        &[],
    );
    assert_eq!(
        (r.status, r.json()["field"].clone()),
        (422, json!("[1].id"))
    );
    // the server is still up
    assert_eq!(srv.get("/healthz").status, 200);
}

#[test]
fn a_csv_series_comes_in_an_envelope_with_its_scenario() {
    let dir = TempDir::new("rec-csv");
    let srv = Server::start(&dir.path().join("r.db"), &["--workers", "1"], &[]);
    let csv = "displacement_mm,force_n\n0,0\n0.5,0.05\n1.0,0.08\n2.0,0.01\n";
    let body = json!({"csv": csv, "id": "plates-1", "scenario": {"kind": "pulloff", "geometry": "plates"}});
    let r = srv.post("/api/v1/recordings", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let back = srv.get("/api/v1/recordings/plates-1").json();
    assert_eq!(back["channels"]["force_n"]["displacement_mm"][3], 2.0);
    assert_eq!(back["channels"]["force_n"]["values"][2], 0.08);
    // a bad number: field `csv`, the CSV's line in the detail, nothing stored
    let bad = json!({"csv": "t_s,residual_mass_g\n0,2\n1,heavy\n", "id": "d-1", "scenario": {"kind": "drip_droop"}});
    let r = srv.post("/api/v1/recordings", &bad.to_string(), &[]);
    assert_eq!(r.status, 422, "{}", r.body);
    let p = r.json();
    assert_eq!(p["field"], "csv");
    assert!(p["detail"].as_str().unwrap().contains("csv:3"), "{p}");
    assert_eq!(srv.get("/api/v1/recordings").json()["total"], 1);
}
