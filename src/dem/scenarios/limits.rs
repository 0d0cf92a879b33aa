//! What a run will cost and whether its inputs are physical, checked before a
//! job is queued: the planned particle-steps of a spec (against a per-job
//! limit, so a `time_step_fraction` of 1e-12 or a speed of 1e-300 m/s cannot
//! hold a worker for ever) and the plausible range of every physical input
//! (refused outside it unless extreme inputs are allowed).

use super::{ScenarioError, ScenarioSpec};
use crate::dem::timestep::{TimeStep, DEFAULT_FRACTION};
use serde_json::Value;

/// Planned particle-steps per job unless configured: about 50 days of one
/// core at 2.4e6 particle-steps/s. It refuses what could never finish, and
/// admits the paper-fidelity examples (the largest, a 180 s `rib_drop`
/// hold, plans 3e11); lower it on a shared server.
pub const DEFAULT_MAX_PARTICLE_STEPS: f64 = 1e13;

/// One phase of a protocol: the spec field that sets its length, and how
/// long it is planned to last (simulated s).
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    pub field: &'static str,
    pub seconds: f64,
}

impl Phase {
    pub(crate) fn new(field: &'static str, seconds: f64) -> Phase {
        Phase { field, seconds }
    }
}

/// The most work a run is planned to take: every phase at its planned length
/// (settles to their cap, the hold in full; an early stop only shortens it).
/// Press travel is worked out from the poured column's estimated height.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedWork {
    pub particles: u64,
    pub dt_s: f64,
    pub time_step_fraction: f64,
    pub phases: Vec<Phase>,
    pub simulated_s: f64,
    pub steps: f64,
    pub particle_steps: f64,
}

impl PlannedWork {
    pub(crate) fn new(particles: u64, ts: &TimeStep, phases: Vec<Phase>) -> PlannedWork {
        let simulated_s: f64 = phases.iter().map(|p| p.seconds.max(0.0)).sum();
        let steps = (simulated_s / ts.dt_s).ceil();
        PlannedWork {
            particles,
            dt_s: ts.dt_s,
            time_step_fraction: ts.fraction,
            phases,
            simulated_s,
            steps,
            particle_steps: steps * particles as f64,
        }
    }

    /// The field to change to get under `limit`: the time step when it was
    /// made smaller than the default and the default would fit, else the
    /// longest phase's field.
    pub fn culprit(&self, limit: f64) -> &'static str {
        let at_default = self.particle_steps * self.time_step_fraction / DEFAULT_FRACTION;
        if self.time_step_fraction < DEFAULT_FRACTION && at_default <= limit {
            return "time_step_fraction";
        }
        self.phases
            .iter()
            .filter(|p| !p.field.is_empty() && p.seconds.is_finite())
            .max_by(|a, b| a.seconds.total_cmp(&b.seconds))
            .filter(|_| self.simulated_s.is_finite())
            .or_else(|| {
                self.phases
                    .iter()
                    .find(|p| !p.field.is_empty() && !p.seconds.is_finite())
            })
            .map_or("time_step_fraction", |p| p.field)
    }
}

/// The per-job limits a queue puts on a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JobLimits {
    pub max_particles: u64,
    pub max_particle_steps: f64,
    /// Admit inputs outside their plausible range ([`PLAUSIBLE`]).
    pub allow_extreme: bool,
}

impl Default for JobLimits {
    fn default() -> Self {
        JobLimits {
            max_particles: 2_000_000,
            max_particle_steps: DEFAULT_MAX_PARTICLE_STEPS,
            allow_extreme: false,
        }
    }
}

impl JobLimits {
    /// Checks a valid spec against the limits; returns its planned work.
    /// Errors name the field to change (none for the particle count of a
    /// two-sphere test) and give the estimate.
    pub fn check(&self, spec: &ScenarioSpec) -> Result<PlannedWork, ScenarioError> {
        if !self.allow_extreme {
            check_plausible(spec)?;
        }
        let work = spec.planned_work()?;
        if work.particles > self.max_particles {
            let field = if spec.is_paste() { "paste_mass_g" } else { "" };
            return Err(ScenarioError::field(
                field,
                format!(
                    "{} particles exceed the limit of {} per job (--max-particles)",
                    work.particles, self.max_particles
                ),
            ));
        }
        // NaN (an endless phase) is over any limit
        if work.particle_steps.is_nan() || work.particle_steps > self.max_particle_steps {
            return Err(ScenarioError::field(
                work.culprit(self.max_particle_steps),
                format!(
                    "the run is planned at {:.3e} particle-steps ({} particles × {:.3e} steps of {:.3e} s for {:.3e} s simulated: {}), over the limit of {:.3e} per job (--max-particle-steps)",
                    work.particle_steps,
                    work.particles,
                    work.steps,
                    work.dt_s,
                    work.simulated_s,
                    work.phases
                        .iter()
                        .map(|p| format!("{} {:.3e} s", p.field, p.seconds))
                        .collect::<Vec<_>>()
                        .join(", "),
                    self.max_particle_steps
                ),
            ));
        }
        Ok(work)
    }
}

/// A documented plausible range of a physical input: a dotted path into the
/// spec's JSON (`[*]`: every element), bounds (inclusive) and the unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausible {
    pub path: &'static str,
    pub low: f64,
    pub high: f64,
    pub unit: &'static str,
    pub why: &'static str,
}

const fn r(
    path: &'static str,
    low: f64,
    high: f64,
    unit: &'static str,
    why: &'static str,
) -> Plausible {
    Plausible {
        path,
        low,
        high,
        unit,
        why,
    }
}

/// Every physical input's plausible range (`docs/service.md, "Limits on a job"` lists them).
/// A path that a spec does not have (another kind, an unset optional field,
/// a named material set) is not checked.
pub const PLAUSIBLE: &[Plausible] = &[
    r(
        "particle_radius_mm",
        0.01,
        20.0,
        "mm",
        "coarse-grained paste particles",
    ),
    r("paste_mass_g", 1e-3, 1e4, "g", "a bench sample"),
    r("beaker_ml", 1.0, 5000.0, "mL", "a laboratory beaker"),
    r("plate_mm[*]", 1.0, 2000.0, "mm", "a bench plate"),
    r("tape_mm[*]", 1.0, 5000.0, "mm", "a tape sample"),
    r("window_mm[*]", 1.0, 5000.0, "mm", "a tape sample"),
    r("ribs.tape_mm[*]", 1.0, 5000.0, "mm", "a tape sample"),
    r("ribs.rib_height_mm", 0.01, 50.0, "mm", "a rib on a tape"),
    r("ribs.pleat_width_mm", 0.1, 200.0, "mm", "a rib on a tape"),
    r(
        "ribs.strip_depth_mm",
        0.1,
        1000.0,
        "mm",
        "a strip on a tape",
    ),
    r("speed_m_s", 1e-9, 1.0, "m/s", "a quasi-static pull"),
    r("press_speed_m_s", 1e-6, 10.0, "m/s", "a press"),
    r("press.speed_m_s", 1e-6, 10.0, "m/s", "a press"),
    r("press.lift_speed_m_s", 1e-6, 10.0, "m/s", "a press"),
    r("press.to_mm", 0.01, 1000.0, "mm", "a coating layer"),
    r("press.hold_s", 0.0, 3600.0, "s", "a bench test"),
    r("preload_overlap_um", 1e-3, 1e4, "µm", "a contact's overlap"),
    r("initial_gap_um", 0.0, 1e4, "µm", "a contact's approach"),
    r("pull_mm", 1e-3, 1000.0, "mm", "a bench pull"),
    r("layer_mm", 0.01, 1000.0, "mm", "a coating layer"),
    r("settle_s", 1e-3, 3600.0, "s", "a bench test"),
    r(
        "hold_s",
        0.0,
        3600.0,
        "s",
        "a bench test (the paper holds 180 s)",
    ),
    r("tilt_duration_s", 1e-3, 600.0, "s", "a turning vice"),
    r("steady.speed_m_s", 1e-6, 1.0, "m/s", "a bed at rest"),
    r("steady.window_s", 1e-3, 60.0, "s", "a bed at rest"),
    r(
        "time_step_fraction",
        1e-4,
        1.0,
        "of the Rayleigh time",
        "a stable, affordable step",
    ),
    r(
        "material_set.materials[*].density_kg_m3",
        10.0,
        3e4,
        "kg/m³",
        "solids and pastes",
    ),
    r(
        "material_set.materials[*].shear_modulus_pa",
        1e3,
        1e12,
        "Pa",
        "solids and pastes",
    ),
    r(
        "material_set.interactions[*].restitution",
        0.0,
        1.0,
        "",
        "a restitution coefficient",
    ),
    r(
        "material_set.interactions[*].static_friction",
        0.0,
        10.0,
        "",
        "a friction coefficient",
    ),
    r(
        "material_set.interactions[*].rolling_friction",
        0.0,
        10.0,
        "",
        "a friction coefficient",
    ),
    r(
        "material_set.interactions[*].jkr_surface_energy_j_m2",
        0.0,
        100.0,
        "J/m²",
        "adhesive surfaces",
    ),
];

/// The numbers at `path` in `v` (`[*]` matches every element, `[i]` one),
/// with their concrete paths.
fn values_at(v: &Value, path: &str) -> Vec<(String, f64)> {
    let mut here = vec![(String::new(), v)];
    for seg in path.split('.') {
        let (key, index) = match seg.split_once('[') {
            Some((k, rest)) => (k, Some(rest.trim_end_matches(']'))),
            None => (seg, None),
        };
        let mut next = Vec::new();
        for (p, node) in here {
            let Some(child) = node.get(key) else { continue };
            let p = if p.is_empty() {
                key.to_string()
            } else {
                format!("{p}.{key}")
            };
            match index {
                None => next.push((p, child)),
                Some(ix) => {
                    let Some(items) = child.as_array() else {
                        continue;
                    };
                    for (i, item) in items.iter().enumerate() {
                        if ix == "*" || ix.parse::<usize>() == Ok(i) {
                            next.push((format!("{p}[{i}]"), item));
                        }
                    }
                }
            }
        }
        here = next;
    }
    here.into_iter()
        .filter_map(|(p, n)| n.as_f64().map(|x| (p, x)))
        .collect()
}

/// A number as a person writes it: plain in [1e-3, 1e6), else as `1e-12`.
fn num(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Refuses an input outside its plausible range, naming it and the range.
pub fn check_plausible(spec: &ScenarioSpec) -> Result<(), ScenarioError> {
    let v = serde_json::to_value(spec).unwrap_or(Value::Null);
    for p in PLAUSIBLE {
        for (path, x) in values_at(&v, p.path) {
            if !(p.low..=p.high).contains(&x) {
                let unit = if p.unit.is_empty() || p.unit.starts_with("of ") {
                    String::new()
                } else {
                    format!(" {}", p.unit)
                };
                return Err(ScenarioError::field(
                    &path,
                    format!(
                        "{}{unit} is outside the plausible range {}–{}{unit} ({}); allow extreme inputs (--allow-extreme) to run it anyway",
                        num(x),
                        num(p.low),
                        num(p.high),
                        p.why
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Writes every [`PLAUSIBLE`] range into the generated scenario schemas (by
/// name, as [`ScenarioSpec::json_schemas`] gives them) as `minimum` and
/// `maximum`, so the schema describes what a default server accepts.
/// Returns the paths that found no numeric schema (none, tested).
pub(crate) fn plausible_in_schemas(
    schemas: &mut serde_json::Map<String, Value>,
) -> Vec<&'static str> {
    let mut missed = Vec::new();
    let mut doc =
        serde_json::json!({"components": {"schemas": Value::Object(std::mem::take(schemas))}});
    for p in PLAUSIBLE {
        let mut here = expand(&doc, "/components/schemas/ScenarioSpec");
        for seg in p.path.split('.') {
            let (key, each) = match seg.strip_suffix("[*]") {
                Some(k) => (k, true),
                None => (seg, false),
            };
            let mut next = Vec::new();
            for ptr in here {
                let prop = format!("{ptr}/properties/{key}");
                if doc.pointer(&prop).is_none() {
                    continue;
                }
                if each {
                    for q in expand(&doc, &prop) {
                        next.extend(expand(&doc, &format!("{q}/items")));
                    }
                } else {
                    next.extend(expand(&doc, &prop));
                }
            }
            next.sort();
            next.dedup();
            here = next;
        }
        let mut found = false;
        for ptr in here {
            let Some(Value::Object(leaf)) = doc.pointer_mut(&ptr) else {
                continue;
            };
            let numeric = match leaf.get("type") {
                Some(Value::String(t)) => t == "number" || t == "integer",
                Some(Value::Array(ts)) => ts.iter().any(|t| t == "number" || t == "integer"),
                _ => false,
            };
            if numeric {
                leaf.insert("minimum".into(), p.low.into());
                leaf.insert("maximum".into(), p.high.into());
                found = true;
            }
        }
        if !found {
            missed.push(p.path);
        }
    }
    if let Value::Object(m) = doc["components"]["schemas"].take() {
        *schemas = m;
    }
    missed
}

/// The schema nodes `ptr` stands for: through `$ref` (to this document) and
/// into each alternative of `anyOf`/`oneOf`/`allOf`.
fn expand(doc: &Value, ptr: &str) -> Vec<String> {
    let Some(node) = doc.pointer(ptr) else {
        return Vec::new();
    };
    if let Some(r) = node.get("$ref").and_then(Value::as_str) {
        return expand(doc, r.trim_start_matches('#'));
    }
    for alt in ["anyOf", "oneOf", "allOf"] {
        if let Some(items) = node.get(alt).and_then(Value::as_array) {
            return (0..items.len())
                .flat_map(|i| expand(doc, &format!("{ptr}/{alt}/{i}")))
                .collect();
        }
    }
    vec![ptr.to_string()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(json: &str) -> ScenarioSpec {
        ScenarioSpec::from_json(json).unwrap()
    }

    #[test]
    fn every_example_is_plausible_and_within_the_default_limits() {
        for s in ScenarioSpec::examples() {
            JobLimits::default().check(&s).unwrap();
            let mut v = serde_json::to_value(&s).unwrap();
            v["fidelity"] = "paper".into();
            let s: ScenarioSpec = serde_json::from_value(v).unwrap();
            let w = JobLimits::default().check(&s).unwrap();
            eprintln!(
                "{} paper: {:.3e} particle-steps",
                s.kind(),
                w.particle_steps
            );
            assert!(
                w.particle_steps > 0.0 && w.particle_steps.is_finite(),
                "{w:?}"
            );
        }
    }

    #[test]
    fn an_absurd_input_names_its_field_and_range() {
        let e = JobLimits::default()
            .check(&spec(r#"{"kind":"bulk_density","beaker_ml":1e9}"#))
            .unwrap_err();
        let f = e.field_error().unwrap();
        assert_eq!(f.path, "beaker_ml");
        assert!(f.reason.contains("1–5000 mL"), "{e}");
        let e = JobLimits::default()
            .check(&spec(r#"{"kind":"pulloff","particle_radius_mm":1e9}"#))
            .unwrap_err();
        assert_eq!(e.field_error().unwrap().path, "particle_radius_mm");
        // inline materials, by element
        let mut s = ScenarioSpec::example("pulloff").unwrap();
        let mut v = serde_json::to_value(&s).unwrap();
        let mut set =
            serde_json::to_value(crate::dem::materials::MaterialSet::paper_table_1()).unwrap();
        set["interactions"][1]["static_friction"] = 50.0.into();
        v["material_set"] = set;
        s = serde_json::from_value(v).unwrap();
        let e = JobLimits::default().check(&s).unwrap_err();
        assert_eq!(
            e.field_error().unwrap().path,
            "material_set.interactions[1].static_friction"
        );
        // the escape hatch
        let lim = JobLimits {
            allow_extreme: true,
            ..JobLimits::default()
        };
        lim.check(&s).unwrap();
    }

    #[test]
    fn endless_runs_are_refused_naming_what_makes_them_long() {
        let lim = JobLimits {
            allow_extreme: true,
            ..JobLimits::default()
        };
        let e = lim
            .check(&spec(r#"{"kind":"pulloff","time_step_fraction":1e-12}"#))
            .unwrap_err();
        let f = e.field_error().unwrap();
        assert_eq!(f.path, "time_step_fraction", "{e}");
        assert!(f.reason.contains("particle-steps"), "{e}");
        let e = lim
            .check(&spec(r#"{"kind":"pulloff","speed_m_s":1e-300}"#))
            .unwrap_err();
        assert_eq!(e.field_error().unwrap().path, "speed_m_s", "{e}");
        let e = lim
            .check(&spec(r#"{"kind":"rib_drop","hold_s":1e12}"#))
            .unwrap_err();
        assert_eq!(e.field_error().unwrap().path, "hold_s", "{e}");
        let e = lim
            .check(&spec(
                r#"{"kind":"drip_droop","press":{"speed_m_s":1e-200}}"#,
            ))
            .unwrap_err();
        assert_eq!(e.field_error().unwrap().path, "press.speed_m_s", "{e}");
        // a smaller limit refuses the ordinary example, naming its longest phase
        let small = JobLimits {
            max_particle_steps: 1e6,
            ..JobLimits::default()
        };
        let e = small
            .check(&ScenarioSpec::example("rib_drop").unwrap())
            .unwrap_err();
        assert_eq!(e.field_error().unwrap().path, "hold_s", "{e}");
    }

    #[test]
    fn the_planned_steps_bound_what_a_run_takes() {
        // a quick pull-off: the run's own step count is the plan's
        let s = ScenarioSpec::example("pulloff").unwrap();
        let w = s.planned_work().unwrap();
        let out = s
            .run(1, &mut crate::dem::world::RunControl::default())
            .unwrap();
        let steps = out.performance.steps as f64;
        assert!(
            steps <= w.steps && steps >= 0.5 * w.steps,
            "{steps} vs {w:?}"
        );
    }

    #[test]
    fn the_service_docs_list_every_plausible_range() {
        let doc = include_str!("../../../docs/service.md");
        for p in PLAUSIBLE {
            let row = format!("| `{}` | {}–{}", p.path, num(p.low), num(p.high));
            assert!(doc.contains(&row), "docs/service.md lacks: {row}");
        }
    }

    #[test]
    fn every_plausible_range_is_in_the_request_schema() {
        let mut schemas = ScenarioSpec::schemas_as_derived();
        assert_eq!(plausible_in_schemas(&mut schemas), Vec::<&str>::new());
        let press = &schemas["Press"]["properties"]["speed_m_s"];
        assert_eq!(
            (press["minimum"].as_f64(), press["maximum"].as_f64()),
            (Some(1e-6), Some(10.0))
        );
        let variants = schemas["ScenarioSpec"]["oneOf"].as_array().unwrap();
        let bulk = variants
            .iter()
            .find(|v| v["properties"]["kind"]["const"] == "bulk_density");
        assert_eq!(bulk.unwrap()["properties"]["beaker_ml"]["maximum"], 5000.0);
    }

    #[test]
    fn paths_match_elements_and_skip_what_is_absent() {
        let v: Value = serde_json::json!({"a": [{"b": 1.0}, {"b": 2.0}], "c": "x"});
        assert_eq!(
            values_at(&v, "a[*].b"),
            vec![("a[0].b".to_string(), 1.0), ("a[1].b".to_string(), 2.0)]
        );
        assert_eq!(values_at(&v, "a[1].b"), vec![("a[1].b".to_string(), 2.0)]);
        assert!(values_at(&v, "c.d").is_empty());
        assert!(values_at(&v, "zz").is_empty());
    }
}
