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
            // the database's and the server's own error text stay in the
            // server's log: they can name tables, files and queries
            ServiceError::Db(err) => {
                tracing::error!("database: {err}");
                Problem::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "storage",
                    "the database could not complete the request (the cause is in the server's log)",
                )
            }
            ServiceError::Internal(m) => {
                tracing::error!("internal: {m}");
                Problem::new(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "internal",
                    "an internal error (the cause is in the server's log)",
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn storage_and_internal_errors_keep_their_text_out_of_the_answer() {
        let db = Problem::from(ServiceError::Db(sqlx::Error::Protocol(
            "no such table: jobs_secret at /srv/remora.db".into(),
        )));
        assert_eq!(db.status, 503);
        assert!(
            !db.detail.contains("jobs_secret") && !db.detail.contains("/srv"),
            "{}",
            db.detail
        );
        let internal = Problem::from(ServiceError::Internal("stored JSON: line 3".into()));
        assert_eq!(internal.status, 500);
        assert!(
            !internal.detail.contains("stored JSON"),
            "{}",
            internal.detail
        );
        // a client's own mistake is still explained to it
        let bad = Problem::from(ServiceError::Conflict("run 3 is running".into()));
        assert!(bad.detail.contains("run 3"));
    }
}
