//! The store's contract, run against both backends: SQLite (a file) and
//! PostgreSQL (a fresh database on the server `REMORA_PG_URL` names; `.ci/run`
//! starts one). Atomic claim, lease fencing, one result per job, the retry
//! limit, cancel is final, the queue limit, idempotency keys.

mod common;

use remora::store::{IdemBegin, NewJob, Store};
use std::collections::HashSet;
use std::sync::Arc;

/// Runs `check` on a fresh SQLite store and, where configured, a fresh
/// PostgreSQL one.
fn both<F, Fut>(tag: &str, check: F)
where
    F: Fn(Store, &'static str) -> Fut,
    Fut: std::future::Future<Output = ()>,
{
    let dir = common::TempDir::new(tag);
    let mut urls = vec![(
        "sqlite",
        format!("sqlite://{}", dir.path().join("c.db").display()),
    )];
    if let Some(pg) = common::pg_database(tag) {
        urls.push(("postgres", pg));
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(4)
        .enable_all()
        .build()
        .unwrap();
    for (name, url) in urls {
        rt.block_on(async {
            let store = Store::open(&url)
                .await
                .unwrap_or_else(|e| panic!("{name}: {e:#}"));
            check(store, name).await;
        });
    }
}

fn job(i: usize, max_attempts: i64) -> NewJob {
    NewJob {
        id: format!("job-{i:04}-{}", uuid::Uuid::new_v4().simple()),
        kind: "simulate".into(),
        payload: format!("{{\"scenario\":{{\"seed\":{i}}}}}"),
        study_id: None,
        max_attempts,
        particles: Some(10),
    }
}

async fn state(s: &Store, id: &str) -> String {
    s.get_job(id)
        .await
        .unwrap()
        .unwrap()
        .state
        .as_str()
        .to_string()
}

#[test]
fn every_job_is_claimed_once_by_concurrent_claimers() {
    both("claim", |s, b| async move {
        let n = 60;
        for i in 0..n {
            assert!(s.insert_job(&job(i, 3), 10_000).await.unwrap());
        }
        // a second store on the same database: claims from two "hosts"
        let other = Store::open(s.url()).await.unwrap();
        let mut tasks = Vec::new();
        for w in 0..8 {
            let st = if w % 2 == 0 { s.clone() } else { other.clone() };
            tasks.push(tokio::spawn(async move {
                let mut got = Vec::new();
                while let Some(c) = st.claim(&format!("w{w}"), 60_000).await.unwrap() {
                    got.push(c.id);
                }
                got
            }));
        }
        let mut all = Vec::new();
        for t in tasks {
            all.extend(t.await.unwrap());
        }
        let distinct: HashSet<_> = all.iter().collect();
        assert_eq!(all.len(), n, "{b}: every job claimed");
        assert_eq!(distinct.len(), n, "{b}: no job claimed twice");
        // oldest first
        let first = s.insert_job(&job(9000, 3), 10_000).await.unwrap();
        assert!(first);
        let second = job(9001, 3);
        s.insert_job(&second, 10_000).await.unwrap();
        let c = s.claim("w", 60_000).await.unwrap().unwrap();
        assert!(
            c.id.starts_with("job-9000"),
            "{b}: oldest first, got {}",
            c.id
        );
    });
}

#[test]
fn a_lease_that_expired_fences_its_old_holder_out() {
    both("lease", |s, b| async move {
        let j = job(1, 3);
        s.insert_job(&j, 100).await.unwrap();
        let c = s.claim("old", 50).await.unwrap().unwrap();
        assert_eq!(c.id, j.id);
        assert!(s.heartbeat(&j.id, "old", 0.5, 50).await.unwrap());
        tokio::time::sleep(std::time::Duration::from_millis(120)).await;
        assert_eq!(s.requeue_expired(20).await.unwrap(), 1, "{b}");
        let row = s.get_job(&j.id).await.unwrap().unwrap();
        assert_eq!(row.state.as_str(), "queued", "{b}");
        assert_eq!(row.attempts, 0, "{b}: an interruption is not an attempt");
        assert_eq!(row.interruptions, 1, "{b}");
        // the old holder can neither renew nor finish it
        assert!(!s.heartbeat(&j.id, "old", 0.9, 50).await.unwrap(), "{b}");
        let c2 = s.claim("new", 60_000).await.unwrap().unwrap();
        assert_eq!(c2.id, j.id);
        assert!(
            !s.complete(&j.id, "old", "{}", "{}", 1.0, 1.0, None)
                .await
                .unwrap(),
            "{b}"
        );
        assert!(s.job_result(&j.id).await.unwrap().is_none(), "{b}");
        assert!(s
            .complete(&j.id, "new", "{\"m\":1}", "{\"r\":1}", 1.0, 1.0, None)
            .await
            .unwrap());
        assert_eq!(state(&s, &j.id).await, "succeeded");
        assert_eq!(
            s.job_result(&j.id).await.unwrap().as_deref(),
            Some("{\"r\":1}")
        );
    });
}

#[test]
fn a_job_has_one_result_whoever_writes_it() {
    both("once", |s, b| async move {
        let j = job(1, 3);
        s.insert_job(&j, 100).await.unwrap();
        s.claim("w", 60_000).await.unwrap().unwrap();
        let (s1, s2) = (s.clone(), s.clone());
        let (id1, id2) = (j.id.clone(), j.id.clone());
        // the same holder racing itself (a retried write)
        let a = tokio::spawn(async move {
            s1.complete(&id1, "w", "{}", "{\"r\":1}", 1.0, 1.0, None)
                .await
                .unwrap()
        });
        let c = tokio::spawn(async move {
            s2.complete(&id2, "w", "{}", "{\"r\":2}", 1.0, 1.0, None)
                .await
                .unwrap()
        });
        let (a, c) = (a.await.unwrap(), c.await.unwrap());
        assert!(a ^ c, "{b}: exactly one write lands ({a}, {c})");
        assert_eq!(s.results_count().await.unwrap(), 1, "{b}");
        // an externally computed result never replaces it
        assert!(
            !s.complete_external(&j.id, "{}", "{\"r\":3}", 1.0, 1.0)
                .await
                .unwrap(),
            "{b}"
        );
        let r = s.job_result(&j.id).await.unwrap().unwrap();
        assert!(r == "{\"r\":1}" || r == "{\"r\":2}", "{b}: {r}");
        // an external result for a queued job: once
        let k = job(2, 3);
        s.insert_job(&k, 100).await.unwrap();
        assert!(s
            .complete_external(&k.id, "{}", "{\"e\":1}", 1.0, 1.0)
            .await
            .unwrap());
        assert!(!s
            .complete_external(&k.id, "{}", "{\"e\":2}", 1.0, 1.0)
            .await
            .unwrap());
        assert!(
            s.claim("w", 60_000).await.unwrap().is_none(),
            "{b}: nothing left to claim"
        );
        assert_eq!(s.results_count().await.unwrap(), 2, "{b}");
    });
}

#[test]
fn a_failing_job_is_retried_up_to_its_limit() {
    both("retry", |s, b| async move {
        let j = job(1, 2);
        s.insert_job(&j, 100).await.unwrap();
        s.claim("w", 60_000).await.unwrap().unwrap();
        s.fail_attempt(&j.id, "w", "boom 1", true).await.unwrap();
        assert_eq!(state(&s, &j.id).await, "queued", "{b}: one attempt left");
        let c = s.claim("w", 60_000).await.unwrap().unwrap();
        assert_eq!(c.attempts, 2);
        s.fail_attempt(&j.id, "w", "boom 2", true).await.unwrap();
        let row = s.get_job(&j.id).await.unwrap().unwrap();
        assert_eq!(row.state.as_str(), "failed", "{b}");
        assert_eq!(row.error.as_deref(), Some("boom 2"));
        assert!(s.claim("w", 60_000).await.unwrap().is_none());
        // a failure that would fail again is not retried
        let k = job(2, 3);
        s.insert_job(&k, 100).await.unwrap();
        s.claim("w", 60_000).await.unwrap().unwrap();
        s.fail_attempt(&k.id, "w", "timed out", false)
            .await
            .unwrap();
        assert_eq!(state(&s, &k.id).await, "failed", "{b}");
        // retry puts it back with fresh attempts
        let r = s.retry_job(&j.id).await.unwrap().unwrap();
        assert_eq!((r.state.as_str(), r.attempts), ("queued", 0), "{b}");
        assert!(
            s.retry_job(&j.id).await.unwrap().is_none(),
            "{b}: only a failed job"
        );
    });
}

#[test]
fn a_cancelled_job_stays_cancelled() {
    both("cancel", |s, b| async move {
        let q = job(1, 3);
        let r = job(2, 3);
        s.insert_job(&q, 100).await.unwrap();
        s.insert_job(&r, 100).await.unwrap();
        assert_eq!(
            s.cancel_job(&q.id).await.unwrap().as_deref(),
            Some("cancelled")
        );
        let c = s.claim("w", 60_000).await.unwrap().unwrap();
        assert_eq!(c.id, r.id, "{b}: a cancelled job is never claimed");
        assert_eq!(
            s.cancel_job(&r.id).await.unwrap().as_deref(),
            Some("cancelled")
        );
        // the worker that held it can neither renew, finish nor fail it
        assert!(!s.heartbeat(&r.id, "w", 0.5, 60_000).await.unwrap(), "{b}");
        assert!(
            !s.complete(&r.id, "w", "{}", "{}", 1.0, 1.0, None)
                .await
                .unwrap(),
            "{b}"
        );
        s.fail_attempt(&r.id, "w", "late", true).await.unwrap();
        assert_eq!(state(&s, &r.id).await, "cancelled", "{b}");
        assert!(
            !s.complete_external(&q.id, "{}", "{}", 1.0, 1.0)
                .await
                .unwrap(),
            "{b}"
        );
        assert_eq!(s.requeue_expired(20).await.unwrap(), 0, "{b}");
        assert!(s.retry_job(&q.id).await.unwrap().is_none(), "{b}");
        assert_eq!(state(&s, &q.id).await, "cancelled");
        assert_eq!(s.cancel_job("no-such-job").await.unwrap(), None);
    });
}

#[test]
fn the_queue_limit_holds_under_concurrent_inserts() {
    both("limit", |s, b| async move {
        let s = Arc::new(s);
        let mut tasks = Vec::new();
        for i in 0..24 {
            let s = s.clone();
            tasks.push(tokio::spawn(async move {
                s.insert_job(&job(i, 3), 10).await.unwrap()
            }));
        }
        let mut accepted = 0;
        for t in tasks {
            accepted += t.await.unwrap() as usize;
        }
        assert_eq!(accepted, 10, "{b}: exactly the limit is accepted");
        let (_, total) = s.list_jobs(None, None, 100, 0).await.unwrap();
        assert_eq!(total, 10, "{b}");
        // a claimed job frees a place
        s.claim("w", 60_000).await.unwrap().unwrap();
        assert!(s.insert_job(&job(99, 3), 10).await.unwrap(), "{b}");
        assert!(!s.insert_job(&job(100, 3), 10).await.unwrap(), "{b}");
    });
}

#[test]
fn an_idempotency_key_replays_its_first_answer() {
    both("idem", |s, b| async move {
        let k = "key-1";
        assert!(
            matches!(
                s.idempotency_begin(k, "/r", "h1", None).await.unwrap(),
                IdemBegin::New
            ),
            "{b}"
        );
        assert!(
            matches!(
                s.idempotency_begin(k, "/r", "h1", None).await.unwrap(),
                IdemBegin::InProgress
            ),
            "{b}"
        );
        assert!(
            matches!(
                s.idempotency_begin(k, "/r", "h2", None).await.unwrap(),
                IdemBegin::Mismatch
            ),
            "{b}"
        );
        s.idempotency_finish(k, "/r", 201, Some("/x/1"), "{\"id\":1}")
            .await
            .unwrap();
        match s.idempotency_begin(k, "/r", "h1", None).await.unwrap() {
            IdemBegin::Replay {
                status,
                location,
                body,
            } => {
                assert_eq!(
                    (status, location.as_deref(), body.as_str()),
                    (201, Some("/x/1"), "{\"id\":1}"),
                    "{b}"
                )
            }
            other => panic!("{b}: {other:?}"),
        }
        // the same key on another route is another request
        assert!(
            matches!(
                s.idempotency_begin(k, "/other", "h9", None).await.unwrap(),
                IdemBegin::New
            ),
            "{b}"
        );
        // a refused request forgets its key
        s.idempotency_abort(k, "/other").await.unwrap();
        assert!(
            matches!(
                s.idempotency_begin(k, "/other", "h8", None).await.unwrap(),
                IdemBegin::New
            ),
            "{b}"
        );
        // concurrent first sights: one New
        let mut tasks = Vec::new();
        for _ in 0..8 {
            let s = s.clone();
            tasks.push(tokio::spawn(async move {
                matches!(
                    s.idempotency_begin("race", "/r", "h", None).await.unwrap(),
                    IdemBegin::New
                )
            }));
        }
        let mut news = 0;
        for t in tasks {
            news += t.await.unwrap() as usize;
        }
        assert_eq!(news, 1, "{b}");
    });
}

#[test]
fn a_job_waits_for_the_jobs_it_depends_on() {
    both("deps", |s, b| async move {
        let (waits, first) = (job(1, 3), job(2, 3));
        // the waiting job is the older one
        let deps = vec![(waits.id.clone(), first.id.clone())];
        assert!(s
            .insert_job_group(&[waits.clone(), first.clone()], &deps, 100)
            .await
            .unwrap());
        let c = s.claim("w", 60_000).await.unwrap().unwrap();
        assert_eq!(c.id, first.id, "{b}: the dependency first");
        assert!(
            s.claim("w", 60_000).await.unwrap().is_none(),
            "{b}: it waits while its dependency runs"
        );
        assert!(s
            .complete(&first.id, "w", "{}", "{}", 1.0, 1.0, None)
            .await
            .unwrap());
        let c = s.claim("w", 60_000).await.unwrap().unwrap();
        assert_eq!(c.id, waits.id, "{b}: claimable once it ended");
        let d = s.dependencies(&waits.id).await.unwrap();
        assert_eq!(d.len(), 1);
        assert_eq!(
            (d[0].0.as_str(), d[0].1.as_str()),
            (first.id.as_str(), "succeeded"),
            "{b}"
        );
        // a group that does not fit stores nothing
        let many: Vec<_> = (10..20).map(|i| job(i, 3)).collect();
        assert!(!s.insert_job_group(&many, &[], 5).await.unwrap(), "{b}");
        assert_eq!(s.list_jobs(None, None, 100, 0).await.unwrap().1, 2, "{b}");
        // cancelling the dependencies of a job
        let (w2, d2) = (job(30, 3), job(31, 3));
        s.insert_job_group(
            &[w2.clone(), d2.clone()],
            &[(w2.id.clone(), d2.id.clone())],
            100,
        )
        .await
        .unwrap();
        assert_eq!(
            s.cancel_dependencies(&w2.id).await.unwrap(),
            vec![d2.id.clone()],
            "{b}"
        );
        assert_eq!(state(&s, &d2.id).await, "cancelled");
    });
}
