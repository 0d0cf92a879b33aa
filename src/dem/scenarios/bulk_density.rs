//! `bulk_density`: the seed's volumetric-density test (§2.4.1, Figure 5). Paste
//! (`paste_mass_g`) is poured into a `beaker_ml` beaker (a cylinder as tall as
//! it is wide, `beaker_material` walls) from a column above it and settles; the
//! volume it fills is read off the free surface and the bulk density is the mass
//! over that volume: `scalars.bulk_density_kg_m3`. Run it at several
//! `particle_radius_mm` values (the paper compared 0.6–1.5 mm) to see the
//! size effect.

use super::super::contact::ContactModelSpec;
use super::super::materials::GALVANIZED_STEEL;
use super::super::particles::{ParticleInit, Particles};
use super::super::timestep::DEFAULT_FRACTION;
use super::super::vec3::Vec3;
use super::super::walls::{Wall, WallShape};
use super::super::world::{DampingIntegration, RunControl, Simulation};
use super::factory::{fill_box, Region, Rng};
use super::limits::{Phase, PlannedWork};
use super::paste::{Fill, Paste};
use super::protocol::{settle_at_rest, AtRest, SETTLE_SAMPLE_S};
use super::{
    finish, is_zero, positive, Fidelity, MaterialSetRef, ScenarioError, Series, SimResult,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// The beaker's bed is settled once no particle moves faster than this (m/s) ...
const BULK_AT_REST_M_S: f64 = 5e-3;
/// ... for this long (s) ...
const BULK_AT_REST_WINDOW_S: f64 = 0.1;
/// ... and not before this much settling (s): a falling column passes
/// through a slow instant at its first impact.
const BULK_MIN_SETTLE_S: f64 = 0.1;

/// Volume (m³) of a sphere of radius `r` centred at height `z` below the plane at `h`.
fn volume_below(z: f64, r: f64, h: f64) -> f64 {
    let d = h - z;
    if d <= -r {
        0.0
    } else if d >= r {
        4.0 / 3.0 * PI * r.powi(3)
    } else {
        let cap = r + d;
        PI * cap * cap * (3.0 * r - cap) / 3.0
    }
}

/// The solid fraction of the bed's core, as LAMMPS's `analyze_beaker.py`
/// measures it: inside the radius `beaker_radius − 5 r_max`, between 5 mm
/// above the floor and 5 mm under `top` (the fill line, or the bed's surface
/// when lower), the spheres cut at the two planes (not at the cylinder); the
/// whole height from the floor to `top` when the bed is under 10 mm.
fn core_solid_fraction(sim: &Simulation, beaker_radius: f64, top: f64, r_max: f64) -> f64 {
    let rc = beaker_radius - 5.0 * r_max;
    let (mut za, mut zb) = (5e-3, top - 5e-3);
    if zb <= za {
        (za, zb) = (0.0, top);
    }
    if rc <= 0.0 || zb <= za {
        return 0.0;
    }
    let p = &sim.state.particles;
    let solid: f64 = p
        .pos
        .iter()
        .zip(&p.radius)
        .filter(|(x, _)| x.x * x.x + x.y * x.y < rc * rc)
        .map(|(x, &r)| volume_below(x.z, r, zb) - volume_below(x.z, r, za))
        .sum();
    solid / (PI * rc * rc * (zb - za))
}

/// The beaker's figures of a bed (`sim`'s particles) in a beaker of
/// `(radius, height)` (m), of particles of `(mean, largest)` radius and mean
/// mass `m_p`, `count` of them put in: the fill height, the bulk density (the
/// mass in the beaker over π R² h, or inside the rim over the beaker's
/// volume when the bed rises above it), the solid fractions and the
/// particles over the rim. Both a run and a bed computed elsewhere (`remora
/// import lammps`) are measured here.
pub(crate) fn measure(
    sim: &Simulation,
    (radius, height): (f64, f64),
    (r, r_max): (f64, f64),
    m_p: f64,
    density: f64,
    count: usize,
) -> BTreeMap<String, f64> {
    let h = super::paste::surface_height(sim, [radius; 2], 4.0 * r);
    let inside = sim
        .state
        .particles
        .pos
        .iter()
        .filter(|p| p.z < height)
        .count();
    let mass_in = m_p * inside as f64;
    let volume = PI * radius * radius * h.min(height);
    let mut scalars = BTreeMap::new();
    scalars.insert(
        "bulk_density_kg_m3".into(),
        if volume > 0.0 { mass_in / volume } else { 0.0 },
    );
    scalars.insert("fill_height_mm".into(), h * 1e3);
    scalars.insert("fill_volume_ml".into(), volume * 1e6);
    scalars.insert("beaker_radius_mm".into(), radius * 1e3);
    scalars.insert("beaker_height_mm".into(), height * 1e3);
    scalars.insert(
        "solid_fraction".into(),
        if volume > 0.0 {
            mass_in / volume / density
        } else {
            0.0
        },
    );
    scalars.insert(
        "core_solid_fraction".into(),
        core_solid_fraction(sim, radius, h.min(height), r_max),
    );
    scalars.insert("particles".into(), count as f64);
    scalars.insert(
        "overflowing_particles".into(),
        count.saturating_sub(inside) as f64,
    );
    scalars.insert("simulated_s".into(), sim.state.time);
    scalars
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct BulkDensitySpec {
    /// Paste poured in (g); default by fidelity: paper 50, quick 20.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paste_mass_g: Option<f64>,
    pub beaker_ml: f64,
    /// Beaker wall material.
    pub beaker_material: String,
    /// Particle radius (mm); default by fidelity: paper 0.8, quick 1.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_radius_mm: Option<f64>,
    /// Size distribution: radii spread uniformly over r(1 ± radius_spread)
    /// (0 = one size; at most 0.5); the time step follows the smallest.
    #[serde(skip_serializing_if = "is_zero")]
    pub radius_spread: f64,
    /// Longest settling time (s); it ends earlier once nothing moves faster than 5 mm/s.
    pub settle_s: f64,
    pub material_set: MaterialSetRef,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_model: Option<ContactModelSpec>,
    pub seed: u64,
    /// How the paste is put down before it settles: the particle factory
    /// (the default: `{"type": "factory", "rate_g_s": 50, "height_mm": 20,
    /// "speed_m_s": 0}`), `{"type": "loose_column", "solid_fraction": 0.25}`
    /// or `{"type": "lattice"}`.
    pub fill: Fill,
    pub time_step_fraction: f64,
    pub damping_integration: DampingIntegration,
    pub fidelity: Fidelity,
}

impl Default for BulkDensitySpec {
    fn default() -> Self {
        BulkDensitySpec {
            paste_mass_g: None,
            beaker_ml: 50.0,
            beaker_material: GALVANIZED_STEEL.into(),
            particle_radius_mm: None,
            radius_spread: 0.0,
            settle_s: 1.0,
            material_set: MaterialSetRef::default(),
            contact_model: None,
            seed: 1,
            fill: Fill::default(),
            time_step_fraction: DEFAULT_FRACTION,
            damping_integration: DampingIntegration::default(),
            fidelity: Fidelity::Quick,
        }
    }
}

impl BulkDensitySpec {
    fn quick(&self) -> bool {
        self.fidelity == Fidelity::Quick
    }
    pub fn mass_g(&self) -> f64 {
        self.paste_mass_g
            .unwrap_or(if self.quick() { 20.0 } else { 50.0 })
    }
    pub fn radius_mm(&self) -> f64 {
        self.particle_radius_mm
            .unwrap_or(if self.quick() { 1.5 } else { 0.8 })
    }

    /// The paste set-up this spec asks for (material set, paste, beaker_material, time step, count).
    pub(crate) fn paste(&self) -> Result<Paste, ScenarioError> {
        Paste::prepare(
            &self.material_set,
            self.contact_model.as_ref(),
            self.radius_mm(),
            self.radius_spread,
            self.seed,
            self.time_step_fraction,
            self.mass_g(),
            ("beaker_material", &self.beaker_material),
        )
    }

    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.fill.validate()?;
        positive("beaker_ml", self.beaker_ml)?;
        positive("settle_s", self.settle_s)?;
        self.paste()?;
        let radius = (self.beaker_ml * 1e-6 / (2.0 * PI)).cbrt();
        if 2.0 * self.radius_mm() * 1e-3 >= radius {
            return Err(ScenarioError::field(
                "particle_radius_mm",
                "does not fit the beaker",
            ));
        }
        Ok(())
    }

    /// The most work a run is planned to take (the whole settle).
    pub(crate) fn planned_work(&self) -> Result<PlannedWork, ScenarioError> {
        let pst = self.paste()?;
        let mut phases: Vec<Phase> = pst.pour_phase(&self.fill).into_iter().collect();
        phases.push(Phase::new("settle_s", self.settle_s));
        Ok(PlannedWork::new(pst.count as u64, &pst.ts, phases))
    }

    /// The spec as run: every default filled in.
    pub fn as_run(&self) -> BulkDensitySpec {
        BulkDensitySpec {
            paste_mass_g: Some(self.mass_g()),
            particle_radius_mm: Some(self.radius_mm()),
            ..self.clone()
        }
    }

    /// The beaker's radius and height (m): as tall as it is wide, V = π R² · 2R.
    pub(crate) fn beaker(&self) -> (f64, f64) {
        let radius = (self.beaker_ml * 1e-6 / (2.0 * PI)).cbrt();
        (radius, 2.0 * radius)
    }

    /// The paste put down at once in the beaker (the loose column, the
    /// lattice): the particles and the side's height; `None` for the factory,
    /// which creates them during the run.
    pub(crate) fn placed(
        &self,
        pst: &Paste,
        radius: f64,
        height: f64,
    ) -> Result<Option<(Particles, f64)>, ScenarioError> {
        if matches!(self.fill, Fill::Factory { .. }) {
            return Ok(None);
        }
        let r = pst.radius;
        let r_max = pst.r_max;
        // the beaker's side: a poured beaker is the beaker, its side ends at
        // the rim and a heap that outgrows it builds over the rim and spills
        // down the outside; a placed column taller than the beaker (the loose
        // column, LAMMPS's protocol; the lattice) is held by a side that
        // reaches above it, so that nothing spills while it collapses. (Until
        // 2026-12-21 the poured beaker's side, too, reached up to the
        // factory's top: the stream's outer particles stuck to it over the
        // rim and grew towers up it to the factory, which rose with them, the
        // same height whatever the drop height.)
        let held = |top: f64| (top + 2.0 * r).max(height);
        // LAMMPS's beaker protocol: a random loose column at rest in the whole
        // beaker section, collapsing under gravity
        if let Some(placed) = pst.random_column(&self.fill, Region::Disc { radius }, 0.0, self.seed)
        {
            let (particles, top) = placed?;
            return Ok(Some((particles, held(top))));
        }
        // a lattice column filling the beaker's cross-section (sites
        // inside the circle), each particle with its own random downward
        // speed so they arrive one by one and build the packing as they land
        let half = radius - 1.01 * r_max;
        let pitch = 2.0 * r_max * 1.05;
        let per_layer = (PI * half * half / (pitch * pitch)).floor().max(1.0);
        let layers = (1.3 * pst.count as f64 / per_layer).ceil() + 2.0;
        let lo = Vec3::new(-half, -half, 0.05 * r);
        let hi = Vec3::new(half, half, 0.05 * r + layers * pitch + 2.0 * r);
        let mut rng = Rng::new(self.seed);
        let sites = fill_box(lo, hi, r_max, usize::MAX, 0.05, &mut rng)
            .map_err(|e| ScenarioError::field("paste_mass_g", e))?;
        let sites: Vec<Vec3> = sites
            .into_iter()
            .filter(|p| (p.x * p.x + p.y * p.y).sqrt() <= half)
            .take(pst.count)
            .collect();
        if sites.len() < pst.count {
            return Err(ScenarioError::field(
                "paste_mass_g",
                "the pour column cannot hold it",
            ));
        }
        let top = sites.iter().map(|p| p.z).fold(0.0, f64::max) + r;
        let mut particles = Particles::default();
        for (p, &rk) in sites.into_iter().zip(&pst.radii) {
            let vz = -rng.range(0.0, 0.5);
            particles.push(ParticleInit {
                vel: Vec3::new(0.0, 0.0, vz),
                ..ParticleInit::at(p, rk, pst.material.density_kg_m3, pst.index)
            });
        }
        Ok(Some((particles, held(top))))
    }

    /// The beaker's floor and side (`tube_h` high).
    pub(crate) fn walls(&self, radius: f64, tube_h: f64) -> [Wall; 2] {
        [
            Wall::fixed(
                WallShape::Plane {
                    point: [0.0; 3],
                    normal: [0.0, 0.0, 1.0],
                },
                &self.beaker_material,
            ),
            Wall::fixed(
                WallShape::Tube {
                    base: [0.0; 3],
                    axis: [0.0, 0.0, 1.0],
                    radius,
                    height: tube_h,
                },
                &self.beaker_material,
            ),
        ]
    }

    pub(crate) fn run(&self, control: &mut RunControl) -> Result<SimResult, ScenarioError> {
        let (radius, height) = self.beaker();
        let pst = self.paste()?;
        let placed = self.placed(&pst, radius, height)?;
        // EDEM's beaker fill: a factory over the rim, the paste falling in
        let mut pour = pst.pour(&self.fill, Region::Disc { radius }, height, self.seed);
        let Paste {
            set,
            material: paste,
            radius: r,
            r_max,
            ts,
            particle_mass: m_p,
            count,
            ..
        } = pst;
        let (particles, tube_h) = placed.unwrap_or((Particles::default(), height));
        let walls = self.walls(radius, tube_h);
        let config = super::paste::settling_config(&ts, r, self.damping_integration);
        let rest = AtRest {
            max_s: self.settle_s,
            speed_m_s: BULK_AT_REST_M_S,
            window_s: BULK_AT_REST_WINDOW_S,
            min_s: BULK_MIN_SETTLE_S,
            sample_s: SETTLE_SAMPLE_S,
            window_at_most_half: false,
        };
        let mut fill = Series::default();
        let spec = self.as_run();
        let (sim, outcome) = super::settled_bed(
            control,
            "bulk_density",
            super::BULK_BRANCH,
            &spec,
            set,
            config,
            |set, config| Simulation::new(set, particles, &walls, config),
            |sim, control| {
                super::pour::pour_then_settle(pour.as_mut(), sim, control, |sim, control| {
                    settle_at_rest(sim, &rest, control, |s| {
                        fill.push(
                            s.state.time,
                            super::paste::surface_height(s, [radius; 2], 4.0 * r),
                        )
                    })
                })
            },
        )?;
        super::pour::check_poured(pour.as_ref(), outcome)?;
        let mut scalars = measure(
            &sim,
            (radius, height),
            (r, r_max),
            m_p,
            paste.density_kg_m3,
            count,
        );
        scalars.insert(
            "factory_rise_mm".into(),
            pour.as_ref().map_or(0.0, |p| 1e3 * p.risen()),
        );
        let mut series = BTreeMap::new();
        for v in &mut fill.values {
            *v *= 1e3;
        }
        series.insert("fill_height_mm".into(), fill);
        Ok(finish(
            control,
            "bulk_density",
            &spec,
            self.seed,
            &ts,
            &sim,
            outcome,
            scalars,
            series,
        ))
    }
}
