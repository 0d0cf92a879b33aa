//! RFC 9457 problem details (`application/problem+json`), naming the field.

use crate::jobs::ServiceError;
use crate::study::FieldError;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

pub const CONTENT_TYPE: &str = "application/problem+json";

#[derive(Debug, Clone, Serialize)]
pub struct Problem {
    #[serde(rename = "type")]
    pub kind: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    /// The offending field (a JSON path into the request, or a query parameter).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl Problem {
    pub fn new(status: StatusCode, slug: &str, detail: impl Into<String>) -> Problem {
        Problem {
            kind: format!("urn:remora:problem:{slug}"),
            title: status.canonical_reason().unwrap_or("Error").to_string(),
            status: status.as_u16(),
            detail: detail.into(),
            field: None,
        }
    }

    pub fn field(mut self, f: impl Into<String>) -> Problem {
        self.field = Some(f.into());
        self
    }

    pub fn invalid(e: &FieldError) -> Problem {
        Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid-field",
            e.to_string(),
        )
        .field(e.path.clone())
    }

    pub fn not_found(what: impl Into<String>) -> Problem {
        Problem::new(StatusCode::NOT_FOUND, "not-found", what).field("id")
    }
}

impl IntoResponse for Problem {
    fn into_response(self) -> Response {
        let status = StatusCode::from_u16(self.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
        let body = serde_json::to_string(&self).unwrap_or_default();
        let mut r = (status, body).into_response();
        r.headers_mut()
            .insert(header::CONTENT_TYPE, HeaderValue::from_static(CONTENT_TYPE));
        r
    }
}

impl From<ServiceError> for Problem {
    fn from(e: ServiceError) -> Problem {
        match &e {
            ServiceError::NotFound(w) => Problem::not_found(w.clone()),
            ServiceError::Invalid(f) => Problem::invalid(f),
            ServiceError::Conflict(m) => Problem::new(StatusCode::CONFLICT, "conflict", m.clone()),
            ServiceError::Busy(m) => {
                Problem::new(StatusCode::TOO_MANY_REQUESTS, "queue-full", m.clone())
            }
            ServiceError::Db(err) => {
                tracing::error!("database: {err}");
                Problem::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "storage",
                    format!("storage error: {err}"),
                )
            }
            ServiceError::Internal(m) => {
                tracing::error!("internal: {m}");
                Problem::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", m.clone())
            }
        }
    }
}
