//! A scenario as another engine must run it (`remora export lammps`): the
//! paste as placed, the walls, the materials, the time step and the protocol;
//! and the scenario's own measurement of a bed that engine computed (`remora
//! import lammps`), so that both codes' figures come from one piece of code.

use super::super::particles::Particles;
use super::super::timestep::TimeStep;
use super::super::vec3::Vec3;
use super::super::walls::{Rotation, Wall};
use super::super::world::{RunControl, RunOutcome, Simulation};
use super::paste::Fill;
use super::protocol::Outcome;
use super::turn_test::TurnRun;
use super::{ScenarioError, ScenarioSpec, Series, SimResult};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// What acts after the paste is placed, as the exported deck runs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ExportProtocol {
    /// Settle under gravity for `settle_s` (the whole of it: the deck has no
    /// at-rest stop, see [`ExportCase::differences`]).
    Settle { settle_s: f64 },
    /// Settle for `settle_s`, press with `press` if there is one, then turn
    /// wall `wall` by `rotation` (its `start_s` counted from the turn's
    /// start, [`ExportProtocol::turn_start_s`]) and hold until `hold_s` after
    /// the turn began. A particle lower than the wall's lowest `corners`
    /// (body frame, m) less `drop_margin_m` has dropped and is removed.
    TurnHold {
        settle_s: f64,
        wall: usize,
        rotation: Rotation,
        hold_s: f64,
        corners: Vec<[f64; 3]>,
        drop_margin_m: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        press: Option<ExportPress>,
    },
    /// A pull-off under displacement control, no gravity: each particle
    /// moves at its `velocities` entry (m/s) for `approach_s`, then at minus
    /// it for `retract_s`; the force on particle `probe` (index) along x and
    /// the surfaces' separation (between the two spheres when `pair`, else
    /// from the plane x = 0) are traced at every step.
    Pull {
        approach_s: f64,
        retract_s: f64,
        velocities: Vec<[f64; 3]>,
        probe: usize,
        pair: bool,
    },
}

/// The press of a turn test as another engine runs it: wall `wall` (a
/// non-stick plate facing down, its centre at `z0`, m) comes down to `to_z`
/// at `speed_m_s`, stays there `hold_s` and goes up to `lift_z` at
/// `lift_speed_m_s`, from the settle's end; the turn starts when it is up.
/// The largest force the paste puts on it is the run's `press_force_n`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportPress {
    pub wall: usize,
    pub z0: f64,
    pub to_z: f64,
    pub lift_z: f64,
    pub speed_m_s: f64,
    pub hold_s: f64,
    pub lift_speed_m_s: f64,
}

impl ExportPress {
    /// The plate's descent, hold and lift (s).
    pub fn phases_s(&self) -> [f64; 3] {
        [
            (self.z0 - self.to_z).max(0.0) / self.speed_m_s,
            self.hold_s,
            (self.lift_z - self.to_z).max(0.0) / self.lift_speed_m_s,
        ]
    }

    pub fn duration_s(&self) -> f64 {
        self.phases_s().iter().sum()
    }
}

impl ExportProtocol {
    /// Simulated time from the placed paste to the end (s).
    pub fn duration_s(&self) -> f64 {
        match self {
            ExportProtocol::Settle { settle_s } => *settle_s,
            ExportProtocol::TurnHold { hold_s, .. } => self.turn_start_s() + hold_s,
            ExportProtocol::Pull {
                approach_s,
                retract_s,
                ..
            } => approach_s + retract_s,
        }
    }

    /// When the turn starts (s from the placed paste): after the settle and
    /// the press; the end for a settle alone.
    pub fn turn_start_s(&self) -> f64 {
        match self {
            ExportProtocol::Settle { settle_s } => *settle_s,
            ExportProtocol::TurnHold {
                settle_s, press, ..
            } => settle_s + press.as_ref().map_or(0.0, ExportPress::duration_s),
            ExportProtocol::Pull { .. } => self.duration_s(),
        }
    }
}

/// A scenario put down and ready to run: `sim` holds the placed particles,
/// the walls (`walls`, as specified), the materials and the configuration.
pub struct ExportCase {
    pub kind: &'static str,
    /// The spec as run (defaults filled in).
    pub spec: serde_json::Value,
    pub seed: u64,
    pub ts: TimeStep,
    pub sim: Simulation,
    pub walls: Vec<Wall>,
    pub protocol: ExportProtocol,
    /// Mean particle radius and largest radius (m).
    pub radius: f64,
    pub r_max: f64,
    /// Mean particle mass (kg) and the number of particles put in.
    pub particle_mass: f64,
    pub count: usize,
    /// Where the engine's own run of this spec does something the deck
    /// does not (one line each).
    pub differences: Vec<String>,
    /// A wall the other engine gets as a layer of frozen spheres (a shape
    /// it has no granular wall for), when there is one.
    pub layer: Option<ParticleLayer>,
}

/// A wall's surface as a layer of spheres for an engine that has no
/// granular wall of its shape (LAMMPS and the ribbed tape, or a user's STL):
/// spheres of `radius` with their centres `radius` under the surface along
/// its normal, about `spacing` apart over the surface (so they overlap and
/// the union's top follows the surface), frozen to the wall and moved with
/// it. A sphere–sphere contact has the effective radius
/// R* = R·r/(R + r) where the wall gives R* = R; the deck scales each
/// paste–layer contact so that one of them is a sphere–plane contact of the
/// paste's mean radius (see `lammps_deck`), and says what that leaves.
#[derive(Debug, Clone)]
pub struct ParticleLayer {
    /// The wall (index into [`ExportCase::walls`]) the layer stands for.
    pub wall: usize,
    /// The layer spheres' radius (m), and the paste radius its contacts are
    /// scaled for.
    pub radius: f64,
    pub paste_radius: f64,
    /// The centres' spacing over the surface (m).
    pub spacing: f64,
    /// Sphere centres (m, the wall's frame at the start).
    pub centers: Vec<Vec3>,
    /// How far the layer's surface (the union of its spheres) rises above
    /// the wall's and falls below it between spheres, at most over the
    /// sampled interior (m): its geometric error.
    pub rise_m: f64,
    pub dip_m: f64,
}

/// Grid cells of size `cell` holding points, to find those near a point.
struct PointGrid {
    cell: f64,
    map: HashMap<(i64, i64, i64), Vec<u32>>,
}

impl PointGrid {
    fn new(cell: f64) -> Self {
        PointGrid {
            cell,
            map: HashMap::new(),
        }
    }
    fn key(&self, p: Vec3) -> (i64, i64, i64) {
        (
            (p.x / self.cell).floor() as i64,
            (p.y / self.cell).floor() as i64,
            (p.z / self.cell).floor() as i64,
        )
    }
    fn insert(&mut self, p: Vec3, i: u32) {
        self.map.entry(self.key(p)).or_default().push(i);
    }
    /// The points within `reach` cells of `p`'s cell.
    fn near(&self, p: Vec3, reach: i64) -> impl Iterator<Item = u32> + '_ {
        let (a, b, c) = self.key(p);
        (-reach..=reach).flat_map(move |i| {
            (-reach..=reach).flat_map(move |j| {
                (-reach..=reach).flat_map(move |k| {
                    self.map
                        .get(&(a + i, b + j, c + k))
                        .into_iter()
                        .flatten()
                        .copied()
                })
            })
        })
    }
}

impl ParticleLayer {
    /// The layer under the surface z = `height`(x, y) (m) over
    /// [−half, half] for paste of mean radius `paste_radius`: spheres of half
    /// that radius, spaced by their radius (so that the union's dips between
    /// spheres are a fraction of a paste radius), placed greedily from a grid
    /// three times finer so the spacing holds on the ribs' flanks too.
    /// Normals by central differences, so any height field will do.
    pub fn under_surface(
        wall: usize,
        height: &dyn Fn(f64, f64) -> f64,
        half: [f64; 2],
        paste_radius: f64,
    ) -> ParticleLayer {
        let radius = 0.5 * paste_radius;
        let spacing = radius;
        let e = 0.05 * radius;
        let center = |x: f64, y: f64| {
            let hx = (height(x + e, y) - height(x - e, y)) / (2.0 * e);
            let hy = (height(x, y + e) - height(x, y - e)) / (2.0 * e);
            let n = Vec3::new(-hx, -hy, 1.0).normalized();
            Vec3::new(x, y, height(x, y)) - n * radius
        };
        let fine = spacing / 3.0;
        let steps = |h: f64| ((2.0 * h / fine).ceil() as usize).max(1);
        let (nx, ny) = (steps(half[0]), steps(half[1]));
        let mut grid = PointGrid::new(spacing);
        let mut centers: Vec<Vec3> = Vec::new();
        for j in 0..=ny {
            let y = -half[1] + 2.0 * half[1] * j as f64 / ny as f64;
            for i in 0..=nx {
                let x = -half[0] + 2.0 * half[0] * i as f64 / nx as f64;
                let c = center(x, y);
                let taken = grid
                    .near(c, 1)
                    .any(|k| (centers[k as usize] - c).norm() < spacing);
                if !taken {
                    grid.insert(c, centers.len() as u32);
                    centers.push(c);
                }
            }
        }
        // the union's surface against the wall's, on the interior
        let (mut rise, mut dip) = (0.0f64, 0.0f64);
        let sample = (spacing / 4.0).max(2.0 * half[0].max(half[1]) / 2000.0);
        let reach = ((radius + spacing) / spacing).ceil() as i64;
        let (mx, my) = (half[0] - 2.0 * spacing, half[1] - 2.0 * spacing);
        let mut y = -my;
        while y <= my {
            let mut x = -mx;
            while x <= mx {
                let s = Vec3::new(x, y, height(x, y));
                let d = grid
                    .near(s, reach)
                    .map(|k| (centers[k as usize] - s).norm())
                    .fold(f64::INFINITY, f64::min)
                    - radius;
                if d.is_finite() {
                    rise = rise.max(-d);
                    dip = dip.max(d);
                }
                x += sample;
            }
            y += sample;
        }
        ParticleLayer {
            wall,
            radius,
            paste_radius,
            spacing,
            centers,
            rise_m: rise,
            dip_m: dip,
        }
    }
}

/// A bed another engine computed from an [`ExportCase`]: the particles left
/// at the end, by the id the case gave them (`Particles::id`), with their
/// positions and velocities, and what its log recorded.
#[derive(Debug, Clone, Default)]
pub struct ImportedRun {
    pub particles: HashMap<u32, (Vec3, Vec3)>,
    /// Simulated time at the end (s).
    pub time_s: f64,
    pub steps: u64,
    pub wall_s: f64,
    /// Paste mass still in the run over time (kg), when the log has it.
    pub mass: Series,
    /// The largest force the paste put on the press plate (N), for a deck
    /// with a press.
    pub press_force_n: Option<f64>,
    /// A pull-off's trace: time (s), the probe's force (N, positive =
    /// repulsive) and the separation (m) at each step.
    pub trace: Vec<[f64; 3]>,
    /// Where the trace was cut (time s, separation m): the other engine's
    /// force went non-finite there.
    pub trace_cut: Option<(f64, f64)>,
}

fn refuse(field: &str, why: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::field(field, why)
}

/// What a turn test's deck runs whole that the engine stops once at rest.
pub(super) fn turn_hold_differences(settle_s: f64, hold_s: f64, full_hold: bool) -> Vec<String> {
    vec![if full_hold {
        format!(
            "the settle runs its whole {settle_s} s: the engine stops it once the bed is at rest"
        )
    } else {
        format!(
            "the settle runs its whole {settle_s} s and the hold its whole {hold_s} s: the engine stops each once the bed is at rest"
        )
    }]
}

/// Fills that create the paste during the run are not exported.
pub(super) fn placed_fill(fill: &Fill) -> Result<(), ScenarioError> {
    if matches!(fill, Fill::Factory { .. }) {
        return Err(refuse(
            "fill",
            "the particle factory (EDEM's dynamic factory with a rising floor) has no faithful LAMMPS form (`fix pour` inserts top-biased layers and re-inserts at every run); export with `fill: {\"type\": \"loose_column\", \"solid_fraction\": 0.25}` or `{\"type\": \"lattice\"}`",
        ));
    }
    Ok(())
}

impl ScenarioSpec {
    /// The scenario put down for another engine. Refused, naming the field,
    /// for what the export cannot express yet.
    pub fn export_case(&self) -> Result<ExportCase, ScenarioError> {
        self.validate()?;
        match self {
            ScenarioSpec::BulkDensity(s) => {
                placed_fill(&s.fill)?;
                let (radius, height) = s.beaker();
                let pst = s.paste()?;
                let (particles, tube_h) = s
                    .placed(&pst, radius, height)?
                    .expect("a placed fill puts the paste down at once");
                let walls = s.walls(radius, tube_h).to_vec();
                let config =
                    super::paste::settling_config(&pst.ts, pst.radius, s.damping_integration);
                let sim = Simulation::new(pst.set.clone(), particles, &walls, config)?;
                Ok(ExportCase {
                    kind: "bulk_density",
                    spec: serde_json::to_value(s.as_run()).unwrap_or_default(),
                    seed: s.seed,
                    ts: pst.ts,
                    sim,
                    walls,
                    protocol: ExportProtocol::Settle {
                        settle_s: s.settle_s,
                    },
                    radius: pst.radius,
                    r_max: pst.r_max,
                    particle_mass: pst.particle_mass,
                    count: pst.count,
                    layer: None,
                    differences: vec![format!(
                        "the settle runs its whole {} s: the engine stops once nothing has moved faster than 5 mm/s for 0.1 s",
                        s.settle_s
                    )],
                })
            }
            ScenarioSpec::DripDroop(s) => {
                let protocol = s.protocol();
                placed_fill(protocol.fill)?;
                if !s.surface.is_plate() {
                    return Err(refuse(
                        "surface",
                        "an STL substrate is not exported yet (this LAMMPS has no triangle-mesh granular wall); use the plate",
                    ));
                }
                let pst = s.paste()?;
                let (plate, corners) = s.substrate()?;
                let put = pst.column(
                    s.half(),
                    s.column_base(pst.radius),
                    protocol.seed,
                    protocol.fill,
                )?;
                let mut walls = vec![plate];
                let mut set = pst.set.clone();
                let press = protocol.export_press(&mut set, &mut walls, &pst, put.top, s.half())?;
                let config = super::paste::settling_config(
                    &pst.ts,
                    pst.radius,
                    protocol.damping_integration,
                );
                let sim = Simulation::new(set, put.particles, &walls, config)?;
                let differences = turn_hold_differences(
                    protocol.settle_s,
                    protocol.hold_s,
                    protocol.steady.full_hold,
                );
                Ok(ExportCase {
                    kind: "drip_droop",
                    spec: serde_json::to_value(s.as_run()).unwrap_or_default(),
                    seed: protocol.seed,
                    ts: pst.ts,
                    sim,
                    walls,
                    protocol: protocol.export_turn_hold(&corners, pst.radius, press)?,
                    radius: pst.radius,
                    r_max: pst.r_max,
                    particle_mass: pst.particle_mass,
                    count: pst.count,
                    differences,
                    layer: None,
                })
            }
            ScenarioSpec::RibDrop(s) => s.export_case(),
            ScenarioSpec::Pulloff(s) => s.export_case(),
        }
    }

    /// The scenario's result for a bed another engine computed from
    /// `case` (this spec's [`ScenarioSpec::export_case`]): the particles of
    /// `run` put in place of the placed ones and measured by this scenario's
    /// own code. `engine` names the engine in the manifest.
    pub fn import_result(
        &self,
        case: ExportCase,
        run: &ImportedRun,
        engine: &str,
    ) -> Result<SimResult, ScenarioError> {
        let ExportCase {
            mut sim,
            spec,
            seed,
            ts,
            protocol,
            radius,
            r_max,
            particle_mass,
            count,
            ..
        } = case;
        let placed: std::collections::HashSet<u32> =
            sim.state.particles.id.iter().copied().collect();
        if let Some(id) = run.particles.keys().find(|id| !placed.contains(id)) {
            return Err(refuse(
                "dump",
                format!(
                    "particle id {} is not one of the {} the export placed: the dump is not of this export",
                    id + 1,
                    count
                ),
            ));
        }
        sim.state.time = run.time_s;
        sim.state.counters.steps = run.steps;
        sim.state.counters.wall_s = run.wall_s;
        if let (ScenarioSpec::Pulloff(s), ExportProtocol::Pull { .. }) = (self, &protocol) {
            // the bodies moved as prescribed: the result is the trace's
            let mut result = s.import_trace(&sim, &run.trace, &mut RunControl::default())?;
            if let Some((t, d)) = run.trace_cut {
                result.manifest.conventions.insert(
                    "trace_cut".into(),
                    format!("{engine}'s force went non-finite at t = {t} s, separation {d:e} m (this LAMMPS's JKR wall after the sphere lets go); measured up to there"),
                );
            }
            return Ok(computed_by(result, engine));
        }
        let initial_mass: f64 = sim.state.particles.mass.iter().sum();
        let gone = sim.remove_particles(|p, i| !run.particles.contains_key(&p.id[i]));
        {
            let p: &mut Particles = &mut sim.state.particles;
            for i in 0..p.len() {
                let (x, v) = run.particles[&p.id[i]];
                p.pos[i] = x;
                p.vel[i] = v;
            }
        }
        let mut control = RunControl::default();
        let result = match (self, &protocol) {
            (ScenarioSpec::BulkDensity(s), ExportProtocol::Settle { .. }) => {
                let pst = s.paste()?;
                let mut scalars = super::bulk_density::measure(
                    &sim,
                    s.beaker(),
                    (radius, r_max),
                    particle_mass,
                    pst.material.density_kg_m3,
                    count,
                );
                scalars.insert("factory_rise_mm".into(), 0.0);
                let mut series = std::collections::BTreeMap::new();
                let mut fill = Series::default();
                fill.push(sim.state.time, scalars["fill_height_mm"]);
                series.insert("fill_height_mm".into(), fill);
                super::finish(
                    &mut control,
                    "bulk_density",
                    &spec,
                    seed,
                    &ts,
                    &sim,
                    RunOutcome::Completed,
                    scalars,
                    series,
                )
            }
            (
                ScenarioSpec::DripDroop(_) | ScenarioSpec::RibDrop(_),
                ExportProtocol::TurnHold {
                    settle_s,
                    wall,
                    rotation,
                    corners,
                    press,
                    ..
                },
            ) => {
                let press_force_n = match (press, run.press_force_n) {
                    (None, _) => 0.0,
                    (Some(_), Some(f)) => f,
                    (Some(_), None) => return Err(refuse(
                        "press",
                        "the run's press force is missing (the deck writes it to press_force.txt)",
                    )),
                };
                let turn_start = protocol.turn_start_s();
                let mut rot = rotation.clone();
                rot.start_s += turn_start;
                let w = &mut sim.state.walls[*wall];
                w.rotation = Some(rot);
                w.set_time(run.time_s);
                let dropped = gone.iter().fold(0.0, |s, (_, m)| s + m);
                let mut residual = run.mass.clone();
                if residual.t_s.is_empty() {
                    residual.push(run.time_s, initial_mass - dropped);
                }
                let out = Outcome {
                    run: Some(RunOutcome::Completed),
                    dropped_mass_kg: dropped,
                    dropped_count: gone.len(),
                    residual_mass: residual,
                    drop_times_s: Vec::new(),
                    settle_end_s: *settle_s,
                    turn_start_s: turn_start,
                    early_stopped: false,
                    simulated_s: run.time_s,
                    planned_s: protocol.duration_s(),
                    press_force_n,
                    early_stop: format!("off: {engine} ran the whole hold"),
                };
                let paste_index = sim.state.particles.material.first().copied().unwrap_or(0);
                let corners: Vec<Vec3> = corners.iter().map(|&c| Vec3::from_array(c)).collect();
                let turn = TurnRun {
                    sim,
                    out,
                    ts,
                    radius,
                    particle_mass,
                    count,
                    paste_index,
                };
                match self {
                    ScenarioSpec::DripDroop(s) => s.result(turn, &corners, &mut control),
                    ScenarioSpec::RibDrop(s) => s.measure(turn, &mut control)?,
                    _ => unreachable!("a turn test"),
                }
            }
            _ => {
                return Err(refuse(
                    "kind",
                    format!("`{}` results cannot be imported", self.kind()),
                ))
            }
        };
        Ok(computed_by(result, engine))
    }
}

/// `result` marked as computed by `engine` and measured by Remora.
fn computed_by(mut result: SimResult, engine: &str) -> SimResult {
    result.manifest.integrator = format!("{engine} (computed there; measured by Remora)");
    result
        .manifest
        .conventions
        .insert("computed_by".into(), engine.to_string());
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn min_gap(c: &[Vec3]) -> f64 {
        let mut g = f64::INFINITY;
        for i in 0..c.len() {
            for j in 0..i {
                g = g.min((c[i] - c[j]).norm());
            }
        }
        g
    }

    /// On a flat wall the layer is a sheet of spheres exactly their radius
    /// under the surface, never closer than the spacing, covering it with
    /// dips of a fraction of their radius and nothing above it.
    #[test]
    fn a_flat_wall_is_a_sheet_of_spheres_under_its_surface() {
        let r = 1e-3;
        let l = ParticleLayer::under_surface(0, &|_, _| 0.0, [6e-3, 4e-3], 2.0 * r);
        assert_eq!(l.radius, r);
        assert!(l.centers.iter().all(|c| (c.z + r).abs() < 1e-15));
        assert!(min_gap(&l.centers) >= l.spacing * (1.0 - 1e-12));
        // about one sphere per spacing², not many more
        let per = 12e-3 * 8e-3 / (l.spacing * l.spacing);
        let n = l.centers.len() as f64;
        assert!(n > 0.8 * per && n < 1.6 * per, "{n} spheres for {per}");
        assert_eq!(l.rise_m, 0.0);
        assert!(l.dip_m > 0.0 && l.dip_m < 0.35 * r, "dip {}", l.dip_m);
    }

    /// On a ribbed (sinusoidal, steep-flanked) wall the spacing holds along
    /// the surface, flanks included, and the union follows it: nothing
    /// rises above it by more than a few per cent of a radius, the dips stay
    /// a fraction of one.
    #[test]
    fn a_ribbed_wall_keeps_its_spacing_on_the_flanks() {
        let r = 0.5e-3;
        let (a, lambda) = (3e-3, 12e-3);
        let h = move |x: f64, _y: f64| a * (2.0 * PI * x / lambda).sin();
        let l = ParticleLayer::under_surface(0, &h, [12e-3, 3e-3], 2.0 * r);
        assert!(min_gap(&l.centers) >= l.spacing * (1.0 - 1e-12));
        assert!(l.rise_m < 0.05 * r, "rise {}", l.rise_m);
        assert!(l.dip_m < 0.4 * r, "dip {}", l.dip_m);
        // the flanks (slope up to 2πa/λ ≈ 1.6) get more spheres than a flat strip
        let flat = ParticleLayer::under_surface(0, &|_, _| 0.0, [12e-3, 3e-3], 2.0 * r);
        assert!(l.centers.len() as f64 > 1.3 * flat.centers.len() as f64);
        // every centre is its radius from the surface (the offset along the
        // normal, where the curvature radius λ²/(4π²a) = 1.2 mm exceeds r)
        for c in &l.centers {
            let d = (-300..=300)
                .map(|k| {
                    let x = c.x + 3.0 * r * k as f64 / 300.0;
                    (Vec3::new(x, c.y, h(x, c.y)) - *c).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((d - r).abs() < 0.01 * r, "centre {c:?}: {d}");
        }
    }
}
