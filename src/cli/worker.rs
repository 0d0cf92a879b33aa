//! `remora worker`: a process that runs queued jobs from a shared database
//! (PostgreSQL for workers on many hosts) and serves no API. It claims jobs
//! with a lease it renews by heartbeat, writes each result in the
//! transaction that checks it still holds the lease, wakes on `NOTIFY`, and
//! does what a study needs next where its last run ended (the fit, the
//! optimum, the confirmation run). On SIGTERM or Ctrl-C it stops claiming,
//! hands its running jobs back to the queue (the attempt is not counted) and
//! exits.

use super::serve::{open_service, runtime, shutdown, QueueArgs};
use crate::store::redact;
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
        let svc = open_service(&a.db, qcfg).await?;
        // a calibration's next wave, asked wherever its last run ended
        if let Err(e) = svc.resume_calibrations().await {
            tracing::warn!("calibrations: {e}");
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
