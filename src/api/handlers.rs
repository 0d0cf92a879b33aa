//! Route handlers: parse the request (errors name the field), call the service,
//! answer JSON.

use super::problem::Problem;
use super::AppState;
use crate::jobs::ServiceError;
use crate::store::IdemBegin;
use crate::study::{self, FieldError, StudySpec};
use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::atomic::Ordering;

type Answer = Result<Response, Problem>;

fn json_response(status: StatusCode, body: String) -> Response {
    let mut r = (status, body).into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    r
}

fn ok_json(v: &impl serde::Serialize) -> Answer {
    Ok(json_response(
        StatusCode::OK,
        serde_json::to_string(v)
            .map_err(|e| Problem::from(ServiceError::Internal(e.to_string())))?,
    ))
}

pub async fn healthz() -> Response {
    json_response(StatusCode::OK, r#"{"status":"ok"}"#.into())
}

pub async fn readyz(State(st): State<AppState>) -> Answer {
    if !st.ready.load(Ordering::Relaxed) {
        return Err(Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "not-ready",
            "workers not started",
        ));
    }
    st.svc.store.ping().await.map_err(|e| {
        Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "not-ready",
            format!("database: {e}"),
        )
    })?;
    Ok(json_response(
        StatusCode::OK,
        r#"{"status":"ready"}"#.into(),
    ))
}

pub async fn metrics(State(st): State<AppState>) -> Response {
    let mut r = super::metrics::render(&st).await.into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/plain; version=0.0.4; charset=utf-8"),
    );
    r
}

pub async fn openapi() -> Response {
    let mut r = super::OPENAPI_YAML.into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/yaml"),
    );
    r
}

fn check_json_content_type(headers: &HeaderMap) -> Result<(), Problem> {
    match headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    {
        None => Ok(()),
        Some(ct) if ct.trim_start().starts_with("application/json") || ct.contains("+json") => {
            Ok(())
        }
        Some(ct) => Err(Problem::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported-media-type",
            format!("expected application/json, got {ct}"),
        )
        .field("Content-Type")),
    }
}

/// The fingerprint of an idempotent request's body: `sha256:` and 64 hex
/// digits (a key reused with another body is refused, so two bodies must not
/// share one).
pub fn request_hash(body: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    let d = Sha256::digest(body);
    let mut s = String::with_capacity(7 + 64);
    s.push_str("sha256:");
    for b in d {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// FNV-1a of `bytes` as 16 hex digits (event ids, asset ETags: tags, not
/// fingerprints; [`request_hash`] is the one for request bodies).
pub fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// Runs a creating POST under the Idempotency-Key, if given: the first answer is
/// stored and replayed for the same key and body; another body is refused (422).
async fn idempotent<F, Fut>(
    st: &AppState,
    headers: &HeaderMap,
    route: &str,
    body: &[u8],
    f: F,
) -> Answer
where
    F: FnOnce() -> Fut,
    Fut: std::future::Future<Output = Result<(String, String), Problem>>,
{
    let key = match headers.get("idempotency-key") {
        None => None,
        Some(v) => match v.to_str() {
            Ok(k) if !k.is_empty() && k.len() <= 255 => Some(k.to_string()),
            _ => {
                return Err(Problem::new(
                    StatusCode::BAD_REQUEST,
                    "invalid-header",
                    "Idempotency-Key must be 1 to 255 visible ASCII characters",
                )
                .field("Idempotency-Key"))
            }
        },
    };
    let created = |location: String, body: String| {
        let mut r = json_response(StatusCode::CREATED, body);
        if let Ok(v) = HeaderValue::from_str(&location) {
            r.headers_mut().insert(header::LOCATION, v);
        }
        r
    };
    let Some(key) = key else {
        let (loc, body) = f().await?;
        return Ok(created(loc, body));
    };
    let store = &st.svc.store;
    let hash = request_hash(body);
    // keys stored before the SHA-256 fingerprint carry the FNV-1a one
    let legacy = fnv1a(body);
    match store
        .idempotency_begin(&key, route, &hash, Some(&legacy))
        .await
        .map_err(ServiceError::from)?
    {
        IdemBegin::New => match f().await {
            Ok((loc, body)) => {
                store
                    .idempotency_finish(&key, route, 201, Some(&loc), &body)
                    .await
                    .map_err(ServiceError::from)?;
                Ok(created(loc, body))
            }
            Err(p) => {
                let _ = store.idempotency_abort(&key, route).await;
                Err(p)
            }
        },
        IdemBegin::Replay {
            status,
            location,
            body,
        } => {
            let mut r = json_response(StatusCode::from_u16(status).unwrap_or(StatusCode::OK), body);
            if let Some(v) = location.and_then(|l| HeaderValue::from_str(&l).ok()) {
                r.headers_mut().insert(header::LOCATION, v);
            }
            r.headers_mut()
                .insert("idempotent-replayed", HeaderValue::from_static("true"));
            Ok(r)
        }
        IdemBegin::InProgress => Err(Problem::new(
            StatusCode::CONFLICT,
            "idempotency-in-progress",
            "a request with this Idempotency-Key is still being processed",
        )
        .field("Idempotency-Key")),
        IdemBegin::Mismatch => Err(Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "idempotency-key-reused",
            "this Idempotency-Key was used with a different request body",
        )
        .field("Idempotency-Key")),
    }
}

/// A body of nothing but whitespace is a 400 on `body`.
fn refuse_empty(body: &[u8]) -> Result<(), Problem> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Err(Problem::new(
            StatusCode::BAD_REQUEST,
            "malformed-json",
            "the body is empty",
        )
        .field("body"));
    }
    Ok(())
}

/// A refused body: 400 when it is not JSON at all, else 422 on the field.
fn body_problem(body: &[u8], detail: String, field: String) -> Problem {
    let syntax = serde_json::from_slice::<serde::de::IgnoredAny>(body).is_err();
    let (status, slug) = if syntax {
        (StatusCode::BAD_REQUEST, "malformed-json")
    } else {
        (StatusCode::UNPROCESSABLE_ENTITY, "invalid-field")
    };
    Problem::new(status, slug, detail).field(field)
}

fn parse_body<T: serde::de::DeserializeOwned>(body: &[u8]) -> Result<T, Problem> {
    refuse_empty(body)?;
    study::parse_json(body).map_err(|e| body_problem(body, e.to_string(), e.path))
}

pub async fn create_study(State(st): State<AppState>, headers: HeaderMap, body: Bytes) -> Answer {
    check_json_content_type(&headers)?;
    idempotent(&st, &headers, "POST /api/v1/studies", &body, || async {
        let spec: StudySpec = parse_body(&body)?;
        let id = st.svc.create_study(spec).await?;
        Ok((
            format!("/api/v1/studies/{id}"),
            json!({ "id": id }).to_string(),
        ))
    })
    .await
}

pub async fn create_simulation(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Bytes,
) -> Answer {
    check_json_content_type(&headers)?;
    idempotent(&st, &headers, "POST /api/v1/simulations", &body, || async {
        let v: Value = parse_body(&body)?;
        // either the scenario itself or {"scenario": {...}}
        let scenario = match v.get("scenario") {
            Some(s) if v.as_object().is_some_and(|o| o.len() == 1) => s.clone(),
            _ => v,
        };
        let id = st.svc.create_simulation(scenario).await?;
        Ok((
            format!("/api/v1/jobs/{id}"),
            json!({ "id": id }).to_string(),
        ))
    })
    .await
}

/// Imports one recording or an array (`remora.recording/1`), or one CSV series
/// in an envelope (`{"csv", "id", "scenario"}` or `{"csv", "recording"}`):
/// every field is validated before anything is stored, and a refused import
/// stores nothing.
pub async fn create_recordings(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Bytes,
) -> Answer {
    check_json_content_type(&headers)?;
    idempotent(&st, &headers, "POST /api/v1/recordings", &body, || async {
        refuse_empty(&body)?;
        let text = std::str::from_utf8(&body).map_err(|_| {
            Problem::new(
                StatusCode::BAD_REQUEST,
                "malformed-json",
                "the body is not UTF-8",
            )
            .field("body")
        })?;
        let recs = crate::calib::recordings::parse_body(text).map_err(|e| {
            let field = if e.path.is_empty() {
                "body".to_string()
            } else {
                e.path.clone()
            };
            body_problem(&body, e.to_string(), field)
        })?;
        let stored = st.svc.import_recordings(&recs).await?;
        let location = match recs.as_slice() {
            [one] => format!("/api/v1/recordings/{}", one.id),
            _ => "/api/v1/recordings".to_string(),
        };
        Ok((location, json!({ "recordings": stored }).to_string()))
    })
    .await
}

pub async fn list_recordings(
    State(st): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
) -> Answer {
    let p = page(&q)?;
    let kind = q.get("kind").map(String::as_str).filter(|k| !k.is_empty());
    if let Some(k) = kind {
        if !crate::calib::recordings::KINDS.contains(&k) {
            return Err(Problem::new(
                StatusCode::BAD_REQUEST,
                "invalid-query",
                format!(
                    "`kind` must be one of {} (got `{k}`)",
                    crate::calib::recordings::KINDS.join(", ")
                ),
            )
            .field("kind"));
        }
    }
    let (items, total) = st.svc.list_recordings(kind, p.limit, p.offset).await?;
    let extra = kind.map(|k| format!("&kind={k}")).unwrap_or_default();
    ok_json(&paged(
        "/api/v1/recordings",
        json!(items),
        &p,
        total,
        &extra,
    ))
}

pub async fn get_recording(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.get_recording(&id).await?)
}

pub async fn delete_recording(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    st.svc.delete_recording(&id).await?;
    Ok(StatusCode::NO_CONTENT.into_response())
}

struct Page {
    limit: i64,
    offset: i64,
}

fn page(q: &HashMap<String, String>) -> Result<Page, Problem> {
    let int = |name: &str, default: i64, lo: i64, hi: i64| -> Result<i64, Problem> {
        match q.get(name) {
            None => Ok(default),
            Some(s) => match s.parse::<i64>() {
                Ok(v) if (lo..=hi).contains(&v) => Ok(v),
                _ => Err(Problem::new(
                    StatusCode::BAD_REQUEST,
                    "invalid-query",
                    format!("`{name}` must be an integer from {lo} to {hi} (got `{s}`)"),
                )
                .field(name)),
            },
        }
    };
    Ok(Page {
        limit: int("limit", 50, 1, 1000)?,
        offset: int("offset", 0, 0, i64::MAX)?,
    })
}

fn paged(path: &str, items: Value, p: &Page, total: i64, extra: &str) -> Value {
    let next = (p.offset + p.limit < total).then(|| {
        format!(
            "{path}?limit={}&offset={}{extra}",
            p.limit,
            p.offset + p.limit
        )
    });
    json!({"items": items, "limit": p.limit, "offset": p.offset, "total": total, "next": next})
}

/// The `status` query parameter, checked.
fn status_param(q: &HashMap<String, String>) -> Result<Option<crate::status::Status>, Problem> {
    match q.get("status") {
        None => Ok(None),
        Some(s) => s.parse().map(Some).map_err(|_| {
            Problem::new(
                StatusCode::BAD_REQUEST,
                "invalid-query",
                format!(
                    "`status` must be queued, running, succeeded, failed or cancelled (got `{s}`)"
                ),
            )
            .field("status")
        }),
    }
}

/// Percent-encodes a query value (RFC 3986 unreserved characters kept).
fn query_value(v: &str) -> String {
    v.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

pub async fn list_studies(
    State(st): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
) -> Answer {
    let p = page(&q)?;
    let status = status_param(&q)?;
    let name = q.get("name").map(String::as_str).filter(|n| !n.is_empty());
    let (items, total) = st.svc.find_studies(p.limit, p.offset, status, name).await?;
    let mut extra = String::new();
    if let Some(s) = status {
        extra.push_str(&format!("&status={s}"));
    }
    if let Some(n) = name {
        extra.push_str(&format!("&name={}", query_value(n)));
    }
    ok_json(&paged("/api/v1/studies", json!(items), &p, total, &extra))
}

/// The study's definition as stored (the posted JSON, defaults filled in).
pub async fn study_spec(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.study_spec(&id).await?)
}

pub async fn get_study(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.get_study(&id).await?)
}

/// Cancels the study; with `?purge=true` deletes it and everything it ran (204).
pub async fn cancel_study(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<HashMap<String, String>>,
) -> Answer {
    match q.get("purge").map(String::as_str) {
        None | Some("false") => ok_json(&st.svc.cancel_study(&id).await?),
        Some("true") => {
            st.svc.purge_study(&id).await?;
            Ok(StatusCode::NO_CONTENT.into_response())
        }
        Some(other) => Err(Problem::new(
            StatusCode::BAD_REQUEST,
            "invalid-query",
            format!("`purge` must be true or false (got `{other}`)"),
        )
        .field("purge")),
    }
}

/// Re-queues the study's failed runs (and its failed confirmation run) with
/// fresh attempts; 409 when none failed.
pub async fn retry_study(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.retry_study(&id).await?)
}

pub async fn study_runs(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<HashMap<String, String>>,
) -> Answer {
    let p = page(&q)?;
    let s = st.svc.get_study(&id).await?;
    let runs = s.runs.unwrap_or_default();
    let total = runs.len() as i64;
    let items: Vec<_> = runs
        .into_iter()
        .skip(p.offset as usize)
        .take(p.limit as usize)
        .collect();
    ok_json(&paged(
        &format!("/api/v1/studies/{id}/runs"),
        json!(items),
        &p,
        total,
        "",
    ))
}

pub async fn runs_csv(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    let csv = st.svc.runs_csv(&id).await?;
    let mut r = csv.into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/csv; charset=utf-8"),
    );
    Ok(r)
}

pub async fn analysis(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<HashMap<String, String>>,
) -> Answer {
    let model = match q.get("model") {
        None => None,
        Some(m) => Some(crate::doe::ModelSpec::parse(m).map_err(|e| {
            Problem::new(StatusCode::BAD_REQUEST, "invalid-query", e.to_string()).field("model")
        })?),
    };
    let reduce = match q.get("reduce") {
        None => None,
        Some(s) => match s.parse::<f64>() {
            Ok(a) if a > 0.0 && a < 1.0 => Some(a),
            _ => {
                return Err(Problem::new(
                    StatusCode::BAD_REQUEST,
                    "invalid-query",
                    format!("`reduce` must be an alpha to exit in (0, 1) (got `{s}`)"),
                )
                .field("reduce"))
            }
        },
    };
    let partial = match q.get("partial").map(String::as_str) {
        None | Some("false") => false,
        Some("true") => true,
        Some(other) => {
            return Err(Problem::new(
                StatusCode::BAD_REQUEST,
                "invalid-query",
                format!("`partial` must be true or false (got `{other}`)"),
            )
            .field("partial"))
        }
    };
    let body = st
        .svc
        .analysis(
            &id,
            q.get("response").map(String::as_str),
            model,
            reduce,
            partial,
        )
        .await
        .map_err(|e| match e {
            // a model the data cannot support is a bad query, not a bad study
            ServiceError::Invalid(f) if f.path == "model" || f.path == "response" => {
                Problem::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid-query", f.reason)
                    .field(f.path)
            }
            other => other.into(),
        })?;
    Ok(json_response(StatusCode::OK, body))
}

/// The study's text report (`remora study run`'s), as text/plain.
pub async fn report(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    let text = st.svc.report(&id).await?;
    let mut r = (StatusCode::OK, text).into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/plain; charset=utf-8"),
    );
    Ok(r)
}

pub async fn optimum(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.optimum(&id).await?)
}

/// The optimum against the baseline over replicate seeds (queued with the
/// confirmation run; the statistics once every replicate has run).
pub async fn comparison(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.comparison(&id).await?)
}

pub async fn list_jobs(
    State(st): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
) -> Answer {
    let p = page(&q)?;
    let status = status_param(&q)?;
    let study = q.get("study_id").map(String::as_str);
    let (items, total) = st
        .svc
        .store
        .list_jobs(status, study, p.limit, p.offset)
        .await
        .map_err(ServiceError::from)?;
    let mut extra = String::new();
    if let Some(s) = status {
        extra.push_str(&format!("&status={s}"));
    }
    if let Some(s) = study {
        extra.push_str(&format!("&study_id={}", query_value(s)));
    }
    let items: Vec<Value> = items.iter().map(job_json).collect();
    ok_json(&paged("/api/v1/jobs", json!(items), &p, total, &extra))
}

fn job_json(j: &crate::store::JobRow) -> Value {
    let mut v = serde_json::to_value(j).unwrap_or_default();
    if let Some(o) = v.as_object_mut() {
        if let Some(s) = o.remove("state") {
            o.insert("status".into(), s);
        }
    }
    v
}

pub async fn get_job(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&job_json(&st.svc.get_job(&id).await?))
}

pub async fn cancel_job(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&job_json(&st.svc.cancel_job(&id).await?))
}

/// Re-queues a failed job with fresh attempts; 409 unless it failed.
pub async fn retry_job(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&job_json(&st.svc.retry_job(&id).await?))
}

/// The scenario spec the job runs.
pub async fn job_spec(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.job_spec(&id).await?)
}

/// Stores a run computed elsewhere (`remora import lammps --json`) as a
/// queued job's result; its study goes on as if a worker had run it.
pub async fn submit_job_result(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
    body: Bytes,
) -> Answer {
    check_json_content_type(&headers)?;
    ok_json(&job_json(&st.svc.submit_result(&id, &body).await?))
}

pub async fn job_result(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.job_result(&id).await?)
}

/// Server-sent events: `progress` whenever the study's state changes, then `done`.
///
/// Each event's `id` is a hash of the state it carries (every event is a whole
/// snapshot), so a client that reconnects with `Last-Event-ID` gets nothing
/// until the state changes from the one it saw last.
impl From<FieldError> for Problem {
    fn from(e: FieldError) -> Problem {
        Problem::invalid(&e)
    }
}

/// Starts a calibration (a job with progress, like a study): the request is
/// checked whole first (the recordings, the free parameters, the flow's
/// options, the first wave against the job limits); a refused one stores
/// nothing.
pub async fn create_calibration(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Bytes,
) -> Answer {
    check_json_content_type(&headers)?;
    idempotent(
        &st,
        &headers,
        "POST /api/v1/calibrations",
        &body,
        || async {
            let req: crate::jobs::service::CalibrationRequest = parse_body(&body)?;
            let id = st.svc.create_calibration(req).await?;
            Ok((
                format!("/api/v1/calibrations/{id}"),
                json!({ "id": id }).to_string(),
            ))
        },
    )
    .await
}

pub async fn create_diagnosis(
    State(st): State<AppState>,
    headers: HeaderMap,
    body: Bytes,
) -> Answer {
    check_json_content_type(&headers)?;
    idempotent(&st, &headers, "POST /api/v1/diagnoses", &body, || async {
        let req: crate::jobs::service::DiagnosisRequest = parse_body(&body)?;
        let id = st.svc.create_diagnosis(req).await?;
        Ok((
            format!("/api/v1/diagnoses/{id}"),
            json!({ "id": id }).to_string(),
        ))
    })
    .await
}

pub async fn get_diagnosis(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.get_diagnosis(&id).await?)
}

pub async fn cancel_diagnosis(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.cancel_diagnosis(&id).await?)
}

pub async fn list_calibrations(
    State(st): State<AppState>,
    Query(q): Query<HashMap<String, String>>,
) -> Answer {
    let p = page(&q)?;
    let (items, total) = st.svc.list_calibrations(p.limit, p.offset).await?;
    ok_json(&paged("/api/v1/calibrations", json!(items), &p, total, ""))
}

pub async fn get_calibration(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    ok_json(&st.svc.get_calibration(&id).await?)
}

/// The names of a finished calibration's report files.
pub async fn calibration_report(State(st): State<AppState>, Path(id): Path<String>) -> Answer {
    let files = st.svc.calibration_report_files(&id).await?;
    let names: Vec<String> = files.into_iter().map(|(n, _)| n).collect();
    ok_json(&serde_json::json!({ "files": names }))
}

/// One file of a finished calibration's report: `report.md` (Markdown) or
/// one of its SVG plots.
pub async fn calibration_report_file(
    State(st): State<AppState>,
    Path((id, file)): Path<(String, String)>,
) -> Answer {
    let files = st.svc.calibration_report_files(&id).await?;
    let Some((name, text)) = files.into_iter().find(|(n, _)| *n == file) else {
        return Err(
            ServiceError::NotFound(format!("report file `{file}` of calibration {id}")).into(),
        );
    };
    let kind = if name.ends_with(".svg") {
        "image/svg+xml"
    } else {
        "text/markdown; charset=utf-8"
    };
    let mut r = (StatusCode::OK, text).into_response();
    r.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(kind));
    Ok(r)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_request_fingerprint_is_sha_256() {
        // FIPS 180-2's "abc" vector
        assert_eq!(
            super::request_hash(b"abc"),
            "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_ne!(super::request_hash(b"{}"), super::request_hash(b"{ }"));
    }
}
