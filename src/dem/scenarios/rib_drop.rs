//! `rib_drop`: the seed's optimisation test (§2.4.2, Figure 7). `paste_mass_g`
//! of paste is placed on the ribbed fibre-board tape (`ribs`, over `tape_mm`),
//! settles, is turned 180° by the vice (about the tape's x axis through its
//! centre) and held `hold_s`. Measures `scalars.residual_mass_g`,
//! `scalars.dropped_mass_g`, the coating-thickness map on a grid
//! (`maps.thickness_mm`: per cell, the thickest paste above the local tape
//! surface, measured in the tape's frame) and its coefficient of variation
//! `scalars.thickness_cv` (the paper's real aim is uniform thickness).

use super::super::materials::FIBERBOARD_TAPE;
use super::super::vec3::Vec3;
use super::super::walls::mesh::TriMesh;
use super::super::walls::ribbed::{ribbed_window, RibSpec, RibSurface};
use super::super::walls::{Wall, WallShape};
use super::super::world::{RunControl, Simulation};
use super::export::{placed_fill, turn_hold_differences, ExportCase, ParticleLayer};
use super::limits::PlannedWork;
use super::paste::Paste;
use super::surface::{read_surface, stl_value, surface_schema, PlacedStl, StlSurface};
use super::turn_test::{turn_test_spec, TurnRun, TurnSetup};
use super::{positive, Fidelity, Map, ScenarioError, SimResult};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How the tape's surface is represented in the contact computation:
/// `"analytic"`, `"mesh"`, or a user's STL (`{"type": "stl", "path": ...,
/// "units": "mm"}`, see [`super::surface`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "serde_json::Value", into = "serde_json::Value")]
pub enum TapeSurface {
    /// The analytic height function (closest point by tangent-plane projection).
    #[default]
    Analytic,
    /// The triangulated tape (`ribs.resolution_mm` grid) as a mesh wall: the
    /// surface a user would export to STL, with face/edge/vertex contacts.
    Mesh,
    /// A user's STL (a scanned sucker, a machined tape) instead of the
    /// generated ribs: `ribs`, `tape_mm` and `window_mm` are then unused, the
    /// paste covers the mesh's footprint.
    Stl(StlSurface),
}

const TAPE_SURFACES: &[&str] = &["analytic", "mesh"];

impl TryFrom<serde_json::Value> for TapeSurface {
    type Error = String;
    fn try_from(v: serde_json::Value) -> Result<Self, String> {
        Ok(match read_surface(v, TAPE_SURFACES)? {
            Ok(stl) => TapeSurface::Stl(stl),
            Err(name) if name == "mesh" => TapeSurface::Mesh,
            Err(_) => TapeSurface::Analytic,
        })
    }
}

impl From<TapeSurface> for serde_json::Value {
    fn from(s: TapeSurface) -> Self {
        match s {
            TapeSurface::Analytic => "analytic".into(),
            TapeSurface::Mesh => "mesh".into(),
            TapeSurface::Stl(stl) => stl_value(&stl),
        }
    }
}

impl schemars::JsonSchema for TapeSurface {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "TapeSurface".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        surface_schema(TAPE_SURFACES)
    }
}

turn_test_spec! {
    pub struct RibDropSpec {
        /// Paste mass (g); default by fidelity: paper 50, quick 50 scaled to the tape area.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub paste_mass_g: Option<f64> = None,
        /// The rib geometry (Table 2's factors and the profile; see docs/ribbed-tape.md).
        pub ribs: RibSpec = RibSpec {
            resolution_mm: 1.0,
            ..RibSpec::default()
        },
        /// Tape size (mm): the rib pattern is laid out over it (Table 2's frequencies count over it).
        pub tape_mm: [f64; 2] = [200.0, 200.0],
        /// The simulated central window of the tape (mm), the same ribs, less tape;
        /// default by fidelity: paper the whole tape, quick [50, 200]: a strip
        /// along the lamellae's direction across the whole width, so every
        /// longitudinal pleat is in it. (A central 100 × 100 window holds only the
        /// central pleat for both 1 and 3 pleats: those two levels were the same
        /// simulation.)
        #[serde(skip_serializing_if = "Option::is_none")]
        pub window_mm: Option<[f64; 2]> = None,
        /// `analytic` (default) or `mesh`.
        pub surface: TapeSurface = TapeSurface::Analytic,
        /// Cells of the thickness map along x and y.
        pub map_cells: [usize; 2] = [10, 10],
    }
    kind: "rib_drop",
    substrate: FIBERBOARD_TAPE,
    tilt_deg: 180.0,
    hold_s: [5.0, 180.0],
    settle_s: [0.4, 1.0],
    particle_radius_mm: [1.5, 0.8],
}

impl RibDropSpec {
    fn quick(&self) -> bool {
        self.fidelity == Fidelity::Quick
    }
    /// The user's STL placed, when the surface is one (`None` otherwise).
    fn stl(&self) -> Option<Result<Arc<PlacedStl>, ScenarioError>> {
        match &self.surface {
            TapeSurface::Stl(stl) => {
                Some(stl.place(1e-3 * self.radius_mm() * (1.0 + self.radius_spread)))
            }
            _ => None,
        }
    }
    /// The simulated window (mm): of an STL surface, its footprint.
    pub fn window(&self) -> [f64; 2] {
        if let Some(Ok(p)) = self.stl() {
            return [2e3 * p.half[0], 2e3 * p.half[1]];
        }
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
        if let Some(p) = self.stl() {
            return p.map(|p| p.mesh.clone());
        }
        ribbed_window(&self.rib_spec(), self.window()).map_err(|e| {
            ScenarioError::Invalid(crate::error::FieldError::from_text(&e.to_string()))
        })
    }

    /// The paste set-up this spec asks for (material set, paste, substrate, time step, count).
    pub(crate) fn paste(&self) -> Result<Paste, ScenarioError> {
        self.protocol().paste(self.mass_g())
    }

    fn half(&self) -> [f64; 2] {
        let [l, w] = self.window();
        [0.5e-3 * l, 0.5e-3 * w]
    }

    pub fn validate(&self) -> Result<(), ScenarioError> {
        let protocol = self.protocol();
        positive("tape_mm[0]", self.tape_mm[0])?;
        positive("tape_mm[1]", self.tape_mm[1])?;
        if let Some([a, b]) = self.window_mm {
            positive("window_mm[0]", a)?;
            positive("window_mm[1]", b)?;
        }
        self.rib_spec()
            .validate()
            .map_err(|e| ScenarioError::field("ribs", e))?;
        protocol.validate()?;
        if self.map_cells[0] == 0
            || self.map_cells[1] == 0
            || self.map_cells[0] * self.map_cells[1] > 1_000_000
        {
            return Err(ScenarioError::field(
                "map_cells",
                "must be between 1 and 1000 per side",
            ));
        }
        if self.surface != TapeSurface::Analytic {
            self.tape_mesh()?;
        }
        let paste = self.paste()?;
        protocol.validate_press(&paste, self.crest_mm()?)
    }

    /// The most work a run is planned to take (settle cap, press, turn, whole hold).
    pub(crate) fn planned_work(&self) -> Result<PlannedWork, ScenarioError> {
        let pst = self.paste()?;
        let base = self.column_base(pst.radius);
        Ok(self.protocol().planned_work(&pst, self.half(), base))
    }

    /// The tape's highest point above its base (mm).
    fn crest_mm(&self) -> Result<f64, ScenarioError> {
        match self.stl() {
            Some(p) => Ok(1e3 * p?.top),
            None => Ok(self.rib_spec().max_height_mm()),
        }
    }

    /// Where the poured column starts (m): clear of the highest rib (of an
    /// STL surface, of its highest point).
    fn column_base(&self, radius: f64) -> f64 {
        if let Some(Ok(p)) = self.stl() {
            return p.top + 0.2 * radius;
        }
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

    /// The tape as the engine simulates it (`placed`: the user's STL, placed).
    fn tape_wall(&self, placed: Option<&Arc<PlacedStl>>) -> Result<Wall, ScenarioError> {
        let [l, w] = self.window();
        Ok(match &self.surface {
            TapeSurface::Analytic => Wall::fixed(
                WallShape::Ribbed {
                    tape: self.rib_spec(),
                    center: [0.0; 3],
                    window_mm: Some([l, w]),
                },
                &self.substrate,
            ),
            TapeSurface::Mesh => Wall::mesh(&self.tape_mesh()?, &self.substrate),
            TapeSurface::Stl(_) => Wall::mesh(
                &placed.expect("an stl surface is placed").mesh,
                &self.substrate,
            ),
        })
    }

    /// The tape's reach: its footprint's corners at its base and at the
    /// column's base, clear of the crests (m, body frame).
    fn reach(&self, column_base: f64) -> Vec<Vec3> {
        let [hx, hy] = self.half();
        [(-hx, -hy), (hx, -hy), (-hx, hy), (hx, hy)]
            .iter()
            .flat_map(|&(x, y)| [Vec3::new(x, y, 0.0), Vec3::new(x, y, column_base)])
            .collect()
    }

    pub(crate) fn run(&self, control: &mut RunControl) -> Result<SimResult, ScenarioError> {
        let pst = self.paste()?;
        let top = self.column_base(pst.radius);
        let placed = self.stl().transpose()?;
        let setup = TurnSetup {
            substrate_wall: self.tape_wall(placed.as_ref())?,
            half: self.half(),
            column_base: top,
            reach: self.reach(top),
        };
        let spec = self.as_run();
        let run = self.protocol().run(pst, setup, &spec, control)?;
        self.measure(run, control)
    }

    /// The scenario put down for another engine (`remora export lammps`):
    /// the placed paste, the tape, and the tape's surface as a layer of
    /// frozen spheres (LAMMPS has no granular wall of this shape; see
    /// [`ParticleLayer`]). The turn and hold as the engine runs them.
    pub(crate) fn export_case(&self) -> Result<ExportCase, ScenarioError> {
        let protocol = self.protocol();
        placed_fill(protocol.fill)?;
        let pst = self.paste()?;
        let top = self.column_base(pst.radius);
        let placed = self.stl().transpose()?;
        let half = self.half();
        let put = pst.column(half, top, protocol.seed, protocol.fill)?;
        let mut walls = vec![self.tape_wall(placed.as_ref())?];
        let mut set = pst.set.clone();
        let press = protocol.export_press(&mut set, &mut walls, &pst, put.top, half)?;
        let ribs = RibSurface::new(&self.rib_spec());
        let height = |x: f64, y: f64| match &placed {
            Some(p) => p.height(x, y),
            None => 1e-3 * ribs.height_mm(x * 1e3, y * 1e3),
        };
        let layer = ParticleLayer::under_surface(0, &height, half, pst.radius);
        let config =
            super::paste::settling_config(&pst.ts, pst.radius, protocol.damping_integration);
        let sim = Simulation::new(set, put.particles, &walls, config)?;
        let differences = turn_hold_differences(
            protocol.settle_s,
            protocol.hold_s,
            protocol.steady.full_hold,
        );
        Ok(ExportCase {
            kind: "rib_drop",
            spec: serde_json::to_value(self.as_run()).unwrap_or_default(),
            seed: protocol.seed,
            ts: pst.ts,
            sim,
            walls,
            protocol: protocol.export_turn_hold(&self.reach(top), pst.radius, press)?,
            radius: pst.radius,
            r_max: pst.r_max,
            particle_mass: pst.particle_mass,
            count: pst.count,
            differences,
            layer: Some(layer),
        })
    }

    /// The measurements of a run turned and held (this engine's, or another
    /// engine's bed put back into `run.sim`): the turn test's scalars, the
    /// coating-thickness map in the tape's frame and its spread.
    pub(crate) fn measure(
        &self,
        run: TurnRun,
        control: &mut RunControl,
    ) -> Result<SimResult, ScenarioError> {
        let placed = self.stl().transpose()?;
        let ribs = RibSurface::new(&self.rib_spec());
        let [hx, hy] = self.half();
        let spec = self.as_run();
        // thickness map in the tape's frame
        let [nx, ny] = self.map_cells;
        let pose = *run.sim.state.walls[0].pose();
        let mut cells = vec![0.0f64; nx * ny];
        for (p, rr) in run
            .sim
            .state
            .particles
            .pos
            .iter()
            .zip(&run.sim.state.particles.radius)
        {
            let b = pose.to_body(*p);
            let (fx, fy) = ((b.x + hx) / (2.0 * hx), (b.y + hy) / (2.0 * hy));
            if !(0.0..1.0).contains(&fx) || !(0.0..1.0).contains(&fy) {
                continue;
            }
            let (i, j) = ((fx * nx as f64) as usize, (fy * ny as f64) as usize);
            let base_mm = match &placed {
                Some(p) => 1e3 * p.height(b.x, b.y),
                None => ribs.height_mm(b.x * 1e3, b.y * 1e3),
            };
            let t = (b.z + rr) * 1e3 - base_mm;
            let c = &mut cells[j * nx + i];
            *c = c.max(t.max(0.0));
        }
        let mean = cells.iter().sum::<f64>() / cells.len() as f64;
        let var = cells.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / cells.len() as f64;
        let mut scalars = run.scalars(self.press.is_some());
        scalars.insert("thickness_mean_mm".into(), mean);
        scalars.insert(
            "thickness_cv".into(),
            if mean > 0.0 { var.sqrt() / mean } else { 0.0 },
        );
        scalars.insert(
            "covered_fraction".into(),
            cells.iter().filter(|&&c| c > 0.0).count() as f64 / cells.len() as f64,
        );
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
        let mut result = run.finish(control, "rib_drop", &spec, self.seed, scalars);
        result.maps.insert("thickness_mm".into(), map);
        Ok(result)
    }
}
