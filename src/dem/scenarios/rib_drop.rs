//! `rib_drop`: the seed's optimisation test (§2.4.2, Figure 7). `paste_mass_g`
//! of paste is placed on the ribbed fibre-board tape (`ribs`, over `tape_mm`),
//! settles, is turned 180° by the vice (about the tape's x axis through its
//! centre) and held `hold_s`. Measures `scalars.residual_mass_g`,
//! `scalars.dropped_mass_g`, the coating-thickness map on a grid
//! (`maps.thickness_mm`: per cell, the thickest paste above the local tape
//! surface, measured in the tape's frame) and its coefficient of variation
//! `scalars.thickness_cv` (the paper's real aim is uniform thickness).

use super::super::contact::ContactModelSpec;
use super::super::materials::FIBERBOARD_TAPE;
use super::super::timestep::DEFAULT_FRACTION;
use super::super::vec3::Vec3;
use super::super::walls::mesh::TriMesh;
use super::super::walls::ribbed::{height_mm, ribbed_window, RibSpec};
use super::super::walls::{Rotation, Wall, WallShape};
use super::super::world::{DampingIntegration, RunControl, Simulation};
use super::limits::{Phase, PlannedWork};
use super::paste::{Fill, Paste};
use super::protocol::{settle, turn_hold, Press, SteadyStop};
use super::{finish, is_zero, positive, Fidelity, Map, MaterialSetRef, ScenarioError, SimResult};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How the tape's surface is represented in the contact computation.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TapeSurface {
    /// The analytic height function (closest point by tangent-plane projection).
    #[default]
    Analytic,
    /// The triangulated tape (`ribs.resolution_mm` grid) as a mesh wall: the
    /// surface a user would export to STL, with face/edge/vertex contacts.
    Mesh,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RibDropSpec {
    /// Paste mass (g); default by fidelity: paper 50, quick 50 scaled to the tape area.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paste_mass_g: Option<f64>,
    /// The rib geometry (Table 2's factors and the profile; see docs/ribbed-tape.md).
    pub ribs: RibSpec,
    /// Tape size (mm): the rib pattern is laid out over it (Table 2's frequencies count over it).
    pub tape_mm: [f64; 2],
    /// The simulated central window of the tape (mm), the same ribs, less tape;
    /// default by fidelity: paper the whole tape, quick [50, 200]: a strip
    /// along the lamellae's direction across the whole width, so every
    /// longitudinal pleat is in it. (A central 100 × 100 window holds only the
    /// central pleat for both 1 and 3 pleats: those two levels were the same
    /// simulation.)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window_mm: Option<[f64; 2]>,
    /// `analytic` (default) or `mesh`.
    pub surface: TapeSurface,
    pub substrate: String,
    pub tilt_deg: f64,
    pub tilt_duration_s: f64,
    /// Hold after the turn (s); default by fidelity: paper 180, quick 5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settle_s: Option<f64>,
    /// Particle radius (mm); default by fidelity: paper 0.8, quick 1.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particle_radius_mm: Option<f64>,
    /// Size distribution: radii spread uniformly over r(1 ± radius_spread)
    /// (0 = one size; at most 0.5); the time step follows the smallest.
    #[serde(skip_serializing_if = "is_zero")]
    pub radius_spread: f64,
    /// Cells of the thickness map along x and y.
    pub map_cells: [usize; 2],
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

impl Default for RibDropSpec {
    fn default() -> Self {
        RibDropSpec {
            paste_mass_g: None,
            ribs: RibSpec {
                resolution_mm: 1.0,
                ..RibSpec::default()
            },
            tape_mm: [200.0, 200.0],
            window_mm: None,
            surface: TapeSurface::Analytic,
            substrate: FIBERBOARD_TAPE.into(),
            tilt_deg: 180.0,
            tilt_duration_s: 1.0,
            hold_s: None,
            settle_s: None,
            particle_radius_mm: None,
            radius_spread: 0.0,
            map_cells: [10, 10],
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

impl RibDropSpec {
    fn quick(&self) -> bool {
        self.fidelity == Fidelity::Quick
    }
    /// The simulated window (mm).
    pub fn window(&self) -> [f64; 2] {
        let w = self.window_mm.unwrap_or(if self.quick() {
            [50.0, self.tape_mm[1]]
        } else {
            self.tape_mm
        });
        [w[0].min(self.tape_mm[0]), w[1].min(self.tape_mm[1])]
    }
    /// Paste on the window: 50 g over the paper's 200 × 200 mm, scaled by area.
    pub fn mass_g(&self) -> f64 {
        let [l, w] = self.window();
        self.paste_mass_g.unwrap_or(50.0 * l * w / (200.0 * 200.0))
    }
    pub fn hold(&self) -> f64 {
        self.hold_s
            .unwrap_or(if self.quick() { 5.0 } else { 180.0 })
    }
    pub fn settle(&self) -> f64 {
        self.settle_s
            .unwrap_or(if self.quick() { 0.4 } else { 1.0 })
    }
    pub fn radius_mm(&self) -> f64 {
        self.particle_radius_mm
            .unwrap_or(if self.quick() { 1.5 } else { 0.8 })
    }
    fn rib_spec(&self) -> RibSpec {
        RibSpec {
            tape_mm: self.tape_mm,
            ..self.ribs.clone()
        }
    }

    /// The simulated window of the tape as a triangle mesh (m, groove bottom at
    /// z = 0, centred on the origin): what `surface: mesh` simulates and what
    /// `remora geometry` exports to STL.
    pub fn tape_mesh(&self) -> Result<TriMesh, ScenarioError> {
        ribbed_window(&self.rib_spec(), self.window()).map_err(|e| {
            ScenarioError::Invalid(crate::error::FieldError::from_text(&e.to_string()))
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
            self.mass_g(),
            ("substrate", &self.substrate),
        )
    }

    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.fill.validate()?;
        positive("tape_mm[0]", self.tape_mm[0])?;
        positive("tape_mm[1]", self.tape_mm[1])?;
        if let Some([a, b]) = self.window_mm {
            positive("window_mm[0]", a)?;
            positive("window_mm[1]", b)?;
        }
        self.rib_spec()
            .validate()
            .map_err(|e| ScenarioError::field("ribs", e))?;
        if !(self.tilt_deg.is_finite() && self.tilt_deg.abs() <= 360.0) {
            return Err(ScenarioError::field(
                "tilt_deg",
                "must be a finite angle within ±360°",
            ));
        }
        positive("tilt_duration_s", self.tilt_duration_s)?;
        if !(self.hold().is_finite() && self.hold() >= 0.0) {
            return Err(ScenarioError::field(
                "hold_s",
                "must be a finite number >= 0",
            ));
        }
        positive("settle_s", self.settle())?;
        if self.map_cells[0] == 0
            || self.map_cells[1] == 0
            || self.map_cells[0] * self.map_cells[1] > 1_000_000
        {
            return Err(ScenarioError::field(
                "map_cells",
                "must be between 1 and 1000 per side",
            ));
        }
        if self.surface == TapeSurface::Mesh {
            self.tape_mesh()?;
        }
        let paste = self.paste()?;
        if let Some(p) = &self.press {
            p.validate()?;
            let crest = self.rib_spec().max_height_mm();
            if p.to_mm * 1e-3 < crest * 1e-3 + 2.0 * paste.r_max {
                return Err(ScenarioError::field(
                    "press.to_mm",
                    format!("must clear the rib crests ({crest:.1} mm) by a particle diameter"),
                ));
            }
        }
        Ok(())
    }

    /// The most work a run is planned to take (settle cap, press, turn, whole hold).
    pub(crate) fn planned_work(&self) -> Result<PlannedWork, ScenarioError> {
        let pst = self.paste()?;
        let [l, w] = self.window();
        let half = [0.5e-3 * l, 0.5e-3 * w];
        let mut phases = vec![Phase::new("settle_s", self.settle())];
        if let Some(p) = &self.press {
            let z0 =
                pst.column_top(half, self.column_base(pst.radius), &self.fill) + 2.0 * pst.r_max;
            phases.extend(p.phases(z0, half, pst.r_max));
        }
        phases.push(Phase::new("tilt_duration_s", self.tilt_duration_s));
        phases.push(Phase::new("hold_s", self.hold()));
        Ok(PlannedWork::new(pst.count as u64, &pst.ts, phases))
    }

    /// Where the poured column starts (m): clear of the highest rib.
    fn column_base(&self, radius: f64) -> f64 {
        let ribs = &self.ribs;
        1e-3 * (ribs.strip_depth_mm + ribs.rib_height_mm + ribs.rounding_mm) + 0.2 * radius
    }

    /// The spec as run: every default filled in.
    pub fn as_run(&self) -> RibDropSpec {
        RibDropSpec {
            paste_mass_g: Some(self.mass_g()),
            window_mm: Some(self.window()),
            hold_s: Some(self.hold()),
            settle_s: Some(self.settle()),
            particle_radius_mm: Some(self.radius_mm()),
            ..self.clone()
        }
    }

    pub(crate) fn run(&self, control: &mut RunControl) -> Result<SimResult, ScenarioError> {
        let pst = self.paste()?;
        let ribs = self.rib_spec();
        let [l, w] = self.window();
        let (hx, hy) = (0.5e-3 * l, 0.5e-3 * w);
        let top = self.column_base(pst.radius);
        let (particles, col_top) = pst.column([hx, hy], top, self.seed, &self.fill)?;
        let Paste {
            set,
            radius: r,
            r_max,
            ts,
            particle_mass: m_p,
            count,
            ..
        } = pst;
        let tape = match self.surface {
            TapeSurface::Analytic => Wall::fixed(
                WallShape::Ribbed {
                    tape: ribs.clone(),
                    center: [0.0; 3],
                    window_mm: Some([l, w]),
                },
                &self.substrate,
            ),
            TapeSurface::Mesh => Wall::mesh(&self.tape_mesh()?, &self.substrate),
        };
        let config = super::paste::settling_config(&ts, r, self.damping_integration);
        let mut walls = vec![tape];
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
            "rib_drop",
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
        // the tape's reach: its footprint and its crests
        let bounds: Vec<Vec3> = [(-hx, -hy), (hx, -hy), (-hx, hy), (hx, hy)]
            .iter()
            .flat_map(|&(x, y)| [Vec3::new(x, y, 0.0), Vec3::new(x, y, top)])
            .collect();
        let margin = 5.0 * r;
        let below = move |s: &Simulation| super::protocol::lowest_z(s, 0, &bounds) - margin;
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
        // thickness map in the tape's frame
        let [nx, ny] = self.map_cells;
        let pose = *sim.state.walls[0].pose();
        let mut cells = vec![0.0f64; nx * ny];
        for (p, rr) in sim
            .state
            .particles
            .pos
            .iter()
            .zip(&sim.state.particles.radius)
        {
            let b = pose.to_body(*p);
            let (fx, fy) = ((b.x + hx) / (2.0 * hx), (b.y + hy) / (2.0 * hy));
            if !(0.0..1.0).contains(&fx) || !(0.0..1.0).contains(&fy) {
                continue;
            }
            let (i, j) = ((fx * nx as f64) as usize, (fy * ny as f64) as usize);
            let t = (b.z + rr) * 1e3 - height_mm(&ribs, b.x * 1e3, b.y * 1e3);
            let c = &mut cells[j * nx + i];
            *c = c.max(t.max(0.0));
        }
        let mean = cells.iter().sum::<f64>() / cells.len() as f64;
        let var = cells.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / cells.len() as f64;
        let total_g = m_p * count as f64 * 1e3;
        let dropped_g = out.dropped_mass_kg * 1e3;
        let mut scalars = BTreeMap::new();
        scalars.insert("residual_mass_g".into(), total_g - dropped_g);
        scalars.insert("dropped_mass_g".into(), dropped_g);
        scalars.insert("residual_fraction".into(), (total_g - dropped_g) / total_g);
        scalars.insert("particles".into(), count as f64);
        scalars.insert("dropped_particles".into(), out.dropped_count as f64);
        scalars.insert("thickness_mean_mm".into(), mean);
        scalars.insert(
            "thickness_cv".into(),
            if mean > 0.0 { var.sqrt() / mean } else { 0.0 },
        );
        scalars.insert(
            "covered_fraction".into(),
            cells.iter().filter(|&&c| c > 0.0).count() as f64 / cells.len() as f64,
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
        let mut series = BTreeMap::new();
        let mut res = out.residual_mass;
        for v in &mut res.values {
            *v *= 1e3;
        }
        series.insert("residual_mass_g".into(), res);
        let map = Map {
            nx,
            ny,
            x_mm: (0..nx)
                .map(|i| (-hx + (i as f64 + 0.5) * 2.0 * hx / nx as f64) * 1e3)
                .collect(),
            y_mm: (0..ny)
                .map(|j| (-hy + (j as f64 + 0.5) * 2.0 * hy / ny as f64) * 1e3)
                .collect(),
            values: cells,
        };
        let outcome = out
            .run
            .unwrap_or(super::super::world::RunOutcome::Completed);
        let mut result = finish(
            control, "rib_drop", &spec, self.seed, &ts, &sim, outcome, scalars, series,
        );
        result.maps.insert("thickness_mm".into(), map);
        result.manifest.early_stop = Some(out.early_stop);
        Ok(result)
    }
}
