//! `drip_droop`: the seed's drip test (§2.4.1, Figure 6). `paste_mass_g` of paste
//! is placed on a `plate_mm` plate of `substrate`, settles, is turned by
//! `tilt_deg` over `tilt_duration_s` by the rotating vice (about the plate's
//! x axis through its centre) and held for `hold_s`. Measures the residual mass
//! over time (`series.residual_mass_g`), `scalars.residual_mass_g`, the dropped
//! mass and the drop shape (`scalars.droop_length_mm`: how far the paste hangs
//! below the plate's lowest edge).

use super::super::vec3::Vec3;
use super::super::walls::{Wall, WallShape};
use super::super::world::RunControl;
use super::limits::PlannedWork;
use super::paste::Paste;
use super::protocol::lowest_z;
use super::surface::PlacedStl;
pub use super::surface::PlateSurface;
use super::turn_test::{turn_test_spec, TurnRun, TurnSetup};
use super::{positive, ScenarioError, SimResult};
use std::sync::Arc;

turn_test_spec! {
    pub struct DripDroopSpec {
        pub paste_mass_g: f64 = 2.0,
        pub plate_mm: [f64; 2] = [30.0, 30.0],
        /// `"plate"` (default) or a user's STL as the substrate.
        #[serde(skip_serializing_if = "PlateSurface::is_plate")]
        pub surface: PlateSurface = PlateSurface::Plate,
    }
    kind: "drip_droop",
    substrate: "galvanized_steel",
    tilt_deg: 90.0,
    hold_s: [5.0, 300.0],
    settle_s: [0.3, 1.0],
    particle_radius_mm: [1.0, 0.8],
}

impl DripDroopSpec {
    /// The paste set-up this spec asks for (material set, paste, substrate, time step, count).
    pub(crate) fn paste(&self) -> Result<Paste, ScenarioError> {
        self.protocol().paste(self.paste_mass_g)
    }

    /// The user's STL placed, when the substrate is one (`None` otherwise).
    fn stl(&self) -> Option<Result<Arc<PlacedStl>, ScenarioError>> {
        self.surface
            .placed(1e-3 * self.radius_mm() * (1.0 + self.radius_spread))
    }

    /// Half extents of the substrate (m): the plate's, or the STL's footprint.
    pub(crate) fn half(&self) -> [f64; 2] {
        if let Some(Ok(p)) = self.stl() {
            return p.half;
        }
        [0.5e-3 * self.plate_mm[0], 0.5e-3 * self.plate_mm[1]]
    }

    /// Where the column starts (m): just above the plate (the STL's highest point).
    pub(crate) fn column_base(&self, radius: f64) -> f64 {
        let top = match self.stl() {
            Some(Ok(p)) => p.top,
            _ => 0.0,
        };
        top + 0.05 * radius
    }

    pub fn validate(&self) -> Result<(), ScenarioError> {
        let protocol = self.protocol();
        positive("plate_mm[0]", self.plate_mm[0])?;
        positive("plate_mm[1]", self.plate_mm[1])?;
        protocol.validate()?;
        let crest_mm = match self.stl() {
            Some(p) => 1e3 * p?.top,
            None => 0.0,
        };
        let paste = self.paste()?;
        protocol.validate_press(&paste, crest_mm)
    }

    /// The most work a run is planned to take (settle cap, press, turn, whole hold).
    pub(crate) fn planned_work(&self) -> Result<PlannedWork, ScenarioError> {
        let pst = self.paste()?;
        let base = self.column_base(pst.radius);
        Ok(self.protocol().planned_work(&pst, self.half(), base))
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

    /// The substrate (wall 0) and its reach: the body-frame corners a
    /// dropped particle has fallen below.
    pub(crate) fn substrate(&self) -> Result<(Wall, Vec<Vec3>), ScenarioError> {
        let [hx, hy] = self.half();
        let plate = match self.stl().transpose()? {
            Some(p) => Wall::mesh(&p.mesh, &self.substrate),
            None => Wall::fixed(
                WallShape::Rectangle {
                    center: [0.0; 3],
                    normal: [0.0, 0.0, 1.0],
                    u_axis: [1.0, 0.0, 0.0],
                    half_extents: [hx, hy],
                },
                &self.substrate,
            ),
        };
        let corners: Vec<Vec3> = [(-hx, -hy), (hx, -hy), (-hx, hy), (hx, hy)]
            .iter()
            .map(|&(x, y)| Vec3::new(x, y, 0.0))
            .collect();
        Ok((plate, corners))
    }

    pub(crate) fn run(&self, control: &mut RunControl) -> Result<SimResult, ScenarioError> {
        let pst = self.paste()?;
        let (plate, corners) = self.substrate()?;
        let setup = TurnSetup {
            substrate_wall: plate,
            half: self.half(),
            column_base: self.column_base(pst.radius),
            reach: corners.clone(),
        };
        let spec = self.as_run();
        let run = self.protocol().run(pst, setup, &spec, control)?;
        Ok(self.result(run, &corners, control))
    }

    /// The result of a turn run (the engine's, or a bed computed elsewhere):
    /// the turn test's scalars, the drop's shape and the wall's pull-off in
    /// particle weights.
    pub(crate) fn result(
        &self,
        run: TurnRun,
        corners: &[Vec3],
        control: &mut RunControl,
    ) -> SimResult {
        let spec = self.as_run();
        let sim = &run.sim;
        // the drop's shape: how far the paste hangs below the plate's lowest edge
        let edge_z = lowest_z(sim, 0, corners);
        let lowest = sim
            .state
            .particles
            .pos
            .iter()
            .zip(&sim.state.particles.radius)
            .map(|(p, r)| p.z - r)
            .fold(f64::INFINITY, f64::min);
        let c = *sim
            .wall_pair_coeffs(0, run.paste_index)
            .expect("paste-substrate pair");
        let mut scalars = run.scalars(self.press.is_some());
        scalars.insert(
            "droop_length_mm".into(),
            if lowest.is_finite() {
                (edge_z - lowest).max(0.0) * 1e3
            } else {
                0.0
            },
        );
        scalars.insert(
            "wall_pulloff_over_weight".into(),
            c.normal.pulloff_force(run.radius) / (run.particle_mass * 9.81),
        );
        run.finish(control, "drip_droop", &spec, self.seed, scalars)
    }
}
