//! What every paste scenario sets up the same way: the material set (with the
//! contact-model override), the paste material, the substrate pair, the time
//! step from the paste particle's Rayleigh time, and the particle count of a
//! paste mass. One place for these checks, so every kind names the same fields.

use super::super::contact::ContactModelSpec;
use super::super::materials::{Material, MaterialSet, PASTE};
use super::super::particles::{ParticleInit, Particles};
use super::super::timestep::TimeStep;
use super::super::vec3::Vec3;
use super::super::world::{DampingIntegration, SimConfig, Simulation};
use super::factory::{fill_box, loose_column, Region, Rng};
use super::limits::Phase;
use super::pour::Pour;
use super::{positive, MaterialSetRef, ScenarioError};
use serde::{Deserialize, Serialize};

/// The most particles one scenario may hold.
pub const MAX_PARTICLES: f64 = 2.0e6;

pub(crate) struct Paste {
    pub set: MaterialSet,
    pub index: u16,
    pub material: Material,
    /// Nominal (mean) particle radius (m).
    pub radius: f64,
    /// Largest radius of the size distribution (m): placement spacing.
    pub r_max: f64,
    /// Every particle's radius (m), `count` of them.
    pub radii: Vec<f64>,
    pub ts: TimeStep,
    /// Mean mass of one particle (kg): `particle_mass · count` is the paste's mass.
    pub particle_mass: f64,
    /// Particles making up the requested paste mass.
    pub count: usize,
}

impl Paste {
    /// Resolves and checks everything; `substrate` is (field, material name)
    /// of the wall the paste meets. With `radius_spread` s > 0 the radii are
    /// spread uniformly over r(1 ± s) (stratified, in a seeded random order), the
    /// count matches the mass with the mean r³ = r³(1 + s²), and the time step
    /// follows the smallest particle.
    #[allow(clippy::too_many_arguments)]
    pub fn prepare(
        set: &MaterialSetRef,
        model: Option<&ContactModelSpec>,
        radius_mm: f64,
        radius_spread: f64,
        seed: u64,
        time_step_fraction: f64,
        mass_g: f64,
        substrate: (&str, &str),
    ) -> Result<Paste, ScenarioError> {
        positive("particle_radius_mm", radius_mm)?;
        if !(radius_spread.is_finite() && (0.0..=0.5).contains(&radius_spread)) {
            return Err(ScenarioError::field(
                "radius_spread",
                format!("must lie in [0, 0.5] (got {radius_spread})"),
            ));
        }
        positive("time_step_fraction", time_step_fraction)?;
        if time_step_fraction > 1.0 {
            return Err(ScenarioError::field(
                "time_step_fraction",
                "must be at most 1",
            ));
        }
        positive("paste_mass_g", mass_g)?;
        let set = set.resolve(model)?;
        let index = set.material_index(PASTE).map_err(|_| {
            ScenarioError::field("material_set", "has no `polymer` (paste) material")
        })?;
        let (field, name) = substrate;
        set.interaction(PASTE, name)
            .map_err(|_| ScenarioError::field(field, format!("unknown material `{name}`")))?;
        let material = set.materials[index].clone();
        let radius = radius_mm * 1e-3;
        let s = radius_spread;
        let ts = TimeStep::rayleigh([(&material, radius * (1.0 - s))], time_step_fraction)
            .ok_or_else(|| ScenarioError::field("time_step_fraction", "gives no time step"))?;
        let mass_of =
            |r: f64| material.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let n = (mass_g * 1e-3 / (mass_of(radius) * (1.0 + s * s))).round();
        if n < 1.0 {
            return Err(ScenarioError::field(
                "paste_mass_g",
                "is less than one particle",
            ));
        }
        if n > MAX_PARTICLES {
            return Err(ScenarioError::field(
                "paste_mass_g",
                format!("needs {n} particles (at most 2,000,000)"),
            ));
        }
        let count = n as usize;
        let mut radii: Vec<f64> = (0..count)
            .map(|k| radius * (1.0 + s * (2.0 * (k as f64 + 0.5) / count as f64 - 1.0)))
            .collect();
        if s > 0.0 {
            // Fisher–Yates with the scenario's seed: sizes mixed through the pour
            let mut rng = Rng::new(seed ^ 0xA5A5_5A5A_0F0F_F0F0);
            for k in (1..count).rev() {
                let j = (rng.uniform() * (k + 1) as f64) as usize;
                radii.swap(k, j.min(k));
            }
        }
        let particle_mass = radii.iter().map(|&r| mass_of(r)).sum::<f64>() / count as f64;
        Ok(Paste {
            set,
            index: index as u16,
            material,
            radius,
            r_max: radius * (1.0 + s),
            radii,
            ts,
            particle_mass,
            count,
        })
    }
}

/// The step-loop settings every paste scenario uses: the paste's time step,
/// gravity along −z, a skin of a quarter radius, slots reordered by cell.
pub(crate) fn settling_config(
    ts: &TimeStep,
    radius: f64,
    damping_integration: DampingIntegration,
) -> SimConfig {
    SimConfig {
        dt: ts.dt_s,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.25 * radius,
        reorder: true,
        damping_integration,
    }
}

/// How a paste scenario puts its paste down before it settles (`fill` in
/// every paste scenario's spec).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Fill {
    /// Sites on a cubic lattice of pitch 2.1 r_max, jittered by 5 %, bottom
    /// layers first (the default before 2026-12-18: a cohesive paste's
    /// settled bed keeps much of the lattice).
    Lattice,
    /// A random loose column at rest of the given solid fraction that
    /// collapses under gravity: the protocol of LAMMPS's
    /// `peers/lammps/bulk/gen_column.py` (random sequential addition, 5 % gap).
    LooseColumn { solid_fraction: f64 },
    /// EDEM's dynamic factory: the paste created over time at `rate_g_s`, at
    /// random free positions in a volume whose floor is `height_mm` above the
    /// target (the substrate's highest point; the beaker's rim), each particle
    /// moving down at `speed_m_s`, until the dose is in (see `pour.rs`); a
    /// heap that comes within five radii of the factory's floor lifts it
    /// (a pour held over a growing heap).
    /// The default (50 g/s, 20 mm, at rest), as the paper fills its beaker and
    /// doses its plates with EDEM's particle factory.
    Factory {
        /// Mass rate (g/s).
        #[serde(default = "default_rate_g_s")]
        rate_g_s: f64,
        /// Drop height: the factory's floor over the target (mm).
        #[serde(default = "default_height_mm")]
        height_mm: f64,
        /// Initial downward speed (m/s).
        #[serde(default)]
        speed_m_s: f64,
        /// Time between two batches (ms), EDEM's generation interval: a
        /// placement detail that the result must not depend on.
        #[serde(default = "default_interval_ms")]
        interval_ms: f64,
        /// Random tries to place one particle before it waits for the next
        /// batch (EDEM's "max attempts to place particle"): a placement detail.
        #[serde(default = "default_max_attempts")]
        max_attempts: u32,
    },
}

impl Default for Fill {
    fn default() -> Self {
        Fill::Factory {
            rate_g_s: DEFAULT_RATE_G_S,
            height_mm: DEFAULT_HEIGHT_MM,
            speed_m_s: 0.0,
            interval_ms: DEFAULT_INTERVAL_MS,
            max_attempts: DEFAULT_MAX_ATTEMPTS,
        }
    }
}

fn default_rate_g_s() -> f64 {
    DEFAULT_RATE_G_S
}

fn default_height_mm() -> f64 {
    DEFAULT_HEIGHT_MM
}

fn default_interval_ms() -> f64 {
    DEFAULT_INTERVAL_MS
}

fn default_max_attempts() -> u32 {
    DEFAULT_MAX_ATTEMPTS
}

/// A factory's default time between batches (ms).
pub const DEFAULT_INTERVAL_MS: f64 = 2.0;
/// A factory's default tries to place one particle in a batch.
pub const DEFAULT_MAX_ATTEMPTS: u32 = 40;

/// A factory's default mass rate (g/s).
pub const DEFAULT_RATE_G_S: f64 = 50.0;
/// A factory's default drop height over its target (mm).
pub const DEFAULT_HEIGHT_MM: f64 = 20.0;

/// What a paste scenario puts down at the start: the particles, the top of
/// what was put down (m; a factory's volume top), and for a factory the pour
/// that creates the paste during the run.
pub(crate) struct PutDown {
    pub particles: Particles,
    pub top: f64,
    pub pour: Option<Pour>,
}

impl Fill {
    /// Checks the fill's fields; the error names `fill.FIELD`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        match *self {
            Fill::Lattice => Ok(()),
            Fill::Factory {
                rate_g_s,
                height_mm,
                speed_m_s,
                interval_ms,
                max_attempts,
            } => {
                if !(interval_ms.is_finite() && interval_ms > 0.0 && interval_ms <= 100.0) {
                    return Err(ScenarioError::field(
                        "fill.interval_ms",
                        format!("must lie in (0, 100] ms (got {interval_ms})"),
                    ));
                }
                if !(1..=10_000).contains(&max_attempts) {
                    return Err(ScenarioError::field(
                        "fill.max_attempts",
                        format!("must lie in 1..=10000 (got {max_attempts})"),
                    ));
                }
                if !(rate_g_s.is_finite() && rate_g_s > 0.0 && rate_g_s <= 1e4) {
                    return Err(ScenarioError::field(
                        "fill.rate_g_s",
                        format!("must lie in (0, 10000] g/s (got {rate_g_s})"),
                    ));
                }
                if !(height_mm.is_finite() && (0.0..=1000.0).contains(&height_mm)) {
                    return Err(ScenarioError::field(
                        "fill.height_mm",
                        format!("must lie in [0, 1000] mm (got {height_mm})"),
                    ));
                }
                if !(speed_m_s.is_finite() && (0.0..=10.0).contains(&speed_m_s)) {
                    return Err(ScenarioError::field(
                        "fill.speed_m_s",
                        format!("must lie in [0, 10] m/s (got {speed_m_s})"),
                    ));
                }
                Ok(())
            }
            Fill::LooseColumn { solid_fraction } => {
                if solid_fraction > 0.0 && solid_fraction <= 0.3 {
                    Ok(())
                } else {
                    Err(ScenarioError::field(
                        "fill.solid_fraction",
                        format!(
                            "must lie in (0, 0.3] (got {solid_fraction}); random sequential addition with a 5 % gap jams near 0.33"
                        ),
                    ))
                }
            }
        }
    }
}

impl Paste {
    /// The paste placed by a random `fill` in `region` from height `z0` up, at
    /// rest, and the column's top (m); `None` for the lattice, whose column
    /// each scenario lays out itself.
    pub fn random_column(
        &self,
        fill: &Fill,
        region: Region,
        z0: f64,
        seed: u64,
    ) -> Option<Result<(Particles, f64), ScenarioError>> {
        let Fill::LooseColumn { solid_fraction } = *fill else {
            return None;
        };
        let placed = loose_column(region, z0, &self.radii, solid_fraction, &mut Rng::new(seed))
            .map_err(|e| ScenarioError::field("fill", e));
        Some(placed.map(|(sites, top)| {
            let mut particles = Particles::default();
            for (p, &r) in sites.into_iter().zip(&self.radii) {
                particles.push(ParticleInit::at(
                    p,
                    r,
                    self.material.density_kg_m3,
                    self.index,
                ));
            }
            (particles, top)
        }))
    }

    /// The factory of a `fill: factory` over `region`, its floor `height_mm`
    /// above `target` (m); `None` for the other fills.
    pub fn pour(&self, fill: &Fill, region: Region, target: f64, seed: u64) -> Option<Pour> {
        let Fill::Factory {
            rate_g_s,
            height_mm,
            speed_m_s,
            interval_ms,
            max_attempts,
        } = *fill
        else {
            return None;
        };
        Some(
            Pour::new(
                region,
                target + 1e-3 * height_mm,
                self.radii.clone(),
                self.material.density_kg_m3,
                self.index,
                1e-3 * rate_g_s,
                speed_m_s,
                seed,
            )
            .with_placement(1e-3 * interval_ms, max_attempts as usize),
        )
    }

    /// The pour's share of the planned work (its dose at its rate, and the
    /// fall from the factory), for a `fill: factory`.
    pub fn pour_phase(&self, fill: &Fill) -> Option<Phase> {
        let Fill::Factory {
            rate_g_s,
            height_mm,
            ..
        } = *fill
        else {
            return None;
        };
        let dose_g = 1e3 * self.particle_mass * self.count as f64;
        let fall = (2.0 * 1e-3 * height_mm / 9.81).sqrt();
        Some(Phase::new("fill.rate_g_s", dose_g / rate_g_s + fall))
    }

    /// The top (m) of the column [`Paste::column`] would put down over the
    /// rectangle of half extents `half` from `z0`, without placing it: the
    /// lattice's exactly, a loose column's from its solid fraction.
    pub fn column_top(&self, half: [f64; 2], z0: f64, fill: &Fill) -> f64 {
        let [hx, hy] = half;
        if let Some(p) = self.pour(fill, Region::Rect { hx, hy }, z0, 0) {
            return p.top() + self.r_max;
        }
        if let Fill::LooseColumn { solid_fraction } = *fill {
            let volume = super::factory::solid_volume(&self.radii);
            return z0 + volume / (4.0 * hx * hy * solid_fraction) + 2.0 * self.r_max;
        }
        let pitch = 2.0 * self.r_max * 1.05;
        let per_layer = ((2.0 * hx / pitch).floor() * (2.0 * hy / pitch).floor()).max(1.0);
        let layers = (self.count as f64 / per_layer).ceil() + 1.0;
        z0 + layers * pitch + 2.0 * self.radius
    }

    /// The paste as particles in a column over the rectangle of half extents
    /// `half` (m), from height `z0` up, tall enough for the count: a seeded
    /// lattice without overlap (spacing from the largest radius), bottom layers
    /// first, a loose column, or (a factory) nothing yet and the pour that
    /// creates the paste from `z0` + `height_mm` during the run.
    pub fn column(
        &self,
        half: [f64; 2],
        z0: f64,
        seed: u64,
        fill: &Fill,
    ) -> Result<PutDown, ScenarioError> {
        let [hx, hy] = half;
        if let Some(pour) = self.pour(fill, Region::Rect { hx, hy }, z0, seed) {
            return Ok(PutDown {
                particles: Particles::default(),
                top: pour.top() + self.r_max,
                pour: Some(pour),
            });
        }
        if let Some(placed) = self.random_column(fill, Region::Rect { hx, hy }, z0, seed) {
            return placed.map(|(particles, top)| PutDown {
                particles,
                top,
                pour: None,
            });
        }
        let lo = Vec3::new(-hx, -hy, z0);
        let hi = Vec3::new(hx, hy, self.column_top(half, z0, fill));
        let sites = fill_box(lo, hi, self.r_max, self.count, 0.05, &mut Rng::new(seed))
            .map_err(|e| ScenarioError::field("paste_mass_g", e))?;
        let mut particles = Particles::default();
        for (p, &r) in sites.into_iter().zip(&self.radii) {
            particles.push(ParticleInit::at(
                p,
                r,
                self.material.density_kg_m3,
                self.index,
            ));
        }
        Ok(PutDown {
            particles,
            top: hi.z,
            pour: None,
        })
    }
}

/// The free surface of a paste over the rectangle |x| < half[0], |y| < half[1]
/// cut into cells of about `cell` (at least one per side): per occupied cell
/// the highest particle top; their mean (m; 0 when no cell is occupied). A
/// mean over cells, so that one tall strand of a poured deposit does not set it.
pub(crate) fn surface_height(s: &Simulation, half: [f64; 2], cell: f64) -> f64 {
    let [nx, ny] = half.map(|h| ((2.0 * h) / cell).floor().max(1.0) as usize);
    let mut top = vec![f64::NEG_INFINITY; nx * ny];
    for (p, rr) in s.state.particles.pos.iter().zip(&s.state.particles.radius) {
        let (fx, fy) = (
            (p.x + half[0]) / (2.0 * half[0]),
            (p.y + half[1]) / (2.0 * half[1]),
        );
        if !(0.0..1.0).contains(&fx) || !(0.0..1.0).contains(&fy) {
            continue;
        }
        let k = (fy * ny as f64) as usize * nx + (fx * nx as f64) as usize;
        top[k] = top[k].max(p.z + rr);
    }
    let occupied: Vec<f64> = top.into_iter().filter(|t| t.is_finite()).collect();
    if occupied.is_empty() {
        0.0
    } else {
        occupied.iter().sum::<f64>() / occupied.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prep(spread: f64, seed: u64) -> Result<Paste, ScenarioError> {
        Paste::prepare(
            &MaterialSetRef::default(),
            None,
            1.0,
            spread,
            seed,
            0.1,
            5.0,
            ("substrate", "galvanized_steel"),
        )
    }

    #[test]
    fn every_paste_scenario_takes_a_fill_and_names_a_bad_one() {
        use super::super::ScenarioSpec;
        for kind in ["drip_droop", "rib_drop", "bulk_density", "pulloff"] {
            let mut v = serde_json::json!({"kind": kind});
            if kind == "pulloff" {
                v["geometry"] = "plates".into();
            }
            // the factory is the default of every one (the plates' too since
            // 2026-12-21), written out with its parameters
            let s: ScenarioSpec = serde_json::from_value(v.clone()).unwrap();
            let default = serde_json::json!({"type": "factory", "rate_g_s": DEFAULT_RATE_G_S,
                "height_mm": DEFAULT_HEIGHT_MM, "speed_m_s": 0.0,
                "interval_ms": DEFAULT_INTERVAL_MS, "max_attempts": DEFAULT_MAX_ATTEMPTS});
            assert_eq!(serde_json::to_value(&s).unwrap()["fill"], default, "{kind}");
            // the lattice is one explicit option
            v["fill"] = serde_json::json!({"type": "lattice"});
            let s: ScenarioSpec = serde_json::from_value(v.clone()).unwrap();
            s.validate().unwrap();
            assert_eq!(
                serde_json::to_value(&s).unwrap()["fill"],
                v["fill"],
                "{kind}"
            );
            v["fill"] = serde_json::json!({"type": "loose_column", "solid_fraction": 0.25});
            let s: ScenarioSpec = serde_json::from_value(v.clone()).unwrap();
            s.validate().unwrap();
            assert_eq!(
                serde_json::to_value(&s).unwrap()["fill"],
                v["fill"],
                "{kind}"
            );
            v["fill"]["solid_fraction"] = 0.45.into();
            let s: ScenarioSpec = serde_json::from_value(v.clone()).unwrap();
            let e = s.validate().unwrap_err().to_string();
            assert!(e.starts_with("fill.solid_fraction:"), "{kind}: {e}");
            // the factory: its defaults written out, each field checked by name
            v["fill"] = serde_json::json!({"type": "factory"});
            let s: ScenarioSpec = serde_json::from_value(v.clone()).unwrap();
            s.validate().unwrap();
            assert_eq!(
                serde_json::to_value(&s).unwrap()["fill"],
                serde_json::json!({"type": "factory", "rate_g_s": DEFAULT_RATE_G_S,
                    "height_mm": DEFAULT_HEIGHT_MM, "speed_m_s": 0.0,
                    "interval_ms": DEFAULT_INTERVAL_MS, "max_attempts": DEFAULT_MAX_ATTEMPTS}),
                "{kind}"
            );
            assert!(s
                .planned_work()
                .unwrap()
                .phases
                .iter()
                .any(|p| p.field == "fill.rate_g_s"));
            for (field, bad) in [
                ("rate_g_s", serde_json::json!(0.0)),
                ("height_mm", serde_json::json!(-1.0)),
                ("speed_m_s", serde_json::json!(11.0)),
                ("interval_ms", serde_json::json!(0.0)),
                ("max_attempts", serde_json::json!(0)),
            ] {
                let mut w = v.clone();
                w["fill"][field] = bad;
                let s: ScenarioSpec = serde_json::from_value(w).unwrap();
                let e = s.validate().unwrap_err().to_string();
                assert!(e.starts_with(&format!("fill.{field}:")), "{kind}: {e}");
            }
            v["fill"] = serde_json::json!({"type": "poured"});
            assert!(serde_json::from_value::<ScenarioSpec>(v).is_err(), "{kind}");
        }
    }

    #[test]
    fn a_loose_column_paste_is_placed_without_overlap_and_by_seed() {
        let p = prep(0.2, 1).unwrap();
        let fill = Fill::LooseColumn {
            solid_fraction: 0.2,
        };
        let PutDown {
            particles: a, top, ..
        } = p.column([0.01, 0.01], 0.0, 5, &fill).unwrap();
        let b = p.column([0.01, 0.01], 0.0, 6, &fill).unwrap().particles;
        assert_eq!(a.len(), p.count);
        assert_ne!(a.pos, b.pos);
        for (k, q) in a.pos.iter().enumerate() {
            assert!(q.z <= top && q.x.abs() < 0.01);
            for (j, o) in a.pos.iter().enumerate().skip(k + 1) {
                assert!((*q - *o).norm() >= a.radius[k] + a.radius[j], "overlap");
            }
        }
    }

    #[test]
    fn a_size_distribution_keeps_the_mass_and_steps_for_the_smallest() {
        let one = prep(0.0, 1).unwrap();
        assert!(one.radii.iter().all(|&r| r == 1e-3));
        let p = prep(0.3, 1).unwrap();
        let (lo, hi) = p
            .radii
            .iter()
            .fold((1.0f64, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
        assert!(lo >= 0.7e-3 - 1e-12 && hi <= 1.3e-3 + 1e-12 && (p.r_max - 1.3e-3).abs() < 1e-15);
        assert!(lo < 0.72e-3 && hi > 1.28e-3, "the whole range is used");
        // the paste's mass within one particle
        let total = p.particle_mass * p.count as f64;
        assert!((total - 5e-3).abs() < p.particle_mass, "{total}");
        // the Rayleigh time scales with the radius: the smallest sets the step
        assert!((p.ts.dt_s / one.ts.dt_s - 0.7).abs() < 1e-9);
        // seeded: the same order for the same seed, another for another
        assert_eq!(p.radii, prep(0.3, 1).unwrap().radii);
        assert_ne!(p.radii, prep(0.3, 2).unwrap().radii);
        let e = prep(0.6, 1).err().unwrap().to_string();
        assert!(e.starts_with("radius_spread:"), "{e}");
    }
}
