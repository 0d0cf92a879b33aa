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
    /// Settle for `settle_s`, then turn wall `wall` by `rotation` (its
    /// `start_s` counted from the settle's end) and hold until `hold_s` after
    /// the turn began. A particle lower than the wall's lowest `corners`
    /// (body frame, m) less `drop_margin_m` has dropped and is removed.
    TurnHold {
        settle_s: f64,
        wall: usize,
        rotation: Rotation,
        hold_s: f64,
        corners: Vec<[f64; 3]>,
        drop_margin_m: f64,
    },
}

impl ExportProtocol {
    /// Simulated time from the placed paste to the end (s).
    pub fn duration_s(&self) -> f64 {
        match self {
            ExportProtocol::Settle { settle_s } => *settle_s,
            ExportProtocol::TurnHold {
                settle_s, hold_s, ..
            } => settle_s + hold_s,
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
}

fn refuse(field: &str, why: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::field(field, why)
}

/// Fills that create the paste during the run are not exported.
fn placed_fill(fill: &Fill) -> Result<(), ScenarioError> {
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
                    differences: vec![format!(
                        "the settle runs its whole {} s: the engine stops once nothing has moved faster than 5 mm/s for 0.1 s",
                        s.settle_s
                    )],
                })
            }
            ScenarioSpec::DripDroop(s) => {
                let protocol = s.protocol();
                placed_fill(protocol.fill)?;
                if protocol.press.is_some() {
                    return Err(refuse(
                        "press",
                        "the press plate is not exported yet; leave `press` out",
                    ));
                }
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
                let walls = vec![plate];
                let config = super::paste::settling_config(
                    &pst.ts,
                    pst.radius,
                    protocol.damping_integration,
                );
                let sim = Simulation::new(pst.set.clone(), put.particles, &walls, config)?;
                let mut differences = vec![
                    format!(
                        "the settle runs its whole {} s and the hold its whole {} s: the engine stops each once the bed is at rest",
                        protocol.settle_s, protocol.hold_s
                    ),
                ];
                if protocol.steady.full_hold {
                    differences.pop();
                    differences.push(format!(
                        "the settle runs its whole {} s: the engine stops it once the bed is at rest",
                        protocol.settle_s
                    ));
                }
                Ok(ExportCase {
                    kind: "drip_droop",
                    spec: serde_json::to_value(s.as_run()).unwrap_or_default(),
                    seed: protocol.seed,
                    ts: pst.ts,
                    sim,
                    walls,
                    protocol: ExportProtocol::TurnHold {
                        settle_s: protocol.settle_s,
                        wall: 0,
                        rotation: Rotation {
                            axis: [1.0, 0.0, 0.0],
                            pivot: [0.0; 3],
                            angle_deg: protocol.tilt_deg,
                            start_s: 0.0,
                            duration_s: protocol.tilt_duration_s,
                        },
                        hold_s: protocol.tilt_duration_s + protocol.hold_s,
                        corners: corners.iter().map(|c| [c.x, c.y, c.z]).collect(),
                        drop_margin_m: 5.0 * pst.radius,
                    },
                    radius: pst.radius,
                    r_max: pst.r_max,
                    particle_mass: pst.particle_mass,
                    count: pst.count,
                    differences,
                })
            }
            ScenarioSpec::Pulloff(_) | ScenarioSpec::RibDrop(_) => Err(refuse(
                "kind",
                format!(
                    "`{}` is not exported yet (exported: bulk_density, drip_droop)",
                    self.kind()
                ),
            )),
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
        sim.state.time = run.time_s;
        sim.state.counters.steps = run.steps;
        sim.state.counters.wall_s = run.wall_s;
        let mut control = RunControl::default();
        let mut result = match (self, &protocol) {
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
                ScenarioSpec::DripDroop(s),
                ExportProtocol::TurnHold {
                    settle_s,
                    wall,
                    rotation,
                    hold_s,
                    corners,
                    ..
                },
            ) => {
                let mut rot = rotation.clone();
                rot.start_s += settle_s;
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
                    turn_start_s: *settle_s,
                    early_stopped: false,
                    simulated_s: run.time_s,
                    planned_s: settle_s + hold_s,
                    press_force_n: 0.0,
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
                s.result(turn, &corners, &mut control)
            }
            _ => {
                return Err(refuse(
                    "kind",
                    format!("`{}` results cannot be imported", self.kind()),
                ))
            }
        };
        result.manifest.integrator = format!("{engine} (computed there; measured by Remora)");
        result
            .manifest
            .conventions
            .insert("computed_by".into(), engine.to_string());
        Ok(result)
    }
}
