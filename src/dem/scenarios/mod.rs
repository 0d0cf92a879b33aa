//! Scenarios: a JSON spec (the serde types are the schema) builds a simulation,
//! runs its protocol and measures it into a [`SimResult`] with a manifest.
//! Each kind lives in its own file.

pub mod bed;
pub mod bulk_density;
pub mod drip_droop;
pub mod factory;
pub mod limits;
mod paste;
pub mod protocol;
pub mod pulloff;
pub mod rib_drop;
pub mod surface;
mod turn_test;

use super::contact::ContactModelSpec;
use super::materials::MaterialSet;
use super::world::{RunControl, SimError, Simulation};
use crate::error::FieldError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub use bed::{BedSpec, BedStats};
pub use bulk_density::BulkDensitySpec;
pub use drip_droop::DripDroopSpec;
pub use pulloff::{PulloffGeometry, PulloffSpec};
pub use rib_drop::{RibDropSpec, TapeSurface};

/// A scenario spec; `kind` selects the variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScenarioSpec {
    Pulloff(PulloffSpec),
    DripDroop(DripDroopSpec),
    RibDrop(RibDropSpec),
    BulkDensity(BulkDensitySpec),
}

impl ScenarioSpec {
    pub fn kind(&self) -> &'static str {
        match self {
            ScenarioSpec::Pulloff(_) => "pulloff",
            ScenarioSpec::DripDroop(_) => "drip_droop",
            ScenarioSpec::RibDrop(_) => "rib_drop",
            ScenarioSpec::BulkDensity(_) => "bulk_density",
        }
    }

    /// Every kind this build knows, with its default spec.
    pub fn examples() -> Vec<ScenarioSpec> {
        vec![
            ScenarioSpec::Pulloff(PulloffSpec::default()),
            ScenarioSpec::DripDroop(DripDroopSpec::default()),
            ScenarioSpec::RibDrop(RibDropSpec::default()),
            ScenarioSpec::BulkDensity(BulkDensitySpec::default()),
        ]
    }

    pub fn example(kind: &str) -> Option<ScenarioSpec> {
        Self::examples().into_iter().find(|s| s.kind() == kind)
    }

    /// One line per deprecated key the spec was read with, saying what to
    /// write instead (empty when there is none, or the material set does not
    /// resolve: that is an error of its own).
    pub fn deprecations(&self) -> Vec<String> {
        let (set, model) = match self {
            ScenarioSpec::Pulloff(s) => (&s.material_set, &s.contact_model),
            ScenarioSpec::DripDroop(s) => (&s.material_set, &s.contact_model),
            ScenarioSpec::RibDrop(s) => (&s.material_set, &s.contact_model),
            ScenarioSpec::BulkDensity(s) => (&s.material_set, &s.contact_model),
        };
        set.resolve(model.as_ref())
            .map(|s| s.deprecations())
            .unwrap_or_default()
    }

    /// Particles the scenario will simulate (for job limits), `None` when the
    /// spec is invalid.
    pub fn particle_count(&self) -> Option<u64> {
        match self {
            ScenarioSpec::Pulloff(p) => match p.geometry {
                PulloffGeometry::SpherePair => Some(2),
                PulloffGeometry::SphereWall => Some(1),
                PulloffGeometry::Plates => p.paste().ok().map(|p| p.count as u64),
            },
            ScenarioSpec::DripDroop(s) => s.paste().ok().map(|p| p.count as u64),
            ScenarioSpec::RibDrop(s) => s.paste().ok().map(|p| p.count as u64),
            ScenarioSpec::BulkDensity(s) => s.paste().ok().map(|p| p.count as u64),
        }
    }

    /// The JSON Schemas (2020-12) of a spec as the deserializer reads it, by
    /// name: `ScenarioSpec` and every schema it refers to (as
    /// `#/components/schemas/NAME`, so they drop into an OpenAPI document,
    /// which is where `openapi.yaml` has them), with every plausible range
    /// ([`limits::PLAUSIBLE`]) as `minimum`/`maximum`.
    pub fn json_schemas() -> serde_json::Map<String, serde_json::Value> {
        let mut schemas = Self::schemas_as_derived();
        limits::plausible_in_schemas(&mut schemas);
        schemas
    }

    /// The schemas as schemars derives them from the serde types.
    pub(crate) fn schemas_as_derived() -> serde_json::Map<String, serde_json::Value> {
        let mut settings = schemars::generate::SchemaSettings::draft2020_12();
        settings.definitions_path = "/components/schemas/".into();
        settings.meta_schema = None;
        let mut generator = settings.into_generator();
        generator.subschema_for::<ScenarioSpec>();
        generator.take_definitions(true)
    }

    /// Whether the scenario simulates a paste of many particles (not the
    /// two-body pull-off tests).
    pub fn is_paste(&self) -> bool {
        !matches!(
            self,
            ScenarioSpec::Pulloff(PulloffSpec {
                geometry: PulloffGeometry::SpherePair | PulloffGeometry::SphereWall,
                ..
            })
        )
    }

    /// The most work a run of this (validated) spec is planned to take (see
    /// [`limits::PlannedWork`]).
    pub fn planned_work(&self) -> Result<limits::PlannedWork, ScenarioError> {
        match self {
            ScenarioSpec::Pulloff(s) => s.planned_work(),
            ScenarioSpec::DripDroop(s) => s.planned_work(),
            ScenarioSpec::RibDrop(s) => s.planned_work(),
            ScenarioSpec::BulkDensity(s) => s.planned_work(),
        }
    }

    /// Every scalar this spec's result can hold (`SimResult.scalars`): the
    /// responses a study may record. Some appear only in some runs (a press's
    /// `press_force_n`; a pull-off's `break_separation_m` once the contact
    /// broke), so a listed name is possible, not promised. Tested against the
    /// results of every scenario and geometry.
    pub fn scalar_names(&self) -> Vec<&'static str> {
        const PASTE: [&str; 11] = [
            "dropped_mass_g",
            "dropped_particles",
            "early_stopped",
            "particles",
            "planned_s",
            "press_force_n",
            "residual_fraction",
            "residual_mass_g",
            "settle_end_s",
            "simulated_s",
            "time_saved_s",
        ];
        let mut v: Vec<&'static str> = match self {
            ScenarioSpec::Pulloff(p) => match p.geometry {
                PulloffGeometry::SpherePair | PulloffGeometry::SphereWall => vec![
                    "break_separation_m",
                    "break_separation_theory_m",
                    "effective_modulus_pa",
                    "effective_radius_m",
                    "max_compressive_force_n",
                    "peak_force_n",
                    "pulloff_error_percent",
                    "pulloff_theory_n",
                    "separation_at_peak_m",
                    "surface_energy_j_m2",
                    "zero_load_overlap_m",
                ],
                PulloffGeometry::Plates => vec![
                    "displacement_at_peak_m",
                    "final_force_n",
                    "hanging_weight_n",
                    "layer_m",
                    "lost_particles",
                    "particles",
                    "paste_mass_g",
                    "peak_force_n",
                    "press_force_n",
                    "separated",
                    "settle_end_s",
                    "tensile_strength_pa",
                    "upper_mass_fraction",
                    "work_of_separation_j",
                ],
            },
            ScenarioSpec::DripDroop(_) => {
                let mut v = PASTE.to_vec();
                v.extend(["droop_length_mm", "wall_pulloff_over_weight"]);
                v
            }
            ScenarioSpec::RibDrop(_) => {
                let mut v = PASTE.to_vec();
                v.extend(["covered_fraction", "thickness_cv", "thickness_mean_mm"]);
                v
            }
            ScenarioSpec::BulkDensity(_) => vec![
                "beaker_height_mm",
                "beaker_radius_mm",
                "bulk_density_kg_m3",
                "fill_height_mm",
                "fill_volume_ml",
                "overflowing_particles",
                "particles",
                "simulated_s",
                "solid_fraction",
            ],
        };
        v.sort_unstable();
        v
    }

    /// Parses a spec from JSON; the error names the offending field. A UTF-8
    /// byte-order mark (as some editors write) is skipped.
    pub fn from_json(text: &str) -> Result<ScenarioSpec, ScenarioError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ScenarioError::Parse(json_error(text, &e)))?;
        Self::from_value(value)
    }

    /// Reads and validates a spec from a JSON value. A known `kind`'s fields
    /// are read with their path tracked (serde's tagged enum buffers them and
    /// forgets where an error was), so a wrong value is named by its path
    /// (`series_points: invalid type ...`); anything else is serde's to describe.
    pub fn from_value(value: serde_json::Value) -> Result<ScenarioSpec, ScenarioError> {
        fn read<T: serde::de::DeserializeOwned>(
            body: serde_json::Value,
        ) -> Result<T, ScenarioError> {
            serde_path_to_error::deserialize(body).map_err(|e| {
                let path = e.path().to_string();
                let path = if path == "." { String::new() } else { path };
                let (path, reason) = join_error_path(&path, &e.inner().to_string());
                ScenarioError::Invalid(FieldError::new(path, reason))
            })
        }
        let known = ["pulloff", "drip_droop", "rib_drop", "bulk_density"];
        let kind = value
            .get("kind")
            .and_then(|k| k.as_str())
            .map(str::to_string);
        let spec = match (kind.as_deref(), value) {
            (Some(k), serde_json::Value::Object(mut body)) if known.contains(&k) => {
                body.remove("kind");
                let body = serde_json::Value::Object(body);
                match k {
                    "pulloff" => read(body).map(ScenarioSpec::Pulloff),
                    "drip_droop" => read(body).map(ScenarioSpec::DripDroop),
                    "rib_drop" => read(body).map(ScenarioSpec::RibDrop),
                    _ => read(body).map(ScenarioSpec::BulkDensity),
                }?
            }
            // no kind, another kind or not an object
            (_, value) => {
                serde_json::from_value(value).map_err(|e| ScenarioError::Parse(e.to_string()))?
            }
        };
        spec.validate()?;
        Ok(spec)
    }

    pub fn validate(&self) -> Result<(), ScenarioError> {
        match self {
            ScenarioSpec::Pulloff(s) => s.validate(),
            ScenarioSpec::DripDroop(s) => s.validate(),
            ScenarioSpec::RibDrop(s) => s.validate(),
            ScenarioSpec::BulkDensity(s) => s.validate(),
        }
    }

    /// Builds, runs and measures the scenario on a pool of `threads` workers
    /// (0: all cores). `control.from_state` continues a saved settled bed;
    /// `control.on_settled` is handed this run's.
    pub fn run(
        &self,
        threads: usize,
        control: &mut RunControl,
    ) -> Result<SimResult, ScenarioError> {
        self.validate()?;
        if control.from_state.is_some() && self.branch_paths().is_empty() {
            return Err(ScenarioError::field(
                "from_state",
                format!(
                    "a `{}` run has no settled bed to continue (only paste scenarios do)",
                    self.kind()
                ),
            ));
        }
        super::world::with_threads(threads, || match self {
            ScenarioSpec::Pulloff(s) => s.run(control),
            ScenarioSpec::DripDroop(s) => s.run(control),
            ScenarioSpec::RibDrop(s) => s.run(control),
            ScenarioSpec::BulkDensity(s) => s.run(control),
        })?
    }

    /// The spec paths a run continued from a saved settled bed may change
    /// (everything that acts only after the settle, and the materials: a
    /// calibration candidate's physics); every other path must be as it was
    /// when the bed settled. Empty: the kind has no settled bed to save.
    pub fn branch_paths(&self) -> &'static [&'static str] {
        match self {
            ScenarioSpec::Pulloff(p) if p.geometry == PulloffGeometry::Plates => PLATES_BRANCH,
            ScenarioSpec::Pulloff(_) => &[],
            ScenarioSpec::DripDroop(_) | ScenarioSpec::RibDrop(_) => TURN_BRANCH,
            ScenarioSpec::BulkDensity(_) => BULK_BRANCH,
        }
    }
}

/// What a branch of a settle → (press) → turn → hold bed may change.
pub(crate) const TURN_BRANCH: &[&str] = &[
    "material_set",
    "contact_model",
    "damping_integration",
    "tilt_deg",
    "tilt_duration_s",
    "hold_s",
    "map_cells",
    "steady.full_hold",
    "press.to_mm",
    "press.speed_m_s",
    "press.hold_s",
    "press.lift_speed_m_s",
    "fidelity",
];
/// What a branch of a plates pull-off bed may change.
pub(crate) const PLATES_BRANCH: &[&str] = &[
    "material_set",
    "contact_model",
    "damping_integration",
    "layer_mm",
    "press_speed_m_s",
    "speed_m_s",
    "pull_mm",
    "series_points",
];
/// What a branch of a bulk-density bed may change (only the physics it is
/// measured under).
pub(crate) const BULK_BRANCH: &[&str] = &["material_set", "contact_model", "damping_integration"];

/// The simulation at the end of a paste scenario's settle. Either built by
/// `build` and settled by `settle` (the settled bed then goes to
/// `control.on_settled`), or continued from `control.from_state`, which must
/// be a settled bed of `kind` whose spec differs from `spec` (the spec as run,
/// defaults filled in) only in the `free` paths; it then runs under this
/// spec's materials and settings.
#[allow(clippy::too_many_arguments)]
pub(crate) fn settled_bed(
    control: &mut RunControl,
    kind: &str,
    free: &[&str],
    spec: &impl Serialize,
    set: MaterialSet,
    config: super::world::SimConfig,
    build: impl FnOnce(MaterialSet, super::world::SimConfig) -> Result<Simulation, SimError>,
    settle: impl FnOnce(&mut Simulation, &mut RunControl) -> super::world::RunOutcome,
) -> Result<(Simulation, super::world::RunOutcome), ScenarioError> {
    use super::checkpoint::{first_difference, Checkpoint, SETTLED};
    let spec = &serde_json::to_value(spec).unwrap_or(serde_json::Value::Null);
    if let Some(cp) = control.from_state {
        if cp.kind != kind || cp.stage != SETTLED {
            return Err(ScenarioError::field(
                "from_state",
                format!(
                    "the state is the {} stage of a `{}` run; this is a `{kind}` run, which continues a `{SETTLED}` `{kind}` bed",
                    cp.stage, cp.kind
                ),
            ));
        }
        if let Some(path) = first_difference(&cp.spec, spec, free) {
            let at = |v: &serde_json::Value| {
                path.split('.')
                    .try_fold(v, |v, k| v.get(k))
                    .map(|x| x.to_string())
                    .unwrap_or_else(|| "absent".into())
            };
            return Err(ScenarioError::field(
                "from_state",
                format!(
                    "the bed settled with {path} = {}, this spec has {}; a branch may change only {}",
                    at(&cp.spec),
                    at(spec),
                    free.join(", ")
                ),
            ));
        }
        let sim = Simulation::from_state(set, config, cp.state.clone())?;
        return Ok((sim, super::world::RunOutcome::Completed));
    }
    let mut sim = build(set, config)?;
    let outcome = settle(&mut sim, control);
    if outcome != super::world::RunOutcome::Cancelled {
        if let Some(f) = control.on_settled.as_mut() {
            f(&Checkpoint::of(&sim, kind, SETTLED, spec.clone()));
        }
    }
    Ok((sim, outcome))
}

/// The field path of an error raised at `path` whose message starts with a
/// path of its own (a family's `TryFrom` names its parameter:
/// `tangential.relaxation_time_s: must be ...`): one path, the shared segment
/// once (`contact_model.tangential` + `tangential.relaxation_time_s` is
/// `contact_model.tangential.relaxation_time_s`).
fn join_error_path(path: &str, message: &str) -> (String, String) {
    let is_path = |q: &str| {
        !q.is_empty()
            && q.chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '[' | ']'))
    };
    match message.split_once(": ") {
        Some((q, reason)) if is_path(q) => {
            let last = path.rsplit('.').next().unwrap_or("");
            let first = q.split(['.', '[']).next().unwrap_or("");
            let joined = if path.is_empty() {
                q.to_string()
            } else if last == first {
                format!("{path}{}", &q[first.len()..])
            } else {
                format!("{path}.{q}")
            };
            (joined, reason.to_string())
        }
        _ => (path.to_string(), message.to_string()),
    }
}

/// A material set named (built in) or given inline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum MaterialSetRef {
    Named(String),
    Inline(Box<MaterialSet>),
}

impl Default for MaterialSetRef {
    fn default() -> Self {
        MaterialSetRef::Named("paper-table-1".into())
    }
}

impl MaterialSetRef {
    /// Resolves the set, applying a contact-model override to every pair.
    pub fn resolve(&self, model: Option<&ContactModelSpec>) -> Result<MaterialSet, ScenarioError> {
        let mut set = match self {
            MaterialSetRef::Named(n) => {
                MaterialSet::builtin(n).map_err(|e| ScenarioError::field("material_set", e))?
            }
            MaterialSetRef::Inline(s) => (**s).clone(),
        };
        if let Some(m) = model {
            set.default_model = *m;
            for p in &mut set.interactions {
                p.model = None;
            }
        }
        set.validate().map_err(|e| {
            ScenarioError::Invalid(FieldError::from_text(&e.to_string()).under("material_set"))
        })?;
        Ok(set)
    }
}

/// Fidelity preset: `quick` keeps every scenario under a minute on 2 cores.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Fidelity {
    #[default]
    Quick,
    Paper,
}

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Malformed JSON or an unknown/mistyped field (serde's message names it).
    #[error("spec: {0}")]
    Parse(String),
    /// A value out of range or inconsistent, with its path.
    #[error("{0}")]
    Invalid(FieldError),
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// For `skip_serializing_if`: a key left at 0 is not written.
pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// `Ok` for a finite number > 0, else an error naming `field`.
pub(crate) fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::field(
            field,
            format!("must be a finite number > 0 (got {v})"),
        ))
    }
}

impl ScenarioError {
    /// `field: reason`, unless the reason already names the field (or a
    /// field under it: `ribs.strip_depth_mm: ...`), whose path is then kept.
    pub fn field(field: &str, reason: impl std::fmt::Display) -> Self {
        let reason = reason.to_string();
        if let Some(rest) = reason.strip_prefix(field) {
            if let Some(r) = rest.strip_prefix(':') {
                return ScenarioError::Invalid(FieldError::new(field, r.trim_start()));
            }
            if rest.starts_with('.') {
                let e = FieldError::from_text(&reason);
                if e.path.starts_with(field) {
                    return ScenarioError::Invalid(e);
                }
            }
        }
        ScenarioError::Invalid(FieldError::new(field, reason))
    }

    /// The path and reason of a value error (none for a parse error, whose
    /// text is serde's).
    pub fn field_error(&self) -> Option<&FieldError> {
        match self {
            ScenarioError::Invalid(e) | ScenarioError::Sim(SimError::Invalid(e)) => Some(e),
            _ => None,
        }
    }
}

/// serde_json's message, plus what stands where a syntax error was found
/// (`NaN` is not JSON, nor a stray byte-order mark), so the user sees it.
pub fn json_error(text: &str, e: &serde_json::Error) -> String {
    let msg = e.to_string();
    if !matches!(
        e.classify(),
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof
    ) || e.line() == 0
    {
        return msg;
    }
    let Some(line) = text.lines().nth(e.line() - 1) else {
        return msg;
    };
    let at: String = line
        .chars()
        .skip(e.column().saturating_sub(1))
        .take(12)
        .collect();
    let at = at.trim_end();
    if at.is_empty() {
        return msg;
    }
    let hint = if at.starts_with("NaN") || at.starts_with("Infinity") || at.starts_with("-Infinity")
    {
        " (not a JSON number: write a finite number)"
    } else if at.starts_with('\u{feff}') {
        " (a byte-order mark: save the file as UTF-8 without BOM)"
    } else {
        ""
    };
    format!("{msg}: found `{at}`{hint}")
}

/// A time series.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Series {
    pub t_s: Vec<f64>,
    pub values: Vec<f64>,
}

impl Series {
    pub fn push(&mut self, t: f64, v: f64) {
        self.t_s.push(t);
        self.values.push(v);
    }
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Performance {
    pub steps: u64,
    pub particles: usize,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub time_step_s: f64,
}

/// What produced a result: enough to reproduce it and to know its conventions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub engine_version: String,
    pub seed: u64,
    pub time_step_s: f64,
    pub time_step_fraction: f64,
    pub rayleigh_time_s: f64,
    pub integrator: String,
    pub conventions: BTreeMap<String, String>,
    pub material_set: MaterialSet,
    /// The contact sub-models in force for each material pair used.
    pub contact_models: Vec<PairModel>,
    pub gravity_m_s2: [f64; 3],
    pub threads: usize,
    pub neighbor_builds: u64,
    pub wall_time_s: f64,
    pub particle_steps_per_s: f64,
    /// The spec as run (defaults filled in).
    pub spec: serde_json::Value,
    /// `completed`, `stopped` (protocol reached its end early) or `cancelled`.
    pub outcome: String,
    /// Set when the run continued a saved settled bed instead of settling its
    /// own: the stage, kind, simulated time and engine of that bed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub started_from: Option<String>,
    /// Deprecated keys the spec was read with, and what to write instead.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub deprecations: Vec<String>,
    /// Scenarios with a hold: whether it could stop early once at rest, and why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub early_stop: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairModel {
    pub materials: [String; 2],
    pub model: ContactModelSpec,
}

/// A scalar field on a regular grid (cell centres), row-major in x.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Map {
    pub nx: usize,
    pub ny: usize,
    pub x_mm: Vec<f64>,
    pub y_mm: Vec<f64>,
    /// `values[j * nx + i]` at (x_mm[i], y_mm[j]).
    pub values: Vec<f64>,
}

/// The result of one scenario run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimResult {
    pub kind: String,
    pub scalars: BTreeMap<String, f64>,
    pub series: BTreeMap<String, Series>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub maps: BTreeMap<String, Map>,
    pub manifest: Manifest,
    pub performance: Performance,
    /// The particles and walls at the end of the run, when the runner asked
    /// for them (the job queue does; `remora simulate` leaves it out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_state: Option<super::frame::Frame>,
}

/// The conventions every manifest states.
pub fn conventions() -> BTreeMap<String, String> {
    let mut c = BTreeMap::new();
    c.insert(
        "jkr_surface_energy".into(),
        "gamma is EDEM's JKR surface energy (seed eq. 6): F = 4E*a^3/(3R*) - 4 sqrt(pi gamma E* a^3), \
         work of adhesion 2 gamma, pull-off 3 pi gamma R*"
            .into(),
    );
    c.insert(
        "jkr_contact_radius".into(),
        "exact root of delta = a^2/R* - 2 sqrt(pi gamma a/E*) (not sJKR)".into(),
    );
    c.insert(
        "effective_modulus".into(),
        "E* = 1/((1-nu1^2)/E1 + (1-nu2^2)/E2), E = 2G(1+nu); walls mixed the same way".into(),
    );
    c.insert(
        "effective_shear_modulus".into(),
        "G* = 1/((2-nu1)/G1 + (2-nu2)/G2)".into(),
    );
    c.insert(
        "damping".into(),
        "EDEM Hertz-Mindlin: beta = ln e/sqrt(ln^2 e + pi^2), c = 2 sqrt(5/6) |beta| sqrt(S m*), S_n = 2E*a, S_t = 8G*a".into(),
    );
    c.insert("units".into(), "SI inside the engine".into());
    c.insert(
        "time_step".into(),
        "fraction x Rayleigh time pi R sqrt(rho/G)/(0.1631 nu + 0.8766)".into(),
    );
    c
}

/// Fills the manifest and performance of a finished simulation (and hands
/// its last state to the run's snapshot hook).
#[allow(clippy::too_many_arguments)]
pub(crate) fn finish(
    control: &mut RunControl,
    kind: &str,
    spec: &impl Serialize,
    seed: u64,
    ts: &super::timestep::TimeStep,
    sim: &Simulation,
    outcome: super::world::RunOutcome,
    scalars: BTreeMap<String, f64>,
    series: BTreeMap<String, Series>,
) -> SimResult {
    control.final_snapshot(sim);
    let set = &sim.materials;
    let mut models = Vec::new();
    let used: Vec<u16> = {
        let mut u: Vec<u16> = sim.state.particles.material.clone();
        u.extend(sim.state.walls.iter().map(|w| w.material));
        u.sort_unstable();
        u.dedup();
        u
    };
    for (k, &a) in used.iter().enumerate() {
        for &b in &used[k..] {
            let (na, nb) = (
                &set.materials[a as usize].name,
                &set.materials[b as usize].name,
            );
            if let Ok(p) = set.interaction(na, nb) {
                models.push(PairModel {
                    materials: [na.clone(), nb.clone()],
                    model: p.model.unwrap_or(set.default_model),
                });
            }
        }
    }
    // the conventions of the contact families in force
    let mut conventions = conventions();
    for m in &models {
        for (family, name, text, _) in m.model.families() {
            conventions.insert(format!("contact.{family}.{name}"), text.to_string());
        }
    }
    let steps = sim.state.counters.steps;
    let wall = sim.state.counters.wall_s;
    let ps = sim.state.particles.len() as f64 * steps as f64 / wall.max(1e-12);
    let g = sim.config.gravity;
    SimResult {
        kind: kind.to_string(),
        scalars,
        series,
        maps: BTreeMap::new(),
        manifest: Manifest {
            engine_version: super::ENGINE_VERSION.to_string(),
            seed,
            time_step_s: ts.dt_s,
            time_step_fraction: ts.fraction,
            rayleigh_time_s: ts.rayleigh_time_s,
            integrator: "velocity Verlet with rotation (contact forces from half-step velocities)"
                .into(),
            conventions,
            material_set: set.clone(),
            deprecations: set.deprecations(),
            contact_models: models,
            gravity_m_s2: [g.x, g.y, g.z],
            threads: rayon::current_num_threads(),
            neighbor_builds: sim.neighbor_builds(),
            wall_time_s: wall,
            particle_steps_per_s: ps,
            spec: serde_json::to_value(spec).unwrap_or(serde_json::Value::Null),
            outcome: match outcome {
                super::world::RunOutcome::Completed => "completed",
                super::world::RunOutcome::Stopped => "stopped",
                super::world::RunOutcome::Cancelled => "cancelled",
            }
            .into(),
            early_stop: None,
            started_from: control.from_state.map(|cp| {
                format!(
                    "the {} `{}` bed at t = {} s ({})",
                    cp.stage, cp.kind, cp.state.time, cp.engine_version
                )
            }),
        },
        performance: Performance {
            steps,
            particles: sim.state.particles.len(),
            wall_s: wall,
            particle_steps_per_s: ps,
            time_step_s: ts.dt_s,
        },
        final_state: None,
    }
}

#[cfg(test)]
mod tests {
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
}
