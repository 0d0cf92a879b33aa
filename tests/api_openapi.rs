//! `openapi.yaml` describes exactly the routes the router serves.

use std::collections::BTreeSet;

/// (METHOD, path) pairs under `paths:` (two-space path keys, four-space method keys).
fn documented() -> BTreeSet<(String, String)> {
    let text = remora::api::OPENAPI_YAML;
    let mut out = BTreeSet::new();
    let mut in_paths = false;
    let mut path: Option<String> = None;
    for line in text.lines() {
        if !line.starts_with(' ') && !line.trim().is_empty() {
            in_paths = line.trim_end() == "paths:";
            path = None;
            continue;
        }
        if !in_paths {
            continue;
        }
        if let Some(p) = line.strip_prefix("  ").filter(|l| l.starts_with('/')) {
            path = Some(p.trim_end().trim_end_matches(':').to_string());
        } else if let Some(m) = line.strip_prefix("    ").filter(|l| !l.starts_with(' ')) {
            let m = m.trim_end().trim_end_matches(':');
            if ["get", "post", "put", "patch", "delete"].contains(&m) {
                if let Some(p) = &path {
                    out.insert((m.to_ascii_uppercase(), p.clone()));
                }
            }
        }
    }
    out
}

#[test]
fn openapi_lists_exactly_the_routes() {
    let served: BTreeSet<(String, String)> = remora::api::route_table()
        .into_iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    let doc = documented();
    let missing: Vec<_> = served.difference(&doc).collect();
    let extra: Vec<_> = doc.difference(&served).collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "routes not in openapi.yaml: {missing:?}; documented but not served: {extra:?}"
    );
    assert!(served.len() >= 18, "{served:?}");
}

#[test]
fn openapi_schemas_cover_the_study_fields() {
    // the request type is the contract: every field of an example study is documented
    let ex: serde_json::Value =
        serde_json::from_str(include_str!("../examples/pulloff-study.json")).unwrap();
    let y = remora::api::OPENAPI_YAML;
    for k in ex.as_object().unwrap().keys() {
        assert!(
            y.contains(&format!("        {k}:")),
            "Study.{k} is not in openapi.yaml"
        );
    }
    let _: remora::study::StudySpec =
        remora::study::parse_json(include_bytes!("../examples/pulloff-study.json")).unwrap();
}

#[test]
fn the_papers_study_plans_seventeen_rib_drop_runs() {
    let spec: remora::study::StudySpec =
        remora::study::parse_json(include_bytes!("../examples/remora-bbd.json")).unwrap();
    assert_eq!(spec.factors.len(), 3);
    // 12 edge points + 5 centre points, each a valid rib_drop spec
    let plan = spec.plan().expect("the paper's study plans");
    assert_eq!(plan.points.len(), 17);
}

const BEGIN: &str =
    "    # generated from the engine's scenario types (tests/api_openapi.rs; REMORA_BLESS=1 rewrites it)\n";
const END: &str = "    # end of the generated scenario schemas\n";

/// The generated scenario schemas as they sit in openapi.yaml: one entry per
/// schema, pretty JSON (valid YAML flow style) indented to the schemas' level.
fn generated_block() -> String {
    let mut out = String::from(BEGIN);
    for (name, schema) in remora::dem::scenarios::ScenarioSpec::json_schemas() {
        let pretty = yaml11_numbers(&serde_json::to_string_pretty(&schema).unwrap());
        out.push_str(&format!(
            "    {name}: {}\n",
            pretty.replace('\n', "\n      ")
        ));
    }
    out.push_str(END);
    out
}

/// JSON numbers in exponent form as YAML 1.1 (PyYAML, many clients) reads
/// them as numbers: `1e-9` is a string there, `1.0e-9` a float (a mantissa
/// with a dot and a signed exponent).
fn yaml11_numbers(json: &str) -> String {
    let mut out = String::with_capacity(json.len());
    let (mut in_str, mut escaped) = (false, false);
    let mut chars = json.chars().peekable();
    while let Some(c) = chars.next() {
        if in_str {
            out.push(c);
            match (escaped, c) {
                (true, _) => escaped = false,
                (false, '\\') => escaped = true,
                (false, '"') => in_str = false,
                _ => {}
            }
            continue;
        }
        if c == '"' {
            in_str = true;
            out.push(c);
            continue;
        }
        if c == '-' || c.is_ascii_digit() {
            let mut tok = String::from(c);
            while let Some(&d) = chars.peek() {
                if d.is_ascii_digit() || "+-.eE".contains(d) {
                    tok.push(d);
                    chars.next();
                } else {
                    break;
                }
            }
            match tok.find(['e', 'E']) {
                Some(i) => {
                    let (m, e) = (&tok[..i], &tok[i + 1..]);
                    let m = if m.contains('.') {
                        m.to_string()
                    } else {
                        format!("{m}.0")
                    };
                    let e = if e.starts_with(['+', '-']) {
                        e.to_string()
                    } else {
                        format!("+{e}")
                    };
                    out.push_str(&format!("{m}e{e}"));
                }
                None => out.push_str(&tok),
            }
            continue;
        }
        out.push(c);
    }
    out
}

#[test]
fn exponents_are_written_so_yaml_11_reads_numbers() {
    assert_eq!(
        yaml11_numbers(r#"{"a": 1e-9, "b": 1e12, "c": 2.5e-3, "d": -7, "e": "1e5", "f": 0.5}"#),
        r#"{"a": 1.0e-9, "b": 1.0e+12, "c": 2.5e-3, "d": -7, "e": "1e5", "f": 0.5}"#
    );
}

#[test]
fn the_scenario_schemas_are_generated_from_the_engines_types() {
    let want = generated_block();
    let text = remora::api::OPENAPI_YAML;
    let a = text
        .find(BEGIN)
        .expect("the generated block's first line in openapi.yaml");
    let b = text
        .find(END)
        .expect("the generated block's last line in openapi.yaml")
        + END.len();
    if std::env::var_os("REMORA_BLESS").is_some() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml");
        std::fs::write(path, format!("{}{want}{}", &text[..a], &text[b..])).unwrap();
        return;
    }
    assert!(
        text[a..b] == want,
        "openapi.yaml's scenario schemas are not the engine's: regenerate them with \
         `REMORA_BLESS=1 cargo test --release --test api_openapi`"
    );
    // no hand-written schema has a generated one's name (YAML would keep one)
    let outside = format!("{}{}", &text[..a], &text[b..]);
    for name in remora::dem::scenarios::ScenarioSpec::json_schemas().keys() {
        assert!(!outside.contains(&format!("\n    {name}:")), "{name} twice");
    }
}

#[test]
fn the_scenario_schema_names_every_kind_and_refuses_unknown_keys() {
    let schemas = remora::dem::scenarios::ScenarioSpec::json_schemas();
    let text = serde_json::to_string(&schemas).unwrap();
    for ex in remora::dem::scenarios::ScenarioSpec::examples() {
        assert!(
            text.contains(&format!("\"{}\"", ex.kind())),
            "{}",
            ex.kind()
        );
        // every key an example writes is a property of the schema
        for k in serde_json::to_value(&ex)
            .unwrap()
            .as_object()
            .unwrap()
            .keys()
        {
            assert!(text.contains(&format!("\"{k}\":")), "{}.{k}", ex.kind());
        }
    }
    assert!(text.contains("\"additionalProperties\":false"), "{text}");
}
