//! What a scenario gives: its scalars, series, maps and manifest (a
//! [`SimResult`]), the conventions they follow, and the step that assembles it.

use super::super::contact::ContactModelSpec;
use super::super::materials::MaterialSet;
use super::super::world::{PhaseTime, RunControl, Simulation, StepParts};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
    /// Steps, particle-steps and wall time per protocol phase (`pour`,
    /// `settle`, `press`, `turn`, `hold`, ...), in the order they began.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub phases: Vec<PhaseTime>,
    /// Wall time per part of the step, when the run was profiled
    /// (`remora bench scenarios`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_parts_s: Option<StepParts>,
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
    pub final_state: Option<super::super::frame::Frame>,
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
    ts: &super::super::timestep::TimeStep,
    sim: &Simulation,
    outcome: super::super::world::RunOutcome,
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
            engine_version: super::super::ENGINE_VERSION.to_string(),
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
                super::super::world::RunOutcome::Completed => "completed",
                super::super::world::RunOutcome::Stopped => "stopped",
                super::super::world::RunOutcome::Cancelled => "cancelled",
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
            phases: sim.phase_times().to_vec(),
            step_parts_s: sim.step_parts(),
        },
        final_state: None,
    }
}
