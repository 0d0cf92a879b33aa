//! Beyond one machine: a `--workers 0` server and two `remora worker`
//! processes share one study through PostgreSQL; one worker is `kill -9`'d
//! while it runs a job. Every run completes exactly once, the study still
//! gets its confirmation run, and its analysis and optimum equal a
//! single-machine run of the same study. A calibration goes on with the
//! server that took it gone. Needs `REMORA_PG_URL` (`.ci/run`
//! starts a server; `scripts/pg_test_server.sh start` does by hand).

mod common;

use common::Server;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Worker(Child);

impl Worker {
    fn start(db: &str) -> Worker {
        let mut child = Command::new(env!("CARGO_BIN_EXE_remora"))
            .args([
                "worker",
                "--db",
                db,
                "--jobs",
                "1",
                "--threads",
                "1",
                "--lease-s",
                "1",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn remora worker");
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        out.read_line(&mut line).expect("the worker's first line");
        assert!(
            line.starts_with("remora worker: running jobs from"),
            "{line:?}"
        );
        assert!(!line.contains("secret"), "{line}");
        std::thread::spawn(move || {
            let mut sink = String::new();
            let _ = std::io::Read::read_to_string(&mut out, &mut sink);
        });
        Worker(child)
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The study's outcome that must not depend on where its runs ran.
fn outcome(srv: &Server, id: &str) -> (Vec<Value>, Value, Value) {
    let t0 = Instant::now();
    let opt = loop {
        let o = srv.get(&format!("/api/v1/studies/{id}/optimum"));
        assert_eq!(o.status, 200, "{}", o.body);
        let o = o.json();
        if o["confirmation"]["status"] == "succeeded" {
            break o;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no confirmation run: {o}"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let runs = srv.get(&format!("/api/v1/studies/{id}")).json()["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| serde_json::json!([r["std_order"], r["factors"], r["results"], r["seed"]]))
        .collect();
    let anova = srv
        .get(&format!(
            "/api/v1/studies/{id}/analysis?response=peak_force_n"
        ))
        .json();
    (
        runs,
        anova,
        serde_json::json!([opt["solutions"], opt["confirmation"]["observed"]]),
    )
}

#[test]
fn a_study_runs_on_two_workers_elsewhere_and_survives_a_killed_one() {
    let Some(pg) = common::pg_database("workers") else {
        return;
    };
    let study = include_str!("../examples/pulloff-study.json");
    // the same study on one machine (SQLite, one worker, one thread)
    let dir = common::TempDir::new("pg-workers");
    let single = {
        let srv = Server::start(
            &dir.path().join("single.db"),
            &["--workers", "1", "--threads", "1"],
            &[],
        );
        let r = srv.post("/api/v1/studies", study, &[]);
        assert_eq!(r.status, 201, "{}", r.body);
        let id = r.json()["id"].as_str().unwrap().to_string();
        assert_eq!(
            srv.wait_study(&id, Duration::from_secs(120))["status"],
            "succeeded"
        );
        outcome(&srv, &id)
    };

    // the server only queues; two workers on "other hosts" run everything
    let srv = Server::start_url(&pg, &["--workers", "0", "--lease-s", "1"], &[]);
    let mut a = Worker::start(&pg);
    let _b = Worker::start(&pg);
    let r = srv.post("/api/v1/studies", study, &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();

    // kill -9 worker A while it holds a job
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let pool = rt
        .block_on(
            sqlx::postgres::PgPoolOptions::new()
                .max_connections(1)
                .connect(&pg),
        )
        .unwrap();
    let prefix = format!("{}-%", a.0.id());
    let t0 = Instant::now();
    let signal = |sig: i32| {
        // SAFETY: signalling a child process of this test by its pid.
        unsafe { libc::kill(a.0.id() as i32, sig) };
    };
    let held = || -> Option<String> {
        rt.block_on(
            sqlx::query_scalar(
                "SELECT id FROM jobs WHERE state = 'running' AND lease_worker LIKE $1",
            )
            .bind(&prefix)
            .fetch_optional(&pool),
        )
        .unwrap()
    };
    // The pull-off runs take milliseconds: once A is seen holding a job it
    // is frozen (SIGSTOP), and the job is the victim only if A still holds
    // it 50 ms later (a commit already sent has landed by then), so A is
    // killed holding a job it can never finish.
    let victim: String = loop {
        if let Some(j) = held() {
            signal(libc::SIGSTOP);
            std::thread::sleep(Duration::from_millis(50));
            if held().as_ref() == Some(&j) {
                break j;
            }
            signal(libc::SIGCONT);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "worker A was never seen holding a job"
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    let _ = a.0.kill();
    let _ = a.0.wait();

    let done = srv.wait_study(&id, Duration::from_secs(180));
    assert_eq!(done["status"], "succeeded", "{done}");
    let distributed = outcome(&srv, &id);

    // the killed job ran again elsewhere, its interrupted attempt not counted
    let job = srv.get(&format!("/api/v1/jobs/{victim}")).json();
    assert_eq!(job["status"], "succeeded", "{job}");
    assert!(job["interruptions"].as_i64().unwrap() >= 1, "{job}");
    // every job of the study once, one result each, none still running
    let (jobs, results, running): (i64, i64, i64) = rt.block_on(async {
        let q = |sql: &'static str| {
            let pool = pool.clone();
            let id = id.clone();
            async move { sqlx::query_scalar::<_, i64>(sql).bind(id).fetch_one(&pool).await.unwrap() }
        };
        (
            q("SELECT COUNT(*) FROM jobs WHERE study_id = $1 AND state = 'succeeded'").await,
            q("SELECT COUNT(*) FROM results r JOIN jobs j ON j.id = r.job_id WHERE j.study_id = $1").await,
            q("SELECT COUNT(*) FROM jobs WHERE study_id = $1 AND state <> 'succeeded'").await,
        )
    });
    assert_eq!(jobs, 16, "15 design runs and the confirmation run");
    assert_eq!(results, jobs);
    assert_eq!(running, 0);

    // where the runs ran changes nothing
    assert_eq!(distributed.0, single.0, "the runs' results");
    assert_eq!(distributed.1, single.1, "the analysis");
    assert_eq!(distributed.2, single.2, "the optimum and its confirmation");
}

#[test]
fn a_stopped_worker_hands_its_job_back_uncounted() {
    let Some(pg) = common::pg_database("sigterm") else {
        return;
    };
    // a lease far longer than the test: only the hand-back can free the job
    let srv = Server::start_url(&pg, &["--workers", "0", "--lease-s", "600"], &[]);
    let mut w = Worker::start(&pg);
    let r = srv.post(
        "/api/v1/simulations",
        include_str!("../examples/rib_drop.json"),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    let t0 = Instant::now();
    while srv.get(&format!("/api/v1/jobs/{id}")).json()["status"] != "running" {
        assert!(t0.elapsed() < Duration::from_secs(30), "never claimed");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    let st = Command::new("kill")
        .args(["-TERM", &w.0.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let t1 = Instant::now();
    let exit = loop {
        if let Some(s) = w.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            t1.elapsed() < Duration::from_secs(15),
            "the worker did not exit on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(exit.success(), "{exit:?}");
    let job = srv.get(&format!("/api/v1/jobs/{id}")).json();
    assert_eq!(job["status"], "queued", "{job}");
    assert_eq!(
        job["attempts"], 0,
        "the interrupted attempt is not counted: {job}"
    );
    assert!(job["lease_worker"].is_null(), "{job}");
    // a second worker takes it at once (NOTIFY), long before any lease would expire
    let _w2 = Worker::start(&pg);
    let t2 = Instant::now();
    while srv.get(&format!("/api/v1/jobs/{id}")).json()["status"] != "running" {
        assert!(t2.elapsed() < Duration::from_secs(20), "not taken up again");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(srv.delete(&format!("/api/v1/jobs/{id}")).status, 200);
}

/// A calibration's ask/tell loop runs wherever its runs end, not in the
/// server that took it: a `--workers 0` server on PostgreSQL takes a
/// calibration and is killed at once; one `remora worker`, started after,
/// runs its waves and steps the loop (tells each wave, asks and queues the
/// next) to its report, which a new server then serves, with the estimate
/// the CLI gives from the same recording (γ = 2.5 recorded).
#[test]
fn a_calibration_goes_on_with_its_server_gone() {
    let Some(pg) = common::pg_database("calibration") else {
        return;
    };
    let mut srv = Server::start_url(&pg, &["--workers", "0", "--lease-s", "1"], &[]);
    let r = srv.post(
        "/api/v1/recordings",
        &common::pair_recording("pair-1").to_string(),
        &[],
    );
    assert_eq!(r.status, 201, "{}", r.body);
    let body = serde_json::json!({
        "recordings": ["pair-1"],
        "free": [format!("{}=1:12", common::PAIR_GAMMA)],
        "budget_runs": 10
    });
    let r = srv.post("/api/v1/calibrations", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    srv.kill9();
    drop(srv);
    let _w = Worker::start(&pg);
    // no server now: the worker alone ends it
    let t0 = Instant::now();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let store = rt.block_on(remora::store::Store::open(&pg)).unwrap();
    loop {
        let row = rt.block_on(store.get_calibration(&id)).unwrap().unwrap();
        if row.status != "running" {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(240), "still running");
        std::thread::sleep(Duration::from_millis(200));
    }
    let srv = Server::start_url(&pg, &["--workers", "0"], &[]);
    let v = srv.wait_final(
        &format!("/api/v1/calibrations/{id}"),
        Duration::from_secs(240),
    );
    assert_eq!(v["status"], "succeeded", "{v}");
    let p = &v["report"]["parameters"][0];
    assert!((p["estimate"].as_f64().unwrap() - 2.5).abs() < 0.25, "{p}");
    // its runs, each once, all by the worker (the servers run nothing)
    let runs = v["runs"].as_array().unwrap();
    assert!(!runs.is_empty());
    assert!(runs.iter().all(|r| r["status"] == "succeeded"), "{v}");
    assert_eq!(
        v["progress"]["dem_runs"].as_u64().unwrap() as usize,
        runs.len(),
        "{v}"
    );
}
