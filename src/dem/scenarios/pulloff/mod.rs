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
use super::limits::{Phase, PlannedWork};
use super::paste::{Fill, Paste};
use super::surface::PlateSurface;
use super::{
    finish, is_zero, positive, Fidelity, MaterialSetRef, ScenarioError, Series, SimResult,
};
use crate::dem::contact::ContactModelSpec;
use serde::{Deserialize, Serialize};

mod plates;
use plates::PLATES_RELAX_S;
use std::collections::BTreeMap;

#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PulloffGeometry {
    #[default]
    SpherePair,
    SphereWall,
    /// Two `substrate` plates bonded by a paste layer, pulled apart (Figure 4d).
    Plates,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PulloffSpec {
    pub geometry: PulloffGeometry,
    /// Plate material for `sphere_wall` (`galvanized_steel` | `fiberboard_tape` | any in the set).
    pub substrate: String,
    /// Separation speed of the two bodies (m/s): each sphere of a pair moves at half of it.
    pub speed_m_s: f64,
    pub particle_radius_mm: f64,
    /// `plates`: size distribution: radii spread uniformly over r(1 ± radius_spread)
    /// (0 = one size; at most 0.5); the time step follows the smallest.
    #[serde(skip_serializing_if = "is_zero")]
    pub radius_spread: f64,
    /// Overlap reached on approach before retraction (µm).
    pub preload_overlap_um: f64,
    /// Surface gap at the start (µm).
    pub initial_gap_um: f64,
    pub material_set: MaterialSetRef,
    /// Contact sub-models for every pair (overrides the set's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_model: Option<ContactModelSpec>,
    pub seed: u64,
    /// How the paste is put down before it settles: the particle factory
    /// `{"type": "factory", "rate_g_s": 50, "height_mm": 20, "speed_m_s": 0}`
    /// (the default, as in every paste scenario since 2026-12-21; the lattice
    /// before), `{"type": "loose_column", "solid_fraction": 0.25}` or
    /// `{"type": "lattice"}`.
    pub fill: Fill,
    pub time_step_fraction: f64,
    pub damping_integration: DampingIntegration,
    pub fidelity: Fidelity,
    /// Points kept in each series.
    pub series_points: usize,
    /// `plates`: plate size (mm), both plates.
    pub plate_mm: [f64; 2],
    /// `plates`: the lower plate, `"plate"` (the default, `plate_mm` of
    /// `substrate`) or a user's STL (`{"type": "stl", "path": ..., "units":
    /// "mm"}`); the upper plate is then flat and covers the mesh's footprint.
    #[serde(skip_serializing_if = "PlateSurface::is_plate")]
    pub surface: PlateSurface,
    /// `plates`: paste between the plates (g); default by fidelity: paper 2, quick 0.6.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paste_mass_g: Option<f64>,
    /// `plates`: gap the upper plate presses the layer to (mm); default 85 % of
    /// the settled paste's height.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layer_mm: Option<f64>,
    /// `plates`: speed of the upper plate while pressing (m/s).
    pub press_speed_m_s: f64,
    /// `plates`: the longest pull of the upper plate (mm) at `speed_m_s`; the
    /// pull ends earlier once the plates have parted (the upper plate has
    /// carried only its hanging paste over 1 mm). Default 10 (a poured layer
    /// draws out in strands over several mm; 1 before 2026-12-21).
    pub pull_mm: f64,
    /// `plates`: longest settle of the poured layer before pressing (s).
    pub settle_s: f64,
}

impl Default for PulloffSpec {
    fn default() -> Self {
        PulloffSpec {
            geometry: PulloffGeometry::SpherePair,
            substrate: FIBERBOARD_TAPE.into(),
            speed_m_s: 1e-4,
            particle_radius_mm: 0.8,
            radius_spread: 0.0,
            preload_overlap_um: 40.0,
            initial_gap_um: 2.0,
            material_set: MaterialSetRef::default(),
            contact_model: None,
            seed: 0,
            // poured by the factory, as every paste scenario (README,
            // "Scenario `pulloff`")
            fill: Fill::default(),
            time_step_fraction: DEFAULT_FRACTION,
            damping_integration: DampingIntegration::default(),
            fidelity: Fidelity::Quick,
            series_points: 2000,
            plate_mm: [20.0, 20.0],
            surface: PlateSurface::Plate,
            paste_mass_g: None,
            layer_mm: None,
            press_speed_m_s: 0.02,
            pull_mm: 10.0,
            settle_s: 0.3,
        }
    }
}

impl PulloffSpec {
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.fill.validate()?;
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
        if self.geometry != PulloffGeometry::Plates && self.radius_spread != 0.0 {
            return Err(ScenarioError::field(
                "radius_spread",
                "applies to `plates` only (the sphere tests use one radius)",
            ));
        }
        if self.geometry != PulloffGeometry::Plates && !self.surface.is_plate() {
            return Err(ScenarioError::field(
                "surface",
                "applies to `plates` only (the sphere tests meet a plane)",
            ));
        }
        if self.geometry == PulloffGeometry::Plates {
            positive("plate_mm[0]", self.plate_mm[0])?;
            positive("plate_mm[1]", self.plate_mm[1])?;
            let crest = match self.stl() {
                Some(p) => p?.top,
                None => 0.0,
            };
            positive("press_speed_m_s", self.press_speed_m_s)?;
            positive("pull_mm", self.pull_mm)?;
            positive("settle_s", self.settle_s)?;
            if let Some(l) = self.layer_mm {
                positive("layer_mm", l)?;
                if l < 2.0 * self.particle_radius_mm + 1e3 * crest {
                    return Err(ScenarioError::field(
                        "layer_mm",
                        if crest > 0.0 {
                            format!(
                                "must be at least one particle diameter above the surface's highest point ({:.3} mm)",
                                1e3 * crest
                            )
                        } else {
                            "must be at least one particle diameter".into()
                        },
                    ));
                }
            }
            self.paste()?;
            return Ok(());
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

    /// The most work a run is planned to take: for the spheres the approach
    /// and the retraction to past the JKR break; for the plates the settle
    /// cap, the press from over the paste, the relaxation and the longest pull.
    pub(crate) fn planned_work(&self) -> Result<PlannedWork, ScenarioError> {
        if self.geometry == PulloffGeometry::Plates {
            let pst = self.paste()?;
            let ([hx, hy], crest) = self.plates_substrate()?;
            let top0 = pst.column_top([0.9 * hx, 0.9 * hy], crest + 0.05 * pst.radius, &self.fill)
                + 2.0 * pst.radius;
            // the press starts a diameter over the settled paste (run_plates):
            // at most as high as the paste would stand at a solid fraction of
            // 0.05, looser than any poured deposit measured (0.07)
            let volume = super::factory::solid_volume(&pst.radii);
            let top0 = top0.min(crest + volume / (4.0 * hx * hy * 0.05) + 2.0 * pst.r_max);
            let layer = self.layer_mm.map_or(0.0, |l| l * 1e-3);
            let mut phases: Vec<Phase> = pst.pour_phase(&self.fill).into_iter().collect();
            phases.extend([
                Phase::new("settle_s", self.settle_s),
                Phase::new(
                    "press_speed_m_s",
                    (top0 - layer).max(0.0) / self.press_speed_m_s,
                ),
                Phase::new("", PLATES_RELAX_S),
                Phase::new("speed_m_s", self.pull_mm * 1e-3 / self.speed_m_s),
            ]);
            return Ok(PlannedWork::new(pst.count as u64, &pst.ts, phases));
        }
        let set = self.material_set.resolve(self.contact_model.as_ref())?;
        let idx = set
            .material_index(PASTE)
            .map_err(|e| ScenarioError::field("material_set", e))?;
        let r = self.particle_radius_mm * 1e-3;
        let ts = TimeStep::rayleigh([(&set.materials[idx], r)], self.time_step_fraction)
            .ok_or_else(|| ScenarioError::field("time_step_fraction", "gives no time step"))?;
        let pair = self.geometry == PulloffGeometry::SpherePair;
        let other = if pair {
            idx
        } else {
            set.material_index(&self.substrate)
                .map_err(|e| ScenarioError::field("substrate", e))?
        };
        // as the run's simulation mixes them
        let c = set
            .pair_coeffs(idx, other)
            .map_err(|e| ScenarioError::field("substrate", e))?;
        let brk = c.normal.break_separation(if pair { 0.5 * r } else { r });
        let (gap, preload, v) = (
            self.initial_gap_um * 1e-6,
            self.preload_overlap_um * 1e-6,
            self.speed_m_s,
        );
        let phases = vec![
            Phase::new("speed_m_s", (gap + preload) / v),
            Phase::new("speed_m_s", retract_distance(preload, brk) / v),
        ];
        Ok(PlannedWork::new(if pair { 2 } else { 1 }, &ts, phases))
    }

    /// `plates`: the paste between the plates.
    pub fn mass_g(&self) -> f64 {
        self.paste_mass_g
            .unwrap_or(if self.fidelity == Fidelity::Quick {
                0.6
            } else {
                2.0
            })
    }

    pub(crate) fn paste(&self) -> Result<Paste, ScenarioError> {
        Paste::prepare(
            &self.material_set,
            self.contact_model.as_ref(),
            self.particle_radius_mm,
            self.radius_spread,
            self.seed,
            self.time_step_fraction,
            self.mass_g(),
            ("substrate", &self.substrate),
        )
    }

    /// The two bodies put down for a `sphere_pair` or `sphere_wall` run:
    /// the driven spheres a gap apart, the plate for `sphere_wall`, the
    /// contact's figures and the approach and retraction it is driven
    /// through.
    fn spheres(&self) -> Result<SpheresSetup, ScenarioError> {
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
            reorder: false,
            damping_integration: self.damping_integration,
        };
        let sim = Simulation::new(set, particles, &walls, config)?;
        let c = if pair {
            *sim.pair_coeffs(paste_idx, paste_idx).expect("paste pair")
        } else {
            *sim.wall_pair_coeffs(0, paste_idx)
                .expect("paste-substrate pair")
        };
        let r_star = if pair { 0.5 * r } else { r };
        let brk = c.normal.break_separation(r_star);
        Ok(SpheresSetup {
            sim,
            walls,
            ts,
            probe,
            approach_v,
            pair,
            radius: r,
            approach_m: gap + preload,
            retract_m: retract_distance(preload, brk),
            measure: PullMeasure::new(c, r_star, brk),
        })
    }

    pub(crate) fn run(&self, control: &mut RunControl) -> Result<SimResult, ScenarioError> {
        if self.geometry == PulloffGeometry::Plates {
            return self.run_plates(control);
        }
        let SpheresSetup {
            mut sim,
            ts,
            probe,
            approach_v,
            pair,
            radius: r,
            approach_m,
            retract_m,
            mut measure,
            ..
        } = self.spheres()?;
        let v = self.speed_m_s;
        // separation of the surfaces (negative = overlap) and the force on the probe
        let separation = |s: &Simulation| -> f64 {
            if pair {
                (s.state.particles.pos[1] - s.state.particles.pos[0]).norm() - 2.0 * r
            } else {
                s.state.particles.pos[0].x - r
            }
        };
        // force pushing the probe away from the other body (positive = repulsive)
        let force = |s: &Simulation| -> f64 { s.state.particles.force[probe].x };

        let approach_steps = (approach_m / v / ts.dt_s).ceil() as u64;
        let retract_steps = (retract_m / v / ts.dt_s).ceil() as u64;
        let total = approach_steps + retract_steps;
        let every = (total / self.series_points as u64).max(1);
        let mut f_series = Series::default();
        let mut s_series = Series::default();
        let mut k: u64 = 0;
        let mut observe = |s: &Simulation| -> Flow {
            k += 1;
            let (f, d) = (force(s), separation(s));
            if k.is_multiple_of(every) {
                f_series.push(s.state.time, f);
                s_series.push(s.state.time, d);
            }
            measure.sample(f, d, s.state.counters.steps > approach_steps)
        };
        sim.set_phase("approach");
        let mut outcome = sim.run(approach_steps, 1, control, &mut observe);
        if outcome == RunOutcome::Completed {
            // reverse the grips: the probe moves away, its partner (if any) too
            sim.state.particles.vel[probe] = -approach_v;
            if pair {
                sim.state.particles.vel[0] = approach_v;
            }
            sim.set_phase("pull");
            outcome = sim.run(retract_steps, 1, control, &mut observe);
        }
        let scalars = measure.scalars();
        let mut series = BTreeMap::new();
        series.insert("force_n".into(), f_series);
        series.insert("separation_m".into(), s_series);
        Ok(finish(
            control, "pulloff", self, self.seed, &ts, &sim, outcome, scalars, series,
        ))
    }

    /// The spheres' pull-off for another engine (`remora export lammps`):
    /// the bodies as placed and their prescribed motion, the probe's force
    /// and the separation traced at every step. `plates` are refused.
    pub(crate) fn export_case(&self) -> Result<super::ExportCase, ScenarioError> {
        if self.geometry == PulloffGeometry::Plates {
            return Err(ScenarioError::field(
                "geometry",
                "`plates` is not exported: its press depth is measured from the settled layer at run time (85 % of its height by default) and this LAMMPS's fix wall/gran cannot run the settle and the press as runs of their own (it re-maps its damping at every run); export `sphere_pair` or `sphere_wall`",
            ));
        }
        let SpheresSetup {
            sim,
            walls,
            ts,
            probe,
            approach_v,
            pair,
            radius,
            approach_m,
            retract_m,
            ..
        } = self.spheres()?;
        let v = self.speed_m_s;
        let velocities = sim
            .state
            .particles
            .vel
            .iter()
            .map(|u| u.to_array())
            .collect();
        let particle_mass = sim.state.particles.mass[0];
        let count = sim.state.particles.len();
        debug_assert!(approach_v.norm() > 0.0);
        Ok(super::ExportCase {
            kind: "pulloff",
            spec: serde_json::to_value(self).unwrap_or_default(),
            seed: self.seed,
            ts,
            sim,
            walls,
            protocol: super::ExportProtocol::Pull {
                approach_s: approach_m / v,
                retract_s: retract_m / v,
                velocities,
                probe,
                pair,
            },
            radius,
            r_max: radius,
            particle_mass,
            count,
            differences: vec![
                "the grips reverse at the end of the approach's time, between steps where it falls (the engine: after a whole number of steps), and the run goes on to the end of the retraction (the engine stops a quarter of the break separation past the break; the import measures the trace as the engine does, up to there)".into(),
                "this LAMMPS's JKR wall (sphere_wall) does not let go at JKR's break separation: it still pulls where the engine's contact has broken, so an imported sphere_wall run has no break_separation_m (README, \"LAMMPS export\")".into(),
            ],
            layer: None,
        })
    }

    /// The pull-off of `trace` (another engine's run of [`Self::export_case`]:
    /// time, the probe's force and the separation at each step) measured as
    /// [`Self::run`] measures its own, with `sim` the case's bodies as they
    /// ended.
    pub(crate) fn import_trace(
        &self,
        sim: &Simulation,
        trace: &[[f64; 3]],
        control: &mut RunControl,
    ) -> Result<SimResult, ScenarioError> {
        let SpheresSetup {
            ts,
            approach_m,
            mut measure,
            ..
        } = self.spheres()?;
        if trace.is_empty() {
            return Err(ScenarioError::field("trace", "the run traced no step"));
        }
        let approach_s = approach_m / self.speed_m_s;
        let every = (trace.len() as u64 / self.series_points as u64).max(1);
        let mut f_series = Series::default();
        let mut s_series = Series::default();
        for (k, &[t, f, d]) in trace.iter().enumerate() {
            if (k as u64 + 1).is_multiple_of(every) {
                f_series.push(t, f);
                s_series.push(t, d);
            }
            if measure.sample(f, d, t > approach_s) == Flow::Stop {
                break;
            }
        }
        let mut series = BTreeMap::new();
        series.insert("force_n".into(), f_series);
        series.insert("separation_m".into(), s_series);
        Ok(finish(
            control,
            "pulloff",
            self,
            self.seed,
            &ts,
            sim,
            RunOutcome::Completed,
            measure.scalars(),
            series,
        ))
    }
}

/// A `sphere_pair` or `sphere_wall` run put down ([`PulloffSpec::spheres`]).
struct SpheresSetup {
    sim: Simulation,
    walls: Vec<Wall>,
    ts: TimeStep,
    /// The sphere whose force is measured, and its approach velocity.
    probe: usize,
    approach_v: Vec3,
    pair: bool,
    radius: f64,
    /// How far the bodies are driven together and then apart (m).
    approach_m: f64,
    retract_m: f64,
    measure: PullMeasure,
}

/// What a pull-off measures from the probe's force and the separation at
/// each step (the engine's own, or another engine's trace).
struct PullMeasure {
    c: crate::dem::contact::PairCoeffs,
    r_star: f64,
    brk: f64,
    min_f: f64,
    max_f: f64,
    sep_at_min: f64,
    zero_load_overlap: f64,
    break_sep: f64,
    prev: Option<(f64, f64)>,
}

impl PullMeasure {
    fn new(c: crate::dem::contact::PairCoeffs, r_star: f64, brk: f64) -> Self {
        PullMeasure {
            c,
            r_star,
            brk,
            min_f: f64::INFINITY,
            max_f: f64::NEG_INFINITY,
            sep_at_min: 0.0,
            zero_load_overlap: f64::NAN,
            break_sep: f64::NAN,
            prev: None,
        }
    }

    /// One step's force `f` on the probe (positive = repulsive) and
    /// separation `d` (negative = overlap), `pulling` once the grips have
    /// reversed; `Stop` once the contact has broken and the probe is a
    /// quarter of the break separation past it.
    fn sample(&mut self, f: f64, d: f64, pulling: bool) -> Flow {
        self.max_f = self.max_f.max(f);
        if pulling {
            if f < self.min_f {
                self.min_f = f;
                self.sep_at_min = d;
            }
            if let Some((pf, pd)) = self.prev {
                if pf > 0.0 && f <= 0.0 && self.zero_load_overlap.is_nan() {
                    // linear interpolation of the zero crossing
                    self.zero_load_overlap = -(pd + (d - pd) * pf / (pf - f));
                }
                if pf < 0.0 && f == 0.0 && self.break_sep.is_nan() {
                    self.break_sep = pd;
                }
            }
            self.prev = Some((f, d));
            if !self.break_sep.is_nan() && d > self.break_sep + 0.25 * self.brk.max(1e-6) {
                return Flow::Stop;
            }
        }
        Flow::Continue
    }

    fn scalars(&self) -> BTreeMap<String, f64> {
        let c = &self.c;
        let theory = c.normal.pulloff_force(self.r_star);
        let mut scalars = BTreeMap::new();
        let peak = if self.min_f < 0.0 { -self.min_f } else { 0.0 };
        scalars.insert("peak_force_n".into(), peak);
        scalars.insert("pulloff_theory_n".into(), theory);
        if theory > 0.0 {
            scalars.insert(
                "pulloff_error_percent".into(),
                (peak - theory) / theory * 100.0,
            );
        }
        scalars.insert("separation_at_peak_m".into(), self.sep_at_min);
        scalars.insert("max_compressive_force_n".into(), self.max_f.max(0.0));
        if !self.zero_load_overlap.is_nan() {
            scalars.insert("zero_load_overlap_m".into(), self.zero_load_overlap);
        }
        if !self.break_sep.is_nan() {
            scalars.insert("break_separation_m".into(), self.break_sep);
        }
        scalars.insert("break_separation_theory_m".into(), self.brk);
        scalars.insert("effective_radius_m".into(), self.r_star);
        scalars.insert("surface_energy_j_m2".into(), c.normal.gamma);
        scalars.insert("effective_modulus_pa".into(), c.normal.e_star);
        scalars
    }
}

/// How far the spheres are driven apart: out of the preload and past the
/// JKR break separation `brk` (m).
fn retract_distance(preload: f64, brk: f64) -> f64 {
    preload + brk + 0.5 * brk.max(1e-6) + 1e-6
}
