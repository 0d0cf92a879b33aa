//! `remora serve`: the HTTP service (and the queue settings `remora study`
//! shares).

use crate::api::{self, ApiConfig, AppState};
use crate::dem::scenarios::limits::{JobLimits, DEFAULT_MAX_PARTICLE_STEPS};
use crate::jobs::{QueueConfig, Service};
use crate::store::Store;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

#[derive(Debug, Args, Clone)]
pub struct QueueArgs {
    /// Jobs run at once (default: 1 for `serve`; for `study run` and `study
    /// resume` one per core, each on one thread). `serve --workers 0` runs
    /// nothing itself: it queues jobs whose results are computed elsewhere
    /// (`GET /api/v1/jobs/{id}/spec`, then `POST /api/v1/jobs/{id}/result`).
    #[arg(long, visible_alias = "jobs")]
    pub workers: Option<usize>,
    /// Rayon threads per job (default: all cores / workers).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Lease of a running job, seconds: a job whose worker stops renewing it
    /// (crash, kill -9) is re-queued after this long.
    #[arg(long, default_value_t = 10.0)]
    pub lease_s: f64,
    /// Most queued jobs (over it a POST answers 429).
    #[arg(long, default_value_t = 10_000)]
    pub max_queued: i64,
    /// Most particles per job (over it a POST answers 422).
    #[arg(long, default_value_t = 2_000_000)]
    pub max_particles: u64,
    /// Most planned particle-steps per job (particles × time steps, every
    /// phase at its planned length); over it a POST answers 422 naming the
    /// field that makes the run long, with the estimate.
    #[arg(long, default_value_t = DEFAULT_MAX_PARTICLE_STEPS)]
    pub max_particle_steps: f64,
    /// Admit physical inputs outside their documented plausible range
    /// (docs/service.md, "Limits on a job"); without it they are refused with the range.
    #[arg(long)]
    pub allow_extreme: bool,
    /// Attempts per job (first run plus retries after a panic or a timeout);
    /// a run interrupted because the process running it stopped is not an attempt.
    #[arg(long, default_value_t = 3)]
    pub max_attempts: i64,
    /// Interruptions (the process running a job stopped: kill -9, a crash)
    /// after which the job fails instead of running again.
    #[arg(long, default_value_t = 20)]
    pub max_interruptions: i64,
    /// Wall-time limit of one run, seconds: past it the run is stopped and
    /// fails with that reason (0: no limit).
    #[arg(long, default_value_t = 21_600.0)]
    pub job_timeout_s: f64,
}

impl QueueArgs {
    /// The queue settings; `--workers` defaults to `default_workers`. With
    /// `queue_only` (the server), `--workers 0` is allowed: no job runs here.
    pub(crate) fn config(&self, default_workers: usize, queue_only: bool) -> Result<QueueConfig> {
        let workers = self.workers.unwrap_or(default_workers.max(1));
        if workers == 0 && !queue_only {
            bail!("--workers: must be at least 1");
        }
        if !(self.lease_s.is_finite() && self.lease_s >= 0.2) {
            bail!("--lease-s: must be at least 0.2");
        }
        if self.max_attempts < 1 {
            bail!("--max-attempts: must be at least 1");
        }
        if self.max_interruptions < 1 {
            bail!("--max-interruptions: must be at least 1");
        }
        if !(self.max_particle_steps.is_finite() && self.max_particle_steps >= 1.0) {
            bail!("--max-particle-steps: must be a number >= 1");
        }
        if !(self.job_timeout_s.is_finite() && self.job_timeout_s >= 0.0) {
            bail!("--job-timeout-s: must be a number of seconds >= 0 (0: no limit)");
        }
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = self.threads.unwrap_or((cores / workers.max(1)).max(1));
        if threads == 0 {
            bail!("--threads: must be at least 1");
        }
        Ok(QueueConfig {
            workers,
            threads,
            lease: Duration::from_secs_f64(self.lease_s),
            max_queued: self.max_queued,
            limits: JobLimits {
                max_particles: self.max_particles,
                max_particle_steps: self.max_particle_steps,
                allow_extreme: self.allow_extreme,
            },
            max_attempts: self.max_attempts,
            max_interruptions: self.max_interruptions,
            job_timeout: (self.job_timeout_s > 0.0)
                .then(|| Duration::from_secs_f64(self.job_timeout_s)),
        })
    }
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on (port 0: any free port; the chosen one is printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub bind: String,
    /// The database: a SQLite file path or sqlite:// URL (created on first
    /// start), or a PostgreSQL postgres://USER[:PASSWORD]@HOST[:PORT]/DB URL
    /// that `remora worker` processes on other hosts share.
    #[arg(long, default_value = "sqlite://./remora-data/remora.db")]
    pub db: String,
    #[command(flatten)]
    pub queue: QueueArgs,
    /// Largest request body, bytes.
    #[arg(long, default_value_t = 1 << 20)]
    pub body_limit: usize,
    /// Allowed CORS origin (repeatable; `*` for any). Also REMORA_CORS_ORIGINS (comma-separated).
    #[arg(long = "cors-origin")]
    pub cors_origins: Vec<String>,
}

pub(crate) fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")
}

pub fn run_serve(a: ServeArgs) -> Result<()> {
    // an address, or a host name that resolves (`localhost:8080`)
    let addr: SocketAddr = match a.bind.parse() {
        Ok(addr) => addr,
        Err(_) => {
            use std::net::ToSocketAddrs;
            let mut all: Vec<SocketAddr> = a
                .bind
                .to_socket_addrs()
                .with_context(|| format!("--bind: not an address:port or host:port: {}", a.bind))?
                .collect();
            // prefer IPv4 loopback, as 127.0.0.1 is the default
            all.sort_by_key(|s| !s.is_ipv4());
            all.into_iter()
                .next()
                .with_context(|| format!("--bind: {} resolves to no address", a.bind))?
        }
    };
    let token = std::env::var("REMORA_API_TOKEN").ok();
    if token
        .as_deref()
        .is_some_and(|t| !t.is_empty() && t.trim().is_empty())
    {
        bail!("REMORA_API_TOKEN: is blank (only whitespace): no request could ever be authorised; set a real token or unset it");
    }
    let token = token
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty());
    if !addr.ip().is_loopback() && token.is_none() {
        bail!(
            "--bind {addr}: refusing to listen on a non-loopback address without REMORA_API_TOKEN (set it, or bind 127.0.0.1)"
        );
    }
    let mut cors = a.cors_origins.clone();
    if let Ok(v) = std::env::var("REMORA_CORS_ORIGINS") {
        cors.extend(
            v.split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(String::from),
        );
    }
    let qcfg = a.queue.config(1, true)?;
    let rt = runtime()?;
    rt.block_on(async move {
        let svc = open_service(&a.db, qcfg).await?;
        match svc.resume_calibrations().await {
            Ok(0) => {}
            Ok(n) => tracing::info!(n, "resumed running calibrations"),
            Err(e) => tracing::warn!("resuming calibrations: {e}"),
        }
        svc.queue.start();
        let state = AppState {
            svc: svc.clone(),
            cfg: Arc::new(ApiConfig {
                token,
                body_limit: a.body_limit,
                cors_origins: cors,
            }),
            metrics: Default::default(),
            ready: Arc::new(AtomicBool::new(false)),
        };
        let ready = state.ready.clone();
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("--bind: cannot listen on {addr}"))?;
        let local = listener.local_addr()?;
        ready.store(true, Ordering::Relaxed);
        println!(
            "remora serve: listening on http://{local} (db {})",
            crate::store::redact(&a.db)
        );
        use std::io::Write;
        let _ = std::io::stdout().flush();
        tracing::info!(%local, workers = svc.queue.cfg.workers, threads = svc.queue.cfg.threads, "listening");
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let server = axum::serve(listener, api::app(state)).with_graceful_shutdown(async move {
            shutdown().await;
            let _ = stop_tx.send(());
        });
        // open event streams would hold a graceful shutdown forever: give them 5 s
        let deadline = async move {
            if stop_rx.await.is_ok() {
                tokio::time::sleep(Duration::from_secs(5)).await;
            } else {
                std::future::pending::<()>().await;
            }
        };
        tokio::select! {
            r = server => r.context("serving")?,
            _ = deadline => tracing::warn!("connections still open 5 s after the stop signal; closing them"),
        }
        svc.queue.release().await;
        Ok(())
    })
}

/// The store behind `--db` and the job service over it, after queueing any
/// confirmation run whose study's last run ended while no process could go on
/// with it (the server and `remora worker` start the same way).
pub(crate) async fn open_service(db: &str, qcfg: QueueConfig) -> Result<Arc<Service>> {
    let store = Store::open(&db_url(db)).await?;
    let svc = Service::new(store, qcfg);
    match svc.recover().await {
        Ok(0) => {}
        Ok(n) => tracing::info!(n, "queued confirmation runs a stopped process had not"),
        Err(e) => tracing::warn!("recovering confirmation runs: {e}"),
    }
    Ok(svc)
}

pub(crate) async fn shutdown() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        if let Ok(mut s) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        {
            s.recv().await;
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}

/// A `--db` value as a SQLite URL: a `sqlite:` URL as given, anything else a file path.
pub(crate) fn db_url(db: &str) -> String {
    if db.starts_with("sqlite:")
        || crate::store::Backend::of_url(db) == crate::store::Backend::Postgres
    {
        db.to_string()
    } else {
        format!("sqlite://{db}")
    }
}
