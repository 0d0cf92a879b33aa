//! The web dashboard: a page and its assets (this folder), compiled into
//! the binary (no CDN, no build step), and the templates its form starts
//! from. The page talks only to the public REST API; `crate::api` routes
//! `/`, `/assets/{name}` and `/api/v1/templates` here.

use crate::api::problem::Problem;
use crate::dem::scenarios::ScenarioSpec;
use axum::extract::Path;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::{json, Value};

/// The dashboard's files: (name, content type, bytes).
const ASSETS: &[(&str, &str, &[u8])] = &[
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_bytes!("app.js"),
    ),
    (
        "app.css",
        "text/css; charset=utf-8",
        include_bytes!("app.css"),
    ),
    (
        // Plotly.js 4.3.1, `plotly.js-dist-min` from the npm registry (MIT,
        // src/web/vendor/LICENSE-plotly.js.txt)
        "plotly.min.js",
        "text/javascript; charset=utf-8",
        include_bytes!("vendor/plotly-4.3.1.min.js"),
    ),
    (
        "LICENSE-plotly.js.txt",
        "text/plain; charset=utf-8",
        include_bytes!("vendor/LICENSE-plotly.js.txt"),
    ),
];

const INDEX: &str = include_str!("index.html");

/// The example studies the form offers as templates: (file, JSON).
const STUDY_TEMPLATES: &[(&str, &str)] = &[
    (
        "pulloff-study.json",
        include_str!("../../examples/pulloff-study.json"),
    ),
    (
        "remora-bbd.json",
        include_str!("../../examples/remora-bbd.json"),
    ),
];

/// `GET /`: the dashboard.
pub async fn index() -> Response {
    let mut r = (StatusCode::OK, INDEX).into_response();
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/html; charset=utf-8"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    r
}

/// `GET /assets/{name}`: one of the dashboard's files.
pub async fn asset(Path(name): Path<String>) -> Result<Response, Problem> {
    let Some((_, ctype, bytes)) = ASSETS.iter().find(|(n, _, _)| *n == name) else {
        return Err(Problem::new(
            StatusCode::NOT_FOUND,
            "not-found",
            format!("no asset `{name}`"),
        )
        .field("name"));
    };
    let mut r = (StatusCode::OK, *bytes).into_response();
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(ctype));
    // revalidated by ETag: a new binary serves new assets at once
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    if let Ok(v) = HeaderValue::from_str(&format!("\"{}\"", crate::api::fnv1a(bytes))) {
        h.insert(header::ETAG, v);
    }
    Ok(r)
}

/// The example studies and every scenario kind's default spec.
pub fn templates() -> Value {
    let studies: Vec<Value> = STUDY_TEMPLATES
        .iter()
        .filter_map(|(file, text)| {
            let spec: Value = serde_json::from_str(text).ok()?;
            Some(json!({"file": file, "name": spec.get("name").cloned().unwrap_or(Value::Null), "spec": spec}))
        })
        .collect();
    let scenarios: Vec<Value> = ScenarioSpec::examples()
        .iter()
        .map(|s| json!({"kind": s.kind(), "spec": serde_json::to_value(s).unwrap_or(Value::Null)}))
        .collect();
    json!({"studies": studies, "scenarios": scenarios})
}

/// `GET /api/v1/templates`.
pub async fn templates_handler() -> Response {
    let mut r = (StatusCode::OK, templates().to_string()).into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_study_template_is_a_valid_study() {
        let t = templates();
        let studies = t["studies"].as_array().unwrap();
        assert_eq!(studies.len(), STUDY_TEMPLATES.len());
        for s in studies {
            let spec: crate::study::StudySpec = serde_json::from_value(s["spec"].clone()).unwrap();
            spec.plan_within(&Default::default())
                .unwrap_or_else(|e| panic!("{}: {e}", s["file"]));
        }
    }

    #[test]
    fn the_page_loads_only_embedded_assets() {
        // no CDN: every script and stylesheet the page loads is served here
        let mut n = 0;
        for (i, line) in INDEX.lines().enumerate() {
            let url = if let Some(rest) = line.split("<script src=\"").nth(1) {
                rest
            } else if line.contains("rel=\"stylesheet\"") {
                line.split("href=\"").nth(1).unwrap_or_default()
            } else {
                continue;
            };
            let url = &url[..url.find('"').unwrap()];
            let name = url
                .strip_prefix("/assets/")
                .unwrap_or_else(|| panic!("line {}: {url} is not an embedded asset", i + 1));
            assert!(ASSETS.iter().any(|(a, _, _)| *a == name), "{name}");
            n += 1;
        }
        assert_eq!(n, 3, "app.css, plotly.min.js, app.js");
    }
}
