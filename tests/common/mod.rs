//! Helpers for the end-to-end API tests: the real binary on an ephemeral port
//! with a fresh database, and a minimal HTTP/1.1 client (no extra crates).

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub struct Server {
    pub child: Child,
    pub addr: String,
    pub db: String,
}

impl Server {
    /// Starts `remora serve` on 127.0.0.1:0 with the database at `db_file`.
    /// With `REMORA_TEST_SERVER_DB=postgres` (and `REMORA_PG_URL`) the server
    /// gets a fresh PostgreSQL database instead: `.ci/run` runs the API tests
    /// that never open the file themselves once more that way.
    pub fn start(db_file: &Path, extra: &[&str], env: &[(&str, &str)]) -> Server {
        if std::env::var("REMORA_TEST_SERVER_DB").as_deref() == Ok("postgres") {
            // a restart on the same file gets the same database
            static DBS: std::sync::Mutex<Vec<(PathBuf, String)>> =
                std::sync::Mutex::new(Vec::new());
            let mut dbs = DBS.lock().unwrap();
            let url = match dbs.iter().find(|(p, _)| p == db_file) {
                Some((_, u)) => u.clone(),
                None => {
                    let u = pg_database("api")
                        .expect("REMORA_TEST_SERVER_DB=postgres needs REMORA_PG_URL");
                    dbs.push((db_file.to_path_buf(), u.clone()));
                    u
                }
            };
            drop(dbs);
            return Server::start_url(&url, extra, env);
        }
        Server::start_url(&format!("sqlite://{}", db_file.display()), extra, env)
    }

    /// Starts `remora serve` on 127.0.0.1:0 with the database at `db` (a
    /// sqlite:// or postgres:// URL).
    pub fn start_url(db: &str, extra: &[&str], env: &[(&str, &str)]) -> Server {
        let db = db.to_string();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_remora"));
        cmd.args(["serve", "--bind", "127.0.0.1:0", "--db", &db])
            .args(extra)
            .env_remove("REMORA_API_TOKEN")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("spawn remora serve");
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        out.read_line(&mut line).expect("read the listening line");
        let addr = line
            .split("http://")
            .nth(1)
            .and_then(|s| s.split_whitespace().next())
            .unwrap_or_else(|| panic!("no address in {line:?}"))
            .to_string();
        // keep draining stdout so the server never blocks on a full pipe
        std::thread::spawn(move || {
            let mut sink = String::new();
            let _ = out.read_to_string(&mut sink);
        });
        Server { child, addr, db }
    }

    pub fn kill9(&mut self) {
        let _ = self.child.kill(); // SIGKILL on Unix
        let _ = self.child.wait();
    }

    pub fn get(&self, path: &str) -> Resp {
        request(&self.addr, "GET", path, &[], None)
    }
    pub fn post(&self, path: &str, body: &str, headers: &[(&str, &str)]) -> Resp {
        let mut h = vec![("Content-Type", "application/json")];
        h.extend_from_slice(headers);
        request(&self.addr, "POST", path, &h, Some(body.as_bytes()))
    }
    pub fn delete(&self, path: &str) -> Resp {
        request(&self.addr, "DELETE", path, &[], None)
    }

    /// Polls the study until it reaches a final status.
    pub fn wait_study(&self, id: &str, timeout: Duration) -> serde_json::Value {
        self.wait_final(&format!("/api/v1/studies/{id}"), timeout)
    }

    /// Polls `path` (a study, a job, a diagnosis) until its `status` is final.
    pub fn wait_final(&self, path: &str, timeout: Duration) -> serde_json::Value {
        let t0 = Instant::now();
        loop {
            let r = self.get(path);
            assert_eq!(r.status, 200, "{}", r.body);
            let v = r.json();
            if matches!(
                v["status"].as_str(),
                Some("succeeded" | "failed" | "cancelled")
            ) {
                return v;
            }
            assert!(
                t0.elapsed() < timeout,
                "{path} still {} after {timeout:?}",
                v["status"]
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[derive(Debug)]
pub struct Resp {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: String,
}

impl Resp {
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.body).unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.body))
    }
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

pub fn request(
    addr: &str,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Option<&[u8]>,
) -> Resp {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let mut req = format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    if let Some(b) = body {
        req.push_str(&format!("Content-Length: {}\r\n", b.len()));
    }
    req.push_str("\r\n");
    s.write_all(req.as_bytes()).unwrap();
    if let Some(b) = body {
        // the server may answer (413) and close before reading everything
        let _ = s.write_all(b);
    }
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    parse(&raw)
}

fn parse(raw: &[u8]) -> Resp {
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no header end in {:?}", String::from_utf8_lossy(raw)));
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let mut lines = head.lines();
    let status: u16 = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|s| s.parse().ok())
        .expect("status line");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    let chunked = headers
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("transfer-encoding") && v.contains("chunked"));
    if chunked {
        body = dechunk(&body);
    }
    Resp {
        status,
        headers,
        body: String::from_utf8_lossy(&body).into_owned(),
    }
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(end) = b.windows(2).position(|w| w == b"\r\n") {
        let size =
            usize::from_str_radix(String::from_utf8_lossy(&b[..end]).trim(), 16).unwrap_or(0);
        if size == 0 {
            break;
        }
        let start = end + 2;
        out.extend_from_slice(&b[start..(start + size).min(b.len())]);
        b = &b[(start + size + 2).min(b.len())..];
    }
    out
}

/// Runs the `remora` binary with `args`; its stdout, after asserting it
/// exited 0 (stderr in the message otherwise).
pub fn remora_ok(args: &[&str]) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(args)
        .output()
        .expect("run remora");
    assert!(
        out.status.success(),
        "remora {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// A fresh temporary folder (removed by the caller's guard).
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!(
            "remora-{tag}-{}-{}",
            std::process::id(),
            Instant::now().elapsed().as_nanos() + rand_suffix()
        ));
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
}

fn rand_suffix() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos()
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The pulloff example study with other factor ranges (slower or faster runs).
pub fn pulloff_study(speed_low: f64, speed_high: f64) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("../../examples/pulloff-study.json")).unwrap();
    v["factors"][0]["low"] = speed_low.into();
    v["factors"][0]["high"] = speed_high.into();
    v
}

/// The paper's study shrunk to a 20 × 20 mm window of 25 particles (each run
/// well under a second), one centre point, with `comparison` when given: a
/// rib_drop template, so the flat tape is its default baseline.
pub fn small_rib_study(comparison: Option<serde_json::Value>) -> serde_json::Value {
    let mut s: serde_json::Value =
        serde_json::from_str(include_str!("../../examples/remora-bbd.json")).unwrap();
    s["design"]["center_points"] = 1.into();
    for (k, v) in [
        ("window_mm", serde_json::json!([20, 20])),
        ("paste_mass_g", 0.6.into()),
        ("hold_s", 0.3.into()),
        ("settle_s", 0.1.into()),
    ] {
        s["scenario"][k] = v;
    }
    if let Some(c) = comparison {
        s["comparison"] = c;
    }
    s
}

/// Opens the server's database (read-side checks) on a throwaway runtime.
/// A test's own connection to a database file, beside the store that the
/// server uses: for reading rows and for breaking the database behind the
/// server's back (the store's pools are its own). `read` and `write` are the
/// same pool.
pub struct Db {
    pub read: sqlx::SqlitePool,
    pub write: sqlx::SqlitePool,
    store: remora::store::Store,
}

/// The store's own API (`integrity_check`, `get_job`, ...).
impl std::ops::Deref for Db {
    type Target = remora::store::Store;
    fn deref(&self) -> &remora::store::Store {
        &self.store
    }
}

pub fn with_store<T>(db: &str, f: impl FnOnce(&Db, &tokio::runtime::Runtime) -> T) -> T {
    use std::str::FromStr;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let store = rt.block_on(remora::store::Store::open(db)).unwrap();
    let opts = sqlx::sqlite::SqliteConnectOptions::from_str(db)
        .unwrap()
        .busy_timeout(std::time::Duration::from_secs(10));
    let pool = rt
        .block_on(
            sqlx::sqlite::SqlitePoolOptions::new()
                .max_connections(1)
                .connect_with(opts),
        )
        .unwrap();
    let db = Db {
        read: pool.clone(),
        write: pool,
        store,
    };
    f(&db, &rt)
}

/// SplitMix64 and Box–Muller, so the test's recordings need nothing of the tool.
pub struct Rand(pub u64);
impl Rand {
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn gauss(&mut self) -> f64 {
        let (a, b) = (self.unit().max(1e-300), self.unit());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// A drip-test recording on steel, 30 s of baseline, 300 s of hold at 1 Hz,
/// AR(1) + white noise, 1 mg rounding; `loss(t)` g taken off after the turn.
pub fn drip_recording(id: &str, seed: u64, loss: &dyn Fn(f64) -> f64) -> serde_json::Value {
    drip_recording_every(id, seed, loss, 1)
}

/// [`drip_recording`] read `per_s` times a second (the same load cell: its
/// slow noise keeps its SD and its 9.5 s correlation time, each reading its
/// own white noise).
pub fn drip_recording_every(
    id: &str,
    seed: u64,
    loss: &dyn Fn(f64) -> f64,
    per_s: i32,
) -> serde_json::Value {
    let mut r = Rand(seed);
    let t: Vec<f64> = (-30 * per_s..=300 * per_s)
        .map(|k| f64::from(k) / f64::from(per_s))
        .collect();
    let rho = 0.9_f64.powf(1.0 / f64::from(per_s));
    let innov = 0.003 * ((1.0 - rho * rho) / (1.0 - 0.9 * 0.9)).sqrt();
    let mut ar = 0.007 * r.gauss();
    let tare = 0.01 * (2.0 * r.unit() - 1.0);
    let y: Vec<f64> = t
        .iter()
        .map(|&s| {
            ar = rho * ar + innov * r.gauss();
            let v = 2.0 - loss(s) + tare + ar + 0.005 * r.gauss();
            (v * 1000.0).round() / 1000.0
        })
        .collect();
    serde_json::json!({
        "format": "remora.recording/1",
        "id": id,
        "scenario": {"kind": "drip_droop", "substrate": "galvanized_steel", "paste_mass_g": 2.0,
                     "plate_mm": [30, 30], "tilt_deg": 90, "tilt_duration_s": 1.0, "hold_s": 300},
        "conditions": {"relative_humidity": 0.45, "open_time_min": 10},
        "channels": {"residual_mass_g": {"t_s": t, "values": y}}
    })
}

/// The drip test of [`drip_recording`] as a scenario spec.
pub fn drip_scenario() -> serde_json::Value {
    serde_json::json!({"kind": "drip_droop", "substrate": "galvanized_steel", "paste_mass_g": 2.0,
                       "plate_mm": [30, 30], "tilt_deg": 90, "tilt_duration_s": 1.0, "hold_s": 300})
}

/// `remora simulate SPEC --json --threads 1` started on `spec` (written to
/// DIR/NAME.json), its stdout piped.
pub fn spawn_simulate(dir: &Path, spec: serde_json::Value, name: &str) -> Child {
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, spec.to_string()).unwrap();
    Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(["simulate", p.to_str().unwrap(), "--json", "--threads", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("run remora simulate")
}

/// Three drip-test recordings (`creep-0..2`) of a paste that really creeps:
/// DEM runs of the creep's families with relaxation time `truth` s (creep
/// speedup 96, seeds 7-9, side by side), their mass curves recorded through
/// [`drip_recording`]'s load cell (seeds 300-302).
pub fn creep_recordings(dir: &Path, truth: f64) -> Vec<serde_json::Value> {
    let creep = serde_json::json!({
        "neck": {"type": "viscous_creep", "relaxation_time_s": truth},
        "tangential": {"type": "maxwell_creep", "relaxation_time_s": truth}});
    let runs: Vec<Child> = (7..10u64)
        .map(|seed| {
            let mut s = drip_scenario();
            s["contact_model"] = creep.clone();
            s["creep_speedup"] = serde_json::json!(96);
            s["seed"] = serde_json::json!(seed);
            spawn_simulate(dir, s, &format!("truth-{seed}"))
        })
        .collect();
    runs.into_iter()
        .enumerate()
        .map(|(k, child)| {
            let out = child.wait_with_output().unwrap();
            assert!(out.status.success(), "the creeping paste's run {k} failed");
            let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let s = &r["series"]["residual_mass_g"];
            let t0 = r["scalars"]["turn_start_s"].as_f64().unwrap();
            let t: Vec<f64> = s["t_s"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() - t0)
                .collect();
            let m: Vec<f64> = s["values"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let m0 = m[0];
            let loss = move |x: f64| m0 - m[t.partition_point(|&a| a <= x).saturating_sub(1)];
            drip_recording(&format!("creep-{k}"), 300 + k as u64, &loss)
        })
        .collect()
}

/// A diagnosis's `dem_refit` of [`creep_recordings`] made with relaxation
/// time `truth`: printed, then checked: it improves the fit (held out too),
/// `truth` lies inside its 90 % interval, no wider than a factor 4, and the
/// rescaling check passes. Its relaxation time.
pub fn check_creep_refit(d: &serde_json::Value, truth: f64) -> f64 {
    let r = &d["dem_refit"];
    assert!(r.is_object(), "no dem_refit in {d:#}");
    eprintln!(
        "named {}; refit tau {} (90 %: {}), rmse {} vs base {} (held out {} vs {}), check {}, {} DEM runs ({} refit), {:.0} s",
        d["missing_physics"][0]["name"],
        r["parameters"]["relaxation_time_s"],
        r["interval90"]["relaxation_time_s"],
        r["fit"]["rmse"],
        r["fit_base"]["rmse"],
        r["fit"]["heldout_rmse"],
        r["fit_base"]["heldout_rmse"],
        r["rescaling_check"]["rms_diff_sigma"],
        d["dem_runs"],
        r["dem_runs"],
        d["wall_s"].as_f64().unwrap()
    );
    assert!(r["improves"].as_bool().unwrap(), "{r:#}");
    let tau = r["parameters"]["relaxation_time_s"].as_f64().unwrap();
    let lo = r["interval90"]["relaxation_time_s"][0].as_f64().unwrap();
    let hi = r["interval90"]["relaxation_time_s"][1].as_f64().unwrap();
    assert!(
        lo <= truth && truth <= hi && hi / lo <= 4.0,
        "{tau} in [{lo}, {hi}]"
    );
    assert!(
        r["rescaling_check"]["rms_diff_sigma"].as_f64().unwrap() < 2.0,
        "{r:#}"
    );
    assert!(r["fit"]["heldout_rmse"].as_f64() < r["fit_base"]["heldout_rmse"].as_f64());
    tau
}

/// Three drips of 40-70 mg in recording `k`, at different times.
pub fn drips(k: u64) -> serde_json::Value {
    drips_every(k, 1)
}

/// [`drips`] read `per_s` times a second.
pub fn drips_every(k: u64, per_s: i32) -> serde_json::Value {
    let times = [
        40.0 + 30.0 * k as f64,
        120.0 + 10.0 * k as f64,
        230.0 - 20.0 * k as f64,
    ];
    let sizes = [0.04, 0.07, 0.05];
    let loss = move |s: f64| {
        times
            .iter()
            .zip(sizes)
            .filter(|(t, _)| s >= **t)
            .map(|(_, m)| m)
            .sum::<f64>()
    };
    drip_recording_every(&format!("drips-{k}"), 10 + k, &loss, per_s)
}

/// A fresh, empty PostgreSQL database on the server that `REMORA_PG_URL`
/// names (`scripts/pg_test_server.sh start` makes one; `.ci/run` does), as
/// a URL; `None` when the variable is unset, unless `REMORA_REQUIRE_PG` is
/// set (CI), when that is a failure rather than a skip.
pub fn pg_database(tag: &str) -> Option<String> {
    let Ok(base) = std::env::var("REMORA_PG_URL") else {
        assert!(
            std::env::var_os("REMORA_REQUIRE_PG").is_none(),
            "REMORA_REQUIRE_PG is set but REMORA_PG_URL is not"
        );
        eprintln!("REMORA_PG_URL unset: the PostgreSQL half of this test is skipped (scripts/pg_test_server.sh start)");
        return None;
    };
    let name = format!(
        "t_{tag}_{}_{}",
        std::process::id(),
        rand_suffix() % 1_000_000_000
    );
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        use sqlx::Executor;
        let pool = sqlx::postgres::PgPoolOptions::new()
            .max_connections(1)
            .connect(&base)
            .await
            .unwrap_or_else(|e| panic!("REMORA_PG_URL={base}: {e}"));
        pool.execute(format!("CREATE DATABASE {name}").as_str())
            .await
            .unwrap();
        pool.close().await;
    });
    let (head, _) = base
        .rsplit_once('/')
        .expect("REMORA_PG_URL: postgres://USER@HOST:PORT/DB");
    Some(format!("{head}/{name}"))
}

/// The parameter [`pair_recording`] hides: the paste–paste JKR energy.
pub const PAIR_GAMMA: &str = "pair.polymer/polymer.jkr_surface_energy_j_m2";

/// A sphere-pair pull-off recorded at γ = 2.5: the engine's pull branch on
/// 80 points plus 0.2 mN of white noise (a fixed pseudo-random sequence).
pub fn pair_recording(id: &str) -> serde_json::Value {
    let mut s = serde_json::json!({"kind": "pulloff", "geometry": "sphere_pair"});
    remora::calib::params::set_number(&mut s, PAIR_GAMMA, 2.5).unwrap();
    let res = remora::dem::scenarios::ScenarioSpec::from_value(s)
        .unwrap()
        .run(1, &mut remora::dem::world::RunControl::default())
        .unwrap();
    let x: Vec<f64> = res.series["separation_m"]
        .values
        .iter()
        .map(|m| m * 1e3)
        .collect();
    let f = &res.series["force_n"].values;
    let k0 = (0..x.len()).min_by(|a, b| x[*a].total_cmp(&x[*b])).unwrap();
    let (xa, xb) = (x[k0], x[x.len() - 1]);
    let mut state = 4242u64;
    let mut noise = || {
        (0..12)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            })
            .sum::<f64>()
            - 6.0
    };
    let (mut xs, mut vs) = (Vec::new(), Vec::new());
    for i in 0..80 {
        let v = xa + (xb - xa) * (i as f64 + 0.5) / 80.0;
        let j = (k0..x.len() - 1).find(|&j| x[j + 1] >= v).unwrap();
        let t = ((v - x[j]) / (x[j + 1] - x[j])).clamp(0.0, 1.0);
        xs.push(v);
        vs.push(f[j] + t * (f[j + 1] - f[j]) + 2e-4 * noise());
    }
    serde_json::json!({
        "format": "remora.recording/1", "id": id,
        "scenario": {"kind": "pulloff", "geometry": "sphere_pair"},
        "channels": {"force_n": {"displacement_mm": xs, "values": vs}}
    })
}
