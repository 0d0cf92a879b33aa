//! Server-sent events: a study's progress (`/api/v1/studies/{id}/events`)
//! and every study's (`/api/v1/events`, for lists). Both wait on the
//! queue's in-process broadcast of changes ([`crate::jobs::Change`]) and
//! read the database only when something changed; a slow fallback read
//! (every [`FALLBACK`]) picks up changes made by another process sharing
//! the database.

use super::handlers::fnv1a;
use super::problem::Problem;
use super::AppState;
use crate::jobs::service::StudyOut;
use crate::jobs::Change;
use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::convert::Infallible;
use std::time::Duration;
use tokio::sync::broadcast::{self, error::RecvError};

/// How long a stream waits for a change before reading the database anyway.
pub const FALLBACK: Duration = Duration::from_secs(5);

/// Waits until a change that `wanted` accepts arrives, the fallback time
/// passes, or changes were missed (the stream then reads anyway). Returns
/// false when the channel closed (the server is stopping).
async fn next_change(
    rx: &mut broadcast::Receiver<Change>,
    wanted: impl Fn(&Change) -> bool,
) -> bool {
    let deadline = tokio::time::sleep(FALLBACK);
    tokio::pin!(deadline);
    loop {
        tokio::select! {
            r = rx.recv() => match r {
                Ok(c) if wanted(&c) => break,
                Ok(_) => continue,
                Err(RecvError::Lagged(_)) => break,
                Err(RecvError::Closed) => return false,
            },
            _ = &mut deadline => break,
        }
    }
    // coalesce a burst (several runs' heartbeats) into one read
    tokio::time::sleep(Duration::from_millis(100)).await;
    while let Ok(_c) = rx.try_recv() {}
    true
}

fn study_event(v: &StudyOut) -> (String, bool) {
    let runs: Vec<Value> = v
        .runs
        .as_deref()
        .unwrap_or_default()
        .iter()
        .map(|r| json!({"std_order": r.std_order, "status": r.status, "progress": r.progress}))
        .collect();
    let data = json!({"id": v.id, "status": v.status, "progress": v.progress, "counts": v.counts,
        "confirmation_job_id": v.confirmation_job_id, "runs": runs})
    .to_string();
    (data, v.status.is_terminal())
}

/// `GET /api/v1/studies/{id}/events`: `progress` events while the study
/// runs, one `done` when it ended; ids resume (`Last-Event-ID`).
pub async fn study(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, Problem> {
    st.svc.get_study(&id).await?;
    struct S {
        st: AppState,
        rx: broadcast::Receiver<Change>,
        id: String,
        last: Option<String>,
        finished: bool,
        fresh: bool,
    }
    let last_seen = headers
        .get("last-event-id")
        .and_then(|v| v.to_str().ok())
        .map(|v| v.trim().to_string());
    let init = S {
        rx: st.svc.queue.changes.subscribe(),
        st,
        id,
        last: last_seen,
        finished: false,
        fresh: true,
    };
    let stream = futures_util::stream::unfold(init, |mut s| async move {
        if s.finished {
            return None;
        }
        loop {
            if !s.fresh {
                let id = s.id.clone();
                if !next_change(&mut s.rx, |c| c.study_id.as_deref() == Some(id.as_str())).await {
                    return None;
                }
            }
            s.fresh = false;
            let v = s.st.svc.get_study(&s.id).await.ok()?;
            let (data, terminal) = study_event(&v);
            let tag = fnv1a(data.as_bytes());
            if terminal || s.last.as_deref() != Some(tag.as_str()) {
                s.finished = terminal;
                let ev = Event::default()
                    .event(if terminal { "done" } else { "progress" })
                    .id(tag.clone())
                    .data(data);
                s.last = Some(tag);
                return Some((Ok::<_, Infallible>(ev), s));
            }
        }
    });
    Ok(Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response())
}

/// `GET /api/v1/events`: a `study` event (the study as
/// `GET /api/v1/studies/{id}` gives it, without its runs) each time a study
/// changes: created, a run claimed, progressed or ended (its confirmation run
/// too), cancelled, retried. The stream does not end.
pub async fn all(State(st): State<AppState>) -> Response {
    struct S {
        st: AppState,
        rx: broadcast::Receiver<Change>,
        /// Last data sent per study.
        sent: HashMap<String, String>,
        pending: Vec<Event>,
    }
    let init = S {
        rx: st.svc.queue.changes.subscribe(),
        st,
        sent: HashMap::new(),
        pending: Vec::new(),
    };
    let stream = futures_util::stream::unfold(init, |mut s| async move {
        loop {
            if let Some(ev) = s.pending.pop() {
                return Some((Ok::<_, Infallible>(ev), s));
            }
            // the studies that changed (told by the broadcast: always sent,
            // as a change may lie outside the study's summary, such as its
            // confirmation run ending), or on the fallback read every
            // unfinished one (sent only when its summary differs)
            let mut told: Vec<String> = Vec::new();
            let mut polled: Vec<String> = Vec::new();
            match tokio::time::timeout(FALLBACK, s.rx.recv()).await {
                Ok(Ok(Change { study_id: Some(id) })) => told.push(id),
                Ok(Ok(Change { study_id: None })) => continue,
                Ok(Err(RecvError::Closed)) => return None,
                Ok(Err(RecvError::Lagged(_))) | Err(_) => {
                    let (list, _) = s.st.svc.list_studies(200, 0).await.ok()?;
                    polled.extend(
                        list.into_iter()
                            .filter(|v| !v.status.is_terminal() || !s.sent.contains_key(&v.id))
                            .map(|v| v.id),
                    );
                }
            }
            // coalesce a burst (several runs' heartbeats) into one read each
            tokio::time::sleep(Duration::from_millis(100)).await;
            while let Ok(c) = s.rx.try_recv() {
                if let Some(id) = c.study_id {
                    told.push(id);
                }
            }
            told.sort();
            told.dedup();
            polled.retain(|id| told.binary_search(id).is_err());
            for (id, always) in told
                .into_iter()
                .map(|i| (i, true))
                .chain(polled.into_iter().map(|i| (i, false)))
            {
                let Ok(mut v) = s.st.svc.get_study(&id).await else {
                    continue;
                };
                v.runs = None;
                let Ok(data) = serde_json::to_string(&v) else {
                    continue;
                };
                if always || s.sent.get(&id) != Some(&data) {
                    s.sent.insert(id, data.clone());
                    s.pending.push(Event::default().event("study").data(data));
                }
            }
        }
    });
    Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response()
}
