//! The HTTP API (axum): JSON under `/api/v1`, problem+json errors that name the
//! field, bearer-token auth on mutating requests, Idempotency-Key on POSTs,
//! body limit, CORS, tracing, `/healthz` `/readyz` `/metrics` and `/openapi.yaml`.
//!
//! Every route is added through [`Routes`], which records (method, path), so
//! the test against `openapi.yaml` sees exactly what the router serves.

mod events;
mod handlers;
pub mod metrics;
pub mod problem;

pub use handlers::fnv1a;

use crate::jobs::Service;
use axum::extract::{Request, State};
use axum::handler::Handler;
use axum::http::{header, HeaderValue, Method, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{delete, get, post};
use axum::Router;
use problem::Problem;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The OpenAPI description served at `/openapi.yaml`.
pub const OPENAPI_YAML: &str = include_str!("../../openapi.yaml");

/// API settings.
#[derive(Debug, Clone)]
pub struct ApiConfig {
    /// Bearer token required on mutating requests (`REMORA_API_TOKEN`).
    pub token: Option<String>,
    /// Largest request body, bytes.
    pub body_limit: usize,
    /// Allowed CORS origins (`*` for any); empty: no CORS headers.
    pub cors_origins: Vec<String>,
}

impl Default for ApiConfig {
    fn default() -> Self {
        ApiConfig {
            token: None,
            body_limit: 1 << 20,
            cors_origins: Vec::new(),
        }
    }
}

#[derive(Clone)]
pub struct AppState {
    pub svc: Arc<Service>,
    pub cfg: Arc<ApiConfig>,
    pub metrics: Arc<metrics::HttpMetrics>,
    pub ready: Arc<AtomicBool>,
}

/// Builds the router while recording each (method, path).
pub struct Routes {
    router: Router<AppState>,
    table: Vec<(&'static str, &'static str)>,
}

macro_rules! verb {
    ($name:ident, $method:literal, $ctor:ident) => {
        fn $name<H, T>(mut self, path: &'static str, h: H) -> Self
        where
            H: Handler<T, AppState>,
            T: 'static,
        {
            self.router = self.router.route(path, $ctor(h));
            self.table.push(($method, path));
            self
        }
    };
}

impl Routes {
    fn new() -> Self {
        Routes {
            router: Router::new(),
            table: Vec::new(),
        }
    }
    verb!(get, "GET", get);
    verb!(post, "POST", post);
    verb!(delete, "DELETE", delete);
}

fn routes() -> Routes {
    use crate::web;
    use handlers as h;
    Routes::new()
        .get("/", web::index)
        .get("/assets/{name}", web::asset)
        .get("/api/v1/templates", web::templates_handler)
        .get("/healthz", h::healthz)
        .get("/readyz", h::readyz)
        .get("/metrics", h::metrics)
        .get("/openapi.yaml", h::openapi)
        .post("/api/v1/studies", h::create_study)
        .get("/api/v1/studies", h::list_studies)
        .get("/api/v1/studies/{id}", h::get_study)
        .delete("/api/v1/studies/{id}", h::cancel_study)
        .post("/api/v1/studies/{id}/retry", h::retry_study)
        .get("/api/v1/studies/{id}/spec", h::study_spec)
        .get("/api/v1/studies/{id}/runs", h::study_runs)
        .get("/api/v1/studies/{id}/runs.csv", h::runs_csv)
        .get("/api/v1/studies/{id}/events", events::study)
        .get("/api/v1/events", events::all)
        .get("/api/v1/studies/{id}/analysis", h::analysis)
        .get("/api/v1/studies/{id}/optimum", h::optimum)
        .get("/api/v1/studies/{id}/comparison", h::comparison)
        .get("/api/v1/studies/{id}/report", h::report)
        .post("/api/v1/simulations", h::create_simulation)
        .get("/api/v1/jobs", h::list_jobs)
        .get("/api/v1/jobs/{id}", h::get_job)
        .delete("/api/v1/jobs/{id}", h::cancel_job)
        .post("/api/v1/jobs/{id}/retry", h::retry_job)
        .get("/api/v1/jobs/{id}/spec", h::job_spec)
        .get("/api/v1/jobs/{id}/result", h::job_result)
        .post("/api/v1/jobs/{id}/result", h::submit_job_result)
        .post("/api/v1/diagnoses", h::create_diagnosis)
        .get("/api/v1/diagnoses/{id}", h::get_diagnosis)
        .delete("/api/v1/diagnoses/{id}", h::cancel_diagnosis)
        .post("/api/v1/recordings", h::create_recordings)
        .get("/api/v1/recordings", h::list_recordings)
        .get("/api/v1/recordings/{id}", h::get_recording)
        .delete("/api/v1/recordings/{id}", h::delete_recording)
        .post("/api/v1/calibrations", h::create_calibration)
        .get("/api/v1/calibrations", h::list_calibrations)
        .get("/api/v1/calibrations/{id}", h::get_calibration)
        .get("/api/v1/calibrations/{id}/report", h::calibration_report)
        .get(
            "/api/v1/calibrations/{id}/report/{file}",
            h::calibration_report_file,
        )
}

/// Every (method, path) the router serves.
pub fn route_table() -> Vec<(&'static str, &'static str)> {
    routes().table
}

/// The application: routes plus middleware.
pub fn app(state: AppState) -> Router {
    let limit = state.cfg.body_limit;
    let mut router = routes()
        .router
        .fallback(|| async { Problem::new(StatusCode::NOT_FOUND, "not-found", "no such route") })
        .layer(axum::extract::DefaultBodyLimit::max(limit))
        .layer(tower_http::limit::RequestBodyLimitLayer::new(limit))
        .layer(middleware::from_fn_with_state(state.clone(), auth))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            metrics::track,
        ))
        .layer(middleware::from_fn(problems))
        .layer(
            // one line per request at info (REMORA_LOG=info), as docs/service.md says
            tower_http::trace::TraceLayer::new_for_http()
                .make_span_with(
                    tower_http::trace::DefaultMakeSpan::new().level(tracing::Level::INFO),
                )
                .on_request(tower_http::trace::DefaultOnRequest::new().level(tracing::Level::DEBUG))
                .on_response(
                    tower_http::trace::DefaultOnResponse::new().level(tracing::Level::INFO),
                ),
        );
    if let Some(cors) = cors_layer(&state.cfg.cors_origins) {
        router = router.layer(cors);
    }
    router.with_state(state)
}

fn cors_layer(origins: &[String]) -> Option<tower_http::cors::CorsLayer> {
    use tower_http::cors::{AllowOrigin, Any, CorsLayer};
    if origins.is_empty() {
        return None;
    }
    let base = CorsLayer::new()
        .allow_methods([Method::GET, Method::POST, Method::DELETE, Method::OPTIONS])
        .allow_headers([
            header::CONTENT_TYPE,
            header::AUTHORIZATION,
            header::HeaderName::from_static("idempotency-key"),
        ])
        .expose_headers([header::LOCATION]);
    Some(if origins.iter().any(|o| o == "*") {
        base.allow_origin(Any)
    } else {
        let list: Vec<HeaderValue> = origins.iter().filter_map(|o| o.parse().ok()).collect();
        base.allow_origin(AllowOrigin::list(list))
    })
}

/// Bearer token on mutating requests when one is configured.
async fn auth(State(st): State<AppState>, req: Request, next: Next) -> Response {
    let Some(token) = st.cfg.token.as_deref() else {
        return next.run(req).await;
    };
    let m = req.method();
    if m == Method::GET || m == Method::HEAD || m == Method::OPTIONS {
        return next.run(req).await;
    }
    let given = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(bearer);
    match given {
        Some(g) if constant_time_eq(g.as_bytes(), token.as_bytes()) => next.run(req).await,
        _ => {
            let mut r = Problem::new(
                StatusCode::UNAUTHORIZED,
                "unauthorized",
                "this request needs `Authorization: Bearer <REMORA_API_TOKEN>`",
            )
            .field("Authorization")
            .into_response();
            r.headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            r
        }
    }
}

/// The credentials of a `Bearer` Authorization value; the scheme name is
/// case-insensitive (RFC 7235 §2.1).
fn bearer(v: &str) -> Option<&str> {
    let (scheme, rest) = v.trim_start().split_once(' ')?;
    scheme
        .eq_ignore_ascii_case("bearer")
        .then(|| rest.trim())
        .filter(|t| !t.is_empty())
}

fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Turns any error response that is not problem+json yet (axum's rejections,
/// 404/405, the body limit's 413) into one, so clients meet one error format.
async fn problems(req: Request, next: Next) -> Response {
    let resp = next.run(req).await;
    let status = resp.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return resp;
    }
    let is_problem = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(problem::CONTENT_TYPE.as_bytes()));
    if is_problem {
        return resp;
    }
    let (parts, body) = resp.into_parts();
    let text = axum::body::to_bytes(body, 64 * 1024)
        .await
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default();
    let (slug, field) = match status {
        StatusCode::PAYLOAD_TOO_LARGE => ("body-too-large", Some("body")),
        StatusCode::METHOD_NOT_ALLOWED => ("method-not-allowed", None),
        StatusCode::NOT_FOUND => ("not-found", None),
        StatusCode::UNSUPPORTED_MEDIA_TYPE => ("unsupported-media-type", Some("Content-Type")),
        _ => ("error", None),
    };
    let detail = if text.trim().is_empty() {
        status.canonical_reason().unwrap_or("error").to_string()
    } else {
        text
    };
    let mut p = Problem::new(status, slug, detail);
    if let Some(f) = field {
        p = p.field(f);
    }
    let mut r = p.into_response();
    for (k, v) in parts.headers.iter() {
        if k != header::CONTENT_TYPE && k != header::CONTENT_LENGTH {
            r.headers_mut().insert(k.clone(), v.clone());
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::bearer;

    #[test]
    fn the_bearer_scheme_is_case_insensitive_and_needs_credentials() {
        assert_eq!(bearer("Bearer abc"), Some("abc"));
        assert_eq!(bearer("bearer abc"), Some("abc"));
        assert_eq!(bearer("BEARER  abc "), Some("abc"));
        assert_eq!(bearer("Basic abc"), None);
        assert_eq!(bearer("Bearer"), None);
        assert_eq!(bearer("Bearer    "), None);
        assert_eq!(bearer("Bearerabc"), None);
    }
}
