//! Scenarios: a JSON spec (the serde types are the schema) builds a simulation,
//! runs its protocol and measures it into a [`SimResult`] with a manifest.
//! Each kind lives in its own file.

pub mod bed;
pub mod bulk_density;
pub mod drip_droop;
mod error;
mod export;
pub mod factory;
pub mod limits;
mod paste;
pub mod pour;
pub mod protocol;
pub mod pulloff;
mod result;
pub mod rib_drop;
pub mod surface;
mod turn_test;

use super::contact::ContactModelSpec;
use super::materials::MaterialSet;
use super::world::{RunControl, SimError, Simulation};
use crate::error::FieldError;
use serde::{Deserialize, Serialize};

pub use bed::{BedSpec, BedStats};
pub use bulk_density::BulkDensitySpec;
pub use drip_droop::DripDroopSpec;
use error::join_error_path;
pub(crate) use error::{is_one, is_zero, one, positive};
pub use error::{json_error, ScenarioError};
pub use export::{ExportCase, ExportPress, ExportProtocol, ImportedRun, ParticleLayer};
pub use paste::Fill;
pub use pulloff::{PulloffGeometry, PulloffSpec};
pub(crate) use result::finish;
pub use result::{conventions, Manifest, Map, PairModel, Performance, Series, SimResult};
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
        const PASTE: [&str; 12] = [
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
            "turn_start_s",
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
                "core_solid_fraction",
                "factory_rise_mm",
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

    /// Places and settles the paste and hands back the settled bed, without
    /// running the protocol after it (a bed many branches share). `stop` is
    /// the run's cancel flag: set by the caller, the settle stops and this
    /// gives `None`; this sets it itself once the bed has settled.
    /// `progress` is handed (simulated time, the whole protocol's planned time).
    pub fn settle(
        &self,
        threads: usize,
        stop: &std::sync::atomic::AtomicBool,
        mut progress: Option<&mut (dyn FnMut(f64, f64) + Send)>,
        progress_every: u64,
    ) -> Result<Option<super::checkpoint::Checkpoint>, ScenarioError> {
        use std::sync::atomic::Ordering;
        if self.branch_paths().is_empty() {
            return Err(ScenarioError::field(
                "kind",
                format!(
                    "a `{}` run has no settled bed to share (only paste scenarios do)",
                    self.kind()
                ),
            ));
        }
        let mut bed = None;
        let run = {
            let mut keep = |cp: &super::checkpoint::Checkpoint| {
                bed = Some(cp.clone());
                stop.store(true, Ordering::Relaxed);
            };
            // forwarded through a local closure: RunControl holds one lifetime
            let mut report = |t: f64, plan: f64| {
                if let Some(f) = progress.as_mut() {
                    f(t, plan)
                }
            };
            let mut control = RunControl {
                cancel: Some(stop),
                on_settled: Some(&mut keep),
                progress: Some(&mut report),
                progress_every,
                ..Default::default()
            };
            self.run(threads, &mut control)
        };
        match (bed, run) {
            // the protocol after the settle was stopped on purpose
            (Some(bed), _) => Ok(Some(bed)),
            (None, Err(e)) => Err(e),
            (None, Ok(_)) => Ok(None),
        }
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
    "creep_speedup",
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

#[cfg(test)]
mod tests;
