//! The simulation: particles, walls, contact tables and the step loop
//! (velocity Verlet with rotation). The force computation is split in two
//! lock-free passes: per pair (contact law, history; each task accumulates into
//! its own buffer) and per particle (sum the task buffers in order, walls,
//! gravity). Every sum has a fixed order, so the same thread count gives
//! bitwise-identical results. Nothing is allocated per step.
//!
//! Here: the [`State`] and the [`Simulation`] around it (set-up, continuing a
//! state, branching, the step and run loop); `lists` keeps the neighbour and
//! wall-candidate lists (rebuilds carry every history over); `forces` holds the
//! force passes and the contact kernels; `control` the run's cancel, progress,
//! snapshot and state hooks.

use super::checkpoint::Checkpoint;
use super::contact::{interact, ContactHistory, ContactInput, ContactOutput, PairCoeffs};
use super::materials::{MaterialError, MaterialSet};
use super::neighbors::NeighborList;
use super::particles::{Motion, Particles, PermuteScratch};
use super::vec3::Vec3;
use super::walls::{Wall, WallContactGeom, WallMotion, WallState, MAX_WALL_CONTACTS};
use crate::error::FieldError;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

mod control;
mod forces;
mod lists;
mod profile;
pub use control::RunControl;
pub use forces::ContactStats;
use forces::{Acc, WallHist};
pub use profile::{PhaseTime, StepParts};

/// Items per parallel work chunk.
const CHUNK: usize = 1024;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimConfig {
    pub dt: f64,
    pub gravity: Vec3,
    /// Neighbour-list skin (m).
    pub skin: f64,
    /// Reorder particle slots by cell at each neighbour rebuild.
    pub reorder: bool,
    pub damping_integration: DampingIntegration,
}

/// How the contact dashpots are integrated in time.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum DampingIntegration {
    /// Backward Euler per contact, c/(1 + c·dt/m) (see `contact::damping::implicit`):
    /// stable at larger steps, the same as `explicit` as dt → 0.
    #[default]
    Implicit,
    /// EDEM's explicit damping force −c·v.
    Explicit,
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Material(#[from] MaterialError),
    #[error("{0}")]
    Invalid(FieldError),
}

/// Counters of the work done, for the manifest and benchmarks.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    pub steps: u64,
    pub neighbor_builds: u64,
    pub wall_s: f64,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunOutcome {
    Completed,
    Stopped,
    Cancelled,
}

/// What an observer tells the run loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// Everything a run changes as it goes: the particles, the walls and their
/// poses, the time, and every contact's history (the neighbour list the pair
/// histories are indexed by, the particle–wall candidates and theirs, and the
/// wall forces of the last force computation). `Clone` to branch a run and
/// serde to save it: [`Simulation::from_state`] continues a saved state bit for
/// bit as the unbroken run would have (same thread count), and a clone steps
/// without touching its parent. What is derived from the materials and the
/// settings (coefficient tables, reach) is not here: a state can be continued
/// under other materials with the same names ([`Simulation::from_state`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct State {
    pub particles: Particles,
    pub walls: Vec<WallState>,
    pub time: f64,
    pub counters: Counters,
    /// The names of the materials that `particles.material` and
    /// `walls[k].material` index.
    pub material_names: Vec<String>,
    nl: NeighborList,
    pair_hist: Vec<ContactHistory>,
    /// Particle–wall candidates (within reach + skin at the last rebuild),
    /// grouped by particle: `wc_start[i]..wc_start[i + 1]`.
    wc_start: Vec<u32>,
    wc_wall: Vec<u16>,
    wc_hist: Vec<WallHist>,
    /// Per candidate on a mesh wall, the triangles it may touch before the
    /// next rebuild: `wc_tris[wc_tri_start[k]..wc_tri_start[k + 1]]` (none
    /// for other walls). Empty in a state saved before they were kept: mesh
    /// walls then search their grid at every step.
    #[serde(default)]
    wc_tri_start: Vec<u32>,
    #[serde(default)]
    wc_tris: Vec<u32>,
    /// Force and torque of each candidate contact on its particle.
    wc_out: Vec<Acc>,
    /// Wall poses at the last rebuild and the particles' bounding-box corners
    /// then (moving walls trigger rebuilds too).
    wall_ref: Vec<crate::dem::walls::Pose>,
    probe_ref: Vec<Vec3>,
    /// Per wall, how far (m) any particle may move relative to it before its
    /// candidates can change: the skin, or for a plane or a plate that no
    /// particle was near at the last rebuild the nearest one's gap beyond
    /// reach (see `lists_stale`). Empty in a state saved before: the lists
    /// are then rebuilt on the first step that the plain displacement test
    /// does not pass.
    #[serde(default)]
    wall_slack: Vec<f64>,
    /// `particles.force`/`torque` and `wc_out` belong to the current positions.
    forces_valid: bool,
}

/// A simulation: its [`State`], the model it is stepped under (materials,
/// settings and the coefficient tables derived from them) and the stepping
/// pipeline's work buffers. It owns no threads: [`Simulation::run`] and
/// [`Simulation::step`] run on the rayon pool they are called in (a scenario
/// installs one per run, see [`with_threads`]); the same thread count gives
/// the same results, bit for bit.
pub struct Simulation {
    pub state: State,
    pub materials: MaterialSet,
    pub config: SimConfig,
    n_mat: usize,
    coeffs: Vec<Option<PairCoeffs>>,
    /// Per wall, per particle material.
    wall_coeffs: Vec<Vec<Option<PairCoeffs>>>,
    reach: f64,
    /// Per-task force/torque accumulators, `tasks × N` (see `compute_forces`).
    acc: Vec<Acc>,
    tasks: usize,
    scratch: Scratch,
    profile: profile::Profile,
    /// How many seconds of the slow relaxations one simulated second stands
    /// for (1: none; see [`Simulation::set_creep_speedup`]).
    creep_speedup: f64,
}

/// Runs `f` on a rayon pool of `threads` workers (0: the global pool, all
/// cores): the way a caller gives the stepping pipeline its threads.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T, SimError> {
    if threads == 0 {
        return Ok(f());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SimError::Invalid(FieldError::new("threads", e.to_string())))?;
    Ok(pool.install(f))
}

#[derive(Default)]
struct Scratch {
    perm: Vec<u32>,
    inv: Vec<u32>,
    permute: PermuteScratch,
    hist: Vec<ContactHistory>,
    wc_start: Vec<u32>,
    wc_wall: Vec<u16>,
    wc_hist: Vec<WallHist>,
    old_nl: NeighborList,
    /// Each wall's motion at the step being computed.
    wall_motion: Vec<WallMotion>,
    /// Per mesh-wall candidate, its triangles near where its particle is
    /// (cleared at each rebuild).
    wc_near: Vec<crate::dem::walls::NearTris>,
    /// Per wall, the largest squared displacement of a particle relative to
    /// it since the last rebuild (`lists_stale`).
    wall_d2: Vec<f64>,
    /// Per wall, whether it has a candidate (`rebuild_wall_candidates`).
    wall_has: Vec<bool>,
}

impl Simulation {
    pub fn new(
        materials: MaterialSet,
        particles: Particles,
        walls: &[Wall],
        config: SimConfig,
    ) -> Result<Self, SimError> {
        Self::check(&materials, &config)?;
        let mut wall_states = Vec::new();
        for (k, w) in walls.iter().enumerate() {
            let wm = materials.material_index(&w.material).map_err(|_| {
                SimError::Invalid(FieldError::new(
                    format!("walls[{k}].material"),
                    format!("unknown material `{}`", w.material),
                ))
            })?;
            wall_states.push(
                WallState::new(w, wm as u16)
                    .map_err(|e| SimError::Invalid(e.under(&format!("walls[{k}]"))))?,
            );
        }
        for (k, (p, r)) in particles.pos.iter().zip(&particles.radius).enumerate() {
            if !(p.is_finite() && r.is_finite() && *r > 0.0) {
                return Err(SimError::Invalid(FieldError::new(
                    format!("particles[{k}]"),
                    "position and radius must be finite, radius > 0",
                )));
            }
        }
        let n = particles.len();
        let state = State {
            particles,
            walls: wall_states,
            time: 0.0,
            counters: Counters::default(),
            material_names: materials.materials.iter().map(|m| m.name.clone()).collect(),
            nl: NeighborList::new(config.skin),
            pair_hist: Vec::new(),
            wc_start: vec![0; n + 1],
            wc_wall: Vec::new(),
            wc_hist: Vec::new(),
            wc_tri_start: Vec::new(),
            wc_tris: Vec::new(),
            wc_out: Vec::new(),
            wall_ref: Vec::new(),
            probe_ref: Vec::new(),
            wall_slack: Vec::new(),
            forces_valid: false,
        };
        let mut sim = Self::assemble(materials, config, state)?;
        sim.rebuild();
        Ok(sim)
    }

    /// Continues a saved or cloned [`State`] under `materials` and `config`.
    /// With the materials and settings it was made under, and the same thread
    /// count, the run goes on bit for bit as it would have unbroken. Other
    /// materials (a calibration candidate) must name the state's materials;
    /// particles and walls keep them by name. When the new physics reaches
    /// farther (a stronger adhesion) or the skin differs, the contact lists are
    /// rebuilt first, histories kept.
    pub fn from_state(
        materials: MaterialSet,
        config: SimConfig,
        mut state: State,
    ) -> Result<Self, SimError> {
        Self::check(&materials, &config)?;
        let map = state
            .material_names
            .iter()
            .map(|name| {
                materials
                    .material_index(name)
                    .map(|k| k as u16)
                    .map_err(|_| {
                        SimError::Invalid(FieldError::new(
                            "state",
                            format!("material `{name}` is not in the material set"),
                        ))
                    })
            })
            .collect::<Result<Vec<u16>, _>>()?;
        let remap = |k: u16| -> Result<u16, SimError> {
            map.get(k as usize).copied().ok_or_else(|| {
                SimError::Invalid(FieldError::new(
                    "state",
                    format!("material index {k} has no name"),
                ))
            })
        };
        for m in &mut state.particles.material {
            *m = remap(*m)?;
        }
        for w in &mut state.walls {
            w.material = remap(w.material)?;
        }
        state.material_names = materials.materials.iter().map(|m| m.name.clone()).collect();
        let n = state.particles.len();
        let consistent = state.particles.is_consistent()
            && state.nl.row_start.len() == n + 1
            && state.pair_hist.len() == state.nl.len()
            && state.wc_start.len() == n + 1
            && state.wc_wall.len() == state.wc_hist.len()
            && state.wc_out.len() == state.wc_hist.len()
            && state.wall_ref.len() == state.walls.len()
            && (state.wc_tri_start.is_empty()
                || (state.wc_tri_start.len() == state.wc_wall.len() + 1
                    && state.wc_tri_start.last().copied() == Some(state.wc_tris.len() as u32)
                    && state.wc_tri_start.windows(2).all(|w| w[0] <= w[1])));
        if !consistent {
            return Err(SimError::Invalid(FieldError::new(
                "state",
                "its particle, pair and wall tables do not match (a damaged file?)",
            )));
        }
        let (skin, reach) = (state.nl.skin, state.nl.reach);
        let mut sim = Self::assemble(materials, config, state)?;
        if sim.config.skin != skin || sim.reach > reach {
            sim.rebuild();
            sim.state.counters.neighbor_builds += 1;
        } else {
            sim.size_workspace();
        }
        Ok(sim)
    }

    /// Time rescaling of the slow relaxations: from now on each step advances
    /// the rate-dependent contact families (the neck's `viscous_creep`, the
    /// tangential `maxwell_creep`) by `k`·dt while the motion advances by dt,
    /// so one simulated second stands for `k` seconds of creep. Sound while
    /// the creep stays slow against the motion it drives (τ/k well above the
    /// paste's inertial times); 1 turns it off. Not saved with the state.
    pub fn set_creep_speedup(&mut self, k: f64) {
        self.creep_speedup = k;
    }

    pub fn creep_speedup(&self) -> f64 {
        self.creep_speedup
    }

    /// A copy to run another way (another protocol, other materials through
    /// [`Simulation::from_state`]); stepping it leaves `self` as it was.
    pub fn branch(&self) -> Simulation {
        let mut b = Simulation {
            state: self.state.clone(),
            materials: self.materials.clone(),
            config: self.config.clone(),
            n_mat: self.n_mat,
            coeffs: self.coeffs.clone(),
            wall_coeffs: self.wall_coeffs.clone(),
            reach: self.reach,
            acc: Vec::new(),
            tasks: 1,
            scratch: Scratch::default(),
            profile: Default::default(),
            creep_speedup: self.creep_speedup,
        };
        b.size_workspace();
        b
    }

    fn check(materials: &MaterialSet, config: &SimConfig) -> Result<(), SimError> {
        materials.validate()?;
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(SimError::Invalid(FieldError::new(
                "time_step",
                "must be a finite number > 0",
            )));
        }
        Ok(())
    }

    /// The model around a state: the coefficient tables of the materials in
    /// use and the reach of the farthest-reaching contact law.
    fn assemble(materials: MaterialSet, config: SimConfig, state: State) -> Result<Self, SimError> {
        let (coeffs, wall_coeffs, reach) = Self::tables(&materials, &state)?;
        Ok(Simulation {
            state,
            n_mat: materials.materials.len(),
            materials,
            config,
            coeffs,
            wall_coeffs,
            reach,
            acc: Vec::new(),
            tasks: 1,
            scratch: Scratch::default(),
            profile: Default::default(),
            creep_speedup: 1.0,
        })
    }

    /// The coefficient tables of the materials the state's particles use,
    /// with each other and with its walls, and the reach of the
    /// farthest-reaching contact law at the largest radius.
    #[allow(clippy::type_complexity)]
    fn tables(
        materials: &MaterialSet,
        state: &State,
    ) -> Result<(Vec<Option<PairCoeffs>>, Vec<Vec<Option<PairCoeffs>>>, f64), SimError> {
        let n_mat = materials.materials.len();
        let used: Vec<bool> = (0..n_mat)
            .map(|m| state.particles.material.iter().any(|&k| k as usize == m))
            .collect();
        let mk = |a: usize, b: usize| materials.pair_coeffs(a, b);
        let mut coeffs = vec![None; n_mat * n_mat];
        for a in 0..n_mat {
            for b in 0..n_mat {
                if used[a] && used[b] {
                    coeffs[a * n_mat + b] = Some(mk(a, b)?);
                }
            }
        }
        let mut wall_coeffs = Vec::new();
        for w in &state.walls {
            let mut row = vec![None; n_mat];
            for (m, slot) in row.iter_mut().enumerate() {
                if used[m] {
                    *slot = Some(mk(m, w.material as usize)?);
                }
            }
            wall_coeffs.push(row);
        }
        let rmax = state.particles.radius.iter().cloned().fold(0.0, f64::max);
        let reach = coeffs
            .iter()
            .chain(wall_coeffs.iter().flatten())
            .flatten()
            .map(|c| c.max_break_separation(rmax.max(1e-12)))
            .fold(0.0, f64::max);
        Ok((coeffs, wall_coeffs, reach))
    }

    /// The contact families in use (any material pair of the particles, with
    /// each other or a wall) whose force changes at rest; empty when a bed at
    /// rest must stay at rest.
    pub fn rate_dependent_families(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .coeffs
            .iter()
            .chain(self.wall_coeffs.iter().flatten())
            .flatten()
            .flat_map(|c| c.spec.rate_dependent_families())
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// The state as it is now (a copy to save or to branch from).
    pub fn snapshot(&self) -> State {
        self.state.clone()
    }

    /// Coefficients of the contact between particle materials `a` and `b`.
    pub fn pair_coeffs(&self, a: u16, b: u16) -> Option<&PairCoeffs> {
        self.coeffs[a as usize * self.n_mat + b as usize].as_ref()
    }

    pub fn wall_pair_coeffs(&self, wall: usize, m: u16) -> Option<&PairCoeffs> {
        self.wall_coeffs[wall][m as usize].as_ref()
    }

    /// Advances one time step.
    pub fn step(&mut self) {
        if !self.state.forces_valid {
            self.compute_forces();
        }
        let mut t = self.profile.parts.is_some().then(Instant::now);
        let dt = self.config.dt;
        self.kick(0.5 * dt);
        self.drift(dt);
        let t_next = self.state.time + dt;
        for w in &mut self.state.walls {
            w.set_time(t_next);
        }
        self.profile.lap(&mut t, |p| &mut p.integrate_s);
        if self.lists_stale() {
            self.rebuild();
            self.state.counters.neighbor_builds += 1;
        }
        self.profile.lap(&mut t, |p| &mut p.neighbor_s);
        self.compute_forces();
        let mut t = self.profile.parts.is_some().then(Instant::now);
        self.kick(0.5 * dt);
        self.state.time += dt;
        self.state.counters.steps += 1;
        self.profile.lap(&mut t, |p| &mut p.integrate_s);
    }

    /// Runs `steps` steps on the rayon pool it is called in. `observe` is called
    /// every `every` steps and may stop the run.
    pub fn run(
        &mut self,
        steps: u64,
        every: u64,
        control: &mut RunControl,
        mut observe: impl FnMut(&Simulation) -> Flow + Send,
    ) -> RunOutcome {
        let t0 = Instant::now();
        let steps0 = self.state.counters.steps;
        if control.profile_steps {
            self.profile_steps();
        }
        let planned = self.state.time + steps as f64 * self.config.dt;
        let every = every.max(1);
        let progress_every = if control.progress_every == 0 {
            1000
        } else {
            control.progress_every
        };
        let planned = planned.max(control.plan_end_s);
        let cancelled =
            |control: &RunControl| control.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
        // a protocol that runs in many short calls (a hold in chunks) must stop
        // at once too
        if cancelled(control) {
            return RunOutcome::Cancelled;
        }
        let mut body = |sim: &mut Simulation, control: &mut RunControl| -> RunOutcome {
            control.snapshot_due(sim);
            for k in 1..=steps {
                sim.step();
                if control.snapshot.is_some() {
                    control.snapshot_due(sim);
                }
                if k.is_multiple_of(every) && observe(sim) == Flow::Stop {
                    return RunOutcome::Stopped;
                }
                // counted over the whole simulation, not this call: calls
                // shorter than `progress_every` still poll
                if sim.state.counters.steps.is_multiple_of(progress_every) {
                    if cancelled(control) {
                        return RunOutcome::Cancelled;
                    }
                    if let Some(p) = control.progress.as_mut() {
                        p(sim.state.time, planned);
                    }
                }
            }
            RunOutcome::Completed
        };
        let out = body(self, control);
        let wall = t0.elapsed().as_secs_f64();
        self.state.counters.wall_s += wall;
        let n = self.state.particles.len();
        self.profile
            .add(self.state.counters.steps - steps0, n, wall);
        out
    }
}

#[cfg(test)]
mod tests;
