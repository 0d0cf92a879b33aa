//! Prometheus text metrics: request latencies (histograms by method, route and
//! status class) kept here; jobs by state and queue depth read from the store;
//! DEM throughput from the workers' counters.

use super::AppState;
use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::atomic::Ordering;
use std::sync::Mutex;
use std::time::Instant;

const BUCKETS: [f64; 10] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.5, 1.0,
];

#[derive(Default)]
struct Hist {
    counts: [u64; BUCKETS.len()],
    count: u64,
    sum: f64,
}

#[derive(Default)]
pub struct HttpMetrics {
    by_route: Mutex<BTreeMap<(String, String, String), Hist>>,
}

impl HttpMetrics {
    fn observe(&self, method: &str, route: &str, status: u16, secs: f64) {
        let class = format!("{}xx", status / 100);
        let mut m = self.by_route.lock().unwrap_or_else(|e| e.into_inner());
        let h = m
            .entry((method.to_string(), route.to_string(), class))
            .or_default();
        for (i, b) in BUCKETS.iter().enumerate() {
            if secs <= *b {
                h.counts[i] += 1;
            }
        }
        h.count += 1;
        h.sum += secs;
    }

    fn render(&self, out: &mut String) {
        let m = self.by_route.lock().unwrap_or_else(|e| e.into_inner());
        let _ = writeln!(
            out,
            "# HELP remora_http_request_duration_seconds Request latency."
        );
        let _ = writeln!(out, "# TYPE remora_http_request_duration_seconds histogram");
        for ((method, route, class), h) in m.iter() {
            let labels = format!("method=\"{method}\",route=\"{route}\",status=\"{class}\"");
            for (i, b) in BUCKETS.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "remora_http_request_duration_seconds_bucket{{{labels},le=\"{b}\"}} {}",
                    h.counts[i]
                );
            }
            let _ = writeln!(
                out,
                "remora_http_request_duration_seconds_bucket{{{labels},le=\"+Inf\"}} {}",
                h.count
            );
            let _ = writeln!(
                out,
                "remora_http_request_duration_seconds_sum{{{labels}}} {}",
                h.sum
            );
            let _ = writeln!(
                out,
                "remora_http_request_duration_seconds_count{{{labels}}} {}",
                h.count
            );
        }
    }
}

/// Middleware: times each request under its route template.
pub async fn track(State(st): State<AppState>, req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_else(|| "unmatched".into());
    let method = req.method().to_string();
    let t0 = Instant::now();
    let resp = next.run(req).await;
    st.metrics.observe(
        &method,
        &route,
        resp.status().as_u16(),
        t0.elapsed().as_secs_f64(),
    );
    resp
}

/// The whole `/metrics` page.
pub async fn render(st: &AppState) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# HELP remora_jobs Jobs by state.");
    let _ = writeln!(out, "# TYPE remora_jobs gauge");
    let mut by: BTreeMap<String, i64> = crate::status::Status::ALL
        .iter()
        .map(|s| (s.to_string(), 0))
        .collect();
    if let Ok(rows) = st.svc.store.jobs_by_state().await {
        for (s, n) in rows {
            by.insert(s, n);
        }
    }
    for (s, n) in &by {
        let _ = writeln!(out, "remora_jobs{{state=\"{s}\"}} {n}");
    }
    let _ = writeln!(out, "# HELP remora_queue_depth Jobs waiting for a worker.");
    let _ = writeln!(out, "# TYPE remora_queue_depth gauge");
    let _ = writeln!(
        out,
        "remora_queue_depth {}",
        by.get("queued").copied().unwrap_or(0)
    );
    let w = &st.svc.queue.metrics;
    let ps = w.particle_steps.load(Ordering::Relaxed);
    let secs = w.dem_micros.load(Ordering::Relaxed) as f64 * 1e-6;
    let lines: [(&str, &str, &str, String); 8] = [
        (
            "remora_workers",
            "gauge",
            "Configured workers.",
            st.svc.queue.cfg.workers.to_string(),
        ),
        (
            "remora_workers_busy",
            "gauge",
            "Workers running a job.",
            w.busy_workers.load(Ordering::Relaxed).to_string(),
        ),
        (
            "remora_dem_particle_steps_total",
            "counter",
            "Particle-steps computed.",
            ps.to_string(),
        ),
        (
            "remora_dem_seconds_total",
            "counter",
            "Wall seconds spent in the DEM.",
            secs.to_string(),
        ),
        (
            "remora_dem_particle_steps_per_second",
            "gauge",
            "Particle-steps/s of the last finished run.",
            f64::from_bits(w.last_particle_steps_per_s.load(Ordering::Relaxed)).to_string(),
        ),
        (
            "remora_jobs_completed_total",
            "counter",
            "Jobs this process completed.",
            w.completed.load(Ordering::Relaxed).to_string(),
        ),
        (
            "remora_job_failed_attempts_total",
            "counter",
            "Failed attempts in this process.",
            w.failed_attempts.load(Ordering::Relaxed).to_string(),
        ),
        (
            "remora_jobs_requeued_total",
            "counter",
            "Jobs re-queued after an expired lease.",
            w.requeued.load(Ordering::Relaxed).to_string(),
        ),
    ];
    for (name, kind, help, v) in lines {
        let _ = writeln!(
            out,
            "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {v}"
        );
    }
    st.metrics.render(&mut out);
    out
}
