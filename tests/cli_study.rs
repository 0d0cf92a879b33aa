//! `remora study run` and `remora study resume` as a user runs them: a study
//! whose responses include constant ones still ends with an analysis and an
//! optimum; a study killed halfway resumes from its database with every run
//! done once; a closed pipe ends a command quietly.

mod common;

use common::{small_rib_study, with_store, TempDir};
use serde_json::Value;
use std::io::{BufRead, BufReader, Read};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn remora() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_remora"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// A pull-off study over speed, preload and initial gap (runs of milliseconds):
/// `surface_energy_j_m2` (a material constant) and `max_compressive_force_n`
/// (0 in every run of the sphere pair) do not vary; `peak_force_n` varies
/// with the speed.
fn study(goals: Value, speed: (f64, f64)) -> Value {
    serde_json::json!({
        "name": "constant and varying responses",
        "factors": [
            {"name": "Speed", "unit": "m/s", "low": speed.0, "high": speed.1, "parameter": "speed_m_s"},
            {"name": "Preload", "unit": "um", "low": 10, "high": 30, "parameter": "preload_overlap_um"},
            {"name": "Gap", "unit": "um", "low": 1, "high": 3, "parameter": "initial_gap_um"}
        ],
        "design": {"type": "bbd", "center_points": 3, "seed": 7},
        "scenario": {"kind": "pulloff", "series_points": 50},
        "responses": ["surface_energy_j_m2", "peak_force_n", "max_compressive_force_n"],
        "goals": goals
    })
}

fn write(dir: &TempDir, name: &str, v: &Value) -> String {
    let p = dir.path().join(name);
    std::fs::write(&p, v.to_string()).unwrap();
    p.display().to_string()
}

#[test]
fn a_constant_response_is_reported_and_the_optimum_of_the_varying_one_is_returned() {
    let dir = TempDir::new("study-const");
    let f = write(
        &dir,
        "s.json",
        &study(
            serde_json::json!([
                {"response": "surface_energy_j_m2", "goal": "maximize", "importance": 5},
                {"response": "peak_force_n", "goal": "maximize"}
            ]),
            (1e-3, 3e-3),
        ),
    );
    let out = remora()
        .args(["study", "run", &f, "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    // each run's line as it finished (on stderr with --json)
    assert_eq!(
        err.matches(" -> surface_energy_j_m2 = 4.57").count(),
        15,
        "{err}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "succeeded");
    let c = &v["analysis"]["surface_energy_j_m2"];
    assert_eq!(c["constant"], true, "{c}");
    assert_eq!(c["value"], 4.57);
    assert!(c["reason"].as_str().unwrap().contains("no ANOVA"), "{c}");
    assert!(c.get("anova").is_none());
    let p = &v["analysis"]["peak_force_n"];
    assert_eq!(p["constant"], false);
    assert!(p["anova"].is_array());
    assert!(p["noise"]["verdict"].is_string(), "{p}");
    let o = &v["optimum"];
    let sols = o["solutions"].as_array().unwrap();
    assert!(!sols.is_empty(), "{o}");
    // the pull-off peak grows with the separation speed: the best is the fastest
    let speed = sols[0]["factors"]["Speed"].as_f64().unwrap();
    assert!((speed - 3e-3).abs() < 1e-6, "{o}");
    assert_eq!(o["skipped_goals"][0]["response"], "surface_energy_j_m2");
    let warnings: Vec<&str> = o["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("the goal on `surface_energy_j_m2` is left out")),
        "{warnings:?}"
    );
    // the JKR pull-off does not depend on the preload, and the runs say so
    assert_eq!(o["indistinct_levels"][0]["factor"], "Preload", "{o}");
    assert_eq!(o["indistinct_levels"].as_array().unwrap().len(), 1, "{o}");
    assert_eq!(o["goals"].as_array().unwrap().len(), 1);
    assert_eq!(o["confirmation"]["status"], "succeeded", "{o}");

    // the same study as text: runs, the constant one named, ANOVA, the optimum
    let out = remora().args(["study", "run", &f]).output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("run  1/15 (std "), "{s}");
    assert!(
        s.contains("== surface_energy_j_m2 ==\nconstant: all 15 runs gave 4.57"),
        "{s}"
    );
    assert!(s.contains("ANOVA for the response surface model"), "{s}");
    assert!(
        s.contains("warning: the goal on `surface_energy_j_m2` is left out"),
        "{s}"
    );
    assert!(
        s.contains("Solution 1") && s.contains("    Speed = 0.003"),
        "{s}"
    );
    assert!(s.contains("Confirmation run: succeeded"), "{s}");
}

#[test]
fn a_study_whose_every_goal_is_on_a_constant_response_ends_with_the_reason() {
    let dir = TempDir::new("study-allconst");
    let f = write(
        &dir,
        "s.json",
        &study(
            serde_json::json!([
                {"response": "surface_energy_j_m2", "goal": "maximize"},
                {"response": "max_compressive_force_n", "goal": "minimize"}
            ]),
            (1e-3, 3e-3),
        ),
    );
    let out = remora()
        .args(["study", "run", &f, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let o = &v["optimum"];
    assert_eq!(o["solutions"], serde_json::json!([]), "{o}");
    let why = o["reason"].as_str().unwrap();
    assert!(why.contains("no goal is left"), "{why}");
    assert_eq!(o["skipped_goals"].as_array().unwrap().len(), 2);
    assert_eq!(o["confirmation"]["status"], "not_queued");
    // the varying response is still analysed
    assert!(v["analysis"]["peak_force_n"]["anova"].is_array());
}

fn count(db: &str, sql: &str, id: &str) -> i64 {
    with_store(db, |s, rt| {
        rt.block_on(sqlx::query_scalar(sql).bind(id).fetch_one(&s.read))
            .unwrap()
    })
}

#[test]
fn a_study_killed_halfway_resumes_from_its_database_with_every_run_done_once() {
    let dir = TempDir::new("study-resume");
    // runs of ~0.1-0.3 s each
    let f = write(
        &dir,
        "s.json",
        &study(
            serde_json::json!([{"response": "peak_force_n", "goal": "maximize"}]),
            (2e-5, 6e-5),
        ),
    );
    let db = dir.path().join("study.db").display().to_string();
    let q = ["--threads", "1", "--lease-s", "1"];
    let mut child = remora()
        .args(["study", "run", &f, "--db", &db])
        .args(q)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let t0 = Instant::now();
    let mut seen = 0;
    while seen < 4 {
        let l = lines.next().expect("study run ended early").unwrap();
        if l.starts_with("run ") {
            seen += 1;
        }
        assert!(t0.elapsed() < Duration::from_secs(60));
    }
    child.kill().unwrap(); // SIGKILL: no clean-up at all
    let _ = child.wait();
    let url = format!("sqlite://{db}");
    let before: i64 = count(&url, "SELECT COUNT(*) FROM results WHERE job_id IN (SELECT job_id FROM runs WHERE study_id IN (SELECT id FROM studies WHERE name = ?))", "constant and varying responses");
    assert!(
        (4..15).contains(&before),
        "{before} runs were done when it was killed"
    );
    let written: Vec<(String, i64)> = with_store(&url, |s, rt| {
        rt.block_on(
            sqlx::query_as("SELECT job_id, written_ms FROM results ORDER BY job_id")
                .fetch_all(&s.read),
        )
        .unwrap()
    });

    // no study id given: the database's only study
    let out = remora()
        .args(["study", "resume", &db, "--json"])
        .args(q)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "succeeded", "{v}");
    assert!(!v["optimum"]["solutions"].as_array().unwrap().is_empty());
    assert_eq!(v["optimum"]["confirmation"]["status"], "succeeded");
    let id = v["study"].as_str().unwrap();
    let runs =
        "SELECT COUNT(*) FROM results WHERE job_id IN (SELECT job_id FROM runs WHERE study_id = ?)";
    assert_eq!(count(&url, runs, id), 15);
    // the runs done before the kill were not run again: same rows, same times
    let after: Vec<(String, i64)> = with_store(&url, |s, rt| {
        rt.block_on(
            sqlx::query_as("SELECT job_id, written_ms FROM results ORDER BY job_id")
                .fetch_all(&s.read),
        )
        .unwrap()
    });
    for w in &written {
        assert!(after.contains(w), "{w:?} was rewritten");
    }
    // every run at most twice attempted (the one killed mid-run), each result once
    let max_attempts = count(
        &url,
        "SELECT MAX(attempts) FROM jobs WHERE study_id = ?",
        id,
    );
    assert!(max_attempts <= 2, "{max_attempts}");
    with_store(&url, |s, rt| {
        assert_eq!(rt.block_on(s.integrity_check()).unwrap(), "ok");
    });

    // resuming a finished study redoes nothing and prints it again
    let again = remora()
        .args(["study", "resume", &db, id])
        .output()
        .unwrap();
    assert!(again.status.success());
    let s = String::from_utf8_lossy(&again.stdout);
    assert!(s.contains("ANOVA") && s.contains("Solution 1"), "{s}");
    assert_eq!(count(&url, runs, id), 15);
}

#[test]
fn an_interrupted_study_exits_130_with_the_runs_so_far_and_how_to_resume() {
    let dir = TempDir::new("study-sigint");
    let f = write(
        &dir,
        "s.json",
        &study(
            serde_json::json!([{"response": "peak_force_n", "goal": "maximize"}]),
            (2e-5, 6e-5),
        ),
    );
    let mut child = remora()
        .args(["study", "run", &f, "--threads", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    stdout.read_line(&mut first).unwrap();
    assert!(first.starts_with("run  1/15"), "{first}");
    // SAFETY: signalling our own child process.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let mut rest = String::new();
    stdout.read_to_string(&mut rest).unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(
        rest.contains("Runs\nStd,Run,Block,Speed,Preload,Gap"),
        "{rest}"
    );
    assert!(err.contains("error: runs: interrupted with"), "{err}");
    // the temporary database is kept and named, with the command to continue
    let db = err
        .split("remora study resume ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .unwrap_or_else(|| panic!("no resume hint in {err}"));
    assert!(std::path::Path::new(db).exists(), "{db}");
    let out = remora()
        .args(["study", "resume", db, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(std::path::Path::new(db).parent().unwrap());
}

/// 2,187 runs of a seven-factor 3^k design as JSON: 0.7 MB, far more than a
/// pipe holds, so the writer meets the closed pipe.
const BIG: &str = "design factorial --factor A=0:1 --factor B=0:1 --factor C=0:1 \
    --factor D=0:1 --factor E=0:1 --factor F=0:1 --factor G=0:1 --center 1 --format json";

#[test]
fn a_closed_pipe_ends_a_command_quietly() {
    let mut child = remora()
        .args(BIG.split_whitespace())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // read a little, then close the pipe as `head` does
    let mut out = child.stdout.take().unwrap();
    let mut b = [0u8; 16];
    out.read_exact(&mut b).unwrap();
    drop(out);
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let _ = child.wait();
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.is_empty(), "{err}");
    // and in a shell pipeline
    for cmd in [BIG, "scenario example pulloff"] {
        let out = Command::new("sh")
            .arg("-c")
            .arg(format!(
                "'{}' {cmd} | head -c 5",
                env!("CARGO_BIN_EXE_remora")
            ))
            .output()
            .unwrap();
        assert_eq!(out.stdout.len(), 5);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.is_empty(), "{cmd}: {e}");
    }
}

#[test]
fn resume_refuses_a_missing_database_with_one_line() {
    let out = remora()
        .args(["study", "resume", "/nonexistent/remora/study.db"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("no such database"), "{e}");
}

#[test]
fn study_run_ends_with_the_optimum_against_the_flat_tape() {
    let dir = TempDir::new("study-cmp");
    let f = write(
        &dir,
        "s.json",
        &small_rib_study(Some(serde_json::json!({"replicates": 2}))),
    );
    let out = remora().args(["study", "run", &f]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // each replicate's line as it finished, then the table after the confirmation run
    assert_eq!(text.matches("\ncomparison ").count(), 4, "{text}");
    assert_eq!(text.matches("(baseline replicate ").count(), 2, "{text}");
    let conf = text.find("Confirmation run: succeeded").unwrap();
    let cmp = text.find("== Comparison ==").unwrap();
    assert!(conf < cmp, "{text}");
    let table = &text[cmp..];
    assert!(
        table.contains("the optimum against flat tape (no ribs): 2 replicates each, succeeded"),
        "{table}"
    );
    for r in ["thickness_cv", "residual_mass_g", "dropped_mass_g"] {
        assert!(table.contains(&format!("\n{r} ")), "{table}");
    }

    // turned off: the study says so and ends as before
    let f = write(
        &dir,
        "off.json",
        &small_rib_study(Some(serde_json::json!({"replicates": 0}))),
    );
    let out = remora()
        .args(["study", "run", &f, "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["comparison"]["status"], "not_configured", "{v}");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("comparison "));
}

#[test]
fn study_run_puts_a_model_file_on_the_scenario_of_every_run() {
    use remora::dem::materials::{MaterialSet, PASTE};
    let dir = TempDir::new("study-model");
    let f = write(
        &dir,
        "s.json",
        &study(
            serde_json::json!([{"response": "peak_force_n", "goal": "maximize"}]),
            (1e-3, 3e-3),
        ),
    );
    // what `remora diagnose --save-model` writes: the set inline, recalibrated
    let mut set = MaterialSet::paper_table_1();
    set.interaction_mut(PASTE, PASTE)
        .unwrap()
        .jkr_surface_energy_j_m2 = 3.2;
    let m = write(
        &dir,
        "model.json",
        &serde_json::json!({ "material_set": set }),
    );
    let out = remora()
        .args(["study", "run", &f, "--model", &m, "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(
        err.matches(" -> surface_energy_j_m2 = 3.2").count(),
        15,
        "{err}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["analysis"]["surface_energy_j_m2"]["value"], 3.2);
    assert_eq!(v["optimum"]["confirmation"]["status"], "succeeded");

    // a model the scenario cannot take: one line naming the file and key
    let bad = write(
        &dir,
        "bad.json",
        &serde_json::json!({"contact_model": {"normal": "glue"}}),
    );
    let out = remora()
        .args(["study", "run", &f, "--model", &bad])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.json") && err.contains("contact_model"),
        "{err}"
    );
}
