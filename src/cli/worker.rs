//! `remora worker`: a process that runs queued jobs from a shared database
//! (PostgreSQL for workers on many hosts) and serves no API. It claims jobs
//! with a lease it renews by heartbeat, writes each result in the
//! transaction that checks it still holds the lease, wakes on `NOTIFY`, and
//! does what a study needs next where its last run ended (the fit, the
//! optimum, the confirmation run). On SIGTERM or Ctrl-C it stops claiming,
//! hands its running jobs back to the queue (the attempt is not counted) and
//! exits.

use super::serve::{db_url, runtime, shutdown, QueueArgs};
use crate::jobs::Service;
use crate::store::{redact, Store};
use anyhow::Result;
use clap::Args;

#[derive(Debug, Args)]
pub struct WorkerArgs {
    /// The shared database: postgres://USER[:PASSWORD]@HOST[:PORT]/DB (a
    /// SQLite file works too, for workers on the server's own host).
    #[arg(long)]
    pub db: String,
    /// `--jobs N` (or `--workers N`): jobs run at once (default 1);
    /// `--threads N`: rayon threads per job (default: all cores / jobs).
    #[command(flatten)]
    pub queue: QueueArgs,
}

pub fn run_worker(a: WorkerArgs) -> Result<()> {
    let qcfg = a.queue.config(1, false)?;
    let rt = runtime()?;
    rt.block_on(async move {
        let store = Store::open(&db_url(&a.db)).await?;
        let svc = Service::new(store, qcfg);
        // a study whose last run ended while no process could go on with it
        match svc.recover().await {
            Ok(0) => {}
            Ok(n) => tracing::info!(n, "queued confirmation runs a stopped process had not"),
            Err(e) => tracing::warn!("recovering confirmation runs: {e}"),
        }
        svc.queue.start();
        println!(
            "remora worker: running jobs from {} ({} at once, {} thread(s) each)",
            redact(&a.db),
            svc.queue.cfg.workers,
            svc.queue.cfg.threads
        );
        use std::io::Write;
        let _ = std::io::stdout().flush();
        shutdown().await;
        tracing::info!("stopping: handing running jobs back to the queue");
        svc.queue.release().await;
        Ok(())
    })
}
