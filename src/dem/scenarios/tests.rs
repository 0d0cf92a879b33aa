//! Tests of the scenario specs: error paths and the shared checks.

use super::*;

#[test]
fn a_wrong_value_is_named_by_its_path() {
    for (json, path) in [
        (r#"{"kind":"pulloff","series_points":2.5}"#, "series_points"),
        (
            r#"{"kind":"rib_drop","ribs":{"tape_mm":[1,"x"]}}"#,
            "ribs.tape_mm[1]",
        ),
        (
            r#"{"kind":"drip_droop","press":{"speed_m_s":"fast"}}"#,
            "press.speed_m_s",
        ),
        (r#"{"kind":"bulk_density","nope":1}"#, "nope"),
        // a contact family's parameter, named by the family's own path
        (
            r#"{"kind":"pulloff","contact_model":{"tangential":{"type":"maxwell_creep","relaxation_time_s":-1}}}"#,
            "contact_model.tangential.relaxation_time_s",
        ),
        (
            r#"{"kind":"drip_droop","contact_model":{"rolling":{"type":"spring_dashpot","stiffness_n_m":-1}}}"#,
            "contact_model.rolling.stiffness_n_m",
        ),
    ] {
        let e = ScenarioSpec::from_json(json).unwrap_err();
        assert_eq!(
            e.field_error().map(|f| f.path.as_str()),
            Some(path),
            "{json}: {e}"
        );
    }
    // an unknown kind and bad JSON are serde's to describe
    for json in [r#"{"kind":"zz"}"#, r#"{"kind":"pulloff","x":NaN}"#, "[1]"] {
        assert!(matches!(
            ScenarioSpec::from_json(json),
            Err(ScenarioError::Parse(_))
        ));
    }
    // what reads well reads the same as before
    let ex = ScenarioSpec::example("rib_drop").unwrap();
    let text = serde_json::to_string(&ex).unwrap();
    assert_eq!(ScenarioSpec::from_json(&text).unwrap(), ex);
}
