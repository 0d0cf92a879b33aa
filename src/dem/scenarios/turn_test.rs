//! The skeleton of the turn tests (`drip_droop`, `rib_drop`): a paste put
//! down on a substrate wall, settled, optionally pressed, turned by the vice
//! about the substrate's x axis and held (see [`super::protocol`]). The spec
//! fields they share are declared once ([`turn_test_spec!`]), and so are the
//! checks of those fields, the planned work, the run up to the end of the
//! hold and the result scalars every turn test reports. A kind brings its
//! substrate wall, where its column starts, how far its substrate reaches and
//! its own measurements.

use super::super::contact::ContactModelSpec;
use super::super::timestep::TimeStep;
use super::super::vec3::Vec3;
use super::super::walls::{Rotation, Wall};
use super::super::world::{DampingIntegration, RunControl, RunOutcome, Simulation};
use super::limits::{Phase, PlannedWork};
use super::paste::{Fill, Paste};
use super::protocol::{lowest_z, settle, turn_hold, Outcome, Press, SteadyStop};
use super::{finish, positive, MaterialSetRef, ScenarioError, Series, SimResult};
use serde::Serialize;
use std::collections::BTreeMap;

/// Declares a turn test's spec: the kind's own fields (each with its
/// default), then the paste and protocol fields every turn test shares, with
/// the kind's defaults for the substrate, the turn and the fidelity-dependent
/// hold, settle and particle radius (`[quick, paper]`). Generates the struct
/// (serde with `deny_unknown_fields`, so it is a macro and not a
/// `serde(flatten)`), its `Default`, `hold()`, `settle()`, `radius_mm()` and
/// `protocol()`, the shared fields as a [`TurnProtocol`].
macro_rules! turn_test_spec {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* pub $field:ident : $ty:ty = $default:expr, )*
        }
        kind: $kind:literal,
        substrate: $substrate:expr,
        tilt_deg: $tilt:literal,
        hold_s: [$hold_q:literal, $hold_p:literal],
        settle_s: [$settle_q:literal, $settle_p:literal],
        particle_radius_mm: [$r_q:literal, $r_p:literal],
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty, )*
            /// The substrate's material (`galvanized_steel` | `fiberboard_tape` | any in the set).
            pub substrate: String,
            /// How far the vice turns the substrate about its x axis (°).
            pub tilt_deg: f64,
            /// How long the turn takes (s).
            pub tilt_duration_s: f64,
            #[doc = concat!("Hold after the turn (s); default by fidelity: quick ", stringify!($hold_q), ", paper ", stringify!($hold_p), ".")]
            #[serde(skip_serializing_if = "Option::is_none")]
            pub hold_s: Option<f64>,
            /// Time rescaling of the hold (1: none): after the turn, each simulated
            /// second advances the rate-dependent contact families (the neck's
            /// `viscous_creep`, the tangential `maxwell_creep`) by this many
            /// seconds, and the hold runs `hold_s / creep_speedup` simulated
            /// seconds; `hold_s` and the residual-mass series stay in the
            /// creep's time. Sound while τ / creep_speedup stays well above
            /// the paste's inertial times (a drip's fall); the turn runs
            /// unscaled.
            #[serde(skip_serializing_if = "super::is_one")]
            #[schemars(default = "super::one")]
            pub creep_speedup: f64,
            #[doc = concat!("Longest settle before the turn (s); default by fidelity: quick ", stringify!($settle_q), ", paper ", stringify!($settle_p), ".")]
            #[serde(skip_serializing_if = "Option::is_none")]
            pub settle_s: Option<f64>,
            #[doc = concat!("Particle radius (mm); default by fidelity: quick ", stringify!($r_q), ", paper ", stringify!($r_p), ".")]
            #[serde(skip_serializing_if = "Option::is_none")]
            pub particle_radius_mm: Option<f64>,
            /// Size distribution: radii spread uniformly over r(1 ± radius_spread)
            /// (0 = one size; at most 0.5); the time step follows the smallest.
            #[serde(skip_serializing_if = "super::is_zero")]
            pub radius_spread: f64,
            pub steady: super::protocol::SteadyStop,
            /// Press the settled paste with a non-stick plate before the turn (off by default).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub press: Option<super::protocol::Press>,
            pub material_set: super::MaterialSetRef,
            #[serde(skip_serializing_if = "Option::is_none")]
            pub contact_model: Option<super::super::contact::ContactModelSpec>,
            pub seed: u64,
            /// How the paste is put down before it settles: the particle factory
            /// (the default: `{"type": "factory", "rate_g_s": 50, "height_mm": 20,
            /// "speed_m_s": 0}`), `{"type": "loose_column", "solid_fraction": 0.25}`
            /// or `{"type": "lattice"}`.
            pub fill: super::paste::Fill,
            pub time_step_fraction: f64,
            pub damping_integration: super::super::world::DampingIntegration,
            pub fidelity: super::Fidelity,
        }

        impl Default for $name {
            fn default() -> Self {
                $name {
                    $( $field: $default, )*
                    substrate: $substrate.into(),
                    tilt_deg: $tilt,
                    tilt_duration_s: 1.0,
                    hold_s: None,
                    creep_speedup: 1.0,
                    settle_s: None,
                    particle_radius_mm: None,
                    radius_spread: 0.0,
                    steady: super::protocol::SteadyStop::default(),
                    press: None,
                    material_set: super::MaterialSetRef::default(),
                    contact_model: None,
                    seed: 1,
                    fill: super::paste::Fill::default(),
                    time_step_fraction: super::super::timestep::DEFAULT_FRACTION,
                    damping_integration: super::super::world::DampingIntegration::default(),
                    fidelity: super::Fidelity::Quick,
                }
            }
        }

        impl $name {
            pub fn hold(&self) -> f64 {
                self.hold_s.unwrap_or(match self.fidelity {
                    super::Fidelity::Quick => $hold_q,
                    super::Fidelity::Paper => $hold_p,
                })
            }
            pub fn settle(&self) -> f64 {
                self.settle_s.unwrap_or(match self.fidelity {
                    super::Fidelity::Quick => $settle_q,
                    super::Fidelity::Paper => $settle_p,
                })
            }
            pub fn radius_mm(&self) -> f64 {
                self.particle_radius_mm.unwrap_or(match self.fidelity {
                    super::Fidelity::Quick => $r_q,
                    super::Fidelity::Paper => $r_p,
                })
            }
            /// The fields every turn test shares, defaults resolved.
            pub(crate) fn protocol(&self) -> super::turn_test::TurnProtocol<'_> {
                super::turn_test::TurnProtocol {
                    kind: $kind,
                    substrate: &self.substrate,
                    tilt_deg: self.tilt_deg,
                    tilt_duration_s: self.tilt_duration_s,
                    hold_s: self.hold(),
                    creep_speedup: self.creep_speedup,
                    settle_s: self.settle(),
                    radius_mm: self.radius_mm(),
                    radius_spread: self.radius_spread,
                    steady: self.steady,
                    press: self.press.as_ref(),
                    material_set: &self.material_set,
                    contact_model: self.contact_model.as_ref(),
                    seed: self.seed,
                    fill: &self.fill,
                    time_step_fraction: self.time_step_fraction,
                    damping_integration: self.damping_integration,
                }
            }
        }
    };
}
pub(crate) use turn_test_spec;

/// The shared fields of a turn test's spec, defaults resolved.
pub(crate) struct TurnProtocol<'a> {
    pub kind: &'static str,
    pub substrate: &'a str,
    pub tilt_deg: f64,
    pub tilt_duration_s: f64,
    /// In the creep's time.
    pub hold_s: f64,
    pub creep_speedup: f64,
    pub settle_s: f64,
    pub radius_mm: f64,
    pub radius_spread: f64,
    pub steady: SteadyStop,
    pub press: Option<&'a Press>,
    pub material_set: &'a MaterialSetRef,
    pub contact_model: Option<&'a ContactModelSpec>,
    pub seed: u64,
    pub fill: &'a Fill,
    pub time_step_fraction: f64,
    pub damping_integration: DampingIntegration,
}

/// What a kind brings to a run: the substrate wall (wall 0, turned by the
/// vice), the half extents of the area the paste is put down on (m), the
/// height its column starts at (m) and the substrate's reach (body-frame
/// points: a particle below the lowest of them, less a margin, has dropped).
pub(crate) struct TurnSetup {
    pub substrate_wall: Wall,
    pub half: [f64; 2],
    pub column_base: f64,
    pub reach: Vec<Vec3>,
}

/// A turn test run to the end of its hold.
pub(crate) struct TurnRun {
    pub sim: Simulation,
    pub out: Outcome,
    pub ts: TimeStep,
    /// Nominal particle radius (m).
    pub radius: f64,
    /// Mean particle mass (kg).
    pub particle_mass: f64,
    pub count: usize,
    /// The paste's material index.
    pub paste_index: u16,
}

impl TurnProtocol<'_> {
    /// The vice's turn: `tilt_deg` about the x axis through the origin in
    /// `tilt_duration_s`, counted from when the hold begins.
    pub fn turn(&self) -> Rotation {
        Rotation {
            axis: [1.0, 0.0, 0.0],
            pivot: [0.0; 3],
            angle_deg: self.tilt_deg,
            start_s: 0.0,
            duration_s: self.tilt_duration_s,
        }
    }

    /// The simulated seconds of the hold: `hold_s` over the creep speedup.
    pub fn simulated_hold_s(&self) -> f64 {
        self.hold_s / self.creep_speedup
    }

    /// The settle, press (`press`, from [`Self::export_press`]), turn and
    /// hold of substrate wall 0 as another engine runs them (`remora export
    /// lammps`): a particle lower than the substrate's lowest `corners` less
    /// 5 `radius` has dropped, as in [`Self::run`].
    pub fn export_turn_hold(
        &self,
        corners: &[Vec3],
        radius: f64,
        press: Option<super::ExportPress>,
    ) -> Result<super::ExportProtocol, ScenarioError> {
        if self.creep_speedup != 1.0 {
            return Err(ScenarioError::field(
                "creep_speedup",
                "the LAMMPS export runs the hold in real time (no creep rescaling): leave it at 1",
            ));
        }
        Ok(super::ExportProtocol::TurnHold {
            settle_s: self.settle_s,
            wall: 0,
            rotation: self.turn(),
            hold_s: self.tilt_duration_s + self.hold_s,
            corners: corners.iter().map(|c| [c.x, c.y, c.z]).collect(),
            drop_margin_m: 5.0 * radius,
            press,
        })
    }

    /// With a press, its plate and material added to `walls` and `set` as
    /// [`Self::run`] adds them (over the paste put down up to `col_top` on
    /// `half`), and the press as another engine runs it; `None` without one.
    pub fn export_press(
        &self,
        set: &mut crate::dem::materials::MaterialSet,
        walls: &mut Vec<Wall>,
        pst: &Paste,
        col_top: f64,
        half: [f64; 2],
    ) -> Result<Option<super::ExportPress>, ScenarioError> {
        let Some(pr) = self.press else {
            return Ok(None);
        };
        let plan = pr.plan(
            set,
            self.substrate,
            walls,
            col_top + 2.0 * pst.r_max,
            half,
            pst.r_max,
        )?;
        Ok(Some(super::ExportPress {
            wall: plan.wall,
            z0: plan.z0,
            to_z: plan.to_z,
            lift_z: plan.lift_z,
            speed_m_s: pr.speed_m_s,
            hold_s: pr.hold_s,
            lift_speed_m_s: pr.lift_speed_m_s,
        }))
    }

    /// The paste set-up for `mass_g` of paste on the substrate.
    pub fn paste(&self, mass_g: f64) -> Result<Paste, ScenarioError> {
        Paste::prepare(
            self.material_set,
            self.contact_model,
            self.radius_mm,
            self.radius_spread,
            self.seed,
            self.time_step_fraction,
            mass_g,
            ("substrate", self.substrate),
        )
    }

    /// Checks the fill and the turn, hold, settle and early-stop fields.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.fill.validate()?;
        if !(self.tilt_deg.is_finite() && self.tilt_deg.abs() <= 360.0) {
            return Err(ScenarioError::field(
                "tilt_deg",
                "must be a finite angle within ±360°",
            ));
        }
        positive("tilt_duration_s", self.tilt_duration_s)?;
        if !(self.hold_s.is_finite() && self.hold_s >= 0.0) {
            return Err(ScenarioError::field(
                "hold_s",
                "must be a finite number >= 0",
            ));
        }
        if !(self.creep_speedup.is_finite() && self.creep_speedup >= 1.0) {
            return Err(ScenarioError::field(
                "creep_speedup",
                format!("must be a finite number >= 1 (got {})", self.creep_speedup),
            ));
        }
        positive("settle_s", self.settle_s)?;
        positive("steady.speed_m_s", self.steady.speed_m_s)?;
        positive("steady.window_s", self.steady.window_s)?;
        Ok(())
    }

    /// Checks the press against the paste: it must stop a particle diameter
    /// above the substrate's highest point, `crest_mm` above its base.
    pub fn validate_press(&self, paste: &Paste, crest_mm: f64) -> Result<(), ScenarioError> {
        let Some(p) = self.press else {
            return Ok(());
        };
        p.validate()?;
        if p.to_mm * 1e-3 < crest_mm * 1e-3 + 2.0 * paste.r_max {
            return Err(ScenarioError::field(
                "press.to_mm",
                if crest_mm > 0.0 {
                    format!("must clear the rib crests ({crest_mm:.1} mm) by a particle diameter")
                } else {
                    "must leave at least one particle diameter above the plate".to_string()
                },
            ));
        }
        Ok(())
    }

    /// The most work a run is planned to take (settle cap, press, turn,
    /// whole hold) for a paste put down over `half` from `column_base`.
    pub fn planned_work(&self, pst: &Paste, half: [f64; 2], column_base: f64) -> PlannedWork {
        let mut phases: Vec<Phase> = pst.pour_phase(self.fill).into_iter().collect();
        phases.push(Phase::new("settle_s", self.settle_s));
        if let Some(p) = self.press {
            let z0 = pst.column_top(half, column_base, self.fill) + 2.0 * pst.r_max;
            phases.extend(p.phases(z0, half, pst.r_max));
        }
        phases.push(Phase::new("tilt_duration_s", self.tilt_duration_s));
        phases.push(Phase::new("hold_s", self.simulated_hold_s()));
        PlannedWork::new(pst.count as u64, &pst.ts, phases)
    }

    /// Puts the paste down, settles it (or continues a saved settled bed),
    /// presses it if asked, turns and holds: the run up to the kind's own
    /// measurements. `spec` is the spec as run (what a saved bed records).
    pub fn run(
        &self,
        pst: Paste,
        setup: TurnSetup,
        spec: &impl Serialize,
        control: &mut RunControl,
    ) -> Result<TurnRun, ScenarioError> {
        let [hx, hy] = setup.half;
        let super::paste::PutDown {
            particles,
            top: col_top,
            mut pour,
        } = pst.column([hx, hy], setup.column_base, self.seed, self.fill)?;
        let Paste {
            set,
            index: paste_index,
            radius: r,
            r_max,
            ts,
            particle_mass,
            count,
            ..
        } = pst;
        let config = super::paste::settling_config(&ts, r, self.damping_integration);
        let mut walls = vec![setup.substrate_wall];
        let mut set = set;
        let plan = self
            .press
            .map(|pr| {
                pr.plan(
                    &mut set,
                    self.substrate,
                    &mut walls,
                    col_top + 2.0 * r_max,
                    [hx, hy],
                    r_max,
                )
            })
            .transpose()?;
        let turn_and_hold_s = self.tilt_duration_s + self.simulated_hold_s();
        let (mut sim, settled) = super::settled_bed(
            control,
            self.kind,
            super::TURN_BRANCH,
            spec,
            set,
            config,
            |set, config| Simulation::new(set, particles, &walls, config),
            |sim, control| {
                super::pour::pour_then_settle(pour.as_mut(), sim, control, |sim, control| {
                    settle(sim, self.settle_s, turn_and_hold_s, self.steady, control)
                })
            },
        )?;
        super::pour::check_poured(pour.as_ref(), settled)?;
        let reach = setup.reach;
        let margin = 5.0 * r;
        let below = move |s: &Simulation| lowest_z(s, 0, &reach) - margin;
        let turn = self.turn();
        let out = turn_hold(
            &mut sim,
            settled,
            plan.as_ref(),
            &[(0, turn)],
            turn_and_hold_s,
            self.creep_speedup,
            self.steady,
            control,
            &below,
        );
        Ok(TurnRun {
            sim,
            out,
            ts,
            radius: r,
            particle_mass,
            count,
            paste_index,
        })
    }
}

impl TurnRun {
    /// The scalars every turn test reports: the residual and dropped mass,
    /// the particle counts, when the settle ended, the press force (with a
    /// press), the simulated and planned time and the early stop.
    pub fn scalars(&self, pressed: bool) -> BTreeMap<String, f64> {
        let out = &self.out;
        let total_g = self.particle_mass * self.count as f64 * 1e3;
        let dropped_g = out.dropped_mass_kg * 1e3;
        let mut scalars = BTreeMap::new();
        scalars.insert("residual_mass_g".into(), total_g - dropped_g);
        scalars.insert("dropped_mass_g".into(), dropped_g);
        scalars.insert("residual_fraction".into(), (total_g - dropped_g) / total_g);
        scalars.insert("particles".into(), self.count as f64);
        scalars.insert("dropped_particles".into(), out.dropped_count as f64);
        scalars.insert("settle_end_s".into(), out.settle_end_s);
        scalars.insert("turn_start_s".into(), out.turn_start_s);
        if pressed {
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
        scalars
    }

    /// The result: `scalars`, the residual-mass series (g) and the manifest
    /// with the early stop's reason.
    pub fn finish(
        self,
        control: &mut RunControl,
        kind: &str,
        spec: &impl Serialize,
        seed: u64,
        scalars: BTreeMap<String, f64>,
    ) -> SimResult {
        let mut series = BTreeMap::new();
        let mut res: Series = self.out.residual_mass;
        for v in &mut res.values {
            *v *= 1e3;
        }
        series.insert("residual_mass_g".into(), res);
        let outcome = self.out.run.unwrap_or(RunOutcome::Completed);
        let mut result = finish(
            control, kind, spec, seed, &self.ts, &self.sim, outcome, scalars, series,
        );
        result.manifest.early_stop = Some(self.out.early_stop);
        result
    }
}

#[cfg(test)]
mod tests {
    use super::super::ScenarioSpec;

    /// Both turn tests read the shared fields, check them the same way and
    /// name the same field.
    #[test]
    fn the_turn_tests_share_their_fields_and_checks() {
        for kind in ["drip_droop", "rib_drop"] {
            for (patch, field) in [
                (r#""tilt_deg": 400"#, "tilt_deg"),
                (r#""tilt_duration_s": 0"#, "tilt_duration_s"),
                (r#""hold_s": -1"#, "hold_s"),
                (r#""creep_speedup": 0.5"#, "creep_speedup"),
                (r#""settle_s": 0"#, "settle_s"),
                (r#""steady": {"speed_m_s": 0}"#, "steady.speed_m_s"),
                (r#""steady": {"window_s": -1}"#, "steady.window_s"),
                (r#""radius_spread": 0.7"#, "radius_spread"),
                (r#""press": {"to_mm": 0.1}"#, "press.to_mm"),
                (
                    r#""fill": {"type": "loose_column", "solid_fraction": 2}"#,
                    "fill",
                ),
            ] {
                let json = format!(r#"{{"kind": "{kind}", {patch}}}"#);
                let e = ScenarioSpec::from_json(&json)
                    .and_then(|s| s.validate().map(|_| s))
                    .expect_err(&json);
                let path = e.field_error().map(|f| f.path.clone()).unwrap_or_default();
                assert!(path.starts_with(field), "{json}: {e}");
            }
            // the fidelity-dependent defaults are the kind's own
            let s = ScenarioSpec::example(kind).unwrap();
            let v = serde_json::to_value(&s).unwrap();
            assert!(
                v.get("hold_s").is_none() && v["tilt_duration_s"] == 1.0,
                "{v}"
            );
        }
        let drip = super::super::drip_droop::DripDroopSpec::default();
        let rib = super::super::rib_drop::RibDropSpec::default();
        assert_eq!(
            (drip.hold(), drip.settle(), drip.radius_mm()),
            (5.0, 0.3, 1.0)
        );
        assert_eq!((rib.hold(), rib.settle(), rib.radius_mm()), (5.0, 0.4, 1.5));
        assert_eq!((drip.tilt_deg, rib.tilt_deg), (90.0, 180.0));
    }
}
