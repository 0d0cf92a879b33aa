//! `pulloff`: the JKR calibration test (seed §2.3.2, Figure 4d) reduced to its
//! core: two paste spheres (`sphere_pair`), or a sphere and a `substrate` plate
//! (`sphere_wall`), are brought together under displacement control to
//! `preload_overlap_um`, then driven apart at `speed_m_s` until the contact
//! breaks. Measures the force–separation curve and `scalars.peak_force_n`
//! (the largest tensile force, as a magnitude) against theory 3πγR*.

use super::super::materials::{FIBERBOARD_TAPE, PASTE};
use super::super::particles::{Motion, ParticleInit, Particles};
use super::super::timestep::{TimeStep, DEFAULT_FRACTION};
use super::super::vec3::Vec3;
use super::super::walls::{Wall, WallShape};
use super::super::world::{
    DampingIntegration, Flow, RunControl, RunOutcome, SimConfig, Simulation,
};
use super::{finish, positive, Fidelity, MaterialSetRef, ScenarioError, Series, SimResult};
use crate::dem::contact::ContactModelSpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PulloffGeometry {
    #[default]
    SpherePair,
    SphereWall,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PulloffSpec {
    pub geometry: PulloffGeometry,
    /// Plate material for `sphere_wall` (`galvanized_steel` | `fiberboard_tape` | any in the set).
    pub substrate: String,
    /// Separation speed of the two bodies (m/s): each sphere of a pair moves at half of it.
    pub speed_m_s: f64,
    pub particle_radius_mm: f64,
    /// Overlap reached on approach before retraction (µm).
    pub preload_overlap_um: f64,
    /// Surface gap at the start (µm).
    pub initial_gap_um: f64,
    pub material_set: MaterialSetRef,
    /// Contact sub-models for every pair (overrides the set's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_model: Option<ContactModelSpec>,
    pub seed: u64,
    pub time_step_fraction: f64,
    pub damping_integration: DampingIntegration,
    pub fidelity: Fidelity,
    /// Points kept in each series.
    pub series_points: usize,
}

impl Default for PulloffSpec {
    fn default() -> Self {
        PulloffSpec {
            geometry: PulloffGeometry::SpherePair,
            substrate: FIBERBOARD_TAPE.into(),
            speed_m_s: 1e-4,
            particle_radius_mm: 0.8,
            preload_overlap_um: 40.0,
            initial_gap_um: 2.0,
            material_set: MaterialSetRef::default(),
            contact_model: None,
            seed: 0,
            time_step_fraction: DEFAULT_FRACTION,
            damping_integration: DampingIntegration::default(),
            fidelity: Fidelity::Quick,
            series_points: 2000,
        }
    }
}

impl PulloffSpec {
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("speed_m_s", self.speed_m_s)?;
        if self.speed_m_s > 1.0 {
            return Err(ScenarioError::field(
                "speed_m_s",
                "must be at most 1 m/s (quasi-static test)",
            ));
        }
        positive("particle_radius_mm", self.particle_radius_mm)?;
        positive("preload_overlap_um", self.preload_overlap_um)?;
        if !(self.initial_gap_um.is_finite() && self.initial_gap_um >= 0.0) {
            return Err(ScenarioError::field(
                "initial_gap_um",
                "must be a finite number >= 0",
            ));
        }
        positive("time_step_fraction", self.time_step_fraction)?;
        if self.time_step_fraction > 1.0 {
            return Err(ScenarioError::field(
                "time_step_fraction",
                "must be at most 1",
            ));
        }
        if self.preload_overlap_um * 1e-6 >= self.particle_radius_mm * 1e-3 {
            return Err(ScenarioError::field(
                "preload_overlap_um",
                "must be smaller than the particle radius",
            ));
        }
        if self.series_points < 2 {
            return Err(ScenarioError::field("series_points", "must be at least 2"));
        }
        let set = self.material_set.resolve(self.contact_model.as_ref())?;
        set.material(PASTE).map_err(|_| {
            ScenarioError::field("material_set", "has no `polymer` (paste) material")
        })?;
        if self.geometry == PulloffGeometry::SphereWall {
            set.material(&self.substrate).map_err(|_| {
                ScenarioError::field(
                    "substrate",
                    format!("unknown material `{}`", self.substrate),
                )
            })?;
            set.interaction(PASTE, &self.substrate)
                .map_err(|e| ScenarioError::field("substrate", e))?;
        }
        Ok(())
    }

    pub fn run(
        &self,
        threads: usize,
        control: &mut RunControl,
    ) -> Result<SimResult, ScenarioError> {
        let set = self.material_set.resolve(self.contact_model.as_ref())?;
        let paste_idx = set
            .material_index(PASTE)
            .map_err(|e| ScenarioError::field("material_set", e))? as u16;
        let paste = set.materials[paste_idx as usize].clone();
        let r = self.particle_radius_mm * 1e-3;
        let v = self.speed_m_s;
        let gap = self.initial_gap_um * 1e-6;
        let preload = self.preload_overlap_um * 1e-6;
        let ts = TimeStep::rayleigh([(&paste, r)], self.time_step_fraction)
            .ok_or_else(|| ScenarioError::field("time_step_fraction", "gives no time step"))?;
        let mut particles = Particles::default();
        let mut walls = Vec::new();
        let pair = self.geometry == PulloffGeometry::SpherePair;
        let driven = |x: f64, vx: f64| ParticleInit {
            vel: Vec3::new(vx, 0.0, 0.0),
            motion: Motion::Prescribed,
            ..ParticleInit::at(Vec3::new(x, 0.0, 0.0), r, paste.density_kg_m3, paste_idx)
        };
        let (probe, approach_v) = if pair {
            particles.push(driven(-(r + 0.5 * gap), 0.5 * v));
            particles.push(driven(r + 0.5 * gap, -0.5 * v));
            (1usize, Vec3::new(-0.5 * v, 0.0, 0.0))
        } else {
            particles.push(driven(r + gap, -v));
            walls.push(Wall {
                shape: WallShape::Plane {
                    point: [0.0; 3],
                    normal: [1.0, 0.0, 0.0],
                },
                material: self.substrate.clone(),
                velocity: [0.0; 3],
                rotation: None,
            });
            (0usize, Vec3::new(-v, 0.0, 0.0))
        };
        let config = SimConfig {
            dt: ts.dt_s,
            gravity: Vec3::ZERO,
            skin: 0.25 * r,
            threads,
            reorder: false,
            damping_integration: self.damping_integration,
        };
        let mut sim = Simulation::new(set, particles, &walls, config)?;
        let c = if pair {
            *sim.pair_coeffs(paste_idx, paste_idx).expect("paste pair")
        } else {
            *sim.wall_pair_coeffs(0, paste_idx)
                .expect("paste-substrate pair")
        };
        let r_star = if pair { 0.5 * r } else { r };
        let brk = c.normal.break_separation(r_star);
        let theory = c.normal.pulloff_force(r_star);

        // separation of the surfaces (negative = overlap) and the force on the probe
        let separation = |s: &Simulation| -> f64 {
            if pair {
                (s.particles.pos[1] - s.particles.pos[0]).norm() - 2.0 * r
            } else {
                s.particles.pos[0].x - r
            }
        };
        // force pushing the probe away from the other body (positive = repulsive)
        let force = |s: &Simulation| -> f64 { s.particles.force[probe].x };

        let approach_steps = ((gap + preload) / v / ts.dt_s).ceil() as u64;
        let retract_dist = preload + brk + 0.5 * brk.max(1e-6) + 1e-6;
        let retract_steps = (retract_dist / v / ts.dt_s).ceil() as u64;
        let total = approach_steps + retract_steps;
        let every = (total / self.series_points as u64).max(1);
        let mut f_series = Series::default();
        let mut s_series = Series::default();
        let mut min_f = f64::INFINITY;
        let mut max_f = f64::NEG_INFINITY;
        let mut sep_at_min = 0.0;
        let mut zero_load_overlap = f64::NAN;
        let mut break_sep = f64::NAN;
        let mut prev: Option<(f64, f64)> = None;
        let mut k: u64 = 0;
        let mut observe = |s: &Simulation| -> Flow {
            k += 1;
            let (f, d) = (force(s), separation(s));
            if k.is_multiple_of(every) {
                f_series.push(s.time, f);
                s_series.push(s.time, d);
            }
            max_f = max_f.max(f);
            if s.counters.steps > approach_steps {
                if f < min_f {
                    min_f = f;
                    sep_at_min = d;
                }
                if let Some((pf, pd)) = prev {
                    if pf > 0.0 && f <= 0.0 && zero_load_overlap.is_nan() {
                        // linear interpolation of the zero crossing
                        zero_load_overlap = -(pd + (d - pd) * pf / (pf - f));
                    }
                    if pf < 0.0 && f == 0.0 && break_sep.is_nan() {
                        break_sep = pd;
                    }
                }
                prev = Some((f, d));
                if !break_sep.is_nan() && d > break_sep + 0.25 * brk.max(1e-6) {
                    return Flow::Stop;
                }
            }
            Flow::Continue
        };
        let mut outcome = sim.run(approach_steps, 1, control, &mut observe);
        if outcome == RunOutcome::Completed {
            // reverse the grips: the probe moves away, its partner (if any) too
            sim.particles.vel[probe] = -approach_v;
            if pair {
                sim.particles.vel[0] = approach_v;
            }
            outcome = sim.run(retract_steps, 1, control, &mut observe);
        }
        let mut scalars = BTreeMap::new();
        let peak = if min_f < 0.0 { -min_f } else { 0.0 };
        scalars.insert("peak_force_n".into(), peak);
        scalars.insert("pulloff_theory_n".into(), theory);
        if theory > 0.0 {
            scalars.insert(
                "pulloff_error_percent".into(),
                (peak - theory) / theory * 100.0,
            );
        }
        scalars.insert("separation_at_peak_m".into(), sep_at_min);
        scalars.insert("max_compressive_force_n".into(), max_f.max(0.0));
        if !zero_load_overlap.is_nan() {
            scalars.insert("zero_load_overlap_m".into(), zero_load_overlap);
        }
        if !break_sep.is_nan() {
            scalars.insert("break_separation_m".into(), break_sep);
        }
        scalars.insert("break_separation_theory_m".into(), brk);
        scalars.insert("effective_radius_m".into(), r_star);
        scalars.insert("surface_energy_j_m2".into(), c.normal.gamma);
        scalars.insert("effective_modulus_pa".into(), c.normal.e_star);
        let mut series = BTreeMap::new();
        series.insert("force_n".into(), f_series);
        series.insert("separation_m".into(), s_series);
        control.final_snapshot(&sim);
        Ok(finish(
            "pulloff", self, self.seed, &ts, &sim, outcome, scalars, series,
        ))
    }
}
