//! The queue's invariants at the store level: atomic claims, lease fencing
//! (a worker that lost its lease writes nothing), one result per job, the retry limit.

use remora::status::Status;
use remora::store::{NewJob, Store};

fn job(id: &str, max_attempts: i64) -> NewJob {
    NewJob {
        id: id.into(),
        kind: "simulate".into(),
        payload: "{\"scenario\":{\"kind\":\"pulloff\"}}".into(),
        study_id: None,
        max_attempts,
        particles: Some(2),
    }
}

fn store(dir: &std::path::Path) -> (Store, tokio::runtime::Runtime) {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let db = format!("sqlite://{}", dir.join("q.db").display());
    let s = rt.block_on(Store::open(&db)).unwrap();
    (s, rt)
}

fn tmp(tag: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("remora-q-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).unwrap();
    p
}

#[test]
fn a_worker_that_lost_its_lease_writes_nothing_and_each_job_has_one_result() {
    let dir = tmp("fence");
    let (s, rt) = store(&dir);
    rt.block_on(async {
        assert!(s.insert_job(&job("j1", 3), 100).await.unwrap());
        // w1 claims with a lease that is already over; the reaper hands the job to w2
        let c1 = s.claim("w1", -1).await.unwrap().unwrap();
        assert_eq!((c1.id.as_str(), c1.attempts), ("j1", 1));
        assert!(
            s.claim("w2", 10_000).await.unwrap().is_none(),
            "claimed twice"
        );
        assert_eq!(s.requeue_expired(20).await.unwrap(), 1);
        let c2 = s.claim("w2", 10_000).await.unwrap().unwrap();
        // the expired lease was an interruption, not an attempt
        assert_eq!(c2.attempts, 1);
        assert_eq!(s.get_job("j1").await.unwrap().unwrap().interruptions, 1);
        // the stale worker can neither renew nor complete
        assert!(!s.heartbeat("j1", "w1", 0.5, 10_000).await.unwrap());
        assert!(!s
            .complete("j1", "w1", "{}", "{\"w\":1}", 1.0, 0.1, None)
            .await
            .unwrap());
        assert!(s.heartbeat("j1", "w2", 0.5, 10_000).await.unwrap());
        assert!(s
            .complete("j1", "w2", "{}", "{\"w\":2}", 1.0, 0.1, None)
            .await
            .unwrap());
        // once succeeded, nobody completes it again
        assert!(!s
            .complete("j1", "w2", "{}", "{\"w\":3}", 1.0, 0.1, None)
            .await
            .unwrap());
        assert_eq!(s.results_count().await.unwrap(), 1);
        assert_eq!(s.job_result("j1").await.unwrap().unwrap(), "{\"w\":2}");
        assert_eq!(
            s.get_job("j1").await.unwrap().unwrap().state,
            Status::Succeeded
        );
    });
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn retries_stop_at_the_limit_and_cancel_is_final() {
    let dir = tmp("retry");
    let (s, rt) = store(&dir);
    rt.block_on(async {
        s.insert_job(&job("a", 2), 100).await.unwrap();
        s.insert_job(&job("b", 3), 100).await.unwrap();
        // a: expired leases (its process stopped) use up no attempt; after
        // `max_interruptions` of them (here 3) it fails
        for k in 1..=3 {
            assert_eq!(s.claim("w", -1).await.unwrap().unwrap().id, "a");
            s.requeue_expired(3).await.unwrap();
            let a = s.get_job("a").await.unwrap().unwrap();
            assert_eq!((a.attempts, a.interruptions), (0, k));
            assert_eq!(
                a.state,
                if k < 3 {
                    Status::Queued
                } else {
                    Status::Failed
                }
            );
            assert!(a.error.unwrap().contains("expired"));
        }
        // a failed job can be retried, with fresh attempts
        let a = s.retry_job("a").await.unwrap().unwrap();
        assert_eq!(
            (a.state.as_str(), a.attempts, a.interruptions, a.error),
            ("queued", 0, 0, None)
        );
        assert_eq!(s.claim("w", 10_000).await.unwrap().unwrap().id, "a");
        s.complete("a", "w", "{}", "{}", 1.0, 0.1, None)
            .await
            .unwrap();
        // a succeeded job is not retried, and is left as it is
        assert!(s.retry_job("a").await.unwrap().is_none());
        assert_eq!(
            s.get_job("a").await.unwrap().unwrap().state,
            Status::Succeeded
        );
        assert!(s.retry_job("nope").await.unwrap().is_none());
        // b: a retryable failure goes back to the queue, a final one fails it
        assert_eq!(s.claim("w", 10_000).await.unwrap().unwrap().id, "b");
        s.fail_attempt("b", "w", "panicked", true).await.unwrap();
        assert_eq!(s.get_job("b").await.unwrap().unwrap().state, Status::Queued);
        s.claim("w", 10_000).await.unwrap().unwrap();
        s.fail_attempt("b", "w", "bad spec", false).await.unwrap();
        assert_eq!(s.get_job("b").await.unwrap().unwrap().state, Status::Failed);
        // a cancelled running job cannot be completed
        s.insert_job(&job("c", 3), 100).await.unwrap();
        s.claim("w", 10_000).await.unwrap().unwrap();
        assert_eq!(
            s.cancel_job("c").await.unwrap().as_deref(),
            Some("cancelled")
        );
        assert!(!s
            .complete("c", "w", "{}", "{}", 1.0, 0.1, None)
            .await
            .unwrap());
        assert_eq!(
            s.get_job("c").await.unwrap().unwrap().state,
            Status::Cancelled
        );
        // the queue limit
        assert!(!s.insert_job(&job("d", 3), 0).await.unwrap());
        assert_eq!(s.integrity_check().await.unwrap(), "ok");
    });
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_idempotency_key_matches_its_body_by_fingerprint_and_accepts_the_old_one() {
    use remora::store::IdemBegin;
    let dir = tmp("idem");
    let (s, rt) = store(&dir);
    rt.block_on(async {
        let (new, old) = ("sha256:aa", "00ff");
        assert!(matches!(
            s.idempotency_begin("k", "/r", new, Some(old))
                .await
                .unwrap(),
            IdemBegin::New
        ));
        s.idempotency_finish("k", "/r", 201, Some("/x"), "{}")
            .await
            .unwrap();
        // the same body replays; another body is refused
        assert!(matches!(
            s.idempotency_begin("k", "/r", new, Some(old))
                .await
                .unwrap(),
            IdemBegin::Replay { status: 201, .. }
        ));
        assert!(matches!(
            s.idempotency_begin("k", "/r", "sha256:bb", Some("11ee"))
                .await
                .unwrap(),
            IdemBegin::Mismatch
        ));
        // a key stored by a version that fingerprinted with FNV-1a still replays
        assert!(matches!(
            s.idempotency_begin("k2", "/r", old, None).await.unwrap(),
            IdemBegin::New
        ));
        s.idempotency_finish("k2", "/r", 201, Some("/y"), "{}")
            .await
            .unwrap();
        assert!(matches!(
            s.idempotency_begin("k2", "/r", new, Some(old))
                .await
                .unwrap(),
            IdemBegin::Replay { status: 201, .. }
        ));
        assert!(matches!(
            s.idempotency_begin("k2", "/r", new, None).await.unwrap(),
            IdemBegin::Mismatch
        ));
    });
}
