//! Parameters by name: the one path syntax shared by study factors,
//! `simulate --sweep` and calibration's free parameters.
//!
//! - `pair.A/B.FIELD`: a pair interaction of the scenario's material set
//!   (`pair.polymer/galvanized_steel.jkr_surface_energy_j_m2`,
//!   `pair.polymer/polymer.static_friction`); the pair is unordered;
//!   FIELD is one of [`PAIR_FIELDS`].
//! - `material.M.FIELD`: a material of the set
//!   (`material.polymer.shear_modulus_pa`); FIELD is one of [`MATERIAL_FIELDS`].
//! - anything else: a dotted key of the scenario spec (`particle_radius_mm`,
//!   `ribs.strip_depth_mm`).
//!
//! Setting a `pair.` or `material.` parameter writes the scenario's material
//! set inline (a named set is first expanded to its values), so the spec that
//! runs, and the manifest it leaves, carry the value used.

use crate::dem::materials::MaterialSet;
use crate::dem::scenarios::ScenarioSpec;
use serde_json::Value;

/// The numeric fields of a pair interaction a parameter may name.
pub const PAIR_FIELDS: [&str; 4] = [
    "restitution",
    "static_friction",
    "rolling_friction",
    "jkr_surface_energy_j_m2",
];

/// The numeric fields of a material a parameter may name.
pub const MATERIAL_FIELDS: [&str; 3] = ["density_kg_m3", "poisson_ratio", "shear_modulus_pa"];

/// A parameter name, read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Param {
    /// `pair.A/B.FIELD`
    Pair {
        a: String,
        b: String,
        field: &'static str,
    },
    /// `material.M.FIELD`
    Material { name: String, field: &'static str },
    /// A dotted key of the scenario spec.
    Scenario(String),
}

impl Param {
    /// Reads a name; the error says what the name should look like.
    pub fn parse(name: &str) -> Result<Param, String> {
        let name = name.trim();
        if name.is_empty() {
            return Err("a parameter name is empty".into());
        }
        if let Some(rest) = name.strip_prefix("pair.") {
            let (pair, field) = rest.split_once('.').ok_or_else(|| {
                format!(
                    "`{name}`: a pair parameter reads pair.A/B.FIELD (FIELD: {})",
                    PAIR_FIELDS.join(", ")
                )
            })?;
            let (a, b) = pair.split_once('/').ok_or_else(|| {
                format!("`{name}`: the pair is written A/B, two material names (pair.polymer/polymer.static_friction)")
            })?;
            let field = pick(field, &PAIR_FIELDS).ok_or_else(|| {
                format!(
                    "`{name}`: `{field}` is not a pair field; they are: {}",
                    PAIR_FIELDS.join(", ")
                )
            })?;
            if a.is_empty() || b.is_empty() {
                return Err(format!("`{name}`: a material name is empty"));
            }
            return Ok(Param::Pair {
                a: a.into(),
                b: b.into(),
                field,
            });
        }
        if let Some(rest) = name.strip_prefix("material.") {
            let (m, field) = rest.split_once('.').ok_or_else(|| {
                format!(
                    "`{name}`: a material parameter reads material.M.FIELD (FIELD: {})",
                    MATERIAL_FIELDS.join(", ")
                )
            })?;
            let field = pick(field, &MATERIAL_FIELDS).ok_or_else(|| {
                format!(
                    "`{name}`: `{field}` is not a material field; they are: {}",
                    MATERIAL_FIELDS.join(", ")
                )
            })?;
            if m.is_empty() {
                return Err(format!("`{name}`: the material name is empty"));
            }
            return Ok(Param::Material {
                name: m.into(),
                field,
            });
        }
        if name.split('.').any(str::is_empty) {
            return Err(format!("`{name}`: an empty segment in the dotted key"));
        }
        Ok(Param::Scenario(name.to_string()))
    }
}

fn pick(field: &str, list: &[&'static str]) -> Option<&'static str> {
    list.iter().copied().find(|f| *f == field)
}

/// Writes the number `v` at the parameter `name` of a JSON scenario spec:
/// the one patcher behind study factors, `simulate --sweep` and calibration.
/// A dotted scenario key makes the objects missing on its way and refuses to
/// replace a value that is not a number; a `pair.`/`material.` name writes
/// the material set inline and refuses a material or pair the set lacks,
/// naming those it has.
pub fn set_number(root: &mut Value, name: &str, v: f64) -> Result<(), String> {
    match Param::parse(name)? {
        Param::Scenario(path) => {
            *set_path(root, &path)? = number(v);
            Ok(())
        }
        p => set_material_param(root, name, &p, v),
    }
}

/// The current value of a parameter in a spec, defaults included (`None`:
/// the spec does not parse, or the name is not a number of it).
pub fn get_number(root: &Value, name: &str) -> Option<f64> {
    let spec = ScenarioSpec::from_value(root.clone()).ok()?;
    match Param::parse(name).ok()? {
        Param::Scenario(path) => {
            let full = serde_json::to_value(&spec).ok()?;
            let mut cur = &full;
            for seg in path.split('.') {
                cur = cur.get(seg)?;
            }
            cur.as_f64()
        }
        p => {
            let set = material_set_of(root).ok()?;
            match p {
                Param::Pair { a, b, field } => {
                    let i = set.interaction(&a, &b).ok()?;
                    Some(pair_field(i, field))
                }
                Param::Material { name, field } => {
                    let m = set.material(&name).ok()?;
                    Some(material_field(m, field))
                }
                Param::Scenario(_) => None,
            }
        }
    }
}

/// Every parameter name a spec offers: the numeric keys of its kind (from
/// the kind's JSON schema, so keys left to their defaults and optional ones
/// count; the material set's own keys excepted), sorted, and then every pair
/// and material field of its material set. An unknown name is refused with
/// this list.
pub fn valid_names(root: &Value) -> Vec<String> {
    let Some(kind) = root.get("kind").and_then(Value::as_str) else {
        return Vec::new();
    };
    let mut out = scenario_number_keys(kind);
    if let Ok(spec) = ScenarioSpec::from_value(root.clone()) {
        if let Ok(full) = serde_json::to_value(&spec) {
            numeric_leaves(&full, "", &mut out);
        }
    }
    out.retain(|n| n != "kind" && !n.starts_with("material_set"));
    out.sort();
    out.dedup();
    if let Ok(set) = material_set_of(root) {
        for i in &set.interactions {
            for f in PAIR_FIELDS {
                out.push(format!("pair.{}/{}.{f}", i.materials[0], i.materials[1]));
            }
        }
        for m in &set.materials {
            for f in MATERIAL_FIELDS {
                out.push(format!("material.{}.{f}", m.name));
            }
        }
    }
    out
}

/// The dotted keys of a kind's schema whose values are numbers (every
/// alternative of a tagged option walked, `$ref`s followed).
fn scenario_number_keys(kind: &str) -> Vec<String> {
    let defs = ScenarioSpec::json_schemas();
    let Some(variants) = defs
        .get("ScenarioSpec")
        .and_then(|s| s.get("oneOf"))
        .and_then(Value::as_array)
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for v in variants {
        let k = v.pointer("/properties/kind");
        let is_kind = k.and_then(|k| k.get("const")).and_then(Value::as_str) == Some(kind)
            || k.and_then(|k| k.get("enum"))
                .and_then(Value::as_array)
                .is_some_and(|e| e.iter().any(|x| x.as_str() == Some(kind)));
        if is_kind {
            schema_numbers(v, &defs, "", 0, &mut out);
        }
    }
    out
}

fn schema_numbers(
    s: &Value,
    defs: &serde_json::Map<String, Value>,
    prefix: &str,
    depth: usize,
    out: &mut Vec<String>,
) {
    if depth > 8 {
        return;
    }
    if let Some(r) = s.get("$ref").and_then(Value::as_str) {
        let name = r.rsplit('/').next().unwrap_or("");
        if let Some(d) = defs.get(name) {
            schema_numbers(d, defs, prefix, depth + 1, out);
        }
    }
    for alt in ["anyOf", "oneOf", "allOf"] {
        for a in s.get(alt).and_then(Value::as_array).into_iter().flatten() {
            schema_numbers(a, defs, prefix, depth + 1, out);
        }
    }
    let numeric = |t: &Value| matches!(t.as_str(), Some("number" | "integer"));
    let is_number = match s.get("type") {
        Some(Value::Array(ts)) => ts.iter().any(numeric),
        Some(t) => numeric(t),
        None => false,
    };
    if is_number && !prefix.is_empty() {
        out.push(prefix.to_string());
    }
    if let Some(props) = s.get("properties").and_then(Value::as_object) {
        for (k, p) in props {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            schema_numbers(p, defs, &path, depth + 1, out);
        }
    }
}

/// Checks that `name` is a parameter of the spec: a numeric key of its kind
/// (defaults and optional keys included) or a field of its material set; the
/// error lists the valid names.
pub fn check_name(root: &Value, name: &str) -> Result<(), String> {
    Param::parse(name)?;
    let valid = valid_names(root);
    if valid.iter().any(|v| v == name) {
        return Ok(());
    }
    if valid.is_empty() {
        return Err(format!(
            "`{name}`: the scenario names no known kind, so it has no parameters"
        ));
    }
    Err(format!(
        "unknown parameter `{name}`; this {} scenario has: {}",
        root.get("kind").and_then(Value::as_str).unwrap_or("?"),
        valid.join(", ")
    ))
}

fn numeric_leaves(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Number(_) => out.push(prefix.to_string()),
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                numeric_leaves(x, &p, out);
            }
        }
        _ => {}
    }
}

/// The spec's material set, resolved (a name expanded to its built-in set).
fn material_set_of(root: &Value) -> Result<MaterialSet, String> {
    match root.get("material_set") {
        None | Some(Value::Null) => Ok(MaterialSet::paper_table_1()),
        Some(Value::String(n)) => MaterialSet::builtin(n).map_err(|e| e.to_string()),
        Some(v @ Value::Object(_)) => serde_json::from_value::<MaterialSet>(v.clone())
            .map_err(|e| format!("material_set: {e}")),
        Some(_) => Err("material_set: a set's name or the set itself".into()),
    }
}

fn pair_field(i: &crate::dem::materials::PairInteraction, field: &str) -> f64 {
    match field {
        "restitution" => i.restitution,
        "static_friction" => i.static_friction,
        "rolling_friction" => i.rolling_friction,
        _ => i.jkr_surface_energy_j_m2,
    }
}

fn material_field(m: &crate::dem::materials::Material, field: &str) -> f64 {
    match field {
        "density_kg_m3" => m.density_kg_m3,
        "poisson_ratio" => m.poisson_ratio,
        _ => m.shear_modulus_pa,
    }
}

fn set_material_param(root: &mut Value, name: &str, p: &Param, v: f64) -> Result<(), String> {
    if !root.is_object() {
        return Err("the spec is not a JSON object".into());
    }
    let mut set = material_set_of(root)?;
    match p {
        Param::Pair { a, b, field } => {
            let pairs: Vec<String> = set
                .interactions
                .iter()
                .map(|i| format!("{}/{}", i.materials[0], i.materials[1]))
                .collect();
            let i = set.interaction_mut(a, b).map_err(|_| {
                format!(
                    "`{name}`: the material set has no pair {a}/{b}; its pairs: {}",
                    pairs.join(", ")
                )
            })?;
            match *field {
                "restitution" => i.restitution = v,
                "static_friction" => i.static_friction = v,
                "rolling_friction" => i.rolling_friction = v,
                _ => i.jkr_surface_energy_j_m2 = v,
            }
        }
        Param::Material { name: m, field } => {
            let names: Vec<String> = set.materials.iter().map(|x| x.name.clone()).collect();
            let mat = set
                .materials
                .iter_mut()
                .find(|x| &x.name == m)
                .ok_or_else(|| {
                    format!(
                        "`{name}`: the material set has no material `{m}`; it has: {}",
                        names.join(", ")
                    )
                })?;
            match *field {
                "density_kg_m3" => mat.density_kg_m3 = v,
                "poisson_ratio" => mat.poisson_ratio = v,
                _ => mat.shear_modulus_pa = v,
            }
        }
        Param::Scenario(_) => unreachable!("scenario keys are set by path"),
    }
    root["material_set"] = serde_json::to_value(&set).map_err(|e| e.to_string())?;
    Ok(())
}

/// A level as JSON: a whole number as an integer (so integer parameters such
/// as `series_points` take it), anything else as a float.
pub fn number(v: f64) -> Value {
    if v.fract() == 0.0 && v.abs() < 9.0e15 {
        return Value::from(v as i64);
    }
    serde_json::Number::from_f64(v)
        .map(Value::Number)
        .unwrap_or(Value::Null)
}

/// The slot at a dotted path, creating missing objects on the way; refuses to
/// replace a non-numeric value.
fn set_path<'a>(root: &'a mut Value, path: &str) -> Result<&'a mut Value, String> {
    let mut cur = root;
    let segs: Vec<&str> = path.split('.').collect();
    for (k, seg) in segs.iter().enumerate() {
        let Some(obj) = cur.as_object_mut() else {
            return Err(format!(
                "`{}` is not an object in the spec",
                segs[..k].join(".")
            ));
        };
        let last = k + 1 == segs.len();
        let slot = obj.entry(seg.to_string()).or_insert_with(|| {
            if last {
                Value::Null
            } else {
                Value::Object(Default::default())
            }
        });
        if last && !(slot.is_number() || slot.is_null()) {
            return Err(format!(
                "`{path}` holds {} in the spec, not a number",
                kind_of(slot)
            ));
        }
        cur = slot;
    }
    Ok(cur)
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn names_parse_into_their_three_forms() {
        assert_eq!(
            Param::parse("pair.polymer/galvanized_steel.jkr_surface_energy_j_m2").unwrap(),
            Param::Pair {
                a: "polymer".into(),
                b: "galvanized_steel".into(),
                field: "jkr_surface_energy_j_m2"
            }
        );
        assert_eq!(
            Param::parse("material.polymer.shear_modulus_pa").unwrap(),
            Param::Material {
                name: "polymer".into(),
                field: "shear_modulus_pa"
            }
        );
        assert_eq!(
            Param::parse("ribs.strip_depth_mm").unwrap(),
            Param::Scenario("ribs.strip_depth_mm".into())
        );
        let e = Param::parse("pair.polymer/polymer.stickiness").unwrap_err();
        assert!(e.contains("static_friction"), "{e}");
        assert!(Param::parse("pair.polymer.static_friction").is_err());
        assert!(Param::parse("material.polymer").is_err());
        assert!(Param::parse("ribs..x").is_err());
    }

    #[test]
    fn a_pair_parameter_writes_the_set_inline_and_the_scenario_runs_with_it() {
        let mut s = json!({"kind": "drip_droop", "material_set": "paper-table-1"});
        set_number(
            &mut s,
            "pair.galvanized_steel/polymer.jkr_surface_energy_j_m2",
            2.5,
        )
        .unwrap();
        set_number(&mut s, "pair.polymer/polymer.static_friction", 0.5).unwrap();
        set_number(&mut s, "material.polymer.shear_modulus_pa", 2.0e6).unwrap();
        let spec = ScenarioSpec::from_value(s.clone()).unwrap();
        let ScenarioSpec::DripDroop(d) = &spec else {
            panic!()
        };
        let set = d.material_set.resolve(None).unwrap();
        let steel = set.interaction("polymer", "galvanized_steel").unwrap();
        assert_eq!(steel.jkr_surface_energy_j_m2, 2.5);
        assert_eq!(
            set.interaction("polymer", "polymer")
                .unwrap()
                .static_friction,
            0.5
        );
        assert_eq!(set.material("polymer").unwrap().shear_modulus_pa, 2.0e6);
        // everything else is Table 1's
        let t1 = MaterialSet::paper_table_1();
        assert_eq!(
            set.interaction("polymer", "fiberboard_tape").unwrap(),
            t1.interaction("polymer", "fiberboard_tape").unwrap()
        );
        assert_eq!(
            get_number(&s, "pair.polymer/galvanized_steel.jkr_surface_energy_j_m2"),
            Some(2.5)
        );
        // a spec without a material_set takes Table 1 and gets it inline
        let mut bare = json!({"kind": "bulk_density"});
        set_number(&mut bare, "pair.polymer/polymer.rolling_friction", 0.2).unwrap();
        assert!(bare["material_set"].is_object());
        assert!(ScenarioSpec::from_value(bare).is_ok());
    }

    #[test]
    fn unknown_pairs_materials_and_keys_are_refused_with_what_there_is() {
        let mut s = json!({"kind": "drip_droop"});
        let e = set_number(&mut s, "pair.polymer/glass.static_friction", 0.5).unwrap_err();
        assert!(e.contains("polymer/galvanized_steel"), "{e}");
        let e = set_number(&mut s, "material.glass.density_kg_m3", 2500.0).unwrap_err();
        assert!(e.contains("fiberboard_tape"), "{e}");
        assert!(
            s.get("material_set").is_none(),
            "a refused name changes nothing"
        );
        let e = check_name(&s, "tilt_degrees").unwrap_err();
        assert!(
            e.contains("tilt_deg") && e.contains("pair.polymer/polymer.static_friction"),
            "{e}"
        );
        check_name(&s, "tilt_deg").unwrap();
        check_name(&s, "pair.polymer/polymer.jkr_surface_energy_j_m2").unwrap();
        check_name(&json!({"kind": "rib_drop"}), "ribs.strip_depth_mm").unwrap();
        assert_eq!(
            get_number(&s, "pair.polymer/polymer.jkr_surface_energy_j_m2"),
            Some(4.57)
        );
        let names = valid_names(&json!({"kind": "bulk_density"}));
        assert!(
            names.contains(&"particle_radius_mm".to_string()),
            "{names:?}"
        );
        assert!(names.contains(&"fill.rate_g_s".to_string()), "{names:?}");
        assert!(
            !names.iter().any(|n| n.starts_with("material_set")),
            "{names:?}"
        );
        check_name(&json!({"kind": "pulloff", "geometry": "plates"}), "pull_mm").unwrap();
        assert!(names.contains(&"material.galvanized_steel.poisson_ratio".to_string()));
    }

    #[test]
    fn dotted_keys_make_their_way_and_keep_non_numbers() {
        let mut s = json!({"kind": "rib_drop", "fidelity": "quick"});
        set_number(&mut s, "ribs.strip_depth_mm", 10.0).unwrap();
        assert_eq!(s["ribs"]["strip_depth_mm"], json!(10));
        set_number(&mut s, "tilt_deg", 90.5).unwrap();
        assert_eq!(s["tilt_deg"], json!(90.5));
        assert!(set_number(&mut s, "fidelity", 1.0).is_err());
    }
}
