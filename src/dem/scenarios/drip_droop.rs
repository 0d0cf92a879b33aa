//! `drip_droop`: the seed's drip test (§2.4.1, Figure 6). `paste_mass_g` of paste
//! is placed on a `plate_mm` plate of `substrate`, settles, is turned by
//! `tilt_deg` over `tilt_duration_s` by the rotating vice (about the plate's
//! x axis through its centre) and held for `hold_s`. Measures the residual mass
//! over time (`series.residual_mass_g`), `scalars.residual_mass_g`, the dropped
//! mass and the drop shape (`scalars.droop_length_mm`: how far the paste hangs
//! below the plate's lowest edge).

use super::super::contact::ContactModelSpec;
use super::super::timestep::DEFAULT_FRACTION;
use super::super::vec3::Vec3;
use super::super::walls::{Rotation, Wall, WallShape};
use super::super::world::{DampingIntegration, RunControl, Simulation};
use super::limits::{Phase, PlannedWork};
use super::paste::{Fill, Paste};
use super::protocol::{lowest_z, settle, turn_hold, Press, SteadyStop};
use super::{finish, is_zero, positive, Fidelity, MaterialSetRef, ScenarioError, SimResult};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DripDroopSpec {
    pub paste_mass_g: f64,
    pub plate_mm: [f64; 2],
    /// Plate material (`galvanized_steel` | `fiberboard_tape` | any in the set).
    pub substrate: String,
    pub tilt_deg: f64,
    pub tilt_duration_s: f64,
    /// Hold after the turn (s); default by fidelity: quick 5, paper 300.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_s: Option<f64>,
    /// Longest settle before the turn (s); default by fidelity: quick 0.3, paper 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settle_s: Option<f64>,
    /// Particle radius (mm); default by fidelity: quick 1.0, paper 0.8.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_radius_mm: Option<f64>,
    /// Size distribution: radii spread uniformly over r(1 ± radius_spread)
    /// (0 = one size; at most 0.5); the time step follows the smallest.
    #[serde(skip_serializing_if = "is_zero")]
    pub radius_spread: f64,
    pub steady: SteadyStop,
    /// Press the settled paste with a non-stick plate before the turn (off by default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub press: Option<Press>,
    pub material_set: MaterialSetRef,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_model: Option<ContactModelSpec>,
    pub seed: u64,
    /// How the paste is put down before it settles (`{"type": "lattice"}`,
    /// the default, or `{"type": "loose_column", "solid_fraction": 0.25}`).
    #[serde(skip_serializing_if = "Fill::is_lattice")]
    pub fill: Fill,
    pub time_step_fraction: f64,
    pub damping_integration: DampingIntegration,
    pub fidelity: Fidelity,
}

impl Default for DripDroopSpec {
    fn default() -> Self {
        DripDroopSpec {
            paste_mass_g: 2.0,
            plate_mm: [30.0, 30.0],
            substrate: "galvanized_steel".into(),
            tilt_deg: 90.0,
            tilt_duration_s: 1.0,
            hold_s: None,
            settle_s: None,
            particle_radius_mm: None,
            radius_spread: 0.0,
            steady: SteadyStop::default(),
            press: None,
            material_set: MaterialSetRef::default(),
            contact_model: None,
            seed: 1,
            fill: Fill::Lattice,
            time_step_fraction: DEFAULT_FRACTION,
            damping_integration: DampingIntegration::default(),
            fidelity: Fidelity::Quick,
        }
    }
}

impl DripDroopSpec {
    pub fn hold(&self) -> f64 {
        self.hold_s.unwrap_or(match self.fidelity {
            Fidelity::Quick => 5.0,
            Fidelity::Paper => 300.0,
        })
    }
    pub fn settle(&self) -> f64 {
        self.settle_s.unwrap_or(match self.fidelity {
            Fidelity::Quick => 0.3,
            Fidelity::Paper => 1.0,
        })
    }
    pub fn radius_mm(&self) -> f64 {
        self.particle_radius_mm.unwrap_or(match self.fidelity {
            Fidelity::Quick => 1.0,
            Fidelity::Paper => 0.8,
        })
    }

    /// The paste set-up this spec asks for (material set, paste, substrate, time step, count).
    pub(crate) fn paste(&self) -> Result<Paste, ScenarioError> {
        Paste::prepare(
            &self.material_set,
            self.contact_model.as_ref(),
            self.radius_mm(),
            self.radius_spread,
            self.seed,
            self.time_step_fraction,
            self.paste_mass_g,
            ("substrate", &self.substrate),
        )
    }

    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.fill.validate()?;
        positive("plate_mm[0]", self.plate_mm[0])?;
        positive("plate_mm[1]", self.plate_mm[1])?;
        if !(self.tilt_deg.is_finite() && self.tilt_deg.abs() <= 360.0) {
            return Err(ScenarioError::field(
                "tilt_deg",
                "must be a finite angle within ±360°",
            ));
        }
        positive("tilt_duration_s", self.tilt_duration_s)?;
        if let Some(h) = self.hold_s {
            if !(h.is_finite() && h >= 0.0) {
                return Err(ScenarioError::field(
                    "hold_s",
                    "must be a finite number >= 0",
                ));
            }
        }
        if let Some(h) = self.settle_s {
            positive("settle_s", h)?;
        }
        positive("steady.speed_m_s", self.steady.speed_m_s)?;
        positive("steady.window_s", self.steady.window_s)?;
        let paste = self.paste()?;
        if let Some(p) = &self.press {
            p.validate()?;
            if p.to_mm * 1e-3 < 2.0 * paste.r_max {
                return Err(ScenarioError::field(
                    "press.to_mm",
                    "must leave at least one particle diameter above the plate",
                ));
            }
        }
        Ok(())
    }

    /// The most work a run is planned to take (settle cap, press, turn, whole hold).
    pub(crate) fn planned_work(&self) -> Result<PlannedWork, ScenarioError> {
        let pst = self.paste()?;
        let half = [0.5e-3 * self.plate_mm[0], 0.5e-3 * self.plate_mm[1]];
        let mut phases = vec![Phase::new("settle_s", self.settle())];
        if let Some(p) = &self.press {
            let z0 = pst.column_top(half, 0.05 * pst.radius, &self.fill) + 2.0 * pst.r_max;
            phases.extend(p.phases(z0, half, pst.r_max));
        }
        phases.push(Phase::new("tilt_duration_s", self.tilt_duration_s));
        phases.push(Phase::new("hold_s", self.hold()));
        Ok(PlannedWork::new(pst.count as u64, &pst.ts, phases))
    }

    /// The spec as run: every default filled in.
    pub fn as_run(&self) -> DripDroopSpec {
        DripDroopSpec {
            hold_s: Some(self.hold()),
            settle_s: Some(self.settle()),
            particle_radius_mm: Some(self.radius_mm()),
            ..self.clone()
        }
    }

    pub(crate) fn run(&self, control: &mut RunControl) -> Result<SimResult, ScenarioError> {
        let pst = self.paste()?;
        let (hx, hy) = (0.5e-3 * self.plate_mm[0], 0.5e-3 * self.plate_mm[1]);
        // a column above the plate tall enough for the count
        let (particles, col_top) =
            pst.column([hx, hy], 0.05 * pst.radius, self.seed, &self.fill)?;
        let Paste {
            set,
            index: paste_idx,
            radius: r,
            r_max,
            ts,
            particle_mass: m_p,
            count,
            ..
        } = pst;
        let plate = Wall::fixed(
            WallShape::Rectangle {
                center: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
                u_axis: [1.0, 0.0, 0.0],
                half_extents: [hx, hy],
            },
            &self.substrate,
        );
        let config = super::paste::settling_config(&ts, r, self.damping_integration);
        let mut walls = vec![plate];
        let mut set = set;
        let plan = self
            .press
            .as_ref()
            .map(|pr| {
                pr.plan(
                    &mut set,
                    &self.substrate,
                    &mut walls,
                    col_top + 2.0 * r_max,
                    [hx, hy],
                    r_max,
                )
            })
            .transpose()?;
        let hold = self.hold();
        let spec = self.as_run();
        let (mut sim, settled) = super::settled_bed(
            control,
            "drip_droop",
            super::TURN_BRANCH,
            &spec,
            set,
            config,
            |set, config| Simulation::new(set, particles, &walls, config),
            |sim, control| {
                settle(
                    sim,
                    self.settle(),
                    self.tilt_duration_s + hold,
                    self.steady,
                    control,
                )
            },
        )?;
        let corners: Vec<Vec3> = [(-hx, -hy), (hx, -hy), (-hx, hy), (hx, hy)]
            .iter()
            .map(|&(x, y)| Vec3::new(x, y, 0.0))
            .collect();
        let margin = 5.0 * r;
        let below = move |s: &Simulation| lowest_z(s, 0, &corners) - margin;
        let turn = Rotation {
            axis: [1.0, 0.0, 0.0],
            pivot: [0.0; 3],
            angle_deg: self.tilt_deg,
            start_s: 0.0,
            duration_s: self.tilt_duration_s,
        };
        let out = turn_hold(
            &mut sim,
            settled,
            plan.as_ref(),
            &[(0, turn)],
            self.tilt_duration_s + hold,
            self.steady,
            control,
            &below,
        );
        let total_g = m_p * count as f64 * 1e3;
        let dropped_g = out.dropped_mass_kg * 1e3;
        let edge_z = lowest_z(
            &sim,
            0,
            &[
                Vec3::new(-hx, -hy, 0.0),
                Vec3::new(hx, -hy, 0.0),
                Vec3::new(-hx, hy, 0.0),
                Vec3::new(hx, hy, 0.0),
            ],
        );
        let lowest = sim
            .state
            .particles
            .pos
            .iter()
            .zip(&sim.state.particles.radius)
            .map(|(p, r)| p.z - r)
            .fold(f64::INFINITY, f64::min);
        let c = *sim
            .wall_pair_coeffs(0, paste_idx)
            .expect("paste-substrate pair");
        let mut scalars = BTreeMap::new();
        scalars.insert("residual_mass_g".into(), total_g - dropped_g);
        scalars.insert("dropped_mass_g".into(), dropped_g);
        scalars.insert("residual_fraction".into(), (total_g - dropped_g) / total_g);
        scalars.insert("particles".into(), count as f64);
        scalars.insert("dropped_particles".into(), out.dropped_count as f64);
        scalars.insert(
            "droop_length_mm".into(),
            if lowest.is_finite() {
                (edge_z - lowest).max(0.0) * 1e3
            } else {
                0.0
            },
        );
        scalars.insert("settle_end_s".into(), out.settle_end_s);
        if self.press.is_some() {
            scalars.insert("press_force_n".into(), out.press_force_n);
        }
        scalars.insert("simulated_s".into(), out.simulated_s);
        scalars.insert("planned_s".into(), out.planned_s);
        scalars.insert(
            "time_saved_s".into(),
            (out.planned_s - out.simulated_s).max(0.0),
        );
        scalars.insert(
            "early_stopped".into(),
            if out.early_stopped { 1.0 } else { 0.0 },
        );
        scalars.insert(
            "wall_pulloff_over_weight".into(),
            c.normal.pulloff_force(r) / (m_p * 9.81),
        );
        let mut series = BTreeMap::new();
        let mut res = out.residual_mass;
        for v in &mut res.values {
            *v *= 1e3;
        }
        series.insert("residual_mass_g".into(), res);
        let outcome = out
            .run
            .unwrap_or(super::super::world::RunOutcome::Completed);
        let mut result = finish(
            control,
            "drip_droop",
            &spec,
            self.seed,
            &ts,
            &sim,
            outcome,
            scalars,
            series,
        );
        result.manifest.early_stop = Some(out.early_stop);
        Ok(result)
    }
}
