//! The simulation: particles, walls, contact tables and the step loop
//! (velocity Verlet with rotation). The force computation is split in two
//! lock-free passes: per pair (contact law, history; each task accumulates into
//! its own buffer) and per particle (sum the task buffers in order, walls,
//! gravity). Every sum has a fixed order, so the same thread count gives
//! bitwise-identical results. Nothing is allocated per step.

use super::checkpoint::Checkpoint;
use super::contact::{interact, ContactHistory, ContactInput, ContactOutput, PairCoeffs};
use super::materials::{MaterialError, MaterialSet};
use super::neighbors::NeighborList;
use super::particles::{Motion, Particles, PermuteScratch};
use super::vec3::Vec3;
use super::walls::{Wall, WallContactGeom, WallState, MAX_WALL_CONTACTS};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Items per parallel work chunk.
const CHUNK: usize = 256;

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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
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
    Invalid(String),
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

/// Cancellation and progress for long runs (the job runner uses both).
#[derive(Default)]
pub struct RunControl<'a> {
    pub cancel: Option<&'a AtomicBool>,
    /// Called with (simulated time so far, planned simulated time) about every
    /// `progress_every` steps.
    pub progress: Option<&'a mut (dyn FnMut(f64, f64) + Send)>,
    pub progress_every: u64,
    /// Called with the simulation at t = 0 and then each time another
    /// `snapshot_every_s` of simulated time has passed (output frames); the
    /// scenarios also call it once at their end (see [`RunControl::final_snapshot`]).
    pub snapshot: Option<&'a mut (dyn FnMut(&Simulation) + Send)>,
    pub snapshot_every_s: f64,
    /// Simulated time of the next snapshot (kept across `run` calls).
    pub snapshot_next_s: f64,
    /// Simulated time the whole protocol plans to reach (0: each `run` call's
    /// own end), so progress over a protocol run in many calls (a hold in
    /// chunks) counts towards its end rather than each chunk's.
    pub plan_end_s: f64,
    /// Start from this settled bed instead of placing and settling the paste
    /// (paste scenarios; the spec may differ only where a branch may, see
    /// [`crate::dem::scenarios::branch_paths`]).
    pub from_state: Option<&'a Checkpoint>,
    /// Handed the settled bed of a paste scenario, before its protocol goes on.
    pub on_settled: Option<&'a mut (dyn FnMut(&Checkpoint) + Send)>,
}

impl RunControl<'_> {
    /// Takes a snapshot now if one is due.
    fn snapshot_due(&mut self, sim: &Simulation) {
        if let Some(f) = self.snapshot.as_mut() {
            // a half-step tolerance so frames land on the steps nearest the times
            if sim.state.time + 0.5 * sim.config.dt >= self.snapshot_next_s {
                f(sim);
                let every = if self.snapshot_every_s > 0.0 {
                    self.snapshot_every_s
                } else {
                    f64::INFINITY
                };
                while self.snapshot_next_s <= sim.state.time + 0.5 * sim.config.dt {
                    self.snapshot_next_s += every;
                }
            }
        }
    }

    /// The last frame of a run (unless one was just taken at this time).
    pub fn final_snapshot(&mut self, sim: &Simulation) {
        if let Some(f) = self.snapshot.as_mut() {
            let every = self.snapshot_every_s.max(0.0);
            if self.snapshot_next_s - every < sim.state.time - 0.5 * sim.config.dt || every == 0.0 {
                f(sim);
            }
        }
    }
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
    /// Force and torque of each candidate contact on its particle.
    wc_out: Vec<Acc>,
    /// Wall poses at the last rebuild and the particles' bounding-box corners
    /// then (moving walls trigger rebuilds too).
    wall_ref: Vec<crate::dem::walls::Pose>,
    probe_ref: Vec<Vec3>,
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
        .map_err(|e| SimError::Invalid(format!("threads: {e}")))?;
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
                SimError::Invalid(format!(
                    "walls[{k}].material: unknown material `{}`",
                    w.material
                ))
            })?;
            wall_states.push(
                WallState::new(w, wm as u16)
                    .map_err(|e| SimError::Invalid(format!("walls[{k}].{e}")))?,
            );
        }
        for (k, (p, r)) in particles.pos.iter().zip(&particles.radius).enumerate() {
            if !(p.is_finite() && r.is_finite() && *r > 0.0) {
                return Err(SimError::Invalid(format!(
                    "particles[{k}]: position and radius must be finite, radius > 0"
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
            wc_out: Vec::new(),
            wall_ref: Vec::new(),
            probe_ref: Vec::new(),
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
                        SimError::Invalid(format!(
                            "state: material `{name}` is not in the material set"
                        ))
                    })
            })
            .collect::<Result<Vec<u16>, _>>()?;
        let remap = |k: u16| -> Result<u16, SimError> {
            map.get(k as usize)
                .copied()
                .ok_or_else(|| SimError::Invalid(format!("state: material index {k} has no name")))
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
            && state.wall_ref.len() == state.walls.len();
        if !consistent {
            return Err(SimError::Invalid(
                "state: its particle, pair and wall tables do not match (a damaged file?)".into(),
            ));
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
        };
        b.size_workspace();
        b
    }

    fn check(materials: &MaterialSet, config: &SimConfig) -> Result<(), SimError> {
        materials.validate()?;
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(SimError::Invalid(
                "time step must be a finite number > 0".into(),
            ));
        }
        Ok(())
    }

    /// The model around a state: the coefficient tables of the materials in
    /// use and the reach of the farthest-reaching contact law.
    fn assemble(materials: MaterialSet, config: SimConfig, state: State) -> Result<Self, SimError> {
        let n_mat = materials.materials.len();
        let used: Vec<bool> = (0..n_mat)
            .map(|m| state.particles.material.iter().any(|&k| k as usize == m))
            .collect();
        let mk = |a: usize, b: usize| -> Result<PairCoeffs, MaterialError> {
            let (ma, mb) = (&materials.materials[a], &materials.materials[b]);
            let p = materials.interaction(&ma.name, &mb.name)?;
            Ok(PairCoeffs::new(
                ma,
                mb,
                p,
                p.model.unwrap_or(materials.default_model),
            ))
        };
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
        Ok(Simulation {
            state,
            materials,
            config,
            n_mat,
            coeffs,
            wall_coeffs,
            reach,
            acc: Vec::new(),
            tasks: 1,
            scratch: Scratch::default(),
        })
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

    /// Rebuilds the neighbour list (reordering slots by cell if configured) and
    /// carries every contact's history over.
    fn rebuild(&mut self) {
        self.rebuild_keeping(None);
    }

    /// [`rebuild`](Self::rebuild), dropping the slots where `keep` is false.
    fn rebuild_keeping(&mut self, keep: Option<&[bool]>) {
        let n_old = self.state.particles.len();
        let s = &mut self.scratch;
        std::mem::swap(&mut s.old_nl, &mut self.state.nl);
        self.state.nl.skin = self.config.skin;
        self.state.nl.builds = s.old_nl.builds;
        if self.config.reorder {
            self.state.nl.cell_order(
                &self.state.particles.pos,
                &self.state.particles.radius,
                self.reach,
                &mut s.perm,
            );
        } else {
            s.perm.clear();
            s.perm.extend(0..n_old as u32);
        }
        if let Some(keep) = keep {
            s.perm.retain(|&o| keep[o as usize]);
        }
        if self.config.reorder || keep.is_some() {
            self.state.particles.permute(&s.perm, &mut s.permute);
        }
        self.state.nl.build(
            &self.state.particles.pos,
            &self.state.particles.radius,
            self.reach,
        );
        // carry pair history over: new pair (i, j) was old (perm[i], perm[j])
        std::mem::swap(&mut s.hist, &mut self.state.pair_hist);
        self.state.pair_hist.clear();
        self.state
            .pair_hist
            .resize(self.state.nl.len(), ContactHistory::default());
        let old = &s.old_nl;
        if !s.hist.is_empty() && old.row_start.len() == n_old + 1 {
            for k in 0..self.state.nl.len() {
                let (oi, oj) = (
                    s.perm[self.state.nl.pair_i[k] as usize],
                    s.perm[self.state.nl.pair_j[k] as usize],
                );
                let (a, b, swapped) = if oi < oj {
                    (oi, oj, false)
                } else {
                    (oj, oi, true)
                };
                if let Some(ko) = old.find(a, b) {
                    let h = s.hist[ko];
                    self.state.pair_hist[k] = if swapped { h.swapped() } else { h };
                }
            }
        }
        s.inv.clear();
        self.size_workspace();
        self.rebuild_wall_candidates();
        self.state.forces_valid = false;
    }

    /// Splits the pair pass into one task per thread of the pool it runs in
    /// (one for small systems) and sizes the task accumulators.
    fn size_workspace(&mut self) {
        let n = self.state.particles.len();
        self.tasks = if self.state.nl.len() < 2 * CHUNK {
            // small systems are not worth splitting
            1
        } else {
            rayon::current_num_threads().max(1)
        };
        self.acc.clear();
        self.acc.resize(self.tasks * n, Acc::default());
    }

    /// Lists the walls each particle may touch before the next rebuild and
    /// carries the wall-contact history over (slots may have been permuted).
    fn rebuild_wall_candidates(&mut self) {
        let n = self.state.particles.len();
        let s = &mut self.scratch;
        std::mem::swap(&mut s.wc_start, &mut self.state.wc_start);
        std::mem::swap(&mut s.wc_wall, &mut self.state.wc_wall);
        std::mem::swap(&mut s.wc_hist, &mut self.state.wc_hist);
        // the previous candidates, indexed by the slots before `s.perm`
        let have_old = !s.wc_start.is_empty();
        self.state.wc_start.clear();
        self.state.wc_wall.clear();
        self.state.wc_hist.clear();
        let reach = self.reach + self.config.skin;
        let p = &self.state.particles;
        for i in 0..n {
            self.state.wc_start.push(self.state.wc_wall.len() as u32);
            for (w, wall) in self.state.walls.iter().enumerate() {
                if wall.contact(p.pos[i], p.radius[i], reach).is_none() {
                    continue;
                }
                let mut h = WallHist::default();
                if have_old {
                    let o = s.perm[i] as usize;
                    let (a, b) = (s.wc_start[o] as usize, s.wc_start[o + 1] as usize);
                    if let Some(k) = s.wc_wall[a..b].iter().position(|&x| x as usize == w) {
                        h = s.wc_hist[a + k];
                    }
                }
                self.state.wc_wall.push(w as u16);
                self.state.wc_hist.push(h);
            }
        }
        self.state.wc_start.push(self.state.wc_wall.len() as u32);
        self.state.wc_out.clear();
        self.state
            .wc_out
            .resize(self.state.wc_wall.len(), Acc::default());
        self.state.wall_ref.clear();
        self.state
            .wall_ref
            .extend(self.state.walls.iter().map(|w| *w.pose()));
        // the corners of the particles' bounding box probe how far a wall moved
        self.state.probe_ref.clear();
        if n > 0 {
            let (mut lo, mut hi) = (p.pos[0], p.pos[0]);
            for x in &p.pos {
                lo = Vec3::new(lo.x.min(x.x), lo.y.min(x.y), lo.z.min(x.z));
                hi = Vec3::new(hi.x.max(x.x), hi.y.max(x.y), hi.z.max(x.z));
            }
            for k in 0..8 {
                let pick = |bit: usize, a: f64, b: f64| if k & bit == 0 { a } else { b };
                self.state.probe_ref.push(Vec3::new(
                    pick(1, lo.x, hi.x),
                    pick(2, lo.y, hi.y),
                    pick(4, lo.z, hi.z),
                ));
            }
        }
    }

    /// True when a wall surface near the particles moved more than half the skin
    /// since the last rebuild (translation and rotation alike).
    fn walls_moved(&self) -> bool {
        let lim = 0.25 * self.config.skin * self.config.skin;
        self.state
            .walls
            .iter()
            .zip(&self.state.wall_ref)
            .any(|(w, old)| {
                let now = w.pose();
                now != old
                    && self
                        .state
                        .probe_ref
                        .iter()
                        .any(|&c| (now.to_world(old.to_body(c)) - c).norm2() > lim)
            })
    }

    /// Removes the particles for which `remove(particles, slot)` is true and
    /// returns their (id, mass); contacts of the others keep their history.
    pub fn remove_particles(
        &mut self,
        remove: impl Fn(&Particles, usize) -> bool,
    ) -> Vec<(u32, f64)> {
        let p = &self.state.particles;
        let keep: Vec<bool> = (0..p.len()).map(|i| !remove(p, i)).collect();
        let gone: Vec<(u32, f64)> = (0..p.len())
            .filter(|&i| !keep[i])
            .map(|i| (p.id[i], p.mass[i]))
            .collect();
        if !gone.is_empty() {
            self.rebuild_keeping(Some(&keep));
            self.state.counters.neighbor_builds += 1;
        }
        gone
    }

    /// Advances one time step.
    pub fn step(&mut self) {
        if !self.state.forces_valid {
            self.compute_forces();
        }
        let dt = self.config.dt;
        self.kick(0.5 * dt);
        self.drift(dt);
        let t_next = self.state.time + dt;
        for w in &mut self.state.walls {
            w.set_time(t_next);
        }
        if self.state.nl.needs_rebuild(&self.state.particles.pos) || self.walls_moved() {
            self.rebuild();
            self.state.counters.neighbor_builds += 1;
        }
        self.compute_forces();
        self.kick(0.5 * dt);
        self.state.time += dt;
        self.state.counters.steps += 1;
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
        self.state.counters.wall_s += t0.elapsed().as_secs_f64();
        out
    }

    fn chunk(&self, n: usize) -> usize {
        // small systems run inline: one chunk, no task overhead
        if n < 2 * CHUNK {
            n.max(1)
        } else {
            CHUNK
        }
    }

    fn kick(&mut self, h: f64) {
        let p = &mut self.state.particles;
        let c = if p.len() < 2 * CHUNK {
            p.len().max(1)
        } else {
            CHUNK
        };
        p.vel
            .par_chunks_mut(c)
            .zip(p.omega.par_chunks_mut(c))
            .enumerate()
            .for_each(|(ci, (v, w))| {
                let base = ci * c;
                for k in 0..v.len() {
                    let i = base + k;
                    if p.motion[i] == Motion::Free {
                        v[k] += p.force[i] * (h * p.inv_mass[i]);
                        w[k] += p.torque[i] * (h * p.inv_inertia[i]);
                    }
                }
            });
    }

    fn drift(&mut self, dt: f64) {
        let p = &mut self.state.particles;
        let c = if p.len() < 2 * CHUNK {
            p.len().max(1)
        } else {
            CHUNK
        };
        p.pos
            .par_chunks_mut(c)
            .zip(p.vel.par_chunks(c))
            .for_each(|(x, v)| {
                for k in 0..x.len() {
                    x[k] += v[k] * dt;
                }
            });
    }

    /// Computes all forces and torques at the current state.
    pub fn compute_forces(&mut self) {
        let dt = self.config.dt;
        let damp_dt = match self.config.damping_integration {
            DampingIntegration::Implicit => dt,
            DampingIntegration::Explicit => 0.0,
        };
        let n_mat = self.n_mat;
        let n = self.state.particles.len();
        if n == 0 {
            self.state.forces_valid = true;
            return;
        }
        // Pass 1, per pair: the pair list is cut into `tasks` contiguous ranges;
        // task t adds its pairs' forces into its own accumulator t (fixed order),
        // so no locks or atomics are needed and a given thread count always
        // gives the same sums, bit for bit.
        let np = self.state.nl.len();
        let per_task = np.div_ceil(self.tasks).max(1);
        {
            let p = &self.state.particles;
            let nl = &self.state.nl;
            let coeffs = &self.coeffs;
            self.acc
                .par_chunks_mut(n)
                .for_each(|a| a.fill(Acc::default()));
            self.state
                .pair_hist
                .par_chunks_mut(per_task)
                .zip(self.acc.par_chunks_mut(n))
                .enumerate()
                .for_each(|(t, (hs, acc))| {
                    let base = t * per_task;
                    for (k, h) in hs.iter_mut().enumerate() {
                        let (i, j) = (nl.pair_i[base + k] as usize, nl.pair_j[base + k] as usize);
                        if let Some(o) = pair_contact(p, coeffs, n_mat, i, j, dt, damp_dt, h) {
                            acc[i].f += o.force;
                            acc[i].t += o.torque_i;
                            acc[j].f -= o.force;
                            acc[j].t += o.torque_j;
                        }
                    }
                });
        }
        // Pass 2, per particle–wall candidate: each writes its own output slot.
        {
            let p = &self.state.particles;
            let walls = &self.state.walls;
            let wall_coeffs = &self.wall_coeffs;
            let reach = self.reach;
            let wc_owner = &self.state.wc_start;
            let wc_wall = &self.state.wc_wall;
            let m = self.state.wc_hist.len();
            let cw = self.chunk(m);
            // owner of candidate k: found by walking wc_start alongside k
            self.state
                .wc_hist
                .par_chunks_mut(cw)
                .zip(self.state.wc_out.par_chunks_mut(cw))
                .enumerate()
                .for_each(|(ci, (hs, outs))| {
                    let base = ci * cw;
                    let mut i = wc_owner.partition_point(|&s| s as usize <= base) - 1;
                    for (k, (h, out)) in hs.iter_mut().zip(outs.iter_mut()).enumerate() {
                        let kk = base + k;
                        while wc_owner[i + 1] as usize <= kk {
                            i += 1;
                        }
                        let w = wc_wall[kk] as usize;
                        *out =
                            wall_contact(p, &walls[w], &wall_coeffs[w], i, reach, dt, damp_dt, h);
                    }
                });
        }
        // Pass 3, per particle: the task accumulators in order, walls, gravity.
        let c = self.chunk(n);
        let g = self.config.gravity;
        let p = &mut self.state.particles;
        let (mass, motion) = (&p.mass, &p.motion);
        let acc = &self.acc;
        let tasks = self.tasks;
        let wc_start = &self.state.wc_start;
        let wc_out = &self.state.wc_out;
        p.force
            .par_chunks_mut(c)
            .zip(p.torque.par_chunks_mut(c))
            .enumerate()
            .for_each(|(ci, (fs, ts))| {
                let base = ci * c;
                for k in 0..fs.len() {
                    let i = base + k;
                    let mut f = if motion[i] == Motion::Free {
                        g * mass[i]
                    } else {
                        Vec3::ZERO
                    };
                    let mut t = Vec3::ZERO;
                    for a in acc[i..].iter().step_by(n).take(tasks) {
                        f += a.f;
                        t += a.t;
                    }
                    for o in &wc_out[wc_start[i] as usize..wc_start[i + 1] as usize] {
                        f += o.f;
                        t += o.t;
                    }
                    fs[k] = f;
                    ts[k] = t;
                }
            });
        self.state.forces_valid = true;
    }

    /// Total force that the particles exert on wall `w` (sum of reactions).
    pub fn wall_reaction(&self, w: usize) -> Vec3 {
        let mut f = Vec3::ZERO;
        for (o, &ww) in self.state.wc_out.iter().zip(&self.state.wc_wall) {
            if ww as usize == w {
                f -= o.f;
            }
        }
        f
    }

    /// Contact statistics at the current state.
    pub fn contact_stats(&self) -> ContactStats {
        let pp = self.state.pair_hist.iter().filter(|h| h.touching).count();
        let pw = self
            .state
            .wc_hist
            .iter()
            .map(|h| {
                h.slot[..h.n as usize]
                    .iter()
                    .filter(|s| s.h.touching)
                    .count()
            })
            .sum();
        let n = self.state.particles.len().max(1) as f64;
        ContactStats {
            particle_contacts: pp,
            wall_contacts: pw,
            coordination_number: 2.0 * pp as f64 / n,
            neighbor_pairs: self.state.nl.len(),
        }
    }

    /// Neighbour-list builds so far (including the initial one).
    pub fn neighbor_builds(&self) -> u64 {
        self.state.nl.builds
    }

    /// Bytes held per particle by the engine (particles, pair and wall state).
    pub fn bytes_per_particle(&self) -> f64 {
        let n = self.state.particles.len().max(1) as f64;
        let pairs = self.state.nl.len() as f64;
        let per_pair =
            (8 + std::mem::size_of::<ContactHistory>() + std::mem::size_of::<ContactOutput>() + 4)
                as f64;
        let per_wall = (2 + std::mem::size_of::<WallHist>() + std::mem::size_of::<Acc>()) as f64;
        let walls = per_wall * self.state.wc_wall.len() as f64 / n + 4.0;
        let acc = (self.tasks * std::mem::size_of::<Acc>()) as f64;
        Particles::bytes_per_particle() as f64 + 24.0 + acc + walls + per_pair * pairs / n
    }
}

/// The contact history of one particle–wall candidate: one slot per contact
/// (analytic walls use slot 0 only; a mesh wall may touch a particle at a few
/// places at once). A mesh contact keeps its history from step to step when it
/// stays on the same flat patch, or else when its normal turned by less than
/// [`CARRY_COS`] (rolling over an edge from one face to the next).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct WallHist {
    n: u8,
    slot: [WallSlot; MAX_WALL_CONTACTS],
}

#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct WallSlot {
    h: ContactHistory,
    normal: Vec3,
    key: u32,
}

/// cos 30°: the largest turn of a contact normal in one step that still counts
/// as the same contact moving on (a step moves a contact point by far less).
const CARRY_COS: f64 = 0.866;

/// Force and torque accumulated on one particle by one task.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct Acc {
    f: Vec3,
    t: Vec3,
}

/// Contact counts at one instant.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ContactStats {
    pub particle_contacts: usize,
    pub wall_contacts: usize,
    /// Mean particle–particle contacts per particle (2·pairs/N).
    pub coordination_number: f64,
    pub neighbor_pairs: usize,
}

/// The contact law between particle `i` and a wall (one candidate, all its contacts).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_contact(
    p: &Particles,
    wall: &WallState,
    coeffs: &[Option<PairCoeffs>],
    i: usize,
    reach: f64,
    dt: f64,
    damp_dt: f64,
    wh: &mut WallHist,
) -> Acc {
    let r = p.radius[i];
    if !wall.multi_contact() {
        let Some(geo) = wall.contact(p.pos[i], r, reach) else {
            // only slot 0 is used; slots past `n` are never read
            wh.n = 0;
            wh.slot[0].h = ContactHistory::default();
            return Acc::default();
        };
        wh.n = 1;
        wh.slot[0].normal = geo.n;
        return wall_law(p, wall, coeffs, i, &geo, dt, damp_dt, &mut wh.slot[0].h);
    }
    let mut geo = [WallContactGeom::default(); MAX_WALL_CONTACTS];
    let m = wall.contacts(p.pos[i], r, reach, &mut geo);
    let old = *wh;
    let mut used = [false; MAX_WALL_CONTACTS];
    let mut acc = Acc::default();
    for (k, g) in geo.iter().take(m).enumerate() {
        let olds = &old.slot[..old.n as usize];
        let pick = olds
            .iter()
            .enumerate()
            .position(|(s, o)| !used[s] && o.key == g.key)
            .or_else(|| {
                let mut best = None;
                let mut best_cos = CARRY_COS;
                for (s, o) in olds.iter().enumerate() {
                    let c = o.normal.dot(g.n);
                    if !used[s] && c > best_cos {
                        best = Some(s);
                        best_cos = c;
                    }
                }
                best
            });
        let mut h = match pick {
            Some(s) => {
                used[s] = true;
                old.slot[s].h
            }
            None => ContactHistory::default(),
        };
        let o = wall_law(p, wall, coeffs, i, g, dt, damp_dt, &mut h);
        acc.f += o.f;
        acc.t += o.t;
        wh.slot[k] = WallSlot {
            h,
            normal: g.n,
            key: g.key,
        };
    }
    wh.n = m as u8;
    acc
}

/// The contact law of one particle–wall contact.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_law(
    p: &Particles,
    wall: &WallState,
    coeffs: &[Option<PairCoeffs>],
    i: usize,
    geo: &WallContactGeom,
    dt: f64,
    damp_dt: f64,
    h: &mut ContactHistory,
) -> Acc {
    let r = p.radius[i];
    let Some(cf) = &coeffs[p.material[i] as usize] else {
        return Acc::default();
    };
    let plane = geo.wall_radius.is_infinite();
    let r_star = if plane {
        r
    } else {
        r * geo.wall_radius / (r + geo.wall_radius)
    };
    let l_i = if plane {
        r - geo.delta
    } else {
        r - 0.5 * geo.delta
    };
    let n = geo.n;
    let cp = p.pos[i] - n * l_i;
    let inp = ContactInput {
        n,
        delta: geo.delta,
        r_star,
        m_star: p.mass[i],
        inv_m_tangential: p.inv_mass[i] + l_i * l_i * p.inv_inertia[i],
        damp_dt,
        i_red: p.inertia[i],
        l_i,
        l_j: 0.0,
        v_rel: p.vel[i] - p.omega[i].cross(n) * l_i - wall.velocity_at(cp),
        w_rel: p.omega[i] - wall.angular_velocity(),
        dt,
    };
    match interact(cf, &inp, h) {
        Some(o) => Acc {
            f: o.force,
            t: o.torque_i,
        },
        None => Acc::default(),
    }
}

/// The particle–particle contact law for one listed pair; `None` when the pair
/// neither touched before nor touches now.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_contact(
    p: &Particles,
    coeffs: &[Option<PairCoeffs>],
    n_mat: usize,
    i: usize,
    j: usize,
    dt: f64,
    damp_dt: f64,
    h: &mut ContactHistory,
) -> Option<ContactOutput> {
    let d = p.pos[i] - p.pos[j];
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let rsum = ri + rj;
    let dist2 = d.norm2();
    if !h.touching && dist2 > rsum * rsum {
        return None;
    }
    let Some(c) = &coeffs[p.material[i] as usize * n_mat + p.material[j] as usize] else {
        return None;
    };
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist);
    let delta = rsum - dist;
    let (mi, mj) = (p.mass[i], p.mass[j]);
    let (ii, ij) = (p.inertia[i], p.inertia[j]);
    let l_i = ri - 0.5 * delta;
    let l_j = rj - 0.5 * delta;
    let (wi, wj) = (p.omega[i], p.omega[j]);
    let inp = ContactInput {
        n,
        delta,
        r_star: ri * rj / rsum,
        m_star: mi * mj / (mi + mj),
        inv_m_tangential: p.inv_mass[i]
            + p.inv_mass[j]
            + l_i * l_i * p.inv_inertia[i]
            + l_j * l_j * p.inv_inertia[j],
        damp_dt,
        i_red: ii * ij / (ii + ij),
        l_i,
        l_j,
        v_rel: p.vel[i] - p.vel[j] - (wi * l_i + wj * l_j).cross(n),
        w_rel: wi - wj,
        dt,
    };
    Some(interact(c, &inp, h).unwrap_or_default())
}

#[cfg(test)]
#[path = "world_tests.rs"]
mod tests;
