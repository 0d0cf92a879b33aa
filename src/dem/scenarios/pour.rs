//! The particle factory as EDEM has it: the paste is created over time at a
//! mass rate, at random non-overlapping positions inside a factory volume
//! above the target (a box or a disc, `height_mm` over the substrate), each
//! particle with a downward speed, until the dose is reached. The packing is
//! then made by the fall and the landing, not by a placement pattern.
//!
//! A [`Pour`] is fed during the run ([`run_pour`]): every [`BATCH_S`] it
//! creates the particles due by then (those that find no free place wait for
//! the next batch), so the rate is kept while the volume clears. When the
//! deposit comes within [`CLEARANCE_RADII`] radii of the factory's floor (a
//! loose cohesive heap overflowing its beaker), the factory rises with it.

use super::super::particles::ParticleInit;
use super::super::vec3::Vec3;
use super::super::world::{Flow, RunControl, RunOutcome, SimError, Simulation};
use super::factory::{Region, Rng};

/// Time between two batches of a factory (s), unless the fill says
/// (`interval_ms`).
pub const BATCH_S: f64 = 0.002;
/// Tries to place one particle in a batch before it waits for the next,
/// unless the fill says (`max_attempts`).
const TRIES: usize = 40;
/// Thinnest factory volume, in largest diameters.
const MIN_DEPTH_DIAMETERS: f64 = 2.0;
/// The particles in the volume (created, not yet fallen out) stay under
/// this solid fraction (random sequential addition jams near 0.33).
const STREAM_FRACTION: f64 = 0.1;
/// The deepest factory volume (m).
const MAX_DEPTH_M: f64 = 0.5;
/// The factory keeps its floor this many largest radii above the top of the
/// deposit: once the pile comes nearer, the factory rises with it.
const CLEARANCE_RADII: f64 = 5.0;
/// A particle moving slower than this (m/s) that the factory created long
/// enough ago to have fallen four diameters has landed: it is part of the
/// deposit, not of the stream (in free fall it would move faster than
/// 0.5 m/s by then, even at 0.6 mm).
const LANDED_M_S: f64 = 0.05;

/// A factory's dose and where it creates it.
#[derive(Debug, Clone)]
pub struct Pour {
    region: Region,
    z_lo: f64,
    z_hi: f64,
    radii: Vec<f64>,
    /// The largest of `radii` (m).
    r_max: f64,
    next: usize,
    density: f64,
    material: u16,
    rate_kg_s: f64,
    speed: f64,
    rng: Rng,
    created_kg: f64,
    start_s: Option<f64>,
    /// Time between two batches (s).
    batch_s: f64,
    /// Tries to place one particle in a batch.
    tries: usize,
    /// How far the factory has risen with the pile (m).
    risen: f64,
    /// The id and creation time (s) of every particle created, by id.
    born: Vec<(u32, f64)>,
}

impl Pour {
    /// A factory creating particles of `radii` (in this order) of `density`
    /// and `material` at `rate_kg_s`, moving down at `speed` (m/s), inside
    /// `region` (centred on the z axis) from height `z_lo` up. The volume is
    /// at least two diameters deep, and deep enough that what it creates
    /// while a particle falls through it stays under a tenth solid fraction
    /// (a dense stream, a high rate over a small target, makes it deeper, up
    /// to 0.5 m; past that the factory keeps what it cannot place for later
    /// batches).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        region: Region,
        z_lo: f64,
        radii: Vec<f64>,
        density: f64,
        material: u16,
        rate_kg_s: f64,
        speed: f64,
        seed: u64,
    ) -> Pour {
        let r_max = radii.iter().copied().fold(0.0, f64::max);
        let depth = stream_depth(rate_kg_s / density, region.area(), speed)
            .max(MIN_DEPTH_DIAMETERS * 2.0 * r_max);
        Pour {
            region,
            z_lo,
            z_hi: z_lo + depth,
            r_max,
            radii,
            next: 0,
            density,
            material,
            rate_kg_s,
            speed,
            rng: Rng::new(seed ^ 0xFAC7_0123_4567_89AB),
            created_kg: 0.0,
            start_s: None,
            batch_s: BATCH_S,
            tries: TRIES,
            risen: 0.0,
            born: Vec::new(),
        }
    }

    /// The same factory with its placement details: a batch every `batch_s`
    /// (s), `tries` random tries to place each particle.
    pub fn with_placement(mut self, batch_s: f64, tries: usize) -> Pour {
        self.batch_s = batch_s;
        self.tries = tries.max(1);
        self
    }

    /// The top of the factory volume (m), where it starts.
    pub fn top(&self) -> f64 {
        self.z_hi - self.risen
    }

    /// How far the factory has risen to stay clear of the pile (m).
    pub fn risen(&self) -> f64 {
        self.risen
    }

    /// Keeps the factory's floor [`CLEARANCE_RADII`] largest radii above the
    /// top of the deposit: the landed particles (slower than [`LANDED_M_S`]
    /// and created long enough ago to have fallen four diameters) more than
    /// two radii from the footprint's edge (a particle that stuck to a
    /// beaker's side in the stream is not the top of the pile). A heap that
    /// outgrows its target (a loose cohesive deposit overflowing the beaker)
    /// lifts the factory as a pour from a nozzle held over it would, instead
    /// of growing into the volume until no particle finds a place.
    fn rise_over(&mut self, sim: &Simulation) {
        let g = 9.81;
        let fall = ((self.speed * self.speed + 8.0 * g * self.r_max).sqrt() - self.speed) / g;
        let settled_before = sim.state.time - 2.0 * fall;
        let p = &sim.state.particles;
        let born = &self.born;
        let landed = |id: u32| match born.binary_search_by_key(&id, |b| b.0) {
            Ok(k) => born[k].1 < settled_before,
            Err(_) => true,
        };
        let top = (0..p.len())
            .filter(|&i| {
                p.vel[i].norm2() < LANDED_M_S * LANDED_M_S
                    && self
                        .region
                        .contains_inset(p.pos[i].x, p.pos[i].y, 2.0 * self.r_max)
                    && landed(p.id[i])
            })
            .map(|i| p.pos[i].z + p.radius[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let lift = top + CLEARANCE_RADII * self.r_max - self.z_lo;
        if lift > 0.0 {
            self.z_lo += lift;
            self.z_hi += lift;
            self.risen += lift;
        }
    }

    /// Whether the whole dose is created.
    pub fn done(&self) -> bool {
        self.next >= self.radii.len()
    }

    /// Whether the pour has begun (a run continued from a settled bed has
    /// none to make).
    pub fn started(&self) -> bool {
        self.start_s.is_some()
    }

    /// Particles still to create.
    pub fn left(&self) -> usize {
        self.radii.len() - self.next
    }

    /// How long the dose takes at the rate (s).
    pub fn duration_s(&self) -> f64 {
        let kg: f64 = self.radii.iter().map(|&r| self.mass(r)).sum();
        kg / self.rate_kg_s
    }

    fn mass(&self, r: f64) -> f64 {
        self.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
    }

    /// A random centre for radius `r` inside the volume.
    fn sample(&mut self, r: f64) -> Option<Vec3> {
        let inset = 1.01 * r;
        let (x, y) = match self.region {
            Region::Rect { hx, hy } => {
                if hx <= inset || hy <= inset {
                    return None;
                }
                (
                    self.rng.range(-hx + inset, hx - inset),
                    self.rng.range(-hy + inset, hy - inset),
                )
            }
            Region::Disc { radius } => {
                let rc = radius - inset;
                if rc <= 0.0 {
                    return None;
                }
                loop {
                    let (x, y) = (self.rng.range(-rc, rc), self.rng.range(-rc, rc));
                    if x * x + y * y <= rc * rc {
                        break (x, y);
                    }
                }
            }
        };
        let z = self
            .rng
            .range(self.z_lo + r, (self.z_hi - r).max(self.z_lo + r));
        Some(Vec3::new(x, y, z))
    }

    /// Creates the particles due by the simulation's time (the first batch
    /// at the first call), each where it overlaps no particle; returns how
    /// many were created.
    pub fn feed(&mut self, sim: &mut Simulation) -> Result<usize, SimError> {
        let t = sim.state.time;
        let start = *self.start_s.get_or_insert(t);
        self.rise_over(sim);
        let due = self.rate_kg_s * (t - start + self.batch_s);
        let r_max = self.r_max;
        let p = &sim.state.particles;
        let mut near: Vec<(Vec3, f64)> = p
            .pos
            .iter()
            .zip(&p.radius)
            .filter(|(x, r)| x.z + **r > self.z_lo - 2.0 * r_max)
            .map(|(x, r)| (*x, *r))
            .collect();
        let mut batch = Vec::new();
        while !self.done() && self.created_kg < due {
            let r = self.radii[self.next];
            let mut placed = None;
            for _ in 0..self.tries {
                let Some(c) = self.sample(r) else { break };
                let free = near.iter().all(|&(q, rq)| {
                    let d = 1.01 * (r + rq);
                    (c - q).norm2() >= d * d
                });
                if free {
                    placed = Some(c);
                    break;
                }
            }
            let Some(c) = placed else { break };
            near.push((c, r));
            batch.push(ParticleInit {
                vel: Vec3::new(0.0, 0.0, -self.speed),
                ..ParticleInit::at(c, r, self.density, self.material)
            });
            self.created_kg += self.mass(r);
            self.next += 1;
        }
        // the batch gets the next ids, in order (adding may reorder the slots)
        let first = sim.state.particles.next_id();
        let added = sim.add_particles(batch)?;
        self.born
            .extend((first..first + added as u32).map(|id| (id, t)));
        Ok(added)
    }
}

/// The depth d (m) of a volume over `area` through which particles created
/// at `speed` fall (from rest: d = ½ g τ²) while a solid volume rate `q`
/// (m³/s) is created, such that q·τ(d) ≤ φ·area·d, φ = a tenth.
fn stream_depth(q: f64, area: f64, speed: f64) -> f64 {
    let g = 9.81;
    let fall = |d: f64| ((speed * speed + 2.0 * g * d).sqrt() - speed) / g;
    let mut d = 1e-4;
    while d < MAX_DEPTH_M && q * fall(d) > STREAM_FRACTION * area * d {
        d *= 1.25;
    }
    d.min(MAX_DEPTH_M)
}

/// Runs the pour: feeds `pour` every batch interval until the dose is created,
/// calling `on_sample` after each batch. Gives up (leaving `pour.left()`
/// particles uncreated) when the dose is not in after three times its
/// duration and half a second: the volume stays full.
pub fn run_pour(
    sim: &mut Simulation,
    pour: &mut Pour,
    control: &mut RunControl,
    mut on_sample: impl FnMut(&Simulation),
) -> Result<RunOutcome, SimError> {
    let dt = sim.config.dt;
    let every = ((pour.batch_s / dt).round() as u64).max(1);
    let deadline = sim.state.time + 3.0 * pour.duration_s() + 0.5;
    sim.set_phase("pour");
    while !pour.done() && sim.state.time < deadline {
        pour.feed(sim)?;
        let outcome = sim.run(every, u64::MAX, control, |_| Flow::Continue);
        on_sample(sim);
        if outcome != RunOutcome::Completed {
            return Ok(outcome);
        }
    }
    Ok(RunOutcome::Completed)
}

/// The settle of a paste scenario behind its pour: with a factory, the dose
/// is poured first ([`run_pour`]) and `settle` runs once it is in (or not at
/// all when the pour was cancelled).
pub(crate) fn pour_then_settle(
    pour: Option<&mut Pour>,
    sim: &mut Simulation,
    control: &mut RunControl,
    settle: impl FnOnce(&mut Simulation, &mut RunControl) -> RunOutcome,
) -> RunOutcome {
    if let Some(p) = pour {
        // the factory makes only finite particles of the paste's material
        let outcome = run_pour(sim, p, control, |_| {}).expect("a factory's particles are valid");
        if outcome != RunOutcome::Completed {
            return outcome;
        }
    }
    settle(sim, control)
}

/// After the settled bed (whose outcome is `outcome`): a pour that started
/// and could not create its whole dose is an error naming the factory's
/// rate (a cancelled run is only cancelled).
pub(crate) fn check_poured(
    pour: Option<&Pour>,
    outcome: RunOutcome,
) -> Result<(), super::ScenarioError> {
    match pour {
        Some(p) if p.started() && p.left() > 0 && outcome != RunOutcome::Cancelled => Err(super::ScenarioError::field(
            "fill.rate_g_s",
            format!(
                "the factory could not create {} of {} particles in three times the dose's duration: its volume found no free place for them (lower fill.rate_g_s, or pour over a larger target)",
                p.left(),
                p.radii.len()
            ),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::materials::{MaterialSet, GALVANIZED_STEEL, PASTE};
    use crate::dem::particles::Particles;
    use crate::dem::walls::{Wall, WallShape};
    use crate::dem::world::SimConfig;

    fn empty_plate(set: &MaterialSet) -> Simulation {
        let floor = Wall::fixed(
            WallShape::Plane {
                point: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
            },
            GALVANIZED_STEEL,
        );
        let config = SimConfig {
            dt: 1e-5,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            skin: 0.25e-3,
            reorder: true,
            damping_integration: Default::default(),
        };
        Simulation::new(set.clone(), Particles::default(), &[floor], config).unwrap()
    }

    fn pour(seed: u64, set: &MaterialSet) -> Pour {
        let rho = set.material(PASTE).unwrap().density_kg_m3;
        let idx = set.material_index(PASTE).unwrap() as u16;
        let radii: Vec<f64> = (0..120)
            .map(|k| 1e-3 * (0.9 + 0.2 * (k % 5) as f64 / 4.0))
            .collect();
        // 120 particles, about 0.86 g, at 4 g/s: 0.21 s of pour
        Pour::new(
            Region::Rect { hx: 6e-3, hy: 6e-3 },
            40e-3,
            radii,
            rho,
            idx,
            0.004,
            0.1,
            seed,
        )
    }

    #[test]
    fn a_pile_that_nears_the_factory_lifts_it_and_the_whole_dose_is_poured() {
        let set = MaterialSet::builtin("paper-table-1").unwrap();
        let mut sim = empty_plate(&set);
        let rho = set.material(PASTE).unwrap().density_kg_m3;
        let idx = set.material_index(PASTE).unwrap() as u16;
        // 60 sticky particles on a 10 mm square from 3 mm up, slowly (a thin
        // volume): the pile grows towards it (before 2026-12-18 such a pile
        // grew into it and the pour stopped with particles uncreated)
        let mut p = Pour::new(
            Region::Rect { hx: 5e-3, hy: 5e-3 },
            3e-3,
            vec![1e-3; 60],
            rho,
            idx,
            0.0005,
            0.0,
            5,
        );
        let start_top = p.top();
        run_pour(&mut sim, &mut p, &mut RunControl::default(), |_| {}).unwrap();
        assert!(p.done(), "{} left", p.left());
        assert!(p.risen() > 2e-3, "risen {}", p.risen());
        assert!(
            (p.top() - start_top).abs() < 1e-12,
            "top() is where the factory started"
        );
        assert!(check_poured(Some(&p), RunOutcome::Completed).is_ok());
        // the pile outgrew where the factory started, and the factory kept
        // just clear of it (the last particles land after the last batch)
        let ps = &sim.state.particles;
        let top = (0..ps.len())
            .filter(|&i| ps.vel[i].norm() < LANDED_M_S)
            .map(|i| ps.pos[i].z + ps.radius[i])
            .fold(0.0, f64::max);
        assert!(top > 3e-3 + 5e-3, "pile top {top}");
        assert!(
            (p.z_lo - top).abs() < 5e-3,
            "floor {} pile top {top}",
            p.z_lo
        );
    }

    #[test]
    fn a_factory_that_cannot_place_its_dose_stops_with_the_field_named() {
        let set = MaterialSet::builtin("paper-table-1").unwrap();
        let mut sim = empty_plate(&set);
        let rho = set.material(PASTE).unwrap().density_kg_m3;
        let idx = set.material_index(PASTE).unwrap() as u16;
        // a 1 mm square factory cannot hold a 1 mm radius particle
        let mut p = Pour::new(
            Region::Rect {
                hx: 0.5e-3,
                hy: 0.5e-3,
            },
            3e-3,
            vec![1e-3; 3],
            rho,
            idx,
            0.0005,
            0.0,
            5,
        );
        run_pour(&mut sim, &mut p, &mut RunControl::default(), |_| {}).unwrap();
        assert_eq!(p.left(), 3);
        let e = check_poured(Some(&p), RunOutcome::Completed).unwrap_err();
        let e = e.to_string();
        assert!(
            e.starts_with("fill.rate_g_s: the factory could not create"),
            "{e}"
        );
        // a cancelled run is only cancelled
        assert!(check_poured(Some(&p), RunOutcome::Cancelled).is_ok());
    }

    #[test]
    fn a_dense_stream_gets_a_deeper_volume() {
        // 1 g/s of paste over 1 cm² from rest: millimetres; 5 g/s: centimetres
        let (slow, fast) = (
            stream_depth(1e-3 / 1000.0, 1e-4, 0.0),
            stream_depth(5e-3 / 1000.0, 1e-4, 0.0),
        );
        assert!(slow < 5e-3 && fast > 10.0 * slow, "{slow} {fast}");
        // thrown down at 1 m/s the stream thins: shallower
        assert!(stream_depth(5e-3 / 1000.0, 1e-4, 1.0) < fast);
    }

    #[test]
    fn a_factory_creates_its_dose_at_its_rate_without_overlap() {
        let set = MaterialSet::builtin("paper-table-1").unwrap();
        let mut sim = empty_plate(&set);
        let mut p = pour(1, &set);
        let dose_s = p.duration_s();
        assert!((0.15..0.3).contains(&dose_s), "{dose_s}");
        let mut control = RunControl::default();
        let mut created = Vec::new();
        let outcome = run_pour(&mut sim, &mut p, &mut control, |s| {
            created.push((s.state.time, s.state.particles.len()))
        })
        .unwrap();
        assert_eq!(outcome, RunOutcome::Completed);
        assert!(p.done() && p.left() == 0);
        assert_eq!(sim.state.particles.len(), 120);
        // created over time at the rate: about half the dose by half the duration
        let half = created
            .iter()
            .find(|(t, _)| *t >= 0.5 * dose_s)
            .map(|c| c.1)
            .unwrap();
        assert!(
            (40..=80).contains(&half),
            "{half} of 120 at half the dose time"
        );
        let (t_end, _) = created.iter().find(|c| c.1 == 120).unwrap();
        assert!(*t_end <= dose_s + 2.0 * BATCH_S, "{t_end} vs {dose_s}");
        // each one inside the factory's footprint, and none overlapping
        let ps = &sim.state.particles;
        for i in 0..ps.len() {
            assert!(ps.pos[i].x.abs() < 6e-3 && ps.pos[i].y.abs() < 6e-3);
            for j in i + 1..ps.len() {
                let d = (ps.pos[i] - ps.pos[j]).norm();
                assert!(d > 0.9 * (ps.radius[i] + ps.radius[j]), "{i} {j}: {d}");
            }
        }
        // another seed, other places
        let mut other = empty_plate(&set);
        let mut q = pour(2, &set);
        q.feed(&mut other).unwrap();
        let mut first = empty_plate(&set);
        let mut again = pour(1, &set);
        again.feed(&mut first).unwrap();
        assert_ne!(first.state.particles.pos, other.state.particles.pos);
    }
}
